"""Memory per episode is estimated before work: the BIC sweep's peak (from N, D', K max and the
EM's arrays) is checked against the memory it may use before any fit, and refused with what
would fit; the estimate is checked against the memory a fit really holds."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from pipeline.gmm.em import fit_mixture, fit_peak_bytes
from pipeline.segmenters import pca_bic_gmm
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter, SweepMemoryError, sweep_peak_bytes


def _motion(n_frames=1200, n_vars=6, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 6, n_frames)[:, None]
    return np.sin(t * np.arange(1, n_vars + 1)) + 0.01 * rng.standard_normal((n_frames, n_vars))


@pytest.mark.parametrize("n, d, k", [(3000, 5, 40), (2000, 9, 100)])
def test_the_estimate_of_a_fit_bounds_what_it_holds_and_is_not_far_above(n, d, k):
    X = np.column_stack([np.arange(n, dtype=float), _motion(n, d - 1)])
    fit_mixture(X[:50], 2, max_iter=1)  # imports (scikit-learn's) are not the fit's memory
    peaks = {}
    for time_local in (False, True):
        tracemalloc.start()
        try:
            base = tracemalloc.get_traced_memory()[0]
            fit_mixture(X, k, max_iter=3, reg_covar=1e-3, time_local=time_local)
            peaks[time_local] = tracemalloc.get_traced_memory()[1] - base
        finally:
            tracemalloc.stop()
    estimate = fit_peak_bytes(n, d, k)
    # The estimate is the dense path's peak (its N x K x d products), close to it; the time-local
    # path, the default, holds less and is bounded by it too.
    assert 0.6 * estimate <= peaks[False] <= estimate, (peaks, estimate)
    assert peaks[True] <= estimate, (peaks, estimate)


def test_a_sweep_that_cannot_fit_is_refused_before_any_fit_with_what_would_fit(monkeypatch):
    def no_fit(*args, **kwargs):
        raise AssertionError("a fit started before the memory was checked")

    monkeypatch.setattr(pca_bic_gmm, "_sweep_dims", no_fit)
    X = _motion()
    seg = PcaBicGmmSegmenter(n_dims=[3, 4], max_memory_mb=4, n_jobs=2)
    with pytest.raises(SweepMemoryError) as err:
        seg.fit(X, 25.0)
    message = str(err.value)
    # 1200 frames allow K = 240 at D'=3 and 200 at D'=4: both at once need about 20 MiB.
    need = sweep_peak_bytes(1200, [(3, 240), (4, 200)], workers=2)
    assert f"{need / 2**30:.1f} GiB" in message and "0.0 GiB segmenter.max_memory_mb allows" in message
    k_fit = int(message.split("segmenter.k_max=")[1].split()[0])
    assert sweep_peak_bytes(1200, [(3, k_fit), (4, k_fit)], 2) <= 4 * 2**20 < sweep_peak_bytes(
        1200, [(3, k_fit + 1), (4, k_fit + 1)], 2)
    assert "fewer D at once (segmenter.n_jobs=1)" in message and "dataset.stride" in message
    # The advice holds: with that k_max the sweep's inputs are made without a refusal.
    PcaBicGmmSegmenter(n_dims=[3, 4], max_memory_mb=4, n_jobs=2, k_max=k_fit).sweep_inputs(X)


def test_without_a_ceiling_the_memory_available_is_the_bound(monkeypatch):
    monkeypatch.setattr(pca_bic_gmm, "available_memory", lambda: 2.0 * 2**20)
    with pytest.raises(SweepMemoryError, match="this machine has available"):
        PcaBicGmmSegmenter(n_dims=[4]).sweep_inputs(_motion())
    monkeypatch.undo()
    assert 0 < pca_bic_gmm.available_memory() < float("inf")


@pytest.mark.slow
def test_an_episode_whose_sweep_cannot_fit_fails_before_any_fit_saying_what_would(tmp_path, data_mirror):
    """Through the CLI: the episode's record says the memory the sweep would need and the k_max
    that fits; nothing was fitted, and the run exits non-zero (its only episode failed)."""
    import json

    from harness_utils import only_run_folder, run_tumbench

    out = run_tumbench(tmp_path, ["dataset=mocap6", 'dataset.episodes=["13_29"]', "segmenter=pca_bic_gmm",
                                  "segmenter.n_dims=4", "segmenter.sweep_cache=null", "segmenter.fit_store=null",
                                  "segmenter.max_memory_mb=1"], mirror=data_mirror, check=False)
    assert out.returncode != 0, out.stderr[-2000:]
    folder = only_run_folder(tmp_path)
    (record,) = [json.loads(line) for line in (folder / "records.jsonl").read_text().splitlines()]
    assert record["status"] == "failed", record
    assert "SweepMemoryError" in record["error"] and "GiB at its peak" in record["error"], record["error"]
    assert "segmenter.k_max=" in record["error"] and "segmenter.max_memory_mb allows" in record["error"]
    assert "Traceback" not in out.stderr
