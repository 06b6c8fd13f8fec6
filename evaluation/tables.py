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

from evaluation.controls import control_fields
from evaluation.matching import READINGS, MatchResult
from evaluation.segments import ReferenceSegments
from evaluation.errors import DataFormatError

PAPER_FIG13_CSV = Path(__file__).with_name("paper_fig13.csv")
#: The tolerance range (frames) of the paper's similarity: segments are "similar when timing
#: differences of starting and ending points ... are allowed the averaged 3~4 frames".
PAPER_TOLERANCE_FRAMES = (3, 4)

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


#: The other metrics shown beside their chance level: (record name, label, decimals). Boundary F1
#: and covering are fractions, the Hausdorff distance is in frames (lower is better).
OTHER_CONTROLLED = (("boundary_f1", "boundary F1", 3), ("covering", "covering", 3),
                    ("hausdorff", "Hausdorff distance (frames)", 1))


def metric_columns(metric: str) -> dict[str, str]:
    """The table's chance columns of another metric, named as in the record:
    ``ours, uniform, mean, low, high, lift, p_value`` (:func:`evaluation.controls.control_fields`)."""
    fields = control_fields(metric)
    return {"ours": metric, **{k: fields[k] for k in ("uniform", "mean", "low", "high", "lift", "p_value")}}


#: Every chance column, reading by reading, then metric by metric (no paper counterpart).
CHANCE_COLUMNS = (tuple(c for r in READINGS for c in reading_columns(r).values())
                  + tuple(c for m, _, _ in OTHER_CONTROLLED for c in metric_columns(m).values()))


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
        if self.dataset in (None, "tum_kitchen"):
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
    of :data:`CHANCE_COLUMNS` (see :func:`reading_columns`)."""
    if match is not None and match.n_reference != len(reference.kept):
        raise ValueError(
            f"episode {episode}: the match has {match.n_reference} reference segments but the "
            f"reference keeps {len(reference.kept)}; match against reference.kept"
        )
    row = {
        "episode": str(episode),
        "frames": reference.all.n_frames if n_frames is None else n_frames,
        "pca_dims": pca_dims,
        "cumulative_ratio": cumulative_ratio,
        "reference_segments": len(reference.all),
        "short_segments": reference.n_short,
        "note": note,
    }
    if match is not None:
        row.update(basis_skills=match.n_predicted, similar=match.n_similar,
                   similarity_percent=100 * match.similarity, mean_offset=match.mean_offset)
    row.update(chance or {})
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
    records = []
    for k, row in enumerate(rows):
        unknown = set(row) - {"episode", "note", *QUANTITY_COLUMNS, *CHANCE_COLUMNS}
        if unknown:
            raise ValueError(f"row {k}: unknown keys {sorted(unknown)}; allowed: episode, note, "
                             f"{', '.join(QUANTITY_COLUMNS)} and the chance columns {', '.join(CHANCE_COLUMNS)}")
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
        for c in CHANCE_COLUMNS:
            rec[c] = _number(row.get(c))
        rec["status"] = "complete" if present == len(QUANTITY_COLUMNS) else ("partial" if present else "empty")
        rec["note"] = str(row.get("note") or "")
        records.append(rec)
    columns = (["episode"] + [f"{p}{q}" for q in QUANTITY_COLUMNS for p in ("", "paper_", "diff_")]
               + list(CHANCE_COLUMNS) + ["status", "note"])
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


def format_table_markdown(df: pd.DataFrame, settings: TableSettings) -> str:
    """The table as Markdown, laid out like Fig. 13: a row per quantity, and per episode the
    columns ours / paper / diff (ours - paper). Missing values are blank."""
    lines = [f"{settings.title()} {settings.describe()}.", ""]
    header = ["quantity"] + [f"{ep} {w}" for ep in df.episode for w in ("ours", "paper", "diff")]
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "---|" * len(header))
    for q, label, decimals in QUANTITIES:
        cells = [label]
        for _, r in df.iterrows():
            cells += [_cell(r[q], decimals), _cell(r[f"paper_{q}"], decimals), _cell(r[f"diff_{q}"], decimals, True)]
        lines.append("| " + " | ".join(cells) + " |")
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
             "at least ours) / (1 + draws).", "",
             f"| episode | reading | ours | uniform | random mean | random {level} interval | lift (points) | p-value |",
             "|---|---|---|---|---|---|---|---|"]
    for _, r in df.iterrows():
        for reading in have:
            c = reading_columns(reading)
            if math.isnan(r[c["ours"]]):
                continue
            name = f"**{reading}** (headline)" if reading == settings.reading else reading
            interval = "" if math.isnan(r[c["low"]]) else f"[{r[c['low']]:.2f}, {r[c['high']]:.2f}]"
            lines.append(f"| {r.episode} | {name} | {_cell(r[c['ours']], 2)} | {_cell(r[c['uniform']], 2)} | "
                         f"{_cell(r[c['mean']], 2)} | {interval} | {_cell(r[c['lift']], 2, True)} | "
                         f"{_p_cell(r[c['p_value']])} |")
    return lines


def format_other_metrics_markdown(df: pd.DataFrame) -> list[str]:
    """The third table: boundary F1, covering and Hausdorff per episode, beside the same controls.
    No lines when no row has them."""
    have = [(m, label, d) for m, label, d in OTHER_CONTROLLED if m in df and df[m].notna().any()]
    if not have:
        return []
    lines = ["", "Other metrics beside the same controls (boundary F1 at the margin, covering, Hausdorff distance: "
             "lower is better, so its p-value counts the random splits at least as close).", "",
             "| episode | metric | ours | uniform | random mean | random 95% interval | lift | p-value |",
             "|---|---|---|---|---|---|---|---|"]
    for _, r in df.iterrows():
        for metric, label, d in have:
            c = metric_columns(metric)
            if math.isnan(r[c["ours"]]):
                continue
            interval = "" if math.isnan(r[c["low"]]) else f"[{r[c['low']]:.{d}f}, {r[c['high']]:.{d}f}]"
            lines.append(f"| {r.episode} | {label} | {_cell(r[c['ours']], d)} | {_cell(r[c['uniform']], d)} | "
                         f"{_cell(r[c['mean']], d)} | {interval} | {_cell(r[c['lift']], d, True)} | "
                         f"{_p_cell(r[c['p_value']])} |")
    return lines


def _p_cell(p: float) -> str:
    if p is None or math.isnan(p):
        return ""
    return f"{p:.4f}" if p < 0.01 else f"{p:.3f}"
