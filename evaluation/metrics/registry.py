"""The metric registry: every scalar a run record holds, declared once.

Each :class:`Metric` says what a record field is (label, unit, decimals), how it aggregates over
episodes, whether higher is better, under which key MLflow logs it, and where it is shown
(``results.csv``, the leaderboard, the report's table of other metrics). The evaluate stage,
the report, the sweep's aggregate, tracking and the leaderboard all read :data:`METRICS`, so a
new metric is one function plus one entry: a :class:`Metric` with ``compute`` set, added to
:data:`METRICS` here (or passed to :func:`register` from any module imported before the run).

Where the value comes from (``source``):

``evaluation``
    the evaluate stage; a metric with ``compute`` is computed there as
    ``compute(reference, predicted)`` (:class:`~evaluation.segments.ReferenceSegments`,
    :class:`~evaluation.segments.Segments`); the built-in matching metrics are computed together
    (one match gives several fields), by :func:`pipeline.stages.evaluate.evaluate_segmentation`.
``segmenter``
    the fitted segmenter's own summary (``Segmenter.run_summary``), e.g. the paper's method's
    D' and K; a segmenter without the quantity leaves the field out.
``run``
    the runner (frames of the episode, the fit's runtime).

A ``controlled`` metric also has the chance controls of :func:`evaluation.controls.control_fields`
(``uniform_<m>``, ``random_<m>_mean|low|high|se``, ``<m>_lift``, ``<m>_p_value``), computed by
:func:`evaluation.controls.chance_controls` (which knows how to score random splits on it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from evaluation.controls import control_fields, similarity_metric
from evaluation.matching import READINGS

#: Units of a metric: how its numbers are written.
UNITS = ("count", "fraction", "frames", "seconds", "ratio")
#: How a metric aggregates over episodes (the leaderboard, an MLflow parent run's ``mean.<m>``).
AGGREGATES = ("mean",)
#: What the leaderboard may show of a metric: ours and, for a controlled metric, its controls.
LEADERBOARD_PARTS = ("ours", "uniform", "mean", "lift")
SOURCES = ("evaluation", "segmenter", "run")


@dataclass(frozen=True)
class Metric:
    """One scalar field of a run record.

    Parameters
    ----------
    name : str
        The record's key and the column of ``results.csv``.
    label : str
        Human name, for tables.
    unit : str
        One of :data:`UNITS`; a ``count`` is written as an integer.
    decimals : int
        Decimals in Markdown tables.
    higher_is_better : bool or None
        None for a quantity that is not a score (a count, a runtime).
    aggregate : str
        How it aggregates over episodes (:data:`AGGREGATES`).
    mlflow_key : str or None
        The metric's key in MLflow; ``""`` (default) = ``name``; None = not logged. Its controls
        are logged under it (:data:`MLFLOW_CONTROL_KEYS`), in the units of :func:`mlflow_value`.
    results : bool
        A column of ``results.csv`` (and of a sweep's ``sweep_results.csv``).
    leaderboard : tuple of str
        What the leaderboard shows of it (:data:`LEADERBOARD_PARTS`); empty = not shown.
    report : bool
        A row of the report's table of metrics beside their controls.
    controlled : bool
        Has chance controls (see the module docstring).
    compute : callable, optional
        ``compute(reference, predicted) -> float`` for a metric the evaluate stage computes on its own.
    source : str
        Where the value comes from (:data:`SOURCES`).
    """

    name: str
    label: str
    unit: str
    decimals: int
    higher_is_better: bool | None = None
    aggregate: str = "mean"
    mlflow_key: str | None = ""
    results: bool = True
    leaderboard: tuple[str, ...] = ()
    report: bool = False
    controlled: bool = False
    compute: Callable | None = field(default=None, compare=False)
    source: str = "evaluation"

    def __post_init__(self):
        for what, value, allowed in (("unit", self.unit, UNITS), ("aggregate", self.aggregate, AGGREGATES),
                                     ("source", self.source, SOURCES)):
            if value not in allowed:
                raise ValueError(f"metric {self.name!r}: {what}={value!r} is not one of {', '.join(allowed)}")
        bad = set(self.leaderboard) - set(LEADERBOARD_PARTS)
        if bad or (not self.controlled and set(self.leaderboard) - {"ours"}):
            raise ValueError(f"metric {self.name!r}: leaderboard={self.leaderboard!r}; parts are "
                             f"{', '.join(LEADERBOARD_PARTS)}, and only a controlled metric has controls")
        if self.compute is not None and self.source != "evaluation":
            raise ValueError(f"metric {self.name!r}: compute is for source='evaluation'")
        if self.mlflow_key == "":
            object.__setattr__(self, "mlflow_key", self.name)

    def fields(self) -> dict[str, str]:
        """The record fields of this metric: ``ours`` and, if controlled, every control field."""
        return {"ours": self.name, **(control_fields(self.name) if self.controlled else {})}


def _readings() -> list[Metric]:
    out = [Metric(f"n_similar_{r}", f"similar segments ({r})", "count", 0) for r in READINGS]
    out += [Metric(similarity_metric(r), f"similarity ({r})", "fraction", 4, True, controlled=True) for r in READINGS]
    return out


def _count_difference(reference, predicted) -> int:
    from evaluation.metrics.boundary import count_difference

    # Against the full reference partition, as boundary F1, covering and Hausdorff.
    return count_difference(len(reference.all), len(predicted))


def _f1_tcpdbench(reference, predicted) -> float:
    from evaluation.metrics.tcpdbench import TCPDBENCH_MARGIN, tcpdbench_f1

    # One annotator: the full reference partition's change points, as boundary F1 and covering.
    return tcpdbench_f1([reference.all.boundaries], predicted.boundaries, predicted.n_frames,
                        TCPDBENCH_MARGIN).f1


#: Every metric, in the order of ``results.csv``.
METRICS: dict[str, Metric] = {m.name: m for m in [
    Metric("frames", "frames", "count", 0, source="run"),
    Metric("n_dims", "dimensions the segmenter used (D')", "count", 0, source="segmenter"),
    Metric("cumulative_ratio", "cumulative eigenvalue ratio", "ratio", 3, source="segmenter"),
    Metric("n_components", "mixture components or states (K)", "count", 0, source="segmenter"),
    Metric("n_never_dominant", "components never dominant", "count", 0, results=False, source="segmenter"),
    Metric("n_dims_at_k_cap", "D' where the K cap, not BIC, set K", "count", 0, results=False, source="segmenter"),
    Metric("n_dims_tried", "D' tried", "count", 0, results=False, source="segmenter"),
    # Where the paper's method's (D', K) fits came from: the fit store, the per-D' sweep cache, or EM.
    Metric("n_fits", "EM fits the sweep needed", "count", 0, source="segmenter"),
    Metric("n_fits_from_store", "fits read from the fit store", "count", 0, source="segmenter"),
    Metric("n_fits_from_sweep_cache", "fits read from the per-D' sweep cache", "count", 0, source="segmenter"),
    Metric("n_fits_computed", "fits computed", "count", 0, source="segmenter"),
    Metric("n_segments", "segments predicted", "count", 0, leaderboard=("ours",), source="segmenter"),
    Metric("n_reference_all", "reference segments", "count", 0),
    Metric("n_reference_short", "short reference segments", "count", 0),
    Metric("n_reference", "reference segments counted (short ones dropped)", "count", 0, leaderboard=("ours",)),
    Metric("n_predicted", "predicted segments matched against", "count", 0, results=False),
    Metric("n_similar", "similar segments", "count", 0),
    Metric("similarity", "similarity", "fraction", 4, True, controlled=True,
           leaderboard=("ours", "uniform", "mean", "lift")),
    Metric("mean_offset", "mean offset of similar pairs (frames)", "frames", 2, False),
    Metric("mean_start_offset", "mean start offset (frames)", "frames", 2, False, results=False),
    Metric("mean_end_offset", "mean end offset (frames)", "frames", 2, False, results=False),
    Metric("boundary_f1", "boundary F1", "fraction", 3, True, controlled=True, report=True,
           leaderboard=("ours", "lift")),
    # TCPDBench's F1 (van den Burg & Williams 2020): 0 added to both sets, greedy matching, margin 5
    # samples whatever matching.boundary_margin says (evaluation/metrics/tcpdbench.py).
    Metric("f1_tcpdbench", "F1 as TCPDBench (margin 5, change point 0 counted)", "fraction", 3, True,
           leaderboard=("ours",), compute=_f1_tcpdbench),
    Metric("boundary_precision", "boundary precision", "fraction", 3, True),
    Metric("boundary_recall", "boundary recall", "fraction", 3, True),
    Metric("covering", "covering", "fraction", 3, True, controlled=True, report=True, leaderboard=("ours", "lift")),
    Metric("hausdorff", "Hausdorff distance (frames)", "frames", 1, False, controlled=True, report=True),
    Metric("count_difference", "segments predicted - reference", "count", 0, None, report=True,
           leaderboard=("ours",), compute=_count_difference),
    *_readings(),
    Metric("chance_draws", "random draws of the chance controls", "count", 0),
    Metric("runtime_s", "runtime (s)", "seconds", 1, False, leaderboard=("ours",), source="run"),
]}


def register(metric: Metric) -> Metric:
    """Add ``metric`` to :data:`METRICS` (a name already there is an error); returns it."""
    if metric.name in METRICS:
        raise ValueError(f"metric {metric.name!r} is already registered")
    METRICS[metric.name] = metric
    return metric


def controlled_metrics() -> list[Metric]:
    return [m for m in METRICS.values() if m.controlled]


def computed_metrics() -> list[Metric]:
    return [m for m in METRICS.values() if m.compute is not None]


#: Where a control of a metric is logged in MLflow, under the metric's own key: ``similarity`` is
#: ours, ``similarity/lift`` and ``similarity/chance.mean`` its controls. The ``/`` puts them in a
#: section of their own in MLflow's charts and sorts them right after the headline in its column
#: picker (before ``similarity_averaged``), where the record's ``random_similarity_mean`` sorted first.
MLFLOW_CONTROL_KEYS = {"uniform": "chance.uniform", "mean": "chance.mean", "low": "chance.low",
                       "high": "chance.high", "se": "chance.se", "lift": "lift", "p_value": "p_value"}


def mlflow_fields() -> dict[str, tuple[str, Metric, str]]:
    """Record field -> (its MLflow key, its metric, its part: ``ours`` or a control) of every
    logged metric and control field, in registry order (the names of :data:`MLFLOW_CONTROL_KEYS`)."""
    out = {}
    for m in METRICS.values():
        if m.mlflow_key is not None:
            for part, f in m.fields().items():
                out[f] = (m.mlflow_key if part == "ours" else f"{m.mlflow_key}/{MLFLOW_CONTROL_KEYS[part]}", m, part)
    return out


def mlflow_keys() -> dict[str, str]:
    """Record field -> MLflow key of every logged metric and control field, in registry order."""
    return {f: key for f, (key, _, _) in mlflow_fields().items()}


def mlflow_value(metric: Metric, part: str, value: float) -> float:
    """``value`` as MLflow shows it, in the reports' units: a fraction (ours, its chance levels and
    interval, its lift in points) in percent to 2 decimals, as every report writes similarity and
    TSSB writes covering; a p-value to 4 significant digits; any other unit to the metric's
    ``decimals``, and at least 2 (a parent run's mean of a count). The record keeps the full value."""
    value = float(value)
    if part == "p_value":
        return float(f"{value:.4g}")
    if metric.unit == "fraction":
        return round(100.0 * value, 2)
    return round(value, max(metric.decimals, 2))


def leaderboard_columns() -> list[str]:
    """The record fields the leaderboard averages, in registry order."""
    return [m.fields()[part] for m in METRICS.values() for part in LEADERBOARD_PARTS if part in m.leaderboard]


def report_metrics() -> list[Metric]:
    """The metrics of the report's table of metrics beside their controls."""
    return [m for m in METRICS.values() if m.report]


def is_count(column: str) -> bool:
    """True when ``column`` is a registered metric counted in whole units."""
    m = METRICS.get(column)
    return m is not None and m.unit == "count"
