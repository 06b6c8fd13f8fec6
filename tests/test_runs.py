"""Run folders, publishing, bad settings, exit codes and concurrent runs, through the CLI.

The runs use the toy segmenter of harness_utils (a boundary every `step` frames) on the real
episode 0-0, so each takes seconds; what is tested is where runs write, what they refuse, and
what survives running several at once.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import preloaded
from harness_utils import make_toy_project, run_folder, run_tumbench, switches
from conftest import compose_config

pytestmark = pytest.mark.slow

FAST = ["segmenter=toy", "dataset.episodes=[0-0]"]


@pytest.fixture()
def project(tmp_path):
    make_toy_project(tmp_path)
    return tmp_path


# -- bad settings: found before any work, named, non-zero, nothing written ----------------------
# The whole table is validated in process (test_validation.py); here one row per config group
# checks what the CLI adds: exit code 2, the key on stderr, no traceback, no fit, nothing written.
@pytest.mark.parametrize("override, key", [
    ("matching.tolerance=1.5", "matching.tolerance"),
    ("+segmenter.no_such_parameter=3", "segmenter"),
    ("dataset.episodes=[9-9]", "dataset.episodes"),
    # MLflow's file store (MLflow 3 refuses it after the work, exit 1 with a traceback): exit 2 first.
    ("tracking.uri=file:///tmp/tumbench-no-such-file-store", "tracking.uri"),
    # A folder that cannot be made: below a file (validation), in /proc (the run's first write).
    ("report.dir=/etc/passwd/run", "report.dir"),
    ("report.dir=/proc/tumbench-no-such-run", "report.dir"),
])
def test_bad_setting_fails_before_any_work_naming_the_key(project, data_mirror, override, key):
    fits = project / "fits.log"
    out = run_tumbench(project, ["segmenter=toy", override], mirror=data_mirror, check=False,
                       extra_env={"TOY_FIT_LOG": str(fits)})
    assert out.returncode == 2, (out.returncode, out.stderr[-2000:])
    assert f"bad setting: {key}" in out.stderr, out.stderr[-2000:]
    assert "Traceback" not in out.stderr
    assert not fits.exists(), "a segmenter was fitted before the setting was checked"
    # Nothing written: no run folder, no MLflow store, no stage cache.
    for name in ("outputs", "multirun", "mlflow.db", ".cache", "reports"):
        assert not (project / name).exists(), name


@pytest.mark.parametrize("override", ["matchin.tolerance=3", "segmenter.pca_components=3", "segmenter=no_such"])
def test_a_key_or_option_hydra_cannot_compose_is_a_bad_setting_too(project, data_mirror, override):
    """Hydra refuses these before tumbench runs (and would exit 1): still exit 2, nothing written."""
    out = run_tumbench(project, [override], mirror=data_mirror, check=False)
    assert out.returncode == 2, (out.returncode, out.stderr[-2000:])
    assert "tumbench: bad setting: Hydra stopped before tumbench ran" in out.stderr
    assert override.split(".")[-1].split("=")[-1 if "=no_" in override else 0] in out.stderr  # Hydra names it
    for name in ("outputs", "multirun", "mlflow.db", ".cache"):
        assert not (project / name).exists(), name
    # The same exit code when Hydra is asked for its full error (it raises instead of exiting).
    full = run_tumbench(project, [override], mirror=data_mirror, check=False, extra_env={"HYDRA_FULL_ERROR": "1"})
    assert full.returncode == 2 and "Hydra stopped before tumbench ran" in full.stderr, full.stderr[-2000:]


def test_report_dir_inside_committed_reports_is_refused(project, data_mirror):
    from pipeline import PROJECT_ROOT

    out = run_tumbench(project, [*FAST, f"report.dir={PROJECT_ROOT / 'reports' / 'fig13'}"], mirror=data_mirror,
                       check=False)
    assert out.returncode == 2 and "bad setting: report.dir" in out.stderr and "tumbench-publish" in out.stderr


def test_unknown_appended_key_is_a_bad_setting(project, data_mirror):
    """Hydra's own message says to append a key it does not know with +: a misspelt one
    (+matchin.tolerance=3) would run at the default tolerance."""
    out = run_tumbench(project, [*FAST, "+matchin.tolerance=3"], mirror=data_mirror, check=False)
    assert out.returncode == 2, out.stderr[-2000:]
    assert "bad setting: matchin.tolerance" in out.stderr and "did you mean matching.tolerance" in out.stderr


# -- exit codes ----------------------------------------------------------------------------------
def test_ctrl_c_is_recorded_as_an_interruption(project, data_mirror):
    """SIGINT mid-fit: exit code 130 and one line (no traceback); run.json and the MLflow parent
    say interrupted / KILLED, not failed."""
    import signal
    import time

    from harness_utils import command, only_run_folder, quiet_base

    log = project / "fits.log"
    args = ["segmenter=toy", "segmenter.sleep_s=60", "dataset.episodes=[0-0]"]
    env = dict(os.environ, PYTHONPATH=str(project), TUMBENCH_DATA_MIRROR=str(data_mirror), TOY_FIT_LOG=str(log))
    proc = preloaded.start(command(quiet_base(project, args, mlflow=True), args), cwd=project, env=env)
    deadline = time.time() + 120
    while not log.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.1)
    assert log.exists(), "the fit never started"
    os.kill(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr[-3000:]
    assert "tumbench: interrupted" in stderr and "Traceback" not in stderr
    status = json.loads((only_run_folder(project) / "run.json").read_text())
    assert (status["status"], status["exit_code"]) == ("interrupted", 130)
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{project / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("tumbench/fig13").experiment_id])
    assert [r.info.status for r in runs if r.data.tags.get("tumbench.kind") == "parent"] == ["KILLED"]


def test_every_episode_failed_exits_nonzero_and_strict_makes_any_failure_fatal(project, data_mirror):
    failing = ["segmenter=toy", "segmenter.fail=true"]
    out = run_tumbench(project, [*failing, "dataset.episodes=[0-0]"], mirror=data_mirror, check=False)
    assert out.returncode == 1 and "every episode failed" in out.stdout
    status = json.loads((run_folder(out) / "run.json").read_text())
    assert status["status"] == "complete" and status["exit_code"] == 1 and status["episodes"] == {"failed": 1}
    # One failure beside an episode without motion: the run did what it could, exit 0 ...
    mixed = run_tumbench(project, [*failing, "dataset.episodes=[0-0,0-2]"], mirror=data_mirror, check=False)
    assert mixed.returncode == 0
    # ... unless strict=true.
    strict = run_tumbench(project, [*failing, "dataset.episodes=[0-0,0-2]", "strict=true"], mirror=data_mirror,
                          check=False)
    assert strict.returncode == 1 and "strict=true" in strict.stdout


# -- dataset settings that used to be ignored ----------------------------------------------------
def test_mirror_null_switches_the_mirror_off_even_with_the_variable_set(monkeypatch, tmp_path):
    from pipeline.stages.data import build_dataset

    monkeypatch.setenv("TUMBENCH_DATA_MIRROR", str(tmp_path))
    assert build_dataset(compose_config().dataset).mirror == tmp_path.resolve()
    assert build_dataset(compose_config("dataset.mirror=null").dataset).mirror is None


def test_manifest_given_by_path_keeps_the_experiment_episode_list():
    from pipeline import PROJECT_ROOT
    from pipeline.stages.data import build_dataset

    by_name = build_dataset(compose_config().dataset).episode_names()
    by_path = build_dataset(compose_config(f"dataset.manifest={PROJECT_ROOT / 'datasets' / 'tum_kitchen.yaml'}").dataset)
    assert by_name == ["0-0", "0-2", "0-11", "0-12"]
    assert by_path.episode_names() == by_name


# -- concurrency ---------------------------------------------------------------------------------
def test_four_plain_runs_at_once_in_a_fresh_directory(project, data_mirror):
    """Four runs of one experiment start together on a fresh directory (no mlflow.db yet): each
    gets its own folder with a consistent report, all are in MLflow, and the store still works."""
    from harness_utils import command, quiet_base
    from mlflow.tracking import MlflowClient

    env = dict(os.environ, PYTHONPATH=str(project), TUMBENCH_DATA_MIRROR=str(data_mirror), MPLBACKEND="Agg")
    base = [*quiet_base(project, [], mlflow=True), "segmenter=toy", "dataset.episodes=[0-0,0-2]"]
    procs = {tol: preloaded.start(command(base, [f"matching.tolerance={tol}"]), cwd=project, env=env)
             for tol in (2, 3, 4, 5)}
    outs = {tol: p.communicate(timeout=600) for tol, p in procs.items()}
    for tol, (stdout, stderr) in outs.items():
        assert procs[tol].returncode == 0, stderr[-4000:]
    folders = {tol: run_folder(subprocess.CompletedProcess([], 0, stdout, "")) for tol, (stdout, _) in outs.items()}
    assert len(set(folders.values())) == 4
    for tol, folder in folders.items():  # each report is one run's, whole
        assert f"tolerance: {tol} frames" in (folder / "table.md").read_text()
        assert f"tolerance: {tol} frames" in (folder / "index.md").read_text()
        assert f"tolerance: {tol}\n" in (folder / "config.yaml").read_text()
        recs = [json.loads(line) for line in (folder / "records.jsonl").read_text().splitlines()]
        assert {r["matching"]["tolerance"] for r in recs} == {tol} and len(recs) == 2
        assert (folder / "episodes" / "tum_kitchen_0-0" / "segments.csv").exists()
    uri = f"sqlite:///{project / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name("tumbench/fig13")
    runs = client.search_runs([exp.experiment_id], max_results=1000)
    parents = [r for r in runs if r.data.tags.get("tumbench.kind") == "parent"]
    children = [r for r in runs if r.data.tags.get("tumbench.kind") == "child"]
    assert len(parents) == 4 and len(children) == 8
    assert all(r.info.status == "FINISHED" for r in parents)
    # 0-0 was segmented; 0-2 has labels only, shown as such (KILLED), not as a success.
    assert sorted((c.data.tags["episode"], c.info.status) for c in children) == sorted(
        [("0-0", "FINISHED"), ("0-2", "KILLED")] * 4)
    assert sorted(c.data.params["matching.tolerance"] for c in children) == sorted(["2", "3", "4", "5"] * 2)
    # The store still works: another run logs into it.
    run_tumbench(project, ["segmenter=toy", "dataset.episodes=[0-0]"], mirror=data_mirror, mlflow=True)
    assert len(client.search_runs([exp.experiment_id], max_results=1000)) == len(runs) + 2


# -- a clean clone: run folders, provenance, file modes, publishing ------------------------------
def _git(repo: Path, *args: str) -> str:
    out = subprocess.run(["git", "-c", "user.email=t@example.org", "-c", "user.name=test", *args], cwd=repo,
                         capture_output=True, text=True, check=True)
    return out.stdout


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    """A git repository holding this checkout's tracked files (as they are now), committed."""
    from pipeline import PROJECT_ROOT

    repo = tmp_path_factory.mktemp("clone")
    files = subprocess.run(["git", "ls-files", "-z"], cwd=PROJECT_ROOT, capture_output=True, check=True).stdout
    for rel in filter(None, files.decode().split("\0")):
        src = PROJECT_ROOT / rel
        if src.is_file():
            (repo / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, repo / rel)
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-qm", "snapshot")
    toy = tmp_path_factory.mktemp("toy")
    make_toy_project(toy)
    return repo, toy


def _in_clone(clone, args, mirror, check=True, module="pipeline.app", mlflow=False, figures=False):
    repo, toy = clone
    env = dict(os.environ, PYTHONPATH=f"{repo}{os.pathsep}{toy}", MPLBACKEND="Agg")
    if mirror is not None:
        env["TUMBENCH_DATA_MIRROR"] = str(mirror)
    flags = [a for a in args if a.startswith("-")]  # argparse takes no flag between overrides
    args = [a for a in args if not a.startswith("-")]
    cmd = [sys.executable, "-m", module, *flags]
    if module == "pipeline.app":
        cmd += [f"hydra.searchpath=[file://{toy / 'conf'}]", "progress=false", "dataset.progress=false",
                *switches(args, mlflow=mlflow, figures=figures)]
    out = preloaded.run(cmd + args, cwd=repo, env=env, timeout=600, umask=0o022)
    if check and out.returncode != 0:
        raise AssertionError(f"{cmd + args} failed ({out.returncode}):\n{out.stdout[-3000:]}\n{out.stderr[-4000:]}")
    return out


def _porcelain(repo: Path) -> str:
    return _git(repo, "status", "--porcelain", "--untracked-files=all")


def test_readme_runs_leave_a_clean_clone_clean_and_record_its_commit(clone, data_mirror):
    repo, _ = clone
    head = _git(repo, "rev-parse", "HEAD").strip()
    committed = (repo / "reports" / "fig13" / "index.md").read_bytes()
    out = _in_clone(clone, ["matching.tolerance=3", *FAST], data_mirror, mlflow=True, figures=True)
    other = _in_clone(clone, ["dataset=mocap6", "segmenter=toy"], data_mirror)
    assert _porcelain(repo) == "", "a run changed the checkout"
    assert (repo / "reports" / "fig13" / "index.md").read_bytes() == committed
    folder = run_folder(out)
    assert folder.parent == repo / "outputs" / "fig13" and "matching.tolerance=3" in folder.name
    status = json.loads((folder / "run.json").read_text())
    assert status["git_commit"] == head, "a clean checkout must not be recorded as dirty"
    assert f"git commit: `{head}`" in (folder / "index.md").read_text()
    for rel in ("index.md", "records.jsonl", "run.json", "similarity_vs_tolerance.png",
                "episodes/tum_kitchen_0-0/segments.csv"):
        assert (folder / rel).stat().st_mode & 0o777 == 0o644, rel
    cached = list((repo / ".cache" / "tumbench" / "segment").glob("*.npz"))
    assert cached
    for path in cached:  # stage cache entries
        assert path.stat().st_mode & 0o777 == 0o644, path
    # Mirror files are hashed as they are read: no record of them is written to the download cache.
    assert not [p for p in (repo / "datasets" / "cache").rglob("*") if p.is_file()]
    # A run on another dataset says so in its title, not "Reproduction of Fig. 13".
    title = (run_folder(other) / "index.md").read_text().splitlines()[0]
    assert title == "# fig13 settings on mocap6"


def _publish(clone, folder, *extra):
    return _in_clone(clone, [str(folder), *extra], None, check=False, module="pipeline.publish")


def test_publish_refuses_what_is_not_a_clean_finished_reproduction_and_copies_what_is(clone, data_mirror, tmp_path):
    repo, _ = clone
    good = run_folder(_in_clone(clone, ["matching.tolerance=3", *FAST], data_mirror, figures=True))
    mocap = run_folder(_in_clone(clone, ["dataset=mocap6", "segmenter=toy"], data_mirror))
    failed_run = _in_clone(clone, [*FAST, "segmenter.fail=true"], data_mirror, check=False)
    assert failed_run.returncode == 1
    failed = run_folder(failed_run)
    unreported = run_folder(_in_clone(clone, [*FAST, "stage=segment"], data_mirror))
    partial = good.with_name(good.name + "-killed")
    shutil.copytree(good, partial)
    status = json.loads((partial / "run.json").read_text())
    (partial / "run.json").write_text(json.dumps({**status, "status": "running"}))

    # Copies of the good run that publishing must refuse: a run.json naming another place than
    # reports/<experiment>/ of a known experiment (an absolute path used to be replaced, files and
    # all), a folder holding only a complete run.json, symbolic links (used to be followed).
    victim = tmp_path / "rtvictim"
    victim.mkdir()
    (victim / "precious.txt").write_text("mine\n")
    outside = tmp_path / "outside"
    (outside / "folder").mkdir(parents=True)
    (outside / "secret.csv").write_text("secret\n")

    def variant(name: str, record: dict | None = None, files: bool = True) -> Path:
        folder = good.with_name(f"{good.name}-{name}")
        shutil.copytree(good, folder) if files else folder.mkdir()
        (folder / "run.json").write_text(json.dumps(status if record is None else record))
        return folder

    named = {f"experiment {exp!r}": (variant(f"name{i}", {**status, "experiment": exp}),
                                     "not one of the project's experiments")
             for i, exp in enumerate([str(victim), "", ".", "../rtvictim", "fig13/x"])}
    named["experiment ['fig13']"] = (variant("name-list", {**status, "experiment": ["fig13"]}),
                                     "is malformed: experiment is ['fig13'] (list), expected a string")
    linked = variant("links")
    (linked / "secret.csv").symlink_to(outside / "secret.csv")
    (linked / "episodes" / "elsewhere").symlink_to(outside / "folder", target_is_directory=True)
    before = _porcelain(repo)

    refusals = {
        "mocap6": (mocap, "defined on tum_kitchen"),
        "failed": (failed, "failed (exit code 1)"),
        "partial": (partial, "did not finish"),
        "no report": (unreported, "ran only up to stage=segment"),
        "not a run": (repo / "conf", "no readable run.json"),
        **named,
        "only run.json": (variant("bare", files=False), "config.yaml is missing: every run writes it"),
        "a bare record": (variant("record", {"status": "complete", "experiment": "fig13"}, files=False),
                          "run.json lacks dataset, episodes, exit_code, finished_utc, git_commit, stage"),
        "links": (linked, f"not regular files: episodes/elsewhere -> {outside / 'folder'}, "
                          f"secret.csv -> {outside / 'secret.csv'}."),
    }
    for what, (folder, reason) in refusals.items():
        out = _publish(clone, folder)
        assert out.returncode == 2 and reason in out.stderr, (what, out.stderr)
        assert "Traceback" not in out.stderr, (what, out.stderr)
    assert sorted(p.name for p in victim.iterdir()) == ["precious.txt"]
    readme = repo / "README.md"
    readme.write_text(readme.read_text() + "\nlocal edit\n")
    out = _publish(clone, good, "--allow-overrides")
    assert out.returncode == 2 and "not clean outside reports/" in out.stderr
    _git(repo, "checkout", "README.md")
    # The toy segmenter on one episode at tolerance 3 is not fig13 as conf/experiment/fig13.yaml
    # defines it (the walk-through published the uniform baseline as the paper's method this way).
    out = _publish(clone, good)
    assert out.returncode == 2 and "is not 'fig13' as conf/experiment/fig13.yaml defines it" in out.stderr
    named = out.stderr.split("change what the experiment computes: ", 1)[1].split(" (only", 1)[0]
    assert sorted(named.split()) == ["dataset.episodes=[0-0]", f"hydra.searchpath=[file://{clone[1] / 'conf'}]",
                                     "matching.tolerance=3", "segmenter=toy"], named  # not tracking=none, progress=...
    assert _porcelain(repo) == before == "", "a refused publish changed the checkout"

    out = _publish(clone, good, "--allow-overrides")
    assert out.returncode == 0, out.stderr
    published = repo / "reports" / "fig13"
    notice = (published / "index.md").read_text().split("\n\n")[1]
    assert notice.startswith("> **Not the experiment as committed.**") and "> - `segmenter=toy`" in notice
    assert "tolerance: 3 frames" in (published / "table.md").read_text()
    assert not (published / ".hydra").exists() and not list(published.glob("*.log"))
    assert (published / "index.md").exists() and not list(published.rglob("index.html"))  # inlined copies stay out
    assert (published / "run.json").exists() and (published / "episodes" / "tum_kitchen_0-0" / "timeline.png").exists()
    assert not [p for p in (repo / "reports").iterdir() if p.name.startswith(".fig13")], "staging left behind"
    changed = [line[3:] for line in _porcelain(repo).splitlines()]
    assert changed and all(p.startswith("reports/fig13/") for p in changed), changed
    # Only the published report's files remain: the old report's extra episodes are gone.
    assert sorted(p.name for p in (published / "episodes").iterdir()) == ["tum_kitchen_0-0"]
    table = pd.read_csv(published / "table.csv")
    assert list(table["episode"]) == ["0-0"]


def test_publish_a_sweep_and_refuse_an_ad_hoc_one(clone, data_mirror):
    from harness_utils import sweep_folder

    repo, _ = clone
    _git(repo, "checkout", "--", "reports")
    _git(repo, "clean", "-fdq", "reports")
    sweep = sweep_folder(_in_clone(clone, ["experiment=compare_segmenters", "hydra.sweeper.params.dataset=mocap6",
                                           "hydra.sweeper.params.segmenter='uniform,toy'",
                                           "dataset.episodes=['13_29','13_30']"], data_mirror,
                                figures=True))  # the jobs' figures exist, so leaving them out can be seen
    assert sweep.parent == repo / "multirun" / "compare_segmenters"
    assert json.loads((sweep / "run.json").read_text())["status"] == "complete"
    ad_hoc = sweep_folder(_in_clone(clone, ["-m", *FAST, "segmenter.step=20,30"], data_mirror))
    out = _publish(clone, ad_hoc)
    assert out.returncode == 2 and "ad-hoc sweep" in out.stderr
    out = _publish(clone, sweep / "runs" / "0")
    assert out.returncode == 2 and "one job of a sweep" in out.stderr
    assert _porcelain(repo) == ""
    out = _publish(clone, sweep)  # two segmenters on one dataset are not compare_segmenters as committed
    assert out.returncode == 2 and "hydra.sweeper.params.segmenter='uniform,toy'" in out.stderr, out.stderr
    assert "hydra.sweeper.params.segmenter=uniform,toy (committed: pca_bic_gmm," in out.stderr
    assert _porcelain(repo) == ""
    out = _publish(clone, sweep, "--allow-overrides")
    assert out.returncode == 0, out.stderr
    published = repo / "reports" / "compare_segmenters"
    board = pd.read_csv(published / "leaderboard.csv")
    assert set(board["segmenter"]) == {"uniform", "toy"}
    assert sorted(p.name for p in (published / "runs").iterdir()) == ["0", "1"]
    assert "[runs/](runs/)" in (published / "index.md").read_text()
    # What git sees of it: the aggregate and each job's records and tables, not the jobs' figures.
    changed = [line[3:] for line in _porcelain(repo).splitlines()]
    assert changed and all(p.startswith("reports/compare_segmenters/") for p in changed)
    listed = _git(repo, "status", "--porcelain", "--untracked-files=all", "reports/compare_segmenters/runs")
    assert "runs/0/records.jsonl" in listed and ".png" not in listed and "episodes/" not in listed


def test_a_sweep_with_one_bad_job_runs_no_job_and_exits_2(project, data_mirror):
    """Every job of a sweep is composed and validated before the first one runs."""
    fits = project / "fits.log"
    out = run_tumbench(project, ["-m", *FAST, "matching.tolerance=3,abc"], mirror=data_mirror,
                       check=False, extra_env={"TOY_FIT_LOG": str(fits)})
    assert out.returncode == 2, out.stderr[-3000:]
    assert "bad setting: matching.tolerance: got 'abc'" in out.stderr
    assert "(job 1 of jobs 0-1: matching.tolerance=abc; no job was run)" in out.stderr
    assert "Traceback" not in out.stderr
    assert not fits.exists(), "a job was fitted before the sweep's settings were checked"
    assert not (project / "multirun").exists()
    # A bad name among the reproduction study's settings: the same, before any fit.
    out = run_tumbench(project, ["experiment=reproduction_study", "experiment.variant=default,min_reference_length:2,nope",
                                 "segmenter=toy", "dataset.episodes=[0-0]"], mirror=data_mirror, check=False,
                       extra_env={"TOY_FIT_LOG": str(fits)})
    assert out.returncode == 2 and "experiment.variant='nope' is not one of" in out.stderr, out.stderr[-2000:]
    assert "(job 2 of jobs 0-2: experiment.variant=nope; no job was run)" in out.stderr
    assert not fits.exists() and not (project / "multirun").exists()
    # A job whose config cannot even be composed (Hydra would only warn about it in a callback).
    for bad in ("matching.tolerance=3,${oc.env:TUMBENCH_NO_SUCH_VARIABLE}", "segmenter=uniform,no_such_segmenter"):
        out = run_tumbench(project, ["-m", *FAST, bad], mirror=data_mirror, check=False,
                           extra_env={"TOY_FIT_LOG": str(fits)})
        assert out.returncode == 2, (bad, out.returncode, out.stderr[-2000:])
        assert "tumbench: bad setting:" in out.stderr, out.stderr[-2000:]
        assert not fits.exists() and not (project / "multirun").exists(), bad
    # A setting the segmenter cannot take (the toy has no EM initialisation): named, before any fit.
    out = run_tumbench(project, ["experiment=reproduction_study", "experiment.variant=default,init:kmeans",
                                 "segmenter=toy", "dataset.episodes=[0-0]"], mirror=data_mirror, check=False,
                       extra_env={"TOY_FIT_LOG": str(fits)})
    assert out.returncode == 2 and "unexpected keyword argument 'init'" in out.stderr and "job 1 of jobs 0-1" in out.stderr
    assert not fits.exists() and not (project / "multirun").exists()
