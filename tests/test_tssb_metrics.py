"""The TSSB metrics as the benchmarks define them: covering (van den Burg & Williams 2020, eq. 2) and
TCPDBench's F1 (``f1_tcpdbench``), by hand-worked cases and a brute-force check."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from evaluation.metrics import boundary_scores, segment_covering, tcpdbench_f1
from evaluation.metrics.registry import METRICS, computed_metrics
from evaluation.segments import ReferenceSegments, Segments


def part(*cps, n):
    return Segments.from_boundaries(list(cps), n)


# --- covering, from its definition -------------------------------------------------------------------


@pytest.mark.parametrize("true, pred, n, expected", [
    # zero baseline: one predicted segment [0, 10); true [0, 4) and [4, 10):
    # (4 * 4/10 + 6 * 6/10) / 10 = 0.52, i.e. sum of squared lengths / n^2
    ((4,), (), 10, 0.52),
    # true [0,5) [5,10), predicted [0,6) [6,10): 5 * 5/6 + 5 * 4/5 = 8.1667, / 10
    ((5,), (6,), 10, (5 * 5 / 6 + 5 * 4 / 5) / 10),
    # an extra predicted cut inside a true segment: true [0,6) [6,12); predicted [0,3) [3,6) [6,12):
    # 6 * max(3/6, 3/6) + 6 * 1 = 9, / 12
    ((6,), (3, 6), 12, 9 / 12),
    ((3, 7), (3, 7), 10, 1.0),
])
def test_covering_hand_worked_from_the_definition(true, pred, n, expected):
    assert segment_covering(part(*true, n=n), part(*pred, n=n)) == pytest.approx(expected)


# --- TCPDBench's F1 --------------------------------------------------------------------------------


@pytest.mark.parametrize("annotations, predictions, n, f1, precision, recall", [
    # one annotator, exact hit: X = {0, 10}, T = {0, 10}
    ([[10]], [10], 100, 1.0, 1.0, 1.0),
    # zero baseline: X = {0}; P = 1, R = 1/3 (0 of {0, 30, 60}), F1 = 2 * 1/3 / (4/3) = 0.5
    ([[30, 60]], [], 100, 0.5, 1.0, 1 / 3),
    # 103 within 5 of 100; 200 matches nothing: P = 2/3 ({0, 103, 200}), R = 1, F1 = 0.8
    ([[100]], [103, 200], 300, 0.8, 2 / 3, 1.0),
    # the margin is inclusive (5) and 6 is out: T = {0, 50, 80}, X = {0, 55, 86}: P = R = 2/3
    ([[50, 80]], [55, 86], 100, 2 / 3, 2 / 3, 2 / 3),
    # predictions at the first and the last index are dropped (n = 100: 0 and 99), 50 stays
    ([[50]], [0, 50, 99], 100, 1.0, 1.0, 1.0),
    # the greedy pass: 100 takes 103 (closest), 107 finds 96 too far: TP = 2 of {0, 100, 107} and
    # of {0, 96, 103}: P = R = 2/3 (the optimal matching would pair all three)
    ([[100, 107]], [96, 103], 300, 2 / 3, 2 / 3, 2 / 3),
    # several annotators (TCPDBench's own examples): precision against the union, recall their mean
    ([[10, 20], [11, 20], [10], [0, 5]], [10, 20], 100, 1.0, 1.0, 1.0),
    ([[], [10], [50]], [10], 100, 10 / 11, 1.0, (1 + 1 + 0.5) / 3),
    ([[], [10], [50]], [], 100, 0.8, 1.0, (1 + 0.5 + 0.5) / 3),
])
def test_tcpdbench_f1_hand_worked(annotations, predictions, n, f1, precision, recall):
    got = tcpdbench_f1(annotations, predictions, n)
    assert (got.f1, got.precision, got.recall) == pytest.approx((f1, precision, recall))


def test_tcpdbench_f1_differs_from_our_optimal_boundary_f1():
    # Same points, both margins 5: ours counts the maximum matching and no trivial point 0.
    ours = boundary_scores([100, 107], [96, 103], 5)
    assert ours.f1 == pytest.approx(1.0)
    assert tcpdbench_f1([[100, 107]], [96, 103], 300).f1 == pytest.approx(2 / 3)


@pytest.mark.parametrize("args, message", [
    (([[10]], [10], 100, -1), "margin must be a whole number"),
    (([[10]], [10], 0), "n_obs must be a whole number >= 1"),
    (([], [10], 100), "at least one annotator"),
    (([[10]], [10.5], 100), "predictions must be whole sample indices"),
])
def test_tcpdbench_f1_bad_arguments(args, message):
    with pytest.raises(ValueError, match=message):
        tcpdbench_f1(*args)


def _by_the_definition(annotations, predictions, n, margin=5):
    """The module docstring's steps, written with Python sets and the largest matching found by
    trying every assignment (brute force), beside the greedy count."""
    X = {p for p in predictions if 1 <= p <= n - 2} | {0}
    Ts = [set(a) | {0} for a in annotations]

    def greedy(T):
        free, tp = set(X), 0
        for t in sorted(T):
            close = sorted((abs(t - x), x) for x in free if abs(t - x) <= margin)
            if close:
                free.remove(close[0][1])
                tp += 1
        return tp

    def maximum(T):
        T, Xs = sorted(T), sorted(X)
        best = 0
        for k in range(min(len(T), len(Xs)), 0, -1):
            for ts in itertools.combinations(T, k):
                for xs in itertools.permutations(Xs, k):
                    if all(abs(t - x) <= margin for t, x in zip(ts, xs)):
                        return k
        return best

    P = greedy(set().union(*Ts)) / len(X)
    R = sum(greedy(T) / len(T) for T in Ts) / len(Ts)
    return 2 * P * R / (P + R), [greedy(T) for T in Ts], [maximum(T) for T in Ts]


def test_tcpdbench_f1_against_brute_force():
    rng = np.random.default_rng(0)
    for _ in range(300):
        n = int(rng.integers(20, 60))
        annotations = [sorted(rng.choice(np.arange(1, n), size=rng.integers(0, 4), replace=False).tolist())
                       for _ in range(rng.integers(1, 3))]
        predictions = rng.choice(np.arange(0, n), size=rng.integers(0, 5), replace=False).tolist()
        expected, greedy, maximum = _by_the_definition(annotations, predictions, n)
        assert tcpdbench_f1(annotations, predictions, n).f1 == pytest.approx(expected), (annotations, predictions, n)
        assert all(g <= m for g, m in zip(greedy, maximum))  # greedy never beats the maximum matching
        for a, g, m in zip(annotations, greedy, maximum):
            if len(a) < 2 or np.min(np.diff([0, *a])) > 10:  # no two true points compete: greedy is optimal
                assert g == m, (a, predictions)


def test_f1_tcpdbench_goes_through_the_registry():
    metric = METRICS["f1_tcpdbench"]
    assert metric in computed_metrics() and metric.higher_is_better and metric.unit == "fraction"
    true = part(30, 60, n=100)
    reference = ReferenceSegments(all=true, kept=true, streams="segment", min_length=1)
    assert metric.compute(reference, part(n=100)) == pytest.approx(0.5)  # the zero baseline above
    assert metric.compute(reference, part(31, 60, 99, n=100)) == pytest.approx(1.0)  # 99 = n - 1: dropped
