"""``tumbench-publish <run folder>``: copy a finished run's report into the committed reports/.

Runs never write to ``reports/``; this command is the one way in. It publishes a run folder
(``outputs/<experiment>/<run>/``) or a sweep folder (``multirun/<experiment>/<sweep>/``) to
``reports/<experiment>/``, replacing the folder there as a whole, and refuses when:

- the project's git tree has changes outside ``reports/`` (modified or untracked files), or the
  run was made from another commit than HEAD, or from a dirty tree: the published provenance must
  be the clean commit the report is committed on top of;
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
import shutil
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


def check_run(folder: Path, allow_failures: bool = False) -> dict:
    """The run's status record, after every check of the module docstring (git aside)."""
    status = read_status(folder)
    if status is None:
        raise PublishRefused(f"{folder} has no readable {RUN_STATUS}: it is not a tumbench run or sweep folder "
                             "(runs write to outputs/<experiment>/<run>/, sweeps to multirun/<experiment>/<sweep>/)")
    _check_finished(status, folder)
    exp = status.get("experiment", "")
    if status.get("kind") == "sweep":
        if not status.get("sweep_experiment"):
            raise PublishRefused(f"{folder} is an ad-hoc sweep of {exp!r}, whose report is a single run; publish a "
                                 "single run of it, or define a sweep experiment")
        jobs = sorted(p.parent for p in folder.glob(f"runs/*/{RUN_STATUS}"))
        if not jobs:
            raise PublishRefused(f"{folder} holds no job folders (runs/*/{RUN_STATUS})")
        for job in jobs:
            job_status = read_status(job) or {}
            _check_finished(job_status, job)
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


def _ignore(_dir: str, names: list[str]) -> set[str]:
    return {n for n in names if n.startswith(".") or n.endswith(".log") or n in NOT_PUBLISHED}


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
    exp = str(status["experiment"])
    target = reports_root / exp
    reports_root.mkdir(parents=True, exist_ok=True)
    with file_lock(reports_root / ".publish.lock"):
        staging = Path(tempfile.mkdtemp(prefix=f".{exp}.publish-", dir=reports_root))
        try:
            shutil.rmtree(staging)
            shutil.copytree(folder, staging, ignore=_ignore)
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
