"""The segmenter interface: an N x D array and its frame rate in, segment boundaries out."""

from __future__ import annotations

import inspect
import warnings

import numpy as np

from evaluation.segments import Segments
from pipeline import renamed
from pipeline.renamed import RENAMED

__all__ = ["Segmenter", "RENAMED"]


class Segmenter:
    """Base class of every segmenter, with scikit-learn's estimator habits.

    ``__init__`` only stores its keyword arguments as attributes of the same name; all work
    happens in :meth:`fit`, which returns ``self``; everything learned ends in ``_``.

    A subclass implements :meth:`_fit` and sets at least ``boundaries_`` there:

    - ``boundaries_`` : int array, sorted interior change points in ``(0, n_frames)``; frame
      ``b`` is the first frame of a new segment (segments are half-open ``[start, end)``, see
      :mod:`evaluation`).

    and optionally

    - ``segment_details_`` : pandas.DataFrame with one row per segment (e.g. the Gaussian
      index of a basis skill), in segment order.

    Attributes set by :meth:`fit` for every segmenter: ``n_frames_``, ``n_features_in_``,
    ``fps_``.

    What the harness asks of a fitted segmenter, each with a default here (override to add):

    - :meth:`run_summary`: the scalars its run record holds (segments, D', K, ...);
    - :meth:`report_figures`: its own figures in the episode's report folder;
    - :meth:`report_notes`: its own sentences in the episode's section of the report;
    - :attr:`result_invariant_params`: parameters that never change the result (left out of the
      stage cache's key);
    - :meth:`check_params`: the parameter checks that need no data, which a run makes before
      any work;
    - :meth:`prepare`: one-off work a fit would otherwise repeat in every forked child (e.g.
      compiling), done once in the harness's own process before its first fit there.

    A parameter that is renamed keeps its old name for a while (:attr:`renamed_params`), so
    configs and scripts written with it keep working and say what to write instead.
    """

    #: Short name used in tables and MLflow; subclasses override.
    name: str = "segmenter"
    #: True only for oracle baselines that read the reference segmentation in ``fit``; the
    #: harness passes the reference (and keys its cache on it) only to those.
    uses_reference: bool = False
    #: Parameters that change where or how fast the work runs, never its result (e.g. ``n_jobs``):
    #: the stage cache leaves them out of its key, so a fit made with 2 workers serves a run that
    #: asks for 1.
    result_invariant_params: tuple[str, ...] = ()
    #: Renamed parameters, old name -> new name. The old name stays a constructor parameter with
    #: the default :data:`RENAMED` (and a key of the class's YAML), so configs and scripts written
    #: with it keep working: a value given under it is used as the new one, with a FutureWarning
    #: from :meth:`fit` and a warning before any work in a run (:meth:`renamed_param_messages`).
    renamed_params: dict[str, str] = {}
    #: Fitted attributes that :meth:`run_summary` reports when a subclass sets them to a scalar:
    #: attribute -> record field (a metric of :data:`evaluation.metrics.registry.METRICS`).
    summary_attributes = {"n_dims_": "n_dims", "cumulative_ratio_": "cumulative_ratio",
                          "n_components_": "n_components", "n_never_dominant_": "n_never_dominant"}

    def fit(self, X, fps: float = 25.0, *, reference=None):
        """Segment one demonstration.

        Parameters
        ----------
        X : array-like of shape (n_frames, n_features) or Episode
            The motion. An :class:`~pipeline.episode.Episode` is accepted and its ``X`` used.
        fps : float
            Frames per second (ignored when ``X`` is an Episode: its own rate is used).
        reference : Segments, optional
            The reference segmentation. Only oracle baselines (e.g. uniform segmentation with as
            many segments as the reference) may read it; every other segmenter ignores it.

        Returns
        -------
        self
        """
        names = None
        if hasattr(X, "X") and hasattr(X, "fps"):
            fps = X.fps
            names = None if X.motion is None else list(X.motion.columns)
            X = X.X
        elif hasattr(X, "columns"):  # a DataFrame: keep its column names, as scikit-learn does
            names = list(X.columns)
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2:
            raise ValueError(f"X must be 2-D (n_frames, n_features), got shape {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("X contains NaN or inf")
        self.n_frames_, self.n_features_in_ = X.shape
        if names is not None:
            self.feature_names_in_ = np.asarray([str(c) for c in names], dtype=object)
        self.fps_ = float(fps)
        for message in self.renamed_param_messages():
            warnings.warn(message, FutureWarning, stacklevel=2)
        self._fit(X, self.fps_, reference=reference)
        b = np.unique(np.asarray(self.boundaries_, dtype=np.int64))
        self.boundaries_ = b[(b > 0) & (b < self.n_frames_)]
        return self

    def _fit(self, X: np.ndarray, fps: float, *, reference=None) -> None:  # pragma: no cover
        raise NotImplementedError

    def check_params(self) -> None:
        """Raise ValueError for a parameter value that cannot work whatever the data. A run calls
        it while validating its settings, before any work; checks that need the data (its
        length, its frame rate) stay in :meth:`fit`. Nothing to check by default."""

    def prepare(self) -> None:
        """Do, in this process, the one-off work every fit would otherwise repeat. The harness
        fits in a forked child that ends with the fit, so what a fit compiles or loads is lost
        with it; the harness calls this in its own process before forking, and the children
        inherit the result. Must not change any result. Nothing by default."""

    def check_fitted_state(self, fitted: dict, n_frames: int) -> None:
        """Raise ``ValueError`` when ``fitted`` (the learned attributes of a fit of this segmenter
        on ``n_frames`` frames, as a cache stores them) is not one a fit could have made: the
        harness calls it on a stage-cache entry before it uses one, after checking that every
        number is finite and the boundaries are the record's. A subclass whose attributes derive
        from others recomputes them and compares (shapes, positive definite covariances, the
        segmentation they give). Nothing more to check by default."""

    # -- results ------------------------------------------------------------------------------
    @property
    def segments_(self) -> Segments:
        """The fitted segmentation: segments tiling ``[0, n_frames_)``."""
        return Segments.from_boundaries(self.boundaries_, self.n_frames_)

    def fit_predict(self, X, fps: float = 25.0, **kw) -> Segments:
        return self.fit(X, fps, **kw).segments_

    # -- what the harness reads of a fitted segmenter -------------------------------------------
    def run_summary(self) -> dict:
        """Scalars of this fit for its run record, tables and MLflow: ``n_segments`` and every
        attribute of :attr:`summary_attributes` the fit set to a scalar. Keys are metrics of the
        registry (:mod:`evaluation.metrics.registry`, source ``segmenter``); a subclass extends
        the dict (``{**super().run_summary(), ...}``)."""
        out = {"n_segments": int(len(self.boundaries_) + 1)}
        for attr, key in self.summary_attributes.items():
            v = getattr(self, attr, None)
            if v is not None and np.isscalar(v):
                out[key] = v.item() if hasattr(v, "item") else v
        return out

    def report_figures(self, out_dir, dpi: int = 120) -> list:
        """Write this fit's own figures into ``out_dir``; returns their paths (none by default)."""
        return []

    def report_notes(self) -> list[str]:
        """Sentences (Markdown) about this fit for its episode's section of the report (none by default)."""
        return []

    # -- renamed parameters ------------------------------------------------------------------------
    def _renamed(self) -> dict[str, tuple[object, str | None]]:
        """New name -> (the value to use, the warning to give or None) of every renamed parameter
        (:func:`pipeline.renamed.resolve`). Raises ValueError when both names are given."""
        defaults = {p.name: p.default for p in inspect.signature(type(self).__init__).parameters.values()}
        return {new: renamed.resolve(type(self).__name__, old, getattr(self, old, RENAMED), new, getattr(self, new),
                                     defaults.get(new), key_prefix="segmenter.")
                for old, new in self.renamed_params.items()}

    def renamed_param_messages(self) -> list[str]:
        """One sentence per renamed parameter given under its old name (none when every value is
        given under its current name). Raises ValueError when both names are given."""
        return [message for _, message in self._renamed().values() if message]

    def _param(self, name: str):
        """The value of parameter ``name``, or of its old name when that was given (see
        :attr:`renamed_params`; :meth:`fit` has warned about it)."""
        value = self._renamed().get(name)
        return getattr(self, name) if value is None else value[0]

    # -- scikit-learn style parameter access ----------------------------------------------------
    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values() if p.name != "self" and p.kind != p.VAR_KEYWORD]

    def get_params(self, deep: bool = True) -> dict:
        """The constructor's parameters (scikit-learn's signature, so ``sklearn.base.clone``
        works); ``deep`` also returns ``<param>__<sub>`` of parameters that are estimators."""
        out = {k: getattr(self, k) for k in self._param_names()}
        if deep:
            for k, v in list(out.items()):
                if hasattr(v, "get_params") and not isinstance(v, type):
                    out.update({f"{k}__{sk}": sv for sk, sv in v.get_params().items()})
        return out

    def set_params(self, **params):
        for k, v in params.items():
            if k not in self._param_names():
                raise ValueError(f"{type(self).__name__} has no parameter {k!r}")
            setattr(self, k, v)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params(deep=False).items())
        return f"{type(self).__name__}({args})"
