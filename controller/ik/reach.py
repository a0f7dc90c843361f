"""Proofs that a target cannot be reached, from the chain's geometry alone.

A hinge keeps its anchor fixed and the next anchor at a constant distance, so the end effector
of a chain without slides lies between ``inner`` and ``outer`` of the first joint's anchor
(``outer`` the sum of the anchor-to-anchor distances, ``inner`` the longest one minus the others).
A chain whose hinges are all parallel moves the end effector in one plane and turns it only
about that axis. These are necessary conditions: passing them does not prove a target reachable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from reachctl.controller.ik.memo import per_arm
from reachctl.controller.ik.target import Target
from reachctl.controller.model.arm import Arm
from reachctl.controller.model.kinematics import forward


@dataclass(frozen=True, eq=False)
class Reach:
    """The workspace bounds of an arm, world frame, metres."""

    arm: Arm

    @cached_property
    def links(self) -> np.ndarray:
        """(dof,) distance from each joint anchor to the next (the last to the end effector)."""
        return np.linalg.norm(self.arm.fixed_pos[1:], axis=1)

    @cached_property
    def outer(self) -> float:
        travel = np.maximum(np.abs(self.arm.lower), np.abs(self.arm.upper))[self.arm.is_slide]
        return float(self.links.sum() + travel.sum())

    @cached_property
    def inner(self) -> float:
        if self.arm.is_slide.any():
            return 0.0
        return max(0.0, float(2.0 * self.links.max() - self.links.sum()))

    @cached_property
    def root(self) -> tuple[float, float, float]:
        """The first joint's anchor, which no joint of the chain moves."""
        x, y, z = self.arm.fixed_pos[0].tolist()
        return x, y, z

    @cached_property
    def plane_axis(self) -> np.ndarray | None:
        """The common world axis of an all-hinge chain with parallel axes, else None."""
        if self.arm.is_slide.any():
            return None
        axes = forward(self.arm, self.arm.home).joint_axes
        if np.all(np.abs(axes @ axes[0]) > 1.0 - 1e-12):
            return axes[0]
        return None

    @cached_property
    def plane_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """A planar chain's end effector at home, and its axis in the end-effector frame."""
        pose = forward(self.arm, self.arm.home)
        axis = self.plane_axis if self.plane_axis is not None else np.zeros(3)
        return pose.pos, pose.rot.T @ axis

    def unreachable_reason(self, target: Target, pos_tol: float, rot_tol: float) -> str | None:
        """Why ``target`` is out of reach, or None when these bounds cannot tell."""
        dist = math.dist(target.pos.tolist(), self.root)
        if dist > self.outer + pos_tol:
            return f"{dist:.6g} m from the first joint, beyond the reach of {self.outer:.6g} m"
        if dist < self.inner - pos_tol:
            return f"{dist:.6g} m from the first joint, inside the void of {self.inner:.6g} m"
        axis = self.plane_axis
        if axis is None:
            return None
        home_pos, local = self.plane_reference
        height = float(axis @ (target.pos - home_pos))
        if abs(height) > pos_tol:
            return f"{height:+.6g} m off the plane the arm moves in"
        if target.quat is not None:
            tilt = float(np.arccos(np.clip(axis @ (target.rot @ local), -1.0, 1.0)))
            if tilt > rot_tol:
                return f"orientation tilted {tilt:.6g} rad out of the arm's plane"
        return None


reach = per_arm(Reach)
"""``reach(arm)``: the arm's Reach, made on first use."""
