"""Shared figure plumbing: the Agg backend and atomic PNG writes."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pipeline.atomic import atomic_write_bytes  # noqa: E402


def save_figure(fig, path, dpi: int = 120) -> Path:
    """Render ``fig`` and write it with :func:`~pipeline.atomic.atomic_write_bytes` (a temporary
    name, then a rename; below a run's folder through its descriptor); close the figure. A figure
    interrupted mid-write never replaces a good one."""
    path = Path(path)
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
    return path
