"""The values a BVH file holds: a skeleton of nodes (joints and End Sites) and the motion, one
row of channel values per frame; and the units and axes positions are given in."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from reachctl.controller.errors import InputError

END_SUFFIX = "_End"
"""An End Site's name is its joint's name with this appended."""
AXES = {"X": 0, "Y": 1, "Z": 2}
POSITION_CONVENTION = (
    "position channels replace the matching components of OFFSET; rotations are intrinsic,"
    " in the order the channels are written, degrees"
)
"""How the reader reads a joint's channels, as ``mocap info`` says it."""
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""The rotation that takes y-up coordinates to z-up ones (+90° about x): y -> z, z -> -y."""


@dataclass(frozen=True, eq=False)
class Node:
    """A joint or an End Site. ``offset`` (3,) from the parent in the file's units; ``channels``
    as the file names them ("Xposition", "Zrotation", ...), their values in the motion's
    columns ``column``, ``column + 1``, ...; an End Site has none."""

    name: str
    parent: int
    """Index of the parent node, -1 for the root."""
    offset: np.ndarray
    channels: tuple[str, ...]
    column: int
    end_site: bool = False
    line: int = 0
    """Where the node begins in its file."""

    @cached_property
    def rotations(self) -> tuple[tuple[int, int], ...]:
        """(column, axis 0-2) of each rotation channel, in file order."""
        return tuple(
            (self.column + k, AXES[c[0]])
            for k, c in enumerate(self.channels)
            if c[1:] == "rotation"
        )

    @cached_property
    def positions(self) -> tuple[tuple[int, int], ...]:
        """(column, axis 0-2) of each position channel, in file order."""
        return tuple(
            (self.column + k, AXES[c[0]])
            for k, c in enumerate(self.channels)
            if c[1:] == "position"
        )

    @property
    def order(self) -> str:
        """The channel order as a short word: ``XYZ/ZYX`` is positions XYZ, rotations ZYX."""
        pos = "".join(c[0] for c in self.channels if c[1:] == "position")
        rot = "".join(c[0] for c in self.channels if c[1:] == "rotation")
        return f"{pos}/{rot}" if pos else rot or "-"


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Nodes in file order (a parent before its children); ``channel_count`` values a frame."""

    nodes: tuple[Node, ...]
    channel_count: int

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n.name for n in self.nodes)

    @property
    def joints(self) -> tuple[Node, ...]:
        return tuple(n for n in self.nodes if not n.end_site)

    @property
    def end_sites(self) -> tuple[Node, ...]:
        return tuple(n for n in self.nodes if n.end_site)

    def index(self, name: str, what: str = "joint or End Site") -> int:
        """The index of node ``name``; InputError naming the choices when there is none."""
        for k, node in enumerate(self.nodes):
            if node.name == name:
                return k
        sites = ", ".join(n.name for n in self.end_sites)
        raise InputError(
            f"no {what} named {name!r} (End Sites: {sites}; joints: {len(self.joints)},"
            " listed by `reachctl mocap info`)"
        )

    def path(self, node: int, start: int | None = None) -> list[int]:
        """The nodes from ``start`` (default the root) down to ``node``, both included."""
        chain = [node]
        while chain[-1] != start and self.nodes[chain[-1]].parent >= 0:
            chain.append(self.nodes[chain[-1]].parent)
        if start is not None and chain[-1] != start:
            raise InputError(
                f"{self.nodes[start].name!r} is not on the way from the root to"
                f" {self.nodes[node].name!r}"
            )
        return chain[::-1]


@dataclass(frozen=True, eq=False)
class Clip:
    """A skeleton and its motion: ``motion`` (frames, channel_count), the file's values
    (degrees for rotations, the file's units for positions), read-only."""

    skeleton: Skeleton
    motion: np.ndarray
    frame_time: float
    """Seconds between frames, as the file gives it."""
    source: Path | None = None

    @property
    def frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def rate(self) -> float:
        """Frames per second."""
        return 1.0 / self.frame_time

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the last."""
        return (self.frames - 1) * self.frame_time

    def frame_range(self, frames: slice | None) -> np.ndarray:
        """The frame indices of ``frames`` (None: all); InputError when it selects none."""
        picked = np.arange(self.frames)[frames if frames is not None else slice(None)]
        if len(picked) == 0:
            raise InputError(f"the frames {frames} select none of the clip's {self.frames}")
        return picked

    def frame_indices(self, frames: object = None) -> np.ndarray:
        """``frames`` (indices; None: all) as an int array; InputError for one outside."""
        if frames is None:
            return np.arange(self.frames)
        picked = np.asarray(frames)
        if picked.ndim != 1 or (picked.size and picked.dtype.kind not in "iu"):
            raise InputError(f"frames must be a list of frame indices, got {frames!r}")
        picked = picked.astype(int)
        if picked.size and (picked.min() < 0 or picked.max() >= self.frames):
            raise InputError(
                f"frames {picked.min()}..{picked.max()} are outside the clip (0 to"
                f" {self.frames - 1})"
            )
        return picked

    def check_frame(self, frame: int) -> int:
        """``frame`` if the clip has it (negative counts from the end), else InputError."""
        if not -self.frames <= frame < self.frames:
            raise InputError(f"frame {frame} is outside the clip (frames 0 to {self.frames - 1})")
        return frame % self.frames


@dataclass(frozen=True)
class Units:
    """How positions are given: the file's coordinates times ``scale`` (e.g. 0.0254 for
    inches to metres), turned from y up to z up with ``z_up``."""

    scale: float = 1.0
    z_up: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise InputError(f"the unit scale must be a positive number, got {self.scale}")

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3): file coordinates -> these units and axes."""
        return self.scale * (Y_UP_TO_Z_UP if self.z_up else np.eye(3))

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3): the turn of the axes alone."""
        return Y_UP_TO_Z_UP if self.z_up else np.eye(3)
