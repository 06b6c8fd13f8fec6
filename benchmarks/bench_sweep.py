"""Benchmark of the PCA+BIC+GMM sweep on TUM Kitchen episode 0-0 at the default settings.

Side by side in one run, over the same D' range (``--dims``, default 4..12):

(a) scikit-learn ``GaussianMixture(covariance_type="full")`` at every K of [1, floor(N/(D'+2))]
    at every D', one fit after the other, with the segmenter's settings: the same equal-time-bin
    start, ``tol``, ``max_iter`` and noise floors. scikit-learn takes one ``reg_covar`` for every
    variable, the segmenter one per variable (time 1/12 frames^2, the spatial floor of each D'),
    so (a) fits each variable divided by the square root of its floor with ``reg_covar=1``: a
    full-covariance mixture is equivariant to scaling a variable, and its regulariser scales
    with it, so these are the same mixtures; the log-likelihood moves by a constant per D'
    (the Jacobian), which leaves the BIC-optimal K where it is;
(b) the segmenter with ``k_search=exhaustive`` (the reference of the K search);
(c) the segmenter as configured by default (``k_search=coarse_to_fine``).

Then (c) over the whole default range [0.9, 1.0] (D' 2..84 on 0-0), the number the README
quotes, and with ``--whole-exhaustive`` (b) there too. (b) and (c) run with ``n_jobs`` workers
(default 2, as the config) and with neither the sweep cache nor the fit store, so every fit is
computed. Each row runs in a fresh child process, so its peak RSS (``ru_maxrss`` of the row's
process, and the largest of its joblib workers) is its own. Prints fits, EM iterations, wall and
CPU time, peak RSS, the ratios (a)/(c) and (b)/(c) of the wall times, and whether the BIC-optimal
K agrees at every D'. The load average is printed with each row: on a shared machine quote the
ratios, which are measured under the same load, rather than the wall times.

Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--dims 4:12] [--n-jobs 2] [--skip-sklearn]
        [--skip-whole] [--whole-exhaustive] [--mirror DIR]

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
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter, select_dims  # noqa: E402


def load_motion(mirror: Path) -> np.ndarray:
    from pipeline.datasets import load_episode

    return load_episode("tum_kitchen", "0-0", mirror=str(mirror)).X


def em_inputs(X, dims):
    """The segmenter's own EM input ``[t, Psi']`` and floors at each D', and the segmenter."""
    seg = PcaBicGmmSegmenter(n_dims=dims)
    t, scores, _, jobs = seg.sweep_inputs(X)
    return {d: (np.column_stack([t, scores[:, :d]]), np.asarray(settings["reg_covar"]))
            for d, _, settings in jobs}, seg


def sklearn_exhaustive(X, dims):
    """(a): every K at every D' with scikit-learn; returns (fits, iterations, {D': best K})."""
    from sklearn.mixture import GaussianMixture

    inputs, seg = em_inputs(X, dims)
    n = len(X)
    fits = iterations = 0
    best = {}
    for d in dims:
        psi, reg = inputs[d]
        scaled = psi / np.sqrt(reg)  # reg_covar=1 on the scaled data is reg on psi (see the docstring)
        data = PackedData(scaled)
        curve = {}
        for k in range(1, max_components(n, d) + 1):
            weights, means, covs = initial_parameters(data, k, init="time", reg_covar=1.0)
            precisions = np.linalg.inv(covs)
            precisions = 0.5 * (precisions + np.swapaxes(precisions, 1, 2))
            gm = GaussianMixture(k, covariance_type="full", reg_covar=1.0, tol=seg.tol, max_iter=seg.max_iter,
                                 weights_init=weights, means_init=means + data.offset, precisions_init=precisions,
                                 # Overridden by the *_init above; the default ("kmeans") would run
                                 # k-means first, only to discard it.
                                 init_params="random_from_data", random_state=0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    gm.fit(scaled)
                    curve[k] = gm.bic(scaled)
                    iterations += gm.n_iter_
                except ValueError:  # ill-defined covariance: this K cannot be fitted
                    curve[k] = np.inf
            fits += 1
        best[d] = min(curve, key=lambda k: (curve[k], k))
    return {"fits": fits, "iterations": iterations, "best_k": best}


def ours(X, dims, n_jobs, **params):
    seg = PcaBicGmmSegmenter(n_dims=dims, n_jobs=n_jobs, sweep_cache=None, fit_store=None, **params).fit(X)
    s = seg.sweep_summary_
    return {"fits": seg.n_fits_, "iterations": int(seg.sweep_["n_iter"].sum()),
            "best_k": dict(zip(s["n_dims"].astype(int), s["best_K"].astype(int))),
            "selected": (seg.n_dims_, seg.n_components_), "dims": (int(s.n_dims.min()), int(s.n_dims.max())),
            "cap_bound": int(s.at_k_max.sum())}


def _row_in_child(conn, func, args, kwargs):
    from joblib.externals.loky import get_reusable_executor

    start, cpu = time.perf_counter(), time.process_time()
    out = func(*args, **kwargs)
    out["wall_s"] = time.perf_counter() - start
    get_reusable_executor().shutdown(wait=True)  # the workers' CPU and RSS are counted once they are reaped
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    out["cpu_s"] = time.process_time() - cpu + children.ru_utime + children.ru_stime
    out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["worker_rss_mb"] = children.ru_maxrss / 1024
    conn.send(out)
    conn.close()


def run_row(func, *args, **kwargs) -> dict:
    """Run one row in a forked child; its numbers, wall and CPU time and peak RSS."""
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


def describe(label, row):
    rss = f"peak RSS {row['rss_mb']:.0f} MB" + (f" (workers {row['worker_rss_mb']:.0f} MB)" if row["worker_rss_mb"] > 1 else "")
    sel = f", selected (D'={row['selected'][0]}, K={row['selected'][1]})" if "selected" in row else ""
    return (f"{label}: fits {row['fits']}, EM iterations {row['iterations']}, wall {row['wall_s']:.1f} s, "
            f"CPU {row['cpu_s']:.1f} s, {rss}{sel}; load average {row['load'][0]:.1f} -> {row['load'][1]:.1f}")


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
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--skip-sklearn", action="store_true", help="leave out row (a)")
    ap.add_argument("--skip-whole", action="store_true", help="leave out the whole-range row")
    ap.add_argument("--whole-exhaustive", action="store_true", help="also run (b) over the whole range")
    ap.add_argument("--mirror", default=os.environ.get("TUMBENCH_DATA_MIRROR", str(PROJECT.parent / "shared" / "data")))
    args = ap.parse_args(argv)
    lo, hi = (int(v) for v in args.dims.split(":"))
    dims = list(range(lo, hi + 1))

    X = load_motion(Path(args.mirror))
    print(f"episode 0-0: {X.shape[0]} frames x {X.shape[1]} variables; {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine: quote the ratios); default settings of "
          f"conf/segmenter/pca_bic_gmm.yaml, no sweep cache, no fit store; (b) and (c) n_jobs={args.n_jobs}")
    rows = {}
    if not args.skip_sklearn:
        rows["a"] = run_row(sklearn_exhaustive, X, dims)
        print(describe(f"(a) sklearn GaussianMixture exhaustive, D' {lo}..{hi}", rows["a"]), flush=True)
    rows["b"] = run_row(ours, X, dims, args.n_jobs, k_search="exhaustive")
    print(describe(f"(b) pca_bic_gmm exhaustive, D' {lo}..{hi}", rows["b"]), flush=True)
    rows["c"] = run_row(ours, X, dims, args.n_jobs)
    print(describe(f"(c) pca_bic_gmm default (coarse_to_fine), D' {lo}..{hi}", rows["c"]), flush=True)
    ratios = [f"({name})/(c) {rows[name]['wall_s'] / rows['c']['wall_s']:.1f}x wall, "
              f"{rows[name]['cpu_s'] / rows['c']['cpu_s']:.1f}x CPU" for name in ("a", "b") if name in rows]
    print(f"ratios: {'; '.join(ratios)}")
    print(agreement(rows, dims))
    summary = pd.DataFrame({"n_dims": dims, "best_K": [rows["b"]["best_k"][d] for d in dims], "best_bic": 0.0})
    chosen = {name: (select_dims(summary.assign(best_K=[row["best_k"][d] for d in dims]), "most_gaussians"))
              for name, row in rows.items()}
    print("selected D' (most Gaussians): " + ", ".join(f"({name}) {d}" for name, d in chosen.items()))
    if not args.skip_whole:
        whole = run_row(ours, X, None, args.n_jobs)
        lo_w, hi_w = whole["dims"]
        print(describe(f"(c) pca_bic_gmm default, whole range [0.9, 1.0] = D' {lo_w}..{hi_w}", whole)
              + f", cap-bound D' {whole['cap_bound']}", flush=True)
        if args.whole_exhaustive:
            whole_b = run_row(ours, X, None, args.n_jobs, k_search="exhaustive")
            print(describe(f"(b) pca_bic_gmm exhaustive, whole range D' {lo_w}..{hi_w}", whole_b))
            print(f"ratio (b)/(c) whole range: {whole_b['wall_s'] / whole['wall_s']:.1f}x wall; "
                  + agreement({"b": whole_b, "c": whole}, list(range(lo_w, hi_w + 1))))


if __name__ == "__main__":
    main()
