"""pipeline.fetch against a real HTTP server on 127.0.0.1 that misbehaves on request, and real mirror data."""

from __future__ import annotations

import hashlib
import os
import random
import shutil
import socket
import subprocess
import threading

import pytest
from _http_server import PayloadServer

from pipeline import fetch as fetch_module
from pipeline.fetch import DOWNLOAD_MARKER, FetchError, FileUnavailable, fetch, git_blob_id, sha256_file, verify
from pipeline.manifest import SourceFile, load_manifest

PAYLOAD = random.Random(20120).randbytes(300_000)
SHA256 = hashlib.sha256(PAYLOAD).hexdigest()
GIT_BLOB = hashlib.sha1(b"blob %d\0" % len(PAYLOAD) + PAYLOAD).hexdigest()
# Small timeouts and no backoff keep the whole file to a few seconds.
FAST = dict(timeout=0.5, retries=3, backoff=0.0, progress=False)


@pytest.fixture(scope="module")
def module_server():
    with PayloadServer({"data.bin": PAYLOAD}) as srv:
        yield srv


@pytest.fixture
def server(module_server):
    module_server.reset()
    return module_server


def source(server, behaviour, *, name="data.bin", sha256=SHA256, git_blob=None, size=len(PAYLOAD)):
    return SourceFile(name=name, url=server.url(behaviour, "data.bin"), sha256=sha256, git_blob=git_blob, size=size)


def leftovers(cache_dir):
    """Files in the cache other than lock files (kept on purpose: deleting them races) and the
    download-folder marker."""
    return sorted(p.name for p in cache_dir.rglob("*")
                  if p.is_file() and not p.name.endswith(".lock") and p.name != DOWNLOAD_MARKER)


# --- network ------------------------------------------------------------------------------------


def test_good_download_lands_verified_in_cache_with_nested_name(server, tmp_path):
    src = source(server, "good", name="sub/dir/data.bin", git_blob=GIT_BLOB)
    path = fetch(src, cache_dir=tmp_path, **FAST)
    assert path == tmp_path / "sub/dir/data.bin"
    assert path.read_bytes() == PAYLOAD
    assert not path.with_name("data.bin.part").exists()
    assert [r.status for r in server.requests] == [200]


def test_corrupted_download_raises_and_leaves_nothing_in_cache(server, tmp_path):
    src = source(server, "corrupt")
    with pytest.raises(FetchError) as err:
        fetch(src, cache_dir=tmp_path, **FAST)
    msg = str(err.value)
    assert "sha256 mismatch" in msg and SHA256 in msg and src.url in msg and "TUMBENCH_DATA_MIRROR" in msg
    assert leftovers(tmp_path) == []
    # A mismatch is retried once (the bytes may have been damaged in transit), not `retries` times.
    assert len(server.requests) == 2


def test_truncated_transfer_is_resumed_with_range(server, tmp_path):
    path = fetch(source(server, "truncate-once"), cache_dir=tmp_path, **FAST)
    assert path.read_bytes() == PAYLOAD
    first, second = server.requests
    assert first.range is None and first.bytes_sent == len(PAYLOAD) // 2
    assert second.range == f"bytes={len(PAYLOAD) // 2}-" and second.status == 206
    assert second.bytes_sent == len(PAYLOAD) - len(PAYLOAD) // 2


def test_always_truncated_gives_up_keeping_part_for_a_later_resume(server, tmp_path):
    with pytest.raises(FetchError, match="truncated transfer") as err:
        fetch(source(server, "truncate"), cache_dir=tmp_path, **FAST)
    assert "4 attempts" in str(err.value)
    assert len(server.requests) == 4  # 1 + retries
    part = tmp_path / "data.bin.part"
    # Every attempt resumed where the previous stopped, so the kept .part is a true prefix.
    assert 0 < part.stat().st_size < len(PAYLOAD)
    assert PAYLOAD.startswith(part.read_bytes())
    assert not (tmp_path / "data.bin").exists()


def test_connection_reset_midway_then_good(server, tmp_path):
    path = fetch(source(server, "drop-once"), cache_dir=tmp_path, **FAST)
    assert path.read_bytes() == PAYLOAD
    assert len(server.requests) == 2


def test_read_timeout_is_retried(server, tmp_path):
    path = fetch(source(server, "stall-once"), cache_dir=tmp_path, **{**FAST, "timeout": 0.3})
    assert path.read_bytes() == PAYLOAD
    assert len(server.requests) == 2


def test_404_fails_at_once_naming_url_and_status(server, tmp_path):
    src = source(server, "404")
    with pytest.raises(FetchError) as err:
        fetch(src, cache_dir=tmp_path, **FAST)
    msg = str(err.value)
    assert "HTTP 404" in msg and src.url in msg and "data.bin" in msg
    assert "set dataset.mirror=<dir> or TUMBENCH_DATA_MIRROR to a directory holding data.bin" in msg
    assert len(server.requests) == 1
    assert leftovers(tmp_path) == []


def test_server_error_is_retried_with_exponential_backoff(server, tmp_path, monkeypatch):
    waits = []
    monkeypatch.setattr(fetch_module.time, "sleep", waits.append)
    with pytest.raises(FetchError, match="HTTP 500"):
        fetch(source(server, "500"), cache_dir=tmp_path, **{**FAST, "backoff": 0.25})
    assert len(server.requests) == 4
    assert waits == [0.25, 0.5, 1.0]


def test_server_error_once_then_good(server, tmp_path):
    assert fetch(source(server, "500-once"), cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    assert [r.status for r in server.requests] == [500, 200]


def test_connection_refused_names_file_url_and_mirror_hint(tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    src = SourceFile(name="x.bin", url=f"http://127.0.0.1:{port}/x.bin", sha256=SHA256)
    with pytest.raises(FetchError) as err:
        fetch(src, cache_dir=tmp_path, **{**FAST, "retries": 1})
    msg = str(err.value)
    assert "x.bin" in msg and src.url in msg and "refused" in msg.lower() and "TUMBENCH_DATA_MIRROR" in msg


# --- resume of a .part left by an earlier run ---------------------------------------------------------


def write_part(cache_dir, data):
    (cache_dir / "data.bin.part").write_bytes(data)


def test_resume_of_earlier_part_transfers_only_the_rest(server, tmp_path):
    half = len(PAYLOAD) // 2
    write_part(tmp_path, PAYLOAD[:half])
    path = fetch(source(server, "good"), cache_dir=tmp_path, **FAST)
    assert path.read_bytes() == PAYLOAD
    (seen,) = server.requests
    assert seen.range == f"bytes={half}-" and seen.status == 206 and seen.bytes_sent == len(PAYLOAD) - half


def test_server_ignoring_range_restarts_from_zero(server, tmp_path):
    write_part(tmp_path, PAYLOAD[:1000])
    path = fetch(source(server, "norange"), cache_dir=tmp_path, **FAST)
    assert path.read_bytes() == PAYLOAD
    (seen,) = server.requests
    assert seen.range == "bytes=1000-" and seen.status == 200 and seen.bytes_sent == len(PAYLOAD)


def test_complete_part_with_unknown_size_gets_416_and_is_kept(server, tmp_path):
    write_part(tmp_path, PAYLOAD)
    src = source(server, "good", sha256=None, git_blob=GIT_BLOB, size=None)
    assert fetch(src, cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    assert [r.status for r in server.requests] == [416]


def test_complete_part_with_known_size_needs_no_request(server, tmp_path):
    write_part(tmp_path, PAYLOAD)
    assert fetch(source(server, "good"), cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    assert server.requests == []


def test_overlong_garbage_part_is_discarded_and_downloaded_afresh(server, tmp_path):
    write_part(tmp_path, b"x" * (len(PAYLOAD) + 10))
    src = source(server, "good", sha256=None, git_blob=GIT_BLOB, size=None)
    assert fetch(src, cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    assert [r.status for r in server.requests] == [416, 200]


# --- cache ------------------------------------------------------------------------------------------


@pytest.fixture
def hashed(monkeypatch):
    """The files hashed from now on (fetch's one hashing function, counted)."""
    calls = []
    real_hash = fetch_module._hash_file
    monkeypatch.setattr(fetch_module, "_hash_file", lambda path, **kw: calls.append(path) or real_hash(path, **kw))
    return calls


def test_cached_file_is_reused_without_a_request_and_hashed_at_every_use(server, tmp_path, hashed):
    src = source(server, "good", git_blob=GIT_BLOB)
    first = fetch(src, cache_dir=tmp_path, **FAST)
    assert not list(tmp_path.glob("*.verified"))  # no record vouches for a file: it is hashed
    hashed.clear()
    assert fetch(src, cache_dir=tmp_path, **FAST) == first
    assert len(server.requests) == 1
    assert hashed == [first]


def test_cached_file_changed_after_verification_is_rehashed_and_refetched(server, tmp_path):
    src = source(server, "good")
    path = fetch(src, cache_dir=tmp_path, **FAST)
    damaged = bytearray(PAYLOAD)
    damaged[123] ^= 1
    path.write_bytes(bytes(damaged))  # same size, new mtime: the sidecar no longer applies
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert fetch(src, cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    assert len(server.requests) == 2


def test_corrupt_cached_file_without_sidecar_is_refetched(server, tmp_path):
    (tmp_path / "data.bin").write_bytes(b"not the payload")
    assert fetch(source(server, "good"), cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    assert len(server.requests) == 1


def test_cached_file_with_garbage_sidecar_is_rehashed_not_refetched(server, tmp_path):
    (tmp_path / "data.bin").write_bytes(PAYLOAD)
    (tmp_path / "data.bin.verified").write_text("{not json")
    assert fetch(source(server, "good"), cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    assert server.requests == []


def test_sidecar_for_other_checksum_does_not_vouch(server, tmp_path):
    fetch(source(server, "good"), cache_dir=tmp_path, **FAST)  # record holds this payload's sums
    other = SourceFile(name="data.bin", url=server.url("good", "data.bin"), sha256="0" * 64)
    with pytest.raises(FetchError, match="sha256 mismatch"):
        fetch(other, cache_dir=tmp_path, **FAST)
    assert leftovers(tmp_path) == []


def test_concurrent_fetches_of_one_file_download_it_once(server, tmp_path):
    src = source(server, "slow")
    results, errors = [], []

    def worker():
        try:
            results.append(fetch(src, cache_dir=tmp_path, **FAST))
        except Exception as exc:  # surfaced by the assert below
            errors.append(exc)

    threads = [threading.Thread(target=worker) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert errors == [] and len(results) == 3
    assert len(server.requests) == 1
    assert results[0].read_bytes() == PAYLOAD


# --- mirror -----------------------------------------------------------------------------------------


def make_mirror(root, relpath, data):
    path = root / relpath
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def test_mirror_hit_in_subdir_is_used_in_place_without_network(server, tmp_path):
    mirrored = make_mirror(tmp_path / "mirror", "ds/data.bin", PAYLOAD)
    make_mirror(tmp_path / "mirror", "data.bin", b"the subdir copy wins")
    cache = tmp_path / "cache"
    path = fetch(source(server, "good"), cache_dir=cache, mirror=tmp_path / "mirror", mirror_subdir="ds", **FAST)
    assert path == mirrored
    assert server.requests == []
    assert not (cache / "data.bin").exists()  # verified in place, not copied


def test_mirror_hit_at_root_when_subdir_lacks_it(server, tmp_path):
    mirrored = make_mirror(tmp_path / "mirror", "data.bin", PAYLOAD)
    path = fetch(source(server, "good"), cache_dir=tmp_path / "c", mirror=tmp_path / "mirror", mirror_subdir="ds", **FAST)
    assert path == mirrored and server.requests == []


def test_corrupt_mirror_file_raises_with_expected_and_actual(server, tmp_path):
    bad = PAYLOAD[:-1] + b"\0"
    mirrored = make_mirror(tmp_path / "mirror", "data.bin", bad)
    with pytest.raises(FetchError) as err:
        fetch(source(server, "good"), cache_dir=tmp_path / "c", mirror=tmp_path / "mirror", **FAST)
    assert not isinstance(err.value, FileUnavailable)
    msg = str(err.value)
    assert str(mirrored) in msg and SHA256 in msg and hashlib.sha256(bad).hexdigest() in msg
    assert server.requests == []
    assert mirrored.read_bytes() == bad  # a mirror is never modified


def test_a_mirror_file_is_hashed_at_every_use_and_nothing_is_written_to_the_cache(server, tmp_path, hashed):
    mirrored = make_mirror(tmp_path / "mirror", "data.bin", PAYLOAD)
    kwargs = dict(cache_dir=tmp_path / "c", mirror=tmp_path / "mirror", **FAST)
    fetch(source(server, "good"), **kwargs)
    fetch(source(server, "good"), **kwargs)
    assert hashed == [mirrored, mirrored] and not (tmp_path / "c").exists()
    mirrored.write_bytes(b"y" * len(PAYLOAD))
    st = mirrored.stat()
    os.utime(mirrored, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    with pytest.raises(FetchError, match="mirror file failed verification"):
        fetch(source(server, "good"), **kwargs)
    assert server.requests == []


def test_mirror_miss_raises_file_unavailable_without_network(server, tmp_path):
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    src = source(server, "good")
    with pytest.raises(FileUnavailable) as err:
        fetch(src, cache_dir=tmp_path / "c", mirror=mirror, mirror_subdir="ds", **FAST)
    msg = str(err.value)
    assert str(mirror / "ds" / "data.bin") in msg and str(mirror / "data.bin") in msg
    assert src.url in msg and "unset the mirror" in msg
    assert server.requests == []


def test_missing_mirror_directory_is_reported(server, tmp_path):
    with pytest.raises(FileUnavailable, match="does not exist"):
        fetch(source(server, "good"), cache_dir=tmp_path / "c", mirror=tmp_path / "nope", **FAST)
    assert server.requests == []


# --- verification -----------------------------------------------------------------------------------


def test_git_blob_only_verification(server, tmp_path):
    good = source(server, "good", sha256=None, git_blob=GIT_BLOB, size=None)
    assert fetch(good, cache_dir=tmp_path, **FAST).read_bytes() == PAYLOAD
    wrong = source(server, "good", name="other.bin", sha256=None, git_blob="f" * 40, size=None)
    with pytest.raises(FetchError, match=f"git blob id mismatch.*expected {'f' * 40}, got {GIT_BLOB}"):
        fetch(wrong, cache_dir=tmp_path, **FAST)
    assert not (tmp_path / "other.bin").exists() and not (tmp_path / "other.bin.part").exists()


def test_size_mismatch_is_reported_before_hashing(tmp_path):
    path = tmp_path / "f.bin"
    path.write_bytes(PAYLOAD)
    with pytest.raises(FetchError, match=f"expected {len(PAYLOAD) + 1} bytes, got {len(PAYLOAD)}"):
        verify(path, SourceFile(name="f.bin", url="http://127.0.0.1/", sha256=SHA256, size=len(PAYLOAD) + 1))
    with pytest.raises(FetchError, match="no such file"):
        verify(tmp_path / "absent", SourceFile(name="absent", url="http://127.0.0.1/", sha256=SHA256))


@pytest.mark.skipif(shutil.which("git") is None, reason="git not installed")
def test_hash_helpers_agree_with_hashlib_and_git(tmp_path):
    path = tmp_path / "f.bin"
    path.write_bytes(PAYLOAD * 4)  # > 1 MiB: spans several read chunks
    assert sha256_file(path) == hashlib.sha256(PAYLOAD * 4).hexdigest()
    out = subprocess.run(["git", "hash-object", str(path)], capture_output=True, text=True, check=True)
    assert git_blob_id(path) == out.stdout.strip()


@pytest.mark.parametrize("bad_name", ["../escape.bin", "/abs/path.bin", "a/../../b"])
def test_names_escaping_the_cache_are_rejected(server, tmp_path, bad_name):
    with pytest.raises(FetchError, match="relative path"):
        fetch(source(server, "good", name=bad_name), cache_dir=tmp_path / "c", **FAST)
    assert server.requests == []


# --- real data --------------------------------------------------------------------------------------


@pytest.mark.realdata
def test_real_tum_kitchen_mirror_files_verify_against_manifest(data_mirror, tum_dir, tmp_path):
    manifest = load_manifest("tum_kitchen")
    checked = []
    for src in manifest.files.values():
        in_mirror = tum_dir / src.name
        if src.sha256 and in_mirror.is_file():
            path = fetch(src, cache_dir=tmp_path, mirror=data_mirror, mirror_subdir=manifest.mirror_subdir, progress=False)
            assert path == in_mirror
            assert sha256_file(path) == src.sha256
            if src.git_blob:
                assert git_blob_id(path) == src.git_blob
            checked.append(src.name)
    assert {"labels_train.csv", "labels_test.csv", "poses_0-0.bvh"} <= set(checked)
    assert sum(name.startswith("condensed/") for name in checked) >= 10
    # The big BVH files are listed but not in this mirror: asking for one must not download it.
    with pytest.raises(FileUnavailable, match="poses_train.bvh"):
        fetch(manifest.file("poses_train.bvh"), cache_dir=tmp_path, mirror=data_mirror,
              mirror_subdir=manifest.mirror_subdir, progress=False)
