"""PcaBicGmmSegmenter: known breakpoints, the selection rule and its tie-break, determinism,
robustness, GMR/reorganisation round trips, the Hydra config and the figures."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline.gmm import plots  # noqa: E402
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter  # noqa: E402

BREAKPOINTS = (60, 130, 200)
N = 260


def piecewise_linear(seed=0, noise=0.05, n_vars=6):
    """Constant-velocity pieces joined at BREAKPOINTS, in n_vars dimensions."""
    rng = np.random.default_rng(seed)
    edges = (0, *BREAKPOINTS, N)
    vel = rng.normal(size=(len(edges) - 1, n_vars)) * 3
    steps = np.concatenate([np.repeat(vel[i][None], edges[i + 1] - edges[i], axis=0) for i in range(len(vel))])
    return np.cumsum(steps, axis=0) + rng.normal(scale=noise, size=(N, n_vars))


@pytest.fixture(scope="module")
def fitted():
    return PcaBicGmmSegmenter(k_max=10).fit(piecewise_linear())


def test_piecewise_linear_breakpoints_are_recovered(fitted):
    assert fitted.n_components_ == 4
    assert len(fitted.boundaries_) == len(BREAKPOINTS)
    assert np.max(np.abs(fitted.boundaries_ - np.array(BREAKPOINTS))) <= 3
    assert fitted.n_never_dominant_ == 0


def test_fitted_attributes_are_consistent(fitted):
    s = fitted
    assert s.dim_candidates_.tolist() == s.sweep_summary_["n_dims"].tolist()
    assert set(s.sweep_.columns) >= {"n_dims", "cumulative_ratio", "K", "bic", "log_likelihood", "n_params",
                                     "converged", "bic_optimal"}
    assert (s.sweep_.groupby("n_dims")["bic_optimal"].sum() == 1).all()
    opt = s.sweep_[s.sweep_["bic_optimal"]]
    best = s.sweep_.loc[s.sweep_.groupby("n_dims")["bic"].idxmin()]
    assert opt["K"].tolist() == best["K"].tolist()
    assert s.weights_.shape == (s.n_components_,)
    assert s.means_.shape == (s.n_components_, s.n_dims_ + 1)
    assert s.covariances_.shape == (s.n_components_, s.n_dims_ + 1, s.n_dims_ + 1)
    assert np.all(np.diff(s.means_[:, 0]) > 0)  # Gaussians numbered in time order
    assert s.responsibilities_.shape == (N, s.n_components_)
    np.testing.assert_allclose(s.responsibilities_.sum(axis=1), 1.0)
    skills = s.basis_skills_
    assert skills["start"].iloc[1:].tolist() == s.boundaries_.tolist()
    assert skills["duration"].sum() == N and (skills["duration"] == skills["end"] - skills["start"]).all()
    assert np.all((s.segmentation_points_ > s.boundaries_ - 1) & (s.segmentation_points_ <= s.boundaries_))
    assert s.segments_.boundaries.tolist() == s.boundaries_.tolist()
    assert s.segment_details_ is s.basis_skills_


def test_selection_is_the_most_gaussians_with_the_smallest_dims_among_ties():
    X = piecewise_linear()
    # With K fixed, every D' has the same BIC-optimal K: the tie-break alone picks D'.
    s = PcaBicGmmSegmenter(n_dims=[3, 2, 4], n_components=4).fit(X)
    assert s.sweep_summary_["best_K"].tolist() == [4, 4, 4]
    assert s.n_dims_ == 2
    # Without ties the D' with the most Gaussians wins even when it is not the smallest.
    s = PcaBicGmmSegmenter(n_dims=[1, 2], k_max=10).fit(X)
    best = dict(zip(s.sweep_summary_["n_dims"], s.sweep_summary_["best_K"]))
    assert s.n_components_ == max(best.values())
    assert s.n_dims_ == min(d for d, k in best.items() if k == s.n_components_)


def test_same_seed_same_result_bit_for_bit():
    X = piecewise_linear(seed=4)
    kw = dict(n_dims=[1, 2], k_max=5, init="kmeans", random_state=7)
    a = PcaBicGmmSegmenter(**kw).fit(X)
    b = PcaBicGmmSegmenter(**kw).fit(X)
    assert a.sweep_.equals(b.sweep_)
    for name in ("weights_", "means_", "covariances_", "responsibilities_", "segmentation_points_", "boundaries_"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_parallel_and_search_strategy_do_not_change_the_selection():
    X = piecewise_linear(seed=2)
    serial = PcaBicGmmSegmenter(k_max=10).fit(X)
    parallel = PcaBicGmmSegmenter(k_max=10, n_jobs=2).fit(X)
    assert parallel.sweep_.equals(serial.sweep_)
    exhaustive = PcaBicGmmSegmenter(k_max=10, k_search="exhaustive").fit(X)
    assert (exhaustive.n_dims_, exhaustive.n_components_) == (serial.n_dims_, serial.n_components_)
    assert exhaustive.n_fits_ > serial.n_fits_ or exhaustive.n_fits_ == len(exhaustive.sweep_)


def test_gmr_and_inverse_transform_regenerate_the_motion(fitted):
    X = piecewise_linear()
    mean, cov = fitted.gmr(np.arange(N))
    assert mean.shape == (N, fitted.n_dims_) and cov.shape == (N, fitted.n_dims_, fitted.n_dims_)
    back = fitted.inverse_transform(mean)
    assert back.shape == X.shape
    # GMR regenerates the motion as seen through the D' kept dimensions
    pca = fitted.pca_
    seen = (X - pca.mean_) @ pca.components_[: fitted.n_dims_].T @ pca.components_[: fitted.n_dims_] + pca.mean_
    interior = np.r_[5:55, 65:125, 135:195, 205:255]  # away from the corners GMR rounds off
    assert np.max(np.abs(back[interior] - seen[interior])) < 0.03 * np.ptp(X)
    cov_x = fitted.inverse_transform_cov(cov[:3])
    assert cov_x.shape == (3, X.shape[1], X.shape[1])
    assert np.all(np.linalg.eigvalsh(cov_x) > -1e-9)


def test_reorganise_repeats_and_omits_skills(fitted):
    reorg = fitted.reorganise([3, 0, 0])
    d = fitted.basis_skills_["duration"].to_numpy()
    assert reorg.n_frames == d[3] + 2 * d[0]
    mean_x, std_x = reorg.trajectory()
    assert mean_x.shape == (reorg.n_frames, 6) and np.all(np.isfinite(std_x))
    # the second copy of skill 0 replays the demonstration's skill 0 (up to its new neighbours' pull)
    X = piecewise_linear()
    offset = d[3] + d[0]
    np.testing.assert_allclose(mean_x[offset + 20], fitted.inverse_transform(fitted.gmr([20.0])[0])[0], atol=0.01 * np.ptp(X))
    assert reorg.timeline["skill"].tolist() == [3, 0, 0]
    with pytest.raises(ValueError, match="out of range"):
        fitted.reorganise([len(fitted.basis_skills_)])


# -- robustness -----------------------------------------------------------------------------------
def test_constant_columns_give_finite_results():
    X = np.column_stack([piecewise_linear()[:, :3], np.full(N, 7.0), np.zeros(N)])
    s = PcaBicGmmSegmenter(k_max=6).fit(X)
    for name in ("weights_", "means_", "covariances_", "responsibilities_", "segmentation_points_"):
        assert np.all(np.isfinite(getattr(s, name))), name


def test_short_and_degenerate_inputs_give_clear_errors_or_a_capped_fit():
    X = piecewise_linear()
    with pytest.raises(ValueError, match="at least 5"):
        PcaBicGmmSegmenter().fit(X[:4])
    with pytest.raises(ValueError, match="constant"):
        PcaBicGmmSegmenter().fit(np.ones((50, 3)))
    s = PcaBicGmmSegmenter().fit(X[:6])  # 6 frames: at most floor(6 / (D'+2)) Gaussians
    assert 1 <= s.n_components_ <= 6 // (s.n_dims_ + 2) and np.all(np.isfinite(s.means_))
    assert np.all(np.isfinite(s.responsibilities_))
    with pytest.raises(ValueError, match="must lie in"):
        PcaBicGmmSegmenter(n_components=N + 1).fit(X)
    with pytest.raises(ValueError, match="ratio_range"):
        PcaBicGmmSegmenter(ratio_range=(0.99, 0.9)).fit(X)
    with pytest.raises(ValueError, match="k_search"):
        PcaBicGmmSegmenter(k_search="bisect").fit(X)


def test_k_beyond_what_the_frames_allow_is_capped_with_a_warning():
    X = piecewise_linear()[:40]
    with pytest.warns(UserWarning, match="capped"):
        s = PcaBicGmmSegmenter(n_dims=2, k_max=100).fit(X)
    assert s.sweep_["K"].max() == 40 // 4
    with pytest.warns(UserWarning, match="exceeds"):
        PcaBicGmmSegmenter(n_dims=2, n_components=15).fit(X)


# -- config and figures ---------------------------------------------------------------------------
# The YAML-vs-class defaults (every segmenter): tests/test_segmenter_interface.py.


def test_figures_are_written_atomically_or_drawn_on_axes(fitted, tmp_path):
    for fn, extra in [(plots.plot_bic_sweep, ()), (plots.plot_bic_curve, ()), (plots.plot_gmm_time, ()),
                      (plots.plot_reorganisation, ([3, 0, 0],))]:
        path = tmp_path / f"{fn.__name__}.png"
        fn(fitted, *extra, path) if extra else fn(fitted, path)
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(os.listdir(tmp_path)) == sorted(f"{f}.png" for f in
                                                 ("plot_bic_sweep", "plot_bic_curve", "plot_gmm_time", "plot_reorganisation"))
    fig, ax = plt.subplots()
    assert plots.plot_gmm_time(fitted, ax) is ax and ax.get_ylabel() == "h_i(t)"
    plt.close(fig)


# -- real data --------------------------------------------------------------------------------------
@pytest.mark.realdata
def test_episode_0_0_at_the_papers_dimensions(data_mirror):
    from pipeline.datasets import load_episode

    episode = load_episode("tum_kitchen", "0-0", mirror=str(data_mirror))
    s = PcaBicGmmSegmenter(n_dims=8, n_components=72).fit(episode)
    assert s.n_frames_ == 1241
    assert s.sweep_summary_["cumulative_ratio"].iloc[0] == pytest.approx(0.9931, abs=1e-4)
    assert len(s.basis_skills_) == len(s.boundaries_) + 1 == 72 - s.n_never_dominant_
    assert np.all(np.isfinite(s.responsibilities_))


def test_check_params_takes_the_sequences_scripts_pass():
    """Arrays, ranges and OmegaConf lists are sequences too; joblib's negative n_jobs are valid."""
    from omegaconf import OmegaConf

    for kw in (dict(ratio_range=OmegaConf.create([0.9, 1.0])), dict(ratio_range=np.array([0.9, 1.0])),
               dict(n_dims=np.array([2, 3])), dict(n_dims=range(2, 4)), dict(n_dims=np.int64(3)), dict(n_jobs=-2),
               dict(coarse_points=1)):
        PcaBicGmmSegmenter(**kw).check_params()
    for kw, name in ((dict(n_jobs=0), "n_jobs"), (dict(n_dims=np.array([0, 2])), "n_dims"),
                     (dict(ratio_range=[0.9]), "ratio_range")):
        with pytest.raises(ValueError, match=f"^{name} must"):
            PcaBicGmmSegmenter(**kw).check_params()
