"""The one type every dataset is parsed into, and the metadata an episode carries to a segmenter.

Episode metadata
----------------
A dataset may attach named values to each episode (:attr:`Episode.metadata`, e.g. TSSB's
window-size hint ``window_size``) and declares their keys in its manifest (top-level
``episode_metadata: {key: what it is}``). A segmenter reads one when its configuration asks for it:
a parameter whose value is the string ``episode:<key>`` (:data:`METADATA_PREFIX`), e.g.
``segmenter.window_size=episode:window_size``, is given that episode's value before the segmenter
is built (:func:`resolve_metadata`), so every episode gets its own and the stage cache keys on the
value used. A segmenter needs no code for it; nothing else in a configuration is rewritten.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Episode:
    """One demonstration: its motion, its per-frame labels and where both came from.

    Parameters
    ----------
    dataset : str
        Name of the dataset manifest the episode comes from (e.g. ``"tum_kitchen"``).
    name : str
        Episode name inside the dataset (e.g. ``"0-0"``).
    fps : float
        Frames per second of both ``motion`` and ``labels``.
    labels : pandas.DataFrame or None
        One row per frame, one column per label stream (TUM Kitchen: ``lefthand``,
        ``righthand``, ``trunk``), index 0..N-1.
    motion : pandas.DataFrame or None
        One row per frame, one named column per spatial variable. TUM Kitchen: the 84
        positions ``BECX, BECY, BECZ, ULWX, ...`` in the original poses.csv column order, in
        millimetres. ``None`` when the motion cannot be had; ``motion_unavailable`` says why.
    motion_unavailable : str or None
        Why ``motion`` is ``None`` (e.g. the source file is not in the mirror).
    provenance : dict
        Checksums of every input file read (``{"files": {name: sha256}}``), the row ranges
        taken, and every rule applied to the data (e.g. a length mismatch trimmed).
    metadata : dict
        Named values the dataset attaches to this episode (JSON scalars, e.g. TSSB's
        ``window_size``), which a segmenter parameter may read (see the module docstring); the
        dataset's manifest declares their keys (``episode_metadata``). Empty by default.
    """

    dataset: str
    name: str
    fps: float
    labels: pd.DataFrame | None
    motion: pd.DataFrame | None = None
    motion_unavailable: str | None = None
    provenance: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        """Number of frames: of the labels when present, else of the motion."""
        if self.labels is not None:
            return len(self.labels)
        if self.motion is not None:
            return len(self.motion)
        return 0

    @property
    def has_motion(self) -> bool:
        return self.motion is not None

    @property
    def X(self) -> np.ndarray:
        """The motion as a float64 array of shape (n_frames, n_variables)."""
        if self.motion is None:
            raise ValueError(
                f"episode {self.dataset}/{self.name} has no motion: {self.motion_unavailable}"
            )
        return self.motion.to_numpy(dtype=np.float64)

    @property
    def checksum(self) -> str:
        """One hash of every input file's checksum, the row ranges and the rules applied (length
        trims, stride): the identity of the data a segmenter sees."""
        import hashlib
        import json

        blob = json.dumps(self.provenance.get("files", {}), sort_keys=True)
        blob += json.dumps(self.provenance.get("rows", {}), sort_keys=True)
        blob += json.dumps(self.provenance.get("rules", []))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


#: A configuration value ``episode:<key>`` stands for the episode's ``metadata[<key>]``.
METADATA_PREFIX = "episode:"


def metadata_references(params: Mapping) -> dict[str, str]:
    """The parameters of ``params`` that name episode metadata: parameter -> metadata key.

    A value refers to metadata when it is a string ``episode:<key>`` (:data:`METADATA_PREFIX`);
    only top-level values are looked at.
    """
    return {name: value[len(METADATA_PREFIX):] for name, value in params.items()
            if isinstance(value, str) and value.startswith(METADATA_PREFIX)}


class MetadataError(ValueError):
    """A parameter names episode metadata that the episode (or its dataset) does not have."""


def resolve_metadata(params: Mapping, episode: Episode, *, key_prefix: str = "segmenter.") -> dict:
    """``params`` with every ``episode:<key>`` value replaced by ``episode.metadata[<key>]``.

    Parameters
    ----------
    params : mapping
        A segmenter's parameters (its resolved configuration).
    episode : Episode
        The episode the segmenter is about to run on.
    key_prefix : str
        Prefix of the parameters' configuration keys, for messages.

    Returns
    -------
    dict
        A new mapping; ``params`` itself is left as it was.

    Raises
    ------
    MetadataError
        A key the episode has no value for, naming the parameter, the episode and the keys it has.
    """
    out = dict(params)
    for name, key in metadata_references(params).items():
        if key not in episode.metadata:
            have = ", ".join(sorted(episode.metadata)) or "none"
            raise MetadataError(
                f"{key_prefix}{name}={METADATA_PREFIX}{key}: episode {episode.dataset}/{episode.name} has no "
                f"metadata {key!r} (it has: {have}); name one of those, or give the parameter a value")
        out[name] = episode.metadata[key]
    return out
