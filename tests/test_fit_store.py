"""The store of single EM fits (pipeline/gmm/fit_store.py) and the faster E-step it sits beside."""

from __future__ import annotations

import multiprocessing as mp
import os

import numpy as np
import pytest

from pipeline.gmm import em, fit_store
from pipeline.gmm.em import CovarianceError, PackedData, fit_mixture
from pipeline.gmm.fit_store import FitStore, data_digest, em_settings, fit_key
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter

from fit_store_writer import hammer
from forged_npz import FORGERIES, bounded, forge
from test_pca_bic_gmm import piecewise_linear

SETTINGS = dict(init="time", reg_covar=[1 / 12, 1.0, 1.0], tol=1e-3, max_iter=100, n_init=1, random_state=0,
                time_column=0)


def timed_data(n=300, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([np.arange(n, dtype=float), np.cumsum(rng.normal(size=(n, 2)), axis=0)])


def assert_same_fit(a, b):
    for name in ("weights", "means", "covariances"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.log_likelihood, a.n_iter, a.converged) == (b.log_likelihood, b.n_iter, b.converged)


def test_a_miss_fits_and_stores_a_hit_returns_the_same_fit_bit_for_bit(tmp_path):
    X = timed_data()
    data, store = PackedData(X), FitStore(tmp_path)
    first, from_store = store.fit(data, 4, digest=data_digest(X), **SETTINGS)
    assert not from_store
    again, from_store = store.fit(data, 4, digest=data_digest(X), **SETTINGS)
    assert from_store and again.responsibilities is None
    assert_same_fit(first, again)
    assert_same_fit(again, fit_mixture(X, 4, **SETTINGS))
    assert store.counts().entries == 1


def test_scores_only_entries_are_small_and_a_fit_needing_parameters_is_completed(tmp_path):
    X = timed_data()
    data, store, digest = PackedData(X), FitStore(tmp_path), data_digest(X)
    scores, _ = store.fit(data, 8, digest=digest, parameters=False, **SETTINGS)
    key = store.key(data, 8, digest=digest, **SETTINGS)
    assert store.path(key).stat().st_size < 2000
    hit, from_store = store.fit(data, 8, digest=digest, parameters=False, **SETTINGS)
    assert from_store and hit.means is None and (hit.log_likelihood, hit.n_iter) == (scores.log_likelihood, scores.n_iter)
    whole, from_store = store.fit(data, 8, digest=digest, parameters=True, **SETTINGS)
    assert not from_store  # the parameters were not kept: fitted again, the same numbers
    assert_same_fit(whole, scores)
    assert_same_fit(store.get(key), scores)  # and now kept
    assert store.fit(data, 8, digest=digest, parameters=True, **SETTINGS)[1]


def test_the_key_covers_the_data_k_every_em_setting_and_the_code(monkeypatch):
    X = timed_data()
    base = fit_key(data_digest(X), 4, em_settings(3, **SETTINGS))
    changed = {
        "init": "kmeans", "reg_covar": [1 / 12, 1.0, 1.0 + 1e-12], "tol": 1e-4, "max_iter": 99, "n_init": 2,
        "time_column": 1,
    }
    for name, value in changed.items():
        assert fit_key(data_digest(X), 4, em_settings(3, **{**SETTINGS, name: value})) != base, name
    assert fit_key(data_digest(X), 5, em_settings(3, **SETTINGS)) != base
    other = X.copy()
    other[7, 2] += 1e-9
    assert fit_key(data_digest(other), 4, em_settings(3, **SETTINGS)) != base
    assert data_digest(X[:, :2]) != data_digest(X)  # another D'
    assert data_digest(X.astype(np.float32)) != data_digest(X)
    # The seed matters only where it is drawn from: k-means, not the equal time bins.
    assert fit_key(data_digest(X), 4, em_settings(3, **{**SETTINGS, "random_state": 1})) == base
    kmeans = {**SETTINGS, "init": "kmeans"}
    assert (fit_key(data_digest(X), 4, em_settings(3, **kmeans))
            != fit_key(data_digest(X), 4, em_settings(3, **{**kmeans, "random_state": 1})))
    # The EM code: another source of em.py is another key.
    monkeypatch.setattr(fit_store, "_CODE_VERSION", "edited")
    assert fit_key(data_digest(X), 4, em_settings(3, **SETTINGS)) != base


def test_the_code_version_hashes_the_em_module_only():
    from pipeline.gmm import bic

    assert fit_store.fit_code_version() == fit_store.fit_code_version()
    # The BIC, the K search and the segmenter are not the fit's code: editing them keeps the store.
    import inspect

    source = inspect.getsource(fit_store.fit_code_version)
    assert "em.__file__" in source and "bic" not in source
    assert bic.__file__ not in str(fit_store.fit_code_version.__doc__)


def test_concurrent_writers_of_one_key_in_real_processes_leave_a_whole_entry(tmp_path):
    X = timed_data()
    fit = fit_mixture(X, 6, **SETTINGS)
    key = fit_key(data_digest(X), 6, em_settings(3, **SETTINGS))
    ctx = mp.get_context("spawn")  # fresh interpreters: no state shared with this one
    out = ctx.Queue()
    procs = [ctx.Process(target=hammer, args=(str(tmp_path), key, fit, 40, out)) for _ in range(4)]
    for p in procs:
        p.start()
    results = [out.get(timeout=120) for _ in procs]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    assert results == [40] * 4  # every read, between and during the others' writes, was whole
    assert_same_fit(FitStore(tmp_path).get(key), fit)
    leftovers = [n for _, _, names in os.walk(tmp_path) for n in names if n.startswith(".") and n != fit_store.MARKER]
    assert leftovers == []


@pytest.mark.parametrize("damage", ["garbage", "truncated", "other_key", "empty"])
def test_a_damaged_entry_is_a_miss_and_is_rewritten(tmp_path, damage):
    X = timed_data()
    data, store, digest = PackedData(X), FitStore(tmp_path), data_digest(X)
    good, _ = store.fit(data, 3, digest=digest, **SETTINGS)
    key = fit_key(digest, 3, em_settings(3, **SETTINGS))
    path = store.path(key)
    if damage == "garbage":
        path.write_bytes(b"not an npz file")
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:200])
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a whole entry of another key under this name
        other = fit_key(digest, 4, em_settings(3, **SETTINGS))
        store.fit(data, 4, digest=digest, **SETTINGS)
        path.write_bytes(store.path(other).read_bytes())
    assert store.get(key) is None
    refit, from_store = store.fit(data, 3, digest=digest, **SETTINGS)
    assert not from_store
    assert_same_fit(refit, good)
    assert_same_fit(store.get(key), good)


def test_an_unfittable_k_is_stored_and_raised_again(tmp_path, monkeypatch):
    X = timed_data(40)
    data, store, digest = PackedData(X), FitStore(tmp_path), data_digest(X)

    def singular(*args, **kwargs):
        raise CovarianceError("component(s) [0] have a covariance that is not positive definite")

    monkeypatch.setattr(fit_store, "fit_mixture", singular)
    with pytest.raises(CovarianceError) as first:
        store.fit(data, 2, digest=digest, **SETTINGS)
    assert not getattr(first.value, "from_store", False)
    monkeypatch.setattr(fit_store, "fit_mixture", lambda *a, **k: pytest.fail("refitted a stored failure"))
    with pytest.raises(CovarianceError, match="not positive definite") as again:
        store.fit(data, 2, digest=digest, **SETTINGS)
    assert again.value.from_store


def test_trim_keeps_the_bound_and_evicts_the_least_recently_used(tmp_path):
    X = timed_data()
    data, digest = PackedData(X), data_digest(X)
    store = FitStore(tmp_path)
    for k in range(1, 9):
        store.fit(data, k, digest=digest, **SETTINGS)
        os.utime(store.path(fit_key(digest, k, em_settings(3, **SETTINGS))), (1e9 + k, 1e9 + k))
    sizes = {k: store.path(fit_key(digest, k, em_settings(3, **SETTINGS))).stat().st_size for k in range(1, 9)}
    assert store.get(fit_key(digest, 1, em_settings(3, **SETTINGS))) is not None  # a hit: K=1 is now the newest
    bound = sum(sizes[k] for k in (1, 6, 7, 8))
    small = FitStore(tmp_path, max_mb=bound / 2**20)
    assert small.trim() == 4
    assert small.counts().bytes <= bound
    kept = {k for k in sizes if small.path(fit_key(digest, k, em_settings(3, **SETTINGS))).exists()}
    assert kept == {1, 6, 7, 8}
    assert small.trim() == 0  # under the bound: nothing more goes
    # A temporary file of a writer killed long ago goes; a fresh one (a writer at work) stays.
    entry = small.path(fit_key(digest, 8, em_settings(3, **SETTINGS)))
    old, fresh = entry.parent / f".{entry.name}.old1234.tmp", entry.parent / f".{entry.name}.new5678.tmp"
    old.write_bytes(b"x")
    fresh.write_bytes(b"y")
    os.utime(old, (1e9, 1e9))
    small.trim()
    assert not old.exists() and fresh.exists()
    with pytest.raises(ValueError, match="fit_store_max_mb"):
        FitStore(tmp_path, max_mb=0)


def test_clear_and_the_command_line(tmp_path, capsys):
    X = timed_data()
    store = FitStore(tmp_path / "store")
    for k in (2, 3):
        store.fit(PackedData(X), k, digest=data_digest(X), **SETTINGS)
    assert fit_store.main([str(store.root)]) == 0
    assert "2 fits" in capsys.readouterr().out
    assert fit_store.main(["--clear", str(store.root)]) == 0
    assert "deleted 2 fits" in capsys.readouterr().out
    assert store.counts().entries == 0
    assert FitStore(tmp_path / "never-made").clear() == 0


def test_a_store_that_cannot_be_written_costs_no_fit(tmp_path):
    X = timed_data()
    blocker = tmp_path / "file"
    blocker.write_text("a file where the store's folder should be")
    store = FitStore(blocker)
    fit, from_store = store.fit(PackedData(X), 3, digest=data_digest(X), **SETTINGS)
    assert not from_store
    assert_same_fit(fit, fit_mixture(X, 3, **SETTINGS))


def test_the_sweep_selects_the_same_with_and_without_the_store_and_says_what_it_read(tmp_path, monkeypatch):
    X = piecewise_linear()
    params = dict(n_dims=[1, 2, 3], k_max=12)
    off = PcaBicGmmSegmenter(**params).fit(X)
    on = PcaBicGmmSegmenter(**params, fit_store=tmp_path).fit(X)
    assert on.sweep_.equals(off.sweep_)
    assert (on.n_dims_, on.n_components_) == (off.n_dims_, off.n_components_)
    np.testing.assert_array_equal(on.boundaries_, off.boundaries_)
    assert (on.n_fits_from_store_, on.n_fits_computed_) == (0, on.n_fits_)
    calls = []
    real = fit_store.fit_mixture
    monkeypatch.setattr(fit_store, "fit_mixture", lambda *a, **k: calls.append(1) or real(*a, **k))
    again = PcaBicGmmSegmenter(**params, fit_store=tmp_path).fit(X)
    assert calls == [] and again.n_fits_from_store_ == again.n_fits_ and again.n_fits_computed_ == 0
    assert again.sweep_.equals(off.sweep_)
    np.testing.assert_array_equal(again.means_, off.means_)
    np.testing.assert_array_equal(again.covariances_, off.covariances_)
    # The exhaustive search refits only the K the coarse-to-fine one did not try.
    full = PcaBicGmmSegmenter(**params, k_search="exhaustive", fit_store=tmp_path).fit(X)
    assert full.n_fits_from_store_ == off.n_fits_ and len(calls) == full.n_fits_ - off.n_fits_
    # Only the BIC-optimal fit of each D' keeps its parameters; the others hold their scores.
    kept = [p for p in tmp_path.rglob("*.npz") if "means" in np.load(p).files]
    assert len(kept) == 3
    # A narrower K range whose optimum the store holds as scores only refits just that fit.
    narrow_off = PcaBicGmmSegmenter(n_dims=[1, 2, 3], k_max=5).fit(X)
    calls.clear()
    narrow = PcaBicGmmSegmenter(n_dims=[1, 2, 3], k_max=5, fit_store=tmp_path).fit(X)
    assert narrow.sweep_.equals(narrow_off.sweep_) and narrow.n_dims_ == narrow_off.n_dims_
    np.testing.assert_array_equal(narrow.covariances_, narrow_off.covariances_)
    assert len(calls) == narrow.n_fits_computed_ <= 3
    # The per-D' sweep cache above it is counted apart.
    PcaBicGmmSegmenter(**params, sweep_cache=tmp_path / "sweeps").fit(X)
    cached = PcaBicGmmSegmenter(**params, sweep_cache=tmp_path / "sweeps", fit_store=tmp_path).fit(X)
    assert (cached.n_fits_from_sweep_cache_, cached.n_fits_from_store_, cached.n_fits_computed_) == (cached.n_fits_, 0, 0)


def test_the_segment_stage_summary_counts_the_stored_fits(tmp_path):
    from pipeline.stages.segment import _summary

    X = piecewise_linear()
    PcaBicGmmSegmenter(n_dims=[2], k_max=6, fit_store=tmp_path).fit(X)
    summary = _summary(PcaBicGmmSegmenter(n_dims=[2], k_max=6, fit_store=tmp_path).fit(X))
    assert summary["n_fits_from_store"] == summary["n_fits"] > 0 and summary["n_fits_computed"] == 0


# -- the faster E-step against the reference computation -----------------------------------------------
def _reference_e_step(data, weights, means, covariances):
    """The E-step as scikit-learn computes it: every exponential, squares summed per component."""
    upper, log_det = em.precision_cholesky(covariances)
    k, d = means.shape
    y = np.stack([(data.X - means[j]) @ upper[j] for j in range(k)], axis=1)
    dens = -0.5 * (d * np.log(2 * np.pi) + log_det + np.square(y).sum(axis=2))
    weighted = dens + np.log(weights)
    top = weighted.max(axis=1, keepdims=True)
    p = np.exp(weighted - top)
    total = p.sum(axis=1, keepdims=True)
    return (np.log(total) + top)[:, 0], p / total


@pytest.mark.parametrize("k", [1, 3, 17, 60])
def test_the_e_step_equals_the_reference(k):
    X = timed_data(600, seed=k)
    data = PackedData(X)
    weights, means, covs = em.initial_parameters(data, k, reg_covar=np.array([1 / 12, 1.0, 1.0]))
    log_norm, _, resp = em._e_step(data, weights, means, covs)
    ref_norm, ref_resp = _reference_e_step(data, weights, means, covs)
    np.testing.assert_allclose(log_norm, ref_norm, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(resp, ref_resp, rtol=1e-9, atol=1e-12)
    assert np.all((resp == 0) == (ref_resp == 0)) or k == 1


def test_skipping_underflowing_exponentials_changes_no_bit():
    shifted = np.linspace(-2000.0, 0.0, 100_001)
    out = np.zeros_like(shifted)
    np.exp(shifted, out=out, where=shifted >= em._EXP_ZERO_BELOW)
    np.testing.assert_array_equal(out, np.exp(shifted))


def test_em_fits_equal_scikit_learn_at_every_k_of_a_sweep():
    import warnings

    from sklearn.mixture import GaussianMixture

    X = timed_data(400, seed=3)
    data = PackedData(X)
    for k in range(1, 25, 3):
        ours = fit_mixture(data, k, init="time", reg_covar=1e-3, tol=1e-3, max_iter=100)
        weights, means, covs = em.initial_parameters(data, k, init="time", reg_covar=1e-3)
        precisions = np.linalg.inv(covs)
        gm = GaussianMixture(k, covariance_type="full", reg_covar=1e-3, tol=1e-3, max_iter=100,
                             weights_init=weights, means_init=means + data.offset,
                             precisions_init=0.5 * (precisions + np.swapaxes(precisions, 1, 2)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gm.fit(X)
        assert ours.n_iter == gm.n_iter_, k
        np.testing.assert_allclose(ours.log_likelihood, gm.score(X) * len(X), rtol=1e-9)
        np.testing.assert_allclose(ours.means, gm.means_, rtol=1e-7, atol=1e-7)


# -- the sweep's progress bar ---------------------------------------------------------------------------
def test_the_sweep_bar_shows_only_on_a_terminal_or_when_asked(monkeypatch, capsys):
    from pipeline import progress

    monkeypatch.delenv("TUMBENCH_PROGRESS", raising=False)
    progress.configure(True)
    with progress.sweep_progress(5, "BIC sweep: D'") as bar:  # pytest's stderr is no terminal
        bar.update(1)
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("TUMBENCH_PROGRESS", "1")
    with progress.sweep_progress(5, "BIC sweep: D'") as bar:
        for _ in range(5):
            bar.update(1)
    assert "BIC sweep: D'" in capsys.readouterr().err
    progress.configure(False)  # the run's progress=false wins over the variable
    assert not progress.enabled()
    progress.configure(True)
    monkeypatch.setenv("TUMBENCH_PROGRESS", "0")
    assert not progress.enabled()


def test_the_episode_bar_shows_only_on_a_terminal_and_leaves_labels_only_episodes_out_of_its_estimate(
        monkeypatch, capsys):
    """No bar frames in a pipe or a log file; an episode without motion (nothing fitted, no time
    taken) leaves the bar's total instead of counting as done, so the rate and the time left are
    those of the episodes that are fitted."""
    from pipeline import progress

    monkeypatch.delenv("TUMBENCH_PROGRESS", raising=False)
    progress.configure(True, nested=True)
    bar = progress.episode_bar(3, "fig13: episodes")  # pytest's stderr is no terminal
    bar.show("tum_kitchen/0-0")
    bar.done({"status": "success"})
    bar.close()
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("TUMBENCH_PROGRESS", "1")
    bar = progress.episode_bar(3, "fig13: episodes")
    bar.done({"status": "labels_only"})
    bar.done({"status": "success"})
    bar.close()
    last = capsys.readouterr().err.split("\r")[-1]
    assert "fig13: episodes" in last and " 1/2 " in last, last


# --- the store touches only its own files ---------------------------------------------------------------


def _project_folder(root):
    """A folder of a user's (what `--clear` or a store setting may be pointed at by mistake), with
    things that look like a store's: a dotfile, an .npz, a two-hex-digit folder, a .git folder."""
    files = {".env": "SECRET=1", "r.npz": "results", "src/main.py": "print(1)", "ab/.notes": "mine",
             "ab/r.npz": "mine too", ".git/objects/cd/0123": "blob",
             f"ab/{'ab' * 16}.npz": "an entry's name, not an entry's contents"}
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
        os.utime(root / rel, (1e9, 1e9))  # older than any stale-temporary age
    (root / "cd").mkdir()
    (root / "cd" / f"{'cd' * 16}.npz").symlink_to(root / "r.npz")  # a link with an entry's name
    return {rel: text for rel, text in files.items()}


def _unchanged(root, files):
    return all((root / rel).read_text() == text for rel, text in files.items()) and (root / "cd").iterdir()


def test_clear_refuses_a_folder_that_is_not_a_store_and_deletes_nothing(tmp_path):
    import subprocess
    import sys

    files = _project_folder(tmp_path)
    out = subprocess.run([sys.executable, "-m", "pipeline.gmm.fit_store", "--clear", str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert f"{tmp_path} is not a fit store" in out.stderr and "nothing deleted" in out.stderr
    assert _unchanged(tmp_path, files) and (tmp_path / "cd" / f"{'cd' * 16}.npz").is_symlink()


def test_trim_and_clear_of_a_store_delete_only_its_own_entries(tmp_path):
    files = _project_folder(tmp_path)
    X = timed_data()
    data, digest = PackedData(X), data_digest(X)
    store = FitStore(tmp_path, max_mb=1e-9)  # every entry is over the bound
    for k in (1, 2, 3):
        store.fit(data, k, digest=digest, **SETTINGS)
    entry = store.path(store.key(data, 1, digest=digest, **SETTINGS))
    stale = entry.parent / f".{entry.name}.abc123.tmp"
    stale.write_bytes(b"half")
    os.utime(stale, (1e9, 1e9))
    assert store.counts().entries == 4  # counted by name: the user's file with an entry's name too
    assert store.trim() == 3  # deleted only if it holds its key; .git, links, the user's files not looked at
    assert not stale.exists() and _unchanged(tmp_path, files)
    for k in (1, 2):
        store.fit(data, k, digest=digest, **SETTINGS)
    assert fit_store.main(["--clear", str(tmp_path)]) == 0
    assert store.counts().entries == 1 and _unchanged(tmp_path, files)
    assert (tmp_path / fit_store.MARKER).is_file()


# --- every value read from an entry is checked -------------------------------------------------------------


def _rewrite(path, **changes):
    with np.load(path) as z:
        arrays = {name: z[name] for name in z.files}
    arrays.update({name: np.asarray(v) for name, v in changes.items()})
    import io

    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    path.write_bytes(buffer.getvalue())


FORGED = {
    "log_likelihood 1e12": (dict(log_likelihood=1e12), "exceeds"),
    "log_likelihood NaN": (dict(log_likelihood=np.nan), "log_likelihood is nan"),
    "n_iter -5": (dict(n_iter=-5), "n_iter is -5"),
    "n_iter over max_iter": (dict(n_iter=101), "impossible with max_iter=100"),
    "unconverged early": (dict(converged=False), "impossible with max_iter=100"),
    "a log-likelihood beside its parameters": ("shift", "not that of its parameters"),
    "weights not summing to 1": ("weights", "summing to 1"),
    "a covariance not positive definite": ("covariance", "not positive definite"),
    "a covariance below reg_covar": ("shrink", "below reg_covar"),
    "parameters of another K": ("other K", "shape"),
    "a pickle": ("pickle", "not an .npz"),
    "raw members": ("raw", "is not an array"),
}


@pytest.mark.parametrize("forgery", list(FORGED))
def test_a_forged_entry_is_a_miss_with_a_warning_naming_it(tmp_path, caplog, forgery):
    X = timed_data()
    data, store, digest = PackedData(X), FitStore(tmp_path), data_digest(X)
    truth, _ = store.fit(data, 3, digest=digest, **SETTINGS)
    path = store.path(store.key(data, 3, digest=digest, **SETTINGS))
    change, reason = FORGED[forgery]
    with np.load(path) as z:
        weights, packed = z["weights"], z["covariances_packed"]
    if change == "shift":
        change = dict(log_likelihood=truth.log_likelihood + 1.0)
    elif change == "weights":
        change = dict(weights=weights * 1.5)
    elif change == "covariance":
        change = dict(covariances_packed=-packed)
    elif change == "shrink":
        change = dict(covariances_packed=packed * 1e-3)
    elif change == "other K":
        other = fit_mixture(X, 4, **SETTINGS)
        rows, cols = np.triu_indices(3)
        change = dict(weights=other.weights, means=other.means, covariances_packed=other.covariances[:, rows, cols])
    if change == "pickle":
        import pickle

        path.write_bytes(pickle.dumps({"key": "k"}))
    elif change == "raw":  # a zip of an entry's member names whose members are not .npy files
        import zipfile

        with zipfile.ZipFile(path, "w") as zf:
            for name in ("key", "log_likelihood", "n_iter", "converged"):
                zf.writestr(name, b"x")
    else:
        _rewrite(path, **change)
    again, from_store = store.fit(data, 3, digest=digest, **SETTINGS)
    assert not from_store, "a forged entry was used"
    assert_same_fit(again, truth)
    assert str(path) in caplog.text and reason in caplog.text
    assert store.fit(data, 3, digest=digest, **SETTINGS)[1]  # rewritten whole


def test_a_forged_score_cannot_change_the_selected_k(tmp_path, caplog):
    X = piecewise_linear()
    kw = dict(n_dims=[2], k_max=10, k_search="exhaustive", sweep_cache=None, fit_store=str(tmp_path))
    first = PcaBicGmmSegmenter(**kw).fit(X, 25.0)
    for path in tmp_path.rglob("*.npz"):
        _rewrite(path, log_likelihood=1e12)  # every K scores the same: K=1 would win
    again = PcaBicGmmSegmenter(**kw).fit(X, 25.0)
    assert again.n_components_ == first.n_components_ and again.n_fits_from_store_ == 0
    assert "exceeds" in caplog.text


# --- an entry is read only if it is a regular file whose members and sizes are those of an entry ---------

@pytest.mark.parametrize("how", FORGERIES)
def test_a_bomb_fifo_or_folder_in_place_of_an_entry_is_a_miss(tmp_path, caplog, how):
    X = timed_data()
    data, store, digest = PackedData(X), FitStore(tmp_path), data_digest(X)
    good, _ = store.fit(data, 3, digest=digest, **SETTINGS)
    path = store.path(store.key(data, 3, digest=digest, **SETTINGS))
    forge(path, how, bomb_name="weights")
    with bounded():
        refit, from_store = store.fit(data, 3, digest=digest, **SETTINGS)
    assert not from_store and str(path) in caplog.text and "is not used" in caplog.text
    assert_same_fit(refit, good)


def test_clear_says_what_it_left_and_why(tmp_path, capsys):
    X = timed_data()
    data, store, digest = PackedData(X), FitStore(tmp_path), data_digest(X)
    paths = []
    for k in (1, 2, 3, 4):
        store.fit(data, k, digest=digest, **SETTINGS)
        paths.append(store.path(store.key(data, k, digest=digest, **SETTINGS)))
    forge(paths[0], "a header of 10**12 floats", "weights")  # its stored key intact: the store's, deleted
    forge(paths[1], "a known member of 10**12 strings", "weights")  # no key to prove it: left
    forge(paths[2], "a FIFO", "weights")  # not a regular file: left
    with bounded():
        assert fit_store.main(["--clear", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "deleted 2 fits" in out and "left 2 " in out
    assert not paths[0].exists() and not paths[3].exists() and paths[1].exists() and paths[2].exists()


@pytest.mark.parametrize("linked", ["root", "shard"])
def test_a_store_folder_that_is_a_link_is_neither_read_nor_written_through(tmp_path, caplog, linked):
    """segmenter.fit_store given as a link to a user's folder (or a shard folder replaced by one):
    no marker, shard or entry is written there, nothing is read or deleted through it, and the
    warning names the link once per store; the fit is computed and kept, as with the stage cache."""
    X = timed_data()
    data, digest = PackedData(X), data_digest(X)
    victim = tmp_path / "users_folder"
    victim.mkdir()
    (victim / "notes.txt").write_text("mine\n")
    real = FitStore(tmp_path / "real")
    key = real.key(data, 3, digest=digest, **SETTINGS)
    if linked == "root":
        (tmp_path / "link").symlink_to(victim, target_is_directory=True)
        store, link = FitStore(tmp_path / "link"), tmp_path / "link"
    else:
        real._mark()
        (real.root / key[:2]).symlink_to(victim, target_is_directory=True)
        store, link = real, real.root / key[:2]
    with caplog.at_level("WARNING"):
        for k in (3, 3, 4):
            fit, from_store = store.fit(data, k, digest=digest, **SETTINGS)
            assert not from_store
        assert_same_fit(fit, fit_mixture(X, 4, **SETTINGS))
    assert sorted(p.name for p in victim.iterdir()) == ["notes.txt"]
    warned = [r.getMessage() for r in caplog.records if "symbolic link" in r.getMessage()]
    assert len(warned) == 1 and str(link) in warned[0], caplog.text
    if linked == "root":  # trimming and clearing do not go through the link either
        (victim / fit_store.MARKER).write_text(fit_store._MARKER_TEXT)
        (victim / key[:2]).mkdir()
        real.put(key, fit_mixture(X, 3, **SETTINGS))
        os.replace(real.path(key), victim / key[:2] / f"{key}.npz")
        assert store.trim() == 0 and store.counts().entries == 0
        with pytest.raises(fit_store.NotAStoreError, match="symbolic link"):
            store.clear()
        assert (victim / key[:2] / f"{key}.npz").is_file()
