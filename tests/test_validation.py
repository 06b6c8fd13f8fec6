"""Every bad setting is found by one validation pass before any work, and named by its key.

The table runs in this process on the composed config (what `tumbench` validates); the CLI tests
in test_runs.py check the wiring around it for a few rows: exit code 2, the message on stderr, no
fit and nothing written.
"""

from __future__ import annotations

import pytest

from conftest import compose_config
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
    with pytest.raises(ConfigError, match="segmenter.tol: PcaBicGmmSegmenter: tol must be a finite number > 0"):
        validate_config(_config(tmp_path, "segmenter.tol=abc"))


@pytest.mark.parametrize("override", ["segmenter.k_max=null", "segmenter.n_dims=all", "segmenter.n_dims=[2,3]",
                                      "segmenter.n_components=reference", "segmenter.reg_covar=0",
                                      "segmenter.time_reg_covar=null", "segmenter.n_jobs=-1",
                                      "segmenter=hmm segmenter.pca_components=null"])
def test_valid_segmenter_values_pass(override, tmp_path):
    validate_config(_config(tmp_path, *override.split()))
