"""Labels CSV and original poses.csv parsers: real labels files, synthetic files, every error."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import DataFormatError
from pipeline.manifest import load_manifest
from pipeline.parsers.labels import read_labels_csv, split_episodes
from pipeline.parsers.poses_csv import POSES_CSV_COLUMNS, POSES_CSV_JOINTS, joint_columns, read_poses_csv

MANIFEST = load_manifest("tum_kitchen")
VOCABULARY = MANIFEST.meta["label_vocabulary"]
HEADER = "instance,lefthand,righthand,trunk"


def _write(path, lines, *, newline_at_end=True):
    path.write_text("\n".join(lines) + ("\n" if newline_at_end else ""))
    return path


def _labels_file(tmp_path, rows, header=HEADER, name="labels.csv", **kwargs):
    return _write(tmp_path / name, [header, *rows], **kwargs)


GOOD_ROWS = [
    "0,Reaching,CarryingWhileLocomoting,StandingStill",
    "1,Reaching,TakingSomething,StandingStill",
    "2,TakingSomething,TakingSomething,HumanWalkingProcess",
    "0,LoweringAnObject,Reaching,StandingStill",
    "1,LoweringAnObject,Reaching,StandingStill",
]


# ---------------------------------------------------------------- labels: real data


def _sources_table(tum_dir):
    """(file, episode, frames, first line, last line) rows of the table in SOURCES.md."""
    pattern = re.compile(r"^\| (labels_\w+\.csv) \| ([\d-]+) \| (\d+) \| (\d+)-(\d+) \|$")
    rows = []
    for text in (tum_dir / "SOURCES.md").read_text().splitlines():
        match = pattern.match(text)
        if match:
            file, episode, *numbers = match.groups()
            rows.append((file, episode, *map(int, numbers)))
    return rows


@pytest.mark.realdata
@pytest.mark.parametrize("file_name, n_blocks", [("labels_train.csv", 13), ("labels_test.csv", 6)])
def test_real_labels_split_into_the_documented_episodes(tum_dir, file_name, n_blocks):
    df = read_labels_csv(tum_dir / file_name, vocabulary=VOCABULARY)
    blocks = split_episodes(df)
    assert len(blocks) == n_blocks
    documented = [r for r in _sources_table(tum_dir) if r[0] == file_name]
    assert len(documented) == n_blocks
    for (start, stop), (_, episode, frames, first_line, last_line) in zip(blocks, documented):
        assert stop - start == frames, episode
        # Data row r is file line r + 2 (the header is line 1).
        assert (start + 2, stop + 1) == (first_line, last_line), episode
    in_manifest = [tuple(e.labels["rows"]) for e in MANIFEST.episodes.values() if e.labels["file"] == file_name]
    assert blocks == in_manifest
    assert list(df.columns) == ["instance", "lefthand", "righthand", "trunk"]
    assert df.index.equals(pd.RangeIndex(len(df)))
    assert set(df["trunk"]) == set(VOCABULARY["trunk"])


@pytest.mark.realdata
def test_real_labels_row_range_is_one_episode(tum_dir):
    df = read_labels_csv(tum_dir / "labels_train.csv", rows=(1241, 2517))
    assert len(df) == 1276
    assert df.index.equals(pd.RangeIndex(1276))
    assert df["instance"].tolist() == list(range(1276))
    assert split_episodes(df) == [(0, 1276)]


# ---------------------------------------------------------------- labels: synthetic


def test_labels_columns_found_by_name_in_any_order(tmp_path):
    shuffled = [",".join(np.array(r.split(","))[[2, 0, 3, 1]]) for r in GOOD_ROWS]
    path = _labels_file(tmp_path, shuffled, header="righthand,instance,trunk,lefthand")
    df = read_labels_csv(path, vocabulary=VOCABULARY)
    assert list(df.columns) == ["instance", "lefthand", "righthand", "trunk"]
    assert df["instance"].dtype == np.int64
    assert df["instance"].tolist() == [0, 1, 2, 0, 1]
    assert df.loc[2, "lefthand"] == "TakingSomething"
    assert df.loc[0, "righthand"] == "CarryingWhileLocomoting"
    assert split_episodes(df) == [(0, 3), (3, 5)]


def test_labels_single_episode_file_and_row_selection(tmp_path):
    path = _labels_file(tmp_path, GOOD_ROWS[:3], newline_at_end=False)
    assert split_episodes(read_labels_csv(path)) == [(0, 3)]
    df = read_labels_csv(path, rows=(1, 3), streams=("trunk",))
    assert list(df.columns) == ["instance", "trunk"]
    assert df["instance"].tolist() == [1, 2]
    assert df.index.tolist() == [0, 1]


def test_labels_missing_column_names_missing_and_present(tmp_path):
    path = _labels_file(tmp_path, ["0,Reaching,StandingStill"], header="instance,lefthand,torso")
    with pytest.raises(DataFormatError) as info:
        read_labels_csv(path)
    message = str(info.value)
    assert info.value.line == 1
    assert "['righthand', 'trunk']" in message and "torso" in message and str(path) in message


@pytest.mark.parametrize(
    "row, text, message, line, column",
    [
        # A label outside the vocabulary: named, with the allowed ones.
        (3, "0,LoweringAnObject,Grabbing,StandingStill", r"'Grabbing'.*ReleasingGraspOfSomething", 5, "righthand"),
        (1, "1,Reaching,,StandingStill", "empty cell", 3, "righthand"),
        (2, "2.5,TakingSomething,TakingSomething,HumanWalkingProcess", "'2.5' is not an integer", 4, "instance"),
    ],
)
def test_labels_bad_cell_names_line_and_column(tmp_path, row, text, message, line, column):
    rows = list(GOOD_ROWS)
    rows[row] = text
    path = _labels_file(tmp_path, rows)
    with pytest.raises(DataFormatError, match=message) as info:
        read_labels_csv(path, vocabulary=VOCABULARY)
    assert (info.value.line, info.value.column) == (line, column)
    assert str(info.value).startswith(f"{path}, line {line}")


def test_labels_truncated_last_line(tmp_path):
    rows = [*GOOD_ROWS, "2,LoweringAnObj"]
    with pytest.raises(DataFormatError, match="found 2 fields.*last line.*truncated") as info:
        read_labels_csv(_labels_file(tmp_path, rows, newline_at_end=False))
    assert info.value.line == 7


def test_labels_blank_line_in_the_middle_is_an_error_at_the_end_is_not(tmp_path):
    ok = _labels_file(tmp_path, [*GOOD_ROWS, "", ""], name="ok.csv")
    assert len(read_labels_csv(ok)) == 5
    bad = _labels_file(tmp_path, [*GOOD_ROWS[:2], "", *GOOD_ROWS[2:]], name="bad.csv")
    with pytest.raises(DataFormatError, match="empty line") as info:
        read_labels_csv(bad)
    assert info.value.line == 4


def test_labels_rows_beyond_the_file_say_how_many_it_has(tmp_path):
    path = _labels_file(tmp_path, GOOD_ROWS)
    with pytest.raises(DataFormatError, match="only 5 data rows"):
        read_labels_csv(path, rows=(3, 9))
    with pytest.raises(DataFormatError, match="start <= stop"):
        read_labels_csv(path, rows=(4, 2))


def test_labels_empty_file(tmp_path):
    with pytest.raises(DataFormatError, match="empty") as info:
        read_labels_csv(_write(tmp_path / "labels.csv", []))
    assert info.value.line == 1


def test_split_episodes_rejects_a_skipped_or_repeated_frame(tmp_path):
    rows = list(GOOD_ROWS)
    rows[2] = "3,TakingSomething,TakingSomething,HumanWalkingProcess"
    df = read_labels_csv(_labels_file(tmp_path, rows))
    with pytest.raises(DataFormatError, match="instance 3 where 2 was expected") as info:
        split_episodes(df)
    assert info.value.line == 4 and str(info.value).startswith(str(tmp_path / "labels.csv"))


def test_split_episodes_line_numbers_follow_the_row_selection(tmp_path):
    rows = [*GOOD_ROWS, "2,LoweringAnObject,Reaching,StandingStill", "4,LoweringAnObject,Reaching,StandingStill"]
    df = read_labels_csv(_labels_file(tmp_path, rows), rows=(3, 7))
    with pytest.raises(DataFormatError) as info:
        split_episodes(df)
    assert info.value.line == 8  # data row 6 of the file


def test_split_episodes_rejects_a_block_not_starting_at_zero(tmp_path):
    df = read_labels_csv(_labels_file(tmp_path, GOOD_ROWS), rows=(1, 5))
    with pytest.raises(DataFormatError, match="expected 0") as info:
        split_episodes(df)
    assert info.value.line == 3


def test_split_episodes_of_a_plain_frame():
    df = pd.DataFrame({"instance": [0, 1, 0, 1, 2]})
    assert split_episodes(df) == [(0, 2), (2, 5)]
    assert split_episodes(df.iloc[:0]) == []


# ---------------------------------------------------------------- poses.csv


def _poses_values(n_frames, seed=0):
    return np.random.default_rng(seed).uniform(-2000, 2000, size=(n_frames, len(POSES_CSV_COLUMNS)))


def _poses_file(tmp_path, values, *, order=None, rename=None, name="poses.csv"):
    """A poses.csv with instance,time then the 84 columns, optionally permuted / renamed."""
    header = ["instance", "time", *POSES_CSV_COLUMNS]
    cells = [[str(i), f"{i * 0.04:.2f}", *(repr(float(v)) for v in row)] for i, row in enumerate(values)]
    order = list(range(len(header))) if order is None else order
    header = [rename.get(h, h) if rename else h for h in header]
    lines = [",".join(header[k] for k in order)] + [",".join(row[k] for k in order) for row in cells]
    return _write(tmp_path / name, lines)


def test_poses_constants():
    assert len(POSES_CSV_JOINTS) == 28 and len(set(POSES_CSV_JOINTS)) == 28
    assert len(POSES_CSV_COLUMNS) == 84
    assert POSES_CSV_COLUMNS[:4] == ("BECX", "BECY", "BECZ", "ULWX")
    assert POSES_CSV_COLUMNS[-3:] == ("FIRX", "FIRY", "FIRZ")
    assert POSES_CSV_JOINTS.index("OHW") == 7 and POSES_CSV_JOINTS.index("SBL") == 18


def test_poses_read_back_exactly_in_canonical_order_from_any_column_order(tmp_path):
    values = _poses_values(7)
    order = list(np.random.default_rng(1).permutation(86))
    df = read_poses_csv(_poses_file(tmp_path, values, order=order))
    assert list(df.columns) == list(POSES_CSV_COLUMNS)
    assert (df.dtypes == np.float64).all()
    np.testing.assert_array_equal(df.to_numpy(), values)
    assert df.index.equals(pd.RangeIndex(7))


def test_poses_rows_and_joint_subset(tmp_path):
    values = _poses_values(10)
    path = _poses_file(tmp_path, values)
    df = read_poses_csv(path, joints=["KO", "BEC"], rows=(2, 5))
    assert list(df.columns) == ["KOX", "KOY", "KOZ", "BECX", "BECY", "BECZ"]
    ko = POSES_CSV_COLUMNS.index("KOX")
    np.testing.assert_array_equal(df.to_numpy()[:, :3], values[2:5, ko : ko + 3])
    np.testing.assert_array_equal(df.to_numpy()[:, 3:], values[2:5, :3])
    assert df.index.tolist() == [0, 1, 2]
    with pytest.raises(DataFormatError, match="only 10 data rows"):
        read_poses_csv(path, rows=(5, 11))


def test_poses_renamed_column_is_named_with_a_close_match(tmp_path):
    path = _poses_file(tmp_path, _poses_values(2), rename={"SBLY": "SB.LY"})
    with pytest.raises(DataFormatError) as info:
        read_poses_csv(path)
    assert info.value.line == 1
    assert "SBLY (did you mean SB.LY?)" in str(info.value)


@pytest.mark.parametrize(
    "column, text, message",
    [
        ("KOZ", "12.5mm", "'12.5mm' is not a number"),
        ("BECX", "", "empty cell"),
        ("HARY", "nan", "'nan' is not a finite number"),
        ("HARY", "inf", "not a finite number"),
        ("FIRZ", "-Infinity", "not a finite number"),
    ],
)
def test_poses_bad_cell_names_line_column_and_text(tmp_path, column, text, message):
    path = _poses_file(tmp_path, _poses_values(4), order=list(np.random.default_rng(2).permutation(86)))
    lines = path.read_text().splitlines()
    cells = lines[2].split(",")
    cells[lines[0].split(",").index(column)] = text
    lines[2] = ",".join(cells)
    with pytest.raises(DataFormatError, match=message) as info:
        read_poses_csv(_write(path, lines))
    assert (info.value.line, info.value.column) == (3, column)


def test_poses_truncated_last_line(tmp_path):
    path = _poses_file(tmp_path, _poses_values(5))
    text = path.read_text()
    path.write_text(text[: len(text) - 300])  # cut into the last row
    with pytest.raises(DataFormatError, match="expected 86 values, found .*last line") as info:
        read_poses_csv(path)
    assert info.value.line == 6


def test_poses_unread_column_still_counts_for_truncation(tmp_path):
    # Dropping the trailing 'time' field of one row must be caught although 'time' is not returned.
    values = _poses_values(3)
    order = [*range(2, 86), 0, 1]
    path = _poses_file(tmp_path, values, order=order)
    lines = path.read_text().splitlines()
    lines[2] = lines[2].rsplit(",", 1)[0]
    with pytest.raises(DataFormatError, match="expected 86 values, found 85") as info:
        read_poses_csv(_write(path, lines))
    assert info.value.line == 3


def test_joint_columns():
    assert joint_columns(["A", "B"]) == ["AX", "AY", "AZ", "BX", "BY", "BZ"]


# ---------------------------------------------------------------- one definition of a line and a blank

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from pipeline.parsers import text as text_module  # noqa: E402
from pipeline.parsers.bvh_motion import _precise_parse, read_bvh_motion  # noqa: E402

#: Digits, signs and blanks, and every character some reader took for a line end or whitespace.
_ODD = "\x0c\x0b\r\x85\xa0\u2028\u2029\ufeff\x1c"
_TEXT = st.lists(st.sampled_from(list("0123456789  .-e\t\n\n") + list(_ODD) + ["nan", "1e999", "1 2\n"]),
                 max_size=40).map("".join)


def _outcome(read, *args):
    try:
        table = read(*args)
    except DataFormatError as exc:
        return "error", exc.line, exc.column, str(exc)
    frames = getattr(table, "frames", table)
    return "table", frames.shape, frames.tobytes(), getattr(table, "index_column", None)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=_TEXT, bom=st.booleans(), n_channels=st.integers(1, 3))
def test_the_headerless_readers_two_passes_agree_on_any_text(tmp_path, text, bom, n_channels):
    """The fast pass (numpy on the whole file) and the precise one (token by token) give the same
    table, or the same error, whatever the text: form feeds, a BOM, U+2028, lone carriage returns."""
    path = tmp_path / "m.bvh"
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8"))
    fast = _outcome(read_bvh_motion, path, n_channels)
    assert fast == _outcome(_precise_parse, path, n_channels, 1e7), text


def _token_by_token(lines, n_fields):
    """The definition, one token at a time: blanks split fields, a token holding any other
    whitespace is not a number, numbers are what numpy reads from one token; the first line of the
    wrong width is the error, else the first holding a non-number, else the first beyond bounds."""
    for number, line in enumerate(lines, start=1):  # field counts first (a truncated line is the usual error)
        if len(text_module.split_fields(line, None)) != n_fields:
            return "error", number
    rows = []
    for number, line in enumerate(lines, start=1):
        tokens = text_module.split_fields(line, None)
        for token in tokens:
            if text_module.blank_hint(token) or text_module._loadtxt_or_none([token], None, None) is None:
                return "error", number
        rows.append([float(text_module._loadtxt_or_none([t], None, None)[0, 0]) for t in tokens])
    table = np.array(rows, dtype=np.float64).reshape(len(lines), n_fields)
    bad = ~(np.abs(table) <= text_module.MAX_ABS_VALUE)
    if bad.any():
        return "error", int(np.argwhere(bad)[0][0]) + 1
    return "table", table.tobytes()


@settings(max_examples=200, deadline=None)
@given(text=_TEXT, n_fields=st.integers(1, 3))
def test_numeric_tables_read_lines_and_blanks_by_one_definition(text, n_fields):
    """parse_float_table (numpy on every line at once, then a search for the bad cell) reads what
    the definition reads, token by token, on the lines split_lines makes of any text."""
    lines = text_module.split_lines(text)
    try:
        got = "table", text_module.parse_float_table("f.txt", lines, first_line=1, n_fields=n_fields).tobytes()
    except DataFormatError as exc:
        got = "error", exc.line
    assert got == _token_by_token(lines, n_fields), (text, lines)


@pytest.mark.parametrize("text, lines", [
    ("a\r\nb\n", ["a", "b"]), ("a\rb\n", ["a\rb"]), ("a\x0cb\u2028c\n\n", ["a\x0cb\u2028c", ""]), ("a\r", ["a"]),
    ("", []),
])
def test_only_a_newline_ends_a_line(text, lines):
    assert text_module.split_lines(text) == lines


def test_a_text_file_larger_than_the_bound_is_refused_by_name_and_size_before_it_is_read(tmp_path, monkeypatch):
    from pipeline.parsers.labels import read_labels_csv as read_labels

    big = tmp_path / "labels.csv"
    with open(big, "wb") as fh:  # sparse: 6 GB on the file system, nothing written
        fh.truncate(6 * 10**9)
    read = []
    monkeypatch.setattr(type(big), "read_bytes", lambda self: read.append(self) or b"")
    for reader in (lambda p: read_labels(p, streams=("lefthand",), vocabulary=VOCABULARY),
                   lambda p: read_bvh_motion(p, 3)):
        with pytest.raises(DataFormatError, match=r"the file is 6,000,000,000 bytes, more than the 536,870,912") as err:
            reader(big)
        assert str(big) in str(err.value)
    assert read == []


def test_running_out_of_memory_while_reading_names_the_file(tmp_path, monkeypatch):
    path = _write(tmp_path / "labels.csv", [HEADER, *GOOD_ROWS])

    def no_memory(self):
        raise MemoryError()

    monkeypatch.setattr(type(path), "read_bytes", no_memory)
    with pytest.raises(DataFormatError, match="out of memory reading this file") as err:
        read_labels_csv(path, streams=("lefthand",), vocabulary=VOCABULARY)
    assert str(path) in str(err.value)
