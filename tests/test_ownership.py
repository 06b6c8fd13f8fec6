"""A run writes only into a folder it created, and removes only what it created.

An existing ``hydra.run.dir`` (a sweep's ``hydra.sweep.dir``, a job's folder) or ``report.dir``
that already holds files, or that lies inside the checkout outside outputs/ and multirun/, is a
bad setting: exit code 2, named, before Hydra writes its files there. A run stopped by a bad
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
    folder = PROJECT_ROOT / where.removeprefix("checkout").lstrip("/") if where.startswith("checkout") else tmp_path / where
    if allowed:
        check_own_folder("hydra.run.dir", folder)
    else:
        with pytest.raises(ConfigError) as err:
            check_own_folder("hydra.run.dir", folder)
        assert err.value.key == "hydra.run.dir" and str(folder) in err.value.message
    assert (tmp_path / "full" / "server.log").read_text() == "x\n"


@pytest.mark.parametrize("extra", [None, "results.csv"])
def test_a_bad_setting_removes_what_the_run_made_and_nothing_else(tmp_path, extra):
    """Hydra's files, the run folder and the folders made on the way go; the (empty) folder that
    existed above them stays; a folder holding anything else is left whole."""
    from pipeline.app import _discard_run_folder
    from pipeline.run_folder import folders_made, record_own_folder

    (tmp_path / "outputs").mkdir()  # made by the user, empty
    run = tmp_path / "outputs" / "fig13" / "a-run"
    record_own_folder("hydra.run.dir", run)
    assert folders_made(run) == [run, run.parent] and folders_made(tmp_path / "other") is None
    (run / ".hydra").mkdir(parents=True)  # what Hydra writes
    (run / ".hydra" / "config.yaml").write_text("x")
    (run / "app.log").write_text("x")
    if extra:
        (run / extra).write_text("x")
    _discard_run_folder(run)
    assert (tmp_path / "outputs").is_dir()
    assert (run / extra).exists() and (run / "app.log").exists() if extra else not (tmp_path / "outputs" / "fig13").exists()


# -- through the CLI -------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("case", ["user's folder", "empty folder", "conf as report.dir", "conf as run dir",
                                  "committed report as run dir", "user's folder as sweep dir",
                                  "user's folder as a job's folder"])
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
    }[case]
    out = run_tumbench(tmp_path, [*CHEAP, *args], mirror=data_mirror, check=False)
    assert out.returncode == 2, (out.returncode, out.stdout[-2000:], out.stderr[-3000:])
    assert f"bad setting: {key}" in out.stderr and "Traceback" not in out.stderr, out.stderr[-3000:]
    assert _tree(mylogs) == {"server.log": b"x\n"}
    assert empty.is_dir() and _tree(empty) == {}
    for name in ("outputs", "multirun", ".cache", "sweep"):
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
