"""benchmarks/bench_sweep.py runs every row under one thread budget (BLAS on one thread in the row's
process and in each of its joblib workers), and counts the EM work its floor is measured against."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from pipeline import PROJECT_ROOT


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_sweep", PROJECT_ROOT / "benchmarks" / "bench_sweep.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _motion(n=36, seed=0):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=(n, 6)), axis=0)


@pytest.mark.slow(cost_s=14)  # three fresh processes, each starting two joblib workers: ~18 s of CPU
def test_every_row_runs_with_one_blas_thread_per_process(bench, n_jobs=2):
    """Each row's setup on a tiny input, in a fresh process as in the benchmark: the thread
    settings it reports, read inside the row's process and its workers, are one thread in every
    pool, in at most ``n_jobs`` workers, and the same for every row (the quoted (a) once ran with
    BLAS on every core in one process, against one thread per worker for (b) and (c))."""
    X = _motion()
    reports = {}
    for name, row in bench.ROWS.items():
        out = bench.run_row(row, X, [1, 2], n_jobs, **bench.ROW_PARAMS[name])  # K up to 12
        threads = out["threads"]
        processes = [threads["row"]] + threads["workers"]
        assert all(p["pools"] and set(p["pools"].values()) == {1} for p in processes), (name, processes)
        workers = {w["pid"] for w in threads["workers"]}
        assert 1 <= len(workers) <= n_jobs and threads["row"]["pid"] not in workers
        assert out["fits"] > 0 and out["work"] and out["n_jobs"] == n_jobs
        reports[name] = sorted({name for p in processes for name in p["pools"]}), bool(workers)
    assert len(set(map(str, reports.values()))) == 1, reports  # the same pools, limited alike, in every row


def test_the_em_work_is_counted_from_the_operations(bench):
    # one iteration of K=2 Gaussians over N=10 samples of d=3 variables, by hand:
    # E: per pair 2*9 (product) + 3 (shift) + 6 (squares) + 3 + 4; per Gaussian 7*27/3 + 2*9
    # M: per pair 1 + 6 + 12
    e_step = 10 * 2 * (18 + 3 + 6 + 3 + 4) + 2 * (63 + 18)
    m_step = 10 * 2 * (1 + 6 + 12)
    assert bench.em_flops(10, 3, 2, 1) == 2 * (e_step + m_step)  # the iteration, the start, the last E-step
    assert bench.em_flops(10, 3, 2, 0) == e_step + m_step
    rates = {2: 1e9}
    row = {"n_samples": 10, "work": [(3, 2, 1), (3, 2, 0)]}
    assert bench.floor_seconds(row, rates) == (3 * (e_step + m_step), pytest.approx(3 * (e_step + m_step) / 1e9))
