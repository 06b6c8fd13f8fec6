"""Where the time of the paper's BIC sweep goes: TUM Kitchen episode 0-0 at the default settings.

Runs the default sweep (D' over the ratio range [0.9, 1.0], every EM setting as in
``conf/segmenter/pca_bic_gmm.yaml``) in this process with ``n_jobs=1`` and BLAS limited to one
thread, no store or cache, and charges every second to one of:

- ``cholesky+inverse``: Cholesky factors of the covariances and their triangular inverses;
- ``distances``: the Mahalanobis distances of the frames to the Gaussians (one matrix product
  and the sum of squares: of every pair on the dense path, of each block's band on the
  time-local one), i.e. the E-step's densities less the factorisation;
- ``bounds``: the time-local path's bounds of every (block, Gaussian) pair;
- ``log-sum-exp``: normalising the weighted densities into the per-frame log-likelihood and
  the responsibilities (row maximum, exponentials, sums, logarithm; the time-local path's
  loop over blocks);
- ``m-step``: weights, means and covariances from the responsibilities;
- ``em python``: what is left inside ``fit_mixture`` (the loop, checks, initialisation glue);
- ``sweep python``: what is left of the sweep (PCA, noise floors, the K search, the table).

It then times process start-up, which a run pays outside the sweep: forking the child each fit
runs in, and starting joblib's two loky workers (the ``n_jobs=2`` default). With ``--cprofile``
it also prints cProfile's top functions by own time; with ``--dense`` every fit takes the dense
path (``fit_mixture(time_local=False)``, the reference) instead of the time-local one.

Usage::

    .venv/bin/python benchmarks/profile_sweep.py [--dims 2:84] [--dense] [--cprofile] [--mirror DIR]
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

PROJECT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(PROJECT))

from _episode_args import add_episode_arguments, dims_and_motion  # noqa: E402

from pipeline.gmm import em, fit_store  # noqa: E402
from pipeline.segmenters import pca_bic_gmm  # noqa: E402

#: (module, function name, category): each wrapped function's own time goes to its category.
TIMED = (
    (em, "precision_cholesky", "cholesky+inverse"),
    (em, "_log_density_block", "distances"),
    (em, "_block_bounds", "bounds"),
    (em, "_normalise", "log-sum-exp"),
    (em, "_e_step", "log-sum-exp"),
    (em, "_dense_e_step", "log-sum-exp"),
    (em, "_local_e_step", "log-sum-exp"),
    (em, "m_step", "m-step"),
    (em, "_local_m_step", "m-step"),
    (fit_store, "fit_mixture", "em python"),
)


class OwnTimer:
    """Wraps functions so that each call's CPU time (this thread's: BLAS runs in it, limited to
    one thread) and wall time, less those of wrapped calls inside it, are charged to the
    function's category (nested wrappers subtract themselves from their caller). CPU time is
    what to compare on a loaded machine: wall time there includes waiting for a core."""

    def __init__(self):
        self.own = defaultdict(float)
        self.own_wall = defaultdict(float)
        self.calls = defaultdict(int)
        self._stack: list[list[float]] = []  # [cpu, wall] spent in wrapped children of each open call

    def wrap(self, func, category):
        def timed(*args, **kwargs):
            self._stack.append([0.0, 0.0])
            cpu0, wall0 = time.thread_time(), time.perf_counter()
            try:
                return func(*args, **kwargs)
            finally:
                cpu, wall = time.thread_time() - cpu0, time.perf_counter() - wall0
                children = self._stack.pop()
                self.own[category] += cpu - children[0]
                self.own_wall[category] += wall - children[1]
                self.calls[category] += 1
                if self._stack:
                    self._stack[-1][0] += cpu
                    self._stack[-1][1] += wall
        return timed

    def install(self):
        self._saved = [(mod, name, getattr(mod, name)) for mod, name, _ in TIMED]
        for mod, name, category in TIMED:
            setattr(mod, name, self.wrap(getattr(mod, name), category))

    def uninstall(self):
        for mod, name, func in self._saved:
            setattr(mod, name, func)


def _noop(i):
    return i


def startup_costs() -> dict:
    """Seconds to fork a child and hear back (the segment stage's process per fit), and to start
    two loky workers and run a trivial task on each (joblib's pool, first use in a process)."""
    import multiprocessing as mp

    from joblib import Parallel, delayed
    from joblib.externals.loky import get_reusable_executor

    ctx = mp.get_context("fork")
    start = time.perf_counter()
    proc = ctx.Process(target=_noop, args=(0,))
    proc.start()
    proc.join()
    fork_s = time.perf_counter() - start
    get_reusable_executor().shutdown(wait=True)  # a cold pool, as in the fresh fit child
    start = time.perf_counter()
    Parallel(n_jobs=2)(delayed(_noop)(i) for i in range(2))
    loky_s = time.perf_counter() - start
    return {"fork child": fork_s, "start 2 loky workers": loky_s}


def main(argv=None):
    from threadpoolctl import threadpool_limits


    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_episode_arguments(ap)
    ap.add_argument("--cprofile", action="store_true", help="also print cProfile's top 15 functions by own time")
    ap.add_argument("--dense", action="store_true", help="every fit on the dense path (time_local=False)")
    args = ap.parse_args(argv)
    if args.dense:
        fit_store.fit_mixture = functools.partial(em.fit_mixture, time_local=False)
    dims, X = dims_and_motion(args)
    load_before = os.getloadavg()[0]
    seg = pca_bic_gmm.PcaBicGmmSegmenter(n_dims=dims, n_jobs=1, sweep_cache=None, fit_store=None)
    timer = OwnTimer()
    profiler = None
    if args.cprofile:
        import cProfile

        profiler = cProfile.Profile()
    timer.install()
    try:
        with threadpool_limits(1):
            cpu0, start = time.thread_time(), time.perf_counter()
            if profiler:
                profiler.enable()
            seg.fit(X)
            if profiler:
                profiler.disable()
            wall, cpu = time.perf_counter() - start, time.thread_time() - cpu0
    finally:
        timer.uninstall()
    timer.own["sweep python"] = cpu - sum(timer.own.values())
    timer.own_wall["sweep python"] = wall - sum(timer.own_wall.values())
    iterations = int(seg.sweep_["n_iter"].sum())
    path = "dense" if args.dense else "time-local"
    print(f"episode 0-0, default settings, D' {seg.dim_candidates_.min()}..{seg.dim_candidates_.max()}, "
          f"{path} EM, n_jobs=1, BLAS 1 thread: fits {seg.n_fits_}, EM iterations {iterations}, wall {wall:.1f} s, "
          f"CPU {cpu:.1f} s, selected (D'={seg.n_dims_}, K={seg.n_components_}); "
          f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after, {os.cpu_count()} cores")
    print(f"{'category':<20} {'CPU s':>8} {'share':>7} {'wall s':>8} {'calls':>8} {'CPU ms/call':>12}")
    for category, seconds in sorted(timer.own.items(), key=lambda kv: -kv[1]):
        calls = timer.calls.get(category, 1)
        print(f"{category:<20} {seconds:8.2f} {seconds / cpu:7.1%} {timer.own_wall[category]:8.2f} {calls:8d} "
              f"{1e3 * seconds / calls:12.3f}")
    for name, seconds in startup_costs().items():
        print(f"start-up: {name:<22} {seconds:.3f} s")
    if profiler:
        import pstats

        pstats.Stats(profiler).sort_stats("tottime").print_stats(15)


if __name__ == "__main__":
    main()
