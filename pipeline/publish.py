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
  follows no link, neither to a file nor to a folder; a run writes none);
- the ``experiment`` its ``run.json`` names is not one of the project's experiments (the names
  of ``conf/experiment/*.yaml``): the report goes to ``reports/<experiment>/`` of a known
  experiment, never to a path a record names (``/x``, ``..``, ``a/b``, ``""``);
- the run did not finish (``run.json`` says ``running``: killed or still going), failed (a
  non-zero exit code) or stopped before the report stage, or, without ``--allow-failures``, an episode failed, timed out or had a
  data error;
- what ran is not the experiment: a dataset the experiment is not defined on (``fig13`` run with
  ``dataset=mocap6``), one setting of a sweep experiment, an ad-hoc sweep of a single-run
  experiment, or one job of a sweep.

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
from pipeline.run_folder import BAD_STATUSES, RUN_STATUS, read_status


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
    own = status.get("experiment_datasets") or []
    if own and status.get("dataset") not in own:
        raise PublishRefused(f"{where} ran {status.get('experiment')!r} on {status.get('dataset')!r}, but that "
                             f"experiment is defined on {', '.join(own)}; its report is not the experiment's "
                             "(define an experiment for this dataset to publish it)")


def _check_failures(status: dict, where: Path, allow: bool) -> None:
    bad = {k: v for k, v in (status.get("episodes") or {}).items() if k in BAD_STATUSES and v}
    if bad and not allow:
        raise PublishRefused(f"{where} has {', '.join(f'{v} {k}' for k, v in bad.items())} episode(s); "
                             "fix them, or pass --allow-failures to publish a report that shows them")


#: The fields of run.json that every finished run (or sweep) has written.
RUN_FIELDS = ("dataset", "episodes", "exit_code", "experiment", "finished_utc", "git_commit", "stage", "status")
SWEEP_FIELDS = ("episodes", "exit_code", "experiment", "finished_utc", "git_commit", "jobs", "kind", "status")


def known_experiments(conf_dir: Path | None = None) -> list[str]:
    """The project's experiment names: ``experiment.name`` of each ``conf/experiment/*.yaml``."""
    import yaml

    names = []
    for path in sorted(Path(conf_dir or PROJECT_ROOT / "conf" / "experiment").glob("*.yaml")):
        try:
            name = ((yaml.safe_load(path.read_text(encoding="utf-8")) or {}).get("experiment") or {}).get("name")
        except (OSError, ValueError, AttributeError):
            continue  # a broken experiment config names no folder
        if isinstance(name, str):
            names.append(name)
    return names


def _check_record(status: dict, where: Path) -> None:
    """``run.json`` is one a finished run wrote, and names a known experiment."""
    fields = SWEEP_FIELDS if status.get("kind") == "sweep" else RUN_FIELDS
    missing = [f for f in fields if f not in status]
    if missing:
        raise PublishRefused(f"{where}/{RUN_STATUS} lacks {', '.join(missing)}, which every finished "
                             f"{'sweep' if status.get('kind') == 'sweep' else 'run'} records: it was not written by a "
                             "run (or was cut short); publish the folder a run wrote, or rerun it")
    exp, known = status["experiment"], known_experiments()
    if not isinstance(exp, str) or exp not in known:
        raise PublishRefused(f"{where}/{RUN_STATUS} names the experiment {exp!r}, which is not one of the project's "
                             f"experiments ({', '.join(known)}: conf/experiment/*.yaml); a report is published only "
                             "to reports/<experiment>/ of one of them. Rerun the experiment, or commit its config in "
                             "conf/experiment/ first")


#: A Markdown link or image: ``[text](target)`` (a target without spaces).
_LINK = re.compile(r"\]\(([^()\s]+)\)")


def _check_report(folder: Path) -> None:
    """The report is whole: ``index.md`` and every file or folder it links to are in ``folder``."""
    index = folder / "index.md"
    if not index.is_file() or index.is_symlink():
        raise PublishRefused(f"{folder}: its report is incomplete: index.md is missing or not a regular file (the "
                             "report stage writes it last); rerun with stage=all")
    missing = []
    for target in dict.fromkeys(_LINK.findall(index.read_text(encoding="utf-8", errors="replace"))):
        target = target.split("#", 1)[0]
        if not target or "://" in target or target.startswith("mailto:"):
            continue
        path = folder / target
        inside = folder.resolve() in path.resolve().parents
        if not inside or not (path.is_dir() if target.endswith("/") else path.is_file()):
            missing.append(target)
    if missing:
        shown = ", ".join(missing[:10]) + (f" and {len(missing) - 10} more" if len(missing) > 10 else "")
        raise PublishRefused(f"{folder}: its report is incomplete: index.md links to {shown}, which "
                             f"{'is' if len(missing) == 1 else 'are'} not in the folder; rerun it")


def check_run(folder: Path, allow_failures: bool = False) -> dict:
    """The run's status record, after every check of the module docstring (git and the files'
    kinds aside: :func:`copy_regular_files` checks those as it copies)."""
    status = read_status(folder)
    if not isinstance(status, dict):
        raise PublishRefused(f"{folder} has no readable {RUN_STATUS}: it is not a tumbench run or sweep folder "
                             "(runs write to outputs/<experiment>/<run>/, sweeps to multirun/<experiment>/<sweep>/)")
    _check_finished(status, folder)
    _check_record(status, folder)
    _check_report(folder)
    exp = status["experiment"]
    if status.get("kind") == "sweep":
        if not status.get("sweep_experiment"):
            raise PublishRefused(f"{folder} is an ad-hoc sweep of {exp!r}, whose report is a single run; publish a "
                                 "single run of it, or define a sweep experiment")
        jobs = sorted(p.parent for p in folder.glob(f"runs/*/{RUN_STATUS}"))
        if not jobs:
            raise PublishRefused(f"{folder} holds no job folders (runs/*/{RUN_STATUS})")
        for job in jobs:
            job_status = read_status(job) or {}
            if not isinstance(job_status, dict) or job_status.get("experiment") != exp:
                raise PublishRefused(f"{job}/{RUN_STATUS} is not a job of this {exp!r} sweep (it names "
                                     f"{(job_status or {}).get('experiment')!r}); rerun the sweep")
            _check_finished(job_status, job)
            _check_record(job_status, job)
            _check_report(job)
            _check_dataset(job_status, job)
            _check_failures(job_status, job, allow_failures)
    else:
        if status.get("in_sweep"):
            raise PublishRefused(f"{folder} is one job of a sweep; publish the sweep's folder ({folder.parent.parent})")
        if status.get("sweep_experiment"):
            raise PublishRefused(f"{folder} is one setting ({status.get('variant')}) of the sweep experiment {exp!r}; "
                                 "publish a whole sweep of it")
        _check_dataset(status, folder)
        _check_failures(status, folder, allow_failures)
    return status


#: Files of a run folder that a published report leaves out (besides hidden files and logs).
NOT_PUBLISHED = frozenset({"index.html"})


def _published(name: str) -> bool:
    return not (name.startswith(".") or name.endswith(".log") or name in NOT_PUBLISHED)


def copy_regular_files(src: Path, dst: Path) -> list[str]:
    """Copy the regular files of ``src`` that a report publishes into the new folder ``dst``
    (hidden files and folders, logs and :data:`NOT_PUBLISHED` stay out), with their modes and
    times; returns their paths relative to ``src``.

    No symbolic link is followed, neither to a file nor to a folder: every folder is opened
    relative to its parent's descriptor and every file with ``O_NOFOLLOW``, so a link put in
    place meanwhile is not followed either.

    Raises
    ------
    PublishRefused
        Naming every symbolic link or other entry that is not a regular file or a folder (a run
        writes none); ``dst`` may then hold part of the copy, for the caller to remove.
    """
    copied: list[str] = []
    refused: list[str] = []
    dst.mkdir()
    for top, dirs, files, top_fd in os.fwalk(src, follow_symlinks=False):
        rel = Path(top).relative_to(src)
        for name in sorted([*dirs, *files]):
            if not _published(name):
                continue
            info = os.stat(name, dir_fd=top_fd, follow_symlinks=False)
            if stat.S_ISDIR(info.st_mode):
                (dst / rel / name).mkdir()
            elif stat.S_ISREG(info.st_mode):
                _copy_file(name, top_fd, dst / rel / name)
                copied.append(str(rel / name))
            else:
                refused.append(str(rel / name) + ("" if not stat.S_ISLNK(info.st_mode) else
                                                  f" -> {os.readlink(name, dir_fd=top_fd)}"))
        dirs[:] = [d for d in dirs if _published(d) and (dst / rel / d).is_dir() and not (dst / rel / d).is_symlink()]
    if refused:
        refused.sort()
        shown = ", ".join(refused[:10]) + (f" and {len(refused) - 10} more" if len(refused) > 10 else "")
        raise PublishRefused(f"{src} holds {len(refused)} symbolic link(s) or other entries that are not regular "
                             f"files: {shown}. Publishing copies regular files only and follows no link, and a run "
                             "writes none: remove them (or rerun), then publish")
    return copied


def _copy_file(name: str, dir_fd: int, dst: Path) -> None:
    fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW, dir_fd=dir_fd)
    with open(fd, "rb") as fh, open(dst, "xb") as out:
        info = os.fstat(fh.fileno())
        if not stat.S_ISREG(info.st_mode):  # replaced by a FIFO or device since it was listed
            raise PublishRefused(f"{dst.name} is no longer a regular file; publish again")
        shutil.copyfileobj(fh, out)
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


def publish(folder: Path, *, allow_failures: bool = False, reports_root: Path | None = None) -> Path:
    """Publish ``folder`` to ``reports/<experiment>/``; returns the published folder."""
    folder = Path(folder).expanduser().resolve()
    status = check_run(folder, allow_failures)
    check_git(status.get("git_commit"))
    reports_root = Path(reports_root or PROJECT_ROOT / "reports")
    exp = status["experiment"]  # a known experiment's name (check_run): one folder name
    target = reports_root / exp
    if target.parent != reports_root or exp in ("", ".", ".."):  # the names' own check, kept beside the write
        raise PublishRefused(f"the experiment {exp!r} names no folder of {reports_root}")
    reports_root.mkdir(parents=True, exist_ok=True)
    with file_lock(reports_root / ".publish.lock"):
        staging = Path(tempfile.mkdtemp(prefix=f".{exp}.publish-", dir=reports_root))
        try:
            staging.rmdir()
            copy_regular_files(folder, staging)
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
    args = parser.parse_args(argv)
    try:
        target = publish(args.run_folder, allow_failures=args.allow_failures)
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
