"""The harness end to end, through the `tumbench` command, with a segmenter defined only here.

Each test runs the real CLI in a temporary folder (the run folders under outputs/ and multirun/,
mlflow.db and the stage cache land there), on the real episode 0-0 from the data mirror.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pandas as pd
import pytest

import preloaded
from harness_utils import command, make_toy_project, quiet_base, run_folder, run_tumbench, sweep_folder

pytestmark = pytest.mark.slow


def _records(path: Path) -> list[dict]:
    return [json.loads(l) for l in path.read_text().splitlines() if l.strip()]


def _client(uri: str):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=uri)


def _runs(uri: str, experiment: str):
    c = _client(uri)
    exp = c.get_experiment_by_name(experiment)
    assert exp is not None, f"no MLflow experiment {experiment!r}"
    return c.search_runs([exp.experiment_id], max_results=1000)


@pytest.fixture()
def project(tmp_path):
    make_toy_project(tmp_path)
    return tmp_path


def test_fig13_end_to_end_reports_and_mlflow(project, data_mirror):
    out = run_tumbench(project, ["segmenter=toy"], mirror=data_mirror, mlflow=True, figures=True)
    rep = run_folder(out)
    assert rep.parent == project / "outputs" / "fig13" and not (project / "reports").exists()
    for name in ("index.md", "table.csv", "table.md", "records.jsonl", "results.csv", "config.yaml",
                 "similarity_vs_tolerance.png", "episodes/tum_kitchen_0-0/timeline.png",
                 "episodes/tum_kitchen_0-0/segments.csv"):
        assert (rep / name).exists(), name
    assert str(rep / "index.md") in out.stdout and "mlflow" in out.stdout
    recs = {r["episode"]: r for r in _records(rep / "records.jsonl")}
    assert recs["0-0"]["status"] == "success"
    assert recs["0-0"]["n_segments"] == len(range(20, 1241, 20)) + 1
    for ep in ("0-2", "0-11", "0-12"):
        assert recs[ep]["status"] == "labels_only" and "poses_" in recs[ep]["error"]
    for r in recs.values():  # every record carries parameters, data checksum, status
        assert r["segmenter_params"]["step"] == 20 and r["data_checksum"] and r["status"]
    table = pd.read_csv(rep / "table.csv")
    assert table.set_index("episode").loc["0-2", "reference_segments"] == 56
    assert table.set_index("episode").loc["0-2", "paper_reference_segments"] == 56
    # MLflow: one parent, one child per episode, children point at the parent; the episode that
    # was segmented is FINISHED, the labels-only ones are not shown as successes.
    runs = _runs(f"sqlite:///{project / 'mlflow.db'}", "tumbench/fig13")
    parents = [r for r in runs if r.data.tags.get("tumbench.kind") == "parent"]
    children = [r for r in runs if r.data.tags.get("tumbench.kind") == "child"]
    assert len(parents) == 1 and len(children) == 4
    assert {r.data.tags["mlflow.parentRunId"] for r in children} == {parents[0].info.run_id}
    assert {r.data.tags["episode"]: r.info.status for r in children} == {
        "0-0": "FINISHED", "0-2": "KILLED", "0-11": "KILLED", "0-12": "KILLED"}
    assert parents[0].info.status == "FINISHED"
    child00 = next(r for r in children if r.data.tags["episode"] == "0-0")
    assert child00.data.params["segmenter.step"] == "20"
    assert child00.data.metrics["similarity"] == pytest.approx(100 * recs["0-0"]["similarity"], abs=0.005)
    assert "mlflow.source.git.commit" in parents[0].data.tags and "version.numpy" in parents[0].data.tags
    hist = _client(f"sqlite:///{project / 'mlflow.db'}").get_metric_history(child00.info.run_id, "curve/similarity")
    assert sorted(m.step for m in hist) == list(range(11))
    # Chance level: in the record, MLflow and both tables.
    r00 = recs["0-0"]
    # In MLflow under the metric's own key, in percent (points for the lift); a p-value as it is.
    for key, logged, scale in (("uniform_similarity", "similarity/chance.uniform", 100),
                               ("random_similarity_mean", "similarity/chance.mean", 100),
                               ("random_similarity_low", "similarity/chance.low", 100),
                               ("random_similarity_high", "similarity/chance.high", 100),
                               ("similarity_lift", "similarity/lift", 100), ("similarity_averaged", "similarity_averaged", 100),
                               ("similarity_p_value", "similarity/p_value", 1), ("covering_p_value", "covering/p_value", 1)):
        assert r00[key] is not None, key
        assert child00.data.metrics[logged] == pytest.approx(scale * r00[key], rel=1e-3, abs=0.005), key
    hist = _client(f"sqlite:///{project / 'mlflow.db'}").get_metric_history(child00.info.run_id,
                                                                           "curve/similarity.chance.mean")
    assert sorted(m.step for m in hist) == list(range(11))
    md = (rep / "table.md").read_text()
    assert "| 0-0 | **both_ends** (headline) |" in md and "| 0-0 | start_points |" in md
    assert table.set_index("episode").loc["0-0", "p_value_both_ends"] == pytest.approx(r00["similarity_p_value"])


def test_tolerance_ablation_reuses_fits_and_rerun_is_identical(project, data_mirror, tmp_path_factory):
    log = project / "fits.log"
    env = {"TOY_FIT_LOG": str(log)}
    out = run_tumbench(project, ["segmenter=toy"], mirror=data_mirror, extra_env=env)
    first = (run_folder(out) / "table.csv").read_bytes()
    assert log.read_text().split() == ["20"]
    out = run_tumbench(project, ["segmenter=toy", "experiment=ablation_tolerance"],
                       mirror=data_mirror, extra_env=env)
    assert log.read_text().split() == ["20"], "the tolerance ablation refit a segmentation"
    rep = run_folder(out)
    curve = pd.read_csv(rep / "tolerance_curve.csv")
    assert sorted(curve["tolerance"].unique()) == list(range(11))
    assert set(curve["rule"]) == {"optimal", "greedy_reference", "greedy_nearest", "many_to_one", "ruptures"}
    rec = next(r for r in _records(rep / "records.jsonl") if r["episode"] == "0-0")
    assert rec["cached"] is True
    # Determinism: a fresh folder (no cache) and a fresh process (another hash seed) give the
    # identical table.
    other = tmp_path_factory.mktemp("again")
    make_toy_project(other)
    again = run_tumbench(other, ["segmenter=toy"], mirror=data_mirror, fresh=True)
    assert (run_folder(again) / "table.csv").read_bytes() == first


def test_failing_segmenter_is_recorded_and_run_goes_on(project, data_mirror):
    out = run_tumbench(project, ["segmenter=toy", "segmenter.fail=true"], mirror=data_mirror)
    recs = {r["episode"]: r for r in _records(run_folder(out) / "records.jsonl")}
    assert recs["0-0"]["status"] == "failed" and "told to fail" in recs["0-0"]["error"]
    assert recs["0-2"]["status"] == "labels_only"
    assert "1 failed" in out.stdout


def test_timeout_is_recorded(project, data_mirror):
    out = run_tumbench(project, ["segmenter=toy", "segmenter.sleep_s=30", "segment_timeout_s=1",
                                 "dataset.episodes=[0-0]"], mirror=data_mirror, check=False)
    assert out.returncode == 1, "a run whose every episode timed out must exit non-zero"
    rec = _records(run_folder(out) / "records.jsonl")[0]
    assert rec["status"] == "timeout" and rec["runtime_s"] < 20


def _sweep_children(uri, experiment):
    runs = _runs(uri, experiment)
    sweeps = [r for r in runs if r.data.tags.get("tumbench.kind") == "sweep"]
    children = [r for r in runs if r.data.tags.get("tumbench.kind") == "child"]
    return runs, sweeps, children


@pytest.mark.slow(cost_s=24)
def test_joblib_multirun_logs_every_child(project, data_mirror):
    out = run_tumbench(project, ["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "segmenter=toy",
                                 "segmenter.step=20,30", "dataset.episodes=[0-0,0-2]"], mirror=data_mirror, mlflow=True)
    runs, sweeps, children = _sweep_children(f"sqlite:///{project / 'mlflow.db'}", "tumbench/fig13")
    assert len(sweeps) == 1 and len(children) == 4  # 2 jobs x 2 episodes
    assert {c.data.tags["mlflow.parentRunId"] for c in children} == {sweeps[0].info.run_id}
    assert sorted(c.data.params["segmenter.step"] for c in children) == ["20", "20", "30", "30"]
    assert sorted((c.data.tags["episode"], c.info.status) for c in children) == [
        ("0-0", "FINISHED"), ("0-0", "FINISHED"), ("0-2", "KILLED"), ("0-2", "KILLED")]  # 0-2: labels only
    # Children of a sweep are named by episode and setting, so the UI tells them apart.
    assert sorted(c.info.run_name for c in children if c.data.tags["episode"] == "0-0") == [
        "0-0 · toy · segmenter.step=20", "0-0 · toy · segmenter.step=30"]
    assert sweeps[0].info.status == "FINISHED" and sweeps[0].info.run_name.endswith("(sweep)")
    # The sweep parent's page: the aggregate as its description (no dead links), what it swept
    # as params, per-segmenter means as metrics, and a report page with its figures.
    sweep = sweeps[0]
    note = sweep.data.tags["mlflow.note.content"]
    assert note.startswith("# fig13") and "](runs/)" not in note and "](" not in note.split("https://")[0], note[:300]
    assert sweep.data.params["segmenter.step"] == "20,30" and "dataset.episodes" in sweep.data.params
    assert sweep.data.metrics["by_segmenter/toy/similarity"] == pytest.approx(
        100 * pd.read_csv(sweep_folder(out) / "sweep_results.csv").query("status == 'success'")["similarity"].mean(),
        abs=0.005)
    arts = [a.path for a in _client(f"sqlite:///{project / 'mlflow.db'}").list_artifacts(sweep.info.run_id, "report")]
    assert "report/index.html" in arts and "report/index.md" in arts, arts
    assert "by segmenter: http://127.0.0.1:5000/#/experiments/" in out.stdout
    agg_dir = sweep_folder(out)  # the sweep's own folder: multirun/fig13/<sweep>/, jobs under runs/
    assert agg_dir.parent == project / "multirun" / "fig13" and not (project / "reports").exists()
    assert sorted(p.name for p in (agg_dir / "runs").iterdir()) == ["0", "1"]
    agg = pd.read_csv(agg_dir / "sweep_results.csv")
    assert len(agg) == 4 and agg["job"].nunique() == 2
    assert sorted(set(agg["setting"])) == ["segmenter.step=20", "segmenter.step=30"]
    # The launcher decides where a job runs, not what it computes: a plain run gives the same numbers.
    plain = run_tumbench(project, ["segmenter=toy", "segmenter.step=20", "dataset.episodes=[0-0,0-2]"],
                         mirror=data_mirror)
    single = pd.read_csv(run_folder(plain) / "results.csv").set_index("episode")
    swept = agg[agg["setting"] == "segmenter.step=20"].set_index("episode")
    for col in ("n_segments", "n_similar", "similarity", "boundary_f1", "covering"):
        assert swept.loc["0-0", col] == single.loc["0-0", col], col


@pytest.mark.slow(cost_s=12)
def test_submitit_local_multirun(project, data_mirror):
    run_tumbench(project, ["-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10",
                           "segmenter=toy", "segmenter.step=25", "dataset.episodes=[0-0]"], mirror=data_mirror, mlflow=True)
    runs, sweeps, children = _sweep_children(f"sqlite:///{project / 'mlflow.db'}", "tumbench/fig13")
    assert len(sweeps) == 1 and len(children) == 1
    assert children[0].data.params["segmenter.step"] == "25"
    assert children[0].info.status == "FINISHED"


@pytest.mark.slow(cost_s=14)
def test_killed_sweep_resumes_without_refitting(project, data_mirror):
    """kill -9 in the middle of a sweep; the rerun refits only what had not finished, and no run
    stays RUNNING."""
    log = project / "fits.log"
    args = ["-m", "segmenter=toy", "segmenter.step=10,20,30,40", "segmenter.sleep_s=0.5", "dataset.episodes=[0-0]"]
    env = dict(os.environ, PYTHONPATH=str(project), TUMBENCH_DATA_MIRROR=str(data_mirror), TOY_FIT_LOG=str(log))
    base = quiet_base(project, args, mlflow=True)
    proc = preloaded.start(command(base, args), cwd=project, env=env, capture=False, start_new_session=True)
    cache = project / ".cache" / "segment"
    deadline = time.time() + 240
    while time.time() < deadline and len(list(cache.glob("*.npz"))) < 2:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(cache.glob("*.npz")))
    assert 2 <= done_before < 4, "the sweep was not killed mid-way"
    fitted_before = log.read_text().split()
    run_tumbench(project, args, mirror=data_mirror, extra_env={"TOY_FIT_LOG": str(log)}, mlflow=True)
    fitted_after = log.read_text().split()[len(fitted_before):]
    assert len(fitted_after) == 4 - done_before, (fitted_before, fitted_after)
    assert not set(fitted_after) & set(fitted_before[:done_before])
    assert not list(cache.glob("*.tmp")) and not list(cache.glob(".*.tmp"))
    runs = _runs(f"sqlite:///{project / 'mlflow.db'}", "tumbench/fig13")
    assert not [r for r in runs if r.info.status == "RUNNING"]
    assert any(r.info.status == "KILLED" for r in runs)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rest(url: str, endpoint: str, payload: dict | None = None, **query) -> dict:
    """One call of MLflow's REST API (what the UI itself calls): GET with a query, or POST JSON."""
    import urllib.parse

    full = f"{url}/api/2.0/mlflow/{endpoint}" + (f"?{urllib.parse.urlencode(query)}" if query else "")
    data = None if payload is None else json.dumps(payload).encode()
    req = urllib.request.Request(full, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as resp:
        return json.loads(resp.read() or b"{}")


@pytest.mark.slow(cost_s=19)
def test_real_mlflow_server(project, data_mirror):
    """What a researcher sees in the MLflow UI, read back through the server's REST API: the
    experiment opens on its runs and says what it is; runs are named by what differs; the
    parent has the headline and the Fig. 13 table; MLflow's own source tags; no empty tags; a
    labels-only episode does not look like a success; one curve per matching rule; the report
    as a page MLflow renders."""
    port = _free_port()
    mlflow_exe = Path(sys.executable).parent / "mlflow"
    server = subprocess.Popen(
        [str(mlflow_exe), "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "1",
         "--backend-store-uri", f"sqlite:///{project / 'server.db'}", "--artifacts-destination", str(project / "art")],
        cwd=project, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        # A tracking server only: without MLflow's job runner (GenAI evaluation jobs, trace
        # roll-ups), which starts about eight more Python processes that tumbench never uses.
        env=dict(os.environ, MLFLOW_SERVER_ENABLE_JOB_EXECUTION="false"))
    try:
        url = f"http://127.0.0.1:{port}"
        deadline = time.time() + 120
        while True:
            try:
                urllib.request.urlopen(url + "/health", timeout=2)
                break
            except OSError:
                if time.time() > deadline or server.poll() is not None:
                    pytest.fail("mlflow server did not start")
                time.sleep(0.5)
        out = run_tumbench(project, ["segmenter=toy", f"tracking.uri={url}", "dataset.episodes=[0-0,0-2]",
                                     "segmenter.step=25", "matching.curve_rules=[optimal,greedy_reference]"],
                           mirror=data_mirror, figures=True)
        assert not (project / "mlflow.db").exists(), "the local store was used instead of the server"

        exp = _rest(url, "experiments/get-by-name", experiment_name="tumbench/fig13")["experiment"]
        exp_tags = {t["key"]: t["value"] for t in exp.get("tags", [])}
        assert exp_tags["mlflow.experimentKind"] == "custom_model_development"
        assert "Fig. 13" in exp_tags["mlflow.note.content"]
        runs = _rest(url, "runs/search", {"experiment_ids": [exp["experiment_id"]], "max_results": 100})["runs"]
        assert len(runs) == 3
        by_name = {r["info"]["run_name"]: r for r in runs}
        tags = {n: {t["key"]: t["value"] for t in r["data"].get("tags", [])} for n, r in by_name.items()}
        parent_name = next(n for n, t in tags.items() if "mlflow.parentRunId" not in t)
        assert parent_name.startswith("fig13 ") and "segmenter.step=25" in parent_name, parent_name
        assert "hydra.searchpath" not in parent_name and "progress" not in parent_name
        assert set(by_name) == {parent_name, "0-0 · toy", "[labels only: no motion] 0-2 · toy"}, set(by_name)
        for name, t in tags.items():
            assert t["mlflow.source.git.commit"] and not t["mlflow.source.git.commit"].endswith("-dirty"), name
            assert t["mlflow.source.name"] == "tumbench experiment=fig13" and t["mlflow.user"], name
            assert all(v != "" for v in t.values()), f"{name}: empty tags {[k for k, v in t.items() if v == '']}"
        assert by_name["0-0 · toy"]["info"]["status"] == "FINISHED"
        assert by_name["[labels only: no motion] 0-2 · toy"]["info"]["status"] == "KILLED"
        # The runs table opens on the headline: the shared views are experiment tags.
        view = json.loads(json.loads(exp_tags["mlflow.sharedViewState.tumbench"])["state"])
        assert view["selectedColumns"][0] == "metrics.`similarity`"
        assert "mlflow.sharedViewState.tumbench-by-segmenter" in exp_tags
        assert f"#/experiments/{exp['experiment_id']}/runs?workflowType=machine_learning&viewStateShareKey=tumbench" in out.stdout
        # No machine path among the params (they differ between machines for one setting): tags.
        params = {p["key"]: p["value"] for p in by_name["0-0 · toy"]["data"].get("params", [])}
        assert not [k for k, v in params.items() if v.startswith("/")], params
        assert tags["0-0 · toy"]["path.dataset.mirror"] == str(data_mirror)

        parent = by_name[parent_name]
        metrics = {m["key"]: m["value"] for m in parent["data"]["metrics"]}
        assert metrics["n_success"] == 1 and metrics["n_labels_only"] == 1 and metrics["n_failed"] == 0
        child = by_name["0-0 · toy"]
        child_metrics = {m["key"]: m["value"] for m in child["data"]["metrics"]}
        assert metrics["similarity"] == pytest.approx(child_metrics["similarity"])  # one column per quantity
        note = tags[parent_name]["mlflow.note.content"]
        assert "| episode | segmenter | status |" in note and "1 of 2 episode(s) segmented" in note
        assert "| tum_kitchen/0-2 | toy | labels_only |" in note

        child_id = child["info"]["run_id"]
        # One curve per (reading, rule) of the run, and the headline's under the plain name.
        for key in ("curve/similarity", *(f"curve/similarity.{reading}.{rule}"
                                                  for reading in ("both_ends", "averaged", "start_points")
                                                  for rule in ("optimal", "greedy_reference"))):
            hist = _rest(url, "metrics/get-history", run_id=child_id, metric_key=key)["metrics"]
            assert sorted(int(m["step"]) for m in hist) == list(range(11)), key
        # The child's duration is the episode's work, logged with its real start and end.
        rec = next(r for r in _records(run_folder(out) / "records.jsonl") if r["episode"] == "0-0")
        assert int(child["info"]["start_time"]) == int(rec["started_at"] * 1000)
        assert int(child["info"]["end_time"]) == int(rec["finished_at"] * 1000)

        arts = [a["path"] for a in _rest(url, "artifacts/list", run_id=child_id, path="episode").get("files", [])]
        assert "episode/timeline.png" in arts and "episode/display.png" in arts
        assert not [a for a in arts if a.split("/")[-1].startswith(".")], arts  # no internal marker
        report = [a["path"] for a in _rest(url, "artifacts/list", run_id=parent["info"]["run_id"],
                                             path="report").get("files", [])]
        assert "report/index.html" in report and "report/index.md" in report
        page = (run_folder(out) / "index.html").read_text()
        assert "<table>" in page and 'src="data:image/png;base64,' in page
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)


@pytest.mark.slow(cost_s=11)
def test_paper_method_reduced_sweep_end_to_end_is_deterministic(project, data_mirror, tmp_path_factory):
    """The paper's segmenter on 0-0 with a reduced sweep (D' in {2, 3}, K <= 10), fitted in
    parallel as by default (the other end-to-end tests fit in one process): the report has its
    figures, and a second run from scratch gives a byte-identical table."""
    args = ["segmenter.n_dims=[2,3]", "segmenter.k_max=10", "dataset.episodes=[0-0]"]
    out = run_tumbench(project, args, mirror=data_mirror, figures=True)
    ep_dir = run_folder(out) / "episodes" / "tum_kitchen_0-0"
    for fig in ("bic_sweep.png", "bic_curve.png", "gmm_time.png", "timeline.png"):
        assert (ep_dir / fig).stat().st_size > 10_000, fig
    rec = _records(run_folder(out) / "records.jsonl")[0]
    assert rec["segmenter"] == "pca_bic_gmm" and rec["n_dims"] in (2, 3)
    assert rec["n_segments"] == len(rec["boundaries"]) + 1 <= 10
    table = pd.read_csv(run_folder(out) / "table.csv").set_index("episode")
    assert table.loc["0-0", "pca_dims"] == rec["n_dims"]
    assert table.loc["0-0", "basis_skills"] == rec["n_segments"]
    other = tmp_path_factory.mktemp("again")
    make_toy_project(other)
    again = run_tumbench(other, args, mirror=data_mirror, fresh=True)  # another process, another hash seed
    assert (run_folder(again) / "table.csv").read_bytes() == (run_folder(out) / "table.csv").read_bytes()


def test_leaderboard_on_a_reduced_comparison(project, data_mirror):
    """compare_segmenters on mocap6 with three segmenters, one of which always fails."""
    out = run_tumbench(project, ["experiment=compare_segmenters", "hydra.sweeper.params.dataset=mocap6",
                                 "hydra.sweeper.params.segmenter='uniform,toy,toy_fail'"],
                       mirror=data_mirror)
    rep = sweep_folder(out)
    board = pd.read_csv(rep / "leaderboard.csv")
    assert set(board["segmenter"]) == {"uniform", "toy", "toy_fail"} and set(board["dataset"]) == {"mocap6"}
    b = board.set_index("segmenter")
    assert (b["episodes"] == 6).all()
    assert b.loc["toy_fail", "failed"] == 6 and b.loc["toy_fail", "mean_rank"] == 3.0
    assert b.loc["uniform", "failed"] == 0 and b.loc["uniform", "n_segments"] == b.loc["uniform", "n_reference"]
    # uniform reads the reference's count: an oracle, marked so; the others are methods.
    assert bool(b.loc["uniform", "oracle"]) and not b.loc[["toy", "toy_fail"], "oracle"].astype(bool).any()
    assert sorted(b["mean_rank"])[:2] == sorted(b.loc[["uniform", "toy"], "mean_rank"])
    assert b.loc[["uniform", "toy"], "mean_rank"].sum() == pytest.approx(3.0)  # ranks 1 and 2 per episode
    # The uniform segmenter is its own uniform control: same K, same placement.
    assert b.loc["uniform", "uniform_similarity"] == pytest.approx(b.loc["uniform", "similarity"])
    assert b.loc[["uniform", "toy"], "random_similarity_mean"].notna().all()
    assert b.loc["toy", "similarity_lift"] == pytest.approx(b.loc["toy", "similarity"] - b.loc["toy", "random_similarity_mean"])
    assert (rep / "ranks.png").exists()
    index = (rep / "index.md").read_text()
    assert "## Failures and timeouts" in index and "told to fail" in index
