"""Crafted manifests, damaged files, full or read-only caches, huge values, stale cache keys: each as
a user meets it (through the CLI where a run is involved)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import uuid
from pathlib import Path

import numpy as np
import pytest

from harness_utils import make_toy_project, only_run_folder, run_tumbench
from pipeline import PROJECT_ROOT
from pipeline.atomic import atomic_write_text
from pipeline.cache import StageCache
from pipeline.errors import DataFormatError
from pipeline.manifest import load_manifest

MANIFEST = PROJECT_ROOT / "datasets" / "tum_kitchen.yaml"


@pytest.fixture()
def project(tmp_path):
    make_toy_project(tmp_path / "project")
    return tmp_path / "project"


def _records(project: Path) -> list[dict]:
    path = only_run_folder(project) / "records.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


# --- item: names from manifests become paths only when safe ----------------------------------------------


@pytest.mark.slow
def test_episode_name_escaping_the_report_folder_is_refused_before_any_work(project, data_mirror):
    escape = f"/tmp/tumbench-escaped-{uuid.uuid4().hex[:8]}"
    crafted = project / "crafted.yaml"
    crafted.write_text(MANIFEST.read_text().replace("- name: '0-2'", f"- name: '{'../' * 12}{escape[1:]}'"))
    out = run_tumbench(project, ["segmenter=toy", f"dataset.manifest={crafted}",
                                 "dataset.episodes=[0-0]"], mirror=data_mirror, check=False)
    assert out.returncode != 0
    said = out.stdout + out.stderr
    index = [line.strip() for line in MANIFEST.read_text().splitlines() if line.startswith("  - name: '")].index(
        "- name: '0-2'")
    assert str(crafted) in said and f"episodes[{index}].name" in said and "not a safe name" in said
    assert not Path(escape).exists()
    assert not (project / "reports").exists()  # failed before any work


@pytest.mark.parametrize("edit, entry", [
    (("name: tum_kitchen", "name: ../../outside"), "top-level 'name'"),
    (("mirror_subdir: tum-kitchen", "mirror_subdir: ../.."), "top-level 'mirror_subdir'"),
    (("- name: labels_test.csv", "- name: ../labels_test.csv"), "files[1].name"),
    (("- name: labels_test.csv", "- name: /etc/labels_test.csv"), "files[1].name"),
    (("- name: '0-1'", "- name: '.hidden'"), "episodes[1].name"),
    (("- name: '0-1'", "- name: 'a b'"), "episodes[1].name"),
])
def test_unsafe_names_in_a_manifest_are_errors_naming_file_and_entry(tmp_path, edit, entry):
    crafted = tmp_path / "crafted.yaml"
    text = MANIFEST.read_text()
    assert edit[0] in text
    crafted.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(DataFormatError) as err:
        load_manifest(crafted)
    assert str(crafted) in str(err.value) and entry in str(err.value) and "rename it in the manifest" in str(err.value)


def test_episode_clean_up_removes_only_what_tumbench_wrote(tmp_path):
    from pipeline.stages.report import WRITTEN_LIST, _episode_files
    from pipeline.stages.runner import EpisodeOutcome

    folder = tmp_path / "episodes" / "tum_kitchen_0-0"
    folder.mkdir(parents=True)
    (folder / "mine.txt").write_text("a user's notes")
    (folder / "segments.csv").write_text("from an earlier run")
    (folder / WRITTEN_LIST).write_text("segments.csv\n../../escape.txt\n")
    (tmp_path / "escape.txt").write_text("outside the folder")
    _episode_files(EpisodeOutcome({"dataset": "tum_kitchen", "episode": "0-0"}), folder, dpi=50)
    assert (folder / "mine.txt").read_text() == "a user's notes"
    assert not (folder / "segments.csv").exists()  # listed as written by tumbench: removed
    assert (tmp_path / "escape.txt").exists()  # a listed name that is not a plain file name: kept


# --- item: a damaged motion file is a data error ------------------------------------------------------------


def _mirror_with(tmp_path: Path, tum_dir: Path, damaged: dict[str, bytes]) -> Path:
    """A mirror holding the real TUM files (links), with some replaced by the given bytes."""
    mirror = tmp_path / "mirror"
    (mirror / "tum-kitchen").mkdir(parents=True)
    for item in tum_dir.iterdir():
        if item.name not in damaged:
            (mirror / "tum-kitchen" / item.name).symlink_to(item)
    for name, data in damaged.items():
        (mirror / "tum-kitchen" / name).write_bytes(data)
    return mirror


@pytest.mark.slow
def test_motion_file_cut_in_half_is_a_data_error_not_labels_only(project, tum_dir, tmp_path):
    bvh = (tum_dir / "poses_0-0.bvh").read_bytes()
    mirror = _mirror_with(tmp_path, tum_dir, {"poses_0-0.bvh": bvh[: len(bvh) // 2]})
    out = run_tumbench(project, ["segmenter=toy", "dataset.episodes=[0-0]"], mirror=mirror,
                       check=False)
    rec = _records(project)[0]
    assert rec["status"] == "data_error", rec
    assert "size mismatch" in rec["error"] and "poses_0-0.bvh" in rec["error"]
    console = out.stdout + out.stderr
    assert "ERROR" in console and "size mismatch" in console


# --- item: a failed write to the stage cache keeps the result --------------------------------------------


@pytest.fixture
def tiny_tmpfs():
    """Mount a 64 KiB tmpfs at a path (needs mount rights: root in a container); skip otherwise."""
    mounted = []

    def mount(path: Path, *options: str) -> Path:
        path.mkdir(parents=True, exist_ok=True)
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join(["size=64k", *options]), "tmpfs", str(path)],
                              capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.decode().strip()}")
        mounted.append(path)
        return path

    yield mount
    for path in mounted:
        subprocess.run(["umount", "-l", str(path)], check=False)


@pytest.mark.slow
@pytest.mark.parametrize("trouble", ["disk full", "read-only"])
def test_stage_cache_write_failure_keeps_the_fit_and_names_the_path(project, data_mirror, tiny_tmpfs, trouble):
    cache = project / ".cache"  # where run_tumbench points cache_dir
    if trouble == "disk full":
        tiny_tmpfs(cache)
        (cache / "segment").mkdir()
        with open(cache / "filler", "wb") as fh:  # fill it up
            try:
                fh.write(b"\0" * 200_000)
            except OSError:
                pass
    else:
        tiny_tmpfs(cache, "ro")
    out = run_tumbench(project, ["segmenter=toy", "dataset.episodes=[0-0]"], mirror=data_mirror)
    rec = _records(project)[0]
    assert rec["status"] == "success" and rec["n_segments"] > 1, rec
    console = out.stdout + out.stderr
    assert "could not write the stage cache entry" in console and str(cache / "segment") in console
    assert ("No space left on device" if trouble == "disk full" else "Read-only file system") in console


def test_stage_cache_put_failure_is_a_warning_not_an_exception(tmp_path, monkeypatch, caplog):
    import errno

    import pipeline.cache as cache_module

    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(cache_module, "atomic_write_bytes", full)
    cache = StageCache(tmp_path, "segment")
    assert cache.put("k", {"x": 1}) is False
    assert str(tmp_path / "segment" / "k.npz") in caplog.text and "No space left" in caplog.text


def test_cache_and_report_files_get_the_umask_mode(tmp_path):
    old = os.umask(0o027)
    try:
        StageCache(tmp_path, "segment").put("k", {"x": 1})
        atomic_write_text(tmp_path / "index.md", "# report\n")
    finally:
        os.umask(old)
    assert (tmp_path / "segment" / "k.npz").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "index.md").stat().st_mode & 0o777 == 0o640


# --- item: the stage cache key covers every module a segmenter can run ----------------------------------


def test_editing_a_function_level_dependency_changes_the_cache_key(tmp_path, monkeypatch):
    """The uniform segmenter does not import pipeline.gmm.em at all; a segmenter that imported it
    inside _fit would run it. Editing em.py must change the key (and so must segment.py, which
    builds the cached record)."""
    import pipeline.stages.segment as segment

    copy = tmp_path / "src"
    for package in ("pipeline", "evaluation"):
        shutil.copytree(PROJECT_ROOT / package, copy / package, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(segment, "CODE_PACKAGES", (copy / "pipeline", copy / "evaluation"))
    target = "pipeline.segmenters.uniform.UniformSegmenter"
    before = segment.segmenter_code_version(target)
    assert segment.segmenter_code_version(target) == before  # deterministic
    em = copy / "pipeline" / "gmm" / "em.py"
    em.write_text(em.read_text() + "\n\ndef _helper_used_only_inside_a_function():\n    return 1\n")
    after_em = segment.segmenter_code_version(target)
    assert after_em != before
    seg = copy / "pipeline" / "stages" / "segment.py"
    text = seg.read_text()
    assert "def run_segment_stage(" in text
    seg.write_text(text.replace("def run_segment_stage(", "def  run_segment_stage(", 1))
    assert segment.segmenter_code_version(target) != after_em


def test_cache_key_changes_with_a_dependency_version(monkeypatch):
    import pipeline.stages.segment as segment

    target = "pipeline.segmenters.uniform.UniformSegmenter"
    before = segment.segmenter_code_version(target)
    real = segment.importlib.metadata.version
    monkeypatch.setattr(segment.importlib.metadata, "version",
                        lambda dist: "0.0.0-other" if dist == "scikit-learn" else real(dist))
    assert segment.segmenter_code_version(target) != before


# --- item: non-finite and overflowing values ----------------------------------------------------------------


@pytest.mark.parametrize("value, what", [("1e308", "is too large"), ("-1e200", "is too large"),
                                         ("1e400", "overflows a 64-bit float")])
def test_huge_value_in_a_bvh_motion_is_named_by_file_line_and_column(tum_dir, tmp_path, value, what):
    from pipeline.parsers.bvh import read_bvh

    lines = (tum_dir / "poses_0-0.bvh").read_text().splitlines(keepends=True)
    motion_line = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    row = motion_line + 10
    fields = lines[row].split()
    fields[7] = value
    lines[row] = " ".join(fields) + "\n"
    path = tmp_path / "poses.bvh"
    path.write_text("".join(lines))
    with pytest.raises(DataFormatError) as err:
        read_bvh(path)
    assert err.value.line == row + 1 and err.value.column == 8
    assert str(path) in str(err.value) and what in str(err.value) and repr(value) in str(err.value)


def test_huge_value_in_a_numeric_table_is_refused():
    from pipeline.parsers.text import parse_float_table

    with pytest.raises(DataFormatError, match=r"t.csv, line 3, column 'b'.*'1e308' is too large"):
        parse_float_table("t.csv", ["1,2", "3,1e308"], first_line=2, n_fields=2, delimiter=",",
                          column_names=["a", "b"])
    table = parse_float_table("t.csv", ["1,2", "3,1e149"], first_line=2, n_fields=2, delimiter=",")
    assert np.isfinite((table ** 2).sum())  # the bound keeps sums of squares finite



@pytest.mark.parametrize("case", ["huge", "fifo", "not utf-8"])
def test_a_manifest_is_read_as_a_bounded_regular_file(tmp_path, case):
    """A 600 MB manifest took 1.4 GB of memory to be refused; a FIFO named *.yaml blocked."""
    import os

    from pipeline.errors import DataFormatError
    from pipeline.manifest import MAX_MANIFEST_BYTES, load_manifest

    path = tmp_path / "m.yaml"
    if case == "huge":
        with open(path, "wb") as fh:
            fh.truncate(MAX_MANIFEST_BYTES + 1)  # sparse: no disk used
    elif case == "fifo":
        os.mkfifo(path)
    else:
        path.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises((DataFormatError, FileNotFoundError), match="is not a manifest tumbench reads|no dataset manifest"):
        load_manifest(path)  # a FIFO is no manifest file: never opened
