"""The headerless BVH motion reader: what it accepts, and the exact place of every kind of bad token."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import DataFormatError
from pipeline.parsers.bvh_motion import MAX_PLAUSIBLE_VALUE, _precise_parse, read_bvh_motion

C = 87


def _frames(n=40, seed=0):
    rng = np.random.default_rng(seed)
    return np.round(rng.normal(0, 100, size=(n, C)), 3)


def _lines(frames):
    return [" ".join(f"{v:g}" for v in row) for row in frames]


def _write(tmp_path, lines, name="m.bvh", end="\n"):
    path = tmp_path / name
    path.write_text(end.join(lines) + (end if lines else ""))
    return path


def _error(path, n=C) -> DataFormatError:
    with pytest.raises(DataFormatError) as info:
        read_bvh_motion(path, n)
    err = info.value
    assert err.path == path and str(path) in str(err)
    return err


def test_reads_every_value_exactly(tmp_path):
    frames = _frames()
    table = read_bvh_motion(_write(tmp_path, _lines(frames)), C)
    np.testing.assert_array_equal(table.frames, frames)
    assert table.index_column is None and table.n_frames == 40


@pytest.mark.parametrize("variant", ["trailing space", "crlf", "tabs and double spaces", "final blank lines"])
def test_harmless_layout_is_accepted(tmp_path, variant):
    frames = _frames()
    lines = _lines(frames)
    end = "\n"
    if variant == "trailing space":
        lines = [line + " " for line in lines]
    elif variant == "crlf":
        end = "\r\n"
    elif variant == "tabs and double spaces":
        lines = [line.replace(" ", "  ", 3).replace(" ", "\t", 1) for line in lines]
    else:
        lines = lines + ["", "  "]
    path = _write(tmp_path, lines, end=end)
    np.testing.assert_array_equal(read_bvh_motion(path, C).frames, frames)
    # The slow pass (which names bad tokens) accepts exactly what the fast pass accepts.
    np.testing.assert_array_equal(_precise_parse(path, C, MAX_PLAUSIBLE_VALUE).frames, frames)


@pytest.mark.parametrize("start", [0, 1])
def test_frame_index_column_is_dropped_when_it_counts_frames(tmp_path, start):
    frames = _frames()
    lines = [f"{start + i} {line}" for i, line in enumerate(_lines(frames))]
    table = read_bvh_motion(_write(tmp_path, lines), C)
    np.testing.assert_array_equal(table.frames, frames)
    assert table.index_column == start


def test_extra_column_that_is_not_a_frame_index_is_refused(tmp_path):
    lines = [f"{i if i != 17 else 99} {line}" for i, line in enumerate(_lines(_frames()))]
    err = _error(_write(tmp_path, lines))
    assert err.line == 18 and err.column == 1 and "cannot be told apart" in str(err)


def test_short_line_of_a_file_with_a_frame_index(tmp_path):
    lines = [f"{i} {line}" for i, line in enumerate(_lines(_frames()))]
    lines[30] = lines[30].rsplit(" ", 1)[0]
    err = _error(_write(tmp_path, lines))
    assert (err.line, err.column) == (31, 88) and "expected 87 values after the frame index, found 86" in str(err)


def test_extra_column_of_data_is_refused(tmp_path):
    frames = np.round(np.random.default_rng(3).normal(size=(40, C + 1)), 3)
    err = _error(_write(tmp_path, _lines(frames)))
    assert err.line == 1 and "not a frame index" in str(err)


def test_empty_file(tmp_path):
    for content in ("", "\n\n  \n"):
        path = tmp_path / "empty.bvh"
        path.write_text(content)
        err = _error(path)
        assert err.line == 1 and "empty" in str(err)


@pytest.mark.parametrize("header, word", [("HIERARCHY", "BVH header"), ("MOTION", "BVH header"),
                                          ("BECXposition BECYposition", "header line where none is expected")])
def test_header_where_none_is_expected(tmp_path, header, word):
    err = _error(_write(tmp_path, [header] + _lines(_frames())))
    assert err.line == 1 and err.column == 1 and word in str(err)


def test_short_line(tmp_path):
    lines = _lines(_frames())
    lines[12] = lines[12].rsplit(" ", 2)[0]  # two values missing
    err = _error(_write(tmp_path, lines))
    assert (err.line, err.column) == (13, 86) and "expected 87 values, found 85" in str(err)


def test_long_line(tmp_path):
    lines = _lines(_frames())
    lines[5] += " 1.5"
    err = _error(_write(tmp_path, lines))
    assert (err.line, err.column) == (6, 88) and "found 88" in str(err)


def test_truncated_last_line_says_so(tmp_path):
    lines = _lines(_frames())
    lines[-1] = lines[-1][: len(lines[-1]) // 2].rstrip()
    err = _error(_write(tmp_path, lines))
    assert err.line == 40 and "last line" in str(err) and "download it again" in str(err)


def test_blank_line_between_frames(tmp_path):
    lines = _lines(_frames())
    lines.insert(20, "")
    err = _error(_write(tmp_path, lines))
    assert err.line == 21 and "blank line" in str(err)


def _with_token(tmp_path, line: int, column: int, token: str):
    """A good file with the value at 1-based (line, column) replaced by ``token``."""
    lines = _lines(_frames())
    fields = lines[line - 1].split(" ")
    fields[column - 1] = token
    lines[line - 1] = " ".join(fields)
    return _write(tmp_path, lines)


@pytest.mark.parametrize("token", ["abc", "1,5", "0x10", "1_000", "1e", "--1", "1.2.3", "\u0661"])
def test_non_number(tmp_path, token):
    err = _error(_with_token(tmp_path, 8, 31, token))
    assert (err.line, err.column) == (8, 31) and repr(token) in str(err) and "not a number" in str(err)


@pytest.mark.parametrize("token", ["nan", "NaN", "inf", "-inf", "Infinity"])
def test_nan_and_inf(tmp_path, token):
    err = _error(_with_token(tmp_path, 4, 87, token))
    assert (err.line, err.column) == (4, 87) and "not a finite number" in str(err)


@pytest.mark.parametrize("token", ["1e308", "-1.7e308", "2e7"])
def test_absurdly_large_value(tmp_path, token):
    err = _error(_with_token(tmp_path, 26, 1, token))
    assert (err.line, err.column) == (26, 1) and f"above {MAX_PLAUSIBLE_VALUE:g}" in str(err)


def test_largest_accepted_value_is_accepted(tmp_path):
    frames = _frames()
    frames[2, 4] = -MAX_PLAUSIBLE_VALUE
    np.testing.assert_array_equal(read_bvh_motion(_write(tmp_path, _lines(frames)), C).frames, frames)


def test_not_utf8(tmp_path):
    path = _write(tmp_path, _lines(_frames()))
    data = bytearray(path.read_bytes())
    data[data.index(b"\n", 2000) + 3] = 0xFF
    path.write_bytes(bytes(data))
    err = _error(path)
    assert err.line is not None and "UTF-8" in str(err)


def test_wrong_channel_count_for_the_hierarchy(tmp_path):
    err = _error(_write(tmp_path, _lines(_frames())), n=84)
    assert err.line == 1 and "expected 84 values, found 87" in str(err)


@pytest.mark.realdata
def test_real_motion_lines_of_0_0_read_like_the_bvh(tum_dir, tmp_path):
    """The 1241 frame lines of poses_0-0.bvh, without their header, are what read_bvh reads from it."""
    from pipeline.parsers.bvh import read_bvh

    bvh = read_bvh(tum_dir / "poses_0-0.bvh")
    lines = (tum_dir / "poses_0-0.bvh").read_text().splitlines()
    motion = lines[lines.index("MOTION") + 3:]
    table = read_bvh_motion(_write(tmp_path, motion), bvh.n_channels)
    np.testing.assert_array_equal(table.frames, bvh.frames)
    np.testing.assert_allclose(table.frames[0, :3], [1441.82, 2428.76, 840.791])
