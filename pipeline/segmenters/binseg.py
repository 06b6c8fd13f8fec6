"""Binary segmentation and PELT with ruptures, set as the ClaSP authors ran them on TSSB.

Sources
-------
- J. Bai, "Estimating multiple breaks one at a time", Econometric Theory 13(3):315-352, 1997, and
  P. Fryzlewicz, "Wild binary segmentation", Annals of Statistics 42(6), 2014 (binary segmentation).
- R. Killick, P. Fearnhead, I. A. Eckley, JASA 107(500):1590-1598, 2012 (PELT).
- C. Truong, L. Oudre, N. Vayatis, "Selective review of offline change point detection methods",
  Signal Processing 167:107299, 2020 (ruptures: ``Binseg``, ``Pelt``, the ``ar`` cost).
- The settings: the ClaSP authors' competitor script (A. Ermshaus, P. Schäfer, U. Leser;
  ermshaua/classification-label-profile, benchmark/segmentation_test.py at commit 42622dab),
  which runs ruptures on the TSSB series as ``Binseg(model="ar", min_size=5 * w).fit(ts)`` and
  ``Pelt(model="ar", min_size=5 * w).fit(ts)``, then ``predict(pen=10)``, with ``w`` the series'
  window size from TSSB's desc.txt, on the series as it is, with ruptures' default ``jump=5``.
  The ClaSP paper (Ermshaus et al., DMKD 2023) names the methods and ruptures, not these values;
  the TSSB repository publishes their scores, not the calls. So these are the authors' stated
  settings for the same methods on the same series, not a transcript of the run behind the
  published sheets. Another version of the same script (commit 0475617e) min-max scales the
  series and uses ``pen=0.2``: a different rule, not used here.

What is implemented, exactly
----------------------------
1. Signal (``signal``): the ``ar`` cost is univariate. A one-column X (a TSSB series) is used as it
   is; with more columns, ``"first_pc"`` takes the first principal component of the standardised
   columns (:func:`pipeline.segmenters._univariate.univariate_signal`); ``"all"`` keeps every
   column, for a multivariate cost (``l2``, ``l1``, ``rbf``, ``normal``).
2. Minimum segment length: ``min_size_windows * window_size`` frames when a window size is given
   (TSSB: ``episode:window_size``, desc.txt's hint; ``min_size_windows=5`` as in the scripts),
   else ``min_size`` frames. ruptures raises it to its cost's own minimum (5 for ``ar`` of
   order 4).
3. Search: ruptures' ``Binseg`` (greedy binary segmentation) or ``Pelt`` (exact), with candidate
   change points every ``jump`` frames (ruptures' default 5, as in the scripts; 1 makes every
   frame a candidate).
4. Stopping: ``predict(pen=pen)`` with the fixed penalty (10, as in the scripts; it is not scaled
   to the series' length or noise, which is why the TSSB results depend on it), or, for Binseg
   with ``n_segments`` given, ``predict(n_bkps=n_segments - 1)`` (the "known" setting; with
   ``"reference"`` an oracle baseline).
5. ruptures' last breakpoint (the series' end) is dropped; the rest are the boundaries.
6. How the ``ar`` cost is computed (``ar_solver``): ``"lstsq"`` is ruptures' ``CostAR``, which
   solves a least-squares problem on the segment's rows at every evaluation (O(segment length));
   ``"gram"`` (:class:`GramCostAR`) is the same cost on the same padded design (ruptures'
   ``CostAR.fit``), the same least-squares residual, from prefix sums of the normal equations
   (O(order^2) per evaluation; the normal-equation solution of a full-rank least-squares
   problem, e.g. Golub & Van Loan, "Matrix Computations", 4th ed., section 5.3). The two agree to
   about 1e-10 relative (rounding only), so the search takes the same path unless two
   segmentations tie that closely. PELT evaluates the cost for every admissible pair of
   candidates, which with ``lstsq`` costs more than 23 CPU-minutes on TSSB's longest series.

PELT on TSSB: :class:`PeltArSegmenter` (``conf/segmenter/pelt_ar.yaml``; ``pelt_tssb.yaml`` reads the hint) is the same rule with
ruptures' ``Pelt``. The harness's ``pelt`` (:mod:`pipeline.segmenters.changepoint`) follows another
stated rule (l2 cost on standardised columns, every frame a candidate, a BIC penalty) and is left
as it is: it is the one compared on the motion data sets.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np
import ruptures as rpt
from ruptures.exceptions import BadSegmentationParameters

from ruptures.costs import CostAR, NotEnoughPoints

from pipeline.segmenters._common import MAX_FRAMES, check_choice, check_int, check_positive
from pipeline.segmenters._univariate import SIGNALS, check_n_segments, given_segment_count, univariate_signal
from pipeline.segmenters.base import Segmenter

#: ruptures' cost models; ``ar`` needs a one-column signal.
MODELS = frozenset({"ar", "l1", "l2", "rbf", "normal", "linear", "rank", "mahalanobis"})
#: How the ``ar`` cost is computed (module docstring, item 6).
AR_SOLVERS = frozenset({"lstsq", "gram"})


class GramCostAR(CostAR):
    """ruptures' ``CostAR`` with each segment's least-squares residual from prefix sums.

    ``fit`` is ruptures' own (the lagged design with edge padding and an intercept, the signal's
    first ``order`` values padded); it then stores the running sums of ``x_t x_t^T``,
    ``x_t y_t`` and ``y_t^2`` over the design's rows ``x_t``. The error of ``[start, end)`` is
    ``sum y^2 - b^T A^{-1} b`` with ``A``, ``b`` the differences of those sums: the residual sum
    of squares of the least-squares fit that ``CostAR.error`` computes with ``lstsq``. Where
    ``A`` is ill-conditioned (its smallest eigenvalue below :attr:`rcond` times its largest:
    rounding in the sums would show, and a rank-deficient design, e.g. a constant stretch, is
    one for which ruptures' ``lstsq`` reports no residual and so a cost of 0), the segment is
    computed by ``CostAR.error`` itself, so both give ruptures' value there too.
    """

    #: Eigenvalue ratio of ``A`` below which ``CostAR.error`` computes the segment.
    rcond = 1e-10

    def fit(self, signal):
        super().fit(signal)
        X, y = self.covar, self.signal[:, 0]
        n, q = X.shape
        self._gram = np.zeros((n + 1, q, q))
        np.cumsum(X[:, :, None] * X[:, None, :], axis=0, out=self._gram[1:])
        self._xy = np.zeros((n + 1, q))
        np.cumsum(X * y[:, None], axis=0, out=self._xy[1:])
        self._yy = np.zeros(n + 1)
        np.cumsum(y * y, out=self._yy[1:])
        return self

    def error(self, start, end):
        if end - start < self.min_size:
            raise NotEnoughPoints
        A = self._gram[end] - self._gram[start]
        b = self._xy[end] - self._xy[start]
        eig = np.linalg.eigvalsh(A)
        if not eig[0] > self.rcond * eig[-1]:
            return super().error(start, end)
        return float(self._yy[end] - self._yy[start] - b @ np.linalg.solve(A, b))


class _WindowedRuptures(Segmenter):
    """Shared steps of :class:`BinsegSegmenter` and :class:`PeltArSegmenter`."""

    _search = None  # the ruptures class, set by each subclass

    def __init__(self, model: str = "ar", pen: float = 10.0, n_segments=None, window_size: int | None = None,
                 min_size_windows: int = 5, min_size: int = 5, jump: int = 5, signal: str = "first_pc",
                 ar_solver: str = "lstsq"):
        self.model = model
        self.pen = pen
        self.n_segments = n_segments
        self.window_size = window_size
        self.min_size_windows = min_size_windows
        self.min_size = min_size
        self.jump = jump
        self.signal = signal
        self.ar_solver = ar_solver

    @property
    def uses_reference(self) -> bool:
        """An oracle (the harness passes it the episode's reference) only with ``n_segments="reference"``."""
        return self.n_segments == "reference"

    def check_params(self) -> None:
        check_choice(self, "model", self.model, MODELS)
        check_positive(self, "pen", self.pen)
        check_n_segments(self, self.n_segments)
        if self.window_size is not None and (isinstance(self.window_size, bool)
                                             or not isinstance(self.window_size, Integral)
                                             or not 1 <= self.window_size <= MAX_FRAMES):
            raise ValueError(f"{type(self).__name__}: window_size must be null or an integer in [1, {MAX_FRAMES}] (frames; on "
                             f"TSSB episode:window_size, resolved per episode by the harness), got {self.window_size!r}")
        check_int(self, "min_size_windows", self.min_size_windows, 1, MAX_FRAMES, "windows")
        check_int(self, "min_size", self.min_size, 1, MAX_FRAMES, "frames")
        check_int(self, "jump", self.jump, 1, MAX_FRAMES, "frames")
        check_choice(self, "signal", self.signal, SIGNALS)
        check_choice(self, "ar_solver", self.ar_solver, AR_SOLVERS)

    def _fit(self, X, fps, *, reference=None):
        self.check_params()
        k = given_segment_count(self, self.n_segments, reference)
        Z = np.ascontiguousarray(univariate_signal(self, X, self.signal), dtype=np.float64)
        n, d = Z.shape
        if self.model == "ar" and d > 1:
            raise ValueError(f"{type(self).__name__}: model='ar' takes one signal, got {d} columns: set "
                             "signal=first_pc, or a multivariate model (l2, l1, rbf, normal)")
        self.n_dims_ = d
        self.min_size_ = (int(self.min_size_windows * self.window_size) if self.window_size is not None
                          else int(self.min_size))
        # ar_solver says how the ar cost is computed; the other costs are ruptures' own (a search
        # space that varies model keeps one ar_solver for all).
        cost = GramCostAR() if self.ar_solver == "gram" and self.model == "ar" else None
        detector = self._search(model=self.model, custom_cost=cost, min_size=self.min_size_, jump=self.jump)
        self.min_size_ = int(detector.min_size)  # ruptures raises it to the cost's own minimum
        detector.fit(Z[:, 0] if d == 1 else Z)
        try:
            if k is None:
                bkps = detector.predict(pen=float(self.pen))
            elif k == 1:
                bkps = [n]
            else:
                bkps = detector.predict(n_bkps=k - 1)
        except BadSegmentationParameters:
            # ruptures: the series cannot hold that many segments of min_size_ frames (or none at
            # all): no admissible change point, so none is returned.
            bkps = [n]
        bkps = np.asarray(bkps, dtype=np.int64)
        self.boundaries_ = bkps[bkps < n]


class BinsegSegmenter(_WindowedRuptures):
    """Binary segmentation (ruptures.Binseg) with the ClaSP authors' TSSB settings.

    Parameters
    ----------
    model : str
        ruptures' cost: ``ar`` (autoregressive of order 4, univariate; the authors'), ``l2``,
        ``l1``, ``rbf``, ``normal``, ``linear``, ``rank`` or ``mahalanobis``.
    pen : float
        Penalty per change point (10: the authors'), used when ``n_segments`` is null.
    n_segments : None, "reference" or int
        ``None``: the penalty decides. ``"reference"``: as many as the reference has (an oracle
        baseline). An int: that many (``predict(n_bkps=n_segments - 1)``).
    window_size : int or None
        A window size in frames (TSSB: ``episode:window_size``); with it, the minimum segment
        length is ``min_size_windows * window_size``.
    min_size_windows : int
        Minimum segment length in window sizes (5: the authors').
    min_size : int
        Minimum segment length in frames when no window size is given.
    jump : int
        Candidate change points every ``jump`` frames (5: ruptures' default, which the authors kept).
    signal : {"first_pc", "all"}
        The signal of a multivariate X (module docstring); a one-column X is used as it is.
    ar_solver : {"lstsq", "gram"}
        How the ``ar`` cost is computed: ruptures' ``CostAR`` or :class:`GramCostAR` (the same
        cost from prefix sums; module docstring, item 6). Another ``model`` ignores it.

    Attributes
    ----------
    boundaries_ : ndarray of int
    min_size_ : int
        The minimum segment length used (after ruptures' own minimum for the cost).
    n_dims_ : int
        Columns of the signal segmented.
    """

    name = "binseg"
    _search = rpt.Binseg


class PeltArSegmenter(_WindowedRuptures):
    """PELT (ruptures.Pelt) with the ClaSP authors' TSSB settings; parameters as :class:`BinsegSegmenter`
    except ``n_segments``, which PELT cannot take (its penalty decides): only ``None``."""

    name = "pelt_ar"
    _search = rpt.Pelt

    def check_params(self) -> None:
        super().check_params()
        if self.n_segments is not None:
            raise ValueError(f"{type(self).__name__}: n_segments must be null: PELT's penalty decides the number "
                             f"of change points (ruptures.Pelt has no n_bkps), got {self.n_segments!r}")
