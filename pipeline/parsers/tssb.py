"""The two text formats of the Time Series Segmentation Benchmark (TSSB).

A series file (``datasets/<name>.txt``) holds one number per line, nothing else. The description
file (``datasets/desc.txt``) holds one line per series::

    <name>,<window size>,<cp1>,<cp2>,...

the window-size hint (samples, an integer >= 1) and the change points: 0-based indices of the
first value of each new segment, strictly increasing. A series of n values has its change points
in ``(0, n)``; that is checked once the series is read (:func:`check_change_points`).

Source: Ermshaus, Schaefer & Leser, "ClaSP: parameter-free time series segmentation", Data Mining
and Knowledge Discovery 37, 2023, and the benchmark's repository
(ermshaua/time-series-segmentation-benchmark, ``tssb/utils.py`` reads both files the same way).

Every function raises :class:`~pipeline.errors.DataFormatError` naming the file, the 1-based line
and, where known, the column.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import DataFormatError
from pipeline.parsers.text import REDOWNLOAD_HINT, last_line_hint, parse_float_table, read_content_lines, split_fields

#: The layout of a description line, for messages.
DESC_LAYOUT = "<series name>,<window size>,<cp1>,<cp2>,..."


@dataclass(frozen=True)
class SeriesDescription:
    """One line of ``desc.txt``.

    Attributes
    ----------
    name : str
        The series' name (its file is ``datasets/<name>.txt``).
    window_size : int
        The benchmark's window-size hint, in samples.
    change_points : tuple of int
        0-based indices where a new segment starts, strictly increasing.
    line : int
        1-based line of the description file, for messages.
    """

    name: str
    window_size: int
    change_points: tuple[int, ...]
    line: int


def _whole_number(path: Path, field: str, line: int, column: str, n_lines: int, what: str) -> int:
    try:
        value = int(field)
    except ValueError:
        raise DataFormatError(path, f"{field!r} is not a whole number; the {what} must be one (a line is "
                              f"{DESC_LAYOUT})." + last_line_hint(line, n_lines), line=line, column=column) from None
    return value


def parse_description(path) -> dict[str, SeriesDescription]:
    """Every line of a TSSB description file, by series name.

    Parameters
    ----------
    path : path-like
        ``desc.txt``.

    Returns
    -------
    dict of str to SeriesDescription
        In file order.

    Raises
    ------
    DataFormatError
        A line without a window size, a window size or change point that is not a whole number
        >= 1, change points out of order or repeated, a name given twice, a blank line between
        lines, or an empty file.
    """
    path = Path(path)
    lines, _ = read_content_lines(path, f"the file is empty; expected one line per series, {DESC_LAYOUT}. "
                                  f"{REDOWNLOAD_HINT}")
    n_lines = len(lines)
    out: dict[str, SeriesDescription] = {}
    for line_no, text in enumerate(lines, start=1):
        fields = split_fields(text, ",")
        name = fields[0]
        if not name:
            raise DataFormatError(path, f"the line has no series name; a line is {DESC_LAYOUT}.", line=line_no)
        if len(fields) < 2 or fields[1] == "":
            raise DataFormatError(path, f"series {name!r} has no window size; a line is {DESC_LAYOUT}."
                                  + last_line_hint(line_no, n_lines), line=line_no, column="window_size")
        window = _whole_number(path, fields[1], line_no, "window_size", n_lines, "window size")
        if window < 1:
            raise DataFormatError(path, f"window size {window} of series {name!r} must be >= 1 sample",
                                  line=line_no, column="window_size")
        cps = []
        for k, field in enumerate(fields[2:], start=1):
            cp = _whole_number(path, field, line_no, f"cp{k}", n_lines, "change point")
            if cp < 1:
                raise DataFormatError(path, f"change point {cp} of series {name!r} is outside the series: a change "
                                      "point is the 0-based index of a new segment's first value, so >= 1",
                                      line=line_no, column=f"cp{k}")
            if cps and cp <= cps[-1]:
                raise DataFormatError(path, f"change point {cp} of series {name!r} follows {cps[-1]}: change points "
                                      "must be strictly increasing", line=line_no, column=f"cp{k}")
            cps.append(cp)
        if name in out:
            raise DataFormatError(path, f"series {name!r} is described twice (first on line {out[name].line}); "
                                  "keep one line per series", line=line_no)
        out[name] = SeriesDescription(name, window, tuple(cps), line_no)
    return out


def parse_series(path) -> np.ndarray:
    """The values of a TSSB series file (one number per line) as a float64 array of shape (n,).

    Raises
    ------
    DataFormatError
        An empty file, a line that is not exactly one number, or a value that is not finite
        (names the line).
    """
    path = Path(path)
    lines, n_file_lines = read_content_lines(path, f"the series is empty; expected one number per line. "
                                             f"{REDOWNLOAD_HINT}")
    table = parse_float_table(path, lines, first_line=1, n_fields=1, delimiter=None, column_names=["value"],
                              n_file_lines=n_file_lines)
    return table[:, 0]


def check_change_points(desc_path, description: SeriesDescription, n_values: int, series_file: str) -> None:
    """Every change point of ``description`` lies inside a series of ``n_values`` values, ``(0, n)``.

    Raises
    ------
    DataFormatError
        Naming the description file, the series' line and the change point's column.
    """
    for k, cp in enumerate(description.change_points, start=1):
        if not 0 < cp < n_values:
            raise DataFormatError(desc_path, f"change point {cp} of series {description.name!r} is outside the "
                                  f"series: {series_file} has {n_values} values, so a change point must lie in "
                                  f"[1, {n_values - 1}]", line=description.line, column=f"cp{k}")
