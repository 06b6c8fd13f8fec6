"""Frame labels of the TUM Kitchen data: ``labels_*.csv`` and the original per-episode ``labels.csv``.

Both have the header ``instance,lefthand,righthand,trunk`` and one row per frame; ``instance`` is
the frame number within its episode, restarting at 0 where a new episode begins.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import DataFormatError
from pipeline.parsers.text import check_rows, last_line_hint, read_csv, split_csv_fields

LABEL_STREAMS = ("lefthand", "righthand", "trunk")
INSTANCE_COLUMN = "instance"
HEADER_LINE = 1


def read_labels_csv(
    path,
    *,
    streams: Sequence[str] = LABEL_STREAMS,
    vocabulary: Mapping[str, Sequence[str]] | None = None,
    rows: tuple[int, int] | None = None,
) -> pd.DataFrame:
    """Read and validate a labels CSV.

    Columns are found by name, so their order does not matter; other columns are ignored. The
    whole file is validated even when ``rows`` selects part of it: a damaged file is reported,
    not partly used.

    Parameters
    ----------
    path : path-like
        The CSV file (header on line 1, one frame per following line).
    streams : sequence of str
        Label columns to read, besides ``instance``.
    vocabulary : mapping of str to sequence of str, optional
        Allowed labels of each stream; streams not in the mapping are not checked.
    rows : (int, int), optional
        0-based data rows ``[start, stop)`` to return (the header is not a data row).

    Returns
    -------
    pandas.DataFrame
        Columns ``instance`` (int64) followed by ``streams`` (str), index ``0..n-1``.
        ``df.attrs`` holds ``path`` and ``first_line`` (the file line of row 0), which
        :func:`split_episodes` uses to name lines in its errors.

    Raises
    ------
    DataFormatError
        Missing column, empty cell, short or long line (truncated file), non-integer
        ``instance``, label outside ``vocabulary``, or ``rows`` beyond the end of the file.
    """
    path = Path(path)
    lines, header, n_file_lines = read_csv(path, ",".join((INSTANCE_COLUMN, *LABEL_STREAMS)))
    # Plain splitting keeps record i on file line i + 1 (labels hold neither commas nor quotes).
    records = [split_csv_fields(text) for text in lines]
    wanted = (INSTANCE_COLUMN, *streams)
    missing = [name for name in wanted if name not in header]
    if missing:
        raise DataFormatError(
            path,
            f"missing column(s) {missing}; the header has {header}. "
            "Is this a labels file (header instance,lefthand,righthand,trunk)?",
            line=HEADER_LINE,
        )
    index = {name: header.index(name) for name in wanted}
    allowed = {s: frozenset(vocabulary[s]) for s in streams if vocabulary is not None and s in vocabulary}

    instances = np.empty(len(records) - 1, dtype=np.int64)
    labels = {s: [] for s in streams}
    for row, fields in enumerate(records[1:]):
        line = row + 2
        hint = last_line_hint(line, n_file_lines)
        if len(fields) != len(header):
            found = "an empty line" if fields == [""] else f"{len(fields)} fields"
            raise DataFormatError(
                path, f"expected {len(header)} fields like the header, found {found}." + hint, line=line
            )
        for name in wanted:
            if not fields[index[name]].strip():
                raise DataFormatError(path, "empty cell; every frame needs a value." + hint, line=line, column=name)
        text = fields[index[INSTANCE_COLUMN]].strip()
        try:
            instances[row] = int(text)
        except ValueError:
            raise DataFormatError(
                path, f"instance {text!r} is not an integer frame number." + hint, line=line, column=INSTANCE_COLUMN
            ) from None
        for stream in streams:
            label = fields[index[stream]].strip()
            if stream in allowed and label not in allowed[stream]:
                raise DataFormatError(
                    path,
                    f"unknown label {label!r}; allowed labels of {stream}: {sorted(allowed[stream])}. "
                    "Fix the file or add the label to the manifest's label_vocabulary." + hint,
                    line=line,
                    column=stream,
                )
            labels[stream].append(label)

    start, stop = check_rows(path, rows, len(instances))
    frame = pd.DataFrame({INSTANCE_COLUMN: instances[start:stop]})
    for stream in streams:
        frame[stream] = pd.Series(labels[stream][start:stop], dtype=str)
    frame.attrs["path"] = str(path)
    frame.attrs["first_line"] = start + 2
    return frame


def split_episodes(df: pd.DataFrame, *, path=None, first_line: int | None = None) -> list[tuple[int, int]]:
    """Row ranges of the episodes of a labels table: the blocks where ``instance`` restarts at 0.

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`read_labels_csv` (at least the ``instance`` column).
    path : path-like, optional
        File named in errors; default ``df.attrs["path"]``.
    first_line : int, optional
        File line of row 0, for errors; default ``df.attrs["first_line"]``, else 2 (row 0 right
        after the header).

    Returns
    -------
    list of (int, int)
        0-based half-open row ranges ``[start, stop)`` of ``df``, in file order.

    Raises
    ------
    DataFormatError
        If ``instance`` does not count 0, 1, 2, ... within a block.
    """
    path = path if path is not None else df.attrs.get("path")
    first_line = first_line if first_line is not None else df.attrs.get("first_line", HEADER_LINE + 1)
    instance = df[INSTANCE_COLUMN].to_numpy(dtype=np.int64)
    if instance.size == 0:
        return []
    starts = np.flatnonzero(instance == 0)
    if starts.size == 0 or starts[0] != 0:
        raise DataFormatError(
            path,
            f"the first row has instance {instance[0]}, expected 0: an episode must start at frame 0 "
            "(check the row range: it may begin in the middle of an episode)",
            line=first_line,
            column=INSTANCE_COLUMN,
        )
    stops = np.append(starts[1:], instance.size)
    # Within a block starting at row s, row r must hold r - s.
    block_start = np.repeat(starts, stops - starts)
    wrong = np.flatnonzero(instance != np.arange(instance.size) - block_start)
    if wrong.size:
        row = int(wrong[0])
        raise DataFormatError(
            path,
            f"instance {instance[row]} where {row - block_start[row]} was expected: frame numbers must count "
            "0, 1, 2, ... within an episode (a row is missing, repeated or out of order)",
            line=first_line + row,
            column=INSTANCE_COLUMN,
        )
    return [(int(a), int(b)) for a, b in zip(starts, stops)]
