"""A captured path in an arm's workspace: the Mapping that puts it there, target = offset +
scale · (p − c), c the centre of the path's bounding box (so ``offset``, m, is where that centre
goes and ``scale`` is metres per unit of the file), and the fit that chooses one.

The workspace is sampled by forward kinematics of random joint values within the limits
(points below ``FLOOR`` m dropped). The path's bounding box is first scaled to the middle half
of the sampled points on each axis (their interquartile range) around a few candidate
centres (the samples' median and some sampled points); at each centre the scale shrinks until
IK reaches every frame (fit_path says which centre wins). Metres, world frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from reachctl.controller.errors import InputError
from reachctl.controller.ik.target import IKResult
from reachctl.controller.model.kinematics import forward_batch
from reachctl.controller.pipeline.rig import Rig

SAMPLES = 4000
"""Random configurations that sample the workspace."""
FLOOR = 0.1
"""m: workspace points lower than this above the world's z = 0 are not used, and no fitted
target goes lower (the links below the end effector need room above the floor)."""
CENTRES = 8
"""Candidate centres: the median and this many minus one sampled points."""
SHRINK = 0.75
TRIES = 6
"""Scales tried at each centre: the first, then shrunk by SHRINK up to TRIES - 1 times."""


@dataclass(frozen=True)
class Mapping:
    """target = offset + scale · (p − centre of the path's bounding box); ``fitted`` when
    chosen by fit_path."""

    scale: float
    offset: np.ndarray
    fitted: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise InputError(f"--scale must be a positive number, got {self.scale}")
        offset = np.asarray(self.offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InputError(f"--offset must be 3 finite numbers (m), got {self.offset}")
        object.__setattr__(self, "offset", offset)

    def apply(self, path: np.ndarray) -> np.ndarray:
        """(F, 3) targets of the path ``path`` (F, 3), file units, z up."""
        centre = 0.5 * (path.min(axis=0) + path.max(axis=0))
        return self.offset + self.scale * (path - centre)


def workspace_points(rig: Rig, seed: int = 0) -> np.ndarray:
    """(N, 3) end-effector positions of random joint values within the limits, above FLOOR."""
    arm = rig.arm
    lower, upper = arm.span
    rng = np.random.default_rng(seed)
    q = rng.uniform(
        np.maximum(lower, rig.limits.lower), np.minimum(upper, rig.limits.upper), (SAMPLES, arm.dof)
    )
    points = forward_batch(arm, q).pos
    above = points[points[:, 2] > FLOOR]
    return above if len(above) >= SAMPLES // 10 else points


def _largest_scale(
    path: np.ndarray,
    centre: np.ndarray,
    first: float,
    start: np.ndarray,
    solve: Callable[[np.ndarray, np.ndarray], tuple[IKResult, ...]],
) -> tuple[Mapping, float] | None:
    """The largest scale tried at ``centre`` whose every frame IK reaches, with its joint
    motion per metre of path (the largest joint step over the path's step); None if none."""
    for k in range(TRIES):
        mapping = Mapping(first * SHRINK**k, centre, fitted=True)
        targets = mapping.apply(path)
        if targets[:, 2].min() < FLOOR:
            continue
        solved = solve(targets, start)
        if all(r.converged for r in solved):
            q = np.stack([r.q for r in solved])
            steps = np.abs(np.diff(q, axis=0)).max(axis=1)
            length = np.linalg.norm(np.diff(targets, axis=0), axis=1)
            gain = float(steps.max() / max(float(length.max()), 1e-12)) if len(q) > 1 else 0.0
            return mapping, gain
    return None


def fit_path(
    rig: Rig,
    path: np.ndarray,
    start: np.ndarray,
    solve: Callable[[np.ndarray, np.ndarray], tuple[IKResult, ...]],
    seed: int = 0,
) -> Mapping:
    """The Mapping of ``path`` (F, 3) into the workspace: at each candidate centre the largest
    scale at which ``solve`` (targets, start; it may stop at the first miss) reaches every
    frame; of the centres whose scale is at least half the largest, the one whose joints move
    least per metre of path (near a singularity they swing). If no centre reaches every frame:
    the smallest scale tried at the median."""
    points = workspace_points(rig, seed)
    q25, q75 = np.percentile(points, [25, 75], axis=0)
    extent, room = np.ptp(path, axis=0), q75 - q25
    usable = (extent > 1e-12 * max(float(extent.max()), 1e-300)) & (room > 1e-9)
    first = float(np.min(room[usable] / extent[usable])) if usable.any() else 1.0
    rng = np.random.default_rng(seed)
    centres = [np.median(points, axis=0), *points[rng.choice(len(points), CENTRES - 1)]]
    found = [f for c in centres if (f := _largest_scale(path, c, first, start, solve))]
    if not found:
        return Mapping(first * SHRINK ** (TRIES - 1), centres[0], fitted=True)
    largest = max(mapping.scale for mapping, _ in found)
    return min(((m, gain) for m, gain in found if m.scale >= 0.5 * largest), key=lambda f: f[1])[0]
