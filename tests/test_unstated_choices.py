"""The choices the paper leaves open, as parameters of PcaBicGmmSegmenter: the principled noise
floor and its computation, that BIC (not the K cap) decides K by default, and each option's
effect (time regulariser and scale, standardisation, EM stopping, selection rule, sweep store)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.gmm import fit_store, noise
from pipeline.gmm.bic import loglik_upper_bound
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter, select_dims

from test_pca_bic_gmm import BREAKPOINTS, N, piecewise_linear


# -- the noise floor's computation ------------------------------------------------------------------
def test_ppca_noise_variance_is_the_mean_discarded_eigenvalue():
    lam = [10.0, 4.0, 3.0, 1.0]
    assert noise.ppca_noise_variance(lam, 1) == pytest.approx((4 + 3 + 1) / 3)
    assert noise.ppca_noise_variance(lam, 3) == pytest.approx(1.0)
    assert noise.ppca_noise_variance(lam, 4) == 0.0  # nothing discarded
    with pytest.raises(ValueError, match="n_dims=5"):
        noise.ppca_noise_variance(lam, 5)


def test_ppca_noise_variance_recovers_the_noise_of_a_low_rank_signal():
    # Tipping & Bishop's model: rank-2 signal + isotropic noise; the ML noise is the mean of the
    # discarded eigenvalues, close to the true variance.
    rng = np.random.default_rng(0)
    z = rng.normal(size=(20000, 2)) * [30.0, 10.0]
    X = z @ rng.normal(size=(2, 12)) + rng.normal(scale=0.5, size=(20000, 12))
    from sklearn.decomposition import PCA

    lam = PCA().fit(X).explained_variance_
    assert noise.ppca_noise_variance(lam, 2) == pytest.approx(0.25, rel=0.05)


def test_resolution_recovers_white_noise_on_a_smooth_signal():
    rng = np.random.default_rng(1)
    t = np.arange(50000)[:, None]
    X = 3.0 * t + 1e-4 * t**2 + rng.normal(scale=2.0, size=(50000, 3))  # 2nd differences of the signal: 2e-4
    assert noise.resolution_noise_variance(X) == pytest.approx(4.0, rel=0.03)
    with pytest.raises(ValueError, match="at least 3 frames"):
        noise.resolution_noise_variance(X[:2])


def test_noise_floor_rules_and_errors():
    X = np.random.default_rng(2).normal(size=(100, 4))
    lam = [5.0, 2.0, 1.0, 0.5]
    assert noise.noise_floor(0.3, lam, X, 2) == 0.3
    assert noise.noise_floor("ppca", lam, X, 2) == pytest.approx(0.75)
    res = noise.resolution_noise_variance(X)
    assert noise.noise_floor("resolution", lam, X, 2) == pytest.approx(res)
    assert noise.noise_floor("ppca_or_resolution", lam, X, 4) == pytest.approx(res)  # ppca is 0 at D'=D
    assert noise.noise_floor("ppca_or_resolution", [500.0, 400.0, 300.0, 200.0], X, 1) == pytest.approx(300.0)
    for bad in ("nope", -1.0):
        with pytest.raises(ValueError, match="reg_covar"):
            noise.noise_floor(bad, lam, X, 2)


def test_loglik_bound_accepts_one_regulariser_per_feature():
    assert loglik_upper_bound(10, 3, [2.0, 2.0, 2.0]) == pytest.approx(loglik_upper_bound(10, 3, 2.0))
    assert loglik_upper_bound(10, 2, [1 / 12, 5.0]) == pytest.approx(
        -0.5 * 10 * (math.log(2 * math.pi / 12) + math.log(2 * math.pi * 5.0)))
    assert math.isinf(loglik_upper_bound(10, 2, [0.0, 5.0]))


# -- the defaults: BIC decides K --------------------------------------------------------------------
@pytest.fixture(scope="module")
def default_fit():
    return PcaBicGmmSegmenter().fit(piecewise_linear())


def test_default_lets_bic_not_the_cap_decide_k(default_fit):
    s = default_fit
    assert not s.sweep_summary_["at_k_max"].any()  # at the selected D' and every other one
    assert s.n_components_ == len(BREAKPOINTS) + 1
    assert np.max(np.abs(s.boundaries_ - np.array(BREAKPOINTS))) <= 3
    # Each D''s floor is the principle's number, computed from the motion.
    X = piecewise_linear()
    lam = s.pca_.explained_variance_
    res = noise.resolution_noise_variance(X)
    for d, floor in zip(s.sweep_summary_["n_dims"], s.sweep_summary_["reg_covar"]):
        assert floor == pytest.approx(max(noise.ppca_noise_variance(lam, d), res))


@pytest.mark.realdata
def test_on_episode_0_0_the_negligible_floor_is_cap_bound_and_the_default_is_not(data_mirror):
    # The failure the default avoids: with reg_covar=1e-6 mm^2 BIC keeps falling up to
    # floor(N/(D'+2)) on the smooth forward-kinematics positions of TUM Kitchen.
    from pipeline.datasets import load_episode

    X = load_episode("tum_kitchen", "0-0", mirror=str(data_mirror)).X
    capped = PcaBicGmmSegmenter(reg_covar=1e-6, time_reg_covar=None, n_dims=[40]).fit(X)
    assert capped.sweep_summary_["at_k_max"].all()
    default = PcaBicGmmSegmenter(n_dims=[40]).fit(X)
    assert not default.sweep_summary_["at_k_max"].any()
    assert default.sweep_summary_["reg_covar"].iloc[0] == pytest.approx(
        max(noise.ppca_noise_variance(default.pca_.explained_variance_, 40), noise.resolution_noise_variance(X)))


# -- each option's effect ---------------------------------------------------------------------------
def test_regularisers_reach_the_covariance_diagonals():
    s = PcaBicGmmSegmenter(n_dims=[2], reg_covar=5.0, time_reg_covar=0.5, k_max=6).fit(piecewise_linear())
    diag = np.diagonal(s.covariances_, axis1=1, axis2=2)
    assert np.all(diag[:, 0] >= 0.5) and np.all(diag[:, 1:] >= 5.0)
    assert s.sweep_summary_["reg_covar"].tolist() == [5.0]
    ppca = PcaBicGmmSegmenter(n_dims=[2], reg_covar="ppca", k_max=6).fit(piecewise_linear())
    assert ppca.sweep_summary_["reg_covar"].iloc[0] == pytest.approx(ppca.pca_.explained_variance_[2:].mean())


def test_time_scale_changes_nothing_under_the_time_based_init(default_fit):
    # Full-covariance EM is equivariant to scaling one variable, and the time regulariser is
    # scaled with it: the segmentation, in frames, is the same.
    s = PcaBicGmmSegmenter(time_scale=1 / 25).fit(piecewise_linear())
    assert s.n_dims_ == default_fit.n_dims_ and s.n_components_ == default_fit.n_components_
    assert s.boundaries_.tolist() == default_fit.boundaries_.tolist()
    np.testing.assert_allclose(s.means_[:, 0], default_fit.means_[:, 0], rtol=1e-6)


def test_correlation_pca_ignores_the_units_of_each_variable():
    X = piecewise_linear()
    units = np.array([1.0, 1000.0, 1.0, 0.001, 1.0, 10.0])
    a = PcaBicGmmSegmenter(standardize="correlation").fit(X)
    b = PcaBicGmmSegmenter(standardize="correlation").fit(X * units)
    assert a.boundaries_.tolist() == b.boundaries_.tolist()
    # and covariance PCA does see them (the 1000x variable dominates the first component)
    c = PcaBicGmmSegmenter(standardize="covariance", n_dims=[1], k_max=6).fit(X * units)
    assert np.argmax(np.abs(c.pca_.components_[0])) == 1
    # inverse_transform maps back to the variables as given (exact with every component kept)
    full = PcaBicGmmSegmenter(standardize="correlation", n_dims="all", k_max=3).fit(X * units)
    scores = full.pca_.transform((X * units) / full.scale_)
    np.testing.assert_allclose(full.inverse_transform(scores), X * units, rtol=1e-8, atol=1e-8)


def test_em_stopping_budget_is_recorded():
    s = PcaBicGmmSegmenter(n_dims=[2], max_iter=1, k_max=6).fit(piecewise_linear())
    assert s.sweep_summary_["n_unconverged"].iloc[0] > 0
    assert (s.sweep_["n_iter"] <= 1).all()


def test_selection_rules():
    import pandas as pd

    summary = pd.DataFrame({"n_dims": [2, 3, 4, 5], "best_K": [5, 9, 9, 0], "best_bic": [10.0, 30.0, 5.0, -1e9]})
    assert select_dims(summary, "most_gaussians") == 3  # ties: the smallest D'
    assert select_dims(summary, "lowest_bic") == 4  # D'=5 failed (K 0): it never wins
    with pytest.raises(ValueError, match="selection"):
        select_dims(summary, "best")


def test_the_selection_rule_is_applied_without_refitting(tmp_path, monkeypatch):
    X = piecewise_linear()
    first = PcaBicGmmSegmenter(n_dims=[1, 2, 3], k_max=8, sweep_cache=tmp_path).fit(X)
    calls = []
    real = fit_store.fit_mixture
    monkeypatch.setattr(fit_store, "fit_mixture", lambda *a, **k: calls.append(1) or real(*a, **k))
    other = PcaBicGmmSegmenter(n_dims=[1, 2, 3], k_max=8, sweep_cache=tmp_path, selection="lowest_bic").fit(X)
    assert calls == []  # every D' came from the store
    assert other.sweep_.equals(first.sweep_)
    assert other.n_dims_ == select_dims(first.sweep_summary_, "lowest_bic")
    # A D' range that shares D' shares their fits; a new D' is fitted.
    PcaBicGmmSegmenter(n_dims=[2, 4], k_max=8, sweep_cache=tmp_path).fit(X)
    assert calls and len(calls) == PcaBicGmmSegmenter(n_dims=[4], k_max=8).fit(X).n_fits_
    # A changed setting is a different (data, settings) pair: fitted again.
    calls.clear()
    PcaBicGmmSegmenter(n_dims=[1], k_max=8, sweep_cache=tmp_path, tol=1e-4).fit(X)
    assert calls


@pytest.mark.parametrize("param, value", [("standardize", "z"), ("selection", "best"), ("time_scale", 0),
                                          ("time_reg_covar", -1), ("reg_covar", "pca"), ("tol", 0),
                                          ("max_iter", 0)])
def test_bad_settings_are_refused_before_any_fit(param, value):
    with pytest.raises(ValueError, match=param):
        PcaBicGmmSegmenter(**{param: value}).fit(piecewise_linear()[:N])


@pytest.mark.parametrize("spacing", [1.0, 0.04])
def test_timed_loglik_bound_holds_for_fits_and_for_a_mixture_built_to_beat_it(spacing):
    from pipeline.gmm.bic import loglik_upper_bound_timed
    from pipeline.gmm.em import PackedData, e_step, fit_mixture

    n = 120
    rng = np.random.default_rng(3)
    t = np.arange(n) * spacing
    X = np.column_stack([t, np.cumsum(rng.normal(size=(n, 2)), axis=0)])
    reg = [spacing**2 / 12, 0.5, 0.5]
    bound = loglik_upper_bound_timed(n, reg, spacing)
    assert bound < loglik_upper_bound(n, 3, reg)  # tighter than the plain bound
    for k in (1, 5, 20, 40):
        assert fit_mixture(X, k, reg_covar=np.array(reg)).log_likelihood <= bound
    # One component per frame, on the frame, with the smallest variances allowed: the most
    # likelihood any mixture can draw from the time column.
    data = PackedData(X)
    means = X - data.offset
    covs = np.tile(np.diag(reg), (n, 1, 1))
    mean_loglik, _ = e_step(data, np.full(n, 1.0 / n), means, covs)
    assert mean_loglik * n <= bound
    # and it comes within the bound's slack from the grid sum (the 1/spacing term): the bound is tight
    peak = (2 * math.pi * reg[0]) ** -0.5
    assert mean_loglik * n >= bound - n * math.log((1 / spacing + peak) / peak) - 1e-6 * n
    assert math.isinf(loglik_upper_bound_timed(n, [1.0, 0.0, 1.0], spacing))
