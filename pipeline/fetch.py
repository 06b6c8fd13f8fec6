"""Get a manifest's source files: from the download cache, a local mirror, or the network; verified.

:func:`fetch` is the one entry point. It returns the path of a file whose bytes match the
manifest's checksums, looking in this order:

1. the cache, ``cache_dir/<name>``, hashed again at every use;
2. the mirror, when one is given: ``mirror/<mirror_subdir>/<name>``, then ``mirror/<name>``. The
   mirror replaces the network entirely; a file missing from it is an error
   (:class:`FileUnavailable`), never a download;
3. the network (stdlib urllib): streamed to ``<name>.part`` with retries, exponential backoff and
   resume by HTTP ``Range``, verified, then renamed into place. A file that fails verification never
   stays in the cache.

Every file is hashed each time it is fetched, and the checksums returned (what the records'
provenance states) are the ones measured then. No record vouches for a file instead: a record
beside the file in the cache (its checksums keyed on device, inode, size, mtime and ctime) can be
rewritten by anyone who can write the cache (a shared ``download_dir``) to pass an edited file
with a sha256 nobody measured, and nothing a reader can check without hashing the file binds a
record to its bytes. Hashing costs under 1% of parsing the same bytes, which every run does
anyway: TUM Kitchen 0-0's 1 MB BVH hashes in 1.2 ms and parses in 166 ms (``read_bvh``); sha256
runs at 0.3-1 GB/s here, sha256 and a git blob id together at about 170 MB/s (2 cores under load),
and loading episode 0-0 or a TSSB series from the mirror took no measurably longer with every file
hashed than with the records of earlier versions. This module neither reads nor writes those
records any more; their ``*.verified`` files and ``.mirror-verified/`` folders in old caches are
ignored, and may be deleted.

What the network part refuses, so that a manifest cannot make it touch anything else:

* any URL but ``https`` (``http`` only to a loopback address, for tests): no ``file://``, no
  ``ftp://``;
* a redirect to another host, unless the file's (or the manifest's) ``redirect_hosts`` lists it;
* symbolic links inside the cache: a folder on the way to the file that is a link is an error; a
  cached file or ``.part`` that is a link is removed (the link, never what it points to) and the
  file downloaded afresh, so bytes are never written through a link;
* a download that takes longer than ``deadline`` seconds in all (a server sending a byte now and
  then defeats a socket timeout, not this). Bytes go to disk as they arrive, never held in memory;
* a download larger than the file's pinned size, or, for a file without one, than ``max_bytes``
  (:data:`DEFAULT_MAX_BYTES`): refused by the announced length before any byte is read, or as
  soon as one byte too many arrives; the partial file is removed and the refusal is not retried
  (a server sending too much is not a passing fault);
* retrying a local write failure (disk full, read-only cache) as if it were a network error.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import http.client
import ipaddress
import os
import stat
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path, PurePosixPath

from pipeline import __version__
from pipeline.atomic import atomic_write_text, linked_folder
from pipeline.errors import FetchError
from pipeline.manifest import SourceFile, unsafe_name_reason

try:  # POSIX: serialise concurrent downloads of one file (e.g. parallel loaders) with flock.
    import fcntl
except ImportError:  # pragma: no cover - Windows: no locking, downloads may race
    fcntl = None

__all__ = ["FetchError", "FileUnavailable", "fetch", "fetch_verified", "verify", "sha256_file", "git_blob_id"]

CHUNK_SIZE = 1 << 20
_PART_SUFFIX = ".part"
_LOCK_SUFFIX = ".lock"
#: 4xx statuses worth retrying: request timeout and too many requests. 416 is handled separately.
_RETRYABLE_4XX = {408, 429}
#: Overall time allowed for one file, all attempts together (seconds). The largest pinned file
#: (about 200 MB) takes under 7 minutes at 0.5 MB/s; a server slower than that is treated as broken.
DEFAULT_DEADLINE_S = 1800.0
#: Most bytes downloaded for a file whose manifest entry pins no size (a file with a pinned size
#: stops at that size). The largest such file (TUM Kitchen's poses_train.bvh) is about 21 MB; 1 GiB
#: is fifty times that, and stops a server that would fill the disk.
DEFAULT_MAX_BYTES = 1 << 30


class FileUnavailable(FetchError):
    """A mirror is set and the requested file is not in it (the network is then never used)."""


class _Truncated(Exception):
    """The server closed the connection before sending all the bytes it announced."""


class _TooLarge(Exception):
    """The server announced or sent more bytes than the file may have (its pinned size, or the
    ceiling for a file without one)."""

    def __init__(self, limit: int, received: int, announced: int | None):
        super().__init__(f"{limit} bytes")
        self.limit, self.received, self.announced = limit, received, announced


class _LocalWriteError(Exception):
    """Writing into the cache failed (disk full, read-only, permission): retrying cannot help."""

    def __init__(self, path: Path, exc: OSError):
        super().__init__(f"cannot write {path}: [Errno {exc.errno}] {exc.strerror}")
        self.path, self.oserror = path, exc


# --------------------------------------------------------------------------------------------
# Hashing and verification
# --------------------------------------------------------------------------------------------


def _hash_file(path: Path, *, want_sha256: bool, want_git_blob: bool) -> tuple[str | None, str | None]:
    """Read ``path`` once in 1 MiB chunks; return (sha256 hex, git blob id hex), None where not wanted."""
    path = Path(path)
    sha256 = hashlib.sha256() if want_sha256 else None
    blob = None
    with open(path, "rb") as fh:
        if want_git_blob:
            blob = hashlib.sha1(b"blob %d\0" % os.fstat(fh.fileno()).st_size)
        while chunk := fh.read(CHUNK_SIZE):
            if sha256 is not None:
                sha256.update(chunk)
            if blob is not None:
                blob.update(chunk)
    return (sha256.hexdigest() if sha256 else None, blob.hexdigest() if blob else None)


def sha256_file(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes as lowercase hex, read in 1 MiB chunks."""
    return _hash_file(Path(path), want_sha256=True, want_git_blob=False)[0]


def git_blob_id(path: str | os.PathLike) -> str:
    """Git blob id of a file, ``sha1(b"blob <size>\\0" + content)`` as lowercase hex (what ``git hash-object`` prints)."""
    return _hash_file(Path(path), want_sha256=False, want_git_blob=True)[1]


def _checksums(path: Path, source: SourceFile) -> dict:
    """Measure what ``source`` can be checked against; raise FetchError on the first mismatch.

    The size is compared before hashing, so a short or long file fails without being read. The
    sha256 is always measured (in the same pass), whatever the manifest pins, so that provenance
    can record the bytes actually verified.
    """
    size = path.stat().st_size
    if source.size is not None and size != source.size:
        raise FetchError(f"{path}: size mismatch for {source.name}: expected {source.size} bytes, got {size}")
    sha256, blob = _hash_file(path, want_sha256=True, want_git_blob=bool(source.git_blob))
    return _compare(path, source, {"sha256": sha256, "git_blob": blob, "size": size})


def _compare(path: Path, source: SourceFile, sums: dict) -> dict:
    """Raise FetchError unless ``sums`` (measured on ``path``) match ``source``; return ``sums``."""
    sha256, blob, size = sums["sha256"], sums["git_blob"], sums["size"]
    if source.size is not None and size != source.size:
        raise FetchError(f"{path}: size mismatch for {source.name}: expected {source.size} bytes, got {size}")
    for kind, expected, actual in (("sha256", source.sha256, sha256), ("git blob id", source.git_blob, blob)):
        if expected and actual != expected.lower():
            raise FetchError(
                f"{path}: {kind} mismatch for {source.name}: expected {expected.lower()}, got {actual} "
                f"({size} bytes); the file is corrupt or a different version of {source.url}"
            )
    return sums


class _StreamingSums:
    """The checksums of a download, computed as its bytes arrive, so the file is not read again.

    A git blob id hashes ``b"blob <size>\0"`` first, so it can be streamed only when the total size
    is known before the first byte: from the manifest, or from the answer's Content-Length
    (plus the resumed offset). Without it, :meth:`sums` returns None and the caller hashes the
    finished file instead.
    """

    def __init__(self, source: SourceFile, total: int | None):
        self.total = total
        self.sha256 = hashlib.sha256()  # always: provenance records the bytes actually verified
        self.blob = hashlib.sha1(b"blob %d\0" % total) if source.git_blob and total is not None else None
        self.complete = not (source.git_blob and total is None)
        self.size = 0

    def update(self, chunk: bytes) -> None:
        for h in (self.sha256, self.blob):
            if h is not None:
                h.update(chunk)
        self.size += len(chunk)

    def update_from_file(self, path: Path, n_bytes: int) -> None:
        """Hash the first ``n_bytes`` of ``path`` (the part of a resumed download already on disk)."""
        with open(path, "rb") as fh:
            while n_bytes > 0 and (chunk := fh.read(min(CHUNK_SIZE, n_bytes))):
                self.update(chunk)
                n_bytes -= len(chunk)

    def sums(self) -> dict | None:
        if not self.complete or (self.total is not None and self.size != self.total):
            return None
        return {"sha256": self.sha256.hexdigest() if self.sha256 else None,
                "git_blob": self.blob.hexdigest() if self.blob else None, "size": self.size}


def verify(path: str | os.PathLike, source: SourceFile) -> None:
    """Check a file against every checksum ``source`` gives (size, sha256, git blob id).

    Raises
    ------
    FetchError
        The file is missing or does not match; the message names the file, the checksum kind,
        the expected and the actual value.
    """
    path = Path(path)
    if not path.is_file():
        raise FetchError(f"{path}: cannot verify {source.name}: no such file")
    _checksums(path, source)


# --------------------------------------------------------------------------------------------
# fetch
# --------------------------------------------------------------------------------------------


def _relative_name(source: SourceFile) -> PurePosixPath:
    """The source's name as a safe relative path (it must not escape the cache or the mirror)."""
    reason = unsafe_name_reason(source.name, nested=True)
    if reason is not None:
        raise FetchError(
            f"source file name {source.name!r} must be a relative path of safe names, without '..' "
            f"(it names the file inside the cache and the mirror): {reason}; fix the manifest entry"
        )
    return PurePosixPath(source.name)


def _symlinked_folder(cache_dir: Path, rel: PurePosixPath) -> Path | None:
    """The first folder between ``cache_dir`` and the file ``rel`` that is a symbolic link (it would
    lead writes outside the cache), or None. ``cache_dir`` itself may be a link: the user chose it."""
    folders = rel.parts[:-1]
    return linked_folder(cache_dir / folders[0], *folders[1:]) if folders else None


def _refuse_symlinked_folders(cache_dir: Path, rel: PurePosixPath) -> None:
    folder = _symlinked_folder(cache_dir, rel)
    if folder is not None:
        raise FetchError(
            f"{folder} is a symbolic link inside the download cache; tumbench never writes through "
            f"links there. Remove the link (rm {folder}) and run again"
        )


def _remove_if_not_own(path: Path) -> None:
    """Remove the name ``path`` if what it names is not a file of the cache's own: a symbolic link
    (the link only, never what it points to), or a file with other names too (a hard link: its
    bytes are another file's, which writing it would change), a FIFO or a device. Never a folder."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISLNK(st.st_mode) or (stat.S_ISREG(st.st_mode) and st.st_nlink > 1) or not (
            stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):  # and a FIFO or a device: not a file
        path.unlink()


def _mirror_hint(source: SourceFile) -> str:
    return f"set dataset.mirror=<dir> or TUMBENCH_DATA_MIRROR to a directory holding {source.name}"


def fetch(source: SourceFile, **kwargs) -> Path:
    """Return the local path of ``source``, verified against its checksums.

    The parameters are those of :func:`fetch_verified`, which also returns the checksums.
    """
    return fetch_verified(source, **kwargs)[0]


#: The file that marks a folder as a tumbench download folder: a ``dataset.download_dir`` that
#: holds files but not this one is refused (pipeline.validation), so downloads never replace a
#: user's own files.
DOWNLOAD_MARKER = ".tumbench-downloads"


def claim_download_dir(cache_dir: Path) -> None:
    """Make ``cache_dir`` and mark it as a download folder (:data:`DOWNLOAD_MARKER`), before the
    first file is written there. A folder that cannot be made or written is left to the write
    that follows, whose error names it."""
    from pipeline.atomic import atomic_write_text

    marker = Path(cache_dir) / DOWNLOAD_MARKER
    if marker.exists():
        return
    try:
        Path(cache_dir).mkdir(parents=True, exist_ok=True)
        atomic_write_text(marker, "A download folder of tumbench: verified copies of pinned data files.\n")
    except OSError:
        pass


def fetch_verified(
    source: SourceFile,
    *,
    cache_dir: Path,
    mirror: Path | None = None,
    mirror_subdir: str | None = None,
    timeout: float = 30.0,
    retries: int = 4,
    backoff: float = 1.0,
    deadline: float | None = DEFAULT_DEADLINE_S,
    max_bytes: int | None = DEFAULT_MAX_BYTES,
    progress: bool = True,
) -> tuple[Path, dict]:
    """The local path of ``source``, verified against its checksums, and those checksums.

    Parameters
    ----------
    source : SourceFile
        The manifest entry: name (relative path), URL, sha256 and/or git blob id, size.
    cache_dir : Path
        Download cache; the file lives at ``cache_dir / source.name``.
    mirror : Path, optional
        Local directory used instead of the network: ``mirror/mirror_subdir/name``, then
        ``mirror/name``. A mirror file is verified in place, never copied. When set, the network
        is never used.
    mirror_subdir : str, optional
        The dataset's folder inside the mirror (the manifest's ``mirror_subdir``).
    timeout : float
        Socket timeout of one HTTP request, in seconds.
    retries : int
        Further attempts after the first failed one (network errors, truncated transfers, 5xx,
        408/429); a 4xx answer is not retried.
    backoff : float
        Wait ``backoff * 2**attempt`` seconds before retry ``attempt + 1``.
    deadline : float or None
        Overall seconds allowed for downloading the file, every attempt and wait included; then a
        :class:`FetchError` (the ``.part`` is kept for a later resume). None: no limit.
    max_bytes : int or None
        Most bytes downloaded for a file whose entry pins no ``size`` (a pinned size is the
        bound otherwise). None: no ceiling for such a file.
    progress : bool
        Show a tqdm progress bar while downloading (only on a terminal).

    Returns
    -------
    path : Path
        ``cache_dir / source.name`` or the mirror file.
    checksums : dict
        ``sha256`` (always measured), ``git_blob`` (where the manifest gives one) and ``size`` of
        the bytes verified: what provenance should record.

    Raises
    ------
    FileUnavailable
        A mirror is set and does not hold the file.
    FetchError
        The file fails verification (mirror), cannot be downloaded (names the URL and why), its
        URL or a redirect is refused, the deadline passed, the server sends more than the pinned
        size or ``max_bytes`` (names the URL, the bound and what arrived; not retried), or the
        cache cannot be written (names the path; not retried).
    """
    rel = _relative_name(source)
    cache_dir = Path(cache_dir)
    target = cache_dir / rel
    _refuse_symlinked_folders(cache_dir, rel)

    sums = _cached(target, source)
    if sums is not None:
        return target, sums
    if mirror is not None:
        return _from_mirror(source, rel, Path(mirror), mirror_subdir)

    _check_url(source.url, source)
    claim_download_dir(cache_dir)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        lock = _open_nofollow(target.with_name(target.name + _LOCK_SUFFIX), os.O_RDWR | os.O_CREAT)
    except OSError as exc:
        raise _local_write_error(source, _LocalWriteError(target.parent, exc)) from exc
    with _file_lock(lock):
        # Another process may have finished the download while we waited for the lock.
        sums = _cached(target, source)
        if sums is not None:
            return target, sums
        before = time.monotonic()
        sums = _download_verified(source, target, timeout=timeout, retries=retries, backoff=backoff,
                                  deadline=None if deadline is None else before + deadline,
                                  max_bytes=max_bytes, progress=progress)
    return target, sums


def _cached(target: Path, source: SourceFile) -> dict | None:
    """The checksums of the cache's verified copy, or None; a copy that fails verification (or is
    a symbolic link) is deleted."""
    if target.is_symlink():
        target.unlink()  # the link, not its target: a cached file is a file the cache owns
        return None
    if not target.is_file():
        return None
    try:
        return _checksums(target, source)
    except FetchError:
        target.unlink(missing_ok=True)
        return None


def _from_mirror(source: SourceFile, rel: PurePosixPath, mirror: Path, subdir: str | None) -> tuple[Path, dict]:
    candidates = ([mirror / subdir / rel] if subdir else []) + [mirror / rel]
    for path in candidates:
        if path.is_file():
            break
    else:
        looked = ", ".join(str(p) for p in candidates)
        odd = [p for p in candidates if p.exists()]  # there, but a folder, a FIFO or a device
        if odd:
            raise FileUnavailable(f"{odd[0]} is not a regular file (a folder, a FIFO or a device): the data mirror's "
                                  f"copy of {source.name} must be the file itself. To fix: put the file there, or "
                                  "unset the mirror (dataset.mirror / TUMBENCH_DATA_MIRROR) to download it")
        missing_root = "" if mirror.is_dir() else f" (the mirror directory {mirror} does not exist)"
        raise FileUnavailable(
            f"{source.name} is not in the data mirror{missing_root}; looked at: {looked}. "
            f"Without a mirror it would be downloaded from {source.url}. To fix: put the file at "
            f"{candidates[0]}, or unset the mirror (dataset.mirror / TUMBENCH_DATA_MIRROR) to download it"
        )
    try:
        sums = _checksums(path, source)
    except FetchError as exc:
        raise FetchError(
            f"mirror file failed verification: {exc}. Replace {path} with the file from {source.url}"
        ) from exc
    return path, sums


def _open_nofollow(path: Path, flags: int) -> int:
    """``os.open`` that refuses to go through a link at ``path``: a symbolic link, or a hard link
    to another file, placed there is removed (:func:`_remove_if_not_own`) and the file created
    afresh with the umask's mode; one planted between that and the open is found by ``fstat``
    on what was opened, and removed in turn."""
    for _ in range(3):
        _remove_if_not_own(path)
        fd = os.open(path, flags | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0), 0o666)
        st = os.fstat(fd)
        if stat.S_ISREG(st.st_mode) and st.st_nlink == 1:
            return fd
        os.close(fd)
    raise OSError(errno.EEXIST, f"{path} is replaced by a link each time it is opened; nothing written")


@contextlib.contextmanager
def _file_lock(fd: int):
    """Hold an exclusive lock on the open file ``fd``, then close it."""
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


# --------------------------------------------------------------------------------------------
# URLs and redirects
# --------------------------------------------------------------------------------------------


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _check_url(url: str, source: SourceFile, *, redirected_from: str | None = None) -> None:
    """Raise FetchError unless ``url`` may be fetched: https, or http to a loopback address; after a
    redirect, also the original host or one the manifest lists in ``redirect_hosts``."""
    parts = urllib.parse.urlsplit(url)
    scheme, host = parts.scheme.lower(), (parts.hostname or "").lower()
    how = f"redirected from {redirected_from} to" if redirected_from else "URL"
    if not host or not (scheme == "https" or (scheme == "http" and _is_loopback(host))):
        raise FetchError(
            f"{source.name}: refusing {how} {url!r}: only https URLs are fetched (http only to a "
            "loopback address, for tests); fix the manifest's url"
        )
    if redirected_from is not None:
        origin = (urllib.parse.urlsplit(source.url).hostname or "").lower()
        if host != origin and host not in source.redirect_hosts:
            raise FetchError(
                f"{source.name}: refusing the redirect from {redirected_from} to another host, {url!r}. "
                f"If {host} is a legitimate home of the file, list it in the manifest entry's "
                "redirect_hosts (the checksums still decide whether the bytes are right)"
            )


class _CheckedRedirects(urllib.request.HTTPRedirectHandler):
    """Follow a redirect only where :func:`_check_url` allows it."""

    def __init__(self, source: SourceFile):
        self.source = source

    def http_error_302(self, req, fp, code, msg, headers):
        # Checked before urllib's own scheme test, so every refusal gives the same clear error.
        location = headers.get("location") or headers.get("uri")
        if location:
            _check_url(urllib.parse.urljoin(req.full_url, location), self.source, redirected_from=req.full_url)
        return super().http_error_302(req, fp, code, msg, headers)

    http_error_301 = http_error_303 = http_error_307 = http_error_308 = http_error_302


def _opener(source: SourceFile) -> urllib.request.OpenerDirector:
    """An opener for https/http only (no file:, ftp:, data:), checking every redirect."""
    opener = urllib.request.OpenerDirector()
    for handler in (urllib.request.ProxyHandler(), urllib.request.HTTPHandler(), urllib.request.HTTPSHandler(),
                    urllib.request.HTTPDefaultErrorHandler(), urllib.request.HTTPErrorProcessor(),
                    _CheckedRedirects(source)):
        opener.add_handler(handler)
    return opener


# --------------------------------------------------------------------------------------------
# Network
# --------------------------------------------------------------------------------------------


def _download_verified(source: SourceFile, target: Path, *, timeout, retries, backoff, deadline, max_bytes,
                       progress) -> dict:
    """Download ``source`` to ``target`` (via ``.part``), retrying and resuming; verify before the rename.

    ``deadline`` is a :func:`time.monotonic` instant (or None); ``max_bytes`` the ceiling for a
    file without a pinned size. Returns the measured checksums.
    """
    part = target.with_name(target.name + _PART_SUFFIX)
    mismatch_retried = False
    reason = "no attempt made"
    attempts = max(0, int(retries)) + 1
    for attempt in range(attempts):
        if attempt:
            pause = backoff * 2 ** (attempt - 1)
            if deadline is not None and time.monotonic() + pause >= deadline:
                raise _deadline_error(source, part, deadline, reason)
            time.sleep(pause)
        try:
            streamed = _download_to_part(source, part, timeout=timeout, deadline=deadline, max_bytes=max_bytes,
                                         progress=progress)
        except _TooLarge as exc:
            part.unlink(missing_ok=True)
            raise _too_large_error(source, exc) from None
        except _LocalWriteError as exc:
            raise _local_write_error(source, exc) from exc.oserror
        except _DeadlinePassed as exc:
            raise _deadline_error(source, part, deadline, str(exc)) from None
        except urllib.error.HTTPError as exc:
            streamed = None
            reason = f"HTTP {exc.code} {exc.reason}"
            if exc.code == 416:
                # The .part already reaches (or passes) the end of the file: it is either complete
                # (an earlier run stopped before the rename) or garbage; verification decides.
                if not part.is_file():
                    continue
            elif 400 <= exc.code < 500 and exc.code not in _RETRYABLE_4XX:
                raise _final_error(source, reason, attempt + 1) from exc
            else:
                continue
        except _Truncated as exc:  # keep the .part: the next attempt resumes from its end
            reason = f"truncated transfer: {exc}"
            continue
        except FetchError:
            raise  # a refused redirect: retrying would be refused again
        except (urllib.error.URLError, http.client.HTTPException, OSError) as exc:
            inner = getattr(exc, "reason", None)
            if isinstance(inner, FetchError):  # urllib wraps errors raised by a redirect handler
                raise inner from None
            reason = f"{type(exc).__name__}: {getattr(exc, 'reason', exc)}"
            continue
        try:
            sums = _compare(part, source, streamed) if streamed else _checksums(part, source)
        except FetchError as exc:
            part.unlink(missing_ok=True)
            reason = str(exc)
            if mismatch_retried:
                raise _final_error(source, reason, attempt + 1) from exc
            mismatch_retried = True  # one fresh download, in case the bytes were damaged in transit
            continue
        try:
            os.replace(part, target)
        except OSError as exc:
            raise _local_write_error(source, _LocalWriteError(target, exc)) from exc
        return sums
    raise _final_error(source, reason, attempts)


class _DeadlinePassed(Exception):
    """The file's overall download deadline passed during a transfer."""


def _deadline_error(source: SourceFile, part: Path, deadline: float, detail: str) -> FetchError:
    kept = f"; the {part.stat().st_size} bytes received stay in {part} for a later resume" if part.is_file() else ""
    return FetchError(
        f"could not download {source.name} from {source.url}: the download did not finish within its "
        f"deadline ({detail}){kept}. The server is too slow or stalls; try again later, or "
        f"{_mirror_hint(source)}"
    )


def _local_write_error(source: SourceFile, exc: _LocalWriteError) -> FetchError:
    """A failure to write the download cache: named, with what to do; never retried."""
    what = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exhausted",
            errno.EROFS: "the file system is read-only", errno.EACCES: "permission denied",
            errno.EPERM: "permission denied"}.get(exc.oserror.errno, "a local write error")
    return FetchError(
        f"could not store {source.name} in the download cache: {exc} ({what}; not a network problem, "
        f"so not retried). Free space or fix the permissions of {exc.path.parent}, point the cache "
        f"elsewhere, or {_mirror_hint(source)}"
    )


def _too_large_error(source: SourceFile, exc: _TooLarge) -> FetchError:
    """A download refused for its size: the URL, the bound and what the server announced or sent."""
    bound = (f"its pinned size is {exc.limit} bytes" if source.size is not None else
             f"no size is pinned, and the ceiling for such a file is {exc.limit} bytes")
    what = (f"the server announced {exc.announced} bytes" if exc.announced is not None
            else f"the server sent more than {exc.limit} bytes")
    return FetchError(
        f"refusing the download of {source.name} from {source.url}: {bound}, but {what}; the transfer was "
        f"stopped with {exc.received} bytes received, the partial file removed, and it is not retried. The URL "
        f"serves another file, "
        f"or the manifest entry is wrong; fix its url or size, or {_mirror_hint(source)}"
    )


def _final_error(source: SourceFile, reason: str, attempts: int) -> FetchError:
    return FetchError(
        f"could not download {source.name} from {source.url} ({attempts} attempt{'s' * (attempts != 1)}): "
        f"{reason}. To use a local copy instead, {_mirror_hint(source)}"
    )


def _download_to_part(source: SourceFile, part: Path, *, timeout: float, deadline: float | None,
                      max_bytes: int | None, progress: bool) -> dict | None:
    """One HTTP GET of ``source.url`` into ``part``, resuming from its current length when possible.

    Returns the checksums of the whole ``part`` computed while streaming (see
    :class:`_StreamingSums`), or None when they could not be (the caller then hashes the file).
    Raises urllib/OSError/HTTPException on transport errors, :class:`_Truncated` when fewer
    bytes arrive than announced, :class:`_DeadlinePassed` when ``deadline`` passes,
    :class:`_TooLarge` when the server announces or sends more than the pinned size (else
    ``max_bytes``): at most one byte beyond it is read, none written; and
    :class:`_LocalWriteError` when ``part`` cannot be written; the bytes received so far stay in
    ``part`` in every case. A ``part`` that is a symbolic link is removed first, never written
    through.
    """
    limit = source.size if source.size is not None else max_bytes
    _remove_if_not_own(part)
    offset = part.stat().st_size if part.is_file() else 0
    if offset and source.size is not None and offset >= source.size:
        return None  # nothing left to ask for; verification of the .part decides
    if limit is not None and offset > limit:  # an earlier .part beyond the ceiling: not this file
        part.unlink()
        offset = 0
    headers = {"User-Agent": f"tumbench/{__version__}", "Accept-Encoding": "identity"}
    if offset:
        headers["Range"] = f"bytes={offset}-"
    request = urllib.request.Request(source.url, headers=headers)

    def remaining() -> float:
        left = timeout if deadline is None else min(timeout, deadline - time.monotonic())
        if left <= 0:
            raise _DeadlinePassed(f"{received} bytes received in this attempt")
        return left

    received = 0
    # The socket timeout bounds each wait for data; it is never longer than what is left of the
    # deadline, so a stalled read cannot outlast it.
    with _opener(source).open(request, timeout=remaining()) as response:
        if offset and not (response.status == 206 and _range_start(response) == offset):
            offset = 0  # the server sent the whole file (200) or an unexpected range: start over
        length = response.headers.get("Content-Length")
        length = int(length) if length is not None and length.isdigit() else None
        total = offset + length if length is not None else source.size
        if limit is not None and length is not None and total > limit:
            raise _TooLarge(limit, offset, announced=total)  # refused before any byte of the body
        sums = _StreamingSums(source, total)
        if offset:
            sums.update_from_file(part, offset)
        try:
            fd = _open_nofollow(part, os.O_WRONLY | os.O_CREAT | (os.O_APPEND if offset else os.O_TRUNC))
        except OSError as exc:
            raise _LocalWriteError(part, exc) from exc
        with os.fdopen(fd, "wb", buffering=0) as out, _progress_bar(source.name, total, offset, progress) as bar:
            while True:
                _set_read_timeout(response, remaining())
                # read1: whatever has arrived (up to a chunk), so the deadline is checked between
                # small pieces too, and at most one chunk is ever held in memory.
                # Never more than one byte beyond the limit is asked for: enough to know it is passed.
                want = CHUNK_SIZE if limit is None else min(CHUNK_SIZE, limit - offset - received + 1)
                chunk = response.read1(want)
                if not chunk:
                    break
                if limit is not None and offset + received + len(chunk) > limit:
                    raise _TooLarge(limit, offset + received + len(chunk), announced=None)
                try:
                    out.write(chunk)
                except OSError as exc:
                    raise _LocalWriteError(part, exc) from exc
                sums.update(chunk)
                received += len(chunk)
                bar.update(len(chunk))
    if length is not None and received < length:
        raise _Truncated(f"got {received} of {length} bytes (from byte {offset}); {part} kept for resume")
    return sums.sums()


def _set_read_timeout(response, seconds: float) -> None:
    """Shorten the socket timeout of ``response`` to ``seconds`` (best effort: the attribute path is
    http.client's; where it differs the per-request timeout still applies)."""
    sock = getattr(getattr(getattr(response, "fp", None), "raw", None), "_sock", None)
    if sock is not None:
        with contextlib.suppress(OSError):
            sock.settimeout(seconds)


def _range_start(response) -> int | None:
    """First byte position of a 206 answer's ``Content-Range: bytes <start>-<end>/<total>``."""
    value = response.headers.get("Content-Range", "")
    unit, _, spec = value.partition(" ")
    start = spec.partition("-")[0]
    return int(start) if unit.strip().lower() == "bytes" and start.isdigit() else None


def _progress_bar(name: str, total: int | None, initial: int, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(
        total=total, initial=initial, unit="B", unit_scale=True, unit_divisor=1024, desc=name,
        disable=not (enabled and sys.stderr.isatty()), leave=False,
    )
