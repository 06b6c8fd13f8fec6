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
``report.dir``, then makes the run's folder itself before Hydra makes it and writes ``.hydra/``
and the job's log there (:func:`record_own_folder`: an exclusive ``mkdir`` of each folder that
did not exist, the folder then opened ``O_NOFOLLOW`` and locked), so that two runs given the same
folder never share it, a link planted before the ``mkdir`` is never written through, and a run
stopped by a bad setting removes what it made and nothing else (:func:`folders_made`). Hydra
writes its own files by path, after that: the run checks that the path still names the folder
it made when the job starts and before it writes its report (:func:`check_own_folder_kept`),
and stops (exit code 2, nothing more written) if it was moved or replaced meanwhile.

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
#: This process's run folder (``folder``, named by the config key ``key``), the folders this
#: process made for it (``made``, deepest first), the descriptor it holds open and locked
#: (``fd``) and that folder's identity (``id``: device and inode), as :func:`record_own_folder`
#: made them before Hydra wrote anything.
_OWN_FOLDER: dict[str, object] = {}
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)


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

    check_not_home_shorthand(key, folder)
    raw = os.path.join(os.getcwd(), str(folder))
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
    if made and not path.is_dir():  # Hydra's mkdir(parents=True) would fail there, after this check
        what = "a broken symbolic link" if os.path.islink(path) and not path.exists() else "not a folder"
        raise ConfigError(key, f"{path}, on the way to {made[0]}, is {what}, so the run's folder cannot be made "
                          "there. Give a folder below an existing folder")
    return made


def check_not_home_shorthand(key: str, value) -> None:
    """A path ``value`` of the config key ``key`` does not begin with ``~``: Hydra, and a folder
    made or a file opened by the path, take ``~`` as a folder's name (``hydra.run.dir=~/x`` made a
    folder named ``~`` in the working directory), not as the home folder a shell makes of it; one
    rule for every path key, also those whose reader would expand it.

    Raises
    ------
    ConfigError
        Naming ``key``, saying to write ``${oc.env:HOME}/...`` or an absolute path.
    """
    from pipeline.errors import ConfigError

    text = str(value)
    if text.startswith("~"):
        rest = text[1:].lstrip("/")
        raise ConfigError(key, f"{text!r} begins with '~', which is not your home folder here: Hydra makes a "
                          "folder named '~' in the working directory for it (a shell expands '~' only unquoted at "
                          f"the start of a word). Write '{key}=${{oc.env:HOME}}/{rest}' or an absolute path")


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

    check_not_home_shorthand(key, target)
    text = str(target)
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
        if isinstance(handler, dict):
            check_log_handler(f"hydra.job_logging.handlers.{name}", handler)
        if isinstance(handler, dict) and handler.get("filename") is not None:
            # logging opens a relative file name from the working directory, not the run's folder
            written.append(check_inside(f"hydra.job_logging.handlers.{name}.filename", handler["filename"], run_dir,
                                        "the job's log", base=os.getcwd()))
    return written


#: The keys of a handler of a logging config that are not its class's arguments
#: (:class:`logging.config.DictConfigurator`).
_HANDLER_KEYS = frozenset({"class", "()", "formatter", "level", "filters", "."})


def check_log_handler(key: str, handler: dict) -> None:
    """A handler of the job's log config (``key``: ``hydra.job_logging.handlers.<name>``) whose
    class is one of :mod:`logging`'s can be made from its keys: each key besides ``class``,
    ``formatter``, ``level`` and ``filters`` is an argument of that class, and none it needs is
    missing. Hydra makes the handlers as it starts the job, after the run's folder is made;
    a handler of another module is not imported here (Hydra's own message names it then).

    Raises
    ------
    ConfigError
        Naming the key that is not an argument (``...handlers.file.baseFilename``), or the
        handler, with the arguments its class takes.
    """
    import inspect
    import logging.handlers

    from pipeline.errors import ConfigError

    target = handler.get("()") or handler.get("class")
    module, _, name = str(target).rpartition(".")
    cls = {"logging": logging, "logging.handlers": logging.handlers}.get(module)
    cls = getattr(cls, name, None) if cls is not None else None
    if not isinstance(cls, type):
        return
    signature = inspect.signature(cls)
    params = signature.parameters
    takes = ", ".join(params)
    args = {k: v for k, v in handler.items() if k not in _HANDLER_KEYS}
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        for arg in args:
            if arg not in params:
                raise ConfigError(f"{key}.{arg}", f"{target} takes no argument {arg!r} (it takes {takes}), so Hydra "
                                  "could not start the job's log. Remove the override, or leave hydra/job_logging "
                                  "at its default")
    try:
        signature.bind(**args)
    except TypeError as exc:
        raise ConfigError(key, f"{target} cannot be made from {sorted(args)} ({exc}; it takes {takes}). Leave "
                          "hydra/job_logging at its default") from None


#: Inside the checkout, caches live only below this folder of it (the default cache_dir's).
CACHE_ROOT = ".cache"


def is_machine_path(value) -> bool:
    """``value`` names a file or folder of this machine (an absolute path, or one under ``~``): it
    differs between machines for the same setting, so it is provenance, not a setting to compare."""
    return isinstance(value, str) and value.startswith(("/", "~"))


def run_folder_above(folder: Path) -> Path | None:
    """The run or sweep folder (one holding a regular ``run.json``) that ``folder`` is, or lies
    below; None when there is none. Looked up by path, no link followed at the last step."""
    import stat as _stat

    for candidate in (folder, *folder.parents):
        try:
            if _stat.S_ISREG(os.lstat(candidate / RUN_STATUS).st_mode):
                return candidate
        except OSError:
            continue
    return None


def check_cache_dir(folder: Path | str, key: str = "cache_dir",
                    allowed: tuple[tuple[str, ...], ...] = ((CACHE_ROOT,),)) -> None:
    """``folder`` (the config key ``key``: ``cache_dir``, a segmenter's fit store or sweep cache, a
    dataset's ``download_dir``) is outside the checkout, or below one of its ignored folders
    ``allowed`` (``.cache/``; ``datasets/cache/`` for downloads): caches write many files and
    never among the project's own (conf/, reports/, the code) nor into run folders. Raises
    ConfigError."""
    from pipeline import PROJECT_ROOT
    from pipeline.errors import ConfigError

    check_not_home_shorthand(key, folder)
    resolved = Path(os.path.realpath(os.path.join(os.getcwd(), str(folder))))
    run = run_folder_above(resolved)
    if run is not None:
        raise ConfigError(key, f"{resolved} is inside the run folder {run} (it holds {RUN_STATUS}): caches never write "
                          "into run folders, whose files are that run's report (and are published with it). Give "
                          f"a folder of its own, or leave {key} at its default")
    root = PROJECT_ROOT.resolve()
    if resolved == root or root in resolved.parents:
        parts = resolved.relative_to(root).parts
        if not any(parts[:len(prefix)] == prefix for prefix in allowed):
            below = " or ".join(f"{'/'.join(prefix)}/" for prefix in allowed)
            raise ConfigError(key, f"{resolved} is inside the project checkout ({root}), outside its {below}: "
                              "caches never write among the project's files (conf/, reports/, the code) nor into "
                              f"run folders. Leave {key} at its default or give a folder outside the checkout")


def claim_own_folder(key: str, folder: Path | str) -> dict:
    """Take ``folder`` as this run's own: :func:`check_own_folder`, then make it and each folder
    above it that did not exist (shallowest first, each with an exclusive ``mkdir``), open it
    ``O_DIRECTORY | O_NOFOLLOW`` and lock it (``flock``, held while the descriptor is open), and
    check that it is empty. Hydra's later ``mkdir(exist_ok=True)`` finds it made.

    Between the check and the ``mkdir`` another run may take the same new folder, or someone may
    plant a link or a file there: the exclusive ``mkdir`` (the folder exists now though it did not
    at the check), the ``O_NOFOLLOW`` open and the lock refuse each, and what this call made is
    removed again (deepest first, only while empty), nothing else.

    Parameters
    ----------
    key : str
        The config key that names the folder (``hydra.run.dir``, ``hydra.sweep.dir``), for the message.
    folder : Path or str
        The folder, absolute or relative to the working directory.

    Returns
    -------
    dict
        ``key``; ``folder`` (absolute, as named); ``made``: the folders this call made, deepest
        first; ``fd``: the open, locked descriptor (the caller owns it); ``id``: the folder's
        (device, inode).

    Raises
    ------
    ConfigError
        Naming ``key``: :func:`check_own_folder`'s cases, and a folder made, replaced or filled by
        another process after the check, or one that cannot be made.
    """
    import fcntl

    from pipeline.errors import ConfigError

    missing = check_own_folder(key, folder)
    path = Path(os.path.abspath(os.path.join(os.getcwd(), str(folder))))
    made: list[Path] = []
    fd = None
    try:
        for step in reversed(missing):  # shallowest first
            try:
                os.mkdir(step)
            except FileExistsError:
                if step == path:
                    raise ConfigError(key, f"{path} did not exist when the run checked it and exists now: another "
                                      "process (another run given the same folder?) made it, or put something "
                                      "there, meanwhile. Give a new folder (the default makes one per run)") from None
                continue  # a folder above it, made by another process meanwhile: not the run's
            made.append(step)
        # A folder that existed (empty, perhaps through a link of the user's) is opened where it
        # is now; one this call made is opened by its name, which must not have become a link.
        fd = os.open(path if missing else os.path.realpath(path), _DIR_FLAGS)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(key, f"{path} is the folder of another tumbench run that is still running: two runs "
                              "never share a folder. Give a new folder (the default makes one per run)") from None
        except OSError:
            pass  # a file system without locks (some network mounts): the exclusive mkdir holds for a new folder
        held = sorted(os.listdir(fd))
        if held:
            raise ConfigError(key, f"{path} holds files now ({', '.join(held[:5])}) though it was new or empty when "
                              "the run checked it: something else writes there. Give a new folder")
        st = os.fstat(fd)
    except BaseException as exc:
        if fd is not None:
            os.close(fd)
        for step in reversed(made):  # the deepest first, each only while empty
            try:
                os.rmdir(step)
            except OSError:
                break
        if isinstance(exc, OSError):
            import errno

            planted = exc.errno in (errno.ELOOP, errno.ENOTDIR)  # O_NOFOLLOW met a link, or a file is there
            raise ConfigError(key, f"cannot make the run's folder {path}: {exc.strerror or exc}"
                              + (" (a link or a file was put there after the run made it, and is not written "
                                 "through)" if planted else "") + ". Give a new folder the run can make") from None
        raise
    return {"key": key, "folder": path, "made": made[::-1], "fd": fd, "id": (st.st_dev, st.st_ino)}


def record_own_folder(key: str, folder: Path | str) -> int:
    """:func:`claim_own_folder`, then remember what it made, for :func:`folders_made`,
    :func:`check_own_folder_kept` and :func:`own_folder_fd`: called before Hydra makes the
    folder or writes into it (the folder recorded before, and its lock, are released). Returns
    the folder's descriptor (owned by this module)."""
    claim = claim_own_folder(key, folder)
    release_own_folder()
    _OWN_FOLDER.update(claim)  # (what Hydra writes there: record_hydra_files)
    return claim["fd"]


def release_own_folder() -> None:
    """Forget the recorded run folder (closing its descriptor, which releases its lock)."""
    fd = _OWN_FOLDER.get("fd")
    _OWN_FOLDER.clear()
    if fd is not None:
        try:
            os.close(fd)
        except OSError:
            pass


def recorded_own_folder() -> tuple[str, Path] | None:
    """(config key, folder) of the folder :func:`record_own_folder` made; None before."""
    return (_OWN_FOLDER["key"], _OWN_FOLDER["folder"]) if "fd" in _OWN_FOLDER else None


def own_folder_fd(folder: Path | str) -> int | None:
    """The descriptor :func:`record_own_folder` holds for ``folder``; None when it is not the
    recorded folder."""
    if _OWN_FOLDER.get("folder") != Path(os.path.abspath(Path(folder))):
        return None
    return _OWN_FOLDER.get("fd")


def check_own_folder_kept(when: str = "") -> None:
    """The recorded run folder (:func:`record_own_folder`) is still the folder that its path
    names: Hydra writes ``.hydra/`` and the job's log by path, and the run reads back by path,
    so a folder moved away and replaced (by a link to another folder, or by another folder)
    after the run made it sends those elsewhere. Called when the job starts and before the
    report is written; nothing to check when no folder was recorded.

    Raises
    ------
    ConfigError
        Naming the folder's key and where the path leads now: the run stops there.
    """
    from pipeline.errors import ConfigError

    if "fd" not in _OWN_FOLDER:
        return
    folder, key = _OWN_FOLDER["folder"], _OWN_FOLDER["key"]
    try:
        st = os.stat(folder)
        now = (st.st_dev, st.st_ino)
    except OSError:
        now = None
    if now != _OWN_FOLDER["id"]:
        where = "is gone" if now is None else f"now leads to {os.path.realpath(folder)}"
        raise ConfigError(key, f"{folder} {where}: it was moved or replaced after the run made it{when}, so what "
                          "is written there by path (Hydra's .hydra/ and the job's log) may have gone to another "
                          "folder. The run stops and writes nothing more; give a new folder")


def record_hydra_files(paths: list[Path]) -> None:
    """Remember what Hydra writes in the recorded run folder (:func:`check_hydra_paths`), so that
    :func:`hydra_files` names it for a run stopped by a bad setting. Called after
    :func:`record_own_folder`."""
    _OWN_FOLDER["hydra"] = [Path(p) for p in paths]


def hydra_files(folder: Path | str) -> set[str]:
    """The names of the entries of ``folder`` that Hydra writes there: the first folder of
    ``hydra.output_subdir`` and the job log's files as :func:`record_hydra_files` recorded them for
    the recorded run folder; Hydra's defaults (``.hydra``, ``<job>.log``) otherwise."""
    folder = Path(os.path.abspath(Path(folder)))
    if _OWN_FOLDER.get("folder") != folder or "hydra" not in _OWN_FOLDER:
        return {".hydra"} | {p.name for p in folder.glob("*.log")}
    return {p.relative_to(folder).parts[0] for p in _OWN_FOLDER["hydra"] if folder in p.parents}


def folders_made(folder: Path | str) -> list[Path] | None:
    """The folders that did not exist before this process made ``folder`` (``folder`` itself
    first when it is one of them, then the folders above it), as :func:`record_own_folder`
    recorded them; ``[]`` for a folder that existed, empty; None when ``folder`` was not recorded
    (what is in it then may not be the run's)."""
    if _OWN_FOLDER.get("folder") != Path(os.path.abspath(Path(folder))):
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
    from pipeline.hydra_context import SWEEP_ENV, hydra_overrides, in_multirun, task_overrides

    exp = cfg.experiment
    sweep = {"sweep_id": os.environ[SWEEP_ENV]} if in_multirun() and os.environ.get(SWEEP_ENV) else {}
    return {"experiment": str(exp.name), "dataset": dataset_name, **sweep,
            "experiment_datasets": sorted((exp.get("episodes") or {}).keys()),
            "sweep_experiment": bool(exp.get("aggregate")), "variant": exp.get("variant"),
            "in_sweep": in_multirun(), "overrides": task_overrides(), "hydra_overrides": hydra_overrides(),
            "strict": bool(cfg.get("strict", False)), "tumbench_version": __version__}


#: The last run.json this process wrote in each guarded folder (:func:`write_status`).
_STATUS: dict[Path, dict] = {}


def write_status(folder: Path, **fields) -> dict:
    """Write (or update) ``folder/run.json`` atomically; returns the record. In a guarded folder
    (:func:`open_run_folder`) the record is updated from the one this process wrote last, kept
    in memory, not read back from the file."""
    from pipeline.atomic import atomic_write_text, is_guarded

    path = Path(folder) / RUN_STATUS
    key = Path(os.path.abspath(path))
    guarded = is_guarded(key)
    record = dict(_STATUS[key]) if guarded and key in _STATUS else read_status(folder) or {}
    record.update(fields)
    atomic_write_text(path, json.dumps(record, indent=2, sort_keys=True, default=str) + "\n")
    if guarded:
        _STATUS[key] = dict(record)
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
        made = own_folder_fd(folder)
        if made is not None:  # the run's folder, made by the run: the descriptor opened then
            check_own_folder_kept(", before the run wrote its first file there")
        else:
            folder.mkdir(parents=True, exist_ok=True)
        fd = guard_folder(folder, fd=made)  # every later write below it goes through this descriptor
        _STATUS.pop(Path(os.path.abspath(folder / RUN_STATUS)), None)
        job_folder = output_dir()
        own = made is not None or (job_folder is not None and folder.resolve() == Path(job_folder).resolve())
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
    """``folder/run.json`` (through the folder's descriptor when it is guarded:
    :func:`pipeline.atomic.read_bytes`); None when it is missing or not JSON."""
    from pipeline.atomic import read_bytes

    try:
        return json.loads(read_bytes(Path(folder) / RUN_STATUS).decode("utf-8"))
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
