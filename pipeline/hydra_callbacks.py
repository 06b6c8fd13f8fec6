"""Hydra callback of every invocation. Before Hydra makes a run's folder (and writes ``.hydra/``
and the job's log there), it checks that the folder and ``report.dir`` may be the run's own
(:func:`pipeline.run_folder.check_own_folder`: new or empty, not among the project's files), and
that what Hydra writes there (``hydra.output_subdir``, the job's log) stays inside it; then it
makes the folder itself (:func:`pipeline.run_folder.record_own_folder`), so that no other run,
and no link planted there, gets it between the check and Hydra's ``mkdir``.
For sweeps (``tumbench -m ...``): the same for the sweep's folder and every job's (each
``runs/<job number>``, none sharing its folder or ``report.dir`` with another), one MLflow
parent run for the whole sweep, created before any job launches, and one aggregated report after
all jobs end, in the sweep's own folder (``hydra.sweep.dir``: ``multirun/<experiment>/<sweep
id>/``, jobs under ``runs/``).

Jobs learn the sweep's parent run and id through environment variables, which every launcher
passes on to its workers (joblib's processes, submitit's local or SLURM jobs).
"""

from __future__ import annotations

import atexit
import copy
import logging
import os
import sys
import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from pipeline.hydra_context import SWEEP_ENV, SWEEP_KEYS_ENV, task_overrides
from pipeline.mlflow_client import PARENT_ENV

log = logging.getLogger("tumbench")


def swept_keys(config: DictConfig) -> list[str]:
    """The keys a sweep varies: those of ``hydra.sweeper.params`` and every command-line override
    with several values (``segmenter.step=20,30``, ``range(...)``, ``choice(...)``); for Hydra's
    basic sweeper, only those whose value differs between its jobs (``dataset=mocap6`` given on
    the command line over the experiment's swept ``dataset`` is constant)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    keys: list[str] = []
    hydra = config.get("hydra") if "hydra" in config else None
    params = (hydra.get("sweeper") or {}).get("params") if hydra is not None else None
    keys += [str(k) for k in (params or {})]
    task = task_overrides(hydra) if hydra is not None else []
    try:
        parsed = OverridesParser.create().parse_overrides(task)
    except Exception:  # Hydra has already parsed them; never fail a sweep over a name
        parsed = []
    keys += [o.key_or_group for o in parsed if o.is_sweep_override()]
    keys = list(dict.fromkeys(keys))
    try:
        jobs = job_overrides(config) if hydra is not None else None
    except Exception:  # never fail a sweep over a name
        jobs = None
    if jobs and len(jobs) > 1:  # the basic sweeper: only the keys whose value differs between its jobs
        values: dict[str, set] = {}
        for job in jobs:
            for o in job:
                key, _, value = o.partition("=")
                values.setdefault(key.lstrip("+~"), set()).add(value)
        keys = [k for k in keys if len(values.get(k, ())) > 1]
    return keys


BASIC_SWEEPER = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"


def job_overrides(config: DictConfig) -> list[list[str]] | None:
    """Every job's overrides, in launch order, as Hydra's basic sweeper will expand them (its
    ``params`` first, then the command line's); None for another sweeper, which may decide its
    jobs as it goes."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    sweeper = config.hydra.get("sweeper") or {}
    if sweeper.get("_target_") != BASIC_SWEEPER:
        return None
    params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
    parser = OverridesParser.create(config_loader=GlobalHydra.instance().config_loader())
    overrides = parser.parse_overrides(params + task_overrides(config.hydra))
    return [list(job) for batch in BasicSweeper.split_arguments(overrides, None) for job in batch]


def validate_jobs(config: DictConfig) -> int:
    """Compose and validate every job of a basic sweep as its launcher will, before the first one
    runs: a bad value in job 7 of 20 stops the sweep before any work. Raises
    :class:`~pipeline.errors.ConfigError` naming the job and its overrides. Returns the number of
    jobs checked (0 for a sweeper whose jobs are not known up front)."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_hydra_paths, check_own_folder
    from pipeline.stages.runner import apply_variant
    from pipeline.validation import validate_config

    jobs = job_overrides(config)
    if not jobs:
        return 0
    swept = set(swept_keys(config))
    if len(jobs) > 1:
        log.info("checking the settings of all %d jobs before the first one runs", len(jobs))
    loader = GlobalHydra.instance().config_loader()
    tumbench_log = logging.getLogger("tumbench")
    level = tumbench_log.level
    tumbench_log.setLevel(logging.ERROR)  # each job warns (appended keys, renamed keys) when it runs
    job_folders: dict[Path, int] = {}  # every job's folder and report.dir: whose it is
    try:
        for num, overrides in enumerate(jobs):
            job = loader.load_sweep_config(config, list(overrides))
            with open_dict(job):
                job.hydra.job.num = num
                job.hydra.job.id = num
            try:
                job_dir = check_job_folder(job, num)
                with open_dict(job):
                    job.hydra.runtime.output_dir = str(job_dir)
                HydraConfig.instance().set_config(job)  # makes job.hydra read-only
                check_own_folder("hydra.sweep.subdir", job_dir)
                check_hydra_paths(job, job_dir)
                with open_dict(job):
                    del job["hydra"]  # as Hydra hands the job its config (HydraConfig holds the rest)
                other = job_folders.setdefault(job_dir, num)
                if other != num:
                    raise ConfigError("hydra.sweep.subdir", f"{job_dir} is also job {other}'s folder: each job of "
                                      "a sweep writes into a folder of its own (runs/<...${hydra.job.num}...>)")
                report_dir = _report_dir(job, job_dir)
                if report_dir != job_dir:
                    # The sweep's aggregate, its run.json and publishing read each job's report
                    # from the job's folder: a report elsewhere would be run, then not found.
                    raise ConfigError("report.dir", f"{report_dir} is not job {num}'s folder {job_dir}: in a sweep "
                                      "each job's report is its own folder, where the sweep's aggregate reads it. "
                                      "Leave report.dir at its default and place the sweep with "
                                      "hydra.sweep.dir=<folder>")
                try:
                    job = apply_variant(job)
                except KeyError as exc:
                    raise ConfigError("experiment.variant", str(exc.args[0])) from None
                validate_config(job, overrides=list(overrides))
            except ConfigError as exc:
                # The job's own setting (what the sweep varies), unescaped as the user typed it.
                setting = [o.replace("\\:", ":") for o in overrides
                           if o.split("=", 1)[0].lstrip("+~") in swept] or list(overrides)
                raise ConfigError(exc.key, f"{exc.message} (job {num} of jobs 0-{len(jobs) - 1}: "
                                  f"{' '.join(setting)}; no job was run)") from None
    finally:
        tumbench_log.setLevel(level)
        HydraConfig.instance().set_config(config)
    return len(jobs)


def _sweep_dir(config: DictConfig) -> Path:
    """The sweep's folder, absolute, as named (a link in it is not followed: the folder the sweep
    made and opened is checked to be still there, :func:`~pipeline.run_folder.check_own_folder_kept`)."""
    return Path(os.path.abspath(str(config.hydra.sweep.dir)))


def check_run_folders(config: DictConfig) -> None:
    """Before Hydra makes a plain run's folder: ``hydra.run.dir`` and ``report.dir`` may be the
    run's own (:func:`~pipeline.run_folder.check_own_folder`), and what Hydra writes there stays
    inside it; then, last, the run's folder is made (:func:`~pipeline.run_folder.record_own_folder`:
    exclusively, opened and locked, what it made recorded), so that a bad setting found later
    removes that and nothing else. Exits 2 (a bad setting) otherwise, before anything is made or
    written."""
    from omegaconf import open_dict, read_write

    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_hydra_paths, check_own_folder, record_hydra_files, record_own_folder

    try:
        run_dir = Path(os.path.abspath(str(config.hydra.run.dir)))
        check_own_folder("hydra.run.dir", str(config.hydra.run.dir))  # as written: 'lnk/..' is not abspath's
        # report.dir as the job will read it: Hydra sets runtime.output_dir (to this value) when it
        # makes the folder, after this callback.
        with read_write(config.hydra.runtime), open_dict(config.hydra.runtime):
            config.hydra.runtime.output_dir = str(run_dir)
        _enable_hydra_resolver(config, force=True)
        hydra_paths = check_hydra_paths(config, run_dir)
        job = copy.deepcopy(config)
        with read_write(job), open_dict(job):
            del job["hydra"]  # as Hydra hands the job its config
        report_dir = _report_dir(job, run_dir)
        if report_dir != run_dir:
            check_own_folder("report.dir", report_dir)
        # Last, once nothing else can refuse the run here: the run makes its folder before Hydra
        # does, so that no other process takes it, nor plants a link there, in between.
        record_own_folder("hydra.run.dir", str(config.hydra.run.dir))
        record_hydra_files(hydra_paths)
    except ConfigError as exc:
        print(f"tumbench: bad setting: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def _report_dir(config: DictConfig, job_dir: Path) -> Path:
    """``report.dir`` of a job whose folder is ``job_dir``, resolved as the job resolves it: from
    the job's config without its ``hydra`` node, as Hydra hands it to the task, with
    ``HydraConfig`` set to the job's (``runtime.output_dir`` = ``job_dir``), so that
    ``${hydra:job.num}`` and ``${matching.tolerance}`` take this job's values. Absolute. Raises
    ConfigError naming ``report.dir`` when it does not resolve so (``${hydra.job.num}``, which
    names a node the job's config does not hold) or begins with ``~``."""
    from omegaconf.errors import OmegaConfBaseException

    from pipeline.errors import ConfigError
    from pipeline.run_folder import check_not_home_shorthand

    raw = str(OmegaConf.to_container(config.report, resolve=False).get("dir"))
    try:
        value = config.report.dir
    except OmegaConfBaseException as exc:
        hint = (" A job's config does not hold Hydra's (hydra.job.num and the like): read them with the "
                f"resolver, e.g. {_REPORT_DIR_EXAMPLE}" if "${hydra." in raw else "")
        raise ConfigError("report.dir", f"{raw!r} does not resolve in the job ({type(exc).__name__}: "
                          f"{str(exc).splitlines()[0]}).{hint}") from None
    if not isinstance(value, str) or not value.strip():
        raise ConfigError("report.dir", f"got {value!r}; it must be the path of a folder for the run's report "
                          "(leave it at its default, the run's own folder)")
    check_not_home_shorthand("report.dir", value)
    return Path(os.path.abspath(value))


#: A report.dir that names each job's folder of its own.
_REPORT_DIR_EXAMPLE = "'report.dir=<folder>/${hydra:job.num}'"


#: The folder below a sweep's folder whose sub-folders the aggregate reads as its jobs' folders.
JOBS_FOLDER = "runs"


_SUBDIR_EXAMPLE = f"'hydra.sweep.subdir={JOBS_FOLDER}/${{hydra.job.num}}' (the default)"


def check_subdir_names_the_job(config: DictConfig) -> str:
    """``hydra.sweep.subdir`` as written holds the job's number (``${hydra.job.num}``): else every
    job would share one folder. Returns it as written; raises ConfigError."""
    from pipeline.errors import ConfigError

    raw = str(OmegaConf.to_container(config.hydra.sweep, resolve=False).get("subdir"))
    if "hydra.job.num" not in raw:
        raise ConfigError("hydra.sweep.subdir", f"got {raw!r}, which does not hold the job's number: jobs would "
                          f"share a folder and overwrite each other's report. Use e.g. {_SUBDIR_EXAMPLE}")
    return raw


def check_job_folder(config: DictConfig, num: int) -> Path:
    """The folder of job ``num`` of a sweep (``hydra.sweep.dir``/``hydra.sweep.subdir``, as Hydra
    makes it), which must be ``runs/<name>`` inside the sweep's folder (where the aggregate reads
    jobs), with the job's number in ``<name>`` so that every job has a folder of its own. Raises
    ConfigError naming ``hydra.sweep.subdir``."""
    from pipeline.errors import ConfigError

    raw = check_subdir_names_the_job(config)
    subdir = str(config.hydra.sweep.subdir)
    parts = Path(os.path.normpath(subdir)).parts
    if ".." in Path(subdir).parts or Path(subdir).is_absolute() or len(parts) != 2 or parts[0] != JOBS_FOLDER:
        raise ConfigError("hydra.sweep.subdir", f"got {raw!r} (job {num}: {subdir}); a job's folder must be one "
                          f"folder below {JOBS_FOLDER}/ of the sweep's folder, where the aggregate reads the jobs, "
                          f"without '..'. Use e.g. {_SUBDIR_EXAMPLE}")
    return Path(os.path.abspath(Path(str(config.hydra.sweep.dir)).expanduser())) / subdir


class SweepCallback(Callback):
    """Checks a run's folders before Hydra makes them (:func:`check_run_folders`); for a sweep,
    checks its folder and every job's setting, creates the sweep's parent run and database up
    front, and aggregates job records at the end."""

    def __init__(self) -> None:
        self.tracker = None
        self.parent_id: str | None = None
        self.sweep_dir: Path | None = None
        self.t0 = 0.0

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        check_run_folders(config)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from pipeline.run_folder import PROCESS_EXIT

        PROCESS_EXIT["started"] = True  # Hydra composed the sweep's config; our exit codes from here
        _enable_hydra_resolver(config)
        from pipeline.errors import ConfigError
        from pipeline.stages.aggregate import aggregate_kind

        from pipeline.validation import import_user_modules

        from pipeline.run_folder import check_own_folder, record_own_folder

        try:  # before any job runs: a sweep whose aggregate cannot exist, or with a bad job, does no work
            check_own_folder("hydra.sweep.dir", str(config.hydra.sweep.dir))
            check_subdir_names_the_job(config)  # for every sweeper; the basic one's jobs in full below
            import_user_modules(config)  # the aggregate (in this process) reads their metrics
            aggregate_kind(config)
            validate_jobs(config)
            # Last: the sweep makes its folder before Hydra's sweeper does (as a run does its own).
            sweep_fd = record_own_folder("hydra.sweep.dir", str(config.hydra.sweep.dir))
        except ConfigError as exc:
            print(f"tumbench: bad setting: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        except Exception as exc:
            # Hydra turns an exception raised in a callback into a warning and goes on with the
            # sweep, unvalidated: a job that cannot be composed (an interpolation that does not
            # resolve, a config option that does not exist) is a bad setting, stopped here; any
            # other error is a failure of tumbench itself, stopped with its traceback.
            from hydra.errors import HydraException
            from omegaconf.errors import OmegaConfBaseException

            if isinstance(exc, (HydraException, OmegaConfBaseException)):
                print(f"tumbench: bad setting: the sweep's jobs cannot be composed: {type(exc).__name__}: {exc}",
                      file=sys.stderr)
                raise SystemExit(2) from None
            import traceback

            traceback.print_exc()
            print(f"tumbench: the sweep's settings could not be checked: {type(exc).__name__}: {exc}", file=sys.stderr)
            raise SystemExit(1) from None
        from pipeline.atomic import guard_folder
        from pipeline.run_folder import git_commit, utc_now, write_status

        self.t0 = time.perf_counter()
        commit = git_commit()  # before any job writes anything
        sweep_dir = _sweep_dir(config)
        sweep_id = sweep_dir.name
        os.environ[SWEEP_ENV] = sweep_id
        os.environ[SWEEP_KEYS_ENV] = ",".join(swept_keys(config))
        exp = config.experiment
        guard_folder(sweep_dir, role="sweep", fd=sweep_fd)  # the aggregate's writes go through this descriptor
        write_status(sweep_dir, kind="sweep", experiment=str(exp.name), sweep_experiment=bool(exp.get("aggregate")),
                     experiment_datasets=sorted((exp.get("episodes") or {}).keys()), git_commit=commit,
                     strict=bool(config.get("strict", False)), status="running", started_utc=utc_now())
        self.sweep_dir = sweep_dir
        atexit.register(self._mark_failed_if_open)
        tcfg = config.get("tracking")
        if tcfg and tcfg.get("enabled", False):
            from pipeline.stages.tracking import experiment_description, invocation_name, parent_tags, shared_views
            from pipeline.mlflow_client import Tracker

            # Creating the database, its schema and the experiment here, once, keeps parallel
            # jobs from racing to create them.
            self.tracker = Tracker(str(tcfg.uri), str(tcfg.experiment_name), description=experiment_description(config),
                                   experiment_tags=shared_views())
            self.tracker.reap_dead_runs()
            overrides = task_overrides(config.hydra) if "hydra" in config else []
            self.parent_id = self.tracker.start_run(f"{invocation_name(str(config.experiment.name), overrides)} (sweep)",
                                                    kind="sweep", tags={**parent_tags(config), "sweep_id": sweep_id})
            os.environ[PARENT_ENV] = self.parent_id
            # A job that raises makes Hydra re-raise before on_multirun_end: end the sweep's run
            # FAILED at exit then, rather than leave it RUNNING.
            atexit.register(self._end_if_open)
        log.info("sweep %s: aggregate in %s, job reports under %s", sweep_id, sweep_dir, sweep_dir / "runs")

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from pipeline.stages.aggregate import aggregate_sweep

        from pipeline.errors import ConfigError
        from pipeline.run_folder import check_own_folder_kept

        _enable_hydra_resolver(config)
        sweep_id = os.environ.get(SWEEP_ENV, "")
        root = _sweep_dir(config)
        ok = False
        try:
            try:  # the aggregate reads its jobs' folders by path
                check_own_folder_kept(", before the sweep's aggregate read its jobs")
            except ConfigError as exc:
                print(f"tumbench: {exc}", file=sys.stderr)
                from pipeline.run_folder import PROCESS_EXIT

                PROCESS_EXIT["code"] = 2
                return
            out = aggregate_sweep(root, sweep_id, config, wall_time_s=time.perf_counter() - self.t0)
            if self.tracker and out is not None:
                self._log_sweep_parent(out, config)
            ok = out is not None
            print(f"\ntumbench sweep {sweep_id}: aggregated report {out / 'index.md' if ok else '(no job records)'}")
            if self.tracker:
                from pipeline.stages.tracking import ui_links

                for line in ui_links(self.tracker.uri, self.tracker.experiment_id, self.parent_id):
                    print(f"  {line.replace('parent run', 'sweep parent run', 1)}")
        finally:
            if self.tracker:
                try:
                    self.tracker.log(self.parent_id, metrics={"wall_time_s": round(time.perf_counter() - self.t0, 2)})
                finally:
                    self._end_if_open("FINISHED" if ok else None)
            self._finish(root, ok, bool(config.get("strict", False)))
            os.environ.pop(PARENT_ENV, None)
            os.environ.pop(SWEEP_ENV, None)
            os.environ.pop(SWEEP_KEYS_ENV, None)

    def _log_sweep_parent(self, out: Path, config: DictConfig) -> None:
        """The sweep parent run's page: its aggregate report as the description, the config the
        jobs share as params (a swept key as the values it went through), the per-segmenter
        means as metrics, and the aggregate's files with an ``index.html`` that shows the figures."""
        import pandas as pd

        from pipeline.stages.report_html import write_report_html
        from pipeline.stages.tracking import NOTE_TAG, run_params, split_machine_params, sweep_metrics, sweep_note

        index = out / "index.md"
        if index.is_file():
            write_report_html(index, f"tumbench {config.experiment.name} (sweep)")
        params, path_tags = split_machine_params(run_params(config, partial=True))
        overrides = list(config.hydra.overrides.task) if "hydra" in config else []
        swept = {k: v for k, v in (o.split("=", 1) for o in overrides if "=" in o)
                 if k.lstrip("+~") in swept_keys(config)}
        params.update({k.lstrip("+~"): v for k, v in swept.items()})
        table = out / "sweep_results.csv"
        frame = pd.read_csv(table) if table.is_file() else None
        self.tracker.log(self.parent_id, params=params, metrics=sweep_metrics(frame),
                         tags={NOTE_TAG: sweep_note(index.read_text()) if index.is_file() else "", **path_tags})
        for path in sorted(out.iterdir()):  # the aggregate, not the job folders beside it
            if path.is_file() and not path.name.startswith("."):
                self.tracker.log_artifact(self.parent_id, path, "report")

    def _finish(self, sweep_dir: Path, aggregated: bool, strict: bool) -> None:
        """The sweep's run.json and exit code, from its jobs' run.json files."""
        from pipeline.atomic import release_guard
        from pipeline.run_folder import PROCESS_EXIT, exit_code, read_status, utc_now, write_status

        jobs = [read_status(p.parent) or {} for p in sorted(sweep_dir.glob("runs/*/.hydra"))]
        counts: dict[str, int] = {}
        for job in jobs:
            for k, v in (job.get("episodes") or {}).items():
                counts[k] = counts.get(k, 0) + v
        unfinished = sum(1 for j in jobs if j.get("status") != "complete")
        code = max([exit_code(counts, strict), 1 if unfinished or not aggregated else 0]
                   + [int(j.get("exit_code") or 0) for j in jobs if j.get("status") != "complete"])
        write_status(sweep_dir, status="complete" if aggregated and not unfinished else "failed",
                     finished_utc=utc_now(), exit_code=code, episodes=counts, jobs=len(jobs),
                     jobs_unfinished=unfinished, wall_time_s=round(time.perf_counter() - self.t0, 3))
        release_guard("sweep")
        self.sweep_dir = None
        PROCESS_EXIT["code"] = max(PROCESS_EXIT["code"], code)

    def _mark_failed_if_open(self) -> None:
        # A job that raised (Hydra re-raises before on_multirun_end): the sweep did not finish;
        # after Ctrl-C it says so, with the shell's exit code.
        if getattr(self, "sweep_dir", None) is not None:
            from pipeline.run_folder import unfinished_ending, utc_now, write_status

            status, code, _ = unfinished_ending()
            write_status(self.sweep_dir, status=status, finished_utc=utc_now(), exit_code=code)
            self.sweep_dir = None

    def _end_if_open(self, status: str | None = None) -> None:
        """End the sweep's parent run with MLflow's ``status``; None: as an unfinished sweep is
        recorded (:func:`~pipeline.run_folder.unfinished_ending`)."""
        from pipeline.run_folder import unfinished_ending

        if self.tracker and self.parent_id:
            parent, self.parent_id = self.parent_id, None
            self.tracker.end_run(parent, status or unfinished_ending()[2])


def _enable_hydra_resolver(config: DictConfig, force: bool = False) -> None:
    """Let ``${hydra:runtime.cwd}`` resolve here, as it does in a job (Hydra sets this only there);
    ``force``: from ``config`` even where Hydra has set it already (with other runtime values)."""
    from hydra.core.hydra_config import HydraConfig

    if force or not HydraConfig.initialized():
        HydraConfig.instance().set_config(config)
