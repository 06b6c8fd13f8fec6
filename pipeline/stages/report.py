"""Report stage: tables, figures and an index.md in the run's folder (``report.dir``; the job's
folder in a sweep). `tumbench-publish` copies a finished run's report to reports/<experiment>/."""

from __future__ import annotations

import logging
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from evaluation.matching import READINGS
from evaluation.tables import (TableSettings, build_fig13_table, fig13_row_from_record, format_table_csv,
                               format_table_markdown, markdown_table)
from pipeline.atomic import atomic_write_bytes, atomic_write_text, is_guarded, read_bytes, remove_file
from pipeline.records import curve_frame, fit_time, results_frame, write_records
from pipeline.stages.report_html import write_report_html

log = logging.getLogger("tumbench")

def write_table_csv(df: pd.DataFrame, path, settings: TableSettings) -> Path:
    """Write :func:`evaluation.tables.format_table_csv` to ``path`` atomically (temporary file, then rename)."""
    path = Path(path)
    atomic_write_text(path, format_table_csv(df, settings))
    return path


def write_table_markdown(df: pd.DataFrame, path, settings: TableSettings) -> Path:
    """Write :func:`evaluation.tables.format_table_markdown` to ``path`` atomically."""
    path = Path(path)
    atomic_write_text(path, format_table_markdown(df, settings))
    return path


def fig13_rows(records: list[dict]) -> list[dict]:
    """Fig. 13 rows from run records (:func:`evaluation.tables.fig13_row_from_record`)."""
    return [fig13_row_from_record(r) for r in records]


def table_settings(cfg, records: list[dict] | None = None) -> TableSettings:
    return TableSettings(streams=str(cfg.dataset.get("reference_streams", "union")),
                         min_length=int(cfg.matching.min_reference_length),
                         tolerance=int(cfg.matching.tolerance), rule=str(cfg.matching.rule),
                         reading=str(cfg.matching.get("reading") or READINGS[0]),
                         chance_draws=int((cfg.matching.get("chance") or {}).get("draws", 0)),
                         dataset=next((str(r["dataset"]) for r in records or () if r.get("dataset")), None))


#: In an episode's report folder: the files the last run wrote there, one name a line. The next run
#: removes exactly these (another segmenter's figures must not linger) and nothing else, so a
#: folder that held other files before never loses them.
WRITTEN_LIST = ".tumbench-written"


def _remove_earlier_files(out_dir: Path) -> None:
    """Delete the files :data:`WRITTEN_LIST` names in ``out_dir`` (plain files directly inside it),
    read and removed through the run folder's descriptor (:func:`pipeline.atomic.read_bytes`,
    :func:`pipeline.atomic.remove_file`): a run folder swapped for a link to another run's loses
    none of that run's files."""
    listing = out_dir / WRITTEN_LIST
    try:
        names = read_bytes(listing).decode("utf-8", "replace").splitlines()
    except OSError:  # none (a first run), a link, a folder: nothing of ours to remove
        return
    for name in names:
        if name and "/" not in name and name not in (".", ".."):
            remove_file(out_dir / name)
    remove_file(listing)


def _record_written_files(out_dir: Path, paths: list[Path]) -> None:
    names = sorted({Path(p).name for p in paths if Path(p).parent == out_dir})
    if names:
        atomic_write_text(out_dir / WRITTEN_LIST, "".join(f"{n}\n" for n in names))


def _episode_files(outcome, out_dir: Path, dpi: int, figures: bool = True) -> list[Path]:
    """Per-episode files: the segments and reference CSVs always; with ``figures``, the timeline,
    the display and the segmenter's own figures."""
    _remove_earlier_files(out_dir)
    paths = _write_episode_files(outcome, out_dir, dpi, figures)
    _record_written_files(out_dir, paths)
    return paths


def _write_episode_files(outcome, out_dir: Path, dpi: int, figures: bool) -> list[Path]:
    rec, seg = outcome.record, outcome.segmentation
    paths: list[Path] = []
    if outcome.predicted is None:
        return paths
    pred = outcome.predicted.to_frame()
    pairs = rec.get("matched_pairs", [])
    match_of = {j: i for i, j in pairs}
    pred["matched_reference"] = [match_of.get(j, "") for j in range(len(pred))]
    atomic_write_text(out_dir / "segments.csv", pred.to_csv(index_label="segment"))
    atomic_write_text(out_dir / "reference.csv", outcome.reference.all.to_frame().to_csv(index_label="segment"))
    paths += [out_dir / "segments.csv", out_dir / "reference.csv"]
    if not figures:  # report.figures=false: the segmentation as data, no drawing
        return paths
    # Imported here: matplotlib takes a good part of a second to import, which a run that
    # draws nothing (report.figures=false, stage=data) should not pay.
    from pipeline.stages.figures import plot_display, plot_timeline

    title = (f"{rec['dataset']} {rec['episode']}, {rec['segmenter']}: {rec.get('n_similar')} of "
             f"{rec.get('n_reference')} reference segments matched within {rec.get('tolerance')} frames "
             f"({rec.get('reading', 'both_ends')})")
    if rec.get("random_similarity_mean") is not None and rec.get("similarity") is not None:
        title += (f"\nchance with {rec.get('n_segments', len(outcome.predicted))} segments: uniform "
                  f"{100 * rec['uniform_similarity']:.1f}%, random {100 * rec['random_similarity_mean']:.1f}% "
                  f"[{100 * rec['random_similarity_low']:.1f}, {100 * rec['random_similarity_high']:.1f}]; "
                  f"ours {100 * rec['similarity']:.1f}%, p = {rec['similarity_p_value']:.3g}")
    paths.append(plot_timeline(outcome.reference, outcome.predicted, pairs, outcome.episode.fps, title,
                               out_dir / "timeline.png", dpi))
    if outcome.episode.has_motion:
        paths.append(plot_display(outcome.episode.X, outcome.reference, outcome.predicted, outcome.episode.fps,
                                  f"{rec['dataset']} {rec['episode']}, {rec['segmenter']}: motion (first principal "
                                  "components), reference segments shaded, predicted boundaries dashed",
                                  out_dir / "display.png", dpi=dpi))
    fitted = seg.segmenter if seg is not None else None
    # The segmenter's own figures (Segmenter.report_figures; the paper's: BIC sweep, BIC curve,
    # GMM over time).
    plot_fn = getattr(fitted, "report_figures", None)
    if callable(plot_fn):
        try:
            paths += list(plot_fn(out_dir, dpi=dpi))
        except Exception as exc:  # a figure must never cost the numbers
            log.warning("figures of %s/%s failed: %s", rec["dataset"], rec["episode"], exc)
    return paths


def episode_dir(out: Path, rec: dict) -> Path:
    """The folder of one record's files in the report ``out``: ``episodes/<dataset>_<episode>``,
    and under experiment=tuning ``..._setting<order>``, one per setting of the episode."""
    name = f"{rec['dataset']}_{rec['episode']}"
    if "setting_order" in rec:
        name += f"_setting{rec['setting_order']}"
    return out / "episodes" / name


def write_report(result, cfg) -> Path:
    """Write every table and figure of a run, and index.md tying them together."""
    out = result.report_dir
    if not is_guarded(out / "index.md"):  # a guarded folder is written through its descriptor
        out.mkdir(parents=True, exist_ok=True)
    dpi = int(cfg.report.get("dpi", 120))
    records = result.records
    write_records(out / "records.jsonl", records)
    atomic_write_text(out / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    results = results_frame(records)
    atomic_write_text(out / "results.csv", results.to_csv(index=False))
    curves = curve_frame(records)
    if not curves.empty:
        atomic_write_text(out / "tolerance_curve.csv", curves.to_csv(index=False))

    settings = table_settings(cfg, records)
    table = build_fig13_table(fig13_rows(records))
    write_table_csv(table, out / "table.csv", settings)
    write_table_markdown(table, out / "table.md", settings)

    draw = bool(cfg.report.get("figures", True))
    figures: dict[str, list[Path]] = {}
    for o in result.outcomes:
        ep_dir = episode_dir(out, o.record)
        figures[o.record["episode"]] = _episode_files(o, ep_dir, dpi, figures=draw)
    if draw:
        from pipeline.stages.figures import plot_similarity_vs_tolerance

        if not curves.empty:
            headline = headline_curves(curves, cfg)
            by_ep = {f"{e} ({r})" if headline["rule"].nunique() > 1 else f"{e}": g
                     for (e, r), g in headline.groupby(["episode", "rule"], sort=False)}
            paper = paper_marks(by_ep, result.records)
            rules = "every matching rule" if headline["rule"].nunique() > 1 else f"{cfg.matching.rule} matching"
            rules += f", reading {_reading(cfg)}"
            fps = next((o.episode.fps for o in result.outcomes if o.episode is not None), None)
            figures["tolerance"] = [plot_similarity_vs_tolerance(
                by_ep, out / "similarity_vs_tolerance.png", chosen=int(cfg.matching.tolerance), fps=fps, paper=paper,
                title=f"{cfg.experiment.name}: similarity against tolerance ({rules})", dpi=dpi)]
    explanation = _why_numbers_differ(result, cfg)  # writes the study's copy it links
    atomic_write_text(out / "index.md", render_index(result, cfg, table, settings, results, curves, figures,
                                                     explanation))
    # The same report as one self-contained page: MLflow's artifact viewer renders HTML, not Markdown.
    write_report_html(out / "index.md", f"tumbench {cfg.experiment.name}")
    return out


def report_heading(cfg, records: list[dict]) -> list[str]:
    """Title and description from the experiment and the dataset the run actually used: an
    experiment defined for other data (``fig13`` run with ``dataset=mocap6``) says so instead of
    borrowing the experiment's description."""
    exp = cfg.experiment
    dataset = records[0]["dataset"] if records else str(cfg.dataset.get("manifest", "?"))
    own = sorted((exp.get("episodes") or {}).keys())
    description = str(exp.get("description", ""))
    if own and dataset not in own:
        return [f"# {exp.name} settings on {dataset}", "",
                f"Not the `{exp.name}` experiment itself: it is defined on {', '.join(own)} "
                f"({description}); this run applied its settings to {dataset}."]
    return [f"# {exp.name} on {dataset}", "", description]


def _reading(cfg) -> str:
    return str(cfg.matching.get("reading") or READINGS[0])


def paper_marks(curves_by_label: dict, records: list[dict]) -> dict:
    """The paper's Fig. 13 similarity for each curve of a TUM Kitchen episode the paper reports:
    label -> (percent, the paper's tolerance range), for :func:`plot_similarity_vs_tolerance`; one
    mark per episode (on its first curve), however many rules the episode's curves show."""
    from evaluation.tables import PAPER_DATASET, PAPER_TOLERANCE_FRAMES, load_paper_fig13, paper_similarity_percent

    paper = load_paper_fig13()
    of_paper_dataset = {str(r["episode"]) for r in records if r.get("dataset") == PAPER_DATASET}
    marks, seen = {}, set()
    for label, curve in curves_by_label.items():
        episode = str(curve["episode"].iloc[0])
        value = paper_similarity_percent(paper, PAPER_DATASET if episode in of_paper_dataset else None, episode)
        if value is not None and episode not in seen:  # once per episode
            marks[label] = (value, PAPER_TOLERANCE_FRAMES)
            seen.add(episode)
    return marks


def headline_curves(curves: pd.DataFrame, cfg) -> pd.DataFrame:
    """The curve rows of the headline reading (records written before readings existed have none)."""
    if "reading" not in curves:
        return curves
    return curves[curves["reading"].fillna(READINGS[0]) == _reading(cfg)]


def _rel(path: Path, root: Path) -> str:
    return str(Path(path).relative_to(root))


#: The reproduction study a Fig. 13 report's explanation was generated from, copied beside it.
STUDY_COPY = "reproduction_study.csv"


def _why_numbers_differ(result, cfg) -> list[str]:
    """The generated explanation of the differences from the paper (Fig. 13 runs of the paper's
    method only): this run's chance levels and the latest reproduction study's measurements."""
    if str(cfg.experiment.name) != "fig13":
        return []
    from evaluation.tables import load_paper_fig13
    from pipeline.stages.study import explain_differences, latest_study

    study, path, raw = latest_study(Path(str(cfg.report.study_results)))
    copy = None
    if study is not None:
        # The explanation is generated from this table: a copy beside the report (the bytes that
        # were parsed, not a second read) keeps it with the report, and a link to the original
        # would resolve from only one of the report's two homes (its run folder, and
        # reports/fig13/ once published).
        copy = result.report_dir / STUDY_COPY
        atomic_write_bytes(copy, raw)
    lines = explain_differences(result.records, study, path, load_paper_fig13(), _reading(cfg), copy=copy)
    return lines + _upper_bound(result, cfg)


def _upper_bound(result, cfg) -> list[str]:
    """The section "Upper bound over the unstated choices" (:mod:`pipeline.stages.upper_bound`),
    from the tuning sweep's table at ``report.tuning_results``, on this run's episodes with motion."""
    from evaluation.tables import load_paper_fig13
    from pipeline.stages.upper_bound import read_tuning_results, upper_bound_section

    path = Path(str(cfg.report.tuning_results))
    episodes = [r["episode"] for r in result.records if r.get("status") not in ("labels_only", "data_error")]
    return upper_bound_section(read_tuning_results(path), path, load_paper_fig13(), episodes)


def render_index(result, cfg, table, settings, results, curves, figures, explanation=()) -> str:
    from pipeline.run_folder import git_commit

    from pipeline.stages.data import describe_provenance

    out = result.report_dir
    unverified = sorted({f"{f} ({c})" for r in result.records for f, c in
                         ((r.get("provenance") or {}).get("unverified") or {}).items()})
    lines = [*report_heading(cfg, result.records), ""]
    if unverified:
        lines += [f"**UNVERIFIED INPUT**: read from a local copy whose checksum differs from the manifest's: "
                  f"{', '.join(unverified)}. These numbers are not of the published data.", ""]
    lines += [
             f"- segmenter: `{cfg.segmenter._target_}`", f"- {settings.describe()}",
             f"- seed: {cfg.seed}; git commit: `{git_commit()}`",
             "- records (one per episode, with parameters, data checksum, status, runtime): "
             "[records.jsonl](records.jsonl); all scalar results: [results.csv](results.csv); "
             "resolved config: [config.yaml](config.yaml)", ""]
    lines += ["## Fig. 13 table (ours / paper / ours - paper)", "", format_table_markdown(table, settings),
              "CSV: [table.csv](table.csv)", ""]
    if not curves.empty:
        headline = headline_curves(curves, cfg)
        pivot = headline.pivot_table(index="tolerance", columns=["episode", "rule"], values="similarity", sort=False)
        pivot.columns = [f"{e} ({r})" for e, r in pivot.columns]
        if "random_similarity_mean" in headline:
            chance = headline[headline["rule"] == str(cfg.matching.rule)].pivot_table(
                index="tolerance", columns="episode", values="random_similarity_mean", sort=False)
            chance.columns = [f"{e} random mean" for e in chance.columns]
            pivot = pivot.join(chance)
        lines += [f"## Similarity (%) against tolerance (reading {_reading(cfg)})", "",
                  "The random mean is the chance level: the mean similarity of random splits with the "
                  "same number of segments (every reading and its 95% band: the CSV).", ""]
        lines += markdown_table(["tolerance (frames)", *pivot.columns],
                                ([tau, *("" if pd.isna(v) else f"{100 * v:.2f}" for v in row)] for tau, row in pivot.iterrows()))
        lines += ["", "CSV: [tolerance_curve.csv](tolerance_curve.csv)", ""]
        for p in figures.get("tolerance", []):
            lines += [f"![similarity against tolerance]({_rel(p, out)})", ""]
    lines += explanation
    lines += ["## Episodes", ""]
    for o in result.outcomes:
        r = o.record
        lines.append(f"### {r['dataset']} {r['episode']}: {r['status']}")
        if r.get("error"):
            lines.append(f"\n{r['error']}\n")
        if describe_provenance(r.get("provenance") or {}):
            lines.append(f"\nData: {describe_provenance(r['provenance'])}\n")
        if r["status"] == "success":
            lines.append(f"\n{r.get('n_segments')} segments, {fit_time(r)}; data checksum `{r.get('data_checksum')}`\n")
            if r.get("random_similarity_mean") is not None and r.get("similarity") is not None:
                lines.append(f"Similarity {100 * r['similarity']:.2f}% ({r.get('reading')}); chance with the same "
                             f"{r.get('n_segments')} segments: uniform {100 * r['uniform_similarity']:.2f}%, random "
                             f"{100 * r['random_similarity_mean']:.2f}% (95% of {r.get('chance_draws')} random splits "
                             f"in [{100 * r['random_similarity_low']:.2f}, {100 * r['random_similarity_high']:.2f}]); "
                             f"lift {100 * r['similarity_lift']:+.2f} points, p = {r['similarity_p_value']:.3g}.\n")
            fitted = o.segmentation.segmenter if o.segmentation is not None else None
            notes = getattr(fitted, "report_notes", None)  # the segmenter's own (Segmenter.report_notes)
            for note in (notes() if callable(notes) else []):
                lines.append(f"{note}\n")
        for p in figures.get(r["episode"], []):
            if p.suffix == ".png":
                lines.append(f"![{p.stem}]({_rel(p, out)})")
            else:
                lines.append(f"- [{p.name}]({_rel(p, out)})")
        lines.append("")
    lines += [f"Wall time of the run that wrote this report: {result.wall_time_s:.1f} s "
              "(to the start of the report stage)."]
    return "\n".join(lines) + "\n"
