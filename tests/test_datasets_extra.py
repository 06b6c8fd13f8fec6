"""The mocap6 and robot_demos data layers on the real files: every episode, its ground-truth
segments, provenance, checksums, the cross-checks of the layout decisions, and clear errors on
malformed files."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hydra.utils import instantiate
from scipy.io import loadmat, savemat
from scipy.spatial.transform import Rotation

from evaluation.segments import reference_segments
from pipeline import PROJECT_ROOT
from pipeline.datasets import load_dataset
from pipeline.datasets.mocap6 import Mocap6
from pipeline.datasets.robot_demos import RobotDemos
from pipeline.errors import DataFormatError
from pipeline.manifest import load_manifest

MOCAP6_FRAMES = {"13_29": 382, "13_30": 205, "13_31": 251, "14_06": 446, "14_14": 387, "14_20": 387}
# Maximal runs of one action (min_length=1); none is shorter than 3 frames, so the paper's filter
# (min_length=3) keeps them all.
MOCAP6_SEGMENTS = {"13_29": 6, "13_30": 5, "13_31": 7, "14_06": 8, "14_14": 6, "14_20": 6}
MOCAP6_ACTIONS = ["JumpJack", "Jog", "Squat", "KneeRaise", "ArmCircle", "Twist", "SideReach", "Box", "UpDown",
                  "ToeTouchOneHand", "SideBend", "ToeTouchTwoHands"]

ROBOT_FRAMES = {
    **{f"grating-{i:02d}": n for i, n in
       enumerate([2955, 2954, 2954, 2954, 3371, 3370, 3370, 3370, 2323, 2322, 2322, 2322], start=1)},
    "wiping-1": 1238, "wiping-2": 1096, "wiping-3": 1457, "wiping-4": 1120,
    "peeling-1": 13820, "peeling-2": 7333,
}
ROBOT_SEGMENTS = {**{f"grating-{i:02d}": 3 for i in range(1, 13)},
                  "wiping-1": 4, "wiping-2": 3, "wiping-3": 3, "wiping-4": 3, "peeling-1": 45, "peeling-2": 33}
ROBOT_STATES = {**{f"grating-{i:02d}": {1, 2, 3} for i in range(1, 13)},
                **{f"wiping-{i}": {1, 2, 3} for i in range(1, 5)},
                "peeling-1": {1, 2, 3, 4}, "peeling-2": {1, 2, 3, 4, 5}}
ARM = ["pos_x", "pos_y", "pos_z", "q_w", "q_i", "q_j", "q_k"]
WRENCH = ["f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z"]


@pytest.fixture(scope="module")
def mocap6(data_mirror, tmp_path_factory):
    return Mocap6(mirror=data_mirror, download_dir=tmp_path_factory.mktemp("cache"), progress=False)


@pytest.fixture(scope="module")
def robot(data_mirror, tmp_path_factory):
    return RobotDemos(mirror=data_mirror, download_dir=tmp_path_factory.mktemp("cache"), progress=False)


@pytest.fixture(scope="module")
def mocap6_episodes(mocap6):
    return {name: mocap6.load(name) for name in mocap6.episode_names()}


@pytest.fixture(scope="module")
def robot_episodes(robot):
    return {name: robot.load(name) for name in robot.episode_names()}


def _segment_counts(episodes: dict, stream: str, min_length: int = 1) -> dict:
    return {name: len(reference_segments(ep.labels, stream, min_length=min_length).kept)
            for name, ep in episodes.items()}


def _file_identity(path: Path) -> dict:
    data = path.read_bytes()
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest(),
            "git_blob": hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()}


def _manifest_with(tmp_path: Path, dataset: str, replaced: dict[str, Path]) -> Path:
    """A copy of a manifest whose entries for ``replaced`` files carry those files' checksums, so
    that a deliberately malformed file passes verification and reaches the parser."""
    raw = yaml.safe_load((PROJECT_ROOT / "datasets" / f"{dataset}.yaml").read_text())
    for entry in raw["files"]:
        if entry["name"] in replaced:
            entry.update(_file_identity(replaced[entry["name"]]))
    path = tmp_path / f"{dataset}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def _writable_copy(src: Path, dst: Path) -> Path:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    dst.chmod(0o644)
    return dst


# -- both datasets ----------------------------------------------------------------------------------
@pytest.mark.parametrize("dataset, folder", [("mocap6", "mocap6"), ("robot_demos", "robot-demos")])
def test_manifest_checksums_match_the_real_files(dataset, folder, data_mirror):
    m = load_manifest(dataset)
    assert m.mirror_subdir == folder
    for src in m.files.values():
        assert src.url.startswith("https://raw.githubusercontent.com/")
        assert src.sha256 and src.git_blob and src.size
        assert _file_identity(data_mirror / folder / src.name) == {
            "size": src.size, "sha256": src.sha256, "git_blob": src.git_blob}, src.name


@pytest.mark.parametrize("dataset, cls, stream, n", [("mocap6", Mocap6, "action", 6), ("robot_demos", RobotDemos, "state", 18)])
def test_hydra_config_builds_the_dataset_with_every_episode(dataset, cls, stream, n, data_mirror, monkeypatch):
    from conftest import compose_config

    monkeypatch.setenv("TUMBENCH_DATA_MIRROR", str(data_mirror))
    cfg = compose_config(f"dataset={dataset}").dataset  # as `tumbench dataset=...` builds it
    ds = instantiate(cfg)
    assert type(ds) is cls
    assert ds.mirror == data_mirror
    assert ds.reference_streams == stream
    assert len(ds.episode_names()) == n
    assert load_dataset(dataset, mirror=data_mirror).episode_names() == ds.episode_names()


@pytest.mark.realdata  # its data fixture is requested by name, which the conftest's marking cannot see
@pytest.mark.parametrize("dataset, episodes, stream, expected", [
    ("mocap6", "mocap6_episodes", "action", MOCAP6_SEGMENTS),
    ("robot_demos", "robot_episodes", "state", ROBOT_SEGMENTS),
])
def test_ground_truth_segments_are_maximal_runs_of_one_label(dataset, episodes, stream, expected, request):
    """Counted with and without the paper's short-segment filter (no run is shorter than 3 frames),
    and recorded in the manifest as n_segments."""
    loaded = request.getfixturevalue(episodes)
    assert _segment_counts(loaded, stream) == expected
    assert _segment_counts(loaded, stream, min_length=3) == expected
    manifest = load_manifest(dataset)
    assert {n: manifest.episode(n).extra["n_segments"] for n in expected} == expected


# -- mocap6 -----------------------------------------------------------------------------------------
def test_mocap6_every_sequence_loads_with_its_length(mocap6_episodes):
    channels = load_manifest("mocap6").meta["channels"]
    assert {name: ep.n_frames for name, ep in mocap6_episodes.items()} == MOCAP6_FRAMES
    for ep in mocap6_episodes.values():
        assert ep.fps == 10.0
        assert list(ep.labels.columns) == ["action"]
        assert list(ep.motion.columns) == channels and len(channels) == 12
        assert ep.motion.shape == (ep.n_frames, 12)
        assert ep.labels.index.equals(pd.RangeIndex(ep.n_frames))
        assert np.isfinite(ep.X).all()


def test_mocap6_segments_of_13_29_in_order(mocap6_episodes):
    segments = reference_segments(mocap6_episodes["13_29"].labels, "action").kept
    assert [s.labels[0] for s in segments] == ["JumpJack", "Twist", "ArmCircle", "ToeTouchOneHand", "KneeRaise", "Squat"]
    assert segments.ends[-1] == 382


def test_mocap6_label_vocabulary(mocap6_episodes):
    seen = set().union(*(set(ep.labels["action"]) for ep in mocap6_episodes.values()))
    assert seen == set(MOCAP6_ACTIONS)
    assert load_manifest("mocap6").meta["label_vocabulary"]["action"] == MOCAP6_ACTIONS
    assert set(mocap6_episodes["14_06"].labels["action"]) == {
        "JumpJack", "Jog", "Squat", "KneeRaise", "Twist", "SideReach", "Box", "SideBend"}


def test_mocap6_csvs_agree_with_the_original_mat_release(mocap6, mocap6_episodes):
    """The CSVs read are the numbers and labels of mocap6.mat (DataBySeq[n].X, TrueZ)."""
    mat = loadmat(mocap6.fetch("mocap6.mat"), simplify_cells=True)
    assert list(mat["ChannelNames"]) == list(mocap6_episodes["13_29"].motion.columns)
    assert list(mat["ActionNames"]) == MOCAP6_ACTIONS
    for seq, (name, ep) in zip(mat["DataBySeq"], mocap6_episodes.items()):
        assert seq["filename"] == name
        assert int(seq["framerate"]) == ep.fps
        assert seq["X"].shape == ep.motion.shape
        np.testing.assert_allclose(ep.X, seq["X"], rtol=0, atol=1e-8)
        assert list(np.asarray(MOCAP6_ACTIONS)[np.asarray(seq["TrueZ"]) - 1]) == list(ep.labels["action"])


def test_mocap6_provenance_names_every_file_read(mocap6, mocap6_episodes):
    manifest = load_manifest("mocap6")
    for ep in mocap6_episodes.values():
        files = ep.provenance["files"]
        assert set(files) == {"sensor_data_per_tstep.csv", "actions_per_tstep.csv", "metadata_per_seq.csv"}
        for name, checksum in files.items():
            assert checksum == f"sha256:{manifest.file(name).sha256}"
        entry = manifest.episode(ep.name)
        assert ep.provenance["rows"]["motion"]["rows"] == entry.poses[0]["rows"]
        assert ep.provenance["rows"]["labels"]["rows"] == entry.labels["rows"]
    assert len({ep.checksum for ep in mocap6_episodes.values()}) == 6


def _mocap6_mirror(mocap6_dir: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "mirror" / "mocap6"
    for name in ("sensor_data_per_tstep.csv", "actions_per_tstep.csv", "metadata_per_seq.csv"):
        _writable_copy(mocap6_dir / name, folder / name)
    return folder


def test_mocap6_non_finite_sensor_value_is_named_by_file_line_and_column(mocap6_dir, tmp_path):
    folder = _mocap6_mirror(mocap6_dir, tmp_path)
    sensor = folder / "sensor_data_per_tstep.csv"
    lines = sensor.read_text().splitlines(keepends=True)
    fields = lines[10].split(",")
    fields[5] = "nan"
    lines[10] = ",".join(fields)
    sensor.write_text("".join(lines))
    ds = Mocap6(_manifest_with(tmp_path, "mocap6", {"sensor_data_per_tstep.csv": sensor}),
                mirror=folder.parent, download_dir=tmp_path / "cache", progress=False)
    with pytest.raises(DataFormatError) as err:
        ds.load("13_29")
    assert err.value.path == sensor and err.value.line == 11 and err.value.column == "upperneck.ry"
    assert "not a finite number" in str(err.value)


def test_mocap6_missing_label_row_is_refused(mocap6_dir, tmp_path):
    """One label row too few in a sequence shifts the blocks: the manifest's rows no longer hold it."""
    folder = _mocap6_mirror(mocap6_dir, tmp_path)
    actions = folder / "actions_per_tstep.csv"
    lines = actions.read_text().splitlines(keepends=True)
    del lines[300]
    actions.write_text("".join(lines))
    ds = Mocap6(_manifest_with(tmp_path, "mocap6", {"actions_per_tstep.csv": actions}),
                mirror=folder.parent, download_dir=tmp_path / "cache", progress=False)
    with pytest.raises(DataFormatError, match=r"rows \[0, 382\) are not sequence 0") as err:
        ds.load("13_29")
    assert err.value.path == actions


def test_mocap6_unknown_action_is_named(mocap6_dir, tmp_path):
    folder = _mocap6_mirror(mocap6_dir, tmp_path)
    actions = folder / "actions_per_tstep.csv"
    actions.write_text(actions.read_text().replace("0,5,JumpJack", "0,5,Jumping", 1))
    ds = Mocap6(_manifest_with(tmp_path, "mocap6", {"actions_per_tstep.csv": actions}),
                mirror=folder.parent, download_dir=tmp_path / "cache", progress=False)
    with pytest.raises(DataFormatError, match="unknown action 'Jumping'") as err:
        ds.load("13_30")
    assert err.value.line == 7 and err.value.column == "action_name"


def test_mocap6_corrupt_mirror_file_fails_verification(mocap6_dir, tmp_path):
    folder = _mocap6_mirror(mocap6_dir, tmp_path)
    sensor = folder / "sensor_data_per_tstep.csv"
    sensor.write_text(sensor.read_text().replace("0,0,-0.697724747387", "0,0,-0.697724747388", 1))
    ds = Mocap6(mirror=folder.parent, download_dir=tmp_path / "cache", progress=False)
    with pytest.raises(Exception, match="failed verification.*sensor_data_per_tstep.csv"):
        ds.load("13_29")


# -- robot demonstrations -------------------------------------------------------------------------
def test_robot_every_demonstration_loads_with_its_length(robot_episodes):
    assert {name: ep.n_frames for name, ep in robot_episodes.items()} == ROBOT_FRAMES
    for name, ep in robot_episodes.items():
        assert list(ep.labels.columns) == ["state"] and ep.labels["state"].dtype == np.int64
        assert len(ep.motion) == ep.n_frames and np.isfinite(ep.X).all()
        if name.startswith("grating"):
            assert list(ep.motion.columns) == ARM
        elif name.startswith("wiping"):
            assert list(ep.motion.columns) == ARM + WRENCH
        else:
            assert ep.motion.shape[1] == 26
            assert list(ep.motion.columns[:3]) == ["active_pos_x", "active_pos_y", "active_pos_z"]
            assert list(ep.motion.columns[13:16]) == ["passive_pos_x", "passive_pos_y", "passive_pos_z"]


def test_robot_frame_rates(robot_episodes):
    """Wiping: 1 / dt of each recording; grating and peeling: the manifest's assumed 100 Hz."""
    rates = {name: ep.fps for name, ep in robot_episodes.items()}
    for name in ROBOT_FRAMES:
        if not name.startswith("wiping"):
            assert rates[name] == 100.0
            assert robot_episodes[name].provenance["fps_source"].startswith("assumed")
    np.testing.assert_allclose([rates[f"wiping-{i}"] for i in range(1, 5)],
                               [98.218, 79.945, 90.198, 102.016], atol=1e-3)


def test_robot_segments_of_wiping_1_return_to_state_1(robot_episodes):
    wiping = reference_segments(robot_episodes["wiping-1"].labels, "state").kept
    assert list(wiping.starts) == [0, 224, 1055, 1231]
    assert [s.labels[0] for s in wiping] == [1, 2, 3, 1]


def test_robot_state_vocabulary(robot_episodes):
    assert {name: set(ep.labels["state"]) for name, ep in robot_episodes.items()} == ROBOT_STATES


def test_robot_wiping_quaternion_is_scalar_first_like_its_transforms(robot):
    """Checks the manifest's column order against the homogeneous transforms stored next to X."""
    mat = loadmat(robot.fetch("Wiping/circular_wiping_dataset.mat"), simplify_cells=True)
    for i, demo in enumerate(mat["proc_data"], start=1):
        ep = robot.load(f"wiping-{i}")
        quat = ep.motion[["q_i", "q_j", "q_k", "q_w"]].to_numpy()  # scipy wants scalar last
        rot = Rotation.from_quat(quat).as_matrix()
        np.testing.assert_allclose(rot, np.moveaxis(demo["H"][:3, :3, :], 2, 0), atol=1e-9)
        assert ep.provenance["recording"] == demo["name"]


def test_robot_grating_quaternion_scalar_never_changes_sign(robot_episodes):
    for name, ep in robot_episodes.items():
        if name.startswith("grating"):
            assert ep.motion["q_w"].min() > 0.5
            assert (ep.motion[["q_i", "q_j", "q_k"]].min() < 0).any()


def test_robot_provenance_names_the_file_and_demonstration(robot_episodes):
    manifest = load_manifest("robot_demos")
    for name, ep in robot_episodes.items():
        task = manifest.meta["tasks"][manifest.episode(name).extra["task"]]
        assert ep.provenance["files"] == {task["file"]: f"sha256:{manifest.file(task['file']).sha256}"}
        assert ep.provenance["rows"]["motion"]["index"] == manifest.episode(name).extra["index"]
        assert ep.provenance["rules"] == [] and "one state per frame" in ep.provenance["alignment"]
    assert len({ep.checksum for ep in robot_episodes.values()}) == 18


def _grating_like(path: Path, data: list, states: list) -> Path:
    """A Grating/CarrotGrating_robot.mat with the given cells (1 x n cell arrays, as in the original)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    cells = np.empty((1, len(data)), dtype=object), np.empty((1, len(states)), dtype=object)
    for k, (x, z) in enumerate(zip(data, states)):
        cells[0][0, k], cells[1][0, k] = x, z
    savemat(path, {"Data": cells[0], "True_states": cells[1]})
    return path


def _robot_with_grating(tmp_path: Path, data: list, states: list) -> tuple[RobotDemos, Path]:
    mat = _grating_like(tmp_path / "mirror" / "robot-demos" / "Grating" / "CarrotGrating_robot.mat", data, states)
    manifest = _manifest_with(tmp_path, "robot_demos", {"Grating/CarrotGrating_robot.mat": mat})
    return RobotDemos(manifest, mirror=tmp_path / "mirror", download_dir=tmp_path / "cache", progress=False), mat


@pytest.fixture(scope="module")
def grating_01(robot):
    ep = robot.load("grating-01")
    return ep.X, ep.labels["state"].to_numpy()[:, None].astype(np.uint8)


def test_robot_wrong_channel_count_is_named(grating_01, tmp_path):
    X, z = grating_01
    ds, mat = _robot_with_grating(tmp_path, [X[:, :6]], [z])
    with pytest.raises(DataFormatError, match=r"Data\[0\] has shape \(2955, 6\).*expected .*\('T', 7\)") as err:
        ds.load("grating-01")
    assert err.value.path == mat


def test_robot_non_finite_value_is_named(grating_01, tmp_path):
    X, z = grating_01
    bad = X.copy()
    bad[100, 2] = np.inf
    ds, _ = _robot_with_grating(tmp_path, [bad], [z])
    with pytest.raises(DataFormatError, match=r"Data\[0\]: value inf at frame 100 .*not finite") as err:
        ds.load("grating-01")
    assert err.value.column == "pos_z"


def test_robot_states_and_frames_of_different_lengths_are_refused(grating_01, tmp_path):
    X, z = grating_01
    ds, _ = _robot_with_grating(tmp_path, [X], [z[:-1]])
    with pytest.raises(DataFormatError, match=r"True_states\[0\] has 2954 states but Data\[0\] has 2955 frames"):
        ds.load("grating-01")


def test_robot_swapped_channels_fail_the_quaternion_check(grating_01, tmp_path):
    X, z = grating_01
    ds, _ = _robot_with_grating(tmp_path, [X[:, ::-1].copy()], [z])
    with pytest.raises(DataFormatError, match=r"quaternion \(q_w, q_i, q_j, q_k\) has norm"):
        ds.load("grating-01")


def test_robot_missing_demonstration_and_unknown_state(grating_01, tmp_path):
    X, z = grating_01
    ds, _ = _robot_with_grating(tmp_path, [X], [z])
    with pytest.raises(DataFormatError, match="'Data' has 1 demonstration.*index 1 does not exist"):
        ds.load("grating-02")
    z7 = z.copy()
    z7[5] = 7
    ds, _ = _robot_with_grating(tmp_path / "b", [X], [z7])
    with pytest.raises(DataFormatError, match=r"state 7 at frame 5 .*\[1, 2, 3\]"):
        ds.load("grating-01")


@pytest.mark.parametrize("content", ["html page", "truncated download", "empty"])
def test_robot_file_that_is_not_a_mat_file(content, robot_demos_dir, tmp_path):
    mat = tmp_path / "mirror" / "robot-demos" / "Grating" / "CarrotGrating_robot.mat"
    mat.parent.mkdir(parents=True)
    real = (robot_demos_dir / "Grating" / "CarrotGrating_robot.mat").read_bytes()
    mat.write_bytes({"html page": b"<html>rate limited</html>\n", "truncated download": real[:50_000],
                     "empty": b""}[content])
    ds = RobotDemos(_manifest_with(tmp_path, "robot_demos", {"Grating/CarrotGrating_robot.mat": mat}),
                    mirror=tmp_path / "mirror", download_dir=tmp_path / "cache", progress=False)
    with pytest.raises(DataFormatError, match="not a readable MATLAB v5 file") as err:
        ds.load("grating-01")
    assert err.value.path == mat
