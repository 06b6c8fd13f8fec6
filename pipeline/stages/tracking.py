"""What a run records in MLflow (the ``tracking`` config group): its parent run, one child run
per episode and setting, and what each one logs. The store itself (locks, retries, batches) is
:mod:`pipeline.mlflow_client`."""

from __future__ import annotations

import getpass
import logging
import os
import re

from omegaconf import DictConfig, OmegaConf

from evaluation.metrics.registry import METRICS, mlflow_fields, mlflow_value
from pipeline.hydra_context import SWEEP_KEYS_ENV, task_overrides
from pipeline.mlflow_client import (GIT_COMMIT_TAG, NOTE_TAG, PARENT_ENV, SOURCE_NAME_TAG, SOURCE_TYPE_TAG, USER_TAG,
                                    Tracker, flatten)
from pipeline.renamed import RENAMED
from pipeline.stages.report import episode_dir
from pipeline.run_folder import git_commit, is_machine_path

log = logging.getLogger("tumbench")

#: Packages whose versions every parent run records.
PACKAGES = ("tumbench", "numpy", "scipy", "scikit-learn", "pandas", "hydra-core", "omegaconf", "mlflow",
            "matplotlib", "ruptures", "hmmlearn", "joblib")

#: The tolerance curves are logged as metric series whose step is the tolerance in frames, under
#: ``curve/`` (one section of MLflow's charts): ``curve/similarity`` the headline rule and reading,
#: ``curve/similarity.<reading>.<rule>`` (or ``.<rule>``) every curve, and the headline curve's
#: chance level and p-value (metric name -> curve column), all in the units of the reports.
CURVE_PREFIX = "curve/similarity"
CURVE_SERIES = {f"{CURVE_PREFIX}.chance.uniform": "uniform_similarity",
                f"{CURVE_PREFIX}.chance.mean": "random_similarity_mean",
                f"{CURVE_PREFIX}.p_value": "similarity_p_value"}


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
    """For anything but a success what happened first (``[failed]``: the UI cuts long names at the
    end), then ``<episode> · <segmenter>`` and the setting (the variant or the job's overrides)."""
    marker = STATUS_DISPLAY.get(rec["status"], ("FAILED", rec["status"]))[1]
    parts = [f"{rec['episode']} · {rec['segmenter']}"]
    keys = [(o, o.split("=", 1)[0].lstrip("+~")) for o in overrides]
    setting = rec.get("variant") or rec.get("setting_id") or " ".join(
        o for o, key in keys if _shown_in_name(key) and key != "segmenter")
    if setting:
        parts.append(str(setting))
    name = (f"[{marker}] " if marker else "") + " · ".join(parts)
    return name if len(name) <= 250 else name[:247] + "..."


def curve_series(rec: dict) -> dict[str, dict[int, float]]:
    """The similarity-against-tolerance curves of a record as MLflow metric series (step = the
    tolerance in frames, value in percent; see :data:`CURVE_SERIES`): ``curve/similarity`` for
    the configured rule and reading, one ``curve/similarity.<reading>.<rule>`` (or ``.<rule>``)
    per curve, and the headline curve's chance level and p-value, so that runs can be compared
    on every curve in the UI's charts."""
    similarity = METRICS["similarity"]
    out: dict[str, dict[int, float]] = {}
    for row in rec.get("curve", []):
        rule, reading = row.get("rule", rec.get("rule")), row.get("reading")
        tol, value = int(row["tolerance"]), mlflow_value(similarity, "ours", row["similarity"])
        out.setdefault(f"{CURVE_PREFIX}." + (f"{reading}.{rule}" if reading else f"{rule}"), {})[tol] = value
        if rule == rec.get("rule") and reading in (None, rec.get("reading")):
            out.setdefault(CURVE_PREFIX, {})[tol] = value
            for name, column in CURVE_SERIES.items():
                if row.get(column) is not None:
                    part = "p_value" if column.endswith("p_value") else "mean"
                    out.setdefault(name, {})[tol] = mlflow_value(similarity, part, row[column])
    return out


def mean_curves(records: list[dict]) -> dict[str, dict[int, float]]:
    """A parent run's tolerance curves: at each tolerance, the mean of its successful children's
    :func:`curve_series` (one curve per key, over the children that have it), so that the runs
    table's chart view shows a curve for a parent whose children are folded under it."""
    sums: dict[str, dict[int, list[float]]] = {}
    for rec in records:
        if rec.get("status") == "success":
            for key, points in curve_series(rec).items():
                for tol, value in points.items():
                    sums.setdefault(key, {}).setdefault(tol, []).append(value)
    # The children's values are already in percent (or a p-value): the mean keeps their rounding.
    return {key: {tol: float(f"{sum(v) / len(v):.4g}") if key.endswith("p_value") else round(sum(v) / len(v), 2)
                  for tol, v in sorted(points.items())} for key, points in sums.items()}


def record_metrics(rec: dict) -> dict[str, float]:
    """A child run's metrics: every registry field of the record under its MLflow key, in the
    units of :func:`evaluation.metrics.registry.mlflow_value`."""
    return {key: mlflow_value(metric, part, rec[f]) for f, (key, metric, part) in mlflow_fields().items()
            if isinstance(rec.get(f), (int, float)) and not isinstance(rec.get(f), bool)}


def headline_metrics(records: list[dict]) -> dict[str, float]:
    """A parent run's headline: how many episodes succeeded, failed or had no motion, and the
    mean over the successful ones of every metric a child logs, under the child's key (one
    column per quantity in the runs table), in the same units."""
    ok = [r for r in records if r["status"] == "success"]
    out = {"n_episodes": len(records), "n_success": len(ok),
           "n_failed": sum(r["status"] in FAILURE_STATUSES for r in records),
           "n_labels_only": sum(r["status"] == "labels_only" for r in records)}
    for field, (key, metric, part) in mlflow_fields().items():  # every metric aggregates by its mean
        values = [float(r[field]) for r in ok if isinstance(r.get(field), (int, float)) and r[field] == r[field]]
        if values:
            out[key] = mlflow_value(metric, part, sum(values) / len(values))
    return out


#: The config groups and keys whose values decide a run's numbers: its params.
PARAM_KEYS = ("dataset", "segmenter", "matching", "experiment", "seed")


def run_params(cfg: DictConfig, partial: bool = False) -> dict:
    """The flattened config a child run records: what decides its numbers. ``partial``: leave
    out a key that does not resolve (a sweep's config, before its jobs fill it in) rather than raise."""
    keep = {}
    for key in PARAM_KEYS:
        if key not in cfg:
            continue
        try:
            keep[key] = OmegaConf.to_container(cfg[key], resolve=True) if OmegaConf.is_config(cfg[key]) else cfg[key]
        except Exception:
            if not partial:
                raise
    if isinstance(keep.get("experiment"), dict):
        keep["experiment"].pop("variants", None)
    # The old name of a renamed key holds a placeholder: its value is under the new name.
    return {k: v for k, v in flatten(keep).items() if not (isinstance(v, str) and v == RENAMED)}


#: Where a param that names this machine's files is logged instead (a tag: provenance, not a
#: setting to compare runs by): ``path.<key>``.
PATH_TAG_PREFIX = "path."


def split_machine_params(params: dict) -> tuple[dict, dict]:
    """``(params, tags)``: the params that decide a run's numbers, and as ``path.<key>`` tags those
    that name files of this machine (an absolute path: the data mirror, a download or cache
    folder), which differ between machines for the same setting and would crowd the compare
    view's axes."""
    keep, tags = {}, {}
    for key, value in params.items():
        if is_machine_path(value):
            tags[PATH_TAG_PREFIX + key] = value
        else:
            keep[key] = value
    return keep, tags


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
                          description=experiment_description(cfg), experiment_tags=shared_views())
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
        params, path_tags = split_machine_params(run_params(cfg))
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
                "overrides": " ".join(rec.get("overrides", [])), **unverified_tag(rec), **path_tags,
            })
            try:
                # One curve per rule and reading; the headline's chance level beside its curve.
                self.tracker.log(run_id, params={**params, **setting_params(rec)}, series=curve_series(rec),
                                 metrics=record_metrics(rec))
                ep_dir = episode_dir(result.report_dir, rec)
                self.tracker.log_artifact(run_id, ep_dir, "episode")
            finally:
                self.tracker.end_run(run_id, status, end_time=rec.get("finished_at"))
        if self.owns_parent:
            self._log_parent(result, cfg, params, path_tags)

    def _log_parent(self, result, cfg: DictConfig, params: dict, path_tags: dict) -> None:
        t = self.tracker
        head = headline_metrics(result.records)
        t.log(self.parent_id, params=params, metrics={"wall_time_s": round(result.wall_time_s, 2), **head},
              series=mean_curves(result.records),
              tags={**{f"version.{k}": v for k, v in package_versions().items()},
                    NOTE_TAG: run_note(result, cfg, head),
                    "data_checksums": " ".join(sorted({f"{r['episode']}={r.get('data_checksum', '-')}"
                                                       for r in result.records})),
                    **unverified_tag(*result.records), **path_tags})
        if result.report_dir and result.report_dir.exists():
            for path in sorted(result.report_dir.iterdir()):
                if not path.name.startswith("."):  # not Hydra's .hydra/ (its config is in config.yaml)
                    t.log_artifact(self.parent_id, path, "report" if path.is_file() else f"report/{path.name}")

    def close(self, result, status: str) -> None:
        """End the parent run (when this run owns it) with MLflow's ``status``: FINISHED, FAILED or KILLED."""
        if self.tracker and self.owns_parent:
            try:
                self.tracker.log(self.parent_id, metrics={"wall_time_s": round(result.wall_time_s, 2)})
            finally:
                self.tracker.end_run(self.parent_id, status)


#: The address ``mlflow ui`` serves on by default (its ``--port`` 5000 on 127.0.0.1).
MLFLOW_UI_DEFAULT = "http://127.0.0.1:5000"
#: The shared view of the runs table with the headline in view (``?viewStateShareKey=``).
VIEW_RUNS = "tumbench"
#: The same, grouped by segmenter, each group's row the mean of its runs: the leaderboard.
VIEW_BY_SEGMENTER = "tumbench-by-segmenter"
#: The tolerance curves in the chart view (``&compareRunsMode=CHART``): ours and chance in one section.
VIEW_CURVES = "tumbench-curves"
#: The runs table's columns in the shared views: ours, chance and lift of the headline, the
#: other controlled scores, then what each run is.
VIEW_METRICS = ("similarity", "similarity/chance.mean", "similarity/lift", "similarity/p_value",
                "boundary_f1", "covering", "n_segments", "n_reference")
VIEW_TAGS = ("dataset", "episode", "segmenter", "status")
#: The query that opens MLflow 3's experiment pages on training runs: without it the UI opens
#: on its GenAI pages (a browser-wide switch, kept in local storage, that defaults to GenAI and
#: overrides the experiment's ``mlflow.experimentKind``).
ML_WORKFLOW = "workflowType=machine_learning"


def shared_views() -> dict[str, str]:
    """Experiment tags ``mlflow.sharedViewState.<key>`` of MLflow 3's shared views, opened by
    ``#/experiments/<id>/runs?viewStateShareKey=<key>``: the headline columns (in percent, see
    :func:`evaluation.metrics.registry.mlflow_value`), every run shown in the charts (MLflow
    shows the first 10 by default), newest first; and the same grouped by segmenter."""
    import json

    columns = [f"metrics.`{k}`" for k in VIEW_METRICS] + [f"tags.`{t}`" for t in VIEW_TAGS]
    runs = {"selectedColumns": columns, "columnOrder": columns, "runsHiddenMode": "SHOW_ALL",
            "orderByKey": "attributes.start_time", "orderByAsc": False}
    # In the chart view (compareRunsMode=CHART) a group is one mean curve with a band.
    grouped = {**runs, "orderByKey": "metrics.`similarity`", "chartsSearchFilter": CURVE_PREFIX, "groupBy": {
        "aggregateFunction": "average", "groupByKeys": [{"mode": "tag", "groupByData": "segmenter"}]}}
    curves = {**runs, "chartsSearchFilter": CURVE_PREFIX}
    # The envelope of MLflow's saved views ({name, createdAt, updatedAt, state}) also lists them
    # by name under the runs table's Views menu; createdAt is fixed so that the tag, compared
    # before it is set, is written once per experiment.
    return {f"mlflow.sharedViewState.{key}": json.dumps(
        {"name": name, "createdAt": VIEWS_DEFINED_MS, "updatedAt": VIEWS_DEFINED_MS,
         "state": json.dumps(view, sort_keys=True)}, sort_keys=True)
        for key, name, view in ((VIEW_RUNS, "tumbench: headline", runs),
                                (VIEW_BY_SEGMENTER, "tumbench: by segmenter", grouped),
                                (VIEW_CURVES, "tumbench: tolerance curves", curves))}


#: When the shared views were last defined (ms since the epoch, 2026-12-18).
VIEWS_DEFINED_MS = 1797552000000


def ui_base(uri: str) -> tuple[str, str | None]:
    """``(address of the UI, the command that serves it or None)`` for tracking ``uri``: a
    server's own address, or ``mlflow ui`` on an SQLite store at its default address."""
    if uri.startswith(("http://", "https://")):
        return uri.rstrip("/"), None
    return MLFLOW_UI_DEFAULT, f"mlflow ui --backend-store-uri {uri}"


def ui_links(uri: str, experiment_id: str | None, run_id: str | None) -> list[str]:
    """The lines a run's summary ends with: where its runs are and how to open them in a browser,
    on the runs table (model-training mode, the headline columns) and on this run's page; only
    the first without ``experiment_id`` (a sweep's job: the sweep's summary gives the links)."""
    base, serve = ui_base(uri)
    lines = [f"mlflow:  {uri}  (parent run {run_id})"]
    if experiment_id:
        if serve:
            lines.append(f"  browse: {serve}   then open")
        exp = f"{base}/#/experiments/{experiment_id}"
        lines += [f"  runs:   {exp}/runs?{ML_WORKFLOW}&viewStateShareKey={VIEW_RUNS}",
                  f"  by segmenter: {exp}/runs?{ML_WORKFLOW}&viewStateShareKey={VIEW_BY_SEGMENTER}",
                  f"  curves: {exp}/runs?{ML_WORKFLOW}&viewStateShareKey={VIEW_CURVES}&compareRunsMode=CHART"]
        if run_id:
            lines.append(f"  this run: {exp}/runs/{run_id}?{ML_WORKFLOW}")
    return lines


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
            "(its description holds one row per episode; its metrics are the means of its children's, under the "
            "same keys); one child run per episode and setting (metrics, the tolerance curves under curve/ with "
            "step = tolerance in frames, the episode's figures under Artifacts > episode). Fractions (similarity, "
            "F1, covering) are in percent; a metric's chance level, lift and p-value are <metric>/chance.mean, "
            "<metric>/lift, <metric>/p_value. The runs table's Views menu: \"tumbench: headline\" shows them as columns, "
            "\"tumbench: by segmenter\" groups the runs by segmenter.")


def run_note(result, cfg: DictConfig, head: dict) -> str:
    """A parent run's description (Markdown, shown on its page): the headline (``head``, from
    :func:`headline_metrics`) and one row per episode of the similarity beside the paper's and
    chance (:func:`episode_table`)."""
    lines = [f"**{cfg.experiment.name}**: {head['n_success']} of {head['n_episodes']} episode(s) segmented, "
             f"{head['n_failed']} failed, {head['n_labels_only']} labels only."]
    if "similarity" in head:
        lines[0] += f" Mean similarity {head['similarity']:.2f}%."
    lines += ["", *episode_table(result.records, float(cfg.matching.tolerance))]
    lines += ["", "The full report is under Artifacts > report (index.html)."]
    return "\n".join(lines)[:NOTE_MAX]


#: MLflow's longest tag value (a run's description is its ``mlflow.note.content`` tag).
NOTE_MAX = 8000


def _pct(value) -> str:
    return "" if not isinstance(value, (int, float)) or value != value else f"{100 * value:.2f}"


def episode_table(records: list[dict], tolerance: float) -> list[str]:
    """One row per episode (a Markdown table narrow enough for MLflow's description panel):
    status, D' and K, similar / counted, similarity beside the paper's Fig. 13 value and the
    random-split chance level, lift and p-value."""
    from evaluation.tables import PAPER_DATASET, load_paper_fig13, paper_similarity_percent

    paper = load_paper_fig13()
    lines = [f"Similarity (%) at tolerance {tolerance:g} frames beside chance (random splits, same count):", "",
             "| episode | segmenter | status | D' | K | similar | similarity | paper | chance | lift | p |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in records:
        theirs = paper_similarity_percent(paper, r.get("dataset") if r.get("dataset") == PAPER_DATASET else None,
                                          r.get("episode"))
        similar = f"{r['n_similar']}/{r['n_reference']}" if "n_similar" in r and "n_reference" in r else ""
        lines.append("| " + " | ".join(str(x) for x in (
            f"{r.get('dataset')}/{r.get('episode')}", r.get("segmenter", ""), r.get("status", ""),
            r.get("n_dims", ""), r.get("n_components", ""), similar, _pct(r.get("similarity")),
            "" if theirs is None else f"{theirs:.2f}", _pct(r.get("random_similarity_mean")),
            _pct(r.get("similarity_lift")),
            "" if r.get("similarity_p_value") is None else f"{r['similarity_p_value']:.3g}")) + " |")
    return lines


_IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")
_LOCAL_LINK = re.compile(r"\[([^\]]*)\]\((?![a-z]+://)([^)\s]+)\)")


def note_markdown(text: str) -> str:
    """Markdown of a report for an MLflow description: its figures and relative links, which the
    description cannot show or follow, become text pointing at the report artifact."""
    text = _IMAGE.sub(lambda m: f"*(figure: {m.group(1)}; in Artifacts > report/index.html)*", text)
    return _LOCAL_LINK.sub(lambda m: m.group(1), text)


def sweep_note(index_md: str) -> str:
    """A sweep parent run's description: its aggregate report (the leaderboard or the ablation
    table), made fit for the description panel by :func:`note_markdown`, cut at a line within
    MLflow's limit."""
    tail = "\n\n(cut here: the full report is under Artifacts > report/index.html)"
    text = note_markdown(index_md).strip() + "\n\nThe full report, with its figures: Artifacts > report/index.html."
    if len(text) <= NOTE_MAX:
        return text
    return text[:text.rfind("\n", 0, NOTE_MAX - len(tail))] + tail


#: The metrics a sweep parent logs per segmenter (``<segmenter>/<key>``): its mean over its
#: successful episodes, as the leaderboard.
SWEEP_METRICS = ("similarity", "similarity_lift", "boundary_f1", "covering")


def sweep_metrics(frame) -> dict[str, float]:
    """Per-segmenter means of :data:`SWEEP_METRICS` over the successful records of a sweep
    (``frame``: its sweep_results.csv), under ``by_segmenter/<segmenter>/<key>`` in the units of
    the child runs; and the number of jobs' records."""
    if frame is None:  # an aggregate kind that writes no sweep_results.csv
        return {}
    fields = mlflow_fields()
    out = {"n_records": float(len(frame))}
    if "segmenter" not in frame or "status" not in frame:
        return out
    ok = frame[frame["status"] == "success"]
    for segmenter, rows in ok.groupby("segmenter"):
        for name in SWEEP_METRICS:
            if name in rows and rows[name].notna().any():
                key, metric, part = fields[name]
                out[f"by_segmenter/{segmenter}/{key}"] = mlflow_value(metric, part, rows[name].mean())
    return out
