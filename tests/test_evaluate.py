"""The evaluate stage's record: every reading, the chance controls, the curve's chance band, and
matching config errors that name their key."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from evaluation.controls import control_fields
from evaluation.matching import READINGS, match_segments
from evaluation.segments import Segments, reference_segments
from pipeline.errors import ConfigError
from pipeline.stages.evaluate import check_matching_config, evaluate_segmentation
from conftest import compose_config

CONTROLLED = ["similarity", *(f"similarity_{r}" for r in READINGS), "boundary_f1", "covering"]  # in [0, 1]


@pytest.fixture(scope="module")
def reference():
    lengths = np.random.default_rng(3).integers(1, 20, 60)
    labels = pd.DataFrame({"a": np.repeat(np.arange(len(lengths)) % 2, lengths)})
    return reference_segments(labels, "a", 3)


def matching(**overrides):
    cfg = compose_config("experiment=fig13").matching
    for key, value in overrides.items():
        OmegaConf.update(cfg, key, value, merge=False)
    return cfg


def test_record_has_every_reading_and_its_chance_level(reference):
    n = reference.all.n_frames
    predicted = Segments.from_boundaries(np.arange(7, n, 7), n)
    cfg = matching(**{"chance.draws": 200, "chance.max_standard_error": None})  # exactly 200 draws
    rec = evaluate_segmentation(reference, predicted, cfg)
    assert rec["reading"] == "both_ends" and rec["chance_draws"] == 200 and rec["chance_level"] == 0.95
    assert rec["chance_seed"] == 0  # the top-level seed, through ${seed}
    for r in READINGS:
        m = match_segments(reference.kept, predicted, 4, "optimal", r)
        assert (rec[f"similarity_{r}"], rec[f"n_similar_{r}"]) == (m.similarity, m.n_similar)
    for metric in CONTROLLED:
        fields = control_fields(metric)
        for name in fields.values():
            assert rec[name] is not None and np.isfinite(rec[name]), name
        assert rec[fields["low"]] <= rec[fields["mean"]] <= rec[fields["high"]]
        assert rec[fields["lift"]] == pytest.approx(rec[metric] - rec[fields["mean"]])
        assert 1 / 201 <= rec[fields["p_value"]] <= 1
    assert rec["hausdorff_lift"] == pytest.approx(rec["hausdorff"] - rec["random_hausdorff_mean"])
    assert 1 / 201 <= rec["hausdorff_p_value"] <= 1
    # The headline is the configured reading, controls included.
    for key in control_fields("similarity"):
        assert rec[control_fields("similarity")[key]] == rec[control_fields("similarity_both_ends")[key]]
    # The curve: every reading under the configured rule, each row with its chance band.
    curve = pd.DataFrame(rec["curve"])
    assert set(curve["reading"]) == set(READINGS) and set(curve["rule"]) == {"optimal"}
    assert len(curve) == 11 * len(READINGS)
    at4 = curve[(curve.tolerance == 4) & (curve.reading == "averaged")].iloc[0]
    assert at4.similarity == rec["similarity_averaged"]
    assert at4.random_similarity_mean == rec["random_similarity_averaged_mean"]
    assert at4.similarity_p_value == rec["similarity_averaged_p_value"]


def test_standard_errors_are_below_half_a_point_by_default(reference):
    n = reference.all.n_frames
    rec = evaluate_segmentation(reference, Segments.from_boundaries(np.arange(7, n, 7), n),
                                matching(**{"chance.draws": 100}))
    assert rec["chance_draws"] > 100  # 100 draws were not enough here
    for metric in CONTROLLED:
        assert rec[control_fields(metric)["se"]] < 0.005, metric


def test_reading_chooses_the_headline(reference):
    n = reference.all.n_frames
    predicted = Segments.from_boundaries(np.arange(5, n, 5), n)
    rec = evaluate_segmentation(reference, predicted, matching(reading="start_points", **{"chance.draws": 50}))
    assert rec["reading"] == "start_points"
    assert rec["similarity"] == rec["similarity_start_points"]
    assert rec["similarity_p_value"] == rec["similarity_start_points_p_value"]
    m = match_segments(reference.kept, predicted, 4, reading="start_points")
    assert rec["matched_pairs"] == m.pairs.tolist() and rec["n_similar"] == m.n_similar


def test_other_curve_rules_have_no_chance_band(reference):
    n = reference.all.n_frames
    predicted = Segments.from_boundaries(np.arange(9, n, 9), n)
    rec = evaluate_segmentation(reference, predicted, matching(
        curve_rules=["optimal", "ruptures"], curve_readings=["both_ends"], **{"chance.draws": 20}))
    curve = pd.DataFrame(rec["curve"])
    assert curve.groupby("rule").size().to_dict() == {"optimal": 11, "ruptures": 11}
    assert curve.loc[curve.rule == "ruptures", "random_similarity_mean"].isna().all()
    assert curve.loc[curve.rule == "optimal", "random_similarity_mean"].notna().all()


def test_draws_zero_keeps_the_uniform_control_only(reference):
    n = reference.all.n_frames
    rec = evaluate_segmentation(reference, Segments.from_boundaries([n // 2], n), matching(**{"chance.draws": 0}))
    assert rec["uniform_similarity"] == rec["similarity"]  # two halves: that is the uniform split
    assert rec["random_similarity_mean"] is None or np.isnan(rec["random_similarity_mean"])


@pytest.mark.parametrize("key, value, message", [
    ("reading", "either_end", "matching.reading: got 'either_end'.*both_ends, averaged, start_points"),
    ("rule", "hungarian", "matching.rule: got 'hungarian'"),
    ("chance.draws", -5, "matching.chance.draws: got -5"),
    ("chance.level", 95, "matching.chance.level: got 95.*in \\(0, 1\\)"),
    ("chance.max_standard_error", 5, "matching.chance.max_standard_error: got 5"),
    ("chance.seed", -1, "matching.chance.seed: got -1.*\\[0, 4294967295\\]"),
    ("curve_readings", ["both_ends", "middle"], "matching.curve_readings\\[1\\]: got 'middle'"),
    ("tolerance", 2.5, "matching.tolerance: got 2.5"),
])
def test_bad_matching_values_name_their_key(key, value, message):
    with pytest.raises(ConfigError, match=message):
        check_matching_config(matching(**{key: value}))
