"""Helpers shared by the baseline segmenters: parameter checks, feature preprocessing, label runs.

Private to :mod:`pipeline.segmenters` (and :data:`MAX_SEED`, which the config validation shares);
not part of the segmenter interface.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import Callable

import math
import os

import numpy as np

#: The largest seed: numpy's ``RandomState`` (scikit-learn's and hmmlearn's ``random_state``)
#: takes ``[0, 2**32 - 1]``.
MAX_SEED = 2**32 - 1
#: Parallel workers beyond this many per core only oversubscribe the machine.
WORKERS_PER_CORE = 4
#: Every number a config or a segmenter takes has an upper bound that says what is sensible, so
#: a huge value is a bad setting found before any work, not an overflow (or a run that never ends)
#: after minutes of it. A count of frames (a tolerance, a minimum length, a window): ten million
#: frames are a day of 120 Hz capture, longer than any episode of motion data.
MAX_FRAMES = 10_000_000
#: Iterations of one iterative fit (EM, Baum-Welch): they converge in hundreds.
MAX_ITERATIONS = 100_000
#: Restarts of one fit (``n_init``): each is a whole fit.
MAX_RESTARTS = 1_000
#: Mixture components, HMM states, segments and PCA dimensions of one episode.
MAX_COMPONENTS = 10_000
#: The magnitude of a float parameter (a penalty, a convergence tolerance, a scale, a rate in Hz).
MAX_MAGNITUDE = 1e12


# -- parameter checks ---------------------------------------------------------------------------
def _who(owner) -> str:
    """The message's prefix: the owner's class (none for ``None``: a message that starts with the name)."""
    return "" if owner is None else f"{type(owner).__name__}: "


def check_seed(owner, name: str, value, *, optional: bool = False) -> None:
    """An integer in ``[0, MAX_SEED]`` (or ``None`` when ``optional``)."""
    if value is None and optional:
        return
    if isinstance(value, bool) or not isinstance(value, Integral) or not 0 <= value <= MAX_SEED:
        raise ValueError(f"{_who(owner)}{name} must be an integer in [0, 2**32 - 1] (numpy's seeds)"
                         f"{' or null' if optional else ''}, got {value!r}")


def check_n_jobs(owner, name: str, value) -> None:
    """``None``, or joblib's non-zero ``n_jobs`` (``-1`` every core, ``-2`` all but one) with at most
    :data:`WORKERS_PER_CORE` workers per core of this machine."""
    cores = os.cpu_count() or 1
    top = WORKERS_PER_CORE * cores
    if value is not None and (isinstance(value, bool) or not isinstance(value, Integral) or value == 0
                              or not -cores <= value <= top):
        raise ValueError(f"{_who(owner)}{name} must be an integer in [1, {top}] ({WORKERS_PER_CORE} per core of the "
                         f"{cores} here), or -1 (every core) down to -{cores}, or null, got {value!r}")


def check_choice(owner, name: str, value, choices) -> None:
    if value not in choices:
        raise ValueError(f"{type(owner).__name__}: {name} must be one of {sorted(choices)}, got {value!r}")


def is_finite(value) -> bool:
    """A real number (not a bool) that is finite as a float (an int too large for one is not)."""
    if isinstance(value, bool) or not isinstance(value, Real):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def check_int(owner, name: str, value, minimum: int, maximum: int, what: str = "") -> None:
    """An integer in ``[minimum, maximum]`` (``what``: what the bound is, e.g. "frames")."""
    if isinstance(value, bool) or not isinstance(value, Integral) or not minimum <= value <= maximum:
        raise ValueError(f"{_who(owner)}{name} must be an integer in [{minimum}, {maximum}]"
                         f"{f' ({what})' if what else ''}, got {value!r}")


def check_positive(owner, name: str, value, maximum: float = MAX_MAGNITUDE, what: str = "") -> None:
    """A finite number in ``(0, maximum]``."""
    if not is_finite(value) or not 0 < value <= maximum:
        raise ValueError(f"{_who(owner)}{name} must be a finite number in (0, {maximum:g}]"
                         f"{f' ({what})' if what else ''}, got {value!r}")


def check_bool(owner, name: str, value) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{type(owner).__name__}: {name} must be true or false, got {value!r}")


def check_pca_components(owner, name: str, value) -> None:
    """``None`` (keep every dimension), an int >= 1 (that many), or a float in (0, 1) (variance ratio)."""
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f"{type(owner).__name__}: {name} must be None, an int >= 1 or a float in (0, 1), got {value!r}")
    if isinstance(value, Integral):
        if not 1 <= value <= MAX_COMPONENTS:
            raise ValueError(f"{type(owner).__name__}: {name} must lie in [1, {MAX_COMPONENTS}] when an integer, "
                             f"got {value!r}")
    elif not (is_finite(value) and 0.0 < float(value) < 1.0):
        raise ValueError(
            f"{type(owner).__name__}: {name} as a float is a variance ratio and must lie in (0, 1), got {value!r}"
        )


# -- features -------------------------------------------------------------------------------------
def preprocess(X: np.ndarray, *, standardize: bool, pca_components) -> tuple[np.ndarray, dict]:
    """Optionally standardise each column, then optionally project on principal components.

    Parameters
    ----------
    X : ndarray of shape (n_frames, n_features)
    standardize : bool
        Centre every column and divide it by its standard deviation (constant columns are only
        centred: dividing by a zero spread would make them NaN).
    pca_components : None, int or float
        ``None`` keeps the (standardised) columns; an int keeps that many principal components
        (capped at ``min(n_frames, n_features)``); a float in (0, 1) keeps the fewest components
        whose cumulative explained-variance ratio reaches it. The PCA uses the full SVD, so it is
        deterministic (scikit-learn fixes the sign of every component).

    Returns
    -------
    Z : ndarray of shape (n_frames, n_kept)
    info : dict
        ``n_dims`` (columns of ``Z``) and ``explained_variance_ratio`` (cumulative ratio kept, or
        ``None`` without PCA).
    """
    Z = X
    if standardize:
        scale = X.std(axis=0)
        Z = (X - X.mean(axis=0)) / np.where(scale > 0, scale, 1.0)
    if pca_components is None:
        return Z, {"n_dims": Z.shape[1], "explained_variance_ratio": None}
    from sklearn.decomposition import PCA

    if isinstance(pca_components, Integral):
        pca_components = min(int(pca_components), *Z.shape)
    pca = PCA(n_components=pca_components, svd_solver="full").fit(Z)
    return pca.transform(Z), {
        "n_dims": int(pca.n_components_),
        "explained_variance_ratio": float(pca.explained_variance_ratio_.sum()),
    }


# -- runs of a per-frame label ---------------------------------------------------------------------
def runs(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal runs of equal values: ``(starts, ends, values)``, half-open ``[start, end)``."""
    labels = np.asarray(labels)
    if len(labels) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, labels[:0]
    starts = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]])
    ends = np.r_[starts[1:], len(labels)]
    return starts, ends, labels[starts]


def change_points(labels: np.ndarray) -> np.ndarray:
    """Frames where the label differs from the previous frame's (interior boundaries)."""
    return runs(labels)[0][1:]


#: ``choose(run, left, right, left_label, right_label) -> bool``: True to give the run (a
#: ``(start, end)`` pair) the label of its left neighbour, False for the right one.
Chooser = Callable[[tuple[int, int], tuple[int, int], tuple[int, int], object, object], bool]


def longer_neighbour(run, left, right, left_label, right_label) -> bool:
    """Default :data:`Chooser`: join the longer neighbour (ties: the left one)."""
    return (left[1] - left[0]) >= (right[1] - right[0])


def merge_runs(
    labels: np.ndarray,
    pick: Callable[[np.ndarray, np.ndarray], int | None],
    choose: Chooser = longer_neighbour,
) -> np.ndarray:
    """Relabel runs one at a time until ``pick`` finds none left to merge (or one run remains).

    ``pick(starts, ends)`` returns the index of the run to merge next, or ``None`` to stop. The
    run takes the label of one neighbour: at an end of the sequence, the only one; between two,
    the one ``choose`` picks. When both neighbours share a label (e.g. a binary moving/resting
    signal) the three runs become one, so the run and both boundaries around it disappear.

    Returns a new array; ``labels`` is not modified.
    """
    out = np.array(labels, copy=True)
    while True:
        starts, ends, values = runs(out)
        if len(starts) <= 1:
            return out
        k = pick(starts, ends)
        if k is None:
            return out
        if k == 0:
            new = values[1]
        elif k == len(starts) - 1:
            new = values[k - 1]
        else:
            run, left, right = ((int(starts[j]), int(ends[j])) for j in (k, k - 1, k + 1))
            new = values[k - 1] if choose(run, left, right, values[k - 1], values[k + 1]) else values[k + 1]
        out[starts[k]:ends[k]] = new


def merge_short_runs(labels: np.ndarray, min_length: int, choose: Chooser = longer_neighbour) -> np.ndarray:
    """:func:`merge_runs` on the runs shorter than ``min_length`` frames, shortest (then earliest) first."""

    def shortest(starts, ends):
        lengths = ends - starts
        k = int(np.argmin(lengths))
        return k if lengths[k] < min_length else None

    return merge_runs(labels, shortest, choose)
