"""The ``tumbench`` command: a Hydra application over conf/.

Exit codes: 0 when the run did its work; 1 when every episode failed (``failed``, ``timeout``
or ``data_error``), or, with ``strict=true``, when any did; 2 for a bad setting, found before
any work: by Hydra (a key or option the config does not have), by the check of the run's
folders before Hydra makes them (:mod:`pipeline.hydra_callbacks`: a folder holding files, or among
the project's own, made or filled by another process meanwhile, and Hydra's own files or a sweep's
job folders outside the run's folder), by a run folder moved or replaced after the run made it
(found when the job starts: nothing more is written, nothing removed), by
:mod:`pipeline.validation` (nothing is left then: the files and folders Hydra made for the run are
removed again, and only those), or, for a basic sweep, by validating every job before the first
(:mod:`pipeline.hydra_callbacks`). With another sweeper a bad job is found when it starts: its folder keeps a run.json that says why,
and the other jobs go on. 130 after Ctrl-C (the run.json says ``interrupted``).
"""

from __future__ import annotations

import logging
import os
import shutil
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from pipeline import PROJECT_ROOT
from pipeline.errors import ConfigError
from pipeline.run_folder import PROCESS_EXIT

log = logging.getLogger("tumbench")

#: The exit code of this process, set by the run (or by the sweep callback after every job).
EXIT = PROCESS_EXIT
#: Exit code of a bad setting.
EXIT_BAD_CONFIG = 2


def _hydra_context():
    """(task overrides, config group names, run folder, is a sweep job) of the running job."""
    from pipeline import hydra_context as hc

    return hc.task_overrides(), set(hc.config_choices()), hc.output_dir(), hc.in_multirun()


def run(cfg: DictConfig):
    """Validate ``cfg``, then run the stage(s) ``cfg.stage`` names. Returns the stage's result."""
    from pipeline.run_folder import git_commit
    from pipeline.stages.runner import apply_variant
    from pipeline.validation import apply_renamed_keys, import_user_modules, validate_config

    git_commit()  # read the commit before the run writes anything
    import_user_modules(cfg)  # a user's metrics register themselves before anything reads the registry
    overrides, groups, _, _ = _hydra_context()
    try:
        cfg = apply_variant(cfg)
    except KeyError as exc:
        raise ConfigError("experiment.variant", str(exc.args[0])) from None
    validate_config(cfg, overrides=overrides, groups=groups)
    cfg = apply_renamed_keys(cfg)
    stage = cfg.stage
    if stage == "data":
        from pipeline.stages.data import run_data_stage

        return run_data_stage(cfg)
    from pipeline.stages.runner import run_stages

    return run_stages(cfg, until=stage)


def _discard_run_folder(folder: Path | None) -> None:
    """Remove what a run that failed validation made, and nothing else: the files Hydra wrote in
    its folder (``hydra.output_subdir``, the job's log: :func:`pipeline.run_folder.hydra_files`),
    then that folder and the folders above it that the run made
    (:func:`pipeline.run_folder.folders_made`, made before Hydra wrote there). A folder that
    existed (empty) is kept, emptied again; one that was not recorded, holds anything besides
    Hydra's files, or is no longer the folder the run made (moved, or replaced by a link:
    :func:`pipeline.run_folder.check_own_folder_kept`), is left as it is. What is removed is
    removed through the folder's descriptor, never through its path."""
    import stat

    from pipeline.run_folder import check_own_folder_kept, folders_made, hydra_files, own_folder_fd

    made = folders_made(folder) if folder is not None else None
    fd = own_folder_fd(folder) if made is not None else None
    if fd is None:
        return
    try:
        check_own_folder_kept()
    except ConfigError:
        return
    contents = os.listdir(fd)
    hydras = hydra_files(folder)
    if not all(name in hydras for name in contents):
        return
    _close_logs_in(folder)  # the job's log file lives there
    for name in contents:
        if stat.S_ISDIR(os.stat(name, dir_fd=fd, follow_symlinks=False).st_mode):
            shutil.rmtree(name, dir_fd=fd, ignore_errors=True)
        else:
            os.unlink(name, dir_fd=fd)
    for made_folder in made:  # the deepest first; each is empty once what it held is gone
        try:
            made_folder.rmdir()  # (rmdir removes neither a link nor a folder that holds anything)
        except OSError:
            break


def _close_logs_in(folder: Path) -> None:
    """Close and detach the log handlers that write into ``folder`` (Hydra's job log)."""
    loggers = [logging.getLogger(), *(lg for lg in logging.Logger.manager.loggerDict.values()
                                      if isinstance(lg, logging.Logger))]
    for logger in loggers:
        for handler in list(logger.handlers):
            if isinstance(handler, logging.FileHandler) and folder in Path(handler.baseFilename).parents:
                logger.removeHandler(handler)
                handler.close()


def _task(cfg: DictConfig):
    EXIT["started"] = True
    # Hydra wrote .hydra/ and the job's log by path into the folder the run made: still it?
    if not _own_folder_kept(", before the job started"):  # nothing more is written, nothing removed
        return None
    try:
        result = run(cfg)
    except ConfigError as exc:
        _, _, folder, in_sweep = _hydra_context()
        print(f"tumbench: bad setting: {exc}", file=sys.stderr)
        if in_sweep:
            # (A sweeper whose jobs are not known up front: the basic one has validated every job
            # before the first.) The other jobs go on; the sweep's aggregate lists this one as
            # failed and the sweep exits with this code (SweepCallback).
            from pipeline.run_folder import utc_now, write_status

            write_status(folder, status="failed", exit_code=EXIT_BAD_CONFIG, error=f"bad setting: {exc}",
                         in_sweep=True, finished_utc=utc_now())
            return None
        _discard_run_folder(folder)
        EXIT["code"] = EXIT_BAD_CONFIG
        return None
    if not _hydra_context()[3]:  # a sweep's exit code comes from all its jobs (SweepCallback)
        EXIT["code"] = max(EXIT["code"], getattr(result, "exit_code", 0))
    else:
        _stop_sweep_if_moved()
    return result


def _own_folder_kept(when: str) -> bool:
    """The run's (or sweep's) folder is still the one it made (``check_own_folder_kept``); if not,
    say so, set the exit code to a bad setting's and return False."""
    from pipeline.run_folder import check_own_folder_kept

    try:
        check_own_folder_kept(when)
    except ConfigError as exc:
        print(f"tumbench: {exc}", file=sys.stderr)
        EXIT["code"] = EXIT_BAD_CONFIG
        return False
    return True


def _stop_sweep_if_moved() -> None:
    """After a job of a sweep: the sweep's folder is still the one the sweep made, or the sweep
    stops here, before Hydra writes the next job's ``.hydra/`` and log by path into whatever the
    path names now (Hydra runs the jobs of its basic launcher one after the other in this
    process and catches a job's ``Exception``; ``SystemExit`` ends the launcher)."""
    if not _own_folder_kept(", while a job of the sweep ran"):
        raise SystemExit(EXIT_BAD_CONFIG)


# An absolute path: the console script imports this module from the editable checkout, and
# Hydra would otherwise look for a Python package named "conf".
_hydra_main = hydra.main(config_path=str(PROJECT_ROOT / "conf"), config_name="config", version_base="1.3")(_task)


def main():
    """The console script: Hydra's command line, then the run's exit code."""
    from hydra.errors import HydraException

    EXIT.update(code=0, started=False, interrupted=False)
    try:
        _hydra_main()
    except SystemExit as exc:
        # Hydra exits 1 when it cannot compose the config (a key that is not in it, a config
        # group option that does not exist), before any of tumbench's code runs: that is a bad
        # setting, exit code 2 like every other (Hydra's message, naming the key, is above).
        if exc.code == 1 and not EXIT["started"]:
            print(_refused_message(), file=sys.stderr)
            sys.exit(EXIT_BAD_CONFIG)
        raise
    except KeyboardInterrupt:
        # Ctrl-C: a run's folder already says "interrupted" (run.json, exit code 130) and its
        # fit's processes are gone; a traceback would only hide that. The flag is set here too,
        # for a sweep stopped between two jobs: its callback records the sweep at exit.
        from pipeline.run_folder import EXIT_INTERRUPTED

        EXIT["interrupted"] = True
        print(f"\ntumbench: interrupted (exit code {EXIT_INTERRUPTED}); a run or sweep it had started says so in "
              "its run.json (status interrupted), and a rerun reuses every finished fit", file=sys.stderr)
        sys.exit(EXIT_INTERRUPTED)
    except HydraException:
        # The same under HYDRA_FULL_ERROR=1, where Hydra raises instead of exiting.
        if EXIT["started"]:
            raise
        import traceback

        traceback.print_exc()
        print(_refused_message(), file=sys.stderr)
        sys.exit(EXIT_BAD_CONFIG)
    sys.exit(EXIT["code"])


def _refused_message() -> str:
    """What to say when Hydra stopped before tumbench's task ran; if the run had made its folder
    by then (Hydra stopped as it set up the job: its log, its copy of the config), that folder is
    removed again, as a bad setting's is (:func:`_discard_run_folder`)."""
    from pipeline.run_folder import recorded_own_folder

    key, folder = recorded_own_folder() or (None, None)
    if key != "hydra.run.dir":
        return _HYDRA_REFUSED
    _discard_run_folder(folder)
    return (f"tumbench: bad setting: Hydra stopped after tumbench checked and made the run's folder {folder}, "
            "as it set up the job (its message above says why: most often hydra.job_logging, the job's log, or "
            "hydra.output_subdir); the folder is removed again. Leave hydra/job_logging at its default")


_HYDRA_REFUSED = ("tumbench: bad setting: Hydra stopped before tumbench ran, most often because the config cannot "
                  "be composed from these overrides (its message above names the key or option); `tumbench --help` "
                  "lists the config groups, `tumbench --cfg job` the keys")


if __name__ == "__main__":  # pragma: no cover
    main()
