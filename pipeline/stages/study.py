"""The reproduction study: each unstated choice of the paper's method varied one at a time.

``tumbench experiment=reproduction_study`` runs one job per setting (``experiment.variant``,
named ``<factor>:<value>``, or ``default``); this module turns their records into the study's
table, figure and index.md (:func:`aggregate_study`, called by the sweep's aggregate step), and
writes the "why the numbers differ" section of the Fig. 13 report from the latest study and
the run's own chance controls (:func:`explain_differences`).

Everything but :func:`aggregate_study` and :func:`plot_lift` is a pure function of records
(dicts as in ``records.jsonl``) or of the study table, so the numbers that the prose states are
the numbers in the table.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from evaluation.matching import READINGS
from evaluation.tables import markdown_table
from pipeline.atomic import atomic_write_text
from pipeline.records import flag_column

#: Where the study's aggregate lives, relative to the reports folder.
STUDY_NAME = "reproduction_study"
#: Setting name of the defaults (no factor changed).
DEFAULT_SETTING = "default"
#: Factors that change only the evaluation (the fits are shared with the default's).
EVALUATION_FACTORS = ("reference_streams", "min_reference_length")


def split_setting(setting: str) -> tuple[str, str]:
    """``"reg_covar:1e-6"`` -> ``("reg_covar", "1e-6")``; a name without ``:`` is its own factor.
    (``:``, not ``=``: Hydra's override grammar refuses ``=`` inside a swept value.)"""
    factor, sep, value = str(setting).partition(":")
    return (factor, value) if sep else (factor, "")


def segment_length_cv(boundaries, n_frames: int) -> float:
    """Coefficient of variation (population standard deviation / mean) of the segment lengths of
    a segmentation given by its interior boundaries. 0 for equal lengths (a uniform split);
    near 0 means EM stayed at its equal-time-bin start."""
    edges = np.concatenate([[0], np.asarray(boundaries, dtype=np.int64).reshape(-1), [int(n_frames)]])
    lengths = np.diff(edges).astype(np.float64)
    if len(lengths) == 0 or lengths.mean() <= 0:
        return math.nan
    return float(lengths.std() / lengths.mean())


def study_rows(records: list[dict]) -> pd.DataFrame:
    """One row per (setting, episode with motion): the fit's D', K, cap-bound D' count, segment
    length CV, and per reading the similarity, its chance level (random mean), lift, p-value
    and the uniform control; runtime of the fit and whether it came from the cache."""
    rows = []
    for r in records:
        if r.get("status") == "labels_only":
            continue
        setting = r.get("variant") or DEFAULT_SETTING
        factor, value = split_setting(setting)
        row = {"setting": setting, "factor": factor, "value": value, "episode": r.get("episode"),
               "status": r.get("status"), "n_dims": r.get("n_dims"), "n_components": r.get("n_components"),
               "n_segments": r.get("n_segments"), "n_dims_at_k_cap": r.get("n_dims_at_k_cap"),
               "n_dims_tried": r.get("n_dims_tried"), "selected_at_k_cap": r.get("selected_at_k_cap"),
               "n_reference": r.get("n_reference"),
               "segment_cv": (segment_length_cv(r["boundaries"], r["frames"])
                              if r.get("boundaries") is not None and r.get("frames") else math.nan),
               "runtime_s": r.get("runtime_s"), "cached": r.get("cached"), "error": r.get("error") or ""}
        for reading in READINGS:
            m = f"similarity_{reading}"
            row[m] = r.get(m)
            row[f"chance_{reading}"] = r.get(f"random_{m}_mean")
            row[f"uniform_{reading}"] = r.get(f"uniform_{m}")
            row[f"lift_{reading}"] = r.get(f"{m}_lift")
            row[f"p_{reading}"] = r.get(f"{m}_p_value")
        rows.append(row)
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    # Default first, then factors in the order they appear, values in order within a factor.
    order = {s: i for i, s in enumerate(dict.fromkeys([DEFAULT_SETTING] + frame["setting"].tolist()))}
    return frame.sort_values(["episode", "setting"], key=lambda c: c.map(order) if c.name == "setting" else c,
                             kind="stable").reset_index(drop=True)


def _pct(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f}%"


def _pts(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:+.1f} points"


def _range(values, fmt=str) -> str:
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not vals:
        return "n/a"
    lo, hi = fmt(min(vals)), fmt(max(vals))
    return lo if lo == hi else f"{lo} to {hi}"


def factor_summary(rows: pd.DataFrame, factor: str, reading: str = READINGS[0]) -> str:
    """One generated paragraph: what varying ``factor`` (with the default as reference) did to
    D', K, the cap-bound count, the segment-length CV, similarity, chance, lift and p-value."""
    sub = rows[(rows["factor"].isin([factor, DEFAULT_SETTING])) & (rows["status"] == "success")]
    if factor == DEFAULT_SETTING or sub.empty:
        return f"{factor}: no successful setting."
    parts = []
    for episode, g in sub.groupby("episode", sort=False):
        settings = ", ".join(f"`{s}`" for s in g["setting"])
        lift = g[f"lift_{reading}"].astype(float)
        best = g.loc[lift.idxmax()] if lift.notna().any() else None
        p = g[f"p_{reading}"].astype(float)
        text = (f"On {episode}, over {settings}: D' ranges over {_range(g['n_dims'], lambda v: str(int(v)))}, "
                f"K over {_range(g['n_components'], lambda v: str(int(v)))}, the cap-bound D' count over "
                f"{_range(g['n_dims_at_k_cap'], lambda v: str(int(v)))}, the segment-length CV over "
                f"{_range(g['segment_cv'], lambda v: f'{v:.2f}')}; similarity ({reading}) over "
                f"{_range(g[f'similarity_{reading}'], _pct)} against a chance level of "
                f"{_range(g[f'chance_{reading}'], _pct)}")
        if best is not None:
            text += (f"; the lift stays at or below {_pts(lift.max())} (largest at `{best['setting']}`) "
                     f"and is at least {_pts(lift.min())}")
        if p.notna().any():
            text += f"; p-values {_range(p, lambda v: f'{v:.3g}')}"
        parts.append(text + ".")
    return f"**{factor}.** " + " ".join(parts)


def paper_position(rows: pd.DataFrame, paper: pd.DataFrame, reading: str = READINGS[0]) -> list[str]:
    """Where the paper's D', K and similarity fall among the settings measured, per episode."""
    out = []
    ok = rows[rows["status"] == "success"]
    for episode, g in ok.groupby("episode", sort=False):
        if episode not in paper.index:
            continue
        pp = paper.loc[episode]
        bits = []
        for col, pcol, fmt in (("n_dims", "pca_dims", lambda v: str(int(v))),
                               ("n_segments", "basis_skills", lambda v: str(int(v))),
                               (f"similarity_{reading}", "similarity_percent", _pct)):
            theirs = float(pp[pcol]) / (100.0 if pcol == "similarity_percent" else 1.0)
            vals = g[col].astype(float).dropna()
            if vals.empty or math.isnan(theirs):
                continue
            closest = g.loc[(vals - theirs).abs().idxmin()]
            where = ("inside" if vals.min() <= theirs <= vals.max() else
                     "above every setting" if theirs > vals.max() else "below every setting")
            label = {"n_dims": "D'", "n_segments": "basis skills"}.get(col, f"similarity ({reading})")
            bits.append(f"the paper's {label} {fmt(theirs)} is {where} measured ({_range(vals, fmt)}; "
                        f"closest: `{closest['setting']}` with {fmt(float(closest[col]))})")
        if bits:
            out.append(f"On {episode}: " + "; ".join(bits) + ".")
    sim = f"similarity_{reading}"
    for episode, g in ok.groupby("episode", sort=False):
        if episode in paper.index and g[sim].notna().any():
            gap = float(paper.loc[episode, "similarity_percent"]) / 100 - float(g[sim].max())
            if gap > 0.05:
                out.append(f"No setting measured comes near the paper's similarity on {episode}: the highest "
                           f"is {_pct(float(g[sim].max()))}, {100 * gap:.1f} points below the paper's.")
    return out


def factor_effects(rows: pd.DataFrame, reading: str = READINGS[0]) -> pd.DataFrame:
    """Per (episode, factor): the spread each factor causes, settings of the factor against the
    default: largest change of K, of D' and of similarity and lift (points), sorted by the
    similarity change. The default's own row is the reference (changes of 0)."""
    ok = rows[rows["status"] == "success"]
    out = []
    for episode, g in ok.groupby("episode", sort=False):
        base = g[g["setting"] == DEFAULT_SETTING]
        if base.empty:
            continue
        b = base.iloc[0]
        for factor, f in g[g["factor"] != DEFAULT_SETTING].groupby("factor", sort=False):
            sim = f[f"similarity_{reading}"].astype(float) - float(b[f"similarity_{reading}"])
            lift = f[f"lift_{reading}"].astype(float) - float(b[f"lift_{reading}"])
            k = f["n_segments"].astype(float) - float(b["n_segments"])
            idx = sim.abs().idxmax() if sim.notna().any() else f.index[0]
            out.append({"episode": episode, "factor": factor, "settings": len(f),
                        "K_min": int(f["n_components"].min()), "K_max": int(f["n_components"].max()),
                        "max_abs_K_change": float(k.abs().max()),
                        "max_abs_similarity_change": float(sim.abs().max()),
                        "max_abs_lift_change": float(lift.abs().max()),
                        "largest_mover": f.loc[idx, "setting"]})
    frame = pd.DataFrame(out)
    if frame.empty:
        return frame
    return frame.sort_values(["episode", "max_abs_similarity_change"], ascending=[True, False]).reset_index(drop=True)


def study_table_markdown(rows: pd.DataFrame) -> str:
    cols = ["setting", "episode", "n_dims", "n_components", "n_segments", "n_dims_at_k_cap", "n_dims_tried",
            "segment_cv"]
    for r in READINGS:
        cols += [f"similarity_{r}", f"chance_{r}", f"lift_{r}", f"p_{r}"]
    cols += ["runtime_s", "cached"]
    head = ["setting", "episode", "D'", "K", "basis skills", "cap-bound D'", "D' tried", "length CV"]
    for r in READINGS:
        head += [f"{r} %", f"{r} chance %", f"{r} lift (pts)", f"{r} p"]
    head += ["fit (s)", "cached"]
    table = []
    for _, row in rows.iterrows():
        cells = []
        for c in cols:
            v = row.get(c)
            if v is None or (isinstance(v, float) and math.isnan(v)):
                cells.append("")
            elif c.startswith(("similarity_", "chance_", "lift_")):
                cells.append(f"{100 * float(v):.1f}")
            elif c.startswith("p_"):
                cells.append(f"{float(v):.3g}")
            elif c in ("segment_cv", "runtime_s"):
                cells.append(f"{float(v):.2f}" if c == "segment_cv" else f"{float(v):.1f}")
            elif c in ("n_dims", "n_components", "n_segments", "n_dims_at_k_cap", "n_dims_tried"):
                cells.append(str(int(v)))
            else:
                cells.append(str(v))
        table.append(cells)
    return "\n".join(markdown_table(head, table))


def plot_lift(rows: pd.DataFrame, path: Path, dpi: int = 120) -> Path:
    """Lift over the random control (points) of every setting, one marker per reading; settings
    grouped by factor, the default's lift as a dotted line."""
    from pipeline.plotting import plt, save_figure

    ok = rows[rows["status"] == "success"]
    episodes = list(dict.fromkeys(ok["episode"]))
    fig, axes = plt.subplots(len(episodes), 1, figsize=(max(8.0, 0.45 * ok["setting"].nunique() + 3), 4.5 * len(episodes)),
                             squeeze=False, layout="constrained")
    markers = dict(zip(READINGS, "osd^v"))
    for ax, ep in zip(axes[:, 0], episodes):
        g = ok[ok["episode"] == ep].reset_index(drop=True)
        x = np.arange(len(g))
        for r in READINGS:
            ax.plot(x, 100 * g[f"lift_{r}"].astype(float), linestyle="none", marker=markers[r], label=r)
        base = g[g["setting"] == DEFAULT_SETTING]
        if len(base):
            ax.axhline(100 * float(base[f"lift_{READINGS[0]}"].iloc[0]), color="0.5", linestyle=":",
                       label=f"default ({READINGS[0]})")
        ax.axhline(0, color="k", linewidth=0.8)
        edges = [i - 0.5 for i in range(1, len(g)) if g["factor"].iloc[i] != g["factor"].iloc[i - 1]]
        for e in edges:
            ax.axvline(e, color="0.85", linewidth=0.8)
        ax.set_xticks(x, g["setting"], rotation=60, ha="right", fontsize=8)
        ax.set_ylabel("lift over random (points of similarity)")
        ax.set_title(f"{ep}: similarity minus the random control's mean, per setting")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(title="reading", fontsize=8)
    return save_figure(fig, path, dpi)


def load_job_records(jobs_dir: Path) -> list[dict]:
    """Every job's records, in the sweep's job order."""
    from pipeline.records import job_records_paths, read_records

    return [rec for path in job_records_paths(jobs_dir) for rec in read_records(path)]


def aggregate_study(root: Path, jobs_dir: Path, config, *, sweep_id: str = "", wall_time_s: float = 0.0) -> Path | None:
    """Write the study's study.csv, effects.csv, lift.png and index.md under ``root``."""
    from evaluation.tables import load_paper_fig13
    from pipeline.run_folder import git_commit

    records = load_job_records(jobs_dir)
    rows = study_rows(records)
    if rows.empty:
        return None
    root.mkdir(parents=True, exist_ok=True)
    reading = str(config.matching.get("reading") or READINGS[0])
    atomic_write_text(root / "study.csv", rows.to_csv(index=False))
    effects = factor_effects(rows, reading)
    atomic_write_text(root / "effects.csv", effects.to_csv(index=False))
    runs_link = f"{jobs_dir.relative_to(root)}/"
    n_cached = int(flag_column(rows, "cached").sum())
    lines = [f"# {config.experiment.name} (sweep {sweep_id})", "", str(config.experiment.get("description", "")), "",
             f"{rows['setting'].nunique()} settings on {rows['episode'].nunique()} episode(s) with motion; "
             f"{n_cached} of {len(rows)} rows taken whole from the stage cache (same data and segmenter settings); "
             f"the others ran the segmenter, which re-uses every per-D' sweep already stored, so an identical "
             f"(data, D', settings) pair is never refitted. `fit (s)` is the segmenter's time when it ran "
             f"(for a cached row: when it was first fitted). Wall time "
             f"{wall_time_s:.1f} s; git commit `{git_commit()}`. Tolerance {config.matching.tolerance} frames, "
             f"headline reading `{reading}`, chance = mean of {config.matching.chance.draws} random splits with "
             f"the same K, p = share of them scoring at least as well (add-one).", "",
             f"Per-job reports: [{runs_link}]({runs_link}). Table: [study.csv](study.csv); per-factor "
             "spread: [effects.csv](effects.csv).", "",
             "## Every setting", "", study_table_markdown(rows), "",
             "![lift against setting](lift.png)", "", "## Per factor (generated from the table)", ""]
    plot_lift(rows, root / "lift.png", int(config.report.get("dpi", 120)))
    for factor in dict.fromkeys(rows["factor"]):
        if factor != DEFAULT_SETTING:
            lines += [factor_summary(rows, factor, reading), ""]
    lines += ["## Where the paper's numbers fall", ""]
    lines += [f"- {s}" for s in paper_position(rows, load_paper_fig13(), reading)] or ["- (no episode of the paper)"]
    lines.append("")
    atomic_write_text(root / "index.md", "\n".join(lines) + "\n")
    return root


# -- the Fig. 13 report's explanation ---------------------------------------------------------------
#: The largest study table read (bytes): the published one is about 10 kB (a row per setting and
#: episode); a file of many megabytes is not one, and /dev/zero would be read for ever.
MAX_STUDY_BYTES = 16 * 1024 * 1024
#: The columns the Fig. 13 report's explanation reads from a study table.
STUDY_COLUMNS = ("setting", "factor", "episode", "status", "n_dims", "n_components", "n_segments",
                 *(f"{m}_{r}" for r in READINGS for m in ("similarity", "chance", "lift")))


def read_study(path: Path) -> tuple[pd.DataFrame, bytes]:
    """The study table at ``path`` and the bytes parsed: a regular file (not a FIFO, a device or a
    folder: opened without blocking, checked before a byte is read) of at most
    :data:`MAX_STUDY_BYTES`, a CSV with :data:`STUDY_COLUMNS`. ``FileNotFoundError`` when there is
    none; a :class:`~pipeline.errors.DataFormatError` naming the file and what is wrong otherwise."""
    import io
    import os
    import stat

    from pipeline.errors import DataFormatError

    path = Path(path)
    hint = "set report.study_results to the study.csv of `tumbench experiment=reproduction_study`"
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise DataFormatError(path, f"cannot be read ({exc.strerror}); {hint}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise DataFormatError(path, f"is not a regular file (a folder, a FIFO or a device); {hint}")
        with open(fd, "rb", closefd=False) as fh:
            raw = fh.read(MAX_STUDY_BYTES + 1)
    finally:
        os.close(fd)
    if len(raw) > MAX_STUDY_BYTES:
        raise DataFormatError(path, f"is more than the {MAX_STUDY_BYTES:,} bytes a study table has here (the "
                              f"published one has about 10 kB); {hint}")
    try:
        frame = pd.read_csv(io.BytesIO(raw), dtype={"episode": str, "setting": str, "factor": str})
    except (ValueError, pd.errors.ParserError) as exc:
        raise DataFormatError(path, f"is not a CSV table ({str(exc).strip()}); {hint}") from None
    missing = [c for c in STUDY_COLUMNS if c not in frame]
    if missing:
        shown = ", ".join(missing[:6]) + (", ..." if len(missing) > 6 else "")
        raise DataFormatError(path, f"lacks the columns {shown}: it is not a reproduction study's table; {hint}")
    return frame, raw


def latest_study(path: Path) -> tuple[pd.DataFrame | None, Path, bytes | None]:
    """The study table at ``path`` (``report.study_results``: by default the published
    reports/reproduction_study/study.csv; None when there is none), its path, and the file's
    bytes that were parsed (read once, by :func:`read_study`: a file that is not a study table is
    its DataFormatError, which the validation pass reports before any work)."""
    path = Path(path)
    try:
        frame, raw = read_study(path)
    except FileNotFoundError:
        return None, path, None
    return frame, path, raw


def explain_differences(records: list[dict], study: pd.DataFrame | None, study_path: Path,
                        paper: pd.DataFrame, reading: str = READINGS[0], *, copy: Path | None = None) -> list[str]:
    """Markdown lines of "Why the numbers differ from the paper's", generated from this run's
    records (ours, the chance level of every reading, the cap-bound count) and the study table
    read from ``study_path`` (which unstated choices move which number by how much). Says so
    when the study is absent. ``copy``: the copy of the study table beside the report, linked
    by its name (the report's folder holds it)."""
    lines = ["## Why the numbers differ from the paper's (generated from the measurements)", ""]
    for r in records:
        if r.get("status") != "success":
            continue
        ep = r["episode"]
        pp = paper.loc[ep] if ep in paper.index else None
        fitted = ", ".join(f"{name}={r[key]}" for key, name in (("n_dims", "D'"), ("n_components", "K"))
                           if r.get(key) is not None)
        head = f"**{ep}.** Ours ({r.get('segmenter')}): " + (f"{fitted}, " if fitted else "") + \
            f"{r.get('n_segments')} basis skills"
        if pp is not None:
            head += f"; the paper's: D'={int(pp['pca_dims'])}, {int(pp['basis_skills'])} basis skills, {pp['similarity_percent']:.2f}%"
        cap = r.get("n_dims_at_k_cap")
        if cap is not None:
            head += (f". The K cap floor(N/(D'+2)), not BIC, decided K at {int(cap)} of the {r.get('n_dims_tried')} D' "
                     f"tried{' (the selected D' + chr(39) + ' among them)' if r.get('selected_at_k_cap') else ' (not at the selected one)'}")
        lines += [head + ".", ""]
        table = []
        for rd in READINGS:
            m = f"similarity_{rd}"
            cells = [r.get(m), r.get(f"random_{m}_mean"), r.get(f"uniform_{m}"), r.get(f"{m}_lift")]
            p = r.get(f"{m}_p_value")
            table.append([f"{rd}{' (headline)' if rd == reading else ''}", *("" if v is None else f"{100 * v:.2f}" for v in cells),
                          "" if p is None else f"{p:.3g}"])
        lines += markdown_table(["reading", "ours %", "chance (random mean) %", "uniform %", "lift (points)", "p-value"],
                                table)
        lines.append("")
    if study is None or study.empty:
        lines += [f"No reproduction study results were found at `{_shown_path(study_path)}`: run "
                  "`tumbench experiment=reproduction_study` to measure how each unstated choice moves these "
                  "numbers; this section then reads them.", ""]
        return lines
    source = f"`{_shown_path(study_path)}`"
    if copy is not None:
        source += f", copied beside this report as [{copy.name}]({copy.name})"
    lines += [f"Each unstated choice, varied one at a time from the default (latest study: {source}; "
              f"{study['setting'].nunique()} settings):", ""]
    effects = factor_effects(study, reading)
    if not effects.empty:
        lines += markdown_table(
            ["episode", "factor", "settings", "K range", "largest |K change|", "largest |similarity change| (points)",
             "largest |lift change| (points)", "setting that moves similarity most"],
            ([e["episode"], e["factor"], e["settings"], f"{e['K_min']}-{e['K_max']}", f"{e['max_abs_K_change']:.0f}",
              f"{100 * e['max_abs_similarity_change']:.1f}", f"{100 * e['max_abs_lift_change']:.1f}",
              f"`{e['largest_mover']}`"] for _, e in effects.iterrows()))
        lines.append("")
    lines += [f"- {s}" for s in paper_position(study, paper, reading)]
    ours = {(r["episode"], r.get("n_components"), r.get("n_dims")) for r in records if r.get("status") == "success"}
    base = study[study["setting"] == DEFAULT_SETTING]
    same = {(b["episode"], b["n_components"], b["n_dims"]) for _, b in base.iterrows()}
    if ours and not ours <= same:
        lines.append("- The study's default setting did not give this run's D' and K: the study was run with "
                     "other code or defaults; rerun it to bring the two together.")
    lines.append("")
    return lines


def _shown_path(path: Path) -> str:
    """A path as a report shows it: relative to the working directory (the project, for the
    default ``report.study_results``) when inside it, so that a published report names no machine."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)

