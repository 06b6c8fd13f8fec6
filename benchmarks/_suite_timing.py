"""pytest plugin of ``profile_suite.py``: one JSON line per test with its wall time and CPU time.

Loaded with ``-p _suite_timing`` (``benchmarks/`` on ``PYTHONPATH``); writes to the file named
by ``TUMBENCH_SUITE_TIMING``, one line per test and worker (lines are short appends, so workers
can share the file). The CPU time of a test is split into:

- ``own``: the test process itself (user + system, ``RUSAGE_SELF``);
- ``processes``: the processes it started and waited for: fresh ones (``RUSAGE_CHILDREN``, which
  counts a process once it has been waited for, with its own waited-for descendants) and those
  forked by ``tests/preloaded.py``'s server (its ``children_cpu_s``).
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time

import pytest

OUT_ENV = "TUMBENCH_SUITE_TIMING"


def _cpu() -> tuple[float, float]:
    own = resource.getrusage(resource.RUSAGE_SELF)
    waited = resource.getrusage(resource.RUSAGE_CHILDREN)
    forked = getattr(sys.modules.get("preloaded"), "children_cpu_s", 0.0)
    return own.ru_utime + own.ru_stime, waited.ru_utime + waited.ru_stime + forked


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    own0, proc0 = _cpu()
    start = time.time()
    yield
    own1, proc1 = _cpu()
    line = {"test": item.nodeid, "worker": os.environ.get("PYTEST_XDIST_WORKER", "main"),
            "slow": item.get_closest_marker("slow") is not None, "start": start,
            "wall": time.time() - start, "own": own1 - own0, "processes": proc1 - proc0}
    path = os.environ.get(OUT_ENV)
    if path:
        with open(path, "a") as fh:
            fh.write(json.dumps(line) + "\n")
