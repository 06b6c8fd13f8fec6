"""Chance-level controls: hand-worked cases, the vectorised scorers against the per-draw loop,
calibration of the p-value, determinism, and the standard error on a real episode."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evaluation.controls import (
    DEFAULT_DRAWS,
    chance_controls,
    chance_scores_loop,
    control_fields,
    coverings,
    hausdorff_distances,
    matched_point_counts,
    random_boundaries,
    similarity_counts,
    summarize,
    uniform_boundaries,
)
from evaluation.matching import READINGS, match_segments
from evaluation.metrics import segment_covering
from evaluation.segments import Segments, reference_segments

TAUS = list(range(11))


def reference_from_runs(lengths, min_length=3):
    """Reference segments of one label stream whose runs have these lengths."""
    labels = pd.DataFrame({"a": np.repeat(np.arange(len(lengths)) % 2, lengths)})
    return reference_segments(labels, "a", min_length=min_length)


# -- the control segmentations -------------------------------------------------------------------

def test_uniform_boundaries_by_hand_and_like_the_uniform_segmenter():
    assert uniform_boundaries(10, 3).tolist() == [3, 7]  # round(10/3), round(20/3)
    assert uniform_boundaries(10, 1).tolist() == []
    assert uniform_boundaries(5, 5).tolist() == [1, 2, 3, 4]
    from pipeline.segmenters.uniform import UniformSegmenter

    seg = UniformSegmenter(n_segments=243).fit(np.zeros((1241, 1)), 25.0)
    assert uniform_boundaries(1241, 243).tolist() == seg.boundaries_.tolist()


def test_random_boundaries_are_valid_uniform_and_seeded():
    b = random_boundaries(50, 8, 4000, random_state=1)
    assert b.shape == (4000, 7) and b.dtype == np.int64
    assert (np.diff(b, axis=1) > 0).all() and b.min() >= 1 and b.max() <= 49
    # Each of the 49 admissible frames is a boundary with probability 7/49.
    freq = np.bincount(b.ravel(), minlength=50)[1:] / 4000
    assert np.abs(freq - 7 / 49).max() < 0.03
    np.testing.assert_array_equal(b, random_boundaries(50, 8, 4000, random_state=1))
    assert not np.array_equal(b, random_boundaries(50, 8, 4000, random_state=2))
    assert random_boundaries(10, 10, 3, 0).tolist() == [list(range(1, 10))] * 3
    assert random_boundaries(10, 1, 3, 0).shape == (3, 0)
    with pytest.raises(ValueError, match="n_segments <= n_frames"):
        random_boundaries(10, 11, 3, 0)


# -- hand-worked control -------------------------------------------------------------------------

def test_uniform_control_by_hand():
    # Reference [0, 4) [4, 10); predicted has K = 3 segments, so uniform = [0, 3) [3, 7) [7, 10).
    # Tolerance 1:
    #   both_ends:    [0,4)-[0,3) (0, -1) yes; [4,10) has no prediction with both ends near -> 1/2
    #   averaged:     [4,10)-[3,7): (1 + 3)/2 = 2 > 1; -[7,10): (3 + 0)/2 = 1.5 > 1     -> 1/2
    #   start_points: 0-0 and 4-3                                                     -> 2/2
    #   boundary F1:  true {4}, predicted {3, 7}: one match -> 2*1 / (1 + 2) = 2/3
    #   covering:     (4 * J([0,4),[0,3)) + 6 * J([4,10),[7,10))) / 10 = (4*3/4 + 6*3/6) / 10 = 0.6
    ref = reference_from_runs([4, 6])
    predicted = Segments.from_boundaries([1, 2], 10)  # any 3 segments
    c = chance_controls(ref, predicted, tolerance=1, tolerances=[0, 1], n_draws=0)
    #   Hausdorff:    true {4}, predicted {3, 7}: max(1, max(1, 3)) = 3 frames
    assert c.uniform == pytest.approx({"similarity_both_ends": 0.5, "similarity_averaged": 0.5,
                                       "similarity_start_points": 1.0, "boundary_f1": 2 / 3, "covering": 0.6,
                                       "hausdorff": 3.0})
    assert c.uniform_curve["similarity_start_points"].tolist() == [0.5, 1.0]  # at tau 0 only 0-0
    assert c.random == {} and np.isnan(c.summary("covering", 0.7)["mean"])


def test_summarize_by_hand():
    s = summarize(2.0, [0, 1, 2, 3])
    # mean 1.5; draws at least as good as 2: {2, 3} -> p = (1 + 2) / (1 + 4)
    assert s["mean"] == 1.5 and s["lift"] == 0.5 and s["p_value"] == pytest.approx(3 / 5)
    assert s["low"] == pytest.approx(np.quantile([0, 1, 2, 3], 0.025))
    assert s["se"] == pytest.approx(np.std([0, 1, 2, 3], ddof=1) / 2)
    assert summarize(9.0, [0, 1])["p_value"] == pytest.approx(1 / 3)  # never 0
    assert np.isnan(summarize(float("nan"), [0, 1])["p_value"])
    # lower is better: draws at most as large as 1 -> {0, 1}
    assert summarize(1.0, [0, 1, 2, 3], higher_is_better=False)["p_value"] == pytest.approx(3 / 5)
    assert control_fields("similarity") == {
        "uniform": "uniform_similarity", "mean": "random_similarity_mean", "low": "random_similarity_low",
        "high": "random_similarity_high", "se": "random_similarity_se", "lift": "similarity_lift",
        "p_value": "similarity_p_value"}


# -- vectorised = the loop ------------------------------------------------------------------------

@st.composite
def cases(draw):
    lengths = draw(st.lists(st.integers(1, 12), min_size=1, max_size=15))
    n = sum(lengths)
    k = draw(st.integers(1, n))
    return reference_from_runs(lengths, draw(st.integers(1, 4))), n, k, draw(st.integers(0, 2**31))


@settings(max_examples=60, deadline=None)
@given(cases())
def test_vectorised_scores_equal_the_loop(case):
    ref, n, k, seed = case
    boundaries = random_boundaries(n, k, 8, seed)
    loop = chance_scores_loop(ref, boundaries, n, tolerances=TAUS, margin=3)
    for reading in READINGS:
        counts = similarity_counts(ref.kept, boundaries, n, TAUS, reading)
        expected = loop[f"similarity_{reading}"] * len(ref.kept) if len(ref.kept) else np.zeros_like(counts)
        np.testing.assert_array_equal(counts, np.round(expected).astype(int), err_msg=reading)
    n_true = len(ref.all.boundaries)
    f1 = 2 * matched_point_counts(ref.all.boundaries, boundaries, 3) / max(n_true + k - 1, 1)
    np.testing.assert_allclose(f1, np.nan_to_num(loop["boundary_f1"]), atol=1e-12)
    np.testing.assert_allclose(coverings(ref.all, boundaries, n), loop["covering"], atol=1e-12)
    np.testing.assert_array_equal(hausdorff_distances(ref.all.boundaries, boundaries), loop["hausdorff"])


def test_averaged_needs_a_real_matching_not_the_range_greedy():
    # Predictions [0,8) [8,9) [9,19) inside r0 = [0,20) at tau 6: costs 12, 19, 10 -> candidates
    # 0 and 2 but not 1 (not a range). r1 = [19, 22) is a candidate of [19, 22) only.
    ref = Segments([0, 20], [20, 30])
    draw = np.array([[8, 9, 19, 22]])
    for tau in (5, 6, 7):
        m = match_segments(ref, Segments.from_boundaries(draw[0], 30), tau, reading="averaged")
        assert similarity_counts(ref, draw, 30, [tau], "averaged")[0, 0] == m.n_similar


def test_other_rules_use_the_loop_and_agree_with_it():
    ref = reference_from_runs([5, 2, 9, 4, 7, 3, 8, 1, 6])
    predicted = Segments.from_boundaries([4, 9, 15, 20, 30], 45)
    c = chance_controls(ref, predicted, tolerance=3, tolerances=TAUS, rule="greedy_reference", n_draws=30,
                        random_state=5)
    rng = np.random.default_rng([5, 45, 6])
    loop = chance_scores_loop(ref, random_boundaries(45, 6, 30, rng), 45, tolerances=[3] + TAUS, margin=3,
                              rule="greedy_reference")
    for reading in READINGS:
        np.testing.assert_array_equal(c.random[f"similarity_{reading}"], loop[f"similarity_{reading}"][:, 0])
        np.testing.assert_array_equal(c.random_curve[f"similarity_{reading}"], loop[f"similarity_{reading}"][:, 1:])


# -- what the controls are for --------------------------------------------------------------------

RUNS = [int(x) for x in np.random.default_rng(7).integers(1, 25, 100)]  # ~1250 frames, like 0-0


def test_the_reference_itself_beats_chance_with_the_smallest_p():
    ref = reference_from_runs(RUNS)
    predicted = ref.all
    c = chance_controls(ref, predicted, tolerance=4, tolerances=TAUS, n_draws=DEFAULT_DRAWS, random_state=0)
    smallest = 1 / (1 + DEFAULT_DRAWS)
    for reading in READINGS:
        m = match_segments(ref.kept, predicted, 4, reading=reading)
        assert m.similarity == 1.0
        s = c.summary(f"similarity_{reading}", m.similarity)
        assert s["p_value"] == pytest.approx(smallest) and s["lift"] > 0.3 and s["high"] < 1.0, reading
    assert c.summary("covering", segment_covering(ref.all, predicted))["p_value"] == pytest.approx(smallest)
    assert c.summary("boundary_f1", 1.0)["p_value"] == pytest.approx(smallest)
    haus = c.summary("hausdorff", 0.0)  # a distance: lower is better
    assert haus["p_value"] == pytest.approx(smallest) and haus["lift"] < 0


def test_a_random_segmentation_does_not_beat_chance():
    # Random segmentations with the control's own distribution: their p-values must be spread
    # over (0, 1], not small. 40 of them: few below 0.05, and a median near 1/2.
    ref = reference_from_runs(RUNS)
    n = ref.all.n_frames
    p = []
    for k in range(40):
        ours = Segments.from_boundaries(random_boundaries(n, 150, 1, random_state=10_000 + k)[0], n)
        c = chance_controls(ref, ours, tolerance=4, n_draws=300, random_state=k)
        p.append(c.summary("similarity_both_ends", match_segments(ref.kept, ours, 4).similarity)["p_value"])
    p = np.array(p)
    assert (p < 0.05).sum() <= 6
    assert 0.25 < np.median(p) < 0.75


def test_controls_are_deterministic_in_the_seed():
    ref = reference_from_runs(RUNS)
    predicted = Segments.from_boundaries(np.arange(9, ref.all.n_frames, 9), ref.all.n_frames)
    a = chance_controls(ref, predicted, tolerance=4, tolerances=TAUS, n_draws=200, random_state=3)
    b = chance_controls(ref, predicted, tolerance=4, tolerances=TAUS, n_draws=200, random_state=3)
    c = chance_controls(ref, predicted, tolerance=4, tolerances=TAUS, n_draws=200, random_state=4)
    for m in a.random:
        np.testing.assert_array_equal(a.random[m], b.random[m])
    np.testing.assert_array_equal(a.random_curve["similarity_averaged"], b.random_curve["similarity_averaged"])
    assert not np.array_equal(a.random["covering"], c.random["covering"])
    assert a.uniform == c.uniform  # the uniform control has no randomness


@pytest.mark.realdata
def test_on_episode_0_0_the_standard_error_is_below_half_a_point(tum_dir):
    from pipeline.manifest import load_manifest

    spec = load_manifest("tum_kitchen").episode("0-0").labels
    labels = pd.read_csv(tum_dir / spec["file"]).iloc[slice(*spec["rows"])].reset_index(drop=True)
    ref = reference_segments(labels, "union", 3)
    for k in (72, 243):  # the paper's count and ours
        predicted = Segments.from_boundaries(uniform_boundaries(len(labels), k), len(labels))
        c = chance_controls(ref, predicted, tolerance=4, tolerances=TAUS, n_draws=DEFAULT_DRAWS, random_state=0)
        for reading in READINGS:
            s = c.summary(f"similarity_{reading}", 0.5)
            assert 100 * s["se"] < 0.5, (k, reading, s)


def test_few_references_get_more_draws_until_the_standard_error_is_below_the_bound():
    ref = reference_from_runs([10, 12, 9])  # three segments: the random similarity swings widely
    predicted = Segments.from_boundaries([10, 22], 31)
    plain = chance_controls(ref, predicted, tolerance=2, n_draws=200, random_state=0)
    s = max(np.std(v, ddof=1) for m, v in plain.random.items() if m != "hausdorff")  # frames, not [0, 1]
    assert s / np.sqrt(200) >= 0.005  # too few draws for 0.5 points
    topped = chance_controls(ref, predicted, tolerance=2, n_draws=200, random_state=0, max_standard_error=0.005)
    assert topped.n_draws == len(topped.random["covering"]) > 200
    for metric, draws in topped.random.items():
        np.testing.assert_array_equal(draws[:200], plain.random[metric])  # the same first draws
        if metric != "hausdorff":
            assert topped.summary(metric, 0.5)["se"] < 0.005 or topped.n_draws == 10_001, metric
    capped = chance_controls(ref, predicted, tolerance=2, n_draws=200, random_state=0, max_standard_error=0.005,
                             max_draws=300)
    assert capped.n_draws == 300


def test_scoring_in_chunks_of_draws_gives_the_same_numbers(monkeypatch):
    import evaluation.controls as controls

    ref = reference_from_runs(RUNS[:30])
    predicted = Segments.from_boundaries(np.arange(6, ref.all.n_frames, 6), ref.all.n_frames)
    whole = chance_controls(ref, predicted, tolerance=4, tolerances=TAUS, n_draws=50, random_state=2)
    monkeypatch.setattr(controls, "CHUNK_ELEMENTS", 1)  # one draw per chunk
    chunked = chance_controls(ref, predicted, tolerance=4, tolerances=TAUS, n_draws=50, random_state=2)
    for m in whole.random:
        np.testing.assert_array_equal(whole.random[m], chunked.random[m])
    np.testing.assert_array_equal(whole.random_curve["similarity_averaged"], chunked.random_curve["similarity_averaged"])


def _one_block_draws(n_frames, n_segments, n_draws, seed):
    """The draws as one (R, N - 1) block of keys: what random_boundaries computed before it drew in chunks."""
    rng = np.random.default_rng(seed)
    keys = rng.random((n_draws, n_frames - 1))
    return np.sort(np.argpartition(keys, n_segments - 2, axis=1)[:, :n_segments - 1], axis=1) + 1


def test_draws_made_in_chunks_are_the_same_numbers_bit_for_bit(monkeypatch):
    import evaluation.controls as controls
    from evaluation.controls import random_boundary_chunks

    whole = _one_block_draws(300, 12, 40, [5, 300, 12])
    monkeypatch.setattr(controls, "DRAW_CHUNK_ELEMENTS", 3 * 299 + 1)  # 3 draws a chunk, 1 in the last
    chunks = list(random_boundary_chunks(300, 12, 40, np.random.default_rng([5, 300, 12])))
    assert [len(c) for c in chunks] == [3] * 13 + [1]
    np.testing.assert_array_equal(np.concatenate(chunks), whole)
    np.testing.assert_array_equal(random_boundaries(300, 12, 40, [5, 300, 12]), whole)
    # The controls, topped up past their first draws, are the same too.
    ref = reference_from_runs([10, 12, 9, 14, 11])
    predicted = Segments.from_boundaries([10, 22, 30], 56)
    kw = dict(tolerance=2, tolerances=TAUS, n_draws=200, random_state=0, max_standard_error=0.005, max_draws=900)
    chunked = chance_controls(ref, predicted, **kw)
    monkeypatch.setattr(controls, "DRAW_CHUNK_ELEMENTS", 10**9)
    one_block = chance_controls(ref, predicted, **kw)
    assert chunked.n_draws == one_block.n_draws > 200
    for m in one_block.random:
        np.testing.assert_array_equal(chunked.random[m], one_block.random[m])
        if m in one_block.random_curve:
            np.testing.assert_array_equal(chunked.random_curve[m], one_block.random_curve[m])


def test_the_working_set_of_the_controls_does_not_grow_with_draws_times_frames(monkeypatch):
    """200 draws over 20 000 frames: their keys alone would be 32 MB, their ranks as much again."""
    import tracemalloc

    import evaluation.controls as controls

    monkeypatch.setattr(controls, "DRAW_CHUNK_ELEMENTS", 200_000, raising=False)  # 1.6 MB of keys a chunk
    monkeypatch.setattr(controls, "CHUNK_ELEMENTS", 200_000)
    ref = reference_from_runs([400] * 50)  # 20 000 frames
    predicted = Segments.from_boundaries(np.arange(500, 20_000, 500), 20_000)
    tracemalloc.start()
    try:
        controls_ = chance_controls(ref, predicted, tolerance=4, tolerances=[4], n_draws=200, random_state=0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert controls_.n_draws == 200
    assert peak < 12e6, f"peak {peak / 1e6:.1f} MB"
