"""Errors a user can act on: each names the file, where in it, and what to do.

They live in the evaluation package because it reads files too (the paper's values) and must
not depend on the pipeline; :mod:`pipeline.errors` re-exports them.
"""

from __future__ import annotations

from pathlib import Path


class TumbenchError(Exception):
    """Base class of every error tumbench raises on purpose."""


class DataFormatError(TumbenchError, ValueError):
    """A data file does not have the expected format.

    Parameters
    ----------
    path : path-like
        The file that is wrong.
    message : str
        What is wrong and what to do about it.
    line : int, optional
        1-based line number in the file, where known.
    column : str or int, optional
        Column name or 1-based column number, where known.
    """

    def __init__(self, path, message: str, *, line: int | None = None, column=None):
        self.path = Path(path) if path is not None else None
        self.line = line
        self.column = column
        where = str(self.path) if self.path is not None else "<input>"
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        super().__init__(f"{where}: {message}")
