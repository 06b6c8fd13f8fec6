"""Where a run writes, and the status file that says whether it finished.

Every invocation writes into a folder of its own: Hydra's run directory
``outputs/<experiment>/<YYYYmmdd-HHMMSS>-<pid>-<override slug>/`` for a plain run, and
``multirun/<experiment>/<YYYYmmdd-HHMMSS>-<pid>/`` (the sweep's aggregate) with one
``runs/<job>/`` per job for a sweep. The timestamp and process id make the folder unique per
invocation on a host, so runs started at the same second never share one. The committed
``reports/`` changes only through :mod:`pipeline.publish`.

A run takes as its own only a folder that is new or empty, outside the checkout or under its
``outputs/`` or ``multirun/`` (:func:`check_own_folder`): the callback of
:mod:`pipeline.hydra_callbacks` checks ``hydra.run.dir`` (a sweep's ``hydra.sweep.dir``) and
``report.dir`` before Hydra makes the folder and writes ``.hydra/`` and the job's log there, and
records which folders on the way did not exist yet (:func:`record_own_folder`), so that a run
stopped by a bad setting removes what it made and nothing else (:func:`folders_made`).

The same rule holds for every other path Hydra or a run writes: ``hydra.output_subdir`` and the
job log's files lie inside the run folder (:func:`check_hydra_paths`); ``cache_dir`` lies outside
the checkout but for its ignored ``.cache/`` (:func:`check_cache_dir`); each job of a sweep has a
folder of its own, ``runs/<job number ...>`` inside the sweep's, and no two jobs share a
``report.dir`` (:func:`pipeline.hydra_callbacks.validate_jobs`, before any job). A path with
``..`` after a symbolic link, which names another folder than it reads as, is refused. The report
folder is opened once when the run first writes there and written through that descriptor
(:func:`open_run_folder`, :func:`pipeline.atomic.guard_folder`), so a folder swapped for a link
after the check is not written through.

Each run folder holds ``run.json``: what ran (experiment, dataset, overrides, git commit read
before anything was written) and how it ended (``running``, ``complete`` or ``failed``, with the
exit code and the count of each episode status). A run killed before it ends keeps ``running``,
which is how publishing tells a partial run from a finished one.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import subprocess
import time
from pathlib import Path

from omegaconf import OmegaConf

#: File name of a run's status record.
RUN_STATUS = "run.json"
#: Episode statuses that mean the run did not produce what it was asked for.
BAD_STATUSES = ("failed", "timeout", "data_error")

#: The exit code of this process, raised by each run (or by the sweep callback after every job)
#: and returned by the console script (:func:`pipeline.app.main`); ``started``: whether tumbench's
#: own code got control (a run's task, or a sweep's callback), i.e. Hydra composed the config.
PROCESS_EXIT = {"code": 0, "started": False}
#: Exit code of a run stopped by Ctrl-C (SIGINT): 128 + 2, as a shell reports it. Its run.json
#: says ``interrupted``; a run killed outright (``kill -9``) keeps ``running``.
EXIT_INTERRUPTED = 130

_RUN_ID: str | None = None
_SLUG_MAX = 80


#: The folders of the checkout under which runs make their folders.
RUN_ROOTS = ("outputs", "multirun")
#: This process's run folder and the folders that did not exist before it was made (deepest first),
#: as :func:`record_own_folder` found them before Hydra made any.
_OWN_FOLDER: dict[str, object] = {}


def check_own_folder(key: str, folder: Path | str) -> list[Path]:
    """Check that a run may take ``folder`` as its own, before anything is written there.

    A run writes only into a folder it makes or that is empty, so that it never overwrites, nor
    later removes, a file that is not its own; and never among the project's files (conf/,
    reports/, the code): inside the checkout only below ``outputs/`` or ``multirun/``.

    Parameters
    ----------
    key : str
        The config key that names the folder (``hydra.run.dir``, ``report.dir``, ...), for the message.
    folder : Path or str
        The folder, absolute or relative to the working directory.

    Returns
    -------
    list of Path
        The absolute paths that do not exist yet, ``folder`` first, then the folders above it: what
        making ``folder`` creates.

    Raises
    ------
    ConfigError
        Naming ``key``, the folder and what to do, when the folder is a file, holds files, cannot be
        listed, or lies inside the checkout outside ``outputs/`` and ``multirun/``.
    """
    from pipeline import PROJECT_ROOT
    from pipeline.errors import ConfigError

    raw = os.path.join(os.getcwd(), os.path.expanduser(str(folder)))
    path = Path(os.path.abspath(raw))
    root = PROJECT_ROOT.resolve()
    # The system resolves ``lnk/..`` as the folder above the link's target, not as the folder
    # holding ``lnk``; refuse a path that reads as one folder and is another.
    resolved = Path(os.path.realpath(raw))
    if resolved != path.resolve():
        raise ConfigError(key, f"{folder} names {resolved}, not {path} as it reads: a '..' follows a symbolic "
                          "link. Give the folder without '..'")
    if resolved == root or root in resolved.parents:
        parts = resolved.relative_to(root).parts
        if len(parts) < 2 or parts[0] not in RUN_ROOTS:
            cwd = Path.cwd().resolve()
            if not Path(str(folder)).expanduser().is_absolute() and root in cwd.parents \
                    and cwd.relative_to(root).parts[0] not in RUN_ROOTS:
                hint = (f"tumbench was started in {cwd}, a subfolder of the checkout, where a relative folder "
                        "(the default's outputs/ or multirun/) lands among the project's files: run it from the "
                        "checkout's root or from outside the checkout, or give an absolute folder below "
                        f"{root / 'outputs'} or outside the checkout")
            else:
                hint = ("Leave the key at its default, or give a new folder below outputs/ or outside the checkout; "
                        "`tumbench-publish <run folder>` copies a finished run into reports/")
            raise ConfigError(key, f"{path} is inside the project checkout ({root}), outside its "
                              f"{' and '.join(r + '/' for r in RUN_ROOTS)}: a run never writes among the project's "
                              f"files (conf/, reports/, the code). {hint}")
    if os.path.lexists(path) and not path.is_dir():
        what = "a broken symbolic link" if not path.exists() else "a file"
        raise ConfigError(key, f"{path} is {what}, not a folder. Give a new folder for the run's files")
    if path.is_dir():
        try:
            held = sorted(p.name for p in path.iterdir())
        except OSError as exc:
            raise ConfigError(key, f"{path} cannot be listed ({exc.strerror or exc}), so the run cannot tell "
                              "whether it holds files. Give a new folder for the run's files") from None
        if held:
            shown = ", ".join(held[:5]) + (f" and {len(held) - 5} more" if len(held) > 5 else "")
            raise ConfigError(key, f"{path} already holds files ({shown}): a run writes only into a new or "
                              "empty folder, so that it never overwrites, nor removes, what is not its own. "
                              "Give a new folder (the default makes one per run), or empty this one")
    made: list[Path] = []
    while not os.path.lexists(path) and path != path.parent:
        made.append(path)
        path = path.parent
    return made


def check_report_dir(folder: Path | str) -> None:
    """:func:`check_own_folder` of ``report.dir``, unless it is the running job's own folder (the
    default), which was checked before Hydra made it and holds Hydra's files now."""
    from pipeline.hydra_context import output_dir

    job_folder = output_dir()
    if job_folder is None or Path(folder).expanduser().resolve() != job_folder.resolve():
        check_own_folder("report.dir", folder)


def check_inside(key: str, target: str | Path, folder: Path | str, what: str, base: Path | str | None = None) -> Path:
    """``target`` lies strictly inside ``folder`` (the run's own, checked new or empty by
    :func:`check_own_folder`, so nothing in it can be a link yet); a relative ``target`` is taken
    from ``base`` (default: ``folder``), as its writer takes it. Returns its absolute path.

    Raises
    ------
    ConfigError
        Naming ``key``, when ``target`` holds ``..`` or lies outside ``folder``.
    """
    from pipeline.errors import ConfigError

    text = os.path.expanduser(str(target))
    folder = Path(os.path.normpath(os.path.abspath(folder)))
    full = Path(os.path.normpath(os.path.join(base if base is not None else folder, text)))
    if ".." in Path(text).parts or folder not in full.parents:
        raise ConfigError(key, f"{what} would go to {full}, outside the run's own folder {folder}: a run writes "
                          "only into the folder it made. Leave the key at its default, or give a path inside the "
                          "run's folder without '..'")
    return full


def check_hydra_paths(config, run_dir: Path | str) -> list[Path]:
    """What Hydra writes for a run besides making its folder, both inside ``run_dir``:
    ``hydra.output_subdir`` (its copy of the config and overrides; null: none) and every file of
    the job's log (``hydra.job_logging.handlers.<name>.filename``, whatever ``hydra/job_logging``
    composed), resolved as Hydra resolves them when it starts the job. Returns their absolute
    paths (for :func:`record_hydra_files`); raises ConfigError."""
    from omegaconf import OmegaConf

    from pipeline.errors import ConfigError

    hydra = config.hydra
    written: list[Path] = []
    subdir = hydra.get("output_subdir")
    if subdir is not None:
        written.append(check_inside("hydra.output_subdir", subdir, run_dir, "Hydra's copy of the config (.hydra/)"))
    if hydra.get("job_logging") is None:
        return written
    try:
        logging_cfg = OmegaConf.to_container(hydra.job_logging, resolve=True)
    except Exception as exc:  # Hydra would fail on it as it starts the job
        raise ConfigError("hydra.job_logging", f"cannot be resolved ({type(exc).__name__}: {exc}). Leave "
                          "hydra/job_logging at its default") from None
    handlers = logging_cfg.get("handlers") if isinstance(logging_cfg, dict) else None
    for name, handler in (handlers or {}).items():
        if isinstance(handler, dict) and handler.get("filename") is not None:
            # logging opens a relative file name from the working directory, not the run's folder
            written.append(check_inside(f"hydra.job_logging.handlers.{name}.filename", handler["filename"], run_dir,
                                        "the job's log", base=os.getcwd()))
    return written


#: Inside the checkout, caches live only below this folder of it (the default cache_dir's).
CACHE_ROOT = ".cache"


def check_cache_dir(folder: Path | str, key: str = "cache_dir",
                    allowed: tuple[tuple[str, ...], ...] = ((CACHE_ROOT,),)) -> None:
    """``folder`` (the config key ``key``: ``cache_dir``, a segmenter's fit store or sweep cache, a
    dataset's ``download_dir``) is outside the checkout, or below one of its ignored folders
    ``allowed`` (``.cache/``; ``datasets/cache/`` for downloads): caches write many files and
    never among the project's own (conf/, reports/, the code) nor into run folders. Raises
    ConfigError."""
    from pipeline import PROJECT_ROOT
    from pipeline.errors import ConfigError

    resolved = Path(os.path.realpath(os.path.join(os.getcwd(), os.path.expanduser(str(folder)))))
    root = PROJECT_ROOT.resolve()
    if resolved == root or root in resolved.parents:
        parts = resolved.relative_to(root).parts
        if not any(parts[:len(prefix)] == prefix for prefix in allowed):
            below = " or ".join(f"{'/'.join(prefix)}/" for prefix in allowed)
            raise ConfigError(key, f"{resolved} is inside the project checkout ({root}), outside its {below}: "
                              "caches never write among the project's files (conf/, reports/, the code) nor into "
                              f"run folders. Leave {key} at its default or give a folder outside the checkout")


def record_own_folder(key: str, folder: Path | str) -> None:
    """:func:`check_own_folder`, then remember ``folder`` and what making it creates, for
    :func:`folders_made`: called before the folder is made."""
    made = check_own_folder(key, folder)
    _OWN_FOLDER.clear()  # (what Hydra writes there: record_hydra_files)
    _OWN_FOLDER.update(folder=Path(os.path.abspath(Path(folder).expanduser())), made=made)


def record_hydra_files(paths: list[Path]) -> None:
    """Remember what Hydra writes in the recorded run folder (:func:`check_hydra_paths`), so that
    :func:`hydra_files` names it for a run stopped by a bad setting. Called after
    :func:`record_own_folder`."""
    _OWN_FOLDER["hydra"] = [Path(p) for p in paths]


def hydra_files(folder: Path | str) -> set[str]:
    """The names of the entries of ``folder`` that Hydra writes there: the first folder of
    ``hydra.output_subdir`` and the job log's files as :func:`record_hydra_files` recorded them for
    the recorded run folder; Hydra's defaults (``.hydra``, ``<job>.log``) otherwise."""
    folder = Path(os.path.abspath(Path(folder).expanduser()))
    if _OWN_FOLDER.get("folder") != folder or "hydra" not in _OWN_FOLDER:
        return {".hydra"} | {p.name for p in folder.glob("*.log")}
    return {p.relative_to(folder).parts[0] for p in _OWN_FOLDER["hydra"] if folder in p.parents}


def folders_made(folder: Path | str) -> list[Path] | None:
    """The folders that did not exist before this process made ``folder`` (``folder`` itself
    first when it is one of them, then the folders above it), as :func:`record_own_folder`
    recorded them; ``[]`` for a folder that existed, empty; None when ``folder`` was not recorded
    (what is in it then may not be the run's)."""
    if _OWN_FOLDER.get("folder") != Path(os.path.abspath(Path(folder).expanduser())):
        return None
    return list(_OWN_FOLDER["made"])


def run_id() -> str:
    """``YYYYmmdd-HHMMSS-<pid>`` of this process, fixed at its first call."""
    global _RUN_ID
    if _RUN_ID is None:
        _RUN_ID = time.strftime("%Y%m%d-%H%M%S") + f"-{os.getpid()}"
    return _RUN_ID


def override_slug(override_dirname: str = "") -> str:
    """A folder-name-safe summary of the command-line overrides (Hydra's ``override_dirname``).

    Characters other than letters, digits and ``._,=+-`` become ``_``; a long slug is cut and
    ends with a hash of the whole, so two different override lists never share a name.
    """
    text = str(override_dirname or "")
    slug = re.sub(r"[^A-Za-z0-9._,=+-]+", "_", text).strip("._")
    if len(slug) > _SLUG_MAX:
        slug = slug[:_SLUG_MAX - 9].rstrip("._") + "-" + hashlib.sha256(text.encode()).hexdigest()[:8]
    return slug or "defaults"


def _register_resolvers() -> None:
    # use_cache: Hydra copies the resolver cache into each job's config of a sweep, so every job
    # resolves the sweep folder to the same name as the process that launched it.
    if not OmegaConf.has_resolver("tumbench_run_id"):
        OmegaConf.register_new_resolver("tumbench_run_id", run_id, use_cache=True)
    if not OmegaConf.has_resolver("tumbench_slug"):
        OmegaConf.register_new_resolver("tumbench_slug", override_slug, use_cache=True)
    if not OmegaConf.has_resolver("tumbench_manifest_name"):
        OmegaConf.register_new_resolver("tumbench_manifest_name", manifest_name)


def manifest_name(manifest) -> str:
    """The ``name:`` of a manifest given by dataset name or by path (for the per-dataset
    episode lists of an experiment, which are keyed by that name)."""
    text = str(manifest)
    if not text.endswith((".yaml", ".yml")) and "/" not in text:
        return text
    try:
        import yaml

        with open(Path(text).expanduser(), encoding="utf-8") as fh:
            name = (yaml.safe_load(fh) or {}).get("name")
        return str(name) if name else text
    except (OSError, ValueError, AttributeError):
        return text  # the dataset itself reports an unreadable manifest, with its path


def unfinished_ending() -> tuple[str, int, str]:
    """How a run or sweep that did not finish is recorded: ``(run.json status, exit code, MLflow
    status)``, ``("interrupted", 130, "KILLED")`` after Ctrl-C, else ``("failed", 1, "FAILED")``."""
    if PROCESS_EXIT.get("interrupted"):
        return "interrupted", EXIT_INTERRUPTED, "KILLED"
    return "failed", 1, "FAILED"


def run_identity(cfg, dataset_name: str) -> dict:
    """What a run is, for its run.json: what publishing checks before it copies a report."""
    from pipeline import __version__
    from pipeline.hydra_context import hydra_overrides, in_multirun, task_overrides

    exp = cfg.experiment
    return {"experiment": str(exp.name), "dataset": dataset_name,
            "experiment_datasets": sorted((exp.get("episodes") or {}).keys()),
            "sweep_experiment": bool(exp.get("aggregate")), "variant": exp.get("variant"),
            "in_sweep": in_multirun(), "overrides": task_overrides(), "hydra_overrides": hydra_overrides(),
            "strict": bool(cfg.get("strict", False)), "tumbench_version": __version__}


def write_status(folder: Path, **fields) -> dict:
    """Write (or update) ``folder/run.json`` atomically; returns the record."""
    from pipeline.atomic import atomic_write_text

    path = Path(folder) / RUN_STATUS
    record = read_status(folder) or {}
    record.update(fields)
    atomic_write_text(path, json.dumps(record, indent=2, sort_keys=True, default=str) + "\n")
    return record


def open_run_folder(folder: Path, **fields) -> dict:
    """Write a run's first ``run.json``: the run's first write into its folder, which is opened
    once then and written through that descriptor from then on
    (:func:`pipeline.atomic.guard_folder`: swapped for a link after the check, it is not written
    through); a folder that holds files by then is refused. A folder that
    cannot be made or written is a bad ``report.dir`` (exit code 2, before any work), also where
    validation could not tell in advance (a pseudo file system such as /proc)."""
    from pipeline.atomic import guard_folder, release_guard
    from pipeline.errors import ConfigError
    from pipeline.hydra_context import output_dir

    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = guard_folder(folder)  # every later write below it goes through this descriptor
        job_folder = output_dir()
        own = job_folder is not None and folder.resolve() == Path(job_folder).resolve()
        held = sorted(os.listdir(fd))
        if held and not own:
            release_guard()
            raise ConfigError("report.dir", f"{folder} holds files now ({', '.join(held[:5])}) though it was new or "
                              "empty when the run checked it: something else writes there. Give a new folder")
        return write_status(folder, **fields)
    except OSError as exc:
        raise ConfigError("report.dir", f"cannot write the run's folder {folder}: {exc.strerror or exc}. "
                          "Give a folder the run can create and write") from None


def read_status(folder: Path) -> dict | None:
    path = Path(folder) / RUN_STATUS
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def status_counts(records: list[dict]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for r in records:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    return counts


def exit_code(counts: dict[str, int], strict: bool) -> int:
    """0, or 1 when every episode failed (failed, timeout, data_error) or, with ``strict``, any did."""
    total = sum(counts.values())
    bad = sum(counts.get(s, 0) for s in BAD_STATUSES)
    if total and bad == total:
        return 1
    if strict and bad:
        return 1
    return 0


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """``<sha>`` of the project checkout, ``<sha>-dirty`` when tracked files differ from it.

    Read once per process, at the start of a run (before it writes anything), and reused by
    every record, tag and report of the run.
    """
    from pipeline import PROJECT_ROOT

    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PROJECT_ROOT, capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJECT_ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return (sha + ("-dirty" if dirty else "")) or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


_register_resolvers()
