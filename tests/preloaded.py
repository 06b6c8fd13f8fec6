"""Start the CLI in a process forked from an interpreter that has already imported the libraries.

A fresh ``tumbench`` process spends 1-3 s of CPU importing numpy, scipy, scikit-learn, pandas,
Hydra, matplotlib and MLflow before it reads its first override; the CLI tests start about fifty
of them. Here one server process per test worker imports those libraries once, and each CLI
start is a ``fork()`` of it: the same preloading idea as Android's Zygote or Ruby's Spring.

The child is an ordinary process of its own (its own pid, exit code, files, signals). Before it
runs the program it becomes what ``exec`` would have made it:

- its working directory, its environment (``os.environ``, so also C's ``getenv``), ``sys.argv``;
- ``sys.path`` rebuilt as Python builds it: the script's directory (or the working directory for
  ``python -m``), then ``PYTHONPATH``, then the installation's paths; importlib's caches emptied;
- stdin from /dev/null, stdout and stderr to files;
- the program then runs as ``__main__`` (:mod:`runpy`), and the interpreter ends as any other:
  an uncaught exception prints its traceback and exits 1, ``sys.exit(n)`` exits n, atexit
  handlers and non-daemon threads are waited for.

The server imports only third-party libraries, never this project's modules, so a test that
runs another checkout's ``python -m pipeline.app`` still gets that checkout's code.

What a fork cannot reproduce, and what falls back to a fresh ``exec`` instead
(:func:`run` does it by itself):

- an environment that differs from the server's in a variable read while a library is imported
  (``OMP_*``, ``OPENBLAS_*``, ``MKL_*``, ``MPL*``, ``MLFLOW_*``, ``PYTHON*`` other than
  ``PYTHONPATH``, the locale);
- the hash seed: every child of one server shares it, so a test of determinism across processes
  passes ``fresh=True``;
- a program other than the venv's ``tumbench`` or ``python -m <module>``.

``TUMBENCH_TESTS_FRESH_PROCESSES=1`` makes every start a fresh ``exec``: the same suite, at its
full cost, to check that nothing depends on the preloading.
"""

from __future__ import annotations

import atexit
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

#: Libraries the server imports before it forks (import errors are ignored: a missing optional
#: library is imported, or not, by the child itself).
PRELOAD = ("numpy", "scipy.optimize", "scipy.signal", "scipy.stats", "scipy.linalg", "scipy.special",
           "pandas", "sklearn.mixture", "sklearn.decomposition", "sklearn.preprocessing", "sklearn.base",
           "joblib", "hydra", "hydra.utils", "hydra.core.global_hydra", "hydra._internal.hydra",
           "omegaconf", "yaml", "matplotlib", "matplotlib.pyplot", "mlflow", "mlflow.tracking",
           "mlflow.entities", "mlflow.store.tracking.sqlalchemy_store", "mlflow.store.db.utils", "sqlalchemy",
           "alembic", "hmmlearn.hmm", "ruptures", "tqdm")

#: Environment variables a library reads while it is imported: a child whose value differs from
#: the server's is started fresh instead.
IMPORT_TIME_ENV = ("OMP_", "OPENBLAS_", "MKL_", "NUMEXPR_", "VECLIB_", "MPL", "MLFLOW_", "PYTHON", "LANG", "LC_")

FRESH_ENV = "TUMBENCH_TESTS_FRESH_PROCESSES"


def _import_time_env(env: dict) -> dict:
    return {k: v for k, v in env.items() if k.startswith(IMPORT_TIME_ENV) and k != "PYTHONPATH"}


# -- the server ---------------------------------------------------------------------------------

def _serve(requests, replies) -> dict:
    """The server's loop; returns (in the child only) the request the child is to run."""
    while True:
        line = requests.readline()
        if not line:
            os._exit(0)
        req = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            requests.close()
            replies.close()
            return req
        replies.write(json.dumps({"pid": pid}) + "\n")
        replies.flush()
        _, status, usage = os.wait4(pid, 0)
        replies.write(json.dumps({"pid": pid, "returncode": os.waitstatus_to_exitcode(status),
                                  "cpu_s": usage.ru_utime + usage.ru_stime}) + "\n")
        replies.flush()


def _become(req: dict, base_path: list[str]) -> None:
    """Turn the forked child into the process ``exec`` of ``req['argv']`` would have made."""
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    for fd, name in ((1, "stdout"), (2, "stderr")):
        out = os.open(req[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(out, fd)
        os.close(out)
    os.chdir(req["cwd"])
    if req.get("umask") is not None:
        os.umask(req["umask"])
    os.environ.clear()
    os.environ.update(req["env"])
    argv = req["argv"]
    if req["module"]:
        first, sys.argv = os.getcwd(), [argv[2], *argv[3:]]
    else:
        first, sys.argv = os.path.dirname(os.path.realpath(argv[0])), list(argv)
    extra = [p for p in req["env"].get("PYTHONPATH", "").split(os.pathsep) if p]
    sys.path[:] = [first, *[os.path.abspath(p) for p in extra], *base_path]
    sys.path_importer_cache.clear()
    import importlib
    importlib.invalidate_caches()


def _warm_up() -> None:
    """Fill caches that are pure functions of their input: ANTLR's lexer and parser DFAs, which
    Hydra's override parser otherwise builds again in every process (a few tenths of a second)."""
    try:
        from hydra.core.override_parser.overrides_parser import OverridesParser
        OverridesParser.create().parse_overrides(
            ["a=1", "+b.c=[x,2.5]", "~d", "e=${f}", "g=1,2", "h=null", "i=true", "j='k l'",
             "hydra.searchpath=[file:///tmp/x]", "m=range(1,3)", "n={o:p}", "q.r=[9-9]"])
    except Exception:  # noqa: BLE001 - a warm-up only
        pass


def _main() -> None:
    requests = os.fdopen(int(sys.argv[1]), "r")
    replies = os.fdopen(int(sys.argv[2]), "w")
    own = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    base_path = [p for p in sys.path[1:] if p not in own]
    import importlib
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 - optional library; the child imports it, or fails, itself
            pass
    _warm_up()
    # Objects made so far are never collected: a child's collections skip them (and so do not
    # touch, and copy, their pages), as the smaller heap of a fresh process would not have them.
    import gc
    gc.collect()
    gc.freeze()
    replies.write(json.dumps({"ready": True}) + "\n")
    replies.flush()
    req = _serve(requests, replies)
    _become(req, base_path)
    import runpy
    if req["module"]:
        runpy.run_module(req["argv"][2], run_name="__main__", alter_sys=True)
    else:
        runpy.run_path(req["argv"][0], run_name="__main__")


# -- the tests' side ----------------------------------------------------------------------------

class _Server:
    def __init__(self, env: dict):
        req_r, req_w = os.pipe()
        rep_r, rep_w = os.pipe()
        self.env = dict(env)
        self.log = tempfile.TemporaryFile()  # the server's own stderr, shown if it ends
        self.proc = subprocess.Popen([sys.executable, __file__, str(req_r), str(rep_w)], pass_fds=(req_r, rep_w),
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self.log,
                                     env=self.env)
        os.close(req_r)
        os.close(rep_w)
        self.requests = os.fdopen(req_w, "w")
        self.replies = os.fdopen(rep_r, "r")
        self.lock = threading.Lock()
        if json.loads(self._reply(120)).get("ready") is not True:
            raise RuntimeError("the preloaded server did not start")

    def _reply(self, timeout: float | None) -> str:
        if timeout is not None and not select.select([self.replies], [], [], timeout)[0]:
            raise TimeoutError
        line = self.replies.readline()
        if not line:
            self.log.seek(0)
            raise RuntimeError(f"the preloaded server ended (exit {self.proc.poll()}):\n"
                               f"{self.log.read().decode(errors='replace')[-4000:]}")
        return line

    def run(self, argv: list[str], *, cwd, env: dict, timeout: float | None,
            umask: int | None) -> subprocess.CompletedProcess:
        with self.lock, tempfile.TemporaryDirectory(prefix="preloaded-") as tmp:
            out, err = Path(tmp, "stdout"), Path(tmp, "stderr")
            self.requests.write(json.dumps({"argv": list(argv), "cwd": str(cwd), "env": env,
                                            "stdout": str(out), "stderr": str(err), "umask": umask,
                                            "module": _is_python_m(argv)}) + "\n")
            self.requests.flush()
            pid = json.loads(self._reply(60))["pid"]
            deadline = None if timeout is None else time.monotonic() + timeout
            try:
                reply = self._reply(None if deadline is None else max(0.0, deadline - time.monotonic()))
            except TimeoutError:
                os.kill(pid, signal.SIGKILL)
                self._reply(60)
                raise subprocess.TimeoutExpired(argv, timeout, out.read_text(), err.read_text()) from None
            reply = json.loads(reply)
            global children_cpu_s
            children_cpu_s += reply["cpu_s"]
            code = reply["returncode"]
            return subprocess.CompletedProcess(list(argv), code, out.read_text(), err.read_text())

    def close(self) -> None:
        try:
            self.requests.close()
            self.proc.wait(timeout=30)
        except Exception:  # noqa: BLE001 - at exit: make sure it is gone
            self.proc.kill()


_server: _Server | None = None

#: CPU seconds used by the forked children so far (and their waited-for descendants).
children_cpu_s = 0.0


def _is_python_m(argv: list[str]) -> bool:
    return argv[0] == sys.executable and argv[1:2] == ["-m"] and len(argv) > 2


def _preloadable(argv: list[str]) -> bool:
    return argv[0] == str(Path(sys.executable).parent / "tumbench") or _is_python_m(argv)


def run(argv: list[str], *, cwd, env: dict, timeout: float | None = None, fresh: bool = False,
        umask: int | None = None) -> subprocess.CompletedProcess:
    """``subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)``
    (with ``umask`` set in the child when given), forked from the preloaded server unless
    ``fresh`` or the module docstring's cases say exec."""
    global _server

    def fresh_run():
        return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
                              preexec_fn=None if umask is None else (lambda: os.umask(umask)))

    if fresh or os.environ.get(FRESH_ENV) == "1" or not _preloadable(argv):
        return fresh_run()
    if _server is None:
        _server = _Server({k: v for k, v in env.items() if k != "PYTHONPATH"})
        atexit.register(_server.close)
    if _import_time_env(env) != _import_time_env(_server.env):
        return fresh_run()
    return _server.run(argv, cwd=cwd, env=env, timeout=timeout, umask=umask)


if __name__ == "__main__":
    _main()
