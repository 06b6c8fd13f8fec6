"""Segment stage: run the configured segmenter on an episode, cached by its inputs.

Every fit runs in a child process that leads its own process group (on POSIX): whatever it starts
(joblib's loky workers included) is in that group, and the whole group is killed when the fit
ends, times out (``segment_timeout_s``), or the run is interrupted. A child whose parent dies
(``kill -9`` of tumbench) notices at once, through a pipe only the parent holds open, and kills
its group: no process of a run outlives it.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import logging
import math
import multiprocessing as mp
import os
import signal
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from pipeline import PROJECT_ROOT
from pipeline.cache import StageCache, library_versions, source_hash, stable_hash
from pipeline.episode import Episode, metadata_references, resolve_metadata
from pipeline.search_space import without_search

log = logging.getLogger(__name__)


@dataclass
class SegmentationRecord:
    """What the segment stage produced for one (episode, segmenter configuration).

    ``status`` is ``success``, ``failed`` (``error`` holds the message) or ``timeout``.
    ``segmenter`` is the fitted object (for figures and inspection); ``None`` unless success.
    """

    key: str
    segmenter_name: str
    params: dict
    status: str
    boundaries: np.ndarray | None = None
    n_frames: int = 0
    runtime_s: float = 0.0
    error: str | None = None
    traceback: str | None = None
    segmenter: Any = None
    cached: bool = False
    summary: dict = field(default_factory=dict)
    #: The segmenter read the reference segmentation (an oracle baseline, not a method).
    oracle: bool = False


#: The tumbench packages, every module of which a segmenter may execute: a module imported inside
#: a function, or by name through a config's ``_target_``, is as much the fit's code as one imported
#: at the top, and no import analysis sees them all. So the key hashes every source file of these
#: packages; this module (which builds the cached record and its summary) is among them.
CODE_PACKAGES = (PROJECT_ROOT / "pipeline", PROJECT_ROOT / "evaluation")
#: Distributions whose version can change what a fit computes (numerics, EM, change-point and HMM
#: code, the parallel backend); with the Python version they are part of the key.
FIT_DEPENDENCIES = ("numpy", "scipy", "scikit-learn", "pandas", "ruptures", "hmmlearn", "joblib",
                    "threadpoolctl", "hydra-core", "omegaconf")


def _package_sources(packages) -> list[Path]:
    return sorted(p for root in packages for p in Path(root).rglob("*.py") if "__pycache__" not in p.parts)


def segmenter_code_version(target: str) -> str:
    """Hash of the code that can decide a segmenter's output.

    Every source file of :data:`CODE_PACKAGES`, the segmenter's own module wherever it lives (a
    user's segmenter outside the project), and the versions of :data:`FIT_DEPENDENCIES`. Coarser
    than following imports (editing the report code also refits): a stale cached fit is worse
    than a refit. Not covered: other modules of a user's own package that the segmenter's module
    imports (only that one file is hashed); after editing one of those, remove the cache folder.
    """
    module = importlib.import_module(target.rpartition(".")[0])
    files = _package_sources(CODE_PACKAGES)
    if getattr(module, "__file__", None):
        files.append(Path(module.__file__))
    return stable_hash({"sources": source_hash(files, root=PROJECT_ROOT), "libraries": library_versions(FIT_DEPENDENCIES)})


def _result_invariant_params(target: str) -> tuple[str, ...]:
    from hydra.utils import get_class

    return tuple(getattr(get_class(target), "result_invariant_params", ()))


def segmentation_key(episode: Episode, segmenter_cfg: DictConfig, reference=None) -> str:
    """Hash of the data, the segmenter's resolved config, its code, and (oracles only) the reference."""
    cfg = OmegaConf.to_container(segmenter_cfg, resolve=True)
    # Parameters the segmenter declares result-invariant (n_jobs: where the work runs, not what it
    # computes) stay out: a fit made with 2 workers serves a sweep that asks for 1.
    for name in _result_invariant_params(cfg["_target_"]):
        cfg.pop(name, None)
    parts = {
        "data": episode.checksum,
        # The parsed motion itself and its rate: a parser fix or a new frame rate must refit.
        "motion": hashlib.sha256(np.ascontiguousarray(episode.X).tobytes()).hexdigest(),
        "fps": float(episode.fps),
        "episode": [episode.dataset, episode.name, episode.n_frames],
        "segmenter": cfg,
        "code": segmenter_code_version(cfg["_target_"]),
    }
    if reference is not None:
        parts["reference"] = [reference.starts.tolist(), reference.ends.tolist()]
    return stable_hash(parts)


def _summary(seg) -> dict:
    """The fitted segmenter's own scalars for its record (:meth:`Segmenter.run_summary`); an
    object without the hook (a duck-typed segmenter) gives its segment count."""
    hook = getattr(seg, "run_summary", None)
    return dict(hook()) if callable(hook) else {"n_segments": int(len(seg.boundaries_) + 1)}


def _fit(segmenter, X, fps, reference):
    return segmenter.fit(X, fps, reference=reference)


class FitError(Exception):
    """A segmenter failed in the child process; carries the child's message and traceback."""

    def __init__(self, message: str, tb: str):
        super().__init__(message)
        self.traceback = tb


def _kill_group_when_parent_dies(parent_alive_fd: int) -> None:
    """In the child: a thread that blocks reading a pipe whose only writer is the parent. The read
    returns (end of file) when the parent exits in any way, ``kill -9`` included; then the whole
    process group, this process and its workers, is killed. A thread, not a signal handler, so it
    acts even while the main thread is inside a long C computation."""

    def watch():
        with contextlib.suppress(OSError):
            while os.read(parent_alive_fd, 1):
                pass
        os.killpg(0, signal.SIGKILL)

    threading.Thread(target=watch, name="tumbench-parent-watch", daemon=True).start()


def _kill_group_on_sigterm(signal_fd: int) -> None:
    """In the child: SIGTERM kills the whole process group, not this process alone. ``pkill -f``
    signals every process with tumbench's command line, and this fork has it; by default this
    process would end and leave its workers running, since the parent, signalled at the same
    moment, is gone before it could kill the group. (Loky's workers start by ``exec``, which
    restores the default action, so they keep theirs.) The signal's number goes to the parent
    first, through ``signal_fd``: the child itself then dies by SIGKILL, and the parent reports
    the signal that was sent, not that one."""

    def kill_group(signum, frame):
        with contextlib.suppress(OSError):
            os.write(signal_fd, bytes([signum]))
        os.killpg(0, signal.SIGKILL)

    signal.signal(signal.SIGTERM, kill_group)


def _death(exitcode: int | None, signal_fd: int) -> str:
    """How the fitting child ended without a result: the signal by name (the one its SIGTERM
    handler recorded in ``signal_fd``, else the one that killed it), or its exit code."""
    with contextlib.suppress(OSError):  # BlockingIOError: nothing recorded
        recorded = os.read(signal_fd, 1)
        if recorded:
            exitcode = -recorded[0]
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        why = " (kill -9, or the system's out-of-memory killer)" if exitcode == -signal.SIGKILL else ""
        return f"the fitting process was killed by {name}{why} before it had a result"
    return f"the fitting process exited with code {exitcode} and no result"


def _fit_in_child(conn, parent_end, parent_alive, signalled, segmenter, X, fps, reference):
    # Close the parent's ends inherited through fork: with them open here the parent's death
    # would go unnoticed (a pipe with a reader left never reports a dead one, and vice versa).
    parent_end.close()
    os.close(parent_alive[1])
    os.close(signalled[0])
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)  # lead a group of our own (the parent does the same, whichever runs first)
    _kill_group_on_sigterm(signalled[1])
    _kill_group_when_parent_dies(parent_alive[0])
    try:
        conn.send(("ok", _fit(segmenter, X, fps, reference)))
    except BaseException as exc:  # report any failure to the parent
        conn.send(("error", (f"{type(exc).__name__}: {exc}", traceback.format_exc(limit=8))))
    finally:
        conn.close()


def _kill_group(pgid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, signal.SIGKILL)


def fit_with_timeout(segmenter, X, fps, reference, timeout_s: float | None):
    """Fit in a forked child leading its own process group; return the fitted segmenter.

    The group (the child and every worker it started) is killed once the result is in, after
    ``timeout_s`` seconds (None or 0: no limit; :class:`TimeoutError`), or when this process is
    interrupted; if this process dies, the child kills the group itself. Where ``fork`` does not
    exist (Windows) the fit runs in this process and ``timeout_s`` cannot be enforced.
    """
    if not hasattr(os, "fork"):  # pragma: no cover - Windows
        return _fit(segmenter, X, fps, reference)
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    parent_alive = os.pipe()
    signalled = os.pipe()  # the child writes there the signal that made it kill its group
    os.set_blocking(signalled[0], False)
    # Not a daemon: a daemonic process may not start workers, and the paper's sweep uses joblib.
    proc = ctx.Process(target=_fit_in_child,
                       args=(child, parent, parent_alive, signalled, segmenter, X, fps, reference), daemon=False)
    try:
        proc.start()
        with contextlib.suppress(OSError):
            os.setpgid(proc.pid, proc.pid)  # no race with a kill below: whichever of the two runs first
    finally:
        child.close()
        os.close(parent_alive[0])
        os.close(signalled[1])
    try:
        if not parent.poll(timeout_s or None):
            raise TimeoutError(f"segmenter did not finish within {timeout_s:g} s")
        try:
            status, payload = parent.recv()
        except EOFError:  # the child died without a word (killed, out of memory)
            proc.join()
            raise FitError(_death(proc.exitcode, signalled[0]), "") from None
    finally:
        # The result is in (or never will be): end the child and every worker it left behind.
        if proc.pid is not None:
            _kill_group(proc.pid)
            if proc.is_alive():  # the group could not be made (setpgid refused): the child at least
                proc.kill()
        proc.join()
        os.close(parent_alive[1])
        os.close(signalled[0])
        parent.close()
    if status == "error":
        raise FitError(*payload)
    return payload


def with_episode_metadata(segmenter_cfg: DictConfig, episode: Episode) -> DictConfig:
    """``segmenter_cfg`` with each ``episode:<key>`` value replaced by the episode's metadata
    (the config itself when it names none)."""
    params = OmegaConf.to_container(segmenter_cfg, resolve=True)
    refs = metadata_references(params)
    if not refs:
        return segmenter_cfg
    resolved = resolve_metadata(params, episode)
    return OmegaConf.merge(segmenter_cfg, {name: resolved[name] for name in refs})


def run_segment_stage(episode: Episode, segmenter_cfg: DictConfig, cache: StageCache, *,
                      reference=None, timeout_s: float | None = None) -> SegmentationRecord:
    """Fit (or fetch from the cache) the segmentation of one episode.

    Failures and timeouts are recorded in the returned record, not raised: one bad episode must
    not stop a benchmark. Failures are not cached (a rerun tries again); successes are.

    A parameter whose value is ``episode:<key>`` is given the episode's metadata value first
    (:func:`pipeline.episode.resolve_metadata`): the segmenter, its record and the cache key see
    the value used. A key the episode lacks raises :class:`~pipeline.episode.MetadataError`.
    The config's search space (:mod:`pipeline.search_space`) is not a parameter: it is left out.
    """
    segmenter_cfg = with_episode_metadata(without_search(segmenter_cfg), episode)
    params = {k: v for k, v in OmegaConf.to_container(segmenter_cfg, resolve=True).items()}
    segmenter = instantiate(segmenter_cfg, _convert_="all")
    oracle = bool(getattr(segmenter, "uses_reference", False))
    if not oracle:
        reference = None
    key = segmentation_key(episode, segmenter_cfg, reference)
    def check(value):
        check_cached_record(value, key, episode.n_frames)
        if value["fitted"] is not None:
            segmenter.check_fitted_state(value["fitted"], episode.n_frames)
            check_cached_summary(value, segmenter)

    hit = cache.get(key, check=check, classes=fitted_classes())
    if hit is not None:
        return record_from_cache(hit, segmenter, oracle)
    name = getattr(segmenter, "name", type(segmenter).__name__)
    t0 = time.perf_counter()
    try:
        segmenter.prepare()  # in this process, so that every forked fit inherits it (e.g. compiled code)
        fitted = fit_with_timeout(segmenter, episode.X, episode.fps, reference, timeout_s)
    except TimeoutError as exc:
        return SegmentationRecord(key, name, params, "timeout", n_frames=episode.n_frames,
                                  runtime_s=time.perf_counter() - t0, error=str(exc), oracle=oracle)
    except Exception as exc:
        message = str(exc) if isinstance(exc, FitError) else f"{type(exc).__name__}: {exc}"
        tb = exc.traceback if isinstance(exc, FitError) else traceback.format_exc(limit=8)
        log.error("segmenter %s failed on %s/%s: %s", name, episode.dataset, episode.name, message)
        return SegmentationRecord(key, name, params, "failed", n_frames=episode.n_frames,
                                  runtime_s=time.perf_counter() - t0, error=message, traceback=tb,
                                  oracle=oracle)
    rec = SegmentationRecord(key, name, params, "success", boundaries=np.asarray(fitted.boundaries_),
                             n_frames=episode.n_frames, runtime_s=time.perf_counter() - t0,
                             segmenter=fitted, summary=_summary(fitted), oracle=oracle)
    cache.put(key, cached_record(rec), classes=fitted_classes())  # a failed write is a warning; the fit is kept
    return rec


# -- the stage cache's entries --------------------------------------------------------------------
#: The fields of a cached record (a successful one: failures are not cached), beside ``fitted``.
CACHED_FIELDS = {"key": str, "segmenter_name": str, "params": dict, "status": str, "boundaries": np.ndarray,
                 "n_frames": int, "runtime_s": float, "summary": dict, "oracle": bool}


def fitted_classes() -> tuple[type, ...]:
    """The classes whose objects a fitted segmenter of the project holds and the stage cache
    stores by their attributes: scikit-learn's PCA and the selected GMM (:class:`~pipeline.gmm.gmr.TimeGMM`)."""
    from sklearn.decomposition import PCA

    from pipeline.gmm.gmr import TimeGMM

    return (PCA, TimeGMM)


def cached_record(rec: SegmentationRecord) -> dict:
    """What the stage cache stores of a successful record: its fields, and the fitted segmenter's
    learned attributes (those ending in ``_``) as data, or ``None`` when one of them is of a type
    the cache does not store (see :mod:`pipeline.cache`; a run that reads such a record has no
    fitted segmenter, so no figures or notes of the segmenter's own)."""
    from pipeline.cache import CacheEntryError, encode

    fitted = {k: v for k, v in vars(rec.segmenter).items() if k.endswith("_") and not k.startswith("_")}
    try:
        encode(fitted, fitted_classes())
    except CacheEntryError as exc:
        log.info("the stage cache keeps the numbers of %s but not the fitted segmenter (%s): a run that reads "
                 "them from the cache draws none of its own figures", rec.segmenter_name, exc)
        fitted = None
    value = {name: getattr(rec, name) for name in CACHED_FIELDS}
    value.update(boundaries=np.asarray(rec.boundaries, dtype=np.int64), n_frames=int(rec.n_frames),
                 runtime_s=float(rec.runtime_s))
    return {**value, "fitted": fitted}


def check_cached_record(value, key: str, n_frames: int) -> None:
    """Raise ``ValueError`` saying why ``value`` (a decoded stage cache entry) is not the cached
    record of ``key`` for an episode of ``n_frames`` frames."""
    if not isinstance(value, dict) or set(value) != {*CACHED_FIELDS, "fitted"}:
        raise ValueError(f"fields {sorted(value) if isinstance(value, dict) else type(value).__name__}, "
                         f"not those of a record")
    for name, kind in CACHED_FIELDS.items():
        if not isinstance(value[name], kind) or (kind is int and isinstance(value[name], bool)):
            raise ValueError(f"{name} is {type(value[name]).__name__}, not {kind.__name__}")
    if value["key"] != key or value["status"] != "success" or value["n_frames"] != n_frames:
        raise ValueError(f"a record of key {value['key']!r}, status {value['status']!r}, {value['n_frames']} frames")
    b = value["boundaries"]
    if b.ndim != 1 or b.dtype.kind != "i" or np.any(np.diff(b) <= 0) or (len(b) and (b[0] <= 0 or b[-1] >= n_frames)):
        raise ValueError(f"boundaries are not increasing frame numbers inside (0, {n_frames})")
    if not (math.isfinite(value["runtime_s"]) and value["runtime_s"] >= 0):
        raise ValueError(f"runtime_s is {value['runtime_s']}")
    if not all(isinstance(k, str) and (v is None or isinstance(v, (bool, int, float, str, np.generic)))
               for k, v in value["summary"].items()):
        raise ValueError("summary holds values other than scalars")
    fitted = value["fitted"]
    if fitted is not None:
        if not (isinstance(fitted, dict) and all(k.endswith("_") and not k.startswith("_") for k in fitted)):
            raise ValueError("fitted holds names that are not learned attributes")
        if not np.array_equal(np.asarray(fitted.get("boundaries_", b)), b):
            raise ValueError("the fitted segmenter's boundaries differ from the record's")
        _check_finite(fitted, "fitted")


#: The largest magnitude a stored float may have: its square still fits a float64 (1.8e308).
MAX_CACHED_MAGNITUDE = 1e150


def _check_finite(v, where: str, seen: set | None = None) -> None:
    """Raise ``ValueError`` naming the first float of ``v`` (a decoded fitted segmenter: arrays,
    tables, objects' attributes, scalars) that is NaN, infinite or beyond
    :data:`MAX_CACHED_MAGNITUDE`. A table's rows whose ``error`` column is set are a failed fit's
    (a sweep table's failed K: BIC inf, no log-likelihood) and are not checked."""
    import pandas as pd

    seen = set() if seen is None else seen
    if id(v) in seen:
        return
    if isinstance(v, (float, np.floating)) or (isinstance(v, np.ndarray) and v.dtype.kind in "fc"):
        a = np.asarray(v)
        bad = ~np.isfinite(a) | (np.abs(a) > MAX_CACHED_MAGNITUDE)
        if np.any(bad):
            raise ValueError(f"{where} holds {a[bad].flat[0]!r} (every stored number must be finite and at most "
                             f"{MAX_CACHED_MAGNITUDE:g} in magnitude)")
    elif isinstance(v, pd.DataFrame):
        rows = v
        if "error" in v.columns:
            rows = v[~v["error"].astype(bool).to_numpy()]
        for c in rows.columns:
            _check_finite(rows[c].to_numpy(), f"{where}[{c!r}]", seen)
    elif isinstance(v, (list, tuple)):
        seen.add(id(v))
        for i, x in enumerate(v):
            _check_finite(x, f"{where}[{i}]", seen)
    elif isinstance(v, dict):
        seen.add(id(v))
        for k, x in v.items():
            _check_finite(x, f"{where}.{k}", seen)
    elif not isinstance(v, (type(None), bool, int, str, np.ndarray, np.generic)) and hasattr(v, "__dict__"):
        seen.add(id(v))
        _check_finite(dict(vars(v)), where, seen)


def check_cached_summary(value: dict, segmenter) -> None:
    """The summary a cache entry stores (K, D', the fit counts: copied into the run's records) is
    the one its stored fit gives (:func:`_summary` of ``segmenter`` with the stored learned
    attributes, on a copy); raises ``ValueError`` otherwise."""
    import copy

    probe = copy.copy(segmenter)
    vars(probe).update(value["fitted"])
    try:
        theirs = _summary(probe)
    except Exception as exc:  # the stored fit cannot even summarise itself
        raise ValueError(f"the stored fit gives no summary ({type(exc).__name__}: {exc})") from None

    def same(a, b) -> bool:
        return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))

    stored = value["summary"]
    differ = sorted(k for k in set(stored) | set(theirs) if not same(stored.get(k), theirs.get(k)))
    if differ:
        raise ValueError(f"the stored summary is not that of the stored fit ({', '.join(differ)})")


def record_from_cache(value: dict, segmenter, oracle: bool) -> SegmentationRecord:
    """The record of a checked cache entry: ``segmenter`` (a new instance from the run's own
    config) gets the stored learned attributes, or is ``None`` when they were not stored."""
    fields = {name: value[name] for name in CACHED_FIELDS}
    if value["fitted"] is None:
        segmenter = None
    else:
        vars(segmenter).update(value["fitted"])
    return SegmentationRecord(**{**fields, "oracle": oracle}, segmenter=segmenter, cached=True)
