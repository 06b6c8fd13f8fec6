"""Errors a user can act on: each names the file, where in it, and what to do."""

from __future__ import annotations

# Defined in the evaluation package (which must not import the pipeline); the same classes here.
from evaluation.errors import DataFormatError, TumbenchError

__all__ = ["TumbenchError", "DataFormatError", "FetchError"]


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
        self.message = message
        super().__init__(f"{key}: {message}")
