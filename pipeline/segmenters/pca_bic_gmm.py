"""The paper's segmenter: adaptive PCA + BIC + GMM over [t, Psi'], segmentation points where the
dominant time responsibility changes, basis skills, GMR and reorganisation (METHOD.md a-g)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.gmm.bic import STRATEGIES, bic, loglik_upper_bound, max_components, n_parameters, search_k
from pipeline.gmm.em import INITS, CovarianceError, PackedData, fit_mixture
from pipeline.gmm.gmr import TimeGMM, reorganise
from pipeline.segmenters.base import Segmenter

#: Fewest frames a demonstration must have: PCA needs 2, a time variance needs 2, and the
#: smallest model (K=1, D'=1) has 5 parameters, so with fewer frames BIC has nothing to weigh.
MIN_FRAMES = 5


@dataclass
class Reorganisation:
    """A reorganised skill sequence (module f) and the PCA that maps it back to the original variables.

    Attributes
    ----------
    gmm : TimeGMM
        One Gaussian per entry of the sequence, time-shifted.
    timeline : pandas.DataFrame
        ``skill``, ``gaussian``, ``start``, ``end`` of every entry on the new time axis (frames).
    components : ndarray (D', D)
        PCA directions (rows), to map Psi' back: ``X = Psi' @ components + mean``.
    mean : ndarray (D,)
    """

    gmm: TimeGMM
    timeline: pd.DataFrame
    components: np.ndarray
    mean: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.timeline["end"].iloc[-1])

    def regress(self, t=None):
        """GMR (eq. 8-9) in PCA space at times ``t`` (default: every frame of the new sequence)."""
        t = np.arange(self.n_frames) if t is None else t
        return self.gmm.regress(t)

    def trajectory(self, t=None):
        """Regenerated motion in the original variables: mean (len(t), D) and standard deviation (len(t), D)."""
        mean_psi, cov_psi = self.regress(t)
        mean_x = mean_psi @ self.components + self.mean
        var_x = np.einsum("di,nij,dj->nd", self.components.T, cov_psi, self.components.T)
        return mean_x, np.sqrt(np.maximum(var_x, 0.0))


def _sweep_dims(scores, t, n_dims, k_range, settings):
    """BIC sweep over K for one D': the rows of the sweep table and the BIC-optimal fit."""
    psi = np.column_stack([t, scores[:, :n_dims]])
    data = PackedData(psi)
    n, d = psi.shape
    # Only the best fit so far is kept: a fit holds its N x K responsibilities, and a sweep tries
    # hundreds of K (gigabytes with k_search="exhaustive"). The table needs just these numbers.
    stats: dict[int, tuple[float, bool, int]] = {}
    errors: dict[int, str] = {}
    best: dict = {"key": None, "fit": None}

    def bic_of(k):
        try:
            fit = fit_mixture(
                data, k, init=settings["init"], reg_covar=settings["reg_covar"], tol=settings["tol"],
                max_iter=settings["max_iter"], n_init=settings["n_init"], random_state=settings["random_state"],
            )
        except CovarianceError as exc:
            errors[k] = str(exc)
            return math.inf
        value = bic(fit.log_likelihood, k, d, n)
        stats[k] = (fit.log_likelihood, bool(fit.converged), fit.n_iter)
        if math.isfinite(value) and (best["key"] is None or (value, k) < best["key"]):
            best.update(key=(value, k), fit=fit)  # equal BICs go to the smaller K
        return value

    bound = loglik_upper_bound(n, d, settings["reg_covar"])
    floor = None if math.isinf(bound) else (lambda k: -2.0 * bound + n_parameters(k, d) * math.log(n))
    with _single_threaded_blas(settings["n_jobs"]):
        tried = search_k(bic_of, k_range[0], k_range[1], strategy=settings["k_search"],
                         coarse_points=settings["coarse_points"], penalty_floor=floor)
    rows = []
    for k in sorted(tried):
        loglik, converged, n_iter = stats.get(k, (math.nan, False, 0))
        rows.append({
            "n_dims": n_dims, "K": k, "bic": tried[k], "log_likelihood": loglik,
            "n_params": n_parameters(k, d), "converged": converged, "n_iter": n_iter, "error": errors.get(k, ""),
        })
    return rows, best["fit"], len(tried), k_range


class _single_threaded_blas:
    """Limit BLAS to one thread inside parallel workers (two workers x two BLAS threads thrash 2 cores)."""

    def __init__(self, n_jobs):
        self.active = n_jobs not in (None, 1)

    def __enter__(self):
        if self.active:
            from threadpoolctl import threadpool_limits

            self._limits = threadpool_limits(1)
        return self

    def __exit__(self, *exc):
        if self.active:
            self._limits.unregister()


class PcaBicGmmSegmenter(Segmenter):
    """Lee, Suh, Calinon & Johansson (2012): PCA, BIC-selected GMM over [t, Psi'], basis skills.

    Time is the frame index ``t = 0 .. N-1``, unscaled; Psi' are the PCA scores in the units of
    the input (mm for TUM Kitchen), unscaled. BIC, crossing times and basis skills are in frames.
    ``reg_covar`` is therefore in those units squared (frames^2 on t, input units^2 on Psi').

    Parameters
    ----------
    ratio_range : (float, float)
        D' candidates: every D' whose cumulative explained-variance ratio lies in this closed range.
    n_dims : int, sequence of int or "all", optional
        Fix the D' candidates instead (their ratios need not lie in ``ratio_range``). ``"all"``
        keeps every component: a rotation of the centred data, which a full-covariance GMM
        sees exactly as the original space (the "no PCA" variant).
    n_components : int or "reference", optional
        Fix K (the paper's "number of skills as a prior") instead of choosing it by BIC.
        ``"reference"`` takes K from the number of reference segments passed to ``fit`` (an
        oracle variant: the harness passes the reference only when this is set).
    k_min : int
        Smallest K of the sweep.
    k_max : int, optional
        Largest K of the sweep. Never more than :func:`~pipeline.gmm.bic.max_components`
        ``= floor(N / (D'+2))`` (a component needs D'+2 frames for a nonsingular covariance);
        ``None`` means that cap; a larger value is capped with a warning.
    k_search : {"coarse_to_fine", "exhaustive"}
        How K is searched per D' (see :mod:`pipeline.gmm.bic`). ``coarse_to_fine`` is a heuristic
        checked against ``exhaustive`` by benchmarks/bench_sweep.py.
    coarse_points : int
        Coarse-grid size of ``coarse_to_fine``.
    init : {"time", "kmeans"}
        EM initialisation: equal time bins (pbdlib) or k-means (see :mod:`pipeline.gmm.em`).
    reg_covar, tol, max_iter, n_init, random_state
        EM settings, as in scikit-learn's GaussianMixture.
    n_jobs : int
        D' candidates fitted in parallel (joblib); results do not depend on it.

    Selection rule (the paper's): among the BIC-optimal GMMs of every D', the one with the most
    Gaussians. Tie-break: the smallest D' among those with that many Gaussians — the most
    compressed representation that explains the motion with as many skills; BIC values of
    different D' are not comparable (they score different data), so "lowest BIC" is not a fair
    tie-break. Within one D', equal BICs go to the smaller K.

    Boundaries: ``boundaries_`` are frame indices where a new basis skill begins. Between
    frames ``f - 1`` and ``f`` where the dominant Gaussian changes, the real crossing time ``c``
    of the two h_i curves lies in ``[f - 1, f]`` (``segmentation_points_``); the boundary is ``f``,
    i.e. ``ceil(c)``: the first frame where the new Gaussian dominates.

    Attributes
    ----------
    pca_ : sklearn.decomposition.PCA
    dim_candidates_ : ndarray of int
    sweep_ : pandas.DataFrame
        One row per (D', K) tried: ``n_dims``, ``cumulative_ratio``, ``K``, ``bic``,
        ``log_likelihood``, ``n_params``, ``converged``, ``n_iter``, ``error``, and
        ``bic_optimal`` (True on the BIC-optimal K of each D').
    sweep_summary_ : pandas.DataFrame
        One row per D': ``n_dims``, ``cumulative_ratio``, ``k_max`` (the K range's top),
        ``n_tried``, ``best_K``, ``best_bic``, ``at_k_max`` (the optimum is the top of the range).
    n_dims_, n_components_ : int
        Selected D' and K.
    psi_ : ndarray (n_frames, 1 + n_dims_)
        The data the selected GMM models: ``[t, Psi']``.
    weights_, means_, covariances_ : ndarray
        The selected GMM over ``[t, Psi']`` (components sorted by temporal mean).
    gmm_ : TimeGMM
    responsibilities_ : ndarray (n_frames, K)
        h_i(t) of eq. 7 at every frame.
    segmentation_points_ : ndarray of float
        Real crossing times (frames) behind ``boundaries_``.
    basis_skills_ : pandas.DataFrame
        ``start``, ``end``, ``duration`` (frames), ``gaussian``, ``t_start``, ``t_end``.
    segment_details_ : pandas.DataFrame
        Same rows as ``basis_skills_`` (the base-class name).
    n_never_dominant_ : int
        Gaussians that dominate no frame.
    n_fits_ : int
        EM fits done by the sweep.
    """

    name = "pca_bic_gmm"

    def __init__(
        self,
        ratio_range=(0.9, 1.0),
        n_dims=None,
        n_components=None,
        k_min=1,
        k_max=None,
        k_search="coarse_to_fine",
        coarse_points=16,
        init="time",
        reg_covar=1e-6,
        tol=1e-3,
        max_iter=100,
        n_init=1,
        random_state=0,
        n_jobs=1,
    ):
        self.ratio_range = ratio_range
        self.n_dims = n_dims
        self.n_components = n_components
        self.k_min = k_min
        self.k_max = k_max
        self.k_search = k_search
        self.coarse_points = coarse_points
        self.init = init
        self.reg_covar = reg_covar
        self.tol = tol
        self.max_iter = max_iter
        self.n_init = n_init
        self.random_state = random_state
        self.n_jobs = n_jobs

    # -- fitting ------------------------------------------------------------------------------
    def _check_params(self, n_frames):
        if self.k_search not in STRATEGIES:
            raise ValueError(f"k_search must be one of {STRATEGIES}, got {self.k_search!r}")
        if self.init not in INITS:
            raise ValueError(f"init must be one of {INITS}, got {self.init!r}")
        lo, hi = (float(v) for v in self.ratio_range)
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError(f"ratio_range must satisfy 0 <= low <= high <= 1, got {self.ratio_range}")
        if not (isinstance(self.reg_covar, (int, float)) and self.reg_covar >= 0):
            raise ValueError(f"reg_covar must be a number >= 0, got {self.reg_covar!r}")
        if n_frames < MIN_FRAMES:
            raise ValueError(
                f"the motion has {n_frames} frames; the PCA+BIC+GMM segmenter needs at least {MIN_FRAMES}"
            )
        if self.n_components is not None and self.n_components != "reference" and not 1 <= int(self.n_components) <= n_frames:
            raise ValueError(f"n_components={self.n_components} must lie in [1, {n_frames}] (the frames)")
        if int(self.k_min) < 1:
            raise ValueError(f"k_min must be >= 1, got {self.k_min}")
        return lo, hi

    def _candidates(self, cumulative, lo, hi):
        if isinstance(self.n_dims, str):
            if self.n_dims != "all":
                raise ValueError(f"n_dims must be an int, a list of ints or 'all', got {self.n_dims!r}")
            # Every component: a rotation of the centred data, so a full-covariance GMM sees
            # the original space (the "no PCA" variant) and BIC counts all D dimensions.
            return np.array([len(cumulative)])
        if self.n_dims is not None:
            dims = np.unique(np.atleast_1d(np.asarray(self.n_dims, dtype=np.int64)))
            if len(dims) == 0 or dims[0] < 1 or dims[-1] > len(cumulative):
                raise ValueError(f"n_dims={self.n_dims} must lie in [1, {len(cumulative)}] (the PCA components)")
            return dims
        eps = 1e-12  # cumulative sums of ratios land a few ulps off 1.0
        dims = np.flatnonzero((cumulative >= lo - eps) & (cumulative <= hi + eps)) + 1
        if len(dims) == 0:
            raise ValueError(
                f"no PCA dimension has a cumulative explained-variance ratio in {list(self.ratio_range)}; "
                f"the ratios are {np.round(cumulative, 4).tolist()}: widen ratio_range or set n_dims"
            )
        return dims

    @property
    def uses_reference(self) -> bool:
        """``n_components="reference"``: K is the number of reference segments, the paper's
        "number of skills as a prior" taken from the labels (an oracle variant)."""
        return self.n_components == "reference"

    def _k_range(self, n_frames, d):
        cap = max_components(n_frames, d)
        if self.n_components is not None:
            k = int(self._fixed_k)
            if k > cap:
                warnings.warn(
                    f"n_components={k} exceeds the {cap} Gaussians {n_frames} frames allow at D'={d} "
                    f"(each needs D'+2={d + 2} frames for a nonsingular covariance); only reg_covar keeps "
                    "the fit defined", stacklevel=3,
                )
            return k, k
        top = cap if self.k_max is None else int(self.k_max)
        if top > cap:
            warnings.warn(
                f"k_max={top} capped to {cap} at D'={d}: {n_frames} frames allow at most floor(N/(D'+2)) "
                "Gaussians with nonsingular covariances", stacklevel=3,
            )
            top = cap
        return min(int(self.k_min), top), top

    def _fit(self, X, fps, *, reference=None):
        from joblib import Parallel, delayed
        from sklearn.decomposition import PCA

        n_frames = X.shape[0]
        if self.n_components == "reference":
            if reference is None:
                raise ValueError("n_components='reference' needs the reference segments passed to fit(reference=...)")
            self._fixed_k = len(reference)
        else:
            self._fixed_k = self.n_components
        lo, hi = self._check_params(n_frames)
        if not np.any(X.std(axis=0) > 0):
            raise ValueError("every variable of the motion is constant: there is nothing to segment")
        self.pca_ = PCA(svd_solver="full").fit(X)
        cumulative = np.minimum(np.cumsum(self.pca_.explained_variance_ratio_), 1.0)
        self.dim_candidates_ = self._candidates(cumulative, lo, hi)
        scores = self.pca_.transform(X)[:, : int(self.dim_candidates_.max())]
        t = np.arange(n_frames, dtype=np.float64)
        settings = dict(init=self.init, reg_covar=float(self.reg_covar), tol=self.tol, max_iter=self.max_iter,
                        n_init=self.n_init, random_state=self.random_state, k_search=self.k_search,
                        coarse_points=self.coarse_points, n_jobs=self.n_jobs)
        jobs = [(int(d), self._k_range(n_frames, int(d))) for d in self.dim_candidates_]
        results = Parallel(n_jobs=self.n_jobs)(
            delayed(_sweep_dims)(scores, t, d, k_range, settings) for d, k_range in jobs
        )
        self._collect(results, cumulative)
        self.psi_ = np.column_stack([t, scores[:, : self.n_dims_]])
        self._set_model(n_frames)

    def _collect(self, results, cumulative):
        rows, summary, best_fits = [], [], {}
        for rows_d, best_fit, n_tried, (_, k_top) in results:
            d = rows_d[0]["n_dims"]
            for r in rows_d:
                r["cumulative_ratio"] = float(cumulative[d - 1])
            rows.extend(rows_d)
            best_fits[d] = best_fit
            summary.append({
                "n_dims": d, "cumulative_ratio": float(cumulative[d - 1]), "k_max": k_top, "n_tried": n_tried,
                "best_K": best_fit.n_components if best_fit else 0,
                "best_bic": min(r["bic"] for r in rows_d),
                "at_k_max": bool(best_fit and best_fit.n_components == k_top),
            })
        sweep = pd.DataFrame(rows)
        sweep = sweep[["n_dims", "cumulative_ratio", "K", "bic", "log_likelihood", "n_params", "converged",
                       "n_iter", "error"]]
        self.sweep_summary_ = pd.DataFrame(summary)
        best_k = dict(zip(self.sweep_summary_["n_dims"], self.sweep_summary_["best_K"]))
        sweep["bic_optimal"] = sweep["K"] == sweep["n_dims"].map(best_k)
        self.sweep_ = sweep.reset_index(drop=True)
        self.n_fits_ = int(len(sweep))
        if not any(best_fits.values()):
            raise ValueError(
                "every EM fit failed (covariances not positive definite): increase reg_covar; first error: "
                + next(e for e in sweep["error"] if e)
            )
        # The paper's rule: most Gaussians; ties -> smallest D' (summary rows are in increasing D').
        top = self.sweep_summary_["best_K"].max()
        self.n_dims_ = int(self.sweep_summary_.loc[self.sweep_summary_["best_K"] == top, "n_dims"].iloc[0])
        self._best_fit = best_fits[self.n_dims_]
        self.cumulative_ratio_ = float(cumulative[self.n_dims_ - 1])

    def _set_model(self, n_frames):
        fit = self._best_fit
        order = np.argsort(fit.means[:, 0], kind="stable")  # Gaussian i = i-th in time
        self.n_components_ = int(fit.n_components)
        self.weights_ = fit.weights[order]
        self.means_ = fit.means[order]
        self.covariances_ = fit.covariances[order]
        self.gmm_ = TimeGMM(self.weights_, self.means_, self.covariances_)
        self.responsibilities_ = self.gmm_.time_responsibilities(np.arange(n_frames))
        self.boundaries_, self.segmentation_points_, self.basis_skills_ = self.gmm_.segmentation(n_frames)
        self.segment_details_ = self.basis_skills_
        self.n_never_dominant_ = int(self.n_components_ - self.basis_skills_["gaussian"].nunique())
        del self._best_fit

    def report_figures(self, out_dir, dpi: int = 120) -> list:
        """The paper's figures of this fit, written to ``out_dir``: BIC-optimal K against D'
        (Fig. 4/11), BIC against K at the selected D' (Fig. 5), and the GMM over time with
        h_i(t) and the segmentation points (Fig. 7/12)."""
        from pathlib import Path

        from pipeline.gmm.plots import plot_bic_curve, plot_bic_sweep, plot_gmm_time

        out = Path(out_dir)
        return [plot_bic_sweep(self, out / "bic_sweep.png", dpi=dpi), plot_bic_curve(self, out / "bic_curve.png", dpi=dpi),
                plot_gmm_time(self, out / "gmm_time.png", dpi=dpi)]

    # -- using the model ----------------------------------------------------------------------
    def gmr(self, t):
        """GMR (eq. 8-9) of the selected GMM: mean (len(t), D') and covariance (len(t), D', D')."""
        return self.gmm_.regress(t)

    def inverse_transform(self, psi):
        """Map Psi' scores (n, D') back to the original variables (n, D)."""
        psi = np.atleast_2d(np.asarray(psi, dtype=np.float64))
        return psi @ self.pca_.components_[: self.n_dims_] + self.pca_.mean_

    def inverse_transform_cov(self, cov):
        """Map covariances over Psi' (..., D', D') to the original variables (..., D, D)."""
        a = self.pca_.components_[: self.n_dims_]
        return np.einsum("id,...ij,je->...de", a, np.asarray(cov, dtype=np.float64), a)

    def reorganise(self, skill_sequence) -> Reorganisation:
        """Build the GMM of a new sequence of basis skills (rows of ``basis_skills_``); see
        :func:`pipeline.gmm.gmr.reorganise`."""
        gmm, timeline = reorganise(self.gmm_, self.basis_skills_, skill_sequence)
        return Reorganisation(gmm, timeline, self.pca_.components_[: self.n_dims_], self.pca_.mean_)
