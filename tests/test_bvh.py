"""BVH parser and forward kinematics: the real poses_0-0.bvh, hand-computed FK, malformed files."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pipeline.errors import DataFormatError
from pipeline.parsers.bvh import bvh_to_poses, forward_kinematics, read_bvh
from pipeline.parsers.poses_csv import POSES_CSV_COLUMNS

HIERARCHY_ORDER = (
    "BEC ULW OLW UBW OBW UHW BRK SB.R OA.R UA.R HA.R FI.R SB.L OA.L UA.L HA.L FI.L OHW KO SEH "
    "OS.R US.R FU.R FB.R OS.L US.L FU.L FB.L"
).split()


# ---------------------------------------------------------------- the real file


@pytest.fixture(scope="module")
def motion_0_0(tum_dir):
    return read_bvh(tum_dir / "poses_0-0.bvh")


@pytest.fixture(scope="module")
def positions_0_0(motion_0_0):
    return forward_kinematics(motion_0_0)


@pytest.mark.realdata
def test_real_bvh_structure(motion_0_0):
    m = motion_0_0
    assert (m.n_joints, m.n_channels, m.n_frames) == (28, 87, 1241)
    assert m.frames.shape == (1241, 87) and m.frames.dtype == np.float64
    assert m.frame_time == 0.4  # as written; the data is really 25 Hz
    assert list(m.names) == HIERARCHY_ORDER
    assert m.channels[0] == ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    assert all(c == ("Zrotation", "Xrotation", "Yrotation") for c in m.channels[1:])
    assert m.parents[0] == -1 and m.names[m.parents[m.names.index("SB.R")]] == "BRK"
    assert m.names[m.parents[m.names.index("OS.L")]] == "BEC"
    np.testing.assert_array_equal(m.offsets[m.names.index("ULW")], [0, 57.846, 41.889])
    assert len(m.end_sites) == 5  # two fingertips, the gaze point, two feet
    np.testing.assert_array_equal(m.frames[0, :3], [1441.82, 2428.76, 840.791])


@pytest.mark.realdata
def test_real_bvh_parses_fast(tum_dir):
    start = time.perf_counter()
    read_bvh(tum_dir / "poses_0-0.bvh")
    assert time.perf_counter() - start < 0.5


@pytest.mark.realdata
def test_real_fk_bone_lengths_are_the_offsets_in_every_frame(motion_0_0, positions_0_0):
    m, p = motion_0_0, positions_0_0
    assert p.shape == (1241, 28, 3)
    children = np.arange(1, m.n_joints)
    lengths = np.linalg.norm(p[:, children] - p[:, m.parents[children]], axis=2)
    expected = np.linalg.norm(m.offsets[children], axis=1)
    np.testing.assert_allclose(lengths, np.broadcast_to(expected, lengths.shape), rtol=1e-6)


@pytest.mark.realdata
def test_real_fk_root_is_the_root_translation(motion_0_0, positions_0_0):
    np.testing.assert_allclose(positions_0_0[0, 0], [1441.82, 2428.76, 840.791])
    np.testing.assert_allclose(positions_0_0[:, 0], motion_0_0.frames[:, :3])


@pytest.mark.realdata
def test_real_fk_is_human_sized_and_the_feet_stay_on_the_floor(motion_0_0, positions_0_0):
    p, names = positions_0_0, motion_0_0.names
    z = {name: p[:, names.index(name), 2] for name in ("KO", "FU.L", "FU.R")}
    lower_foot = np.minimum(z["FU.L"], z["FU.R"])
    head_above_feet = z["KO"] - lower_foot  # KO is the head joint at the top of the neck
    assert 1200 < head_above_feet.min() and head_above_feet.max() < 1800
    # The supporting foot stays near the floor, which pins the rotation convention on real data:
    # composing the same angles in the opposite (extrinsic) order spreads it over about 400 mm.
    low, high = np.percentile(lower_foot, [5, 95])
    assert high - low < 150


@pytest.mark.realdata
def test_real_bvh_to_poses_layout_and_rows(motion_0_0, positions_0_0):
    df = bvh_to_poses(motion_0_0)
    assert df.shape == (1241, 84)
    assert list(df.columns) == list(POSES_CSV_COLUMNS)
    sbr = motion_0_0.names.index("SB.R")
    np.testing.assert_array_equal(df[["SBRX", "SBRY", "SBRZ"]].to_numpy(), positions_0_0[:, sbr])
    part = bvh_to_poses(motion_0_0, rows=(100, 250))
    assert part.index.tolist() == list(range(150))
    np.testing.assert_allclose(part.to_numpy(), df.to_numpy()[100:250], rtol=0, atol=1e-9)
    with pytest.raises(DataFormatError, match="only 1241 frames"):
        bvh_to_poses(motion_0_0, rows=(1000, 1242))


# ---------------------------------------------------------------- hand-made files


def _bvh_text(frames, *, root_channels="Zrotation Xrotation Yrotation", child_offset="10 0 0"):
    """Root A (translation + 3 rotations) -> B (3 rotations) -> C (no channels) -> End Site."""
    lines = f"""HIERARCHY
ROOT A
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {root_channels}
  JOINT B
  {{
    OFFSET {child_offset}
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT C
    {{
      OFFSET 10 0 0
      End Site
      {{
        OFFSET 0 0 5
      }}
    }}
  }}
}}
MOTION
Frames: {len(frames)}
Frame Time: 0.04
"""
    return lines + "".join(" ".join(str(v) for v in row) + "\n" for row in frames)


def _bvh_file(tmp_path, text, name="hand.bvh"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _fk(tmp_path, frames, **kwargs):
    return forward_kinematics(read_bvh(_bvh_file(tmp_path, _bvh_text(frames, **kwargs))))


def test_hand_made_bvh_structure(tmp_path):
    m = read_bvh(_bvh_file(tmp_path, _bvh_text([[0] * 9])))
    assert m.names == ("A", "B", "C") and m.parents.tolist() == [-1, 0, 1]
    assert m.channels[2] == () and m.n_channels == 9
    assert m.end_sites[0][0] == 2
    np.testing.assert_array_equal(m.end_sites[0][1], [0, 0, 5])
    assert m.frame_time == 0.04


def test_fk_translation_and_rest_pose(tmp_path):
    p = _fk(tmp_path, [[1, 2, 3, 0, 0, 0, 0, 0, 0]])
    np.testing.assert_allclose(p[0], [[1, 2, 3], [11, 2, 3], [21, 2, 3]])


def test_fk_90_degrees_about_z_moves_an_x_offset_to_y(tmp_path):
    p = _fk(tmp_path, [[0, 0, 0, 90, 0, 0, 0, 0, 0]])
    np.testing.assert_allclose(p[0], [[0, 0, 0], [0, 10, 0], [0, 20, 0]], atol=1e-12)


def test_fk_child_rotation_composes_with_the_parent(tmp_path):
    # B turns 90 deg about Z: C's offset (10,0,0) points along Y from B.
    alone = _fk(tmp_path, [[0, 0, 0, 0, 0, 0, 90, 0, 0]])
    np.testing.assert_allclose(alone[0], [[0, 0, 0], [10, 0, 0], [10, 10, 0]], atol=1e-12)
    # The root turns 90 too: B moves to (0,10,0); C's offset is turned 180 deg in total.
    both = _fk(tmp_path, [[0, 0, 0, 90, 0, 0, 90, 0, 0]])
    np.testing.assert_allclose(both[0], [[0, 0, 0], [0, 10, 0], [-10, 10, 0]], atol=1e-12)
    # Rotations that do not commute: root 90 about X, B 90 about Z. R_B = Rx @ Rz takes C's offset
    # (10,0,0) to (0,10,0) then to (0,0,10); the wrong order (Rz @ Rx) would give (0,10,0).
    mixed = _fk(tmp_path, [[0, 0, 0, 0, 90, 0, 90, 0, 0]])
    np.testing.assert_allclose(mixed[0], [[0, 0, 0], [10, 0, 0], [10, 0, 10]], atol=1e-12)


def test_fk_rotations_apply_in_channel_line_order(tmp_path):
    # Zrotation Xrotation with Z=90, X=90 means R = Rz @ Rx: Rx takes (0,0,10) to (0,-10,0),
    # then Rz to (10,0,0). The opposite order (Rx @ Rz) would give (0,-10,0).
    zx = _fk(tmp_path, [[0, 0, 0, 90, 90, 0, 0, 0, 0]], child_offset="0 0 10")
    np.testing.assert_allclose(zx[0, 1], [10, 0, 0], atol=1e-12)
    # Listing Xrotation first makes the same numbers mean R = Rx @ Rz.
    xz = _fk(tmp_path, [[0, 0, 0, 90, 90, 0, 0, 0, 0]], child_offset="0 0 10",
             root_channels="Xrotation Zrotation Yrotation")  # fmt: skip
    np.testing.assert_allclose(xz[0, 1], [0, -10, 0], atol=1e-12)


def test_fk_is_per_frame_and_rows_select_frames(tmp_path):
    frames = [[0, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 90, 0, 0, 0, 0, 0], [5, 0, 0, 0, 0, 0, 0, 0, 0]]
    m = read_bvh(_bvh_file(tmp_path, _bvh_text(frames)))
    p = forward_kinematics(m)
    np.testing.assert_allclose(p[:, 1], [[10, 0, 0], [0, 10, 0], [15, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(forward_kinematics(m, rows=(1, 3)), p[1:3])


def test_bvh_to_poses_names_missing_joints(tmp_path):
    m = read_bvh(_bvh_file(tmp_path, _bvh_text([[0] * 9])))
    with pytest.raises(DataFormatError, match=r"\['BEC', 'ULW'.*it has \['A', 'B', 'C'\]"):
        bvh_to_poses(m)
    df = bvh_to_poses(m, joints=["C", "A"])
    assert list(df.columns) == ["CX", "CY", "CZ", "AX", "AY", "AZ"]
    np.testing.assert_allclose(df.to_numpy()[0], [20, 0, 0, 0, 0, 0])


# ---------------------------------------------------------------- malformed files

GOOD_FRAMES = [[1, 2, 3, 0, 0, 0, 0, 0, 0], [1, 2, 3, 10, 20, 30, 40, 50, 60], [0] * 9]
FIRST_FRAME_LINE = 23  # line of frame 0 in _bvh_text


def _malformed(tmp_path, edit):
    lines = _bvh_text(GOOD_FRAMES).splitlines()
    assert lines[FIRST_FRAME_LINE - 1].startswith("1 2 3 0")
    edit(lines)
    return _bvh_file(tmp_path, "\n".join(lines) + "\n", name="bad.bvh")


def _error(tmp_path, edit) -> DataFormatError:
    path = _malformed(tmp_path, edit)
    with pytest.raises(DataFormatError) as info:
        read_bvh(path)
    assert str(info.value).startswith(str(path))
    return info.value


def _set(index, text):
    def edit(lines):
        lines[index] = text

    return edit


def test_bvh_frame_line_with_a_missing_value(tmp_path):
    err = _error(tmp_path, _set(FIRST_FRAME_LINE, "1 2 3 10 20 30 40 50"))
    assert err.line == FIRST_FRAME_LINE + 1
    assert "expected 9 values, found 8" in str(err) and "last line" not in str(err)


def test_bvh_frame_line_with_an_extra_value(tmp_path):
    err = _error(tmp_path, _set(FIRST_FRAME_LINE - 1, "1 2 3 0 0 0 0 0 0 7"))
    assert err.line == FIRST_FRAME_LINE and "expected 9 values, found 10" in str(err)


def test_bvh_incomplete_last_line_says_truncated(tmp_path):
    err = _error(tmp_path, _set(FIRST_FRAME_LINE + 1, "0 0 0 0"))
    assert err.line == FIRST_FRAME_LINE + 2
    assert "expected 9 values, found 4" in str(err) and "truncated" in str(err)


def test_bvh_fewer_frame_lines_than_frames_says_how_many(tmp_path):
    err = _error(tmp_path, lambda lines: lines.pop())
    assert "Frames: says 3 frames but the file has only 2 frame lines" in str(err)
    assert "truncated" in str(err) and err.line == FIRST_FRAME_LINE + 1


def test_bvh_more_frame_lines_than_frames(tmp_path):
    err = _error(tmp_path, lambda lines: lines.append("0 0 0 0 0 0 0 0 0"))
    assert "4 frame lines follow" in str(err) and err.line == FIRST_FRAME_LINE + 3


def test_bvh_non_numeric_value_names_line_and_column(tmp_path):
    err = _error(tmp_path, _set(FIRST_FRAME_LINE, "1 2 3 10 20 abc 40 50 60"))
    assert (err.line, err.column) == (FIRST_FRAME_LINE + 1, 6)
    assert "'abc' is not a number" in str(err)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_bvh_non_finite_value(tmp_path, bad):
    err = _error(tmp_path, _set(FIRST_FRAME_LINE + 1, f"0 0 0 0 0 0 0 {bad} 0"))
    assert (err.line, err.column) == (FIRST_FRAME_LINE + 2, 8)
    assert "not a finite number" in str(err)


def test_bvh_unclosed_brace(tmp_path):
    # Drop one '}' (line 16): the remaining ones close End Site, C and B, and the root stays open.
    err = _error(tmp_path, lambda lines: lines.pop(15))
    assert "unbalanced braces" in str(err) and "not closed" in str(err)
    assert err.line == 19  # MOTION, where the hierarchy ends


def test_bvh_brace_that_closes_nothing(tmp_path):
    err = _error(tmp_path, lambda lines: lines.insert(18, "}"))  # a second '}' after the root's
    assert "closes nothing" in str(err) and err.line == 20


def test_bvh_unknown_channel_name(tmp_path):
    err = _error(tmp_path, _set(8, "    CHANNELS 3 Zrotation Xrot Yrotation"))
    assert err.line == 9 and "unknown channel 'Xrot'" in str(err) and "Yposition" in str(err)


def test_bvh_bad_offset_and_bad_frame_count(tmp_path):
    err = _error(tmp_path, _set(7, "    OFFSET 10 zero 0"))
    assert err.line == 8 and "'zero' is not a number" in str(err)
    err = _error(tmp_path, _set(20, "Frames: many"))
    assert err.line == 21 and "not a whole number" in str(err)


def test_bvh_huge_offset_is_refused_with_its_line(tmp_path):
    # 1e308 is a finite float, but a bone that long overflows the forward kinematics to inf.
    err = _error(tmp_path, _set(7, "    OFFSET 10 1e308 0"))
    assert err.line == 8 and "'1e308' is too large" in str(err)


def test_bvh_without_motion_section(tmp_path):
    err = _error(tmp_path, lambda lines: lines.__delitem__(slice(19, None)))
    assert "no MOTION section" in str(err) and err.line == 19


def test_rotation_matrices_are_scipys_intrinsic_euler():
    """The numpy rotation matrices equal scipy's from_euler with the channels' (intrinsic) order."""
    from scipy.spatial.transform import Rotation

    from pipeline.parsers.bvh import _axis_matrices

    rng = np.random.default_rng(0)
    angles = rng.uniform(-360, 360, size=(50, 3))
    for order in ("ZXY", "XYZ", "YZX", "ZYX"):
        ours = _axis_matrices(order[0], angles[:, 0]) @ _axis_matrices(order[1], angles[:, 1]) \
            @ _axis_matrices(order[2], angles[:, 2])
        np.testing.assert_allclose(ours, Rotation.from_euler(order, angles, degrees=True).as_matrix(), atol=1e-12)
