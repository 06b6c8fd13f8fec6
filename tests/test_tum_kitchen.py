"""The TUM Kitchen data layer on the real files: manifest, labels, motion, provenance, data stage."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from evaluation.segments import reference_segments
from pipeline import PROJECT_ROOT
from pipeline.datasets import load_dataset
from pipeline.errors import DataFormatError
from pipeline.manifest import load_manifest

SOURCES_TABLE = re.compile(r"^\| (labels_(?:train|test)\.csv) \| (\d+-\d+) \| (\d+) \| (\d+)-(\d+) \|$", re.M)


@pytest.fixture(scope="module")
def tum(data_mirror, tmp_path_factory):
    return load_dataset("tum_kitchen", mirror=data_mirror, download_dir=tmp_path_factory.mktemp("cache"),
                        progress=False)


def test_manifest_matches_sources_md(tum_dir):
    """Every episode of SOURCES.md is in the manifest with its frame count and row range."""
    rows = SOURCES_TABLE.findall((tum_dir / "SOURCES.md").read_text())
    assert len(rows) == 19
    m = load_manifest("tum_kitchen")
    assert len(m.episodes) == 19
    for file, name, frames, first, last in rows:
        e = m.episode(name)
        assert e.frames == int(frames)
        # file lines are 1-based with the header on line 1; rows are 0-based data rows, half-open
        assert e.labels == {"file": file, "rows": [int(first) - 2, int(last) - 1]}
    for big in ("poses_train.bvh", "poses_test.bvh"):
        src = m.file(big)
        assert src.git_blob and src.url.startswith("https://raw.githubusercontent.com/smajida/ActionRecognition-1/685ec02")


def test_all_episodes_load_with_documented_frames(tum):
    m = load_manifest("tum_kitchen")
    for name in m.episodes:
        ep = tum.load(name)
        assert ep.n_frames == m.episode(name).frames
        assert list(ep.labels.columns) == ["lefthand", "righthand", "trunk"]
        assert ep.labels.index.equals(pd.RangeIndex(ep.n_frames))
        assert ep.fps == 25.0
        if name != "0-0":
            assert ep.motion is None and "poses_" in ep.motion_unavailable and "mirror" in ep.motion_unavailable


def test_episode_0_0_has_positions_in_poses_csv_order(tum):
    from pipeline.parsers.poses_csv import POSES_CSV_COLUMNS

    ep = tum.load("0-0")
    assert ep.motion.shape == (1241, 84)
    assert list(ep.motion.columns) == list(POSES_CSV_COLUMNS)
    assert np.isfinite(ep.X).all()
    # BEC (root) position at frame 0 is the first three values of the first BVH frame line.
    np.testing.assert_allclose(ep.motion.loc[0, ["BECX", "BECY", "BECZ"]], [1441.82, 2428.76, 840.791])
    prov = ep.provenance
    assert prov["files"]["poses_0-0.bvh"].startswith("sha256:7e0cfa3a")
    assert prov["files"]["labels_train.csv"].startswith("sha256:33fa0e4f")
    assert prov["rows"]["labels"]["rows"] == [0, 1241]
    assert prov["rules"] == []


def test_paper_frame_counts_recorded_for_0_11_and_0_12(tum):
    for name, labels, paper in (("0-11", 1810, 1811), ("0-12", 1135, 1136)):
        ep = tum.load(name)
        assert ep.n_frames == labels
        assert ep.provenance["paper_frames"] == paper
        assert any(f"the paper counts {paper} frames, the labels have {labels}" in r for r in ep.provenance["rules"])


def test_labels_blocks_agree_with_condensed_sequences(tum, tum_dir):
    """Collapsing each episode's hand labels gives its condensed file (how the blocks were named)."""
    m = load_manifest("tum_kitchen")
    for name, entry in m.episodes.items():
        ep = tum.load(name)
        for cond in entry.extra["condensed"]:
            stream = Path(cond).name.split("-")[0]
            seq = ep.labels[stream].to_numpy()
            collapsed = [seq[0]] + [b for a, b in zip(seq[:-1], seq[1:]) if a != b]
            expected = (tum_dir / cond).read_text().split()
            assert collapsed == expected, (name, stream)


def test_reference_segment_counts_of_paper_episodes(tum):
    counts = {n: (len(r.all), r.n_short) for n in ("0-0", "0-2", "0-11", "0-12")
              for r in [reference_segments(tum.load(n).labels, "union", 3)]}
    assert counts == {"0-0": (101, 14), "0-2": (56, 7), "0-11": (99, 11), "0-12": (56, 5)}


def _mirror_copy(tum_dir: Path, tmp_path: Path) -> Path:
    mirror = tmp_path / "mirror" / "tum-kitchen"
    shutil.copytree(tum_dir, mirror)
    return mirror


def test_manifest_row_range_must_be_one_episode_block(tum_dir, tmp_path):
    """A row range that does not end where `instance` restarts is a manifest error, not data."""
    m = yaml.safe_load((PROJECT_ROOT / "datasets" / "tum_kitchen.yaml").read_text())
    for e in m["episodes"]:
        if e["name"] == "0-0":
            e["labels"]["rows"] = [0, 1240]
            e["frames"] = 1240
    path = tmp_path / "tum_kitchen.yaml"
    path.write_text(yaml.safe_dump(m))
    ds = load_dataset(str(path), mirror=tum_dir, download_dir=tmp_path / "c", progress=False)
    with pytest.raises(DataFormatError, match="not one episode"):
        ds.load("0-0")


def test_length_rule_applies_within_limit(tum, monkeypatch):
    ep = tum.load("0-0")
    labels = ep.labels.iloc[:-1]
    prov = {"rules": []}
    lab2, mot2 = tum._apply_length_rule("0-0", labels, ep.motion, prov)
    assert len(lab2) == len(mot2) == 1240
    assert "motion had 1 trailing frame(s) more; trimmed to 1240" in prov["rules"][0]
    with pytest.raises(DataFormatError, match="max_length_mismatch=1"):
        tum._apply_length_rule("0-0", ep.labels.iloc[:-2], ep.motion, {"rules": []})


def test_corrupt_mirror_file_is_refused(tum_dir, tmp_path):
    mirror = _mirror_copy(tum_dir, tmp_path)
    target = mirror / "labels_test.csv"
    target.chmod(0o644)
    data = bytearray(target.read_bytes())
    data[100] ^= 1
    target.write_bytes(bytes(data))
    ds = load_dataset("tum_kitchen", mirror=mirror.parent, download_dir=tmp_path / "c", progress=False)
    with pytest.raises(Exception, match="labels_test.csv"):
        ds.load("0-2")


def test_unknown_episode_named_with_choices():
    with pytest.raises(KeyError, match="0-99.*0-0"):
        load_dataset("tum_kitchen", episodes=["0-99"], mirror="/nonexistent")


def test_data_stage_cli_lists_all_19_episodes(data_mirror, tmp_path):
    """`tumbench stage=data` prints one row per episode with frames, motion and segment counts."""
    exe = Path(sys.executable).parent / "tumbench"
    out = subprocess.run(
        [str(exe), "stage=data", "dataset.episodes=null", f"dataset.mirror={data_mirror}",
         f"dataset.download_dir={tmp_path / 'cache'}", "dataset.progress=false", f"hydra.run.dir={tmp_path / 'run'}"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    lines = {l.split()[0]: l.split() for l in out.stdout.splitlines() if re.match(r"^\s*\d+-\d+\s", l)}
    assert len(lines) == 19
    assert lines["0-0"][1:9] == ["1241", "1241", "1241", "x", "84", "poses_0-0.bvh[0:1241]", "poses_0-0.bvh", "101"]
    assert lines["0-2"][1:6] == ["957", "957", "labels", "only", "(poses_test.bvh[0:957])"]
    assert lines["0-11"][1:3] == ["1810", "1811"]
    assert "poses_test.bvh is not in the data mirror" in out.stdout
    # Its folder records it as every run's does: the table as printed and as CSV, and run.json.
    run = tmp_path / "run"
    status = json.loads((run / "run.json").read_text())
    assert (status["stage"], status["status"], status["exit_code"]) == ("data", "complete", 0)
    assert status["episodes"] == {"data_error": 0, "loaded": 19} and status["git_commit"]
    assert (run / "data.md").read_text().strip() in out.stdout
    table = pd.read_csv(run / "data.csv", dtype={"episode": str})
    assert len(table) == 19 and table.set_index("episode").loc["0-0", "frames"] == 1241


def test_stride_keeps_every_nth_frame_and_says_so(data_mirror, tmp_path):
    full = load_dataset("tum_kitchen", mirror=data_mirror, download_dir=tmp_path, progress=False).get("0-0")
    ds = load_dataset("tum_kitchen", mirror=data_mirror, download_dir=tmp_path, progress=False, stride=2)
    ep = ds.get("0-0")
    assert ep.n_frames == 621 and ep.motion.shape == (621, 84) and ep.fps == 12.5
    np.testing.assert_array_equal(ep.X, full.X[::2])
    assert ep.labels["trunk"].tolist() == full.labels["trunk"].tolist()[::2]
    assert "stride 2: every 2th frame kept (1241 -> 621 frames, 25 -> 12.5 fps)" in ep.provenance["rules"]
    assert ep.checksum != full.checksum  # the stage cache must not mix the two
    with pytest.raises(ValueError, match="stride"):
        load_dataset("tum_kitchen", mirror=data_mirror, stride=0)
