"""Errors a user can act on: each names the file, where in it, and what to do."""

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


class FetchError(TumbenchError, OSError):
    """A source file could not be had from the network or from the mirror."""


class ConfigError(TumbenchError, ValueError):
    """A configuration value is wrong. The message names the key, the value and what is allowed.

    Parameters
    ----------
    key : str
        The dotted config key (``matching.tolerance``), as it is written on the command line.
    message : str
        What is wrong with its value and what to do.
    """

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}")
