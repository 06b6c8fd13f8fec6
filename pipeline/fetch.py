"""Get a manifest's source files: from the download cache, a local mirror, or the network; verified.

:func:`fetch` is the one entry point. It returns the path of a file whose bytes match the
manifest's checksums, looking in this order:

1. the cache, ``cache_dir/<name>`` (a ``<name>.verified`` sidecar records the checksums together
   with the file's size and mtime, so a big file is re-hashed only when it changed);
2. the mirror, when one is given: ``mirror/<mirror_subdir>/<name>``, then ``mirror/<name>``. The
   mirror replaces the network entirely; a file missing from it is an error
   (:class:`FileUnavailable`), never a download;
3. the network (stdlib urllib): streamed to ``<name>.part`` with retries, exponential backoff and
   resume by HTTP ``Range``, verified, then renamed into place. A file that fails verification never
   stays in the cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import http.client
import json
import os
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path, PurePosixPath

from pipeline import __version__
from pipeline.cache import atomic_write_text
from pipeline.errors import FetchError
from pipeline.manifest import SourceFile

try:  # POSIX: serialise concurrent downloads of one file (e.g. parallel loaders) with flock.
    import fcntl
except ImportError:  # pragma: no cover - Windows: no locking, downloads may race
    fcntl = None

__all__ = ["FetchError", "FileUnavailable", "fetch", "verify", "sha256_file", "git_blob_id"]

CHUNK_SIZE = 1 << 20
_VERIFIED_SUFFIX = ".verified"
_PART_SUFFIX = ".part"
_LOCK_SUFFIX = ".lock"
#: Where records of verified mirror files live inside the cache (the mirror may be read-only).
_MIRROR_RECORDS = ".mirror-verified"
#: 4xx statuses worth retrying: request timeout and too many requests. 416 is handled separately.
_RETRYABLE_4XX = {408, 429}


class FileUnavailable(FetchError):
    """A mirror is set and the requested file is not in it (the network is then never used)."""


class _Truncated(Exception):
    """The server closed the connection before sending all the bytes it announced."""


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

    The size is compared before hashing, so a short or long file fails without being read.
    """
    size = path.stat().st_size
    if source.size is not None and size != source.size:
        raise FetchError(f"{path}: size mismatch for {source.name}: expected {source.size} bytes, got {size}")
    sha256, blob = _hash_file(path, want_sha256=bool(source.sha256), want_git_blob=bool(source.git_blob))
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
        self.sha256 = hashlib.sha256() if source.sha256 else None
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


def _record_matches(record_path: Path, path: Path, source: SourceFile) -> bool:
    """True if ``record_path`` says ``path``, at its current size and mtime, has ``source``'s checksums."""
    try:
        record = json.loads(record_path.read_text())
        stat = path.stat()
    except (OSError, ValueError):
        return False
    if not isinstance(record, dict):
        return False
    if record.get("path") != str(path.resolve()) or record.get("size") != stat.st_size:
        return False
    if record.get("mtime_ns") != stat.st_mtime_ns:
        return False
    if source.size is not None and source.size != stat.st_size:
        return False
    # Every checksum the manifest gives must have been checked, against this very value.
    return all(
        not expected or record.get(key) == expected.lower()
        for key, expected in (("sha256", source.sha256), ("git_blob", source.git_blob))
    )


def _verify_with_record(path: Path, source: SourceFile, record_path: Path) -> None:
    """:func:`verify`, skipped when a record shows the unchanged file already passed.

    On success the record is (re)written; failing to write it (read-only cache) only costs a
    re-hash next time. On failure the stale record is removed.
    """
    if _record_matches(record_path, path, source):
        return
    try:
        mtime_ns = path.stat().st_mtime_ns
        sums = _checksums(path, source)
    except FetchError:
        with contextlib.suppress(OSError):
            record_path.unlink()
        raise
    _write_record(record_path, path, sums, mtime_ns)


def _write_record(record_path: Path, path: Path, sums: dict, mtime_ns: int) -> None:
    """Record that ``path`` (at ``mtime_ns``) has checksums ``sums``; a failed write only costs a re-hash."""
    record = {"path": str(path.resolve()), **sums, "mtime_ns": mtime_ns}
    with contextlib.suppress(OSError):
        atomic_write_text(record_path, json.dumps(record, indent=1) + "\n")


# --------------------------------------------------------------------------------------------
# fetch
# --------------------------------------------------------------------------------------------


def _relative_name(source: SourceFile) -> PurePosixPath:
    """The source's name as a safe relative path (it must not escape the cache or the mirror)."""
    name = PurePosixPath(source.name)
    if not source.name or name.is_absolute() or ".." in name.parts or "\\" in source.name:
        raise FetchError(
            f"source file name {source.name!r} must be a relative path without '..' "
            f"(it names the file inside the cache and the mirror); fix the manifest entry"
        )
    return name


def _mirror_hint(source: SourceFile) -> str:
    return f"set dataset.mirror=<dir> or TUMBENCH_DATA_MIRROR to a directory holding {source.name}"


def fetch(
    source: SourceFile,
    *,
    cache_dir: Path,
    mirror: Path | None = None,
    mirror_subdir: str | None = None,
    timeout: float = 30.0,
    retries: int = 4,
    backoff: float = 1.0,
    progress: bool = True,
) -> Path:
    """Return the local path of ``source``, verified against its checksums.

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
    progress : bool
        Show a tqdm progress bar while downloading (only on a terminal).

    Returns
    -------
    Path
        ``cache_dir / source.name`` or the mirror file.

    Raises
    ------
    FileUnavailable
        A mirror is set and does not hold the file.
    FetchError
        The file fails verification (mirror), or cannot be downloaded (names the URL and why).
    """
    rel = _relative_name(source)
    cache_dir = Path(cache_dir)
    target = cache_dir / rel
    record = target.with_name(target.name + _VERIFIED_SUFFIX)

    if _cached(target, source, record):
        return target
    if mirror is not None:
        return _from_mirror(source, rel, Path(mirror), mirror_subdir, cache_dir)

    target.parent.mkdir(parents=True, exist_ok=True)
    with _file_lock(target.with_name(target.name + _LOCK_SUFFIX)):
        # Another process may have finished the download while we waited for the lock.
        if _cached(target, source, record):
            return target
        sums = _download_verified(source, target, timeout=timeout, retries=retries, backoff=backoff, progress=progress)
        _write_record(record, target, sums, target.stat().st_mtime_ns)
    return target


def _cached(target: Path, source: SourceFile, record: Path) -> bool:
    """True if the cache holds a verified copy; a copy that fails verification is deleted."""
    if not target.is_file():
        return False
    try:
        _verify_with_record(target, source, record)
    except FetchError:
        target.unlink(missing_ok=True)
        return False
    return True


def _from_mirror(source: SourceFile, rel: PurePosixPath, mirror: Path, subdir: str | None, cache_dir: Path) -> Path:
    candidates = ([mirror / subdir / rel] if subdir else []) + [mirror / rel]
    for path in candidates:
        if path.is_file():
            break
    else:
        looked = ", ".join(str(p) for p in candidates)
        missing_root = "" if mirror.is_dir() else f" (the mirror directory {mirror} does not exist)"
        raise FileUnavailable(
            f"{source.name} is not in the data mirror{missing_root}; looked at: {looked}. "
            f"Without a mirror it would be downloaded from {source.url}. To fix: put the file at "
            f"{candidates[0]}, or unset the mirror (dataset.mirror / TUMBENCH_DATA_MIRROR) to download it"
        )
    record = cache_dir / _MIRROR_RECORDS / (subdir or "") / rel.with_name(rel.name + _VERIFIED_SUFFIX)
    try:
        _verify_with_record(path, source, record)
    except FetchError as exc:
        raise FetchError(
            f"mirror file failed verification: {exc}. Replace {path} with the file from {source.url}"
        ) from exc
    return path


@contextlib.contextmanager
def _file_lock(lock_path: Path):
    if fcntl is None:  # pragma: no cover
        yield
        return
    with open(lock_path, "a+b") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


# --------------------------------------------------------------------------------------------
# Network
# --------------------------------------------------------------------------------------------


def _download_verified(source: SourceFile, target: Path, *, timeout, retries, backoff, progress) -> dict:
    """Download ``source`` to ``target`` (via ``.part``), retrying and resuming; verify before the rename.

    Returns the measured checksums (for the verification record).
    """
    part = target.with_name(target.name + _PART_SUFFIX)
    mismatch_retried = False
    reason = "no attempt made"
    attempts = max(0, int(retries)) + 1
    for attempt in range(attempts):
        if attempt:
            time.sleep(backoff * 2 ** (attempt - 1))
        try:
            streamed = _download_to_part(source, part, timeout=timeout, progress=progress)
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
        except (urllib.error.URLError, http.client.HTTPException, OSError) as exc:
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
        os.replace(part, target)
        return sums
    raise _final_error(source, reason, attempts)


def _final_error(source: SourceFile, reason: str, attempts: int) -> FetchError:
    return FetchError(
        f"could not download {source.name} from {source.url} ({attempts} attempt{'s' * (attempts != 1)}): "
        f"{reason}. To use a local copy instead, {_mirror_hint(source)}"
    )


def _download_to_part(source: SourceFile, part: Path, *, timeout: float, progress: bool) -> dict | None:
    """One HTTP GET of ``source.url`` into ``part``, resuming from its current length when possible.

    Returns the checksums of the whole ``part`` computed while streaming (see
    :class:`_StreamingSums`), or None when they could not be (the caller then hashes the file).
    Raises urllib/OSError/HTTPException on transport errors and :class:`_Truncated` when fewer
    bytes arrive than announced; the bytes received so far stay in ``part`` either way.
    """
    offset = part.stat().st_size if part.is_file() else 0
    if offset and source.size is not None and offset >= source.size:
        return None  # nothing left to ask for; verification of the .part decides
    headers = {"User-Agent": f"tumbench/{__version__}", "Accept-Encoding": "identity"}
    if offset:
        headers["Range"] = f"bytes={offset}-"
    request = urllib.request.Request(source.url, headers=headers)
    with urllib.request.urlopen(request, timeout=timeout) as response:
        if offset and not (response.status == 206 and _range_start(response) == offset):
            offset = 0  # the server sent the whole file (200) or an unexpected range: start over
        length = response.headers.get("Content-Length")
        length = int(length) if length is not None and length.isdigit() else None
        total = offset + length if length is not None else source.size
        sums = _StreamingSums(source, total)
        if offset:
            sums.update_from_file(part, offset)
        received = 0
        with open(part, "ab" if offset else "wb") as out, _progress_bar(source.name, total, offset, progress) as bar:
            while chunk := response.read(CHUNK_SIZE):
                out.write(chunk)
                sums.update(chunk)
                received += len(chunk)
                bar.update(len(chunk))
    if length is not None and received < length:
        raise _Truncated(f"got {received} of {length} bytes (from byte {offset}); {part} kept for resume")
    return sums.sums()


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
