"""Penalised change-point detection with ruptures: kernel CPD and PELT, with a BIC-like penalty.

Sources
-------
- C. Truong, L. Oudre, N. Vayatis, "Selective review of offline change point detection methods",
  Signal Processing 167:107299, 2020 (the ruptures library, https://centre-borelli.github.io/ruptures-docs/).
- R. Killick, P. Fearnhead, I. A. Eckley, "Optimal detection of changepoints with a linear
  computational cost", JASA 107(500):1590-1598, 2012 (PELT: exact minimiser of the penalised cost).
- S. Arlot, A. Celisse, Z. Harchaoui, "A kernel multiple change-point algorithm via model
  selection", JMLR 20(162):1-56, 2019 (kernel change-point detection and its penalty).

What is implemented, exactly
----------------------------
1. Features: every column is standardised (``standardize=True``: zero mean, unit variance over
   the episode), then optionally projected on principal components (``pca_components``: an int,
   a variance ratio in (0, 1), or ``None`` for none). d below is the number of columns after this.
2. Search: the segmentation minimising  sum over segments of cost(segment) + pen * (number of
   change points), exactly (PELT), over all change points with ``jump=1`` (every frame is a
   candidate, so frame tolerances in the evaluation mean something) and segments of at least
   ``min_size`` frames. :class:`KernelCPDSegmenter` uses ``ruptures.KernelCPD`` (C
   implementation; kernel ``linear`` or ``rbf``), :class:`PeltSegmenter` uses ``ruptures.Pelt``
   (pure Python; cost ``l2``, ``rbf`` or ``normal``).
3. Penalty: ``pen`` if given, else the BIC-like ``pen = pen_scale * p * log(n)`` with n frames and
   p the number of free parameters a new segment adds under the cost's model:

   - ``l2`` cost / ``linear`` kernel (the same cost: the sum of squared deviations from the
     segment mean): the model is a Gaussian with a segment mean and unit variance, for which
     -2 log L = cost + constant; a segment adds d means, so p = d and ``pen_scale=1`` is exactly
     BIC (the change location itself is not counted). Standardising makes the unit variance
     the episode-wide variance, which overstates the within-segment noise: this BIC is
     conservative (fewer change points than with the true noise level).
   - ``normal`` cost (ruptures: segment length times log det of the segment covariance): this
     is -2 log L of a Gaussian with a segment mean and full covariance up to a term that does
     not depend on the segmentation; a segment adds d + d(d+1)/2 parameters, so
     p = d + d(d+1)/2 and ``pen_scale=1`` is exactly BIC.
   - ``rbf`` kernel: there is no likelihood and no parameter count (the feature space is
     infinite-dimensional). The cost of a frame lies in [0, 1) (k(x, x) = 1), i.e. it is an l2
     cost whose noise variance is at most 1 in the feature space; Arlot et al.'s penalty for it is
     linear in the number of changes with a log n factor. p = 1 is used: one unit of cost per
     parameter, the BIC price of a one-parameter change. This is BIC-like in form only.
     (With p = d, a 1241 x 84 TUM episode gets a penalty of ~600, more than any change can
     save, and no change point at all.)
4. ruptures returns the end index n as the last breakpoint; it is dropped, and the rest (the
   first frame of every new segment) are the boundaries.

Runtime: each fit's is in its record (``runtime_s``); the compare_segmenters leaderboard shows
it per dataset beside every other segmenter's.
"""

from __future__ import annotations

import warnings

import numpy as np
import ruptures as rpt
from ruptures.exceptions import BadSegmentationParameters

from pipeline.segmenters._common import (
    check_bool,
    check_choice,
    MAX_FRAMES,
    check_int,
    check_pca_components,
    check_positive,
    preprocess,
)
from pipeline.segmenters.base import RENAMED, Segmenter


def bic_like_penalty(cost: str, n_frames: int, n_dims: int, scale: float = 1.0) -> float:
    """``scale * p * log(n_frames)``, p the parameters per segment of ``cost`` (module docstring)."""
    p = {
        "l2": n_dims,
        "linear": n_dims,
        "normal": n_dims + n_dims * (n_dims + 1) // 2,
        "rbf": 1,
    }[cost]
    return float(scale * p * np.log(n_frames))


class _PenalisedCPD(Segmenter):
    """Shared steps: checks, preprocessing, penalty, ruptures call and breakpoint clean-up."""

    _costs: frozenset = frozenset()
    renamed_params = {"n_components": "pca_components"}

    def __init__(self, min_size=3, pen=None, pen_scale=1.0, standardize=True, pca_components=None,
                 n_components=RENAMED):
        self.min_size = min_size
        self.pen = pen
        self.pen_scale = pen_scale
        self.standardize = standardize
        self.pca_components = pca_components
        self.n_components = n_components

    def _cost_name(self) -> str:  # pragma: no cover - overridden
        raise NotImplementedError

    def _detector(self):  # pragma: no cover - overridden
        raise NotImplementedError

    def check_params(self) -> None:
        check_choice(self, self._cost_param, self._cost_name(), self._costs)
        check_int(self, "min_size", self.min_size, 1, MAX_FRAMES, "frames")
        check_pca_components(self, "pca_components", self._param("pca_components"))
        check_positive(self, "pen_scale", self.pen_scale)
        if self.pen is not None:
            check_positive(self, "pen", self.pen)
        check_bool(self, "standardize", self.standardize)

    def _fit(self, X, fps, *, reference=None):
        self.check_params()
        Z, info = preprocess(X, standardize=self.standardize, pca_components=self._param("pca_components"))
        n, d = Z.shape
        self.n_dims_ = info["n_dims"]
        self.cumulative_ratio_ = info["explained_variance_ratio"]
        cost = self._cost_name()
        if cost == "normal" and self.min_size <= d:
            raise ValueError(
                f"{type(self).__name__}: with the normal cost min_size ({self.min_size}) must exceed the "
                f"number of dimensions ({d}), or a segment's covariance is singular; raise min_size or "
                f"reduce pca_components"
            )
        if n < 2 * self.min_size:
            raise ValueError(
                f"{type(self).__name__}: {n} frames cannot hold two segments of min_size={self.min_size}"
            )
        self.penalty_ = float(self.pen) if self.pen is not None else bic_like_penalty(cost, n, d, self.pen_scale)
        with warnings.catch_warnings():
            # ruptures' CostNormal warns on every construction that it adds 1e-6 to covariances.
            warnings.filterwarnings("ignore", message="New behaviour in v1.1.5", category=UserWarning)
            detector = self._detector()
        try:
            bkps = detector.fit(Z).predict(pen=self.penalty_)
        except BadSegmentationParameters as exc:
            raise ValueError(
                f"{type(self).__name__}: ruptures cannot segment {n} frames with min_size={self.min_size}"
            ) from exc
        # The last breakpoint ruptures returns is always n, the end of the signal: not a change.
        bkps = np.asarray(bkps, dtype=np.int64)
        self.boundaries_ = bkps[bkps < n]
        gamma = getattr(detector.cost, "gamma", None)
        self.gamma_ = float(gamma) if gamma is not None else None


class KernelCPDSegmenter(_PenalisedCPD):
    """Kernel change-point detection (ruptures.KernelCPD, exact penalised search, jump=1).

    Parameters
    ----------
    kernel : {"rbf", "linear"}
        ``rbf``: k(x, y) = exp(-gamma ||x - y||^2) (changes in distribution); ``linear``: x^T y
        (changes in mean; the same cost as ruptures' ``l2``).
    gamma : float or None
        rbf bandwidth; ``None``: ruptures' median heuristic, 1 / median of squared distances.
    min_size : int
        Shortest segment in frames.
    pen : float or None
        Penalty per change point; ``None``: the BIC-like rule (module docstring).
    pen_scale : float
        c in ``pen = c * p * log(n)``; 1 is BIC for the linear kernel.
    standardize : bool
        Standardise every column before the search.
    pca_components : None, int or float
        PCA after standardising: ``None`` none, an int that many components, a float in (0, 1) the
        fewest reaching that explained-variance ratio.
    n_components : RENAMED
        The old name of ``pca_components`` (``n_components`` is K in the paper's segmenter): a
        value given here is used as ``pca_components``, with a FutureWarning.

    Attributes
    ----------
    boundaries_ : ndarray of int
    penalty_ : float
        The penalty used.
    n_dims_ : int
        Columns after preprocessing.
    cumulative_ratio_ : float or None
        Explained-variance ratio kept by the PCA (``None`` without PCA).
    gamma_ : float or None
        The rbf bandwidth used (``None`` for the linear kernel).
    """

    name = "kernel_cpd"
    _costs = frozenset({"rbf", "linear"})
    _cost_param = "kernel"

    def __init__(
        self,
        kernel: str = "rbf",
        gamma: float | None = None,
        min_size: int = 3,
        pen: float | None = None,
        pen_scale: float = 1.0,
        standardize: bool = True,
        pca_components=None,
        n_components=RENAMED,
    ):
        self.kernel = kernel
        self.gamma = gamma
        super().__init__(min_size, pen, pen_scale, standardize, pca_components, n_components)

    def _cost_name(self) -> str:
        return self.kernel

    def check_params(self) -> None:
        super().check_params()
        if self.gamma is not None:
            check_positive(self, "gamma", self.gamma)

    def _detector(self):
        params = {"gamma": float(self.gamma)} if (self.kernel == "rbf" and self.gamma is not None) else None
        return rpt.KernelCPD(kernel=self.kernel, min_size=self.min_size, jump=1, params=params)


class PeltSegmenter(_PenalisedCPD):
    """PELT with a ruptures cost (ruptures.Pelt, jump=1).

    Parameters
    ----------
    model : {"l2", "rbf", "normal"}
        The segment cost: ``l2`` (change in mean), ``rbf`` (change in distribution, median-heuristic
        bandwidth), ``normal`` (change in mean and covariance; needs ``min_size`` > dimensions).
    min_size, pen, pen_scale, standardize, pca_components, n_components
        As for :class:`KernelCPDSegmenter`.

    Attributes
    ----------
    As for :class:`KernelCPDSegmenter`.
    """

    name = "pelt"
    _costs = frozenset({"l2", "rbf", "normal"})
    _cost_param = "model"

    def __init__(
        self,
        model: str = "l2",
        min_size: int = 3,
        pen: float | None = None,
        pen_scale: float = 1.0,
        standardize: bool = True,
        pca_components=None,
        n_components=RENAMED,
    ):
        self.model = model
        super().__init__(min_size, pen, pen_scale, standardize, pca_components, n_components)

    def _cost_name(self) -> str:
        return self.model

    def _detector(self):
        return rpt.Pelt(model=self.model, min_size=self.min_size, jump=1)
