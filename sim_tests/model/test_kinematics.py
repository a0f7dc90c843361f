"""Forward kinematics, Jacobians and velocities agree with MuJoCo on every arm."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reachctl.controller.model.arm import Arm
from reachctl.controller.model.kinematics import (
    ee_velocity,
    forward,
    forward_batch,
    jacobian,
    jacobian_batch,
)
from reachctl.controller.model.rotations import quat_from_matrix
from sim_tests.mujoco_truth import mujoco_kinematics

N_CONFIGS = 1000


def random_configs(arm: Arm, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = arm.span
    return rng.uniform(lo, hi, size=(n, arm.dof))


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle of the rotation a^T b, radians, accurate near zero."""
    skew = a.T @ b - b.T @ a
    return float(np.arcsin(min(1.0, np.linalg.norm(skew[[2, 0, 1], [1, 2, 0]]))))


def test_fk_and_jacobian_agree_with_mujoco(any_arm: Arm) -> None:
    arm = any_arm
    data = mujoco.MjData(arm.model)
    q = random_configs(arm, N_CONFIGS)
    batch = forward_batch(arm, q)
    jac = jacobian_batch(arm, q)
    worst_pos = worst_rot = worst_joint = worst_jac = 0.0
    for i in range(N_CONFIGS):
        _, pos, rot, mj_jac = mujoco_kinematics(arm, q[i], data)
        worst_pos = max(worst_pos, float(np.abs(batch.pos[i] - pos).max()))
        worst_rot = max(worst_rot, rotation_angle(batch.rot[i], rot))
        anchors = data.xanchor[arm.joint_ids]
        worst_joint = max(worst_joint, float(np.abs(batch.joint_pos[i] - anchors).max()))
        worst_jac = max(worst_jac, float(np.abs(jac[i] - mj_jac).max()))
    assert worst_pos < 1e-9
    assert worst_rot < 1e-9
    assert worst_joint < 1e-9
    assert worst_jac < 1e-9


def test_quaternion_agrees_with_mujoco(any_arm: Arm) -> None:
    arm = any_arm
    rots = forward_batch(arm, random_configs(arm, 200, seed=1)).rot
    ours = quat_from_matrix(rots)
    for quat, rot in zip(ours, rots):
        ref = np.empty(4)
        mujoco.mju_mat2Quat(ref, rot.ravel())
        ref = ref if ref[0] >= 0 else -ref
        assert np.allclose(quat, ref, atol=1e-12)
        assert quat[0] >= 0


def test_single_matches_batch(any_arm: Arm) -> None:
    arm = any_arm
    q = random_configs(arm, 20, seed=2)
    batch = forward_batch(arm, q)
    for i in range(len(q)):
        one = forward(arm, q[i])
        assert np.array_equal(one.pos, batch.pos[i])
        assert np.array_equal(one.rot, batch.rot[i])
        assert np.array_equal(jacobian(arm, q[i]), jacobian_batch(arm, q[i : i + 1])[0])
        assert one.points.shape == (arm.dof + 1, 3)


def test_jacobian_matches_finite_differences(any_arm: Arm) -> None:
    arm = any_arm
    eps = 1e-6
    for q in random_configs(arm, 50, seed=3):
        jac = jacobian(arm, q)
        plus = forward_batch(arm, q + eps * np.eye(arm.dof))
        minus = forward_batch(arm, q - eps * np.eye(arm.dof))
        linear = (plus.pos - minus.pos).T / (2 * eps)
        # angular: the axial vector of dR R^T
        d_rot = (plus.rot - minus.rot) / (2 * eps) @ forward(arm, q).rot.T
        angular = np.stack([d_rot[:, 2, 1], d_rot[:, 0, 2], d_rot[:, 1, 0]], axis=0)
        assert np.allclose(jac[:3], linear, atol=1e-6)
        assert np.allclose(jac[3:], angular, atol=1e-6)


def test_velocity_agrees_with_mj_object_velocity(any_arm: Arm) -> None:
    arm = any_arm
    rng = np.random.default_rng(4)
    data = mujoco.MjData(arm.model)
    obj = mujoco.mjtObj.mjOBJ_SITE if arm.ee_kind == "site" else mujoco.mjtObj.mjOBJ_XBODY
    for q in random_configs(arm, 50, seed=5):
        qdot = rng.normal(size=arm.dof)
        data.qpos[:] = arm.qpos(q)
        data.qvel[:] = 0.0
        data.qvel[arm.dof_adr] = qdot
        mujoco.mj_forward(arm.model, data)
        ref = np.empty(6)
        mujoco.mj_objectVelocity(arm.model, data, obj, arm.ee_id, ref, 0)
        linear, angular = ee_velocity(arm, q, qdot)
        assert np.allclose(angular, ref[:3], atol=1e-9)
        assert np.allclose(linear, ref[3:], atol=1e-9)


def test_wrong_shape_is_rejected(any_arm: Arm) -> None:
    from reachctl.controller.errors import InputError

    for bad in (np.zeros(any_arm.dof + 1), np.zeros(any_arm.dof - 1), np.zeros((1, any_arm.dof))):
        with pytest.raises(InputError, match="expected"):
            forward(any_arm, bad)
    with pytest.raises(InputError, match="expected"):
        forward_batch(any_arm, np.zeros(any_arm.dof))
    with pytest.raises(ValueError):
        forward(any_arm, "abc")  # type: ignore[arg-type]


def test_nan_is_rejected(any_arm: Arm) -> None:
    from reachctl.controller.errors import InputError

    q = any_arm.home.copy()
    q[0] = np.nan
    with pytest.raises(InputError, match="finite"):
        forward(any_arm, q)
    with pytest.raises(InputError, match="finite"):
        forward_batch(any_arm, q[None])
