"""Time the TSSB segmenters and score them against the published mean covering.

Usage::

    TUMBENCH_DATA_MIRROR=/work/shared/data .venv/bin/python benchmarks/bench_tssb.py \\
        [--methods clasp,clasp_known,binseg_tssb,pelt_tssb,zero] [--series ArrowHead,Beef] [--out DIR]

Each method runs in a fresh Python process of its own (so its imports and numba's compilation
are its own), with BLAS on one thread (threadpoolctl) and the segmenter's own threads at its
config's value (ClaSP: ``n_jobs: 1``). In that process:

- ``first_s``: the first fit (wall), which includes numba's compilation for ClaSP;
- ``again_s``: the same series fitted again in the same process: ``first_s - again_s`` is the
  one-off compile (and import) cost, reported as ``compile_s``;
- ``wall_s`` / ``cpu_s``: every series fitted once after that (time.perf_counter, and
  time.process_time, which counts every thread of the process);
- ``peak_rss_mib``: the process's peak resident memory (resource.getrusage, ru_maxrss).

Covering per series is :func:`evaluation.metrics.covering.segment_covering` of desc.txt's change
points against the fit's. The published sheets round each series to 3 decimals; the mean of ours
is given both unrounded and of the rounded values (``mean_r3``). The published means are the
column means of the sheets in ``$TUMBENCH_DATA_MIRROR/tssb/published/`` (unknown number of
segments: ClaSP 0.8547, BinSeg 0.5749, PELT 0.581; known: ClaSP 0.9307, BinSeg). The load average
is printed before and after, since the machine is shared.

The series are read with a minimal reader of ``tssb/datasets`` (desc.txt: ``name,window_size,
cp1,...``; one value per line per series); the window size is the metadata a config names as
``episode:window_size``, and the reference's segment count is what ``n_segments: reference``
reads.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

PROJECT = Path(__file__).resolve().parent.parent
#: The published column of each method: (sheet, column).
PUBLISHED = {"clasp": ("unknown", "ClaSP"), "clasp_known": ("known", "ClaSP"), "binseg": ("unknown", "BinSeg"),
             "binseg_tssb": ("unknown", "BinSeg"), "pelt": ("unknown", "PELT"), "pelt_tssb": ("unknown", "PELT"),
             "pelt_ar": ("unknown", "PELT"), "binseg_known": ("known", "BinSeg")}
METADATA_PREFIX = "episode:"


def read_tssb(mirror: Path, names=None) -> list[dict]:
    """The TSSB series of ``mirror/tssb/datasets``: name, window size, change points and values."""
    root = mirror / "tssb" / "datasets"
    out = []
    for line_no, line in enumerate((root / "desc.txt").read_text().splitlines(), 1):
        if not line.strip():
            continue
        name, w, *cps = line.split(",")
        if names and name not in names:
            continue
        values = np.loadtxt(root / f"{name}.txt", dtype=np.float64)
        if values.ndim != 1 or not np.all(np.isfinite(values)):
            raise ValueError(f"{root / (name + '.txt')}: expected one finite value per line")
        out.append({"name": name, "window_size": int(w), "cps": [int(c) for c in cps], "values": values,
                    "line": line_no})
    return out


def segmenter_params(name: str) -> dict:
    """conf/segmenter/<name>.yaml as the harness composes it."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(PROJECT / "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"segmenter={name}", "cache_dir=.cache/tumbench"])
    return OmegaConf.to_container(cfg.segmenter, resolve=True)


def with_metadata(params: dict, metadata: dict) -> dict:
    """``params`` with every ``episode:<key>`` value replaced by the series' metadata."""
    return {k: metadata[v[len(METADATA_PREFIX):]] if isinstance(v, str) and v.startswith(METADATA_PREFIX) else v
            for k, v in params.items()}


def worker(method: str, mirror: Path, names) -> dict:
    """Fit ``method`` on every series in this process; per-series results and the timings."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    from hydra.utils import instantiate

    from evaluation.metrics.covering import segment_covering
    from evaluation.segments import Segments

    params = segmenter_params(method)
    series = read_tssb(mirror, names)

    def fit(s):
        metadata = {"window_size": s["window_size"], "n_segments": len(s["cps"]) + 1}
        seg = instantiate(with_metadata(params, metadata), _convert_="all")
        n = len(s["values"])
        reference = Segments.from_boundaries(s["cps"], n)
        t0, c0 = time.perf_counter(), time.process_time()
        seg.fit(s["values"][:, None], 1.0, reference=reference if seg.uses_reference else None)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        cover = segment_covering(reference, Segments.from_boundaries(seg.boundaries_, n))
        return {"series": s["name"], "n": n, "found": [int(b) for b in seg.boundaries_], "covering": cover,
                "wall_s": wall, "cpu_s": cpu}

    first = fit(series[0])
    again = fit(series[0])
    rows = [again] + [fit(s) for s in series[1:]]
    return {"method": method, "first_s": first["wall_s"], "again_s": again["wall_s"],
            "compile_s": first["wall_s"] - again["wall_s"], "rows": rows,
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def published_means(mirror: Path) -> dict:
    sheets = {s: pd.read_csv(mirror / "tssb" / "published" / f"segmentation_covering_{s}.csv", index_col="dataset")
              for s in ("unknown", "known")}
    return sheets


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--methods", default="clasp,clasp_known,binseg_tssb,pelt_tssb,zero")
    parser.add_argument("--series", default=None, help="comma-separated series names (default: all 75)")
    parser.add_argument("--mirror", default=os.environ.get("TUMBENCH_DATA_MIRROR", str(PROJECT.parent / "shared" / "data")))
    parser.add_argument("--out", default=None, help="folder for per-series results (tssb_<method>.csv) and summary.json")
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    mirror = Path(args.mirror)
    names = args.series.split(",") if args.series else None
    if args.worker:
        json.dump(worker(args.worker, mirror, names), sys.stdout)
        return 0

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} cores", flush=True)
    sheets = published_means(mirror)
    summary = []
    for method in args.methods.split(","):
        cmd = [sys.executable, __file__, "--worker", method, "--mirror", str(mirror)]
        if args.series:
            cmd += ["--series", args.series]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            print(f"{method}: failed (exit {done.returncode}):\n{done.stderr[-2000:]}")
            continue
        result = json.loads(done.stdout)
        rows = pd.DataFrame(result["rows"]).set_index("series")
        line = {"method": method, "series": len(rows), "process_s": time.perf_counter() - t0,
                "first_s": result["first_s"], "again_s": result["again_s"], "compile_s": result["compile_s"],
                "wall_s": rows["wall_s"].sum(), "cpu_s": rows["cpu_s"].sum(),
                "peak_rss_mib": result["peak_rss_mib"], "mean": rows["covering"].mean(),
                "mean_r3": rows["covering"].round(3).mean()}
        if method in PUBLISHED:
            sheet, column = PUBLISHED[method]
            pub = sheets[sheet].loc[rows.index, column]
            rows["published"] = pub
            line.update(published=pub.mean(), gap=line["mean_r3"] - pub.mean(),
                        same_r3=int((rows["covering"].round(3) == pub.round(3)).sum()))
        summary.append(line)
        print(f"{method}: mean covering {line['mean']:.4f} over {len(rows)} series"
              + (f" (published {line['published']:.4f})" if "published" in line else "")
              + f", compile {line['compile_s']:.1f} s, fits {line['wall_s']:.1f} s", flush=True)
        if args.out:
            from pipeline.atomic import atomic_write_text

            Path(args.out).mkdir(parents=True, exist_ok=True)
            atomic_write_text(Path(args.out) / f"tssb_{method}.csv", rows.to_csv())
    table = pd.DataFrame(summary)
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(table.round(4).to_string(index=False))
    if args.out:
        from pipeline.atomic import atomic_write_text

        atomic_write_text(Path(args.out) / "summary.json", table.to_json(orient="records", indent=1))
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
