"""The segmenter interface as the harness uses it: every conf/segmenter/*.yaml against its class's
defaults, scikit-learn's clone, and the hooks of the base class (summary, notes, figures, the
parameters that never change a result)."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import yaml
from hydra.utils import get_class, instantiate
from omegaconf import OmegaConf
from sklearn.base import clone

from conftest import compose_config
from pipeline import PROJECT_ROOT
from pipeline.search_space import without_search
from pipeline.segmenters.base import Segmenter

SEGMENTER_CONFS = sorted(p.stem for p in (PROJECT_ROOT / "conf" / "segmenter").glob("*.yaml"))


def _composed(name):
    # cache_dir names the Hydra job's cwd, which exists only inside a job: give it a plain path.
    # The search space is the harness's (pipeline.search_space), not a parameter.
    return without_search(compose_config(f"segmenter={name}", "cache_dir=.cache/tumbench").segmenter)


@pytest.mark.parametrize("name", SEGMENTER_CONFS)
def test_yaml_lists_every_parameter_at_the_class_default(name):
    """A YAML that says one thing while the class does another misleads whoever reads either.
    Allowed departures: a value taken from the run (``${seed}``, ``${cache_dir}``), a parameter the
    class declares result-invariant (``n_jobs``: where the work runs), and the keys a variant file
    (``defaults: [pca_bic_gmm]``) sets on purpose."""
    cfg = _composed(name)
    cls = get_class(cfg._target_)
    defaults = {k: p.default for k, p in inspect.signature(cls.__init__).parameters.items()
                if k != "self" and p.kind != p.VAR_KEYWORD}
    params = set(cfg) - {"_target_"}
    assert params == set(defaults), f"conf/segmenter/{name}.yaml must list every parameter of {cls.__name__}"
    own = yaml.safe_load((PROJECT_ROOT / "conf" / "segmenter" / f"{name}.yaml").read_text()) or {}
    variant_keys = set(own) - {"defaults", "_target_"} if "defaults" in own else set()
    resolved = OmegaConf.to_container(cfg, resolve=True)
    for key, default in defaults.items():
        if OmegaConf.is_interpolation(cfg, key) or key in cls.result_invariant_params or key in variant_keys:
            continue
        value = resolved[key]
        default = list(default) if isinstance(default, tuple) else default
        assert value == default, f"conf/segmenter/{name}.yaml: {key}={value!r}, but {cls.__name__} defaults to {default!r}"


@pytest.mark.parametrize("name", SEGMENTER_CONFS)
def test_every_segmenter_clones_with_sklearn(name):
    seg = instantiate(_composed(name), _convert_="all")
    assert isinstance(seg, Segmenter)
    copy = clone(seg)
    assert copy is not seg and type(copy) is type(seg)
    assert copy.get_params() == seg.get_params()
    assert set(seg.get_params(deep=False)) == set(seg.get_params(deep=True))  # no nested estimators


class Steps(Segmenter):
    """A toy: a boundary every ``step`` frames; ``workers`` never changes the result."""

    name = "steps"
    result_invariant_params = ("workers",)

    def __init__(self, step=10, workers=1):
        self.step = step
        self.workers = workers

    def _fit(self, X, fps, *, reference=None):
        self.boundaries_ = np.arange(self.step, len(X), self.step)
        self.n_dims_ = X.shape[1]


def test_base_hooks_have_defaults():
    seg = Steps(step=10).fit(np.zeros((95, 3)), 25.0)
    assert seg.run_summary() == {"n_segments": 10, "n_dims": 3}
    assert seg.report_notes() == [] and seg.report_figures("unused") == []
    assert repr(seg) == "Steps(step=10, workers=1)"


def test_result_invariant_params_stay_out_of_the_cache_key():
    import pandas as pd

    from pipeline.episode import Episode
    from pipeline.stages.segment import segmentation_key

    ep = Episode("toy", "e1", 25.0, labels=pd.DataFrame({"s": ["a"] * 50}),
                 motion=pd.DataFrame(np.zeros((50, 2)), columns=["a", "b"]), provenance={"files": {}, "rows": {}})
    cfg = OmegaConf.create({"_target_": f"{__name__}.Steps", "step": 10, "workers": 1})
    key = segmentation_key(ep, cfg)
    assert segmentation_key(ep, OmegaConf.merge(cfg, {"workers": 4})) == key
    assert segmentation_key(ep, OmegaConf.merge(cfg, {"step": 11})) != key


def test_paper_segmenter_reports_the_k_cap_through_its_own_hooks():
    import pandas as pd

    from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter

    seg = PcaBicGmmSegmenter()
    seg.boundaries_, seg.n_dims_ = np.array([5, 9]), 4
    seg.sweep_summary_ = pd.DataFrame({"n_dims": [3, 4, 5], "at_k_max": [True, True, False]})
    summary = seg.run_summary()
    assert (summary["n_dims_at_k_cap"], summary["n_dims_tried"], summary["selected_at_k_cap"]) == (2, 3, True)
    assert "for 2 of the 3 D' tried; the selected D' is one of them" in seg.report_notes()[0]
    seg.sweep_summary_["at_k_max"] = False
    assert seg.report_notes() == []
