"""Publishing believes only what it can check: run.json's fields have their types, agree with the
run's own config.yaml (multirun.yaml for a sweep) and records.jsonl; no hard link, FIFO or other
non-regular file is read or copied; every file and the whole report have a stated size bound.

The fast tests call publish() on copies of the committed reports (real run and sweep folders) in
tmp_path, with reports_root in tmp_path and the git check stubbed (its own test is in test_runs.py).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
from pathlib import Path

import pytest

from pipeline import PROJECT_ROOT

RUN = PROJECT_ROOT / "reports" / "fig13"
SWEEP = PROJECT_ROOT / "reports" / "ablation_pca_range"


@pytest.fixture
def pub(tmp_path, monkeypatch):
    """publish() into tmp_path/reports, with no git check; a hang fails after 10 s instead."""
    import pipeline.publish as publish_mod

    monkeypatch.setattr(publish_mod, "check_git", lambda commit: "HEAD")
    reports = tmp_path / "reports"

    def alarm(*_):
        raise TimeoutError("publish hung")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(10)

    def run(folder: Path, **options):
        return publish_mod.publish(folder, reports_root=reports, **options)

    yield run, reports
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _copy(src: Path, dst: Path, **fields) -> Path:
    shutil.copytree(src, dst)
    for job in dst.glob("runs/*/index.md"):  # the committed jobs' figures are not published: no links
        job.write_text("# a job of the sweep\n")
    if fields:
        status = json.loads((dst / "run.json").read_text())
        (dst / "run.json").write_text(json.dumps({**status, **fields}))
    return dst


def _refused(run, folder: Path, *reasons: str) -> str:
    from pipeline.publish import PublishRefused

    with pytest.raises(PublishRefused) as exc:
        run(folder)
    for reason in reasons:
        assert reason in str(exc.value), str(exc.value)
    return str(exc.value)


def test_the_committed_reports_pass_every_check(pub, tmp_path):
    run, reports = pub
    assert run(_copy(RUN, tmp_path / "run")) == reports / "fig13"
    assert run(_copy(SWEEP, tmp_path / "sweep")) == reports / "ablation_pca_range"
    assert (reports / "ablation_pca_range" / "runs" / "0" / "run.json").is_file()


# -- run.json: a schema of types -------------------------------------------------------------------
@pytest.mark.parametrize("field, value, expected", [
    ("exit_code", "0", "an integer"),
    ("exit_code", True, "an integer"),
    ("episodes", "x", "an object of episode counts"),
    ("episodes", ["failed"], "an object of episode counts"),
    ("episodes", {"failed": "1"}, "an object of episode counts"),
    ("dataset", 3, "a string"),
    ("experiment_datasets", "tum_kitchen_x", "a list of strings"),
    ("sweep_experiment", "false", "true or false"),
    ("in_sweep", 0, "true or false"),
    ("status", ["complete"], "a string"),
])
def test_a_field_of_the_wrong_type_is_malformed_naming_field_and_type(pub, tmp_path, field, value, expected):
    run, reports = pub
    _refused(run, _copy(RUN, tmp_path / "run", **{field: value}), "malformed", field, expected)
    assert not reports.exists() or not any(reports.iterdir())


def test_a_sweeps_fields_are_typed_too(pub, tmp_path):
    run, _ = pub
    _refused(run, _copy(SWEEP, tmp_path / "sweep", jobs="12"), "malformed", "jobs", "an integer")
    job = tmp_path / "sweep2"
    _copy(SWEEP, job)
    status = json.loads((job / "runs" / "3" / "run.json").read_text())
    (job / "runs" / "3" / "run.json").write_text(json.dumps({**status, "episodes": "x"}))
    _refused(run, job, "runs/3/run.json", "malformed", "episodes")


# -- run.json against the run's own config and records -----------------------------------------
@pytest.mark.parametrize("fields, reason", [
    ({"experiment": "ablation_tolerance", "sweep_experiment": False, "experiment_datasets": []},
     "config.yaml says experiment.name is 'fig13'"),
    ({"dataset": "mocap6", "experiment_datasets": ["mocap6"]}, "config.yaml says"),
    ({"experiment_datasets": []}, "experiment_datasets"),
    ({"experiment_datasets": ["tum_kitchen", "mocap6"]}, "experiment_datasets"),
    ({"episodes": {"success": 4}}, "records.jsonl"),
    ({"sweep_experiment": True}, "sweep_experiment"),
])
def test_an_edited_run_json_cannot_pass_a_run_off_as_another(pub, tmp_path, fields, reason):
    run, reports = pub
    _refused(run, _copy(RUN, tmp_path / "run", **fields), reason)
    assert not reports.exists() or not any(reports.iterdir())


def test_the_records_name_the_dataset_and_the_config_must_be_there(pub, tmp_path):
    run, _ = pub
    deep = _copy(RUN, tmp_path / "deep")
    (deep / "run.json").write_text("[" * 100_000 + "]" * 100_000)  # nested beyond the JSON parser's depth
    _refused(run, deep, "has no readable run.json")
    (deep / "run.json").write_text((RUN / "run.json").read_text())
    (deep / "config.yaml").write_text("experiment: " + "[" * 10_000 + "]" * 10_000 + "\n")
    _refused(run, deep, "config.yaml")
    other = _copy(RUN, tmp_path / "other")
    lines = (other / "records.jsonl").read_text().splitlines()
    first = json.loads(lines[0])
    lines[0] = json.dumps({**first, "dataset": "mocap6"})
    (other / "records.jsonl").write_text("\n".join(lines) + "\n")
    _refused(run, other, "records.jsonl", "mocap6")
    bare = _copy(RUN, tmp_path / "bare")
    (bare / "config.yaml").unlink()
    _refused(run, bare, "config.yaml", "missing")


def test_a_sweep_is_checked_against_its_multirun_yaml_and_its_jobs(pub, tmp_path):
    run, _ = pub
    renamed = _copy(SWEEP, tmp_path / "renamed", experiment="compare_segmenters")
    _refused(run, renamed, "multirun.yaml")
    fewer = _copy(SWEEP, tmp_path / "fewer")
    shutil.rmtree(fewer / "runs" / "11")
    _refused(run, fewer, "12 jobs", "11")
    hidden = _copy(SWEEP, tmp_path / "hidden", episodes={"success": 1})
    _refused(run, hidden, "episodes")
    # A job removed, and run.json's job and episode counts edited to match the jobs left: the
    # sweeper's values in multirun.yaml still make 12 jobs.
    _refused(run, _keep_jobs(_copy(SWEEP, tmp_path / "partial"), 11), "says the sweep ran 11 jobs, but its multirun.yaml",
             "make 12")


def _keep_jobs(folder: Path, n: int) -> Path:
    """Keep the sweep's first ``n`` jobs, with run.json's job and episode counts edited to match."""
    counts: dict[str, int] = {}
    for job in sorted((folder / "runs").iterdir(), key=lambda p: int(p.name)):
        if int(job.name) >= n:
            shutil.rmtree(job)
            continue
        for k, v in json.loads((job / "run.json").read_text())["episodes"].items():
            counts[k] = counts.get(k, 0) + v
    status = json.loads((folder / "run.json").read_text())
    (folder / "run.json").write_text(json.dumps({**status, "jobs": n, "episodes": counts}))
    return folder


# -- the experiment as its committed config defines it ------------------------------------------
#: Overrides that leave fig13 the experiment: where output goes, progress, tracking, figures, the
#: data's and the caches' folders, and a setting the paper's method declares result-invariant.
OUTPUT_ONLY = ["experiment=fig13", "tracking=none", "tracking.uri=sqlite:///x.db", "report.figures=false",
               "report.dpi=80", "hydra.run.dir=/tmp/x", "progress=false", "dataset.progress=false",
               "cache_dir=/tmp/c", "dataset.mirror=/m", "hydra/launcher=joblib", "segmenter.n_jobs=1",
               "segmenter.fit_store=/tmp/f", "strict=true"]


@pytest.mark.parametrize("overrides", [
    ["segmenter=uniform"],  # the hostile walk-through's case: the paper's method replaced by a baseline
    ["dataset.episodes=[0-0]", "matching.tolerance=3"],
    ["matching.chance.draws=10"], ["seed=1"], ["+segmenter.tol=1e-4"], ["~segmenter.k_max"],
    ["hydra.searchpath=[file:///elsewhere]"], ["report.study_results=/tmp/study.csv"], ["imports=[mine]"],
])
def test_a_run_with_overrides_of_what_it_computes_is_refused_naming_them(pub, tmp_path, overrides):
    run, reports = pub
    folder = _copy(RUN, tmp_path / "run", overrides=[*OUTPUT_ONLY, *overrides])
    message = _refused(run, folder, "is not 'fig13' as conf/experiment/fig13.yaml defines it", "--allow-overrides")
    assert all(o in message for o in overrides) and not any(o in message for o in OUTPUT_ONLY), message
    assert not reports.exists() or not any(reports.iterdir())


def test_only_output_overrides_publish_and_allow_overrides_publishes_a_variant_saying_so(pub, tmp_path):
    run, reports = pub
    # Hydra keeps overrides of its own config apart (run.json's hydra_overrides): a search path
    # can put other configs in place of the committed ones.
    _refused(run, _copy(RUN, tmp_path / "searchpath", hydra_overrides=["hydra/launcher=joblib", "hydra.searchpath=[x]"]),
             "computes: hydra.searchpath=[x] (only")
    plain = run(_copy(RUN, tmp_path / "plain", overrides=OUTPUT_ONLY, hydra_overrides=["hydra.run.dir=/tmp/x"]))
    assert (plain / "index.md").read_text() == (RUN / "index.md").read_text()  # no notice: it is the experiment
    published = run(_copy(RUN, tmp_path / "variant", overrides=["segmenter=uniform", "tracking=none",
                                                                   "dataset.episodes=[0-0]"]), allow_overrides=True)
    lines = (published / "index.md").read_text().splitlines()
    assert lines[0] == (RUN / "index.md").read_text().splitlines()[0]  # the title, then the notice
    assert lines[2].startswith("> **Not the experiment as committed.**") and "--allow-overrides" in lines[2]
    assert lines[4:6] == ["> - `segmenter=uniform`", "> - `dataset.episodes=[0-0]`"]
    assert "\n".join(lines[7:]) == "\n".join((RUN / "index.md").read_text().splitlines()[2:])


def test_run_json_overrides_must_be_those_hydra_recorded_in_the_run_folder(pub, tmp_path):
    """Hydra's own record of the overrides (.hydra/overrides.yaml, .hydra/hydra.yaml), where the run
    folder has it: a run.json edited to drop segmenter=uniform does not pass for fig13."""
    import yaml

    run, reports = pub
    for name, task, hydra in [("task", ["segmenter=uniform"], []), ("hydra", [], ["hydra.searchpath=[x]"])]:
        folder = _copy(RUN, tmp_path / name)
        (folder / ".hydra").mkdir()
        (folder / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(task))
        (folder / ".hydra" / "hydra.yaml").write_text(yaml.safe_dump({"hydra": {"overrides": {"hydra": hydra,
                                                                                                "task": task}}}))
        field = "overrides" if name == "task" else "hydra_overrides"
        _refused(run, folder, f"run.json says {field} is []", str((task or hydra)[0]))
    assert not reports.exists() or not any(reports.iterdir())
    (folder / ".hydra" / "hydra.yaml").write_text(yaml.safe_dump({"hydra": {"overrides": {"hydra": [], "task": []}}}))
    assert run(folder) == reports / "fig13"  # as recorded: the experiment


def _edit_sweep(folder: Path, task: list[str] | None = None, **params) -> Path:
    import yaml

    cfg = yaml.safe_load((folder / "multirun.yaml").read_text())
    cfg["hydra"]["overrides"]["task"] += task or []
    cfg["hydra"]["sweeper"]["params"].update(params)
    (folder / "multirun.yaml").write_text(yaml.safe_dump(cfg))
    return folder


def test_a_sweep_with_fewer_values_than_its_committed_config_is_refused_or_published_as_a_variant(pub, tmp_path):
    run, reports = pub
    committed = "lower_0.80,lower_0.85,lower_0.90,lower_0.95,lower_0.99,upper_0.99,upper_0.995,upper_0.999"
    # A variant subset given on the command line, and the same through the sweeper's params.
    by_flag = _keep_jobs(_edit_sweep(_copy(SWEEP, tmp_path / "flag"), ["experiment.variant=lower_0.80,fixed_d8"]), 2)
    _refused(run, by_flag, "experiment.variant=lower_0.80,fixed_d8", "--allow-overrides")
    fewer = committed  # the committed list without its fixed_d* variants
    by_params = _keep_jobs(_edit_sweep(_copy(SWEEP, tmp_path / "params"), **{"experiment.variant": fewer}), 8)
    _refused(run, by_params, f"hydra.sweeper.params.experiment.variant={fewer} (committed: {committed},fixed_d2")
    assert not reports.exists() or not any(reports.iterdir())
    published = run(by_params, allow_overrides=True)
    assert f"hydra.sweeper.params.experiment.variant={fewer}" in (published / "index.md").read_text()


# -- files: regular, one link, bounded ----------------------------------------------------------
def test_a_hard_link_is_refused(pub, tmp_path):
    run, reports = pub
    secret = tmp_path / "secret.txt"
    secret.write_text("secret\n")
    secret.chmod(0o600)
    folder = _copy(RUN, tmp_path / "run")
    os.link(secret, folder / "notes.txt")
    with open(folder / "index.md", "a") as fh:
        fh.write("\n[notes](notes.txt)\n")
    _refused(run, folder, "notes.txt", "hard link")
    assert not (reports / "fig13").exists()


@pytest.mark.parametrize("cache", ["gmm_fits/.tumbench-fit-store", "gmm_fits/84/843f.npz", "segment/010d.npz",
                                   "dl/.tumbench-downloads"])
def test_a_folder_holding_a_cache_is_refused(pub, tmp_path, cache):
    """A cache written into a run folder (cache_dir=<that folder>, refused now) was shipped into
    reports/ by its publish: its marker files are hidden, but its shards and entries were not."""
    run, reports = pub
    folder = _copy(RUN, tmp_path / "run")
    (folder / cache).parent.mkdir(parents=True, exist_ok=True)
    (folder / cache).write_bytes(b"PK")
    _refused(run, folder, cache, "cache")
    assert not (reports / "fig13").exists()


@pytest.mark.parametrize("name", ["run.json", "index.md", "config.yaml", "records.jsonl", "episodes/x.csv"])
def test_a_fifo_is_refused_without_hanging(pub, tmp_path, name):
    run, reports = pub
    folder = _copy(RUN, tmp_path / "run")
    (folder / name).unlink(missing_ok=True)
    os.mkfifo(folder / name)
    _refused(run, folder, name, "regular file")
    assert not (reports / "fig13").exists()


def test_sizes_are_bounded_per_file_and_in_total_before_copying(pub, tmp_path, monkeypatch):
    import pipeline.publish as publish_mod

    run, reports = pub
    big = _copy(RUN, tmp_path / "big")
    with open(big / "huge.csv", "wb") as fh:  # sparse: costs no disk
        fh.truncate(publish_mod.MAX_FILE_BYTES + 1)
    _refused(run, big, "huge.csv", f"{publish_mod.MAX_FILE_BYTES + 1} bytes", "at most")
    assert not (reports / "fig13").exists()
    index = _copy(RUN, tmp_path / "index")
    with open(index / "index.md", "ab") as fh:
        fh.truncate(2 * publish_mod.MAX_FILE_BYTES)
    _refused(run, index, "index.md", "at most")
    monkeypatch.setattr(publish_mod, "MAX_REPORT_BYTES", 100_000)
    _refused(run, _copy(RUN, tmp_path / "total"), "in total", "at most 100000 bytes")
    assert not (reports / "fig13").exists()


# -- through the CLI -------------------------------------------------------------------------------
CHEAP = ["dataset=mocap6", 'dataset.episodes=["13_29"]', "segmenter=uniform"]


@pytest.fixture(scope="module")
def cheap_run(tmp_path_factory, data_mirror):
    from harness_utils import run_folder, run_tumbench

    return run_folder(run_tumbench(tmp_path_factory.mktemp("cheap"), CHEAP, mirror=data_mirror))


@pytest.mark.slow
@pytest.mark.parametrize("case", ["another experiment", "a substring of a string", "exit code as a string",
                                  "episodes as a list", "a FIFO as run.json", "a hard link", "a sparse 2 GiB file"])
def test_tumbench_publish_refuses_what_it_cannot_check_with_exit_2(cheap_run, tmp_path, case):
    """The walk-through's commands on a real run folder: exit 2, no traceback, no hang, reports/ untouched."""
    import subprocess
    import sys

    folder = tmp_path / "crafted"
    edits, reason = {
        "another experiment": ({"experiment": "ablation_tolerance", "sweep_experiment": False,
                                "experiment_datasets": []}, "config.yaml says experiment.name is 'fig13'"),
        "a substring of a string": ({"dataset": "kitchen", "experiment_datasets": "tum_kitchen_x"},
                                    "experiment_datasets is 'tum_kitchen_x' (str), expected a list of strings"),
        "exit code as a string": ({"exit_code": "0"}, "exit_code is '0' (str), expected an integer"),
        "episodes as a list": ({"episodes": ["failed"]}, "episodes is ['failed'] (list), expected an object"),
        "a FIFO as run.json": ({}, "run.json is a FIFO, not a regular file"),
        "a hard link": ({}, "hard link"),
        "a sparse 2 GiB file": ({}, "results_big.csv (2147483648 bytes (2048.0 MiB)); a published file is at most"),
    }[case]
    _copy(cheap_run, folder, **edits)
    if case == "a FIFO as run.json":
        (folder / "run.json").unlink()
        os.mkfifo(folder / "run.json")
    elif case == "a hard link":
        (tmp_path / "secret.txt").write_text("secret\n")
        os.link(tmp_path / "secret.txt", folder / "notes.txt")
    elif case == "a sparse 2 GiB file":
        with open(folder / "results_big.csv", "wb") as fh:
            fh.truncate(2 * 2**30)
    reports = PROJECT_ROOT / "reports"
    before = sorted((p.name, p.stat().st_mtime_ns) for p in reports.iterdir())
    out = subprocess.run([sys.executable, "-m", "pipeline.publish", str(folder)], capture_output=True, text=True,
                         timeout=60, cwd=tmp_path)
    assert out.returncode == 2 and reason in out.stderr, (case, out.stderr)
    assert "Traceback" not in out.stderr, out.stderr
    assert sorted((p.name, p.stat().st_mtime_ns) for p in reports.iterdir()) == before


def test_the_number_of_files_and_the_size_of_a_config_are_bounded(pub, tmp_path, monkeypatch):
    import pipeline.publish as publish_mod

    run, reports = pub
    monkeypatch.setattr(publish_mod, "MAX_REPORT_FILES", 5)
    _refused(run, _copy(RUN, tmp_path / "many"), "more than 5 files (at least", "at most 5 files")
    monkeypatch.undo()
    monkeypatch.setattr(publish_mod, "check_git", lambda commit: "HEAD")
    padded = _copy(RUN, tmp_path / "padded")
    with open(padded / "config.yaml", "a") as fh:
        fh.write("#" * (publish_mod.MAX_CONFIG_BYTES + 1) + "\n")
    _refused(run, padded, "config.yaml", "at most", "MAX_CONFIG_BYTES")
    assert not (reports / "fig13").exists()


def test_a_file_or_a_missing_path_is_no_run_folder(pub, tmp_path):
    run, _ = pub
    (tmp_path / "file.txt").write_text("x\n")
    for path in (tmp_path / "file.txt", tmp_path / "missing"):
        _refused(run, path, "has no readable run.json")


@pytest.mark.parametrize("edit, named", [
    (None, None),
    ({"segmenter": {"_target_": "pipeline.segmenters.uniform.UniformSegmenter"}}, "segmenter._target_"),
    ({"matching": {"tolerance": 7}}, "matching.tolerance"),
    ({"seed": 3}, "seed"),
])
def test_what_a_run_ran_is_compared_with_its_experiment_composed_afresh(tmp_path, edit, named):
    """run.json's override list is the run's word; its config.yaml is what it ran. A run whose
    list was edited to drop segmenter=uniform (and .hydra/overrides.yaml with it) still ran the
    uniform baseline: its config says so, against the committed experiment composed anew."""
    import shutil

    import yaml

    from pipeline.publish import config_changes

    folder = tmp_path / "run"
    shutil.copytree(PROJECT_ROOT / "reports" / "fig13", folder)
    status = json.loads((folder / "run.json").read_text())
    if edit:
        cfg = yaml.safe_load((folder / "config.yaml").read_text())
        for key, value in edit.items():
            cfg[key] = {**cfg[key], **value} if isinstance(value, dict) else value
        (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    changes = config_changes(status, folder)
    if named is None:
        assert changes == [], changes  # the published Fig. 13 run is the experiment
    else:
        assert [c.split("=", 1)[0] for c in changes] == [named], changes


def test_a_report_folder_that_is_a_link_is_refused_and_left_alone(pub, tmp_path):
    """reports/fig13 as a link to a folder elsewhere: publish swapped the link out, died with a
    traceback and left a hidden link behind; now it is refused before anything is made."""
    run, reports = pub
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "mine.txt").write_text("mine\n")
    reports.mkdir()
    (reports / "fig13").symlink_to(elsewhere, target_is_directory=True)
    _refused(run, _copy(RUN, tmp_path / "run"), "symbolic link")
    assert sorted(p.name for p in reports.iterdir()) == ["fig13"] and (reports / "fig13").is_symlink()
    assert sorted(p.name for p in elsewhere.iterdir()) == ["mine.txt"]
