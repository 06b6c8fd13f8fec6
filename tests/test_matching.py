"""Tolerance matching of segments: hand-worked cases, brute force, and properties."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evaluation.matching import ONE_TO_ONE_RULES, READINGS, RULES, match_segments, similarity_curve
from evaluation.segments import Segments


def seg(*pairs) -> Segments:
    return Segments([p[0] for p in pairs], [p[1] for p in pairs])


# Two references that one prediction x fits, and a prediction y that fits only the first:
#   ref r0 = [10, 14), r1 = [14, 18); pred y = [7, 12), x = [12, 16); tolerance 3.
#   r0-x: |12-10| + |16-14| = 4;  r1-x: 2 + 2 = 4;  r0-y: 3 + 2 = 5;  r1-y: start off by 7.
# Both greedy rules give r0 its closest prediction x and leave r1 without one: 1 similar.
# The optimal matching pairs r0-y and r1-x: 2 similar.
CONTESTED_REF = seg((10, 14), (14, 18))
CONTESTED_PRED = seg((7, 12), (12, 16))


def test_greedy_rules_undercount_where_optimal_does_not():
    optimal = match_segments(CONTESTED_REF, CONTESTED_PRED, 3, "optimal")
    assert optimal.pairs.tolist() == [[0, 0], [1, 1]]
    assert optimal.n_similar == 2 and optimal.similarity == 1.0
    for rule in ("greedy_reference", "greedy_nearest"):
        greedy = match_segments(CONTESTED_REF, CONTESTED_PRED, 3, rule)
        assert greedy.pairs.tolist() == [[0, 1]], rule
        assert greedy.similarity == 0.5
    # Reuse allowed: both references are near x.
    assert match_segments(CONTESTED_REF, CONTESTED_PRED, 3, "many_to_one").pairs.tolist() == [[0, 1], [1, 1]]


def test_ruptures_rule_lets_one_reference_consume_two_predictions():
    # tolerance 3. r0 = [0, 4) fits p0 = [1, 3) (offset 1 + 1) and p1 = [3, 6) (3 + 2); r1 = [4, 8)
    # fits only p1 (1 + 2). Walking references in order, r0 consumes both predictions, so r1
    # finds none (ruptures' precision_recall rule); a one-to-one rule matches both.
    ref = seg((0, 4), (4, 8))
    pred = seg((1, 3), (3, 6))
    rupt = match_segments(ref, pred, 3, "ruptures")
    assert rupt.pairs.tolist() == [[0, 0]]  # r0 consumed p0 and p1
    for rule in ONE_TO_ONE_RULES:
        assert match_segments(ref, pred, 3, rule).pairs.tolist() == [[0, 0], [1, 1]], rule


def test_offsets_are_the_matched_pairs_own():
    ref = seg((0, 10), (10, 20), (20, 30))
    pred = seg((2, 9), (9, 22), (22, 40))
    m = match_segments(ref, pred, 2)
    # r0-p0: ds=+2, de=-1; r1-p1: ds=-1, de=+2; r2-p2: de=+10, too far.
    assert m.pairs.tolist() == [[0, 0], [1, 1]]
    assert m.start_offsets.tolist() == [2, -1] and m.end_offsets.tolist() == [-1, 2]
    assert m.mean_start_offset == 1.5 and m.mean_end_offset == 1.5
    assert m.mean_offset == pytest.approx((3 / 2 + 3 / 2) / 2)
    assert m.similarity == pytest.approx(2 / 3)
    assert (m.n_reference, m.n_predicted, m.rule, m.tolerance) == (3, 3, "optimal", 2)


def test_among_maximum_matchings_the_closest_is_chosen():
    # Both predictions fit r0 = [10, 13) at tolerance 2: p0 = [9, 11) with offset 1 + 2,
    # p1 = [11, 13) with offset 1 + 0. The closer one must be chosen.
    ref = seg((10, 13),)
    pred = seg((9, 11), (11, 13))
    m = match_segments(ref, pred, 2)
    assert m.pairs.tolist() == [[0, 1]] and m.mean_offset == 0.5


def test_tolerance_zero_needs_exact_ends_and_is_inclusive_at_tau():
    ref = seg((0, 5), (5, 9))
    assert match_segments(ref, seg((0, 5), (5, 10)), 0).n_similar == 1
    assert match_segments(ref, seg((0, 5), (5, 10)), 1).n_similar == 2


def test_empty_inputs():
    empty = Segments([], [])
    ref = seg((0, 5),)
    assert match_segments(ref, empty, 3).n_similar == 0
    assert match_segments(ref, empty, 3).similarity == 0.0
    m = match_segments(empty, ref, 3)
    assert m.n_similar == 0 and np.isnan(m.similarity) and np.isnan(m.mean_offset)


@pytest.mark.parametrize("bad", [-1, 1.5, "3", True])
def test_bad_tolerance_is_rejected(bad):
    with pytest.raises((ValueError, TypeError)):
        match_segments(CONTESTED_REF, CONTESTED_PRED, bad)


def test_unknown_rule_names_the_choices():
    with pytest.raises(ValueError, match="greedy_nearest"):
        match_segments(CONTESTED_REF, CONTESTED_PRED, 3, rule="hungarian")


# -- brute force ----------------------------------------------------------------------------------

def similar_by_definition(ds: int, de: int, tau: int, reading: str) -> int | None:
    """The cost of a pair under ``reading``, or None when it is not similar: the definitions
    written out literally (averaged with a true division), independent of the library."""
    ds, de = abs(ds), abs(de)
    if reading == "both_ends":
        return ds + de if ds <= tau and de <= tau else None
    if reading == "averaged":
        return ds + de if (ds + de) / 2 <= tau else None
    return ds if ds <= tau else None  # start_points


def brute_force(ref: Segments, pred: Segments, tau: int, reading: str = "both_ends") -> tuple[int, int]:
    """(max number of similar pairs, min total cost among maximum matchings), exhaustively.

    A dynamic programme over (reference index, set of used predictions): every one-to-one
    matching is considered, so the answer is exact for the small sizes used here.
    """
    n, m = len(ref), len(pred)
    cost = {}
    for i in range(n):
        for j in range(m):
            c = similar_by_definition(int(pred.starts[j] - ref.starts[i]), int(pred.ends[j] - ref.ends[i]), tau, reading)
            if c is not None:
                cost[i, j] = c

    @lru_cache(maxsize=None)
    def best(i: int, used: int) -> tuple[int, int]:  # (count, -total cost), maximised
        if i == n:
            return (0, 0)
        options = [best(i + 1, used)]
        for j in range(m):
            if not used >> j & 1 and (i, j) in cost:
                c, neg = best(i + 1, used | 1 << j)
                options.append((c + 1, neg - cost[i, j]))
        return max(options)

    count, neg = best(0, 0)
    return count, -neg


@st.composite
def segmentations(draw, max_segments: int = 7, max_frame: int = 60):
    """Sorted, non-overlapping segments; some tile, some have gaps (like short ones removed)."""
    points = sorted(draw(st.sets(st.integers(0, max_frame), min_size=0, max_size=max_segments + 1)))
    if len(points) < 2:
        return Segments([], [])
    keep = draw(st.lists(st.booleans(), min_size=len(points) - 1, max_size=len(points) - 1))
    pairs = [(a, b) for (a, b), k in zip(zip(points[:-1], points[1:]), keep) if k]
    return Segments([a for a, _ in pairs], [b for _, b in pairs])


def jitter(segments: Segments, shifts: list[int]) -> Segments:
    """A segmentation near ``segments``: boundaries moved, then made valid again."""
    edges = sorted({max(0, int(x) + s) for x, s in zip(np.r_[segments.starts, segments.ends], shifts * 2)})
    return Segments(edges[:-1], edges[1:]) if len(edges) > 1 else Segments([], [])


tolerances = st.integers(0, 8)


@settings(max_examples=150, deadline=None)
@given(segmentations(), segmentations(), tolerances)
def test_optimal_equals_brute_force(ref, pred, tau):
    m = match_segments(ref, pred, tau, "optimal")
    count, total = brute_force(ref, pred, tau)
    assert m.n_similar == count
    assert int(np.abs(m.start_offsets).sum() + np.abs(m.end_offsets).sum()) == total


@settings(max_examples=100, deadline=None)
@given(segmentations(), st.lists(st.integers(-4, 4), min_size=16, max_size=16), tolerances)
def test_optimal_equals_brute_force_on_near_misses(ref, shifts, tau):
    # Random pairs rarely fall within tolerance; jittered copies contend for the same references.
    pred = jitter(ref, shifts)
    m = match_segments(ref, pred, tau, "optimal")
    assert (m.n_similar, int(np.abs(m.start_offsets).sum() + np.abs(m.end_offsets).sum())) == brute_force(ref, pred, tau)


@settings(max_examples=100, deadline=None)
@given(segmentations(), st.lists(st.integers(-4, 4), min_size=16, max_size=16), tolerances)
def test_rules_are_ordered_and_one_to_one(ref, shifts, tau):
    pred = jitter(ref, shifts)
    results = {rule: match_segments(ref, pred, tau, rule) for rule in RULES}
    for rule, m in results.items():
        # every reported pair is within tolerance, and each reference appears at most once
        assert np.all(np.abs(m.start_offsets) <= tau) and np.all(np.abs(m.end_offsets) <= tau)
        assert len(set(m.pairs[:, 0].tolist())) == m.n_similar
        np.testing.assert_array_equal(ref.starts[m.pairs[:, 0]] + m.start_offsets, pred.starts[m.pairs[:, 1]])
        if rule in ONE_TO_ONE_RULES:
            assert len(set(m.pairs[:, 1].tolist())) == m.n_similar, rule
        assert m.n_similar <= results["many_to_one"].n_similar
        assert m.n_similar <= results["optimal"].n_similar or rule == "many_to_one"


@settings(max_examples=100, deadline=None)
@given(segmentations(max_segments=12, max_frame=120), st.lists(st.integers(-6, 6), min_size=26, max_size=26))
def test_similarity_never_decreases_with_tolerance(ref, shifts):
    pred = jitter(ref, shifts)
    for rule in ("optimal", "many_to_one"):
        curve = similarity_curve(ref, pred, range(11), rule)
        assert np.all(np.diff(curve["n_similar"].to_numpy()) >= 0), rule
        # the sweep gives exactly what one match per tolerance gives
        for tau in (0, 3, 10):
            m = match_segments(ref, pred, tau, rule)
            row = curve.loc[curve.tolerance == tau].iloc[0]
            assert row.n_similar == m.n_similar
            assert row.mean_offset == pytest.approx(m.mean_offset, nan_ok=True)


@settings(max_examples=60, deadline=None)
@given(segmentations(max_segments=12, max_frame=120), tolerances)
def test_identical_segmentations_are_fully_similar(segments, tau):
    # Not "ruptures": there one reference can consume its neighbour's exact match.
    for rule in ("optimal", "greedy_reference", "greedy_nearest", "many_to_one"):
        m = match_segments(segments, segments, tau, rule)
        assert m.n_similar == len(segments)
        if len(segments):
            assert m.similarity == 1.0 and m.mean_offset == 0.0


# -- readings of "similar" -------------------------------------------------------------------------

# One reference r = [10, 20) and three predictions, tolerance 3 (ds, de = predicted - reference):
#   [13, 19): ds = +3, de = -1: both within 3; mean 2; start within 3  -> similar under all three
#   [15, 20): ds = +5, de =  0: start off by 5 > 3; mean 2.5 <= 3       -> averaged only
#   [12, 27): ds = +2, de = +7: end off by 7 > 3; mean 4.5 > 3; start 2 -> start_points only
READING_CASES = {
    (13, 19): {"both_ends": 1, "averaged": 1, "start_points": 1},
    (15, 20): {"both_ends": 0, "averaged": 1, "start_points": 0},
    (12, 27): {"both_ends": 0, "averaged": 0, "start_points": 1},
}


@pytest.mark.parametrize("pred", list(READING_CASES))
@pytest.mark.parametrize("reading", READINGS)
def test_readings_by_hand(pred, reading):
    m = match_segments(seg((10, 20),), seg(pred,), 3, reading=reading)
    assert m.n_similar == READING_CASES[pred][reading]
    assert m.reading == reading


def test_averaged_is_inclusive_at_half_frames():
    # |ds| + |de| = 7 at tau 3: the mean 3.5 > 3, not similar; at tau 4 it is. 6 at tau 3 is.
    ref = seg((10, 20),)
    assert match_segments(ref, seg((14, 23),), 3, reading="averaged").n_similar == 0  # 4 + 3
    assert match_segments(ref, seg((14, 23),), 4, reading="averaged").n_similar == 1
    assert match_segments(ref, seg((13, 17),), 3, reading="averaged").n_similar == 1  # 3 + 3


def test_start_points_reading_matches_starts_one_to_one():
    # Two references start at 10 and 12; one prediction starts at 11: within 1 of both, but it
    # can be matched to one only. The end is never looked at.
    ref = seg((10, 12), (12, 30))
    pred = seg((0, 11), (11, 50))
    m = match_segments(ref, pred, 1, reading="start_points")
    assert m.n_similar == 1 and m.pairs.tolist() == [[0, 1]]  # tie on |ds| = 1: the smaller reference
    assert m.end_offsets.tolist() == [38]
    assert match_segments(ref, pred, 1, "many_to_one", reading="start_points").n_similar == 2


def test_unknown_reading_names_the_choices():
    with pytest.raises(ValueError, match="both_ends, averaged, start_points"):
        match_segments(CONTESTED_REF, CONTESTED_PRED, 3, reading="either_end")


@settings(max_examples=120, deadline=None)
@given(segmentations(), st.lists(st.integers(-6, 6), min_size=16, max_size=16), tolerances,
       st.sampled_from(READINGS))
def test_every_reading_optimal_equals_brute_force(ref, shifts, tau, reading):
    pred = jitter(ref, shifts)
    m = match_segments(ref, pred, tau, "optimal", reading)
    count, total = brute_force(ref, pred, tau, reading)
    assert m.n_similar == count
    cost = np.abs(m.start_offsets) + (np.abs(m.end_offsets) if reading != "start_points" else 0)
    assert int(cost.sum()) == total


@settings(max_examples=80, deadline=None)
@given(segmentations(), segmentations(), tolerances, st.sampled_from(READINGS))
def test_every_reading_optimal_equals_brute_force_on_unrelated_segmentations(ref, pred, tau, reading):
    assert match_segments(ref, pred, tau, "optimal", reading).n_similar == brute_force(ref, pred, tau, reading)[0]


@settings(max_examples=100, deadline=None)
@given(segmentations(max_segments=12, max_frame=120), st.lists(st.integers(-6, 6), min_size=26, max_size=26),
       tolerances)
def test_readings_are_nested_and_their_curves_agree_with_single_matches(ref, shifts, tau):
    pred = jitter(ref, shifts)
    by = {r: match_segments(ref, pred, tau, "optimal", r) for r in READINGS}
    # A both_ends candidate is a candidate of the other two readings, so a maximum matching
    # there never counts fewer.
    assert by["averaged"].n_similar >= by["both_ends"].n_similar
    assert by["start_points"].n_similar >= by["both_ends"].n_similar
    for reading, m in by.items():
        for rule in RULES:
            curve = similarity_curve(ref, pred, range(11), rule, reading)
            assert curve.loc[curve.tolerance == tau, "n_similar"].item() == match_segments(ref, pred, tau, rule, reading).n_similar
        # every reported pair is similar by the definition
        for ds, de in zip(m.start_offsets.tolist(), m.end_offsets.tolist()):
            assert similar_by_definition(ds, de, tau, reading) is not None
