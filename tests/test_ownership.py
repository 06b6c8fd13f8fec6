"""A run writes only into a folder it created, and removes only what it created.

An existing ``hydra.run.dir`` (a sweep's ``hydra.sweep.dir``, a job's folder) or ``report.dir``
that already holds files, or that lies inside the checkout outside outputs/ and multirun/, is a
bad setting: exit code 2, named, before Hydra writes its files there; so are Hydra's own files
outside the run folder (hydra.output_subdir, the job log), a cache_dir among the project's files,
and sweep jobs sharing a folder or outside runs/. A report folder swapped for a link after the
check is not written through. A run stopped by a bad
setting removes the files Hydra wrote and the folders that did not exist before it, nothing else.
The fast tests call :func:`pipeline.run_folder.check_own_folder` directly; the CLI tests start
``tumbench`` once per place the user meets the rule.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from harness_utils import run_tumbench
from pipeline import PROJECT_ROOT

CHEAP = ["dataset=mocap6", 'dataset.episodes=["13_29"]', "segmenter=uniform"]


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` (relative), with its bytes (None for a folder)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


@pytest.fixture()
def checkout_folders():
    """Snapshots of conf/ and reports/fig13/ of the checkout; a test that failed to protect them
    gets them back as they were (new paths removed, changed files rewritten), and fails."""
    roots = [PROJECT_ROOT / "conf", PROJECT_ROOT / "reports" / "fig13"]
    before = {root: _tree(root) for root in roots}
    yield roots
    damaged = []
    for root, tree in before.items():
        now = _tree(root)
        for rel in sorted(set(now) - set(tree), key=len, reverse=True):
            damaged.append(root / rel)
            path = root / rel
            shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink(missing_ok=True)
        for rel, data in tree.items():
            if data is not None and now.get(rel) != data:
                damaged.append(root / rel)
                (root / rel).write_bytes(data)
    assert not damaged, f"the run wrote into the checkout: {damaged}"


def _place(tmp_path: Path, where: str) -> Path:
    """``checkout/<rel>``: that path of the project checkout; else ``<rel>`` below ``tmp_path``."""
    inside = where.startswith("checkout")
    return PROJECT_ROOT / where.removeprefix("checkout").lstrip("/") if inside else tmp_path / where


# -- the rule, called directly -------------------------------------------------------------------
@pytest.mark.parametrize("where, allowed", [
    ("new", True),                      # a folder that does not exist yet: the run makes it
    ("empty", True),                    # an existing empty folder
    ("full", False),                    # an existing folder holding a file of the user's
    ("file", False),                    # a file, not a folder
    ("link_to_full", False),            # a symbolic link to a folder holding files
    ("checkout/conf", False),           # the project's own files
    ("checkout/reports/fig13", False),  # the committed reports
    ("checkout/pipeline/no_such_run", False),  # inside the checkout, outside outputs/ and multirun/
    ("checkout", False),
    ("checkout/outputs", False),        # outputs/ itself is every run's, not one run's folder
    ("checkout/outputs/fig13/a-new-run", True),
    ("checkout/multirun/fig13/a-new-sweep", True),
])
def test_a_run_folder_is_new_or_empty_and_not_among_the_projects_files(tmp_path, where, allowed):
    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_own_folder

    (tmp_path / "empty").mkdir()
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "server.log").write_text("x\n")
    (tmp_path / "file").write_text("x\n")
    (tmp_path / "link_to_full").symlink_to(tmp_path / "full")
    folder = _place(tmp_path, where)
    if allowed:
        check_own_folder("hydra.run.dir", folder)
    else:
        with pytest.raises(ConfigError) as err:
            check_own_folder("hydra.run.dir", folder)
        assert err.value.key == "hydra.run.dir" and str(folder) in err.value.message
    assert (tmp_path / "full" / "server.log").read_text() == "x\n"


def test_a_folder_named_through_a_link_and_dotdot_is_the_folder_the_system_opens(tmp_path):
    """``lnk/../conf`` with ``lnk`` pointing into the checkout is the checkout's conf/ to the
    system (Hydra made it its run folder and failed inside its logging); it reads as another."""
    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_own_folder

    (tmp_path / "lnk").symlink_to(PROJECT_ROOT / "pipeline", target_is_directory=True)
    with pytest.raises(ConfigError, match="follows a symbolic link") as err:
        check_own_folder("hydra.run.dir", tmp_path / "lnk" / ".." / "conf")
    assert str(PROJECT_ROOT.resolve() / "conf") in err.value.message


def test_started_in_a_subfolder_of_the_checkout_the_message_says_where_to_run_from(monkeypatch):
    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_own_folder

    monkeypatch.chdir(PROJECT_ROOT / "pipeline")
    with pytest.raises(ConfigError) as err:
        check_own_folder("hydra.run.dir", "outputs/fig13/a-run")
    assert "subfolder of the checkout" in err.value.message and "Leave the key at its default" not in err.value.message


def _hydra_cfg(run_dir: Path, output_subdir=".hydra", log="{run}/_task.log", **sweep):
    from omegaconf import OmegaConf

    handlers = {"console": {"class": "logging.StreamHandler"}}
    if log is not None:
        handlers["file"] = {"class": "logging.FileHandler", "filename": log.format(run=run_dir)}
    return OmegaConf.create({"hydra": {"output_subdir": output_subdir, "job": {"num": 3},
                                       "job_logging": {"version": 1, "handlers": handlers}, "sweep": sweep}})


@pytest.mark.parametrize("key, value, allowed", [
    ("hydra.output_subdir", ".hydra", True),
    ("hydra.output_subdir", "meta/config", True),
    ("hydra.output_subdir", None, True),                  # Hydra writes no copy of the config
    ("hydra.output_subdir", "../../conf", False),         # overwrote the tracked conf/config.yaml
    ("hydra.output_subdir", "/tmp/victim5", False),       # replaced the user's config.yaml there
    ("hydra.output_subdir", "meta/../../x", False),
    ("hydra.job_logging.handlers.file.filename", "{run}/_task.log", True),
    ("hydra.job_logging.handlers.file.filename", None, True),  # hydra/job_logging=stdout: no file
    ("hydra.job_logging.handlers.file.filename", "/tmp/victim6/notes.txt", False),  # the user's text replaced
    ("hydra.job_logging.handlers.file.filename", "{run}/../notes.txt", False),
    ("hydra.job_logging.handlers.file.filename", "notes.txt", False),  # from the working directory
])
def test_what_hydra_writes_for_a_run_lies_inside_the_run_folder(tmp_path, key, value, allowed):
    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_hydra_paths

    run = tmp_path / "outputs" / "a-run"
    cfg = _hydra_cfg(run, output_subdir=value) if key == "hydra.output_subdir" else _hydra_cfg(run, log=value)
    if allowed:
        check_hydra_paths(cfg, run)
    else:
        with pytest.raises(ConfigError) as err:
            check_hydra_paths(cfg, run)
        assert err.value.key == key and str(run) in err.value.message


@pytest.mark.parametrize("where, allowed", [
    ("checkout/.cache/tumbench", True),   # the default
    ("elsewhere/cache", True),
    ("checkout/conf", False),             # untracked conf/segment/*.npz made the tree dirty
    ("checkout/reports", False),
    ("checkout/outputs/cache", False),    # run folders are the runs'
    ("checkout", False),
])
def test_the_cache_stays_out_of_the_checkout_but_for_its_cache_folder(tmp_path, where, allowed):
    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_cache_dir

    folder = _place(tmp_path, where)
    if allowed:
        check_cache_dir(folder)
    else:
        with pytest.raises(ConfigError) as err:
            check_cache_dir(folder)
        assert err.value.key == "cache_dir" and "outside the checkout" in err.value.message


@pytest.mark.parametrize("where", ["a_run", "a_run/episodes", "a_run/.hydra/x", "a_sweep/runs/0", "a_sweep/runs/1/new"])
def test_a_cache_inside_another_run_folder_is_refused(tmp_path, where):
    """A run folder (or a sweep's) is that run's report, published with it: a cache written into
    it (its segment/ and gmm_fits/) was shipped into reports/ by the next publish."""
    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_cache_dir

    for run in ("a_run", "a_sweep", "a_sweep/runs/0"):
        (tmp_path / run).mkdir(parents=True, exist_ok=True)
        (tmp_path / run / "run.json").write_text("{}")
    for key in ("cache_dir", "segmenter.fit_store", "dataset.download_dir"):
        with pytest.raises(ConfigError, match="inside the run folder") as err:
            check_cache_dir(tmp_path / where, key)
        assert err.value.key == key
    check_cache_dir(tmp_path / "elsewhere")  # beside them: fine


@pytest.mark.parametrize("subdir, allowed", [
    ("runs/${hydra.job.num}", True),                # the default
    ("runs/job_${hydra.job.num}", True),
    ("job_${hydra.job.num}", False),                # not under runs/: the aggregate found no job
    ("same", False),                                # every job in one folder: job 1 overwrote job 0
    ("runs/same", False),
    ("../victim4/${hydra.job.num}", False),         # outside the sweep's folder
    ("runs/../${hydra.job.num}", False),
    ("runs/${hydra.job.num}/deeper", False),
])
def test_every_job_of_a_sweep_has_its_own_folder_where_the_aggregate_reads(tmp_path, subdir, allowed):
    from pipeline.errors import ConfigError
    from pipeline.hydra_callbacks import check_job_folder

    cfg = _hydra_cfg(tmp_path, dir=str(tmp_path / "sweep"), subdir=subdir)
    if allowed:
        assert check_job_folder(cfg, 3) == tmp_path / "sweep" / str(cfg.hydra.sweep.subdir)
    else:
        with pytest.raises(ConfigError) as err:
            check_job_folder(cfg, 3)
        assert err.value.key == "hydra.sweep.subdir" and "runs/${hydra.job.num}" in err.value.message


@pytest.fixture()
def guarded():
    from pipeline.atomic import release_guard

    yield
    release_guard("report")


def test_a_run_folder_swapped_for_a_link_after_the_check_is_not_written_through(tmp_path, guarded):
    """The report's writes go through the folder opened when the run took it: a folder moved
    away and replaced by a link to the user's folder is not written through (the run's files go
    on into the folder it opened); a sub-folder replaced by a link is an error, nothing written."""
    from pipeline.atomic import atomic_write_text
    from pipeline.plotting import plt, save_figure
    from pipeline.run_folder import open_run_folder, write_status

    report, victim = tmp_path / "rd", tmp_path / "victim"
    victim.mkdir()
    for name in ("config.yaml", "index.md", "run.json"):
        (victim / name).write_text("the user's\n")
    open_run_folder(report, status="running")
    atomic_write_text(report / "episodes" / "e1" / "segments.csv", "1\n")
    (tmp_path / "rd").rename(tmp_path / "rd.moved")
    report.symlink_to(victim, target_is_directory=True)
    atomic_write_text(report / "config.yaml", "run's\n")
    atomic_write_text(report / "episodes" / "e2" / "segments.csv", "2\n")
    save_figure(plt.figure(), report / "fig.png")
    write_status(report, status="complete")
    assert _tree(victim) == {name: b"the user's\n" for name in ("config.yaml", "index.md", "run.json")}
    moved = tmp_path / "rd.moved"
    assert (moved / "config.yaml").read_text() == "run's\n" and (moved / "episodes" / "e2" / "segments.csv").exists()
    assert (moved / "fig.png").read_bytes()[:4] == b"\x89PNG" and '"complete"' in (moved / "run.json").read_text()
    assert not [p for p in moved.rglob("*") if p.name.endswith(".tmp")]

    shutil.rmtree(moved / "episodes")
    (moved / "episodes").symlink_to(victim, target_is_directory=True)
    with pytest.raises(OSError, match="link or not a folder"):
        atomic_write_text(report / "episodes" / "index.md", "run's\n")
    assert (victim / "index.md").read_text() == "the user's\n"


def test_a_report_folder_that_holds_files_when_the_run_opens_it_is_refused(tmp_path, guarded):
    from pipeline.errors import ConfigError
    from pipeline.run_folder import open_run_folder

    (tmp_path / "rd").mkdir()
    (tmp_path / "rd" / "index.md").write_text("the user's\n")  # after the check, before the run opened it
    with pytest.raises(ConfigError, match="holds files now") as err:
        open_run_folder(tmp_path / "rd", status="running")
    assert err.value.key == "report.dir" and (tmp_path / "rd" / "index.md").read_text() == "the user's\n"


@pytest.mark.parametrize("extra, subdir, log", [(None, ".hydra", "app.log"), ("results.csv", ".hydra", "app.log"),
                                                 (None, "meta/hydra", "job.txt")])
def test_a_bad_setting_removes_what_the_run_made_and_nothing_else(tmp_path, extra, subdir, log):
    """Hydra's files (wherever hydra.output_subdir and the job log put them in the run folder),
    the run folder and the folders made on the way go; the (empty) folder that existed above them
    stays; a folder holding anything else is left whole."""
    from pipeline.app import _discard_run_folder
    from pipeline.run_folder import check_hydra_paths, folders_made, record_hydra_files, record_own_folder

    (tmp_path / "outputs").mkdir()  # made by the user, empty
    run = tmp_path / "outputs" / "fig13" / "a-run"
    record_own_folder("hydra.run.dir", run)
    record_hydra_files(check_hydra_paths(_hydra_cfg(run, output_subdir=subdir, log="{run}/" + log), run))
    assert folders_made(run) == [run, run.parent] and folders_made(tmp_path / "other") is None
    (run / subdir).mkdir(parents=True)  # what Hydra writes
    (run / subdir / "config.yaml").write_text("x")
    (run / log).write_text("x")
    if extra:
        (run / extra).write_text("x")
    _discard_run_folder(run)
    assert (tmp_path / "outputs").is_dir()
    assert (run / extra).exists() and (run / log).exists() if extra else not (tmp_path / "outputs" / "fig13").exists()


# -- through the CLI -------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("case", ["user's folder", "empty folder", "conf as report.dir", "conf as run dir",
                                  "committed report as run dir", "user's folder as sweep dir",
                                  "user's folder as a job's folder", "Hydra's config copy into conf",
                                  "job log into the user's file", "cache in conf", "report.dir null",
                                  "jobs outside runs/", "jobs in one folder", "report.dir shared by a sweep", "report.dir per job of a sweep",
                                  "Hydra's files renamed, then a bad setting", "run dir in ~",
                                  "job log handler argument"])
def test_a_run_never_writes_into_nor_deletes_a_folder_it_did_not_make(tmp_path, data_mirror, checkout_folders,
                                                                       case):
    """The issue's commands: each exits 2 naming the key, and every folder is as it was."""
    mylogs = tmp_path / "mylogs"
    mylogs.mkdir()
    (mylogs / "server.log").write_text("x\n")
    empty = tmp_path / "empty"
    empty.mkdir()
    args, key = {
        # A bad setting used to remove the user's folder with its files ("the folder Hydra made").
        "user's folder": ([f"hydra.run.dir={mylogs}", "matching.tolerance=abc"], "hydra.run.dir"),
        # An empty folder of the user's may be the run's; a bad setting then empties it again, no more.
        "empty folder": ([f"hydra.run.dir={empty}", "matching.tolerance=abc"], "matching.tolerance"),
        # conf/config.yaml used to be overwritten by the run's resolved config.
        "conf as report.dir": ([f"report.dir={PROJECT_ROOT / 'conf'}"], "report.dir"),
        "conf as run dir": ([f"hydra.run.dir={PROJECT_ROOT / 'conf'}"], "hydra.run.dir"),
        # Refused, but used to leave .hydra/ and app.log in reports/fig13 for `git add` to commit.
        "committed report as run dir": ([f"hydra.run.dir={PROJECT_ROOT / 'reports' / 'fig13'}"], "hydra.run.dir"),
        "user's folder as sweep dir": (["-m", f"hydra.sweep.dir={mylogs}", "seed=0,1"], "hydra.sweep.dir"),
        "user's folder as a job's folder": (["-m", f"hydra.sweep.dir={tmp_path / 'sweep'}",
                                             "hydra.sweep.subdir=../mylogs", "seed=0,1"], "hydra.sweep.subdir"),
        # The tracked conf/config.yaml was overwritten, conf/hydra.yaml and overrides.yaml added.
        "Hydra's config copy into conf": ([f"hydra.run.dir={tmp_path / 'outputs' / 'x1'}",
                                           "hydra.output_subdir=../../conf"], "hydra.output_subdir"),
        "job log into the user's file": ([f"hydra.job_logging.handlers.file.filename={mylogs / 'server.log'}",
                                          "+hydra.job_logging.handlers.file.mode=w"],
                                         "hydra.job_logging.handlers.file.filename"),
        "cache in conf": ([f"cache_dir={PROJECT_ROOT / 'conf'}"], "cache_dir"),
        "report.dir null": (["report.dir=null"], "report.dir"),
        # Both jobs ran, then "aggregated report (no job records)", exit 1.
        "jobs outside runs/": (["-m", f"hydra.sweep.dir={tmp_path / 'sweep'}",
                                "hydra.sweep.subdir=job_${hydra.job.num}", "seed=0,1"], "hydra.sweep.subdir"),
        "jobs in one folder": (["-m", f"hydra.sweep.dir={tmp_path / 'sweep'}", "hydra.sweep.subdir=same",
                                "seed=0,1"], "hydra.sweep.subdir"),
        # Job 0 ran, then job 1 found the folder holding job 0's files.
        # What Hydra wrote under other names is removed as its .hydra/ and app.log are.
        "Hydra's files renamed, then a bad setting": ([f"hydra.run.dir={empty}", "hydra.output_subdir=meta",
                                                       f"hydra.job_logging.handlers.file.filename={empty / 'job.txt'}",
                                                       "matching.tolerance=abc"], "matching.tolerance"),
        "report.dir shared by a sweep": (["-m", f"hydra.sweep.dir={tmp_path / 'sweep'}",
                                          f"report.dir={tmp_path / 'report'}", "seed=0,1"], "report.dir"),
        # Every job ran, then the aggregate found no job's report where it reads them.
        "report.dir per job of a sweep": (["-m", f"hydra.sweep.dir={tmp_path / 'sweep'}",
                                           f"report.dir={tmp_path / 'report'}/${{hydra:job.num}}", "seed=0,1"],
                                          "report.dir"),
        # Hydra made a folder literally named '~' in the working directory.
        "run dir in ~": (['hydra.run.dir="~/tb_run"'], "hydra.run.dir"),
        # "Hydra stopped before tumbench ran", and an empty run folder was left.
        "job log handler argument": ([f"+hydra.job_logging.handlers.file.baseFilename={mylogs / 'server.log'}"],
                                     "hydra.job_logging.handlers.file.baseFilename"),
    }[case]
    out = run_tumbench(tmp_path, [*CHEAP, *args], mirror=data_mirror, check=False)
    assert out.returncode == 2, (out.returncode, out.stdout[-2000:], out.stderr[-3000:])
    assert f"bad setting: {key}" in out.stderr and "Traceback" not in out.stderr, out.stderr[-3000:]
    assert _tree(mylogs) == {"server.log": b"x\n"}
    assert empty.is_dir() and _tree(empty) == {}
    for name in ("outputs", "multirun", ".cache", "sweep", "report", "~"):
        assert not (tmp_path / name).exists(), name


# -- publishing: regular files of a whole run, into reports/<known experiment>/ ------------------
def test_publishing_knows_the_projects_experiments_and_no_other_name():
    from pipeline.publish import known_experiments

    assert sorted(known_experiments()) == sorted(p.stem for p in (PROJECT_ROOT / "conf" / "experiment").glob("*.yaml"))
    published = sorted(p.name for p in (PROJECT_ROOT / "reports").iterdir() if p.is_dir() and not p.name.startswith("."))
    assert set(published) <= set(known_experiments()), "a published report of an experiment publishing refuses"


def test_publishing_copies_regular_files_only_and_follows_no_link(tmp_path):
    import os

    from pipeline.publish import PublishRefused, copy_regular_files

    run, outside = tmp_path / "run", tmp_path / "outside"
    (run / "episodes" / "e1").mkdir(parents=True)
    (outside / "folder").mkdir(parents=True)
    (outside / "folder" / "secret.csv").write_text("secret\n")
    for rel in ("index.md", "run.json", "episodes/e1/segments.csv"):
        (run / rel).write_text(rel)
    for rel in ("index.html", "app.log", ".hydra/config.yaml"):  # not published
        (run / rel).parent.mkdir(exist_ok=True)
        (run / rel).write_text(rel)
    os.chmod(run / "run.json", 0o640)
    assert sorted(copy_regular_files(run, tmp_path / "copy")) == ["episodes/e1/segments.csv", "index.md", "run.json"]
    assert (tmp_path / "copy" / "run.json").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "copy" / "episodes" / "e1" / "segments.csv").read_text() == "episodes/e1/segments.csv"

    (run / "episodes" / "e1" / "linked.csv").symlink_to(outside / "folder" / "secret.csv")
    (run / "episodes" / "elsewhere").symlink_to(outside / "folder", target_is_directory=True)
    os.mkfifo(run / "pipe")
    with pytest.raises(PublishRefused) as err:
        copy_regular_files(run, tmp_path / "copy2")
    message = str(err.value)
    for name in ("episodes/e1/linked.csv ->", "episodes/elsewhere ->", "pipe"):
        assert name in message, message
    assert not list((tmp_path / "copy2").rglob("secret.csv"))
