"""Headerless "BVH motion only" files: the frame lines of a BVH ``MOTION`` section and nothing else.

Such a file has one frame per line and a fixed number of numbers per line (the channels of some
BVH hierarchy, in its order), with no ``HIERARCHY``, ``MOTION``, ``Frames:`` or ``Frame Time:``
lines. The TUM Kitchen motion files ``poses_train.bvh`` and ``poses_test.bvh`` published with
public action-recognition code are of this kind: that code reads them with
``numpy.genfromtxt(path, delimiter=" ")``.

What is accepted, and why each tolerance cannot hide an error:

* fields separated by runs of spaces or tabs, and blanks (or the ``\\r`` of ``\\r\\n``) at a line's
  end. A number is never empty, so a run of blanks can only be a separator; a missing value still
  shows as a line with too few fields. Lines and blanks are those of
  :mod:`pipeline.parsers.text`: only ``\\n`` ends a line, and a form feed, a lone ``\\r``, U+2028 or
  any other character is part of a token (which is then not a number). A byte-order mark at the
  start is dropped.
* blank lines at the end of the file (an editor's final newline).
* a leading frame-index column, only when every line has one field more than the hierarchy has
  channels and that field counts 0, 1, 2, ... (or 1, 2, 3, ...) on every line. No motion channel
  counts up by exactly one per frame over a whole file, so this cannot be mistaken for data; any
  other extra column is refused.

Everything else is a :class:`~pipeline.errors.DataFormatError` naming the file, the 1-based line
and the 1-based column: an empty file, a header line (a full BVH file is not headerless), a blank
line between frames, a line with too few or too many fields, a token that is not a plain decimal
number (``1,5``, ``0x10``, ``1_000``), NaN or infinity, and a magnitude above ``max_abs`` (for
example ``1e308``, finite but an overflow to infinity in forward kinematics).

Speed: the whole file goes through :func:`numpy.loadtxt` (its C parser) at once; the results are
checked vectorised. Only when that fails does a slow, token-by-token pass run, to name the first
bad token; it applies the same rules, so both passes accept exactly the same files. The fast pass
runs only on a file of plain ASCII digits, signs, points, exponents, blanks and line ends
(:data:`_FAST_BYTES`), where numpy's idea of a line and of whitespace is the one above; anything
else goes to the precise pass. The file's size is bounded
(:data:`pipeline.parsers.text.MAX_TEXT_FILE_BYTES`).
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import DataFormatError
from pipeline.parsers.text import (REDOWNLOAD_HINT, blank_hint, decode_text, is_blank, read_file_bytes, read_lines,
                                   split_fields, split_lines)

#: Largest magnitude accepted in a motion file: a plausibility bound, far below the text readers'
#: numeric one (:data:`pipeline.parsers.text.MAX_ABS_VALUE`, where squares overflow). TUM Kitchen
#: positions are millimetres inside a kitchen (below 1e4) and angles are degrees (a few hundred, a
#: few thousand unwrapped); 1e7 is 10 km or 27,000 turns: nothing a motion capture of a person
#: produces, and far from where float64 FK overflows.
MAX_PLAUSIBLE_VALUE = 1e7

#: A plain decimal number as BVH writers print it (``%g``/``%f``): sign, digits, point, exponent.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)\Z", re.IGNORECASE)
#: The bytes of a file the fast pass may read: in these, numpy's lines and whitespace are the
#: module's (``\r`` only as part of ``\r\n``, checked apart).
_FAST_BYTES = b"0123456789+-.eE \t\r\n"
_BOM = b"\xef\xbb\xbf"


@dataclass(frozen=True, eq=False)
class MotionTable:
    """The frames of a headerless motion file.

    Attributes
    ----------
    frames : ndarray of float64, shape (F, C)
        One row per frame line, the ``C`` channel values in file order.
    path : Path
        The file read.
    index_column : int or None
        ``None``, or the first value (0 or 1) of a leading frame-index column that was dropped.
    """

    frames: np.ndarray
    path: Path
    index_column: int | None = None

    @property
    def n_frames(self) -> int:
        return int(self.frames.shape[0])


def read_bvh_motion(path, n_channels: int, *, max_abs: float = MAX_PLAUSIBLE_VALUE) -> MotionTable:
    """Read a headerless BVH motion file: ``n_channels`` numbers per line, every token checked.

    Parameters
    ----------
    path : path-like
    n_channels : int
        Channels of the hierarchy the columns follow (TUM Kitchen: 87).
    max_abs : float
        Largest accepted magnitude of a value (see :data:`MAX_PLAUSIBLE_VALUE`).

    Returns
    -------
    MotionTable

    Raises
    ------
    DataFormatError
        Names file, line and column of the first bad token (see the module docstring for the rules).
    """
    path = Path(path)
    n_channels = int(n_channels)
    raw = read_file_bytes(path)
    data = raw[len(_BOM):] if raw.startswith(_BOM) else raw
    if not data.translate(None, _FAST_BYTES) and data.count(b"\r") == data.count(b"\r\n"):
        body = data.rstrip(b" \t\r\n")  # trailing blank lines are harmless
        n_lines = body.count(b"\n") + 1 if body else 0
        table = (_fast_parse(path if data is raw else io.StringIO(body.decode("ascii"))) if body else None)
        if table is not None and table.shape[0] == n_lines:
            index_start = None
            if table.shape[1] == n_channels + 1:
                index_start = _index_column_start(table[:, 0])
                if index_start is not None:
                    table = np.ascontiguousarray(table[:, 1:])
            if table.shape[1] == n_channels and _values_ok(table, max_abs):
                return MotionTable(frames=table, path=path, index_column=index_start)
    # Something is wrong, or a character the fast pass leaves alone: the precise pass names the
    # first bad token, or returns the table if there is none.
    del data
    return _precise_parse(path, n_channels, max_abs, split_lines(decode_text(path, raw)))


def _fast_parse(source) -> np.ndarray | None:
    """numpy's C parser on the file (or its text, after a BOM), or None where it refuses it."""
    try:
        return np.loadtxt(source, dtype=np.float64, comments=None, ndmin=2, encoding="ascii")
    except (ValueError, UnicodeDecodeError):
        return None


def _values_ok(table: np.ndarray, max_abs: float) -> bool:
    # abs().max() is NaN if any value is NaN, so one reduction checks finiteness and magnitude.
    peak = np.abs(table).max(initial=0.0)
    return bool(peak <= max_abs)


def _index_column_start(column: np.ndarray) -> int | None:
    """0 or 1 if ``column`` counts up by one from there on every line, else None."""
    start = column[0]
    if start not in (0.0, 1.0):
        return None
    if np.array_equal(column, start + np.arange(column.shape[0], dtype=np.float64)):
        return int(start)
    return None


def _precise_parse(path: Path, n_channels: int, max_abs: float, lines: list[str] | None = None) -> MotionTable:
    """The table of the file's ``lines`` (by :func:`pipeline.parsers.text.read_lines`; read from
    ``path`` when not given), token by token, or the error at the first bad one."""
    lines = read_lines(path) if lines is None else list(lines)
    while lines and is_blank(lines[-1]):
        lines.pop()
    n_file_lines = len(lines)
    if not lines:
        raise DataFormatError(
            path, f"the file is empty; expected one frame of {n_channels} numbers per line. {REDOWNLOAD_HINT}",
            line=1,
        )

    def fail(line: int, message: str, column: int | None = None):
        last = f" This is the last line of the file: {REDOWNLOAD_HINT}." if line == n_file_lines else ""
        raise DataFormatError(path, message + last, line=line, column=column)

    first = split_fields(lines[0], None)
    if first and not (_NUMBER.match(first[0]) or _NON_FINITE.match(first[0])):
        if first[0] in ("HIERARCHY", "MOTION"):
            fail(1, f"this file starts with a BVH header ({first[0]!r}), but it is listed as headerless "
                    "motion: list it as a full BVH file in the manifest, or remove the header lines", 1)
        if blank_hint(first[0]):
            fail(1, f"{first[0]!r} is not a number{blank_hint(first[0])}.", 1)
        fail(1, f"{first[0]!r} is not a number: a header line where none is expected (a headerless "
                f"motion file has one frame of {n_channels} numbers on every line, from the first)", 1)
    # A frame index is told by the first line: one field more than the channels, starting at 0 or 1.
    # (By value, as the fast pass tells it: 0, 00, 0.0 and 1e0 all start a count.)
    with_index = len(first) == n_channels + 1 and bool(_NUMBER.match(first[0])) and float(first[0]) in (0.0, 1.0)
    width = n_channels + 1 if with_index else n_channels
    after_index = " after the frame index" if with_index else ""
    rows = np.empty((len(lines), width), dtype=np.float64)
    for number, text in enumerate(lines, start=1):
        tokens = split_fields(text, None)
        if not tokens:
            fail(number, f"blank line between frames; expected {n_channels} numbers (a frame is missing "
                         "here, or the file was joined wrongly)", 1)
        if len(tokens) != width:
            column = min(len(tokens), width) + 1 if len(tokens) < width else width + 1
            extra = ("; the first value is not a frame index counting 0, 1, 2, ... either"
                     if not with_index and len(tokens) == n_channels + 1 else "")
            fail(number, f"expected {n_channels} values{after_index}, found {len(tokens) - with_index}{extra}",
                 column)
        for column, token in enumerate(tokens, start=1):
            if not _NUMBER.match(token):
                if _NON_FINITE.match(token):
                    fail(number, f"value {token!r} is not a finite number (NaN or infinity); motion data "
                                 "must be finite: repair or re-export the file", column)
                fail(number, f"{token!r} is not a number{blank_hint(token)}; every value must be a plain decimal "
                             "number.", column)
        values = np.array([float(t) for t in tokens])
        bad = np.flatnonzero(~(np.abs(values) <= max_abs))
        if bad.size:
            column = int(bad[0]) + 1
            fail(number, f"value {tokens[bad[0]]!r} has a magnitude above {max_abs:g}: no motion "
                         "capture of a person gives such a value (an overflow or a corrupted file)", column)
        rows[number - 1] = values
    index_start = None
    if with_index:
        index_start = _index_column_start(rows[:, 0])
        if index_start is None:
            wrong = _first_index_mismatch(rows[:, 0])
            fail(wrong + 1, f"every line has {n_channels + 1} values, one more than the {n_channels} channels, "
                            "and the first column is not a frame index counting 0, 1, 2, ... (or 1, 2, 3, ...): "
                            "the columns cannot be told apart for sure; remove the extra column", 1)
        rows = np.ascontiguousarray(rows[:, 1:])
    return MotionTable(frames=rows, path=path, index_column=index_start)


def _first_index_mismatch(column: np.ndarray) -> int:
    start = column[0] if column[0] in (0.0, 1.0) else 0.0
    expected = start + np.arange(column.shape[0], dtype=np.float64)
    return int(np.flatnonzero(column != expected)[0])
