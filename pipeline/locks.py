"""An advisory lock on a file (``fcntl.flock``), held for the duration of a ``with`` block.

The lock belongs to the open file: it is released when the block ends, and by the kernel when
the process dies (``kill -9`` included), so a crashed holder never leaves a stale lock behind.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None


@contextlib.contextmanager
def file_lock(path: Path):
    """Hold an exclusive lock on ``path`` (created if missing) while the block runs."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+b") as fh, _flocked(fh, "LOCK_EX"):
        yield


@contextlib.contextmanager
def shared_lock_if_present(path: Path):
    """Hold a shared lock on ``path`` while the block runs, if ``path`` exists; never create it.

    A reader that must not change anything waits here for a writer that holds :func:`file_lock`
    on the same path to finish (a half-made MLflow schema, say), and does not wait if no writer
    ever made the lock file."""
    try:
        fh = open(path, "rb")
    except (FileNotFoundError, NotADirectoryError):
        yield
        return
    with fh, _flocked(fh, "LOCK_SH"):
        yield


@contextlib.contextmanager
def _flocked(fh, mode: str):
    """Hold ``flock`` of ``mode`` (``LOCK_EX`` or ``LOCK_SH``) on the open file ``fh`` while the block runs."""
    if fcntl is not None:
        fcntl.flock(fh.fileno(), getattr(fcntl, mode))
    try:
        yield
    finally:
        if fcntl is not None:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
