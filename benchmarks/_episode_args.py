"""The command-line arguments the sweep benchmarks share: the D' range and the data mirror, and
episode 0-0 loaded from it (the benchmarks are scripts: this module sits beside them)."""

from __future__ import annotations

import os
from pathlib import Path

PROJECT = Path(__file__).resolve().parent.parent


def add_episode_arguments(parser) -> None:
    """``--dims lo:hi`` (inclusive; default the ratio range [0.9, 1.0]) and ``--mirror``."""
    parser.add_argument("--dims", default=None, help="D' range lo:hi inclusive (default: the ratio range [0.9, 1.0])")
    parser.add_argument("--mirror", default=os.environ.get("TUMBENCH_DATA_MIRROR", str(PROJECT.parent / "shared" / "data")))


def dims_and_motion(args):
    """The D' list of ``--dims`` (None = the segmenter's ratio range) and the motion of TUM 0-0."""
    from pipeline.datasets import load_episode

    dims = None
    if args.dims:
        lo, hi = (int(v) for v in args.dims.split(":"))
        dims = list(range(lo, hi + 1))
    return dims, load_episode("tum_kitchen", "0-0", mirror=str(args.mirror)).X
