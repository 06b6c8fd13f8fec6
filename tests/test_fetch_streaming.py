"""Download of a file known only by its git blob id (no size, no sha256), as the big TUM Kitchen
motion files are: verified while streaming, resumable, never held in memory."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import textwrap

import pytest

import pipeline.fetch as fetch_module
from _http_server import PayloadServer
from pipeline.fetch import DOWNLOAD_MARKER, FetchError, fetch
from pipeline.manifest import SourceFile

BIG = 30 * 1024 * 1024  # the size of the published poses_train.bvh, about


def _payload(n: int) -> bytes:
    block = hashlib.sha256(b"seed").digest() * 64  # 2 KiB, not compressible to nothing
    return (block * (n // len(block) + 1))[:n]


def _blob(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


@pytest.fixture(scope="module")
def payload():
    return _payload(3 * 1024 * 1024 + 17)


@pytest.fixture(scope="module")
def server(payload):
    with PayloadServer({"motion.bvh": payload, "big.bvh": _payload(BIG)}) as srv:
        yield srv


@pytest.fixture()
def hashes_of_files(monkeypatch):
    """Count the times a finished file is hashed from disk."""
    calls = []
    original = fetch_module._hash_file

    def counting(path, **kw):
        calls.append(path)
        return original(path, **kw)

    monkeypatch.setattr(fetch_module, "_hash_file", counting)
    return calls


def _source(server, behaviour, payload, name="motion.bvh", git_blob=None):
    return SourceFile(name=name, url=server.url(behaviour, "motion.bvh"), git_blob=git_blob or _blob(payload))


def test_blob_only_download_is_verified_while_streaming(server, payload, tmp_path, hashes_of_files):
    path, sums = fetch_module.fetch_verified(_source(server, "good", payload), cache_dir=tmp_path, progress=False,
                                             backoff=0)
    assert path.read_bytes() == payload
    assert hashes_of_files == []  # the checksums came from the stream: the file was not read again
    assert sums["git_blob"] == _blob(payload) and sums["size"] == len(payload)


def test_resumed_blob_only_download_is_verified_including_the_bytes_already_there(server, payload, tmp_path,
                                                                                  hashes_of_files):
    server.reset()
    path = fetch(_source(server, "truncate-once", payload), cache_dir=tmp_path, progress=False, backoff=0)
    assert path.read_bytes() == payload and hashes_of_files == []
    ranges = [s.range for s in server.requests]
    assert ranges == [None, f"bytes={len(payload) // 2}-"]  # the second request only asked for the rest


def test_blob_only_download_with_wrong_bytes_leaves_nothing(server, payload, tmp_path):
    with pytest.raises(FetchError, match="git blob id mismatch"):
        fetch(_source(server, "corrupt", payload), cache_dir=tmp_path, progress=False, backoff=0, retries=1)
    assert {p.name for p in tmp_path.iterdir()} <= {"motion.bvh.lock", DOWNLOAD_MARKER}


def test_blob_id_of_another_file_is_rejected(server, payload, tmp_path):
    with pytest.raises(FetchError, match=f"expected {'0' * 40}"):
        fetch(_source(server, "good", payload, git_blob="0" * 40), cache_dir=tmp_path, progress=False,
              backoff=0, retries=0)


def test_30_mb_download_does_not_hold_the_file_in_memory(server, tmp_path):
    """Peak memory of a process that downloads 30 MB grows by far less than 30 MB."""
    script = textwrap.dedent(f"""
        import json, resource, sys
        from pathlib import Path
        from pipeline.fetch import fetch
        from pipeline.manifest import SourceFile
        src = SourceFile(name="big.bvh", url={server.url("good", "big.bvh")!r}, git_blob={_blob(_payload(BIG))!r})
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        path = fetch(src, cache_dir=Path({str(tmp_path)!r}), progress=False)
        after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        print(json.dumps({{"grew_kb": after - before, "size": path.stat().st_size}}))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ), check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["size"] == BIG
    assert result["grew_kb"] < 12 * 1024, result  # 1 MiB chunks, not 30 MiB
