"""The pure functions of the report, the sweep's aggregate and tracking, on records made here
(no CLI, no fit): the slow end-to-end tests check the wiring only."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from evaluation.metrics.registry import METRICS, leaderboard_columns, mlflow_keys
from pipeline.errors import ConfigError
from pipeline.records import read_records, result_columns, results_frame, write_records
from pipeline.stages import aggregate
from pipeline.stages.report import fig13_rows, headline_curves, report_heading
from pipeline.stages.tracking import headline_metrics


def _rec(episode, segmenter, similarity, *, status="success", dataset="d", p=0.5, variant=None, overrides=()):
    rec = {"dataset": dataset, "episode": episode, "segmenter": segmenter, "status": status,
           "variant": variant, "overrides": list(overrides), "frames": 100, "n_reference_all": 12,
           "n_reference_short": 2, "n_reference": 10}
    if status == "success":
        rec.update(similarity=similarity, n_similar=int(10 * similarity), n_segments=8, boundary_f1=similarity / 2,
                   covering=0.5, count_difference=-4, runtime_s=1.0, uniform_similarity=0.1,
                   random_similarity_mean=0.2, similarity_lift=similarity - 0.2, similarity_p_value=p,
                   boundary_f1_lift=0.0, covering_lift=0.1)
    return rec


def test_records_round_trip_and_results_columns(tmp_path):
    recs = [_rec("e1", "a", 0.5), {**_rec("e2", "a", None, status="labels_only"), "error": "no motion"}]
    recs[0]["nan_metric"] = float("nan")
    write_records(tmp_path / "records.jsonl", recs)
    back = read_records(tmp_path / "records.jsonl")
    assert back[0]["similarity"] == 0.5 and back[0]["nan_metric"] is None and back[1]["error"] == "no motion"
    frame = results_frame(back)
    assert list(frame.columns) == list(result_columns())
    assert "count_difference" in frame and frame["count_difference"].tolist()[0] == -4
    assert str(frame["n_segments"].dtype) == "Int64"  # a count, blank where missing
    # An integer field of the record (not a metric) too: the labels-only row lacks it, and the
    # CSV still says 0, not 0.0.
    recs[0]["chance_seed"] = 0
    assert results_frame(recs).to_csv(index=False).splitlines()[1].split(",")[list(frame.columns).index("chance_seed")] == "0"


def test_leaderboard_means_over_successes_and_ranks_failures_last():
    frame = results_frame([_rec("e1", "a", 0.8, p=0.01), _rec("e2", "a", 0.4, p=0.2),
                           _rec("e1", "b", 0.6), _rec("e2", "b", None, status="failed"),
                           _rec("e3", "b", None, status="labels_only")])
    board = aggregate.leaderboard(frame).set_index("segmenter")
    assert board.loc["a", "similarity"] == pytest.approx(0.6) and board.loc["a", "mean_rank"] == 1.0
    assert board.loc["b", "similarity"] == pytest.approx(0.6) and board.loc["b", "mean_rank"] == 2.0
    assert board.loc["b", "failed"] == 1 and board.loc["b", "episodes"] == 2  # labels_only left out
    assert board.loc["a", "p_below_0.05"] == 1
    assert set(leaderboard_columns()) <= set(board.columns) and "count_difference" in board


def test_leaderboard_markdown_shows_percent_in_eight_columns_and_oracles_apart():
    """The Markdown table is for reading: similarity, chance and lift in percent and points (as in
    every other report), eight columns (the CSV keeps them all), the oracle baselines (which read
    the reference segmentation) in a block of their own, failures beside the name. A record
    without the oracle flag (an older run's) is a method; pandas is not asked to downcast it."""
    import warnings

    recs = [_rec("e1", "a", 0.8, p=0.01), _rec("e2", "a", 0.4), _rec("e1", "b", 0.6), _rec("e2", "b", None, status="failed"),
            {**_rec("e1", "uniform", 0.5), "oracle": True}, {**_rec("e2", "uniform", 0.3), "oracle": True}]
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # pandas' FutureWarning on downcasting a filled object column
        board = aggregate.leaderboard(results_frame(recs))
    lines = aggregate.leaderboard_markdown(board)
    tables = [i for i, line in enumerate(lines) if line.startswith("| segmenter |")]
    assert lines[0] == "### d (2 episodes)" and len(tables) == 2
    assert lines[tables[0]].count("|") - 1 == 8 == len(aggregate.LEADERBOARD_HEADER)
    assert "similarity %" in lines[tables[0]] and "lift (points)" in lines[tables[0]]
    assert lines[tables[0] + 2] == "| a | 60.00 | 20.00 | +40.00 | 1 of 2 | 0.300 | 8 (10) | 1.00 |"
    assert lines[tables[0] + 3].endswith("| 2.50 |") and lines[tables[0] + 3].startswith("| b (1 failed) | 60.00 |")
    assert lines[tables[1] - 2].startswith("Oracle baselines") and lines[tables[1] + 2].startswith("| uniform | 40.00 |")
    assert not any("uniform" in line for line in lines[:tables[1]])


@pytest.mark.parametrize("datasets,expected", [
    ({"mocap6": ["13_29", "13_30"]}, "2 segmenters (a, uniform) on mocap6 13_29, 13_30."),
    ({"tum_kitchen": ["0-0"], "mocap6": [str(i) for i in range(6)], "robot_demos": [str(i) for i in range(18)]},
     "2 segmenters (a, uniform) on tum_kitchen 0-0, mocap6 (6 episodes) and robot_demos (18 episodes)."),
])
def test_a_leaderboard_says_what_ran_not_what_the_experiment_describes(datasets, expected):
    recs = [_rec(ep, seg, 0.5, dataset=ds) for seg in ("a", "uniform") for ds, eps in datasets.items() for ep in eps]
    recs += [_rec("0-1", seg, None, status="labels_only", dataset="tum_kitchen") for seg in ("a", "uniform")]
    assert aggregate.ran_description(results_frame(recs)) == expected[:-1] + "; 1 episode without motion (labels only) left out."


@pytest.mark.parametrize("settings,variants,factors", [
    # the PCA-range ablation: the lower bound, the upper bound, a fixed D'
    (["lower_0.80", "lower_0.90", "upper_0.99", "upper_0.999", "fixed_d2", "fixed_d16"],
     {"lower_0.80": {"segmenter.ratio_range": [0.8, 1.0]}, "lower_0.90": {"segmenter.ratio_range": [0.9, 1.0]},
      "upper_0.99": {"segmenter.ratio_range": [0.9, 0.99]}, "upper_0.999": {"segmenter.ratio_range": [0.9, 0.999]},
      "fixed_d2": {"segmenter.n_dims": [2]}, "fixed_d16": {"segmenter.n_dims": [16]}},
     [("lower bound of segmenter.ratio_range", [0.8, 0.9]), ("upper bound of segmenter.ratio_range", [0.99, 0.999]),
      ("segmenter.n_dims", [2.0, 16.0])]),
    # without the variants: the numbers in the names, else the settings in order
    (["tau_2", "tau_4", "init_kmeans", "init_random"], None,
     [("tau", [2.0, 4.0]), ("init", [None, None])]),
    # an ad-hoc sweep (settings are overrides), and settings that share their factor with none
    (["segmenter.step=20", "segmenter.step=30", "default", "init:kmeans"], None,
     [("segmenter.step", [20.0, 30.0]), ("setting", [None, None])]),
])
def test_ablation_factors_group_settings_and_find_their_axis(settings, variants, factors):
    got = aggregate.ablation_factors(settings, variants)
    assert [(xlabel, [x for _, x in members]) for _, xlabel, members in got] == factors
    assert sorted(s for _, _, members in got for s, _ in members) == sorted(settings)  # each setting once


def test_markdown_cells_write_counts_as_counts_and_escape_separators():
    df = pd.DataFrame({"n_segments": [47.0, np.nan], "similarity": [1.0, 0.25], "error": ["a|b\nc", None]})
    text = aggregate._markdown(df)
    assert text.splitlines()[2] == "| 47 | 1.000 | a\\|b c |"
    assert text.splitlines()[3] == "|  | 0.250 |  |"


def test_sweep_settings_come_from_the_variant_or_the_differing_overrides(tmp_path):
    for job, rec in enumerate([_rec("e1", "a", 0.5, overrides=["segmenter=a", "seed=0"]),
                               _rec("e1", "b", 0.5, overrides=["segmenter=b", "seed=0"]),
                               _rec("e1", "b", 0.5, variant="fixed_d8", overrides=["seed=0"])]):
        (tmp_path / str(job)).mkdir()
        write_records(tmp_path / str(job) / "records.jsonl", [rec])
    frame = aggregate.load_sweep_records(tmp_path)
    assert frame["setting"].tolist() == ["segmenter=a", "segmenter=b", "fixed_d8"]
    assert frame["job"].tolist() == ["0", "1", "2"]


def test_a_job_folder_another_sweep_made_is_left_out_of_the_aggregate(tmp_path, caplog):
    """A runs/<n> copied in from another sweep became a row of this sweep's tables."""
    import json

    for job, (sweep, sim) in enumerate([("s1", 0.5), ("s1", 0.4), ("other", 0.99)]):
        (tmp_path / str(job)).mkdir()
        write_records(tmp_path / str(job) / "records.jsonl", [_rec("e1", "a", sim, overrides=[f"seed={job}"])])
        (tmp_path / str(job) / "run.json").write_text(json.dumps({"sweep_id": sweep}))
    frame = aggregate.load_sweep_records(tmp_path, "s1")
    assert frame["job"].tolist() == ["0", "1"] and "were not made by this sweep" in caplog.text
    assert aggregate.load_sweep_records(tmp_path)["job"].tolist() == ["0", "1", "2"]  # no id: every job


def _config(kind=None):
    exp = {"name": "x", "description": ""}
    if kind is not None:
        exp["aggregate"] = {"kind": kind}
    return OmegaConf.create({"experiment": exp, "matching": {"tolerance": 4}})


def test_experiment_kinds_are_declared_and_an_unknown_one_is_an_error():
    assert aggregate.aggregate_kind(_config()) is aggregate.AGGREGATE_KINDS["ablation"]
    assert aggregate.aggregate_kind(_config("leaderboard")) is aggregate.AGGREGATE_KINDS["leaderboard"]
    assert aggregate.aggregate_kind(_config("pipeline.stages.study.aggregate_study")).__name__ == "aggregate_study"
    with pytest.raises(ConfigError, match=r"experiment.aggregate.kind: got 'nope'; known kinds: ablation, "
                                          r"leaderboard, study"):
        aggregate.aggregate_kind(_config("nope"))
    with pytest.raises(ConfigError, match="cannot be imported"):
        aggregate.aggregate_kind(_config("no.such.module"))


def test_ablation_and_leaderboard_aggregates_write_their_tables(tmp_path):
    jobs = tmp_path / "runs"
    for job, rec in enumerate([_rec("e1", "a", 0.5, variant="v1"), _rec("e1", "a", 0.7, variant="v2")]):
        (jobs / str(job)).mkdir(parents=True)
        write_records(jobs / str(job) / "records.jsonl", [rec])
    out = aggregate.aggregate_sweep(tmp_path, "s1", _config("ablation"))
    text = (out / "index.md").read_text()
    assert "## Results per setting (tolerance 4 frames)" in text and "| v2 | e1 |" in text
    assert "count_difference" in text.splitlines()[text.splitlines().index("## Results per setting (tolerance 4 frames)") + 2]
    assert (out / "ablation.png").exists() and (out / "sweep_results.csv").exists()
    out = aggregate.aggregate_sweep(tmp_path, "s2", _config("leaderboard"))
    text = (out / "index.md").read_text()
    assert (out / "leaderboard.csv").exists() and "## Leaderboard" in text
    assert "\nWhat ran: 1 segmenter (a) on d e1.\n" in text  # from the records, as in every sweep table
    assert aggregate.aggregate_sweep(tmp_path / "empty", "s3", _config()) is None


def test_fig13_rows_from_records():
    rows = fig13_rows([_rec("e1", "a", 0.5), {**_rec("e2", "a", None, status="labels_only"), "error": "no motion"},
                       {"dataset": "d", "episode": "e3", "status": "data_error", "error": "bad file"}])
    assert rows[0]["similarity_percent"] == 50.0 and rows[0]["basis_skills"] == 8 and rows[0]["note"] == ""
    assert rows[0]["count_difference"] == -4
    assert rows[1]["note"] == "no motion" and "similarity_percent" not in rows[1]
    assert rows[2] == {"episode": "e3", "note": "bad file"}


def test_report_heading_says_when_the_data_is_not_the_experiments():
    cfg = OmegaConf.create({"experiment": {"name": "fig13", "description": "Fig. 13",
                                           "episodes": {"tum_kitchen": ["0-0"]}}, "dataset": {}})
    assert report_heading(cfg, [{"dataset": "tum_kitchen"}])[0] == "# fig13 on tum_kitchen"
    assert report_heading(cfg, [{"dataset": "mocap6"}])[0] == "# fig13 settings on mocap6"


def test_headline_curves_keep_the_configured_reading():
    curves = pd.DataFrame({"reading": ["both_ends", "averaged", None], "similarity": [1, 2, 3]})
    cfg = OmegaConf.create({"matching": {"reading": "both_ends"}})
    assert headline_curves(curves, cfg)["similarity"].tolist() == [1, 3]


def test_headline_metrics_average_every_registered_metric_over_successes():
    head = headline_metrics([_rec("e1", "a", 0.8), _rec("e2", "a", 0.4), _rec("e3", "a", None, status="timeout")])
    assert (head["n_success"], head["n_failed"], head["n_episodes"]) == (2, 1, 3)
    assert head["similarity"] == pytest.approx(60.0) and head["count_difference"] == -4
    keys = mlflow_keys()
    assert keys["count_difference"] == "count_difference"
    # Controls under their metric's key, sorting right after it.
    assert keys["random_boundary_f1_se"] == "boundary_f1/chance.se" and keys["similarity_lift"] == "similarity/lift"
    assert len(set(keys.values())) == len(keys)
    assert all(METRICS[f].mlflow_key for f in keys if f in METRICS)
    assert not any(math.isnan(v) for v in head.values())


def test_validation_refuses_an_unknown_kind_before_any_work():
    from conftest import compose_config

    from pipeline.validation import validate_config

    cfg = compose_config("experiment=compare_segmenters", "experiment.aggregate.kind=nope", "cache_dir=.cache/x",
                         "hydra.mode=RUN")
    with pytest.raises(ConfigError, match="experiment.aggregate.kind: got 'nope'; known kinds"):
        validate_config(cfg)


def test_job_records_come_in_the_sweeps_job_order(tmp_path):
    from pipeline.records import job_records_paths

    for name in ("10", "2", "0", "1", "extra"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "records.jsonl").write_text("")
    assert [p.parent.name for p in job_records_paths(tmp_path)] == ["0", "1", "2", "10", "extra"]


@pytest.mark.parametrize("figures", [True, False])
def test_episode_files_keep_the_segmentation_with_or_without_figures(tmp_path, figures):
    """report.figures=false leaves out the drawings, never the segments and reference CSVs."""
    from types import SimpleNamespace

    from evaluation.segments import ReferenceSegments, Segments
    from pipeline.stages.report import _episode_files
    from pipeline.stages.runner import EpisodeOutcome

    ref = Segments.from_boundaries([30, 60], 100)
    outcome = EpisodeOutcome({"dataset": "d", "episode": "e", "segmenter": "s", "matched_pairs": [[0, 0]]},
                             episode=SimpleNamespace(fps=25.0, has_motion=False),
                             reference=ReferenceSegments(ref, ref, "union", 3),
                             predicted=Segments.from_boundaries([28, 70], 100))
    written = _episode_files(outcome, tmp_path, dpi=40, figures=figures)
    names = sorted(p.name for p in written)
    assert {"segments.csv", "reference.csv"} <= set(names)
    assert ("timeline.png" in names) is figures
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == names
    segments = pd.read_csv(tmp_path / "segments.csv")
    assert len(segments) == 3 and segments.loc[0, "matched_reference"] == 0
