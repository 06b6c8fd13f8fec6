"""Errors a user can act on: each names the file, where in it, and what to do."""

from __future__ import annotations

# Defined in the evaluation package (which must not import the pipeline); the same classes here.
from evaluation.errors import DataFormatError, TumbenchError

__all__ = ["TumbenchError", "DataFormatError", "FetchError"]


class FetchError(TumbenchError, OSError):
    """A source file could not be had from the network or from the mirror."""
