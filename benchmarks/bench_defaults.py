"""Benchmark: the paper's method on TUM Kitchen 0-0 under the previous defaults (a negligible
noise floor, reg_covar=1e-6 on every variable) and under the principled defaults (noise floor
from probabilistic PCA / the second-difference resolution, time regulariser 1/12 frames^2),
side by side, nothing taken from a store.

With the negligible floor BIC runs to the K cap, most fits are cheap (EM stops after two
iterations at the equal-time-bin start); with the principled floor EM iterates for real. Prints,
for each: wall time, fits, total EM iterations, the selection (D', K), the cap-bound D' count, and
the ratio of the wall times. Timings are wall clock on a shared machine: the load average is
printed beside them.

Usage::

    .venv/bin/python benchmarks/bench_defaults.py [--dims 2:84] [--n-jobs 2] [--mirror DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

PROJECT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(PROJECT))

from _episode_args import add_episode_arguments, dims_and_motion  # noqa: E402

from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter  # noqa: E402

PREVIOUS = dict(reg_covar=1e-6, time_reg_covar=None)


def run(X, dims, n_jobs, **params):
    start = time.perf_counter()
    seg = PcaBicGmmSegmenter(n_dims=dims, n_jobs=n_jobs, **params).fit(X)
    return seg, time.perf_counter() - start


def describe(label, seg, wall):
    s = seg.sweep_summary_
    return (f"{label}: wall {wall:.1f} s, fits {seg.n_fits_}, EM iterations {int(seg.sweep_['n_iter'].sum())}, "
            f"selected (D'={seg.n_dims_}, K={seg.n_components_}), cap-bound D' {int(s.at_k_max.sum())} of {len(s)}, "
            f"load average {os.getloadavg()[0]:.1f}")


def main(argv=None):

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_episode_arguments(ap)
    ap.add_argument("--n-jobs", type=int, default=2)
    args = ap.parse_args(argv)
    dims, X = dims_and_motion(args)
    print(f"episode 0-0: {X.shape[0]} frames x {X.shape[1]} variables; {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine: timings are noisy)")
    seg_a, wall_a = run(X, dims, args.n_jobs, **PREVIOUS)
    print(describe("(a) previous defaults, reg_covar=1e-6 everywhere", seg_a, wall_a))
    seg_b, wall_b = run(X, dims, args.n_jobs)
    print(describe("(b) principled defaults", seg_b, wall_b))
    print(f"ratio (b)/(a): {wall_b / wall_a:.1f}x slower")


if __name__ == "__main__":
    main()
