"""Tolerance matching of predicted segments (or change points) against reference ones.

The paper's "similarity" (Lee et al., Humanoids 2012, Sec. V): a reference segment is *similar*
to a predicted segment when their timing agrees within a tolerance of ``tau`` frames;
similarity = similar / (reference segments kept after dropping short ones). Two things the paper
leaves open move the number, so each is a named choice here, and the two are orthogonal:

* the **reading** of "similar" decides which (reference, predicted) pairs are *candidates* and
  what each candidate costs (its offset);
* the **rule** decides which candidates are counted when one segment is a candidate of several.

Every rule works with every reading: the reading builds the bipartite graph of candidates with
integer costs, the rule picks pairs in it. ``matching.reading`` and ``matching.rule`` are the two
config keys.

Readings
--------
The sentence they read: "similar when timing differences of starting and ending points in the
basis skills are allowed the averaged 3.24 frames", and elsewhere "an average of 3-4 frames".
With ``ds = start_pred - start_ref`` and ``de = end_pred - end_ref`` of a pair:

``"both_ends"`` (default)
    ``|ds| <= tau`` and ``|de| <= tau``. Reads "timing differences of starting and ending points
    are allowed tau": each of the two differences is allowed ``tau``; "averaged 3.24" is then the
    mean of these differences over the matched pairs (:attr:`MatchResult.mean_offset`), which the
    tolerance bounds. Cost ``|ds| + |de|``, an integer in ``[0, 2 tau]``.
``"averaged"``
    ``(|ds| + |de|) / 2 <= tau``, i.e. ``|ds| + |de| <= 2 tau`` (exact in integers). Reads
    "allowed the averaged ... frames" as the average of the start and the end difference of
    one pair. Every ``both_ends`` candidate is one, so under a maximum matching this reading
    never counts fewer. Cost ``|ds| + |de|`` in ``[0, 2 tau]``.
``"start_points"``
    ``|ds| <= tau``: the boundary-level reading. A skill is delimited by its segmentation points
    (in the paper, a basis skill is the piece between two consecutive segmentation points), so
    the reference segments' start points are matched one-to-one to the predicted segments'
    start points within ``tau``; the end is not checked. Cost ``|ds|`` in ``[0, tau]``. Unlike
    :func:`evaluation.metrics.boundary_scores` (interior change points of the full reference
    partition, precision/recall/F1), the count is over the kept reference segments, so the
    fraction is comparable with the other readings.

A reading not implemented, and why: "the averaged 3.24 frames" as a bound on the *mean* offset
over the matched set (no bound on one pair). Nothing then stops a pair whose ends are hundreds of
frames apart from counting as similar when the other pairs are exact, so it is not a criterion
of one skill being similar to another.

Rules
-----
The paper does not say how a prediction that is a candidate of two references (or the
reverse) is counted:

``"optimal"``
    A maximum-cardinality one-to-one matching among the candidates; among all maximum
    matchings, one with the smallest total cost. This is the default and the only rule that
    never undercounts.
``"greedy_reference"``
    References in order (by start); each takes its closest still-unused prediction. This is
    TCPDBench's ``true_positives`` rule (van den Burg & Williams 2020, analysis/scripts/metrics.py).
``"greedy_nearest"``
    All candidates, globally closest first; a pair is kept when neither member is already used.
``"many_to_one"``
    A reference is similar if *any* prediction is a candidate; predictions may be reused.
    An upper bound of every one-to-one rule (not a matching).
``"ruptures"``
    ruptures' ``precision_recall`` rule (ruptures 1.1.x, metrics/precisionrecall.py): references
    in order, each *consumes every* still-unused candidate prediction and counts once if it
    consumed any. One reference can use up several predictions, so it can undercount.

In every rule, ties are broken deterministically (smaller offset, then smaller reference index,
then smaller prediction index). Tolerances are inclusive (``<= tau``); ruptures itself uses a
strict ``< margin``.

Exactness of ``"optimal"``: under every reading, candidate pairs ``(i, j)`` have integer cost
``c_ij`` in ``[0, 2 tau]``.
We give every candidate the weight ``c_ij - B`` with ``B = 1 + max(c) min(n_ref, n_pred)`` (counting
only rows and columns with a candidate) and every non-candidate weight 0, and solve the rectangular assignment problem (scipy's
``linear_sum_assignment``, which assigns every row of the smaller side). The candidate pairs of
any assignment form a matching ``M``, and every matching extends to an assignment, so the
minimum is ``min_M (cost(M) - B |M|)``. Since ``0 <= cost(M) <= max(c) |M| < B``, a matching with
one more pair always has a strictly smaller objective: cardinality dominates, and among maximum
matchings the total cost is minimal. All weights are small integers, exact in float64.

Speed: predictions are sorted by start (a :class:`~evaluation.segments.Segments` invariant), so
the candidates of every reference are found with ``np.searchsorted`` on the starts in
``O(n log n)`` (a window of ``tau`` for ``both_ends`` and ``start_points``, ``2 tau`` for
``averaged``, since ``|ds| <= |ds| + |de| <= 2 tau``), then filtered by the reading. Pairs
whose reference and prediction have no other candidate are taken directly (such an isolated
edge is in every maximum matching, and at the least cost); the assignment is solved only on the
rows and columns of the remaining, contested candidates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment

from evaluation.segments import Segments

#: The matching rules, in the order the docs describe them.
RULES: tuple[str, ...] = ("optimal", "greedy_reference", "greedy_nearest", "many_to_one", "ruptures")
#: The rules that return a one-to-one matching.
ONE_TO_ONE_RULES: tuple[str, ...] = ("optimal", "greedy_reference", "greedy_nearest")
#: The readings of "similar", in the order the docs describe them; the first is the default.
READINGS: tuple[str, ...] = ("both_ends", "averaged", "start_points")


def check_tolerance(tolerance, name: str = "tolerance") -> int:
    """``tolerance`` as a non-negative int, or a ValueError that says what is wrong."""
    if isinstance(tolerance, (bool, np.bool_)) or not isinstance(tolerance, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a whole number of frames >= 0, got {tolerance!r} ({type(tolerance).__name__})")
    if not float(tolerance).is_integer() or tolerance < 0:
        raise ValueError(f"{name} must be a whole number of frames >= 0, got {tolerance!r}")
    return int(tolerance)


def check_rule(rule: str) -> str:
    if rule not in RULES:
        raise ValueError(f"unknown matching rule {rule!r}; choose one of {', '.join(RULES)}")
    return rule


def check_reading(reading: str) -> str:
    if reading not in READINGS:
        raise ValueError(f"unknown reading of 'similar' {reading!r}; choose one of {', '.join(READINGS)}")
    return reading


def window_pairs(reference_keys: np.ndarray, predicted_keys_sorted: np.ndarray, tolerance: int):
    """Every pair ``(i, j)`` with ``|reference_keys[i] - predicted_keys_sorted[j]| <= tolerance``.

    ``predicted_keys_sorted`` must be sorted ascending. Returns two int64 arrays ``(i, j)``,
    ordered by ``i`` then ``j``. Cost ``O((n + m) log m + number of pairs)``.
    """
    ref = np.asarray(reference_keys, dtype=np.int64)
    pred = np.asarray(predicted_keys_sorted, dtype=np.int64)
    lo = np.searchsorted(pred, ref - tolerance, side="left")
    hi = np.searchsorted(pred, ref + tolerance, side="right")
    return expand_ranges(lo, hi)


def expand_ranges(lo: np.ndarray, hi: np.ndarray):
    """All ``(i, j)`` with ``lo[i] <= j < hi[i]``, as two int64 arrays ordered by ``i`` then ``j``."""
    counts = np.maximum(np.asarray(hi, dtype=np.int64) - lo, 0)
    i = np.repeat(np.arange(len(counts), dtype=np.int64), counts)
    # Position of each pair inside its run, added to that run's first j.
    run_start = np.repeat(np.cumsum(counts) - counts, counts)
    j = np.repeat(np.asarray(lo, dtype=np.int64), counts) + (np.arange(len(i), dtype=np.int64) - run_start)
    return i, j


def assign(ref_idx: np.ndarray, pred_idx: np.ndarray, cost: np.ndarray, rule: str = "optimal") -> np.ndarray:
    """Choose pairs among candidate pairs by ``rule`` (see the module docstring).

    Parameters
    ----------
    ref_idx, pred_idx : array of int
        The candidate pairs (each pair at most once).
    cost : array of int
        Non-negative integer cost of each candidate (its offset).
    rule : str
        One of :data:`RULES`.

    Returns
    -------
    pairs : ndarray of shape (n_pairs, 2)
        ``(ref_idx, pred_idx)`` rows sorted by reference index; for the many-to-one rules, one
        row per similar reference (with its closest prediction, which may repeat across rows).
    """
    check_rule(rule)
    ref_idx = np.asarray(ref_idx, dtype=np.int64)
    pred_idx = np.asarray(pred_idx, dtype=np.int64)
    cost = np.asarray(cost, dtype=np.int64)
    if len(ref_idx) == 0:
        return np.empty((0, 2), dtype=np.int64)
    if rule == "optimal":
        pairs = _optimal(ref_idx, pred_idx, cost)
    elif rule == "ruptures":
        pairs = _ruptures(ref_idx, pred_idx, cost)
    else:
        # np.lexsort: the last key is the primary one.
        if rule == "greedy_nearest":
            order = np.lexsort((pred_idx, ref_idx, cost))
        else:  # greedy_reference and many_to_one visit references in order, closest first
            order = np.lexsort((pred_idx, cost, ref_idx))
        pairs = _greedy(ref_idx[order], pred_idx[order], reuse=(rule == "many_to_one"))
    return pairs[np.argsort(pairs[:, 0], kind="stable")] if len(pairs) else pairs


def _optimal(ref_idx, pred_idx, cost) -> np.ndarray:
    # A candidate whose reference and prediction have no other candidate is a component of its
    # own: every maximum matching contains it. Most pairs are like that, so only the contested
    # rest goes to the assignment solver.
    alone = (np.bincount(ref_idx)[ref_idx] == 1) & (np.bincount(pred_idx)[pred_idx] == 1)
    pairs = [np.column_stack([ref_idx[alone], pred_idx[alone]])]
    if not alone.all():
        ref_idx, pred_idx, cost = ref_idx[~alone], pred_idx[~alone], cost[~alone]
        rows, row_of = np.unique(ref_idx, return_inverse=True)
        cols, col_of = np.unique(pred_idx, return_inverse=True)
        big = 1 + int(cost.max()) * min(len(rows), len(cols))  # > the cost of any matching
        weight = np.zeros((len(rows), len(cols)))
        weight[row_of, col_of] = cost - big
        r, c = linear_sum_assignment(weight)
        keep = weight[r, c] < 0  # candidate pairs only; zero-weight fillers are not matches
        pairs.append(np.column_stack([rows[r[keep]], cols[c[keep]]]))
    return np.concatenate(pairs).astype(np.int64)


def _greedy(ref_idx, pred_idx, reuse: bool) -> np.ndarray:
    used_ref: set[int] = set()
    used_pred: set[int] = set()
    out = []
    for i, j in zip(ref_idx.tolist(), pred_idx.tolist()):
        if i in used_ref or (not reuse and j in used_pred):
            continue
        used_ref.add(i)
        used_pred.add(j)
        out.append((i, j))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def _ruptures(ref_idx, pred_idx, cost) -> np.ndarray:
    # ruptures walks product(true, pred) in index order; a reference consumes every unused
    # prediction within the margin. We report each similar reference with its closest consumed one.
    order = np.lexsort((pred_idx, ref_idx))
    used_pred: set[int] = set()
    best: dict[int, tuple[int, int]] = {}
    for i, j, c in zip(ref_idx[order].tolist(), pred_idx[order].tolist(), cost[order].tolist()):
        if j in used_pred:
            continue
        used_pred.add(j)
        if i not in best or c < best[i][0]:
            best[i] = (c, j)
    return np.array([(i, j) for i, (_, j) in sorted(best.items())], dtype=np.int64).reshape(-1, 2)


@dataclass(frozen=True)
class MatchResult:
    """The outcome of matching predicted segments against reference segments.

    Attributes
    ----------
    pairs : ndarray of shape (n_similar, 2)
        ``(reference index, predicted index)`` of every similar reference, sorted by reference.
    n_reference, n_predicted : int
        Sizes of the two segmentations.
    start_offsets, end_offsets : ndarray of int
        Signed ``predicted - reference`` start and end of each pair.
    rule : str
    tolerance : int
    reading : str
        The reading of "similar" (one of :data:`READINGS`).
    """

    pairs: np.ndarray
    n_reference: int
    n_predicted: int
    start_offsets: np.ndarray
    end_offsets: np.ndarray
    rule: str
    tolerance: int
    reading: str = "both_ends"

    @property
    def n_similar(self) -> int:
        """Number of reference segments matched ("similar basis skills" in Fig. 13)."""
        return len(self.pairs)

    @property
    def similarity(self) -> float:
        """``n_similar / n_reference`` (a fraction; NaN when there is no reference segment)."""
        return self.n_similar / self.n_reference if self.n_reference else float("nan")

    @property
    def mean_start_offset(self) -> float:
        """Mean ``|start_pred - start_ref|`` over matched pairs, frames (NaN when none)."""
        return float(np.abs(self.start_offsets).mean()) if self.n_similar else float("nan")

    @property
    def mean_end_offset(self) -> float:
        """Mean ``|end_pred - end_ref|`` over matched pairs, frames (NaN when none)."""
        return float(np.abs(self.end_offsets).mean()) if self.n_similar else float("nan")

    @property
    def mean_offset(self) -> float:
        """Mean over matched pairs of ``(|ds| + |de|) / 2``, frames (NaN when none).

        This is the quantity tumbench compares with the paper's "3.24 frames (0.13 s)" on
        episode 0-2. The paper does not define that number precisely (it speaks of allowing "an
        average of 3-4 frames"); the mean absolute offset of the start and end points of matched
        segments is our reading of it.
        """
        if not self.n_similar:
            return float("nan")
        return float((np.abs(self.start_offsets) + np.abs(self.end_offsets)).mean() / 2)


def _segment_candidates(reference: Segments, predicted: Segments, tolerance: int, reading: str):
    """Candidate pairs of ``reading`` at ``tolerance``: ``(ri, pj, ds, de, cost, reach)``.

    ``ri, pj`` are ordered by ``ri`` then ``pj``; ``ds, de`` the signed start/end offsets;
    ``cost`` the integer offset the rules minimise; ``reach`` the smallest tolerance at which the
    pair is a candidate (so the candidates at any ``tau <= tolerance`` are those with
    ``reach <= tau``).
    """
    window = 2 * tolerance if reading == "averaged" else tolerance
    ri, pj = window_pairs(reference.starts, predicted.starts, window)
    ds = predicted.starts[pj] - reference.starts[ri]
    de = predicted.ends[pj] - reference.ends[ri]
    if reading == "both_ends":
        cost, reach = np.abs(ds) + np.abs(de), np.maximum(np.abs(ds), np.abs(de))
    elif reading == "averaged":
        cost = np.abs(ds) + np.abs(de)
        reach = (cost + 1) // 2  # (|ds| + |de|) / 2 <= tau  <=>  ceil((|ds| + |de|) / 2) <= tau
    else:  # start_points
        cost = reach = np.abs(ds)
    ok = reach <= tolerance
    return ri[ok], pj[ok], ds[ok], de[ok], cost[ok], reach[ok]


def _result(ri, pj, ds, de, cost, reference, predicted, tolerance, rule, reading) -> MatchResult:
    pairs = assign(ri, pj, cost, rule)
    # Offsets of the chosen pairs: look them up by pair key (ri, pj are sorted by ri then pj).
    key = ri * max(len(predicted), 1) + pj
    where = np.searchsorted(key, pairs[:, 0] * max(len(predicted), 1) + pairs[:, 1])
    return MatchResult(
        pairs=pairs, n_reference=len(reference), n_predicted=len(predicted),
        start_offsets=ds[where], end_offsets=de[where], rule=rule, tolerance=tolerance, reading=reading,
    )


def match_segments(reference: Segments, predicted: Segments, tolerance: int, rule: str = "optimal",
                   reading: str = "both_ends") -> MatchResult:
    """Match predicted segments to reference segments within ``tolerance``.

    Parameters
    ----------
    reference : Segments
        The reference segments (e.g. ``reference_segments(...).kept``: short ones removed).
    predicted : Segments
        The predicted segments (basis skills).
    tolerance : int
        The tolerance ``tau`` in frames; what it bounds depends on ``reading``.
    rule : str
        How pairs are chosen; one of :data:`RULES` (see the module docstring). ``"optimal"``
        maximises the number of similar segments, then minimises the total offset.
    reading : str
        Which pairs are similar; one of :data:`READINGS`. ``"both_ends"``: start and end each
        within ``tolerance``.

    Returns
    -------
    MatchResult
    """
    tolerance = check_tolerance(tolerance)
    check_rule(rule)
    check_reading(reading)
    ri, pj, ds, de, cost, _ = _segment_candidates(reference, predicted, tolerance, reading)
    return _result(ri, pj, ds, de, cost, reference, predicted, tolerance, rule, reading)


def similarity_curve(
    reference: Segments, predicted: Segments, tolerances: Iterable[int] = range(11), rule: str = "optimal",
    reading: str = "both_ends",
) -> pd.DataFrame:
    """Similarity at every tolerance: one row per tolerance, for ablations.

    The candidates are found once, at the largest tolerance, and filtered for each smaller one.

    Returns
    -------
    pandas.DataFrame
        Columns ``tolerance, n_reference, n_predicted, n_similar, similarity, mean_offset,
        mean_start_offset, mean_end_offset``.
    """
    taus = [check_tolerance(t, "every tolerance") for t in tolerances]
    check_rule(rule)
    check_reading(reading)
    rows = []
    if taus:
        ri, pj, ds, de, cost, reach = _segment_candidates(reference, predicted, max(taus), reading)
        for tau in taus:
            ok = reach <= tau
            m = _result(ri[ok], pj[ok], ds[ok], de[ok], cost[ok], reference, predicted, tau, rule, reading)
            rows.append({
                "tolerance": tau, "n_reference": m.n_reference, "n_predicted": m.n_predicted,
                "n_similar": m.n_similar, "similarity": m.similarity, "mean_offset": m.mean_offset,
                "mean_start_offset": m.mean_start_offset, "mean_end_offset": m.mean_end_offset,
            })
    columns = ["tolerance", "n_reference", "n_predicted", "n_similar", "similarity", "mean_offset",
               "mean_start_offset", "mean_end_offset"]
    return pd.DataFrame(rows, columns=columns)
