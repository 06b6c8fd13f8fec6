"""What the MLflow UI shows, as pure functions: run names, curves, headline, the HTML report; and how it is sent."""

from __future__ import annotations

import base64
import logging

import pytest

from pipeline.stages import tracking as track
from pipeline.stages.report_html import markdown_to_html

PNG = base64.b64decode(b"iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNkYPhfDwAChwGA60e6kgAAAABJRU5ErkJggg==")


def test_invocation_name_says_what_differs_and_hides_plumbing():
    name = track.invocation_name("fig13", ["matching.tolerance=3", "hydra.searchpath=[file:///x]", "progress=false",
                                           "cache_dir=/tmp/c", "dataset.mirror=/m", "+segmenter.tol=1e-4"])
    assert name == "fig13 matching.tolerance=3 +segmenter.tol=1e-4"
    assert track.invocation_name("fig13", []) == "fig13"
    # The experiment is named once; what a sweeper goes through, and the variant, are what differ.
    assert track.invocation_name("ablation_tolerance", ["experiment=ablation_tolerance"]) == "ablation_tolerance"
    sweep = ["experiment=compare_segmenters", "hydra.sweeper.params.segmenter='pca_bic_gmm,uniform'",
             "hydra.launcher.n_jobs=2", "experiment.variant=default,init:kmeans", "progress_log=x"]
    assert track.invocation_name("compare_segmenters", sweep) == (
        "compare_segmenters hydra.sweeper.params.segmenter='pca_bic_gmm,uniform' experiment.variant=default,init:kmeans "
        "progress_log=x")
    assert len(track.invocation_name("fig13", [f"segmenter.x{i}={'9' * 40}" for i in range(20)])) <= 250


@pytest.mark.parametrize("status,marker", [("success", ""), ("labels_only", "[labels only: no motion] "),
                                           ("failed", "[failed] "), ("timeout", "[timed out] "),
                                           ("data_error", "[data error] ")])
def test_child_name_marks_everything_but_a_success(status, marker):
    rec = {"episode": "0-0", "segmenter": "pca_bic_gmm", "status": status}
    assert track.child_name(rec) == marker + "0-0 · pca_bic_gmm"
    mlflow_status = track.STATUS_DISPLAY[status][0]
    assert (mlflow_status == "FINISHED") == (status == "success")


def test_child_name_names_the_setting_of_a_sweep_job():
    rec = {"episode": "0-0", "segmenter": "pca_bic_gmm", "status": "success"}
    assert track.child_name(rec, ["segmenter.reg_covar=1", "progress=false"]) == "0-0 · pca_bic_gmm · segmenter.reg_covar=1"
    assert track.child_name({**rec, "variant": "fixed_d8"}, ["experiment.variant=fixed_d8"]) == "0-0 · pca_bic_gmm · fixed_d8"


def test_curve_series_gives_one_curve_per_rule_and_the_headline():
    rec = {"rule": "optimal", "curve": [
        {"tolerance": t, "similarity": s, "rule": r} for r, base in (("optimal", 0.1), ("greedy_reference", 0.2))
        for t, s in ((0, base), (1, base + 0.1))]}
    series = track.curve_series(rec)
    # Step = the tolerance in frames, value in percent as in the reports, under curve/.
    assert series == {"curve/similarity": {0: 10.0, 1: 20.0},
                      "curve/similarity.optimal": {0: 10.0, 1: 20.0},
                      "curve/similarity.greedy_reference": {0: 20.0, 1: 30.0}}
    with_reading = {"rule": "optimal", "reading": "averaged", "curve": [
        {"tolerance": 0, "similarity": 0.5, "rule": "optimal", "reading": "averaged"},
        {"tolerance": 0, "similarity": 0.4, "rule": "optimal", "reading": "both_ends"}]}
    assert track.curve_series(with_reading) == {"curve/similarity.averaged.optimal": {0: 50.0},
                                                "curve/similarity": {0: 50.0},
                                                "curve/similarity.both_ends.optimal": {0: 40.0}}
    # The headline curve's chance level and p-value beside it, in the same section and units.
    chance = {"rule": "optimal", "curve": [{"tolerance": 3, "similarity": 0.5, "rule": "optimal",
                                            "uniform_similarity": 0.25, "random_similarity_mean": 0.123456,
                                            "similarity_p_value": 0.0123456}]}
    assert track.curve_series(chance) == {"curve/similarity": {3: 50.0}, "curve/similarity.optimal": {3: 50.0},
                                          "curve/similarity.chance.uniform": {3: 25.0},
                                          "curve/similarity.chance.mean": {3: 12.35},
                                          "curve/similarity.p_value": {3: 0.01235}}


def test_headline_counts_statuses_and_averages_successes_only():
    recs = [{"status": "success", "similarity": 0.5, "n_segments": 10},
            {"status": "success", "similarity": 0.7, "n_segments": 20},
            {"status": "labels_only", "n_reference": 50},
            {"status": "timeout"}, {"status": "data_error"}]
    head = track.headline_metrics(recs)
    assert head["n_episodes"] == 5 and head["n_success"] == 2 and head["n_failed"] == 2 and head["n_labels_only"] == 1
    # One key per quantity: a parent's mean sits in its children's column, in percent like them.
    assert head["similarity"] == pytest.approx(60.0) and head["n_segments"] == 15
    assert "n_reference" not in head                          # labels-only rows do not enter the means


def test_html_report_renders_tables_and_inlines_only_its_own_figures(tmp_path):
    (tmp_path / "episodes").mkdir()
    (tmp_path / "episodes" / "t.png").write_bytes(PNG)
    (tmp_path.parent / "outside.png").write_bytes(PNG)
    md = ("# fig13\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n![timeline](episodes/t.png)\n\n"
          "![missing](episodes/none.png)\n\n![outside](../outside.png)\n")
    page = markdown_to_html(md, tmp_path, "t")
    assert "<table>" in page and "<td>1</td>" in page
    assert page.count('src="data:image/png;base64,') == 1
    assert 'src="episodes/none.png"' in page and 'src="../outside.png"' in page   # left as links, never read


def test_a_sweep_job_is_named_by_the_keys_the_sweep_varies(monkeypatch):
    from omegaconf import OmegaConf

    from pipeline.hydra_callbacks import SWEEP_KEYS_ENV, swept_keys

    cfg = OmegaConf.create({"hydra": {"sweeper": {"params": {"experiment.variant": "a,b"}},
                                      "overrides": {"task": ["segmenter.step=20,30", "dataset.episodes=[0-0,0-2]",
                                                             "segmenter=toy"]}}})
    assert swept_keys(cfg) == ["experiment.variant", "segmenter.step"]
    monkeypatch.setenv(SWEEP_KEYS_ENV, "experiment.variant,segmenter.step")
    assert track.swept_overrides(["segmenter=toy", "segmenter.step=20", "dataset.episodes=[0-0,0-2]"]) == [
        "segmenter.step=20"]
    monkeypatch.delenv(SWEEP_KEYS_ENV)
    assert track.swept_overrides(["a=1"]) == ["a=1"]


def test_run_params_leave_out_the_placeholders_of_renamed_keys(tmp_path):
    from conftest import compose_config
    from pipeline.validation import apply_renamed_keys

    cfg = apply_renamed_keys(compose_config("segmenter=hmm", "segmenter.n_components=3", f"cache_dir={tmp_path}",
                                            "tracking=none", f"report.dir={tmp_path}", f"report.study_results={tmp_path}",
                                            f"report.tuning_results={tmp_path}"))
    params = track.run_params(cfg)
    assert params["segmenter.pca_components"] == 3
    assert "segmenter.n_components" not in params and "dataset.cache_dir" not in params
    assert "renamed" not in params.values()


def test_one_log_call_sends_everything_in_as_few_batches_as_mlflow_allows(tmp_path, capfd):
    """A run's params, metrics, curves and tags go in one request when they fit (a remote server
    pays a round trip per request), and in several, none lost, when they pass MLflow's limits
    (1000 entities, 100 params, 100 tags per batch). The new store is made without MLflow's INFO
    lines on its schema ("Creating initial MLflow database tables...", alembic's migrations)."""
    from pipeline.mlflow_client import Tracker

    tracker = Tracker(f"sqlite:///{tmp_path / 'mlflow.db'}", "t")
    err = capfd.readouterr().err
    assert "database tables" not in err and "alembic" not in err, err
    calls = []
    real = tracker.client.log_batch
    tracker.client.log_batch = lambda run_id, **kw: (calls.append({k: len(v) for k, v in kw.items()}),
                                                      real(run_id, **kw))[1]
    small = tracker.start_run("small")
    tracker.log(small, params={"a": 1}, metrics={"m": 0.5, "nan": float("nan"), "text": "x"}, tags={"t": "v", "e": ""},
                series={"curve": {0: 0.1, 1: 0.2, 2: float("inf")}})
    assert calls == [{"metrics": 3, "params": 1, "tags": 1}]
    hist = tracker.client.get_metric_history(small, "curve")
    assert sorted((m.step, m.value) for m in hist) == [(0, 0.1), (1, 0.2)]

    calls.clear()
    big = tracker.start_run("big")
    tracker.log(big, params={f"p{i}": i for i in range(101)}, tags={f"t{i}": i for i in range(101)},
                series={"s": {i: float(i) for i in range(1001)}})
    assert len(calls) == 2, calls  # 1203 entities: the fewest batches MLflow takes
    assert all(c["params"] <= 100 and c["tags"] <= 100 and sum(c.values()) <= 1000 for c in calls), calls
    assert sum(c["metrics"] for c in calls) == 1001 and sum(c["params"] for c in calls) == 101
    run = tracker.client.get_run(big)
    assert len(run.data.params) == 101 and sum(k[1:].isdigit() for k in run.data.tags) == 101
    assert len(tracker.client.get_metric_history(big, "s")) == 1001
    tracker.log(big)  # nothing to log: no request
    assert len(calls) == 2

    # Artifacts: a run folder's own regular files; no hidden marker, no link followed (a file or
    # folder linked into the run folder is not the run's, and was copied into the store).
    outside = tmp_path / "outside"
    (outside / "deep").mkdir(parents=True)
    (outside / "secret.txt").write_text("not the run's\n")
    (outside / "deep" / "key.txt").write_text("not the run's\n")
    ep = tmp_path / "episode"
    ep.mkdir()
    (ep / "timeline.png").write_bytes(PNG)
    (ep / ".tumbench-written").write_text("timeline.png\n")
    (ep / "notes.txt").symlink_to(outside / "secret.txt")
    (ep / "more").symlink_to(outside / "deep", target_is_directory=True)
    tracker.log_artifact(small, ep, "episode")
    tracker.log_artifact(small, ep / "notes.txt", "episode")
    assert [a.path for a in tracker.client.list_artifacts(small, "episode")] == ["episode/timeline.png"]



@pytest.mark.parametrize("mlflow_level,shown", [(logging.INFO, False), (logging.DEBUG, True)])
def test_schema_lines_are_held_back_unless_mlflow_logs_at_debug(mlflow_level, shown):
    """MLFLOW_LOGGING_LEVEL=DEBUG (someone looking into the store) shows them; the level is restored after."""
    from pipeline.mlflow_client import SCHEMA_LOGGERS, _quiet_schema_logs

    mlflow_log = logging.getLogger("mlflow")
    level = mlflow_log.level
    mlflow_log.setLevel(mlflow_level)
    try:
        before = [logging.getLogger(name).level for name in SCHEMA_LOGGERS]
        with _quiet_schema_logs():
            assert logging.getLogger("mlflow.store.db.utils").isEnabledFor(logging.INFO) is shown
        assert [logging.getLogger(name).level for name in SCHEMA_LOGGERS] == before
    finally:
        mlflow_log.setLevel(level)


def test_mlflow_values_are_in_the_units_of_the_reports():
    from evaluation.metrics.registry import METRICS, mlflow_value

    sim, hd, runtime = METRICS["similarity"], METRICS["hausdorff"], METRICS["runtime_s"]
    assert mlflow_value(sim, "ours", 0.24137931) == 24.14           # a fraction in percent, 2 decimals
    assert mlflow_value(sim, "lift", -0.0912) == -9.12               # a lift in points
    assert mlflow_value(sim, "p_value", 0.024975) == 0.02498         # a p-value is a probability
    assert mlflow_value(hd, "mean", 32.2817) == 32.28 and mlflow_value(runtime, "ours", 0.12345) == 0.12
    rec = {"similarity": 0.5, "random_similarity_mean": 0.25, "similarity_lift": 0.25, "similarity_p_value": 0.001,
           "n_segments": 7, "status": "success", "cached": True}
    assert track.record_metrics(rec) == {"similarity": 50.0, "similarity/chance.mean": 25.0, "similarity/lift": 25.0,
                                         "similarity/p_value": 0.001, "n_segments": 7}


def test_shared_views_open_the_runs_table_on_the_headline():
    """MLflow 3 keeps a shared view of the runs table as the experiment tag
    mlflow.sharedViewState.<key> (a JSON state; its UI opens it with ?viewStateShareKey=<key>)."""
    import json

    views = track.shared_views()
    assert set(views) == {f"mlflow.sharedViewState.{k}" for k in (track.VIEW_RUNS, track.VIEW_BY_SEGMENTER,
                                                                   track.VIEW_CURVES)}
    envelope = json.loads(views[f"mlflow.sharedViewState.{track.VIEW_RUNS}"])
    assert envelope["name"] == "tumbench: headline" and isinstance(envelope["createdAt"], int)
    runs = json.loads(envelope["state"])
    assert runs["selectedColumns"][:3] == ["metrics.`similarity`", "metrics.`similarity/chance.mean`",
                                           "metrics.`similarity/lift`"]
    assert runs["runsHiddenMode"] == "SHOW_ALL"
    from evaluation.metrics.registry import mlflow_keys

    logged = set(mlflow_keys().values())
    assert all(c[len("metrics.`"):-1] in logged for c in runs["selectedColumns"] if c.startswith("metrics."))
    grouped = json.loads(json.loads(views[f"mlflow.sharedViewState.{track.VIEW_BY_SEGMENTER}"])["state"])
    assert grouped["groupBy"]["groupByKeys"] == [{"mode": "tag", "groupByData": "segmenter"}]
    assert all(len(v) <= track.NOTE_MAX for v in views.values())


def test_a_parent_curve_is_the_mean_of_its_successful_childrens():
    def rec(status, sim):
        return {"status": status, "rule": "optimal", "curve": [
            {"tolerance": t, "similarity": sim + t / 10, "rule": "optimal", "similarity_p_value": 0.5} for t in (0, 1)]}

    curves = track.mean_curves([rec("success", 0.1), rec("success", 0.3), rec("failed", 0.9)])
    assert curves["curve/similarity"] == {0: 20.0, 1: 30.0} and curves["curve/similarity.p_value"] == {0: 0.5, 1: 0.5}
    assert track.mean_curves([rec("labels_only", 0.2)]) == {}


def test_ui_links_open_model_training_mode_on_the_runs_and_the_run():
    lines = track.ui_links("sqlite:////w/mlflow.db", "3", "abc")
    assert lines[0] == "mlflow:  sqlite:////w/mlflow.db  (parent run abc)"
    assert "mlflow ui --backend-store-uri sqlite:////w/mlflow.db" in lines[1]
    assert any(line.endswith("http://127.0.0.1:5000/#/experiments/3/runs?workflowType=machine_learning"
                             "&viewStateShareKey=tumbench") for line in lines)
    assert lines[-1].endswith("http://127.0.0.1:5000/#/experiments/3/runs/abc?workflowType=machine_learning")
    served = track.ui_links("http://10.0.0.2:5000/", "3", "abc")
    assert not any("mlflow ui" in line for line in served)
    assert served[-1].endswith("http://10.0.0.2:5000/#/experiments/3/runs/abc?workflowType=machine_learning")
    assert track.ui_links("sqlite:////w/mlflow.db", None, "abc") == ["mlflow:  sqlite:////w/mlflow.db  (parent run abc)"]


def test_machine_paths_are_tags_not_params():
    params, tags = track.split_machine_params({"dataset.mirror": "/home/me/data", "dataset.episodes": "[0-0]",
                                               "segmenter.n_dims": 4, "cache_dir": "~/c"})
    assert params == {"dataset.episodes": "[0-0]", "segmenter.n_dims": 4}
    assert tags == {"path.dataset.mirror": "/home/me/data", "path.cache_dir": "~/c"}


def test_a_sweep_description_shows_no_dead_links_and_fits_mlflow(tmp_path):
    md = "# s\n\nPer-job reports: [runs/](runs/). Site: [x](https://e.org).\n\n![mean rank](ranks.png)\n"
    note = track.sweep_note(md)
    assert "runs/" in note and "](runs/)" not in note and "[x](https://e.org)" in note
    assert "figure: mean rank" in note and "](ranks.png)" not in note
    long = track.sweep_note("| a |\n" * 5000)
    assert len(long) <= track.NOTE_MAX and long.endswith("report/index.html)")
    (tmp_path / "runs").mkdir()
    (tmp_path / "t.csv").write_text("a\n")
    page = markdown_to_html("[runs/](runs/) [t](t.csv) [gone](gone.csv) [w](https://e.org)", tmp_path, "t")
    assert '<a href="t.csv">t</a>' in page and '<a href="https://e.org">w</a>' in page
    assert 'href="runs/"' not in page and 'href="gone.csv"' not in page and "runs/" in page


def test_sweep_metrics_are_per_segmenter_means_over_successes():
    import pandas as pd

    frame = pd.DataFrame({"segmenter": ["a", "a", "b", "b"], "status": ["success", "success", "success", "failed"],
                          "similarity": [0.5, 0.3, 0.2, None], "covering": [0.5, 0.5, 0.1, None]})
    out = track.sweep_metrics(frame)
    assert out["by_segmenter/a/similarity"] == 40.0 and out["by_segmenter/b/similarity"] == 20.0
    assert out["by_segmenter/b/covering"] == 10.0 and out["n_records"] == 4
    assert track.sweep_metrics(None) == {}  # a user's aggregate kind that writes no sweep_results.csv


def test_the_fig13_description_is_one_row_per_episode():
    rows = track.episode_table([
        {"dataset": "tum_kitchen", "episode": "0-0", "segmenter": "pca_bic_gmm", "status": "success", "n_dims": 8,
         "n_components": 9, "n_similar": 5, "n_reference": 87, "similarity": 0.0575, "random_similarity_mean": 0.0651,
         "similarity_lift": -0.0076, "similarity_p_value": 0.77},
        {"dataset": "tum_kitchen", "episode": "0-2", "segmenter": "pca_bic_gmm", "status": "labels_only"}], 4)
    assert rows[2].count("|") == 12 and len(rows) == 6
    assert rows[4] == "| tum_kitchen/0-0 | pca_bic_gmm | success | 8 | 9 | 5/87 | 5.75 | 90.54 | 6.51 | -0.76 | 0.77 |"
    assert rows[5].startswith("| tum_kitchen/0-2 | pca_bic_gmm | labels_only |") and "| 89.79 |" in rows[5]
