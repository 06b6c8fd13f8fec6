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
    with open(path, "a+b") as fh:
        if fcntl is not None:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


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
    with fh:
        if fcntl is not None:
            fcntl.flock(fh.fileno(), fcntl.LOCK_SH)
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
