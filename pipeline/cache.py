"""Stage cache: results keyed by a hash of everything that decides them.

A key covers the data (the episode's checksum), the configuration that matters to the stage,
and the code (a hash of the source files that compute it). Entries are written to a temporary
name and renamed, so a job killed mid-write leaves no half entry and a rerun recomputes only what
is missing. A write that fails (disk full, read-only or foreign cache folder) is a warning naming
the path, never a lost result: the run keeps what it computed, only the next run recomputes it.
Files get the mode the umask gives (:mod:`pipeline.atomic`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import pickle
from pathlib import Path
from typing import Any, Iterable

# The atomic-write helpers live in pipeline.atomic; also importable from here, as before.
from pipeline.atomic import atomic_write_bytes, atomic_write_text, current_umask, make_temp_file, umask_file_mode  # noqa: F401

log = logging.getLogger(__name__)


def stable_hash(obj: Any) -> str:
    """SHA-256 (hex, first 20 chars) of a JSON-able object, independent of dict order."""
    blob = json.dumps(obj, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def library_versions(distributions: Iterable[str]) -> dict:
    """The Python version and each installed distribution's version (None if not installed): the
    libraries part of a code key, beside :func:`source_hash`."""
    import importlib.metadata
    import platform

    versions = {"python": platform.python_version()}
    for dist in distributions:
        try:
            versions[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            versions[dist] = None
    return versions


def source_hash(paths: Iterable[Path], root: Path | None = None) -> str:
    """Hash of the contents of source files (sorted by path) and of their names: the code's version.

    A name is the path relative to ``root`` where the file is inside it (so the hash is the same in
    every clone), else the file name.
    """
    h = hashlib.sha256()
    root = Path(root).resolve() if root is not None else None
    for p in sorted({Path(p).resolve() for p in paths}):
        name = p.relative_to(root).as_posix() if root is not None and p.is_relative_to(root) else p.name
        h.update(name.encode() + b"\0")
        h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()[:20]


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

    def put(self, key: str, value) -> bool:
        """Store ``value``; True if stored. A failed write is logged as a warning naming the path
        and returns False: the caller keeps its result, only a later run recomputes it."""
        path = self.path(key)
        try:
            data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
            atomic_write_bytes(path, data)
        except (OSError, pickle.PicklingError, TypeError, AttributeError) as exc:
            reason = f"[Errno {exc.errno}] {exc.strerror}" if isinstance(exc, OSError) and exc.errno else repr(exc)
            log.warning("could not write the stage cache entry %s: %s; the result is kept in this run but "
                        "will be recomputed next time (free space or fix the permissions of %s, or set "
                        "cache_dir elsewhere)", path, reason, self.dir)
            return False
        return True
