"""Where the test suite's time goes: wall time against the CPU floor, and the CPU by part.

Runs the README's test command (``python -m pytest -q -n auto --dist worksteal``, extra pytest
arguments after ``--``) from the project root with a timing plugin (``_suite_timing.py``) and
without pytest's cache folder (so the tree stays as it was), and prints:

- the wall time, the CPU time of the whole process tree (user + system: pytest, its workers,
  their preloaded servers and every process the tests started), and the floor that CPU time sets
  on the wall time with this machine's cores busy all the time (CPU / cores);
- that CPU split into the tests' own processes, the processes they started, and what lies outside
  any test (collection, the workers' and servers' start-up);
- the same for the fast tier (``not slow``) and the end-to-end (``slow``) tests;
- when each worker ran its first test and ended its last, and the most expensive tests and files.

With ``--baseline fresh`` it first runs the same command with every CLI start a fresh ``exec``
(``TUMBENCH_TESTS_FRESH_PROCESSES=1``, the suite without ``tests/preloaded.py``'s forks) and
prints both side by side with their ratio. The data mirror is read from ``TUMBENCH_DATA_MIRROR``
or ``--mirror``.

Usage::

    TUMBENCH_DATA_MIRROR=/path/to/data .venv/bin/python benchmarks/profile_suite.py [--baseline fresh] [-- -m "not slow"]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

PROJECT = Path(__file__).resolve().parent.parent
BENCHMARKS = Path(__file__).resolve().parent
README_TEST_ARGS = ["-q", "-n", "auto", "--dist", "worksteal"]


def run_suite(pytest_args: list[str], env: dict) -> dict:
    """Run pytest once; its wall time, its process tree's CPU time and the per-test lines."""
    with tempfile.TemporaryDirectory(prefix="profile-suite-") as tmp:
        lines = Path(tmp) / "tests.jsonl"
        env = dict(env, TUMBENCH_SUITE_TIMING=str(lines), MPLBACKEND="Agg",
                   PYTHONPATH=os.pathsep.join(p for p in (str(BENCHMARKS), env.get("PYTHONPATH", "")) if p))
        cmd = [sys.executable, "-m", "pytest", *README_TEST_ARGS, "-p", "no:cacheprovider", "-p", "_suite_timing",
               *pytest_args]
        start = time.time()
        with open(Path(tmp) / "output.txt", "w+") as log:
            proc = subprocess.Popen(cmd, cwd=PROJECT, env=env, stdout=log, stderr=subprocess.STDOUT)
            # wait4 on pytest counts the whole tree: every process is waited for by its parent, so
            # pytest's usage includes its workers', theirs their servers', the servers' their forks'.
            _, status, usage = os.wait4(proc.pid, 0)
            wall = time.time() - start
            proc.returncode = os.waitstatus_to_exitcode(status)
            log.seek(0)
            out = log.read()
        tests = [json.loads(line) for line in lines.read_text().splitlines()] if lines.exists() else []
    summary = out.strip().splitlines()[-1] if out.strip() else ""
    if proc.returncode != 0:
        print(out[-4000:], file=sys.stderr)
        raise SystemExit(f"the suite failed (exit {proc.returncode}): {summary}")
    return {"wall": wall, "user": usage.ru_utime, "sys": usage.ru_stime, "tests": tests, "start": start,
            "summary": summary}


def _split(rows: list[dict]) -> tuple[float, float, float]:
    own = sum(r["own"] for r in rows)
    processes = sum(r["processes"] for r in rows)
    return own, processes, own + processes


def report(name: str, run: dict, cores: int, top: int) -> None:
    cpu = run["user"] + run["sys"]
    tests = run["tests"]
    print(f"\n== {name}: {run['summary']}")
    print(f"wall {run['wall']:.1f} s; CPU {cpu:.1f} s (user {run['user']:.1f}, system {run['sys']:.1f}) on {cores} cores: "
          f"floor CPU / cores = {cpu / cores:.1f} s, wall / floor = {run['wall'] / (cpu / cores):.2f}")
    own, processes, in_tests = _split(tests)
    print(f"CPU in tests {in_tests:.1f} s: the tests' own processes {own:.1f} s, the processes they started "
          f"{processes:.1f} s; outside any test (collection, start-up of workers and servers) {cpu - in_tests:.1f} s")
    for tier, rows in (("fast tier (not slow)", [r for r in tests if not r["slow"]]),
                       ("end-to-end (slow)", [r for r in tests if r["slow"]])):
        o, p, t = _split(rows)
        print(f"  {tier:22s} {len(rows):4d} tests: CPU {t:6.1f} s (own {o:6.1f}, processes {p:6.1f}); "
              f"sum of test wall times {sum(r['wall'] for r in rows):6.1f} s")
    by_worker = defaultdict(list)
    for r in tests:
        by_worker[r["worker"]].append(r)
    for worker, rows in sorted(by_worker.items()):
        first = min(r["start"] for r in rows) - run["start"]
        last = max(r["start"] + r["wall"] for r in rows) - run["start"]
        print(f"  worker {worker}: {len(rows)} tests, first started at {first:.1f} s, last ended at {last:.1f} s, "
              f"busy {sum(r['wall'] for r in rows):.1f} s")
    print(f"the {top} tests with the most CPU (own + processes, wall):")
    for r in sorted(tests, key=lambda r: -(r["own"] + r["processes"]))[:top]:
        print(f"  {r['own'] + r['processes']:6.1f} s ({r['own']:5.1f} + {r['processes']:5.1f}), wall {r['wall']:5.1f} s  {r['test']}")
    files = defaultdict(lambda: [0.0, 0.0, 0])
    for r in tests:
        f = files[r["test"].split("::")[0]]
        f[0] += r["own"] + r["processes"]
        f[1] += r["wall"]
        f[2] += 1
    print("files by CPU:")
    for path, (c, w, n) in sorted(files.items(), key=lambda kv: -kv[1][0])[:top]:
        print(f"  {c:6.1f} s CPU, {w:6.1f} s wall, {n:3d} tests  {path}")


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", choices=["none", "fresh"], default="none",
                        help="also run the suite with every CLI start a fresh exec, first, and compare")
    parser.add_argument("--mirror", help="the data mirror (default: $TUMBENCH_DATA_MIRROR)")
    parser.add_argument("--top", type=int, default=15, help="how many tests and files to list")
    args = parser.parse_args(argv)
    env = dict(os.environ)
    if args.mirror:
        env["TUMBENCH_DATA_MIRROR"] = str(Path(args.mirror).resolve())
    if not env.get("TUMBENCH_DATA_MIRROR"):
        parser.error("set TUMBENCH_DATA_MIRROR or give --mirror: the real-data tests need the data")
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0]
    print(f"pytest {' '.join(README_TEST_ARGS + extra)}; {cores} cores, load average {load:.1f}")
    runs = {}
    if args.baseline == "fresh":
        runs["baseline: every start a fresh exec"] = run_suite(extra, dict(env, TUMBENCH_TESTS_FRESH_PROCESSES="1"))
    runs["current: CLI starts forked from the preloaded server"] = run_suite(extra, env)
    for name, run in runs.items():
        report(name, run, cores, args.top)
    if len(runs) == 2:
        (_, base), (_, cur) = runs.items()
        cpu = lambda r: r["user"] + r["sys"]  # noqa: E731
        print(f"\nratio baseline / current: wall {base['wall'] / cur['wall']:.2f}x, CPU {cpu(base) / cpu(cur):.2f}x")
    print(f"load average at the end {os.getloadavg()[0]:.1f} (at the start {load:.1f})")


if __name__ == "__main__":
    main()
