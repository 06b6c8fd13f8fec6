"""CMU mocap6 (Fox et al. 2014): 6 exercise sequences, 12 joint angles at 10 fps, one action label
per time step. Read from the bnpy CSV export (see ``datasets/mocap6.yaml``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.datasets.base import Dataset
from pipeline.episode import Episode
from pipeline.errors import DataFormatError
from pipeline.parsers.text import check_rows, last_line_hint, parse_float_table, read_lines, split_fields

#: The two key columns that start every per-time-step CSV of the bnpy export.
KEY_COLUMNS = ("seq_id", "tstep_id")


class Mocap6(Dataset):
    """The six mocap6 sequences of ``datasets/mocap6.yaml``.

    Each episode has ``labels`` with one column, ``action`` (one of the 12 exercise names), and
    ``motion`` with the 12 joint-angle channels named as in the file header (``root.ty``,
    ``lowerback.rx``, ...). Ground-truth segments are the maximal runs of one action.

    Parameters
    ----------
    manifest : str or path
        Dataset name or manifest path (default ``"mocap6"``).
    Other parameters: see :class:`~pipeline.datasets.base.Dataset`.
    """

    def __init__(self, manifest="mocap6", *, reference_streams: str = "action", **kw):
        super().__init__(manifest, reference_streams=reference_streams, **kw)

    # -- whole files, memoised: every episode is a block of rows of the same three files ---------
    def _sensor_table(self, file_name: str) -> np.ndarray:
        """(rows, 2 + 12) float array: seq_id, tstep_id, then the channels of the manifest."""
        key = ("sensor", file_name)
        if key not in self._parsed:
            path = self.fetch(file_name)
            lines = read_lines(path)
            channels = list(self.manifest.meta["channels"])
            _check_header(path, lines, [*KEY_COLUMNS, *channels])
            self._parsed[key] = parse_float_table(
                path, lines[1:], first_line=2, n_fields=len(channels) + 2, delimiter=",",
                column_names=[*KEY_COLUMNS, *channels], n_file_lines=len(lines),
            )
        return self._parsed[key]

    def _actions_table(self, file_name: str) -> tuple[np.ndarray, np.ndarray]:
        """(keys of shape (rows, 2) int, action names of shape (rows,) object)."""
        key = ("actions", file_name)
        if key not in self._parsed:
            path = self.fetch(file_name)
            lines = read_lines(path)
            _check_header(path, lines, [*KEY_COLUMNS, "action_name"])
            vocabulary = set(self.manifest.meta["label_vocabulary"]["action"])
            keys = np.empty((len(lines) - 1, 2), dtype=np.int64)
            actions = np.empty(len(lines) - 1, dtype=object)
            for offset, line in enumerate(lines[1:]):
                line_no = offset + 2
                fields = split_fields(line, ",")
                if len(fields) != 3:
                    raise DataFormatError(
                        path, f"expected 3 values (seq_id, tstep_id, action_name), found {len(fields)}."
                        + last_line_hint(line_no, len(lines)), line=line_no)
                for k, column in enumerate(KEY_COLUMNS):
                    try:
                        keys[offset, k] = int(fields[k])
                    except ValueError:
                        raise DataFormatError(path, f"{fields[k]!r} is not an integer", line=line_no,
                                              column=column) from None
                if fields[2] not in vocabulary:
                    raise DataFormatError(
                        path, f"unknown action {fields[2]!r}; the manifest's vocabulary is "
                        f"{sorted(vocabulary)}", line=line_no, column="action_name")
                actions[offset] = fields[2]
            self._parsed[key] = (keys, actions)
        return self._parsed[key]

    def _sequence_names(self, file_name: str = "metadata_per_seq.csv") -> dict[int, str]:
        """seq_id -> CMU file name (``13_29``, ...) from metadata_per_seq.csv."""
        key = ("metadata", file_name)
        if key not in self._parsed:
            path = self.fetch(file_name)
            try:
                frame = pd.read_csv(path, dtype={"file_name": str})
            except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
                raise DataFormatError(path, f"not a readable CSV table ({exc}); download it again "
                                      "(or restore it from the mirror)") from exc
            missing = {"seq_id", "file_name"} - set(frame.columns)
            if missing:
                raise DataFormatError(path, f"missing column(s) {sorted(missing)}; have {list(frame.columns)}",
                                      line=1)
            self._parsed[key] = dict(zip(frame["seq_id"].astype(int), frame["file_name"]))
        return self._parsed[key]

    # -- one episode --------------------------------------------------------------------------------
    def load(self, name: str) -> Episode:
        """Fetch, verify and parse one sequence.

        Raises
        ------
        DataFormatError
            When the manifest's rows are not exactly the sequence's block in a file, the episode
            name does not match metadata_per_seq.csv, or labels and motion differ in length.
        """
        name = str(name)
        entry = self.manifest.episode(name)
        seq_id = int(entry.extra["seq_id"])
        known = self._sequence_names()
        if known.get(seq_id) != name:
            raise DataFormatError(
                self.manifest.path, f"episode {name!r} has seq_id {seq_id}, which metadata_per_seq.csv "
                f"names {known.get(seq_id)!r}; fix the episode's name or seq_id")

        lab_ref = entry.labels
        keys, actions = self._actions_table(lab_ref["file"])
        lab_rows = self._sequence_rows(name, seq_id, lab_ref, keys)
        labels = pd.DataFrame({"action": pd.Series(actions[slice(*lab_rows)], dtype=object)})

        (mot_ref,) = entry.poses
        table = self._sensor_table(mot_ref["file"])
        mot_rows = self._sequence_rows(name, seq_id, mot_ref, table[:, :2].astype(np.int64))
        motion = pd.DataFrame(table[slice(*mot_rows), 2:], columns=list(self.manifest.meta["channels"]))

        if len(motion) != len(labels):
            raise DataFormatError(
                self.manifest.path, f"episode {name}: {mot_ref['file']} has {len(motion)} time steps, "
                f"{lab_ref['file']} {len(labels)}; both must hold the same steps: check the row ranges")
        prov = {
            "dataset": self.name,
            "manifest": self.manifest.path.name,
            "files": {f: self.file_checksum(f) for f in (lab_ref["file"], mot_ref["file"], "metadata_per_seq.csv")},
            "rows": {"labels": {"file": lab_ref["file"], "rows": list(lab_rows)},
                     "motion": {"file": mot_ref["file"], "rows": list(mot_rows)}},
            "seq_id": seq_id,
            "rules": [],
        }
        return Episode(dataset=self.name, name=name, fps=self.fps, labels=labels, motion=motion, provenance=prov)

    def _sequence_rows(self, name: str, seq_id: int, ref: dict, keys: np.ndarray) -> tuple[int, int]:
        """The manifest's row range, checked to be exactly sequence ``seq_id`` (steps 0, 1, ...)."""
        path = self.fetch(ref["file"])
        start, stop = check_rows(path, ref.get("rows"), len(keys))
        block = keys[start:stop]
        whole = (
            len(block) > 0
            and (block[:, 0] == seq_id).all()
            and np.array_equal(block[:, 1], np.arange(len(block)))
            and (stop == len(keys) or keys[stop, 0] != seq_id)
        )
        if not whole:
            raise DataFormatError(
                path, f"episode {name}: data rows [{start}, {stop}) are not sequence {seq_id} "
                "(seq_id must equal it on every row, tstep_id run 0, 1, 2, ... and the next row start "
                "another sequence); fix the episode's rows in the manifest", line=start + 2)
        entry = self.manifest.episode(name)
        if entry.frames is not None and stop - start != entry.frames:
            raise DataFormatError(self.manifest.path,
                                  f"episode {name}: manifest says {entry.frames} frames, rows give {stop - start}")
        return start, stop


def _check_header(path: Path, lines: list[str], expected: list[str]) -> None:
    if not lines:
        raise DataFormatError(path, "the file is empty; download it again (or restore it from the mirror)")
    found = split_fields(lines[0], ",")
    if found != expected:
        raise DataFormatError(
            path, f"header is {found}, expected {expected}; is this the right file?", line=1)
