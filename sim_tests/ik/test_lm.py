"""The Levenberg-Marquardt core that dls and solve_batch share (ik.lm, compiled in ik.kernel): both
solvers reach the same tolerance and end with the same Status for the same targets, checked with
MuJoCo's own FK; the kernel's rules follow Nielsen's damping and Status.of."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from reachctl.controller.ik import Status, Target, lm, solve, solve_batch
from reachctl.controller.ik.kernel.dls import status_code, tolerance
from reachctl.controller.ik.kernel.lm import damping_taken
from reachctl.controller.ik.target import STATUSES
from reachctl.controller.model.arm import Arm, load_arm
from sim_tests.ik.helpers import mujoco_errors, mujoco_pose

TOL = 1e-6


def targets(arm: Arm, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n + 2, 3) and orientations (n + 2, 4): n poses MuJoCo gives at random
    configurations, then two positions far out of reach (with the first two orientations)."""
    q = np.random.default_rng(seed).uniform(*arm.span, size=(n, arm.dof))
    poses = [mujoco_pose(arm, row) for row in q]
    pos = np.array([p for p, _ in poses])
    quat = np.array([Target.make(p, rot=r).quat for p, r in poses])
    root = arm.fixed_pos[0]
    away = (pos[0] - root) / np.linalg.norm(pos[0] - root)
    far = np.stack([root + 6.0 * away, root + np.array([0.0, 0.0, 5.0])])
    return np.concatenate([pos, far]), np.concatenate([quat, quat[:2]])


@pytest.mark.parametrize(("name", "orientation"), [("arm6", False), ("arm6", True), ("arm7", True)])
def test_dls_and_solve_batch_end_alike(name: str, orientation: bool) -> None:
    arm = load_arm(name)
    pos, quat = targets(arm, 6, seed=11)
    tq = quat if orientation else None
    batch = solve_batch(arm, pos, tq, pos_tol=TOL, rot_tol=TOL, max_iter=400)
    statuses = batch.statuses()
    for i in range(len(pos)):
        target = Target.make(pos[i], quat=None if tq is None else tq[i])
        single = solve(arm, target, method="dls", pos_tol=TOL, rot_tol=TOL, time_limit=None)
        assert single.status is statuses[i]
        assert statuses[i] is (Status.CONVERGED if i < 6 else Status.UNREACHABLE)
        for q, pos_err, rot_err in (
            (single.q, single.pos_err, single.rot_err),
            (batch.q[i], batch.pos_err[i], batch.rot_err[i]),
        ):
            assert np.all(arm.within_limits(q))
            mj_pos, mj_rot = mujoco_errors(arm, q, target)
            assert (mj_pos, mj_rot) == pytest.approx((pos_err, rot_err), abs=1e-9)
            if i < 6:
                assert mj_pos <= TOL * (1 + 1e-6) and mj_rot <= TOL * (1 + 1e-6)
        if i >= 6:
            # Out of reach: both end at the closest pose they find, the arm stretched towards it.
            assert single.pos_err == pytest.approx(batch.pos_err[i], rel=0.01)


def test_one_step_is_an_iteration_limit_for_both() -> None:
    arm = load_arm("arm6")
    pos, quat = targets(arm, 6, seed=12)
    batch = solve_batch(arm, pos[:6], quat[:6], max_iter=1)
    assert batch.statuses() == [Status.ITERATION_LIMIT] * 6
    assert np.all(batch.iterations == 1)
    for i in range(6):
        single = solve(
            arm, Target.make(pos[i], quat=quat[i]), method="dls", max_iter=1, time_limit=None
        )
        assert single.status is Status.ITERATION_LIMIT and single.iterations == 1


def test_status_codes_follow_status_of() -> None:
    assert [STATUSES[s.code] for s in Status] == list(Status)
    for converged, unreachable, out in itertools.product((False, True), repeat=3):
        code = status_code(converged, unreachable, out)
        assert STATUSES[code] is Status.of(converged, unreachable, out)


def test_nielsens_rule_and_the_tolerances() -> None:
    rng = np.random.default_rng(5)
    err = rng.uniform(1e-12, 1.0, 2000)
    err_new = err * rng.uniform(0.0, 1.0, err.size)
    # Predictions above, at and below the actual decrease, and not positive.
    predicted = (err - err_new) * rng.choice([0.0, 0.5, 1.0, 1.3, 3.0, -1.0], err.size)
    lam = 10.0 ** rng.uniform(-10.0, 4.0, err.size)
    # λ·max(LAMBDA_SHRINK, 1 - (2ρ - 1)³), ρ = actual / predicted (1 where predicted ≤ actual).
    actual = err - err_new
    gain = np.where(predicted > actual, actual / np.where(predicted > actual, predicted, 1), 1)
    expected = np.maximum(lam * np.maximum(1 - (2 * gain - 1) ** 3, lm.LAMBDA_SHRINK), 1e-9)
    pos2_tol, rot2_tol, both2, either2 = tolerance(1e-3, 1e-2, True)
    assert (pos2_tol, rot2_tol, both2, either2) == pytest.approx((1e-6, 1e-4, 1e-6, 1.01e-4))
    assert tolerance(1e-3, 1e-2, False)[2:] == pytest.approx((1e-6, 0.0))
    for i in range(err.size):
        taken = damping_taken(float(lam[i]), float(err[i]), float(err_new[i]), predicted[i], False)
        assert taken == pytest.approx(expected[i], rel=1e-12)
        assert taken >= lm.LAMBDA_MIN


def test_a_sure_gain_gets_the_largest_shrink() -> None:
    # Below SURE_GAIN·|e|², |e|² stands in for the predicted decrease (dls skips computing it).
    for err in (1e-10, 1e-3, 1.0, 50.0):
        for fraction in (0.0, 0.5 * lm.SURE_GAIN, lm.SURE_GAIN * (1 - 1e-9)):
            lam = damping_taken(0.01, err, fraction * err, err, False)
            assert lam == pytest.approx(0.01 * lm.LAMBDA_SHRINK, rel=1e-12)
            assert damping_taken(0.01, err, fraction * err, 0.0, True) == lam
