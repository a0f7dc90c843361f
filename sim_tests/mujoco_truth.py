"""MuJoCo's own kinematics of an arm, the truth the tests compare against."""

from __future__ import annotations

import mujoco
import numpy as np

from reachctl.controller.model.arm import Arm


def mujoco_kinematics(
    arm: Arm, q: np.ndarray, data: mujoco.MjData | None = None
) -> tuple[mujoco.MjData, np.ndarray, np.ndarray, np.ndarray]:
    """(data, end-effector position (3,), rotation (3, 3), Jacobian (6, dof): linear rows, then
    angular, world frame) at ``q`` by mj_kinematics, mj_comPos and mj_jacSite or mj_jacBody on
    the arm's own model; ``data`` (made if not given) holds the rest of the state at ``q``."""
    data = mujoco.MjData(arm.model) if data is None else data
    data.qpos[:] = arm.qpos(q)
    mujoco.mj_kinematics(arm.model, data)
    mujoco.mj_comPos(arm.model, data)
    jacp, jacr = np.zeros((3, arm.model.nv)), np.zeros((3, arm.model.nv))
    if arm.ee_kind == "site":
        mujoco.mj_jacSite(arm.model, data, jacp, jacr, arm.ee_id)
        pos, mat = data.site_xpos[arm.ee_id], data.site_xmat[arm.ee_id]
    else:
        mujoco.mj_jacBody(arm.model, data, jacp, jacr, arm.ee_id)
        pos, mat = data.xpos[arm.ee_id], data.xmat[arm.ee_id]
    jac = np.vstack([jacp, jacr])[:, arm.dof_adr]
    return data, pos.copy(), mat.reshape(3, 3).copy(), jac
