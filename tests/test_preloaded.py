"""The preloaded starts of the CLI tests behave as fresh processes in what the tests read."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

import preloaded

pytestmark = pytest.mark.slow  # the first start of a worker's server imports every library

PROBE = textwrap.dedent('''
    import atexit, json, os, subprocess, sys
    import numpy as np

    mode = sys.argv[1]
    atexit.register(lambda: print("atexit ran", flush=True))
    print(json.dumps({"cwd": os.getcwd(), "argv0": sys.argv[0], "args": sys.argv[1:], "path0": sys.path[0],
                      "path1": sys.path[1], "marker": os.environ.get("PROBE_MARKER"), "umask": os.umask(0),
                      "draw": float(np.random.random()), "sid_is_pid": os.getsid(0) == os.getpid(),
                      "main_file": getattr(sys.modules["__main__"], "__file__", None),
                      "foreign_globals": sorted(k for k in ("PRELOAD", "Process", "start", "Path") if k in globals())}))
    print("to stderr", file=sys.stderr, end="")  # unflushed at exit
    if mode == "exit3":
        sys.exit(3)
    if mode == "raise":
        raise ValueError("told to raise")
    if mode == "grandchild":  # a descendant that keeps stdout open after the probe has ended
        subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.5); print('late')"])
    if mode == "sleep":
        import time; time.sleep(60)
''')


@pytest.fixture
def probe(tmp_path):
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "probe_mod.py").write_text(PROBE)
    (tmp_path / "work").mkdir()
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "mods"), PROBE_MARKER="m1")
    env.pop(preloaded.FRESH_ENV, None)

    def run(mode, *, fresh, **kw):
        out = preloaded.run([sys.executable, "-m", "probe_mod", mode], cwd=tmp_path / "work", env=env,
                            fresh=fresh, umask=0o027, **kw)
        lines = out.stdout.splitlines()
        import json
        return out, (json.loads(lines[0]) if lines and lines[0].startswith("{") else None)

    return run


@pytest.mark.parametrize("mode, code", [("ok", 0), ("exit3", 3), ("raise", 1)])
def test_a_forked_start_gives_what_a_fresh_one_gives(probe, mode, code, monkeypatch):
    monkeypatch.delenv(preloaded.FRESH_ENV, raising=False)
    fresh, fresh_info = probe(mode, fresh=True)
    forked, forked_info = probe(mode, fresh=False)
    assert fresh.returncode == forked.returncode == code
    assert forked.stdout.splitlines()[1:] == fresh.stdout.splitlines()[1:] == ["atexit ran"]
    assert forked.stderr.startswith("to stderr") and fresh.stderr.startswith("to stderr")
    if mode == "raise":
        assert forked.stderr.rstrip().endswith("ValueError: told to raise")
    for key in ("cwd", "argv0", "args", "path0", "path1", "marker", "umask", "sid_is_pid", "main_file",
                "foreign_globals"):
        assert forked_info[key] == fresh_info[key], key
    assert forked_info["argv0"].endswith("probe_mod.py") and forked_info["umask"] == 0o027


def test_each_forked_child_draws_its_own_numpy_random_numbers(probe, monkeypatch):
    monkeypatch.delenv(preloaded.FRESH_ENV, raising=False)
    draws = {probe("ok", fresh=False)[1]["draw"] for _ in range(3)}
    assert len(draws) == 3


def test_a_run_waits_for_every_holder_of_its_output(probe, monkeypatch):
    monkeypatch.delenv(preloaded.FRESH_ENV, raising=False)
    forked, _ = probe("grandchild", fresh=False)
    assert forked.stdout.splitlines()[-1] == "late"


def test_timeout_kill_and_concurrent_children(tmp_path, probe, monkeypatch):
    monkeypatch.delenv(preloaded.FRESH_ENV, raising=False)
    with pytest.raises(subprocess.TimeoutExpired):
        probe("sleep", fresh=False, timeout=1.0)
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "mods"))
    cmd = [sys.executable, "-m", "probe_mod", "sleep"]
    procs = [preloaded.start(cmd, cwd=tmp_path, env=env, start_new_session=True) for _ in range(2)]
    assert all(isinstance(p, preloaded.Process) for p in procs) and procs[0].pid != procs[1].pid
    # Its own session (its pid is its group) as soon as start() returns, as with Popen.
    os.killpg(procs[0].pid, signal.SIGKILL)
    assert procs[1].poll() is None
    procs[1].kill()
    assert [p.wait(timeout=10) for p in procs] == [-signal.SIGKILL] * 2
    # The server goes on after a timeout and a kill.
    out, info = probe("ok", fresh=False)
    assert out.returncode == 0 and info["marker"] == "m1"


def test_an_import_time_variable_that_differs_gets_a_server_of_its_own(tmp_path, probe, monkeypatch):
    monkeypatch.delenv(preloaded.FRESH_ENV, raising=False)
    probe("ok", fresh=False)  # a server exists
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "mods"), OMP_NUM_THREADS="7")
    before = set(map(id, preloaded._servers.values()))
    proc = preloaded.start([sys.executable, "-m", "probe_mod", "ok"], cwd=tmp_path, env=env)
    assert isinstance(proc, preloaded.Process) and id(proc._server) not in before
    assert proc._server.env["OMP_NUM_THREADS"] == "7"  # what the libraries were imported with
    proc.communicate(timeout=60)
    assert proc.returncode == 0


def test_a_start_that_cannot_happen_is_an_error_and_the_server_goes_on(tmp_path, probe, monkeypatch):
    monkeypatch.delenv(preloaded.FRESH_ENV, raising=False)
    with pytest.raises(preloaded.ServerError, match="could not start"):
        preloaded.start([sys.executable, "-m", "probe_mod", "ok"], cwd=tmp_path / "no_such_folder", env=dict(os.environ))
    out, info = probe("ok", fresh=False)
    assert out.returncode == 0 and info["marker"] == "m1"
