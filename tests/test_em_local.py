"""Time-local EM against the dense path: the bound it skips pairs by, one E- and M-step from the same
parameters, whole fits (adversarial: wide Gaussians, ties, frames out of time order, many variables),
and a sweep of the real episode 0-0 (same fits, iterations, BIC-optimal K at every D', selection)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from pipeline.gmm import em

RTOL = 1e-12  # a sum taken in another order (BLAS on sub-blocks), never more


def _trajectory(n, dims, seed):
    """A smooth random walk over time: what the sweep's [t, Psi'] looks like (time-local Gaussians)."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(size=(n, dims)), axis=0) * np.linspace(3.0, 0.5, dims)
    return np.column_stack([np.arange(n, dtype=float), walk])


def _reg(d):
    return np.array([1 / 12] + [1e-2] * (d - 1))


#: (frames, D', K): sizes at which the bands cover 20-30% of the pairs (the time-local path is taken).
_SIZES = {"time-local": (1200, 2, 150), "many variables": (800, 23, 40)}


def _parameters(case):
    """(data, weights, means, covariances) of one adversarial case, after a few dense iterations."""
    n, dims, k = _SIZES.get(case, _SIZES["time-local"])
    X = _trajectory(n, dims, seed=len(case))
    if case == "ties":
        X[1::2] = X[::2]  # every frame twice: equal times, equal distances
    if case == "out of time order":
        X = X[np.random.default_rng(1).permutation(n)]
    data = em.PackedData(X)
    fit = em.fit_mixture(data, k, reg_covar=_reg(data.n_features), max_iter=3, time_local=False)
    weights, means, covs = fit.weights, fit.means - data.offset, fit.covariances
    if case == "wide Gaussian":
        covs[7, 0, 0] *= 1e6  # sees every frame
    if case == "ties":
        weights[5], means[5], covs[5] = weights[4], means[4], covs[4]  # two equal Gaussians
        weights /= weights.sum()
    return data, weights, means, covs


CASES = ["time-local", "wide Gaussian", "ties", "out of time order", "many variables"]


def _assert_close(actual, expected, scale=None):
    scale = np.abs(expected) if scale is None else scale
    assert np.all(np.abs(actual - expected) <= RTOL * scale), np.max(np.abs(actual - expected) / scale)


@pytest.mark.parametrize("n_features", [2, 5, 12])
def test_the_bound_of_every_block_is_above_every_frames_weighted_log_density(n_features):
    rng = np.random.default_rng(n_features)
    n, k = 50, 6
    data = em.PackedData(rng.normal(size=(n, n_features)) * 3)
    a = rng.normal(size=(k, n_features, n_features))
    covs = a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(n_features)
    means, weights = rng.normal(size=(k, n_features)), rng.dirichlet(np.ones(k))
    exact = em.log_gaussian_density(data, means, covs) + np.log(weights)
    upper, log_det = em.precision_cholesky(covs)
    order = np.argsort(means[:, 0], kind="stable")
    for m in range(1, n_features + 1):
        for starts in (np.arange(n), np.arange(0, n, 16)):
            bound = em._block_bounds(data, means, covs, upper, log_det, np.log(weights), order, starts, m)
            per_frame = np.repeat(bound, np.diff(np.append(starts, n)), axis=0)
            slack = per_frame - exact[:, order]
            assert np.all(slack >= -1e-9 * np.abs(exact[:, order])), (m, slack.min())
            if m == n_features and len(starts) == n:
                np.testing.assert_allclose(per_frame, exact[:, order], rtol=1e-12)  # every square: exact


@pytest.mark.parametrize("case", CASES)
def test_one_step_equals_the_dense_step(case):
    data, weights, means, covs = _parameters(case)
    dense_norm, _, dense_resp = em._e_step(data, weights, means, covs)
    local_norm, local_resp, bands = em._local_e_step(data, weights, means, covs)
    if case == "out of time order":  # every block sees (nearly) every Gaussian: dense
        assert bands is None
    else:
        assert bands is not None, "the time-local path was not taken: this case tests nothing"
    if case == "wide Gaussian":  # in every block's range
        position = int(np.flatnonzero(bands.order == 7)[0])
        assert np.all((bands.first <= position) & (position < bands.last))
    _assert_close(local_norm, dense_norm)
    np.testing.assert_array_equal(local_resp == 0, dense_resp == 0)  # skipped exactly where 0.0
    _assert_close(local_resp, dense_resp, scale=np.ones_like(dense_resp))
    dense = em.m_step(data, dense_resp, _reg(data.n_features))
    local = em._local_m_step(data, local_resp, _reg(data.n_features), bands)
    for name, x, y in zip(("weights", "means", "covariances"), local, dense):
        if name == "covariances":
            # Relative to the second moments they are computed from: a covariance is a second
            # moment less the squared mean, which cancel (the time variance of a Gaussian far
            # from the centre), so the dense M-step itself moves it by more under a 1-ulp change.
            root = np.sqrt(np.einsum("kii->ki", y) + dense[1] ** 2)
            _assert_close(x, y, scale=root[:, :, None] * root[:, None, :])
        else:
            _assert_close(x, y, scale=np.abs(y) if name == "weights" else np.abs(y).max())


@pytest.mark.parametrize("case", CASES)
def test_whole_fits_take_the_same_iterations_to_the_same_likelihood(case):
    data, *_ = _parameters(case)
    k = _SIZES.get(case, _SIZES["time-local"])[2]
    settings = dict(reg_covar=_reg(data.n_features), max_iter=12)  # converged or not, both alike
    dense = em.fit_mixture(data, k, time_local=False, **settings)
    local = em.fit_mixture(data, k, **settings)
    assert (local.n_iter, local.converged) == (dense.n_iter, dense.converged)
    assert abs(local.log_likelihood - dense.log_likelihood) <= RTOL * abs(dense.log_likelihood)
    np.testing.assert_array_equal(local.responsibilities == 0, dense.responsibilities == 0)


@pytest.mark.parametrize("n_dims,k_min,k_max", [(40, 12, 20), (3, 120, 123)])
def test_the_sweep_of_episode_0_0_is_the_dense_sweep(data_mirror, monkeypatch, n_dims, k_min, k_max):
    """Every K of a range on episode 0-0, both paths: the same fits, iterations and convergence,
    BICs within 1e-12, the same BIC-optimal K. D' 40 at K 12..20 (the leading-variables bound
    and the blocked M-step), D' 3 at K 120..123 (the time bound; below, the bands do not pay)."""
    from pipeline.datasets import load_episode
    from pipeline.gmm import fit_store
    from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter

    X = load_episode("tum_kitchen", "0-0", mirror=str(data_mirror)).X

    def sweep():
        return PcaBicGmmSegmenter(n_dims=[n_dims], k_min=k_min, k_max=k_max, k_search="exhaustive", n_jobs=1,
                                  sweep_cache=None, fit_store=None).fit(X)

    banded = []
    local_e_step = em._local_e_step

    def counted(*args, **kwargs):
        out = local_e_step(*args, **kwargs)
        banded.append(out[2] is not None)
        return out

    monkeypatch.setattr(em, "_local_e_step", counted)
    local = sweep()
    assert sum(banded) >= len(banded) / 3, "the time-local path was hardly taken: this case tests little"
    monkeypatch.setattr(fit_store, "fit_mixture", functools.partial(em.fit_mixture, time_local=False))
    dense = sweep()
    a, b = local.sweep_, dense.sweep_
    assert a[["n_dims", "K", "n_iter", "converged"]].equals(b[["n_dims", "K", "n_iter", "converged"]])
    assert np.all(np.abs(a["bic"] - b["bic"]) <= RTOL * np.abs(b["bic"]))
    assert a["bic_optimal"].equals(b["bic_optimal"])
    assert (local.n_dims_, local.n_components_) == (dense.n_dims_, dense.n_components_)
