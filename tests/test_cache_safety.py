"""The stage cache and the per-D' sweep cache hold data, never code: what another user put in a
shared cache_dir (a pickle, a foreign or damaged file, a well-formed entry of the wrong schema) is
a miss with a warning, never a crash and never code that runs."""

from __future__ import annotations

import contextlib
import functools
import io
import json
import math
import os
import pickle
import zipfile
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from pipeline.cache import ENTRY_FORMAT, CacheEntryError, StageCache, decode, encode
from pipeline.gmm.em import MixtureFit, fit_mixture
from pipeline.safe_read import UnsafeFileError, load_npz, open_regular_file, read_regular_file
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter, _sweep_dims
from pipeline.stages.segment import cached_record, fitted_classes, record_from_cache, run_segment_stage

from forged_npz import FORGERIES, bounded, forge, npy_header
from harness_utils import make_toy_project, run_folder, run_tumbench
from test_segment_stage import CFG, _episode


class _Payload:
    """Unpickling this runs ``open(marker, "w")``: what a hostile entry in a shared cache does."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _npz(**arrays) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _entry(key: str, value_tree, fmt: str = ENTRY_FORMAT) -> bytes:
    return _npz(**{"tree.json": np.array(json.dumps({"format": fmt, "key": key, "value": value_tree}))})


def _hostile(kind: str, key: str, marker) -> bytes:
    if kind == "code-running pickle":
        return pickle.dumps(_Payload(marker))
    if kind == "foreign pickle":
        return pickle.dumps({"status": "success", "boundaries": [1, 2]})
    if kind == "garbage":
        return b"\x00not an archive"
    if kind == "object array":  # np.savez pickles it; reading it needs allow_pickle
        return _npz(**{"tree.json": np.array(json.dumps({})), "a0": np.array([_Payload(marker)], dtype=object)})
    if kind == "raw members":  # a zip whose members are not .npy files: np.load gives their bytes
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w") as zf:
            zf.writestr("tree.json", b"{}")
        return buffer.getvalue()
    if kind == "deep nesting":
        return _npz(**{"tree.json": np.array("[" * 100_000 + "]" * 100_000)})
    if kind == "another format":
        return _entry(key, None, fmt="tumbench-stage-cache/0")
    if kind == "another key":
        return _entry("0" * 20, None)
    if kind == "wrong schema":  # a well-formed entry, not a record
        return _entry(key, {"$": "dict", "v": {"cached": 1}})
    if kind == "unknown class":
        return _entry(key, {"$": "object", "class": "os._wrap_close", "state": {"$": "dict", "v": {}}})
    raise AssertionError(kind)


HOSTILE = ["code-running pickle", "foreign pickle", "garbage", "object array", "raw members", "deep nesting",
           "another format", "another key", "wrong schema", "unknown class"]


@pytest.mark.parametrize("kind", HOSTILE)
def test_a_hostile_or_foreign_segment_entry_is_a_miss_that_runs_no_code(tmp_path, caplog, kind):
    X = np.random.default_rng(1).normal(size=(60, 2))
    cache = StageCache(tmp_path / "shared", "segment")
    first = run_segment_stage(_episode(X), CFG, cache)
    marker = tmp_path / "ran"
    planted = _hostile(kind, first.key, marker)
    # The entry's own name and an old-style pickle beside it: neither runs or breaks anything.
    cache.path(first.key).write_bytes(planted)
    (cache.dir / f"{first.key}.pkl").write_bytes(planted)
    again = run_segment_stage(_episode(X), CFG, cache)
    assert not marker.exists(), "a cache entry ran code"
    assert again.status == "success" and not again.cached and list(again.boundaries) == [20, 40]
    assert str(cache.path(first.key)) in caplog.text and "is not used" in caplog.text
    assert run_segment_stage(_episode(X), CFG, cache).cached  # rewritten whole
    assert (cache.dir / f"{first.key}.pkl").read_bytes() == planted  # never read, never deleted


@pytest.mark.slow
@pytest.mark.parametrize("how", ["a code-running pickle", "a FIFO", "a header of 10**12 floats"])
def test_a_run_with_a_shared_cache_holding_a_hostile_entry_runs_no_code_and_does_not_hang(tmp_path, data_mirror, how):
    project = tmp_path / "p"
    make_toy_project(project)
    args = ["dataset=mocap6", 'dataset.episodes=["13_29"]', "segmenter=uniform"]
    run_tumbench(project, args, mirror=data_mirror)
    cache = project / ".cache" / "segment"
    entries = [p for p in cache.iterdir() if not p.name.startswith(".")]
    assert len(entries) == 1
    marker = tmp_path / "ran"
    if how == "a code-running pickle":
        for path in (entries[0], entries[0].with_suffix(".pkl")):  # the entry, and one of the pickle format
            path.write_bytes(pickle.dumps(_Payload(marker)))
    else:
        forge(entries[0], how, bomb_name="a0")
    out = run_tumbench(project, args, mirror=data_mirror, timeout=120)  # a FIFO read in the parent hung
    assert not marker.exists(), "a pickle in the shared cache ran its code"
    rec = json.loads((run_folder(out) / "records.jsonl").read_text().splitlines()[0])
    assert rec["status"] == "success" and not rec["cached"]
    assert str(entries[0]) in out.stdout + out.stderr


def test_the_vocabulary_round_trips_and_anything_else_is_refused():
    frame = pd.DataFrame({"K": np.arange(3), "bic": [1.0, math.inf, math.nan], "error": ["", "x", ""],
                          "ok": [True, False, True]})
    value = {"none": None, "t": (1, "a", 2.5), "l": [True, -math.inf], "arr": np.arange(6).reshape(2, 3),
             "names": np.array(["a", "b"], dtype=object), "n": np.int64(7), "frame": frame,
             "fit": MixtureFit(np.ones(1), np.zeros((1, 2)), np.eye(2)[None], -3.0, 2, True, None)}
    tree, arrays = encode(value, (MixtureFit,))
    json.dumps(tree, allow_nan=False)  # the tree is plain JSON
    back = decode(tree, arrays, (MixtureFit,))
    assert back["none"] is None and back["t"] == (1, "a", 2.5) and back["l"][0] is True and back["l"][1] == -math.inf
    np.testing.assert_array_equal(back["arr"], value["arr"])
    assert list(back["names"]) == ["a", "b"] and back["n"] == 7 and isinstance(back["n"], np.integer)
    pd.testing.assert_frame_equal(back["frame"], frame)
    assert isinstance(back["fit"], MixtureFit) and back["fit"].log_likelihood == -3.0
    with pytest.raises(CacheEntryError, match="MixtureFit"):
        decode(tree, arrays)  # a class the reader does not list
    for bad, where in [({"f": lambda: 0}, "the value['f']"), ({1: 2}, "keys other than strings"),
                       ({"o": np.array([object()])}, "an array of object")]:
        with pytest.raises(CacheEntryError, match=where.replace("[", r"\[").replace("]", r"\]")):
            encode(bad)


def test_a_cached_record_gives_back_the_fitted_segmenter(tmp_path):
    X = np.cumsum(np.random.default_rng(0).normal(size=(240, 5)), axis=0)
    seg = PcaBicGmmSegmenter(n_dims=[2], k_max=6).fit(X, 25.0)
    from pipeline.stages.segment import SegmentationRecord

    rec = SegmentationRecord("k", seg.name, {}, "success", boundaries=seg.boundaries_, n_frames=240,
                             segmenter=seg, summary=seg.run_summary())
    cache = StageCache(tmp_path, "segment")
    assert cache.put("k", cached_record(rec), classes=fitted_classes())
    hit = record_from_cache(cache.get("k", classes=fitted_classes()), PcaBicGmmSegmenter(n_dims=[2], k_max=6), False)
    again = hit.segmenter
    assert hit.cached and again.run_summary() == seg.run_summary() and again.report_notes() == seg.report_notes()
    pd.testing.assert_frame_equal(again.sweep_, seg.sweep_)
    np.testing.assert_array_equal(again.gmm_.covariances, seg.gmm_.covariances)
    np.testing.assert_array_equal(again.inverse_transform(seg.psi_[:4, 1:]), seg.inverse_transform(seg.psi_[:4, 1:]))


@functools.lru_cache(maxsize=1)
def _paper_fit():
    X = np.cumsum(np.random.default_rng(0).normal(size=(240, 5)), axis=0)
    return PcaBicGmmSegmenter(n_dims=[2], k_max=6).fit(X, 25.0)


def _cached_paper_fit() -> dict:
    """What the stage cache stores of a fit of the paper's segmenter on 240 frames (a fresh copy:
    the tests forge its members)."""
    import copy

    from pipeline.stages.segment import SegmentationRecord

    seg = copy.deepcopy(_paper_fit())
    rec = SegmentationRecord("k", seg.name, {}, "success", boundaries=seg.boundaries_, n_frames=240,
                             segmenter=seg, summary=seg.run_summary())
    return cached_record(rec)


@pytest.mark.parametrize("how", ["NaN weights", "NaN BIC", "inf psi", "absurd components", "inf scale"])
def test_a_segment_entry_with_non_finite_or_absurd_fitted_numbers_is_a_miss(tmp_path, caplog, how):
    """Every float the restored segmenter holds is finite and of a sane magnitude, or the entry
    is a miss with a warning (figures of NaN weights or inf data fail late, or lie)."""
    from pipeline.stages.segment import check_cached_record

    value = _cached_paper_fit()
    fitted = value["fitted"]
    # a failed K's row (BIC inf, no log-likelihood) is what a real sweep table holds: it passes
    failed = fitted["sweep_"].iloc[[0]].assign(K=99, bic=math.inf, log_likelihood=math.nan, error="singular")
    fitted["sweep_"] = pd.concat([fitted["sweep_"], failed], ignore_index=True)
    cache = StageCache(tmp_path, "segment")
    check = lambda v: check_cached_record(v, "k", 240)  # noqa: E731
    assert cache.put("k", value, classes=fitted_classes())
    assert cache.get("k", check=check, classes=fitted_classes()) is not None
    if how == "NaN weights":
        fitted["weights_"] = np.full_like(fitted["weights_"], np.nan)
    elif how == "NaN BIC":
        fitted["sweep_"] = fitted["sweep_"].assign(bic=np.where(fitted["sweep_"]["error"] == "", np.nan, math.inf))
    elif how == "inf psi":
        fitted["psi_"] = fitted["psi_"].copy()
        fitted["psi_"][3, 1] = np.inf
    elif how == "absurd components":
        fitted["pca_"].components_ = fitted["pca_"].components_ * 1e200
    elif how == "inf scale":
        fitted["scale_"] = np.full_like(fitted["scale_"], -np.inf)
    assert cache.put("k", value, classes=fitted_classes())
    caplog.clear()
    assert cache.get("k", check=check, classes=fitted_classes()) is None
    assert "stage cache entry" in caplog.text and "is not used" in caplog.text
    assert any(r.levelname == "WARNING" for r in caplog.records)


@pytest.mark.parametrize("how", ["responsibilities of twice the frames", "psi of twice the frames",
                                 "negated covariances", "zero covariances", "weights not a distribution",
                                 "gmm_ not the stored mixture", "a summary not the fit's"])
def test_a_segment_entry_whose_finite_fit_no_fit_could_make_is_a_miss(tmp_path, caplog, how):
    """Finite but impossible: arrays of the wrong shape, covariances not positive definite, a
    mixture that is not the one stored beside it. The paper's segmenter rebuilds the mixture from
    the stored weights, means and covariances and compares what it gives (check_fitted_state):
    before, each was a hit, and the figures failed late or drew impossible Gaussians."""
    from pipeline.gmm.gmr import TimeGMM
    from pipeline.stages.segment import check_cached_record, check_cached_summary

    value = _cached_paper_fit()
    fitted = value["fitted"]
    cache = StageCache(tmp_path, "segment")

    def check(v):
        check_cached_record(v, "k", 240)
        PcaBicGmmSegmenter().check_fitted_state(v["fitted"], 240)
        check_cached_summary(v, PcaBicGmmSegmenter(n_dims=[2], k_max=6))

    assert cache.put("k", value, classes=fitted_classes())
    assert cache.get("k", check=check, classes=fitted_classes()) is not None
    if how == "responsibilities of twice the frames":
        fitted["responsibilities_"] = np.vstack([fitted["responsibilities_"]] * 2)
    elif how == "psi of twice the frames":
        fitted["psi_"] = np.vstack([fitted["psi_"]] * 2)
    elif how == "negated covariances":
        fitted["covariances_"] = -fitted["covariances_"]
    elif how == "zero covariances":
        fitted["covariances_"] = np.zeros_like(fitted["covariances_"])
    elif how == "weights not a distribution":
        fitted["weights_"] = fitted["weights_"] * 3
    elif how == "gmm_ not the stored mixture":
        fitted["gmm_"] = TimeGMM(fitted["weights_"], fitted["means_"] + 1.0, fitted["covariances_"])
    elif how == "a summary not the fit's":  # copied into the records: index.md said K=3 of 8 Gaussians
        value["summary"] = {**value["summary"], "n_components": value["summary"]["n_components"] + 5}
    assert cache.put("k", value, classes=fitted_classes())
    caplog.clear()
    assert cache.get("k", check=check, classes=fitted_classes()) is None
    assert "stage cache entry" in caplog.text and "is not used" in caplog.text


def _sweep_args(tmp_path):
    X = np.cumsum(np.random.default_rng(2).normal(size=(150, 3)), axis=0)
    t = np.arange(150, dtype=float)
    settings = dict(init="time", reg_covar=[1 / 12, 0.5, 0.5], tol=1e-3, max_iter=100, n_init=1, random_state=0,
                    n_jobs=1, k_search="exhaustive", coarse_points=5)
    return (X - X.mean(0), t, 2, (1, 6), settings, str(tmp_path / "shared"), "code")


def _forge(result, how, marker):
    rows, best, n_tried, k_range = result
    if how == "code-running pickle":
        return None
    rows = [dict(r) for r in rows]
    if how == "a lower BIC":
        worst = max(rows, key=lambda r: r["bic"])
        worst["bic"] -= 1e6
    elif how == "a higher log-likelihood":
        for r in rows:
            r["log_likelihood"] = 1e12
    elif how == "n_iter -5":
        rows[0]["n_iter"] = -5
    elif how == "a kept fit's log-likelihood":
        best = replace(best, log_likelihood=best.log_likelihood + 1.0)
        for r in rows:
            if r["K"] == best.n_components:
                r["log_likelihood"] += 1.0
                r["bic"] -= 2.0
    elif how == "a row of another D'":
        rows[0]["n_dims"] = 3
    elif how == "a NaN BIC":
        rows[0]["bic"] = math.nan
    elif how == "a failed row with a log-likelihood":
        rows[0].update(bic=math.inf, error="singular", log_likelihood=math.inf)
    elif how == "no kept fit":
        best = None
    elif how == "NaN kept weights":
        best = replace(best, weights=np.full_like(best.weights, np.nan))
    return rows, best, n_tried, k_range


@pytest.mark.parametrize("how", ["code-running pickle", "a lower BIC", "a higher log-likelihood", "n_iter -5",
                                 "a kept fit's log-likelihood", "a row of another D'", "a NaN BIC",
                                 "a failed row with a log-likelihood", "no kept fit", "NaN kept weights"])
def test_a_forged_or_hostile_sweep_entry_is_a_miss(tmp_path, caplog, how):
    args = _sweep_args(tmp_path)
    (truth, _, from_cache) = _sweep_dims(*args)
    assert not from_cache and _sweep_dims(*args)[2]  # stored, then read
    cache = StageCache(args[5], "per_dims")
    [entry] = list(cache.dir.glob("*.npz"))
    key = entry.stem
    marker = tmp_path / "ran"
    if how == "code-running pickle":
        for path in (entry, entry.with_suffix(".pkl")):
            path.write_bytes(pickle.dumps(_Payload(marker)))
    else:
        assert cache.put(key, _forge(truth, how, marker), classes=(MixtureFit,))
    result, _, from_cache = _sweep_dims(*args)
    assert not marker.exists() and not from_cache
    assert str(entry) in caplog.text and "is not used" in caplog.text
    # named as what it is, at WARNING (finding 16: it said "stage cache entry")
    assert f"sweep cache entry {entry} is not used" in caplog.text
    assert [r.levelname for r in caplog.records if str(entry) in r.getMessage()] == ["WARNING"]
    assert result[0] == truth[0] and result[1].log_likelihood == truth[1].log_likelihood


def test_the_kept_fit_of_a_sweep_entry_is_checked_like_a_fit_store_entry(tmp_path):
    args = _sweep_args(tmp_path)
    truth = _sweep_dims(*args)[0]
    psi = np.column_stack([args[1], args[0][:, :2]])
    other = fit_mixture(psi, truth[1].n_components + 1, reg_covar=[1 / 12, 0.5, 0.5])  # another K's fit
    cache = StageCache(args[5], "per_dims")
    [entry] = list(cache.dir.glob("*.npz"))
    assert cache.put(entry.stem, (truth[0], replace(other, responsibilities=None), truth[2], truth[3]),
                     classes=(MixtureFit,))
    assert not _sweep_dims(*args)[2]


# --- an entry is read only if it is a regular file whose members and sizes are those of an entry ---------

@pytest.mark.parametrize("how", FORGERIES)
def test_a_bomb_fifo_or_folder_in_place_of_a_segment_entry_is_a_miss(tmp_path, caplog, how):
    X = np.random.default_rng(1).normal(size=(60, 2))
    cache = StageCache(tmp_path / "shared", "segment")
    first = run_segment_stage(_episode(X), CFG, cache)
    forge(cache.path(first.key), how, bomb_name="a0")
    with bounded():
        again = run_segment_stage(_episode(X), CFG, cache)
    assert again.status == "success" and not again.cached and list(again.boundaries) == [20, 40]
    assert str(cache.path(first.key)) in caplog.text and "is not used" in caplog.text


@pytest.mark.parametrize("how", FORGERIES)
def test_a_bomb_fifo_or_folder_in_place_of_a_sweep_entry_is_a_miss(tmp_path, caplog, how):
    args = _sweep_args(tmp_path)
    truth = _sweep_dims(*args)[0]
    [entry] = list(StageCache(args[5], "per_dims").dir.glob("*.npz"))
    forge(entry, how, bomb_name="a0")
    with bounded():
        result, _, from_cache = _sweep_dims(*args)
    assert not from_cache and result[0] == truth[0]
    assert str(entry) in caplog.text and "is not used" in caplog.text


def test_open_regular_file_refuses_what_is_not_a_regular_file_of_its_bound(tmp_path):
    """The helper every reader of a file another user may have placed calls (publishing's run.json too)."""
    (tmp_path / "f").write_bytes(b"12345")
    assert read_regular_file(tmp_path / "f", 5) == b"12345"
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "dir").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "f")
    with bounded():
        for name, why in (("fifo", "a FIFO"), ("dir", "a folder"), ("link", "symbolic link"), ("f", "more than")):
            with pytest.raises(UnsafeFileError, match=why):
                open_regular_file(tmp_path / name, 4)
    with pytest.raises(FileNotFoundError):
        open_regular_file(tmp_path / "absent", 4)


def _zip(path, members):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members:
            zf.writestr(name, data)
    return path


@pytest.mark.parametrize("members, why", [
    ([("a.npy", npy_header("|O", (1,)) + bytes(8))], "not of numbers"),
    ([("a.npy", npy_header("<f8", (100,)) + bytes(800))], "more than the 80"),
    ([("a.npy", npy_header("<f8", (5,)) + bytes(64))], "claims shape"),
    ([("a.npy", npy_header("<f8", (1,)) + bytes(8))] * 2, "appears twice"),
    ([("b.npy", npy_header("<f8", (1,)) + bytes(8))], "not one of an entry"),
    ([("a", b"raw")], "not an array"),
])
def test_the_npz_reader_refuses_by_the_directory_and_headers_alone(tmp_path, members, why):
    with pytest.warns(UserWarning) if len(members) == 2 else contextlib.nullcontext():  # zipfile: duplicate name
        path = _zip(tmp_path / "e.npz", members)
    with pytest.raises(UnsafeFileError, match=why):
        load_npz(path, {"a"}, max_bytes=2**20, member_bytes=lambda name: 80)
    np.savez(tmp_path / "ok.npz", a=np.asfortranarray(np.arange(6.0).reshape(2, 3)))
    np.testing.assert_array_equal(load_npz(tmp_path / "ok.npz", {"a"}, max_bytes=2**20)["a"],
                                  np.arange(6.0).reshape(2, 3))


def test_a_cache_folder_that_is_a_link_is_neither_read_nor_written_through(tmp_path, caplog):
    """A stage folder of the cache replaced by a link to a user's folder: nothing is written there,
    and the put and the get say why (the result is kept, only not cached)."""
    from pipeline.cache import StageCache

    victim = tmp_path / "users_folder"
    victim.mkdir()
    (tmp_path / "cache").mkdir()
    (tmp_path / "cache" / "segment").symlink_to(victim)
    cache = StageCache(tmp_path / "cache", "segment")
    with caplog.at_level("WARNING"):
        assert cache.put("k" * 20, {"a": 1}) is False
        assert cache.get("k" * 20) is None
    assert list(victim.iterdir()) == []
    assert "symbolic link" in caplog.text
