"""The paper's segmenter: adaptive PCA + BIC + GMM over [t, Psi'], segmentation points where the
dominant time responsibility changes, basis skills, GMR and reorganisation (Lee, Suh, Calinon &
Johansson, "Learning Basis Skills by Autonomous Segmentation of Humanoid Motion Trajectories",
Humanoids 2012)."""

from __future__ import annotations

import logging
import math
import os
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, replace
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.gmm.bic import (STRATEGIES, bic, loglik_upper_bound, loglik_upper_bound_timed, max_components,
                              n_parameters, search_k)
from pipeline.gmm.em import INITS, CovarianceError, MixtureFit, PackedData, fit_peak_bytes
from pipeline.gmm.fit_store import DEFAULT_MAX_MB, FitStore, data_digest, fit_through
from pipeline.gmm.gmr import TimeGMM, reorganise
from pipeline.gmm.noise import NOISE_RULES, TIME_QUANTISATION_VARIANCE, noise_floor
from pipeline.progress import sweep_progress
from pipeline.segmenters._common import (MAX_COMPONENTS, MAX_ITERATIONS, MAX_MAGNITUDE, MAX_RESTARTS, check_n_jobs,
                                         check_seed, is_finite)
from pipeline.segmenters.base import Segmenter

#: Fewest frames a demonstration must have: PCA needs 2, a time variance needs 2, and the
#: smallest model (K=1, D'=1) has 5 parameters, so with fewer frames BIC has nothing to weigh.
MIN_FRAMES = 5

#: The largest size in MiB of the fit store and of the sweep's memory (1 TiB): a bound, not a guess.
MAX_MB = 2**20
#: A convergence tolerance above this many nats per frame stops EM after its first step.
MAX_TOL = 1e3


class SweepMemoryError(ValueError):
    """The BIC sweep would need more memory than it may use; raised before any fit."""


def parallel_workers(n_jobs, n_tasks: int) -> int:
    """How many of ``n_tasks`` joblib runs at once with ``n_jobs`` (-1 every core, -2 all but one)."""
    if n_jobs in (None, 0, 1) or n_tasks <= 1:
        return 1
    cores = os.cpu_count() or 1
    workers = n_jobs if n_jobs > 0 else max(1, cores + 1 + n_jobs)
    return max(1, min(int(workers), n_tasks))


def sweep_peak_bytes(n_frames: int, tops, workers: int = 1) -> int:
    """The estimated peak memory of a BIC sweep in bytes: per D' of ``tops`` (``(D', K max)``
    pairs) its EM input ``[t, Psi']`` and its largest fit (:func:`~pipeline.gmm.em.fit_peak_bytes`
    at K max over D'+1 variables), the ``workers`` largest at once, plus the PCA scores every D'
    is cut from. An upper estimate: the search may skip the top K (a BIC floor), never exceed it."""
    n = int(n_frames)
    per_dims = sorted((8 * n * (d + 1) + fit_peak_bytes(n, d + 1, k) for d, k in tops), reverse=True)
    scores = 8 * n * max((d for d, _ in tops), default=0)
    return scores + sum(per_dims[:max(1, int(workers))])


def available_memory() -> float:
    """Bytes this process may still allocate: ``MemAvailable`` of /proc/meminfo (else free
    physical pages, ``os.sysconf``), and no more than a cgroup v2 ``memory.max`` leaves."""
    available = math.inf
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                available = float(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    if math.isinf(available) and hasattr(os, "sysconf"):
        try:
            available = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError):
            pass
    try:
        cgroup = Path("/sys/fs/cgroup")
        limit = (cgroup / "memory.max").read_text().strip()
        if limit != "max":
            available = min(available, float(limit) - float((cgroup / "memory.current").read_text()))
    except (OSError, ValueError):
        pass
    return available


def _largest_k(fits, top: int) -> int:
    """The largest K in ``[1, top]`` with ``fits(K)`` (monotone: true up to some K), or 0."""
    lo, hi = 0, int(top)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid - 1)
    return lo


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


#: How the D' whose GMM is kept is chosen among the BIC-optimal GMMs of every D'.
SELECTION_RULES = ("most_gaussians", "lowest_bic")
#: PCA on the covariance matrix (variables as measured) or on the correlation matrix (standardised).
STANDARDIZE = ("covariance", "correlation")


def select_dims(summary: pd.DataFrame, rule: str) -> int:
    """The D' kept after the sweep, from the per-D' summary (``n_dims``, ``best_K``, ``best_bic``).

    ``most_gaussians`` (the paper's): the BIC-optimal GMM with the most Gaussians; ties go to
    the smallest D' (the most compressed representation that explains the motion with as many
    skills). ``lowest_bic``: the smallest BIC over every D' (ties: the smallest D'); BIC values
    of different D' score different data (more variables), so this compares unlike things, and
    is offered as the usual model-selection alternative, not as a better reading of the paper.
    Rows whose fits all failed (``best_K`` 0) never win.
    """
    if rule not in SELECTION_RULES:
        raise ValueError(f"selection must be one of {SELECTION_RULES}, got {rule!r}")
    ok = summary[summary["best_K"] > 0].sort_values("n_dims", kind="stable")
    if ok.empty:
        raise ValueError("no D' has a successful fit to select from")
    if rule == "most_gaussians":
        return int(ok.loc[ok["best_K"] == ok["best_K"].max(), "n_dims"].iloc[0])
    return int(ok.loc[ok["best_bic"] == ok["best_bic"].min(), "n_dims"].iloc[0])


def _sweep_code_version() -> str:
    """Hash of the code a per-D' sweep result depends on (EM, the fit store, BIC, K search, this module)."""
    from pathlib import Path

    from pipeline.cache import source_hash
    from pipeline.gmm import bic as bic_module, em as em_module, fit_store as store_module

    return source_hash([Path(__file__), Path(em_module.__file__), Path(bic_module.__file__),
                        Path(store_module.__file__)])


def _sweep_dims(scores, t, n_dims, k_range, settings, cache_dir=None, code_version="", fit_store=None):
    """BIC sweep over K for one D': ``((rows, best fit, fits tried, K range), fits read from the
    fit store, read whole from the sweep cache)``.

    With ``cache_dir``, the result is stored under a hash of the exact EM input ``[t, Psi']``,
    the K range, the EM settings (with this D''s noise floor) and the code, and re-used by any
    later fit with the same (data, settings) pair, whatever else of the segmenter differs (the
    selection rule across D', the D' range, the evaluation). Below it, with ``fit_store`` (a
    :class:`~pipeline.gmm.fit_store.FitStore`), each single (D', K) fit is read from or written
    to the store, so sweeps whose K range or search differ still share their identical fits.
    """
    psi = np.column_stack([t, scores[:, :n_dims]])
    cache = key = None
    if cache_dir is not None:
        import hashlib

        from pipeline.cache import StageCache, stable_hash

        cache = StageCache(cache_dir, "per_dims", "sweep cache")
        if not logging.getLogger().handlers:
            # a joblib worker of its own (loky): without this a rejected entry's warning reaches
            # stderr as its bare message (logging's last resort), with no WARNING to find it by
            logging.basicConfig(format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
        fit_settings = {k: v for k, v in settings.items() if k != "n_jobs"}
        key = stable_hash({"psi": hashlib.sha256(np.ascontiguousarray(psi).tobytes()).hexdigest(),
                           "shape": list(psi.shape), "k_range": list(k_range), "settings": fit_settings,
                           "code": code_version})
    data = PackedData(psi)
    em_settings = dict(init=settings["init"], reg_covar=np.asarray(settings["reg_covar"]), tol=settings["tol"],
                       max_iter=settings["max_iter"], n_init=settings["n_init"], random_state=settings["random_state"])
    if cache is not None:
        hit = cache.get(key, check=lambda value: check_sweep_result(value, data, n_dims, k_range, em_settings),
                        classes=(MixtureFit,))
        if hit is not None:
            return hit, 0, True
    digest = data_digest(psi) if fit_store is not None else None
    from_store = [0]
    n, d = psi.shape
    # Only the best fit so far is kept: a fit holds its N x K responsibilities, and a sweep tries
    # hundreds of K (gigabytes with k_search="exhaustive"). The table needs just these numbers.
    stats: dict[int, tuple[float, bool, int]] = {}
    errors: dict[int, str] = {}
    best: dict = {"key": None, "fit": None}

    def bic_of(k):
        try:
            # The BIC needs the log-likelihood only; the parameters of the one fit kept per D'
            # are asked for after the search.
            fit, stored = fit_through(fit_store, data, k, digest=digest, parameters=False, **em_settings)
        except CovarianceError as exc:
            errors[k] = str(exc)
            from_store[0] += bool(getattr(exc, "from_store", False))
            return math.inf
        from_store[0] += stored
        value = bic(fit.log_likelihood, k, d, n)
        stats[k] = (fit.log_likelihood, bool(fit.converged), fit.n_iter)
        if math.isfinite(value) and (best["key"] is None or (value, k) < best["key"]):
            # Equal BICs go to the smaller K. The responsibilities are not needed after the
            # sweep (eq. 7 uses the time marginals) and would make the kept fits N x K each.
            best.update(key=(value, k), fit=replace(fit, responsibilities=None))
        return value

    # Both bounds hold; the timed one uses that t has one sample per frame (spacing = t[1] - t[0]).
    spacing = float(t[1] - t[0]) if len(t) > 1 else 1.0
    bound = min(loglik_upper_bound(n, d, np.asarray(settings["reg_covar"])),
                loglik_upper_bound_timed(n, settings["reg_covar"], spacing))
    floor = None if math.isinf(bound) else (lambda k: -2.0 * bound + n_parameters(k, d) * math.log(n))
    with _single_threaded_blas(settings["n_jobs"]):
        tried = search_k(bic_of, k_range[0], k_range[1], strategy=settings["k_search"],
                         coarse_points=settings["coarse_points"], penalty_floor=floor)
        if fit_store is not None and best["fit"] is not None:
            k_best = best["key"][1]
            if best["fit"].means is None:  # scores only in the store: fit it again (same numbers), keep it whole
                full, stored = fit_store.fit(data, k_best, digest=digest, parameters=True, **em_settings)
                best["fit"] = replace(full, responsibilities=None)
                from_store[0] -= not stored  # computed after all
            elif (best_key := fit_store.key(data, k_best, digest=digest, **em_settings)) is not None:
                fit_store.put(best_key, best["fit"])  # fitted here: keep its parameters for the next sweep
    rows = []
    for k in sorted(tried):
        loglik, converged, n_iter = stats.get(k, (math.nan, False, 0))
        rows.append({
            "n_dims": n_dims, "K": k, "bic": tried[k], "log_likelihood": loglik,
            "n_params": n_parameters(k, d), "converged": converged, "n_iter": n_iter, "error": errors.get(k, ""),
        })
    result = (rows, best["fit"], len(tried), tuple(k_range))
    if cache is not None:
        cache.put(key, result, classes=(MixtureFit,))  # a failed write is a warning: the re-use is lost, not the fit
    return result, from_store[0], False


#: The columns of a row of one D''s sweep table, with their types.
SWEEP_ROW = {"n_dims": int, "K": int, "bic": float, "log_likelihood": float, "n_params": int, "converged": bool,
             "n_iter": int, "error": str}


def check_sweep_result(value, data: PackedData, n_dims: int, k_range, em_settings: dict) -> None:
    """Raise ``ValueError`` saying why ``value`` (a decoded per-D' sweep cache entry) is not
    this D''s sweep of ``data``: the row schema, every K inside ``k_range`` once, each BIC that of
    its row's log-likelihood, each fitted row's numbers in range (as the fit store checks them),
    and the kept fit a whole fit of the best K, its log-likelihood recomputed on ``data``."""
    from pipeline.gmm.fit_store import FitExpectation, check_scores, check_fit

    if not (isinstance(value, tuple) and len(value) == 4 and isinstance(value[0], list)):
        raise ValueError("not a sweep result (rows, best fit, fits tried, K range)")
    rows, best_fit, n_tried, k_top = value
    if k_top != tuple(k_range) or n_tried != len(rows) or not rows:
        raise ValueError(f"a sweep of K range {k_top} with {n_tried} fits and {len(rows)} rows, not of {tuple(k_range)}")
    n, d = data.n_samples, data.n_features
    ks = []
    for row in rows:
        if not isinstance(row, dict) or set(row) != set(SWEEP_ROW) or not all(
                isinstance(row[c], t) and (t is bool or not isinstance(row[c], bool)) for c, t in SWEEP_ROW.items()):
            raise ValueError(f"a row that is not {list(SWEEP_ROW)} of types {[t.__name__ for t in SWEEP_ROW.values()]}")
        k = row["K"]
        if row["n_dims"] != n_dims or not k_range[0] <= k <= k_range[1] or row["n_params"] != n_parameters(k, d):
            raise ValueError(f"a row of D'={row['n_dims']}, K={k} outside this sweep")
        if row["error"]:
            if row["bic"] != math.inf or not math.isnan(row["log_likelihood"]) or row["n_iter"] or row["converged"]:
                raise ValueError(f"K={k} failed but has a BIC or scores (a failed fit's are inf, NaN, 0 and False)")
        else:
            check_scores(row["log_likelihood"], row["n_iter"], row["converged"], FitExpectation.of(data, k, **em_settings))
            if not math.isclose(row["bic"], bic(row["log_likelihood"], k, d, n), rel_tol=1e-12):
                raise ValueError(f"the BIC of K={k} is not that of its log-likelihood")
        ks.append(k)
    if len(set(ks)) != len(ks):
        raise ValueError("a K tried twice")
    if (best_fit is None) != all(r["error"] for r in rows):
        raise ValueError("no kept fit though a K was fitted" if best_fit is None else "a kept fit though every K failed")
    if best_fit is not None:
        if not isinstance(best_fit, MixtureFit) or best_fit.responsibilities is not None:
            raise ValueError("the kept fit is not a fit without responsibilities")
        k_best = min((r["bic"], r["K"]) for r in rows)[1]
        check_fit(best_fit, FitExpectation.of(data, k_best, **em_settings))
        if best_fit.log_likelihood != next(r["log_likelihood"] for r in rows if r["K"] == k_best):
            raise ValueError(f"the kept fit is not that of the best K={k_best}")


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

    Time is the frame index ``t = 0 .. N-1`` times ``time_scale``; Psi' are the PCA scores in
    the units of the input (mm for TUM Kitchen), or in standard deviations with
    ``standardize="correlation"``. Crossing times and basis skills are in frames whatever the
    scale. Every choice the paper leaves open is a parameter below; each default is chosen by a
    principle that uses neither the labels nor the paper's numbers (the README lists them).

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
        EM initialisation: equal time bins (pbdlib, the toolbox of the method's authors;
        deterministic) or k-means (see :mod:`pipeline.gmm.em`).
    standardize : {"covariance", "correlation"}
        PCA of the variables as measured (covariance PCA; right when every variable has the same
        unit, as TUM Kitchen's mm) or of the variables divided by their standard deviations
        (correlation PCA). The noise floors below are computed in the space PCA sees.
    reg_covar : float or {"ppca", "resolution", "ppca_or_resolution"}
        The noise floor added to the covariance diagonal of the spatial variables Psi', in the
        data's units squared: a number, or estimated from the motion at each D' (see
        :mod:`pipeline.gmm.noise`; default: the larger of probabilistic PCA's noise variance and
        the second-difference resolution).
    time_reg_covar : float or None
        The time coordinate's regulariser, in frames^2 (converted with ``time_scale``). Default
        1/12, the variance of rounding an instant to its frame. ``None``: the spatial number
        (one regulariser for every variable, whatever their units).
    time_scale : float
        Units of the time coordinate per frame (1: frames; ``1/fps``: seconds). A full-covariance
        GMM is equivariant to scaling one variable, and the time regulariser is scaled with it,
        so with ``init="time"`` this changes nothing but rounding; k-means, which weighs
        distances, does see it.
    tol, max_iter, n_init, random_state
        EM stopping (change of the mean log-likelihood per frame, in nats; iteration budget),
        restarts and k-means seed, as in scikit-learn's GaussianMixture.
    selection : {"most_gaussians", "lowest_bic"}
        Which D' is kept among the BIC-optimal GMMs of every D' (:func:`select_dims`; the
        paper's is ``most_gaussians``). Within one D', equal BICs go to the smaller K. It is
        applied after the sweep: with ``sweep_cache`` set, changing it refits nothing.
    sweep_cache : path or None
        Folder where each D''s sweep is stored, keyed by its exact EM input and settings, so an
        identical (data, settings) pair is never fitted twice (across selection rules, D'
        ranges and runs). ``None``: no store.
    fit_store : path or None
        Folder of single (D', K) EM fits (:mod:`pipeline.gmm.fit_store`), keyed by the EM input,
        K, every EM setting and the EM code: sweeps that differ in their K range or search, or
        in anything above the fit, share every identical fit, across processes and hosts
        (a shared folder). ``None``: no store.
    fit_store_max_mb : float
        Size bound of ``fit_store`` in MiB; the least recently used fits are deleted after
        each fit of this segmenter to keep it.
    n_jobs : int
        D' candidates fitted in parallel (joblib); results do not depend on it (declared in
        ``result_invariant_params``, so the stage cache shares fits across values). Default 1,
        as scikit-learn: one process unless asked; the harness's conf/segmenter/pca_bic_gmm.yaml
        asks for 2 (both cores of the reference machine). At most 4 per core of the machine.
    max_memory_mb : float, optional
        The memory the sweep may use, in MiB; ``None``: what the machine has available
        (:func:`available_memory`). Before any fit, the sweep's peak is estimated
        (:func:`sweep_peak_bytes`: every D' run at once up to its top K); a sweep that would
        need more is refused with :class:`SweepMemoryError`, which says what would fit.

    Boundaries: ``boundaries_`` are frame indices where a new basis skill begins. Between
    frames ``f - 1`` and ``f`` where the dominant Gaussian changes, the real crossing time ``c``
    of the two h_i curves lies in ``[f - 1, f]`` (``segmentation_points_``); the boundary is ``f``,
    i.e. ``ceil(c)``: the first frame where the new Gaussian dominates.

    Attributes
    ----------
    pca_ : sklearn.decomposition.PCA
        Fitted on ``X / scale_``.
    scale_ : ndarray (D,)
        What each variable was divided by before PCA (1 for covariance PCA, its standard
        deviation for correlation PCA).
    dim_candidates_ : ndarray of int
    sweep_ : pandas.DataFrame
        One row per (D', K) tried: ``n_dims``, ``cumulative_ratio``, ``K``, ``bic``,
        ``log_likelihood``, ``n_params``, ``converged``, ``n_iter``, ``error``, and
        ``bic_optimal`` (True on the BIC-optimal K of each D').
    sweep_summary_ : pandas.DataFrame
        One row per D': ``n_dims``, ``cumulative_ratio``, ``k_max`` (the K range's top),
        ``n_tried``, ``best_K``, ``best_bic``, ``at_k_max`` (the optimum is the top of the range:
        the cap, not BIC, decided K there), ``reg_covar`` (the noise floor used at that D'),
        ``n_unconverged`` (fits that ran out of ``max_iter``).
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
        (D', K) pairs of the sweep (rows of ``sweep_``).
    n_fits_from_store_ : int
        Of these, fits read from ``fit_store`` instead of computed.
    n_fits_from_sweep_cache_ : int
        Of these, fits of D' whose whole sweep was read from ``sweep_cache``.
    n_fits_computed_ : int
        Fits computed by EM in this call (the rest were read).
    """

    name = "pca_bic_gmm"
    #: The D' are fitted in parallel; each fit is the same whichever worker runs it. The fit
    #: store and its bound say where fits are kept, not what they are (a stored fit is the fit).
    result_invariant_params = ("n_jobs", "fit_store", "fit_store_max_mb", "max_memory_mb")
    #: Parameters that name folders the segmenter writes (validation checks that each can be one).
    folder_params = ("sweep_cache", "fit_store")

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
        standardize="covariance",
        reg_covar="ppca_or_resolution",
        time_reg_covar=TIME_QUANTISATION_VARIANCE,
        time_scale=1.0,
        tol=1e-3,
        max_iter=100,
        n_init=1,
        random_state=0,
        selection="most_gaussians",
        sweep_cache=None,
        fit_store=None,
        fit_store_max_mb=DEFAULT_MAX_MB,
        n_jobs=1,
        max_memory_mb=None,
    ):
        self.ratio_range = ratio_range
        self.n_dims = n_dims
        self.n_components = n_components
        self.k_min = k_min
        self.k_max = k_max
        self.k_search = k_search
        self.coarse_points = coarse_points
        self.init = init
        self.standardize = standardize
        self.reg_covar = reg_covar
        self.time_reg_covar = time_reg_covar
        self.time_scale = time_scale
        self.tol = tol
        self.max_iter = max_iter
        self.n_init = n_init
        self.random_state = random_state
        self.selection = selection
        self.sweep_cache = sweep_cache
        self.fit_store = fit_store
        self.fit_store_max_mb = fit_store_max_mb
        self.n_jobs = n_jobs
        self.max_memory_mb = max_memory_mb

    # -- fitting ------------------------------------------------------------------------------
    def check_params(self) -> None:
        """Every parameter's type and range, before any data (each message starts with its name)."""
        def is_int(v, top=MAX_COMPONENTS):  # every count is bounded: a huge one is a bad setting, not an overflow
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 1 <= v <= top

        def is_number(v, top=MAX_MAGNITUDE):
            return is_finite(v) and abs(v) <= top

        if self.k_search not in STRATEGIES:
            raise ValueError(f"k_search must be one of {STRATEGIES}, got {self.k_search!r}")
        if self.init not in INITS:
            raise ValueError(f"init must be one of {INITS}, got {self.init!r}")
        # Sequences may come as lists, tuples, numpy arrays, ranges or OmegaConf ListConfigs.
        rr = list(self.ratio_range) if isinstance(self.ratio_range, Iterable) and not isinstance(
            self.ratio_range, str) else self.ratio_range
        if not (isinstance(rr, list) and len(rr) == 2 and all(is_number(v) for v in rr)
                and 0.0 <= rr[0] <= rr[1] <= 1.0):
            raise ValueError(f"ratio_range must be [low, high] with 0 <= low <= high <= 1, got {self.ratio_range!r}")
        dims = self.n_dims
        if dims is not None and not (isinstance(dims, str) and dims == "all"):
            values = list(dims) if isinstance(dims, Iterable) and not isinstance(dims, str) else [dims]
            if not values or not all(is_int(v) for v in values):
                raise ValueError(f"n_dims must be an integer in [1, {MAX_COMPONENTS}], a list of them, \"all\" or null, "
                                 f"got {dims!r}")
        if self.n_components is not None and self.n_components != "reference" and not (
                is_int(self.n_components)):
            raise ValueError(f"n_components (a fixed K) must be an integer in [1, {MAX_COMPONENTS}], \"reference\" or null, "
                             f"got {self.n_components!r}")
        if not is_int(self.k_min):
            raise ValueError(f"k_min must be an integer in [1, {MAX_COMPONENTS}], got {self.k_min!r}")
        if self.k_max is not None:
            if not is_int(self.k_max):
                raise ValueError(f"k_max must be an integer in [1, {MAX_COMPONENTS}] or null (the frames' cap), "
                                 f"got {self.k_max!r}")
            if self.k_max < self.k_min:
                raise ValueError(f"k_max ({self.k_max}) must be at least k_min ({self.k_min})")
        if not is_int(self.coarse_points):
            raise ValueError(f"coarse_points must be an integer in [1, {MAX_COMPONENTS}], got {self.coarse_points!r}")
        if isinstance(self.reg_covar, str):
            if self.reg_covar not in NOISE_RULES:
                raise ValueError(f"reg_covar must be a number >= 0 or one of {NOISE_RULES}, got {self.reg_covar!r}")
        elif not (is_number(self.reg_covar) and self.reg_covar >= 0):
            raise ValueError(f"reg_covar must be a number in [0, {MAX_MAGNITUDE:g}] or one of {NOISE_RULES}, "
                             f"got {self.reg_covar!r}")
        if self.time_reg_covar is not None and not (is_number(self.time_reg_covar) and self.time_reg_covar >= 0):
            raise ValueError(f"time_reg_covar must be a number in [0, {MAX_MAGNITUDE:g}] (frames^2) or null, "
                             f"got {self.time_reg_covar!r}")
        if not (is_number(self.time_scale) and self.time_scale > 0):
            raise ValueError(f"time_scale must be a number in (0, {MAX_MAGNITUDE:g}] (time units per frame), "
                             f"got {self.time_scale!r}")
        if self.standardize not in STANDARDIZE:
            raise ValueError(f"standardize must be one of {STANDARDIZE}, got {self.standardize!r}")
        if self.selection not in SELECTION_RULES:
            raise ValueError(f"selection must be one of {SELECTION_RULES}, got {self.selection!r}")
        if not (is_number(self.tol, MAX_TOL) and self.tol > 0):
            raise ValueError(f"tol must be a finite number in (0, {MAX_TOL:g}] (nats per frame), got {self.tol!r}")
        if not is_int(self.max_iter, MAX_ITERATIONS):
            raise ValueError(f"max_iter must be an integer in [1, {MAX_ITERATIONS}] (EM iterations), got {self.max_iter!r}")
        if not is_int(self.n_init, MAX_RESTARTS):
            raise ValueError(f"n_init must be an integer in [1, {MAX_RESTARTS}] (EM restarts, each a whole fit), "
                             f"got {self.n_init!r}")
        check_seed(None, "random_state", self.random_state, optional=True)  # messages start with the name
        check_n_jobs(None, "n_jobs", self.n_jobs)
        for name in ("sweep_cache", "fit_store"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), (str, PathLike)):
                raise ValueError(f"{name} must be the path of a folder, or null (keep nothing), "
                                 f"got {getattr(self, name)!r}")
        for name, what in (("fit_store_max_mb", "a number in (0, 1048576] (MiB: at most 1 TiB)"),
                           ("max_memory_mb", "a number in (0, 1048576] (MiB: at most 1 TiB), or null (the "
                            "memory available)")):
            value = getattr(self, name)
            if value is None and name == "max_memory_mb":
                continue
            if not (is_number(value) and 0 < value <= MAX_MB):
                raise ValueError(f"{name} must be {what}, got {value!r}")

    def _check_params(self, n_frames):
        self.check_params()
        lo, hi = (float(v) for v in self.ratio_range)
        if n_frames < MIN_FRAMES:
            raise ValueError(
                f"the motion has {n_frames} frames; the PCA+BIC+GMM segmenter needs at least {MIN_FRAMES}"
            )
        if self.n_components is not None and self.n_components != "reference" and not 1 <= int(self.n_components) <= n_frames:
            raise ValueError(f"n_components={self.n_components} must lie in [1, {n_frames}] (the frames)")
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

    def _check_memory(self, n_frames: int, jobs) -> None:
        """Refuse, before any fit, a sweep whose estimated peak exceeds the memory it may use."""
        tops = [(d, k_range[1]) for d, k_range, _ in jobs]
        workers = parallel_workers(self.n_jobs, len(jobs))
        need = sweep_peak_bytes(n_frames, tops, workers)
        if self.max_memory_mb is not None:
            limit, source = float(self.max_memory_mb) * 2**20, "segmenter.max_memory_mb allows"
        else:
            limit, source = available_memory(), "this machine has available"
        if need <= limit:
            return
        top = max(k for _, k in tops)
        k_fit = _largest_k(lambda k: sweep_peak_bytes(n_frames, [(d, min(k, kd)) for d, kd in tops], workers)
                           <= limit, top)
        gib = 2.0**30
        advice = (f"set segmenter.k_max={k_fit} (or lower) to fit" if k_fit
                  else "not even K=1 fits: use fewer frames (dataset.stride)")
        raise SweepMemoryError(
            f"PcaBicGmmSegmenter: the BIC sweep over {n_frames} frames would need about {need / gib:.1f} GiB at "
            f"its peak (D'={', '.join(str(d) for d, _ in tops)} up to K={top}, {workers} at once: each EM "
            f"iteration holds N x K x (D'+1) numbers), more than the {limit / gib:.1f} GiB {source}. "
            f"Nothing was fitted; {advice}, or use{' fewer D at once (segmenter.n_jobs=1),' if workers > 1 else ''} "
            "fewer frames (dataset.stride=2), or set segmenter.max_memory_mb to the MiB the sweep may use")

    def sweep_inputs(self, X, *, reference=None):
        """What the BIC sweep fits, without fitting it: sets ``pca_``, ``scale_`` and
        ``dim_candidates_`` and returns ``(t, scores, cumulative, jobs)``: the time column (in time
        units), the PCA scores, the cumulative explained-variance ratios, and per D'
        ``(D', (k_min, k_max), EM settings)`` whose ``reg_covar`` is
        the floor of every variable of ``[t, Psi'[:, :D']]`` (so a benchmark can fit exactly the
        segmenter's mixtures with another library)."""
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
        if self.standardize == "correlation":
            std = X.std(axis=0)
            # A constant variable stays constant (0), rather than dividing by 0.
            self.scale_ = np.where(std > 0, std, 1.0)
        else:
            self.scale_ = np.ones(X.shape[1])
        X_in = X / self.scale_
        self.pca_ = PCA(svd_solver="full").fit(X_in)
        cumulative = np.minimum(np.cumsum(self.pca_.explained_variance_ratio_), 1.0)
        self.dim_candidates_ = self._candidates(cumulative, lo, hi)
        scores = self.pca_.transform(X_in)[:, : int(self.dim_candidates_.max())]
        frames = np.arange(n_frames, dtype=np.float64)
        scale = float(self.time_scale)
        base = dict(init=self.init, tol=self.tol, max_iter=self.max_iter, n_init=self.n_init,
                    random_state=self.random_state, k_search=self.k_search, coarse_points=self.coarse_points,
                    n_jobs=self.n_jobs)
        jobs = []
        for d in (int(v) for v in self.dim_candidates_):
            spatial = noise_floor(self.reg_covar, self.pca_.explained_variance_, X_in, d)
            time_reg = spatial if self.time_reg_covar is None else float(self.time_reg_covar) * scale**2
            jobs.append((d, self._k_range(n_frames, d), {**base, "reg_covar": [time_reg] + [spatial] * d}))
        self._check_memory(n_frames, jobs)
        return frames * scale, scores, cumulative, jobs

    def _fit(self, X, fps, *, reference=None):
        from joblib import Parallel, delayed

        n_frames = X.shape[0]
        t, scores, cumulative, jobs = self.sweep_inputs(X, reference=reference)
        frames = np.arange(n_frames, dtype=np.float64)
        cache_dir = None if self.sweep_cache in (None, "") else str(self.sweep_cache)
        code = _sweep_code_version() if cache_dir else ""
        store = None if self.fit_store in (None, "") else FitStore(self.fit_store, self.fit_store_max_mb)
        tasks = Parallel(n_jobs=self.n_jobs, return_as="generator")(
            delayed(_sweep_dims)(scores, t, d, k_range, settings, cache_dir, code, store)
            for d, k_range, settings in jobs
        )
        with sweep_progress(len(jobs), "BIC sweep: D'") as bar:
            results = []
            for task in tasks:  # in D' order, each as soon as it is done
                results.append(task)
                bar.update(1)
        if store is not None:
            store.trim()
        self._collect(results, cumulative, [settings["reg_covar"][1] for _, _, settings in jobs])
        self.psi_ = np.column_stack([frames, scores[:, : self.n_dims_]])
        self._set_model(n_frames)

    def _collect(self, results, cumulative, floors):
        rows, summary, best_fits = [], [], {}
        self.n_fits_from_store_ = self.n_fits_from_sweep_cache_ = 0
        for ((rows_d, best_fit, n_tried, (_, k_top)), n_stored, from_cache), floor in zip(results, floors):
            d = rows_d[0]["n_dims"]
            self.n_fits_from_store_ += int(n_stored)
            self.n_fits_from_sweep_cache_ += len(rows_d) if from_cache else 0
            for r in rows_d:
                r["cumulative_ratio"] = float(cumulative[d - 1])
            rows.extend(rows_d)
            best_fits[d] = best_fit
            summary.append({
                "n_dims": d, "cumulative_ratio": float(cumulative[d - 1]), "k_max": k_top, "n_tried": n_tried,
                "best_K": best_fit.n_components if best_fit else 0,
                "best_bic": min(r["bic"] for r in rows_d),
                "at_k_max": bool(best_fit and best_fit.n_components == k_top),
                "reg_covar": float(floor),
                "n_unconverged": int(sum(1 for r in rows_d if not r["converged"] and not r["error"])),
            })
        sweep = pd.DataFrame(rows)
        sweep = sweep[["n_dims", "cumulative_ratio", "K", "bic", "log_likelihood", "n_params", "converged",
                       "n_iter", "error"]]
        self.sweep_summary_ = pd.DataFrame(summary)
        best_k = dict(zip(self.sweep_summary_["n_dims"], self.sweep_summary_["best_K"]))
        sweep["bic_optimal"] = sweep["K"] == sweep["n_dims"].map(best_k)
        self.sweep_ = sweep.reset_index(drop=True)
        self.n_fits_ = int(len(sweep))
        self.n_fits_computed_ = self.n_fits_ - self.n_fits_from_store_ - self.n_fits_from_sweep_cache_
        if not any(best_fits.values()):
            raise ValueError(
                "every EM fit failed (covariances not positive definite): increase reg_covar; first error: "
                + next(e for e in sweep["error"] if e)
            )
        self.n_dims_ = select_dims(self.sweep_summary_, self.selection)
        self._best_fit = self._fit_in_frames(best_fits[self.n_dims_])
        self.cumulative_ratio_ = float(cumulative[self.n_dims_ - 1])

    def _fit_in_frames(self, fit):
        """The fit with its time coordinate back in frames (undo ``time_scale``): exact, as a
        Gaussian's parameters transform linearly with a scaled variable."""
        scale = float(self.time_scale)
        if scale == 1.0:
            return fit
        means, cov = fit.means.copy(), fit.covariances.copy()
        means[:, 0] /= scale
        cov[:, 0, :] /= scale
        cov[:, :, 0] /= scale
        return replace(fit, means=means, covariances=cov)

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

    def check_fitted_state(self, fitted: dict, n_frames: int) -> None:
        """A stored fit is one a fit could have made: the mixture over time rebuilt from its
        ``weights_``, ``means_`` and ``covariances_`` (their shapes agreeing with ``n_components_``,
        the weights a distribution, every covariance positive definite) is its ``gmm_`` and gives
        its ``responsibilities_`` over the ``n_frames`` frames and its ``boundaries_``; ``psi_``
        holds one row per frame. Raises ``ValueError`` (the stage cache then refits)."""
        try:
            w, mu, cov = (np.asarray(fitted[k], dtype=np.float64) for k in ("weights_", "means_", "covariances_"))
            resp, bounds, k = np.asarray(fitted["responsibilities_"]), np.asarray(fitted["boundaries_"]), \
                fitted["n_components_"]
        except KeyError as exc:
            raise ValueError(f"the stored fit lacks {exc}") from None
        if w.shape != (k,) or np.any(w < 0) or not math.isclose(float(w.sum()), 1.0, abs_tol=1e-6):
            raise ValueError(f"weights_ of shape {w.shape} is not a distribution over n_components_={k} Gaussians")
        gmm = TimeGMM(w, mu, cov)  # shapes, positive time variances
        np.linalg.cholesky(cov)    # LinAlgError, a ValueError: a covariance that is not positive definite
        stored = fitted.get("gmm_")
        if stored is not None and not all(np.array_equal(np.asarray(getattr(stored, a, None)), np.asarray(getattr(gmm, a)))
                                          for a in ("weights", "means", "covariances")):
            raise ValueError("gmm_ is not the mixture of weights_, means_ and covariances_")
        if resp.shape != (n_frames, k) or not np.allclose(gmm.time_responsibilities(np.arange(n_frames)), resp,
                                                          rtol=0, atol=1e-9):
            raise ValueError(f"responsibilities_ (shape {resp.shape}) are not those of the stored mixture over the "
                             f"episode's {n_frames} frames")
        if not np.array_equal(np.asarray(gmm.segmentation(n_frames)[0]), bounds):
            raise ValueError("the stored mixture does not give the stored boundaries")
        psi = fitted.get("psi_")
        if psi is not None and (np.ndim(psi) != 2 or np.shape(psi)[0] != n_frames):
            raise ValueError(f"psi_ of shape {np.shape(psi)} does not hold one row per frame ({n_frames})")

    def run_summary(self) -> dict:
        """The base summary (segments, D', cumulative ratio, K, Gaussians never dominant) and the
        K cap: where BIC still fell at the largest K the frames allow, the K search cap, not BIC,
        chose K. ``n_dims_at_k_cap`` of ``n_dims_tried`` D', and ``selected_at_k_cap``. And the
        fit counts: ``n_fits``, ``n_fits_from_store``, ``n_fits_from_sweep_cache``, ``n_fits_computed``."""
        out = super().run_summary()
        summary = getattr(self, "sweep_summary_", None)
        if summary is not None and "at_k_max" in summary:
            out["n_dims_at_k_cap"] = int(summary["at_k_max"].sum())
            out["n_dims_tried"] = int(len(summary))
            sel = summary.loc[summary["n_dims"] == getattr(self, "n_dims_", None), "at_k_max"]
            out["selected_at_k_cap"] = bool(sel.iloc[0]) if len(sel) else None
        # Where the sweep's fits came from (the fit store, the per-D' sweep cache, or EM).
        for name in ("n_fits", "n_fits_from_store", "n_fits_from_sweep_cache", "n_fits_computed"):
            value = getattr(self, name + "_", None)
            if value is not None:
                out[name] = int(value)
        return out

    def report_notes(self) -> list[str]:
        """A sentence when the K cap, not BIC, set K at some D' (say so wherever the numbers are shown)."""
        s = self.run_summary()
        if not s.get("n_dims_at_k_cap"):
            return []
        chosen = "; the selected D' is one of them" if s.get("selected_at_k_cap") else ""
        return [f"BIC was still falling at the largest K the frames allow (floor(N/(D'+2))) for "
                f"{s['n_dims_at_k_cap']} of the {s['n_dims_tried']} D' tried{chosen}: there the "
                "K search cap, not BIC, set K."]

    # -- using the model ----------------------------------------------------------------------
    def gmr(self, t):
        """GMR (eq. 8-9) of the selected GMM: mean (len(t), D') and covariance (len(t), D', D')."""
        return self.gmm_.regress(t)

    def inverse_transform(self, psi):
        """Map Psi' scores (n, D') back to the original variables (n, D)."""
        psi = np.atleast_2d(np.asarray(psi, dtype=np.float64))
        return (psi @ self.pca_.components_[: self.n_dims_] + self.pca_.mean_) * self.scale_

    def inverse_transform_cov(self, cov):
        """Map covariances over Psi' (..., D', D') to the original variables (..., D, D)."""
        a = self.pca_.components_[: self.n_dims_] * self.scale_
        return np.einsum("id,...ij,je->...de", a, np.asarray(cov, dtype=np.float64), a)

    def reorganise(self, skill_sequence) -> Reorganisation:
        """Build the GMM of a new sequence of basis skills (rows of ``basis_skills_``); see
        :func:`pipeline.gmm.gmr.reorganise`."""
        gmm, timeline = reorganise(self.gmm_, self.basis_skills_, skill_sequence)
        return Reorganisation(gmm, timeline, self.pca_.components_[: self.n_dims_] * self.scale_,
                              self.pca_.mean_ * self.scale_)
