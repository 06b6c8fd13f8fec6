"""Peak memory of one long episode: the chance controls, and the paper segmenter's BIC sweep.

Usage::

    .venv/bin/python benchmarks/bench_memory.py [--frames 200000] [--draws 1000]

Each measurement runs in a child process of its own and prints that process's peak resident
set size (``resource.getrusage(RUSAGE_SELF).ru_maxrss``), so one measurement's memory does not
hide another's. The episode is synthetic: ``--frames`` frames cut into reference segments of
20 to 400 frames, and the uniform segmentation with as many segments (``segmenter=uniform``).

``controls``
    :func:`evaluation.controls.chance_controls` as the evaluate stage calls it (tolerance 4, the
    curve's tolerances 0..10, every reading, ``--draws`` draws, top-up to a standard error below
    0.5 points), with the draws made a chunk at a time (now), made in one block of
    ``draws x (frames - 1)`` keys (``DRAW_CHUNK_ELEMENTS`` set past it: what it was), and with
    no random draws (``draws=0``), the floor. The three must agree on the scores they share.
``sweep``
    :func:`pipeline.segmenters.pca_bic_gmm.sweep_peak_bytes` for ``n_dims=8`` at the default K cap,
    and, when that is more than the memory available, the refusal (its message, how long it
    takes; nothing is fitted), then one EM fit at a K
    that fits (``--fit-frames`` frames, ``--fit-k`` Gaussians, 3 iterations) against
    :func:`pipeline.gmm.em.fit_peak_bytes`.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

TOLERANCES = list(range(11))


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def episode(n_frames: int, seed: int = 0):
    from evaluation.segments import Segments, reference_segments

    rng = np.random.default_rng(seed)
    lengths = rng.integers(20, 401, n_frames // 20)
    lengths = lengths[np.cumsum(lengths) <= n_frames]
    lengths[-1] += n_frames - lengths.sum()
    labels = pd.DataFrame({"a": np.repeat(np.arange(len(lengths)) % 2, lengths)})
    reference = reference_segments(labels, "a", 3)
    from evaluation.controls import uniform_boundaries

    predicted = Segments.from_boundaries(uniform_boundaries(n_frames, len(reference.kept)), n_frames)
    return reference, predicted


def child_controls(mode: str, n_frames: int, draws: int) -> dict:
    import evaluation.controls as controls

    reference, predicted = episode(n_frames)
    if mode == "one_block":
        controls.DRAW_CHUNK_ELEMENTS = 10**12
    before = peak_rss_mb()
    t0 = time.perf_counter()
    c = controls.chance_controls(reference, predicted, tolerance=4, tolerances=TOLERANCES,
                                 n_draws=0 if mode == "no_draws" else draws, random_state=0,
                                 max_standard_error=0.005)
    return {"mode": mode, "frames": n_frames, "segments": len(predicted), "draws": c.n_draws,
            "seconds": round(time.perf_counter() - t0, 1), "rss_before_mb": round(before),
            "peak_rss_mb": round(peak_rss_mb()),
            "covering_mean": float(np.mean(c.random["covering"])) if c.random else None}


def child_sweep(n_frames: int, fit_frames: int, fit_k: int) -> dict:
    from pipeline.gmm.bic import max_components
    from pipeline.gmm.em import fit_mixture, fit_peak_bytes
    from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter, SweepMemoryError, available_memory, sweep_peak_bytes

    out = {"frames": n_frames, "n_dims": 8, "k_cap": max_components(n_frames, 8),
           "estimate_gib": round(sweep_peak_bytes(n_frames, [(8, max_components(n_frames, 8))]) / 2**30, 1)}
    rng = np.random.default_rng(0)
    t = np.linspace(0, 60, n_frames)[:, None]
    X = np.sin(t * np.arange(1, 13)) + 0.01 * rng.standard_normal((n_frames, 12))
    out["available_gib"] = round(available_memory() / 2**30, 1)
    if out["estimate_gib"] > out["available_gib"]:  # else the whole sweep would run: not what is measured
        t0 = time.perf_counter()
        try:
            PcaBicGmmSegmenter(n_dims=8, n_jobs=1).fit(X, 120.0)
        except SweepMemoryError as exc:
            out["message"] = str(exc)
        out["seconds_to_refuse"] = round(time.perf_counter() - t0, 2)
    del X
    Y = np.column_stack([np.arange(fit_frames, dtype=float), rng.standard_normal((fit_frames, 8))])
    fit_mixture(Y[:50], 2, max_iter=1)  # imports (scikit-learn's) are not the fit's memory
    before = peak_rss_mb()
    fit_mixture(Y, fit_k, max_iter=3, reg_covar=1e-3)
    out.update(fit_frames=fit_frames, fit_k=fit_k, fit_estimate_mb=round(fit_peak_bytes(fit_frames, 9, fit_k) / 2**20),
               fit_rss_before_mb=round(before), fit_peak_rss_mb=round(peak_rss_mb()))
    return out


def run_child(*args: str) -> dict:
    done = subprocess.run([sys.executable, __file__, "--child", *args], capture_output=True, text=True, check=True,
                          cwd=Path(__file__).resolve().parent.parent)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=200_000)
    parser.add_argument("--draws", type=int, default=1000)
    parser.add_argument("--fit-frames", type=int, default=50_000)
    parser.add_argument("--fit-k", type=int, default=100)
    parser.add_argument("--only", choices=("controls", "sweep"), default=None)
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        kind, *rest = args.child
        result = child_controls(rest[0], int(rest[1]), int(rest[2])) if kind == "controls" else \
            child_sweep(int(rest[0]), int(rest[1]), int(rest[2]))
        print(json.dumps(result))
        return
    if args.only in (None, "controls"):
        rows = [run_child("controls", mode, str(args.frames), str(args.draws))
                for mode in ("chunked", "one_block", "no_draws")]
        for row in rows:
            print(json.dumps(row))
        assert rows[0]["covering_mean"] == rows[1]["covering_mean"], "chunked and one-block draws differ"
    if args.only in (None, "sweep"):
        print(json.dumps(run_child("sweep", str(args.frames), str(args.fit_frames), str(args.fit_k))))


if __name__ == "__main__":
    main()
