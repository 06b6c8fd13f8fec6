"""``tumbench-publish <run folder>``: copy a finished run's report into the committed reports/.

Runs never write to ``reports/``; this command is the one way in. It publishes a run folder
(``outputs/<experiment>/<run>/``) or a sweep folder (``multirun/<experiment>/<sweep>/``) to
``reports/<experiment>/``, replacing the folder there as a whole, and refuses when:

- the project's git tree has changes outside ``reports/`` (modified or untracked files), or the
  run was made from another commit than HEAD, or from a dirty tree: the published provenance must
  be the clean commit the report is committed on top of;
- the run folder is not one a run wrote, whole: its ``run.json`` lacks a field every finished run
  records, its report lacks ``index.md`` or a file ``index.md`` links to, or it holds a symbolic
  link or another file that is not a regular file (publishing copies regular files only and
  follows no link, neither to a file nor to a folder; a run writes none), a hard link (a file
  with another name elsewhere: its content is not the run's to publish), or a file larger than
  :data:`MAX_FILE_BYTES` (a config it parses than :data:`MAX_CONFIG_BYTES`), or the report is
  larger than :data:`MAX_REPORT_BYTES` in total or holds more than :data:`MAX_REPORT_FILES` files
  (checked before anything but run.json is read, and before anything is copied; every file is
  opened without following a link and without blocking, and checked to be a regular file, so a
  FIFO is refused rather than waited on);
- its ``run.json`` is malformed (a field of :data:`RUN_FIELDS` / :data:`SWEEP_FIELDS` /
  :data:`OPTIONAL_FIELDS` of another type than the one stated there), or disagrees with what the
  run itself wrote: its ``config.yaml`` (a sweep's ``multirun.yaml``: experiment name, its
  datasets, sweep experiment or not, variant, dataset), the overrides Hydra recorded there
  (:data:`HYDRA_RECORDS`, where the folder has them) and its ``records.jsonl`` (the datasets
  the records name, the episode counts); a sweep's job count and episode counts must be those of
  its jobs' folders, each checked as a run, and its job count the number of jobs its
  ``multirun.yaml``'s sweeper params and overrides make (a job removed is a partial sweep);
- the ``experiment`` its ``run.json`` names is not one of the project's experiments (the names
  of ``conf/experiment/*.yaml``): the report goes to ``reports/<experiment>/`` of a known
  experiment, never to a path a record names (``/x``, ``..``, ``a/b``, ``""``);
- the run did not finish (``run.json`` says ``running``: killed or still going), failed (a
  non-zero exit code) or stopped before the report stage, or, without ``--allow-failures``, an episode failed, timed out or had a
  data error;
- what ran is not the experiment: a dataset the experiment is not defined on (``fig13`` run with
  ``dataset=mocap6``), one setting of a sweep experiment, an ad-hoc sweep of a single-run
  experiment, or one job of a sweep;
- what ran is not the experiment as its committed config defines it, without ``--allow-overrides``
  (:func:`experiment_changes`): the run's command-line overrides (a sweep's, in its
  ``multirun.yaml``) set a key that changes what the experiment computes (the segmenter or one of
  its settings, the dataset or its episodes, matching, chance, metrics, the seed, a sweeper's
  values, anything but :data:`OUTPUT_ONLY_OVERRIDES` and the settings the segmenter declares
  result-invariant), or a sweep's ``hydra.sweeper.params`` differ from those of
  ``conf/experiment/<experiment>.yaml`` (a sweep experiment run on fewer segmenters, a subset of
  its variants). With ``--allow-overrides`` such a run is published, and its ``index.md`` opens
  with a notice that names every override and says its numbers are not the experiment's.

The new folder is assembled beside the old one (``reports/.<experiment>.publish-*``) and swapped
in with one atomic exchange (``renameat2(RENAME_EXCHANGE)`` on Linux; elsewhere two renames),
under a lock, so readers and concurrent publishers see the old report or the new one, never a
mix. Hydra's own files (``.hydra/``, logs) are not copied, nor is ``index.html``: it is
``index.md`` again with every figure inlined (megabytes per report, for MLflow's artifact viewer);
in ``reports/`` the Markdown and its PNGs are the report, and GitHub renders them.
"""

from __future__ import annotations

import argparse
import ctypes
import errno
import functools
import json
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

from pipeline import PROJECT_ROOT
from pipeline.locks import file_lock
from pipeline.run_folder import BAD_STATUSES, RUN_STATUS, is_machine_path, status_counts


class PublishRefused(Exception):
    """The run cannot be published; the message says why and what to do."""


def _git(*args: str) -> str:
    out = subprocess.run(["git", *args], cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=30)
    if out.returncode != 0:
        raise PublishRefused(f"git {' '.join(args)} failed in {PROJECT_ROOT}: {out.stderr.strip()} "
                             "(publishing needs the project's git checkout)")
    return out.stdout


def check_git(run_commit: str | None) -> str:
    """HEAD, when the tree is clean outside reports/ and the run was made from HEAD, clean."""
    head = _git("rev-parse", "HEAD").strip()
    changed = [line for line in _git("status", "--porcelain", "--untracked-files=all").splitlines()
               if line and not line[3:].strip('"').startswith("reports/")]
    if changed:
        shown = "\n  ".join(changed[:10]) + ("\n  ..." if len(changed) > 10 else "")
        raise PublishRefused(f"the git tree is not clean outside reports/:\n  {shown}\nCommit or stash these "
                             "changes, rerun, then publish: a published report must come from a clean commit")
    if not run_commit or run_commit.endswith("-dirty"):
        raise PublishRefused(f"the run was made from a dirty tree ({run_commit or 'commit unknown'}); rerun it "
                             "from a clean checkout")
    if run_commit != head:
        raise PublishRefused(f"the run was made at commit {run_commit[:12]}, but HEAD is {head[:12]}; rerun it "
                             "at HEAD so the report matches the code it is committed with")
    return head


#: Size bounds, stated and checked before anything is read or copied. The committed reports
#: measure at most 0.4 MB per file (a compare_segmenters job's records.jsonl), 8.3 MB and 222
#: files per report (compare_segmenters, 27 jobs) and 8.3 kB per config (a sweep's multirun.yaml):
#: the bounds leave a factor of about 80, 30, 45 and 120 for larger studies.
MAX_FILE_BYTES = 32 * 2**20
MAX_REPORT_BYTES = 256 * 2**20
MAX_REPORT_FILES = 10_000
#: config.yaml and multirun.yaml, which publishing parses as YAML.
MAX_CONFIG_BYTES = 2**20


def _mib(n: int) -> str:
    return f"{n} bytes ({n / 2**20:.1f} MiB)"


def _check_entry(info: os.stat_result, rel: str, limit: int | None = None) -> None:
    """A file publishing reads or copies: regular, one name, within ``limit`` bytes
    (:data:`MAX_FILE_BYTES` unless a smaller bound is given)."""
    if not stat.S_ISREG(info.st_mode):
        raise PublishRefused(f"{rel} is {_kind(info.st_mode)}, not a regular file; a run writes none, and "
                             "publishing reads and copies regular files only. Remove it (or rerun), then publish")
    if info.st_nlink > 1:
        raise PublishRefused(f"{rel} is a hard link ({info.st_nlink} names for one file): its content is not the "
                             "run's own to publish, and a run writes none. Replace it by a copy or rerun, then publish")
    name = "MAX_FILE_BYTES" if limit is None else "MAX_CONFIG_BYTES"
    limit = MAX_FILE_BYTES if limit is None else limit
    if info.st_size > limit:
        raise PublishRefused(f"{rel} is {_mib(info.st_size)}; such a file is at most {_mib(limit)} "
                             f"({name} of pipeline/publish.py). A run writes no such file: rerun, or leave the "
                             "file out of the folder")


def _open_regular(folder: Path, rel: str, limit: int | None = None) -> int | None:
    """A read-only descriptor of ``folder/rel`` (None when missing), opened following no link on
    the way (each folder with ``O_NOFOLLOW`` relative to its parent) and without blocking (a FIFO
    opens at once, then is refused), after :func:`_check_entry`."""
    *parts, name = rel.split("/")
    fds: list[int] = []
    try:
        try:
            fds.append(os.open(folder, os.O_RDONLY | os.O_DIRECTORY))
        except NotADirectoryError:
            return None  # no folder: no run.json in it
        for part in parts:
            fds.append(os.open(part, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=fds[-1]))
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW, dir_fd=fds[-1])
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.ENOTDIR):
            raise PublishRefused(f"{folder}/{rel}: a symbolic link or not a regular file on the way; publishing "
                                 "follows no link and a run writes none: remove it (or rerun), then publish") from None
        raise PublishRefused(f"{folder}/{rel} cannot be opened: {exc.strerror}") from None
    finally:
        for dfd in fds:
            os.close(dfd)
    try:
        _check_entry(os.fstat(fd), f"{folder}/{rel}", limit)
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def _read_file(folder: Path, rel: str, limit: int | None = None) -> bytes | None:
    """The bytes of ``folder/rel`` (None when missing), at most ``limit`` (:data:`MAX_FILE_BYTES`)."""
    fd = _open_regular(folder, rel, limit)
    if fd is None:
        return None
    limit = MAX_FILE_BYTES if limit is None else limit
    with open(fd, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:  # grew since it was checked
        raise PublishRefused(f"{folder}/{rel} grew beyond {_mib(limit)}, its bound, while it was read; publish again")
    return data


def _read_status(folder: Path, rel: str = RUN_STATUS) -> dict | None:
    data = _read_file(folder, rel)
    try:
        status = json.loads(data) if data is not None else None
    except (ValueError, RecursionError):  # not JSON, or nested beyond the parser's depth
        return None
    return status if isinstance(status, dict) else None


def _read_yaml(folder: Path, rel: str) -> dict:
    import yaml

    data = _read_file(folder, rel, MAX_CONFIG_BYTES)
    if data is None:
        raise PublishRefused(f"{folder}/{rel} is missing: every run writes it, and publishing checks run.json "
                             "against it; publish the folder as the run wrote it, or rerun")
    try:
        cfg = yaml.safe_load(data.decode("utf-8"))
    except (ValueError, RecursionError, yaml.YAMLError) as exc:
        raise PublishRefused(f"{folder}/{rel} is not readable YAML ({type(exc).__name__}); rerun") from None
    if not isinstance(cfg, dict) or not isinstance(cfg.get("experiment"), dict):
        raise PublishRefused(f"{folder}/{rel} holds no experiment: section: it is not a config a run wrote; rerun")
    return cfg


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


#: A field's type: (what it is, in words, for the message; its test).
_STR = ("a string", lambda v: isinstance(v, str))
_INT = ("an integer", _is_int)
_BOOL = ("true or false", lambda v: isinstance(v, bool))
_STRS = ("a list of strings", lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v))
_OPT_STR = ("a string or null", lambda v: v is None or isinstance(v, str))
_COUNTS = ("an object of episode counts ({status: count}, counts integers >= 0)",
           lambda v: isinstance(v, dict) and all(isinstance(k, str) and _is_int(n) and n >= 0 for k, n in v.items()))

#: The fields of run.json that every finished run (or sweep) has written, with their types.
RUN_FIELDS = {"dataset": _STR, "episodes": _COUNTS, "exit_code": _INT, "experiment": _STR, "finished_utc": _STR,
              "git_commit": _STR, "stage": _STR, "status": _STR, "experiment_datasets": _STRS,
              "sweep_experiment": _BOOL, "in_sweep": _BOOL, "overrides": _STRS}
SWEEP_FIELDS = {"episodes": _COUNTS, "exit_code": _INT, "experiment": _STR, "finished_utc": _STR, "git_commit": _STR,
                "jobs": _INT, "kind": _STR, "status": _STR, "experiment_datasets": _STRS, "sweep_experiment": _BOOL}
#: Fields checked when present.
OPTIONAL_FIELDS = {"variant": _OPT_STR, "jobs_unfinished": _INT, "kind": _STR, "strict": _BOOL, "sweep_id": _STR,
                   "hydra_overrides": _STRS}


def _check_types(status: dict, where: Path) -> None:
    """Every field publishing reads has its stated type (before any is used)."""
    schema = {**OPTIONAL_FIELDS, **RUN_FIELDS, **SWEEP_FIELDS}
    bad = [f"{key} is {status[key]!r} ({type(status[key]).__name__}), expected {what}"
           for key, (what, test) in schema.items() if key in status and not test(status[key])]
    if bad:
        raise PublishRefused(f"{where}/{RUN_STATUS} is malformed: {'; '.join(bad)}. A run writes these types: "
                             "publish the folder as the run wrote it, or rerun")


def _check_finished(status: dict, where: Path) -> None:
    if status.get("status") != "complete":
        raise PublishRefused(f"{where} did not finish (run.json says status {status.get('status')!r}: killed, "
                             "failed or still running); rerun it")
    if status.get("exit_code"):
        raise PublishRefused(f"{where} failed (exit code {status['exit_code']}); fix it and rerun")
    if status.get("kind") != "sweep" and status.get("stage", "all") not in ("all", "report"):
        raise PublishRefused(f"{where} ran only up to stage={status.get('stage')}, so it has no report; "
                             "rerun with stage=all")


def _check_dataset(status: dict, where: Path) -> None:
    own = status["experiment_datasets"]
    if own and status["dataset"] not in own:
        raise PublishRefused(f"{where} ran {status['experiment']!r} on {status['dataset']!r}, but that "
                             f"experiment is defined on {', '.join(own)}; its report is not the experiment's "
                             "(define an experiment for this dataset to publish it)")


def _check_failures(status: dict, where: Path, allow: bool) -> None:
    bad = {k: v for k, v in status["episodes"].items() if k in BAD_STATUSES and v}
    if bad and not allow:
        raise PublishRefused(f"{where} has {', '.join(f'{v} {k}' for k, v in bad.items())} episode(s); "
                             "fix them, or pass --allow-failures to publish a report that shows them")


def experiment_configs(conf_dir: Path | None = None) -> dict[str, tuple[Path, dict]]:
    """The project's experiments: ``experiment.name`` -> (its ``conf/experiment/*.yaml``, the
    file's YAML), for every file that names one (the first, in file order, of a name given twice)."""
    import yaml

    found: dict[str, tuple[Path, dict]] = {}
    for path in sorted(Path(conf_dir or PROJECT_ROOT / "conf" / "experiment").glob("*.yaml")):
        try:
            cfg = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
            name = (cfg.get("experiment") or {}).get("name")
        except (OSError, ValueError, AttributeError, yaml.YAMLError):
            continue  # a broken experiment config names no folder
        if isinstance(name, str):
            found.setdefault(name, (path, cfg))
    return found


def known_experiments(conf_dir: Path | None = None) -> list[str]:
    """The project's experiment names: ``experiment.name`` of each ``conf/experiment/*.yaml``."""
    return list(experiment_configs(conf_dir))


#: Overrides that change where a run's output goes, its progress display, its tracking or its
#: figures, never what it computes: the only ones a run published without ``--allow-overrides``
#: may have (``key`` one key, ``key.`` every key below it; ``group`` the config group choice).
#: The data's location keys are among them because every file is verified against the manifest's
#: checksums wherever it is read from, and the cache folders because a cached result is the
#: computed one (keyed by everything it depends on). ``strict`` changes the exit code only (a
#: published run exited 0); ``hydra.mode`` is checked on its own (one setting of a sweep
#: experiment, an ad-hoc sweep). Not among them, though Hydra's: ``hydra.searchpath`` (it can
#: put other configs in place of the committed ones) and ``hydra.sweeper.`` (what a sweep goes
#: through); nor ``report.study_results`` and ``report.tuning_results``, which the report quotes.
OUTPUT_ONLY_OVERRIDES = (
    "experiment", "progress", "dataset.progress", "strict",
    "cache_dir", "dataset.cache_dir", "dataset.download_dir", "dataset.mirror", "segmenter.sweep_cache",
    "tracking", "tracking.", "report.dir", "report.figures", "report.dpi",
    "hydra.run.", "hydra.sweep.", "hydra.mode", "hydra.output_subdir", "hydra.verbose",
    "hydra/launcher", "hydra.launcher.", "hydra/job_logging", "hydra.job_logging.",
    "hydra/hydra_logging", "hydra.hydra_logging.",
)


def override_key(override: str) -> str:
    """The key (or config group) an override sets: ``segmenter.tol`` of ``+segmenter.tol=1e-4``."""
    return override.split("=", 1)[0].lstrip("+~")


def _output_only(override: str, invariant: set[str]) -> bool:
    key = override_key(override)
    return key in invariant or any(key == k or (k.endswith(".") and key.startswith(k)) for k in OUTPUT_ONLY_OVERRIDES)


def _invariant_settings(targets: set) -> set[str]:
    """``segmenter.<name>`` of every setting that all of the run's segmenter classes (the
    ``_target_`` of each config it composed) declare result-invariant (``n_jobs``: where the work
    runs, not its result). Only the project's own segmenters are looked up: publishing imports no
    module a run folder names."""
    from pipeline.stages.segment import _result_invariant_params

    common: set[str] | None = None
    for target in targets:
        names: set[str] = set()
        if isinstance(target, str) and target.startswith("pipeline.segmenters."):
            try:
                names = set(_result_invariant_params(target))
            except Exception:  # not a class of the project's: nothing is invariant
                names = set()
        common = names if common is None else common & names
    return {f"segmenter.{name}" for name in common or ()}


def _committed_params(exp: str) -> dict[str, str]:
    """``hydra.sweeper.params`` of the committed ``conf/experiment/<exp>.yaml`` (values as strings)."""
    _, cfg = experiment_configs()[exp]
    params = ((cfg.get("hydra") or {}).get("sweeper") or {}).get("params") or {}
    return {str(k): str(v) for k, v in params.items()} if isinstance(params, dict) else {}


def experiment_changes(status: dict, folder: Path) -> list[str]:
    """What makes a checked run (or sweep) other than its experiment as its committed config
    defines it: every command-line override that sets a key changing what it computes (all but
    :data:`OUTPUT_ONLY_OVERRIDES` and the result-invariant settings of its segmenters), then, for a
    sweep, every ``hydra.sweeper.params`` entry that differs from the committed one, as
    ``hydra.sweeper.params.<key>=<value> (committed: <value>)``. Empty: it is the experiment.

    A run's overrides are those its ``run.json`` records (``overrides``, and Hydra's own,
    ``hydra_overrides``: ``hydra.searchpath``, ``hydra.sweeper.params.*``), a sweep's those of its
    ``multirun.yaml`` (``hydra.overrides.task`` and ``.hydra``); :func:`check_run` has checked
    both against the rest of the folder.
    """
    if status.get("kind") == "sweep":
        task, hydra_overrides, params, _ = _sweep_record(folder, _read_yaml(folder, "multirun.yaml"))
        overrides = [*task, *hydra_overrides]
        configs = [_read_yaml(folder, f"runs/{name}/config.yaml") for name in _job_folders(folder)]
    else:
        overrides, params = [*status["overrides"], *status.get("hydra_overrides", [])], None
        configs = [_read_yaml(folder, "config.yaml")]
    targets = {(c.get("segmenter") or {}).get("_target_") if isinstance(c.get("segmenter"), dict) else None
               for c in configs}
    invariant = _invariant_settings(targets)
    changes = [o for o in overrides if not _output_only(o, invariant)]
    if params is not None:
        committed = _committed_params(status["experiment"])
        for key in sorted(set(params) | set(committed)):
            if params.get(key) != committed.get(key):
                changes.append(f"hydra.sweeper.params.{key}={params.get(key, '(none)')} "
                               f"(committed: {committed.get(key, '(none)')})")
    return changes


#: The config groups and keys whose values decide a run's numbers, compared between the run's
#: config.yaml and the experiment composed afresh (:func:`config_changes`).
COMPARED_KEYS = ("seed", "imports", "dataset", "segmenter", "matching", "experiment.name", "experiment.variant")

#: Keys of :data:`COMPARED_KEYS` that decide nothing a run computes: a segmenter's declared search
#: space (read by experiment=tuning only, a sweep) and the experiment's prose.
UNCOMPARED_PREFIXES = ("segmenter.search.", "experiment.description")

#: Composes ``conf/config.yaml`` with ``experiment=<name>`` in a process of its own (Hydra's
#: global state stays the caller's) and prints the flattened values of :data:`COMPARED_KEYS`
#: that resolve outside a run (``${hydra:...}`` paths do not; they are paths, not settings).
_COMPOSE = r"""
import json, sys
import pipeline  # the project's resolvers
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from pipeline.mlflow_client import flatten
conf, exp, keys = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
with initialize_config_dir(config_dir=conf, version_base=None):
    cfg = compose("config", overrides=[f"experiment={exp}"])
out = {}
for key in keys:
    node = OmegaConf.select(cfg, key, throw_on_resolution_failure=False)
    if OmegaConf.is_dict(node):
        for sub, value in flatten(OmegaConf.to_container(node, resolve=False)).items():
            try:
                out[f"{key}.{sub}"] = OmegaConf.select(cfg, f"{key}.{sub}")
                if OmegaConf.is_config(out[f"{key}.{sub}"]):
                    out[f"{key}.{sub}"] = OmegaConf.to_container(out[f"{key}.{sub}"], resolve=True)
            except Exception:
                out[f"{key}.{sub}"] = None
    else:
        try:
            out[key] = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
        except Exception:
            out[key] = None
print(json.dumps(out, default=str))
"""


@functools.lru_cache(maxsize=None)
def _composed_experiment(exp: str) -> dict:
    """The values of :data:`COMPARED_KEYS` of ``experiment=<exp>`` as the committed conf/ composes
    it (None where a value resolves only inside a run)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _COMPOSE, str(PROJECT_ROOT / "conf"), exp, ",".join(COMPARED_KEYS)],
                          capture_output=True, text=True, cwd=PROJECT_ROOT, timeout=120)
    if proc.returncode != 0:
        raise PublishRefused(f"the committed experiment {exp!r} cannot be composed to compare the run with it: "
                             f"{proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else proc.returncode}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def config_changes(status: dict, folder: Path) -> list[str]:
    """What the run's own ``config.yaml`` (the config it ran, resolved) sets differently from its
    experiment composed afresh from the committed conf/, on the keys that decide its numbers
    (:data:`COMPARED_KEYS`, less what :func:`experiment_changes` lets through and paths), as
    ``<key>=<the run's value> (experiment: <value>)``: the overrides run.json lists are the run's
    word; this is what it ran. Empty for a sweep (its jobs' settings are checked through its
    ``multirun.yaml``)."""
    from pipeline.mlflow_client import flatten

    if status.get("kind") == "sweep":
        return []
    ran = _read_yaml(folder, "config.yaml")
    target = (ran.get("segmenter") or {}).get("_target_") if isinstance(ran.get("segmenter"), dict) else None
    invariant = _invariant_settings({target})
    allowed = [o for o in [*status["overrides"], *status.get("hydra_overrides", [])] if _output_only(o, invariant)]
    exempt = {override_key(o) for o in allowed} | invariant
    committed = _composed_experiment(status["experiment"])
    flat_ran = {}
    for key in COMPARED_KEYS:
        head, _, rest = key.partition(".")
        node = ran.get(head)
        if rest:
            node = node.get(rest) if isinstance(node, dict) else None
            flat_ran[key] = node
        elif isinstance(node, dict):
            flat_ran.update({f"{key}.{k}": v for k, v in flatten(node).items()})
        else:
            flat_ran[key] = node
    changes = []
    for key in sorted(set(committed) | set(flat_ran)):
        theirs, ours = committed.get(key), flat_ran.get(key)
        if (key in exempt or any(key.startswith(e + ".") for e in exempt) or _output_only(key + "=", invariant)
                or key.startswith(UNCOMPARED_PREFIXES)):
            continue
        if is_machine_path(theirs) or is_machine_path(ours) or (key in committed and theirs is None):
            continue  # a path of this machine, or a value that resolves only inside a run
        if ours != theirs:
            changes.append(f"{key}={ours!r} (experiment: {theirs!r})")
    return changes


def _check_overrides(status: dict, folder: Path, changes: list[str]) -> None:
    if changes:
        path, _ = experiment_configs()[status["experiment"]]
        rel = path.relative_to(PROJECT_ROOT) if path.is_relative_to(PROJECT_ROOT) else path
        raise PublishRefused(f"{folder} is not {status['experiment']!r} as {rel} defines it: it ran with settings "
                             f"that change what the experiment computes: {' '.join(changes)} (only overrides of where "
                             "output goes, progress, tracking and figures leave it the experiment). Rerun without "
                             "them, or pass --allow-overrides to publish it all the same: its index.md then opens by "
                             "naming them")


#: The notice a report published with --allow-overrides opens with (after its title).
OVERRIDES_NOTICE = ("> **Not the experiment as committed.** This report was published with `tumbench-publish "
                    "--allow-overrides`: it ran `{experiment}` with settings that change what the experiment "
                    "computes, so its numbers are not those of `{config}`:\n>\n{items}\n")


def _mark_overrides(staging: Path, status: dict, changes: list[str]) -> None:
    """Open the staged ``index.md`` (after its title) with :data:`OVERRIDES_NOTICE`."""
    from pipeline.atomic import atomic_write_text

    path, _ = experiment_configs()[status["experiment"]]
    rel = path.relative_to(PROJECT_ROOT) if path.is_relative_to(PROJECT_ROOT) else path
    items = "\n".join("> - `" + c.replace("`", "'") + "`" for c in changes)  # a backtick would end the code span
    notice = OVERRIDES_NOTICE.format(experiment=status["experiment"], config=rel, items=items)
    lines = (staging / "index.md").read_text(encoding="utf-8").splitlines(keepends=True)
    at = 1 if lines and lines[0].startswith("# ") else 0
    atomic_write_text(staging / "index.md", "".join(lines[:at]) + ("\n" if at else "") + notice + "\n"
                      + "".join(lines[at:]).lstrip("\n"))


def _check_record(status: dict, where: Path) -> None:
    """``run.json`` is one a finished run wrote, and names a known experiment."""
    fields = SWEEP_FIELDS if status.get("kind") == "sweep" else RUN_FIELDS
    missing = [f for f in fields if f not in status]
    if missing:
        raise PublishRefused(f"{where}/{RUN_STATUS} lacks {', '.join(missing)}, which every finished "
                             f"{'sweep' if status.get('kind') == 'sweep' else 'run'} records: it was not written by a "
                             "run (or was cut short); publish the folder a run wrote, or rerun it")
    exp, known = status["experiment"], known_experiments()
    if exp not in known:
        raise PublishRefused(f"{where}/{RUN_STATUS} names the experiment {exp!r}, which is not one of the project's "
                             f"experiments ({', '.join(known)}: conf/experiment/*.yaml); a report is published only "
                             "to reports/<experiment>/ of one of them. Rerun the experiment, or commit its config in "
                             "conf/experiment/ first")


def _disagree(where: Path, field: str, claimed, source: str, key: str, actual) -> PublishRefused:
    return PublishRefused(f"{where}/{RUN_STATUS} says {field} is {claimed!r}, but the run's {source} says {key} is "
                          f"{actual!r}: run.json was edited or belongs to another run. Publish the folder as the run "
                          "wrote it, or rerun")


def _check_config(status: dict, where: Path, cfg: dict, source: str) -> None:
    """run.json's experiment fields are those of the config the run (or sweep) composed."""
    exp = cfg["experiment"]
    episodes = exp.get("episodes")
    checks = [("experiment", "experiment.name", exp.get("name")),
              ("experiment_datasets", "experiment.episodes' datasets",
               sorted(str(k) for k in episodes) if isinstance(episodes, dict) else []),
              ("sweep_experiment", "experiment.aggregate (set or not)", bool(exp.get("aggregate")))]
    if status.get("kind") != "sweep":
        checks.append(("variant", "experiment.variant", exp.get("variant")))
        manifest = (cfg.get("dataset") or {}).get("manifest") if isinstance(cfg.get("dataset"), dict) else None
        if isinstance(manifest, str) and "/" not in manifest and not manifest.endswith((".yaml", ".yml")):
            checks.append(("dataset", "dataset.manifest", manifest))  # a manifest's path: records.jsonl decides
    for field, key, actual in checks:
        if status.get(field) != actual:
            raise _disagree(where, field, status.get(field), source, key, actual)


def _check_records(status: dict, folder: Path, rel: str, where: Path) -> None:
    """run.json's dataset and episode counts are those of the run's records.jsonl."""
    data = _read_file(folder, rel)
    if data is None:
        raise PublishRefused(f"{where}/records.jsonl is missing: every run writes it, and publishing checks "
                             "run.json against it; publish the folder as the run wrote it, or rerun")
    records = []
    for n, line in enumerate(data.decode("utf-8", errors="replace").splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except (ValueError, RecursionError):
            record = None
        if not (isinstance(record, dict) and isinstance(record.get("dataset"), str)
                and isinstance(record.get("status"), str)):
            raise PublishRefused(f"{where}/records.jsonl line {n} is not a record (a JSON object with a dataset "
                                 "and a status); rerun")
        records.append(record)
    named = sorted({r["dataset"] for r in records} - {status["dataset"]})
    if named:
        raise _disagree(where, "dataset", status["dataset"], "records.jsonl", "dataset", ", ".join(named))
    counts = status_counts(records)
    if counts != status["episodes"]:
        raise _disagree(where, "episodes", status["episodes"], "records.jsonl", "the episodes' statuses", counts)


#: A Markdown link or image: ``[text](target)`` (a target without spaces).
_LINK = re.compile(r"\]\(([^()\s]+)\)")


def _check_report(folder: Path, sub: str = "") -> None:
    """The report is whole: ``index.md`` and every file or folder it links to are in the folder."""
    where = folder / sub if sub else folder
    text = _read_file(folder, sub + "index.md")
    if text is None:
        raise PublishRefused(f"{where}: its report is incomplete: index.md is missing or not a regular file (the "
                             "report stage writes it last); rerun with stage=all")
    missing = []
    for target in dict.fromkeys(_LINK.findall(text.decode("utf-8", errors="replace"))):
        target = target.split("#", 1)[0]
        if not target or "://" in target or target.startswith("mailto:"):
            continue
        path = where / target
        inside = where.resolve() in path.resolve().parents
        if not inside or not (path.is_dir() if target.endswith("/") else path.is_file()):
            missing.append(target)
    if missing:
        shown = ", ".join(missing[:10]) + (f" and {len(missing) - 10} more" if len(missing) > 10 else "")
        raise PublishRefused(f"{where}: its report is incomplete: index.md links to {shown}, which "
                             f"{'is' if len(missing) == 1 else 'are'} not in the folder; rerun it")


def _check_one(folder: Path, sub: str = "") -> dict:
    """The checks of a run.json on its own: readable, typed, finished, whole, of a known experiment."""
    where = folder / sub if sub else folder
    status = _read_status(folder, sub + RUN_STATUS)
    if status is None:
        raise PublishRefused(f"{where} has no readable {RUN_STATUS}: it is not a tumbench run or sweep folder "
                             "(runs write to outputs/<experiment>/<run>/, sweeps to multirun/<experiment>/<sweep>/)")
    _check_types(status, where)
    _check_finished(status, where)
    _check_record(status, where)
    return status


def _check_single(status: dict, folder: Path, sub: str, allow_failures: bool) -> None:
    """A run (or a sweep's job) agrees with its records.jsonl, is whole and is the experiment's
    (its agreement with config.yaml: :func:`_check_run_config`, checked first)."""
    where = folder / sub if sub else folder
    _check_records(status, folder, sub + "records.jsonl", where)
    _check_report(folder, sub)
    _check_dataset(status, where)
    _check_failures(status, where, allow_failures)


def _check_run_config(status: dict, folder: Path, sub: str = "") -> None:
    _check_config(status, folder / sub if sub else folder, _read_yaml(folder, sub + "config.yaml"), "config.yaml")
    _check_hydra_record(status, folder, sub)


#: Hydra's record of a run's overrides in its folder (``hydra.output_subdir``, ``.hydra`` by
#: default): run.json's field -> (the file, where in it the list is).
HYDRA_RECORDS = {"overrides": (".hydra/overrides.yaml", ()),
                 "hydra_overrides": (".hydra/hydra.yaml", ("hydra", "overrides", "hydra"))}


def _check_hydra_record(status: dict, folder: Path, sub: str = "") -> None:
    """run.json's ``overrides`` and ``hydra_overrides`` are those Hydra recorded in the run's
    folder (:data:`HYDRA_RECORDS`), where it has them (``hydra.output_subdir=null``: none)."""
    import yaml

    where = folder / sub if sub else folder
    for field, (rel, path) in HYDRA_RECORDS.items():
        data = _read_file(folder, sub + rel, MAX_CONFIG_BYTES)
        if data is None:
            continue
        try:
            recorded = yaml.safe_load(data.decode("utf-8"))
            for key in path:
                recorded = recorded.get(key)
        except (ValueError, RecursionError, AttributeError, yaml.YAMLError):
            recorded = None
        if not (isinstance(recorded, list) and all(isinstance(o, str) for o in recorded)):
            raise PublishRefused(f"{where}/{rel} holds no list of overrides{' at ' + '.'.join(path) if path else ''}: "
                                 "it is not the record Hydra writes; rerun")
        if status.get(field, []) != recorded:
            raise _disagree(where, field, status.get(field, []), rel, "the overrides", recorded)


def _sweep_record(folder: Path, multirun: dict) -> tuple[list[str], list[str], dict[str, str], str | None]:
    """What a sweep's ``multirun.yaml`` records of how it was made: the command line's overrides
    (``hydra.overrides.task``, ``hydra.overrides.hydra``), the sweeper's params (values as
    strings) and its ``_target_``."""
    hydra = multirun.get("hydra") if isinstance(multirun.get("hydra"), dict) else {}
    recorded = hydra.get("overrides") if isinstance(hydra.get("overrides"), dict) else {}
    lists = []
    for part in ("task", "hydra"):
        listed = recorded.get(part)
        if not (isinstance(listed, list) and all(isinstance(o, str) for o in listed)):
            raise PublishRefused(f"{folder}/multirun.yaml holds no hydra.overrides.{part} (a list of strings), which "
                                 "every sweep's records: it is not a config a sweep wrote; rerun")
        lists.append(listed)
    sweeper = hydra.get("sweeper") if isinstance(hydra.get("sweeper"), dict) else {}
    params = sweeper.get("params") or {}
    params = {str(k): str(v) for k, v in params.items()} if isinstance(params, dict) else {}
    return lists[0], lists[1], params, sweeper.get("_target_")


def _expanded_jobs(folder: Path, multirun: dict) -> int | None:
    """The number of jobs Hydra's basic sweeper makes of a sweep's ``multirun.yaml`` (its
    ``hydra.sweeper.params``, then the command line's overrides: the expansion of
    :func:`pipeline.hydra_callbacks.job_overrides`); None for another sweeper, or values the
    parser cannot expand without a config loader (``glob(...)``): not checked."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from pipeline.hydra_callbacks import BASIC_SWEEPER

    task, _, params, target = _sweep_record(folder, multirun)
    if target != BASIC_SWEEPER:
        return None
    try:
        parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()] + task)
        return sum(len(batch) for batch in BasicSweeper.split_arguments(parsed, None))
    except Exception:  # a value only Hydra's config loader expands (glob), or one it cannot parse
        return None


def _job_folders(folder: Path) -> list[str]:
    """The names of ``folder/runs/*`` folders (no link followed), in job order."""
    try:
        fd = _open_dir(folder, "runs")
    except FileNotFoundError:
        return []
    try:
        names = [e.name for e in os.scandir(fd) if not e.name.startswith(".") and e.is_dir(follow_symlinks=False)]
    finally:
        os.close(fd)
    return sorted(names, key=lambda n: (not n.isdigit(), int(n) if n.isdigit() else 0, n))


def _open_dir(folder: Path, name: str) -> int:
    base = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        return os.open(name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=base)
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.ENOTDIR):
            raise PublishRefused(f"{folder}/{name} is not a folder (a symbolic link?); publishing follows no link "
                                 "and a run writes none: rerun") from None
        raise
    finally:
        os.close(base)


def check_run(folder: Path, allow_failures: bool = False) -> dict:
    """The run's status record, after every check of the module docstring (git aside); the
    kinds, links and sizes of the folder's files first of all, before any file is read
    (:func:`list_regular_files`; :func:`copy_regular_files` checks them again as it copies)."""
    if _read_status(folder) is not None:  # a run's folder (not, say, /): its whole tree is listed
        list_regular_files(folder)
    status = _check_one(folder)
    exp = status["experiment"]
    if status.get("kind") == "sweep":
        if not status["sweep_experiment"]:
            raise PublishRefused(f"{folder} is an ad-hoc sweep of {exp!r}, whose report is a single run; publish a "
                                 "single run of it, or define a sweep experiment")
        multirun = _read_yaml(folder, "multirun.yaml")
        _check_config(status, folder, multirun, "multirun.yaml")
        _check_report(folder)
        jobs = _job_folders(folder)
        if not jobs:
            raise PublishRefused(f"{folder} holds no job folders (runs/*/{RUN_STATUS})")
        if status["jobs"] != len(jobs):
            raise PublishRefused(f"{folder}/{RUN_STATUS} says the sweep ran {status['jobs']} jobs, but runs/ holds "
                                 f"{len(jobs)} job folders: jobs are missing or were added; rerun the sweep")
        expected = _expanded_jobs(folder, multirun)
        if expected is not None and expected != status["jobs"]:
            raise PublishRefused(f"{folder}/{RUN_STATUS} says the sweep ran {status['jobs']} jobs, but its multirun.yaml's "
                                 f"sweeper params and overrides make {expected}: jobs are missing or were added; rerun "
                                 "the sweep")
        counts: dict[str, int] = {}
        for name in jobs:
            sub = f"runs/{name}/"
            job_status = _check_one(folder, sub)
            _check_run_config(job_status, folder, sub)
            if job_status["experiment"] != exp or not job_status["in_sweep"]:
                raise PublishRefused(f"{folder / sub}{RUN_STATUS} is not a job of this {exp!r} sweep (it names "
                                     f"{job_status['experiment']!r}, in_sweep {job_status['in_sweep']}); rerun the "
                                     "sweep")
            _check_single(job_status, folder, sub, allow_failures)
            for k, v in job_status["episodes"].items():
                counts[k] = counts.get(k, 0) + v
        if counts != status["episodes"]:
            raise _disagree(folder, "episodes", status["episodes"], "jobs' run.json files", "their episodes", counts)
    else:
        _check_run_config(status, folder)  # first: an edited run.json is named as such
        if status["in_sweep"]:
            raise PublishRefused(f"{folder} is one job of a sweep; publish the sweep's folder ({folder.parent.parent})")
        if status["sweep_experiment"]:
            raise PublishRefused(f"{folder} is one setting ({status.get('variant')}) of the sweep experiment {exp!r}; "
                                 "publish a whole sweep of it")
        _check_single(status, folder, "", allow_failures)
    return status


#: What a cache leaves in a folder (the fit store's and the download cache's markers; ``.npz``
#: entries of the stage, sweep and fit caches): a run writes none into its own folder.
CACHE_MARKERS = frozenset({".tumbench-fit-store", ".tumbench-downloads"})

#: Files of a run folder that a published report leaves out (besides hidden files and logs).
NOT_PUBLISHED = frozenset({"index.html"})


def _published(name: str) -> bool:
    return not (name.startswith(".") or name.endswith(".log") or name in NOT_PUBLISHED)


def _kind(mode: int) -> str:
    return ("a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "a device" if stat.S_ISBLK(mode) or stat.S_ISCHR(mode)
            else "a folder" if stat.S_ISDIR(mode) else "a symbolic link" if stat.S_ISLNK(mode) else "a special file")


def copy_regular_files(src: Path, dst: Path) -> list[str]:
    """Copy the regular files of ``src`` that a report publishes into the new folder ``dst``
    (hidden files and folders, logs and :data:`NOT_PUBLISHED` stay out), with their modes and
    times; returns their paths relative to ``src``.

    Everything is listed and checked first, then copied: no symbolic link is followed, neither
    to a file nor to a folder (every folder is opened relative to its parent's descriptor and
    every file with ``O_NOFOLLOW``, so a link put in place meanwhile is not followed either); no
    FIFO is opened; no hard link is copied; no file beyond :data:`MAX_FILE_BYTES` and no report
    beyond :data:`MAX_REPORT_BYTES` in total. Each file is checked again as it is copied.

    Raises
    ------
    PublishRefused
        Naming every symbolic link or other entry that is not a regular file or a folder (a run
        writes none), every hard link and every file over the bound, or the total; before
        anything is copied (``dst`` is then not created), or, when a file changed since it was
        checked, with ``dst`` holding part of the copy, for the caller to remove.
    """
    folders, files = list_regular_files(src)
    dst.mkdir()
    for rel in folders:
        (dst / rel).mkdir()
    for rel, _ in files:
        _copy_file(src, str(rel), dst / rel)
    return [str(rel) for rel, _ in files]


def list_regular_files(src: Path) -> tuple[list[Path], list[tuple[Path, int]]]:
    """The folders and (file, size) pairs of ``src`` that a report publishes, after the checks
    of :func:`copy_regular_files` (its Raises), which read no file."""
    files: list[tuple[Path, int]] = []
    folders: list[Path] = []
    seen: set[Path] = set()
    refused: list[str] = []
    linked: list[str] = []
    large: list[str] = []
    caches: list[str] = []
    for top, dirs, names, top_fd in os.fwalk(src, follow_symlinks=False):
        rel = Path(top).relative_to(src)
        caches += [str(rel / name) for name in names if name in CACHE_MARKERS]
        for name in sorted([*dirs, *names]):
            if name.endswith(".npz"):
                caches.append(str(rel / name))
            if not _published(name):
                continue
            info = os.stat(name, dir_fd=top_fd, follow_symlinks=False)
            if stat.S_ISDIR(info.st_mode):
                folders.append(rel / name)
                seen.add(rel / name)
            elif not stat.S_ISREG(info.st_mode):
                refused.append(str(rel / name) + (f" -> {os.readlink(name, dir_fd=top_fd)}"
                                                  if stat.S_ISLNK(info.st_mode) else f" ({_kind(info.st_mode)})"))
            elif info.st_nlink > 1:
                linked.append(f"{rel / name} ({info.st_nlink} names)")
            elif info.st_size > MAX_FILE_BYTES:
                large.append(f"{rel / name} ({_mib(info.st_size)})")
            else:
                files.append((rel / name, info.st_size))
        dirs[:] = [d for d in dirs if _published(d) and rel / d in seen]
        if len(files) > MAX_REPORT_FILES:
            break  # refused below: no need to list more

    def shown(items: list[str]) -> str:
        items = sorted(items)
        return ", ".join(items[:10]) + (f" and {len(items) - 10} more" if len(items) > 10 else "")

    if caches:
        raise PublishRefused(f"{src} holds a cache's files ({shown(caches)}): a run writes no cache into its folder "
                             "(a fit store's marker, the download cache's, stage or sweep cache entries), and a report "
                             "publishes none. Remove them (or rerun with the caches elsewhere), then publish")
    if refused:
        raise PublishRefused(f"{src} holds {len(refused)} symbolic link(s) or other entries that are not regular "
                             f"files: {shown(refused)}. Publishing copies regular files only and follows no link, and "
                             "a run writes none: remove them (or rerun), then publish")
    if linked:
        raise PublishRefused(f"{src} holds {len(linked)} hard link(s) (a file with another name elsewhere, whose "
                             f"content is not the run's own): {shown(linked)}. A run writes none: replace them by "
                             "copies or rerun, then publish")
    if large:
        raise PublishRefused(f"{src} holds {len(large)} file(s) over the bound: {shown(large)}; a published file "
                             f"is at most {_mib(MAX_FILE_BYTES)} (MAX_FILE_BYTES of pipeline/publish.py). A run writes "
                             "none so large: rerun, or leave them out of the folder")
    if len(files) > MAX_REPORT_FILES:
        raise PublishRefused(f"{src} holds more than {MAX_REPORT_FILES} files (at least {len(files)}, counting "
                             "stopped there); a published report is at most "
                             f"{MAX_REPORT_FILES} files (MAX_REPORT_FILES of pipeline/publish.py). Publish a smaller "
                             "study, or leave files out of the folder")
    total = sum(size for _, size in files)
    if total > MAX_REPORT_BYTES:
        raise PublishRefused(f"{src} holds {_mib(total)} in total in {len(files)} files; a published report is at "
                             f"most {MAX_REPORT_BYTES} bytes ({MAX_REPORT_BYTES / 2**20:.1f} MiB, MAX_REPORT_BYTES of "
                             "pipeline/publish.py). Publish a smaller study, or leave files out of the folder")
    return folders, files


def _copy_file(src: Path, rel: str, dst: Path) -> None:
    """Copy ``src/rel`` (opened by :func:`_open_regular`, checked again) to the new file ``dst``."""
    fd = _open_regular(src, rel)
    if fd is None:
        raise PublishRefused(f"{src}/{rel} disappeared while it was published; publish again")
    with open(fd, "rb") as fh, open(dst, "xb") as out:
        info = os.fstat(fh.fileno())
        left = MAX_FILE_BYTES + 1
        while left > 0 and (chunk := fh.read(min(left, 2**20))):
            out.write(chunk)
            left -= len(chunk)
        if left <= 0:
            raise PublishRefused(f"{src}/{rel} grew beyond {_mib(MAX_FILE_BYTES)} while it was published")
    os.chmod(dst, stat.S_IMODE(info.st_mode))
    os.utime(dst, ns=(info.st_atime_ns, info.st_mtime_ns))


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) != 0:
        err = ctypes.get_errno()
        if err in (38, 22, 95):  # ENOSYS, EINVAL (file system without it), EOPNOTSUPP
            return False
        raise OSError(err, os.strerror(err), str(a))
    return True


def publish(folder: Path, *, allow_failures: bool = False, allow_overrides: bool = False,
            reports_root: Path | None = None) -> Path:
    """Publish ``folder`` to ``reports/<experiment>/``; returns the published folder. With
    ``allow_overrides`` a run that is not the experiment as committed (:func:`experiment_changes`)
    is published too, its ``index.md`` opening with :data:`OVERRIDES_NOTICE`."""
    folder = Path(folder).expanduser().resolve()
    status = check_run(folder, allow_failures)
    changes = experiment_changes(status, folder)
    if not changes:  # what the run says it changed; then what it ran
        changes = config_changes(status, folder)
    if not allow_overrides:
        _check_overrides(status, folder, changes)
    check_git(status.get("git_commit"))
    reports_root = Path(reports_root or PROJECT_ROOT / "reports")
    exp = status["experiment"]  # a known experiment's name (check_run): one folder name
    target = reports_root / exp
    if target.parent != reports_root or exp in ("", ".", ".."):  # the names' own check, kept beside the write
        raise PublishRefused(f"the experiment {exp!r} names no folder of {reports_root}")
    if target.is_symlink() or (target.exists() and not target.is_dir()) or reports_root.is_symlink():
        raise PublishRefused(f"{target} is {'a symbolic link' if target.is_symlink() or reports_root.is_symlink() else 'not a folder'}: "
                             "a published report replaces the folder reports/<experiment>/ of the checkout, never "
                             "what a link names. Restore it (git checkout -- reports), then publish")
    reports_root.mkdir(parents=True, exist_ok=True)
    with file_lock(reports_root / ".publish.lock"):
        staging = Path(tempfile.mkdtemp(prefix=f".{exp}.publish-", dir=reports_root))
        try:
            staging.rmdir()
            copy_regular_files(folder, staging)
            if changes:
                _mark_overrides(staging, status, changes)
            os.chmod(staging, 0o777 & ~_umask())
            if not target.exists():
                os.rename(staging, target)
            elif _exchange(staging, target):
                shutil.rmtree(staging)  # the old report, now at the staging name
            else:
                old = staging.with_name(staging.name + ".old")
                os.rename(target, old)
                os.rename(staging, target)
                shutil.rmtree(old)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    return target


def _umask() -> int:
    from pipeline.atomic import current_umask

    return current_umask()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tumbench-publish", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_folder", type=Path, help="a finished run (outputs/<experiment>/<run>/) or sweep "
                        "(multirun/<experiment>/<sweep>/) folder")
    parser.add_argument("--allow-failures", action="store_true",
                        help="publish even though some episodes failed, timed out or had a data error")
    parser.add_argument("--allow-overrides", action="store_true",
                        help="publish a run whose overrides change what the experiment computes (the segmenter "
                        "or its settings, the dataset or its episodes, matching, chance, metrics, a sweep's values: "
                        "anything but where output goes, progress, tracking and figures), which is refused without "
                        "it; the published index.md then opens by naming every such override")
    args = parser.parse_args(argv)
    try:
        target = publish(args.run_folder, allow_failures=args.allow_failures, allow_overrides=args.allow_overrides)
    except PublishRefused as exc:
        print(f"tumbench-publish: refused: {exc}", file=sys.stderr)
        return 2
    rel = target.relative_to(PROJECT_ROOT) if target.is_relative_to(PROJECT_ROOT) else target
    print(f"published {args.run_folder} -> {rel}/\nreview it, then: git add {rel} && git commit")
    return 0


def main_exit() -> None:
    """The console script."""
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    main_exit()
