"""Forged .npz entries for the cache and fit-store tests: what another user of a shared folder
can put in an entry's place (a header claiming terabytes, a zip bomb, a FIFO, a folder)."""

from __future__ import annotations

import contextlib
import functools
import io
import os
import signal
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format

#: The ways an entry is forged (each must be a miss with a warning, in bounded time and memory).
FORGERIES = ["a header of 10**12 floats", "a known member of 10**12 strings", "a zip bomb of 200 MB of zeros",
             "a FIFO", "a folder"]
ZIP_BOMB_BYTES = 200 * 2**20


def npy_header(dtype, shape) -> bytes:
    buffer = io.BytesIO()
    npy_format.write_array_header_1_0(buffer, {"descr": npy_format.dtype_to_descr(np.dtype(dtype)),
                                               "fortran_order": False, "shape": shape})
    return buffer.getvalue()


def forge(path, how: str, bomb_name: str) -> None:
    """Replace the entry at ``path`` by its forgery ``how``; ``bomb_name`` is a member name the
    entry's schema has (the zip bomb wears it)."""
    path = Path(path)
    if how in ("a FIFO", "a folder"):
        path.unlink()
        os.mkfifo(path) if how == "a FIFO" else path.mkdir()
        return
    with zipfile.ZipFile(path) as zf:
        members = {info.filename: zf.read(info) for info in zf.infolist()}
    if how == "a header of 10**12 floats":
        members["bomb.npy"] = npy_header("<f8", (10**12,)) + bytes(64)
    elif how == "a known member of 10**12 strings":
        known = "key.npy" if "key.npy" in members else "tree.json.npy"
        members[known] = npy_header("<U32", (10**12,)) + bytes(64)
    if how.startswith("a zip bomb"):
        members.pop(f"{bomb_name}.npy", None)
    buffer = io.BytesIO(_zip_bomb(bomb_name) if how.startswith("a zip bomb") else b"")
    with zipfile.ZipFile(buffer, "a" if how.startswith("a zip bomb") else "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    path.write_bytes(buffer.getvalue())
    assert path.stat().st_size < 2 * 2**20  # the test file itself stays small


class Hung(BaseException):
    """A reader that blocked (not an OSError: no reader may take it for an unreadable file)."""


@functools.lru_cache(maxsize=None)
def _zip_bomb(name: str) -> bytes:
    """A zip of one deflated member ``<name>.npy``, a valid .npy of 200 MB of zeros (deflated once
    per process: the entries are forged by adding their own members to it)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        info = zipfile.ZipInfo(f"{name}.npy")
        info.compress_type = zipfile.ZIP_DEFLATED
        with zf.open(info, "w", force_zip64=True) as out:
            out.write(npy_header("<f8", (ZIP_BOMB_BYTES // 8,)))
            chunk = bytes(2**20)
            for _ in range(ZIP_BOMB_BYTES // len(chunk)):
                out.write(chunk)
    return buffer.getvalue()


@contextlib.contextmanager
def bounded(seconds: int = 10, max_mb: float = 64):
    """Fail (never hang) if the block takes more than ``seconds`` or allocates more than ``max_mb``."""
    def timeout(*_):
        raise Hung(f"still reading after {seconds} s: the reader blocked")

    previous = signal.signal(signal.SIGALRM, timeout)
    signal.alarm(seconds)
    tracemalloc.start()
    try:
        yield
        peak = tracemalloc.get_traced_memory()[1]
        assert peak < max_mb * 2**20, f"{peak / 2**20:.0f} MB allocated: the reader inflated the entry"
    finally:
        tracemalloc.stop()
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
