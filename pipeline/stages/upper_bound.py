"""The Fig. 13 report's "Upper bound over the unstated choices", from a tuning sweep's records.

The reproduction study varies the paper's unstated choices one at a time. Whether *any* setting
of them could reach the paper's similarity needs their joint search, scored with the labels: the
oracle of :mod:`evaluation.tuning` over the paper's method's search space (``search`` in
``conf/segmenter/pca_bic_gmm.yaml``), per Fig. 13 episode with motion and per reading of the
similarity. It is an upper bound chosen with the labels, not a result: the method itself never
sees them. Read from ``report.tuning_results`` (by default the published
``reports/tuning/sweep_results.csv``: the sweep's records, one row per episode and setting).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd

from evaluation.controls import control_fields, similarity_metric
from evaluation.matching import READINGS
from evaluation.tables import PAPER_DATASET, paper_similarity_percent
from evaluation.tuning import ORACLE_NOTE, select
from pipeline.errors import DataFormatError

#: The segmenter whose upper bound the section reports: the paper's method.
PAPER_SEGMENTER = "pca_bic_gmm"
#: The columns the section needs of the tuning sweep's table.
NEEDED = ("dataset", "episode", "segmenter", "status", "setting_id", "setting_order", "n_dims", "n_components")


def _metrics() -> list[str]:
    """``similarity`` (the configured reading) and the similarity under every reading."""
    return ["similarity", *(similarity_metric(r) for r in READINGS)]


#: The largest tuning table read (a tuning sweep over every segmenter and data set writes a few MB).
MAX_TUNING_BYTES = 256 * 1024 * 1024


def read_tuning_results(path: Path) -> pd.DataFrame | None:
    """The tuning sweep's table at ``path`` (``sweep_results.csv``), or None when there is none.
    A file that is there but is not such a table is a :class:`~pipeline.errors.DataFormatError`
    naming the file and the missing columns."""
    from pipeline.safe_read import UnsafeFileError, read_regular_file

    path = Path(path)
    try:
        raw = read_regular_file(path, MAX_TUNING_BYTES)  # no FIFO, device or /dev/zero read for ever
    except FileNotFoundError:
        return None
    except UnsafeFileError as exc:
        raise DataFormatError(path, f"is not a tuning sweep's sweep_results.csv ({exc}); set report.tuning_results "
                              f"to one (a regular file of at most {MAX_TUNING_BYTES:,} bytes)") from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot be read ({exc.strerror or exc}); set report.tuning_results to a tuning "
                              "sweep's sweep_results.csv") from None
    try:
        frame = pd.read_csv(io.BytesIO(raw), dtype={"episode": str, "setting_id": str})
    except (ValueError, pd.errors.ParserError) as exc:
        raise DataFormatError(path, f"is not a CSV table ({exc}); it must be a tuning sweep's sweep_results.csv") \
            from None
    missing = [c for c in (*NEEDED, *_metrics()) if c not in frame]
    if missing:
        raise DataFormatError(path, f"lacks the columns {', '.join(missing)}: it is not the sweep_results.csv of "
                              "`tumbench experiment=tuning` (set report.tuning_results to one)")
    return frame


def upper_bound_rows(frame: pd.DataFrame, episodes) -> pd.DataFrame:
    """Per episode of ``episodes`` that the sweep ran with the paper's method and per reading:
    the oracle similarity over its settings, the setting (id), its D' and K, its chance level
    (the random control's mean) and p-value, and how many settings were tried."""
    f = frame[(frame["dataset"] == PAPER_DATASET) & (frame["segmenter"] == PAPER_SEGMENTER)
              & frame["episode"].isin([str(e) for e in episodes]) & (frame["status"] != "labels_only")]
    rows = []
    for ep, g in f.groupby("episode", sort=False):
        g = g.sort_values("setting_order", kind="stable").drop_duplicates("setting_id")
        ok = g["status"] == "success"
        for metric in _metrics():
            values = pd.to_numeric(g[metric], errors="coerce").where(ok).to_numpy(dtype=float)
            col = int(select(values[None, :], True)["oracle_setting"][0])
            if col < 0:
                continue
            best = g.iloc[col]
            fields = control_fields(metric)
            rows.append({"episode": ep, "reading": metric.removeprefix("similarity_") if metric != "similarity"
                         else "configured", "metric": metric, "oracle": values[col], "setting": best["setting_id"],
                         "n_dims": best["n_dims"], "n_components": best["n_components"],
                         "chance": best.get(fields["mean"], np.nan), "p_value": best.get(fields["p_value"], np.nan),
                         "settings": len(g)})
    return pd.DataFrame(rows)


def upper_bound_section(frame: pd.DataFrame | None, path: Path, paper: pd.DataFrame, episodes) -> list[str]:
    """Markdown lines of the section: a table per episode and reading, and one generated
    sentence per Fig. 13 episode saying whether the paper's value is within the oracle's reach."""
    lines = ["## Upper bound over the unstated choices", ""]
    if frame is None:
        return lines + [f"No tuning sweep's results at {path}: run `tumbench experiment=tuning` (with "
                        f"`dataset=tum_kitchen segmenter={PAPER_SEGMENTER}`), publish it, or set "
                        "report.tuning_results to its sweep_results.csv.", ""]
    rows = upper_bound_rows(frame, episodes)
    if rows.empty:
        return lines + [f"{path} holds no successful run of {PAPER_SEGMENTER} on these episodes.", ""]
    n = int(rows["settings"].max())
    lines += [f"The oracle ({ORACLE_NOTE}): the best similarity of the paper's method over {n} settings of its "
              "joint space of unstated choices (`search` in conf/segmenter/pca_bic_gmm.yaml), chosen per episode "
              f"and reading with the labels in hand: what no setting tried exceeds, not a result. From "
              f"{path.parent.name}/{path.name}.", "",
              "| episode | reading | oracle similarity | setting | D' | K | chance | p-value | paper |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in rows.itertuples():
        theirs = paper_similarity_percent(paper, PAPER_DATASET, r.episode)
        lines.append(f"| {r.episode} | {r.reading} | {100 * r.oracle:.2f}% | `{r.setting}` | {r.n_dims:g} | "
                     f"{r.n_components:g} | {100 * r.chance:.2f}% | {r.p_value:.3g} | "
                     f"{'' if theirs is None else f'{theirs:.2f}%'} |")
    lines.append("")
    for ep, g in rows.groupby("episode", sort=False):
        theirs = paper_similarity_percent(paper, PAPER_DATASET, ep)
        if theirs is None:
            continue
        top = g.loc[g["oracle"].idxmax()]
        inside = 100 * top["oracle"] >= theirs - 1e-9
        lines.append(f"- **{ep}**: tuned on the labels over {int(top['settings'])} settings, the paper's method "
                     f"reaches at most {100 * top['oracle']:.2f}% ({top['reading']} reading, setting "
                     f"`{top['setting']}`, chance {100 * top['chance']:.2f}%); the paper's {theirs:.2f}% is "
                     + ("**inside** the method's reach." if inside else
                        "**outside** the method's reach even when tuned on the labels."))
    return lines + [""]
