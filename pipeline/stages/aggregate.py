"""After a sweep: gather every job's records into one table, figure and index.md.

Kinds, chosen by ``experiment.aggregate.kind`` (``study``: the reproduction study, in
:mod:`pipeline.stages.study`):

``ablation``
    Metrics against the swept setting (the job's ``experiment.variant``, or its overrides), one
    line per episode; the figure has a column per factor (:func:`ablation_factors`).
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
    share the mean rank; a failed or timed-out run ranks last on its episode). leaderboard.csv
    holds every column, index.md eight of them in percent (:func:`leaderboard_markdown`).

Every kind but ``study`` heads its index.md with the experiment's description (what it measures)
and what ran (:func:`ran_description`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from evaluation.metrics.registry import METRICS, is_count, leaderboard_columns
from evaluation.tables import markdown_table
from pipeline.atomic import atomic_write_text
from pipeline.mlflow_client import finite_float
from pipeline.stages.figures import plot_ablation, save_figure
from pipeline.records import flag_column, job_records_paths, read_records, results_frame

log = logging.getLogger("tumbench")

def sweep_dirs(sweep_dir: Path) -> tuple[Path, Path]:
    """(aggregate folder, folder of the jobs' reports) of one sweep: the sweep's own folder
    (``multirun/<experiment>/<sweep id>/``) and its ``runs/`` (one ``runs/<job number>/`` per job,
    Hydra's ``hydra.sweep.subdir``)."""
    sweep_dir = Path(sweep_dir)
    return sweep_dir, sweep_dir / "runs"


def sweep_job_paths(jobs_dir: Path, sweep_id: str = "") -> list[Path]:
    """The ``records.jsonl`` of the jobs this sweep ran (its ``run.json`` names ``sweep_id``): a
    job folder copied in from another sweep is left out, with a warning. Without ``sweep_id``, or
    when no job recorded one (a launcher whose workers do not see the sweep's environment), every
    job folder's."""
    from pipeline.run_folder import read_status

    paths = job_records_paths(jobs_dir)
    if not sweep_id:
        return paths
    ids = {p: (read_status(p.parent) or {}).get("sweep_id") for p in paths}
    if not any(ids.values()):
        return paths
    foreign = [p.parent.name for p, i in ids.items() if i != sweep_id]
    if foreign:
        log.warning("sweep %s: job folder(s) %s under %s were not made by this sweep (their run.json names another "
                    "sweep or none): left out of its aggregate", sweep_id, ", ".join(foreign), jobs_dir)
    return [p for p, i in ids.items() if i == sweep_id]


def load_sweep_records(jobs_dir: Path, sweep_id: str = "") -> pd.DataFrame:
    rows = []
    for path in sweep_job_paths(jobs_dir, sweep_id):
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
    f["oracle"] = flag_column(f, "oracle")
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


def ran_description(frame: pd.DataFrame) -> str:
    """What a sweep's records say ran: the segmenters, and per dataset its episodes with motion
    (named when three or fewer, else counted), in the order the jobs ran them; then the
    episodes without motion. Generated, so a reduced sweep does not read as the full one."""
    ran = frame[frame["status"] != "labels_only"]
    segmenters = list(dict.fromkeys(ran["segmenter"].astype(str)))
    parts = []
    for ds in dict.fromkeys(ran["dataset"].astype(str)):
        episodes = list(dict.fromkeys(ran.loc[ran["dataset"].astype(str) == ds, "episode"].astype(str)))
        parts.append(f"{ds} {', '.join(episodes)}" if len(episodes) <= 3 else f"{ds} ({len(episodes)} episodes)")
    if not parts:
        text = "No episode with motion ran"
    else:
        shown = ", ".join(segmenters)
        listed = parts[0] if len(parts) == 1 else f"{', '.join(parts[:-1])} and {parts[-1]}"
        text = f"{len(segmenters)} segmenter{'s' if len(segmenters) != 1 else ''} ({shown}) on {listed}"
    skipped = frame[frame["status"] == "labels_only"][["dataset", "episode"]].drop_duplicates()
    if len(skipped):
        text += f"; {len(skipped)} episode{'s' if len(skipped) != 1 else ''} without motion (labels only) left out"
    return text + "."


#: The leaderboard's Markdown columns (the full set is leaderboard.csv's).
LEADERBOARD_HEADER = ("segmenter", "similarity %", "chance (random mean) %", "lift (points)", "p < 0.05",
                      "boundary F1", "segments (reference)", "mean rank")


def _percent(v, signed: bool = False) -> str:
    return "" if v is None or pd.isna(v) else f"{100 * float(v):{'+' if signed else ''}.2f}"


def _count(v) -> str:
    """A count, or a mean of counts: whole numbers as such, others to one decimal."""
    return "" if pd.isna(v) else (str(int(v)) if float(v).is_integer() else f"{float(v):.1f}")


def _leaderboard_row(r) -> list[str]:
    failed = int(r.get("failed") or 0)
    name = f"{r['segmenter']}" + (f" ({failed} failed)" if failed else "")
    p = r.get("p_below_0.05")
    return [name, _percent(r["similarity"]), _percent(r["random_similarity_mean"]),
            _percent(r["similarity_lift"], signed=True),
            "" if pd.isna(p) else f"{int(p)} of {int(r['episodes'])}",
            "" if pd.isna(r["boundary_f1"]) else f"{float(r['boundary_f1']):.3f}",
            "" if pd.isna(r["n_segments"]) else f"{_count(r['n_segments'])} ({_count(r['n_reference'])})",
            f"{float(r['mean_rank']):.2f}"]


def leaderboard_markdown(board: pd.DataFrame) -> list[str]:
    """The leaderboard as Markdown, one table per dataset: similarity, its chance level and the
    lift in percent and points as in every other report, in :data:`LEADERBOARD_HEADER`'s eight
    columns, the methods ranked, then the oracle baselines (they read the reference
    segmentation) in a block of their own. The full set of columns stays in leaderboard.csv."""
    lines = []
    for ds in dict.fromkeys(board["dataset"]):
        sub = board[board["dataset"] == ds]
        oracle = flag_column(sub, "oracle")
        n = int(sub["episodes"].max())
        lines += [f"### {ds} ({n} episode{'s' if n != 1 else ''})", ""]
        methods, baselines = sub[~oracle], sub[oracle]
        if len(methods):
            lines += [*markdown_table(LEADERBOARD_HEADER, (_leaderboard_row(r) for _, r in methods.iterrows())), ""]
        if len(baselines):
            lines += ["Oracle baselines (they read the reference segmentation, e.g. its number of segments: "
                      "yardsticks, not competitors; their ranks count among all):", "",
                      *markdown_table(LEADERBOARD_HEADER, (_leaderboard_row(r) for _, r in baselines.iterrows())), ""]
    return lines


def ablation_columns() -> list[str]:
    """The ablation table's columns: the setting, the segmenter's own summary (D', K, segments),
    the reference and similar counts, every leaderboard metric, the p-value and whether cached."""
    own = [m.name for m in METRICS.values() if m.results and m.source == "segmenter"]
    head = ["setting", "episode", *own, "n_reference", "n_similar"]
    return [*head, *(c for c in leaderboard_columns() if c not in head), "similarity_p_value", "cached"]


def plot_ranks(board: pd.DataFrame, path: Path, dpi: int = 120) -> Path:
    """Per dataset: every segmenter in the order of its mean rank (best at the top, the rank
    written beside its name), its lift over chance as a bar (a longer bar to the right is
    better; below chance it points left), and beside it its mean similarity against the mean
    similarity of its random control (same number of segments), so a rank won at chance level
    shows as such. Oracle baselines (they read the reference segmentation) are hatched and
    labelled "(oracle)"."""
    from pipeline.plotting import plt

    datasets = list(dict.fromkeys(board["dataset"]))
    fig, axes = plt.subplots(len(datasets), 2, figsize=(14, 4.5 * len(datasets)), squeeze=False,
                             layout="constrained")
    for (ax, ax_sim), ds in zip(axes, datasets):
        sub = board[board["dataset"] == ds].sort_values("mean_rank")
        oracle = flag_column(sub, "oracle").to_numpy()
        names = [f"{s} (oracle)" if o else str(s) for s, o in zip(sub["segmenter"], oracle)]
        hatch = ["//" if o else "" for o in oracle]
        y = np.arange(len(sub))
        ax.barh(y, 100 * sub["similarity_lift"].to_numpy(dtype=float), color="tab:blue", hatch=hatch,
                edgecolor="white")
        ax.axvline(0, color="k", linewidth=0.8)
        ax.set_yticks(y, [f"{name}  (rank {rank:.1f})" for name, rank in zip(names, sub["mean_rank"])])
        ax.invert_yaxis()
        ax.set_xlabel("lift over chance (points of similarity; longer to the right = better)")
        n = int(sub["episodes"].max())
        ax.set_title(f"{ds} ({n} episode{'s' if n != 1 else ''}), in order of mean rank (1 = best)")
        ax.grid(axis="x", alpha=0.3)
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
    fig.suptitle("Segmenters ranked by similarity at the configured tolerance: lift over chance, and similarity beside chance")
    return save_figure(fig, path, dpi)


def aggregate_sweep(sweep_dir: Path, sweep_id: str, config: DictConfig, *, wall_time_s: float = 0.0) -> Path | None:
    """Aggregate the job records of one sweep (folders: :func:`sweep_dirs`) with the experiment's
    kind (:func:`aggregate_kind`). Returns the folder written, or None without records."""
    root, jobs_dir = sweep_dirs(sweep_dir)
    return aggregate_kind(config)(root, jobs_dir, config, sweep_id=sweep_id, wall_time_s=wall_time_s)


def _sweep_table(section):
    """An aggregate kind from ``section(root, frame, config) -> lines``: the sweep's records as one
    table (``sweep_results.csv``), a heading, the experiment's description (what it measures) and
    what ran (:func:`ran_description`, from the records: a reduced sweep says so), the section,
    index.md."""

    def aggregate(root: Path, jobs_dir: Path, config: DictConfig, *, sweep_id: str = "",
                  wall_time_s: float = 0.0) -> Path | None:
        frame = load_sweep_records(jobs_dir, sweep_id)
        if frame.empty:
            return None
        runs_link = f"{jobs_dir.relative_to(root)}/"
        root.mkdir(parents=True, exist_ok=True)
        atomic_write_text(root / "sweep_results.csv", frame.to_csv(index=False))
        exp = config.experiment
        lines = [f"# {exp.name} (sweep {sweep_id})", "", str(exp.get("description", "")), "",
                 f"What ran: {ran_description(frame)}", "",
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
             "Means over the episodes where the segmenter succeeded (a segmenter's failures and timeouts "
             "are counted beside its name and rank last on their episode). Chance: random splits with the "
             "segmenter's own number of segments; lift = similarity - chance; `p < 0.05`: on how many "
             "episodes fewer than 5% of random splits score at least as well. Mean rank: 1 = the highest "
             "similarity on every episode. Every column, the uniform control and covering too: "
             "[leaderboard.csv](leaderboard.csv).", "",
             *leaderboard_markdown(board)]
    plot_ranks(board, root / "ranks.png")
    lines += ["![lift over chance per segmenter in rank order, and similarity beside chance](ranks.png)", ""]
    bad = frame[~frame["status"].isin(["success", "labels_only"])]
    if len(bad):
        lines += ["## Failures and timeouts", "", _markdown(bad[["dataset", "episode", "segmenter", "status", "error"]]), ""]
    return lines


def _scalars(value, key: str) -> dict[str, object]:
    """A variant's value as scalars by name: ``[0.8, 1.0]`` under ``k`` -> ``{k[0]: 0.8, k[1]: 1.0}``."""
    if isinstance(value, (list, tuple)):
        return {f"{key}[{i}]": v for i, v in enumerate(value)}
    return {key: value}


def _what_varies(key: str, lists: dict[str, int]) -> str:
    """A readable name of the scalar ``key`` (``k[0]``) of a variant: the lower or upper bound of a
    two-element value (a range), the value itself for a one-element list."""
    name, _, index = key.partition("[")
    if not index or lists.get(name) not in (1, 2):
        return key
    if lists[name] == 1:
        return name
    return f"{'lower' if index.startswith('0') else 'upper'} bound of {name}"


def ablation_factors(settings, variants=None) -> list[tuple[str, str, list[tuple[str, float | None]]]]:
    """The factors of an ablation's ``settings`` (in the order they ran), for its figure: a list of
    ``(title, x label, [(setting, x), ...])``.

    A factor is the settings that share a name up to their last ``_`` (``lower_0.80``,
    ``lower_0.90``: ``lower``), or, for a setting made of overrides (``segmenter.n_dims=4``), the
    keys they set. Where the variants (``experiment.variants``: name -> {dotted key: value}) are
    known and one number varies within a factor, it is the factor's x axis, named after the key
    (``segmenter.ratio_range[0]``: its lower bound); else the part of the name after the factor's
    when it is a number; else None (the settings are placed in order). Settings that share their
    factor with no other setting are one factor, ``other settings``."""
    variants = variants or {}
    groups: dict[str, list[tuple[str, str]]] = {}
    for setting in dict.fromkeys(str(s) for s in settings):
        if "=" in setting:
            pairs = [o.split("=", 1) for o in setting.split()]
            factor, level = " ".join(k for k, _ in pairs), " ".join(v for _, v in pairs)
        else:
            factor, _, level = setting.rpartition("_")
            factor = factor or setting
        groups.setdefault(factor, []).append((setting, level))
    factors, others = [], []
    for factor, members in groups.items():
        if len(members) == 1:
            others.append((members[0][0], None))
            continue
        xlabel, xs = factor, [finite_float(level) for _, level in members]
        known = [variants.get(setting) for setting, _ in members]
        if all(isinstance(v, Mapping) and v for v in known):
            scalars = [{k: x for key, value in v.items() for k, x in _scalars(value, str(key)).items()} for v in known]
            lists = {str(key): len(value) for v in known for key, value in v.items() if isinstance(value, (list, tuple))}
            keys = list(dict.fromkeys(k for sc in scalars for k in sc))
            varying = [k for k in keys if len({repr(sc.get(k)) for sc in scalars}) > 1]
            if len(varying) == 1 and all(finite_float(sc.get(varying[0])) is not None for sc in scalars):
                xlabel = _what_varies(varying[0], lists)
                xs = [finite_float(sc[varying[0]]) for sc in scalars]
        if any(x is None for x in xs):
            xs = [None] * len(members)
        title = f"{xlabel}\n({factor}_* settings)" if "=" not in members[0][0] else xlabel
        factors.append((title, xlabel, [(setting, x) for (setting, _), x in zip(members, xs)]))
    if others:
        factors.append(("other settings", "setting", others))
    return factors


def _ablation_section(root: Path, frame: pd.DataFrame, config: DictConfig) -> list[str]:
    """Metrics against the swept setting (:func:`ablation_columns`), and their figure."""
    exp, tol = config.experiment, config.matching.tolerance
    ok = frame[frame["status"] == "success"]
    table = ok[[c for c in ablation_columns() if c in ok]]
    lines = [f"## Results per setting (tolerance {tol} frames)", "", _markdown(table), ""]
    if len(ok):
        variants = OmegaConf.to_container(exp.variants, resolve=True) if exp.get("variants") else {}
        plot_ablation(ok, ablation_factors(ok["setting"], variants), root / "ablation.png",
                      title=f"{exp.name}: similarity, lift over chance and segment count per setting, one column per factor")
        lines += ["![similarity, lift and segments against each factor's settings](ablation.png)", ""]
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
