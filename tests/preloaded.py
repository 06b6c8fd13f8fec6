"""Start the CLI in a process forked from an interpreter that has already imported the libraries.

A fresh ``tumbench`` process spends 1-3 s of CPU importing numpy, scipy, scikit-learn, pandas,
Hydra, matplotlib and MLflow before it reads its first override; the CLI tests start about fifty
of them. Here one server process per test worker imports those libraries once, and each CLI
start is a ``fork()`` of it: the same preloading idea as Android's Zygote or Ruby's Spring.

The child is an ordinary process of its own (its own pid, exit code, files, signals). Before it
runs the program it becomes what ``exec`` would have made it:

- its working directory, umask, environment (``os.environ``, so also C's ``getenv``),
  ``sys.argv``, and a session of its own when asked (``start_new_session``);
- ``sys.path`` rebuilt as Python builds it: the script's directory (or the working directory for
  ``python -m``), then ``PYTHONPATH``, then the installation's paths; importlib's caches emptied;
- numpy's global random state reseeded from the OS, as a fresh import would (Python's
  ``random`` reseeds itself after a fork);
- stdin from /dev/null; stdout and stderr are pipes (named, in a temporary folder) read to their
  end as ``subprocess`` does, so a run returns only when every process holding them has closed
  them, a leaked worker included;
- the program then runs as ``__main__`` (a script as ``python script`` runs it, a module as
  ``python -m`` does), and the interpreter ends as any other: an uncaught exception prints its
  traceback and exits 1, ``sys.exit(n)`` exits n, atexit handlers and non-daemon threads are
  waited for.

The server imports only third-party libraries, never this project's modules, so a test that
runs another checkout's ``python -m pipeline.app`` still gets that checkout's code.

What a fork cannot reproduce:

- a variable read while a library is imported (``OMP_*``, ``OPENBLAS_*``, ``MKL_*``, ``MPL*``,
  ``MLFLOW_*``, ``TQDM_*``, ``JOBLIB_*``, ``TZ``, ``HOME``, ``XDG_*``, ``PYTHON*`` other than
  ``PYTHONPATH``, the locale, ...): each distinct set of their values has a server of its own,
  started with them (:func:`start` picks it);
- the hash seed, the same in every child of one server: a test of determinism across processes
  starts its second run with ``fresh=True``;
- ``/proc/<pid>/environ`` and ``/proc/<pid>/cmdline``, which stay the server's: tests that find
  processes by them (the kill tests) start fresh processes;
- a program other than the venv's ``tumbench`` or ``python -m <module>`` (started fresh).

``TUMBENCH_TESTS_FRESH_PROCESSES=1`` makes every start a fresh ``exec``: the same suite, at its
full cost, to check that nothing depends on the preloading.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import select
import selectors
import shutil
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

#: Environment variables a library reads while it is imported (or the C library at start): a
#: distinct set of their values has a server of its own.
IMPORT_TIME_ENV = ("OMP_", "OPENBLAS_", "MKL_", "NUMEXPR_", "VECLIB_", "NPY_", "MPL", "MLFLOW_", "TQDM_",
                   "JOBLIB_", "LOKY_", "PYTHON", "LANG", "LC_", "TZ", "HOME", "XDG_")

FRESH_ENV = "TUMBENCH_TESTS_FRESH_PROCESSES"


def _import_time_env(env: dict) -> dict:
    return {k: v for k, v in env.items() if k.startswith(IMPORT_TIME_ENV) and k != "PYTHONPATH"}


class _Lines:
    """Whole lines from a pipe's descriptor. ``select`` and a buffered file object disagree about
    what is waiting (the file may hold a line the descriptor no longer shows), so the bytes are
    read with ``os.read`` and split here."""

    def __init__(self, fd: int):
        self.fd, self.buf = fd, b""

    def read(self) -> list[bytes] | None:
        """The lines completed by one ``os.read``; None at the end of the pipe."""
        data = os.read(self.fd, 65536)
        if not data:
            return None
        self.buf += data
        *lines, self.buf = self.buf.split(b"\n")
        return lines


# -- the server ---------------------------------------------------------------------------------

def _serve(req_fd: int, rep_fd: int) -> dict:
    """The server's loop: fork one child per request, reply with its pid, and with its exit
    status once it ends (several may run at once). Returns, in the child only, its request."""
    requests = _Lines(req_fd)
    children: dict[int, int] = {}  # pid -> request id

    def reply(obj) -> None:
        os.write(rep_fd, (json.dumps(obj) + "\n").encode())

    while True:
        # Children are reaped by polling: a SIGCHLD handler would interrupt the children's own
        # system calls (they inherit it until they exec).
        ready = select.select([req_fd], [], [], 0.02 if children else None)[0]
        while children:
            pid, status, usage = os.wait4(-1, os.WNOHANG)
            if pid == 0:
                break
            rid = children.pop(pid, None)
            if rid is None:
                continue
            reply({"id": rid, "returncode": os.waitstatus_to_exitcode(status),
                   "cpu_s": usage.ru_utime + usage.ru_stime})
        if not ready:
            continue
        lines = requests.read()
        if lines is None:  # the tests' side has gone: stop; children end on their own
            os._exit(0)
        for line in lines:
            req = json.loads(line)
            out: list[int] = []
            try:
                # Opened before the fork, so the tests' side never sees an end of file before
                # the child has its copy; without waiting, so a reader that has gone (the
                # tests' side gave up) is an error, not a server blocked for ever.
                for p in (req["stdout"], req["stderr"]):
                    fd = os.open(p, os.O_WRONLY | os.O_NONBLOCK) if p else os.open(os.devnull, os.O_WRONLY)
                    os.set_blocking(fd, True)
                    out.append(fd)
                ready_r, ready_w = os.pipe()
            except OSError as exc:
                for fd in out:
                    os.close(fd)
                reply({"id": req["id"], "error": f"cannot open the child's output: {exc}"})
                continue
            sys.stdout.flush()
            sys.stderr.flush()
            try:
                pid = os.fork()
            except OSError as exc:
                for fd in (*out, ready_r, ready_w):
                    os.close(fd)
                reply({"id": req["id"], "error": f"fork failed: {exc}"})
                continue
            if pid == 0:
                os.close(req_fd)
                os.close(rep_fd)
                os.close(ready_r)
                req["fds"], req["ready_fd"] = out, ready_w
                return req
            for fd in (*out, ready_w):
                os.close(fd)
            # The pid is given once the child is what Popen would have returned (its session,
            # its folder, its output): it closes its end of this pipe then, or writes why not.
            failed = b""
            while chunk := os.read(ready_r, 4096):
                failed += chunk
            os.close(ready_r)
            children[pid] = req["id"]
            if failed:
                reply({"id": req["id"], "error": failed.decode(errors="replace")})
            else:
                reply({"id": req["id"], "pid": pid})


def _become(req: dict, base_path: list[str]) -> None:
    """Turn the forked child into the process ``exec`` of ``req['argv']`` would have made."""
    try:  # what Popen does before it returns; a failure is reported to the caller, as Popen raises
        if req["new_session"]:
            os.setsid()
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.close(null)
        for fd, target in zip(req["fds"], (1, 2)):
            os.dup2(fd, target)
            os.close(fd)
        os.chdir(req["cwd"])
        os.umask(req["umask"])
    except OSError as exc:
        os.write(req["ready_fd"], f"the child could not start: {exc}".encode())
        os._exit(127)
    os.close(req["ready_fd"])
    os.environ.clear()
    os.environ.update(req["env"])
    argv = req["argv"]
    sys.orig_argv = [sys.executable, *argv[1:]] if req["module"] else [sys.executable, *argv]
    if req["module"]:  # runpy puts the module's path in argv[0], as ``python -m`` does
        first, sys.argv = os.getcwd(), ["-m", *argv[3:]]
    else:
        first, sys.argv = os.path.dirname(os.path.abspath(argv[0])), list(argv)
    extra = [p for p in req["env"].get("PYTHONPATH", "").split(os.pathsep) if p]
    sys.path[:] = [first, *[os.path.abspath(p) for p in extra], *base_path]
    sys.path_importer_cache.clear()
    import importlib
    importlib.invalidate_caches()
    if "numpy" in sys.modules:
        sys.modules["numpy"].random.seed()  # from the OS, as a fresh import seeds it


def _run_as_main(req: dict) -> None:
    """Run the program as ``python -m module`` or ``python script`` would, leaving ``__main__``
    and ``sys.argv`` as they are when it returns (atexit handlers see them)."""
    import runpy
    import types

    if req["module"]:
        # A module of its own, as a fresh interpreter's: runpy runs the code in the current
        # __main__'s namespace, which is still this file's.
        sys.modules["__main__"] = types.ModuleType("__main__")
        runpy._run_module_as_main(req["argv"][2], alter_argv=True)  # what ``python -m`` calls
        return
    path = os.path.abspath(req["argv"][0])
    main = types.ModuleType("__main__")
    main.__file__, main.__cached__, main.__builtins__ = path, None, __builtins__
    sys.modules["__main__"] = main
    with open(path, "rb") as fh:
        code = compile(fh.read(), path, "exec")
    exec(code, main.__dict__)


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
    req_fd, rep_fd = int(sys.argv[1]), int(sys.argv[2])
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
    os.write(rep_fd, b'{"ready": true}\n')
    req = _serve(req_fd, rep_fd)
    _become(req, base_path)
    _run_as_main(req)


# -- the tests' side ----------------------------------------------------------------------------

class ServerError(RuntimeError):
    """The preloaded server ended or stopped answering; its own stderr is in the message."""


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
        self.req_fd, self.replies = req_w, _Lines(rep_r)
        self.lock = threading.Lock()
        self.changed = threading.Condition(self.lock)
        self.answers: dict[int, list[dict]] = {}
        self.next_id = 0
        self.dead: str | None = None
        try:
            line = self._first_line(timeout=120)
            if json.loads(line).get("ready") is not True:
                raise ServerError(f"unexpected first reply {line!r}")
        except BaseException:
            self.proc.kill()
            self.proc.wait()
            raise
        threading.Thread(target=self._read_replies, name="preloaded-replies", daemon=True).start()

    def _first_line(self, timeout: float) -> bytes:
        deadline = time.monotonic() + timeout
        while True:
            if not select.select([self.replies.fd], [], [], max(0.0, deadline - time.monotonic()))[0]:
                raise ServerError(f"the preloaded server did not start in {timeout:.0f} s:\n{self._log()}")
            lines = self.replies.read()
            if lines is None:
                raise ServerError(f"the preloaded server ended (exit {self.proc.wait()}):\n{self._log()}")
            if lines:
                self.replies.buf = b"".join(line + b"\n" for line in lines[1:]) + self.replies.buf
                return lines[0]

    def _log(self) -> str:
        self.log.seek(0)
        return self.log.read().decode(errors="replace")[-4000:]

    def _read_replies(self) -> None:
        why = None
        try:
            while True:
                lines = self.replies.read()
                if lines is None:
                    why = f"the preloaded server ended (exit {self.proc.wait()}):\n{self._log()}"
                    return
                with self.changed:
                    for line in lines:
                        obj = json.loads(line)
                        self.answers.setdefault(obj["id"], []).append(obj)
                    self.changed.notify_all()
        except BaseException as exc:  # noqa: BLE001 - whatever stops this thread ends the server for its callers
            why = f"the preloaded server's replies could not be read: {exc!r}"
        finally:
            with self.changed:
                self.dead = why or "the preloaded server's reply reader stopped"
                self.changed.notify_all()

    def answer(self, rid: int, key: str, timeout: float | None) -> dict:
        """The reply to request ``rid`` that carries ``key`` (``pid``, ``returncode``)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self.changed:
            while True:
                for obj in self.answers.get(rid, []):
                    if key in obj or "error" in obj:
                        if "error" in obj:
                            raise ServerError(obj["error"])
                        return obj
                if self.dead:
                    raise ServerError(self.dead)
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise subprocess.TimeoutExpired("preloaded", timeout)
                self.changed.wait(left)

    def start(self, req: dict) -> int:
        with self.lock:
            if self.dead:
                raise ServerError(self.dead)
            rid = self.next_id = self.next_id + 1
            try:
                os.write(self.req_fd, (json.dumps({**req, "id": rid}) + "\n").encode())
            except OSError as exc:
                raise ServerError(f"the preloaded server does not take requests ({exc}):\n{self._log()}") from None
        return rid

    def close(self) -> None:
        with contextlib.suppress(OSError):
            os.close(self.req_fd)
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class Process:
    """A forked child, with the part of :class:`subprocess.Popen` the tests use: ``pid``,
    ``returncode``, ``poll``, ``wait``, ``send_signal``, ``kill`` and ``communicate``."""

    def __init__(self, server: _Server, args: list[str], *, cwd, env: dict, capture: bool,
                 start_new_session: bool, umask: int | None):
        self.args, self.returncode, self.cpu_s = list(args), None, 0.0
        self._server = server
        self._tmp = tempfile.mkdtemp(prefix="preloaded-")
        self._readers: list[tuple[int, bytearray]] = []
        paths = [None, None]
        if capture:
            for i, name in enumerate(("stdout", "stderr")):
                paths[i] = os.path.join(self._tmp, name)
                os.mkfifo(paths[i])
                # Opened for reading first (without waiting for a writer), so the server's open
                # for writing does not block.
                self._readers.append((os.open(paths[i], os.O_RDONLY | os.O_NONBLOCK), bytearray()))
        if umask is None:
            umask = os.umask(0o022)
            os.umask(umask)
        self._id = server.start({"argv": self.args, "cwd": str(cwd), "env": env, "stdout": paths[0],
                                 "stderr": paths[1], "umask": umask, "new_session": start_new_session,
                                 "module": _is_python_m(self.args)})
        try:
            self.pid = server.answer(self._id, "pid", timeout=60)["pid"]
        except BaseException:
            self._cleanup()
            raise
        finally:
            # Both ends are open once the pid is known (the server opened the pipes before it
            # forked), so their names are no longer needed.
            shutil.rmtree(self._tmp, ignore_errors=True)

    def poll(self) -> int | None:
        if self.returncode is None:
            with contextlib.suppress(subprocess.TimeoutExpired):
                self._finish(self._server.answer(self._id, "returncode", timeout=0))
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            try:
                self._finish(self._server.answer(self._id, "returncode", timeout))
            except subprocess.TimeoutExpired:
                raise subprocess.TimeoutExpired(self.args, timeout) from None
        return self.returncode

    def _finish(self, reply: dict) -> None:
        global children_cpu_s
        self.returncode, self.cpu_s = reply["returncode"], reply["cpu_s"]
        children_cpu_s += self.cpu_s
        with self._server.changed:
            self._server.answers.pop(self._id, None)


    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def communicate(self, timeout: float | None = None) -> tuple[str, str]:
        """Read stdout and stderr to their end (every holder closed them), then wait; as
        :meth:`subprocess.Popen.communicate` with ``text=True``."""
        deadline = None if timeout is None else time.monotonic() + timeout
        open_fds = {fd: buf for fd, buf in self._readers if fd >= 0}
        with selectors.DefaultSelector() as sel:  # not select.select: descriptors may pass 1024
            for fd in open_fds:
                sel.register(fd, selectors.EVENT_READ)
            while open_fds:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise subprocess.TimeoutExpired(self.args, timeout, *self._texts())
                for key, _ in sel.select(left):
                    try:
                        data = os.read(key.fd, 65536)
                    except BlockingIOError:
                        continue
                    if data:
                        open_fds[key.fd] += data
                    else:  # every holder has closed it (the server opened it before the pid reply)
                        sel.unregister(key.fd)
                        del open_fds[key.fd]
        self.wait(None if deadline is None else max(0.0, deadline - time.monotonic()))
        texts = self._texts()
        self._cleanup()
        return texts

    def _texts(self) -> tuple[str, str]:
        out = [bytes(buf).decode(errors="replace") for _, buf in self._readers] or ["", ""]
        return out[0], out[1]

    def _cleanup(self) -> None:
        for fd, _ in getattr(self, "_readers", ()):  # also from __del__ of a half-made one
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._readers = [(-1, buf) for _, buf in getattr(self, "_readers", ())]

    __del__ = _cleanup


#: One server per distinct value of the import-time variables (usually one per worker).
_servers: dict[tuple, _Server] = {}
_servers_lock = threading.Lock()

#: CPU seconds used by the forked children so far (and their waited-for descendants).
children_cpu_s = 0.0


def _is_python_m(argv: list[str]) -> bool:
    return argv[0] == sys.executable and argv[1:2] == ["-m"] and len(argv) > 2


def _preloadable(argv: list[str]) -> bool:
    return argv[0] == str(Path(sys.executable).parent / "tumbench") or _is_python_m(argv)


def _the_server(env: dict) -> _Server:
    """The server whose import-time environment is ``env``'s, started on first use (and again
    after one has ended: its callers got its error)."""
    key = tuple(sorted(_import_time_env(env).items()))
    with _servers_lock:
        server = _servers.get(key)
        if server is None or server.dead:
            server = _servers[key] = _Server({k: v for k, v in env.items() if k != "PYTHONPATH"})
            atexit.register(server.close)
        return server


def start(argv: list[str], *, cwd, env: dict, capture: bool = True, start_new_session: bool = False,
          umask: int | None = None, fresh: bool = False):
    """``subprocess.Popen(argv, cwd=cwd, env=env, ...)``: a :class:`Process` forked from the
    preloaded server of ``env``'s import-time variables, or, when ``fresh`` or the module
    docstring's cases say exec, a real ``Popen``. ``capture``: stdout and stderr as text for
    ``communicate`` (else /dev/null)."""
    if fresh or os.environ.get(FRESH_ENV) == "1" or not _preloadable(argv):
        out = subprocess.PIPE if capture else subprocess.DEVNULL
        return subprocess.Popen(argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=out, stderr=out,
                                text=True, start_new_session=start_new_session,
                                preexec_fn=None if umask is None else (lambda: os.umask(umask)))
    return Process(_the_server(env), argv, cwd=cwd, env=env, capture=capture,
                   start_new_session=start_new_session, umask=umask)


def run(argv: list[str], *, cwd, env: dict, timeout: float | None = None, fresh: bool = False,
        umask: int | None = None) -> subprocess.CompletedProcess:
    """``subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)``
    through :func:`start`; on a timeout the child is killed, as ``subprocess.run`` does."""
    proc = start(argv, cwd=cwd, env=env, umask=umask, fresh=fresh)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()  # and wait for it alone, not for its output's other holders (as subprocess.run)
        proc.wait(timeout=60)
        raise
    finally:
        if isinstance(proc, Process):
            proc._cleanup()
    return subprocess.CompletedProcess(list(argv), proc.returncode, stdout, stderr)


if __name__ == "__main__":
    _main()
