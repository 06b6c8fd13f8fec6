"""Time the chance-level controls: R random draws scored over every tolerance, every reading of
"similar", boundary F1, covering and Hausdorff distance, on one episode, against the naive per-draw loop (the
ordinary metric functions called once per draw).

Usage::

    TUMBENCH_DATA_MIRROR=/work/shared/data .venv/bin/python benchmarks/bench_controls.py [--draws 1000]

With the mirror, the reference is episode 0-0's union reference (1241 frames, min_length 3);
without it, a synthetic reference of the same size. Predicted segment counts: 100, 175 and 250
(the range of the segmenters on 0-0). Both methods must give the same scores on a subset of
draws; the script checks that before timing. The loop is timed on ``--loop-draws`` draws (50 by
default; it is linear in R) and scaled to R.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from evaluation.controls import chance_controls, chance_scores_loop, random_boundaries
from evaluation.segments import Segments, reference_segments
from pipeline.manifest import load_manifest

TOLERANCES = list(range(11))


def reference():
    mirror = os.environ.get("TUMBENCH_DATA_MIRROR")
    if mirror and (Path(mirror) / "tum-kitchen").is_dir():
        spec = load_manifest("tum_kitchen").episode("0-0").labels
        labels = pd.read_csv(Path(mirror) / "tum-kitchen" / spec["file"]).iloc[slice(*spec["rows"])]
        return reference_segments(labels.reset_index(drop=True), "union", 3), "0-0 (real labels)"
    lengths = np.random.default_rng(0).integers(1, 25, 101)
    labels = pd.DataFrame({"a": np.repeat(np.arange(len(lengths)) % 2, lengths)})
    return reference_segments(labels, "a", 3), f"synthetic ({len(labels)} frames)"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--draws", type=int, default=1000)
    parser.add_argument("--loop-draws", type=int, default=50)
    args = parser.parse_args()
    ref, name = reference()
    n = ref.all.n_frames
    print(f"episode {name}: {n} frames, {len(ref.kept)} kept reference segments; tolerances 0..10, "
          f"3 readings + boundary F1 + covering + Hausdorff; load: {os.getloadavg()[0]:.2f}")
    for k in (100, 175, 250):
        predicted = Segments.from_boundaries(np.linspace(0, n, k + 1).astype(int)[1:-1], n)
        # Same numbers first, or the timing means nothing.
        c20 = chance_controls(ref, predicted, tolerance=4, tolerances=TOLERANCES, n_draws=20, random_state=1)
        rng = np.random.default_rng([1, n, k])
        same = chance_scores_loop(ref, random_boundaries(n, k, 20, rng), n, tolerances=[4] + TOLERANCES, margin=4)
        for metric, draws in c20.random.items():
            np.testing.assert_allclose(draws, same[metric][:, 0] if same[metric].ndim == 2 else same[metric])

        wall, cpu = time.perf_counter(), time.process_time()
        chance_controls(ref, predicted, tolerance=4, tolerances=TOLERANCES, n_draws=args.draws, random_state=0)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        boundaries = random_boundaries(n, k, args.loop_draws, random_state=0)
        loop_wall, loop_cpu = time.perf_counter(), time.process_time()
        chance_scores_loop(ref, boundaries, n, tolerances=[4] + TOLERANCES, margin=4)
        scale = args.draws / args.loop_draws
        loop_wall, loop_cpu = (time.perf_counter() - loop_wall) * scale, (time.process_time() - loop_cpu) * scale
        print(f"K = {k:3d}, R = {args.draws}: vectorised {wall:6.3f} s wall ({cpu:6.3f} s CPU);  naive loop "
              f"{loop_wall:7.2f} s wall ({loop_cpu:7.2f} s CPU; timed on {args.loop_draws} draws, scaled);  "
              f"loop / vectorised = {loop_wall / wall:6.1f} (wall), {loop_cpu / cpu:6.1f} (CPU)")


if __name__ == "__main__":
    main()
