"""What a run records in MLflow (the ``tracking`` config group): its parent run, one child run
per episode and setting, and what each one logs. The store itself (locks, retries, batches) is
:mod:`pipeline.mlflow_client`."""

from __future__ import annotations

import getpass
import logging
import os

from omegaconf import DictConfig, OmegaConf

from evaluation.metrics.registry import mlflow_keys
from pipeline.hydra_context import SWEEP_KEYS_ENV, task_overrides
from pipeline.mlflow_client import (GIT_COMMIT_TAG, NOTE_TAG, PARENT_ENV, SOURCE_NAME_TAG, SOURCE_TYPE_TAG, USER_TAG,
                                    Tracker, flatten)
from pipeline.renamed import RENAMED
from pipeline.stages.report import episode_dir
from pipeline.run_folder import git_commit

log = logging.getLogger("tumbench")

#: Packages whose versions every parent run records.
PACKAGES = ("tumbench", "numpy", "scipy", "scikit-learn", "pandas", "hydra-core", "omegaconf", "mlflow",
            "matplotlib", "ruptures", "hmmlearn", "joblib")

#: Chance columns of the headline curve logged as a series over the tolerance (metric name ->
#: curve column); the similarity curves themselves come from :func:`curve_series`.
CURVE_SERIES = {"uniform_similarity_at_tolerance": "uniform_similarity",
                "random_similarity_mean_at_tolerance": "random_similarity_mean",
                "similarity_p_value_at_tolerance": "similarity_p_value"}


#: Statuses of a record that are not a finished segmentation, and how a child run shows them:
#: its MLflow status (the UI's icon) and a marker in its name, so that none looks like a success.
STATUS_DISPLAY = {
    "success": ("FINISHED", ""),
    "labels_only": ("KILLED", "labels only: no motion"),
    "failed": ("FAILED", "failed"),
    "timeout": ("FAILED", "timed out"),
    "data_error": ("FAILED", "data error"),
}
#: Record statuses counted as failures in a parent run's headline.
FAILURE_STATUSES = ("failed", "timeout", "data_error")


def package_versions() -> dict[str, str]:
    """The Python version and each of :data:`PACKAGES`' (``not installed`` when missing)."""
    from pipeline.cache import library_versions

    return {k: "not installed" if v is None else v for k, v in library_versions(PACKAGES).items()}


def source_tags(experiment: str) -> dict[str, str]:
    """MLflow's own source tags: the commit (``-dirty`` dropped: MLflow's tag is a commit id;
    ``tumbench.git_dirty`` says whether the tree had uncommitted changes), the program and the user."""
    commit = git_commit()
    try:
        user = getpass.getuser()
    except Exception:  # no user name in this environment (some containers)
        user = ""
    return {GIT_COMMIT_TAG: commit.removesuffix("-dirty") if commit != "unknown" else "",
            "tumbench.git_dirty": "true" if commit.endswith("-dirty") else "",
            SOURCE_NAME_TAG: f"tumbench experiment={experiment}", SOURCE_TYPE_TAG: "LOCAL", USER_TAG: user}


def invocation_name(experiment: str, overrides) -> str:
    """A run name that says what differs: the experiment and the command line's overrides
    (infrastructure overrides such as paths and progress bars left out)."""
    shown = [o for o in overrides if _shown_in_name(o.split("=", 1)[0].lstrip("+~"))]
    name = " ".join([experiment, *shown])
    return name if len(name) <= 250 else name[:247] + "..."


#: Overrides that change where or how a run works, not what it computes (``key=`` one key,
#: ``prefix.`` a group of them), and ``experiment=``, which the name starts with anyway.
_UNSHOWN_OVERRIDES = ("hydra.", "progress=", "dataset.progress=", "cache_dir=", "dataset.download_dir=",
                      "dataset.cache_dir=", "dataset.mirror=", "tracking.", "report.", "experiment=")
#: Hydra keys that do say what a sweep computes: the values its sweeper goes through.
_SHOWN_HYDRA = ("hydra.sweeper.params.",)


def _shown_in_name(key: str) -> bool:
    probe = key + "="
    return probe.startswith(_SHOWN_HYDRA) or not probe.startswith(_UNSHOWN_OVERRIDES)


def swept_overrides(overrides) -> list[str]:
    """The overrides of a sweep job that set a key the sweep varies (all of them when unknown)."""
    keys = [k for k in os.environ.get(SWEEP_KEYS_ENV, "").split(",") if k]
    if not keys:
        return list(overrides)
    return [o for o in overrides if o.split("=", 1)[0].lstrip("+~") in keys]


def child_name(rec: dict, overrides=()) -> str:
    """``<episode> · <segmenter>``, then the setting (the variant or the job's overrides) and,
    for anything but a success, what happened."""
    parts = [f"{rec['episode']} · {rec['segmenter']}"]
    keys = [(o, o.split("=", 1)[0].lstrip("+~")) for o in overrides]
    setting = rec.get("variant") or rec.get("setting_id") or " ".join(
        o for o, key in keys if _shown_in_name(key) and key != "segmenter")
    if setting:
        parts.append(str(setting))
    marker = STATUS_DISPLAY.get(rec["status"], ("FAILED", rec["status"]))[1]
    if marker:
        parts.append(f"[{marker}]")
    name = " · ".join(parts)
    return name if len(name) <= 250 else name[:247] + "..."


def curve_series(rec: dict) -> dict[str, dict[int, float]]:
    """The similarity-against-tolerance curves of a record as MLflow metric series, step =
    tolerance: ``similarity_at_tolerance`` for the configured rule (and reading) and one
    ``similarity_at_tolerance.<reading>.<rule>`` (or ``.<rule>``) per curve, so that runs can be
    compared on every curve in the UI's charts."""
    out: dict[str, dict[int, float]] = {}
    for row in rec.get("curve", []):
        rule, reading = row.get("rule", rec.get("rule")), row.get("reading")
        key = "similarity_at_tolerance." + (f"{reading}.{rule}" if reading else f"{rule}")
        out.setdefault(key, {})[int(row["tolerance"])] = row["similarity"]
        if rule == rec.get("rule") and reading in (None, rec.get("reading")):
            out.setdefault("similarity_at_tolerance", {})[int(row["tolerance"])] = row["similarity"]
    return out


def headline_metrics(records: list[dict]) -> dict[str, float]:
    """A parent run's headline: how many episodes succeeded, failed or had no motion, and the
    mean over the successful ones of every metric a child logs (``mean.<metric>``)."""
    ok = [r for r in records if r["status"] == "success"]
    out = {"n_episodes": len(records), "n_success": len(ok),
           "n_failed": sum(r["status"] in FAILURE_STATUSES for r in records),
           "n_labels_only": sum(r["status"] == "labels_only" for r in records)}
    for field, key in mlflow_keys().items():  # every metric aggregates by its mean (the registry's rule)
        values = [float(r[field]) for r in ok if isinstance(r.get(field), (int, float)) and r[field] == r[field]]
        if values:
            out[f"mean.{key}"] = sum(values) / len(values)
    return out


def run_params(cfg: DictConfig) -> dict:
    """The flattened config a child run records: what decides its numbers."""
    c = OmegaConf.to_container(cfg, resolve=True)
    keep = {k: c[k] for k in ("dataset", "segmenter", "matching", "experiment", "seed") if k in c}
    keep.get("experiment", {}).pop("variants", None)
    # The old name of a renamed key holds a placeholder: its value is under the new name.
    return {k: v for k, v in flatten(keep).items() if not (isinstance(v, str) and v == RENAMED)}


def setting_params(rec: dict) -> dict:
    """The params of a record of experiment=tuning that differ from its job's config: the
    setting's id and its segmenter values (``segmenter.<key>``); none for any other record."""
    if "setting_id" not in rec:
        return {}
    return {"setting_id": rec["setting_id"], **flatten({"segmenter": dict(rec.get("setting") or {})})}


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
        tracker = Tracker(str(tcfg.uri), str(tcfg.experiment_name),
                          description=experiment_description(cfg))
        parent = os.environ.get(PARENT_ENV)
        if parent:  # a job of a sweep: the sweep's callback made the parent run
            return cls(tracker, parent, owns_parent=False)
        tracker.reap_dead_runs()
        parent = tracker.start_run(invocation_name(str(cfg.experiment.name), task_overrides()), kind="parent",
                                   tags=parent_tags(cfg))
        return cls(tracker, parent, owns_parent=True)

    def log_outcomes(self, result, cfg: DictConfig) -> None:
        if not self.tracker:
            return
        params = run_params(cfg)
        source = source_tags(str(cfg.experiment.name))
        for outcome in result.outcomes:
            rec = outcome.record
            status, _ = STATUS_DISPLAY.get(rec["status"], ("FAILED", rec["status"]))
            # The run spans the episode's own work (recorded by the runner), not the logging.
            # A plain invocation's overrides are its parent's name; a sweep job is named by the
            # values of the keys the sweep varies.
            setting = [] if self.owns_parent else swept_overrides(rec.get("overrides", []))
            run_id = self.tracker.start_run(child_name(rec, setting), parent_id=self.parent_id,
                                            start_time=rec.get("started_at"), tags={
                **source, "dataset": rec["dataset"], "episode": rec["episode"], "segmenter": rec["segmenter"],
                "status": rec["status"], "error": rec.get("error"), "data_checksum": rec.get("data_checksum"),
                "cache_key": rec.get("cache_key"), "cached": "true" if rec.get("cached") else "",
                "overrides": " ".join(rec.get("overrides", [])), **unverified_tag(rec),
            })
            try:
                # One curve per rule and reading; the headline's chance level beside its curve.
                series = dict(curve_series(rec))
                rows = [row for row in rec.get("curve", []) if row.get("rule", rec.get("rule")) == rec.get("rule")
                        and row.get("reading", rec.get("reading")) == rec.get("reading")]
                for name, column in CURVE_SERIES.items():
                    values = {row["tolerance"]: row[column] for row in rows if row.get(column) is not None}
                    if values:
                        series[name] = values
                self.tracker.log(run_id, params={**params, **setting_params(rec)}, series=series,
                                 metrics={key: rec[f] for f, key in mlflow_keys().items() if rec.get(f) is not None})
                ep_dir = episode_dir(result.report_dir, rec)
                self.tracker.log_artifact(run_id, ep_dir, "episode")
            finally:
                self.tracker.end_run(run_id, status, end_time=rec.get("finished_at"))
        if self.owns_parent:
            self._log_parent(result, cfg, params)

    def _log_parent(self, result, cfg: DictConfig, params: dict) -> None:
        t = self.tracker
        head = headline_metrics(result.records)
        t.log(self.parent_id, params=params, metrics={"wall_time_s": result.wall_time_s, **head},
              tags={**{f"version.{k}": v for k, v in package_versions().items()},
                    NOTE_TAG: run_note(result, cfg, head),
                    "data_checksums": " ".join(sorted({f"{r['episode']}={r.get('data_checksum', '-')}"
                                                       for r in result.records})),
                    **unverified_tag(*result.records)})
        if result.report_dir and result.report_dir.exists():
            for path in sorted(result.report_dir.iterdir()):
                if not path.name.startswith("."):  # not Hydra's .hydra/ (its config is in config.yaml)
                    t.log_artifact(self.parent_id, path, "report" if path.is_file() else f"report/{path.name}")

    def close(self, result, status: str) -> None:
        """End the parent run (when this run owns it) with MLflow's ``status``: FINISHED, FAILED or KILLED."""
        if self.tracker and self.owns_parent:
            try:
                self.tracker.log(self.parent_id, metrics={"wall_time_s": result.wall_time_s})
            finally:
                self.tracker.end_run(self.parent_id, status)


def unverified_tag(*records: dict) -> dict:
    """``{"unverified_input": "<file> sha256:<actual> ..."}`` when a record read a user's own copy
    whose checksum differs from the manifest's; empty otherwise."""
    found = sorted({f"{name} {checksum}" for r in records
                    for name, checksum in ((r.get("provenance") or {}).get("unverified") or {}).items()})
    return {"unverified_input": "; ".join(found)} if found else {}


def parent_tags(cfg: DictConfig) -> dict:
    """Tags of a parent run (an invocation's or a sweep's): MLflow's source tags, the experiment
    and the resolved config."""
    try:
        text = OmegaConf.to_yaml(cfg, resolve=True)
    except Exception:  # before a job, some interpolations (e.g. of the launcher) may not resolve
        text = OmegaConf.to_yaml(cfg)
    return {**source_tags(str(cfg.experiment.name)), "experiment": str(cfg.experiment.name),
            "config_yaml": text[:8000]}


def experiment_description(cfg: DictConfig) -> str:
    """The MLflow experiment's description: what tumbench is and what each run holds."""
    return ("tumbench: segmentations of motion-capture episodes scored against the label segments "
            "(Lee, Suh, Calinon & Johansson, Humanoids 2012, Fig. 13). One parent run per invocation or sweep "
            "(its description holds the Fig. 13 table; headline metrics n_success, n_failed, mean.similarity); "
            "one child run per episode and setting (metrics, similarity_at_tolerance curves, the episode's "
            "figures under Artifacts > episode).")


def run_note(result, cfg: DictConfig, head: dict) -> str:
    """A parent run's description (Markdown, shown on its page): the headline (``head``, from
    :func:`headline_metrics`) and the Fig. 13 table of this run's report."""
    lines = [f"**{cfg.experiment.name}**: {head['n_success']} of {head['n_episodes']} episode(s) segmented, "
             f"{head['n_failed']} failed, {head['n_labels_only']} labels only."]
    if "mean.similarity" in head:
        lines[0] += f" Mean similarity {100 * head['mean.similarity']:.2f}%."
    table = result.report_dir / "table.md" if result.report_dir else None
    if table is not None and table.exists():
        lines += ["", table.read_text()]
    lines += ["", "The full report is under Artifacts > report (index.html)."]
    return "\n".join(lines)[:8000]

