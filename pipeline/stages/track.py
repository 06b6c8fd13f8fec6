"""The tracking side of a run: parent run, child runs, what each one logs."""

from __future__ import annotations

import logging
import os
import subprocess
import sys

from omegaconf import DictConfig, OmegaConf

from evaluation.controls import control_fields, similarity_metric
from evaluation.matching import READINGS
from pipeline import PROJECT_ROOT
from pipeline.tracking import PARENT_ENV, Tracker, flatten

log = logging.getLogger("tumbench")

#: Packages whose versions every parent run records.
PACKAGES = ("tumbench", "numpy", "scipy", "scikit-learn", "pandas", "hydra-core", "omegaconf", "mlflow",
            "matplotlib", "ruptures", "hmmlearn", "joblib")

#: Metrics of a record that go to MLflow (when present and finite).
METRIC_KEYS = ("similarity", "n_similar", "n_segments", "n_dims", "cumulative_ratio", "n_components",
               "n_never_dominant", "n_dims_at_k_cap", "n_dims_tried", "boundary_f1", "boundary_precision", "boundary_recall", "covering",
               "hausdorff", "mean_offset", "mean_start_offset", "mean_end_offset", "n_predicted",
               "n_reference", "n_reference_all", "n_reference_short", "runtime_s", "frames",
               # every reading of "similar", and the chance controls of each controlled metric
               *(f"n_similar_{r}" for r in READINGS), *(similarity_metric(r) for r in READINGS), "chance_draws",
               *(name for m in ("similarity", *(similarity_metric(r) for r in READINGS), "boundary_f1", "covering",
                                "hausdorff")
                 for name in control_fields(m).values()))
#: Curve columns logged as a series over the tolerance (metric name -> curve column).
CURVE_SERIES = {"similarity_at_tolerance": "similarity", "uniform_similarity_at_tolerance": "uniform_similarity",
                "random_similarity_mean_at_tolerance": "random_similarity_mean",
                "similarity_p_value_at_tolerance": "similarity_p_value"}


def git_commit() -> str:
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PROJECT_ROOT, capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJECT_ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return (sha + ("-dirty" if dirty else "")) or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": sys.version.split()[0]}
    for p in PACKAGES:
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = "not installed"
    return out


def run_params(cfg: DictConfig) -> dict:
    """The flattened config a child run records: what decides its numbers."""
    c = OmegaConf.to_container(cfg, resolve=True)
    keep = {k: c[k] for k in ("dataset", "segmenter", "matching", "experiment", "seed") if k in c}
    keep.get("experiment", {}).pop("variants", None)
    return flatten(keep)


class RunTracking:
    """Null object when tracking is off; otherwise owns (or joins) the parent run."""

    def __init__(self, tracker: Tracker | None = None, parent_id: str | None = None, owns_parent: bool = False):
        self.tracker = tracker
        self.parent_id = parent_id
        self.owns_parent = owns_parent

    @property
    def uri(self) -> str | None:
        return self.tracker.uri if self.tracker else None

    @classmethod
    def open(cls, cfg: DictConfig) -> "RunTracking":
        tcfg = cfg.get("tracking")
        if not tcfg or not tcfg.get("enabled", False):
            return cls()
        tracker = Tracker(str(tcfg.uri), str(tcfg.experiment_name))
        parent = os.environ.get(PARENT_ENV)
        if parent:  # a job of a sweep: the sweep's callback made the parent run
            return cls(tracker, parent, owns_parent=False)
        tracker.reap_dead_runs()
        parent = tracker.start_run(str(cfg.experiment.name), kind="parent", tags=parent_tags(cfg))
        return cls(tracker, parent, owns_parent=True)

    def log_outcomes(self, result, cfg: DictConfig) -> None:
        if not self.tracker:
            return
        params = run_params(cfg)
        for outcome in result.outcomes:
            rec = outcome.record
            name = f"{rec['dataset']}/{rec['episode']}:{rec['segmenter']}"
            run_id = self.tracker.start_run(name, parent_id=self.parent_id, tags={
                "dataset": rec["dataset"], "episode": rec["episode"], "segmenter": rec["segmenter"],
                "status": rec["status"], "error": rec.get("error") or "", "data_checksum": rec.get("data_checksum", ""),
                "cache_key": rec.get("cache_key", ""), "overrides": " ".join(rec.get("overrides", [])),
                "git_commit": git_commit(),
            })
            try:
                self.tracker.log(run_id, params=params,
                                 metrics={k: rec[k] for k in METRIC_KEYS if rec.get(k) is not None})
                # The headline's curve: the configured rule and reading, with its chance level.
                rows = [row for row in rec.get("curve", []) if row.get("rule", rec.get("rule")) == rec.get("rule")
                        and row.get("reading", rec.get("reading")) == rec.get("reading")]
                for name, column in CURVE_SERIES.items():
                    series = {row["tolerance"]: row[column] for row in rows if row.get(column) is not None}
                    if series:
                        self.tracker.log_metric_series(run_id, name, series)
                ep_dir = result.report_dir / "episodes" / f"{rec['dataset']}_{rec['episode']}"
                self.tracker.log_artifact(run_id, ep_dir, "episode")
            finally:
                ok = rec["status"] in ("success", "labels_only")
                self.tracker.end_run(run_id, "FINISHED" if ok else "FAILED")
        if self.owns_parent:
            self._log_parent(result, cfg)

    def _log_parent(self, result, cfg: DictConfig) -> None:
        t = self.tracker
        t.log(self.parent_id, params=run_params(cfg),
              tags={f"version.{k}": v for k, v in package_versions().items()},
              metrics={"wall_time_s": result.wall_time_s, "n_episodes": len(result.outcomes)})
        t.log(self.parent_id, tags={"data_checksums": " ".join(
            sorted({f"{r['episode']}={r.get('data_checksum', '-')}" for r in result.records}))})
        if result.report_dir and result.report_dir.exists():
            # This run's report only: not the runs/ and sweeps/ of earlier sweeps kept beside it.
            for path in sorted(result.report_dir.iterdir()):
                if path.name not in ("runs", "sweeps", "single"):
                    t.log_artifact(self.parent_id, path, "report" if path.is_file() else f"report/{path.name}")

    def close(self, ok: bool, result) -> None:
        if self.tracker and self.owns_parent:
            try:
                self.tracker.log(self.parent_id, metrics={"wall_time_s": result.wall_time_s})
            finally:
                self.tracker.end_run(self.parent_id, "FINISHED" if ok else "FAILED")


def parent_tags(cfg: DictConfig) -> dict:
    """Tags of a parent run (an invocation's or a sweep's): git commit, experiment, config."""
    try:
        text = OmegaConf.to_yaml(cfg, resolve=True)
    except Exception:  # before a job, some interpolations (e.g. of the launcher) may not resolve
        text = OmegaConf.to_yaml(cfg)
    return {"git_commit": git_commit(), "experiment": str(cfg.experiment.name), "config_yaml": text[:5000]}
