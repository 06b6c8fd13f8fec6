"""A run's folder is its own from the check on: made by the run, never shared, never written through a link.

Between tumbench's "new or empty" check and Hydra's own ``mkdir`` another run given the same
folder, or a link planted there, used to get the folder: two runs mixed their files, and a
link's target had its config.yaml, index.md and .hydra/ replaced. The run now makes the folder
itself (an exclusive ``mkdir``, then opens and locks it), after every other check of the
callback, and removes on a refusal only what it made. Hydra then writes by path: a folder
moved and replaced after the run made it stops the run, and nothing is removed through the
link. Reads of the run's own files go through the folder's descriptor as its writes do. The
races are replayed deterministically: the second claimant (or the link) is put in at the point
between the check and the ``mkdir``.
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import pytest
from omegaconf import OmegaConf, open_dict, read_write

from pipeline import run_folder as rf
from pipeline.errors import ConfigError


def _tree(root: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


@pytest.fixture()
def own():
    """Forget the run folder a test made, and any guarded folder, afterwards."""
    from pipeline.atomic import release_guard

    yield
    release_guard("report")
    release_guard("sweep")
    getattr(rf, "release_own_folder", lambda: None)()  # (the fixture also serves before the fix)


@pytest.fixture()
def victim(tmp_path) -> Path:
    """A user's folder holding names Hydra and a run write."""
    folder = tmp_path / "victim"
    (folder / ".hydra").mkdir(parents=True)
    for name in (".hydra/overrides.yaml", "app.log", "index.md", "run.json"):
        (folder / name).write_text("the user's\n")
    return folder


@pytest.mark.parametrize("exists", [False, True], ids=["new folder", "empty folder"])
@pytest.mark.parametrize("intruder", ["another run takes it", "a link to the user's folder", "the user's file"])
def test_between_the_check_and_the_mkdir_nobody_else_gets_the_run_folder(tmp_path, monkeypatch, own, victim,
                                                                          exists, intruder):
    run = tmp_path / "outputs" / "same"
    if exists:
        run.mkdir(parents=True)
    check, other = rf.check_own_folder, {}

    def check_then_intrude(key, folder):
        missing = check(key, folder)  # the run saw the folder new or empty
        monkeypatch.setattr(rf, "check_own_folder", check)
        if intruder == "another run takes it":
            other.update(rf.claim_own_folder(key, folder))
        elif intruder == "a link to the user's folder":
            run.parent.mkdir(exist_ok=True)
            if exists:
                run.rmdir()
            run.symlink_to(victim, target_is_directory=True)
        else:
            run.mkdir(parents=True, exist_ok=True)
            (run / "notes.txt").write_text("the user's\n")
        return missing

    monkeypatch.setattr(rf, "check_own_folder", check_then_intrude)
    before = _tree(victim)
    try:
        with pytest.raises(ConfigError) as err:
            rf.record_own_folder("hydra.run.dir", run)
        assert err.value.key == "hydra.run.dir" and str(run) in err.value.message
        assert rf.recorded_own_folder() is None and _tree(victim) == before
        if intruder == "another run takes it":  # the first claimant's folder is left to it
            assert run.is_dir() and not run.is_symlink() and os.fstat(other["fd"]).st_ino == run.stat().st_ino
        elif intruder == "the user's file":
            assert (run / "notes.txt").read_text() == "the user's\n"
    finally:
        if other:
            os.close(other["fd"])


def test_a_link_put_in_place_of_the_folder_just_made_is_not_taken(tmp_path, monkeypatch, own, victim):
    """Between the run's mkdir and its O_NOFOLLOW open, the folder is moved and a link put there."""
    run, mkdir = tmp_path / "outputs" / "same", os.mkdir

    def mkdir_then_swap(path, *args, **kwargs):
        mkdir(path, *args, **kwargs)
        if Path(path) == run:
            run.rename(tmp_path / "outputs" / "moved")
            run.symlink_to(victim, target_is_directory=True)

    monkeypatch.setattr(os, "mkdir", mkdir_then_swap)
    before = _tree(victim)
    with pytest.raises(ConfigError, match="put there after the run made it") as err:
        rf.record_own_folder("hydra.run.dir", run)
    assert err.value.key == "hydra.run.dir" and _tree(victim) == before and rf.recorded_own_folder() is None


@pytest.fixture(scope="module")
def composed():
    """The project's config as `tumbench` composes it (once: composing costs a second), inside
    Hydra's context (validate_jobs and job_overrides use its config loader)."""
    from hydra import initialize_config_dir
    from hydra.core.hydra_config import HydraConfig

    from conftest import compose_config
    from pipeline import PROJECT_ROOT

    cfg = compose_config("dataset=mocap6", return_hydra_config=True)
    with initialize_config_dir(config_dir=str(PROJECT_ROOT / "conf"), version_base="1.3"):
        yield cfg
    HydraConfig.instance().cfg = None


def _with(cfg, **values):
    """A copy of ``cfg`` with dotted keys set (hydra's too)."""
    cfg = copy.deepcopy(cfg)
    with read_write(cfg), open_dict(cfg):
        for key, value in values.items():
            OmegaConf.update(cfg, key, value, force_add=True)
    return cfg


@pytest.mark.parametrize("report, made", [(None, True), ("holds files", False), ("~/x", False)])
def test_the_callback_makes_the_run_folder_after_every_other_check(tmp_path, composed, own, report, made):
    """The folder (and outputs/ above it) is made by the callback, once nothing it checks can
    refuse the run; a refusal leaves nothing made behind."""
    from hydra.core.hydra_config import HydraConfig

    from pipeline.hydra_callbacks import check_run_folders

    run = tmp_path / "outputs" / "a-run"
    values = {"hydra.run.dir": str(run)}
    if report == "holds files":
        (tmp_path / "rd").mkdir()
        (tmp_path / "rd" / "index.md").write_text("the user's\n")
        values["report.dir"] = str(tmp_path / "rd")
    elif report:
        values["report.dir"] = report
    try:
        if made:
            check_run_folders(_with(composed, **values))
            assert run.is_dir() and not list(run.iterdir()) and rf.recorded_own_folder() == ("hydra.run.dir", run)
            assert rf.folders_made(run) == [run, run.parent]
        else:
            with pytest.raises(SystemExit) as exc:
                check_run_folders(_with(composed, **values))
            assert exc.value.code == 2 and not (tmp_path / "outputs").exists() and rf.recorded_own_folder() is None
    finally:
        HydraConfig.instance().cfg = None


def test_a_run_folder_replaced_after_the_run_made_it_stops_the_run_and_nothing_goes_through_the_link(
        tmp_path, own, victim):
    """The walk-through's variant: moved away and replaced by a link once Hydra had written
    .hydra/. The clean-up of a bad setting removes nothing through the link (the user's folder
    holds only names Hydra writes), and the run refuses to go on."""
    from pipeline.app import _discard_run_folder

    for name in ("index.md", "run.json"):
        (victim / name).unlink()  # left: .hydra/overrides.yaml and app.log, Hydra's names
    run = tmp_path / "outputs" / "nr9"
    rf.record_own_folder("hydra.run.dir", run)
    rf.record_hydra_files([run / ".hydra", run / "app.log"])
    (run / ".hydra").mkdir(parents=True)  # what Hydra writes by path
    (run / ".hydra" / "config.yaml").write_text("run's\n")
    (run / "app.log").write_text("run's\n")
    before = _tree(victim)
    run.rename(tmp_path / "outputs" / "nr9.moved")
    run.symlink_to(victim, target_is_directory=True)
    _discard_run_folder(run)
    assert _tree(victim) == before and run.is_symlink()
    with pytest.raises(ConfigError, match="moved or replaced") as err:
        rf.check_own_folder_kept(", before the job started")
    assert err.value.key == "hydra.run.dir" and str(victim) in err.value.message
    with pytest.raises(ConfigError, match="moved or replaced"):
        rf.open_run_folder(run, status="running")
    assert _tree(victim) == before


def test_a_run_folder_made_by_the_run_is_removed_when_hydra_stops_before_the_task(tmp_path, own):
    """Hydra fails as it sets up the job (its log handler) after the run made the folder: the
    folder, and the folders made above it, go; the message names the folder."""
    from pipeline.app import _refused_message

    run = tmp_path / "outputs" / "r3x"
    rf.record_own_folder("hydra.run.dir", run)
    rf.record_hydra_files([run / ".hydra", run / "app.log"])
    (run / "app.log").write_text("")  # opened by the handler Hydra made before the one that failed
    message = _refused_message()
    assert str(run) in message and "hydra.job_logging" in message and not (tmp_path / "outputs").exists()


def test_after_a_swap_the_run_reads_back_its_own_files_and_keeps_its_record(tmp_path, own, victim):
    """index.html is rendered from the run's index.md, and the last run.json keeps every field,
    though report.dir now is a link to the user's folder (they were read through the link)."""
    from pipeline.atomic import atomic_write_text, folder_now
    from pipeline.stages.report_html import write_report_html

    report = tmp_path / "rd"
    rf.open_run_folder(report, experiment="fig13", dataset="mocap6", status="running")
    atomic_write_text(report / "index.md", "the run's report\n")
    before = _tree(victim)
    report.rename(tmp_path / "rd.moved")
    report.symlink_to(victim, target_is_directory=True)
    write_report_html(report / "index.md", "tumbench fig13")
    rf.write_status(report, status="complete")
    moved = tmp_path / "rd.moved"
    assert "the run's report" in (moved / "index.html").read_text() and "the user" not in (moved / "index.html").read_text()
    assert json.loads((moved / "run.json").read_text()) == {"experiment": "fig13", "dataset": "mocap6",
                                                            "status": "complete"}
    assert rf.read_status(report)["status"] == "complete" and _tree(victim) == before
    assert folder_now(report) == moved.resolve()  # the summary names where the run's files are


def test_after_a_swap_the_clean_up_of_earlier_files_removes_nothing_through_the_link(tmp_path, own):
    """A rerun removes the episode files its last run listed in .tumbench-written; with the run
    folder swapped for a link to another run's folder, that run's listed files used to go."""
    from pipeline.atomic import atomic_write_text
    from pipeline.stages import report as rep

    other = tmp_path / "other_run" / "episodes" / "e"
    other.mkdir(parents=True)
    for name in ("segments.csv", "reference.csv"):
        (other / name).write_text("another run's\n")
    (other / rep.WRITTEN_LIST).write_text("segments.csv\nreference.csv\n")
    before = _tree(tmp_path / "other_run")
    report = tmp_path / "rd"
    rf.open_run_folder(report, experiment="fig13", dataset="mocap6", status="running")
    atomic_write_text(report / "episodes" / "e" / "old.png", "ours, from a run before\n")
    atomic_write_text(report / "episodes" / "e" / rep.WRITTEN_LIST, "old.png\n")
    report.rename(tmp_path / "rd.moved")
    report.symlink_to(tmp_path / "other_run", target_is_directory=True)
    rep._remove_earlier_files(report / "episodes" / "e")
    assert _tree(tmp_path / "other_run") == before
    assert not (tmp_path / "rd.moved" / "episodes" / "e" / "old.png").exists()  # ours went, through the descriptor


@pytest.mark.parametrize("template, resolves", [
    ("{tmp}/rr/${{hydra:job.num}}", ["0", "1"]),
    ("{tmp}/rr/${{matching.tolerance}}", ["3", "4"]),  # was every job's the last value, 4
    ("{tmp}/rr/${{hydra.job.num}}", None),             # Hydra's node: not in a job's config
])
def test_each_jobs_report_dir_is_resolved_as_hydra_resolves_it_for_that_job(tmp_path, composed, template, resolves):
    from hydra.core.hydra_config import HydraConfig

    from pipeline.hydra_callbacks import _report_dir, job_overrides

    setting = "report.dir=" + template.format(tmp=tmp_path)
    sweep = _with(composed, **{"hydra.overrides.task": ["matching.tolerance=3,4", setting]})
    jobs = job_overrides(sweep)
    assert all("/rr/$" in job[-1] for job in jobs), jobs  # as written (escaped), not resolved by the parent
    try:
        for num, tolerance in enumerate((3, 4)):
            job = _with(composed, **{"matching.tolerance": tolerance, "report.dir": template.format(tmp=tmp_path),
                                     "hydra.job.num": num, "hydra.runtime.output_dir": str(tmp_path / f"job{num}")})
            HydraConfig.instance().set_config(job)
            with open_dict(job):
                del job["hydra"]  # as Hydra hands the job its config
            if resolves is None:
                with pytest.raises(ConfigError, match=r"\$\{hydra:job.num\}") as err:
                    _report_dir(job, tmp_path / f"job{num}")
                assert err.value.key == "report.dir"
                break
            assert _report_dir(job, tmp_path / f"job{num}") == tmp_path / "rr" / resolves[num]
    finally:
        HydraConfig.instance().cfg = None


@pytest.mark.parametrize("key, call", [
    ("hydra.run.dir", lambda tmp: rf.check_own_folder("hydra.run.dir", "~/tb_run")),
    ("cache_dir", lambda tmp: rf.check_cache_dir("~/cache")),
    ("hydra.output_subdir", lambda tmp: rf.check_inside("hydra.output_subdir", "~/x", tmp, "Hydra's copy")),
    ("report.dir", lambda tmp: __import__("pipeline.validation").validation.check_text(
        OmegaConf.create({"report": {"dir": "~/rd"}}), "report.dir", path=True)),
])
def test_a_path_beginning_with_a_tilde_is_refused_naming_the_key(tmp_path, monkeypatch, key, call):
    """Hydra made a folder literally named '~' in the working directory (a trap for rm -rf ~)."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"\$\{oc.env:HOME\}") as err:
        call(tmp_path)
    assert err.value.key == key and not list(tmp_path.iterdir())


def test_what_hydra_cannot_set_up_is_named_before_the_folder_is_made(tmp_path):
    """An argument the log handler's class does not take, and a run folder below a broken link:
    each named by its key (they used to give "Hydra stopped before tumbench ran")."""
    from pipeline.run_folder import check_hydra_paths, check_log_handler

    cfg = OmegaConf.create({"hydra": {"output_subdir": None, "job_logging": {"handlers": {"file": {
        "class": "logging.FileHandler", "filename": str(tmp_path / "run" / "app.log"),
        "baseFilename": str(tmp_path / "other.log")}}}}})
    with pytest.raises(ConfigError, match="takes no argument 'baseFilename'") as err:
        check_hydra_paths(cfg, tmp_path / "run")
    assert err.value.key == "hydra.job_logging.handlers.file.baseFilename"
    check_log_handler("h", {"class": "logging.handlers.RotatingFileHandler", "filename": "x", "maxBytes": 10})
    (tmp_path / "lk6").symlink_to(tmp_path / "gone")
    with pytest.raises(ConfigError, match="broken symbolic link") as err:
        rf.check_own_folder("hydra.run.dir", tmp_path / "lk6" / "sub")
    assert err.value.key == "hydra.run.dir"


def test_a_sweep_whose_folder_is_replaced_stops_before_the_next_job(tmp_path, own, victim):
    """Hydra writes each job's .hydra/ and log by path before the job's task runs: a sweep folder
    swapped for a link to another sweep while job 0 ran would get job 1's files. The end of
    each job checks the sweep's folder and ends the sweep (SystemExit: Hydra's launcher catches
    a job's Exception and goes on)."""
    from pipeline import app

    sweep = tmp_path / "multirun" / "s"
    rf.record_own_folder("hydra.sweep.dir", sweep)
    app._stop_sweep_if_moved()  # untouched: the sweep goes on
    before = _tree(victim)
    sweep.rename(tmp_path / "s.moved")
    sweep.symlink_to(victim, target_is_directory=True)
    with pytest.raises(SystemExit) as stop:
        app._stop_sweep_if_moved()
    assert stop.value.code == 2 and _tree(victim) == before
