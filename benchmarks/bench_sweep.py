"""Benchmark of the PCA+BIC+GMM sweep on TUM Kitchen episode 0-0 (issue 3, Performance).

(a) the exhaustive baseline: scikit-learn GaussianMixture(covariance_type="full") at every K of
    [1, floor(N/(D'+2))] at every D' of a range, started from the same time-based initialisation
    and with the same reg_covar/tol/max_iter as the segmenter, so both score the same mixtures;
(b) PcaBicGmmSegmenter's sweep (vectorised EM, coarse-to-fine K search, D' in parallel) on the
    same range; then (b) alone over the whole [0.9, 1.0] range.

Prints fits done, wall time, the ratio and whether both chose the same (D', K). Timings are wall
clock on a shared machine: rerun when they matter.

Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--dims 4:12] [--n-jobs 2] [--skip-baseline]
        [--own-exhaustive] [--mirror DIR]

The mirror defaults to $TUMBENCH_DATA_MIRROR, else ../shared/data relative to the project.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

PROJECT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(PROJECT))

from pipeline.gmm.bic import max_components  # noqa: E402
from pipeline.gmm.em import PackedData, initial_parameters  # noqa: E402
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter  # noqa: E402


def load_motion(mirror: Path) -> np.ndarray:
    from pipeline.datasets import load_episode

    episode = load_episode("tum_kitchen", "0-0", mirror=str(mirror))
    return episode.X


def sklearn_exhaustive(X, dims, *, reg_covar, tol, max_iter):
    """Every K at every D' with scikit-learn; returns (fits, {D': (best K, best BIC)})."""
    from sklearn.decomposition import PCA
    from sklearn.mixture import GaussianMixture

    n = len(X)
    scores = PCA(svd_solver="full").fit_transform(X)
    t = np.arange(n, dtype=np.float64)
    fits, best = 0, {}
    for d in dims:
        psi = np.column_stack([t, scores[:, :d]])
        data = PackedData(psi)
        curve = {}
        for k in range(1, max_components(n, d) + 1):
            weights, means, covs = initial_parameters(data, k, init="time", reg_covar=reg_covar)
            precisions = np.linalg.inv(covs)
            precisions = 0.5 * (precisions + np.swapaxes(precisions, 1, 2))
            gm = GaussianMixture(
                k, covariance_type="full", reg_covar=reg_covar, tol=tol, max_iter=max_iter,
                weights_init=weights, means_init=means + data.offset, precisions_init=precisions,
                init_params="random_from_data", random_state=0,
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    gm.fit(psi)
                    curve[k] = gm.bic(psi)
                except ValueError:  # ill-defined covariance: this K cannot be fitted
                    curve[k] = np.inf
            fits += 1
        k_best = min(curve, key=lambda k: (curve[k], k))
        best[d] = (k_best, curve[k_best])
    return fits, best


def paper_selection(best_k: dict) -> tuple[int, int]:
    """Most Gaussians; ties -> smallest D' (the segmenter's rule)."""
    top = max(best_k.values())
    d = min(d for d, k in best_k.items() if k == top)
    return d, top


def run_segmenter(X, dims=None, **params):
    start = time.perf_counter()
    # One regulariser for every variable, as scikit-learn's baseline has (time_reg_covar=None).
    seg = PcaBicGmmSegmenter(n_dims=dims, time_reg_covar=None, **params).fit(X)
    return seg, time.perf_counter() - start


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dims", default="4:12", help="D' range of the side-by-side run, lo:hi inclusive")
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--skip-baseline", action="store_true")
    ap.add_argument("--own-exhaustive", action="store_true", help="also run (b) with k_search=exhaustive")
    ap.add_argument("--mirror", default=os.environ.get("TUMBENCH_DATA_MIRROR", str(PROJECT.parent / "shared" / "data")))
    args = ap.parse_args(argv)
    lo, hi = (int(v) for v in args.dims.split(":"))
    dims = list(range(lo, hi + 1))
    settings = dict(reg_covar=1e-6, tol=1e-3, max_iter=100)

    X = load_motion(Path(args.mirror))
    print(f"episode 0-0: {X.shape[0]} frames x {X.shape[1]} variables; {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine: timings are noisy)")

    if not args.skip_baseline:
        start = time.perf_counter()
        fits_a, best_a = sklearn_exhaustive(X, dims, **settings)
        wall_a = time.perf_counter() - start
        sel_a = paper_selection({d: k for d, (k, _) in best_a.items()})
        print(f"(a) sklearn exhaustive, D' {lo}..{hi}, K 1..floor(N/(D'+2)): fits {fits_a}, "
              f"wall {wall_a:.1f} s, selected (D'={sel_a[0]}, K={sel_a[1]})")
    seg_b, wall_b = run_segmenter(X, dims, n_jobs=args.n_jobs, **settings)
    sel_b = (seg_b.n_dims_, seg_b.n_components_)
    print(f"(b) pca_bic_gmm {seg_b.k_search}, D' {lo}..{hi}, n_jobs={args.n_jobs}: fits {seg_b.n_fits_}, "
          f"wall {wall_b:.1f} s, selected (D'={sel_b[0]}, K={sel_b[1]})")
    if not args.skip_baseline:
        per_dim_same = all(
            best_a[d][0] == k for d, k in zip(seg_b.sweep_summary_["n_dims"], seg_b.sweep_summary_["best_K"])
        )
        print(f"ratio (a)/(b): {wall_a / wall_b:.1f}x; same selection: {'yes' if sel_a == sel_b else 'no'}; "
              f"same BIC-optimal K at every D': {'yes' if per_dim_same else 'no'}")
    if args.own_exhaustive:
        seg_e, wall_e = run_segmenter(X, dims, n_jobs=args.n_jobs, k_search="exhaustive", **settings)
        print(f"(b') pca_bic_gmm exhaustive, D' {lo}..{hi}: fits {seg_e.n_fits_}, wall {wall_e:.1f} s, "
              f"selected (D'={seg_e.n_dims_}, K={seg_e.n_components_})")
        k_b = dict(zip(seg_b.sweep_summary_["n_dims"], seg_b.sweep_summary_["best_K"]))
        k_e = dict(zip(seg_e.sweep_summary_["n_dims"], seg_e.sweep_summary_["best_K"]))
        differ = [f"D'={d}: {k_b[d]} vs {k_e[d]}" for d in k_e if k_b[d] != k_e[d]]
        print(f"(b) vs (b'): BIC-optimal K differs at {len(differ)} of {len(k_e)} D'" + (f" ({', '.join(differ)})" if differ else ""))

    seg_w, wall_w = run_segmenter(X, None, n_jobs=args.n_jobs, **settings)
    s = seg_w.sweep_summary_
    print(f"(b) whole range [0.9, 1.0] = D' {s.n_dims.min()}..{s.n_dims.max()}: fits {seg_w.n_fits_}, "
          f"wall {wall_w:.1f} s, selected (D'={seg_w.n_dims_}, ratio {s.set_index('n_dims').cumulative_ratio[seg_w.n_dims_]:.4f}, "
          f"K={seg_w.n_components_}), basis skills {len(seg_w.basis_skills_)}, never dominant {seg_w.n_never_dominant_}, "
          f"optimum at the K cap for {int(s.at_k_max.sum())} of {len(s)} D'")


if __name__ == "__main__":
    main()
