"""Gaussian hidden Markov model segmentation: states chosen by BIC, boundaries at state changes.

Sources
-------
- L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
  recognition", Proc. IEEE 77(2):257-286, 1989 (Gaussian HMM, Baum-Welch, Viterbi).
- G. Schwarz, "Estimating the dimension of a model", Annals of Statistics 6(2):461-464, 1978 (BIC).
- hmmlearn (https://hmmlearn.readthedocs.io), ``hmmlearn.hmm.GaussianHMM``.

What is implemented, exactly
----------------------------
1. Features: every column standardised (``standardize=True``), then projected on principal
   components: ``pca_components`` an int (that many) or a float in (0, 1) (the fewest components
   reaching that explained-variance ratio), or ``None`` (no PCA). Default 0.9: a full-covariance
   HMM on TUM Kitchen's 84 coordinates has 84 + 84*85/2 = 3654 parameters per state for 1241
   frames, an ill-posed fit; 0.9 keeps a handful of components (5 on TUM 0-0), the same
   lower end of the range of variance ratios the paper's method sweeps (its ``ratio_range``
   starts at 0.9).
2. For every number of states K in ``n_states`` (a list, or ``[min, max]`` with
   ``n_states_range=True``), a ``GaussianHMM(K, covariance_type, n_iter, tol, random_state)`` is
   fitted by Baum-Welch (hmmlearn's default initialisation: k-means means, uniform start and
   transition probabilities), and scored by ``model.bic(Z)`` = -2 log L + n_p log N. hmmlearn
   counts n_p = (K-1) start + K(K-1) transition + K d means + K d(d+1)/2 (``full``) or K d
   (``diag``) covariance parameters: every free parameter of the model, as BIC needs. The
   K with the lowest BIC is kept (ties: the smaller K). A K whose fit fails (e.g. a degenerate
   covariance) is recorded with an infinite BIC and skipped; if every K fails, fit raises.
3. Segmentation: the Viterbi state sequence of the chosen model; a boundary wherever the state
   changes from one frame to the next.
4. ``min_duration`` (frames, optional): a state run shorter than this is relabelled, shortest
   first, with the state of one of its neighbours: at either end of the episode the only
   neighbour, otherwise the neighbour state under which the run's frames have the higher total
   emission log-likelihood (ties: the left one). Runs are merged until none is shorter (or one
   run is left). ``min_duration=1`` keeps the raw Viterbi path.

Runtime: one Baum-Welch fit per candidate K, each costing O(n_iter N K^2) plus the emission
densities, so the cost grows with K and with the number of EM iterations; the whole range 2..40
(39 fits) is several times the default candidate list, a sparser grid over 2..30 (12 fits).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable

import numpy as np
import pandas as pd

from pipeline.segmenters._common import (
    change_points,
    check_bool,
    check_choice,
    MAX_COMPONENTS,
    MAX_FRAMES,
    MAX_ITERATIONS,
    check_int,
    check_positive,
    check_pca_components,
    check_seed,
    merge_short_runs,
    preprocess,
    runs,
)
from pipeline.segmenters.base import RENAMED, Segmenter


class GaussianHmmSegmenter(Segmenter):
    """Gaussian HMM with the number of states chosen by BIC; boundaries at Viterbi state changes.

    Parameters
    ----------
    n_states : list of int
        Candidate numbers of states: every value listed, or the inclusive range
        ``[n_states[0], n_states[1]]`` when ``n_states_range`` is true.
    n_states_range : bool
        Read ``n_states`` as ``[min, max]``.
    covariance_type : {"full", "diag"}
        Per-state covariance of the Gaussian emissions.
    pca_components : None, int or float
        PCA after standardising (see the module docstring for the default).
    n_components : RENAMED
        The old name of ``pca_components`` (in hmmlearn, ``n_components`` is the number of
        states; in the paper's segmenter it is K): a value given here is used as
        ``pca_components``, with a FutureWarning.
    standardize : bool
        Standardise every column before the PCA.
    n_iter : int
        Maximum Baum-Welch iterations per fit.
    tol : float
        Baum-Welch convergence threshold on the log-likelihood gain.
    min_duration : int
        Shortest state run kept, in frames (1: the raw Viterbi path).
    random_state : int
        Seed of hmmlearn's k-means initialisation; same seed, same result.

    Attributes
    ----------
    boundaries_ : ndarray of int
    n_components_ : int
        The number of states chosen by BIC.
    bic_ : pandas.DataFrame
        One row per candidate K: ``n_states``, ``bic``, ``log_likelihood``, ``n_params``,
        ``converged``, ``error``.
    states_ : ndarray of int, shape (n_frames,)
        The state of every frame after the ``min_duration`` merge.
    model_ : hmmlearn.hmm.GaussianHMM
        The chosen model.
    n_dims_ : int
        Columns after preprocessing.
    cumulative_ratio_ : float or None
        Explained-variance ratio kept by the PCA.
    segment_details_ : pandas.DataFrame
        One row per segment: its ``state``.
    """

    name = "hmm"
    renamed_params = {"n_components": "pca_components"}

    def __init__(
        self,
        n_states=(2, 4, 6, 8, 10, 12, 15, 18, 21, 24, 27, 30),
        n_states_range: bool = False,
        covariance_type: str = "full",
        pca_components=0.9,
        standardize: bool = True,
        n_iter: int = 100,
        tol: float = 1e-2,
        min_duration: int = 3,
        random_state: int = 0,
        n_components=RENAMED,
    ):
        self.n_states = n_states
        self.n_states_range = n_states_range
        self.covariance_type = covariance_type
        self.pca_components = pca_components
        self.standardize = standardize
        self.n_iter = n_iter
        self.tol = tol
        self.min_duration = min_duration
        self.random_state = random_state
        self.n_components = n_components

    def _candidates(self) -> list[int]:
        listed = isinstance(self.n_states, Iterable) and not isinstance(self.n_states, str)
        values = list(self.n_states) if listed else []
        if not values or any(isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= MAX_COMPONENTS
                             for k in values):
            raise ValueError(f"GaussianHmmSegmenter: n_states must list integers in [1, {MAX_COMPONENTS}], "
                             f"got {self.n_states!r}")
        if self.n_states_range:
            if len(values) != 2 or values[0] > values[1]:
                raise ValueError(
                    f"GaussianHmmSegmenter: with n_states_range true, n_states is [min, max] with "
                    f"min <= max, got {self.n_states!r}"
                )
            return list(range(int(values[0]), int(values[1]) + 1))
        return sorted({int(k) for k in values})

    def check_params(self) -> None:
        check_choice(self, "covariance_type", self.covariance_type, {"full", "diag"})
        check_pca_components(self, "pca_components", self._param("pca_components"))
        check_int(self, "n_iter", self.n_iter, 1, MAX_ITERATIONS, "Baum-Welch iterations")
        check_int(self, "min_duration", self.min_duration, 1, MAX_FRAMES, "frames")
        check_seed(self, "random_state", self.random_state)
        check_positive(self, "tol", self.tol, what="the log-likelihood gain that ends Baum-Welch")
        check_bool(self, "standardize", self.standardize)
        self._candidates()  # n_states: its own checks

    def _fit(self, X, fps, *, reference=None):
        from hmmlearn.hmm import GaussianHMM

        self.check_params()
        candidates = self._candidates()
        Z, info = preprocess(X, standardize=self.standardize, pca_components=self._param("pca_components"))
        self.n_dims_ = info["n_dims"]
        self.cumulative_ratio_ = info["explained_variance_ratio"]
        rows, best = [], None
        # hmmlearn logs (not raises) non-monotone EM steps and degenerate-fit warnings.
        hmm_log = logging.getLogger("hmmlearn")
        level = hmm_log.level
        hmm_log.setLevel(logging.ERROR)
        try:
            for k in candidates:
                row = {"n_states": k, "bic": np.inf, "log_likelihood": np.nan, "n_params": np.nan,
                       "converged": False, "error": None}
                try:
                    model = GaussianHMM(n_components=k, covariance_type=self.covariance_type,
                                        n_iter=self.n_iter, tol=self.tol, random_state=self.random_state)
                    model.fit(Z)
                    row["log_likelihood"] = float(model.score(Z))
                    row["n_params"] = int(sum(model._get_n_fit_scalars_per_param().values()))
                    row["bic"] = float(model.bic(Z))
                    row["converged"] = bool(model.monitor_.converged)
                except (ValueError, np.linalg.LinAlgError) as exc:
                    row["error"] = f"{type(exc).__name__}: {exc}"
                if not np.isfinite(row["bic"]):
                    row["bic"] = np.inf
                elif best is None or row["bic"] < best[0]:
                    best = (row["bic"], model)
                rows.append(row)
        finally:
            hmm_log.setLevel(level)
        self.bic_ = pd.DataFrame(rows)
        if best is None:
            raise ValueError(
                f"GaussianHmmSegmenter: no HMM could be fitted for any of n_states={candidates}: "
                f"{self.bic_['error'].dropna().tolist()[:3]}"
            )
        self.model_ = best[1]
        self.n_components_ = int(self.model_.n_components)
        states = self.model_.predict(Z)
        log_emission = self.model_._compute_log_likelihood(Z)  # (n_frames, n_states)

        def likelier_neighbour(run, left, right, left_state, right_state) -> bool:
            s, e = run
            return log_emission[s:e, left_state].sum() >= log_emission[s:e, right_state].sum()

        self.states_ = merge_short_runs(states, self.min_duration, likelier_neighbour)
        self.boundaries_ = change_points(self.states_)
        self.segment_details_ = pd.DataFrame({"state": runs(self.states_)[2].astype(int)})
