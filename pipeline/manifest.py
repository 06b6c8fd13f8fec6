"""Dataset manifests: datasets/<name>.yaml lists a dataset's source files and episodes.

Every name a manifest gives becomes part of a path (the download cache ``datasets/cache/<name>/``,
a file inside it, an episode's report folder), so each is checked against :data:`SAFE_NAME` when
the manifest is read, before anything is fetched or written: a crafted name such as
``../../tmp/x`` is an error naming the manifest and the entry, never a path outside the project.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: libyaml's safe loader when PyYAML was built with it (ten times faster on the TUM manifest),
#: else the pure-Python one; both accept exactly safe YAML.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

from pipeline import PROJECT_ROOT
from pipeline.errors import DataFormatError

MANIFEST_DIR = PROJECT_ROOT / "datasets"

#: A name that is safe as one path component on every file system tumbench runs on: it starts
#: with a letter or digit (so never ``.``, ``..`` or a hidden file), holds only letters, digits
#: and ``._+-`` (no separator, no space, no shell or glob character), and is at most 128 long.
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]{0,127}")


def unsafe_name_reason(value, *, nested: bool = False) -> str | None:
    """Why ``value`` is not a safe name (None if it is).

    ``nested=True`` allows a relative path of safe components joined by ``/`` (source files may
    live in sub-folders of the cache, e.g. ``condensed/righthand-0-8-condensed.csv``).
    """
    if not isinstance(value, str) or not value:
        return f"{value!r} is not a non-empty string"
    parts = value.split("/") if nested else [value]
    for part in parts:
        if not SAFE_NAME.fullmatch(part):
            return (f"{value!r} is not a safe name: each {'path component' if nested else 'name'} must start "
                    "with a letter or digit and hold only letters, digits and . _ + - (at most 128), "
                    "so that it cannot name a path outside tumbench's folders")
    return None


def _check_name(path: Path, value, entry: str, *, nested: bool = False) -> str:
    reason = unsafe_name_reason(value, nested=nested)
    if reason is not None:
        raise DataFormatError(path, f"{entry}: {reason}; rename it in the manifest")
    return value


class EpisodeNotFound(KeyError):
    """A selected episode that the manifest does not list (a KeyError, printed as its message)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class SourceFile:
    """One file of a dataset as published: where to get it and how to know it is the right one.

    Attributes
    ----------
    name : str
        Relative path of the file in the cache and in a mirror directory.
    url : str
        Pinned download address (a raw.githubusercontent.com URL at a fixed commit).
    sha256 : str or None
        SHA-256 of the file's bytes, where known.
    git_blob : str or None
        Git blob id, ``sha1(b"blob <size>\\0" + content)``, where known.
    size : int or None
        Size in bytes, where known.
    """

    name: str
    url: str
    sha256: str | None = None
    git_blob: str | None = None
    size: int | None = None
    note: str | None = None
    #: Hosts other than the URL's own that a download may be redirected to (default: none; a
    #: redirect to another host is refused, since the pinned URL is what the checksums vouch for).
    redirect_hosts: tuple[str, ...] = ()

    def __post_init__(self):
        if not (self.sha256 or self.git_blob):
            raise ValueError(f"source file {self.name!r} has neither sha256 nor git_blob: it cannot be verified")
        if isinstance(self.redirect_hosts, str) or not all(isinstance(h, str) for h in self.redirect_hosts or ()):
            raise ValueError(f"source file {self.name!r}: redirect_hosts must be a list of host names")
        object.__setattr__(self, "redirect_hosts", tuple(h.lower() for h in self.redirect_hosts or ()))


@dataclass(frozen=True)
class EpisodeEntry:
    """One episode of a manifest: which rows of which files hold it."""

    name: str
    frames: int | None
    labels: dict | None
    poses: tuple[dict, ...] = ()
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Manifest:
    """A parsed dataset manifest.

    Attributes
    ----------
    name : str
        Dataset name (also the YAML's stem).
    path : Path
        The manifest file.
    parser : str
        Dotted path of the class that turns the files into :class:`~pipeline.episode.Episode`.
    files : dict of str to SourceFile
    episodes : dict of str to EpisodeEntry
        In manifest order.
    meta : dict
        Every other top-level key (fps, units, label vocabulary, ...).
    """

    name: str
    path: Path
    parser: str
    mirror_subdir: str | None
    files: dict[str, SourceFile]
    episodes: dict[str, EpisodeEntry]
    meta: dict[str, Any]

    def file(self, name: str) -> SourceFile:
        try:
            return self.files[name]
        except KeyError:
            raise DataFormatError(self.path, f"no source file named {name!r} in 'files'") from None

    def episode(self, name: str) -> EpisodeEntry:
        """The entry of episode ``name``; a KeyError naming the manifest and its episodes if none.

        A name given as a number (YAML, and so Hydra's override grammar, reads ``13_29`` as the
        integer 1329 and ``1e3`` as a float) gets the hint to quote it, with the episode it was
        most likely meant to be.
        """
        try:
            return self.episodes[str(name)]
        except KeyError:
            hint = ""
            if isinstance(name, (int, float)) and not isinstance(name, bool):
                meant = [e for e in self.episodes if e.replace("_", "") == str(name)]
                quoted = meant[0] if meant else str(name)
                why = f": YAML reads digits joined by _ as one number, so {quoted} became {name!r}" if meant else ""
                hint = (f" (the override was read as the number {name!r}{why}; quote each name, as in "
                        f"""'dataset.episodes=["{quoted}"]')""")
            raise EpisodeNotFound(
                f"episode {str(name)!r} is not in {self.path.name}{hint}; it has: {', '.join(self.episodes)}"
            ) from None


#: The largest manifest read (TSSB's, 75 series with their checksums, is about 40 kB).
MAX_MANIFEST_BYTES = 4 * 1024 * 1024


def load_manifest(name_or_path: str | Path) -> Manifest:
    """Read a manifest by dataset name (``datasets/<name>.yaml``) or by path."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = MANIFEST_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in MANIFEST_DIR.glob("*.yaml"))
        raise FileNotFoundError(f"no dataset manifest {path}; known datasets: {', '.join(known)}")
    from pipeline.safe_read import UnsafeFileError, read_regular_file

    try:
        text = read_regular_file(path, MAX_MANIFEST_BYTES).decode("utf-8")
    except (UnsafeFileError, UnicodeDecodeError) as exc:
        raise DataFormatError(path, f"is not a manifest tumbench reads ({exc}): a manifest is a UTF-8 YAML file "
                              f"of at most {MAX_MANIFEST_BYTES:,} bytes") from None
    try:
        raw = yaml.load(text, Loader=_YAML_LOADER)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        raise DataFormatError(path, f"not valid YAML: {exc}", line=None if line is None else line + 1) from exc
    if not isinstance(raw, dict):
        raise DataFormatError(path, "a manifest must be a mapping with keys name, parser, files, episodes")
    for key in ("name", "parser", "files", "episodes"):
        if key not in raw:
            raise DataFormatError(path, f"missing top-level key {key!r}")
    _check_name(path, raw["name"], "top-level 'name'")
    parser = raw["parser"]
    if not (isinstance(parser, str) and "." in parser and all(part.isidentifier() for part in parser.split("."))):
        raise DataFormatError(path, f"top-level 'parser' is {parser!r}; it must name the dataset's class as "
                              "module.Class (e.g. pipeline.datasets.mocap6.Mocap6)")
    if raw.get("mirror_subdir") is not None:
        _check_name(path, raw["mirror_subdir"], "top-level 'mirror_subdir'")
    shared_hosts = raw.get("redirect_hosts") or []
    files = {}
    for i, f in enumerate(raw["files"]):
        try:
            _check_name(path, f.get("name") if isinstance(f, dict) else None, f"files[{i}].name", nested=True)
            hosts = [*shared_hosts, *(f.get("redirect_hosts") or [])]
            files[f["name"]] = SourceFile(**{**f, "redirect_hosts": hosts})
        except (TypeError, ValueError, KeyError) as exc:
            if isinstance(exc, DataFormatError):
                raise
            raise DataFormatError(path, f"bad entry files[{i}]: {exc}") from exc
    episodes = {}
    for i, e in enumerate(raw["episodes"]):
        e = dict(e)
        # YAML reads 0-0 as a string but 12 as an int: an episode's name is its text either way.
        name = _check_name(path, str(e.pop("name", "")), f"episodes[{i}].name")
        entry = EpisodeEntry(
            name=name,
            frames=e.pop("frames", None),
            labels=e.pop("labels", None),
            poses=tuple(e.pop("poses", ()) or ()),
            extra=e,
        )
        for ref in ([entry.labels] if entry.labels else []) + list(entry.poses):
            if ref.get("file") not in files:
                raise DataFormatError(path, f"episode {name!r} refers to unknown file {ref.get('file')!r}")
        episodes[name] = entry
    meta = {k: v for k, v in raw.items()
            if k not in ("name", "parser", "files", "episodes", "mirror_subdir", "redirect_hosts")}
    return Manifest(
        name=raw["name"], path=path, parser=raw["parser"], mirror_subdir=raw.get("mirror_subdir"),
        files=files, episodes=episodes, meta=meta,
    )
