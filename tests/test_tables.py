"""The Fig. 13 table: paper values, row building, writers, and the reference columns on real labels."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from evaluation.matching import match_segments
from evaluation.segments import Segments, reference_segments
from evaluation.tables import (
    QUANTITY_COLUMNS,
    TableSettings,
    build_fig13_table,
    fig13_row,
    load_paper_fig13,
)
from pipeline.errors import DataFormatError
from pipeline.stages.report import write_table_csv, write_table_markdown
from pipeline.manifest import load_manifest

PAPER_EPISODES = ["0-0", "0-2", "0-11", "0-12"]
SETTINGS = TableSettings(streams="union", min_length=3, tolerance=4, rule="optimal")


def test_paper_values_are_fig13():
    paper = load_paper_fig13()
    assert list(paper.index) == PAPER_EPISODES
    assert paper.loc["0-0"].to_dict() | {"mean_offset": 0} == {
        "frames": 1241, "pca_dims": 8, "cumulative_ratio": 0.995, "basis_skills": 72,
        "reference_segments": 100, "short_segments": 26, "similar": 67, "similarity_percent": 90.54,
        "mean_offset": 0,
    }
    assert paper.loc["0-2", "mean_offset"] == 3.24 and math.isnan(paper.loc["0-0", "mean_offset"])
    assert paper.reference_segments.tolist() == [100, 56, 97, 54]
    assert paper.short_segments.tolist() == [26, 7, 12, 5]


def write_paper(tmp_path, body: str):
    path = tmp_path / "paper.csv"
    path.write_text("# comment\n" + ",".join(("episode",) + QUANTITY_COLUMNS) + "\n" + body)
    return path


def test_paper_file_with_inconsistent_similarity_is_rejected_with_its_line(tmp_path):
    path = write_paper(tmp_path, "0-0,1241,8,0.995,72,100,26,67,90.54,\n0-2,957,7,0.98,52,56,7,44,95.00,3.24\n")
    with pytest.raises(DataFormatError, match=r"line 4.*similarity_percent.*89\.796"):
        load_paper_fig13(path)


def test_paper_file_without_a_column_is_rejected(tmp_path):
    path = tmp_path / "paper.csv"
    path.write_text("episode,frames\n0-0,1241\n")
    with pytest.raises(DataFormatError, match="missing columns"):
        load_paper_fig13(path)


def test_table_puts_paper_beside_ours_with_differences():
    rows = [
        {"episode": "0-2", "frames": 957, "reference_segments": 56, "short_segments": 7, "similar": 40,
         "similarity_percent": 100 * 40 / 49, "note": "labels only"},
        {"episode": "9-9", "frames": 10},
    ]
    t = build_fig13_table(rows)
    assert t.episode.tolist() == ["0-2", "9-9"]
    r = t.iloc[0]
    assert (r.similar, r.paper_similar, r.diff_similar) == (40, 44, -4)
    assert r.diff_similarity_percent == pytest.approx(100 * 40 / 49 - 89.79)
    assert math.isnan(r.basis_skills) and r.paper_basis_skills == 52 and math.isnan(r.diff_basis_skills)
    assert (r.status, r.note) == ("partial", "labels only")
    assert math.isnan(t.iloc[1].paper_frames)  # not a paper episode


def test_unknown_row_keys_are_rejected():
    with pytest.raises(ValueError, match="similarity_pct"):
        build_fig13_table([{"episode": "0-0", "similarity_pct": 90}])


def test_row_from_reference_and_match():
    labels = pd.DataFrame({"a": list("xxxxyzzzzzwwww")})  # runs 4, 1, 5, 4 frames
    ref = reference_segments(labels, "a", min_length=3)
    skills = Segments([0, 5, 10], [5, 10, 14])
    m = match_segments(ref.kept, skills, tolerance=1)
    row = fig13_row("0-2", ref, m, pca_dims=7, cumulative_ratio=0.98)
    assert row["reference_segments"] == 4 and row["short_segments"] == 1 and row["frames"] == 14
    # kept [0,4) [5,10) [10,14): [0,4)-[0,5) off by 1, the others exact -> 3 of 3
    assert row["similar"] == 3 and row["similarity_percent"] == 100.0 and row["basis_skills"] == 3
    assert row["mean_offset"] == pytest.approx((0.5 + 0 + 0) / 3)
    t = build_fig13_table([row])
    assert t.status.iloc[0] == "complete"
    with pytest.raises(ValueError, match="reference.kept"):
        fig13_row("0-2", ref, match_segments(ref.all, skills, 1))


def test_writers_are_readable_and_atomic(tmp_path):
    rows = [{"episode": "0-2", "frames": 957, "similarity_percent": 100 * 44 / 49, "note": "labels only"}]
    t = build_fig13_table(rows)
    csv = write_table_csv(t, tmp_path / "out" / "fig13.csv", SETTINGS)
    back = pd.read_csv(csv, dtype={"episode": str}, keep_default_na=False, na_values=[""])
    assert back.similarity_percent.iloc[0] == pytest.approx(100 * 44 / 49)
    assert back[["streams", "min_length", "tolerance", "rule"]].iloc[0].tolist() == ["union", 3, 4, "optimal"]
    md = write_table_markdown(t, tmp_path / "out" / "fig13.md", SETTINGS).read_text()
    assert md.splitlines()[0] == (
        "Fig. 13 reproduction. reference streams: union; short = shorter than 3 frames; "
        "tolerance: 4 frames; matching rule: optimal."
    )
    line = next(l for l in md.splitlines() if l.startswith("| similarity %"))
    assert line == "| similarity % | 89.80 | 89.79 | +0.01 |"
    assert next(l for l in md.splitlines() if l.startswith("| basis skills")) == "| basis skills |  | 52 |  |"
    assert "- 0-2 (partial): labels only" in md
    # rewriting replaces the file and leaves no temporary file behind
    write_table_markdown(t, tmp_path / "out" / "fig13.md", SETTINGS)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["fig13.csv", "fig13.md"]


# -- the reference columns on the real labels ---------------------------------------------------------


@pytest.fixture(scope="module")
def paper_labels(tum_dir) -> dict[str, pd.DataFrame]:
    manifest = load_manifest("tum_kitchen")
    files: dict[str, pd.DataFrame] = {}
    out = {}
    for ep in PAPER_EPISODES:
        ref = manifest.episode(ep).labels
        if ref["file"] not in files:
            files[ref["file"]] = pd.read_csv(tum_dir / ref["file"])
        start, stop = ref["rows"]
        out[ep] = files[ref["file"]].iloc[start:stop].reset_index(drop=True)
    return out


@pytest.mark.realdata
def test_reference_columns_on_real_labels(paper_labels):
    rows = [fig13_row(ep, reference_segments(labels, "union", min_length=3), note="labels only")
            for ep, labels in paper_labels.items()]
    t = build_fig13_table(rows).set_index("episode")
    assert t.frames.tolist() == [1241, 957, 1810, 1135]
    assert t.diff_frames.tolist() == [0, 0, -1, -1]  # the paper counts one more frame for 0-11, 0-12
    assert t.reference_segments.tolist() == [101, 56, 99, 56]
    assert t.short_segments.tolist() == [14, 7, 11, 5]
    assert t.diff_reference_segments.tolist() == [1, 0, 2, 2]
    assert t.diff_short_segments.tolist() == [-12, 0, -1, 0]
    assert (t.status == "partial").all()


@pytest.mark.realdata
def test_union_segments_are_the_frames_where_any_stream_changes(paper_labels):
    # An independent count: 1 + the number of frames whose label differs from the previous one
    # in at least one stream; and short ones by run length.
    for ep, labels in paper_labels.items():
        streams = labels[["lefthand", "righthand", "trunk"]]
        change = streams.ne(streams.shift()).any(axis=1).to_numpy()
        starts = np.flatnonzero(change)
        lengths = np.diff(np.r_[starts, len(labels)])
        ref = reference_segments(labels, "union", min_length=3)
        assert (len(ref.all), ref.n_short) == (len(starts), int((lengths < 3).sum())), ep


@pytest.mark.realdata
def test_single_hand_segments_match_the_condensed_label_files(paper_labels, tum_dir):
    # The condensed files (one line per run of one hand's label, from a different repository)
    # must list exactly our per-hand segments' labels.
    for ep, labels in paper_labels.items():
        for hand in ("lefthand", "righthand"):
            condensed = (tum_dir / "condensed" / f"{hand}-{ep}-condensed.csv").read_text().split()
            ref = reference_segments(labels, hand, min_length=1)
            assert [l[0] for l in ref.all.labels] == condensed, (ep, hand)


# -- readings and chance level in the table -----------------------------------------------------------


def test_readings_table_shows_every_reading_beside_its_chance_level():
    from evaluation.tables import CHANCE_COLUMNS, format_table_markdown, reading_columns

    chance = {}
    for k, reading in enumerate(("both_ends", "averaged", "start_points")):
        c = reading_columns(reading)
        chance.update({c["ours"]: 42.5 + k, c["uniform"]: 30.0, c["mean"]: 31.25, c["low"]: 25.0,
                       c["high"]: 37.5, c["lift"]: 11.25 + k, c["p_value"]: 0.000999})
    t = build_fig13_table([{"episode": "0-0", "similarity_percent": 42.5, **chance}])
    assert set(CHANCE_COLUMNS) <= set(t.columns)
    settings = TableSettings("union", 3, 4, "optimal", reading="both_ends", chance_draws=1000)
    md = format_table_markdown(t, settings)
    assert "headline reading of similar: both_ends; random control: at least 1000 draws" in md.splitlines()[0]
    assert "| 0-0 | **both_ends** (headline) | 42.50 | 30.00 | 31.25 | [25.00, 37.50] | +11.25 | 0.0010 |" in md
    assert "| 0-0 | averaged | 43.50 | 30.00 | 31.25 | [25.00, 37.50] | +12.25 | 0.0010 |" in md
    assert "| 0-0 | start_points | 44.50 |" in md
    # Without chance columns, no second table (the paper-only layout is unchanged).
    assert "reading" not in format_table_markdown(build_fig13_table([{"episode": "0-0"}]), SETTINGS)


def test_report_rows_carry_the_evaluate_stage_controls():
    # From the evaluate stage's record to the report's table, without the CLI.
    from conftest import compose_config
    from omegaconf import OmegaConf

    from evaluation.tables import format_table_markdown, reading_columns
    from pipeline.stages.evaluate import evaluate_segmentation, reference_columns
    from pipeline.stages.report import fig13_rows, results_frame

    lengths = np.random.default_rng(0).integers(1, 20, 50)
    labels = pd.DataFrame({"a": np.repeat(np.arange(len(lengths)) % 2, lengths)})
    ref = reference_segments(labels, "a", 3)
    n = ref.all.n_frames
    cfg = compose_config().matching
    OmegaConf.update(cfg, "chance.draws", 100)
    record = {"dataset": "tum_kitchen", "episode": "0-0", "segmenter": "x", "status": "success", "frames": n,
              "n_segments": n // 6, **reference_columns(ref),
              **evaluate_segmentation(ref, Segments.from_boundaries(np.arange(6, n, 6), n), cfg)}
    row = fig13_rows([record])[0]
    c = reading_columns("averaged")
    assert row[c["ours"]] == pytest.approx(100 * record["similarity_averaged"])
    assert row[c["mean"]] == pytest.approx(100 * record["random_similarity_averaged_mean"])
    assert row[c["p_value"]] == record["similarity_averaged_p_value"]
    assert row["covering_p_value"] == record["covering_p_value"] and row["random_hausdorff_mean"] is not None
    md = format_table_markdown(build_fig13_table([row]), TableSettings("union", 3, 4, "optimal", "both_ends", 100))
    assert md.count("| 0-0 |") == 3 + 4  # three readings; F1, covering, Hausdorff, count difference
    assert record["count_difference"] == len(Segments.from_boundaries(np.arange(6, n, 6), n)) - len(ref.all)
    assert f"| 0-0 | segments predicted - reference | {record['count_difference']} |  |" in md
    line = next(l for l in md.splitlines() if l.startswith("| 0-0 | covering |"))
    assert line.split(" | ")[2] == f"{record['covering']:.3f}"
    assert "| 0-0 | Hausdorff distance (frames) |" in md
    results = results_frame([record])
    for col in ("reading", "similarity_start_points", "uniform_similarity", "random_similarity_mean",
                "similarity_lift", "similarity_p_value", "random_covering_se", "boundary_f1_p_value"):
        assert results[col].notna().all(), col


def test_evaluation_does_not_import_the_pipeline():
    # The evaluation package is usable (and testable) without the harness around it.
    import subprocess
    import sys

    code = ("import sys, evaluation.tables, evaluation.controls, evaluation.matching, evaluation.metrics; "
            "print(sorted(m for m in sys.modules if m == 'pipeline' or m.startswith('pipeline.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_counts_are_written_as_integers_and_missing_ones_stay_blank(tmp_path):
    from evaluation.tables import TableSettings, build_fig13_table
    from pipeline.stages.report import results_frame

    rows = [{"episode": "0-0", "frames": 1241, "pca_dims": 3, "cumulative_ratio": 0.96, "basis_skills": 47,
             "reference_segments": 101, "short_segments": 14, "similar": 5, "similarity_percent": 5.75,
             "mean_offset": 1.5},
            {"episode": "0-2", "frames": 957, "reference_segments": 56, "short_segments": 7, "note": "no motion"}]
    path = write_table_csv(build_fig13_table(rows), tmp_path / "t.csv", TableSettings("union", 3, 4, "optimal"))
    table = path.read_text().splitlines()
    header = table[0].split(",")
    first = dict(zip(header, table[1].split(",")))
    second = dict(zip(header, table[2].split(",")))
    assert first["frames"] == "1241" and first["paper_frames"] == "1241" and first["diff_frames"] == "0"
    assert first["basis_skills"] == "47" and first["diff_basis_skills"] == "-25"
    assert first["cumulative_ratio"] == "0.96" and first["mean_offset"] == "1.5"
    assert second["pca_dims"] == "" and second["reference_segments"] == "56"
    recs = [{"dataset": "d", "episode": "0-0", "status": "success", "frames": 1241, "n_segments": 47.0,
             "n_similar": 5, "similarity": 0.0575},
            {"dataset": "d", "episode": "0-2", "status": "labels_only", "frames": 957}]
    csv = results_frame(recs).to_csv(index=False).splitlines()
    cols = csv[0].split(",")
    assert dict(zip(cols, csv[1].split(",")))["n_segments"] == "47"
    assert dict(zip(cols, csv[2].split(",")))["n_segments"] == ""
    assert dict(zip(cols, csv[1].split(",")))["similarity"] == "0.0575"


def test_table_title_names_the_dataset_when_it_is_not_the_papers():
    from evaluation.tables import format_table_markdown

    row = {"episode": "x", "frames": 10}
    tum = format_table_markdown(build_fig13_table([row]), TableSettings("union", 3, 4, "optimal", dataset="tum_kitchen"))
    other = format_table_markdown(build_fig13_table([row]), TableSettings("union", 3, 4, "optimal", dataset="mocap6"))
    assert tum.startswith("Fig. 13 reproduction. ")
    assert other.startswith("A Fig. 13-style table of mocap6 ") and "Fig. 13 reproduction" not in other
