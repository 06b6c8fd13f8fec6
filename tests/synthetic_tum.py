"""Synthetic stand-ins for the headerless TUM Kitchen motion files, built from the real poses_0-0.bvh.

``poses_train.bvh`` and ``poses_test.bvh`` cannot be downloaded here. These builders make files of
their exact shape: one line per label row of labels_train.csv / labels_test.csv, 87 numbers a
line, no header. The first block of the train file is the 1241 frame lines of poses_0-0.bvh
verbatim (so episode 0-0 has two sources that must agree); every other block cycles those lines
with bounded, block-specific perturbations: the root moved by ``ROOT_SHIFT_MM * block`` in X,
and, in the first block of the test file, the root's Zrotation turned by 180 degrees and wrapped
into [-180, 180) so that it crosses the +-180 degree seam (positions are unchanged by the wrap,
angles must be unwrapped).
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

ROOT_SHIFT_MM = 10.0
#: Column (0-based) of the root's Zrotation: BEC's channels are Xpos Ypos Zpos Zrot Xrot Yrot.
ROOT_ZROT = 3

_ROW = re.compile(r"^\| (labels_(?:train|test)\.csv) \| (\d+-\d+) \| (\d+) \| (\d+)-(\d+) \|$", re.M)


def block_table(sources_md: Path) -> dict[str, list[tuple[str, int]]]:
    """Label file -> [(episode, frames), ...] in file order, from SOURCES.md's table."""
    out: dict[str, list[tuple[str, int]]] = {}
    for file, episode, frames, _, _ in _ROW.findall(Path(sources_md).read_text()):
        out.setdefault(file, []).append((episode, int(frames)))
    return out


def motion_lines(bvh: Path) -> list[str]:
    """The frame lines of a BVH file (everything after MOTION, Frames:, Frame Time:)."""
    lines = Path(bvh).read_text().splitlines()
    return [line for line in lines[lines.index("MOTION") + 3:] if line.strip()]


def _perturbed(line: str, shift: float, wrap_zrot: bool) -> str:
    fields = line.split(" ")
    fields[0] = f"{float(fields[0]) + shift:g}"
    if wrap_zrot:
        fields[ROOT_ZROT] = f"{(float(fields[ROOT_ZROT]) + 180.0 + 180.0) % 360.0 - 180.0:g}"
    return " ".join(fields)


def headerless_file(base: list[str], blocks: list[tuple[str, int]], *, first_verbatim: bool,
                    wrap_first: bool = False) -> bytes:
    """One headerless motion file: ``blocks`` of (episode, frames) one after another."""
    out: list[str] = []
    for k, (_, n) in enumerate(blocks):
        if k == 0 and first_verbatim:
            assert n == len(base), "the first train block must be episode 0-0, 1241 frames"
            out += base
            continue
        shift = ROOT_SHIFT_MM * (k + 1)
        out += [_perturbed(base[i % len(base)], shift, wrap_first and k == 0) for i in range(n)]
    return ("\n".join(out) + "\n").encode()


def git_blob(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def block_rows(blocks: list[tuple[str, int]]) -> dict[str, tuple[int, int]]:
    """Episode -> (start, stop) rows of the file."""
    rows, start = {}, 0
    for episode, n in blocks:
        rows[episode] = (start, start + n)
        start += n
    return rows
