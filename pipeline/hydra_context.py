"""The running Hydra job, as tumbench needs it: one place that reads Hydra's runtime state.

Outside a Hydra job (a test calling :func:`pipeline.stages.runner.run_stages` with a composed
config, a script) every function returns its empty answer instead of raising, so the stages run
the same with or without Hydra's launcher around them.
"""

from __future__ import annotations

from pathlib import Path

#: Environment variable through which a sweep's jobs learn the sweep's id.
SWEEP_ENV = "TUMBENCH_SWEEP_ID"
#: The keys a sweep varies (comma-separated), so that each job's runs are named by its setting.
SWEEP_KEYS_ENV = "TUMBENCH_SWEEP_KEYS"


def _hydra():
    try:
        from hydra.core.hydra_config import HydraConfig

        return HydraConfig.get()
    except Exception:  # not inside a Hydra job
        return None


def task_overrides(hydra=None) -> list[str]:
    """The command line's overrides of this job (``matching.tolerance=3``), or of the Hydra
    config ``hydra`` (a config's ``hydra`` node), as written: an interpolation in one
    (``report.dir=/x/${hydra:job.num}``) is kept, as Hydra's sweeper reads them, not resolved
    (it names the job's values, not the overrides'); ``[]`` outside Hydra."""
    from omegaconf import OmegaConf

    hc = _hydra() if hydra is None else hydra
    return [] if hc is None else [str(o) for o in OmegaConf.to_container(hc.overrides.task, resolve=False)]


def hydra_overrides() -> list[str]:
    """The command line's overrides of Hydra's own config (``hydra.searchpath=[...]``,
    ``hydra/launcher=joblib``), which Hydra keeps apart from the job's; ``[]`` outside Hydra."""
    hc = _hydra()
    return [] if hc is None else list(hc.overrides.hydra)


def config_choices() -> dict[str, str]:
    """Config group -> chosen option (``{"segmenter": "pca_bic_gmm", ...}``); ``{}`` outside Hydra."""
    hc = _hydra()
    return {} if hc is None else {str(k): str(v) for k, v in hc.runtime.choices.items() if v is not None}


def output_dir() -> Path | None:
    """The job's output folder (Hydra's run or sweep-job directory); None outside Hydra."""
    hc = _hydra()
    return None if hc is None else Path(hc.runtime.output_dir)


def in_multirun() -> bool:
    """True in a job of a sweep (``tumbench -m`` or a sweep experiment)."""
    hc = _hydra()
    if hc is None:
        return False
    from hydra.types import RunMode

    return hc.mode == RunMode.MULTIRUN
