"""The original TUM Kitchen ``poses.csv``: 28 body-part positions a frame, millimetres.

Header ``instance,time,<J>X,<J>Y,<J>Z,...`` for the 28 joints of :data:`POSES_CSV_JOINTS`, then one
row per frame (``time`` in seconds). Columns are looked up by name, so their order in the file does
not matter; the result always has :data:`POSES_CSV_COLUMNS` order.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from pipeline.errors import DataFormatError
from pipeline.parsers.text import check_rows, parse_float_table, read_csv

#: The 28 joints in the column order of the original poses.csv (see the data's SOURCES.md).
POSES_CSV_JOINTS: tuple[str, ...] = (
    "BEC", "ULW", "OLW", "UBW", "OBW", "UHW", "BRK", "OHW", "KO", "SEH",
    "OSL", "USL", "FUL", "FBL", "OSR", "USR", "FUR", "FBR",
    "SBL", "OAL", "UAL", "HAL", "FIL", "SBR", "OAR", "UAR", "HAR", "FIR",
)  # fmt: skip

AXES = ("X", "Y", "Z")


def joint_columns(joints: Sequence[str]) -> list[str]:
    """Position column names ``<J>X, <J>Y, <J>Z`` of ``joints``, in that order."""
    return [f"{joint}{axis}" for joint in joints for axis in AXES]


#: The 84 position columns ``BECX, BECY, BECZ, ULWX, ...`` in poses.csv order.
POSES_CSV_COLUMNS: tuple[str, ...] = tuple(joint_columns(POSES_CSV_JOINTS))

HEADER_LINE = 1


def read_poses_csv(path, *, joints: Sequence[str] = POSES_CSV_JOINTS, rows: tuple[int, int] | None = None) -> pd.DataFrame:
    """Read and validate an original ``poses.csv``.

    Only the position columns of ``joints`` are returned; other columns (``instance``, ``time``)
    must still be present on every line (a short line means a truncated file) but are not
    interpreted. The whole file is validated even when ``rows`` selects part of it.

    Parameters
    ----------
    path : path-like
    joints : sequence of str
        Joints to read; their columns ``<J>X, <J>Y, <J>Z`` must exist.
    rows : (int, int), optional
        0-based data rows ``[start, stop)`` to return (the header is not a data row).

    Returns
    -------
    pandas.DataFrame
        Columns ``joint_columns(joints)`` (POSES_CSV_COLUMNS by default), float64, millimetres as
        written, index ``0..n-1``.

    Raises
    ------
    DataFormatError
        Missing or renamed column (with close matches), non-numeric or empty cell, NaN/inf, short
        or long line, or ``rows`` beyond the end of the file.
    """
    path = Path(path)
    lines, header, n_file_lines = read_csv(path, "instance,time,BECX,BECY,BECZ,...")
    columns = joint_columns(joints)
    missing = [name for name in columns if name not in header]
    if missing:
        raise DataFormatError(path, _missing_columns_message(missing, header, columns), line=HEADER_LINE)
    duplicated = sorted({name for name in columns if header.count(name) > 1})
    if duplicated:
        raise DataFormatError(path, f"column(s) {duplicated} appear more than once in the header", line=HEADER_LINE)
    table = parse_float_table(
        path,
        lines[1:],
        first_line=HEADER_LINE + 1,
        n_fields=len(header),
        delimiter=",",
        usecols=[header.index(name) for name in columns],
        column_names=header,
        n_file_lines=n_file_lines,
    )
    start, stop = check_rows(path, rows, len(table))
    return pd.DataFrame(table[start:stop], columns=columns)


def _missing_columns_message(missing: list[str], header: list[str], expected: list[str]) -> str:
    # Close matches among the header names nobody asked for: the likely renamed ones.
    unknown = [name for name in header if name not in expected and name not in ("instance", "time")]
    hints = []
    for name in missing:
        close = difflib.get_close_matches(name, unknown, n=3, cutoff=0.6)
        if close:
            hints.append(f"{name} (did you mean {' or '.join(close)}?)")
        else:
            hints.append(name)
    shown = ", ".join(hints[:12]) + (f", ... ({len(hints)} in all)" if len(hints) > 12 else "")
    return (
        f"missing column(s): {shown}. The header has {len(header)} columns: {header[:8]}"
        f"{' ...' if len(header) > 8 else ''}. Expected instance,time then <J>X,<J>Y,<J>Z for each joint "
        "(a renamed column must be renamed back)."
    )
