"""The segmenters of the TSSB reproduction: the zero baseline, ruptures' BinSeg and PELT with the
ClaSP authors' settings, ClaSP through claspy, and the one-dimensional signal rule they share."""

from __future__ import annotations

import os
import sys

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from evaluation.metrics.covering import segment_covering
from evaluation.segments import Segments
from pipeline.cache import StageCache
from pipeline.episode import Episode
from pipeline.segmenters._univariate import univariate_signal
from pipeline.segmenters.binseg import BinsegSegmenter, PeltArSegmenter
from pipeline.segmenters.clasp import ClaspSegmenter
from pipeline.segmenters.zero import ZeroSegmenter
from pipeline.stages.segment import run_segment_stage

#: claspy installs only below Python 3.13 (its own pin); the test extra carries it there.
needs_claspy = pytest.mark.skipif(sys.version_info >= (3, 13), reason="claspy 0.2.8 needs Python < 3.13")


def _toy_episode(x):
    return Episode("toy", "e1", 1.0, labels=pd.DataFrame({"s": ["a"] * len(x)}), motion=pd.DataFrame({"v": x}),
                   provenance={"files": {"f": "sha256:0"}, "rows": {}})


def ar_switch(n_left=300, n_right=300, seed=0):
    """An AR(1) series whose coefficient flips sign at n_left: a change the ar cost must see."""
    rng = np.random.default_rng(seed)
    x = np.zeros(n_left + n_right)
    for t in range(1, len(x)):
        x[t] = (0.9 if t < n_left else -0.9) * x[t - 1] + rng.normal()
    return x


def test_zero_has_no_change_point_and_the_covering_its_definition_gives():
    """TSSB's Adiac: change points 572, 1012, 1232 in 1408 values. One predicted segment covers
    each reference segment A with Jaccard |A|/n, so covering = sum |A|^2 / n^2 exactly."""
    n, cps = 1408, [572, 1012, 1232]
    seg = ZeroSegmenter().fit(np.random.default_rng(0).normal(size=(n, 1)), 1.0)
    assert seg.boundaries_.tolist() == [] and seg.run_summary() == {"n_segments": 1}
    lengths = np.diff([0, *cps, n])
    covering = segment_covering(Segments.from_boundaries(cps, n), seg.segments_)
    assert covering == pytest.approx((lengths ** 2).sum() / n ** 2, abs=1e-15)
    assert round(covering, 3) == 0.303  # the published sheets' BinSeg and PELT value for Adiac


@pytest.mark.parametrize("case", ["one column", "two columns", "all"])
def test_univariate_signal_rule(case):
    """One column: as it is (not standardised). Several: the first principal component of the
    standardised columns, so a column in large units does not decide the direction. "all": X."""
    rng = np.random.default_rng(1)
    a = rng.normal(size=500)
    seg = BinsegSegmenter()
    if case == "one column":
        X = (100 + 5 * a)[:, None]
        assert univariate_signal(seg, X, "first_pc") is X
        return
    # Two correlated columns and one in large units that carries only noise.
    X = np.c_[a + 0.1 * rng.normal(size=500), a + 0.1 * rng.normal(size=500), 1000 * rng.normal(size=500)]
    if case == "all":
        assert univariate_signal(seg, X, "all") is X
        return
    Z = univariate_signal(seg, X, "first_pc")
    assert Z.shape == (500, 1)
    assert abs(np.corrcoef(Z[:, 0], a)[0, 1]) > 0.99  # the shared direction, not the loud column
    S = (X - X.mean(0)) / X.std(0)
    top = np.linalg.svd(S, full_matrices=False)[2][0]
    np.testing.assert_allclose(np.abs(Z[:, 0]), np.abs(S @ top), atol=1e-9)


@pytest.mark.parametrize("cls", [BinsegSegmenter, PeltArSegmenter])
def test_ruptures_ar_rule_finds_an_obvious_change(cls):
    x = ar_switch()
    seg = cls(window_size=10).fit(x[:, None], 1.0)
    assert seg.min_size_ == 50 and seg.n_dims_ == 1
    assert len(seg.boundaries_) >= 1 and np.min(np.abs(seg.boundaries_ - 300)) <= 15
    # Without a window size the minimum segment is min_size frames (raised to the ar cost's 5).
    assert cls(min_size=2).fit(x[:, None], 1.0).min_size_ == 5


def test_gram_ar_cost_is_ruptures_ar_cost_and_pelt_takes_the_same_path():
    from ruptures.costs import CostAR, NotEnoughPoints

    from pipeline.segmenters.binseg import GramCostAR

    # A series with a constant stretch: a segment whose design is rank-deficient has no residual in
    # ruptures' lstsq (a cost of 0, e.g. 404:431), though the fit does not pass through every point.
    x = np.r_[ar_switch(200, 200, seed=4), np.full(30, 1.5), ar_switch(150, 150, seed=5)]
    lstsq, gram = CostAR().fit(x), GramCostAR().fit(x)
    pairs = [(0, len(x)), (0, 5), (395, 430), (400, 430), (404, 431), (405, 433), (100, 650), (3, 9)]
    pairs += [tuple(sorted(p)) for p in np.random.default_rng(0).integers(0, len(x) + 1, (200, 2)) if abs(p[0] - p[1]) >= 5]
    for start, end in pairs:
        assert gram.error(start, end) == pytest.approx(lstsq.error(start, end), rel=1e-8, abs=1e-8), (start, end)
    with pytest.raises(NotEnoughPoints):
        gram.error(10, 14)
    for cls, kw in ((PeltArSegmenter, {}), (BinsegSegmenter, {}), (BinsegSegmenter, {"n_segments": 3})):
        found = [cls(window_size=6, ar_solver=solver, **kw).fit(x[:, None], 1.0).boundaries_.tolist()
                 for solver in ("lstsq", "gram")]
        assert found[0] == found[1] and len(found[0]) >= 1, (cls.__name__, kw, found)
    # Another cost ignores ar_solver (a search space varying model keeps one ar_solver for all).
    l2 = [BinsegSegmenter(model="l2", window_size=6, ar_solver=solver, signal="all").fit(x[:, None], 1.0).boundaries_
          .tolist() for solver in ("lstsq", "gram")]
    assert l2[0] == l2[1]


def test_binseg_given_number_of_segments_and_the_oracle_mark():
    x = np.r_[ar_switch(seed=2), ar_switch(seed=3)]
    ref = Segments.from_boundaries([300, 600, 900], 1200)
    seg = BinsegSegmenter(n_segments="reference", window_size=10)
    assert seg.uses_reference and not BinsegSegmenter().uses_reference
    assert len(seg.fit(x[:, None], 1.0, reference=ref).boundaries_) == 3
    assert len(BinsegSegmenter(n_segments=2).fit(x[:, None], 1.0).boundaries_) == 1
    with pytest.raises(ValueError, match=r'n_segments="reference" needs the reference'):
        seg.fit(x[:, None], 1.0)


@pytest.mark.parametrize("make, message", [
    (lambda: BinsegSegmenter(model="ar", signal="all").fit(np.zeros((100, 2)), 1.0), r"model='ar' takes one signal"),
    (lambda: BinsegSegmenter(window_size="episode:window_size").check_params(), r"window_size must be null or an integer"),
    (lambda: BinsegSegmenter(window_size=10**20).check_params(), r"window_size must be null or an integer in \[1, "),
    (lambda: BinsegSegmenter(pen=0).check_params(), r"pen must be a finite number in \(0, "),
    (lambda: BinsegSegmenter(n_segments=0).check_params(), r"n_segments must be null"),
    (lambda: PeltArSegmenter(n_segments=3).check_params(), r"PELT's penalty decides"),
    (lambda: PeltArSegmenter(ar_solver="qr").check_params(), r"ar_solver must be one of \['gram', 'lstsq'\]"),
    (lambda: ClaspSegmenter(window_size="mwf").check_params(), r"window_size must be one of \['acf', 'fft', 'suss'\]"),
    (lambda: ClaspSegmenter(excl_radius=3, k_neighbours=3).check_params(), r"excl_radius \(3\) must exceed"),
    (lambda: ClaspSegmenter(validation="none").check_params(), r"validation must be one of"),
    (lambda: ClaspSegmenter(threshold=-1).check_params(), r'threshold must be "default"'),
    (lambda: ClaspSegmenter(signal="mean").check_params(), r"signal must be one of \['all', 'first_pc'\]"),
])
def test_bad_parameters_are_named(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_missing_claspy_names_the_extra_before_any_work(monkeypatch):
    """Without claspy, the check a run makes while validating its settings (exit 2) names the
    extra; a fit says the same."""
    from conftest import compose_config
    from pipeline.errors import ConfigError
    from pipeline.validation import _check_segmenter

    monkeypatch.setitem(sys.modules, "claspy", None)  # find_spec and import now find nothing
    monkeypatch.setitem(sys.modules, "claspy.segmentation", None)
    with pytest.raises(ValueError, match=r'needs claspy, which is not installed: pip install -e "\.\[clasp\]"'):
        ClaspSegmenter().fit(np.zeros((100, 1)), 1.0)
    cfg = OmegaConf.create({"segmenter": OmegaConf.to_container(compose_config("segmenter=clasp_known").segmenter)})
    with pytest.raises(ConfigError, match=r'segmenter: .*pip install -e "\.\[clasp\]"'):
        _check_segmenter(cfg)


def test_clasp_module_imports_neither_claspy_nor_numba(monkeypatch):
    """Runs of other segmenters pay nothing for ClaSP: claspy (and numba) load at the first fit.
    The module's code is run afresh, under another name, with both imports made to fail."""
    import importlib.util

    from pipeline.segmenters import clasp

    for name in ("claspy", "claspy.segmentation", "numba"):
        monkeypatch.setitem(sys.modules, name, None)
    spec = importlib.util.spec_from_file_location("_clasp_import_probe", clasp.__file__)
    spec.loader.exec_module(importlib.util.module_from_spec(spec))  # raises if it imports either


@pytest.fixture()
def numba_unoptimised(monkeypatch):
    """numba compiles at LLVM -O0 and writes nothing to its disk cache, for this test only.

    The first ClaSP fit in a process compiles claspy's parallel kernels, which numba's disk cache
    cannot serve (they take the distance and score functions as arguments; numba/numba#9237):
    about 76 s of CPU at numba's default -O3 here, about 20 s at -O0 (measured on this machine,
    with claspy's small kernels loaded from its cache either way). The level changes how fast the
    compiled code runs, not what it computes: without fastmath (claspy asks for none) LLVM keeps
    IEEE semantics at every level. Nothing is saved because numba's cache index does not record
    the level: an -O0 entry written to claspy's ``__pycache__`` would be loaded by later runs.
    """
    import numba.core.caching
    import numba.core.config

    monkeypatch.setattr(numba.core.config, "OPT", type(numba.core.config.OPT)(0))
    monkeypatch.setattr(numba.core.caching.Cache, "save_overload", lambda self, sig, data: None)


@needs_claspy
@pytest.mark.slow(cost_s=30)  # numba compiles claspy's kernels in every new process (they take functions as arguments)
def test_clasp_finds_an_obvious_change_deterministically_and_leaves_numpy_random_alone(tmp_path, numba_unoptimised):
    rng = np.random.default_rng(4)
    t = np.arange(1200)
    x = np.where(t < 700, np.sin(2 * np.pi * t / 20), np.sign(np.sin(2 * np.pi * t / 50))) + 0.1 * rng.normal(size=1200)
    np.random.seed(11)
    before = np.random.get_state()[1].copy()
    seg = ClaspSegmenter().fit(x[:, None], 1.0)
    assert np.array_equal(np.random.get_state()[1], before)  # claspy seeds the global generator; restored
    assert len(seg.boundaries_) == 1 and abs(int(seg.boundaries_[0]) - 700) <= 20
    assert seg.n_segments_source_ == "learned" and seg.window_size_ >= 3
    again = ClaspSegmenter(n_jobs=2).fit(x[:, None], 1.0)
    assert again.boundaries_.tolist() == seg.boundaries_.tolist()  # n_jobs never changes the result
    known = ClaspSegmenter(n_segments="reference", validation=None)
    ref = Segments.from_boundaries([400, 700], 1200)
    assert known.uses_reference and len(known.fit(x[:, None], 1.0, reference=ref).boundaries_) == 2
    assert "the reference's (an oracle count)" in known.report_notes()[0]
    # Through the segment stage: the fit runs in a child forked from this process, which has run
    # claspy's parallel kernels (numba's GNU OpenMP layer would kill that child).
    rec = run_segment_stage(_toy_episode(x), OmegaConf.create({"_target_": "pipeline.segmenters.clasp.ClaspSegmenter"}),
                            StageCache(tmp_path, "segment"))
    assert rec.status == "success", rec.error
    assert list(rec.boundaries) == seg.boundaries_.tolist()


#: The processes in which PreparedInParent.prepare ran (a forked child inherits the list).
_PREPARED_IN: list = []


class PreparedInParent(ZeroSegmenter):
    """A boundary at frame 10 exactly when prepare ran once, in the fitting process's parent."""

    def prepare(self):
        _PREPARED_IN.append(os.getpid())

    def _fit(self, X, fps, *, reference=None):
        self.boundaries_ = np.array([10] if _PREPARED_IN == [os.getppid()] else [], dtype=np.int64)


def test_the_segment_stage_prepares_in_its_own_process_before_the_forked_fit(tmp_path):
    """What prepare compiles (ClaSP: claspy's kernels) is inherited by the fit, not redone in it."""
    _PREPARED_IN.clear()
    rec = run_segment_stage(_toy_episode(np.zeros(50)), OmegaConf.create({"_target_": f"{__name__}.PreparedInParent"}),
                            StageCache(tmp_path, "segment"))
    assert rec.status == "success" and list(rec.boundaries) == [10] and _PREPARED_IN == [os.getpid()]
