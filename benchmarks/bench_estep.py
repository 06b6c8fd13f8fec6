"""Benchmark of the E-step: the previous implementation against the current one, side by side.

The previous E-step (kept below as the baseline) summed the squared Mahalanobis terms with
``square(y).reshape(N, K, d).sum(axis=2)`` and took the exponential of every (frame, Gaussian)
pair; the current one (:mod:`pipeline.gmm.em`) sums them with one ``einsum`` and skips the
exponentials that are exactly 0 in float64. Both run the default sweep of TUM Kitchen 0-0 in
this process, one after the other, with ``n_jobs=1``, BLAS limited to one thread, no store or
cache, and EM on its dense path (``time_local=False``: the E-step compared is the dense one;
``profile_sweep.py --dense`` compares the time-local path with it). Prints, for each: fits, EM iterations, CPU and wall time, the selection; then the CPU
ratio (the load-robust number on a shared machine), whether the BIC-optimal K agrees at every D',
and the largest relative difference of any BIC in the sweep table.

Usage::

    .venv/bin/python benchmarks/bench_estep.py [--dims 2:84] [--mirror DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

PROJECT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(PROJECT))

from _episode_args import add_episode_arguments, dims_and_motion  # noqa: E402

from pipeline.gmm import em  # noqa: E402
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter  # noqa: E402


def previous_log_gaussian_density(data, means, covariances):
    """The previous distances: squares summed over the short trailing axis."""
    upper, log_det = em.precision_cholesky(covariances)
    k, d = means.shape
    stacked = np.swapaxes(upper, 0, 1).reshape(d, k * d)
    y = data.X @ stacked - np.einsum("ki,kij->kj", means, upper).reshape(-1)
    maha = np.square(y).reshape(data.n_samples, k, d).sum(axis=2)
    return -0.5 * (data.n_features * em._LOG_2PI + log_det + maha)


def previous_e_step(data, weights, means, covariances):
    """The previous log-sum-exp: the exponential of every (frame, Gaussian) pair."""
    weighted = previous_log_gaussian_density(data, means, covariances) + np.log(weights)
    top = weighted.max(axis=1, keepdims=True)
    p = np.exp(weighted - top)
    total = p.sum(axis=1, keepdims=True)
    log_norm = np.log(total) + top
    return log_norm[:, 0], weighted, p / total


def run(X, dims):
    """The sweep on EM's dense path (``time_local=False``), whose E-step is ``em._e_step``."""
    import functools

    from threadpoolctl import threadpool_limits

    from pipeline.gmm import fit_store

    saved, fit_store.fit_mixture = fit_store.fit_mixture, functools.partial(em.fit_mixture, time_local=False)
    try:
        with threadpool_limits(1):
            cpu, wall = time.thread_time(), time.perf_counter()
            seg = PcaBicGmmSegmenter(n_dims=dims, n_jobs=1, sweep_cache=None, fit_store=None).fit(X)
            return seg, time.thread_time() - cpu, time.perf_counter() - wall
    finally:
        fit_store.fit_mixture = saved


def describe(label, seg, cpu, wall):
    return (f"{label}: fits {seg.n_fits_}, EM iterations {int(seg.sweep_['n_iter'].sum())}, CPU {cpu:.1f} s, "
            f"wall {wall:.1f} s, selected (D'={seg.n_dims_}, K={seg.n_components_}); load average {os.getloadavg()[0]:.1f}")


def main(argv=None):

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_episode_arguments(ap)
    args = ap.parse_args(argv)
    dims, X = dims_and_motion(args)
    print(f"episode 0-0, default settings, n_jobs=1, BLAS 1 thread; {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f}")
    PcaBicGmmSegmenter(n_dims=[2], k_max=4, n_jobs=1).fit(X)  # first-call costs (imports, caches) out of (a)
    current = em._e_step
    em._e_step = previous_e_step
    try:
        old, cpu_old, wall_old = run(X, dims)
    finally:
        em._e_step = current
    print(describe("(a) previous E-step", old, cpu_old, wall_old), flush=True)
    new, cpu_new, wall_new = run(X, dims)
    print(describe("(b) current E-step ", new, cpu_new, wall_new))
    k_old = dict(zip(old.sweep_summary_["n_dims"], old.sweep_summary_["best_K"]))
    k_new = dict(zip(new.sweep_summary_["n_dims"], new.sweep_summary_["best_K"]))
    same_rows = old.sweep_[["n_dims", "K", "n_iter"]].equals(new.sweep_[["n_dims", "K", "n_iter"]])
    rel = np.max(np.abs(old.sweep_["bic"] - new.sweep_["bic"]) / np.abs(old.sweep_["bic"])) if same_rows else np.nan
    print(f"ratio (a)/(b): {cpu_old / cpu_new:.2f}x CPU, {wall_old / wall_new:.2f}x wall; same (D', K) tried and "
          f"iterations: {'yes' if same_rows else 'no'}; same BIC-optimal K at every D': "
          f"{'yes' if k_old == k_new else 'no'}; same selection: "
          f"{'yes' if (old.n_dims_, old.n_components_) == (new.n_dims_, new.n_components_) else 'no'}; "
          f"largest relative BIC difference {rel:.1e}")


if __name__ == "__main__":
    main()
