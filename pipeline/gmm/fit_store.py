"""A store of single EM fits, one per (EM input, K, EM settings, EM code), shared by every sweep.

A BIC sweep fits one mixture per (D', K). Runs that differ in anything above the fit (the D'
range, the K search, ``k_max``, the selection rule, the evaluation, the experiment) still share
most of their fits; this store keeps each one, so no identical fit is computed twice, in any
process, under any launcher. It sits below the segmentation cache and the per-D' sweep cache,
which only serve identical whole segmentations and identical whole D' sweeps.

Key. A hash of

- the EM input itself, ``[t, Psi']`` at this D' (its bytes, shape and dtype): it changes with
  the data, its representation (positions or angles, the skeleton), the standardisation, the
  PCA, D' and the time scale, and with nothing else;
- K and every setting :func:`~pipeline.gmm.em.fit_mixture` takes: ``init``, ``reg_covar`` (one
  number per variable), ``tol``, ``max_iter``, ``n_init``, ``time_column`` and, with
  ``init="kmeans"`` only, ``random_state`` (the time-based start draws no random number);
- the code of the fit: the source of :mod:`pipeline.gmm.em` and this module (what fills and
  reads an entry) and the versions of Python, numpy, scipy and scikit-learn (k-means). Editing
  the BIC, the K search, the segmenter, the reports or the plots leaves the store valid.

Entries. One ``.npz`` file per key (``<root>/<key[:2]>/<key>.npz``): the log-likelihood, the
iteration count and the convergence flag, which is all a BIC needs, and, for the fits whose
parameters are kept (the sweep keeps those of the BIC-optimal K of each D'), the weights, means
and packed upper triangles of the covariances; or the message of a
:class:`~pipeline.gmm.em.CovarianceError` (a K that cannot be fitted stays unfittable). An entry
without parameters is about 1 kB, so a store holds the scores of hundreds of sweeps; a sweep
served from it refits at most the one fit per D' whose parameters it needs and finds missing. No pickle: loading a file another user wrote to a shared
folder runs no code. The key is stored inside and checked, and an entry that cannot be read
or does not hold a whole fit (a disk fault, a foreign file) is a miss: the fit is recomputed and
the entry rewritten.

Concurrency. An entry is written to a temporary name in its folder and renamed into place, so
a reader sees a whole entry or none. Several processes writing the same key write the same
numbers (EM is deterministic given its key), and whichever rename is last leaves a whole entry.
This holds on a local disk and on network file systems whose rename is atomic (NFS, Lustre,
GPFS, BeeGFS), so the store can be a shared folder that sweep jobs on several hosts use at once;
it must not be a folder synchronised by a tool that copies files (rename is not atomic there).

Size. :meth:`FitStore.trim` deletes the least recently used entries (a hit refreshes an entry's
modification time) until the store is under its bound; the segmenter calls it once after each
sweep, so one sweep may exceed the bound until it ends. Left-over temporary files of killed
writers older than an hour go too.

Clearing. ``python -m pipeline.gmm.fit_store --clear [DIR]`` (or deleting the folder) empties it;
``python -m pipeline.gmm.fit_store [DIR]`` prints its entries and size.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.cache import atomic_write_bytes, library_versions, source_hash, stable_hash
from pipeline.gmm import em
from pipeline.gmm.em import CovarianceError, MixtureFit, PackedData, fit_mixture

#: Default bound on the store's size (MiB). A default sweep of one TUM episode (83 D') writes
#: about 1400 entries of 1.2 kB (scores) and 83 with parameters (up to ~0.2 MB each at high D').
DEFAULT_MAX_MB = 2048
#: Libraries whose version can change what a fit computes.
FIT_LIBRARIES = ("numpy", "scipy", "scikit-learn")
#: Temporary files older than this (seconds) belong to killed writers and are removed by trim.
STALE_TEMP_S = 3600.0
_SUFFIX = ".npz"


_CODE_VERSION: str | None = None


def fit_code_version() -> str:
    """Hash of the code a single fit depends on: :mod:`pipeline.gmm.em`, this module, and the
    versions of :data:`FIT_LIBRARIES` (computed once per process)."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        _CODE_VERSION = stable_hash({"sources": source_hash([Path(em.__file__), Path(__file__)]),
                                     "libraries": library_versions(FIT_LIBRARIES)})
    return _CODE_VERSION


def data_digest(X: np.ndarray) -> str:
    """Identity of an EM input: SHA-256 of its bytes (C order), with its shape and dtype."""
    X = np.ascontiguousarray(X)
    h = hashlib.sha256(f"{X.dtype.str}{X.shape}".encode())
    h.update(X.tobytes())
    return h.hexdigest()


def em_settings(n_features: int, *, init="time", reg_covar=1e-6, tol=1e-3, max_iter=100, n_init=1,
                random_state=None, time_column=0) -> dict:
    """The settings of :func:`~pipeline.gmm.em.fit_mixture` as they enter a key: ``reg_covar``
    as one float per variable, ``random_state`` only where it is used (``init="kmeans"``; an
    int seed only: a RandomState object's stream position is not a value to key on)."""
    reg = np.broadcast_to(np.asarray(reg_covar, dtype=np.float64), (int(n_features),))
    settings = {"init": str(init), "reg_covar": [float(v) for v in reg], "tol": float(tol),
                "max_iter": int(max_iter), "n_init": int(n_init), "time_column": int(time_column)}
    if init != "time":
        if random_state is not None and not isinstance(random_state, (int, np.integer)):
            raise TypeError(f"the fit store keys random_state by value: pass an int or None, got {type(random_state)}")
        settings["random_state"] = None if random_state is None else int(random_state)
    return settings


def fit_key(digest: str, n_components: int, settings: dict) -> str:
    """The store key of one fit: the EM input's digest, K, the settings and the fit's code."""
    blob = json.dumps({"data": digest, "K": int(n_components), "settings": settings, "code": fit_code_version()},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


@dataclass
class StoreCounts:
    entries: int
    bytes: int


class FitStore:
    """A folder of single EM fits (see the module docstring).

    Parameters
    ----------
    root : path
        The store's folder (created on first write). May be shared by processes and hosts.
    max_mb : float
        Size bound in MiB, enforced by :meth:`trim`.
    """

    def __init__(self, root, max_mb: float = DEFAULT_MAX_MB):
        if not (isinstance(max_mb, (int, float)) and math.isfinite(max_mb) and max_mb > 0):
            raise ValueError(f"fit_store_max_mb must be a positive number (MiB), got {max_mb!r}")
        self.root = Path(root)
        self.max_bytes = int(max_mb * 2**20)

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}{_SUFFIX}"

    # -- entries ------------------------------------------------------------------------------
    def get(self, key: str):
        """The stored fit (a :class:`MixtureFit` without responsibilities; ``weights``, ``means``
        and ``covariances`` are ``None`` in an entry stored without parameters), the stored
        :class:`CovarianceError` message (a ``str``), or ``None`` (absent or unreadable)."""
        path = self.path(key)
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["key"]) != key:
                    return None
                if "error" in z.files:
                    return str(z["error"])
                fit = MixtureFit(weights=None, means=None, covariances=None,
                                 log_likelihood=float(z["log_likelihood"]), n_iter=int(z["n_iter"]),
                                 converged=bool(z["converged"]), responsibilities=None)
                if "means" in z.files:
                    weights, means, packed = z["weights"], z["means"], z["covariances_packed"]
                    k, d = means.shape
                    rows, cols = np.triu_indices(d)
                    if weights.shape != (k,) or packed.shape != (k, len(rows)):
                        return None
                    cov = np.empty((k, d, d))
                    cov[:, rows, cols] = packed
                    cov[:, cols, rows] = packed
                    fit.weights, fit.means, fit.covariances = weights, means, cov
        except FileNotFoundError:
            return None
        except Exception:  # a damaged or foreign file is a miss; the refit rewrites it
            return None
        try:
            os.utime(path)  # least recently used is evicted first
        except OSError:
            pass  # a read-only shared store still serves
        return fit

    def put(self, key: str, value, *, parameters: bool = True) -> bool:
        """Store a :class:`MixtureFit` (with its parameters, or only its log-likelihood,
        iteration count and convergence flag) or a :class:`CovarianceError` message; True if
        written. A failed write (full disk, read-only folder) returns False: the caller keeps
        its fit."""
        arrays = {"key": np.array(key)}
        if isinstance(value, str):
            arrays["error"] = np.array(value)
        else:
            arrays.update(log_likelihood=np.array(float(value.log_likelihood)),
                          n_iter=np.array(int(value.n_iter)), converged=np.array(bool(value.converged)))
            if parameters:
                d = value.means.shape[1]
                rows, cols = np.triu_indices(d)
                arrays.update(weights=np.asarray(value.weights), means=np.asarray(value.means),
                              covariances_packed=np.asarray(value.covariances)[:, rows, cols])
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        try:
            atomic_write_bytes(self.path(key), buffer.getvalue())
        except OSError:
            return False
        return True

    def key(self, data: PackedData, n_components: int, *, digest: str, **settings) -> str | None:
        """The key of a fit of ``data`` (``None`` when a setting has no value to key on)."""
        try:
            return fit_key(digest, n_components, em_settings(data.n_features, **settings))
        except TypeError:  # a random_state object: fit without the store
            return None

    def fit(self, data: PackedData, n_components: int, *, digest: str, parameters: bool = True,
            **settings) -> tuple[MixtureFit, bool]:
        """:func:`~pipeline.gmm.em.fit_mixture` through the store: ``(fit, from_store)``.

        ``digest`` is :func:`data_digest` of the array ``data`` was built from. A stored
        :class:`CovarianceError` is raised again, with ``from_store = True``. A fit from the
        store has no responsibilities. With ``parameters=False`` only the numbers a BIC needs
        are asked for and, for a new fit, stored (an entry of about 1 kB instead of K (D'+2)^2/2
        floats); a fit whose parameters are asked for but not stored is computed again and
        stored whole (EM is deterministic: the same numbers).
        """
        key = self.key(data, n_components, digest=digest, **settings)
        if key is None:
            return fit_mixture(data, n_components, **settings), False
        hit = self.get(key)
        if isinstance(hit, str):
            error = CovarianceError(hit)
            error.from_store = True
            raise error
        if hit is not None and (hit.means is not None or not parameters):
            return hit, True
        try:
            fit = fit_mixture(data, n_components, **settings)
        except CovarianceError as exc:
            self.put(key, str(exc))
            raise
        self.put(key, fit, parameters=parameters)
        return fit, False

    # -- size ---------------------------------------------------------------------------------
    def _files(self):
        try:
            subdirs = list(os.scandir(self.root))
        except FileNotFoundError:
            return
        for sub in subdirs:
            if not sub.is_dir(follow_symlinks=False):
                continue
            try:
                for entry in os.scandir(sub.path):
                    yield entry
            except FileNotFoundError:
                continue

    def counts(self) -> StoreCounts:
        n = size = 0
        for entry in self._files():
            if entry.name.endswith(_SUFFIX) and not entry.name.startswith("."):
                try:
                    size += entry.stat(follow_symlinks=False).st_size
                    n += 1
                except FileNotFoundError:
                    pass
        return StoreCounts(n, size)

    def trim(self) -> int:
        """Delete the least recently used entries until the store holds at most its bound, and
        temporary files of killed writers; returns the number of entries deleted. Safe while
        other processes read and write (a deleted entry is a miss for them)."""
        now = time.time()
        entries, total = [], 0
        for entry in self._files():
            try:
                st = entry.stat(follow_symlinks=False)
            except FileNotFoundError:
                continue
            if entry.name.startswith("."):  # a temporary file of atomic_write_bytes
                if now - st.st_mtime > STALE_TEMP_S:
                    _unlink(entry.path)
                continue
            if entry.name.endswith(_SUFFIX):
                entries.append((st.st_mtime, entry.path, st.st_size))
                total += st.st_size
        removed = 0
        if total > self.max_bytes:
            for _, path, size in sorted(entries):
                if total <= self.max_bytes:
                    break
                if _unlink(path):
                    removed += 1
                total -= size
        return removed

    def clear(self) -> int:
        """Delete every entry (and temporary file); returns the number of entries deleted."""
        removed = 0
        for entry in list(self._files()):
            if _unlink(entry.path) and entry.name.endswith(_SUFFIX) and not entry.name.startswith("."):
                removed += 1
        return removed


def _unlink(path) -> bool:
    try:
        os.unlink(path)
        return True
    except FileNotFoundError:
        return False


def fit_through(store: FitStore | None, data: PackedData, n_components: int, *, digest: str | None,
                parameters: bool = True, **settings) -> tuple[MixtureFit, bool]:
    """One fit, through ``store`` when there is one: ``(fit, from_store)`` (see :meth:`FitStore.fit`)."""
    if store is None:
        return fit_mixture(data, n_components, **settings), False
    return store.fit(data, n_components, digest=digest, parameters=parameters, **settings)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.gmm.fit_store",
                                 description="Show or clear the store of single EM fits.")
    ap.add_argument("dir", nargs="?", default=".cache/tumbench/gmm_fits",
                    help="the store's folder (default: .cache/tumbench/gmm_fits, the default cache_dir's)")
    ap.add_argument("--clear", action="store_true", help="delete every entry")
    args = ap.parse_args(argv)
    store = FitStore(args.dir)
    if args.clear:
        print(f"{store.root}: deleted {store.clear()} fits")
        return 0
    c = store.counts()
    print(f"{store.root}: {c.entries} fits, {c.bytes / 2**20:.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
