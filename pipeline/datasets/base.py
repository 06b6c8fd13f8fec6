"""The dataset interface: a manifest, a cache, an optional mirror, and ``load(name) -> Episode``."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

from pipeline import PROJECT_ROOT, renamed
from pipeline.episode import Episode
from pipeline.fetch import DEFAULT_DEADLINE_S
from pipeline.manifest import Manifest, load_manifest

#: Environment variable naming a local mirror directory used instead of the network.
MIRROR_ENV = "TUMBENCH_DATA_MIRROR"


def check_download_deadline(value) -> None:
    """``dataset.download_deadline_s`` is a finite number of seconds > 0, or None (no limit)."""
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                              or not math.isfinite(value) or value <= 0):
        raise ValueError(f"dataset.download_deadline_s must be a number of seconds > 0, or null (no limit), "
                         f"got {value!r}")


class Dataset:
    """Base class of every dataset.

    Parameters
    ----------
    manifest : str or path
        Dataset name (``datasets/<name>.yaml``) or a manifest path.
    mirror : path, None or False
        A local directory holding the source files, used instead of the network (with the same
        verification). None: the ``TUMBENCH_DATA_MIRROR`` environment variable, if set. False: no
        mirror, whatever the environment. The file
        ``name`` is looked up as ``<mirror>/<mirror_subdir>/<name>``, then ``<mirror>/<name>``.
    download_dir : path, optional
        Where downloads go; defaults to ``datasets/cache/<dataset>/`` in the project.
    cache_dir : path, optional
        The old name of ``download_dir`` (renamed: the top-level ``cache_dir`` is the stage
        cache); a value given here is used as ``download_dir``, with a FutureWarning.
    progress : bool
        Show download progress bars.
    download_deadline_s : float or None
        The longest one source file's download may take in all, retries included (a server that
        drips a byte at a time is cut off); None: no limit.
    reference_streams : str
        The label streams that define reference segments for this dataset (see
        :func:`evaluation.segments.reference_segments`).
    episodes : list of str, optional
        The episodes to run (default: every episode of the manifest).
    stride : int
        Keep every ``stride``-th frame of motion and labels (the frame rate drops by the same
        factor; recorded in provenance). 1 keeps every frame.

    Notes
    -----
    Subclasses implement :meth:`load`; the harness calls :meth:`get`, which applies the options
    every dataset shares.
    """

    def __init__(self, manifest, *, mirror=None, download_dir=None, progress: bool = True,
                 reference_streams: str = "union", episodes=None, stride: int = 1,
                 download_deadline_s: float | None = DEFAULT_DEADLINE_S, cache_dir=renamed.RENAMED, **options):
        self.manifest: Manifest = manifest if isinstance(manifest, Manifest) else load_manifest(manifest)
        if mirror is False:
            mirror = None
        elif mirror in (None, ""):
            mirror = os.environ.get(MIRROR_ENV) or None
        self.mirror = Path(mirror).expanduser().resolve() if mirror else None
        ((old, new, former),) = renamed.DATASET_RENAMES
        download_dir, message = renamed.resolve(type(self).__name__, old, cache_dir, new, download_dir, None,
                                                key_prefix="dataset.", former_default=former)
        if message:  # shown before any work: validation builds the dataset first
            warnings.warn(message, FutureWarning, stacklevel=2)
        self.download_dir = (Path(download_dir) if download_dir
                             else PROJECT_ROOT / "datasets" / "cache" / self.manifest.name)
        self.progress = progress
        check_download_deadline(download_deadline_s)
        self.download_deadline_s = download_deadline_s
        self.reference_streams = reference_streams
        if episodes is not None and len(episodes) == 0:
            raise ValueError("dataset.episodes is empty: it selects no episode; list the episodes, or give "
                             "null (None) for all of them")
        self.selected = [str(e) for e in episodes] if episodes is not None else list(self.manifest.episodes)
        if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
            raise ValueError(f"dataset.stride must be an integer >= 1, got {stride!r}")
        self.stride = stride
        #: Parsed whole source files, memoised by subclasses: several episodes share one file.
        self._parsed: dict = {}
        #: Checksums of each source file as verified by :meth:`fetch` (what provenance records).
        self._verified: dict[str, dict] = {}
        self.options = options
        for e in episodes or ():
            self.manifest.episode(e)  # unknown names fail here, before any work (as given: 13_29 read as 1329)

    @property
    def name(self) -> str:
        return self.manifest.name

    @property
    def fps(self) -> float:
        return float(self.manifest.meta["fps"])

    def episode_names(self) -> list[str]:
        """The selected episodes, in manifest order of selection."""
        return list(self.selected)

    def fetch(self, file_name: str) -> Path:
        """The verified local path of one source file (mirror, cache, or a fresh download)."""
        from pipeline.fetch import fetch_verified

        path, sums = fetch_verified(self.manifest.file(file_name), cache_dir=self.download_dir, mirror=self.mirror,
                                    mirror_subdir=self.manifest.mirror_subdir, progress=self.progress,
                                    deadline=self.download_deadline_s)
        self._verified[file_name] = sums
        return path

    def file_checksum(self, file_name: str) -> str:
        """The identity of a source file for provenance, ``sha256:<hex>``: the sha256 measured when
        this run fetched the file (every fetch hashes it; no record stands in for a measurement),
        not the value the manifest pins."""
        if file_name not in self._verified:
            self.fetch(file_name)
        return f"sha256:{self._verified[file_name]['sha256']}"

    def load(self, name: str) -> Episode:  # pragma: no cover - abstract
        raise NotImplementedError

    def get(self, name: str) -> Episode:
        """:meth:`load`, then the options every dataset shares (``stride``).

        Running out of memory is a :class:`MemoryError` naming the episode and the files its
        manifest entry reads (Python's own has no message).
        """
        try:
            return downsample(self.load(name), self.stride)
        except MemoryError as exc:
            entry = self.manifest.episode(name)
            files = dict.fromkeys(ref["file"] for ref in [entry.labels, *entry.poses] if ref and ref.get("file"))
            raise MemoryError(f"out of memory loading episode {name} of {self.name} (its files: "
                              f"{', '.join(files) or 'none listed'}){': ' + str(exc) if str(exc) else ''}; free "
                              "memory, or check that these are the right files") from None

    def __iter__(self):
        for name in self.selected:
            yield self.get(name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, mirror={str(self.mirror) if self.mirror else None!r})"


def downsample(episode: Episode, stride: int) -> Episode:
    """Every ``stride``-th frame of motion and labels, at ``fps / stride``; the rule is recorded."""
    if stride == 1:
        return episode
    from dataclasses import replace

    def take(df):
        return None if df is None else df.iloc[::stride].reset_index(drop=True)

    n_before = episode.n_frames
    prov = {**episode.provenance, "rules": list(episode.provenance.get("rules", [])), "stride": stride}
    labels, motion = take(episode.labels), take(episode.motion)
    prov["rules"].append(f"stride {stride}: every {stride}th frame kept ({n_before} -> "
                         f"{len(labels) if labels is not None else len(motion)} frames, "
                         f"{episode.fps:g} -> {episode.fps / stride:g} fps)")
    return replace(episode, labels=labels, motion=motion, fps=episode.fps / stride, provenance=prov)
