"""Evaluate stage: compare a segmentation with the episode's reference segments, beside chance."""

from __future__ import annotations

import logging
import math

from evaluation.controls import (DEFAULT_DRAWS, DEFAULT_LEVEL, DEFAULT_MAX_STANDARD_ERROR, chance_controls,
                                 control_fields, similarity_metric)
from evaluation.matching import READINGS, match_segments, similarity_curve
from evaluation.metrics import boundary_scores, hausdorff_distance, segment_covering
from evaluation.metrics.registry import computed_metrics, controlled_metrics
from evaluation.segments import ReferenceSegments, Segments

log = logging.getLogger("tumbench")


def check_matching_config(matching_cfg) -> None:
    """Raise a :class:`~pipeline.errors.ConfigError` naming the ``matching.*`` key when a value
    cannot work: the checks of the one validation pass (:func:`pipeline.validation.check_matching`).
    Cheap: run it before any fit."""
    from pipeline.validation import check_matching

    check_matching(matching_cfg)


def evaluate_segmentation(reference: ReferenceSegments, predicted: Segments, matching_cfg) -> dict:
    """Every metric of one (episode, segmentation), each beside its chance level.

    At the configured tolerance: similarity under the headline reading ``matching.reading``
    (fields ``similarity``, ``n_similar``, offsets, ``matched_pairs``) and under every reading
    (``similarity_<reading>``, ``n_similar_<reading>``); boundary precision/recall/F1 at
    ``boundary_margin``; covering; Hausdorff. For every controlled metric ``m`` (each
    ``similarity_<reading>``, the headline ``similarity``, ``boundary_f1``, ``covering``,
    ``hausdorff``, lower is better): the
    fields of :func:`evaluation.controls.control_fields` (``uniform_<m>``,
    ``random_<m>_mean|low|high|se``, ``<m>_lift``, ``<m>_p_value``), and ``chance_draws`` (the
    draws used: ``matching.chance.draws``, more where a standard error at the configured
    tolerance was not below ``matching.chance.max_standard_error``), ``chance_level``,
    ``chance_seed``.

    ``curve``: a row per (rule of ``curve_rules``, reading of ``curve_readings``, tolerance of
    ``tolerances``), default every reading under the configured rule; rows of the configured
    rule also carry that reading's controls (``uniform_similarity``, ``random_similarity_*``,
    ``similarity_lift``, ``similarity_p_value``).

    Similarity counts the kept reference segments (short ones dropped); boundary scores,
    covering and Hausdorff compare against the full reference partition's change points. Cheap
    (well under a second with 1000 draws): never cached, so a tolerance ablation reuses the
    fitted segmentation and only re-runs this.
    """
    check_matching_config(matching_cfg)
    tau = int(matching_cfg.tolerance)
    rule = str(matching_cfg.rule)
    reading = str(matching_cfg.get("reading") or READINGS[0])
    margin = tau if matching_cfg.get("boundary_margin") is None else int(matching_cfg.boundary_margin)
    tolerances = [int(t) for t in matching_cfg.tolerances]
    chance = matching_cfg.get("chance") or {}
    draws = int(chance.get("draws", DEFAULT_DRAWS))
    level = float(chance.get("level", DEFAULT_LEVEL))
    seed = int(chance.get("seed", 0) or 0)
    max_se = chance.get("max_standard_error", DEFAULT_MAX_STANDARD_ERROR)

    matches = {r: match_segments(reference.kept, predicted, tau, rule, r) for r in READINGS}
    m = matches[reading]
    bs = boundary_scores(reference.all.boundaries, predicted.boundaries, margin)
    covering = segment_covering(reference.all, predicted)
    record = {
        "tolerance": tau,
        "rule": rule,
        "reading": reading,
        "n_predicted": len(predicted),
        "n_similar": m.n_similar,
        "similarity": m.similarity,
        "mean_offset": m.mean_offset,
        "mean_start_offset": m.mean_start_offset,
        "mean_end_offset": m.mean_end_offset,
        "boundary_margin": margin,
        "boundary_precision": bs.precision,
        "boundary_recall": bs.recall,
        "boundary_f1": bs.f1,
        "covering": covering,
        "hausdorff": hausdorff_distance(reference.all.boundaries, predicted.boundaries),
        "matched_pairs": m.pairs.tolist(),
    }
    for r, mr in matches.items():
        record[f"n_similar_{r}"] = mr.n_similar
        record[similarity_metric(r)] = mr.similarity
    for metric in computed_metrics():  # every registered metric with a function of its own
        record[metric.name] = metric.compute(reference, predicted)

    controls = None
    if len(predicted) and predicted.n_frames:
        controls = chance_controls(reference, predicted, tolerance=tau, tolerances=tolerances, margin=margin,
                                   rule=rule, readings=READINGS, n_draws=draws, random_state=seed, level=level,
                                   max_standard_error=max_se)
        record.update(chance_draws=controls.n_draws, chance_level=level, chance_seed=seed)
        # Every controlled metric but the headline similarity, whose controls are its reading's.
        controlled = [c for c in controlled_metrics() if c.name != "similarity"]
        for metric in controlled:
            record.update(_control_record(metric.name, controls.summary(metric.name, record[metric.name])))
        record.update(_control_record("similarity", controls.summary(similarity_metric(reading), m.similarity)))
        # The standard-error cap is in points of a fraction (not frames: not the Hausdorff distance).
        ses = [record[control_fields(c.name)["se"]] for c in controlled if c.unit == "fraction"]
        se = max((x for x in ses if x is not None and not math.isnan(x)), default=0.0)
        if max_se and controls.n_draws > 1 and se >= max_se:  # only when capped at MAX_DRAWS
            log.warning("a random control's mean has a standard error of %.2f points (>= %.2f) after %d draws "
                        "(the cap)", 100 * se, 100 * max_se, controls.n_draws)

    curve_rules = list(matching_cfg.get("curve_rules") or [rule])
    curve_readings = list(matching_cfg.get("curve_readings") or READINGS)
    curve = []
    for cr in curve_rules:
        for creading in curve_readings:
            rows = similarity_curve(reference.kept, predicted, tolerances, cr, creading).to_dict(orient="records")
            bands = controls.curve_summary(creading, [row["similarity"] for row in rows]) \
                if controls is not None and cr == rule else [None] * len(rows)
            for row, band in zip(rows, bands):
                row.update(rule=cr, reading=creading)
                if band is not None:
                    row.update(_control_record("similarity", band))
                curve.append(row)
    record["curve"] = curve
    return record


def _control_record(metric: str, summary: dict) -> dict:
    names = control_fields(metric)
    return {names[k]: summary[k] for k in names}


def reference_columns(reference: ReferenceSegments) -> dict:
    return {
        "n_reference_all": len(reference.all),
        "n_reference_short": reference.n_short,
        "n_reference": len(reference.kept),
        "reference_streams": reference.streams,
        "min_reference_length": reference.min_length,
    }
