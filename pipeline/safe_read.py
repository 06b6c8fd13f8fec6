"""Reading files another user may have put in place: regular files only, sizes checked first.

A shared cache folder, a fit store or a run folder to publish can hold anything its writers
put there: a FIFO (reading it blocks forever), a folder, a link, a file of any size, or an
``.npz`` whose members claim arrays of terabytes or inflate to gigabytes. The readers here refuse
each of these before reading, inflating or allocating anything, with :class:`UnsafeFileError`
(a ``ValueError``) saying why; a missing file is ``FileNotFoundError`` as usual.

- :func:`open_regular_file` opens ``path`` without following a final link, without blocking
  (``O_NONBLOCK``: a FIFO opens at once and is then refused), and only if ``fstat`` says a
  regular file of at most ``max_bytes``; :func:`read_regular_file` reads it whole.
- :func:`load_npz` reads an ``.npz`` through that file: every member must be ``<name>.npy`` with
  a name the caller's schema expects, stored uncompressed as ``np.savez`` writes it (so what is
  read is never more than the file's own, bounded bytes), of at most its bound; every ``.npy``
  header must be one of a number, boolean or string array (no object, no structured dtype) whose
  shape times item size is exactly the member's data size. Only then are the arrays read, with
  no pickle.
"""

from __future__ import annotations

import errno
import math
import os
import re
import stat
import zipfile
from pathlib import Path
from typing import BinaryIO, Callable

import numpy as np
from numpy.lib import format as npy_format

#: Array kinds an entry may hold: booleans, integers, unsigned, floats, fixed-width strings.
ARRAY_KINDS = "biufU"
#: The most members an archive may list (its directory is read before anything else).
MAX_MEMBERS = 100_000


class UnsafeFileError(ValueError):
    """A file that is not read: not a regular file, too large, or an archive outside its schema."""


def open_regular_file(path, max_bytes: int) -> BinaryIO:
    """``path`` opened for binary reading, if it is a regular file of at most ``max_bytes``.

    Never blocks (a FIFO or a device is refused, not read), never follows a link at the last
    component. Raises ``FileNotFoundError`` when absent, :class:`UnsafeFileError` for anything
    else that is not such a file (a link, folder, FIFO, socket, device, or a larger file), and
    ``OSError`` when unreadable. The caller closes the returned file (``with``)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise UnsafeFileError(f"{path} is a symbolic link, not a regular file") from None
        raise
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeFileError(f"{path} is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise UnsafeFileError(f"{path} holds {st.st_size} bytes, more than the {max_bytes} allowed")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular_file(path, max_bytes: int) -> bytes:
    """The bytes of ``path`` (see :func:`open_regular_file`), reading at most ``max_bytes`` even
    if the file grows meanwhile (a larger file is refused)."""
    with open_regular_file(path, max_bytes) as fh:
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise UnsafeFileError(f"{path} grew beyond the {max_bytes} bytes allowed while it was read")
    return data


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "not a regular file"


def load_npz(path, names: Callable[[str], bool] | frozenset | set | str, *, max_bytes: int,
             member_bytes: Callable[[str], int] | None = None, load: Callable[[str], bool] | None = None
             ) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` at ``path`` by member name (without ``.npy``), after every check
    of the module docstring.

    ``names`` says which member names the schema has: a set, a regular expression (full match)
    or a predicate. ``max_bytes`` bounds the file and so what is read; ``member_bytes(name)``,
    when given, bounds each member's data (from the schema: e.g. K x D' floats). ``load``, when
    given, says which members to read: the others are checked by name only, never read.
    Raises :class:`UnsafeFileError` for a refused file, ``FileNotFoundError`` when absent."""
    if isinstance(names, str):
        pattern = re.compile(names)
        expected = lambda name: pattern.fullmatch(name) is not None  # noqa: E731
    elif isinstance(names, (set, frozenset)):
        expected = names.__contains__
    else:
        expected = names
    with open_regular_file(path, max_bytes) as fh:
        try:
            zf = zipfile.ZipFile(fh)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, ValueError) as exc:
            raise UnsafeFileError(f"not an .npz archive ({exc})") from None
        with zf:
            infos = zf.infolist()
            if len(infos) > MAX_MEMBERS:
                raise UnsafeFileError(f"{len(infos)} members, more than the {MAX_MEMBERS} an entry may have")
            seen: set[str] = set()
            chosen = []
            for info in infos:
                name = _member_name(info.filename)
                if name is None:
                    raise UnsafeFileError(f"member {info.filename[:80]!r} is not an array (an .npy file)")
                if not expected(name):
                    raise UnsafeFileError(f"member {info.filename[:80]!r} is not one of an entry")
                if name in seen:
                    raise UnsafeFileError(f"member {info.filename[:80]!r} appears twice")
                seen.add(name)
                if load is not None and not load(name):
                    continue
                chosen.append(info)
                if info.compress_type != zipfile.ZIP_STORED or info.file_size != info.compress_size:
                    raise UnsafeFileError(f"member {info.filename[:80]!r} is compressed ({info.file_size} bytes "
                                          "declared); entries are stored uncompressed, as np.savez writes them")
                if info.file_size > max_bytes:
                    raise UnsafeFileError(f"member {info.filename[:80]!r} declares {info.file_size} bytes, "
                                          f"more than the {max_bytes} allowed")
                if info.flag_bits & 0x1:
                    raise UnsafeFileError(f"member {info.filename[:80]!r} is encrypted")
            arrays = {}
            for info in chosen:
                name = _member_name(info.filename)
                bound = max_bytes if member_bytes is None else min(max_bytes, int(member_bytes(name)))
                try:
                    with zf.open(info) as member:
                        arrays[name] = _read_npy(member, info, bound)
                except UnsafeFileError as exc:
                    raise UnsafeFileError(f"member {info.filename[:80]!r}: {exc}") from None
                except (ValueError, EOFError, OSError, zipfile.BadZipFile, SyntaxError, TypeError) as exc:
                    raise UnsafeFileError(f"member {info.filename[:80]!r} is damaged ({type(exc).__name__}: "
                                          f"{exc})") from None
    return arrays


def _member_name(filename: str) -> str | None:
    if not filename.endswith(".npy") or "/" in filename or "\\" in filename:
        return None
    return filename[: -len(".npy")]


def _read_npy(member, info: zipfile.ZipInfo, bound: int) -> np.ndarray:
    version = npy_format.read_magic(member)
    if version == (1, 0):
        shape, fortran, dtype = npy_format.read_array_header_1_0(member)
    elif version == (2, 0):
        shape, fortran, dtype = npy_format.read_array_header_2_0(member)
    else:
        raise UnsafeFileError(f".npy format version {version} (1.0 or 2.0 only)")
    if dtype.hasobject or dtype.kind not in ARRAY_KINDS or dtype.fields is not None or dtype.subdtype is not None:
        raise UnsafeFileError(f"an array of {dtype}, not of numbers, booleans or strings")
    if not all(isinstance(n, int) and n >= 0 for n in shape):
        raise UnsafeFileError(f"a header of shape {shape!r}")
    header = member.tell()
    count = math.prod(shape)
    nbytes = count * dtype.itemsize
    if nbytes + header != info.file_size:
        raise UnsafeFileError(f"its header claims shape {shape} of {dtype} ({nbytes} bytes), but it holds "
                              f"{info.file_size - header}")
    if nbytes > bound:
        raise UnsafeFileError(f"shape {shape} of {dtype} is {nbytes} bytes, more than the {bound} its entry allows")
    buffer = bytearray(nbytes)
    if member.readinto(buffer) != nbytes:
        raise UnsafeFileError("truncated data")
    array = np.frombuffer(buffer, dtype=dtype, count=count)
    return array.reshape(shape[::-1]).transpose() if fortran else array.reshape(shape)
