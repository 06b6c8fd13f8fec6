"""ClaSP, the classification score profile, as its authors ship it: claspy's BinaryClaSPSegmentation.

Sources
-------
- A. Ermshaus, P. Schäfer, U. Leser, "ClaSP: parameter-free time series segmentation", Data
  Mining and Knowledge Discovery 37:1262-1300, 2023 (doi:10.1007/s10618-023-00923-x).
- claspy 0.2.8 (https://github.com/ermshaua/claspy, tag v0.2.8), ``claspy.segmentation``: the
  authors' implementation, installed with ``pip install -e ".[clasp]"``. Its notebook
  ``claspy/notebooks/tssb_evaluation.ipynb`` runs ``BinaryClaSPSegmentation().fit_predict(ts)``
  on the 75 TSSB series and reports a mean covering of 0.855 (per series rounded to 3 decimals).

What is implemented, exactly
----------------------------
1. Signal (``signal``): ClaSP as published segments one series. A one-column X (a TSSB series)
   is passed as it is. With more columns, ``"first_pc"`` passes the first principal component of
   the standardised columns, ``"all"`` every column (claspy's own multivariate mode, which it
   added after the paper). See :func:`pipeline.segmenters._univariate.univariate_signal`.
2. Every parameter below is claspy's, with claspy's default, passed through unchanged, so that
   the default configuration is the published "parameter-free" ClaSP: the window size is learned
   (SuSS, halved by claspy, at least 3), the minimum segment length is ``excl_radius`` times the
   window size, and the number of segments is learned (binary segmentation until a split fails
   claspy's rank-sum significance test at p < 1e-15, or no admissible split is left).
3. ``n_segments``: ``None`` learns it (the published "unknown" setting); ``"reference"`` takes the
   number of reference segments (the "known" setting, an oracle baseline: marked ``oracle`` in
   every record and table); an int is given as it is. claspy then stops after that many segments,
   or earlier when a split fails its validation: ``validation=None`` (``clasp_known.yaml``)
   switches the validation off, so that a given number is not learned again. With it off,
   claspy's ``early_stopping`` would end every ensemble at its first member (an unvalidated split
   always counts as found); ``clasp_known.yaml`` turns it off, so the ensemble has all
   ``n_estimators`` members, as it had before claspy added early stopping (claspy commit
   d6bd504, 2023-03-01, after the TSSB sheets of 2023-02-16). claspy may still return fewer
   change points than given: a sub-range whose best split lies within one minimum segment of a
   change point or an end is not split at all.
4. The number of change points claspy returns is the fit's result: ``boundaries_`` are claspy's
   ``change_points`` (sorted; the ends of the series are implicit).

Determinism: claspy seeds numpy's global random generator with ``random_state`` (its default
2357) when it draws the ensemble's temporal constraints; the global generator's state is saved
before the fit and restored after it, so a fit changes nothing else's random draws. Two fits of
the same data and parameters give the same change points.

Threads: claspy runs its numba kernels on ``n_jobs`` threads (claspy's own default is every
core); here ``n_jobs`` defaults to 1, because the harness runs episodes in parallel through the
launcher. The thread count partitions the work, never the result, so it stays out of the stage
cache's key.

Compilation: claspy's numba functions are compiled on first use in a process. numba's disk cache
(``cache=True`` in claspy; claspy's ``__pycache__`` or ``NUMBA_CACHE_DIR``) serves the small ones,
but not the parallel kernels that take the distance and score functions as arguments
(numba/numba#9237): those are compiled again in every new process (measured here: 170-200 s
of wall time at load averages of 6-10 on a shared 2-core machine; not measured idle).
:meth:`ClaspSegmenter.prepare` compiles them once in the harness's process, before it forks the
fits. benchmarks/bench_tssb.py reports the first call apart.

claspy is imported inside :meth:`ClaspSegmenter.fit`, so runs of other segmenters never import
it (nor numba). Without it, :meth:`ClaspSegmenter.check_params` (which a run calls while
validating its settings, before any work) raises ValueError naming the extra to install.
"""

from __future__ import annotations

import os
import warnings
from numbers import Integral, Real

import numpy as np

from pipeline.segmenters._common import (MAX_COMPONENTS, MAX_FRAMES, MAX_MAGNITUDE, MAX_RESTARTS, check_bool,
                                         check_choice, check_int, check_n_jobs, check_seed, is_finite)
from pipeline.segmenters._univariate import SIGNALS, check_n_segments, given_segment_count, univariate_signal
from pipeline.segmenters.base import Segmenter

#: What claspy 0.2.8 accepts for its string-valued parameters.
WINDOW_SIZE_METHODS = frozenset({"suss", "fft", "acf"})
DISTANCES = frozenset({"znormed_euclidean_distance", "cinvariant_euclidean_distance", "euclidean_distance"})
SCORES = frozenset({"roc_auc", "f1"})
VALIDATIONS = frozenset({"significance_test", "score_threshold"})
#: The (distance, score) pairs whose kernels this process has compiled (:meth:`ClaspSegmenter.prepare`).
_PREPARED: set = set()


#: What a run without claspy says, before any work (check_params) and at a fit.
MISSING_CLASPY = ("segmenter=clasp needs claspy, which is not installed: pip install -e \".[clasp]\" (the "
                  "project's clasp extra, claspy 0.2.8; it needs Python < 3.13 and moves numpy, scipy, "
                  "scikit-learn and pandas to the releases claspy allows)")


def claspy_installed() -> bool:
    """Whether claspy can be found, without importing it (nor numba)."""
    import importlib.util

    return importlib.util.find_spec("claspy") is not None


def import_claspy():
    """claspy's ``BinaryClaSPSegmentation``, or ImportError saying how to install it.

    numba's parallel kernels run on its ``workqueue`` threading layer here unless
    ``NUMBA_THREADING_LAYER`` says otherwise: its default pick on Linux, GNU OpenMP, kills a
    process forked after it ran ("fork() called from a process already using GNU OpenMP"), and
    the harness forks every fit from a process that has compiled and run the kernels
    (:meth:`ClaspSegmenter.prepare`). The layer only schedules the work: results are the same.
    """
    try:
        import numba

        if "NUMBA_THREADING_LAYER" not in os.environ:
            numba.config.THREADING_LAYER = "workqueue"
        from claspy.segmentation import BinaryClaSPSegmentation
    except ImportError as exc:
        raise ImportError(f"{MISSING_CLASPY}. The import said: {exc}") from exc
    return BinaryClaSPSegmentation


class ClaspSegmenter(Segmenter):
    """ClaSP (claspy's BinaryClaSPSegmentation) with claspy's defaults.

    Parameters
    ----------
    n_segments : None, "reference" or int
        ``None``: learned by claspy (the published setting). ``"reference"``: the number of
        reference segments (an oracle baseline). An int: that many (at most).
    window_size : {"suss", "fft", "acf"} or int
        claspy's window-size method, or a window size in frames (e.g. a dataset's hint, given
        as ``episode:window_size`` where the harness resolves episode metadata).
    n_estimators : int
        ClaSPs in claspy's ensemble.
    k_neighbours : int
        Nearest neighbours of claspy's k-NN classifier.
    distance : str
        ``znormed_euclidean_distance``, ``cinvariant_euclidean_distance`` or ``euclidean_distance``.
    score : {"roc_auc", "f1"}
        The score of each split.
    early_stopping : bool
        claspy stops adding ensemble members once a validated change point is found.
    validation : {"significance_test", "score_threshold"} or None
        claspy's test of a split; ``None``: no test (every admissible split up to ``n_segments``).
    threshold : "default" or float
        The test's threshold; ``"default"``: claspy's (p < 1e-15 for one series, 1e-30 for
        several; a score of 0.75).
    excl_radius : int
        Minimum segment length in window sizes (must exceed ``k_neighbours``).
    random_state : int
        claspy's seed (its default 2357).
    n_jobs : int
        Threads of claspy's numba kernels; never changes the result.
    signal : {"first_pc", "all"}
        The signal of a multivariate X (module docstring); a one-column X is used as it is.

    Attributes
    ----------
    boundaries_ : ndarray of int
    window_size_ : int
        The window size claspy used (learned or given).
    scores_ : ndarray of float
        claspy's score of each change point, in change-point order.
    n_segments_source_ : str
        ``"learned"``, ``"reference"`` or ``"n_segments"``.
    n_dims_ : int
        Columns of the signal claspy segmented.
    fit_warnings_ : list of str
        What claspy warned about during the fit (e.g. a series shorter than two minimum
        segments, which it leaves unsegmented).
    """

    name = "clasp"
    result_invariant_params = ("n_jobs",)

    def __init__(
        self,
        n_segments=None,
        window_size="suss",
        n_estimators: int = 10,
        k_neighbours: int = 3,
        distance: str = "znormed_euclidean_distance",
        score: str = "roc_auc",
        early_stopping: bool = True,
        validation: str | None = "significance_test",
        threshold="default",
        excl_radius: int = 5,
        random_state: int = 2357,
        n_jobs: int = 1,
        signal: str = "first_pc",
    ):
        self.n_segments = n_segments
        self.window_size = window_size
        self.n_estimators = n_estimators
        self.k_neighbours = k_neighbours
        self.distance = distance
        self.score = score
        self.early_stopping = early_stopping
        self.validation = validation
        self.threshold = threshold
        self.excl_radius = excl_radius
        self.random_state = random_state
        self.n_jobs = n_jobs
        self.signal = signal

    @property
    def uses_reference(self) -> bool:
        """An oracle (the harness passes it the episode's reference) only with ``n_segments="reference"``."""
        return self.n_segments == "reference"

    def check_params(self) -> None:
        if not claspy_installed():  # a run says so before any work (exit 2), naming the extra
            raise ValueError(f"{type(self).__name__}: {MISSING_CLASPY}")
        check_n_segments(self, self.n_segments)
        if not (isinstance(self.window_size, str) and self.window_size in WINDOW_SIZE_METHODS):
            if isinstance(self.window_size, bool) or not isinstance(self.window_size, Integral) or not 1 <= self.window_size <= MAX_FRAMES:
                raise ValueError(
                    f"{type(self).__name__}: window_size must be one of {sorted(WINDOW_SIZE_METHODS)} (learned) "
                    f"or an integer in [1, {MAX_FRAMES}] (frames), got {self.window_size!r}")
        check_int(self, "n_estimators", self.n_estimators, 1, MAX_RESTARTS)
        check_int(self, "k_neighbours", self.k_neighbours, 1, MAX_COMPONENTS)
        check_int(self, "excl_radius", self.excl_radius, 1, MAX_FRAMES, "frames")
        check_n_jobs(self, "n_jobs", self.n_jobs)
        if self.excl_radius <= self.k_neighbours:
            raise ValueError(f"{type(self).__name__}: excl_radius ({self.excl_radius}) must exceed k_neighbours "
                             f"({self.k_neighbours}): a minimum segment must hold k+1 windows (claspy's rule)")
        check_choice(self, "distance", self.distance, DISTANCES)
        check_choice(self, "score", self.score, SCORES)
        check_bool(self, "early_stopping", self.early_stopping)
        if self.validation is not None:
            check_choice(self, "validation", self.validation, VALIDATIONS)
        if self.threshold != "default" and (isinstance(self.threshold, bool) or not isinstance(self.threshold, Real)
                                            or not is_finite(self.threshold) or not 0 < self.threshold <= MAX_MAGNITUDE):
            raise ValueError(f'{type(self).__name__}: threshold must be "default" or a finite number in '
                             f'(0, {MAX_MAGNITUDE:g}], '
                             f"got {self.threshold!r}")
        check_seed(self, "random_state", self.random_state)
        check_choice(self, "signal", self.signal, SIGNALS)

    def _fit(self, X, fps, *, reference=None):
        self.check_params()
        BinaryClaSPSegmentation = import_claspy()
        k = given_segment_count(self, self.n_segments, reference)
        self.n_segments_source_ = ("learned" if self.n_segments is None else
                                   "reference" if self.n_segments == "reference" else "n_segments")
        Z = univariate_signal(self, X, self.signal)
        self.n_dims_ = Z.shape[1]
        series = np.ascontiguousarray(Z[:, 0] if Z.shape[1] == 1 else Z, dtype=np.float64)
        # claspy changes its own attributes while fitting (window_size, n_segments, threshold): a
        # new instance per fit keeps this segmenter's parameters as they were given.
        model = BinaryClaSPSegmentation(
            n_segments="learn" if k is None else k, n_estimators=self.n_estimators,
            window_size=self.window_size if isinstance(self.window_size, str) else int(self.window_size),
            k_neighbours=self.k_neighbours, distance=self.distance, score=self.score,
            early_stopping=self.early_stopping, validation=self.validation, threshold=self.threshold,
            excl_radius=self.excl_radius, n_jobs=self.n_jobs, random_state=self.random_state,
        )
        state = np.random.get_state()  # claspy calls np.random.seed(random_state)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                model.fit(series)
        finally:
            np.random.set_state(state)
        self.fit_warnings_ = [str(w.message) for w in caught]
        for message in self.fit_warnings_:
            warnings.warn(f"claspy: {message}", UserWarning, stacklevel=3)
        self.window_size_ = int(model.window_size)
        self.boundaries_ = np.asarray(model.change_points, dtype=np.int64)
        self.scores_ = np.asarray(model.scores, dtype=np.float64)

    def prepare(self) -> None:
        """Compile claspy's numba kernels in this process, once per distance and score.

        numba cannot reuse its on-disk cache for claspy's parallel kernels, which take the
        distance and score functions as arguments (numba/numba#9237): every new process compiles
        them again (minutes on a loaded 2-core machine). The harness calls this before it forks a fit,
        so the fits inherit the compiled code. A fit of a synthetic series (a sine that turns
        into a square wave) with this segmenter's distance and score compiles them.
        """
        key = (self.distance, self.score)
        if key in _PREPARED or not claspy_installed():
            return
        t = np.arange(600)
        x = np.where(t < 300, np.sin(2 * np.pi * t / 20), np.sign(np.sin(2 * np.pi * t / 20)))
        ClaspSegmenter(window_size=10, distance=self.distance, score=self.score).fit(x[:, None], 1.0)
        _PREPARED.add(key)

    def report_notes(self) -> list[str]:
        source = {"learned": "learned by claspy", "reference": "the reference's (an oracle count)",
                  "n_segments": "given (n_segments)"}[self.n_segments_source_]
        notes = [f"ClaSP (claspy 0.2.8): window size {self.window_size_}, {len(self.boundaries_)} change "
                 f"point(s); the number of segments was {source}."]
        notes += [f"claspy warned: {message}" for message in self.fit_warnings_]
        return notes
