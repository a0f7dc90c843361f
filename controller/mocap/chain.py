"""A chain of a skeleton as a reachctl arm: one body per joint from a start joint (default the
root) to an End Site (or a joint), one hinge per rotational channel about its axis in the
file's order (named ``Joint_Zrotation`` and so on; the End Site is a site of its own name),
compiled by MuJoCo from an MjSpec, so that the arm solvers run on it unchanged.

The chain's q are the captured angles of its rotation channels in radians (hinge k is column
``columns[k]`` of the motion). Position channels are not joints: the start joint's position,
its parent's orientation and every joint's translation are those of one frame of the clip.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from reachctl.controller.errors import InputError
from reachctl.controller.mocap.clip import Clip, Units
from reachctl.controller.mocap.fk import skeleton_fk
from reachctl.controller.model.arm import Arm, build_arm
from reachctl.controller.model.rotations import quat_from_matrix

SPHERE = 0.02
"""Radius of each joint's sphere, as a fraction of the skeleton's size (it gives the bodies
mass; it plays no part in the kinematics)."""


@dataclass(frozen=True)
class SkeletonChain:
    """The arm of a skeleton chain and where its joints come from in the clip."""

    arm: Arm
    columns: np.ndarray
    """(dof,) the motion column of each hinge."""
    frame: int
    """The frame whose start placement and translations the chain holds."""
    units: Units

    def angles(self, clip: Clip, frames: np.ndarray | None = None) -> np.ndarray:
        """(F, dof) the captured q of ``frames`` (default all), radians, unwrapped over the
        clip (as range_of_motion takes them)."""
        angles = np.unwrap(np.radians(clip.motion[:, self.columns]), axis=0)
        return angles[clip.frame_indices(frames)]


def range_of_motion(clip: Clip, columns: np.ndarray, margin: float) -> tuple[np.ndarray, ...]:
    """(lower, upper) of each channel in ``columns`` over the clip, radians, widened by
    ``margin`` rad each side; angles are unwrapped over the frames first."""
    if not (np.isfinite(margin) and margin >= 0):
        raise InputError(f"the range-of-motion margin must be >= 0 rad, got {margin}")
    angles = np.unwrap(np.radians(clip.motion[:, columns]), axis=0)
    return angles.min(axis=0) - margin, angles.max(axis=0) + margin


def _translations(clip: Clip, frame: int) -> np.ndarray:
    """(nodes, 3): each node's translation from its parent at ``frame``, file units."""
    values = clip.motion[frame]
    out = np.array([node.offset for node in clip.skeleton.nodes], dtype=float)
    for k, node in enumerate(clip.skeleton.nodes):
        for column, axis in node.positions:
            out[k, axis] = values[column]
    return out


def skeleton_size(clip: Clip) -> float:
    """The diagonal of the skeleton's bounding box at the first frame, file units."""
    pos = skeleton_fk(clip, np.array([0])).pos[0]
    return float(np.linalg.norm(np.ptp(pos, axis=0)))


def skeleton_chain(
    clip: Clip,
    site: str,
    *,
    start: str | None = None,
    frame: int = 0,
    units: Units | None = None,
    limit_margin: float | None = None,
) -> SkeletonChain:
    """The chain from ``start`` (default the root) to ``site`` (an End Site or a joint) as an
    arm, placed as the skeleton is at ``frame``, in ``units`` (default the file's). With
    ``limit_margin`` (rad) each hinge is limited to the clip's range of motion widened by it;
    without, the hinges are unlimited."""
    skeleton = clip.skeleton
    frame = clip.check_frame(frame)
    units = units or Units()
    tip = skeleton.index(site)
    path = skeleton.path(tip, None if start is None else skeleton.index(start, "joint"))
    pose = skeleton_fk(clip, np.array([frame]), units)
    moved = _translations(clip, frame) * units.scale
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.modelname = f"{site} chain"
    first = skeleton.nodes[path[0]]
    parent_rot = pose.rot[0, first.parent] if first.parent >= 0 else units.rotation
    body = spec.worldbody.add_body(
        name=first.name, pos=pose.pos[0, path[0]], quat=quat_from_matrix(parent_rot)
    )
    radius = SPHERE * skeleton_size(clip) * units.scale
    columns: list[int] = []
    for k in path:
        node = skeleton.nodes[k]
        if k != path[0] and not node.end_site:
            body = body.add_body(name=node.name, pos=moved[k])
        if node.end_site:
            body.add_site(name=node.name, pos=moved[k])
            continue
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0.0, 0.0])
        for column, axis in node.rotations:
            axis_vector = np.eye(3)[axis]
            body.add_joint(
                name=f"{node.name}_{node.channels[column - node.column]}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=axis_vector,
            )
            columns.append(column)
    if not columns:
        raise InputError(f"the chain to {site!r} has no rotation channel")
    picked = np.array(columns)
    if limit_margin is not None:
        lower, upper = range_of_motion(clip, picked, limit_margin)
        for joint, lo, hi in zip(spec.joints, lower, upper):
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [lo, max(hi, lo + 1e-6)]
    arm = build_arm(spec.compile(), ee=site, name=spec.modelname)
    return SkeletonChain(arm, picked, frame, units)
