"""Helpers of the IK tests: MuJoCo's own forward kinematics of a result, random configurations."""

from __future__ import annotations

import mujoco
import numpy as np
from hypothesis import strategies as st

from reachctl.controller.ik import Target
from reachctl.controller.model.arm import Arm
from sim_tests.mujoco_truth import mujoco_kinematics


def mujoco_pose(arm: Arm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """End-effector position and rotation matrix from mj_kinematics on the arm's own model."""
    _, pos, rot, _ = mujoco_kinematics(arm, q)
    return pos, rot


def mujoco_errors(arm: Arm, q: np.ndarray, target: Target) -> tuple[float, float]:
    """(position error m, orientation error rad) of ``q`` for ``target``, by MuJoCo."""
    pos, rot = mujoco_pose(arm, q)
    pos_err = float(np.linalg.norm(pos - target.pos))
    if target.quat is None:
        return pos_err, 0.0
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    rotvec = np.empty(3)
    mujoco.mju_subQuat(rotvec, target.quat, quat)
    return pos_err, float(np.linalg.norm(rotvec))


def fk_target(arm: Arm, q: np.ndarray, orientation: bool) -> Target:
    """The pose MuJoCo gives at ``q`` as a target (with its orientation or not)."""
    pos, rot = mujoco_pose(arm, q)
    return Target.make(pos, rot=rot if orientation else None)


def configurations(arm: Arm, margin: float = 1e-3) -> st.SearchStrategy[np.ndarray]:
    """Configurations within the limits, drawn uniformly per joint, ``margin`` (a fraction of
    each range) away from the limits: a target right on a limit is a failure test's case."""
    lo, hi = arm.span
    pad = margin * (hi - lo)
    unit = st.lists(st.floats(0.0, 1.0), min_size=arm.dof, max_size=arm.dof)
    return unit.map(lambda u: lo + pad + np.asarray(u) * (hi - lo - 2 * pad))
