"""The MLflow store as tumbench uses it: :class:`Tracker` creates runs and logs to them, safely
under concurrency. What a run logs is decided by :mod:`pipeline.stages.tracking`: one parent run
per invocation or sweep, one child run per (episode, configuration).

Everything goes through :class:`mlflow.tracking.MlflowClient` with explicit run ids (no global
"active run"), so parallel jobs of a sweep and threads cannot mix their runs up. SQLite is the
default store; its writers lock the whole database, so every call retries on "database is
locked" with backoff. Creating and migrating the schema is not safe to race (two processes both
create ``alembic_version``, or both add a column), so every process opens a SQLite store under
an exclusive lock on ``<db>.lock`` beside it: the first creates the schema, the others find it.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import socket
import time
from pathlib import Path
from typing import Any, Callable, Mapping

log = logging.getLogger(__name__)

#: Tags tumbench sets on its runs.
TAG_PID, TAG_HOST, TAG_KIND = "tumbench.pid", "tumbench.host", "tumbench.kind"
#: MLflow's own tags (mlflow.utils.mlflow_tags): the UI reads these.
PARENT_TAG = "mlflow.parentRunId"
NOTE_TAG = "mlflow.note.content"            # a run's or an experiment's description (Markdown)
GIT_COMMIT_TAG = "mlflow.source.git.commit"
SOURCE_NAME_TAG = "mlflow.source.name"
SOURCE_TYPE_TAG = "mlflow.source.type"
USER_TAG = "mlflow.user"
#: The experiment's kind: MLflow 3's UI opens a "custom_model_development" experiment on its
#: training runs, not on the GenAI onboarding page it shows for an experiment without a kind.
EXPERIMENT_KIND_TAG, EXPERIMENT_KIND = "mlflow.experimentKind", "custom_model_development"
#: Environment variable through which a sweep's jobs learn their parent run.
PARENT_ENV = "TUMBENCH_MLFLOW_PARENT_RUN"


def _retry(fn: Callable, *args, attempts: int = 12, base_delay: float = 0.1, **kw):
    """Call ``fn``; on a locked SQLite database (or a busy server) wait and try again."""
    for attempt in range(attempts):
        try:
            return fn(*args, **kw)
        except Exception as exc:  # mlflow wraps sqlalchemy errors in MlflowException
            text = str(exc).lower()
            transient = "database is locked" in text or "database table is locked" in text or "503" in text
            if not transient or attempt == attempts - 1:
                raise
            delay = base_delay * (2 ** min(attempt, 6))
            log.debug("mlflow busy (%s); retry %d in %.2fs", exc, attempt + 1, delay)
            time.sleep(delay)


#: The one connection attempt to a tracking server before any work (:func:`check_tracking_uri`).
CONNECT_TIMEOUT_S = 3.0
#: The tables every MLflow SQLite store holds (its schema version and its experiments).
MLFLOW_TABLES = ("alembic_version", "experiments")
#: Columns of MLflow's experiments table since its first schema (mlflow/store/db_migrations).
MLFLOW_EXPERIMENT_COLUMNS = ("experiment_id", "name", "artifact_location", "lifecycle_stage")
SQLITE_HEADER = b"SQLite format 3\x00"


def sqlite_path(uri: str) -> Path | None:
    """The database file of a ``sqlite:///<path>`` URI (``sqlite:////abs`` for an absolute one), else None."""
    if not uri.startswith("sqlite:///"):
        return None
    return Path(uri[len("sqlite:///"):].split("?", 1)[0]).expanduser()


def check_tracking_uri(uri: str) -> None:
    """What MLflow would do to ``uri``, checked without changing anything: a ``ValueError`` saying
    what is wrong and what to do. An SQLite store's file is new (its folder can then be made, which
    the caller checks), empty, or an SQLite database that holds MLflow's tables or none at all: a
    user's own database would be migrated into, a text file or a FIFO broken. An ``http(s)``
    server must accept one TCP connection within :data:`CONNECT_TIMEOUT_S` (MLflow would retry
    it for minutes, after the work). Any other URI (MLflow's ``file://`` store, which MLflow 3
    keeps in maintenance mode and refuses, a plain path, ``postgresql://`` and the other database
    drivers tumbench does not install, ``sqlite://`` in memory) is refused, naming what is allowed."""
    import stat

    if sqlite_path(uri) is None and not uri.startswith(("http://", "https://")):
        raise ValueError(f"{uri!r} is not a store tumbench can use: give sqlite:///<path> (an SQLite file, "
                         "sqlite:////abs/path for an absolute one) or http(s)://host:port (a running "
                         "tracking server), or set tracking=none")

    db = sqlite_path(uri)
    if db is not None:
        try:
            st = os.stat(db)
        except FileNotFoundError:
            return
        except OSError as exc:
            raise ValueError(f"{db} cannot be read ({exc.strerror}); name a new file or an MLflow store") from None
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{db} is not a regular file (a folder, a FIFO or a device); name a new file, e.g. "
                             f"sqlite:///{db}/mlflow.db, or an MLflow store" if stat.S_ISDIR(st.st_mode) else
                             f"{db} is not a regular file (a FIFO or a device); name a new file or an MLflow store")
        if st.st_size == 0:
            return
        fd = os.open(db, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        try:
            header = os.read(fd, len(SQLITE_HEADER))
        finally:
            os.close(fd)
        if header != SQLITE_HEADER:
            raise ValueError(f"{db} is not an SQLite database (MLflow would fail on it, or overwrite it); name a new "
                             "file, e.g. sqlite:///<folder>/mlflow.db, or an MLflow store")
        import sqlite3

        from pipeline.locks import shared_lock_if_present

        try:
            # A tumbench process making the schema holds <db>.lock (Tracker): wait for it, or the
            # half-made schema (MLflow's tables without alembic_version yet) looks like a user's.
            with shared_lock_if_present(Path(str(db) + ".lock")):
                con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True, timeout=5)
                try:
                    tables = {row[0] for row in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
                    columns = ({row[1] for row in con.execute("PRAGMA table_info(experiments)")}
                               if "experiments" in tables else set())
                finally:
                    con.close()
        except sqlite3.Error as exc:
            raise ValueError(f"{db} cannot be read as an SQLite database ({exc}); name a new file or an MLflow "
                             "store") from None
        if tables and set(MLFLOW_TABLES) <= tables and not set(MLFLOW_EXPERIMENT_COLUMNS) <= columns:
            raise ValueError(f"{db} is an SQLite database but not an MLflow store: its experiments table has the "
                             f"columns {', '.join(sorted(columns)) or '(none)'}, not MLflow's "
                             f"{', '.join(MLFLOW_EXPERIMENT_COLUMNS)} (another application that keeps an "
                             "alembic_version table): MLflow would migrate it. Name a new file, e.g. "
                             "sqlite:///<folder>/mlflow.db, or an MLflow store")
        if tables and not set(MLFLOW_TABLES) <= tables:
            shown = ", ".join(sorted(tables)[:5]) + (", ..." if len(tables) > 5 else "")
            raise ValueError(f"{db} is an SQLite database but not an MLflow store (it holds {shown}, not MLflow's "
                             f"{' and '.join(MLFLOW_TABLES)}): MLflow would add its tables to it. Name a new file, "
                             "e.g. sqlite:///<folder>/mlflow.db, or an MLflow store")
        return
    if uri.startswith(("http://", "https://")):
        from urllib.parse import urlsplit

        try:
            parts = urlsplit(uri)
            host, port = parts.hostname, parts.port or (443 if parts.scheme == "https" else 80)
        except ValueError as exc:
            raise ValueError(f"{uri} is not a server address ({exc}); give http(s)://host:port") from None
        if not host:
            raise ValueError(f"{uri} names no host; give http(s)://host:port")
        try:
            socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S).close()
        except OSError as exc:
            raise ValueError(f"no tracking server answers at {host}:{port} within {CONNECT_TIMEOUT_S:g} s "
                             f"({exc.strerror or exc}); start it (mlflow server --port {port}), give the address "
                             "of one that runs, or set tracking=none") from None


def flatten(d: Mapping, prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``: nested mappings become dotted keys; every other
    value (a list too) is kept as it is (:meth:`Tracker.log` writes each param as its string)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def finite_float(value) -> float | None:
    """``value`` as a float, or None when it is not a finite number (MLflow refuses NaN and inf)."""
    try:
        fv = float(value)
    except (TypeError, ValueError):
        return None
    return fv if math.isfinite(fv) else None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


#: The loggers of MLflow's schema creation and migration: INFO lines ("Creating initial MLflow
#: database tables...", "Updating database tables", alembic's per-revision lines) on a new store.
SCHEMA_LOGGERS = ("mlflow.store.db.utils", "alembic")


@contextlib.contextmanager
def _quiet_schema_logs():
    """Hide the INFO lines of MLflow making or migrating a store's schema (they say nothing a
    user acts on); warnings and errors still show. Left alone when MLflow's own logging is set
    to DEBUG (``MLFLOW_LOGGING_LEVEL=DEBUG``), as when someone looks into the store."""
    if logging.getLogger("mlflow").getEffectiveLevel() < logging.INFO:
        yield
        return
    loggers = [logging.getLogger(name) for name in SCHEMA_LOGGERS]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(max(lg.getEffectiveLevel(), logging.WARNING))
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


class Tracker:
    """Logs tumbench runs to MLflow.

    Parameters
    ----------
    uri : str
        Tracking URI: ``sqlite:///path/mlflow.db`` (default, embedded) or ``http://host:port``.
    experiment_name : str
        MLflow experiment; created on first use.
    artifact_root : path, optional
        Artifact location of a new experiment with a local store; defaults to ``mlartifacts/``
        beside the SQLite file. Ignored for a server (the server decides).
    description : str, optional
        The experiment's description (its ``mlflow.note.content``), shown on its page.
    """

    def __init__(self, uri: str, experiment_name: str, artifact_root: str | Path | None = None,
                 description: str | None = None, experiment_tags: Mapping[str, str] | None = None):
        from mlflow.tracking import MlflowClient

        self.uri = uri
        self.experiment_name = experiment_name
        if uri.startswith("sqlite:///"):
            db = sqlite_path(uri)
            db.parent.mkdir(parents=True, exist_ok=True)
            artifact_root = artifact_root or db.parent / "mlartifacts"
        self.artifact_root = Path(artifact_root).resolve().as_uri() if artifact_root else None
        if uri.startswith("sqlite:///"):
            from pipeline.locks import file_lock

            with file_lock(Path(str(db) + ".lock")), _quiet_schema_logs():
                self.client = _retry(MlflowClient, tracking_uri=uri)
                # The store (and with it the schema and its migrations) is made on first use.
                _retry(self.client.search_experiments, max_results=1)
                self.experiment_id = self._experiment()
                self._describe_experiment(description, experiment_tags)
        else:
            self.client = _retry(MlflowClient, tracking_uri=uri)
            self.experiment_id = self._experiment()
            self._describe_experiment(description, experiment_tags)

    def _experiment(self) -> str:
        exp = _retry(self.client.get_experiment_by_name, self.experiment_name)
        if exp is not None:
            return exp.experiment_id
        try:
            return _retry(self.client.create_experiment, self.experiment_name, artifact_location=self.artifact_root)
        except Exception:
            # Another process created it between our lookup and create: use theirs.
            exp = _retry(self.client.get_experiment_by_name, self.experiment_name)
            if exp is None:
                raise
            return exp.experiment_id

    def _describe_experiment(self, description: str | None, tags: Mapping[str, str] | None = None) -> None:
        """Set the experiment's kind (and description, and ``tags``) once; a no-op when already set."""
        exp = _retry(self.client.get_experiment, self.experiment_id)
        wanted = {EXPERIMENT_KIND_TAG: EXPERIMENT_KIND, **(tags or {})}
        if description:
            wanted[NOTE_TAG] = description
        for key, value in wanted.items():
            if exp.tags.get(key) != value:
                _retry(self.client.set_experiment_tag, self.experiment_id, key, value)

    # -- runs ------------------------------------------------------------------------------------
    def start_run(self, name: str, *, parent_id: str | None = None, kind: str = "child",
                  tags: Mapping[str, str] | None = None, start_time: float | None = None) -> str:
        """Create a RUNNING run and return its id.

        ``start_time`` (seconds since the epoch) is when the work began, when the run is created
        after it (a child logged at the end of an invocation): the UI's duration is then the
        work's, not the logging's. Empty tags are dropped: an empty value says nothing.
        """
        all_tags = {TAG_PID: str(os.getpid()), TAG_HOST: socket.gethostname(), TAG_KIND: kind}
        if parent_id:
            all_tags[PARENT_TAG] = parent_id
        all_tags.update(tags or {})
        all_tags = {k: str(v) for k, v in all_tags.items() if v is not None and str(v) != ""}
        run = _retry(self.client.create_run, self.experiment_id, tags=all_tags, run_name=name,
                     start_time=None if start_time is None else int(start_time * 1000))
        return run.info.run_id

    def end_run(self, run_id: str, status: str = "FINISHED", end_time: float | None = None) -> None:
        _retry(self.client.set_terminated, run_id, status=status,
               end_time=None if end_time is None else int(end_time * 1000))

    #: MLflow's limits for one ``log_batch`` request: 1000 entities in all, of which at most 100
    #: params and 100 tags (``mlflow.utils.validation.MAX_*_PER_BATCH``).
    BATCH_ENTITIES, BATCH_PARAMS, BATCH_TAGS = 1000, 100, 100

    def log(self, run_id: str, *, params: Mapping | None = None, metrics: Mapping | None = None,
            tags: Mapping | None = None, series: Mapping[str, Mapping[int, float]] | None = None,
            step: int = 0) -> None:
        """Log params (values cut to MLflow's 6000 characters), finite metrics (at ``step``),
        metric series (``{key: {step: value}}``, e.g. similarity at tolerance 0..10 with
        step = tolerance) and tags, in as few requests as MLflow's batch limits allow: one for a
        run's usual load, which matters against a remote server (one round trip each)."""
        from mlflow.entities import Metric, Param, RunTag

        now = int(time.time() * 1000)
        p = [Param(str(k)[:250], str(v)[:6000]) for k, v in (params or {}).items()]
        m = [Metric(str(k), fv, now, step) for k, fv in ((k, finite_float(v)) for k, v in (metrics or {}).items())
             if fv is not None]
        for key, values in (series or {}).items():
            m += [Metric(str(key), fv, now, int(s)) for s, fv in ((s, finite_float(v)) for s, v in values.items())
                  if fv is not None]
        t = [RunTag(str(k), str(v)[:8000]) for k, v in (tags or {}).items() if v is not None and str(v) != ""]
        while True:
            bp, p = p[:self.BATCH_PARAMS], p[self.BATCH_PARAMS:]
            bt, t = t[:self.BATCH_TAGS], t[self.BATCH_TAGS:]
            room = self.BATCH_ENTITIES - len(bp) - len(bt)
            bm, m = m[:room], m[room:]
            if not (bp or bt or bm):
                break
            _retry(self.client.log_batch, run_id, metrics=bm, params=bp, tags=bt)

    def log_artifact(self, run_id: str, path: str | Path, artifact_path: str | None = None) -> None:
        """Log a regular file, or a folder's regular files under ``artifact_path``. A folder's
        hidden entries (tumbench's ``.tumbench-written`` marker, Hydra's ``.hydra/``) are not
        artifacts, and no link is followed (a file or folder linked into a run folder is not the
        run's: it would be copied into the store); a link is skipped with a warning."""
        import stat

        def regular(p: str) -> bool:
            try:
                mode = os.lstat(p).st_mode
            except OSError:
                return False
            if stat.S_ISLNK(mode):
                log.warning("%s is a symbolic link: not logged to MLflow (a run's artifacts are its own files)", p)
            return stat.S_ISREG(mode)

        path = Path(path)
        if path.is_symlink():
            regular(str(path))
        elif path.is_dir():
            for root, dirs, files in os.walk(path):  # followlinks=False: a linked folder is not entered
                for d in dirs:
                    if not d.startswith(".") and os.path.islink(os.path.join(root, d)):
                        regular(os.path.join(root, d))
                dirs[:] = sorted(d for d in dirs if not d.startswith(".") and not os.path.islink(os.path.join(root, d)))
                sub = Path(root).relative_to(path)
                dest = "/".join(p for p in (artifact_path, *sub.parts) if p) or None
                for name in sorted(f for f in files if not f.startswith(".")):
                    if regular(os.path.join(root, name)):
                        _retry(self.client.log_artifact, run_id, os.path.join(root, name), dest)
        elif regular(str(path)):
            _retry(self.client.log_artifact, run_id, str(path), artifact_path)

    # -- housekeeping ---------------------------------------------------------------------------
    def reap_dead_runs(self) -> list[str]:
        """Mark KILLED every RUNNING run of this experiment whose process (on this host) is gone.

        A job killed with ``kill -9`` cannot end its own run; the next invocation does it here, so
        no run stays RUNNING forever. Runs of other hosts are left alone.
        """
        from mlflow.entities import ViewType

        host = socket.gethostname()
        reaped = []
        runs = _retry(self.client.search_runs, [self.experiment_id], filter_string="attributes.status = 'RUNNING'",
                      run_view_type=ViewType.ACTIVE_ONLY, max_results=5000)
        for run in runs:
            tags = run.data.tags
            if tags.get(TAG_HOST) != host or not tags.get(TAG_PID, "").isdigit():
                continue
            if not _pid_alive(int(tags[TAG_PID])):
                self.end_run(run.info.run_id, "KILLED")
                reaped.append(run.info.run_id)
        if reaped:
            log.warning("marked %d run(s) of dead processes KILLED: %s", len(reaped), ", ".join(reaped))
        return reaped
