"""Skeleton forward kinematics, End Site Jacobians and velocities, vectorised over frames.

A node's global frame is its parent's, moved by its translation (OFFSET, with the components
that position channels give replaced by them) and turned by its rotation channels in file
order (intrinsic): R = R_parent · R_c1(θ1) · R_c2(θ2) · ...; an End Site has its joint's
orientation. Each R_c turns about a principal axis of the frame it turns, so it is applied by
mixing two columns of that frame (as model.kinematics does for the arm's hinges). The loop
runs over the nodes, never over frames. Positions in the file's units and axes unless a Units
converts them; radians and rad/s at the interface (the file's degrees are converted here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reachctl.controller.mocap.clip import Clip, Node, Skeleton, Units

_EYE = np.eye(3)


@dataclass(frozen=True)
class SkeletonPose:
    """Every node of a skeleton at F frames: ``pos`` (F, nodes, 3) and ``rot`` (F, nodes, 3, 3)
    (columns are the node frame's axes in world coordinates), nodes in file order."""

    names: tuple[str, ...]
    frames: np.ndarray
    """(F,) the clip's frame indices."""
    pos: np.ndarray
    rot: np.ndarray


@dataclass(frozen=True)
class ChainJacobian:
    """The Jacobian of the chain from ``start`` to an End Site (or joint): ``jac`` (F, 6,
    channels), rows 0-2 the site's linear velocity per unit rate (units/s per rad/s or per
    units/s), rows 3-5 the angular velocity, world frame; columns in the order ``channels``
    (``Joint_Zrotation``, ...) and, in the motion, ``columns``."""

    channels: tuple[str, ...]
    columns: np.ndarray
    rotational: np.ndarray
    """(channels,) True for a rotation channel (a hinge), False for a position one (a slide)."""
    jac: np.ndarray


def _values(clip: Clip, frames: np.ndarray | None) -> np.ndarray:
    """The motion rows of ``frames``, rotation columns in radians."""
    values = np.array(clip.motion if frames is None else clip.motion[frames], dtype=float)
    rot_columns = [c for node in clip.skeleton.nodes for c, _ in node.rotations]
    values[:, rot_columns] = np.radians(values[:, rot_columns])
    return values


def _translation(node: Node, values: np.ndarray) -> np.ndarray:
    """(3, F) (or (3, 1) without position channels): the node's OFFSET with its position
    channels' components replaced."""
    if not node.positions:
        return node.offset[:, None]
    t = np.repeat(node.offset[:, None], len(values), axis=1)
    for column, axis in node.positions:
        t[axis] = values[:, column]
    return t


def _turn(frame: np.ndarray, axis: int, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """``frame`` (3, 3, F) turned about its own axis ``axis`` (0-2) by the angles of ``cos``
    and ``sin`` (F,): frame · R_axis(θ), which mixes only the two other columns."""
    i1, i2 = (axis + 1) % 3, (axis + 2) % 3
    turned = np.empty_like(frame)
    turned[:, axis] = frame[:, axis]
    turned[:, i1] = cos * frame[:, i1] + sin * frame[:, i2]
    turned[:, i2] = cos * frame[:, i2] - sin * frame[:, i1]
    return turned


def _frames_last(skeleton: Skeleton, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global positions (nodes, 3, F) and rotations (nodes, 3, 3, F) in file coordinates,
    frames last, so that each step is a few elementwise operations over the frames."""
    n_frames, n_nodes = len(values), len(skeleton.nodes)
    cos, sin = np.cos(values).T, np.sin(values).T
    pos = np.empty((n_nodes, 3, n_frames))
    rot = np.empty((n_nodes, 3, 3, n_frames))
    for k, node in enumerate(skeleton.nodes):
        t = _translation(node, values)
        if node.parent < 0:
            pos[k] = t
            frame = np.broadcast_to(_EYE[:, :, None], (3, 3, n_frames))
        else:
            frame = rot[node.parent]
            pos[k] = pos[node.parent] + (frame * t[None]).sum(axis=1)
        for column, axis in node.rotations:
            frame = _turn(frame, axis, cos[column], sin[column])
        rot[k] = frame
    return pos, rot


def _globals(skeleton: Skeleton, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global positions (F, nodes, 3) and rotations (F, nodes, 3, 3) in file coordinates."""
    pos, rot = _frames_last(skeleton, values)
    return np.ascontiguousarray(np.moveaxis(pos, 2, 0)), np.ascontiguousarray(
        np.moveaxis(rot, 3, 0)
    )


def skeleton_fk(
    clip: Clip, frames: np.ndarray | None = None, units: Units | None = None
) -> SkeletonPose:
    """Every joint and End Site at ``frames`` (indices; default all), in ``units`` (default
    the file's units and axes)."""
    picked = clip.frame_indices(frames)
    pos, rot = _globals(clip.skeleton, _values(clip, picked))
    if units is not None:
        pos = pos @ units.matrix.T
        rot = units.rotation @ rot
    return SkeletonPose(clip.skeleton.names, picked, pos, rot)


def site_jacobian(
    clip: Clip,
    site: str,
    frames: np.ndarray | None = None,
    start: str | None = None,
    units: Units | None = None,
) -> ChainJacobian:
    """The Jacobian of every channel from ``start`` (default the root) to ``site`` at
    ``frames`` (default all): a rotation channel is a hinge about its axis through its joint,
    a position channel a slide along its axis in the parent's frame."""
    skeleton = clip.skeleton
    target = skeleton.index(site)
    path = skeleton.path(target, None if start is None else skeleton.index(start, "joint"))
    picked = clip.frame_indices(frames)
    values = _values(clip, picked)
    pos, rot = _frames_last(skeleton, values)
    cos, sin = np.cos(values).T, np.sin(values).T
    tip = pos[target]
    names: list[str] = []
    columns: list[int] = []
    rotational: list[bool] = []
    lin: list[np.ndarray] = []
    ang: list[np.ndarray] = []
    zero = np.zeros((3, len(picked)))
    for k in path:
        node = skeleton.nodes[k]
        frame = (
            rot[node.parent]
            if node.parent >= 0
            else np.broadcast_to(_EYE[:, :, None], rot[0].shape)
        )
        for column, axis in node.positions:
            names.append(f"{node.name}_{node.channels[column - node.column]}")
            columns.append(column)
            rotational.append(False)
            lin.append(frame[:, axis])
            ang.append(zero)
        for column, axis in node.rotations:
            world_axis = frame[:, axis]
            names.append(f"{node.name}_{node.channels[column - node.column]}")
            columns.append(column)
            rotational.append(True)
            lin.append(np.cross(world_axis, tip - pos[k], axis=0))
            ang.append(world_axis)
            frame = _turn(frame, axis, cos[column], sin[column])
    jac = np.moveaxis(np.concatenate([np.stack(lin, axis=1), np.stack(ang, axis=1)]), 2, 0)
    if units is not None:
        jac[:, :3] = units.matrix @ jac[:, :3]
        jac[:, 3:] = units.rotation @ jac[:, 3:]
    return ChainJacobian(tuple(names), np.array(columns), np.array(rotational), jac)


def channel_rates(clip: Clip) -> np.ndarray:
    """(frames, channels) rates of the captured channels by central differences over the
    clip's frame time (one-sided at the ends): rad/s for rotations (angles unwrapped, so a
    turn through ±180° is no jump), units/s for positions."""
    values = _values(clip, None)
    rot_columns = [c for node in clip.skeleton.nodes for c, _ in node.rotations]
    values[:, rot_columns] = np.unwrap(values[:, rot_columns], axis=0)
    if clip.frames < 2:
        return np.zeros_like(values)
    return np.gradient(values, clip.frame_time, axis=0)


def site_velocity(
    clip: Clip,
    site: str,
    frames: np.ndarray | None = None,
    units: Units | None = None,
) -> np.ndarray:
    """(F, 3) linear velocity of ``site`` at ``frames`` (default all), units/s: the chain
    Jacobian from the root times the captured channel rates."""
    chain = site_jacobian(clip, site, frames, units=units)
    picked = clip.frame_indices(frames)
    rates = channel_rates(clip)[picked][:, chain.columns]
    return np.einsum("fij,fj->fi", chain.jac[:, :3], rates)
