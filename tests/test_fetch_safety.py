"""What the fetcher refuses: other schemes, other hosts, links in the cache, endless downloads,
retrying a full disk; and that every file is hashed as it is fetched (no record vouches for one). Against a real HTTP server
on 127.0.0.1 (tests/_http_server.py)."""

from __future__ import annotations

import hashlib
import os
import random
import subprocess
import time
import uuid

import pytest
from _http_server import PayloadServer

from pipeline.fetch import DOWNLOAD_MARKER, FetchError, fetch, fetch_verified
from pipeline.manifest import SourceFile

PAYLOAD = random.Random(20121).randbytes(200_000)
SHA256 = hashlib.sha256(PAYLOAD).hexdigest()
GIT_BLOB = hashlib.sha1(b"blob %d\0" % len(PAYLOAD) + PAYLOAD).hexdigest()
FAST = dict(timeout=0.5, retries=3, backoff=0.0, progress=False)


@pytest.fixture(scope="module")
def module_server():
    with PayloadServer({"data.bin": PAYLOAD}) as srv:
        yield srv


@pytest.fixture
def server(module_server):
    module_server.reset()
    return module_server


def source(server, behaviour, **kw):
    fields = dict(name="data.bin", url=server.url(behaviour, "data.bin"), sha256=SHA256, size=len(PAYLOAD))
    return SourceFile(**{**fields, **kw})


# --- schemes and hosts -------------------------------------------------------------------------------


@pytest.mark.parametrize("url", ["file:///etc/hostname", "ftp://example.org/data.bin",
                                 "http://example.org/data.bin", "data:,hello"])
def test_only_https_and_loopback_http_are_fetched(tmp_path, url):
    src = SourceFile(name="data.bin", url=url, sha256=SHA256)
    with pytest.raises(FetchError, match="only https URLs are fetched"):
        fetch(src, cache_dir=tmp_path, **FAST)
    assert list(tmp_path.iterdir()) == []  # refused before anything was created


def test_redirect_to_another_host_is_refused_unless_listed(server, tmp_path):
    with pytest.raises(FetchError, match="refusing the redirect .* to another host.*redirect_hosts"):
        fetch(source(server, "to-host"), cache_dir=tmp_path / "a", **FAST)
    assert [r.path for r in server.requests] == ["/to-host/data.bin"]  # refused, not retried
    allowed = source(server, "to-host", redirect_hosts=("localhost",))
    assert fetch(allowed, cache_dir=tmp_path / "b", **FAST).read_bytes() == PAYLOAD


def test_redirect_to_the_same_host_is_followed(server, tmp_path):
    assert fetch(source(server, "to-same"), cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD


def test_redirect_to_a_file_url_is_refused(server, tmp_path):
    with pytest.raises(FetchError, match="only https URLs are fetched"):
        fetch(source(server, "to-file"), cache_dir=tmp_path, **FAST)
    assert not (tmp_path / "data.bin").exists()


# --- symbolic links in the cache ------------------------------------------------------------------------


@pytest.mark.parametrize("link", ["symbolic", "hard"])
def test_part_link_pointing_outside_is_replaced_never_appended_to(server, tmp_path, link):
    """A .part that is a link (a hard one too: its bytes are another file's, which a resume
    would append to and a fresh start truncate) is removed, never written through."""
    outside = tmp_path / "outside.txt"
    outside.write_bytes(b"precious")
    cache = tmp_path / "cache"
    cache.mkdir()
    if link == "symbolic":
        (cache / "data.bin.part").symlink_to(outside)
    else:
        os.link(outside, cache / "data.bin.part")
    assert fetch(source(server, "good"), cache_dir=cache, **FAST).read_bytes() == PAYLOAD
    assert outside.read_bytes() == b"precious"
    assert not (cache / "data.bin").is_symlink()
    assert server.requests[0].range is None  # started afresh, not resumed from the link's size


def test_cached_file_that_is_a_symlink_is_replaced_not_trusted(server, tmp_path):
    outside = tmp_path / "outside.bin"
    outside.write_bytes(PAYLOAD)  # even a link to the right bytes: the cache owns its files
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "data.bin").symlink_to(outside)
    path = fetch(source(server, "good"), cache_dir=cache, **FAST)
    assert not path.is_symlink() and path.read_bytes() == PAYLOAD
    assert outside.read_bytes() == PAYLOAD and len(server.requests) == 1


def test_symlinked_folder_inside_the_cache_is_refused(server, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "sub").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(FetchError, match=r"sub is a symbolic link inside the download cache"):
        fetch(source(server, "good", name="sub/data.bin"), cache_dir=cache, **FAST)
    assert list(elsewhere.iterdir()) == [] and server.requests == []


def test_a_mirror_fetch_writes_nothing_into_the_cache_nor_through_a_link_there(server, tmp_path):
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    (mirror / "data.bin").write_bytes(PAYLOAD)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / ".mirror-verified").symlink_to(elsewhere, target_is_directory=True)
    assert fetch(source(server, "good"), cache_dir=cache, mirror=mirror, **FAST) == mirror / "data.bin"
    assert list(elsewhere.iterdir()) == [] and [p.name for p in cache.iterdir()] == [".mirror-verified"]


# --- deadline and streaming ----------------------------------------------------------------------------


def test_slow_drip_server_is_cut_off_by_the_overall_deadline(server, tmp_path):
    # 200 kB at 100 bytes per 50 ms would take 100 s; each piece comes well within the socket
    # timeout, so only an overall deadline stops it.
    t0 = time.monotonic()
    with pytest.raises(FetchError, match=r"did not finish within its deadline") as err:
        fetch(source(server, "drip"), cache_dir=tmp_path, deadline=1.5, **FAST)
    elapsed = time.monotonic() - t0
    assert elapsed < 1.5 + FAST["timeout"] + 1.0, elapsed
    part = tmp_path / "data.bin.part"
    # The bytes went to disk as they came (kept for a resume), and the message says where.
    assert 0 < part.stat().st_size < len(PAYLOAD) and str(part) in str(err.value)
    assert not (tmp_path / "data.bin").exists()


# --- disk full -------------------------------------------------------------------------------------------


@pytest.fixture
def tiny_disk(tmp_path):
    """A 64 KiB tmpfs (needs mount rights: root in a container); skipped where it cannot be made."""
    mnt = tmp_path / f"tiny-{uuid.uuid4().hex[:6]}"
    mnt.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_full_download_cache_is_not_retried_as_a_network_error(server, tiny_disk):
    with pytest.raises(FetchError, match=r"No space left on device.*disk is full.*not retried") as err:
        fetch(source(server, "good"), cache_dir=tiny_disk, **FAST)
    assert str(tiny_disk / "data.bin.part") in str(err.value)
    assert len(server.requests) == 1


# --- verification records -------------------------------------------------------------------------------


def test_mirror_file_edited_with_size_and_mtime_kept_is_not_vouched_for_by_its_record(server, tmp_path):
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    mirrored = mirror / "data.bin"
    mirrored.write_bytes(PAYLOAD)
    kwargs = dict(cache_dir=tmp_path / "cache", mirror=mirror, **FAST)
    fetch(source(server, "good"), **kwargs)  # verified; the record is written
    st = mirrored.stat()
    damaged = bytearray(PAYLOAD)
    damaged[1000] ^= 0xFF
    mirrored.write_bytes(bytes(damaged))
    os.utime(mirrored, ns=(st.st_atime_ns, st.st_mtime_ns))  # size and mtime as before the edit
    assert mirrored.stat().st_size == st.st_size and mirrored.stat().st_mtime_ns == st.st_mtime_ns
    with pytest.raises(FetchError, match="sha256 mismatch"):
        fetch(source(server, "good"), **kwargs)


@pytest.mark.parametrize("where", ["mirror", "download cache"])
def test_an_edited_file_is_refused_whatever_a_record_beside_it_says(server, tmp_path, where):
    """Anyone who can write the cache (a shared download_dir) could rewrite a verification record
    (plain JSON: path, dev, ino, size, mtime_ns, ctime_ns) to vouch for an edited file, and the
    records' provenance then stated a sha256 nobody measured. Every file is hashed as it is read:
    an edit of one digit, size kept, is refused with the sha256 measured, whatever the cache holds."""
    import json

    mirror = tmp_path / "mirror"
    mirror.mkdir()
    (mirror / "data.bin").write_bytes(PAYLOAD)
    cache = tmp_path / "cache"
    kwargs = dict(cache_dir=cache, mirror=mirror if where == "mirror" else None, **FAST)
    path, sums = fetch_verified(source(server, "good"), **kwargs)
    assert sums["sha256"] == SHA256
    damaged = bytearray(PAYLOAD)
    damaged[1000] ^= 0x01
    path.write_bytes(bytes(damaged))
    st = path.stat()
    forged = {"path": str(path.resolve()), "sha256": SHA256, "git_blob": None, "size": st.st_size,
              "dev": st.st_dev, "ino": st.st_ino, "mtime_ns": st.st_mtime_ns, "ctime_ns": st.st_ctime_ns}
    record = cache / (".mirror-verified/data.bin.verified" if where == "mirror" else "data.bin.verified")
    record.parent.mkdir(parents=True, exist_ok=True)
    record.write_text(json.dumps(forged))
    requests = len(server.requests)
    if where == "mirror":
        with pytest.raises(FetchError, match=f"sha256 mismatch.*got {hashlib.sha256(damaged).hexdigest()}"):
            fetch_verified(source(server, "good"), **kwargs)
    else:  # the damaged copy is not the cache's: it is replaced by a fresh, verified download
        path, sums = fetch_verified(source(server, "good"), **kwargs)
        assert path.read_bytes() == PAYLOAD and sums["sha256"] == SHA256 and len(server.requests) == requests + 1


def test_measured_sha256_is_returned_for_a_git_blob_only_source(server, tmp_path):
    src = source(server, "good", sha256=None, git_blob=GIT_BLOB, size=None)
    path, sums = fetch_verified(src, cache_dir=tmp_path, **FAST)
    assert sums["sha256"] == SHA256 and sums["git_blob"] == GIT_BLOB
    _, again = fetch_verified(src, cache_dir=tmp_path, **FAST)  # the cached copy, hashed again: same answer
    assert again["sha256"] == SHA256 and len(server.requests) == 1


def test_created_files_get_the_umask_mode(server, tmp_path):
    old = os.umask(0o002)
    try:
        path = fetch(source(server, "good"), cache_dir=tmp_path, **FAST)
    finally:
        os.umask(old)
    for p in (path, tmp_path / DOWNLOAD_MARKER):
        assert p.stat().st_mode & 0o777 == 0o664, (p, oct(p.stat().st_mode))


# --- size bounds -------------------------------------------------------------------------------------


@pytest.fixture
def bytes_written(monkeypatch):
    """The largest number of bytes a download had written when it stopped (the streamed sums are
    updated once per chunk written)."""
    import pipeline.fetch as fetch_module

    seen = [0]

    class Counting(fetch_module._StreamingSums):
        def update(self, chunk):
            super().update(chunk)
            seen[0] = max(seen[0], self.size)

    monkeypatch.setattr(fetch_module, "_StreamingSums", Counting)
    return seen


@pytest.mark.parametrize("behaviour", ["flood", "flood-unannounced"])
@pytest.mark.parametrize("pinned", [True, False])
def test_a_download_stops_at_the_pinned_size_or_the_ceiling_and_is_not_retried(server, tmp_path, bytes_written,
                                                                               behaviour, pinned):
    """200 MiB sent for a file pinned at 434 bytes: refused as soon as the pin is passed (by the
    announced length at once, else by the bytes), never retried, nothing left behind. Without a
    pinned size, the ceiling (``max_bytes``) does the same."""
    from _http_server import FLOOD_BYTES

    limit = 434 if pinned else 300_000
    src = source(server, behaviour, size=434) if pinned else source(server, behaviour, size=None, sha256=None,
                                                                     git_blob=GIT_BLOB)
    with pytest.raises(FetchError) as err:
        fetch(src, cache_dir=tmp_path, **({} if pinned else {"max_bytes": limit}), **FAST)
    message = str(err.value)
    assert src.url in message and f"{limit} bytes" in message and "not retried" in message, message
    assert ("pinned" if pinned else "ceiling") in message, message
    assert ("announced" if behaviour == "flood" else f"more than {limit} bytes") in message, message
    assert len(server.requests) == 1  # a refusal for size is no passing fault
    assert bytes_written[0] <= limit
    # The transfer was stopped: what the server got out is what socket buffers hold (about 4 MB here).
    assert server.requests[0].bytes_sent < FLOOD_BYTES // 4
    # the partial file is gone (the lock and the download-folder marker stay)
    assert sorted(p.name for p in tmp_path.iterdir()) == [DOWNLOAD_MARKER, "data.bin.lock"]
