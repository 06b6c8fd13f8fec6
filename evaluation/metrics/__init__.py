"""Segmentation metrics: change-point precision/recall/F1 at a margin (ours, optimal; and
TCPDBench's), segment covering,
Hausdorff distance, and the difference in segment counts. Each function's docstring states its
definition and its source."""

from evaluation.metrics.boundary import BoundaryScores, boundary_scores, count_difference
from evaluation.metrics.covering import segment_covering
from evaluation.metrics.hausdorff import hausdorff_distance
from evaluation.metrics.tcpdbench import TcpdbenchF1, tcpdbench_f1

__all__ = ["BoundaryScores", "boundary_scores", "count_difference", "segment_covering", "hausdorff_distance",
           "TcpdbenchF1", "tcpdbench_f1"]
