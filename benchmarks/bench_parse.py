"""Parse a headerless motion file of poses_train.bvh's shape and run forward kinematics on its 13
episodes: time and peak memory of tumbench's reader against a baseline, side by side.

Usage::

    TUMBENCH_DATA_MIRROR=/work/shared/data .venv/bin/python benchmarks/bench_parse.py [--repeat 3]

The synthetic file has 26059 lines of 87 numbers (about 21 MB, as the published poses_train.bvh):
per channel a seeded random walk at the magnitudes of TUM Kitchen (root position in mm around the
kitchen, angles in degrees), printed with ``%g`` (6 significant digits), single spaces. The
hierarchy (channel layout and bone offsets) is that of poses_0-0.bvh, from the data mirror or
downloaded through the manifest.

Methods, each in a fresh Python process so that its peak resident memory is its own:

* ``tumbench``: :func:`pipeline.parsers.bvh_motion.read_bvh_motion` (every token checked), then
  :func:`pipeline.parsers.bvh.bvh_to_poses` on each episode's rows (the manifest's ranges);
* ``genfromtxt``: ``numpy.genfromtxt(path, delimiter=" ")``, as public code reads this file, then
  the same forward kinematics.

Both must give identical arrays (checked). Printed: parse, FK and total seconds (best of
``--repeat``), peak RSS of the process (MB; the imports alone take most of it, shown as "RSS
before"), the peak of what parsing and FK allocate (tracemalloc, in a second untimed pass), and
the ratios baseline / tumbench. Target: total under 5 s and peak under 1 GB.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

N_FRAMES, N_CHANNELS = 26059, 87


def skeleton_path() -> Path:
    from pipeline.datasets import load_dataset

    return load_dataset("tum_kitchen", progress=False).fetch("poses_0-0.bvh")


def episode_rows() -> list[tuple[int, int]]:
    from pipeline.manifest import load_manifest

    manifest = load_manifest("tum_kitchen")
    return [tuple(p["rows"]) for e in manifest.episodes.values() for p in e.poses if p["file"] == "poses_train.bvh"]


def write_synthetic(path: Path, random_state: int = 0) -> None:
    rng = np.random.default_rng(random_state)
    steps = rng.normal(0.0, 1.0, size=(N_FRAMES, N_CHANNELS))
    values = np.cumsum(steps, axis=0)
    values[:, :3] = values[:, :3] * 5.0 + np.array([2000.0, 2500.0, 850.0])  # root position, mm
    values[:, 3:] = (values[:, 3:] * 2.0 + 180.0) % 360.0 - 180.0  # angles, degrees
    np.savetxt(path, values, fmt="%g", delimiter=" ")


def parse_and_fk(method: str, path: Path, hierarchy, rows):
    """(frames, episode positions, parse seconds, FK seconds)."""
    from pipeline.parsers.bvh import bvh_to_poses, with_frames

    t0 = time.perf_counter()
    if method == "tumbench":
        from pipeline.parsers.bvh_motion import read_bvh_motion

        frames = read_bvh_motion(path, hierarchy.n_channels).frames
    else:
        frames = np.genfromtxt(path, delimiter=" ")
    t1 = time.perf_counter()
    motion = with_frames(hierarchy, frames, path)
    episodes = [bvh_to_poses(motion, r) for r in rows]
    return frames, episodes, t1 - t0, time.perf_counter() - t1


def run_one(method: str, path: Path, skeleton: Path, rows: list[tuple[int, int]]) -> dict:
    import tracemalloc

    from pipeline.parsers.bvh import read_bvh

    hierarchy = read_bvh(skeleton)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    frames, episodes, parse_s, fk_s = parse_and_fk(method, path, hierarchy, rows)
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    assert sum(len(e) for e in episodes) == N_FRAMES
    checksum = float(np.add.reduce([e.to_numpy().sum() for e in episodes]))
    frames_sum = float(frames.sum())
    del frames, episodes
    tracemalloc.start()  # a second, untimed pass: the peak of what parsing and FK allocate
    parse_and_fk(method, path, hierarchy, rows)
    traced_peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return {"parse_s": parse_s, "fk_s": fk_s, "total_s": parse_s + fk_s, "checksum": checksum,
            "frames_sum": frames_sum, "peak_rss_mb": peak_rss, "rss_before_mb": rss_before,
            "traced_peak_mb": traced_peak}


def measure(method: str, path: Path, skeleton: Path, repeat: int) -> dict:
    best = None
    for _ in range(repeat):
        out = subprocess.run([sys.executable, __file__, "--child", method, str(path), str(skeleton)],
                             capture_output=True, text=True, check=True)
        result = json.loads(out.stdout.strip().splitlines()[-1])
        if best is None or result["total_s"] < best["total_s"]:
            best = {**result, "peak_rss_mb": max(result["peak_rss_mb"], (best or result)["peak_rss_mb"])}
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--child", nargs=3, metavar=("METHOD", "FILE", "SKELETON"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        method, path, skeleton = args.child
        print(json.dumps(run_one(method, Path(path), Path(skeleton), episode_rows())))
        return
    skeleton = skeleton_path()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "poses_train_synthetic.bvh"
        write_synthetic(path)
        print(f"synthetic headerless file: {N_FRAMES} x {N_CHANNELS}, {path.stat().st_size / 1e6:.1f} MB; "
              f"13 episodes; skeleton {skeleton}; load average {os.getloadavg()[0]:.2f} "
              f"({os.cpu_count()} cores); best of {args.repeat}")
        ours = measure("tumbench", path, skeleton, args.repeat)
        base = measure("genfromtxt", path, skeleton, args.repeat)
    assert ours["frames_sum"] == base["frames_sum"] and ours["checksum"] == base["checksum"], \
        "the two methods read different numbers"
    print(f"{'method':<12} {'parse s':>8} {'FK s':>7} {'total s':>8} {'peak RSS MB':>12} {'RSS before MB':>14} "
          f"{'allocated peak MB':>18}")
    for name, r in (("tumbench", ours), ("genfromtxt", base)):
        print(f"{name:<12} {r['parse_s']:8.3f} {r['fk_s']:7.3f} {r['total_s']:8.3f} {r['peak_rss_mb']:12.0f} "
              f"{r['rss_before_mb']:14.0f} {r['traced_peak_mb']:18.0f}")
    print(f"ratio genfromtxt / tumbench: parse {base['parse_s'] / ours['parse_s']:.1f}x, total "
          f"{base['total_s'] / ours['total_s']:.1f}x, peak RSS {base['peak_rss_mb'] / ours['peak_rss_mb']:.2f}x, "
          f"allocated peak {base['traced_peak_mb'] / ours['traced_peak_mb']:.1f}x")
    ok = ours["total_s"] < 5 and ours["peak_rss_mb"] < 1024
    print(f"target (total < 5 s, peak < 1 GB): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
