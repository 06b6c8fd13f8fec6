"""No process of a run outlives it: not after ``segment_timeout_s``, not after ``kill -9`` or
``pkill -f``.

Each test runs the real CLI with a segmenter (defined only here) that starts joblib's loky workers
and sleeps in them. Every process of the run inherits a marker in its environment; after the run
ends, /proc must hold no process with that marker.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import textwrap
import time
import uuid
from pathlib import Path

import pytest

from harness_utils import command, make_toy_project, only_run_folder, quiet_base

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not Path("/proc/self/environ").exists(),
                                                   reason="needs /proc to list processes")]

LOKY_SEGMENTER = textwrap.dedent('''
    """Starts loky workers and a helper program, writes their pids, then makes them sleep."""
    import json
    import os
    import subprocess
    import time

    import numpy as np

    from pipeline.segmenters.base import Segmenter


    class LokySleeper(Segmenter):
        name = "loky_sleeper"

        def __init__(self, sleep_s=120.0, workers=2):
            self.sleep_s = sleep_s
            self.workers = workers

        def _fit(self, X, fps, *, reference=None):
            from joblib.externals.loky import get_reusable_executor

            executor = get_reusable_executor(max_workers=self.workers)
            pids = {executor.submit(os.getpid).result() for _ in range(8 * self.workers)}
            futures = [executor.submit(time.sleep, self.sleep_s) for _ in range(self.workers)]
            # A segmenter may also run a program of its own (a solver binary, say).
            helper = subprocess.Popen(["sleep", str(self.sleep_s)], stdin=subprocess.DEVNULL,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            with open(os.environ["LOKY_PIDS"], "w") as fh:
                json.dump({"fitter": os.getpid(), "workers": sorted(pids), "helper": helper.pid}, fh)
            for f in futures:
                f.result()
            self.boundaries_ = np.array([len(X) // 2])
''')


@pytest.fixture()
def project(tmp_path):
    make_toy_project(tmp_path)
    (tmp_path / "lokyseg.py").write_text(LOKY_SEGMENTER)
    (tmp_path / "conf" / "segmenter" / "loky_sleeper.yaml").write_text(
        "_target_: lokyseg.LokySleeper\nsleep_s: 120.0\nworkers: 2\n")
    return tmp_path


def marked_processes(marker: str) -> list[int]:
    """Pids of live processes whose environment holds ``marker`` (zombies have none left)."""
    found = []
    needle = f"TUMBENCH_TEST_MARK={marker}".encode()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if needle in (entry / "environ").read_bytes():
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def wait_until_gone(marker: str, seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while (alive := marked_processes(marker)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive


def kill_leftovers(marker: str) -> None:
    """Clean up after a failing test: only the processes this test started (by their pids)."""
    for pid in marked_processes(marker):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def start_tumbench(project: Path, args: list[str], mirror: Path, marker: str) -> subprocess.Popen:
    """The CLI in the background, output to files: a pipe held open by a surviving worker would
    make waiting for the output wait for the worker too, and hide it."""
    env = dict(os.environ, PYTHONPATH=str(project), TUMBENCH_DATA_MIRROR=str(mirror), MPLBACKEND="Agg",
               TUMBENCH_TEST_MARK=marker, LOKY_PIDS=str(project / "pids.json"))
    base = quiet_base(project, args, mlflow=True, figures=True)
    with open(project / "stdout.txt", "wb") as out, open(project / "stderr.txt", "wb") as err:
        return subprocess.Popen(command(base, args), cwd=project, env=env, stdin=subprocess.DEVNULL,
                                stdout=out, stderr=err, start_new_session=True)


def test_timeout_kills_the_fitter_its_loky_workers_and_its_programs(project, data_mirror):
    marker = uuid.uuid4().hex
    proc = start_tumbench(project, ["segmenter=loky_sleeper", "segment_timeout_s=8", "tracking=none",
                                    "dataset.episodes=[0-0]"], data_mirror, marker)
    try:
        # Exit 1: the run's only episode timed out (every episode failed).
        assert proc.wait(timeout=300) == 1, (project / "stderr.txt").read_text()[-3000:]
        alive = wait_until_gone(marker, 5)
        rec = json.loads((only_run_folder(project) / "records.jsonl").read_text().splitlines()[0])
        assert rec["status"] == "timeout"
        started = json.loads((project / "pids.json").read_text())
        assert started["workers"], "the segmenter started no loky worker: the test proves nothing"
        assert alive == [], f"still running after the run ended: {alive} (started: {started})"
    finally:
        if proc.poll() is None:
            proc.kill()
        kill_leftovers(marker)


@pytest.mark.parametrize("timeout, how", [("null", "kill -9"), ("600", "kill -9"), ("null", "pkill -f")])
def test_killing_tumbench_leaves_no_process_behind(project, data_mirror, timeout, how):
    """``kill -9`` of tumbench alone; or SIGTERM to every process with tumbench's command line, as
    ``pkill -f`` sends it: tumbench and the fork that fits (loky's workers and a segmenter's own
    programs have command lines of their own, so they get no signal from us)."""
    marker = uuid.uuid4().hex
    pids_file = project / "pids.json"
    proc = start_tumbench(project, ["segmenter=loky_sleeper", f"segment_timeout_s={timeout}", "tracking=none",
                                    "dataset.episodes=[0-0]"], data_mirror, marker)
    try:
        deadline = time.monotonic() + 180
        while not pids_file.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert pids_file.exists(), "the fit never started"
        time.sleep(0.3)  # the workers are now sleeping in their tasks
        assert len(marked_processes(marker)) >= 4  # tumbench, the fitter, a worker, the helper
        if how == "kill -9":
            os.kill(proc.pid, signal.SIGKILL)  # tumbench alone: its children get no signal from us
        else:
            for pid in (proc.pid, json.loads(pids_file.read_text())["fitter"]):
                os.kill(pid, signal.SIGTERM)
        proc.wait()
        alive = wait_until_gone(marker, 10)
        assert alive == [], f"still running after {how} of tumbench: {alive}"
    finally:
        if proc.poll() is None:
            proc.kill()
        kill_leftovers(marker)
