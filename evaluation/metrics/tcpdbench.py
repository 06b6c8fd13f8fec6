"""Change-point F1 as TCPDBench defines it (``f1_tcpdbench``), beside our optimal ``boundary_f1``.

Definition (van den Burg & Williams, "An evaluation of change point detection algorithms", 2020,
section 4.1 and the benchmark's analysis/scripts/metrics.py and summarize.py). For a series of
``n`` samples, annotators ``k = 1..K`` with change points ``T_k`` and predicted change points ``X``:

1. clean the predictions: duplicates dropped, and every point outside ``[1, n - 2]`` dropped (the
   first index 0 and the last index n - 1 are where several methods report a change by default);
2. add the trivial change point 0 to ``X`` and to every ``T_k``; ``T* = T_1 | ... | T_K``;
3. ``TP(T, X)``: each true point, in ascending order, takes its closest still unused prediction
   within ``margin`` samples (a tie goes to the smaller prediction); ``TP`` counts the true
   points that found one;
4. precision ``P = TP(T*, X) / |X|`` against the union of the annotators, recall
   ``R = mean_k TP(T_k, X) / |T_k|``, the mean over annotators, and ``F1 = 2 P R / (P + R)``.

Because 0 is in both sets, ``TP >= 1``, so P, R and F1 are always defined and never 0: the zero
baseline (no change point) scores ``P = 1``, ``R = 1 / (|T| + 1)`` with one annotator.

How it differs from :func:`evaluation.metrics.boundary.boundary_scores` (``boundary_f1``): that
one does not add 0, keeps every prediction, and counts a maximum one-to-one matching, where the
greedy pass here can miss a pair: true = [100, 107], predicted = [96, 103], margin 5: 100 takes its
closest, 103, and 107 is left with 96, too far; the optimal matching pairs 100-96 and 107-103.

TCPDBench walks the true points in the iteration order of a Python ``set``, which is ascending
for small integers but not always; the two orders can differ only when two true points within
``2 * margin`` of each other compete for one prediction. Here the order is ascending, always.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

#: TCPDBench's margin, in samples.
TCPDBENCH_MARGIN = 5


@dataclass(frozen=True)
class TcpdbenchF1:
    """F1, precision and recall as TCPDBench computes them (see the module docstring)."""

    f1: float
    precision: float
    recall: float


def _points(values, name: str) -> np.ndarray:
    arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise ValueError(f"{name} must be whole sample indices, got {arr[:5]!r}")
    return np.unique(arr.astype(np.int64).reshape(-1))


def greedy_true_positives(true_points, predicted, margin: int) -> int:
    """Step 3 of the module docstring: how many of ``true_points`` (ascending) each take their
    closest unused prediction within ``margin`` (ties: the smaller prediction)."""
    used = np.zeros(len(predicted), dtype=bool)
    count = 0
    for t in np.sort(true_points):
        dist = np.abs(predicted - t)
        free = np.flatnonzero(~used & (dist <= margin))
        if len(free):
            best = free[np.lexsort((predicted[free], dist[free]))[0]]
            used[best] = True
            count += 1
    return count


def tcpdbench_f1(annotations: Sequence[Iterable[int]], predictions: Iterable[int], n_obs: int,
                 margin: int = TCPDBENCH_MARGIN) -> TcpdbenchF1:
    """F1, precision and recall of ``predictions`` against one or more annotators, as TCPDBench.

    Parameters
    ----------
    annotations : sequence of iterables of int
        One set of change points per annotator (0-based sample indices).
    predictions : iterable of int
        The predicted change points.
    n_obs : int
        Length of the series in samples (predictions outside ``[1, n_obs - 2]`` are dropped).
    margin : int
        Largest distance of a true and a predicted point that still pair, samples (TCPDBench: 5).

    Returns
    -------
    TcpdbenchF1
    """
    if isinstance(margin, bool) or not isinstance(margin, (int, np.integer)) or margin < 0:
        raise ValueError(f"margin must be a whole number of samples >= 0, got {margin!r}")
    if isinstance(n_obs, bool) or not isinstance(n_obs, (int, np.integer)) or n_obs < 1:
        raise ValueError(f"n_obs must be a whole number >= 1, got {n_obs!r}")
    if len(annotations) == 0:
        raise ValueError("at least one annotator's change points are needed (an empty list is one with none)")
    pred = _points(predictions, "predictions")
    pred = np.union1d(pred[(pred >= 1) & (pred <= n_obs - 2)], [0])
    truths = [np.union1d(_points(a, "annotations"), [0]) for a in annotations]
    union = np.unique(np.concatenate(truths))
    precision = greedy_true_positives(union, pred, margin) / len(pred)
    recall = float(np.mean([greedy_true_positives(t, pred, margin) / len(t) for t in truths]))
    return TcpdbenchF1(f1=2 * precision * recall / (precision + recall), precision=precision, recall=recall)
