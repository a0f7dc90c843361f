"""solve_batch: N targets at once, each row checked with MuJoCo's own FK."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reachctl.controller.ik import Status, Target, solve_batch
from reachctl.controller.ik.target import STATUSES
from reachctl.controller.model.arm import load_arm
from reachctl.controller.model.kinematics import pose_jacobian_batch
from sim_tests.conftest import load_any
from sim_tests.ik.helpers import mujoco_errors, mujoco_pose
from sim_tests.mujoco_truth import mujoco_kinematics


def fk_targets(arm, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    q = np.random.default_rng(seed).uniform(*arm.span, size=(n, arm.dof))
    poses = [mujoco_pose(arm, row) for row in q]
    pos = np.array([p for p, _ in poses])
    quat = np.array([Target.make(p, rot=r).quat for p, r in poses])
    return pos, quat


@pytest.mark.parametrize("name", ["arm6", "chain10", "desk4", "iiwa14"])
def test_position_batches_are_solved(name: str) -> None:
    arm = load_any(name)
    pos, _ = fk_targets(arm, 300, seed=1)
    result = solve_batch(arm, pos, pos_tol=1e-6)
    assert result.q.shape == (300, arm.dof) and result.status.shape == (300,)
    assert np.all(np.isfinite(result.q)) and np.all(arm.within_limits(result.q))
    assert result.converged.mean() >= 0.99
    for i in np.flatnonzero(result.converged)[:60]:
        pos_err, _ = mujoco_errors(arm, result.q[i], Target.make(pos[i]))
        assert pos_err <= 1e-6 * (1 + 1e-6)
        assert result.pos_err[i] == pytest.approx(pos_err, abs=1e-12)


@pytest.mark.parametrize("name", ["arm6", "arm7"])
def test_pose_batches_are_solved(name: str) -> None:
    arm = load_arm(name)
    pos, quat = fk_targets(arm, 200, seed=2)
    result = solve_batch(arm, pos, quat, pos_tol=1e-6, rot_tol=1e-6, max_iter=400)
    assert result.converged.mean() >= 0.9
    for i in np.flatnonzero(result.converged)[:40]:
        pos_err, rot_err = mujoco_errors(arm, result.q[i], Target.make(pos[i], quat=quat[i]))
        assert pos_err <= 1e-6 * (1 + 1e-6) and rot_err <= 1e-6 * (1 + 1e-6)


def test_unreachable_rows_and_statuses() -> None:
    arm = load_arm("arm6")
    pos, _ = fk_targets(arm, 4, seed=3)
    pos[2] = [5.0, 0.0, 0.3]
    result = solve_batch(arm, pos, q0=np.tile(arm.mid, (4, 1)))
    statuses = result.statuses()
    assert statuses[2] is Status.UNREACHABLE
    assert statuses[0] is Status.CONVERGED
    assert all(s in STATUSES for s in statuses)
    assert result.pos_err[2] > 4.0
    ee = mujoco_pose(arm, result.q[2])[0]
    towards = (pos[2] - arm.fixed_pos[0]) / np.linalg.norm(pos[2] - arm.fixed_pos[0])
    reach = ee - arm.fixed_pos[0]
    assert float(reach @ towards) / float(np.linalg.norm(reach)) > 0.97


def test_batch_is_deterministic_given_the_seed() -> None:
    arm = load_arm("arm6")
    pos, _ = fk_targets(arm, 100, seed=4)
    a = solve_batch(arm, pos, seed=3)
    b = solve_batch(arm, pos, seed=3)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.iterations, b.iterations)


def test_the_fused_batch_kinematics_agree_with_mujoco(any_arm) -> None:
    arm = any_arm
    q = np.random.default_rng(6).uniform(*arm.span, size=(50, arm.dof))
    pos, rot, jac = pose_jacobian_batch(arm, q)
    pos_only, no_rot, jac_pos_only = pose_jacobian_batch(arm, q, with_rot=False)
    assert no_rot is None and np.array_equal(pos, pos_only) and np.array_equal(jac, jac_pos_only)
    data = mujoco.MjData(arm.model)
    for i in range(len(q)):
        _, ref_pos, ref_rot, ref_jac = mujoco_kinematics(arm, q[i], data)
        assert np.allclose(pos[i], ref_pos, atol=1e-12)
        assert np.allclose(rot[i].reshape(-1), ref_rot.reshape(-1), atol=1e-12)
        assert np.allclose(jac[i], ref_jac, atol=1e-12)
