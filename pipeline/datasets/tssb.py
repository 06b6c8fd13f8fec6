"""TSSB, the Time Series Segmentation Benchmark (Ermshaus, Schaefer & Leser, Data Mining and
Knowledge Discovery 37, 2023): 75 univariate series with their change points and a window-size
hint each. Read from the benchmark's own text files (see ``datasets/tssb.yaml``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.datasets.base import Dataset
from pipeline.episode import Episode
from pipeline.errors import DataFormatError
from pipeline.parsers.tssb import SeriesDescription, check_change_points, parse_description, parse_series


class TSSB(Dataset):
    """The series of ``datasets/tssb.yaml``, one episode each.

    Each episode has ``motion`` with one column, ``value`` (the series: ``X`` is n x 1), and
    ``labels`` with one column, ``segment``: the index (0, 1, 2, ...) of the reference segment
    each value belongs to, cut at the change points of ``desc.txt`` (one annotator). Reference
    segments are the maximal runs of one index, so the last segment ends at the series' end
    without a change point there (the evaluation's segments have implicit ends).

    What differs from the motion data sets: the frame rate is 1 (one sample per step: lengths,
    margins and tolerances are in samples); there is one label stream (``segment``); a segment
    may be short, so ``experiment=tssb`` keeps every reference segment
    (``matching.min_reference_length=1``).

    ``metadata`` (:attr:`~pipeline.episode.Episode.metadata`): ``window_size`` (desc.txt's hint),
    ``n_segments`` and ``n_change_points`` (of the reference, for the "known number of segments"
    setting).

    Parameters
    ----------
    manifest : str or path
        Dataset name or manifest path (default ``"tssb"``).
    Other parameters: see :class:`~pipeline.datasets.base.Dataset`.
    """

    def __init__(self, manifest="tssb", *, reference_streams: str = "segment", **kw):
        super().__init__(manifest, reference_streams=reference_streams, **kw)

    @property
    def desc_file(self) -> str:
        """The description file's name in the manifest (``desc_file``)."""
        return str(self.manifest.meta.get("desc_file", "datasets/desc.txt"))

    def descriptions(self) -> dict[str, SeriesDescription]:
        """desc.txt parsed (once per dataset object), by series name."""
        key = ("desc", self.desc_file)
        if key not in self._parsed:
            self._parsed[key] = parse_description(self.fetch(self.desc_file))
        return self._parsed[key]

    def load(self, name: str) -> Episode:
        """Fetch, verify and parse one series and its line of desc.txt.

        Raises
        ------
        DataFormatError
            The episode names no series file of the manifest, desc.txt has no line for it, a value
            or change point is bad (file and line), or the manifest's ``frames`` / ``n_segments``
            disagree with the files.
        """
        name = str(name)
        entry = self.manifest.episode(name)
        series_file = entry.extra.get("series")
        if not isinstance(series_file, str):
            raise DataFormatError(self.manifest.path, f"episode {name!r} has no 'series' (the name of its series "
                                  "file among 'files'); add one")
        self.manifest.file(series_file)  # a name outside 'files' is an error naming the manifest
        descriptions = self.descriptions()
        desc_path = self.fetch(self.desc_file)
        if name not in descriptions:
            raise DataFormatError(desc_path, f"no line describes series {name!r} (its window size and change "
                                  "points); the manifest and this file disagree: is this the right desc.txt?")
        desc = descriptions[name]
        values = parse_series(self.fetch(series_file))
        n = len(values)
        check_change_points(desc_path, desc, n, series_file)
        if entry.frames is not None and n != entry.frames:
            raise DataFormatError(self.manifest.path, f"episode {name}: manifest says {entry.frames} values, "
                                  f"{series_file} has {n}")
        n_segments = entry.extra.get("n_segments")
        if n_segments is not None and n_segments != len(desc.change_points) + 1:
            raise DataFormatError(self.manifest.path, f"episode {name}: manifest says {n_segments} segments, "
                                  f"desc.txt line {desc.line} gives {len(desc.change_points) + 1}")
        edges = np.array([0, *desc.change_points, n])
        segment = np.repeat(np.arange(len(edges) - 1), np.diff(edges))
        metadata = {"window_size": desc.window_size, "n_segments": len(desc.change_points) + 1,
                    "n_change_points": len(desc.change_points)}
        prov = {
            "dataset": self.name,
            "manifest": self.manifest.path.name,
            "files": {f: self.file_checksum(f) for f in (series_file, self.desc_file)},
            "rows": {"desc": {"file": self.desc_file, "line": desc.line}},
            "change_points": list(desc.change_points),
            "metadata": metadata,
            "rules": [],
        }
        return Episode(dataset=self.name, name=name, fps=self.fps, labels=pd.DataFrame({"segment": segment}),
                       motion=pd.DataFrame({"value": values}), provenance=prov, metadata=metadata)
