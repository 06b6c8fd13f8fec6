"""After a sweep: gather every job's records into one table, figure and index.md.

Kinds, chosen by ``experiment.aggregate.kind`` (``study``: the reproduction study, in
:mod:`pipeline.stages.study`):

``ablation``
    Metrics against the swept setting (the job's ``experiment.variant``, or its overrides), one
    line per episode.
``tssb``
    The Time Series Segmentation Benchmark's published table beside ours (:mod:`pipeline.stages.tssb_report`).
``tuning``
    Default, held-out and oracle settings of every segmenter, ranks and the held-out gain
    (:mod:`pipeline.stages.tuning_report`).
``leaderboard``
    Per dataset and segmenter: mean similarity at the configured tolerance beside its chance
    level (the uniform control, the random control's mean, the lift = similarity - random mean,
    and ``p_below_0.05``: on how many episodes the random control's p-value is below 0.05),
    boundary F1 and its lift, covering and its lift, segments predicted vs reference, runtime,
    each averaged over the episodes where the segmenter succeeded (``failed`` counts the others),
    and the mean rank across all episodes (rank 1 = highest similarity on that episode; ties
    share the mean rank; a failed or timed-out run ranks last on its episode).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from evaluation.metrics.registry import METRICS, is_count, leaderboard_columns
from evaluation.tables import markdown_table
from pipeline.atomic import atomic_write_text
from pipeline.stages.figures import plot_metric_vs_setting, save_figure
from pipeline.records import job_records_paths, read_records, results_frame

def sweep_dirs(sweep_dir: Path) -> tuple[Path, Path]:
    """(aggregate folder, folder of the jobs' reports) of one sweep: the sweep's own folder
    (``multirun/<experiment>/<sweep id>/``) and its ``runs/`` (one ``runs/<job number>/`` per job,
    Hydra's ``hydra.sweep.subdir``)."""
    sweep_dir = Path(sweep_dir)
    return sweep_dir, sweep_dir / "runs"


def load_sweep_records(jobs_dir: Path) -> pd.DataFrame:
    rows = []
    for path in job_records_paths(jobs_dir):
        rows += [{**rec, "job": path.parent.name} for rec in read_records(path)]
    if not rows:
        return pd.DataFrame()
    frame = results_frame(rows)
    frame["job"] = [r["job"] for r in rows]
    # A job's setting: its variant, else the overrides that tell it from the other jobs.
    overrides = [[o for o in r.get("overrides", []) if not o.startswith("hydra")] for r in rows]
    common = set.intersection(*(set(o) for o in overrides)) if overrides else set()
    frame["setting"] = [r.get("variant") or " ".join(o for o in ov if o not in common) or "default"
                        for r, ov in zip(rows, overrides)]
    if any("setting_id" in r for r in rows):  # experiment=tuning: several settings per job, each named
        frame["setting"] = [r.get("setting_id", s) for r, s in zip(rows, frame["setting"])]
        frame["setting_id"] = [r.get("setting_id") for r in rows]
        frame["setting_order"] = [r.get("setting_order") for r in rows]
    return frame


def leaderboard(frame: pd.DataFrame) -> pd.DataFrame:
    """Mean metrics and mean rank per (dataset, segmenter); see the module docstring.
    Episodes without motion (``labels_only``) have nothing to rank and are left out."""
    f = frame[frame["status"] != "labels_only"].copy()
    columns = leaderboard_columns()
    for col in [*columns, "similarity_p_value"]:  # records of older runs lack the controls
        f[col] = pd.to_numeric(f[col], errors="coerce") if col in f else np.nan
    f["similarity_for_rank"] = f["similarity"].where(f["status"] == "success", -np.inf)
    f["rank"] = f.groupby(["dataset", "episode"])["similarity_for_rank"].rank(ascending=False, method="average")
    f["failed"] = (f["status"].isin(["failed", "timeout"])).astype(int)
    f["p_below_0.05"] = (f["similarity_p_value"] < 0.05).astype(int)
    agg = {k: "mean" for k in columns}  # every metric aggregates by its mean (the registry's rule)
    agg.update({"rank": "mean", "episode": "count", "failed": "sum", "p_below_0.05": "sum"})
    # An oracle baseline read the reference segmentation: it is a yardstick, not a competitor.
    f["oracle"] = f["oracle"].fillna(False).astype(bool) if "oracle" in f else False
    agg["oracle"] = "max"
    board = (f.groupby(["dataset", "segmenter"], sort=False).agg(agg)
             .rename(columns={"episode": "episodes", "rank": "mean_rank"}).reset_index())
    return board.sort_values(["dataset", "mean_rank", "segmenter"]).reset_index(drop=True)


#: Columns of the aggregate's own that count (besides the registry's counts).
COUNT_COLUMNS = ("episodes", "failed", "p_below_0.05")


def _cell(column: str, v, floatfmt: str) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return ""
    if isinstance(v, float):
        # Counts come out of pandas as floats where a column has blanks; print them as counts.
        if v.is_integer() and (is_count(column) or column in COUNT_COLUMNS):
            return str(int(v))
        return format(v, floatfmt)
    return str(v)  # markdown_table keeps it on one line, its | escaped


def _markdown(df: pd.DataFrame, floatfmt: str = ".3f") -> str:
    cols = list(df.columns)
    return "\n".join(markdown_table(cols, ([_cell(c, r[c], floatfmt) for c in cols] for _, r in df.iterrows())))


def ablation_columns() -> list[str]:
    """The ablation table's columns: the setting, the segmenter's own summary (D', K, segments),
    the reference and similar counts, every leaderboard metric, the p-value and whether cached."""
    own = [m.name for m in METRICS.values() if m.results and m.source == "segmenter"]
    head = ["setting", "episode", *own, "n_reference", "n_similar"]
    return [*head, *(c for c in leaderboard_columns() if c not in head), "similarity_p_value", "cached"]


def plot_ranks(board: pd.DataFrame, path: Path, dpi: int = 120) -> Path:
    """Per dataset: the mean rank of every segmenter, and beside it its mean similarity against
    the mean similarity of its random control (same number of segments), so a rank won at chance
    level shows as such. Oracle baselines (they read the reference segmentation) are hatched and
    labelled "(oracle)"."""
    from pipeline.plotting import plt

    datasets = list(dict.fromkeys(board["dataset"]))
    fig, axes = plt.subplots(len(datasets), 2, figsize=(14, 4.5 * len(datasets)), squeeze=False,
                             layout="constrained")
    for (ax, ax_sim), ds in zip(axes, datasets):
        sub = board[board["dataset"] == ds].sort_values("mean_rank")
        oracle = sub["oracle"].astype(bool).to_numpy() if "oracle" in sub else np.zeros(len(sub), bool)
        names = [f"{s} (oracle)" if o else str(s) for s, o in zip(sub["segmenter"], oracle)]
        hatch = ["//" if o else "" for o in oracle]
        ax.barh(names, sub["mean_rank"], color="tab:blue", hatch=hatch, edgecolor="white")
        ax.invert_yaxis()
        ax.set_xlabel("mean rank across episodes (1 = best similarity)")
        n = int(sub["episodes"].max())
        ax.set_title(f"{ds} ({n} episode{'s' if n != 1 else ''})")
        ax.grid(axis="x", alpha=0.3)
        y = np.arange(len(sub))
        ax_sim.barh(y - 0.2, 100 * sub["similarity"].to_numpy(dtype=float), height=0.4, color="tab:blue",
                    hatch=hatch, edgecolor="white", label="similarity (mean over episodes)")
        ax_sim.barh(y + 0.2, 100 * sub["random_similarity_mean"].to_numpy(dtype=float), height=0.4, color="0.6",
                    label="chance: random splits with the same number of segments")
        ax_sim.set_yticks(y, names)
        ax_sim.invert_yaxis()
        ax_sim.set_xlabel("similarity (% of reference segments matched)")
        ax_sim.set_title(f"{ds}: similarity beside chance")
        ax_sim.grid(axis="x", alpha=0.3)
        from matplotlib.patches import Patch  # explicit swatches: a hatched first bar must not set the key's

        keys = [Patch(facecolor="tab:blue", label="similarity (mean over episodes)"),
                Patch(facecolor="0.6", label="chance: random splits with the same number of segments")]
        if oracle.any():
            keys.append(Patch(facecolor="tab:blue", hatch="//", edgecolor="white",
                              label="oracle: reads the reference segmentation"))
        ax_sim.legend(handles=keys, loc="lower right", fontsize="small")
    fig.suptitle("Segmenters ranked by similarity at the configured tolerance")
    return save_figure(fig, path, dpi)


def aggregate_sweep(sweep_dir: Path, sweep_id: str, config: DictConfig, *, wall_time_s: float = 0.0) -> Path | None:
    """Aggregate the job records of one sweep (folders: :func:`sweep_dirs`) with the experiment's
    kind (:func:`aggregate_kind`). Returns the folder written, or None without records."""
    root, jobs_dir = sweep_dirs(sweep_dir)
    return aggregate_kind(config)(root, jobs_dir, config, sweep_id=sweep_id, wall_time_s=wall_time_s)


def _sweep_table(section):
    """An aggregate kind from ``section(root, frame, config) -> lines``: the sweep's records as one
    table (``sweep_results.csv``), a heading, the section, index.md."""

    def aggregate(root: Path, jobs_dir: Path, config: DictConfig, *, sweep_id: str = "",
                  wall_time_s: float = 0.0) -> Path | None:
        frame = load_sweep_records(jobs_dir)
        if frame.empty:
            return None
        runs_link = f"{jobs_dir.relative_to(root)}/"
        root.mkdir(parents=True, exist_ok=True)
        atomic_write_text(root / "sweep_results.csv", frame.to_csv(index=False))
        exp = config.experiment
        lines = [f"# {exp.name} (sweep {sweep_id})", "", str(exp.get("description", "")), "",
                 f"{frame['job'].nunique()} jobs, {len(frame)} records; wall time {wall_time_s:.1f} s. "
                 f"Per-job reports: [{runs_link}]({runs_link}). All records: [sweep_results.csv](sweep_results.csv).", ""]
        lines += section(root, frame, config)
        atomic_write_text(root / "index.md", "\n".join(lines) + "\n")
        return root

    aggregate.__doc__ = section.__doc__
    return aggregate


def _leaderboard_section(root: Path, frame: pd.DataFrame, config: DictConfig) -> list[str]:
    """The leaderboard (:func:`leaderboard`), its figure, and the failures."""
    tol = config.matching.tolerance
    board = leaderboard(frame)
    atomic_write_text(root / "leaderboard.csv", board.to_csv(index=False))
    lines = [f"## Leaderboard (similarity and boundary F1 at tolerance {tol} frames)", "",
             "Means over the episodes where the segmenter succeeded; `failed` counts failures and "
             "timeouts, which rank last on their episode. Chance level: `uniform_similarity` (equal "
             "segments) and `random_similarity_mean` (random splits), each with the segmenter's own "
             "number of segments; `*_lift` = ours - random mean; `p_below_0.05` counts the episodes "
             "where fewer than 5% of random splits score at least as well. `oracle` marks baselines that "
             "read the reference segmentation (a yardstick, not a competitor).", "",
             _markdown(board), "", "CSV: [leaderboard.csv](leaderboard.csv)", ""]
    plot_ranks(board, root / "ranks.png")
    lines += ["![mean rank per segmenter, and similarity beside chance](ranks.png)", ""]
    bad = frame[~frame["status"].isin(["success", "labels_only"])]
    if len(bad):
        lines += ["## Failures and timeouts", "", _markdown(bad[["dataset", "episode", "segmenter", "status", "error"]]), ""]
    return lines


def _ablation_section(root: Path, frame: pd.DataFrame, config: DictConfig) -> list[str]:
    """Metrics against the swept setting (:func:`ablation_columns`), and their figure."""
    exp, tol = config.experiment, config.matching.tolerance
    ok = frame[frame["status"] == "success"]
    table = ok[[c for c in ablation_columns() if c in ok]]
    lines = [f"## Results per setting (tolerance {tol} frames)", "", _markdown(table), ""]
    if len(ok):
        plot_metric_vs_setting(ok, "setting", {"similarity": "similarity (% of reference segments matched)",
                                               "n_segments": "segments predicted"},
                               root / "ablation.png", group="episode", xlabel="setting",
                               title=f"{exp.name}: similarity and segment count per setting",
                               chance={"similarity": "random_similarity_mean"}, percent=("similarity",))
        lines += ["![metrics against setting](ablation.png)", ""]
    return lines


def _study(root: Path, jobs_dir: Path, config: DictConfig, **kw) -> Path | None:
    """The reproduction study (:func:`pipeline.stages.study.aggregate_study`)."""
    from pipeline.stages.study import aggregate_study

    return aggregate_study(root, jobs_dir, config, **kw)


def _tssb_section(root: Path, frame: pd.DataFrame, config: DictConfig) -> list[str]:
    """The TSSB report: the published table beside ours (:func:`pipeline.stages.tssb_report.tssb_section`)."""
    from pipeline.stages.tssb_report import tssb_section

    return tssb_section(root, frame, config)


def _tuning_section(root: Path, frame: pd.DataFrame, config: DictConfig) -> list[str]:
    """Default, held-out and oracle settings (:func:`pipeline.stages.tuning_report.tuning_section`)."""
    from pipeline.stages.tuning_report import tuning_section

    return tuning_section(root, frame, config)


#: The aggregate kinds an experiment can name (``experiment.aggregate.kind``): name -> function
#: ``(root, jobs_dir, config, *, sweep_id, wall_time_s) -> folder written, or None``. A sweep
#: without ``experiment.aggregate`` (``tumbench -m ...``) is an ablation of what it varies.
AGGREGATE_KINDS = {"ablation": _sweep_table(_ablation_section),
                   "leaderboard": _sweep_table(_leaderboard_section),
                   "study": _study,
                   "tssb": _sweep_table(_tssb_section),
                   "tuning": _sweep_table(_tuning_section)}
DEFAULT_KIND = "ablation"


def aggregate_kind(config: DictConfig):
    """The aggregate function of ``experiment.aggregate.kind``: a name of :data:`AGGREGATE_KINDS`,
    or the dotted path of a function of the same signature (``mypackage.aggregates.my_table``).
    Anything else is a :class:`~pipeline.errors.ConfigError` naming the key and the known kinds."""
    from pipeline.errors import ConfigError

    kind = str((config.experiment.get("aggregate") or {}).get("kind") or DEFAULT_KIND)
    if kind in AGGREGATE_KINDS:
        return AGGREGATE_KINDS[kind]
    if "." in kind:
        import importlib

        module, _, name = kind.rpartition(".")
        try:
            fn = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as exc:
            raise ConfigError("experiment.aggregate.kind", f"{kind!r} cannot be imported ({exc}); known kinds: "
                              f"{', '.join(AGGREGATE_KINDS)}, or the dotted path of a function") from None
        if callable(fn):
            return fn
    raise ConfigError("experiment.aggregate.kind", f"got {kind!r}; known kinds: {', '.join(AGGREGATE_KINDS)}, "
                      "or the dotted path of a function (root, jobs_dir, config, *, sweep_id, wall_time_s)")
