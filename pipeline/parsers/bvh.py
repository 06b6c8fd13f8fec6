"""BVH (Biovision Hierarchy) motion files: parser and forward kinematics.

Rotation convention (the usual BVH one, as in Biovision's and CMU's readers): a joint's rotation
channels are applied in the order the ``CHANNELS`` line lists them, each about an axis of the
frame already rotated by the previous ones (intrinsic rotations). ``Zrotation Xrotation
Yrotation`` gives ``R = Rz @ Rx @ Ry`` acting on column vectors, which is scipy's
``Rotation.from_euler("ZXY", [z, x, y], degrees=True)`` (upper case = intrinsic). Angles are in
degrees. A joint's position in its parent's frame is its ``OFFSET`` plus its position channels
(the root's translation); globally ``p_child = p_parent + R_parent @ t_child`` and
``R_child = R_parent @ R_local_child``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import DataFormatError
from pipeline.parsers.text import MAX_ABS_VALUE, REDOWNLOAD_HINT, check_rows, parse_float_table, read_lines
from pipeline.parsers.poses_csv import POSES_CSV_JOINTS, joint_columns

CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


@dataclass(frozen=True, eq=False)
class BvhMotion:
    """A parsed BVH file.

    Attributes
    ----------
    names : tuple of str
        Joint names in hierarchy (depth-first) order, so parents come before their children.
    parents : ndarray of int, shape (J,)
        Index of each joint's parent, -1 for a root.
    offsets : ndarray of float64, shape (J, 3)
        ``OFFSET`` of each joint in its parent's frame, as written (TUM Kitchen: millimetres).
    channels : tuple of tuple of str
        Each joint's channel names in file order.
    end_sites : tuple of (int, ndarray of shape (3,))
        ``(joint index, OFFSET)`` of each ``End Site``.
    frame_time : float
        ``Frame Time:`` as written (TUM Kitchen's files say 0.4; the data is 25 Hz).
    frames : ndarray of float64, shape (F, C)
        Channel values, one row per frame, columns in channel order.
    path : Path or None
        The file it was read from.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    end_sites: tuple[tuple[int, np.ndarray], ...]
    frame_time: float
    frames: np.ndarray
    path: Path | None = None
    channel_starts: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        counts = np.array([len(c) for c in self.channels], dtype=np.int64)
        object.__setattr__(self, "channel_starts", np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64))

    @property
    def n_joints(self) -> int:
        return len(self.names)

    @property
    def n_channels(self) -> int:
        return int(sum(len(c) for c in self.channels))

    @property
    def n_frames(self) -> int:
        return int(self.frames.shape[0])

    def channel_columns(self, joint: int) -> list[int]:
        """Columns of ``frames`` that hold joint ``joint``'s channels."""
        start = int(self.channel_starts[joint])
        return list(range(start, start + len(self.channels[joint])))


class _Tokens:
    """Whitespace-separated tokens of the HIERARCHY part, each with its 1-based line."""

    def __init__(self, path, lines: Sequence[str]):
        self.path = path
        self.items: list[tuple[str, int]] = []
        self.motion_line: int | None = None
        for number, text in enumerate(lines, start=1):
            words = text.split()
            if words and words[0] == "MOTION":
                self.motion_line = number
                break
            self.items.extend((word, number) for word in words)
        self.pos = 0
        self.last_line = len(lines) if self.motion_line is None else self.motion_line

    def peek(self) -> tuple[str | None, int]:
        if self.pos < len(self.items):
            return self.items[self.pos]
        return None, self.last_line

    def take(self, what: str) -> tuple[str, int]:
        word, line = self.peek()
        if word is None:
            raise DataFormatError(
                self.path, f"the hierarchy ends where {what} was expected; {REDOWNLOAD_HINT}", line=line
            )
        self.pos += 1
        return word, line

    def expect(self, word: str, what: str) -> int:
        found, line = self.take(what)
        if found != word:
            raise DataFormatError(self.path, f"expected {word!r} ({what}), found {found!r}", line=line)
        return line

    def number(self, what: str) -> float:
        word, line = self.take(what)
        try:
            value = float(word)
        except ValueError:
            raise DataFormatError(self.path, f"{what}: {word!r} is not a number", line=line) from None
        if not np.isfinite(value):
            raise DataFormatError(self.path, f"{what}: {word!r} is not a finite number", line=line)
        if abs(value) > MAX_ABS_VALUE:  # finite, but its square overflows in the forward kinematics
            raise DataFormatError(self.path, f"{what}: {word!r} is too large (beyond {MAX_ABS_VALUE:g} in "
                                  "magnitude); fix or re-export the file", line=line)
        return value


def read_bvh(path) -> BvhMotion:
    """Read and validate a BVH file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    BvhMotion

    Raises
    ------
    DataFormatError
        Unbalanced braces, unknown channel name, malformed ``OFFSET``/``CHANNELS``/``Frames:``/
        ``Frame Time:``, a frame line with the wrong number of values (expected vs found), fewer
        frame lines than ``Frames:`` says (truncated), a non-numeric or non-finite value.
    """
    path = Path(path)
    lines = read_lines(path)
    tokens = _Tokens(path, lines)
    tokens.expect("HIERARCHY", "the first word of a BVH file")
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    end_sites: list[tuple[int, np.ndarray]] = []

    def parse_joint(parent: int) -> None:
        name, _ = tokens.take("a joint name")
        index = len(names)
        names.append(name)
        parents.append(parent)
        open_line = tokens.expect("{", f"the '{{' opening joint {name}")
        tokens.expect("OFFSET", f"the OFFSET of joint {name}")
        offsets.append([tokens.number(f"OFFSET of joint {name}") for _ in range(3)])
        joint_channels: tuple[str, ...] = ()
        if tokens.peek()[0] == "CHANNELS":
            tokens.take("CHANNELS")
            count_word, count_line = tokens.take(f"the channel count of joint {name}")
            if not count_word.isdigit():
                raise DataFormatError(
                    path, f"CHANNELS of joint {name}: count {count_word!r} is not a whole number", line=count_line
                )
            found = []
            for _ in range(int(count_word)):
                channel, line = tokens.take(f"a channel name of joint {name}")
                if channel not in CHANNEL_NAMES:
                    raise DataFormatError(
                        path,
                        f"unknown channel {channel!r} of joint {name} (or CHANNELS {count_word} announces more "
                        f"names than it lists); channels are {', '.join(CHANNEL_NAMES)}",
                        line=line,
                    )
                found.append(channel)
            if len(set(found)) != len(found):
                raise DataFormatError(path, f"joint {name} lists a channel twice: {found}", line=count_line)
            joint_channels = tuple(found)
        channels.append(joint_channels)
        while True:
            word, line = tokens.peek()
            if word == "JOINT":
                tokens.take("JOINT")
                parse_joint(index)
            elif word == "End":
                tokens.take("End")
                tokens.expect("Site", "'End Site'")
                site_open = tokens.expect("{", "the '{' opening an End Site")
                tokens.expect("OFFSET", f"the OFFSET of the End Site of {name}")
                end_sites.append((index, np.array([tokens.number(f"End Site OFFSET of {name}") for _ in range(3)])))
                word, line = tokens.peek()
                if word != "}":
                    raise _unbalanced(path, "End Site", name, site_open, word, line)
                tokens.take("}")
            elif word == "}":
                tokens.take("}")
                return
            else:
                raise _unbalanced(path, "joint", name, open_line, word, line)

    word, line = tokens.take("ROOT")
    while word == "ROOT":
        parse_joint(-1)
        word, line = tokens.peek()
        if word is None:
            break
        tokens.take("ROOT")
    if word is not None:
        if word == "}":
            raise DataFormatError(path, "unbalanced braces: this '}' closes nothing", line=line)
        raise DataFormatError(path, f"expected ROOT or MOTION, found {word!r}", line=line)
    if tokens.motion_line is None:
        raise DataFormatError(path, f"no MOTION section; {REDOWNLOAD_HINT}", line=len(lines))

    frame_count, frame_time, first_frame_line = _motion_header(path, lines, tokens.motion_line)
    n_channels = sum(len(c) for c in channels)
    frame_lines = lines[first_frame_line - 1 :]
    while frame_lines and not frame_lines[-1].strip():
        frame_lines.pop()
    if len(frame_lines) < frame_count:
        raise DataFormatError(
            path,
            f"Frames: says {frame_count} frames but the file has only {len(frame_lines)} frame lines; "
            f"{REDOWNLOAD_HINT}",
            line=first_frame_line - 1 + len(frame_lines),
        )
    if len(frame_lines) > frame_count:
        raise DataFormatError(
            path,
            f"Frames: says {frame_count} frames but {len(frame_lines)} frame lines follow; the first extra "
            "line is here: fix the Frames: count or remove the extra lines",
            line=first_frame_line + frame_count,
        )
    frames = parse_float_table(
        path, frame_lines, first_line=first_frame_line, n_fields=n_channels, n_file_lines=len(lines)
    )
    return BvhMotion(
        names=tuple(names),
        parents=np.array(parents, dtype=np.int64),
        offsets=np.array(offsets, dtype=np.float64).reshape(-1, 3),
        channels=tuple(channels),
        end_sites=tuple(end_sites),
        frame_time=frame_time,
        frames=frames,
        path=path,
    )


def _unbalanced(path, what, name, open_line, word, line) -> DataFormatError:
    found = "the end of the hierarchy" if word is None else repr(word)
    return DataFormatError(
        path,
        f"unbalanced braces: the '{{' of {what} {name} (line {open_line}) is not closed; found {found} "
        "where '}' or a nested JOINT / End Site was expected",
        line=line,
    )


def _motion_header(path, lines: Sequence[str], motion_line: int) -> tuple[int, float, int]:
    """Parse ``Frames: n`` and ``Frame Time: t`` after MOTION; return (n, t, line of frame 0)."""
    expected = (("Frames:", "Frames: <number of frames>"), ("Frame Time:", "Frame Time: <seconds>"))
    values = []
    line = motion_line
    for prefix, form in expected:
        line += 1
        text = lines[line - 1].strip() if line <= len(lines) else ""
        if not text.startswith(prefix):
            raise DataFormatError(path, f"expected '{form}' after MOTION, found {text!r}", line=line)
        values.append(text[len(prefix) :].strip())
    try:
        frame_count = int(values[0])
    except ValueError:
        raise DataFormatError(path, f"Frames: {values[0]!r} is not a whole number", line=motion_line + 1) from None
    try:
        frame_time = float(values[1])
    except ValueError:
        raise DataFormatError(path, f"Frame Time: {values[1]!r} is not a number", line=motion_line + 2) from None
    if frame_count < 0 or not np.isfinite(frame_time):
        raise DataFormatError(path, "Frames: must be >= 0 and Frame Time: finite", line=motion_line + 1)
    return frame_count, frame_time, motion_line + 3


def _axis_matrices(axis: str, degrees: np.ndarray) -> np.ndarray:
    """Rotation matrices about one coordinate axis, shape (F, 3, 3), for column vectors."""
    theta = np.radians(degrees)
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros((theta.shape[0], 3, 3), dtype=np.float64)
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    out[:, i, i] = 1.0
    out[:, j, j] = c
    out[:, k, k] = c
    out[:, j, k] = -s
    out[:, k, j] = s
    return out


def _local_rotations(motion: BvhMotion, frames: np.ndarray, joint: int) -> np.ndarray | None:
    """The joint's rotation matrix per frame, shape (F, 3, 3), from its rotation channels in their
    listed (intrinsic) order: ``Zrotation Xrotation Yrotation`` gives ``Rz @ Rx @ Ry``, which is
    scipy's ``Rotation.from_euler("ZXY", ...)``. None for a joint without rotation channels.

    Plain numpy matrix products: for tens of thousands of frames this is several times faster
    than building scipy Rotation objects per joint, with the same result to rounding.
    """
    columns = motion.channel_columns(joint)
    rotation = [(c[0], col) for c, col in zip(motion.channels[joint], columns) if c.endswith("rotation")]
    if not rotation:
        return None
    matrix = _axis_matrices(rotation[0][0], frames[:, rotation[0][1]])
    for axis, col in rotation[1:]:
        matrix = np.matmul(matrix, _axis_matrices(axis, frames[:, col]))
    return matrix


def _local_translations(motion: BvhMotion, frames: np.ndarray, joint: int) -> np.ndarray:
    """OFFSET plus the joint's position channels, shape (F, 3)."""
    translation = np.broadcast_to(motion.offsets[joint], (frames.shape[0], 3)).copy()
    for channel, col in zip(motion.channels[joint], motion.channel_columns(joint)):
        if channel.endswith("position"):
            translation[:, "XYZ".index(channel[0])] += frames[:, col]
    return translation


def forward_kinematics(motion: BvhMotion, rows: tuple[int, int] | None = None) -> np.ndarray:
    """Global joint positions of every frame.

    Parameters
    ----------
    motion : BvhMotion
    rows : (int, int), optional
        Frames ``[start, stop)`` to compute (0-based), e.g. one episode of a concatenated file.

    Returns
    -------
    ndarray of float64, shape (F, J, 3)
        Position of each joint (``motion.names`` order) in the BVH's world frame and units.
    """
    start, stop = check_rows(motion.path, rows, motion.n_frames, what="frames")
    frames = motion.frames[start:stop]
    n_frames = frames.shape[0]
    positions = np.empty((n_frames, motion.n_joints, 3), dtype=np.float64)
    global_rotations: list[np.ndarray | None] = []
    for joint in range(motion.n_joints):
        parent = int(motion.parents[joint])
        translation = _local_translations(motion, frames, joint)
        local = _local_rotations(motion, frames, joint)
        if parent < 0:
            positions[:, joint] = translation
            global_rotation = local
        else:
            parent_rotation = global_rotations[parent]
            moved = translation if parent_rotation is None else np.einsum("fij,fj->fi", parent_rotation, translation)
            positions[:, joint] = positions[:, parent] + moved
            if parent_rotation is None:
                global_rotation = local
            elif local is None:
                global_rotation = parent_rotation
            else:
                global_rotation = np.matmul(parent_rotation, local)  # apply local first, then the parent's
        global_rotations.append(global_rotation)
    return positions


def poses_name(bvh_name: str) -> str:
    """The poses.csv name of a BVH joint: the dot dropped (``SB.R`` -> ``SBR``)."""
    return bvh_name.replace(".", "")


def bvh_to_poses(
    motion: BvhMotion, rows: tuple[int, int] | None = None, *, joints: Sequence[str] = POSES_CSV_JOINTS
) -> pd.DataFrame:
    """Joint positions in the layout of the original poses.csv.

    Parameters
    ----------
    motion : BvhMotion
    rows : (int, int), optional
        Frames ``[start, stop)`` (0-based) of a concatenated BVH, e.g. one episode of poses_train.bvh.
    joints : sequence of str
        poses.csv joint names, in output order.

    Returns
    -------
    pandas.DataFrame
        Columns ``<J>X, <J>Y, <J>Z`` for ``joints`` (POSES_CSV_COLUMNS by default), float64, in the
        BVH's units (TUM Kitchen: millimetres, Z up), index ``0..F-1``.

    Raises
    ------
    DataFormatError
        If a joint of ``joints`` is not in the BVH.
    """
    by_name = {poses_name(name): index for index, name in enumerate(motion.names)}
    missing = [joint for joint in joints if joint not in by_name]
    if missing:
        raise DataFormatError(
            motion.path,
            f"joint(s) {missing} not in the BVH hierarchy (names compared with dots removed); "
            f"it has {list(motion.names)}. Is this a TUM Kitchen BVH?",
        )
    positions = forward_kinematics(motion, rows)[:, [by_name[joint] for joint in joints], :]
    return pd.DataFrame(positions.reshape(positions.shape[0], -1), columns=joint_columns(joints))


def with_frames(skeleton: BvhMotion, frames, path=None) -> BvhMotion:
    """A BVH made of ``skeleton``'s hierarchy (names, offsets, channels) and other frames.

    This is how a headerless motion file gets a hierarchy: its columns follow ``skeleton``'s
    channels, in order, and its bone offsets are ``skeleton``'s.

    Parameters
    ----------
    skeleton : BvhMotion
        The BVH whose HIERARCHY the frames follow.
    frames : ndarray, shape (F, skeleton.n_channels)
    path : path-like, optional
        The file the frames came from (for messages).

    Raises
    ------
    DataFormatError
        If the frames do not have one column per channel of ``skeleton``.
    """
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim != 2 or frames.shape[1] != skeleton.n_channels:
        raise DataFormatError(
            path, f"the motion has {frames.shape[-1] if frames.ndim else 0} columns, but the hierarchy of "
            f"{skeleton.path} has {skeleton.n_channels} channels: this skeleton does not fit this motion file",
        )
    from dataclasses import replace

    return replace(skeleton, frames=frames, path=Path(path) if path is not None else skeleton.path)


def angle_columns(motion: BvhMotion) -> list[tuple[int, str]]:
    """(column, name) of the root's position channels and of every rotation channel, in file order.

    Names are ``<joint>_<channel>`` with the poses.csv joint name (``BEC_Xposition``, ``SBR_Zrotation``).
    """
    out = []
    for joint, name in enumerate(motion.names):
        for channel, col in zip(motion.channels[joint], motion.channel_columns(joint)):
            if channel.endswith("rotation") or motion.parents[joint] < 0:
                out.append((col, f"{poses_name(name)}_{channel}"))
    return out


def bvh_to_angles(motion: BvhMotion, rows: tuple[int, int] | None = None, *, unwrap: bool = True) -> pd.DataFrame:
    """Joint angles and root position, without forward kinematics (no bone offsets needed).

    Parameters
    ----------
    motion : BvhMotion
    rows : (int, int), optional
        Frames ``[start, stop)`` (0-based), e.g. one episode of a concatenated file.
    unwrap : bool
        Unwrap every rotation channel along the frames (``numpy.unwrap`` with period 360 degrees):
        an angle that crosses +-180 degrees continues past it instead of jumping by 360. The
        unwrapping starts at the first frame of ``rows``, so an episode's values do not depend on
        the episodes before it in the file.

    Returns
    -------
    pandas.DataFrame
        The root's position channels (BVH units, TUM Kitchen: mm) and every rotation channel
        (degrees), in file order; TUM Kitchen: 3 + 84 = 87 columns.

    Notes
    -----
    Unwrapping rather than a continuous encoding (sin/cos of each angle, or a rotation matrix per
    joint) keeps one column per channel, in degrees, so a frame has the same 87 numbers as the
    file and a segmenter that projects onto principal components sees as many variables as the
    file has channels, on one scale. Unwrapping removes exactly the jumps of the +-180 degree
    wrap. It does not remove a jump of the rotation itself: in episode 0-0 six rotation channels
    (upper arms and hands) jump by more than 180 degrees between frames; after unwrapping none
    does, and the large jumps left (up to 180 degrees) are frames where the joint's rotation
    itself turns by more than 90 degrees within 1/25 s (3 frames of UA.R, 9 of UA.L and of HA.L,
    measured as the angle of ``R_t R_{t-1}^T``), i.e. tracking errors in the data that no
    encoding of the angles can remove.
    """
    start, stop = check_rows(motion.path, rows, motion.n_frames, what="frames")
    columns = angle_columns(motion)
    values = motion.frames[start:stop][:, [col for col, _ in columns]]
    if unwrap and len(values):
        rotation = np.array([name.endswith("rotation") for _, name in columns])
        values[:, rotation] = np.unwrap(values[:, rotation], period=360.0, axis=0)
    return pd.DataFrame(values, columns=[name for _, name in columns])
