"""Chance-level controls: what a segmentation with the same number of segments scores by chance.

A similarity means little without the score of a segmentation that knows nothing but the
number of segments. For a predicted segmentation of ``K`` segments over ``N`` frames, computed
from that segmentation alone (no refit):

``uniform``
    ``K`` equal-length segments: segment ``k`` starts at frame ``round(k N / K)`` (numpy's
    round-half-to-even), the same placement as the ``uniform`` segmenter.
``random``
    ``R`` draws, each ``K - 1`` boundaries drawn uniformly without replacement from the
    admissible frames ``1 .. N - 1`` (a boundary ``b`` starts a segment at frame ``b``; frame 0
    always starts one), so every draw is a tiling of ``K`` non-empty segments.

For each metric (similarity under every reading of :mod:`evaluation.matching` at the
configured tolerance and at every tolerance of the curve, boundary F1 at the margin, covering,
Hausdorff distance),
:func:`summarize` reports the random control's mean, its central 95% interval (the 2.5th and
97.5th percentiles of the draws, numpy's default linear interpolation), the standard error of the
mean (sample standard deviation / sqrt(R)), the lift (ours - random mean) and the empirical
p-value ``(1 + #{draws scoring at least as well as ours}) / (1 + R)`` (the add-one convention of
North, Curtis & Sham, "A note on the calculation of empirical P values from Monte Carlo
procedures", AJHG 2002, and Phipson & Smyth, "Permutation P-values should never be zero", 2010:
ours counts as one of the draws, so p is never 0 and is a valid p-value under the null that ours
is one more random draw; its smallest value is ``1 / (1 + R)``). "At least as well" is ``>=``
for every metric but the Hausdorff distance, where it is ``<=`` (and a negative lift is good).

Draws. ``R`` is at least ``matching.chance.draws`` (default 1000). The standard error of the
mean is ``s / sqrt(R)``: on episode 0-0 (1241 frames, 87 kept reference segments, K = 72 or 243)
the standard deviation ``s`` of the draws is 1.7 to 4.7 points for every metric in [0, 1], so
``R = 1000`` gives a standard error of 0.05 to 0.15 points, below the 0.5 points asked of it.
With few reference segments (3 in a robot demonstration) ``s`` can reach 20 points, so the
evaluate stage passes ``max_standard_error = matching.chance.max_standard_error`` (0.005, i.e.
0.5 points): while some metric's standard error at the configured tolerance is not below it, more
draws are taken, to ``ceil(1.1 (s / 0.005)^2) + 1``, at most 10 001 (where the bound holds for any
metric in [0, 1]: Popoviciu's inequality gives ``s <= 0.5 sqrt(R / (R - 1))``). The draws used
and the standard errors are recorded (``chance_draws``, ``random_<metric>_se``). Bounding ``s`` a
priori would need 10 001 draws for every row, ten times the cost, for a guarantee the top-up
gives where it is needed.

Seeding. The draws come from ``numpy.random.default_rng([seed, N, K])``: the top-level ``seed``
and the segmentation's own size, nothing else. The same config and seed give the same draws,
and two segmenters with the same ``K`` on the same episode are compared with the same draws
(common random numbers).

Exactness and speed (the ``"optimal"`` rule). The control must score every draw exactly as
:func:`~evaluation.matching.match_segments` scores ours; only the number of similar segments is
needed, and the optimal rule's count is the maximum cardinality of a one-to-one matching of the
candidates. For ``both_ends``, ``start_points`` and boundary change points, the candidates of
reference ``i`` are a contiguous range ``[lo_i, hi_i)`` of predictions (the predictions whose
start lies within ``tau`` of the reference's start is a range of the sorted starts, likewise for
the ends, and the intersection of two ranges is a range), and ``lo_i``, ``hi_i`` never decrease
with ``i``. On such a graph this greedy is maximum: *reference ``i`` in order takes the smallest
free candidate, ``f = max(lo_i, next)`` where ``next`` is one past the last prediction taken,
when ``f < hi_i``*. Proof: a maximum matching can be uncrossed (if ``i < i'`` hold ``j > j'``,
the monotone ranges contain ``j'`` for ``i`` and ``j`` for ``i'``: swap them). Take an uncrossed
maximum matching ``M`` agreeing with the greedy before ``i``. If the greedy matches ``i`` to
``f`` and ``M`` matches ``i`` to ``j != f``, then ``j > f`` and no later reference uses ``f`` in
``M`` (uncrossed), so ``(i, f)`` may replace ``(i, j)``. If ``M`` leaves ``i`` free, ``f`` is
used by a later reference (else ``M`` was not maximum) and ``(i, f)`` replaces that pair. If the
greedy leaves ``i`` free, every candidate ``j >= next`` of ``i`` is ``>= hi_i``, so ``M`` leaves
it free too. Each step keeps ``M`` maximum and uncrossed, so the greedy's count is the maximum.
The greedy runs as one loop over the ``n`` references with numpy operations over all draws and
tolerances at once: ``O(n R T)`` work in ``n`` vector steps. The ``averaged`` reading's
candidates need not be a range (a long-short-long run of predictions inside one reference can
leave the short one out), so its count comes from Hopcroft-Karp
(``scipy.sparse.csgraph.maximum_bipartite_matching``) on one block-diagonal graph holding every
draw, one call per tolerance. Covering is vectorised the same way (every draw laid end to end on
one axis). Any other rule is scored by :func:`chance_scores_loop`, the per-draw loop over the
ordinary metric functions (slower, same numbers); the tests check the vectorised scores equal
that loop's.

Public API (stable; the evaluate stage and the reproduction study use it):

- :func:`uniform_boundaries(n_frames, n_segments) <uniform_boundaries>` -> interior boundaries.
- :func:`random_boundaries(n_frames, n_segments, n_draws, random_state) <random_boundaries>`
  -> ``(R, K - 1)`` sorted boundaries.
- :func:`chance_controls(reference, predicted, *, tolerance, tolerances, margin, rule, readings,
  n_draws, random_state, level, max_standard_error, max_draws) <chance_controls>` -> :class:`ChanceControls` (uniform scores, the
  ``R`` random scores of every metric, and :meth:`ChanceControls.summary` /
  :meth:`ChanceControls.curve_summary` against our scores).
- :func:`summarize(ours, draws, level=0.95) <summarize>` -> dict with ``mean, low, high, se,
  lift, p_value``.
- :func:`control_fields(metric) <control_fields>`: the record field names of one metric's
  controls (``uniform_<m>``, ``random_<m>_mean|low|high|se``, ``<m>_lift``, ``<m>_p_value``).
- :func:`similarity_counts`, :func:`matched_point_counts`, :func:`coverings`: the vectorised
  scorers, and :func:`chance_scores_loop`, the per-draw reference implementation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from evaluation.matching import (
    READINGS,
    check_reading,
    check_rule,
    check_tolerance,
    expand_ranges,
    similarity_curve,
)
from evaluation.metrics.boundary import boundary_scores
from evaluation.metrics.covering import best_jaccard, segment_covering
from evaluation.metrics.hausdorff import hausdorff_distance
from evaluation.segments import ReferenceSegments, Segments

#: Default number of random draws (see the module docstring for why 1000).
DEFAULT_DRAWS = 1000
#: Default level of the central interval of the random control.
DEFAULT_LEVEL = 0.95
#: Default largest standard error (a fraction: 0.5 points) of a random mean before more draws.
DEFAULT_MAX_STANDARD_ERROR = 0.005
#: Metrics where a smaller value is better (their p-value counts draws scoring <= ours).
LOWER_IS_BETTER = frozenset({"hausdorff"})
#: Most draws a top-up takes: with 10 001 draws any [0, 1] metric's standard error is <= 0.5 points.
MAX_DRAWS = 10_001


def similarity_metric(reading: str) -> str:
    """Record name of the similarity under ``reading``: ``similarity_<reading>``."""
    return f"similarity_{check_reading(reading)}"


def control_fields(metric: str) -> dict[str, str]:
    """The record field names of the controls of ``metric`` (e.g. ``"similarity"``)."""
    return {"uniform": f"uniform_{metric}", "mean": f"random_{metric}_mean", "low": f"random_{metric}_low",
            "high": f"random_{metric}_high", "se": f"random_{metric}_se", "lift": f"{metric}_lift",
            "p_value": f"{metric}_p_value"}


# -- the control segmentations ------------------------------------------------------------------

def _check_size(n_frames: int, n_segments: int) -> tuple[int, int]:
    n_frames, n_segments = int(n_frames), int(n_segments)
    if n_frames < 1 or not 1 <= n_segments <= n_frames:
        raise ValueError(f"need 1 <= n_segments <= n_frames, got {n_segments} segments over {n_frames} frames")
    return n_frames, n_segments


def uniform_boundaries(n_frames: int, n_segments: int) -> np.ndarray:
    """Interior boundaries of ``n_segments`` equal-length segments: ``round(k N / K)``, k = 1..K-1."""
    n_frames, k = _check_size(n_frames, n_segments)
    return np.round(np.arange(1, k) * n_frames / k).astype(np.int64)


#: Uniform keys drawn at once (32 MB of float64, as much again for their ranks): the draws are
#: made this many keys at a time, so their working set does not grow with ``R x N``.
DRAW_CHUNK_ELEMENTS = 4_000_000


def random_boundaries(n_frames: int, n_segments: int, n_draws: int, random_state=0) -> np.ndarray:
    """``n_draws`` sets of ``n_segments - 1`` boundaries drawn uniformly without replacement from
    ``1 .. n_frames - 1``, each sorted: an int64 array of shape ``(n_draws, n_segments - 1)``.

    ``random_state``: an int, a sequence of ints, or a ``numpy.random.Generator``. The rows are
    those of :func:`random_boundary_chunks` (the same numbers whatever the chunk size).
    """
    chunks = list(random_boundary_chunks(n_frames, n_segments, n_draws, random_state))
    return np.concatenate(chunks) if chunks else np.empty((0, max(int(n_segments) - 1, 0)), dtype=np.int64)


def random_boundary_chunks(n_frames: int, n_segments: int, n_draws: int, random_state=0):
    """:func:`random_boundaries` a few draws at a time: yields ``(r, n_segments - 1)`` arrays whose
    rows, in order, are the ``n_draws`` draws. Each chunk draws at most
    :data:`DRAW_CHUNK_ELEMENTS` keys; the generator's stream is read in the same order whatever
    the chunk size (a draw is ``N - 1`` consecutive doubles of it), so the draws are the same."""
    n_frames, k = _check_size(n_frames, n_segments)
    if int(n_draws) < 0:
        raise ValueError(f"n_draws must be >= 0, got {n_draws}")
    rng = random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(random_state)
    n_draws, m = int(n_draws), k - 1
    if m == 0:
        if n_draws:
            yield np.empty((n_draws, 0), dtype=np.int64)
        return
    size = max(1, DRAW_CHUNK_ELEMENTS // (n_frames - 1))
    for start in range(0, n_draws, size):
        # The m smallest of N - 1 i.i.d. uniform keys: a uniformly random m-subset of the frames.
        keys = rng.random((min(size, n_draws - start), n_frames - 1))
        chosen = np.argpartition(keys, m - 1, axis=1)[:, :m] if m < n_frames - 1 else np.argsort(keys, axis=1)
        del keys
        yield np.sort(chosen, axis=1).astype(np.int64) + 1


def _tilings(boundaries: np.ndarray, n_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Starts and ends, each ``(R, K)``, of the tilings cut at each row of ``boundaries``."""
    r = len(boundaries)
    starts = np.concatenate([np.zeros((r, 1), dtype=np.int64), boundaries], axis=1)
    ends = np.concatenate([boundaries, np.full((r, 1), n_frames, dtype=np.int64)], axis=1)
    return starts, ends


# -- vectorised scorers ---------------------------------------------------------------------------

def _count_table(sorted_rows: np.ndarray, size: int) -> np.ndarray:
    """``table[r, x]`` = the number of values of row ``r`` below ``x``, for ``x`` in ``0 .. size``
    (values are distinct whole frames in ``[0, size)``). A lookup in it is
    ``searchsorted(row, x)`` for every row at once, without a binary search."""
    n_rows = len(sorted_rows)
    marks = np.zeros((n_rows, size + 1), dtype=np.int32)
    marks[np.repeat(np.arange(n_rows), sorted_rows.shape[1]), sorted_rows.ravel() + 1] = 1
    return np.cumsum(marks, axis=1, dtype=np.int32)


def _ranges(table: np.ndarray, queries: np.ndarray, low: np.ndarray, high: np.ndarray):
    """For each row ``r`` of the values behind ``table`` (:func:`_count_table`), each query value
    ``q`` (n,) and each offset pair ``(low[t], high[t])``: the index range ``[a, b)`` of the row's
    values within ``[q - low[t], q + high[t]]``. Returns ``a, b`` of shape ``(n, R, T)``."""
    size = table.shape[1] - 1
    rows = np.arange(len(table))[None, :, None]
    a = table[rows, np.clip(queries[:, None, None] - low[None, None, :], 0, size)]
    b = table[rows, np.clip(queries[:, None, None] + high[None, None, :] + 1, 0, size)]
    return a, b


def _greedy_counts(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Maximum matching size on monotone range graphs (module docstring): ``lo, hi`` of shape
    ``(n, ...)``, one range per reference; returns the count of shape ``lo.shape[1:]``."""
    nxt = np.zeros(lo.shape[1:], dtype=np.int64)
    count = np.zeros(lo.shape[1:], dtype=np.int64)
    for i in range(len(lo)):
        f = np.maximum(lo[i], nxt)
        ok = f < hi[i]
        count += ok
        nxt = np.where(ok, f + 1, nxt)
    return count


def similarity_counts(reference: Segments, boundaries: np.ndarray, n_frames: int, tolerances: Sequence[int],
                      reading: str = "both_ends") -> np.ndarray:
    """Number of similar reference segments under the ``"optimal"`` rule, for every draw (row of
    ``boundaries``, the interior boundaries of a tiling of ``n_frames``) and every tolerance:
    an int array of shape ``(R, T)``. Equal to ``match_segments(reference, draw, tau, "optimal",
    reading).n_similar`` for each draw and tau (see the module docstring)."""
    check_reading(reading)
    taus = np.array([check_tolerance(t, "every tolerance") for t in tolerances], dtype=np.int64)
    boundaries = np.asarray(boundaries, dtype=np.int64).reshape(len(boundaries), -1)
    n_draws = len(boundaries)
    if len(reference) == 0 or n_draws == 0 or len(taus) == 0:
        return np.zeros((n_draws, len(taus)), dtype=np.int64)
    starts, ends = _tilings(boundaries, n_frames)
    start_table = _count_table(starts, n_frames + 1)
    if reading != "averaged":
        a, b = _ranges(start_table, reference.starts, taus, taus)
        if reading == "both_ends":
            c, d = _ranges(_count_table(ends, n_frames + 1), reference.ends, taus, taus)
            a, b = np.maximum(a, c), np.minimum(b, d)
        return _greedy_counts(a, b).reshape(n_draws, len(taus))
    return _averaged_counts(reference, starts, ends, taus, start_table)


def _averaged_counts(reference: Segments, starts, ends, taus, start_table) -> np.ndarray:
    n_draws, width = starts.shape
    n_ref = len(reference)
    tmax = int(taus.max())
    window = np.array([2 * tmax])
    a, b = _ranges(start_table, reference.starts, window, window)  # (n, R, 1): |ds| <= 2 tau_max
    # Rows of the block-diagonal graph: (draw, reference) -> draw * n + reference.
    a = a[:, :, 0].T.ravel()
    b = b[:, :, 0].T.ravel()
    row, local = expand_ranges(a, b)
    draw = row // n_ref
    col = draw * width + local
    i = row % n_ref
    cost = (np.abs(starts.ravel()[col] - reference.starts[i]) + np.abs(ends.ravel()[col] - reference.ends[i]))
    reach = (cost + 1) // 2
    keep = reach <= tmax
    row, col, reach = row[keep], col[keep], reach[keep]  # still ordered by row
    out = np.zeros((n_draws, len(taus)), dtype=np.int64)
    n_rows, n_cols = n_draws * n_ref, n_draws * width
    for t, tau in enumerate(taus):
        ok = reach <= tau
        r, c = row[ok], col[ok]
        # A candidate whose row and column have no other candidate is in every maximum matching:
        # count those directly (most pairs), and solve only the contested rest.
        alone = (np.bincount(r, minlength=n_rows)[r] == 1) & (np.bincount(c, minlength=n_cols)[c] == 1)
        out[:, t] = np.bincount(r[alone] // n_ref, minlength=n_draws)
        r, c = r[~alone], c[~alone]
        if len(r):
            # Rows are sorted: the CSR index pointer is the running count of candidates per row.
            indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n_rows))])
            graph = csr_matrix((np.ones(len(r), dtype=np.int8), c, indptr), shape=(n_rows, n_cols))
            matched = maximum_bipartite_matching(graph, perm_type="column") >= 0
            out[:, t] += matched.reshape(n_draws, n_ref).sum(axis=1)
    return out


def matched_point_counts(true_points, boundaries: np.ndarray, margin: int) -> np.ndarray:
    """True change points matched one-to-one within ``margin`` (the ``"optimal"`` rule) by each
    row of ``boundaries``: shape ``(R,)``. Equal to ``boundary_scores(true, row, margin).n_matched``."""
    margin = check_tolerance(margin, "margin")
    true = np.unique(np.asarray(true_points, dtype=np.int64).reshape(-1))
    boundaries = np.asarray(boundaries, dtype=np.int64).reshape(len(boundaries), -1)
    if len(true) == 0 or boundaries.shape[1] == 0:
        return np.zeros(len(boundaries), dtype=np.int64)
    m = np.array([margin])
    a, b = _ranges(_count_table(boundaries, int(max(true.max(), boundaries.max())) + 1), true, m, m)
    return _greedy_counts(a, b)[:, 0]


def hausdorff_distances(true_points, boundaries: np.ndarray) -> np.ndarray:
    """Hausdorff distance between the true change points and each row of ``boundaries``: shape
    ``(R,)``. Equal to ``hausdorff_distance(true, row)`` (0 when both are empty, inf when one is)."""
    true = np.unique(np.asarray(true_points, dtype=np.int64).reshape(-1))
    boundaries = np.asarray(boundaries, dtype=np.int64).reshape(len(boundaries), -1)
    n_draws, width = boundaries.shape
    if len(true) == 0 or width == 0:
        return np.full(n_draws, 0.0 if len(true) == 0 and width == 0 else np.inf)
    # From each predicted point to the nearest true one: true is one sorted array.
    k = np.searchsorted(true, boundaries)
    to_true = np.minimum(np.abs(boundaries - true[np.clip(k - 1, 0, len(true) - 1)]),
                         np.abs(boundaries - true[np.clip(k, 0, len(true) - 1)])).max(axis=1)
    # From each true point to the nearest predicted one of every row, via the count table.
    table = _count_table(boundaries, int(max(true.max(), boundaries.max())) + 1)
    j = table[:, np.minimum(true, table.shape[1] - 1)]  # (R, n_true): predicted points below t
    rows = np.arange(n_draws)[:, None]
    left = boundaries[rows, np.clip(j - 1, 0, width - 1)]
    right = boundaries[rows, np.clip(j, 0, width - 1)]
    to_pred = np.minimum(np.abs(true[None, :] - left), np.abs(true[None, :] - right)).max(axis=1)
    return np.maximum(to_true, to_pred).astype(float)


def coverings(reference: Segments, boundaries: np.ndarray, n_frames: int) -> np.ndarray:
    """Segment covering of ``reference`` (a partition of ``n_frames``) by each row's tiling: shape
    ``(R,)``. Equal to ``segment_covering(reference, Segments.from_boundaries(row, n_frames))``."""
    boundaries = np.asarray(boundaries, dtype=np.int64).reshape(len(boundaries), -1)
    n_draws = len(boundaries)
    if n_draws == 0:
        return np.zeros(0)
    starts, ends = _tilings(boundaries, n_frames)
    shift = np.arange(n_draws, dtype=np.int64)[:, None] * n_frames  # draws end to end
    ref_s = (reference.starts[None, :] + shift).ravel()
    ref_e = (reference.ends[None, :] + shift).ravel()
    best = best_jaccard(ref_s, ref_e, (starts + shift).ravel(), (ends + shift).ravel()).reshape(n_draws, -1)
    return (best * reference.lengths[None, :]).sum(axis=1) / n_frames


# -- the reference loop -------------------------------------------------------------------------

def chance_scores_loop(reference: ReferenceSegments, boundaries: np.ndarray, n_frames: int, *,
                       tolerances: Sequence[int], margin: int, rule: str = "optimal",
                       readings: Sequence[str] = READINGS) -> dict[str, np.ndarray]:
    """Every metric of every draw, one draw at a time through the ordinary metric functions.

    The baseline the vectorised scorers are checked and timed against, and the scorer of any
    rule other than ``"optimal"``. Returns ``{"similarity_<reading>": (R, T) fractions,
    "boundary_f1": (R,), "covering": (R,), "hausdorff": (R,)}``.
    """
    taus = list(tolerances)
    n_kept = len(reference.kept)
    out = {similarity_metric(r): np.zeros((len(boundaries), len(taus))) for r in readings}
    f1, cov, haus = np.zeros(len(boundaries)), np.zeros(len(boundaries)), np.zeros(len(boundaries))
    for k, row in enumerate(np.asarray(boundaries).reshape(len(boundaries), -1)):
        draw = Segments.from_boundaries(row, n_frames)
        for r in readings:
            curve = similarity_curve(reference.kept, draw, taus, rule, r)
            out[similarity_metric(r)][k] = curve["n_similar"].to_numpy() / n_kept if n_kept else np.nan
        # Boundary F1 is always the optimal matching's, as in the evaluate stage.
        f1[k] = boundary_scores(reference.all.boundaries, draw.boundaries, margin).f1
        cov[k] = segment_covering(reference.all, draw)
        haus[k] = hausdorff_distance(reference.all.boundaries, draw.boundaries)
    out["boundary_f1"], out["covering"], out["hausdorff"] = f1, cov, haus
    return out


#: Elements of the largest working array of one chunk of draws (bounds the memory: ~16 MB of int32).
CHUNK_ELEMENTS = 4_000_000


def _vectorised_scores(reference: ReferenceSegments, boundaries, n_frames, *, tolerances, margin, readings):
    """:func:`_chunk_scores` over chunks of draws small enough that no working array (a count
    table of ``N + 2`` per draw, ranges of ``n x T`` per draw) exceeds :data:`CHUNK_ELEMENTS`."""
    per_draw = max(n_frames + 2, 2 * len(reference.kept) * max(len(tolerances), 1), 1)
    size = max(1, CHUNK_ELEMENTS // per_draw)
    parts = [_chunk_scores(reference, boundaries[i:i + size], n_frames, tolerances=tolerances, margin=margin,
                           readings=readings) for i in range(0, max(len(boundaries), 1), size)]
    return {m: np.concatenate([p[m] for p in parts]) for m in parts[0]}


def _chunk_scores(reference: ReferenceSegments, boundaries, n_frames, *, tolerances, margin, readings):
    n_kept = len(reference.kept)
    out = {}
    for r in readings:
        counts = similarity_counts(reference.kept, boundaries, n_frames, tolerances, r)
        out[similarity_metric(r)] = counts / n_kept if n_kept else np.full(counts.shape, np.nan)
    n_true, n_pred = len(np.unique(reference.all.boundaries)), boundaries.shape[1]
    tp = matched_point_counts(reference.all.boundaries, boundaries, margin)
    out["boundary_f1"] = 2 * tp / (n_true + n_pred) if n_true + n_pred else np.full(len(boundaries), np.nan)
    out["covering"] = coverings(reference.all, boundaries, n_frames)
    out["hausdorff"] = hausdorff_distances(reference.all.boundaries, boundaries)
    return out


# -- summaries ----------------------------------------------------------------------------------

def summarize(ours: float, draws, level: float = DEFAULT_LEVEL, higher_is_better: bool = True) -> dict[str, float]:
    """Mean, central ``level`` interval, standard error of the mean, lift and empirical p-value
    of ``ours`` against the random ``draws`` of one metric (module docstring). "At least as
    well" is ``>=`` when ``higher_is_better``, else ``<=`` (Hausdorff, a distance).

    Returns ``{"mean", "low", "high", "se", "lift", "p_value"}``; all NaN without draws, lift and
    p-value NaN when ``ours`` is NaN.
    """
    draws = np.asarray(draws, dtype=float).reshape(-1)
    draws = draws[~np.isnan(draws)]
    finite = draws[np.isfinite(draws)]
    nan = float("nan")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if len(draws) == 0:
        return {"mean": nan, "low": nan, "high": nan, "se": nan, "lift": nan, "p_value": nan}
    mean = float(draws.mean())
    low, high = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2])
    # An infinite draw (a Hausdorff distance to no point) has no spread to estimate.
    se = float(draws.std(ddof=1) / np.sqrt(len(draws))) if len(draws) > 1 and len(finite) == len(draws) else nan
    ours = float("nan") if ours is None else float(ours)
    if np.isnan(ours):
        return {"mean": mean, "low": float(low), "high": float(high), "se": se, "lift": nan, "p_value": nan}
    # The draws and ours are computed by different code: 1e-12 keeps an exact tie a tie.
    at_least = int((draws >= ours - 1e-12).sum() if higher_is_better else (draws <= ours + 1e-12).sum())
    lift = ours - mean if np.isfinite(mean) or np.isfinite(ours) else nan
    return {"mean": mean, "low": float(low), "high": float(high), "se": se, "lift": lift,
            "p_value": (1 + at_least) / (1 + len(draws))}


@dataclass(frozen=True)
class ChanceControls:
    """The uniform and random controls of one segmentation.

    Attributes
    ----------
    n_segments, n_frames, n_draws, seed, level, tolerance, margin, rule :
        What was computed (``seed`` is the ``random_state`` given).
    tolerances : tuple of int
        The curve's tolerances.
    readings : tuple of str
    uniform : dict
        ``metric -> score`` of the uniform segmentation at the configured tolerance/margin
        (metrics ``similarity_<reading>``, ``boundary_f1``, ``covering``).
    uniform_curve : dict
        ``similarity_<reading> -> (T,)`` uniform similarity at every tolerance.
    random : dict
        ``metric -> (R,)`` scores of the draws at the configured tolerance/margin.
    random_curve : dict
        ``similarity_<reading> -> (R, T)`` scores of the draws at every tolerance.
    """

    n_segments: int
    n_frames: int
    n_draws: int
    seed: object
    level: float
    tolerance: int
    margin: int
    rule: str
    tolerances: tuple
    readings: tuple
    uniform: dict = field(default_factory=dict)
    uniform_curve: dict = field(default_factory=dict)
    random: dict = field(default_factory=dict)
    random_curve: dict = field(default_factory=dict)

    def summary(self, metric: str, ours: float) -> dict[str, float]:
        """``{"uniform", "mean", "low", "high", "se", "lift", "p_value"}`` of ``metric``."""
        return {"uniform": self.uniform[metric],
                **summarize(ours, self.random.get(metric, []), self.level, metric not in LOWER_IS_BETTER)}

    def curve_summary(self, reading: str, ours_by_tolerance: Iterable[float]) -> list[dict[str, float]]:
        """:meth:`summary` of the similarity under ``reading`` at every tolerance of the curve."""
        m = similarity_metric(reading)
        draws = self.random_curve.get(m)
        return [{"uniform": float(self.uniform_curve[m][t]),
                 **summarize(ours, draws[:, t] if draws is not None else [], self.level)}
                for t, ours in enumerate(ours_by_tolerance)]


def chance_controls(reference: ReferenceSegments, predicted: Segments, *, tolerance: int,
                    tolerances: Sequence[int] = (), margin: int | None = None, rule: str = "optimal",
                    readings: Sequence[str] = READINGS, n_draws: int = DEFAULT_DRAWS,
                    random_state=0, level: float = DEFAULT_LEVEL, max_standard_error: float | None = None,
                    max_draws: int = MAX_DRAWS) -> ChanceControls:
    """The uniform and random controls of ``predicted`` (see the module docstring).

    Parameters
    ----------
    reference : ReferenceSegments
        Similarity is scored against ``reference.kept``; boundary F1 and covering against
        ``reference.all``, as in the evaluate stage.
    predicted : Segments
        Our segmentation (a tiling); only its number of segments and frames are used.
    tolerance, tolerances, margin, rule, readings
        As for the metrics. ``margin`` defaults to ``tolerance``.
    n_draws : int
        ``R``, the number of random draws (0: no random control).
    random_state : int or sequence of int
        The seed; the draws use ``default_rng([*seed, N, K])``.
    level : float
        Level of the central interval.
    max_standard_error : float, optional
        When given, and the standard error of some [0, 1] metric's random mean at ``tolerance`` is not
        below it after ``n_draws`` draws, more draws are taken from the same generator, to
        ``ceil(1.1 (s / max_standard_error)^2) + 1`` in all (``s``: the largest standard
        deviation so far), again until every standard error is below it or ``max_draws`` is
        reached. Deterministic: the same seed gives the same draws.
    max_draws : int
        Cap of the top-up. The default, 10 001, is where any metric in [0, 1] has a standard
        error of at most 0.5 points (the sample standard deviation of values in [0, 1] is at most
        ``0.5 sqrt(R / (R - 1))``, so the standard error is at most ``0.5 / sqrt(R - 1)``).
    """
    tolerance = check_tolerance(tolerance)
    margin = tolerance if margin is None else check_tolerance(margin, "margin")
    check_rule(rule)
    readings = tuple(check_reading(r) for r in readings)
    taus = tuple(check_tolerance(t, "every tolerance") for t in tolerances)
    n_frames, k = predicted.n_frames, len(predicted)
    _check_size(n_frames, k)
    all_taus = list(dict.fromkeys((tolerance, *taus)))  # configured tolerance first
    seed = list(np.atleast_1d(random_state).astype(int)) if random_state is not None else []
    rng = np.random.default_rng([*seed, n_frames, k])

    def score(boundaries):
        if rule == "optimal":
            return _vectorised_scores(reference, boundaries, n_frames, tolerances=all_taus, margin=margin,
                                      readings=readings)
        return chance_scores_loop(reference, boundaries, n_frames, tolerances=all_taus, margin=margin,
                                  rule=rule, readings=readings)

    def random_scores(count):  # drawn and scored a chunk at a time: the draws are never all held
        parts = [score(chunk) for chunk in random_boundary_chunks(n_frames, k, count, rng)]
        return {m: np.concatenate([p[m] for p in parts]) for m in parts[0]} if parts else {}

    uni = score(uniform_boundaries(n_frames, k)[None, :])
    rnd = random_scores(n_draws) if n_draws else {}
    while n_draws > 1 and max_standard_error and n_draws < max_draws:
        sd = max(float(np.nanstd(v[:, 0] if v.ndim == 2 else v, ddof=1))
                 for m, v in rnd.items() if m not in LOWER_IS_BETTER)  # the metrics in [0, 1]
        if not sd / np.sqrt(n_draws) >= max_standard_error:
            break
        # s is re-estimated from every draw so far; aim 10% above its target so few rounds suffice.
        wanted = min(int(max_draws), max(int(np.ceil(1.1 * (sd / max_standard_error) ** 2)) + 1, n_draws + n_draws // 10))
        more = random_scores(wanted - n_draws)
        rnd = {m: np.concatenate([rnd[m], more[m]]) for m in rnd}
        n_draws = wanted
    curve_cols = [all_taus.index(t) for t in taus]
    sims = [similarity_metric(r) for r in readings]
    return ChanceControls(
        n_segments=k, n_frames=n_frames, n_draws=int(n_draws), seed=random_state, level=level,
        tolerance=tolerance, margin=margin, rule=rule, tolerances=taus, readings=readings,
        uniform={m: float(v[0, 0]) if v.ndim == 2 else float(v[0]) for m, v in uni.items()},
        uniform_curve={m: uni[m][0, curve_cols] for m in sims},
        random={m: (v[:, 0] if v.ndim == 2 else v) for m, v in rnd.items()},
        random_curve={m: rnd[m][:, curve_cols] for m in sims if m in rnd},
    )
