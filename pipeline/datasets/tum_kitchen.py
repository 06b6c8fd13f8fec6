"""TUM Kitchen Data Set: labels from labels_*.csv (or a per-episode labels.csv), motion from BVH
(forward kinematics to the 28 poses.csv joints) or from the original poses.csv."""

from __future__ import annotations

import logging

import pandas as pd

from pipeline.datasets.base import Dataset
from pipeline.episode import Episode
from pipeline.errors import DataFormatError
from pipeline.fetch import FileUnavailable

log = logging.getLogger(__name__)


class TumKitchen(Dataset):
    """The TUM Kitchen episodes of ``datasets/tum_kitchen.yaml``.

    Parameters
    ----------
    max_length_mismatch : int
        Length rule, applied when motion and labels of an episode differ in frame count: if they
        differ by at most this many frames, the longer one loses its trailing frames (both then
        have the labels' or the motion's shorter length) and the trim is recorded in
        ``provenance["rules"]``; a larger difference is an error. The default, 1, covers the one
        frame the 2012 paper counts beyond the label rows for 0-11 and 0-12 (its frame counts are
        recorded as ``provenance["paper_frames"]``; the label rows are authoritative here).
    Other parameters: see :class:`~pipeline.datasets.base.Dataset`.
    """

    def __init__(self, manifest="tum_kitchen", *, max_length_mismatch: int = 1, **kw):
        super().__init__(manifest, **kw)
        self.max_length_mismatch = int(max_length_mismatch)

    # -- parsed files, memoised: several episodes share one concatenated file --------------------
    def _labels_file(self, file_name: str) -> pd.DataFrame:
        key = ("labels", file_name)
        if key not in self._parsed:
            from pipeline.parsers.labels import read_labels_csv

            vocab = self.manifest.meta.get("label_vocabulary")
            streams = tuple(self.manifest.meta.get("label_streams", ("lefthand", "righthand", "trunk")))
            self._parsed[key] = read_labels_csv(self.fetch(file_name), streams=streams, vocabulary=vocab)
        return self._parsed[key]

    def _bvh_file(self, file_name: str):
        key = ("bvh", file_name)
        if key not in self._parsed:
            from pipeline.parsers.bvh import read_bvh

            self._parsed[key] = read_bvh(self.fetch(file_name))
        return self._parsed[key]

    # -- one episode --------------------------------------------------------------------------------
    def _labels(self, name: str) -> tuple[pd.DataFrame, dict]:
        entry = self.manifest.episode(name)
        ref = entry.labels
        df = self._labels_file(ref["file"])
        start, stop = ref.get("rows") or (0, len(df))
        path = self.manifest.path
        if stop > len(df):
            raise DataFormatError(
                self.fetch(ref["file"]),
                f"episode {name} needs data rows [{start}, {stop}) but the file has {len(df)} rows "
                f"(truncated download? delete it from {self.cache_dir} and fetch again)",
            )
        block = df.iloc[start:stop].reset_index(drop=True)
        inst = block["instance"].to_numpy()
        # The manifest's row range must be exactly one block where `instance` counts 0, 1, 2, ...
        if len(inst) == 0 or inst[0] != 0 or (inst != range(len(inst))).any() or (stop < len(df) and df["instance"].iat[stop] != 0):
            raise DataFormatError(
                path, f"episode {name}: rows [{start}, {stop}) of {ref['file']} are not one episode "
                "(the 'instance' column must run 0, 1, 2, ... and restart at 0 right after); fix the "
                "manifest's row range",
            )
        if entry.frames is not None and len(block) != entry.frames:
            raise DataFormatError(path, f"episode {name}: manifest says {entry.frames} frames, rows give {len(block)}")
        labels = block.drop(columns=["instance"])
        return labels, {"file": ref["file"], "rows": [int(start), int(stop)]}

    def _motion(self, name: str) -> tuple[pd.DataFrame | None, str | None, dict | None]:
        """The first poses source that can be had, or (None, why none could)."""
        reasons = []
        for ref in self.manifest.episode(name).poses:
            file_name = ref["file"]
            try:
                path = self.fetch(file_name)
            except FileUnavailable as exc:
                # Absent from the mirror: the episode has labels only. A file that is there but
                # damaged (or cannot be downloaded) is not "no motion": it propagates, and the
                # episode is a data_error with the reason.
                reasons.append(_short_reason(file_name, exc))
                continue
            rows = ref.get("rows")
            if file_name.endswith(".bvh"):
                from pipeline.parsers.bvh import bvh_to_poses

                motion = bvh_to_poses(self._bvh_file(file_name), rows=tuple(rows) if rows else None)
            else:
                from pipeline.parsers.poses_csv import read_poses_csv

                motion = read_poses_csv(path, rows=tuple(rows) if rows else None)
            return motion.reset_index(drop=True), None, {"file": file_name, "rows": rows or [0, len(motion)]}
        return None, "; ".join(reasons) or "the manifest lists no poses source", None

    def load(self, name: str) -> Episode:
        """Fetch, verify and parse one episode. Motion that cannot be had leaves ``motion=None``
        with the reason in ``motion_unavailable``; labels that cannot be had are an error."""
        name = str(name)
        entry = self.manifest.episode(name)
        labels, lab_src = self._labels(name)
        motion, why, mot_src = self._motion(name)
        prov: dict = {
            "dataset": self.name,
            "manifest": self.manifest.path.name,
            "files": {lab_src["file"]: self.file_checksum(lab_src["file"])},
            "rows": {"labels": lab_src},
            "rules": [],
        }
        if "paper_frames" in entry.extra:
            prov["paper_frames"] = int(entry.extra["paper_frames"])
            if prov["paper_frames"] != len(labels):
                prov["rules"].append(
                    f"the paper counts {prov['paper_frames']} frames, the labels have {len(labels)}: "
                    "the label rows are used"
                )
        if motion is not None:
            prov["files"][mot_src["file"]] = self.file_checksum(mot_src["file"])
            prov["rows"]["motion"] = mot_src
            labels, motion = self._apply_length_rule(name, labels, motion, prov)
        return Episode(dataset=self.name, name=name, fps=self.fps, labels=labels, motion=motion,
                       motion_unavailable=why, provenance=prov)

    def _apply_length_rule(self, name, labels, motion, prov):
        diff = len(motion) - len(labels)
        if diff == 0:
            return labels, motion
        if abs(diff) > self.max_length_mismatch:
            raise DataFormatError(
                self.manifest.path,
                f"episode {name}: motion has {len(motion)} frames, labels {len(labels)}; more than "
                f"dataset.max_length_mismatch={self.max_length_mismatch} apart: check the row ranges",
            )
        n = min(len(motion), len(labels))
        longer = "motion" if diff > 0 else "labels"
        prov["rules"].append(f"length rule: {longer} had {abs(diff)} trailing frame(s) more; trimmed to {n}")
        return labels.iloc[:n].reset_index(drop=True), motion.iloc[:n].reset_index(drop=True)


def _short_reason(file_name: str, exc: Exception) -> str:
    """One line for tables; the full message (paths looked at, URL, how to fix) goes to the log."""
    from pipeline.fetch import FileUnavailable

    log.debug("%s", exc)
    if isinstance(exc, FileUnavailable):
        return f"{file_name} is not in the data mirror (without a mirror it is downloaded from its pinned URL)"
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return f"{file_name} could not be fetched: {first}"
