"""Segment covering (TCPDBench's "cover" metric)."""

from __future__ import annotations

import numpy as np

from evaluation.matching import expand_ranges
from evaluation.segments import Segments


def _check_partition(seg: Segments, name: str, n_frames: int) -> None:
    tiles = (len(seg) > 0 and seg.starts[0] == 0 and seg.ends[-1] == n_frames
             and np.array_equal(seg.starts[1:], seg.ends[:-1]))
    if not tiles:
        raise ValueError(
            f"{name} must tile [0, {n_frames}) without gaps (a partition); it has {len(seg)} segments "
            f"from {seg.starts[:1]} to {seg.ends[-1:]}. Use reference_segments(...).all, not .kept, "
            "or Segments.from_boundaries(boundaries, n_frames)"
        )


def segment_covering(reference: Segments, predicted: Segments) -> float:
    """Covering of the reference partition by the predicted one, in [0, 1].

    Definition (van den Burg & Williams, "An evaluation of change point detection algorithms",
    2020, eq. 2, after Arbelaez et al. 2011): for a reference partition ``G`` and a predicted
    partition ``G'`` of the frames ``[0, T)``,

        C(G', G) = 1/T  sum_{A in G} |A| max_{A' in G'} J(A, A'),   J(A, A') = |A & A'| / |A | A'|.

    Equals 1 only when the partitions are identical. TCPDBench averages this over annotators;
    with one reference it is this single term. Both arguments must tile the same ``[0, T)``.
    """
    n_frames = reference.n_frames
    if predicted.n_frames != n_frames:
        raise ValueError(f"reference covers {n_frames} frames but predicted covers {predicted.n_frames}")
    _check_partition(reference, "reference", n_frames)
    _check_partition(predicted, "predicted", n_frames)
    best = best_jaccard(reference.starts, reference.ends, predicted.starts, predicted.ends)
    return float((reference.lengths * best).sum() / n_frames)


def best_jaccard(ref_starts, ref_ends, pred_starts, pred_ends) -> np.ndarray:
    """For each reference interval, ``max_{A'} J(A, A')`` over the predicted intervals.

    Both sets sorted by start and non-overlapping (several partitions may be laid end to end
    on one axis, as :mod:`evaluation.controls` does for many random draws at once).
    """
    ref_starts, ref_ends = np.asarray(ref_starts), np.asarray(ref_ends)
    pred_starts, pred_ends = np.asarray(pred_starts), np.asarray(pred_ends)
    # Only overlapping intervals have J > 0: those of predicted segments between the one holding
    # a reference's first frame and the one holding its last frame.
    first = np.searchsorted(pred_ends, ref_starts, side="right")
    last = np.searchsorted(pred_starts, ref_ends, side="left")  # one past
    ri, pj = expand_ranges(first, last)
    inter = np.minimum(ref_ends[ri], pred_ends[pj]) - np.maximum(ref_starts[ri], pred_starts[pj])
    union = (ref_ends[ri] - ref_starts[ri]) + (pred_ends[pj] - pred_starts[pj]) - inter
    best = np.zeros(len(ref_starts))
    np.maximum.at(best, ri, inter / union)
    return best
