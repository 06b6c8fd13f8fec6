"""Stage cache: results keyed by a hash of everything that decides them.

A key covers the data (the episode's checksum), the configuration that matters to the stage,
and the code (a hash of the source files that compute it). Entries are written to a temporary
name and renamed, so a job killed mid-write leaves no half entry and a rerun recomputes only what
is missing. A write that fails (disk full, read-only or foreign cache folder) is a warning naming
the path, never a lost result: the run keeps what it computed, only the next run recomputes it.
Files get the mode the umask gives (:mod:`pipeline.atomic`).

Entries are data, never code: one ``<key>.npz`` per key, read with ``allow_pickle=False``,
holding the value as a JSON tree (:data:`ENTRY_FORMAT`) and its numeric arrays. The tree has a
closed vocabulary (:func:`encode`): ``None``, booleans, numbers, strings, lists, tuples, dicts
with string keys, numpy arrays of numbers, booleans or strings, pandas DataFrames of such
columns, and objects of the classes the cache's owner lists, rebuilt by setting their
attributes (no constructor, no import named by the file). A value outside it is not stored (a
warning). Reading goes through :func:`pipeline.safe_read.load_npz`: a regular file of at most
:data:`MAX_ENTRY_BYTES` only (a FIFO, a folder or a link is a miss, never a hang), whose members
are the tree and arrays ``a0``, ``a1``, ... only, stored uncompressed, each ``.npy`` header's shape
times item size equal to its member's size, all checked before anything is inflated or
allocated (a header claiming terabytes, a zip bomb, an unknown member are misses). It then checks
the format, the key and the tree, then the owner's own
check of what the value must be; an entry that fails any of them (damaged, foreign, another
format or schema) is a miss with a warning naming the file and why, and is recomputed. Files of
another name (the ``.pkl`` entries of earlier versions) are never read, and never deleted.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import math
import zipfile
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

# The atomic-write helpers live in pipeline.atomic; also importable from here, as before.
from pipeline.safe_read import UnsafeFileError, load_npz
from pipeline.atomic import atomic_write_bytes, atomic_write_text, current_umask, make_temp_file, umask_file_mode  # noqa: F401
from pipeline.atomic import linked_folder

log = logging.getLogger(__name__)


def stable_hash(obj: Any) -> str:
    """SHA-256 (hex, first 20 chars) of a JSON-able object, independent of dict order."""
    blob = json.dumps(obj, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def library_versions(distributions: Iterable[str]) -> dict:
    """The Python version and each installed distribution's version (None if not installed): the
    libraries part of a code key, beside :func:`source_hash`."""
    import importlib.metadata
    import platform

    versions = {"python": platform.python_version()}
    for dist in distributions:
        try:
            versions[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            versions[dist] = None
    return versions


def source_hash(paths: Iterable[Path], root: Path | None = None) -> str:
    """Hash of the contents of source files (sorted by path) and of their names: the code's version.

    A name is the path relative to ``root`` where the file is inside it (so the hash is the same in
    every clone), else the file name.
    """
    h = hashlib.sha256()
    root = Path(root).resolve() if root is not None else None
    for p in sorted({Path(p).resolve() for p in paths}):
        name = p.relative_to(root).as_posix() if root is not None and p.is_relative_to(root) else p.name
        h.update(name.encode() + b"\0")
        h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()[:20]


#: The format of an entry's tree (stored inside; an entry of another format is a miss).
ENTRY_FORMAT = "tumbench-stage-cache/1"
_SUFFIX = ".npz"
_TREE = "tree.json"
#: The members of an entry: its tree and its arrays ``a0``, ``a1``, ... (:func:`encode`).
_MEMBER = r"tree\.json|a(0|[1-9][0-9]{0,8})"
#: The largest entry read (bytes): a bound on the file, and so on what reading it allocates.
MAX_ENTRY_BYTES = 1 << 30
#: Array kinds an entry may hold: booleans, integers, unsigned, floats, fixed-width strings.
_ARRAY_KINDS = "biufU"


class CacheEntryError(ValueError):
    """A cache entry (or a value to store) outside the cache's vocabulary or its owner's schema."""


def encode(value, classes: Iterable[type] = ()) -> tuple[Any, dict[str, np.ndarray]]:
    """``(tree, arrays)``: ``value`` as a JSON-able tree whose arrays are referenced by name.

    Objects of ``classes`` are stored by their attributes (``vars``). Raises
    :class:`CacheEntryError` naming the first value outside the vocabulary (module docstring).
    """
    allowed = {_class_name(c): c for c in classes}
    arrays: dict[str, np.ndarray] = {}

    def array(a: np.ndarray, tag: str = "array"):
        name = f"a{len(arrays)}"
        arrays[name] = a
        return {"$": tag, "ref": name}

    def enc(v, where: str):
        if v is None or isinstance(v, (bool, str)):
            return v
        if isinstance(v, int) and not isinstance(v, bool):
            return v
        if isinstance(v, float):
            return v if math.isfinite(v) else {"$": "float", "v": repr(v)}
        if isinstance(v, np.generic):
            return enc(np.asarray(v), where) | {"$": "scalar"}
        if isinstance(v, np.ndarray):
            if v.dtype.kind in _ARRAY_KINDS:
                return array(np.asarray(v, order="C"))
            if v.dtype.kind == "O" and all(isinstance(x, str) for x in v.flat):
                return {"$": "strings", "v": [str(x) for x in v.flat], "shape": list(v.shape)}
            raise CacheEntryError(f"{where}: an array of {v.dtype} is not stored (numbers, booleans or strings only)")
        if isinstance(v, list):
            return [enc(x, f"{where}[{i}]") for i, x in enumerate(v)]
        if isinstance(v, tuple):
            return {"$": "tuple", "v": [enc(x, f"{where}[{i}]") for i, x in enumerate(v)]}
        if isinstance(v, dict):
            if not all(isinstance(k, str) for k in v):
                raise CacheEntryError(f"{where}: a dict with keys other than strings is not stored")
            return {"$": "dict", "v": {k: enc(x, f"{where}[{k!r}]") for k, x in v.items()}}
        import pandas as pd

        if isinstance(v, pd.DataFrame):
            names = list(v.columns)
            if len(set(names)) != len(names) or not all(isinstance(c, str) for c in names):
                raise CacheEntryError(f"{where}: a DataFrame's columns must be distinct strings")
            index = v.index
            index_tree = ({"$": "range", "v": [index.start, index.stop, index.step]}
                          if isinstance(index, pd.RangeIndex) else enc(index.to_numpy(), f"{where}.index"))
            return {"$": "frame", "columns": names, "index": index_tree,
                    "data": [enc(v[c].to_numpy(), f"{where}[{c!r}]") for c in names]}
        name = _class_name(type(v))
        if name in allowed:
            return {"$": "object", "class": name, "state": enc(dict(vars(v)), f"{where}.__dict__")}
        raise CacheEntryError(f"{where}: {name} is not among the types the cache stores")

    return enc(value, "the value"), arrays


def decode(tree, arrays, classes: Iterable[type] = ()):
    """The value of :func:`encode`'s ``(tree, arrays)``. Raises :class:`CacheEntryError` on any
    node outside the vocabulary, a missing array, or a class not among ``classes``."""
    allowed = {_class_name(c): c for c in classes}

    def node(t, kind: str, *fields: str):
        if set(t) != {"$", *fields}:
            raise CacheEntryError(f"a {kind} node with fields {sorted(t)}")
        return [t[f] for f in fields]

    def dec(t):
        if t is None or isinstance(t, (bool, int, float, str)):
            return t
        if isinstance(t, list):
            return [dec(x) for x in t]
        if not isinstance(t, dict) or not isinstance(t.get("$"), str):
            raise CacheEntryError(f"a node of type {type(t).__name__}")
        tag = t["$"]
        if tag in ("array", "scalar"):
            (ref,) = node(t, tag, "ref")
            if not isinstance(ref, str) or ref not in arrays:
                raise CacheEntryError(f"a reference to a missing array {ref!r}")
            a = arrays[ref]
            if tag == "scalar":
                if a.shape != ():
                    raise CacheEntryError(f"a scalar of shape {a.shape}")
                return a[()]
            return a
        if tag == "float":
            (v,) = node(t, tag, "v")
            if v not in ("nan", "inf", "-inf"):
                raise CacheEntryError(f"a float {v!r}")
            return float(v)
        if tag == "strings":
            v, shape = node(t, tag, "v", "shape")
            if not (isinstance(v, list) and all(isinstance(x, str) for x in v) and isinstance(shape, list)
                    and all(isinstance(n, int) and n >= 0 for n in shape) and math.prod(shape) == len(v)):
                raise CacheEntryError("a strings node that is not a list of strings of its shape")
            out = np.empty(len(v), dtype=object)
            out[:] = v
            return out.reshape(shape)
        if tag == "tuple":
            (v,) = node(t, tag, "v")
            if not isinstance(v, list):
                raise CacheEntryError("a tuple node without a list")
            return tuple(dec(x) for x in v)
        if tag == "dict":
            (v,) = node(t, tag, "v")
            if not isinstance(v, dict):
                raise CacheEntryError("a dict node without a mapping")
            return {k: dec(x) for k, x in v.items()}
        if tag == "range":
            (v,) = node(t, tag, "v")
            if not (isinstance(v, list) and len(v) == 3 and all(isinstance(n, int) for n in v) and v[2] != 0):
                raise CacheEntryError("a range node that is not three integers")
            return range(*v)
        if tag == "frame":
            import pandas as pd

            columns, index, data = node(t, tag, "columns", "index", "data")
            if not (isinstance(columns, list) and all(isinstance(c, str) for c in columns)
                    and isinstance(data, list) and len(data) == len(columns) and len(set(columns)) == len(columns)):
                raise CacheEntryError("a frame node whose columns and data do not match")
            values = [dec(x) for x in data]
            index = dec(index)
            index = pd.RangeIndex(index.start, index.stop, index.step) if isinstance(index, range) else index
            if not (isinstance(index, (np.ndarray, pd.RangeIndex)) and index.ndim == 1
                    and all(isinstance(x, np.ndarray) and x.shape == (len(index),) for x in values)):
                raise CacheEntryError("a frame node whose columns are not arrays of its index's length")
            return pd.DataFrame(dict(zip(columns, values)), index=index)
        if tag == "object":
            name, state = node(t, tag, "class", "state")
            if name not in allowed:
                raise CacheEntryError(f"an object of class {name!r}, which this cache does not store")
            attributes = dec(state)
            if not isinstance(attributes, dict):
                raise CacheEntryError(f"an object of class {name!r} whose state is not a dict")
            obj = allowed[name].__new__(allowed[name])
            obj.__dict__.update(attributes)
            return obj
        raise CacheEntryError(f"a node of unknown type {tag!r}")

    return dec(tree)


def _class_name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


class StageCache:
    """A directory of stage results, one ``<key>.npz`` of data per key (see the module docstring).

    Parameters
    ----------
    root : path
        The cache folder (``cache_dir``); entries go to ``<root>/<stage>/``.
    stage : str
    """

    def __init__(self, root: Path, stage: str, what: str = "stage cache"):
        self.dir = Path(root) / stage
        #: How warnings name an entry: "stage cache entry <path>", "sweep cache entry <path>".
        self.what = what

    def path(self, key: str) -> Path:
        return self.dir / f"{key}{_SUFFIX}"

    def get(self, key: str, check: Callable[[Any], None] | None = None, classes: Iterable[type] = ()):
        """The value stored under ``key``, or ``None``: absent, or rejected (a warning names the
        file and why). ``classes`` are those whose objects the value may hold (:func:`decode`);
        ``check`` raises ``ValueError`` (or ``TypeError``) for a decoded value that is not what
        the caller stores: the owner's schema."""
        p = self.path(key)
        try:
            if linked_folder(self.dir):
                raise CacheEntryError(f"{self.dir} is a symbolic link; caches read and write no links")
            value = self._read(p, key, classes)
            if check is not None:
                check(value)
        except FileNotFoundError:
            return None
        except (OSError, ValueError, TypeError, KeyError, EOFError, RecursionError, zipfile.BadZipFile) as exc:
            # UnsafeFileError (a ValueError): not a regular file, too large, or outside an entry's members
            log.warning("%s entry %s is not used (%s); the result is computed again and the entry "
                        "rewritten", self.what, p, _reason(exc))
            return None
        return value

    def _read(self, p: Path, key: str, classes: Iterable[type]):
        # A regular file only, its members those of an entry, every size checked before a byte
        # is read: a FIFO, a folder, a header claiming terabytes or a zip bomb is a miss.
        arrays = load_npz(p, _MEMBER, max_bytes=MAX_ENTRY_BYTES)
        if _TREE not in arrays:
            raise CacheEntryError("no tree in the archive")
        text = arrays.pop(_TREE)
        if text.shape != () or text.dtype.kind != "U":
            raise CacheEntryError("the tree is not one string")
        entry = json.loads(str(text[()]), parse_constant=_no_constant)
        if not isinstance(entry, dict) or set(entry) != {"format", "key", "value"}:
            raise CacheEntryError("the tree is not an entry")
        if entry["format"] != ENTRY_FORMAT:
            raise CacheEntryError(f"format {entry['format']!r}, not {ENTRY_FORMAT!r}")
        if entry["key"] != key:
            raise CacheEntryError(f"it holds the entry of key {str(entry['key'])[:40]!r}, not of its name")
        return decode(entry["value"], arrays, classes)

    def put(self, key: str, value, classes: Iterable[type] = ()) -> bool:
        """Store ``value`` (objects of ``classes`` by their attributes); True if stored. A value
        outside the vocabulary, or a failed write, is logged as a warning naming the path and
        returns False: the caller keeps its result, only a later run recomputes it."""
        path = self.path(key)
        try:
            if linked_folder(self.dir):  # never write through a link into someone else's folder
                raise CacheEntryError(f"{self.dir} is a symbolic link; caches never write through links "
                                      f"(remove it: rm {self.dir})")
            tree, arrays = encode(value, classes)
            text = json.dumps({"format": ENTRY_FORMAT, "key": key, "value": tree}, allow_nan=False,
                              separators=(",", ":"))
            buffer = io.BytesIO()
            np.savez(buffer, **{_TREE: np.array(text)}, **arrays)
            atomic_write_bytes(path, buffer.getvalue())
        except (OSError, CacheEntryError) as exc:
            log.warning("could not write the %s entry %s: %s; the result is kept in this run but "
                        "will be recomputed next time (free space or fix the permissions of %s, or set "
                        "cache_dir elsewhere)", self.what, path, _reason(exc), self.dir)
            return False
        return True


def _no_constant(name: str):
    raise CacheEntryError(f"the tree holds {name}, which is not JSON")


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.errno:
        return f"[Errno {exc.errno}] {exc.strerror}"
    return str(exc) if isinstance(exc, (CacheEntryError, UnsafeFileError)) else f"{type(exc).__name__}: {exc}"
