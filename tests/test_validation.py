"""Every bad setting is found by one validation pass before any work, and named by its key.

The table runs in this process on the composed config (what `tumbench` validates); the CLI tests
in test_runs.py check the wiring around it for a few rows: exit code 2, the message on stderr, no
fit and nothing written, and the one here the matching and bounded keys, in a run and in a sweep.
Every key of the composed configs is held to a check (checked_keys), and every segmenter
parameter to its class's check_params.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import compose_config
from pipeline import PROJECT_ROOT
from pipeline.errors import ConfigError
from pipeline.validation import validate_config

#: (override, the key its error must name). test_runs.py runs some of them through the CLI.
BAD_SETTINGS = [
    ("matching.tolerance=abc", "matching.tolerance"),
    ("matching.tolerance=1.5", "matching.tolerance"),
    ("matching.tolerance=-1", "matching.tolerance"),
    ("matching.rule=bogus", "matching.rule"),
    ("matching.min_reference_length=true", "matching.min_reference_length"),
    ("dataset.mirror=/nonexistent/mirror", "dataset.mirror"),
    ("report.dir=/etc/passwd/run", "report.dir"),  # below a file: it cannot be made
    ("segmenter._target_=no_such_module.Segmenter", "segmenter._target_"),
    ("+segmenter.no_such_parameter=3", "segmenter"),
    ("dataset.episodes=[0-0,0-0]", "dataset.episodes"),
    ("dataset.episodes=[9-9]", "dataset.episodes"),
    ("dataset.episodes=[]", "dataset.episodes"),  # an empty selection, not "all" (null is all)
    ("dataset.reference_streams=feet", "dataset.reference_streams"),
    ("segment_timeout_s=abc", "segment_timeout_s"),
    ("experiment.name=../escape", "experiment.name"),
    ("dataset.download_deadline_s=0", "dataset.download_deadline_s"),
    ("dataset.download_deadline_s=soon", "dataset.download_deadline_s"),
    # The segmenter's own checks that need no data (Segmenter.check_params), before any fit,
    # named by the parameter.
    ("segmenter.tol=abc", "segmenter.tol"),
    ("segmenter.tol=inf", "segmenter.tol"),
    ("segmenter.k_search=everything", "segmenter.k_search"),
    ("segmenter.ratio_range=[0.9,1.5]", "segmenter.ratio_range"),
    ("segmenter.ratio_range=[0.9]", "segmenter.ratio_range"),
    ("segmenter.k_min=abc", "segmenter.k_min"),
    ("segmenter.k_max=0", "segmenter.k_max"),
    ("segmenter.k_min=20 segmenter.k_max=10", "segmenter.k_max"),
    ("segmenter.n_components=0", "segmenter.n_components"),
    ("segmenter.n_dims=[0]", "segmenter.n_dims"),
    ("segmenter.n_dims=abc", "segmenter.n_dims"),
    ("segmenter.reg_covar=inf", "segmenter.reg_covar"),
    ("segmenter.max_iter=true", "segmenter.max_iter"),
    ("segmenter.n_init=0", "segmenter.n_init"),
    ("segmenter=hmm segmenter.covariance_type=tied", "segmenter.covariance_type"),
    ("segmenter=hmm segmenter.standardize=abc", "segmenter.standardize"),
    ("segmenter=hmm segmenter.tol=inf", "segmenter.tol"),
    ("segmenter=velocity segmenter.zvc_window=4", "segmenter.zvc_window"),
    ("segmenter=kernel_cpd segmenter.pca_components=1.5", "segmenter.pca_components"),
    ("segmenter=uniform segmenter.n_segments=0", "segmenter.n_segments"),
    # Every value has a type and a range that says what is sensible: the matching and chance
    # keys, seeds (numpy's RandomState takes [0, 2**32 - 1]), sizes and counts with an upper bound.
    ("matching.reading=foo", "matching.reading"),
    ("matching.curve_readings=[both_ends,middle]", "matching.curve_readings[1]"),
    ("matching.chance.draws=-5", "matching.chance.draws"),
    ("matching.chance.draws=10000000", "matching.chance.draws"),
    ("matching.chance.level=95", "matching.chance.level"),
    ("matching.chance.max_standard_error=nan", "matching.chance.max_standard_error"),
    ("matching.chance.seed=99999999999999999999", "matching.chance.seed"),
    ("seed=99999999999999999999", "seed"),
    ("report.dpi=100000", "report.dpi"),
    ("report.study_results=[a]", "report.study_results"),
    ("cache_dir=/etc/passwd/cache", "cache_dir"),
    ("imports=mymetrics", "imports"),
    ("tracking.experiment_name=''", "tracking.experiment_name"),
    ("experiment.description=[a]", "experiment.description"),
    ("experiment.episodes.tum_kitchen=abc", "experiment.episodes.tum_kitchen"),
    ("dataset.cross_check=abc", "dataset.cross_check"),
    ("dataset.representation=quaternions", "dataset.representation"),
    ("dataset.skeleton=[a]", "dataset.skeleton"),
    ("segmenter.fit_store_max_mb=1e308", "segmenter.fit_store_max_mb"),
    ("segmenter.n_jobs=1000", "segmenter.n_jobs"),
    ("segmenter.random_state=99999999999999999999", "segmenter.random_state"),
    ("segmenter.sweep_cache=[a]", "segmenter.sweep_cache"),
    ("segmenter.max_memory_mb=0", "segmenter.max_memory_mb"),
    ("segmenter=clasp segmenter.window_size=mwf", "segmenter.window_size"),
    ("segmenter=binseg segmenter.jump=0", "segmenter.jump"),
    ("segmenter=pelt_ar segmenter.n_segments=3", "segmenter.n_segments"),
]


def _config(tmp_path, *overrides):
    """The config as a job of ``tumbench`` sees it, started in ``tmp_path``: composed, with Hydra's
    runtime values (cwd, run folder) set, and no data mirror unless an override names one."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    cfg = compose_config("dataset.mirror=null", *overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.cwd = str(tmp_path)
        cfg.hydra.runtime.output_dir = str(tmp_path / "run")
    HydraConfig.instance().set_config(cfg)  # unset again by the autouse fixture below
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg


@pytest.fixture(autouse=True)
def _no_hydra_config_after():
    from hydra.core.hydra_config import HydraConfig

    yield
    HydraConfig.instance().cfg = None


@pytest.mark.parametrize("override, key", BAD_SETTINGS)
def test_bad_setting_is_refused_naming_its_key(override, key, tmp_path):
    cfg = _config(tmp_path, *override.split())
    with pytest.raises(ConfigError) as err:
        validate_config(cfg)
    assert err.value.key == key, str(err.value)
    assert not list(tmp_path.iterdir()), "validation wrote something"


def test_the_defaults_pass(tmp_path):
    validate_config(_config(tmp_path))


def test_a_segmenter_value_is_refused_in_the_segmenters_own_words(tmp_path):
    with pytest.raises(ConfigError, match=r"segmenter.tol: PcaBicGmmSegmenter: tol must be a finite number in \(0, 1000\]"):
        validate_config(_config(tmp_path, "segmenter.tol=abc"))


@pytest.mark.parametrize("override", ["segmenter.k_max=null", "segmenter.n_dims=all", "segmenter.n_dims=[2,3]",
                                      "segmenter.n_components=reference", "segmenter.reg_covar=0",
                                      "segmenter.time_reg_covar=null", "segmenter.n_jobs=-1",
                                      "segmenter=hmm segmenter.pca_components=null"])
def test_valid_segmenter_values_pass(override, tmp_path):
    validate_config(_config(tmp_path, *override.split()))


# -- every key of the composed config has a check --------------------------------------------
#: Keys no check reads, and why. Everything else a composed config holds must be read (and so
#: checked) by the validation pass: a key added to conf/ without a check fails the test below.
UNCHECKED = {
    # One mapping per variant of {dotted key: value}: each is checked as the job that applies it
    # (apply_variant, then the same pass), not as a leaf of the experiment.
    "experiment.variants.",
}

#: Compositions whose leaves together are every key of conf/: each experiment, dataset, segmenter
#: class and tracking option at least once (fig13's keys are a subset of every experiment's).
COMPOSITIONS = [
    "experiment=ablation_pca_range",  # its variants set the paper segmenter's keys
    "experiment=reproduction_study dataset=mocap6 tracking=none segmenter=uniform",
    "experiment=compare_segmenters dataset=robot_demos segmenter=hmm",
    "experiment=ablation_tolerance segmenter=kernel_cpd",
    "segmenter=velocity",
    "segmenter=pelt",
    "experiment=tuning dataset=mocap6 segmenter=velocity",
]


def _leaves(node, prefix=""):
    """Dotted keys of every value of a plain config (a list is one value)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, f"{prefix}{k}.")
    else:
        yield prefix.rstrip(".")


@pytest.mark.parametrize("overrides", COMPOSITIONS)
def test_every_key_of_the_composed_config_is_checked(overrides, tmp_path):
    from omegaconf import OmegaConf

    from pipeline.stages.runner import apply_variant
    from pipeline.validation import checked_keys

    cfg = apply_variant(_config(tmp_path, *overrides.split()))
    checked = checked_keys(cfg)
    leaves = set(_leaves(OmegaConf.to_container(cfg, resolve=False)))
    missing = sorted(k for k in leaves - checked if not k.startswith(tuple(UNCHECKED)))
    assert not missing, f"keys no check reads (give each a type and a range in pipeline.validation): {missing}"


class _Hostile:
    """A value no parameter accepts (not a number, a text, a list, null or a bool)."""

    def __repr__(self):
        return "<hostile>"


SEGMENTERS = ["pca_bic_gmm", "hmm", "kernel_cpd", "pelt", "uniform", "velocity"]


@pytest.mark.parametrize("name", SEGMENTERS)
def test_every_segmenter_parameter_is_checked_before_any_data(name):
    """checked_keys counts each parameter of the segmenter's class as checked by its check_params:
    hold each to that, with a value no parameter accepts."""
    from hydra.utils import get_class

    from conftest import segmenter_config
    from pipeline.renamed import RENAMED

    params = segmenter_config(name)
    cls = get_class(params.pop("_target_"))
    unchecked = []
    for key, value in params.items():
        if value == RENAMED:  # a renamed parameter's old name: pipeline.renamed checks it
            continue
        segmenter = cls(**{**params, key: _Hostile()})
        try:
            segmenter.check_params()
        except (ValueError, TypeError) as exc:
            assert key in str(exc), f"{name}.{key}: the message does not name the parameter: {exc}"
        else:
            unchecked.append(key)
    assert not unchecked, f"{name}: check_params accepts anything for {unchecked}"


#: ``dataset=mocap6 'dataset.episodes=["13_29"]' segmenter=uniform``: the cheapest run.
CHEAP = ["dataset=mocap6", 'dataset.episodes=["13_29"]', "segmenter=uniform"]


@pytest.mark.slow
@pytest.mark.parametrize("args, key", [
    (["matching.reading=foo"], "matching.reading"),
    (["-m", "matching.reading=both_ends,foo"], "matching.reading"),  # job 1 of 2: no job runs
    (["report.dpi=100000"], "report.dpi"),  # was a MemoryError in the report stage
    (["-m", "experiment=tuning", "+segmenter.search.grid.n_segments=[3,0]"], "segmenter.search.grid.n_segments[1]"),
    # Beyond every sensible bound: job 0 would run, job 1 overflow after it (no job runs).
    (["-m", "matching.tolerance=4,99999999999999999999"], "matching.tolerance"),
    (["segmenter.n_segments=99999999999999999999"], "segmenter.n_segments"),
    # A user's own SQLite database is not migrated into ({tmp}: the test's folder, holding it).
    (["tracking=mlflow", "tracking.uri=sqlite:///{tmp}/user.db"], "tracking.uri"),
])
def test_a_bad_matching_or_bounded_value_exits_2_before_any_work(tmp_path, data_mirror, args, key):
    from harness_utils import make_toy_project, run_tumbench

    make_toy_project(tmp_path)
    _sqlite(tmp_path / "user.db", "contacts")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    before = {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    out = run_tumbench(tmp_path, [*CHEAP, *args], mirror=data_mirror, check=False)
    assert out.returncode == 2, (out.returncode, out.stderr[-2000:])
    assert f"bad setting: {key}: " in out.stderr and "Traceback" not in out.stderr, out.stderr[-2000:]
    if "matching.reading=both_ends,foo" in args:
        assert "(job 1 of jobs 0-1: matching.reading=foo; no job was run)" in out.stderr, out.stderr[-2000:]
    assert {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()} == before, "a bad setting left or changed files"



# -- a segmenter's search space (pipeline.search_space) -------------------------------------
@pytest.mark.parametrize("overrides, key, words", [
    (["+segmenter.search.grid.n_segmnts=[2,3]", "segmenter=uniform"], "segmenter.search.grid.n_segmnts",
     "not a parameter of UniformSegmenter"),
    (["segmenter=pelt", "segmenter.search.grid.model=[]"], "segmenter.search.grid.model", "an empty list"),
    (["segmenter=pelt", "segmenter.search.grid.model=[l2,l3]"], r"segmenter.search.grid.model\[1\]",
     "'l3' is refused by PeltSegmenter"),
    (["segmenter.search.grid.tol=[1e-3,abc]"], r"segmenter.search.grid.tol\[1\]", "tol must be a finite number"),
    (["segmenter=pelt", "segmenter.search.grid.pen={logspace:[-3,3]}"], "segmenter.search.grid.pen.logspace",
     "give three numbers"),
    (["segmenter=pelt", "segmenter.search.grid.model=l2"], "segmenter.search.grid.model", "one range spec"),
    (["segmenter=hmm", "+segmenter.search.grids={}"], "segmenter.search.grids", "not a key of a search space"),
    (["segmenter=velocity", "segmenter.search.source=null"], "segmenter.search.source", "where the space comes"),
    (["experiment=tuning", "experiment.tuning.metrics=[similarity,n_segments]"], r"experiment.tuning.metrics\[1\]",
     "no direction"),
    (["experiment=tuning", "experiment.tuning.max_settings=0"], "experiment.tuning.max_settings", r"in \[1, 100000\]"),
])
def test_a_bad_search_space_is_refused_naming_its_key(tmp_path, overrides, key, words):
    """Every value of a space goes through the segmenter's own check_params, before any fit."""
    with pytest.raises(ConfigError, match=f"{key}.*{words}"):
        validate_config(_config(tmp_path, *overrides))


@pytest.mark.parametrize("name", sorted(p.stem for p in (PROJECT_ROOT / "conf" / "segmenter").glob("*.yaml")))
def test_every_segmenter_declares_a_search_space_that_passes_and_stays_out_of_it(tmp_path, name):
    """Every conf/segmenter/*.yaml has one (experiment=tuning tries it), with its source."""
    from pipeline.search_space import space_grid

    # A segmenter that reads episode metadata (episode:<key>) is composed with a dataset that has it.
    reads_metadata = "episode:" in (PROJECT_ROOT / "conf" / "segmenter" / f"{name}.yaml").read_text()
    overrides = [f"segmenter={name}"] + (["dataset=tssb"] if reads_metadata else [])
    cfg = validate_config(_config(tmp_path, *overrides))
    assert "search" in cfg.segmenter, f"conf/segmenter/{name}.yaml declares no search space (pipeline.search_space)"
    assert cfg.segmenter.search.source.strip()
    grid = space_grid(cfg.segmenter.search)
    assert all(values for values in grid.values())
    from pipeline.validation import _check_segmenter

    from pipeline.validation import _check_dataset

    segmenter = _check_segmenter(cfg, _check_dataset(cfg) if reads_metadata else None)
    assert "search" not in segmenter.get_params()


# -- every number has a bound that says what is sensible --------------------------------------
#: What no integer and no float key takes: beyond every bound (a frame count, an iteration count,
#: a size), and finite, so only a missing bound lets it through.
HUGE = {int: 10**20, float: 1e300}


def _number_leaves(cfg):
    from omegaconf import OmegaConf

    for key in _leaves(OmegaConf.to_container(cfg, resolve=False)):
        value = OmegaConf.select(cfg, key)
        if key.startswith(tuple(UNCHECKED)) or isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        yield key, type(value)


@pytest.mark.parametrize("overrides", COMPOSITIONS)
def test_every_number_of_the_composed_config_has_an_upper_bound(overrides, tmp_path):
    """Each integer and float of conf/ set beyond any sensible value is refused by the one pass,
    naming its key (an int with no maximum, a float with no finite range fails here)."""
    from omegaconf import OmegaConf, open_dict

    from pipeline.stages.runner import apply_variant

    base = apply_variant(_config(tmp_path, *overrides.split()))
    accepted = []
    for key, kind in _number_leaves(base):
        for value in (HUGE[kind], -HUGE[kind]):
            cfg = base.copy()
            with open_dict(cfg):
                OmegaConf.update(cfg, key, value)
            try:
                validate_config(cfg)
            except ConfigError as err:
                assert err.key == key, f"{key}={value}: the error names {err.key}: {err}"
            else:
                accepted.append(f"{key}={value}")
    assert not accepted, f"values beyond any sensible bound pass validation: {accepted}"


@pytest.mark.parametrize("name", SEGMENTERS + ["binseg", "pelt_ar", "zero", "clasp"])
def test_every_segmenter_parameter_refuses_a_huge_number(name):
    """check_params bounds every number, those that default to null included: 1e20 frames,
    iterations or components, and a float of 1e300, are refused, naming the parameter."""
    from hydra.utils import get_class

    from conftest import segmenter_config
    from pipeline.renamed import RENAMED

    params = segmenter_config(name)
    params.pop("search", None)
    cls = get_class(params.pop("_target_"))
    accepted = []
    for key, value in params.items():
        if value == RENAMED:
            continue
        for huge in (HUGE[int], HUGE[float], -HUGE[float]):
            try:
                cls(**{**params, key: huge}).check_params()
            except (ValueError, TypeError) as exc:
                assert key in str(exc), f"{name}.{key}={huge}: the message does not name the parameter: {exc}"
            else:
                accepted.append(f"{key}={huge}")
    assert not accepted, f"{name}: check_params accepts {accepted}"


# -- tracking.uri: a store MLflow may write, found before any work ----------------------------
def _sqlite(path, *tables, experiments="experiment_id, name, artifact_location, lifecycle_stage"):
    """An SQLite file with ``tables``; an ``experiments`` table has MLflow's columns unless told."""
    import sqlite3

    with sqlite3.connect(path) as db:
        for table in tables:
            db.execute(f"CREATE TABLE {table} ({experiments if table == 'experiments' else 'x TEXT'})")
    db.close()
    return path


def _closed_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("case, words", [
    ("foreign", "not an MLflow store"),
    ("foreign_alembic", "not MLflow's experiment_id"),
    ("text", "not an SQLite database"),
    ("fifo", "not a regular file"),
    ("folder", "not a regular file"),
    ("below_a_file", "cannot be a folder"),
    ("proc", "cannot be written"),
    ("http", "no tracking server answers"),
    ("file_uri", r"not a store tumbench can use: give sqlite:///<path>.* or http"),
    ("plain_path", r"not a store tumbench can use: give sqlite:///<path>.* or http"),
    ("postgresql", r"not a store tumbench can use: give sqlite:///<path>.* or http"),
    ("sqlite_memory", r"not a store tumbench can use: give sqlite:///<path>.* or http"),
])
def test_a_tracking_uri_mlflow_cannot_use_is_refused_before_any_work(tmp_path, case, words):
    """A file that is not MLflow's (a user's own SQLite database, a text file, a FIFO) is left as
    it is, not migrated into; a store that cannot be made, or a server that does not answer
    (one short connection attempt), is a bad tracking.uri."""
    import os
    import time

    work = tmp_path / "work"
    work.mkdir()
    target = {"foreign": lambda: _sqlite(work / "user.db", "contacts"),
              # another SQLAlchemy application's: its own alembic_version and an experiments table
              "foreign_alembic": lambda: _sqlite(work / "lab.db", "alembic_version", "experiments", experiments="id, title"),
              "text": lambda: (work / "notes.txt").write_text("my notes\n") and work / "notes.txt",
              "fifo": lambda: os.mkfifo(work / "pipe.db") or work / "pipe.db",
              "folder": lambda: work,
              "below_a_file": lambda: (work / "f").write_text("x") and work / "f" / "mlflow.db",
              "proc": lambda: Path("/proc/tumbench/mlflow.db")}.get(case, lambda: None)()
    uri = {"http": lambda: f"http://127.0.0.1:{_closed_port()}",
           # MLflow's file store (maintenance mode: it raises), a path, a driver tumbench lacks
           "file_uri": lambda: f"file://{work}", "plain_path": lambda: str(work),
           "postgresql": lambda: "postgresql://127.0.0.1:1/x", "sqlite_memory": lambda: "sqlite://",
           }.get(case, lambda: f"sqlite:///{target}")()
    before = {p: p.read_bytes() for p in work.rglob("*") if p.is_file()}
    start = time.monotonic()
    with pytest.raises(ConfigError, match=words) as err:
        validate_config(_config(tmp_path / "cwd", "tracking=mlflow", f"tracking.uri={uri}"))
    assert err.value.key == "tracking.uri", str(err.value)
    assert time.monotonic() - start < 10, "the check took long"
    assert {p: p.read_bytes() for p in work.rglob("*") if p.is_file()} == before, "the file was changed"


@pytest.mark.parametrize("case", ["new", "empty_file", "mlflow"])
def test_a_new_or_mlflow_tracking_store_passes(tmp_path, case):
    from pathlib import Path

    db = tmp_path / "store" / "mlflow.db"
    if case != "new":
        db.parent.mkdir()
        db.touch() if case == "empty_file" else _sqlite(db, "alembic_version", "experiments", "runs")
    validate_config(_config(tmp_path / "cwd", "tracking=mlflow", f"tracking.uri=sqlite:///{db}"))
    assert sorted(p.name for p in Path(tmp_path).rglob("*")) == (["mlflow.db", "store"] if case != "new" else [])


def test_a_store_another_run_is_making_is_waited_for_not_refused(tmp_path):
    """Runs started together on a fresh folder: one makes the schema under <db>.lock (MLflow's
    tables first, alembic_version last), the others' check waits for that lock and then finds
    an MLflow store, not "a user's database"."""
    import threading

    from pipeline.locks import file_lock

    db = tmp_path / "store" / "mlflow.db"
    db.parent.mkdir()
    cfg = _config(tmp_path / "cwd", "tracking=mlflow", f"tracking.uri=sqlite:///{db}")
    held, release = threading.Event(), threading.Event()

    def make_schema():
        with file_lock(Path(str(db) + ".lock")):
            _sqlite(db, "experiments", "runs", "metrics")
            held.set()
            release.wait(10)
            _sqlite(db, "alembic_version")

    maker = threading.Thread(target=make_schema)
    maker.start()
    held.wait(10)
    threading.Timer(0.5, release.set).start()
    try:
        validate_config(cfg)
    finally:
        release.set()
        maker.join()


@pytest.mark.parametrize("case", ["zero", "fifo", "folder", "passwd"])
def test_a_tuning_results_that_is_not_a_tuning_table_is_refused_before_any_work(tmp_path, case):
    """report.tuning_results=/dev/zero was read to the end (21 GB, then the kernel's OOM kill),
    in the report stage after the work; a FIFO hung it."""
    import os

    path = {"zero": lambda: Path("/dev/zero"), "passwd": lambda: Path("/etc/passwd"), "folder": lambda: tmp_path,
            "fifo": lambda: os.mkfifo(tmp_path / "t.csv") or tmp_path / "t.csv"}[case]()
    with pytest.raises(ConfigError) as err:
        validate_config(_config(tmp_path / "cwd", f"report.tuning_results={path}"))
    assert err.value.key == "report.tuning_results", str(err.value)


# -- report.study_results: the study table it must be, read with a bound ----------------------
@pytest.mark.parametrize("case, words", [
    ("missing", "no such file"),
    ("passwd", "not a CSV table|lacks the columns"),
    ("zero", "not a regular file"),
    ("fifo", "not a regular file"),
    ("folder", "not a regular file"),
    ("huge", "more than the"),
])
def test_a_study_results_that_is_not_a_study_table_is_refused(tmp_path, case, words):
    """A missing file or one that is not the reproduction study's study.csv is a bad setting of the
    one pass, read as a regular file only and with a size bound (/dev/zero read for ever)."""
    import os

    from pipeline.stages import study

    path = {"missing": lambda: tmp_path / "none.csv", "passwd": lambda: Path("/etc/passwd"),
            "zero": lambda: Path("/dev/zero"), "fifo": lambda: os.mkfifo(tmp_path / "s.csv") or tmp_path / "s.csv",
            "folder": lambda: tmp_path,
            "huge": lambda: (tmp_path / "big.csv").write_bytes(b"a" * (study.MAX_STUDY_BYTES + 1)) and tmp_path / "big.csv",
            }[case]()
    with pytest.raises(ConfigError, match=words) as err:
        validate_config(_config(tmp_path / "cwd", f"report.study_results={path}"))
    assert err.value.key == "report.study_results", str(err.value)


def test_the_published_study_table_passes_and_a_missing_default_one_is_not_an_error(tmp_path):
    from pipeline.stages.study import latest_study

    validate_config(_config(tmp_path, f"report.study_results={PROJECT_ROOT / 'reports/reproduction_study/study.csv'}"))
    validate_config(_config(tmp_path))  # the default, reports/ of a folder that has none: the report says so
    assert latest_study(tmp_path / "none.csv")[0] is None


# -- paths that are devices, FIFOs or pseudo files ---------------------------------------------
@pytest.mark.parametrize("override, key, words", [
    ("dataset.download_dir=/dev/null", "dataset.download_dir", "not a folder"),
    ("segmenter.fit_store=/dev/null", "segmenter.fit_store", "not a folder"),
    ("segmenter.fit_store=/proc/tumbench", "segmenter.fit_store", "pseudo file system"),
    ("segmenter.sweep_cache=/dev/zero/x", "segmenter.sweep_cache", "not a folder"),
    ("cache_dir=/dev/null", "cache_dir", "not a folder"),
])
def test_a_folder_key_naming_a_device_or_a_pseudo_file_is_refused(tmp_path, override, key, words):
    with pytest.raises(ConfigError, match=words) as err:
        validate_config(_config(tmp_path, override))
    assert err.value.key == key, str(err.value)


@pytest.mark.parametrize("case, words", [("zero", "not a regular file"), ("fifo", "not a regular file"),
                                         ("folder", "not a regular file"), ("missing", "no such file")])
def test_a_local_file_that_is_not_a_regular_file_is_refused_by_what_it_is(tmp_path, case, words):
    import os

    path = {"zero": "/dev/zero", "fifo": tmp_path / "p.bvh", "folder": tmp_path, "missing": tmp_path / "no.bvh"}[case]
    if case == "fifo":
        os.mkfifo(path)
    key = "dataset.local_files.poses_train.bvh"
    with pytest.raises(ConfigError, match=words) as err:
        validate_config(_config(tmp_path / "cwd", f"+dataset.local_files={{poses_train.bvh: '{path}'}}"))
    assert err.value.key == key, str(err.value)


@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_a_mirror_entry_that_is_not_a_regular_file_is_named_as_such(tmp_path, kind):
    import os

    from pipeline import fetch
    from pipeline.manifest import load_manifest

    source = load_manifest("tum_kitchen").file("poses_train.bvh")
    entry = tmp_path / "mirror" / source.name
    entry.parent.mkdir(parents=True)
    os.mkfifo(entry) if kind == "fifo" else entry.mkdir()
    with pytest.raises(fetch.FileUnavailable, match=f"{entry} is not a regular file"):
        fetch._from_mirror(source, fetch._relative_name(source), tmp_path / "mirror", None)


@pytest.mark.parametrize("where, key", [
    ("user folder", "dataset.download_dir"),
    ("checkout conf", "dataset.download_dir"),
    ("checkout conf", "segmenter.fit_store"),
    ("checkout conf", "segmenter.sweep_cache"),
])
def test_a_download_or_fit_folder_of_the_users_own_files_is_refused(tmp_path, where, key):
    """Downloads replace a file of a manifest's name whose checksum differs, and caches write many
    files: neither works in a folder of the user's own files nor among the project's."""
    work = tmp_path / "work"
    work.mkdir()
    if where == "user folder":
        folder = tmp_path / "mydata"
        folder.mkdir()
        (folder / "sensor_data_per_tstep.csv").write_text("the user's own\n")
    else:
        folder = PROJECT_ROOT / "conf"
    overrides = [f"{key}={folder}"] + (["segmenter=pca_bic_gmm"] if key.startswith("segmenter") else [])
    with pytest.raises(ConfigError) as err:
        validate_config(_config(work, *overrides))
    assert err.value.key == key, str(err.value)
    if where == "user folder":
        assert (folder / "sensor_data_per_tstep.csv").read_text() == "the user's own\n"


def test_a_download_folder_tumbench_made_is_accepted_again(tmp_path):
    from pipeline.fetch import DOWNLOAD_MARKER, claim_download_dir

    folder = tmp_path / "downloads"
    claim_download_dir(folder)
    assert (folder / DOWNLOAD_MARKER).is_file()
    (folder / "some_file.csv").write_text("a verified copy\n")
    work = tmp_path / "work"
    work.mkdir()
    validate_config(_config(work, f"dataset.download_dir={folder}"))
