"""Benchmark of the PCA+BIC+GMM sweep on TUM Kitchen episode 0-0 at the default settings.

Side by side in one run, over the same D' range (``--dims``, default 4..12):

(a) scikit-learn ``GaussianMixture(covariance_type="full")`` at every K of [1, floor(N/(D'+2))]
    at every D', with the segmenter's settings: the same equal-time-bin start, ``tol``,
    ``max_iter`` and noise floors. scikit-learn takes one ``reg_covar`` for every variable, the
    segmenter one per variable (time 1/12 frames^2, the spatial floor of each D'), so (a) fits
    each variable divided by the square root of its floor with ``reg_covar=1``: a
    full-covariance mixture is equivariant to scaling a variable, and its regulariser scales
    with it, so these are the same mixtures; the log-likelihood moves by a constant per D'
    (the Jacobian), which leaves the BIC-optimal K where it is;
(b) the segmenter with ``k_search=exhaustive`` (the reference of the K search);
(c) the segmenter as configured by default (``k_search=coarse_to_fine``).

Then (c) over the whole default range [0.9, 1.0] (D' 2..84 on 0-0), the number the README
quotes, and with ``--whole-exhaustive`` (b), with ``--whole-sklearn`` (a) there too.

**One thread budget for every row.** Each row runs in a fresh child process with BLAS (and any
OpenMP pool) limited to one thread (threadpoolctl), and spreads its per-D' jobs over the same
``--n-jobs`` joblib workers (default 2, as the config), each fitting its D' under the
segmenter's own limit (``_single_threaded_blas``: one BLAS thread per worker): (a) runs its
scikit-learn K loop of each D' as one job, exactly as the segmenter runs its K search of each
D'. Every row prints the thread settings it ran under (threadpoolctl's ``threadpool_info()``,
read inside the row's process and inside each of its workers under that limit). Without this,
a row whose BLAS spins several threads per process on a shared machine measures the spinning:
the README once quoted (a) at 890.1 s against 16.3 s pinned.

(b) and (c) use neither the sweep cache nor the fit store, so every fit is computed. Each row
prints fits, EM iterations, wall and CPU time (of the row's process and its reaped workers),
peak RSS, the load average before and after, and **the distance to the compute floor**: the
floating-point work of its EM iterations (:func:`em_flops`, counted from the dense EM's
operations; the time-local path of (b) and (c) skips pairs, so its achieved ratio can be
below what dense arithmetic would need) divided by this machine's sustained one-thread
double-precision matrix-product rate at each D', measured in the same run on the sweep's own
product shapes (:func:`matmul_rates`). ``floor`` is that work at that rate on the row's
``n_jobs`` cores; ``achieved / floor`` is the row's wall (and CPU) over it. Then the ratios
(a)/(c) and (b)/(c) of the wall times, and whether the BIC-optimal K agrees at every D'.

On a shared machine run it ``nice``d and quote the ratios, which the rows measure under the
same load (the load average is printed with each row), rather than the wall times.

Usage::

    nice .venv/bin/python benchmarks/bench_sweep.py [--dims 4:12] [--n-jobs 2] [--skip-sklearn]
        [--skip-whole] [--whole-exhaustive] [--whole-sklearn] [--mirror DIR]

The mirror defaults to $TUMBENCH_DATA_MIRROR, else ../shared/data relative to the project.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import sys
import time
import warnings
from pathlib import Path

import numpy as np

PROJECT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(PROJECT))

from pipeline.gmm.bic import max_components  # noqa: E402
from pipeline.gmm.em import PackedData, initial_parameters  # noqa: E402
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter, _single_threaded_blas, select_dims  # noqa: E402


def load_motion(mirror: Path) -> np.ndarray:
    from pipeline.datasets import load_episode

    return load_episode("tum_kitchen", "0-0", mirror=str(mirror)).X


def em_inputs(X, dims):
    """The segmenter's own EM input ``[t, Psi']`` and floors at each D', and the segmenter."""
    seg = PcaBicGmmSegmenter(n_dims=dims)
    t, scores, _, jobs = seg.sweep_inputs(X)
    return {d: (np.column_stack([t, scores[:, :d]]), np.asarray(settings["reg_covar"]))
            for d, _, settings in jobs}, seg


# -- thread settings -----------------------------------------------------------------------------------
def thread_settings() -> dict:
    """This process's id and the thread count of every thread pool threadpoolctl finds in it
    (``{"pid": ..., "pools": {"blas openblas": 1, ...}}``)."""
    from threadpoolctl import threadpool_info

    pools = {f"{info['user_api']} {info['internal_api']}": int(info["num_threads"]) for info in threadpool_info()}
    return {"pid": os.getpid(), "pools": pools}


def _probe(n_jobs):
    """A worker's thread settings inside the limit its fits run under; the short sleep keeps one
    worker from taking every probe, so each worker of the pool reports."""
    with _single_threaded_blas(n_jobs):
        time.sleep(0.2)
        return thread_settings()


def worker_settings(n_jobs) -> list[dict]:
    """The thread settings of the row's joblib workers (the pool its fits ran in, still alive)
    under the per-worker limit its D' jobs run under; the row's own process when ``n_jobs`` is 1."""
    from joblib import Parallel, delayed

    if n_jobs in (None, 1):
        return []
    return list(Parallel(n_jobs=n_jobs)(delayed(_probe)(n_jobs) for _ in range(2 * n_jobs)))


def describe_threads(row) -> str:
    """One line: the row's process and its workers, each pool's thread count."""
    def pools(settings):
        return ", ".join(f"{name} {count}" for name, count in sorted(settings["pools"].items())) or "no pool found"

    workers = {w["pid"]: w for w in row["threads"]["workers"]}
    out = f"row process: {pools(row['threads']['row'])}"
    if workers:
        distinct = sorted({pools(w) for w in workers.values()})
        out += f"; {len(workers)} workers: {' / '.join(distinct)}"
    return out + f"; n_jobs={row['n_jobs']}"


# -- the rows ------------------------------------------------------------------------------------------
def _sklearn_dims(scaled, k_max, tol, max_iter, n_jobs):
    """One D' of (a): scikit-learn at every K, under the segmenter's per-worker thread limit.
    Returns (fits, {K: BIC}, [(d, K, iterations)])."""
    from sklearn.mixture import GaussianMixture

    data = PackedData(scaled)
    curve, work = {}, []
    with _single_threaded_blas(n_jobs):
        for k in range(1, k_max + 1):
            weights, means, covs = initial_parameters(data, k, init="time", reg_covar=1.0)
            precisions = np.linalg.inv(covs)
            precisions = 0.5 * (precisions + np.swapaxes(precisions, 1, 2))
            gm = GaussianMixture(k, covariance_type="full", reg_covar=1.0, tol=tol, max_iter=max_iter,
                                 weights_init=weights, means_init=means + data.offset, precisions_init=precisions,
                                 # Overridden by the *_init above; the default ("kmeans") would run
                                 # k-means first, only to discard it.
                                 init_params="random_from_data", random_state=0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    gm.fit(scaled)
                    curve[k] = gm.bic(scaled)
                    work.append((scaled.shape[1], k, int(gm.n_iter_)))
                except ValueError:  # ill-defined covariance: this K cannot be fitted
                    curve[k] = np.inf
    return curve, work


def sklearn_exhaustive(X, dims, n_jobs):
    """(a): every K at every D' with scikit-learn, one joblib job per D' as the segmenter's."""
    from joblib import Parallel, delayed

    inputs, seg = em_inputs(X, dims)
    n = len(X)
    dims = sorted(inputs)
    # reg_covar=1 on the scaled data is reg on psi (see the module docstring)
    results = Parallel(n_jobs=n_jobs)(
        delayed(_sklearn_dims)(inputs[d][0] / np.sqrt(inputs[d][1]), max_components(n, d), seg.tol, seg.max_iter,
                               n_jobs)
        for d in dims)
    best = {d: min(curve, key=lambda k: (curve[k], k)) for d, (curve, _) in zip(dims, results)}
    work = [w for _, fits in results for w in fits]
    return {"fits": sum(len(curve) for curve, _ in results), "iterations": sum(w[2] for w in work),
            "best_k": best, "work": work, "n_samples": n}


def ours(X, dims, n_jobs, **params):
    seg = PcaBicGmmSegmenter(n_dims=dims, n_jobs=n_jobs, sweep_cache=None, fit_store=None, **params).fit(X)
    s, sweep = seg.sweep_summary_, seg.sweep_
    work = [(int(d) + 1, int(k), int(i)) for d, k, i in zip(sweep["n_dims"], sweep["K"], sweep["n_iter"])]
    return {"fits": seg.n_fits_, "iterations": int(sweep["n_iter"].sum()),
            "best_k": dict(zip(s["n_dims"].astype(int), s["best_K"].astype(int))),
            "selected": (seg.n_dims_, seg.n_components_), "dims": (int(s.n_dims.min()), int(s.n_dims.max())),
            "cap_bound": int(s.at_k_max.sum()), "work": work, "n_samples": len(X)}


ROWS = {"a": sklearn_exhaustive, "b": ours, "c": ours}
ROW_PARAMS = {"a": {}, "b": {"k_search": "exhaustive"}, "c": {}}


# -- the compute floor ---------------------------------------------------------------------------------
def em_flops(n: int, d: int, k: int, n_iter: int) -> float:
    """Floating-point operations of one fit of ``k`` Gaussians to ``n`` samples of ``d = D'+1``
    variables that ran ``n_iter`` EM iterations, on the dense path of :mod:`pipeline.gmm.em`.

    Counted from its operations (a multiply-add is 2 flops, an exponential or logarithm 1):

    - E-step, per Gaussian: Cholesky ``d^3/3``, the inverse of its factor by LU (``numpy.linalg.inv``)
      ``2 d^3``, the shift ``mu_k U_k`` ``2 d^2``; per (frame, Gaussian) pair: the product
      ``X [U_1 .. U_K]`` ``2 d^2``, the shift ``d``, the sum of squares ``2 d``, the weighted
      log-density 3, the log-sum-exp 4 (subtract the maximum, exponential, sum, divide);
    - M-step, per pair: the mass 1, the first moments ``2 d``, the packed second moments
      ``2 * d(d+1)/2``.

    That is ``n k (3 d^2 + 6 d + 8) + k (7 d^3 / 3 + 2 d^2)`` per iteration (the issue's "about
    N K (D'+1)^2 per E-step and as much per M-step", in multiply-adds), and a fit is its
    iterations, the M-step of its initialisation and the final E-step; the per-Gaussian terms of
    the M-step (``O(k d^2)``) are left out. scikit-learn's EM does the same arithmetic.
    """
    pair_e = 2 * d * d + 3 * d + 7
    pair_m = 1 + 2 * d + d * (d + 1)
    gauss_e = 7 * d**3 / 3 + 2 * d * d
    e_step = n * k * pair_e + k * gauss_e
    m_step = n * k * pair_m
    return n_iter * (e_step + m_step) + e_step + m_step


def matmul_rates(n: int, dims, repeats: int = 3, seconds: float = 0.05) -> dict:
    """Sustained one-thread double-precision product rate (flop/s) at each D', on the sweep's shapes.

    For each ``d = D'+1``: the E-step's product ``(n x d) @ (d x K d)`` and the M-step's
    ``(K x n) @ (n x d(d+1)/2)`` at ``K = floor(n/(D'+2))``, the largest K of that D'; each
    timed over at least ``seconds`` of this thread's CPU (BLAS runs in it: on a loaded machine
    its wall time would include waiting for a core), best of ``repeats``; the faster of the two
    is the rate. Run with BLAS on one thread (the caller's limit).
    """
    rng = np.random.default_rng(0)
    rates = {}
    for dim in dims:
        d, k = dim + 1, max_components(n, dim)
        shapes = [(rng.normal(size=(n, d)), rng.normal(size=(d, k * d)), 2.0 * n * d * k * d),
                  (rng.normal(size=(k, n)), rng.normal(size=(n, d * (d + 1) // 2)), 2.0 * k * n * d * (d + 1) / 2)]
        best = 0.0
        for a, b, flops in shapes:
            for _ in range(repeats):
                calls, start = 0, time.thread_time()
                while True:
                    a @ b
                    calls += 1
                    elapsed = time.thread_time() - start
                    if elapsed >= seconds:
                        break
                best = max(best, calls * flops / elapsed)
        rates[dim] = best
    return {"rates": rates}


def floor_seconds(row, rates) -> tuple[float, float]:
    """(EM flops of the row, seconds of one core at the measured rate of each D')."""
    n = row["n_samples"]
    flops = seconds = 0.0
    for d, k, n_iter in row["work"]:
        f = em_flops(n, d, k, n_iter)
        flops += f
        seconds += f / rates[d - 1]
    return flops, seconds


# -- running a row -------------------------------------------------------------------------------------
def _row_in_child(conn, func, args, kwargs):
    from joblib.externals.loky import get_reusable_executor
    from threadpoolctl import threadpool_limits

    # threadpoolctl limits the pools loaded when it is called: load every library a row uses
    # first (scikit-learn brings its OpenMP runtime), or a pool loaded later keeps every core.
    import sklearn.cluster, sklearn.decomposition, sklearn.mixture  # noqa: E401,F401

    with threadpool_limits(1):  # the row's own process: one thread in every pool, like each worker
        n_jobs = kwargs.get("n_jobs", args[2] if len(args) > 2 else None)
        start, cpu = time.perf_counter(), time.process_time()
        out = func(*args, **kwargs)
        out["wall_s"] = time.perf_counter() - start
        out["threads"] = {"row": thread_settings(), "workers": worker_settings(n_jobs)}
        out["n_jobs"] = n_jobs
    get_reusable_executor().shutdown(wait=True)  # the workers' CPU and RSS are counted once they are reaped
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    out["cpu_s"] = time.process_time() - cpu + children.ru_utime + children.ru_stime
    out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["worker_rss_mb"] = children.ru_maxrss / 1024
    conn.send(out)
    conn.close()


def run_row(func, *args, **kwargs) -> dict:
    """Run one row in a forked child; its numbers, wall and CPU time, peak RSS and thread settings."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    load = os.getloadavg()[0]
    proc = ctx.Process(target=_row_in_child, args=(child, func, args, kwargs))
    proc.start()
    child.close()
    out = parent.recv()
    proc.join()
    out["load"] = (load, os.getloadavg()[0])
    return out


def describe(label, row, rates=None):
    rss = f"peak RSS {row['rss_mb']:.0f} MB" + (f" (workers {row['worker_rss_mb']:.0f} MB)" if row["worker_rss_mb"] > 1 else "")
    sel = f", selected (D'={row['selected'][0]}, K={row['selected'][1]})" if "selected" in row else ""
    text = (f"{label}: fits {row['fits']}, EM iterations {row['iterations']}, wall {row['wall_s']:.1f} s, "
            f"CPU {row['cpu_s']:.1f} s, {rss}{sel}; load average {row['load'][0]:.1f} -> {row['load'][1]:.1f}")
    text += f"\n    threads: {describe_threads(row)}"
    if rates is not None:
        flops, one_core = floor_seconds(row, rates)
        cores = max(1, row["n_jobs"] or 1)
        text += (f"\n    EM work {flops / 1e9:.1f} Gflop (dense count); floor {one_core:.2f} s of one core, "
                 f"{one_core / cores:.2f} s on {cores}; achieved / floor: {row['wall_s'] / (one_core / cores):.1f}x wall, "
                 f"{row['cpu_s'] / one_core:.1f}x CPU")
    return text


def agreement(rows: dict[str, dict], dims) -> str:
    ref = rows["b"]["best_k"]
    parts = []
    for name, row in rows.items():
        if name == "b":
            continue
        differ = [f"D'={d}: {row['best_k'][d]} vs {ref[d]}" for d in dims if row["best_k"][d] != ref[d]]
        parts.append(f"({name}) vs (b): {'same' if not differ else 'DIFFERENT'} BIC-optimal K at "
                     f"{len(dims) - len(differ)} of {len(dims)} D'" + (f" ({', '.join(differ)})" if differ else ""))
    return "; ".join(parts)


def main(argv=None):
    import pandas as pd

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dims", default="4:12", help="D' range of the side-by-side rows, lo:hi inclusive")
    ap.add_argument("--n-jobs", type=int, default=2, help="joblib workers of every row (each with one BLAS thread)")
    ap.add_argument("--skip-sklearn", action="store_true", help="leave out row (a)")
    ap.add_argument("--skip-whole", action="store_true", help="leave out the whole-range row")
    ap.add_argument("--whole-exhaustive", action="store_true", help="also run (b) over the whole range")
    ap.add_argument("--whole-sklearn", action="store_true", help="also run (a) over the whole range")
    ap.add_argument("--mirror", default=os.environ.get("TUMBENCH_DATA_MIRROR", str(PROJECT.parent / "shared" / "data")))
    args = ap.parse_args(argv)
    if args.n_jobs < 1:
        ap.error(f"--n-jobs must be >= 1 (the workers of every row), got {args.n_jobs}")
    lo, hi = (int(v) for v in args.dims.split(":"))
    dims = list(range(lo, hi + 1))

    X = load_motion(Path(args.mirror))
    print(f"episode 0-0: {X.shape[0]} frames x {X.shape[1]} variables; {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine: quote the ratios); default settings of "
          f"conf/segmenter/pca_bic_gmm.yaml, no sweep cache, no fit store; every row in a fresh process, "
          f"n_jobs={args.n_jobs} workers, BLAS on one thread per process", flush=True)
    whole_dims = [int(job[0]) for job in PcaBicGmmSegmenter().sweep_inputs(X)[3]]
    rate_dims = sorted(set(dims) | (set() if args.skip_whole else set(whole_dims)))
    rates = run_row(matmul_rates, X.shape[0], rate_dims)["rates"]
    shown = ", ".join(f"D'={d} {rates[d] / 1e9:.1f}" for d in (dims[0], dims[-1], rate_dims[-1]))
    print(f"one-thread matrix-product rate, best of the E- and M-step shapes: {shown} Gflop/s "
          f"(max {max(rates.values()) / 1e9:.1f})", flush=True)
    rows = {}
    labels = {"a": "(a) sklearn GaussianMixture exhaustive", "b": "(b) pca_bic_gmm exhaustive",
              "c": "(c) pca_bic_gmm default (coarse_to_fine)"}
    for name in ("a", "b", "c"):
        if name == "a" and args.skip_sklearn:
            continue
        rows[name] = run_row(ROWS[name], X, dims, args.n_jobs, **ROW_PARAMS[name])
        print(describe(f"{labels[name]}, D' {lo}..{hi}", rows[name], rates), flush=True)
    ratios = [f"({name})/(c) {rows[name]['wall_s'] / rows['c']['wall_s']:.1f}x wall, "
              f"{rows[name]['cpu_s'] / rows['c']['cpu_s']:.1f}x CPU" for name in ("a", "b") if name in rows]
    print(f"ratios: {'; '.join(ratios)}")
    print(agreement(rows, dims))
    summary = pd.DataFrame({"n_dims": dims, "best_K": [rows["b"]["best_k"][d] for d in dims], "best_bic": 0.0})
    chosen = {name: (select_dims(summary.assign(best_K=[row["best_k"][d] for d in dims]), "most_gaussians"))
              for name, row in rows.items()}
    print("selected D' (most Gaussians): " + ", ".join(f"({name}) {d}" for name, d in chosen.items()))
    if not args.skip_whole:
        whole = {"c": run_row(ours, X, None, args.n_jobs)}
        lo_w, hi_w = whole["c"]["dims"]
        print(describe(f"(c) pca_bic_gmm default, whole range [0.9, 1.0] = D' {lo_w}..{hi_w}", whole["c"], rates)
              + f"\n    cap-bound D' {whole['c']['cap_bound']}", flush=True)
        extra = [("b", args.whole_exhaustive), ("a", args.whole_sklearn)]
        for name, wanted in extra:
            if not wanted:
                continue
            whole[name] = run_row(ROWS[name], X, None if name != "a" else whole_dims, args.n_jobs, **ROW_PARAMS[name])
            print(describe(f"{labels[name]}, whole range D' {lo_w}..{hi_w}", whole[name], rates), flush=True)
            print(f"ratio ({name})/(c) whole range: {whole[name]['wall_s'] / whole['c']['wall_s']:.1f}x wall, "
                  f"{whole[name]['cpu_s'] / whole['c']['cpu_s']:.1f}x CPU")
        if len(whole) > 1:
            ref = "b" if "b" in whole else "a"
            print(agreement({"b": whole[ref], **{k: v for k, v in whole.items() if k != ref}},
                            list(range(lo_w, hi_w + 1))).replace("(b)", f"({ref})"))


if __name__ == "__main__":
    main()
