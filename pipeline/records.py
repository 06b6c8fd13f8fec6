"""The run record: one per (episode, configuration), as ``records.jsonl`` holds it.

A leaf module (it imports no stage): the runner builds records, and the report, the sweep's
aggregate, the reproduction study and tracking read them, each through these names.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from evaluation.controls import control_fields, similarity_metric
from evaluation.matching import READINGS
from evaluation.tables import counts_as_integers
from pipeline.cache import atomic_write_text

#: Metrics with chance controls in the record: the headline similarity, every reading's, F1, covering.
CONTROLLED_METRICS = ("similarity", *(similarity_metric(r) for r in READINGS), "boundary_f1", "covering", "hausdorff")
#: The control fields of every controlled metric (evaluation.controls.control_fields), in order.
CONTROL_COLUMNS = tuple(name for m in CONTROLLED_METRICS for name in control_fields(m).values())

#: Scalar record fields of results.csv, in order.
RESULT_COLUMNS = ("dataset", "episode", "segmenter", "status", "frames", "n_dims", "cumulative_ratio",
                  "n_components", "n_segments", "n_reference_all", "n_reference_short", "n_reference",
                  "reading", "n_similar", "similarity", "mean_offset", "boundary_f1", "boundary_precision",
                  "boundary_recall", "covering", "hausdorff",
                  *(f"n_similar_{r}" for r in READINGS), *(similarity_metric(r) for r in READINGS),
                  "chance_draws", "chance_level", "chance_seed", *CONTROL_COLUMNS,
                  "runtime_s", "cached", "data_checksum", "cache_key", "error")


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        f = float(o)
        return f if np.isfinite(f) else None
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    return str(o)


def dump_json(obj) -> str:
    """One record as one line of JSON: keys sorted, NaN and infinities as ``null``."""
    def clean(x):
        if isinstance(x, float) and not np.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x
    return json.dumps(clean(obj), default=_json_default, sort_keys=True)


def write_records(path: Path, records: list[dict]) -> None:
    """One JSON record per line, written atomically."""
    atomic_write_text(path, "".join(dump_json(r) + "\n" for r in records))


def read_records(path: Path) -> list[dict]:
    """The records of one ``records.jsonl`` (blank lines skipped)."""
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def results_frame(records: list[dict]) -> pd.DataFrame:
    """One row per record with the scalar fields (missing ones blank; counts as integers)."""
    frame = pd.DataFrame([{c: r.get(c) for c in RESULT_COLUMNS} for r in records], columns=list(RESULT_COLUMNS))
    return counts_as_integers(frame, [c for c in RESULT_COLUMNS if c.startswith("n_") or c in ("frames", "chance_draws")])


def curve_frame(records: list[dict]) -> pd.DataFrame:
    rows = [{"dataset": r["dataset"], "episode": r["episode"], "segmenter": r["segmenter"], **row}
            for r in records for row in r.get("curve", [])]
    return pd.DataFrame(rows)
