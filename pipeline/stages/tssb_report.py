"""The TSSB report (``experiment.aggregate.kind: tssb``): the benchmark's published table beside ours.

After a sweep of segmenters over the TSSB series, this section of the sweep's index.md gives

1. for each published sheet (``unknown``: the number of change points learned, ``known``: given),
   the published table beside ours: mean covering, mean rank and wins & ties, over the series we
   ran. Ranks are as the benchmark's authors computed them: per series, pandas'
   ``rank(method="min")`` of higher covering first across the sheet's methods; a win is rank 1,
   ties included. Our difference is paired: the mean of ours minus published over the series
   where ours succeeded. Ours are ranked in the same field, our covering in place of the published one
   of the method we ran (the other published methods keep theirs); a method of ours with no
   published column (the zero baseline) is ranked as one more column of that field. A series where
   our method failed ranks last there and is left out of its mean covering (``failed`` counts them);
2. ours minus published per method and per series (``tssb_per_series.csv``; the largest
   differences in the Markdown);
3. a scatter of ours against published per series (``tssb_scatter.png``);
4. a paragraph generated from these numbers: which methods reproduce the published mean within
   ``experiment.tssb.margin``, and for those that do not, the series that move the mean most.

Which of our segmenters stands for which published column is configuration
(``experiment.tssb.methods``: ``<segmenter>: {sheet: unknown|known|null, published: <column>|null}``);
a segmenter of the sweep that it does not name is shown as not published.
The sheets are data in ``evaluation/tssb_published/`` (SOURCE.md), checked by sha256 and shape
before they are read.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from evaluation.tables import markdown_table
from pipeline import PROJECT_ROOT
from pipeline.atomic import atomic_write_text
from pipeline.errors import ConfigError, DataFormatError

PUBLISHED_DIR = PROJECT_ROOT / "evaluation" / "tssb_published"
#: sheet -> (file in :data:`PUBLISHED_DIR`, sha256 of the benchmark's bytes, what it is).
PUBLISHED_SHEETS = {
    "unknown": ("segmentation_covering_unknown.csv",
                "f2aa91293d0e5224860a8d11ede72da61884e541433f7ff03ff20ef96de4ed52",
                "the number of change points learned"),
    "known": ("segmentation_covering_known.csv",
              "862f8124a55b3c11d5c2e04cf03d69de065bf2318d5bea0cb7d72f30499ee08b",
              "the number of change points given"),
}
#: Series in the benchmark (and rows of each sheet).
N_SERIES = 75
#: How far our mean covering may be from the published one and still "reproduce" (default).
DEFAULT_MARGIN = 0.02


def load_published(sheet: str, directory: Path = PUBLISHED_DIR) -> pd.DataFrame:
    """One published sheet: covering per series (index ``dataset``), one column per method.

    Raises
    ------
    DataFormatError
        The file's bytes are not the benchmark's (sha256), it lacks the ``dataset`` column, a
        series appears twice, the sheet does not hold 75 series, or a value is not a covering
        (a number in [0, 1]).
    """
    if sheet not in PUBLISHED_SHEETS:
        raise ValueError(f"sheet {sheet!r} is not one of {', '.join(PUBLISHED_SHEETS)}")
    name, sha, _ = PUBLISHED_SHEETS[sheet]
    path = Path(directory) / name
    data = path.read_bytes()
    found = hashlib.sha256(data).hexdigest()
    if found != sha:
        raise DataFormatError(path, f"sha256 {found} is not the published sheet's {sha}; restore it from "
                              "ermshaua/time-series-segmentation-benchmark@e0c7a1f (tssb/notebooks/), see SOURCE.md")
    frame = pd.read_csv(path)
    if frame.columns[0] != "dataset":
        raise DataFormatError(path, f"the first column is {frame.columns[0]!r}, expected 'dataset'", line=1)
    dup = frame["dataset"].duplicated()
    if dup.any():
        k = int(np.flatnonzero(dup)[0])
        raise DataFormatError(path, f"series {frame['dataset'][k]!r} appears twice", line=k + 2)
    if len(frame) != N_SERIES:
        raise DataFormatError(path, f"{len(frame)} series, expected the benchmark's {N_SERIES}")
    values = frame.set_index("dataset")
    numbers = values.apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        bad = ~((numbers >= 0) & (numbers <= 1))  # NaN (not a number, or empty) is bad too
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        raise DataFormatError(path, f"{values.iloc[row, col]!r} is not a covering (a number in [0, 1])",
                              line=row + 2, column=values.columns[col])
    return values.astype(float)


@dataclass(frozen=True)
class Method:
    """One of our segmenters and the published column it stands beside (None: not published)."""

    segmenter: str
    sheet: str | None
    published: str | None


def methods_from_config(config) -> list[Method]:
    """``experiment.tssb.methods`` checked: each sheet a known one, each published column in it,
    no column claimed twice in a sheet. Raises :class:`ConfigError` naming the key."""
    spec = ((config.experiment.get("tssb") or {}).get("methods")) or {}
    out, claimed = [], {}
    for seg, entry in spec.items():
        key = f"experiment.tssb.methods.{seg}"
        entry = entry or {}
        sheet, column = entry.get("sheet"), entry.get("published")
        if (sheet is None) != (column is None):
            raise ConfigError(key, f"sheet={sheet!r}, published={column!r}: give both, or neither (not published)")
        if sheet is not None:
            if sheet not in PUBLISHED_SHEETS:
                raise ConfigError(f"{key}.sheet", f"{sheet!r} is not one of {', '.join(PUBLISHED_SHEETS)}")
            columns = list(load_published(sheet).columns)
            if column not in columns:
                raise ConfigError(f"{key}.published", f"{column!r} is not a method of the {sheet} sheet; it has "
                                  f"{', '.join(columns)}")
            if (sheet, column) in claimed:
                raise ConfigError(f"{key}.published", f"{column} of the {sheet} sheet is already "
                                  f"{claimed[sheet, column]}'s; one segmenter per published column")
            claimed[sheet, column] = seg
        out.append(Method(str(seg), sheet, column))
    return out


def our_covering(frame: pd.DataFrame) -> pd.DataFrame:
    """Covering per series (index) and segmenter (columns); NaN where the run did not succeed."""
    ok = frame.assign(covering=pd.to_numeric(frame["covering"], errors="coerce")
                      .where(frame["status"] == "success"))
    table = ok.pivot_table(index="episode", columns="segmenter", values="covering", aggfunc="first", dropna=False)
    series = list(dict.fromkeys(frame["episode"].astype(str)))
    return table.reindex(index=series, columns=list(dict.fromkeys(frame["segmenter"])))


def _ranks(field: pd.DataFrame) -> pd.DataFrame:
    # The benchmark's rule: higher covering first, ties share the smallest rank; a missing value
    # (a failed run of ours) ranks last.
    return field.rank(axis=1, method="min", ascending=False, na_option="bottom")


def side_by_side(published: pd.DataFrame, ours: pd.DataFrame, methods: list[Method]) -> pd.DataFrame:
    """The published table beside ours over the series both have (see the module docstring).

    Parameters
    ----------
    published : DataFrame
        One sheet (:func:`load_published`).
    ours : DataFrame
        :func:`our_covering`.
    methods : list of Method
        Ours that stand beside a column of this sheet, and ours not published (ranked as an extra
        column); others are ignored.

    Returns
    -------
    DataFrame
        One row per published method (in the sheet's order of mean rank), then our unpublished
        ones: ``method``, ``segmenter``, ``series``, ``published_covering``, ``covering``,
        ``difference``, ``published_mean_rank``, ``mean_rank``, ``published_wins``, ``wins``, ``failed``.
    """
    series = [s for s in ours.index if s in published.index]
    pub = published.loc[series]
    pub_rank = _ranks(pub)
    beside = {m.published: m.segmenter for m in methods if m.published in pub.columns and m.segmenter in ours}
    field = pub.copy()
    for column, seg in beside.items():
        field[column] = ours.loc[series, seg]
    rank = _ranks(field)
    rows = []
    for column in pub_rank.mean().sort_values(kind="stable").index:
        seg = beside.get(column)
        row = {"method": column, "segmenter": seg or "", "series": len(series),
               "published_covering": pub[column].mean(), "published_mean_rank": pub_rank[column].mean(),
               "published_wins": int((pub_rank[column] == 1).sum())}
        if seg is not None:
            # Paired: over the series where ours succeeded (all of them, when none failed).
            row.update(covering=field[column].mean(), difference=(field[column] - pub[column]).mean(),
                       mean_rank=rank[column].mean(), wins=int((rank[column] == 1).sum()),
                       failed=int(field[column].isna().sum()))
        rows.append(row)
    for m in methods:
        if m.published is None and m.segmenter in ours:
            extra = _ranks(field.assign(**{f"ours:{m.segmenter}": ours.loc[series, m.segmenter]}))
            col = ours.loc[series, m.segmenter]
            rows.append({"method": f"({m.segmenter}, not published)", "segmenter": m.segmenter, "series": len(series),
                         "covering": col.mean(), "mean_rank": extra[f"ours:{m.segmenter}"].mean(),
                         "wins": int((extra[f"ours:{m.segmenter}"] == 1).sum()), "failed": int(col.isna().sum())})
    columns = ["method", "segmenter", "series", "published_covering", "covering", "difference", "published_mean_rank",
               "mean_rank", "published_wins", "wins", "failed"]
    return pd.DataFrame(rows).reindex(columns=columns)


def per_series(published: dict[str, pd.DataFrame], ours: pd.DataFrame, methods: list[Method]) -> pd.DataFrame:
    """Ours minus published, one row per (series, method of ours with a published column)."""
    rows = []
    for m in methods:
        if m.published is None or m.segmenter not in ours:
            continue
        sheet = published[m.sheet]
        for s in ours.index:
            if s in sheet.index:
                value, theirs = ours.at[s, m.segmenter], sheet.at[s, m.published]
                rows.append({"series": s, "segmenter": m.segmenter, "sheet": m.sheet, "published_method": m.published,
                             "covering": value, "published_covering": theirs, "difference": value - theirs})
    return pd.DataFrame(rows, columns=["series", "segmenter", "sheet", "published_method", "covering",
                                       "published_covering", "difference"])


def reproduction_paragraph(tables: dict[str, pd.DataFrame], diffs: pd.DataFrame, margin: float,
                           n_movers: int = 3) -> str:
    """Which methods reproduce the published mean covering within ``margin``, and for each that
    does not, the series that move its mean most (their share of the difference)."""
    sentences = []
    for sheet, table in tables.items():
        for _, row in table[table["segmenter"].astype(bool) & table["published_covering"].notna()].iterrows():
            seg, d, n = row["segmenter"], row["difference"], int(row["series"])
            head = (f"{row['method']} ({seg}, number of change points {'learned' if sheet == 'unknown' else 'given'}): "
                    f"mean covering {row['covering']:.4f} against the published {row['published_covering']:.4f} over "
                    f"{n} series, a difference of {_signed(d, 4)}")
            k = int(row["failed"])
            failed = (f" (ours failed on {k} series, left out of our mean and of the paired difference)"
                      if k else "")
            if pd.isna(d):
                sentences.append(f"{head}: no series succeeded{failed}.")
            elif abs(d) <= margin:
                sentences.append(f"{head}, which reproduces it within {margin:g}{failed}.")
            else:
                mine = diffs[(diffs["segmenter"] == seg) & (diffs["sheet"] == sheet)].dropna(subset=["difference"])
                moved = mine[mine["difference"] != 0]
                movers = moved.reindex(moved["difference"].abs().sort_values(ascending=False).index).head(n_movers)
                listed = ", ".join(f"{r.series} ({r.covering:.3f} against {r.published_covering:.3f})"
                                   for r in movers.itertuples())
                share = movers["difference"].sum() / max(len(mine), 1)
                sentences.append(f"{head}, which does not reproduce it within {margin:g}{failed}. The series that move "
                                 f"it most: {listed}; together {_signed(share, 4)} of the {_signed(d, 4)}.")
    for table in tables.values():
        for _, row in table[table["published_covering"].isna()].iterrows():
            sentences.append(f"{row['segmenter']} (not in the published sheets) has mean covering "
                             f"{row['covering']:.4f} over {int(row['series'])} series.")
    return " ".join(sentences)


#: Two coverings agree when within this much: the published sheets give 3 decimals.
SHEET_PRECISION = 0.0015


def agreement_with_unpublished(published: pd.DataFrame, ours: pd.DataFrame, methods: list[Method]) -> str:
    """For each method of ours without a published column (the zero baseline): on how many series
    each published method scores as it does (within :data:`SHEET_PRECISION`). A published method
    that matches the zero baseline on a series predicted no change point there, or one that
    splits it no better."""
    sentences = []
    for m in methods:
        if m.published is not None or m.segmenter not in ours:
            continue
        series = [s for s in ours.index if s in published.index and not pd.isna(ours.at[s, m.segmenter])]
        if not series:
            continue
        same = (published.loc[series].sub(ours.loc[series, m.segmenter], axis=0).abs() <= SHEET_PRECISION).sum()
        listed = ", ".join(f"{c} on {int(n)}" for c, n in same.sort_values(ascending=False, kind="stable").items())
        sentences.append(f"Published methods that score as {m.segmenter} does (within {SHEET_PRECISION:g}, the sheets' "
                         f"precision), of {len(series)} series: {listed}.")
    return " ".join(sentences)


def _signed(v: float, decimals: int) -> str:
    """``v`` with its sign, rounded; a value that rounds to zero is +0 (never -0.00)."""
    return f"{round(v, decimals) + 0.0:+.{decimals}f}"


def _percent(v) -> str:
    return "" if pd.isna(v) else f"{100 * v:.2f}%"


def _number(v, fmt: str) -> str:
    return "" if pd.isna(v) else format(v, fmt)


def table_markdown(table: pd.DataFrame) -> list[str]:
    """The side-by-side table in the README's units (covering in %, rank to 0.1, wins of N)."""
    header = ["method", "ours", "published mean covering", "our mean covering", "ours - published",
              "published mean rank", "our mean rank", "published wins & ties", "our wins & ties", "failed"]
    rows = []
    for r in table.itertuples():
        n = int(r.series)
        rows.append([r.method, r.segmenter, _percent(r.published_covering), _percent(r.covering),
                     "" if pd.isna(r.difference) else f"{_signed(100 * r.difference, 2)} points",
                     _number(r.published_mean_rank, ".1f"), _number(r.mean_rank, ".1f"),
                     "" if pd.isna(r.published_wins) else f"{int(r.published_wins)}/{n}",
                     "" if pd.isna(r.wins) else f"{int(r.wins)}/{n}",
                     "" if pd.isna(r.failed) else str(int(r.failed))])
    return markdown_table(header, rows)


def plot_scatter(diffs: pd.DataFrame, path: Path, dpi: int = 120, n_labels: int = 3) -> Path:
    """Ours against published covering per series, one panel per method, the diagonal drawn and
    the series furthest from it named."""
    from pipeline.plotting import plt, save_figure

    keys = list(dict.fromkeys(zip(diffs["segmenter"], diffs["sheet"])))
    fig, axes = plt.subplots(1, max(len(keys), 1), figsize=(4.2 * max(len(keys), 1), 4.4), squeeze=False,
                             layout="constrained")
    for ax, (seg, sheet) in zip(axes[0], keys):
        sub = diffs[(diffs["segmenter"] == seg) & (diffs["sheet"] == sheet)]
        ax.plot([0, 1], [0, 1], color="0.6", lw=1)
        ax.scatter(sub["published_covering"], sub["covering"], s=14, color="tab:blue")
        for r in sub.reindex(sub["difference"].abs().sort_values(ascending=False).index).head(n_labels).itertuples():
            if not pd.isna(r.covering):
                ax.annotate(r.series, (r.published_covering, r.covering), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.set(xlim=(0, 1.02), ylim=(0, 1.02), aspect="equal", xlabel=f"published covering ({sub['published_method'].iloc[0]}, {sheet})",
               ylabel=f"our covering ({seg})", title=f"{seg}: {len(sub)} series")
        ax.grid(alpha=0.3)
    fig.suptitle("TSSB: our covering against the published one, per series")
    return save_figure(fig, path, dpi)


def tssb_section(root: Path, frame: pd.DataFrame, config) -> list[str]:
    """The report's lines (see the module docstring); writes tssb_table_<sheet>.csv,
    tssb_per_series.csv and tssb_scatter.png into ``root``."""
    methods = methods_from_config(config)
    named = {m.segmenter for m in methods}  # a segmenter of the sweep named nowhere: not published
    methods += [Method(str(seg), None, None) for seg in dict.fromkeys(frame["segmenter"]) if seg not in named]
    margin = float((config.experiment.get("tssb") or {}).get("margin", DEFAULT_MARGIN))
    ours = our_covering(frame)
    # A sheet's table where a method of ours that stands beside one of its columns ran.
    sheets = [s for s in PUBLISHED_SHEETS if any(m.sheet == s and m.segmenter in ours for m in methods)] or ["unknown"]
    published = {s: load_published(s) for s in sheets}
    unpublished = [m for m in methods if m.published is None]
    tables = {s: side_by_side(published[s], ours, [m for m in methods if m.sheet == s]
                              + (unpublished if s == sheets[0] else [])) for s in sheets}
    diffs = per_series(published, ours, methods)
    lines = ["## TSSB: the published table beside ours", "",
             "Covering (van den Burg & Williams 2020, eq. 2) per series, averaged; mean rank per series with "
             "pandas' rank(method=\"min\") of higher covering first across the sheet's methods, ours in place of "
             "the published method it stands beside; wins & ties = series ranked 1. Published: the benchmark's "
             "sheets (evaluation/tssb_published/, SOURCE.md) over the same series.", ""]
    for sheet in sheets:
        table = tables[sheet]
        atomic_write_text(root / f"tssb_table_{sheet}.csv", table.to_csv(index=False))
        lines += [f"### Number of change points {PUBLISHED_SHEETS[sheet][2].removeprefix('the number of change points ')}"
                  f" ({PUBLISHED_SHEETS[sheet][0]})", "", *table_markdown(table), "",
                  f"CSV: [tssb_table_{sheet}.csv](tssb_table_{sheet}.csv)", ""]
    lines += ["### Reproduced?", "", reproduction_paragraph(tables, diffs, margin), ""]
    agreement = agreement_with_unpublished(published[sheets[0]], ours, methods)
    if agreement:
        lines += [agreement, ""]
    atomic_write_text(root / "tssb_per_series.csv", diffs.to_csv(index=False))
    lines += ["### Ours minus published, per series", "",
              "The five largest differences per method; every series in "
              "[tssb_per_series.csv](tssb_per_series.csv).", ""]
    shown = (diffs.assign(size=diffs["difference"].abs()).sort_values(["segmenter", "size"], ascending=[True, False])
             .groupby(["segmenter", "sheet"], sort=False).head(5))
    lines += markdown_table(["series", "ours", "sheet", "published method", "our covering", "published covering",
                             "ours - published"],
                            ([r.series, r.segmenter, r.sheet, r.published_method, _number(r.covering, ".3f"),
                              _number(r.published_covering, ".3f"), _number(r.difference, "+.3f")]
                             for r in shown.itertuples()))
    lines.append("")
    if len(diffs):
        plot_scatter(diffs, root / "tssb_scatter.png", int(config.report.get("dpi", 120)))
        lines += ["![our covering against the published one, per series](tssb_scatter.png)", ""]
    bad = frame[~frame["status"].isin(["success", "labels_only"])]
    if len(bad):
        lines += ["### Failures and timeouts", "",
                  *markdown_table(["series", "segmenter", "status", "error"],
                                  ([r.episode, r.segmenter, r.status, "" if pd.isna(r.error) else r.error]
                                   for r in bad.itertuples())), ""]
    return lines
