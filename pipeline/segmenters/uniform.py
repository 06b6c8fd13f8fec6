"""Uniform segmentation: equal-length segments, as many as the reference has (an oracle floor),
or a number of one's own.

Source: none; this is the floor the harness compares every method with. It
reads the number of reference segments, nothing else of the reference, and ignores the motion.
A score no better than this one says a method has found no more than the number of segments.

What is implemented, exactly: with K segments over N frames, segment k (0-based) starts at frame
``round(k * N / K)`` (numpy's round-half-to-even), so lengths differ by at most one frame. K is
``n_segments`` when it is set (then nothing of the reference is read: not an oracle); otherwise
``len(reference)``, the reference (a :class:`~evaluation.segments.Segments`) passed to ``fit``
(the oracle floor); if neither is there, ``fit`` raises.
"""

from __future__ import annotations

import numpy as np

from pipeline.segmenters._common import MAX_COMPONENTS, check_int
from pipeline.segmenters.base import Segmenter


class UniformSegmenter(Segmenter):
    """Equal-length segments: ``n_segments`` of them, or (``None``) as many as the reference.

    Parameters
    ----------
    n_segments : int or None
        The number of segments. ``None``: as many as the reference passed to ``fit`` (an oracle
        baseline, marked so in every table); without a reference, ``fit`` raises.

    Attributes
    ----------
    boundaries_ : ndarray of int
    n_segments_ : int
        The number of segments produced.
    n_segments_source_ : str
        ``"reference"`` or ``"n_segments"``: where that number came from.
    """

    name = "uniform"

    def __init__(self, n_segments: int | None = None):
        self.n_segments = n_segments

    @property
    def uses_reference(self) -> bool:
        """An oracle (the harness passes it the episode's kept reference segments) only when it
        takes its number from the reference."""
        return self.n_segments is None

    def check_params(self) -> None:
        if self.n_segments is not None:
            check_int(self, "n_segments", self.n_segments, 1, MAX_COMPONENTS, "segments")

    def _fit(self, X, fps, *, reference=None):
        n = len(X)
        self.check_params()
        if self.n_segments is not None:
            k, source = int(self.n_segments), "n_segments"
        elif reference is not None:
            if not hasattr(reference, "starts"):
                raise TypeError(
                    f"UniformSegmenter: reference must be a Segments (evaluation.segments), got "
                    f"{type(reference).__name__}"
                )
            k, source = len(reference), "reference"
        else:
            raise ValueError(
                "UniformSegmenter needs the number of segments: pass reference=<Segments> to fit "
                "(the oracle baseline), or set n_segments"
            )
        if k < 1:
            raise ValueError("UniformSegmenter: the reference has no segments")
        if k > n:
            raise ValueError(f"UniformSegmenter: {k} segments cannot fit in {n} frames")
        self.n_segments_ = k
        self.n_segments_source_ = source
        self.boundaries_ = np.round(np.arange(1, k) * n / k).astype(np.int64)
