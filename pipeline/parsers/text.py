"""Shared pieces of the text parsers: reading lines, row ranges and fast numeric tables.

Every function raises :class:`~pipeline.errors.DataFormatError` naming the file and the 1-based
line (the first line of the file is line 1) and, where known, the column.

One definition of a line and of a blank serves every reader, in its fast pass (numpy's C parser)
and in its precise one (token by token), so that both accept the same files and read them alike:

* a line ends at ``\n`` (a ``\r`` just before it, or at the end of the file, belongs to the line
  ending); nothing else ends a line: not a lone ``\r``, a form feed, ``\x85``, U+2028 or U+2029,
  which Python's ``str.splitlines`` would split at;
* a blank is a space or a tab (:data:`BLANKS`); any other character, whitespace to Python or
  numpy or not (a form feed, a vertical tab, U+00A0, U+2028, ...), is part of a field, so a field
  holding one is not a number;
* a UTF-8 byte-order mark at the very start of the file is dropped.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pipeline.errors import DataFormatError

REDOWNLOAD_HINT = "the file may be truncated or corrupted: download it again (or restore it from the mirror)"

#: Largest magnitude a parsed value may have. Not a physical bound (the parsers do not know the
#: units) but an arithmetic one: PCA and EM sum squares and products of values over all frames and
#: channels, and N values of magnitude B keep such sums finite in float64 while N * B**2 < 1.8e308.
#: With N up to 1e8 (200,000 frames x 500 channels) that is B < 1.3e150. A larger value (1e308 is
#: finite, yet its square is not) would surface far from its cause, as NaN variance ratios.
MAX_ABS_VALUE = 1e150

#: Largest text file a parser reads (bytes). The largest published one, TUM Kitchen's
#: poses_train.bvh, is about 21 MB; reading a text file takes several times its size in memory
#: (its text, its lines, its numbers), so 512 MiB (25 times the largest) still fits a laptop, and a
#: larger file is refused before it is read, by name and size, instead of failing out of memory.
MAX_TEXT_FILE_BYTES = 512 * 1024 * 1024

#: The blanks that separate fields and pad them: space and tab, nothing else.
BLANKS = " \t"
#: A character Python or numpy would take for whitespace, but that is not a blank or a line end here.
_OTHER_WHITESPACE = re.compile(r"[^\S \t\n]")
_BOM = b"\xef\xbb\xbf"


def check_text_file_size(path, *, max_bytes: int = MAX_TEXT_FILE_BYTES) -> int:
    """The size of ``path`` in bytes; a :class:`DataFormatError` naming it and its size when it
    is larger than ``max_bytes`` (checked before the file is read or hashed)."""
    size = os.stat(path).st_size
    if size > max_bytes:
        raise DataFormatError(path, f"the file is {size:,} bytes, more than the {max_bytes:,} a text data file "
                              "may have here (the largest published one is about 21 MB): is this the right file? "
                              f"{REDOWNLOAD_HINT}")
    return size


def read_file_bytes(path, *, max_bytes: int = MAX_TEXT_FILE_BYTES) -> bytes:
    """The bytes of a data file, refused up front when larger than ``max_bytes``.

    Raises
    ------
    DataFormatError
        The file is larger than ``max_bytes`` (names its size and the bound), or reading it ran
        out of memory (names the file and its size).
    """
    path = Path(path)
    size = check_text_file_size(path, max_bytes=max_bytes)
    try:
        return path.read_bytes()
    except MemoryError:
        raise DataFormatError(path, f"out of memory reading this file ({size:,} bytes); free memory, or check that "
                              "it is the right file") from None


def decode_text(path, data: bytes) -> str:
    """``data`` (the bytes of ``path``) as UTF-8 text, a leading byte-order mark dropped."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise DataFormatError(
            path, f"not UTF-8 text (byte {exc.start}); is this the right file? {REDOWNLOAD_HINT}", line=line
        ) from None


def split_lines(text: str) -> list[str]:
    """The lines of ``text`` by the module's one definition: split at ``\n`` only, a ``\r`` of a
    ``\r\n`` (or at the very end) dropped; a final line ending makes no empty last line."""
    text = text.replace("\r\n", "\n")
    if text.endswith("\r"):
        text = text[:-1]
    if not text:
        return []
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    return lines


def is_blank(line: str) -> bool:
    """True if ``line`` holds nothing but spaces and tabs."""
    return not line.strip(BLANKS)


def has_other_whitespace(lines: Sequence[str]) -> bool:
    """True if a line holds a character that Python or numpy would take for whitespace but this
    module does not (a form feed, a lone ``\r``, U+2028, ...): numpy would then read it otherwise."""
    return _OTHER_WHITESPACE.search("\n".join(lines)) is not None


def blank_hint(token: str) -> str:
    """Why ``token`` is one token although it may look like two, or "": the character in it that
    Python or numpy takes for whitespace and this module does not."""
    odd = _OTHER_WHITESPACE.search(token)
    if odd is None:
        return ""
    return (f" (it holds {odd.group()!r}, which is not a blank here: only spaces and tabs separate values, "
            "and only \\n ends a line)")


def read_lines(path) -> list[str]:
    """Return the lines of a UTF-8 text file, without line endings (a BOM is dropped).

    Lines and blanks are those of the module's one definition (see the module docstring).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    list of str

    Raises
    ------
    DataFormatError
        If the file is larger than :data:`MAX_TEXT_FILE_BYTES`, or is not UTF-8 text (names the
        line of the first bad byte).
    """
    path = Path(path)
    return split_lines(decode_text(path, read_file_bytes(path)))


def read_csv(path, expected_header: str) -> tuple[list[str], list[str], int]:
    """Read a comma-separated text file: its lines, its header fields and its line count.

    Trailing blank lines are dropped (harmless); blank lines elsewhere stay, so that line numbers
    hold, and are reported by the callers as bad rows.

    Returns
    -------
    lines : list of str
        Header first; line ``i`` of the file is ``lines[i - 1]``.
    header : list of str
        Header fields, stripped of blanks and double quotes.
    n_file_lines : int
        Number of lines of the file as read (for :func:`last_line_hint`).
    """
    lines, n_file_lines = read_content_lines(path, f"the file is empty; expected a header such as {expected_header}")
    return lines, split_csv_fields(lines[0]), n_file_lines


def read_content_lines(path, empty_message: str) -> tuple[list[str], int]:
    """The lines of a text file (:func:`read_lines`) without its trailing blank lines, and the
    number of lines as read (for :func:`last_line_hint`). Blank lines elsewhere stay, so that
    line numbers hold. A file with nothing else is a DataFormatError (line 1) saying
    ``empty_message``."""
    lines = read_lines(path)
    n_file_lines = len(lines)
    while lines and is_blank(lines[-1]):
        lines.pop()
    if not lines:
        raise DataFormatError(path, empty_message, line=1)
    return lines, n_file_lines


def split_csv_fields(line: str) -> list[str]:
    """Fields of one CSV line, stripped of blanks and double quotes (the TUM files quote nothing)."""
    return [field.strip(BLANKS).strip('"') for field in line.split(",")]


def last_line_hint(line: int, n_lines: int) -> str:
    """A hint to append to an error on ``line`` when it is the file's last line."""
    if line == n_lines:
        return f" This is the last line of the file: {REDOWNLOAD_HINT}."
    return ""


def check_rows(path, rows, n_rows: int, what: str = "data rows") -> tuple[int, int]:
    """Validate a 0-based half-open row range ``rows=(start, stop)`` against ``n_rows``.

    ``None`` selects every row. Returns ``(start, stop)``.
    """
    if rows is None:
        return 0, n_rows
    try:
        start, stop = (int(v) for v in rows)
    except (TypeError, ValueError):
        raise DataFormatError(path, f"rows must be a pair (start, stop) of integers, got {rows!r}") from None
    if not 0 <= start <= stop:
        raise DataFormatError(path, f"rows=({start}, {stop}) is not a range 0 <= start <= stop")
    if stop > n_rows:
        raise DataFormatError(
            path,
            f"rows=({start}, {stop}) asks for rows up to {stop}, but the file has only {n_rows} {what}; "
            "check the row range in the dataset manifest against this file",
        )
    return start, stop


def split_fields(line: str, delimiter: str | None) -> list[str]:
    """Split one line into fields (``delimiter=None``: runs of blanks, :data:`BLANKS`)."""
    if delimiter is None:
        return [field for field in line.replace("\t", " ").split(" ") if field]
    return [field.strip(BLANKS) for field in line.split(delimiter)]


def parse_float_table(
    path,
    lines: Sequence[str],
    *,
    first_line: int,
    n_fields: int,
    delimiter: str | None = None,
    usecols: Sequence[int] | None = None,
    column_names: Sequence | None = None,
    n_file_lines: int | None = None,
) -> np.ndarray:
    """Parse lines of numbers into a float64 array, or say exactly which cell is wrong.

    The fast path hands all lines to :func:`numpy.loadtxt` at once; only when that fails (or the
    result holds NaN/inf or a value beyond :data:`MAX_ABS_VALUE`) is the first bad line located (by
    field counts, then by bisection with loadtxt itself, so the same rules decide) and its bad cell
    named.

    Parameters
    ----------
    path : path-like
        The file, for error messages.
    lines : sequence of str
        The data lines, one row each.
    first_line : int
        1-based line number of ``lines[0]`` in the file.
    n_fields : int
        Number of fields every line must have.
    delimiter : str or None
        Field separator; ``None`` means whitespace.
    usecols : sequence of int, optional
        0-based field indices to keep (default: all), in output order.
    column_names : sequence, optional
        Name of each field (indexed like the fields) for messages; default: 1-based field numbers.
    n_file_lines : int, optional
        Number of lines of the file, to tell the user when the bad line is the last one.

    Returns
    -------
    ndarray of shape (len(lines), len(usecols) or n_fields), float64
    """
    cols = list(range(n_fields)) if usecols is None else list(usecols)
    if not lines:
        return np.empty((0, len(cols)), dtype=np.float64)
    n_file_lines = n_file_lines if n_file_lines is not None else first_line + len(lines) - 1

    def fail_at(offset: int, message: str, field: int | None = None):
        line = first_line + offset
        column = None if field is None else _column_label(field, column_names)
        raise DataFormatError(path, message + last_line_hint(line, n_file_lines), line=line, column=column)

    def check_widths():
        offset = _first_wrong_width(lines, n_fields, delimiter)
        if offset is not None:
            found = len(split_fields(lines[offset], delimiter))
            fail_at(offset, f"expected {n_fields} values, found {found}.")

    shown = lines  # as in the file, for messages
    if has_other_whitespace(lines):
        lines = _to_plain_blanks(lines, delimiter, cols)
    # Field counts first: a short last line is the usual sign of a truncated download. loadtxt
    # ignores fields beyond usecols, so then the widths are counted here; without usecols loadtxt's
    # own width check and the result's shape (blank lines are skipped by it) suffice.
    if usecols is not None:
        check_widths()
    table = _loadtxt_or_none(lines, delimiter, None if usecols is None else cols)
    if table is None or table.shape != (len(lines), len(cols)):
        check_widths()
        offset = _first_unparsable_line(lines, delimiter, cols)
        fields = split_fields(shown[offset], delimiter)
        for field in cols:
            cell = fields[field]
            if cell == "" or blank_hint(cell) or _loadtxt_or_none([cell], delimiter, None) is None:
                what = "empty cell" if cell == "" else f"{cell!r} is not a number{blank_hint(cell)}"
                fail_at(offset, f"{what}; every value here must be a number.", field)
        fail_at(offset, "this line could not be read as numbers.")
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(table) <= MAX_ABS_VALUE)  # NaN compares False: caught here too
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        field = cols[col]
        cell = split_fields(shown[row], delimiter)[field]
        value = table[row, col]
        if np.isnan(value):
            what = "is not a finite number (NaN)"
        elif np.isinf(value) and cell.strip().lstrip("+-").lower() not in ("inf", "infinity"):
            what = "is not a finite number: it overflows a 64-bit float"
        elif np.isinf(value):
            what = "is not a finite number (infinity)"
        else:
            what = (f"is too large: beyond {MAX_ABS_VALUE:g} in magnitude its square (summed over "
                    "frames by PCA and EM) overflows a 64-bit float")
        fail_at(row, f"value {cell!r} {what}; motion data must be finite and of sane magnitude: "
                "repair or re-export the file.", field)
    return table


def _to_plain_blanks(lines, delimiter, cols) -> list[str]:
    """``lines`` rewritten where numpy would split or strip otherwise than this module (at a
    character it takes for whitespace that is no blank here), so that numpy reads them by the
    module's definition: the fields are joined again by the delimiter (``None``: one space), a
    used field holding such a character becomes ``?`` (not a number, as it is not one here: the
    search for the first bad cell then finds it in its turn), an unused one ``0``."""
    used = set(cols)
    plain = []
    for line in lines:
        if not _OTHER_WHITESPACE.search(line):
            plain.append(line)
            continue
        fields = [("?" if field in used else "0") if _OTHER_WHITESPACE.search(cell) else cell
                  for field, cell in enumerate(split_fields(line, delimiter))]
        plain.append(" ".join(fields) if delimiter is None else delimiter.join(fields))
    return plain


def _loadtxt_or_none(lines, delimiter, usecols):
    try:
        with warnings.catch_warnings():  # "input contained no data": blank lines, reported by the callers
            warnings.simplefilter("ignore", UserWarning)
            return np.loadtxt(lines, dtype=np.float64, delimiter=delimiter, usecols=usecols, ndmin=2, comments=None)
    except ValueError:
        return None


def _first_wrong_width(lines: Sequence[str], n_fields: int, delimiter: str | None) -> int | None:
    if delimiter is not None:
        widths = (line.count(delimiter) + 1 for line in lines)
    else:
        widths = (len(split_fields(line, None)) for line in lines)
    return next((i for i, width in enumerate(widths) if width != n_fields), None)


def _first_unparsable_line(lines: Sequence[str], delimiter: str | None, cols) -> int:
    """Bisect with loadtxt itself (so its rules decide) to the first line it cannot read."""
    lo, hi = 0, len(lines)  # invariant: lines[lo:hi] fails to parse
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _loadtxt_or_none(lines[lo:mid], delimiter, cols) is None:
            hi = mid
        else:
            lo = mid
    return lo


def _column_label(field: int, column_names):
    return column_names[field] if column_names is not None else field + 1
