"""Atomic writes: a temporary file in the same folder, then a rename, with the umask's mode.

A reader never sees half a file, a write killed midway leaves no partial file under the final
name, and the file gets the mode ``open()`` would give it (``tempfile.mkstemp`` alone would make
it 0600). Every file tumbench writes (reports, caches, figures, run.json) goes through here.

A run's folders are *guarded* (:func:`guard_folder`): opened once, ``O_DIRECTORY | O_NOFOLLOW``,
when the run takes them as its own, and every later write below one goes through that descriptor
(each folder on the way opened ``O_NOFOLLOW`` relative to it, the temporary file made and renamed
with ``dir_fd``), never through the path again. A folder moved away and replaced by a symbolic
link (or by another folder) after the check is therefore not written through: the run's files
keep going into the folder it opened, wherever it now is; a sub-folder replaced by a link is an
error, nothing written. What this does not cover: the window between the own-folder check and
the opening (closed by :func:`guard_folder` refusing a link, and by the caller's check that the
opened folder holds nothing unexpected), and Hydra's own files (``.hydra/``, the job log), which
Hydra writes by path (the run checks that the path still names its folder when the job starts:
:func:`pipeline.run_folder.check_own_folder_kept`). A file the run reads back from a guarded
folder (:func:`read_bytes`) is read through the same descriptor.
"""

from __future__ import annotations

import os
import stat
import tempfile
import threading
from pathlib import Path

_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process's umask, read without changing it (``os.umask`` sets it, racing other threads)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    with _UMASK_LOCK:  # reading the umask means setting it: keep other threads out meanwhile
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def umask_file_mode() -> int:
    """The mode a new file gets from ``open()`` under the current umask (``0o666 & ~umask``)."""
    return 0o666 & ~current_umask()


def make_temp_file(path: Path, suffix: str = ".tmp") -> tuple[int, str]:
    """A temporary file beside ``path`` (for write-then-rename), with the umask's mode, not 0600."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    try:
        os.fchmod(fd, umask_file_mode())
    except OSError:
        pass  # a file system without modes (some network mounts): keep mkstemp's
    return fd, tmp


def linked_folder(folder: Path | str, *below: str) -> Path | None:
    """The first of ``folder``, ``folder/below[0]``, ``folder/below[0]/below[1]``, ... that is a
    symbolic link, or None (a missing one is none).

    The rule of every cache: the folders it writes its entries into, from its own folder down,
    are never links, so nothing is written into (or read or deleted from) a folder that is not
    the cache's. Its own folder is ``<cache_dir>/<stage>`` for the stage cache,
    ``<sweep_cache>/per_dims`` for the sweep cache, ``segmenter.fit_store`` itself for the fit
    store (its marker and shard folders are in it), and every folder below ``download_dir`` for
    the download cache; the folders above those (``cache_dir``, ``download_dir``) may be links.
    """
    path = Path(folder)
    for part in ("", *below):
        path = path / part if part else path
        if path.is_symlink():
            return path
    return None


#: The guarded folders, by role (``report``: the running job's report.dir; ``sweep``: a sweep's
#: folder): (its absolute paths, as the run names it and with its links resolved, descriptor
#: opened by :func:`guard_folder`).
_GUARDS: dict[str, tuple[tuple[Path, ...], int]] = {}
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)


def guard_folder(folder: Path | str, role: str = "report", fd: int | None = None) -> int:
    """Open ``folder`` once (``O_DIRECTORY | O_NOFOLLOW``: a symbolic link is refused with
    ``OSError``) and write every later file below it through that descriptor (module docstring);
    ``fd``: a descriptor of the folder opened already (the run folder made by
    :func:`pipeline.run_folder.record_own_folder`), used (duplicated) instead of the path.
    Replaces the folder guarded before in the same ``role`` (the previous job of a sweep). Returns
    the descriptor (owned by this module: :func:`release_guard` closes it)."""
    path = Path(os.path.abspath(Path(folder).expanduser()))
    fd = os.open(path, _DIR_FLAGS) if fd is None else os.dup(fd)
    release_guard(role)
    _GUARDS[role] = (tuple(dict.fromkeys((path, Path(os.path.realpath(path))))), fd)
    return fd


def folder_now(folder: Path | str) -> Path | None:
    """Where the guarded folder ``folder`` is now (moved, its writes went on there): its
    descriptor's path as Linux's ``/proc/self/fd`` names it; None when ``folder`` is not guarded
    or the system does not say."""
    path = Path(os.path.abspath(folder))
    for folders, fd in _GUARDS.values():
        if path in folders:
            try:
                return Path(os.readlink(f"/proc/self/fd/{fd}"))
            except OSError:
                return None
    return None


def release_guard(role: str = "report") -> None:
    """Write below the folder guarded in ``role`` by path again (and close its descriptor)."""
    old = _GUARDS.pop(role, None)
    if old is not None:
        os.close(old[1])


def _guard_for(path: Path) -> tuple[int, tuple[str, ...]] | None:
    """(descriptor of the innermost guarded folder above ``path``, ``path``'s parts below it)."""
    best: tuple[Path, int] | None = None
    for folders, fd in _GUARDS.values():
        for folder in folders:
            if folder in path.parents and (best is None or len(folder.parts) > len(best[0].parts)):
                best = (folder, fd)
    return None if best is None else (best[1], path.relative_to(best[0]).parts)


def _open_folder_below(fd: int, parts: tuple[str, ...], path: Path, make: bool = True) -> int:
    """A new descriptor of the folder ``parts`` below descriptor ``fd``, made where missing (with
    ``make``), each step ``O_NOFOLLOW``: a step that is a link (or not a folder, or missing)
    raises ``OSError`` naming ``path``."""
    current = os.dup(fd)
    try:
        for part in parts:
            if part in ("", ".", ".."):
                raise OSError(f"{path}: '{part}' in a path below a run's folder")
            try:
                if make:
                    os.mkdir(part, dir_fd=current)
            except FileExistsError:
                pass
            try:
                step = os.open(part, _DIR_FLAGS, dir_fd=current)
            except OSError as exc:
                raise OSError(exc.errno, f"{path}: {part} below the run's folder is a link or not a folder "
                              "(was it replaced after the run took the folder?)"
                              + ("; nothing written" if make else "")) from None
            os.close(current)
            current = step
    except BaseException:
        os.close(current)
        raise
    return current


def _write_below(fd: int, parts: tuple[str, ...], path: Path, data: bytes) -> None:
    folder = _open_folder_below(fd, parts[:-1], path)
    name = parts[-1]
    try:
        while True:
            tmp = f".{name}.{os.urandom(6).hex()}.tmp"
            try:  # mode 0666 less the umask, as open() gives
                out = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0),
                              0o666, dir_fd=folder)
                break
            except FileExistsError:
                continue
        try:
            with os.fdopen(out, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, name, src_dir_fd=folder, dst_dir_fd=folder)
        except BaseException:
            try:
                os.unlink(tmp, dir_fd=folder)
            except FileNotFoundError:
                pass
            raise
    finally:
        os.close(folder)


def is_guarded(path: Path | str) -> bool:
    """``path`` lies below a guarded folder (:func:`guard_folder`)."""
    return _guard_for(Path(os.path.abspath(path))) is not None


def read_bytes(path: Path | str) -> bytes:
    """The bytes of the file ``path``; below a guarded folder read through its descriptor (each
    step ``O_NOFOLLOW``, as :func:`atomic_write_bytes` writes), never through the path, so a
    folder swapped for a link is not read from. Raises ``OSError`` (``FileNotFoundError`` for a
    file that is not there)."""
    path = Path(path)
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)  # a FIFO does not block the open
    guard = _guard_for(Path(os.path.abspath(path)))
    if guard is None:
        fh = os.open(path, flags)
    else:
        fd, parts = guard
        folder = _open_folder_below(fd, parts[:-1], path, make=False)
        try:
            fh = os.open(parts[-1], flags | os.O_NOFOLLOW, dir_fd=folder)
        finally:
            os.close(folder)
    with os.fdopen(fh, "rb") as reader:
        if not stat.S_ISREG(os.fstat(reader.fileno()).st_mode):
            raise OSError(f"{path} is not a regular file")
        return reader.read()


def remove_file(path: Path | str) -> bool:
    """Remove the file (or link) ``path``, never a folder; below a guarded folder through its
    descriptor (each step ``O_NOFOLLOW``, as :func:`atomic_write_bytes` writes), never through
    the path, so a folder swapped for a link loses nothing. Returns whether a file was removed
    (False: nothing there, a folder there, or a folder on the way that is a link or missing)."""
    path = Path(path)
    guard = _guard_for(Path(os.path.abspath(path)))
    try:
        if guard is None:
            if path.is_symlink() or path.is_file():
                path.unlink()
                return True
            return False
        fd, parts = guard
        folder = _open_folder_below(fd, parts[:-1], path, make=False)
        try:
            if stat.S_ISDIR(os.stat(parts[-1], dir_fd=folder, follow_symlinks=False).st_mode):
                return False
            os.unlink(parts[-1], dir_fd=folder)
            return True
        finally:
            os.close(folder)
    except FileNotFoundError:
        return False
    except OSError:
        if guard is None:
            raise
        return False  # a step below the guarded folder that is a link or not a folder: not ours


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory, then rename.

    The file gets the mode an ordinary ``open`` would give it (0666 less the umask), not the
    0600 of :func:`tempfile.mkstemp` (see :func:`make_temp_file`).
    """
    path = Path(path)
    guard = _guard_for(Path(os.path.abspath(path)))
    if guard is not None:  # below a run's folder: through its descriptor, never the path
        _write_below(*guard, path, data)
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = make_temp_file(path)
    try:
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
    """:func:`atomic_write_bytes` of ``text`` in UTF-8."""
    atomic_write_bytes(path, text.encode("utf-8"))
