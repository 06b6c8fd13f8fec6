"""Stage cache: results keyed by a hash of everything that decides them.

A key covers the data (the episode's checksum), the configuration that matters to the stage,
and the code (a hash of the source files that compute it). Entries are written to a temporary
name and renamed, so a job killed mid-write leaves no half entry and a rerun recomputes only what
is missing.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any, Iterable


def stable_hash(obj: Any) -> str:
    """SHA-256 (hex, first 20 chars) of a JSON-able object, independent of dict order."""
    blob = json.dumps(obj, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def source_hash(paths: Iterable[Path]) -> str:
    """Hash of the contents of source files (sorted by path): the code's version."""
    h = hashlib.sha256()
    for p in sorted({Path(p).resolve() for p in paths}):
        h.update(str(p.name).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:20]


def current_umask() -> int:
    """The process's umask, read without changing it (``os.umask`` sets it, racing other threads)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory, then rename.

    The file gets the mode an ordinary ``open`` would give it (0666 less the umask), not the
    0600 of :func:`tempfile.mkstemp`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


class StageCache:
    """A directory of pickled stage results, one file per key."""

    def __init__(self, root: Path, stage: str):
        self.dir = Path(root) / stage

    def path(self, key: str) -> Path:
        return self.dir / f"{key}.pkl"

    def get(self, key: str):
        p = self.path(key)
        if not p.exists():
            return None
        try:
            with open(p, "rb") as fh:
                return pickle.load(fh)
        except Exception:
            # An unreadable entry (older code, disk trouble) is a miss, never a crash.
            return None

    def put(self, key: str, value) -> None:
        atomic_write_bytes(self.path(key), pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
