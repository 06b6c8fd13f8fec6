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


@pytest.mark.parametrize("status,marker", [("success", ""), ("labels_only", " · [labels only: no motion]"),
                                           ("failed", " · [failed]"), ("timeout", " · [timed out]"),
                                           ("data_error", " · [data error]")])
def test_child_name_marks_everything_but_a_success(status, marker):
    rec = {"episode": "0-0", "segmenter": "pca_bic_gmm", "status": status}
    assert track.child_name(rec) == "0-0 · pca_bic_gmm" + marker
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
    assert series == {"similarity_at_tolerance": {0: 0.1, 1: pytest.approx(0.2)},
                      "similarity_at_tolerance.optimal": {0: 0.1, 1: pytest.approx(0.2)},
                      "similarity_at_tolerance.greedy_reference": {0: 0.2, 1: pytest.approx(0.3)}}
    with_reading = {"rule": "optimal", "reading": "averaged", "curve": [
        {"tolerance": 0, "similarity": 0.5, "rule": "optimal", "reading": "averaged"},
        {"tolerance": 0, "similarity": 0.4, "rule": "optimal", "reading": "both_ends"}]}
    assert track.curve_series(with_reading) == {"similarity_at_tolerance.averaged.optimal": {0: 0.5},
                                                "similarity_at_tolerance": {0: 0.5},
                                                "similarity_at_tolerance.both_ends.optimal": {0: 0.4}}


def test_headline_counts_statuses_and_averages_successes_only():
    recs = [{"status": "success", "similarity": 0.5, "n_segments": 10},
            {"status": "success", "similarity": 0.7, "n_segments": 20},
            {"status": "labels_only", "n_reference": 50},
            {"status": "timeout"}, {"status": "data_error"}]
    head = track.headline_metrics(recs)
    assert head["n_episodes"] == 5 and head["n_success"] == 2 and head["n_failed"] == 2 and head["n_labels_only"] == 1
    assert head["mean.similarity"] == pytest.approx(0.6) and head["mean.n_segments"] == 15
    assert "mean.n_reference" not in head                     # labels-only rows do not enter the means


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
