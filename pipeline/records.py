"""The run record: one per (episode, configuration), as ``records.jsonl`` holds it.

A leaf module (it imports no stage): the runner builds records, and the report, the sweep's
aggregate, the reproduction study and tracking read them, each through these names.
"""

from __future__ import annotations

import json
import types
import typing
from pathlib import Path

from typing import TypedDict

import numpy as np
import pandas as pd

from evaluation.metrics.registry import METRICS, is_count
from evaluation.tables import counts_as_integers
from pipeline.atomic import atomic_write_text

class RunRecord(TypedDict, total=False):
    """One record of ``records.jsonl``: one (episode, configuration) of a run.

    Besides these fields, a record holds every metric of
    :data:`evaluation.metrics.registry.METRICS` it has (and each controlled metric's control
    fields, :func:`evaluation.controls.control_fields`). Every field but the identity and
    ``status`` may be missing: a ``labels_only`` record has no metric, a ``data_error`` record
    no reference.
    """

    # identity: what ran
    dataset: str
    episode: str
    segmenter: str               # the config name (conf/segmenter/<name>.yaml), else the class name
    oracle: bool                 # the segmenter read the reference segmentation (a baseline, not a method)
    segmenter_params: dict       # the segmenter's resolved config
    matching: dict               # the resolved matching config
    overrides: list              # the command line's overrides
    variant: str | None          # the experiment's variant (experiment.variant), if any
    setting_id: str              # experiment=tuning: the setting of the search space (pipeline.search_space)
    setting_order: int           # its place in the grid, 0 the defaults
    setting: dict                # its changes from the defaults, parameter -> value
    # how it ended
    status: str                  # one of STATUSES
    error: str | None
    traceback: str
    started_at: float            # seconds since the epoch: the episode's work
    finished_at: float
    # data and reference
    paper_frames: int | None
    data_checksum: str
    provenance: dict             # files read, rows used, rules applied (the dataset's own)
    reference_streams: str
    min_reference_length: int
    # the segmentation
    cached: bool                 # the fit came from the stage cache
    cache_key: str
    boundaries: list             # interior change points, frames
    selected_at_k_cap: bool | None  # a segmenter summary flag (the paper's method)
    # evaluation context (the metrics themselves are in the registry)
    tolerance: int
    rule: str
    reading: str
    boundary_margin: int
    matched_pairs: list          # (reference index, predicted index) of the similar pairs
    chance_level: float
    chance_seed: int
    curve: list                  # rows of tolerance_curve.csv without the identity columns


#: Values of ``status``.
STATUSES = ("success", "labels_only", "failed", "timeout", "data_error")
#: The identity columns that start results.csv.
IDENTITY_COLUMNS = ("dataset", "episode", "segmenter", "oracle", "status")
#: Context columns of results.csv (not metrics) before the metrics, and run columns after them.
CONTEXT_COLUMNS = ("reading", "chance_level", "chance_seed")
RUN_COLUMNS = ("cached", "data_checksum", "data_verified", "cache_key", "error")
#: Columns of results.csv computed from a record rather than stored in it.
DERIVED_COLUMNS = {
    # False where a file came from dataset.local_files and did not match the pinned checksum:
    # the row is not of the published data (the provenance names the file and its sha256).
    "data_verified": lambda r: not (r.get("provenance") or {}).get("unverified"),
}


def result_columns() -> tuple[str, ...]:
    """The columns of results.csv: identity, context, every registered metric shown there (in
    registry order), the control fields of the controlled ones, then the run's columns."""
    metrics = [m for m in METRICS.values() if m.results]
    controls = [f for m in metrics if m.controlled for k, f in m.fields().items() if k != "ours"]
    return (*IDENTITY_COLUMNS, *CONTEXT_COLUMNS, *(m.name for m in metrics), *controls, *RUN_COLUMNS)


def known_fields() -> set[str]:
    """Every field a record may hold: :class:`RunRecord`'s and every registered metric's."""
    return set(RunRecord.__annotations__) | {f for m in METRICS.values() for f in m.fields().values()}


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


#: The fields :class:`RunRecord` declares as integers (``int`` or ``int | None``).
INTEGER_FIELDS = frozenset(name for name, hint in typing.get_type_hints(RunRecord).items()
                           if hint is int or (isinstance(hint, types.UnionType) and int in hint.__args__))


def results_frame(records: list[dict]) -> pd.DataFrame:
    """One row per record with the scalar fields (missing ones blank; counts and the other
    integer fields as integers, also where some rows lack them: ``0``, not ``0.0``)."""
    columns = result_columns()
    frame = pd.DataFrame([{c: DERIVED_COLUMNS[c](r) if c in DERIVED_COLUMNS else r.get(c) for c in columns}
                          for r in records], columns=list(columns))
    return counts_as_integers(frame, [c for c in columns if is_count(c) or c in INTEGER_FIELDS])


def curve_frame(records: list[dict]) -> pd.DataFrame:
    """tolerance_curve.csv: a row per (record, rule, reading, tolerance) of every record's ``curve``."""
    rows = [{"dataset": r["dataset"], "episode": r["episode"], "segmenter": r["segmenter"], **row}
            for r in records for row in r.get("curve", [])]
    return pd.DataFrame(rows)


def flag_column(frame: pd.DataFrame, name: str) -> pd.Series:
    """A record's flag (``oracle``, ``cached``) as a column of booleans: True where the record
    says True, False where it says False or lacks the field (records of older runs, a
    ``labels_only`` record). Compared with True rather than filled in, so pandas has no object
    column to downcast."""
    if name not in frame:
        return pd.Series(False, index=frame.index, dtype=bool)
    return frame[name].eq(True)


def fit_time(record: dict) -> str:
    """How long the record's segmentation took, as the log and the report say it: ``fitted in
    80.7 s``, or ``cached (fitted in 80.7 s)`` when the run read it from the stage cache (the time
    is then the original fit's, not this run's)."""
    fitted = f"fitted in {record.get('runtime_s') or 0:.1f} s"
    return f"cached ({fitted})" if record.get("cached") else fitted


def job_records_paths(jobs_dir: Path) -> list[Path]:
    """The ``<job>/records.jsonl`` files of a sweep's jobs folder, in job order: numbered jobs
    by their number (2 before 10, as the sweep launched them), then any others by name."""
    def order(path: Path):
        name = path.parent.name
        return (0, int(name), "") if name.isdigit() else (1, 0, name)

    return sorted(Path(jobs_dir).glob("*/records.jsonl"), key=order)
