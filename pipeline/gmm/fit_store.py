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
served from it refits at most the one fit per D' whose parameters it needs and finds missing.

Reading. Every value read is checked before it is used (:func:`read_entry`): the entry is read
through :func:`pipeline.safe_read.load_npz`, so only a regular file of at most
:data:`MAX_ENTRY_BYTES` is opened (a FIFO, a folder or a link is a miss, never a hang), its members
are an entry's names, stored uncompressed, each of at most the size its key's K and D' give, with
an ``.npy`` header of numbers or strings agreeing with that size, all before anything is inflated
or allocated, and no pickle is loaded (a file another user wrote runs no code); the key stored
inside equals the file's name; the arrays are exactly those of an entry;
the log-likelihood is finite and below the largest any mixture with these regularisers can
reach (:func:`~pipeline.gmm.bic.loglik_upper_bound`); ``1 <= n_iter <= max_iter``, and an
unconverged fit ran all ``max_iter``; the parameters have the key's K and D' shapes, are finite,
the weights positive and summing to 1, every covariance positive definite with a diagonal of at
least ``reg_covar``; and the log-likelihood of an entry with parameters is recomputed from them on
the data (one E-step) and must equal the stored one. An entry that fails any check is a miss
with a warning naming the file and why: the fit is recomputed and the entry rewritten.

What a shared store protects against, and what not. It stops code execution (no pickle), the
deletion of files that are not its entries (below), and non-finite, out-of-range or inconsistent
values, and a forged log-likelihood beside the parameters of its fit. It cannot detect a writer
who stores a forged but consistent fit of the same data: parameters of a worse (or differently
started) EM run with their own true log-likelihood, or, in an entry without parameters, any
log-likelihood within the bound. Everyone who can write the folder can change which K a BIC
selects; share a store only among people whose fits you would accept.

Concurrency. An entry is written to a temporary name in its folder and renamed into place, so
a reader sees a whole entry or none. Several processes writing the same key write the same
numbers (EM is deterministic given its key), and whichever rename is last leaves a whole entry.
This holds on a local disk and on network file systems whose rename is atomic (NFS, Lustre,
GPFS, BeeGFS), so the store can be a shared folder that sweep jobs on several hosts use at once;
it must not be a folder synchronised by a tool that copies files (rename is not atomic there).

What is the store's own. A store is a folder holding the marker file :data:`MARKER` (written
with the first entry). Its entries are ``<hh>/<key>.npz`` with ``key`` 32 lowercase hex digits
and ``hh`` their first two, each a regular file whose stored key is its name; its temporary
files are ``<hh>/.<key>.npz.<random>.tmp`` (:func:`~pipeline.atomic.make_temp_file`). Trimming
and clearing delete those files only, and only in a folder with the marker: anything else in
the folder (other files, dotfiles, folders, links) is never touched. The store's folder and its
sub-folders are never symbolic links (:func:`pipeline.atomic.linked_folder`, the rule of every
cache): where one is (``segmenter.fit_store`` given as a link to another folder, a sub-folder
replaced by one), nothing is read, written or deleted through it; a warning names it once, and
the fits are computed and kept in the run, only not stored.

Size. :meth:`FitStore.trim` deletes the least recently used entries (a hit refreshes an entry's
modification time) until the store is under its bound; the segmenter calls it once after each
sweep, so one sweep may exceed the bound until it ends. The store's temporary files older than
an hour (left by killed writers) go too.

Clearing. ``python -m pipeline.gmm.fit_store --clear [DIR]`` deletes every entry, and refuses
(exit 2, nothing deleted) a folder without the marker; ``python -m pipeline.gmm.fit_store [DIR]``
prints the entries and their size. An entry is deleted if its stored key (read safely, the only
member read) is its name, whatever was done to its other members since the store wrote it (a
forged member, a header claiming terabytes); a file with an entry's name whose key cannot be read
or is another (not provably the store's: a user's file, or one forged whole) and anything with an
entry's name that is not a regular file (a link, a folder, a FIFO) are left, and ``--clear``
prints how many and why, to be checked and removed by hand.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import logging
import math
import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.atomic import linked_folder
from pipeline.cache import atomic_write_bytes, library_versions, source_hash, stable_hash
from pipeline.gmm import em
from pipeline.gmm.bic import loglik_upper_bound
from pipeline.gmm.em import CovarianceError, MixtureFit, PackedData, fit_mixture
from pipeline.safe_read import UnsafeFileError, load_npz

log = logging.getLogger(__name__)

#: Default bound on the store's size (MiB). A default sweep of one TUM episode (83 D') writes
#: about 1400 entries of 1.2 kB (scores) and 83 with parameters (up to ~0.2 MB each at high D').
DEFAULT_MAX_MB = 2048
#: Libraries whose version can change what a fit computes.
FIT_LIBRARIES = ("numpy", "scipy", "scikit-learn")
#: Temporary files older than this (seconds) belong to killed writers and are removed by trim.
STALE_TEMP_S = 3600.0
_SUFFIX = ".npz"
#: The largest entry read (bytes; an entry with parameters at D' = 100, K = 50 is about 2 MB).
MAX_ENTRY_BYTES = 64 * 2**20
#: The largest stored CovarianceError message read (bytes, UTF-32 as numpy stores strings).
MAX_ERROR_BYTES = 2**20
#: The file that makes a folder a fit store; trim and clear act only where it is.
MARKER = ".tumbench-fit-store"
_MARKER_TEXT = '{"tumbench": "fit store", "format": 1}\n'
#: The store's own names: a sub-folder of two hex digits, entries named by their 32-hex key
#: (beginning with the sub-folder's two), temporary files of make_temp_file beside them.
_SUBDIR = re.compile(r"[0-9a-f]{2}")
_ENTRY = re.compile(r"([0-9a-f]{32})\.npz")
_TEMP = re.compile(r"\.([0-9a-f]{32})\.npz\.[a-z0-9_]+\.tmp")
#: The arrays of an entry: a stored CovarianceError, the scores of a fit, a fit with its parameters.
_ERROR_FILES = frozenset({"key", "error"})
_SCORE_FILES = frozenset({"key", "log_likelihood", "n_iter", "converged"})
_PARAMETER_FILES = _SCORE_FILES | {"weights", "means", "covariances_packed"}
#: Relative tolerance of a recomputed log-likelihood against the stored one (the same E-step on
#: the same data, with the means shifted back and forth by the data's mean: rounding only).
LOGLIK_RTOL = 1e-9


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
        self._warned_link = False

    def _linked(self, key: str | None = None) -> bool:
        """True (with a warning, once per store) if the store's folder, or the sub-folder of
        ``key``, is a symbolic link: the store then neither reads nor writes through it."""
        link = linked_folder(self.root, *([key[:2]] if key else []))
        if link is not None and not self._warned_link:
            self._warned_link = True
            log.warning("the fit store's folder %s is a symbolic link; the fit store reads and writes through no "
                        "link, so its fits are computed and not stored (remove the link, or set "
                        "segmenter.fit_store to a folder of its own)", link)
        return link is not None

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}{_SUFFIX}"

    # -- entries ------------------------------------------------------------------------------
    def get(self, key: str, expected: "FitExpectation | None" = None):
        """The stored fit (a :class:`MixtureFit` without responsibilities; ``weights``, ``means``
        and ``covariances`` are ``None`` in an entry stored without parameters), the stored
        :class:`CovarianceError` message (a ``str``), or ``None``: absent, or rejected by
        :func:`read_entry` (a warning names the file and why). With ``expected`` the entry is
        checked against the fit asked for too (its K, D', ``max_iter``, regulariser, and the
        log-likelihood recomputed on its data)."""
        path = self.path(key)
        if self._linked(key):
            return None
        try:
            value = read_entry(path, key, expected)
        except FileNotFoundError:
            return None
        except (OSError, EntryRejected) as exc:
            log.warning("fit store entry %s is not used (%s); the fit is computed again and the entry rewritten",
                        path, exc)
            return None
        try:
            os.utime(path)  # least recently used is evicted first
        except OSError:
            pass  # a read-only shared store still serves
        return value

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
        if self._linked(key):
            return False
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        try:
            self._mark()
            atomic_write_bytes(self.path(key), buffer.getvalue())
        except OSError:
            return False
        return True

    def _mark(self) -> None:
        """Write :data:`MARKER` at the root unless it is there: what makes the folder a store."""
        marker = self.root / MARKER
        if not marker.is_file():
            self.root.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(marker, _MARKER_TEXT.encode())

    def is_store(self) -> bool:
        """True if the folder holds the store's marker file (and so may be trimmed or cleared) and is
        not a symbolic link."""
        if linked_folder(self.root):
            return False
        try:
            return (self.root / MARKER).read_text(encoding="utf-8") == _MARKER_TEXT
        except (OSError, UnicodeDecodeError):
            return False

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
        hit = self.get(key, FitExpectation.of(data, n_components, **settings))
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
    def _own_files(self):
        """``(kind, os.DirEntry)`` of every file with a name of the store's own, ``kind`` being
        ``"entry"`` or ``"temp"``: regular files only (no link, no folder), in sub-folders of
        two hex digits, whose key begins with them. Nothing when the folder is not a store."""
        if not self.is_store():
            return
        try:
            subdirs = [d for d in os.scandir(self.root) if _SUBDIR.fullmatch(d.name) and d.is_dir(follow_symlinks=False)]
        except FileNotFoundError:
            return
        for sub in subdirs:
            try:
                files = list(os.scandir(sub.path))
            except (FileNotFoundError, NotADirectoryError):
                continue
            for entry in files:
                for kind, pattern in (("entry", _ENTRY), ("temp", _TEMP)):
                    m = pattern.fullmatch(entry.name)
                    if m and m.group(1).startswith(sub.name) and entry.is_file(follow_symlinks=False):
                        yield kind, entry

    def counts(self) -> StoreCounts:
        """Entries and their bytes, counted by name (a file with an entry's name that is not one
        counts, but is never deleted: see :meth:`trim`)."""
        n = size = 0
        for kind, entry in self._own_files():
            if kind == "entry":
                try:
                    size += entry.stat(follow_symlinks=False).st_size
                    n += 1
                except FileNotFoundError:
                    pass
        return StoreCounts(n, size)

    def trim(self) -> int:
        """Delete the least recently used entries until the store holds at most its bound, and
        its temporary files older than :data:`STALE_TEMP_S`; returns the number of entries
        deleted. Only the store's own files (see the module docstring) are looked at. Safe while
        other processes read and write (a deleted entry is a miss for them)."""
        now = time.time()
        entries, total = [], 0
        for kind, entry in self._own_files():
            try:
                st = entry.stat(follow_symlinks=False)
            except FileNotFoundError:
                continue
            if kind == "temp":
                if now - st.st_mtime > STALE_TEMP_S:
                    _unlink(entry.path)
                continue
            entries.append((st.st_mtime, entry.path, st.st_size))
            total += st.st_size
        removed = 0
        if total > self.max_bytes:
            for _, path, size in sorted(entries):
                if total <= self.max_bytes:
                    break
                if _holds_its_key(path) and _unlink(path):
                    removed += 1
                    total -= size
        return removed

    def clear(self) -> int:
        """Delete every entry and temporary file of the store; returns the number of entries
        deleted. Files with an entry's name that are not provably entries (their stored key cannot
        be read safely, or is not their name) and those that are not regular files are left and
        counted in ``self.left``. A folder that does not exist holds none (0); one without :data:`MARKER` is not a
        store and raises :class:`NotAStoreError`, deleting nothing."""
        self.left = {"unproved": 0, "not regular": 0}
        if not self.root.exists() and not self.root.is_symlink():
            return 0
        if not self.is_store():
            raise NotAStoreError(self._not_a_store())
        removed = 0
        for kind, entry in list(self._own_files()):
            if kind == "temp":
                _unlink(entry.path)
            elif _holds_its_key(entry.path) and _unlink(entry.path):
                removed += 1
            else:
                self.left["unproved"] += 1
        self.left["not regular"] = sum(1 for _ in self._named_not_regular())
        return removed

    def _not_a_store(self) -> str:
        """Why the folder is not one the store may trim or clear (see :meth:`is_store`)."""
        if linked_folder(self.root):
            return (f"{self.root} is a symbolic link (to {os.path.realpath(self.root)}): the fit store reads and "
                    "deletes through no link, so nothing is deleted; give the folder itself if it is the store")
        return (f"{self.root} is not a fit store (it has no {MARKER} file, which a store gets with its first "
                "entry): nothing deleted; give the store's folder, <cache_dir>/gmm_fits by default")

    def _named_not_regular(self):
        """Paths with an entry's name in the store's sub-folders that are not regular files
        (links, folders, FIFOs): never opened, never deleted."""
        if not self.is_store():
            return
        for sub in os.scandir(self.root):
            if not (_SUBDIR.fullmatch(sub.name) and sub.is_dir(follow_symlinks=False)):
                continue
            try:
                for entry in os.scandir(sub.path):
                    if _ENTRY.fullmatch(entry.name) and not entry.is_file(follow_symlinks=False):
                        yield entry.path
            except OSError:
                continue


class NotAStoreError(ValueError):
    """A folder asked to be cleared that is not a fit store (no :data:`MARKER`)."""


class EntryRejected(ValueError):
    """An entry that is not a whole, consistent fit; the message says why."""


@dataclass(frozen=True)
class FitExpectation:
    """What an entry must agree with: the data fitted (a :class:`PackedData`), K, and the EM
    settings that bound its numbers (``max_iter``, the regulariser of every variable)."""

    data: PackedData
    n_components: int
    max_iter: int
    reg_covar: np.ndarray

    @classmethod
    def of(cls, data: PackedData, n_components: int, *, reg_covar=1e-6, max_iter=100, **_) -> "FitExpectation":
        reg = np.broadcast_to(np.asarray(reg_covar, dtype=np.float64), (data.n_features,))
        return cls(data, int(n_components), int(max_iter), reg)


def _member(z, name: str) -> np.ndarray:
    a = z[name]
    if not isinstance(a, np.ndarray):
        raise EntryRejected(f"{name} is not an array")
    return a


def _scalar(z, name: str, kinds: str):
    a = _member(z, name)
    if a.shape != () or a.dtype.kind not in kinds:
        raise EntryRejected(f"{name} is {a.dtype} of shape {a.shape}, not a single value")
    return a[()]


def _array(z, name: str, shape: tuple) -> np.ndarray:
    a = _member(z, name)
    if a.dtype.kind != "f" or a.shape != shape:
        raise EntryRejected(f"{name} is {a.dtype} of shape {a.shape}, expected float of shape {shape}")
    if not np.all(np.isfinite(a)):
        raise EntryRejected(f"{name} holds NaN or inf")
    return a.astype(np.float64)


def read_entry(path, key: str, expected: FitExpectation | None = None):
    """Read and check one entry (every check of the module docstring's "Reading"): a
    :class:`MixtureFit` (without responsibilities, parameters ``None`` in a scores-only entry)
    or a stored :class:`CovarianceError` message. Raises :class:`EntryRejected` saying what is
    wrong, ``FileNotFoundError`` when absent, ``OSError`` when unreadable."""
    try:
        z = load_npz(path, _PARAMETER_FILES | _ERROR_FILES, max_bytes=MAX_ENTRY_BYTES,
                     member_bytes=_member_bound(expected))
    except UnsafeFileError as exc:  # not a regular file, not an npz, or members outside an entry's
        raise EntryRejected(str(exc)) from None
    try:
        files = frozenset(z)
        if files not in (_ERROR_FILES, _SCORE_FILES, _PARAMETER_FILES):
            raise EntryRejected(f"its arrays {sorted(files)} are not those of an entry")
        stored = str(_scalar(z, "key", "U"))
        if stored != key:
            raise EntryRejected(f"it holds the entry of key {stored[:40]!r}, not of its name")
        if files == _ERROR_FILES:
            return str(_scalar(z, "error", "U"))
        fit = _read_fit(z, files, expected)
    except EntryRejected:
        raise
    except (ValueError, KeyError) as exc:  # a damaged member
        raise EntryRejected(f"damaged: {type(exc).__name__}: {exc}") from None
    return fit


def _member_bound(expected: FitExpectation | None):
    """Each member's largest size (bytes) in an entry: a key of 32 characters, an error message,
    single values, and with ``expected`` the parameters of its K and D' (float64)."""
    def bound(name: str) -> int:
        if name == "key":
            return 4 * 32
        if name == "error":
            return MAX_ERROR_BYTES
        if name in ("log_likelihood", "n_iter", "converged"):
            return 8
        if expected is None:
            return MAX_ENTRY_BYTES
        k, d = expected.n_components, expected.data.n_features
        return 8 * k * {"weights": 1, "means": d, "covariances_packed": d * (d + 1) // 2}[name]
    return bound


def _read_fit(z, files, expected: FitExpectation | None) -> MixtureFit:
    fit = MixtureFit(weights=None, means=None, covariances=None,
                     log_likelihood=float(_scalar(z, "log_likelihood", "f")), n_iter=int(_scalar(z, "n_iter", "iu")),
                     converged=bool(_scalar(z, "converged", "b")), responsibilities=None)
    if files == _PARAMETER_FILES:
        weights, means = _member(z, "weights"), _member(z, "means")
        k = weights.shape[0] if weights.ndim == 1 else 0
        d = means.shape[1] if means.ndim == 2 else 0
        if expected is not None:
            k, d = expected.n_components, expected.data.n_features
        rows, cols = np.triu_indices(d)
        fit.weights, fit.means = _array(z, "weights", (k,)), _array(z, "means", (k, d))
        packed = _array(z, "covariances_packed", (k, len(rows)))
        fit.covariances = np.empty((k, d, d))
        fit.covariances[:, rows, cols] = packed
        fit.covariances[:, cols, rows] = packed
    check_fit(fit, expected)
    return fit


def check_scores(log_likelihood: float, n_iter: int, converged: bool, expected: FitExpectation | None = None) -> None:
    """Raise :class:`EntryRejected` unless a fit's scores can be those of an EM run: a finite
    log-likelihood, ``n_iter >= 1``; with ``expected``, ``n_iter <= max_iter`` (all of them when
    not converged) and a log-likelihood at most :func:`~pipeline.gmm.bic.loglik_upper_bound`."""
    if not math.isfinite(log_likelihood):
        raise EntryRejected(f"log_likelihood is {log_likelihood}")
    if n_iter < 1:
        raise EntryRejected(f"n_iter is {n_iter}, not >= 1")
    if expected is not None:
        data, max_iter = expected.data, expected.max_iter
        if n_iter > max_iter or (not converged and n_iter != max_iter):
            raise EntryRejected(f"n_iter {n_iter} with converged={converged} is impossible with max_iter={max_iter}")
        bound = loglik_upper_bound(data.n_samples, data.n_features, expected.reg_covar)
        if log_likelihood > bound + 1e-9 * abs(bound):
            raise EntryRejected(f"log_likelihood {log_likelihood:.6g} exceeds {bound:.6g}, the most any mixture "
                                "with these regularisers reaches on this data")


def check_fit(fit: MixtureFit, expected: FitExpectation | None = None) -> None:
    """Raise :class:`EntryRejected` unless ``fit`` is a whole, consistent fit: its scores as
    :func:`check_scores` checks them and, where it has parameters, finite ones of consistent
    shapes (those of ``expected``'s K and D' when given), weights positive summing to 1,
    covariances positive definite; with ``expected``, every covariance diagonal at least
    ``reg_covar`` and the log-likelihood that of the parameters on ``expected.data``."""
    check_scores(fit.log_likelihood, fit.n_iter, fit.converged, expected)
    if fit.means is None:
        return
    weights, means, cov = (np.asarray(a) for a in (fit.weights, fit.means, fit.covariances))
    if expected is not None:
        k, d = expected.n_components, expected.data.n_features
    elif means.ndim == 2:
        k, d = means.shape
    else:
        raise EntryRejected(f"means of shape {means.shape}")
    for name, a, shape in (("weights", weights, (k,)), ("means", means, (k, d)), ("covariances", cov, (k, d, d))):
        if a.shape != shape or a.dtype.kind != "f" or not np.all(np.isfinite(a)):
            raise EntryRejected(f"{name} are {a.dtype} of shape {a.shape}, not finite floats of shape {shape}")
    if k < 1 or d < 1:
        raise EntryRejected(f"a fit of {k} components over {d} variables")
    if np.any(weights <= 0) or abs(weights.sum() - 1.0) > 1e-9:
        raise EntryRejected(f"the weights are not positive summing to 1 (sum {weights.sum():.12g})")
    if not np.array_equal(cov, np.swapaxes(cov, 1, 2)):
        raise EntryRejected("a covariance is not symmetric")
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise EntryRejected("a covariance is not positive definite") from None
    if expected is None:
        return
    data = expected.data
    # Every fit adds reg_covar to a variance >= 0 (up to the rounding of E[x^2] - E[x]^2).
    rounding = 64 * np.finfo(float).eps * np.max(data.X ** 2, axis=0)
    if np.any(cov[:, np.arange(d), np.arange(d)] < expected.reg_covar * (1 - 1e-6) - rounding):
        raise EntryRejected("a covariance diagonal is below reg_covar, which every fit adds")
    log_norm, _, _ = em._e_step(data, weights, means - data.offset, cov)
    recomputed = float(log_norm.mean()) * data.n_samples
    if not abs(recomputed - fit.log_likelihood) <= LOGLIK_RTOL * max(abs(fit.log_likelihood), data.n_samples):
        raise EntryRejected(f"log_likelihood {fit.log_likelihood:.12g} is not that of its parameters on this data "
                            f"({recomputed:.12g})")


def _holds_its_key(path) -> bool:
    """True if the file at ``path`` is a regular file, an archive whose stored key is its name:
    an entry of the store (written by it, whatever was done to its other members since), which
    trim and clear may delete. Only the key is read (after the safe reader's checks of it); a
    file whose key cannot be read is not provably an entry and is left."""
    key = Path(path).name[: -len(_SUFFIX)]
    try:
        z = load_npz(path, lambda name: True, max_bytes=MAX_ENTRY_BYTES, member_bytes=_member_bound(None),
                     load=lambda name: name == "key")
        stored = z["key"]
        return stored.shape == () and stored.dtype.kind == "U" and str(stored[()]) == key
    except (OSError, ValueError, KeyError):  # unreadable, foreign, refused, or gone: not provably an entry
        return False


def _unlink(path) -> bool:
    try:
        os.unlink(path)
        return True
    except OSError:  # gone meanwhile, or not ours to delete (permissions of a shared store)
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
        try:
            removed = store.clear()
            left = store.left
            message = f"{store.root}: deleted {removed} fits"
            if left["unproved"] or left["not regular"]:
                message += (f"; left {left['unproved'] + left['not regular']} files with an entry's name: "
                            f"{left['unproved']} whose stored key cannot be read or is not their name (damaged, "
                            f"forged or not deletable: not provably the store's), {left['not regular']} that are "
                            "not regular files (links, folders, FIFOs); check and remove them by hand")
            print(message)
        except NotAStoreError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        return 0
    if (store.root.exists() or store.root.is_symlink()) and not store.is_store():
        print(f"error: {store._not_a_store()}", file=sys.stderr)
        return 2
    c = store.counts()
    print(f"{store.root}: {c.entries} fits, {c.bytes / 2**20:.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
