"""The baseline segmenters on synthetic signals with known change points, and their configs."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from evaluation.segments import Segments
from pipeline.segmenters.changepoint import KernelCPDSegmenter, PeltSegmenter, bic_like_penalty
from pipeline.segmenters.hmm import GaussianHmmSegmenter
from pipeline.segmenters.uniform import UniformSegmenter
from pipeline.segmenters.velocity import VelocitySegmenter

CONF = Path(__file__).resolve().parents[1] / "conf" / "segmenter"
FPS = 25.0


# -- synthetic signals ---------------------------------------------------------------------------
def piecewise_constant(seed=0, n=300, d=5, change_points=(60, 130, 200, 250), noise=0.3, pattern=None):
    """Noisy piecewise-constant mean; ``pattern`` repeats mean vectors (states) across segments."""
    rng = np.random.default_rng(seed)
    edges = np.r_[0, change_points, n]
    n_seg = len(edges) - 1
    pattern = list(range(n_seg)) if pattern is None else pattern
    levels = rng.normal(0, 2.0, (max(pattern) + 1, d))
    X = np.concatenate([np.tile(levels[pattern[k]], (edges[k + 1] - edges[k], 1)) for k in range(n_seg)])
    return X + rng.normal(0, noise, X.shape), np.asarray(change_points)


def min_jerk(start, end, n_frames):
    tau = np.arange(1, n_frames + 1) / n_frames
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return start + s[:, None] * (end - start)


def reaching(seed=0, n_reaches=5, dims=3, noise=0.3):
    """Minimum-jerk reaches (mm) between random targets with rests between; change points are
    the onset and the end of every reach."""
    rng = np.random.default_rng(seed)
    pos, parts, cps, t = np.zeros(dims), [], [], 0
    for k in range(n_reaches + 1):
        rest = int(rng.integers(15, 25))
        parts.append(np.tile(pos, (rest, 1)))
        t += rest
        if k == n_reaches:
            break
        direction = rng.normal(size=dims)
        target = pos + 300.0 * direction / np.linalg.norm(direction)
        dur = int(rng.integers(20, 30))
        parts.append(min_jerk(pos, target, dur))
        cps += [t, t + dur]
        pos, t = target, t + dur
    X = np.concatenate(parts)
    return X + rng.normal(0, noise, X.shape), np.asarray(cps)


def strokes(seed=0, n_strokes=8, noise=0.3):
    """Back-and-forth minimum-jerk strokes without rests: every coordinate reverses at once at
    the end of a stroke (the zero-velocity crossings)."""
    rng = np.random.default_rng(seed)
    a, b = np.array([0.0, 0.0, 0.0]), np.array([250.0, -150.0, 100.0])
    parts, cps, t = [], [], 0
    for k in range(n_strokes):
        dur = int(rng.integers(20, 35))
        parts.append(min_jerk(a, b, dur) if k % 2 == 0 else min_jerk(b, a, dur))
        t += dur
        cps.append(t)
    X = np.concatenate(parts)
    return X + rng.normal(0, noise, X.shape), np.asarray(cps[:-1])


def assert_recovered(found, truth, tol):
    found = np.asarray(found)
    assert len(found) == len(truth), f"found {found.tolist()}, expected near {truth.tolist()}"
    assert np.max(np.abs(found - truth)) <= tol, f"found {found.tolist()}, expected {truth.tolist()} +- {tol}"


# -- change-point detection ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "segmenter",
    [
        KernelCPDSegmenter(kernel="rbf"),
        KernelCPDSegmenter(kernel="linear"),
        PeltSegmenter(model="l2"),
        PeltSegmenter(model="normal", min_size=8),
    ],
    ids=["kernel-rbf", "kernel-linear", "pelt-l2", "pelt-normal"],
)
def test_change_point_detection_recovers_mean_changes(segmenter):
    X, cps = piecewise_constant()
    segmenter.fit(X, FPS)
    assert_recovered(segmenter.boundaries_, cps, tol=2)
    # ruptures' last breakpoint (n, the end of the signal) is not a boundary.
    assert segmenter.boundaries_.max() < len(X)
    assert segmenter.segments_.n_frames == len(X)


def test_pelt_rbf_matches_kernel_cpd_rbf():
    """Both are exact minimisers of the same penalised rbf cost, so they agree."""
    X, _ = piecewise_constant(seed=3, n=200, change_points=(50, 120))
    a = KernelCPDSegmenter(kernel="rbf").fit(X, FPS)
    b = PeltSegmenter(model="rbf").fit(X, FPS)
    np.testing.assert_array_equal(a.boundaries_, b.boundaries_)
    assert a.penalty_ == pytest.approx(np.log(200))


def test_bic_like_penalty_counts_parameters_per_segment():
    n = 1000
    assert bic_like_penalty("l2", n, 4) == pytest.approx(4 * np.log(n))
    assert bic_like_penalty("linear", n, 4, scale=2.0) == pytest.approx(8 * np.log(n))
    assert bic_like_penalty("normal", n, 4) == pytest.approx((4 + 10) * np.log(n))
    assert bic_like_penalty("rbf", n, 84) == pytest.approx(np.log(n))


def test_pen_overrides_the_bic_rule_and_a_larger_penalty_finds_fewer_changes():
    X, _ = piecewise_constant(noise=1.0)
    loose = KernelCPDSegmenter(kernel="linear", pen=1.0).fit(X, FPS)
    strict = KernelCPDSegmenter(kernel="linear", pen_scale=5.0).fit(X, FPS)
    assert loose.penalty_ == 1.0
    assert len(loose.boundaries_) > len(strict.boundaries_)


def test_pca_option_reports_the_kept_dimensions():
    X, cps = piecewise_constant(d=6)
    seg = KernelCPDSegmenter(kernel="linear", pca_components=3).fit(X, FPS)
    assert seg.n_dims_ == 3 and 0 < seg.cumulative_ratio_ <= 1
    assert seg.penalty_ == pytest.approx(3 * np.log(len(X)))


# -- HMM -------------------------------------------------------------------------------------------------
def test_hmm_recovers_changes_and_recurring_states():
    # Five segments over three states: A B C A B.
    X, cps = piecewise_constant(seed=1, n=300, d=3, pattern=[0, 1, 2, 0, 1])
    seg = GaussianHmmSegmenter(n_states=[2, 5], n_states_range=True, pca_components=None,
                               covariance_type="diag").fit(X, FPS)
    assert seg.n_components_ == 3
    assert_recovered(seg.boundaries_, cps, tol=2)
    states = seg.segment_details_["state"].to_numpy()
    assert states[0] == states[3] and states[1] == states[4] and len(set(states)) == 3
    assert list(seg.bic_["n_states"]) == [2, 3, 4, 5]
    assert seg.bic_["bic"].idxmin() == 1


def test_hmm_min_duration_removes_short_state_runs():
    X, cps = piecewise_constant(seed=2, n=200, d=3, change_points=(100, 104), pattern=[0, 1, 0])
    raw = GaussianHmmSegmenter(n_states=[2], pca_components=None, min_duration=1).fit(X, FPS)
    assert_recovered(raw.boundaries_, cps, tol=1)
    merged = GaussianHmmSegmenter(n_states=[2], pca_components=None, min_duration=10).fit(X, FPS)
    assert len(merged.boundaries_) == 0
    assert np.all(np.diff(np.r_[0, merged.boundaries_, 200]) >= 10)


def test_hmm_is_deterministic_given_its_seed():
    X, _ = piecewise_constant(seed=4, n=250, d=3, noise=1.0)
    kw = dict(n_states=[2, 4], n_states_range=True, pca_components=2, random_state=7)
    a = GaussianHmmSegmenter(**kw).fit(X, FPS)
    b = GaussianHmmSegmenter(**kw).fit(X, FPS)
    np.testing.assert_array_equal(a.boundaries_, b.boundaries_)
    np.testing.assert_array_equal(a.bic_["bic"], b.bic_["bic"])


# -- velocity --------------------------------------------------------------------------------------------
def test_velocity_msv_finds_reach_onsets_and_ends():
    X, cps = reaching()
    seg = VelocitySegmenter(threshold=0.02).fit(X, FPS)
    assert_recovered(seg.boundaries_, cps, tol=3)
    # Rests and reaches alternate, starting and ending with a rest.
    assert seg.segment_details_["moving"].tolist() == [False, True] * 5 + [False]


def test_velocity_rest_minimum_puts_one_boundary_inside_each_interior_rest():
    X, cps = reaching()
    seg = VelocitySegmenter(threshold=0.02, boundary_at="rest_minimum").fit(X, FPS)
    rests = list(zip(cps[1:-1:2], cps[2::2]))  # (end of reach k, onset of reach k+1)
    assert len(seg.boundaries_) == len(rests)
    for b, (lo, hi) in zip(seg.boundaries_, rests):
        assert lo - 2 <= b <= hi + 2


def test_velocity_zvc_finds_stroke_reversals():
    X, cps = strokes()
    seg = VelocitySegmenter(method="zvc", zvc_min_dims=2, zvc_window=3).fit(X, FPS)
    assert_recovered(seg.boundaries_, cps, tol=2)


def test_velocity_min_length_merges_short_runs():
    X, _ = reaching()
    seg = VelocitySegmenter(threshold=0.02, min_length=30).fit(X, FPS)
    assert np.all(np.diff(np.r_[0, seg.boundaries_, len(X)]) >= 30)


def test_velocity_thresholds_mean_and_quantile():
    X, _ = reaching()
    seg = VelocitySegmenter(threshold_mode="quantile", threshold=0.5).fit(X, FPS)
    assert seg.threshold_value_ == pytest.approx(np.median(seg.energy_))
    seg = VelocitySegmenter(threshold_mode="mean", threshold=0.5).fit(X, FPS)
    assert seg.threshold_value_ == pytest.approx(0.5 * seg.energy_.mean())


# -- uniform ----------------------------------------------------------------------------------------------
def test_uniform_has_as_many_equal_segments_as_the_reference():
    reference = Segments.from_boundaries([10, 11, 50, 90], 101)
    seg = UniformSegmenter().fit(np.zeros((101, 2)), FPS, reference=reference)
    assert len(seg.segments_) == len(reference) == 5
    assert seg.segments_.lengths.max() - seg.segments_.lengths.min() <= 1
    assert seg.n_segments_source_ == "reference"


def test_uniform_uses_n_segments_when_set_and_is_then_no_oracle():
    seg = UniformSegmenter(n_segments=4).fit(np.zeros((100, 1)), FPS)
    np.testing.assert_array_equal(seg.boundaries_, [25, 50, 75])
    # Set, it wins over a reference (a run passes one to every oracle): a count of one's own.
    reference = Segments.from_boundaries([10, 11, 50, 90], 101)
    seg = UniformSegmenter(n_segments=4).fit(np.zeros((100, 1)), FPS, reference=reference)
    assert len(seg.segments_) == 4 and seg.n_segments_source_ == "n_segments"
    assert not UniformSegmenter(n_segments=4).uses_reference and UniformSegmenter().uses_reference


def test_uniform_without_reference_or_n_segments_says_what_to_do():
    with pytest.raises(ValueError, match="pass reference=.*or set n_segments"):
        UniformSegmenter().fit(np.zeros((10, 1)), FPS)


# -- determinism and bad parameters -----------------------------------------------------------------------
@pytest.mark.parametrize("make", [lambda: VelocitySegmenter(method="zvc"), lambda: KernelCPDSegmenter(),
                                  lambda: PeltSegmenter()])
def test_same_input_same_boundaries(make):
    X, _ = reaching(seed=5)
    np.testing.assert_array_equal(make().fit(X, FPS).boundaries_, make().fit(X, FPS).boundaries_)


@pytest.mark.parametrize(
    "segmenter, message",
    [
        (VelocitySegmenter(method="speed"), "method must be one of"),
        (VelocitySegmenter(cutoff_hz=20.0, above_nyquist="error"), "Nyquist"),
        (VelocitySegmenter(threshold=-1.0), "threshold must be"),
        (VelocitySegmenter(threshold_mode="quantile", threshold=2.0), "threshold as a quantile must lie in"),
        (VelocitySegmenter(zvc_window=4), "zvc_window must be odd"),
        (VelocitySegmenter(zvc_min_dims=1.5), "fraction of the dimensions"),
        (VelocitySegmenter(min_length=0), r"min_length must be an integer in \[1, 10000000\]"),
        (KernelCPDSegmenter(kernel="cosine"), "kernel must be one of"),
        (KernelCPDSegmenter(pca_components=1.5), "variance ratio"),
        (KernelCPDSegmenter(pen=0.0), "pen must be"),
        (PeltSegmenter(model="normal", min_size=3), "min_size .* must exceed the number of dimensions"),
        (PeltSegmenter(min_size=200), "cannot hold two segments"),
        (GaussianHmmSegmenter(n_states=[5, 2], n_states_range=True), r"\[min, max\]"),
        (GaussianHmmSegmenter(n_states=[0, 3]), r"integers in \[1, 10000\]"),
        (GaussianHmmSegmenter(covariance_type="tied"), "covariance_type must be one of"),
        (UniformSegmenter(n_segments=0), r"n_segments must be an integer in \[1, 10000\]"),
    ],
)
def test_bad_parameters_raise_a_clear_error(segmenter, message):
    X, _ = piecewise_constant(n=300, d=5)
    with pytest.raises(ValueError, match=message):
        segmenter.fit(X, FPS)


# -- Hydra configs ----------------------------------------------------------------------------------------
# The YAML-vs-class defaults of every segmenter: tests/test_segmenter_interface.py.


# -- real data (fast baselines only; the HMM takes ~30 s on 0-0) -------------------------------------------
@pytest.mark.realdata
def test_fast_baselines_on_tum_0_0(data_mirror):
    from evaluation.segments import reference_segments
    from pipeline.datasets import load_episode

    episode = load_episode("tum_kitchen", "0-0", mirror=os.fspath(data_mirror))
    reference = reference_segments(episode.labels).kept
    uniform = UniformSegmenter().fit(episode, reference=reference)
    assert len(uniform.segments_) == len(reference)
    for seg in (VelocitySegmenter(), KernelCPDSegmenter()):
        seg.fit(episode)
        assert seg.n_frames_ == episode.n_frames == 1241
        assert 1 < len(seg.segments_) < episode.n_frames / 3


def test_velocity_cutoff_above_nyquist_can_skip_the_filter():
    X, _ = piecewise_constant(n=300, d=5)
    with pytest.raises(ValueError, match="Nyquist"):
        VelocitySegmenter(cutoff_hz=6.0, above_nyquist="error").fit(X, 10.0)
    skip = VelocitySegmenter(cutoff_hz=6.0).fit(X, 10.0)  # the default skips
    unfiltered = VelocitySegmenter(cutoff_hz=None).fit(X, 10.0)
    assert skip.filtered_ is False
    np.testing.assert_array_equal(skip.boundaries_, unfiltered.boundaries_)
    assert VelocitySegmenter(cutoff_hz=6.0, above_nyquist="skip").fit(X, 25.0).filtered_ is True


# -- renamed parameters ------------------------------------------------------------------------------------
@pytest.mark.parametrize("cls, extra", [(KernelCPDSegmenter, {"kernel": "linear"}), (PeltSegmenter, {}),
                                        (GaussianHmmSegmenter, {"n_states": [2, 3]})])
def test_the_old_name_of_pca_components_still_works_and_says_so(cls, extra):
    """n_components (K in the paper's segmenter, states in hmmlearn) was the PCA size of the
    baselines; a script written with it gets the same fit and a FutureWarning naming the new key."""
    X, _ = piecewise_constant(n=300, d=5)
    new = cls(pca_components=2, **extra).fit(X, FPS)
    with pytest.warns(FutureWarning, match="segmenter.n_components is renamed segmenter.pca_components; using pca_components=2"):
        old = cls(n_components=2, **extra).fit(X, FPS)
    np.testing.assert_array_equal(old.boundaries_, new.boundaries_)
    assert old.n_dims_ == new.n_dims_ == 2
    with pytest.raises(ValueError, match="give only segmenter.pca_components"):
        cls(n_components=2, pca_components=3, **extra).fit(X, FPS)
    assert cls(**extra).renamed_param_messages() == []


def test_a_config_with_the_old_name_is_warned_about_before_any_work(tmp_path, caplog):
    from conftest import compose_config
    from pipeline.errors import ConfigError
    from pipeline.validation import _check_segmenter

    cfg = compose_config("segmenter=hmm", "segmenter.n_components=3", f"cache_dir={tmp_path}")
    with caplog.at_level("WARNING", logger="tumbench"):
        seg = _check_segmenter(cfg)
    assert seg.n_components == 3
    assert "GaussianHmmSegmenter: segmenter.n_components is renamed segmenter.pca_components" in caplog.text
    assert "Write segmenter.pca_components instead" in caplog.text
    # After validation the config says what is used: the same stage cache key as the new name.
    import pandas as pd

    from pipeline.episode import Episode
    from pipeline.stages.segment import segmentation_key
    from pipeline.validation import apply_renamed_keys

    X, _ = piecewise_constant(n=300, d=5)
    episode = Episode("d", "e", FPS, labels=None, motion=pd.DataFrame(X))
    new = compose_config("segmenter=hmm", "segmenter.pca_components=3", f"cache_dir={tmp_path}")
    before = segmentation_key(episode, cfg.segmenter)
    moved = apply_renamed_keys(cfg)
    assert moved.segmenter.pca_components == 3 and moved.segmenter.n_components == "renamed"
    assert segmentation_key(episode, moved.segmenter) == segmentation_key(episode, new.segmenter) != before
    both = compose_config("segmenter=pelt", "segmenter.n_components=3", "segmenter.pca_components=2",
                          f"cache_dir={tmp_path}")
    with pytest.raises(ConfigError, match="segmenter.n_components: PeltSegmenter: segmenter.n_components is the old name of "
                                          "segmenter.pca_components"):
        _check_segmenter(both)
