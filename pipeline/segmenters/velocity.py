"""Velocity-based segmentation: rests of the summed squared velocity, or zero-velocity crossings.

Sources
-------
- A. Fod, M. J. Mataric, O. C. Jenkins, "Automated Derivation of Primitives for Movement
  Classification", Autonomous Robots 12(1):39-54, 2002, doi:10.1023/A:1013254724861. The
  movement is low-pass filtered, then segmented by one of two rules: (i) the summed squared
  velocity of the degrees of freedom ("mean squared velocity", MSV, written E below) falling
  below a threshold marks a rest between movements; (ii) zero-velocity crossings (ZVC) of the
  individual degrees of freedom, with a threshold on the summed velocity so that noise crossings
  during a rest do not count as movements.
- E. Drumwright, O. C. Jenkins, M. J. Mataric, "Exemplar-Based Primitives for Humanoid Movement
  Classification and Control", ICRA 2004, which uses velocity-based segmentation after Fod et al.

Neither paper's full text could be read while this was written (only abstracts were reachable),
so the two rules above are restated from the abstracts and from memory of Fod et al., not
checked against the text; every detail below that is not in that summary is a
choice made here (4, 5 and 6 say which).

What is implemented, exactly
----------------------------
1. Low-pass: every column of ``X`` is filtered with a Butterworth filter of order ``filter_order``
   and cut-off ``cutoff_hz`` (``scipy.signal.butter``), applied forwards and backwards
   (``scipy.signal.filtfilt``) so that boundaries are not delayed. ``cutoff_hz=None`` skips it.
2. Velocity: central finite differences of the filtered positions (``numpy.gradient``, one-sided
   at the two ends) times ``fps``, so in units of X per second.
3. E(t) = sum over columns of v_d(t)^2.
4. Threshold ``thr``: ``threshold_mode="mean"`` gives ``thr = threshold * mean(E)``;
   ``"quantile"`` gives ``thr = quantile(E, threshold)``. The sources pick a fixed threshold by
   hand for one data set; a relative one is used here so that one default works across data sets
   in different units (mm, m, radians).
5. ``method="msv"``: frames with ``E > thr`` are *moving*, the others *resting*. Runs (moving or
   resting) shorter than ``min_length`` frames are absorbed, shortest first, by their neighbours
   (a blip of motion inside a rest, or a dip inside a movement, disappears together with the two
   boundaries around it). Then ``boundary_at="crossings"`` puts a boundary at every frame where
   E crosses the threshold (a movement starts or ends: rests are segments of their own), and
   ``boundary_at="rest_minimum"`` puts one boundary per interior rest, at the frame of least E
   (movements run from rest to rest; a rest at either end of the episode gives no boundary).
6. ``method="zvc"``: a dimension crosses zero at frame t when its velocity changes sign between
   t-1 and t (a velocity of exactly 0 counts as a sign of its own). A frame is a candidate
   boundary when at least ``zvc_min_dims`` dimensions cross zero within ``zvc_window`` frames
   centred on it; each run of consecutive candidate frames gives one boundary, at its frame of
   least E. This is the multi-DOF form of Fod et al.'s ZVC; the co-occurrence window and the
   least-E placement are choices made here (the source has four joint angles of one arm, this
   harness 84 marker coordinates, where single crossings are everywhere). Then the threshold on
   the sum: a segment whose mean E is at most ``thr`` is motionless (its crossings are noise) and
   is merged into its neighbour, as are segments shorter than ``min_length`` frames (merge into
   the neighbour with the larger mean E, shortest segment first).

The threshold values Fod et al. used are not reproduced; the defaults are documented in
conf/segmenter/velocity.yaml and were not tuned on any reference segmentation.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.signal import butter, filtfilt

from pipeline.segmenters._common import (
    change_points,
    check_choice,
    MAX_COMPONENTS,
    MAX_FRAMES,
    check_int,
    check_positive,
    merge_runs,
    merge_short_runs,
    runs,
)
from pipeline.segmenters.base import Segmenter

#: A Butterworth low-pass of a higher order rings and is numerically unstable in (b, a) form.
MAX_FILTER_ORDER = 20
#: A cut-off above a megahertz is above the Nyquist frequency of any motion capture.
MAX_RATE_HZ = 1e6


class VelocitySegmenter(Segmenter):
    """Segment where the low-passed summed squared velocity rests, or at zero-velocity crossings.

    Parameters
    ----------
    method : {"msv", "zvc"}
        ``"msv"``: rests of the summed squared velocity E below the threshold; ``"zvc"``:
        multi-dimension zero-velocity crossings, motionless segments merged (module docstring).
    cutoff_hz : float or None
        Cut-off of the Butterworth low-pass filter in Hz; must be below fps / 2. ``None``: no filter.
    above_nyquist : {"skip", "error"}
        What a cut-off at or above fps / 2 does: ``"skip"`` (default) fits without the filter (a
        sampled signal holds nothing above fps / 2, so there is nothing to remove) and sets
        ``filtered_ = False``, so one config serves data at 25 Hz and at 10 Hz; ``"error"`` raises.
    filter_order : int
        Order of the Butterworth filter (applied twice by ``filtfilt``: the effective order doubles).
    threshold_mode : {"mean", "quantile"}
        ``"mean"``: ``thr = threshold * mean(E)``; ``"quantile"``: ``thr = quantile(E, threshold)``.
    threshold : float
        The multiple of the mean (> 0) or the quantile (in (0, 1)).
    min_length : int
        Shortest segment kept, in frames (shorter runs/segments are merged into a neighbour).
    boundary_at : {"crossings", "rest_minimum"}
        ``method="msv"`` only: boundaries where E crosses the threshold (both ends of every rest),
        or one boundary per interior rest at its least-E frame.
    zvc_min_dims : int or float
        ``method="zvc"`` only: how many zero crossings (over all dimensions) must fall in the
        window; a float in (0, 1) is a fraction of the number of dimensions (rounded up). Fod et
        al.'s four arm angles need several at once; TUM Kitchen's 84 marker coordinates have
        ~7 crossings at any frame of 0-0 after filtering, hence a fraction by default.
    zvc_window : int
        ``method="zvc"`` only: width in frames of the window in which those crossings must fall
        (odd; 1 means the same frame).

    Attributes
    ----------
    boundaries_ : ndarray of int
        Interior change points.
    threshold_value_ : float
        The absolute threshold on E used (units of X^2 per s^2).
    energy_ : ndarray of shape (n_frames,)
        E(t), the summed squared velocity of the filtered motion.
    segment_details_ : pandas.DataFrame
        One row per segment: ``mean_energy`` and, for ``msv``, ``moving`` (True for movements).
    """

    name = "velocity"

    def __init__(
        self,
        method: str = "msv",
        cutoff_hz: float | None = 6.0,
        above_nyquist: str = "skip",
        filter_order: int = 2,
        threshold_mode: str = "mean",
        threshold: float = 0.1,
        min_length: int = 3,
        boundary_at: str = "crossings",
        zvc_min_dims: int | float = 0.25,
        zvc_window: int = 3,
    ):
        self.method = method
        self.cutoff_hz = cutoff_hz
        self.above_nyquist = above_nyquist
        self.filter_order = filter_order
        self.threshold_mode = threshold_mode
        self.threshold = threshold
        self.min_length = min_length
        self.boundary_at = boundary_at
        self.zvc_min_dims = zvc_min_dims
        self.zvc_window = zvc_window

    def check_params(self) -> None:
        check_choice(self, "method", self.method, {"msv", "zvc"})
        check_choice(self, "threshold_mode", self.threshold_mode, {"mean", "quantile"})
        check_choice(self, "boundary_at", self.boundary_at, {"crossings", "rest_minimum"})
        check_positive(self, "threshold", self.threshold)
        if self.threshold_mode == "quantile" and not self.threshold < 1:
            raise ValueError(f"VelocitySegmenter: threshold as a quantile must lie in (0, 1), got {self.threshold!r}")
        check_int(self, "min_length", self.min_length, 1, MAX_FRAMES, "frames")
        check_int(self, "filter_order", self.filter_order, 1, MAX_FILTER_ORDER, "of the Butterworth filter")
        if isinstance(self.zvc_min_dims, float):
            if not 0.0 < self.zvc_min_dims < 1.0:
                raise ValueError(
                    f"VelocitySegmenter: zvc_min_dims as a float is a fraction of the dimensions and must lie "
                    f"in (0, 1), got {self.zvc_min_dims!r}"
                )
        else:
            check_int(self, "zvc_min_dims", self.zvc_min_dims, 1, MAX_COMPONENTS, "dimensions")
        check_int(self, "zvc_window", self.zvc_window, 1, MAX_FRAMES, "frames")
        if self.zvc_window % 2 == 0:
            raise ValueError(f"VelocitySegmenter: zvc_window must be odd (a window centred on a frame), got {self.zvc_window}")
        check_choice(self, "above_nyquist", self.above_nyquist, {"error", "skip"})
        if self.cutoff_hz is not None:
            check_positive(self, "cutoff_hz", self.cutoff_hz, MAX_RATE_HZ, "Hz")

    def _check_rate(self, fps: float) -> None:
        """The check that needs the episode's frame rate: the cut-off below its Nyquist frequency."""
        if self.cutoff_hz is not None and self.cutoff_hz >= fps / 2 and self.above_nyquist == "error":
            raise ValueError(
                f"VelocitySegmenter: cutoff_hz={self.cutoff_hz} must be below the Nyquist frequency "
                f"fps/2 = {fps / 2:g} Hz; lower it or set cutoff_hz: null to skip the filter"
            )

    # -- signal ---------------------------------------------------------------------------------
    def _velocity(self, X: np.ndarray, fps: float) -> np.ndarray:
        self.filtered_ = self.cutoff_hz is not None and self.cutoff_hz < fps / 2
        if self.filtered_:
            b, a = butter(self.filter_order, self.cutoff_hz, btype="low", fs=fps)
            padlen = 3 * max(len(a), len(b))
            if len(X) <= padlen:
                raise ValueError(
                    f"VelocitySegmenter: {len(X)} frames are too few for the order-{self.filter_order} "
                    f"low-pass filter (needs more than {padlen}); lower filter_order or set cutoff_hz: null"
                )
            X = filtfilt(b, a, X, axis=0)
        if len(X) < 2:
            raise ValueError("VelocitySegmenter: at least 2 frames are needed for a velocity")
        return np.gradient(X, axis=0) * fps

    def _fit(self, X, fps, *, reference=None):
        self.check_params()
        self._check_rate(fps)
        V = self._velocity(X, fps)
        E = np.sum(V**2, axis=1)
        if self.threshold_mode == "mean":
            thr = self.threshold * float(E.mean())
        else:
            thr = float(np.quantile(E, self.threshold))
        self.energy_ = E
        self.threshold_value_ = thr
        if self.method == "msv":
            self._fit_msv(E, thr)
        else:
            self._fit_zvc(V, E, thr)

    # -- msv: rests of E below the threshold -------------------------------------------------------
    def _fit_msv(self, E: np.ndarray, thr: float) -> None:
        moving = merge_short_runs(E > thr, self.min_length)
        starts, ends, values = runs(moving)
        if self.boundary_at == "crossings":
            b = starts[1:]
            details = {"moving": values.astype(bool)}
        else:
            interior_rests = [k for k in range(len(starts)) if not values[k] and 0 < k < len(starts) - 1]
            b = np.array([starts[k] + int(np.argmin(E[starts[k]:ends[k]])) for k in interior_rests], dtype=np.int64)
            details = {}
        self.boundaries_ = np.asarray(b, dtype=np.int64)
        self.segment_details_ = pd.DataFrame({"mean_energy": _segment_means(E, self.boundaries_), **details})

    # -- zvc: multi-dimension zero-velocity crossings -------------------------------------------------
    def _fit_zvc(self, V: np.ndarray, E: np.ndarray, thr: float) -> None:
        sign = np.sign(V)
        crossing = np.zeros(V.shape, dtype=bool)
        crossing[1:] = sign[1:] != sign[:-1]
        count = crossing.sum(axis=1)
        if self.zvc_window > 1:
            count = np.convolve(count, np.ones(self.zvc_window, dtype=np.int64), mode="same")
        min_count = self.zvc_min_dims
        if isinstance(min_count, float):
            min_count = max(1, int(np.ceil(min_count * V.shape[1])))
        candidate = count >= min_count
        c_starts, c_ends, c_values = runs(candidate)
        b = [s + int(np.argmin(E[s:e])) for s, e, v in zip(c_starts, c_ends, c_values) if v]
        b = np.array([x for x in b if 0 < x < len(E)], dtype=np.int64)
        # One label per segment; merging relabels a segment with its neighbour's label.
        seg_id = np.zeros(len(E), dtype=np.int64)
        seg_id[b] = 1
        seg_id = np.cumsum(seg_id)
        choose = _more_moving_neighbour(E)

        def least_moving_if_motionless(starts, ends):
            means = np.array([E[s:e].mean() for s, e in zip(starts, ends)])
            k = int(np.argmin(means))
            return k if means[k] <= thr else None

        seg_id = merge_runs(seg_id, least_moving_if_motionless, choose)
        seg_id = merge_short_runs(seg_id, self.min_length, choose)
        self.boundaries_ = change_points(seg_id)
        self.segment_details_ = pd.DataFrame({"mean_energy": _segment_means(E, self.boundaries_)})


def _segment_means(E: np.ndarray, boundaries: np.ndarray) -> list[float]:
    edges = np.r_[0, boundaries, len(E)]
    return [float(E[s:e].mean()) for s, e in zip(edges[:-1], edges[1:])]


def _more_moving_neighbour(E: np.ndarray):
    """A chooser for :func:`merge_runs`: join the neighbouring segment of larger mean E."""

    def choose(run, left, right, left_label, right_label) -> bool:
        return E[left[0]:left[1]].mean() >= E[right[0]:right[1]].mean()

    return choose
