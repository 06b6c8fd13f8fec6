"""The Fig. 13 table: one row per episode, our values beside the paper's and the differences.

Quantities (Fig. 13 of Lee et al. 2012): frames; the PCA dimension D' selected and its
cumulative explained-variance ratio; the number of basis skills found; the number of reference
segments and how many of them are short (the paper's "1-2 frames long"; here: shorter than
``min_length``); the similar basis skills; similarity = similar / (reference - short), in percent;
the mean start/end offset of the similar pairs (see :attr:`MatchResult.mean_offset`).

The paper's values live in one data file, ``evaluation/paper_fig13.csv``, read by
:func:`load_paper_fig13`.

Beside them, without a paper counterpart, the chance columns of every reading of "similar"
(:data:`evaluation.matching.READINGS`, :mod:`evaluation.controls`), in percent:
``similarity_percent_<reading>`` (ours), ``uniform_similarity_percent_<reading>``,
``random_similarity_percent_<reading>_mean|low|high``, ``lift_points_<reading>`` (ours - random
mean, in points) and ``p_value_<reading>`` (:func:`reading_columns`); the Markdown puts them in a
second table, one row per (episode, reading). A third table shows boundary F1, covering and the
Hausdorff distance beside the same controls (columns named as in the record:
:func:`metric_columns`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import pandas as pd

from evaluation.controls import control_fields, similarity_metric
from evaluation.matching import READINGS, MatchResult
from evaluation.segments import ReferenceSegments
from evaluation.errors import DataFormatError
from evaluation.metrics.registry import METRICS, report_metrics

PAPER_FIG13_CSV = Path(__file__).with_name("paper_fig13.csv")
#: The tolerance range (frames) of the paper's similarity: segments are "similar when timing
#: differences of starting and ending points ... are allowed the averaged 3~4 frames".
PAPER_TOLERANCE_FRAMES = (3, 4)
#: The dataset of the paper's Fig. 13: only its episodes are compared with the paper's values.
PAPER_DATASET = "tum_kitchen"


def paper_similarity_percent(paper: pd.DataFrame, dataset: str | None, episode) -> float | None:
    """The paper's Fig. 13 similarity (%) of ``episode`` of ``dataset``; None where the paper
    reports none (another dataset, or an episode outside Fig. 13). ``paper``: :func:`load_paper_fig13`."""
    episode = str(episode)
    if dataset != PAPER_DATASET or episode not in paper.index:
        return None
    return float(paper.at[episode, "similarity_percent"])

#: (column, label in the Markdown table, decimals) of every Fig. 13 quantity, in Fig. 13 order.
QUANTITIES: tuple[tuple[str, str, int], ...] = (
    ("frames", "frames", 0),
    ("pca_dims", "PCA dimensions D'", 0),
    ("cumulative_ratio", "cumulative eigenvalue ratio", 3),
    ("basis_skills", "basis skills", 0),
    ("reference_segments", "reference segments", 0),
    ("short_segments", "of them short", 0),
    ("similar", "similar basis skills", 0),
    ("similarity_percent", "similarity %", 2),
    ("mean_offset", "mean offset (frames)", 2),
)
QUANTITY_COLUMNS = tuple(q for q, _, _ in QUANTITIES)


def reading_columns(reading: str) -> dict[str, str]:
    """The table's chance columns of one reading: ``ours, uniform, mean, low, high, lift, p_value``."""
    return {"ours": f"similarity_percent_{reading}", "uniform": f"uniform_similarity_percent_{reading}",
            "mean": f"random_similarity_percent_{reading}_mean", "low": f"random_similarity_percent_{reading}_low",
            "high": f"random_similarity_percent_{reading}_high", "lift": f"lift_points_{reading}",
            "p_value": f"p_value_{reading}"}


def other_metrics() -> tuple[tuple[str, str, int], ...]:
    """The metrics of the third table: (record name, label, decimals) of every metric the registry
    shows in the report (:func:`evaluation.metrics.registry.report_metrics`), e.g. boundary F1 and
    covering (fractions), the Hausdorff distance (frames, lower is better), the difference in
    segment counts (no control: the controls have our number of segments)."""
    return tuple((m.name, m.label, m.decimals) for m in report_metrics())


def metric_columns(metric: str) -> dict[str, str]:
    """The table's columns of another metric, named as in the record: ``ours`` and, for a
    metric with chance controls, ``uniform, mean, low, high, lift, p_value``
    (:func:`evaluation.controls.control_fields`)."""
    m = METRICS.get(metric)
    if m is not None and not m.controlled:
        return {"ours": metric}
    fields = control_fields(metric)
    return {"ours": metric, **{k: fields[k] for k in ("uniform", "mean", "low", "high", "lift", "p_value")}}


#: Every chance column, reading by reading, then metric by metric (no paper counterpart).
def chance_columns() -> tuple[str, ...]:
    """Every column beside the paper's quantities: reading by reading, then metric by metric."""
    return (tuple(c for r in READINGS for c in reading_columns(r).values())
            + tuple(c for m, _, _ in other_metrics() for c in metric_columns(m).values()))


#: :func:`chance_columns` of the built-in metrics (a metric registered later is in the function's answer).
CHANCE_COLUMNS = chance_columns()


@dataclass(frozen=True)
class TableSettings:
    """What produced a table: reference stream choice, short-segment filter, matching, and the
    chance controls (``reading``: the headline reading; ``chance_draws``: random draws R)."""

    streams: str
    min_length: int
    tolerance: int | None
    rule: str | None
    reading: str | None = None
    chance_draws: int | None = None
    #: The dataset the table is about; the paper's Fig. 13 is of TUM Kitchen (None: TUM Kitchen).
    dataset: str | None = None

    def title(self) -> str:
        if self.dataset in (None, PAPER_DATASET):
            return "Fig. 13 reproduction."
        return (f"A Fig. 13-style table of {self.dataset} (the paper's Fig. 13 is of TUM Kitchen; "
                "its columns stay blank here).")

    def describe(self) -> str:
        tol = "n/a" if self.tolerance is None else f"{self.tolerance} frames"
        text = (f"reference streams: {self.streams}; short = shorter than {self.min_length} frames; "
                f"tolerance: {tol}; matching rule: {self.rule or 'n/a'}")
        if self.reading:
            text += f"; headline reading of similar: {self.reading}"
        if self.chance_draws is not None:
            text += f"; random control: at least {self.chance_draws} draws"
        return text


def load_paper_fig13(path: str | Path = PAPER_FIG13_CSV) -> pd.DataFrame:
    """The paper's Fig. 13 values, indexed by episode, columns :data:`QUANTITY_COLUMNS`.

    The file is checked: every quantity column present, episodes unique, and each similarity
    consistent with ``similar / (reference_segments - short_segments)`` (to the 0.01 the paper
    prints; 0-2's 89.79 is 44/49 = 89.796 cut, not rounded).
    """
    path = Path(path)
    df = pd.read_csv(path, comment="#", dtype={"episode": str})
    missing = [c for c in ("episode",) + QUANTITY_COLUMNS if c not in df.columns]
    if missing:
        raise DataFormatError(path, f"missing columns {missing}; the header must name {('episode',) + QUANTITY_COLUMNS}")
    header_line = 1 + sum(1 for line in path.read_text().splitlines() if line.startswith("#"))
    dup = df["episode"].duplicated()
    if dup.any():
        k = int(np.flatnonzero(dup)[0])
        raise DataFormatError(path, f"episode {df.episode[k]!r} appears twice", line=header_line + 1 + k)
    implied = 100 * df.similar / (df.reference_segments - df.short_segments)
    bad = (implied - df.similarity_percent).abs() >= 0.01 + 1e-9
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DataFormatError(
            path, f"similarity_percent {df.similarity_percent[k]} of episode {df.episode[k]} is not "
            f"similar / (reference_segments - short_segments) = {implied[k]:.3f}",
            line=header_line + 1 + k, column="similarity_percent",
        )
    return df.set_index("episode")[list(QUANTITY_COLUMNS)].astype(float)


def fig13_row_from_record(record: Mapping) -> dict:
    """One row of the table from one run record (a mapping as in ``records.jsonl``): the
    reference columns always (when the record has them); ours where a segmentation was
    evaluated; the chance columns (:func:`record_chance_columns`); ``note``: the error or
    status of a record that is not a success. The one row builder: :func:`fig13_row` and the
    reports both go through it."""
    r = record
    if "n_reference_all" not in r:
        return {"episode": str(r["episode"]), "note": r.get("error") or r["status"]}
    row = {"episode": str(r["episode"]), "frames": r.get("frames"), "reference_segments": r["n_reference_all"],
           "short_segments": r["n_reference_short"],
           "note": "" if r["status"] == "success" else (r.get("error") or r["status"])}
    if r["status"] == "success" and "n_similar" in r:
        row.update(pca_dims=r.get("n_dims"), cumulative_ratio=r.get("cumulative_ratio"),
                   basis_skills=r.get("n_segments"), similar=r["n_similar"],
                   similarity_percent=None if r.get("similarity") is None else 100 * r["similarity"],
                   mean_offset=r.get("mean_offset"))
        row.update(record_chance_columns(r))
    return row


def record_chance_columns(record: Mapping) -> dict:
    """The table's chance columns of one record: per reading in percent and points
    (:func:`reading_columns`), and every other metric as in the record (:func:`metric_columns`)."""
    out = {}
    for reading in READINGS:
        metric = similarity_metric(reading)
        if record.get(metric) is None:
            continue
        c, f = reading_columns(reading), control_fields(metric)
        for key, value in (("ours", record.get(metric)), ("uniform", record.get(f["uniform"])),
                           ("mean", record.get(f["mean"])), ("low", record.get(f["low"])),
                           ("high", record.get(f["high"])), ("lift", record.get(f["lift"]))):
            out[c[key]] = None if value is None else 100 * value
        out[c["p_value"]] = record.get(f["p_value"])
    for metric, _, _ in other_metrics():
        if record.get(metric) is not None:
            out.update({name: record.get(name) for name in metric_columns(metric).values()})
    return out


def fig13_row(
    episode: str,
    reference: ReferenceSegments,
    match: MatchResult | None = None,
    *,
    n_frames: int | None = None,
    pca_dims: int | None = None,
    cumulative_ratio: float | None = None,
    note: str = "",
    chance: Mapping[str, float] | None = None,
) -> dict:
    """One row of the table from an episode's reference segments and, when there is one, the
    match of its basis skills (``match_segments(reference.kept, skills, ...)``); ``chance``: any
    of :func:`chance_columns` (see :func:`reading_columns`). The fields are put into a record
    and built by :func:`fig13_row_from_record`."""
    if match is not None and match.n_reference != len(reference.kept):
        raise ValueError(
            f"episode {episode}: the match has {match.n_reference} reference segments but the "
            f"reference keeps {len(reference.kept)}; match against reference.kept"
        )
    record = {"episode": str(episode), "status": "success" if match is not None else "labels_only",
              "frames": reference.all.n_frames if n_frames is None else n_frames,
              "n_reference_all": len(reference.all), "n_reference_short": reference.n_short,
              "n_dims": pca_dims, "cumulative_ratio": cumulative_ratio}
    if match is not None:
        record.update(n_segments=match.n_predicted, n_similar=match.n_similar, similarity=match.similarity,
                      mean_offset=match.mean_offset)
    row = fig13_row_from_record(record)
    row.update(pca_dims=pca_dims, cumulative_ratio=cumulative_ratio, note=note, **(chance or {}))
    return row


def build_fig13_table(rows: Iterable[Mapping], paper: pd.DataFrame | None = None) -> pd.DataFrame:
    """The Fig. 13 table.

    Parameters
    ----------
    rows : iterable of mapping
        One per episode: ``episode`` and any of :data:`QUANTITY_COLUMNS` (missing or None =
        not available), optionally ``note`` (why something is missing). See :func:`fig13_row`.
    paper : DataFrame, optional
        The paper's values (default :func:`load_paper_fig13`).

    Returns
    -------
    pandas.DataFrame
        One row per episode, in the given order: ``episode``; for every quantity ``q`` the
        columns ``q`` (ours), ``paper_q`` and ``diff_q`` (ours - paper; NaN where either is
        missing); ``status`` (``complete``, ``partial`` or ``empty``: how many of our quantities
        are present) and ``note``.
    """
    paper = load_paper_fig13() if paper is None else paper
    extra = chance_columns()
    records = []
    for k, row in enumerate(rows):
        unknown = set(row) - {"episode", "note", *QUANTITY_COLUMNS, *extra}
        if unknown:
            raise ValueError(f"row {k}: unknown keys {sorted(unknown)}; allowed: episode, note, "
                             f"{', '.join(QUANTITY_COLUMNS)} and the chance columns {', '.join(extra)}")
        if "episode" not in row:
            raise ValueError(f"row {k} has no 'episode'")
        ep = str(row["episode"])
        rec: dict = {"episode": ep}
        present = 0
        for q in QUANTITY_COLUMNS:
            ours = _number(row.get(q))
            theirs = float(paper.at[ep, q]) if ep in paper.index else math.nan
            present += not math.isnan(ours)
            rec[q], rec[f"paper_{q}"], rec[f"diff_{q}"] = ours, theirs, ours - theirs
        for c in extra:
            rec[c] = _number(row.get(c))
        rec["status"] = "complete" if present == len(QUANTITY_COLUMNS) else ("partial" if present else "empty")
        rec["note"] = str(row.get("note") or "")
        records.append(rec)
    columns = (["episode"] + [f"{p}{q}" for q in QUANTITY_COLUMNS for p in ("", "paper_", "diff_")]
               + list(extra) + ["status", "note"])
    return pd.DataFrame(records, columns=columns)


def _number(value) -> float:
    return math.nan if value is None else float(value)


#: The Fig. 13 quantities that are counts (0 decimals): written as integers, never ``1241.0``.
COUNT_QUANTITIES = tuple(q for q, _, decimals in QUANTITIES if decimals == 0)


def counts_as_integers(df: pd.DataFrame, columns) -> pd.DataFrame:
    """``df`` with each of ``columns`` (those present) as pandas' nullable integer type, so a
    count is written ``1241``, and a missing one stays blank. A column holding a non-integral
    value is left as it is (it is not a count)."""
    out = df.copy()
    for c in columns:
        if c not in out:
            continue
        values = pd.to_numeric(out[c], errors="coerce")
        present = values.dropna()
        if len(present) == len(out[c].dropna()) and (present == present.round()).all():
            out[c] = values.round().astype("Int64")
    return out


def format_table_csv(df: pd.DataFrame, settings: TableSettings) -> str:
    """The table as CSV text (full precision; counts as integers), with the settings as the last
    six columns (streams, min_length, tolerance, rule, reading, chance_draws)."""
    counts = [f"{p}{q}" for q in COUNT_QUANTITIES for p in ("", "paper_", "diff_")]
    out = counts_as_integers(df, counts).assign(
        streams=settings.streams, min_length=settings.min_length, tolerance=settings.tolerance,
        rule=settings.rule, reading=settings.reading, chance_draws=settings.chance_draws)
    return out.to_csv(index=False)


def _cell(value: float, decimals: int, signed: bool = False) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    text = f"{value:{'+' if signed else ''}.{decimals}f}"
    return "0" if signed and float(text) == 0 else text


def markdown_cell(value) -> str:
    """A value as one Markdown table cell: on one line, its ``|`` escaped (None: blank)."""
    return "" if value is None else " ".join(str(value).split()).replace("|", "\\|")


def markdown_table(header, rows) -> list[str]:
    """The lines of a Markdown table: ``header`` (cells), the rule, and one line per row of
    ``rows`` (each an iterable of cells, already formatted; :func:`markdown_cell` keeps each on
    its line). Every Markdown table tumbench writes goes through here."""
    header = [markdown_cell(h) for h in header]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(markdown_cell(c) for c in row) + " |" for row in rows]
    return lines


def format_table_markdown(df: pd.DataFrame, settings: TableSettings) -> str:
    """The table as Markdown, laid out like Fig. 13: a row per quantity, and per episode the
    columns ours / paper / diff (ours - paper). Missing values are blank."""
    lines = [f"{settings.title()} {settings.describe()}.", ""]
    header = ["quantity"] + [f"{ep} {w}" for ep in df.episode for w in ("ours", "paper", "diff")]
    rows = []
    for q, label, decimals in QUANTITIES:
        cells = [label]
        for _, r in df.iterrows():
            cells += [_cell(r[q], decimals), _cell(r[f"paper_{q}"], decimals), _cell(r[f"diff_{q}"], decimals, True)]
        rows.append(cells)
    lines += markdown_table(header, rows)
    notes = [f"- {r.episode} ({r.status}): {r.note}" for _, r in df.iterrows() if r.note or r.status != "complete"]
    if notes:
        lines += ["", *notes]
    lines += format_readings_markdown(df, settings)
    lines += format_other_metrics_markdown(df)
    return "\n".join(lines) + "\n"


def format_readings_markdown(df: pd.DataFrame, settings: TableSettings) -> list[str]:
    """The second table: per (episode, reading), our similarity beside the uniform and random
    controls, the lift and the p-value. No lines when no row has a chance column."""
    have = [r for r in READINGS if reading_columns(r)["ours"] in df and df[reading_columns(r)["ours"]].notna().any()]
    if not have:
        return []
    level = "95%"
    lines = ["", f"Similarity (%) under each reading of \"similar\" at tolerance {settings.tolerance} frames, beside "
             f"chance: a uniform split and random splits (at least {settings.chance_draws if settings.chance_draws is not None else 'R'} "
             f"draws, more where the random mean's standard error would reach 0.5 points) with the same number of segments. Lift = ours - random mean (points); p = (1 + draws scoring "
             "at least ours) / (1 + draws).", ""]
    rows = []
    for _, r in df.iterrows():
        for reading in have:
            c = reading_columns(reading)
            if math.isnan(r[c["ours"]]):
                continue
            name = f"**{reading}** (headline)" if reading == settings.reading else reading
            interval = "" if math.isnan(r[c["low"]]) else f"[{r[c['low']]:.2f}, {r[c['high']]:.2f}]"
            rows.append([r.episode, name, _cell(r[c["ours"]], 2), _cell(r[c["uniform"]], 2), _cell(r[c["mean"]], 2),
                         interval, _cell(r[c["lift"]], 2, True), _p_cell(r[c["p_value"]])])
    return lines + markdown_table(["episode", "reading", "ours", "uniform", "random mean",
                                   f"random {level} interval", "lift (points)", "p-value"], rows)


def format_other_metrics_markdown(df: pd.DataFrame) -> list[str]:
    """The third table: boundary F1, covering and Hausdorff per episode, beside the same controls.
    No lines when no row has them."""
    have = [(m, label, d) for m, label, d in other_metrics() if m in df and df[m].notna().any()]
    if not have:
        return []
    lines = ["", "Other metrics beside the same controls (boundary F1 at the margin, covering, Hausdorff distance: "
             "lower is better, so its p-value counts the random splits at least as close; a metric without "
             "controls, such as the difference in segment counts, shows ours only).", ""]
    rows = []
    for _, r in df.iterrows():
        for metric, label, d in have:
            c = metric_columns(metric)
            if math.isnan(r[c["ours"]]):
                continue
            v = {k: r[c[k]] if k in c else math.nan for k in ("uniform", "mean", "low", "high", "lift", "p_value")}
            interval = "" if math.isnan(v["low"]) else f"[{v['low']:.{d}f}, {v['high']:.{d}f}]"
            rows.append([r.episode, label, _cell(r[c["ours"]], d), _cell(v["uniform"], d), _cell(v["mean"], d),
                         interval, _cell(v["lift"], d, True), _p_cell(v["p_value"])])
    return lines + markdown_table(["episode", "metric", "ours", "uniform", "random mean", "random 95% interval",
                                   "lift", "p-value"], rows)


def _p_cell(p: float) -> str:
    if p is None or math.isnan(p):
        return ""
    return f"{p:.4f}" if p < 0.01 else f"{p:.3f}"
