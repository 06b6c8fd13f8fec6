"""What the segmenters written for one-dimensional series (ClaSP, ruptures' autoregressive cost)
share: the signal they are given on multivariate data, and a number of segments that may come
from the reference.

Private to :mod:`pipeline.segmenters`; not part of the segmenter interface.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np

from pipeline.segmenters._common import MAX_COMPONENTS, check_choice, preprocess

#: The rules for the signal of a univariate method (``signal`` parameter).
SIGNALS = frozenset({"first_pc", "all"})


def univariate_signal(owner, X: np.ndarray, signal: str) -> np.ndarray:
    """The signal a univariate method segments, as an ``(n_frames, n_kept)`` array.

    Parameters
    ----------
    owner : Segmenter
        The segmenter asking (named in errors).
    X : ndarray of shape (n_frames, n_features)
    signal : {"first_pc", "all"}
        ``"first_pc"``: a one-column ``X`` (e.g. a TSSB series) is used as it is, values
        unchanged; with more columns, the first principal component of the standardised
        columns (each centred and divided by its standard deviation, then projected on the
        direction of largest variance; :func:`pipeline.segmenters._common.preprocess`, full SVD,
        so deterministic). ``"all"``: every column as it is (for a method that takes
        multivariate input).

    Returns
    -------
    ndarray of shape (n_frames, 1) or (n_frames, n_features)
    """
    check_choice(owner, "signal", signal, SIGNALS)
    if signal == "all" or X.shape[1] == 1:
        return X
    return preprocess(X, standardize=True, pca_components=1)[0]


def check_n_segments(owner, value) -> None:
    """``None`` (the method learns it), ``"reference"`` (the oracle count) or an int >= 1."""
    if value is None or value == "reference":
        return
    if isinstance(value, bool) or not isinstance(value, Integral) or not 1 <= value <= MAX_COMPONENTS:
        raise ValueError(f'{type(owner).__name__}: n_segments must be null (learned), "reference" or an '
                         f"integer in [1, {MAX_COMPONENTS}], got {value!r}")


def given_segment_count(owner, n_segments, reference) -> int | None:
    """The number of segments a fit is given: ``None`` when the method learns it.

    ``n_segments="reference"`` is the number of segments of ``reference`` (a
    :class:`~evaluation.segments.Segments`), which makes the segmenter an oracle baseline (its
    ``uses_reference`` is true and the harness passes the reference); an int is used as it is.
    """
    check_n_segments(owner, n_segments)
    if n_segments != "reference":
        return None if n_segments is None else int(n_segments)
    if reference is None:
        raise ValueError(f'{type(owner).__name__}: n_segments="reference" needs the reference segments '
                         "passed to fit(reference=<Segments>) (the oracle-count baseline), or set n_segments "
                         "to a number or null")
    if not hasattr(reference, "starts"):
        raise TypeError(f"{type(owner).__name__}: reference must be a Segments (evaluation.segments), got "
                        f"{type(reference).__name__}")
    return len(reference)
