"""Helpers of the harness tests: a segmenter defined only in the test, and a CLI runner."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import preloaded

TOY_SEGMENTER = textwrap.dedent('''
    """A segmenter that exists only in a test: a boundary every `step` frames."""
    import os
    import time

    import numpy as np

    from pipeline.segmenters.base import Segmenter


    class EveryNFrames(Segmenter):
        name = "every_n_frames"

        def __init__(self, step=20, sleep_s=0.0, fail=False):
            self.step = step
            self.sleep_s = sleep_s
            self.fail = fail

        def _fit(self, X, fps, *, reference=None):
            log = os.environ.get("TOY_FIT_LOG")
            if log:  # one line per real fit, so tests can count refits
                with open(log, "a") as fh:
                    fh.write(f"{self.step}\\n")
            time.sleep(self.sleep_s)
            if self.fail:
                raise RuntimeError("told to fail")
            self.boundaries_ = np.arange(self.step, len(X), self.step)
''')

TOY_YAML = textwrap.dedent('''
    # A segmenter added by a user: one Python file plus this YAML.
    _target_: toyseg.EveryNFrames
    step: 20
    sleep_s: 0.0
    fail: false
''')


def make_toy_project(root: Path) -> Path:
    """A user's folder with a segmenter module and its Hydra config; returns its conf dir."""
    (root / "conf" / "segmenter").mkdir(parents=True, exist_ok=True)
    (root / "toyseg.py").write_text(TOY_SEGMENTER)
    (root / "conf" / "segmenter" / "toy.yaml").write_text(TOY_YAML)
    (root / "conf" / "segmenter" / "toy_fail.yaml").write_text(TOY_YAML.replace("fail: false", "fail: true"))
    return root / "conf"


def tumbench_cmd() -> list[str]:
    return [str(Path(sys.executable).parent / "tumbench")]


def command(base: list[str], args: list[str]) -> list[str]:
    """The CLI with flags (-m, ...) first: argparse takes no flag between overrides."""
    flags = [a for a in args if a.startswith("-")]
    return tumbench_cmd() + flags + base + [a for a in args if not a.startswith("-")]


def switches(args: list[str], *, mlflow: bool = False, figures: bool = False) -> list[str]:
    """``tracking=none`` and ``report.figures=false``, unless the test asks for MLflow or figures.

    MLflow (about 2-3 s per process to import and open its store) and matplotlib (1-2 s per run)
    are checked by the tests that pass ``mlflow=True`` / ``figures=True``; everywhere else they
    only cost time. An explicit ``tracking...`` or ``report.figures...`` argument always wins.
    """
    given = [a.lstrip("+~") for a in args]
    out = []
    if not mlflow and not any(a.startswith("tracking") for a in given):
        out.append("tracking=none")
    if not figures and not any(a.startswith("report.figures") for a in given):
        out.append("report.figures=false")
    return out


def quiet_base(cwd: Path, args: list[str], *, mlflow: bool = False, figures: bool = False) -> list[str]:
    """The overrides every CLI test starts from: the toy project's configs, no progress bars, a
    cache inside ``cwd``, and :func:`switches`."""
    return [f"hydra.searchpath=[file://{cwd / 'conf'}]", "dataset.progress=false", "progress=false",
            f"cache_dir={cwd / '.cache'}", *switches(args, mlflow=mlflow, figures=figures)]


def run_tumbench(cwd: Path, args: list[str], *, mirror: Path, extra_env: dict | None = None,
                 timeout: float = 600, check: bool = True, mlflow: bool = False,
                 figures: bool = False, fresh: bool = False) -> subprocess.CompletedProcess:
    """Run the CLI in ``cwd`` with the toy segmenter importable and the data mirror set
    (``mlflow``, ``figures``: see :func:`quiet_base`; ``fresh``: see :func:`preloaded.run`)."""
    env = dict(os.environ, PYTHONPATH=str(cwd), TUMBENCH_DATA_MIRROR=str(mirror), MPLBACKEND="Agg")
    env.update(extra_env or {})
    base = quiet_base(cwd, args, mlflow=mlflow, figures=figures)
    out = preloaded.run(command(base, args), cwd=cwd, env=env, timeout=timeout, fresh=fresh)
    if check and out.returncode != 0:
        raise AssertionError(f"tumbench failed ({out.returncode}):\nSTDOUT\n{out.stdout[-4000:]}\nSTDERR\n{out.stderr[-6000:]}")
    return out


def run_folder(out: subprocess.CompletedProcess) -> Path:
    """The run folder a plain run printed (``run folder: <path>``)."""
    for line in out.stdout.splitlines():
        if line.strip().startswith("run folder:"):
            return Path(line.split("run folder:", 1)[1].strip())
    raise AssertionError(f"no run folder in the output:\n{out.stdout[-3000:]}")


def sweep_folder(out: subprocess.CompletedProcess) -> Path:
    """The sweep folder (its aggregate) a sweep printed (``aggregated report <path>/index.md``)."""
    for line in out.stdout.splitlines():
        if "aggregated report" in line:
            return Path(line.split("aggregated report", 1)[1].strip()).parent
    raise AssertionError(f"no aggregated report in the output:\n{out.stdout[-3000:]}")


def only_run_folder(cwd: Path, experiment: str = "fig13") -> Path:
    """The run folder of the one plain run made in ``cwd`` (``outputs/<experiment>/<run>/``)."""
    runs = sorted(p for p in (Path(cwd) / "outputs" / experiment).glob("*") if p.is_dir())
    assert len(runs) == 1, f"expected one run folder under {cwd}/outputs/{experiment}, found {runs}"
    return runs[0]
