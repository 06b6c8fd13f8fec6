"""The tuning experiment's report: default, held-out and oracle settings side by side.

For every dataset of the sweep (its records: one per dataset, episode, segmenter and setting,
:mod:`pipeline.search_space`), and every metric of ``experiment.tuning.metrics``:

- ``tuning_episodes.csv``: per episode and segmenter the three values (:func:`evaluation.tuning.three_way`),
  the settings chosen, and each value's chance level (the random control's mean of the setting
  chosen, on that episode: ``random_<metric>_mean``), where the metric has chance controls;
- ``tuning.csv`` and its table in index.md: their means over the episodes, and the held-out gain
  (held out minus default, positive = better: :func:`evaluation.tuning.held_out_gain`);
- ``ranks.csv``: mean ranks of the segmenters over the episodes under each selection, with the
  Friedman test and the Nemenyi critical difference (:func:`evaluation.tuning.mean_ranks`), and a
  critical-difference diagram per dataset for the first metric (``cd_<dataset>.png``).

The oracle is an upper bound chosen with the labels (:data:`evaluation.tuning.ORACLE_NOTE`) and
is marked so wherever it appears. A segmenter that read the reference segmentation (an oracle
baseline such as ``uniform``) is marked too.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from evaluation.controls import control_fields
from evaluation.metrics.registry import METRICS
from evaluation.tables import markdown_table
from evaluation.tuning import ORACLE_NOTE, SELECTIONS, held_out_gain, higher_is_better, mean_ranks, three_way
from pipeline.atomic import atomic_write_text
from pipeline.records import flag_column


def _chance_column(metric: str) -> str | None:
    """The record field of ``metric``'s chance level (the random control's mean), or None."""
    m = METRICS.get(metric)
    return control_fields(metric)["mean"] if m is not None and m.controlled else None


def episode_table(frame: pd.DataFrame, metrics) -> pd.DataFrame:
    """:func:`~evaluation.tuning.three_way` of the sweep's records, with each value's chance
    level (``<selection>_chance``: the chance level of the setting that gave the value). Records
    of episodes without motion are left out; a failed fit counts as missing."""
    f = frame[frame["status"] != "labels_only"].copy()
    f = f.dropna(subset=["setting_id"])
    for m in metrics:
        f[m] = pd.to_numeric(f[m], errors="coerce").where(f["status"] == "success")
    table = three_way(f, list(metrics))
    by = f.set_index(["dataset", "segmenter", "episode", "setting_id"])
    for m in metrics:
        col = _chance_column(m)
        rows = table["metric"] == m
        for sel, setting in (("default", None), ("held_out", "held_out_setting"), ("oracle", "oracle_setting")):
            if col is None or col not in by:
                table.loc[rows, f"{sel}_chance"] = np.nan
                continue
            ids = (table.loc[rows, "dataset"].astype(str), table.loc[rows, "segmenter"], table.loc[rows, "episode"],
                   ["default"] * rows.sum() if setting is None else table.loc[rows, setting])
            keys = list(zip(*ids))
            chance = pd.to_numeric(by[col], errors="coerce")
            table.loc[rows, f"{sel}_chance"] = [chance.get(k, np.nan) if k[3] else np.nan for k in keys]
    return table


def summary_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Means over the episodes per (dataset, segmenter, metric): the three values, their chance
    levels and the held-out gain."""
    gain = held_out_gain(episodes)
    chance = (episodes.groupby(["dataset", "segmenter", "metric"], sort=False)
              [[f"{s}_chance" for s in SELECTIONS]].mean().reset_index())
    settings = episodes.groupby(["dataset", "segmenter"], sort=False)["settings"].max().reset_index()
    out = gain.merge(chance, on=["dataset", "segmenter", "metric"]).merge(settings, on=["dataset", "segmenter"])
    return out[["dataset", "metric", "segmenter", "settings", "episodes", "default", "default_chance", "held_out",
                "held_out_chance", "oracle", "oracle_chance", "gain"]]


def rank_table(episodes: pd.DataFrame, alpha: float) -> tuple[pd.DataFrame, dict]:
    """Mean ranks per (dataset, metric, selection) and segmenter, with the Friedman p-value and
    the critical difference; also the raw results by (dataset, metric, selection)."""
    rows, results = [], {}
    for (dataset, metric), g in episodes.groupby(["dataset", "metric"], sort=False):
        for sel in SELECTIONS:
            values = g.pivot(index="episode", columns="segmenter", values=sel)
            r = mean_ranks(values, higher_is_better(metric), alpha)
            results[(dataset, metric, sel)] = r
            rows += [{"dataset": dataset, "metric": metric, "selection": sel, "segmenter": seg, "mean_rank": rank,
                      "episodes": r["episodes"], "friedman_p_value": r["friedman_p_value"],
                      "critical_difference": r["critical_difference"]} for seg, rank in r["ranks"].items()]
    return pd.DataFrame(rows), results


def plot_critical_difference(results: dict, path: Path, title: str, dpi: int = 120, marked=()) -> Path:
    """One critical-difference diagram (Demšar 2006, Fig. 1) per selection: the segmenters at
    their mean rank on an axis from 1 (best), the critical difference as a bar, and a thick line
    joining each maximal group whose mean ranks lie within it (not told apart). Segmenters in
    ``marked`` read the reference segmentation and are labelled so."""
    from pipeline.plotting import plt, save_figure

    fig, axes = plt.subplots(len(results), 1, figsize=(9, 2.6 * len(results)), squeeze=False, layout="constrained")
    for ax, (sel, r) in zip(axes[:, 0], results.items()):
        ranks, cd = r["ranks"], r["critical_difference"]
        k = len(ranks)
        ax.set_xlim(0.5, max(k, 1 + cd if np.isfinite(cd) else k) + 0.5)
        ax.set_ylim(-1.2 - 0.25 * k, 1.5)
        ax.hlines(0, 1, k, color="black")
        ax.set_xticks(range(1, k + 1))
        ax.xaxis.set_ticks_position("top")
        ax.tick_params(axis="x", direction="in", pad=-14)
        ax.set_yticks([])
        for s in ("left", "right", "bottom", "top"):
            ax.spines[s].set_visible(False)
        right = ax.get_xlim()[1] - 0.05
        for i, (name, rank) in enumerate(ranks.items()):
            y, x = -0.5 - 0.25 * i, (right if i >= k / 2 else 0.55)
            ax.plot([rank, rank, x], [0, y, y], color="0.3", lw=0.8)
            label = f"{name} (reads the reference)" if name in marked else str(name)
            ax.text(x, y + 0.04, f"{label} ({rank:.2f})", va="bottom", ha="right" if i >= k / 2 else "left",
                    fontsize="small")
        if np.isfinite(cd):
            ax.plot([1, 1 + cd], [0.6, 0.6], color="tab:red", lw=2)
            ax.text(1 + cd / 2, 0.7, f"CD = {cd:.2f} (Nemenyi, alpha {r['alpha']:g})", ha="center", fontsize="small")
            values = ranks.to_numpy()
            groups = [(i, j) for i in range(k) for j in range(i + 1, k) if values[j] - values[i] < cd]
            maximal = [(i, j) for i, j in groups if not any(a <= i and j <= b and (a, b) != (i, j) for a, b in groups)]
            for n, (i, j) in enumerate(maximal):
                ax.plot([values[i] - 0.03, values[j] + 0.03], [-0.2 - 0.1 * n] * 2, color="black", lw=3)
        p = r["friedman_p_value"]
        label = "oracle (" + ORACLE_NOTE + ")" if sel == "oracle" else sel.replace("_", "-")
        ax.set_title(f"{label}: {r['episodes']} episodes, Friedman p = "
                     f"{'n/a' if not np.isfinite(p) else f'{p:.3g}'}", fontsize="medium", loc="left")
    fig.suptitle(title)
    return save_figure(fig, path, dpi)


def _fmt(v, decimals: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return f"{v:.{decimals}f}" if isinstance(v, (float, np.floating)) else str(v)


def tuning_section(root: Path, frame: pd.DataFrame, config: DictConfig) -> list[str]:
    """The tables and figures of the module docstring, written to ``root``; the lines of index.md."""
    tuning = config.experiment.tuning
    metrics = list(tuning.metrics)
    alpha = float(tuning.get("alpha", 0.05))
    if "setting_id" not in frame:
        return ["No record names a setting: the jobs did not run with experiment.tuning.", ""]
    episodes = episode_table(frame, metrics)
    atomic_write_text(root / "tuning_episodes.csv", episodes.to_csv(index=False))
    summary = summary_table(episodes)
    atomic_write_text(root / "tuning.csv", summary.to_csv(index=False))
    ranks, results = rank_table(episodes, alpha)
    atomic_write_text(root / "ranks.csv", ranks.to_csv(index=False))
    oracle_baselines = set(frame.loc[flag_column(frame, "oracle"), "segmenter"])
    lines = ["## Default, held-out and oracle settings", "",
             f"Each segmenter at its defaults; at the setting with the best mean on the other episodes of "
             f"the dataset, scored on the left-out one (held out, leave one episode out); and at the best "
             f"setting for each episode and metric (**oracle: {ORACLE_NOTE}**, never a result). Ties go to "
             "the setting written first in the grid, the defaults first. Means over the episodes with motion; "
             "`*_chance` is the random control's mean (random splits, the same number of segments) of the "
             "setting that gave each value; `gain` = held out - default, positive = better. Settings: "
             f"at most {tuning.get('max_settings') or 'all'} per segmenter (the defaults and a random subset "
             f"of the grid, seed {tuning.get('seed')}).", ""]
    for (dataset, metric), g in summary.groupby(["dataset", "metric"], sort=False):
        lines += [f"### {dataset}: {metric}", ""]
        head = ["segmenter", "settings", "episodes", "default", "chance", "held out", "chance",
                f"oracle ({ORACLE_NOTE})", "chance", "gain"]
        rows = [[f"{r.segmenter} (reads the reference)" if r.segmenter in oracle_baselines else r.segmenter,
                 str(r.settings), str(r.episodes), _fmt(r.default), _fmt(r.default_chance), _fmt(r.held_out),
                 _fmt(r.held_out_chance), _fmt(r.oracle), _fmt(r.oracle_chance), _fmt(r.gain)]
                for r in g.itertuples()]
        lines += [*markdown_table(head, rows), ""]
    lines += ["## Mean ranks", "",
              f"Rank 1 = best on an episode, ties sharing the mean rank, a failed fit last; the Friedman "
              f"test asks whether the mean ranks differ at all, and segmenters whose mean ranks differ by "
              f"less than the Nemenyi critical difference (alpha {alpha:g}; Demšar 2006) are not told apart.", ""]
    for (dataset, metric, sel), r in results.items():
        if metric != metrics[0]:
            continue
        p = r["friedman_p_value"]
        test = "n/a (fewer than 3 segmenters or 2 episodes)" if not np.isfinite(p) else f"{p:.3g}"
        lines.append(f"- {dataset}, {metric}, {sel}: " + ", ".join(f"{s} {v:.2f}" for s, v in r["ranks"].items())
                     + f"; Friedman p = {test}, CD = {_fmt(r['critical_difference'], 2)}")
    lines += ["", "All metrics: [ranks.csv](ranks.csv); per episode: [tuning_episodes.csv](tuning_episodes.csv); "
              "means: [tuning.csv](tuning.csv).", ""]
    for dataset in dict.fromkeys(summary["dataset"]):
        picked = {sel: results[(dataset, metrics[0], sel)] for sel in SELECTIONS}
        if all(len(r["ranks"]) >= 2 for r in picked.values()):
            name = f"cd_{dataset}.png"
            plot_critical_difference(picked, root / name, f"{dataset}: mean ranks by {metrics[0]}",
                                     dpi=int(config.report.get("dpi", 120)), marked=oracle_baselines)
            lines += [f"![critical-difference diagram, {dataset}]({name})", ""]
    return lines
