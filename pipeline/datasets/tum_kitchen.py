"""TUM Kitchen Data Set: labels from labels_*.csv (or a per-episode labels.csv), motion from a BVH
file, a headerless BVH motion file with a reference skeleton (forward kinematics to the 28
poses.csv joints, or joint angles), or the original poses.csv."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.datasets.base import Dataset
from pipeline.episode import Episode
from pipeline.errors import DataFormatError, FetchError
from pipeline.fetch import FileUnavailable

log = logging.getLogger(__name__)


class TumKitchen(Dataset):
    """The TUM Kitchen episodes of ``datasets/tum_kitchen.yaml``.

    Motion comes from the first of an episode's ``poses`` sources that can be had: a full BVH file
    (its own HIERARCHY), a headerless motion file (the manifest's ``headerless_motion`` names the
    BVH whose hierarchy its columns follow), or an original poses.csv.

    Parameters
    ----------
    max_length_mismatch : int
        Length rule, applied when motion and labels of an episode differ in frame count: if they
        differ by at most this many frames, the longer one loses its trailing frames (both then
        have the labels' or the motion's shorter length) and the trim is recorded in
        ``provenance["rules"]``; a larger difference is an error. The default, 1, covers the one
        frame the 2012 paper counts beyond the label rows for 0-11 and 0-12 (its frame counts are
        recorded as ``provenance["paper_frames"]``; the label rows are authoritative here).
    representation : {"positions", "angles"}
        ``positions`` (the paper's): the 84 global joint positions (28 joints x XYZ, mm) by forward
        kinematics. ``angles``: the root position and the 84 rotation channels as the file has
        them, each rotation channel unwrapped along the episode (see
        :func:`pipeline.parsers.bvh.bvh_to_angles`); no forward kinematics, no bone offsets.
    skeleton : str, optional
        Whose bone offsets the forward kinematics of a headerless motion file uses: a file name
        of the manifest (a pinned BVH file), or the path of a local BVH file whose hierarchy has
        the same joints and channels. ``None``: the hierarchy the manifest names for the file.
        A full BVH file always uses its own header. Recorded in each episode's provenance.
    cross_check : bool
        When an episode has a second poses source that can be had, compare its channel values
        with the first one's (to the precision of the printed numbers, see
        :func:`first_difference`) and raise a DataFormatError naming the first difference. Without
        a mirror this downloads the further source (0-0: poses_train.bvh) even when it is the only
        episode selected; a source that cannot be had is noted in provenance, not an error.
    local_files : dict of str to path, optional
        A user's own copy of a manifest file: ``{file name: local path}``. The local file is read
        in place instead of the pinned download. If its checksum differs from the manifest's, a
        warning says so and the episode's provenance records ``unverified`` with the file's actual
        sha256 (shown in the report and tagged on the MLflow runs).
    Other parameters: see :class:`~pipeline.datasets.base.Dataset`.
    """

    REPRESENTATIONS = ("positions", "angles")

    def __init__(self, manifest="tum_kitchen", *, max_length_mismatch: int = 1, representation: str = "positions",
                 skeleton: str | None = None, cross_check: bool = True, local_files=None, **kw):
        super().__init__(manifest, **kw)
        self.max_length_mismatch = int(max_length_mismatch)
        if representation not in self.REPRESENTATIONS:
            raise ValueError(f"dataset.representation must be one of {', '.join(self.REPRESENTATIONS)}, "
                             f"got {representation!r}")
        self.representation = representation
        self.skeleton = None if skeleton in (None, "") else str(skeleton)
        if self.skeleton and self.skeleton not in self.manifest.files and not Path(self.skeleton).expanduser().is_file():
            raise ValueError(f"dataset.skeleton={self.skeleton!r} is neither a file of {self.manifest.path.name} "
                             "nor an existing BVH file")
        self.cross_check = bool(cross_check)
        self.local_files = {str(k): Path(v).expanduser() for k, v in dict(local_files or {}).items()}
        for file_name in self.local_files:
            self.manifest.file(file_name)  # an unknown name fails here, before any work
        self._unverified: dict[str, str] = {}
        self._local_sha256: dict[str, str] = {}

    # -- a user's own copy of a manifest file ------------------------------------------------------
    def fetch(self, file_name: str) -> Path:
        """The verified path of a manifest file, or the user's own copy (``local_files``) as it is."""
        local = self.local_files.get(file_name)
        if local is None:
            return super().fetch(file_name)
        if not local.is_file():
            raise FetchError(f"dataset.local_files.{file_name}: no such file {local}; fix the path or remove "
                             "the entry to use the pinned download")
        if file_name not in self._local_sha256:
            from pipeline.fetch import git_blob_id, sha256_file
            from pipeline.parsers.text import check_text_file_size

            check_text_file_size(local)  # every TUM file is text: a huge one is refused before it is hashed

            src = self.manifest.file(file_name)
            actual = sha256_file(local)
            self._local_sha256[file_name] = actual
            matches = (src.sha256.lower() == actual) if src.sha256 else (src.git_blob.lower() == git_blob_id(local))
            if not matches:
                self._unverified[file_name] = actual
                expected = f"sha256 {src.sha256}" if src.sha256 else f"git blob id {src.git_blob}"
                log.warning("UNVERIFIED INPUT: %s is read from the local copy %s (sha256 %s), which is not the "
                            "pinned file (%s from %s); every report and MLflow run of this data says so",
                            file_name, local, actual, expected, src.url)
        return local

    def file_checksum(self, file_name: str) -> str:
        if file_name in self.local_files and file_name in self._local_sha256:
            return f"sha256:{self._local_sha256[file_name]}"
        return super().file_checksum(file_name)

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

    def headerless_hierarchy(self, file_name: str) -> str | None:
        """The manifest file whose hierarchy the columns of ``file_name`` follow, or None if it has a header."""
        entry = (self.manifest.meta.get("headerless_motion") or {}).get(file_name)
        if entry is None:
            return None
        hierarchy = entry.get("hierarchy") if isinstance(entry, dict) else None
        if not hierarchy:
            raise DataFormatError(self.manifest.path, f"headerless_motion.{file_name} names no 'hierarchy' "
                                  "(the BVH file whose channels its columns follow)")
        self.manifest.file(hierarchy)
        return str(hierarchy)

    def _skeleton(self, hierarchy_file: str):
        """(BvhMotion whose offsets FK uses, its description, (file key, checksum) for provenance)."""
        layout = self._bvh_file(hierarchy_file)
        choice = self.skeleton or hierarchy_file
        key = ("skeleton", choice)
        if key not in self._parsed:
            if choice in self.manifest.files:
                skeleton = self._bvh_file(choice)
                identity = (choice, self.file_checksum(choice))
            else:
                from pipeline.fetch import sha256_file
                from pipeline.parsers.bvh import read_bvh

                path = Path(choice).expanduser()
                if not path.is_file():
                    raise FetchError(f"dataset.skeleton={choice!r} is neither a file of {self.manifest.path.name} "
                                     f"({', '.join(n for n in self.manifest.files if n.endswith('.bvh'))}) "
                                     "nor an existing BVH file")
                skeleton = read_bvh(path)
                identity = (str(path), f"sha256:{sha256_file(path)}")
            label = f"{identity[0]} ({'local file, ' if identity[0] not in self.manifest.files else ''}{identity[1]})"
            if skeleton.names != layout.names or skeleton.channels != layout.channels:
                raise DataFormatError(skeleton.path, f"dataset.skeleton: this hierarchy's joints or channels differ "
                                      f"from those of {hierarchy_file}, which the motion columns follow; a skeleton "
                                      "may change bone offsets only")
            self._parsed[key] = (skeleton, label, identity)
        return self._parsed[key]

    def _motion_channels(self, file_name: str):
        """(BvhMotion with the file's frames, skeleton description, skeleton (file, checksum) or None)
        of a full or headerless BVH file.

        For ``representation=angles`` the offsets are never used, so no skeleton is named.
        """
        hierarchy = self.headerless_hierarchy(file_name)
        if hierarchy is None:
            return self._bvh_file(file_name), f"{file_name} (its own header)", None
        key = ("headerless", file_name)
        if key not in self._parsed:
            from pipeline.parsers.bvh_motion import read_bvh_motion

            layout = self._bvh_file(hierarchy)
            self._parsed[key] = read_bvh_motion(self.fetch(file_name), layout.n_channels)
        table = self._parsed[key]
        from pipeline.parsers.bvh import with_frames

        if self.representation == "angles":
            return with_frames(self._bvh_file(hierarchy), table.frames, table.path), None, None
        skeleton, label, identity = self._skeleton(hierarchy)
        return with_frames(skeleton, table.frames, table.path), label, identity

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
                f"(truncated download? delete it from {self.download_dir} and fetch again)",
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

    def _available_sources(self, name: str):
        """Each poses source of the episode with its local path, or the reason it cannot be had."""
        for ref in self.manifest.episode(name).poses:
            try:
                yield ref, self.fetch(ref["file"]), None
            except FileUnavailable as exc:
                # Absent from the mirror: the episode has labels only (or another source serves).
                # A file that is there but damaged, or cannot be downloaded, is not "no motion":
                # it propagates, and the episode is a data_error with the reason.
                yield ref, None, _short_reason(ref["file"], exc)

    def _read_source(self, ref: dict, path: Path):
        """(motion DataFrame, raw channel frames or None, source record) of one poses source."""
        file_name, rows = ref["file"], ref.get("rows")
        rows = tuple(rows) if rows else None
        if file_name.endswith(".bvh"):
            from pipeline.parsers.bvh import bvh_to_angles, bvh_to_poses
            from pipeline.parsers.text import check_rows

            motion, skeleton, skeleton_file = self._motion_channels(file_name)
            start, stop = check_rows(path, rows, motion.n_frames, what="frames")
            if self.representation == "angles":
                frame = bvh_to_angles(motion, (start, stop))
            else:
                frame = bvh_to_poses(motion, (start, stop))
            source = {"file": file_name, "rows": [start, stop],
                      "format": "bvh" if self.headerless_hierarchy(file_name) is None else "headerless_bvh_motion",
                      "skeleton": skeleton if self.representation == "positions" else None}
            if skeleton_file is not None:  # the offsets are an input too: part of the data checksum
                source["skeleton_file"] = list(skeleton_file)
            table = self._parsed.get(("headerless", file_name))
            if table is not None and table.index_column is not None:
                source["dropped"] = f"a leading frame-index column (counting from {table.index_column})"
            return frame, motion.frames[start:stop], source
        if self.representation == "angles":
            raise DataFormatError(path, "dataset.representation=angles needs a BVH source (joint angles); "
                                  f"{file_name} holds positions only")
        from pipeline.parsers.poses_csv import read_poses_csv

        frame = read_poses_csv(path, rows=rows)
        return frame, None, {"file": file_name, "rows": list(rows) if rows else [0, len(frame)],
                             "format": "poses_csv", "skeleton": None}

    def _motion(self, name: str) -> tuple[pd.DataFrame | None, str | None, dict | None]:
        """The first poses source that can be had, or (None, why none could); cross-checked
        against every further source that can be had."""
        reasons = []
        first = None
        checks = []
        for ref, path, why in self._available_sources(name):
            if path is None:
                reasons.append(why)
                if first is not None:
                    checks.append(f"not compared with {ref['file']}: {why}")
                continue
            if first is None:
                first = self._read_source(ref, path)
                if not self.cross_check:
                    break
                continue
            other = self._read_source(ref, path)
            checks.append(self._cross_check(name, first, other))
        if first is None:
            return None, "; ".join(reasons) or "the manifest lists no poses source", None
        frame, _, source = first
        if checks:
            source = {**source, "cross_check": checks}
        return frame.reset_index(drop=True), None, source

    def _cross_check(self, name: str, first, other) -> str:
        (_, a, src_a), (_, b, src_b) = first, other
        what = f"{src_a['file']} rows {src_a['rows']} and {src_b['file']} rows {src_b['rows']}"
        if a is None or b is None:
            return f"not compared: {what} are not both channel files"
        if a.shape != b.shape:
            raise DataFormatError(self.fetch(src_b["file"]), f"episode {name}: two sources disagree: {what} have "
                                  f"{a.shape} and {b.shape} values; one of the row ranges or files is wrong")
        where = first_difference(a, b)
        if where is not None:
            frame, column = where
            motion = self._motion_channels(src_a["file"])[0]
            channel = _channel_name(motion, column)
            raise DataFormatError(
                self.fetch(src_b["file"]),
                f"episode {name}: two sources disagree: {what} first differ at frame {frame} of the episode "
                f"(row {src_a['rows'][0] + frame} of {src_a['file']}, row {src_b['rows'][0] + frame} of "
                f"{src_b['file']}), channel {column + 1} ({channel}): {a[frame, column]!r} vs "
                f"{b[frame, column]!r}. They must be the same motion to the precision of the printed numbers: "
                "one file or one row range is wrong (check the manifest, or disable with dataset.cross_check=false)",
            )
        return f"agrees with {src_b['file']} rows {src_b['rows']} to print precision ({a.size} values)"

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
            if mot_src.get("skeleton_file"):
                skeleton_key, skeleton_checksum = mot_src["skeleton_file"]
                prov["files"][skeleton_key] = skeleton_checksum
            prov["rows"]["motion"] = {"file": mot_src["file"], "rows": mot_src["rows"]}
            prov["motion_source"] = mot_src
            prov["representation"] = self.representation
            if self.representation != "positions":
                prov["rules"].append("representation angles: root position and rotation channels, each rotation "
                                     "channel unwrapped (period 360 degrees) along the episode")
            if mot_src.get("dropped"):
                prov["rules"].append(f"{mot_src['file']}: {mot_src['dropped']} was dropped")
            if mot_src.get("skeleton") and mot_src["format"] == "headerless_bvh_motion" and entry.extra.get("subject"):
                prov["rules"].append(f"bone offsets from {mot_src['skeleton']}, but this episode was performed by "
                                     f"{entry.extra['subject']}: segment lengths are not this subject's")
            labels, motion = self._apply_length_rule(name, labels, motion, prov)
        else:  # where it would have come from (not part of the data checksum: nothing was read)
            prov["motion_sources_tried"] = [
                f"{ref['file']}[{ref['rows'][0]}:{ref['rows'][1]}]" if ref.get("rows") else ref["file"]
                for ref in entry.poses]
        unverified = {f: f"sha256:{self._unverified[f]}" for f in prov["files"] if f in self._unverified}
        if unverified:
            prov["unverified"] = unverified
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


#: Two printings of one value agree when they differ by at most one unit in the 6th significant
#: digit (two half-unit roundings of ``%g``, the BVH writers' format) or by 1e-6 (six decimals of
#: a fixed-point printing), whichever is larger.
PRINT_RTOL = 1e-5
PRINT_ATOL = 1e-6


def first_difference(a, b) -> tuple[int, int] | None:
    """(frame, column) of the first value where ``a`` and ``b`` disagree beyond print precision.

    ``|a - b| <= PRINT_RTOL * max(|a|, |b|) + PRINT_ATOL``; row-major order, so the earliest frame.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    close = np.abs(a - b) <= PRINT_RTOL * np.maximum(np.abs(a), np.abs(b)) + PRINT_ATOL
    if close.all():
        return None
    frame, column = np.argwhere(~close)[0]
    return int(frame), int(column)


def _channel_name(motion, column: int) -> str:
    for joint, name in enumerate(motion.names):
        cols = motion.channel_columns(joint)
        if column in cols:
            return f"{name} {motion.channels[joint][cols.index(column)]}"
    return f"column {column + 1}"


def _short_reason(file_name: str, exc: Exception) -> str:
    """One line for tables; the full message (paths looked at, URL, how to fix) goes to the log."""
    from pipeline.fetch import FileUnavailable

    log.debug("%s", exc)
    if isinstance(exc, FileUnavailable):
        return f"{file_name} is not in the data mirror (without a mirror it is downloaded from its pinned URL)"
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return f"{file_name} could not be fetched: {first}"
