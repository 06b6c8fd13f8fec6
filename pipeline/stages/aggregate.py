"""After a sweep: gather every job's records into one table, figure and index.md.

Kinds, chosen by ``experiment.aggregate.kind`` (``study``: the reproduction study, in
:mod:`pipeline.stages.study`):

``ablation``
    Metrics against the swept setting (the job's ``experiment.variant``, or its overrides), one
    line per episode.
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

import json
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from pipeline.cache import atomic_write_text
from pipeline.stages.figures import plot_metric_vs_setting, save_figure
from pipeline.stages.report import results_frame

LEADERBOARD_METRICS = {"similarity": "similarity", "uniform_similarity": "similarity of the uniform control",
                       "random_similarity_mean": "similarity of the random control (mean)",
                       "similarity_lift": "similarity - random mean", "boundary_f1": "boundary F1",
                       "boundary_f1_lift": "boundary F1 - random mean", "covering": "covering",
                       "covering_lift": "covering - random mean",
                       "n_segments": "segments predicted", "n_reference": "reference segments",
                       "runtime_s": "runtime (s)"}


def sweep_dirs(sweep_dir: Path) -> tuple[Path, Path]:
    """(aggregate folder, folder of the jobs' reports) of one sweep: the sweep's own folder
    (``multirun/<experiment>/<sweep id>/``) and its ``runs/`` (one ``runs/<job number>/`` per job,
    Hydra's ``hydra.sweep.subdir``)."""
    sweep_dir = Path(sweep_dir)
    return sweep_dir, sweep_dir / "runs"


def _job_order(path: Path):
    name = path.parent.name
    return (0, int(name), "") if name.isdigit() else (1, 0, name)


def load_sweep_records(jobs_dir: Path) -> pd.DataFrame:
    rows = []
    for path in sorted(jobs_dir.glob("*/records.jsonl"), key=_job_order):
        for line in path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                rec["job"] = path.parent.name
                rows.append(rec)
    if not rows:
        return pd.DataFrame()
    frame = results_frame(rows)
    frame["job"] = [r["job"] for r in rows]
    # A job's setting: its variant, else the overrides that tell it from the other jobs.
    overrides = [[o for o in r.get("overrides", []) if not o.startswith("hydra")] for r in rows]
    common = set.intersection(*(set(o) for o in overrides)) if overrides else set()
    frame["setting"] = [r.get("variant") or " ".join(o for o in ov if o not in common) or "default"
                        for r, ov in zip(rows, overrides)]
    return frame


def leaderboard(frame: pd.DataFrame) -> pd.DataFrame:
    """Mean metrics and mean rank per (dataset, segmenter); see the module docstring.
    Episodes without motion (``labels_only``) have nothing to rank and are left out."""
    f = frame[frame["status"] != "labels_only"].copy()
    for col in [*LEADERBOARD_METRICS, "similarity_p_value"]:  # records of older runs lack the controls
        f[col] = pd.to_numeric(f[col], errors="coerce") if col in f else np.nan
    f["similarity_for_rank"] = f["similarity"].where(f["status"] == "success", -np.inf)
    f["rank"] = f.groupby(["dataset", "episode"])["similarity_for_rank"].rank(ascending=False, method="average")
    f["failed"] = (f["status"].isin(["failed", "timeout"])).astype(int)
    f["p_below_0.05"] = (f["similarity_p_value"] < 0.05).astype(int)
    agg = {k: "mean" for k in LEADERBOARD_METRICS}
    agg.update({"rank": "mean", "episode": "count", "failed": "sum", "p_below_0.05": "sum"})
    board = (f.groupby(["dataset", "segmenter"], sort=False).agg(agg)
             .rename(columns={"episode": "episodes", "rank": "mean_rank"}).reset_index())
    return board.sort_values(["dataset", "mean_rank", "segmenter"]).reset_index(drop=True)


#: Columns that hold fractions or seconds; every other float column holds counts.
FRACTION_COLUMNS = {"similarity", "boundary_f1", "boundary_precision", "boundary_recall", "covering",
                    "cumulative_ratio", "runtime_s", "mean_rank", "mean_offset", "hausdorff",
                    "uniform_similarity", "random_similarity_mean", "similarity_lift", "similarity_p_value",
                    "boundary_f1_lift", "covering_lift"}


def _cell(column: str, v, floatfmt: str) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return ""
    if isinstance(v, float):
        # Counts come out of pandas as floats where a column has blanks; print them as counts.
        if v.is_integer() and column not in FRACTION_COLUMNS:
            return str(int(v))
        return format(v, floatfmt)
    # One table row per record: no line breaks, no stray column separators.
    return " ".join(str(v).split()).replace("|", "\\|")


def _markdown(df: pd.DataFrame, floatfmt: str = ".3f") -> str:
    cols = list(df.columns)
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        cells = [_cell(c, r[c], floatfmt) for c in cols]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def plot_ranks(board: pd.DataFrame, path: Path, dpi: int = 120) -> Path:
    """Per dataset: the mean rank of every segmenter, and beside it its mean similarity against
    the mean similarity of its random control (same number of segments), so a rank won at chance
    level shows as such."""
    from pipeline.plotting import plt

    datasets = list(dict.fromkeys(board["dataset"]))
    fig, axes = plt.subplots(len(datasets), 2, figsize=(14, 4.5 * len(datasets)), squeeze=False,
                             layout="constrained")
    for (ax, ax_sim), ds in zip(axes, datasets):
        sub = board[board["dataset"] == ds].sort_values("mean_rank")
        ax.barh(sub["segmenter"], sub["mean_rank"], color="tab:blue")
        ax.invert_yaxis()
        ax.set_xlabel("mean rank across episodes (1 = best similarity)")
        n = int(sub["episodes"].max())
        ax.set_title(f"{ds} ({n} episode{'s' if n != 1 else ''})")
        ax.grid(axis="x", alpha=0.3)
        y = np.arange(len(sub))
        ax_sim.barh(y - 0.2, 100 * sub["similarity"].to_numpy(dtype=float), height=0.4, color="tab:blue",
                    label="similarity (mean over episodes)")
        ax_sim.barh(y + 0.2, 100 * sub["random_similarity_mean"].to_numpy(dtype=float), height=0.4, color="0.6",
                    label="chance: random splits with the same number of segments")
        ax_sim.set_yticks(y, sub["segmenter"])
        ax_sim.invert_yaxis()
        ax_sim.set_xlabel("similarity (% of reference segments matched)")
        ax_sim.set_title(f"{ds}: similarity beside chance")
        ax_sim.grid(axis="x", alpha=0.3)
        ax_sim.legend(loc="lower right", fontsize="small")
    fig.suptitle("Segmenters ranked by similarity at the configured tolerance")
    return save_figure(fig, path, dpi)


def aggregate_sweep(sweep_dir: Path, sweep_id: str, config: DictConfig, *, wall_time_s: float = 0.0) -> Path | None:
    """Aggregate the job records of one sweep (folders: :func:`sweep_dirs`). Returns the folder
    written, or None without records."""
    root, jobs_dir = sweep_dirs(sweep_dir)
    if ((config.experiment.get("aggregate") or {}).get("kind")) == "study":
        from pipeline.stages.study import aggregate_study

        return aggregate_study(root, jobs_dir, config, sweep_id=sweep_id, wall_time_s=wall_time_s)
    frame = load_sweep_records(jobs_dir)
    if frame.empty:
        return None
    runs_link = f"{jobs_dir.relative_to(root)}/"
    root.mkdir(parents=True, exist_ok=True)
    atomic_write_text(root / "sweep_results.csv", frame.to_csv(index=False))
    exp = config.experiment
    kind = (exp.get("aggregate") or {}).get("kind", "ablation")
    tol = config.matching.tolerance
    lines = [f"# {exp.name} (sweep {sweep_id})", "", str(exp.get("description", "")), "",
             f"{frame['job'].nunique()} jobs, {len(frame)} records; wall time {wall_time_s:.1f} s. "
             f"Per-job reports: [{runs_link}]({runs_link}). All records: [sweep_results.csv](sweep_results.csv).", ""]
    if kind == "leaderboard":
        board = leaderboard(frame)
        atomic_write_text(root / "leaderboard.csv", board.to_csv(index=False))
        lines += [f"## Leaderboard (similarity and boundary F1 at tolerance {tol} frames)", "",
                  "Means over the episodes where the segmenter succeeded; `failed` counts failures and "
                  "timeouts, which rank last on their episode. Chance level: `uniform_similarity` (equal "
                  "segments) and `random_similarity_mean` (random splits), each with the segmenter's own "
                  "number of segments; `*_lift` = ours - random mean; `p_below_0.05` counts the episodes "
                  "where fewer than 5% of random splits score at least as well.", "",
                  _markdown(board), "", "CSV: [leaderboard.csv](leaderboard.csv)", ""]
        plot_ranks(board, root / "ranks.png")
        lines += ["![mean rank per segmenter, and similarity beside chance](ranks.png)", ""]
        bad = frame[~frame["status"].isin(["success", "labels_only"])]
        if len(bad):
            lines += ["## Failures and timeouts", "", _markdown(bad[["dataset", "episode", "segmenter", "status", "error"]]), ""]
    else:
        ok = frame[frame["status"] == "success"]
        columns = ["setting", "episode", "n_dims", "cumulative_ratio", "n_components", "n_segments", "n_reference",
                   "n_similar", "similarity", "uniform_similarity", "random_similarity_mean", "similarity_lift",
                   "similarity_p_value", "boundary_f1", "covering", "runtime_s", "cached", "n_fits",
                   "n_fits_from_store", "n_fits_from_sweep_cache", "n_fits_computed"]
        table = ok[[c for c in columns if c in ok]]  # the fit counts exist for the paper's method only
        lines += [f"## Results per setting (tolerance {tol} frames)", "", _markdown(table), ""]
        if len(ok):
            plot_metric_vs_setting(ok, "setting", {"similarity": "similarity (fraction matched)",
                                                   "n_segments": "segments predicted"},
                                   root / "ablation.png", group="episode", xlabel="setting",
                                   title=f"{exp.name}: similarity and segment count per setting",
                                   chance={"similarity": "random_similarity_mean"})
            lines += ["![metrics against setting](ablation.png)", ""]
    atomic_write_text(root / "index.md", "\n".join(lines) + "\n")
    return root
