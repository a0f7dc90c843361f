"""Following a captured End Site path with a bundled arm: mapped, solved, timed, validated."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from reachctl.controller.errors import InputError
from reachctl.controller.mocap.bvh import read_bvh
from reachctl.controller.mocap.clip import Clip, Units
from reachctl.controller.mocap.fk import skeleton_fk
from reachctl.controller.model.kinematics import forward_batch
from reachctl.controller.pipeline.follow import FollowOutcome, captured_path, follow
from reachctl.controller.pipeline.path_fit import Mapping
from reachctl.controller.pipeline.rig import Rig, load_rig
from sim_tests.conftest import CONFIGS, shared_clip

SITE = "RightHandIndex1_End"


@pytest.fixture(scope="module")
def cmu() -> Clip:
    return read_bvh(shared_clip())


@pytest.fixture(scope="module")
def desk4() -> Rig:
    return load_rig(config=CONFIGS / "desk4.toml")


@pytest.fixture(scope="module")
def fitted(desk4: Rig, cmu: Clip) -> FollowOutcome:
    return follow(desk4, cmu, SITE, frames=slice(1, None))


def test_a_fitted_path_is_followed_and_passes_validation(fitted: FollowOutcome, desk4: Rig) -> None:
    assert fitted.ok, fitted.reach.report.failures
    assert fitted.mapping.fitted
    assert fitted.reached.all() and fitted.ik_err.max() <= desk4.solver.pos_tol
    assert list(fitted.frames) == list(range(1, 75))
    # the clip's 120 Hz hand is faster than four XM430s can follow: slowed, and said so
    assert fitted.timed.time_scale > 1.5
    assert fitted.timed.slowdown.max() > 1.0
    traj = fitted.reach.trajectory
    assert np.all(np.abs(traj.qd) <= desk4.limits.max_velocity * (1 + 1e-9))
    assert np.all(traj.q >= desk4.limits.lower) and np.all(traj.q <= desk4.limits.upper)
    # the simulated end effector follows the path, and ends on its last target
    span = float(np.linalg.norm(np.ptp(fitted.targets, axis=0)))
    assert fitted.tracking_err.max() < 0.1 * span
    assert fitted.tracking_err[-1] <= fitted.reach.tolerances.pos


def test_the_targets_are_the_captured_path_mapped(fitted: FollowOutcome, cmu: Clip) -> None:
    pos = skeleton_fk(cmu, np.arange(1, 75)).pos[:, cmu.skeleton.index(SITE)]
    z_up = np.stack([pos[:, 0], -pos[:, 2], pos[:, 1]], axis=1)  # y up -> z up by hand
    centre = 0.5 * (z_up.min(axis=0) + z_up.max(axis=0))
    expected = fitted.mapping.offset + fitted.mapping.scale * (z_up - centre)
    assert np.allclose(fitted.targets, expected, atol=1e-12)
    frames, path = captured_path(cmu, SITE, slice(1, None))
    assert np.allclose(
        path, skeleton_fk(cmu, frames, Units(z_up=True)).pos[:, cmu.skeleton.index(SITE)]
    )


def test_every_frame_is_solved_where_the_plan_puts_it(fitted: FollowOutcome, desk4: Rig) -> None:
    q = np.stack([r.q for r in fitted.solved])
    assert np.allclose(
        forward_batch(desk4.arm, q).pos, fitted.targets, atol=2 * desk4.solver.pos_tol
    )
    # the plan passes through every frame's answer (the path parameter hits each frame)
    traj, shift = fitted.reach.trajectory, fitted.approach
    on_path = traj.times >= shift - 1e-12
    assert np.allclose(traj.q[on_path][0], q[0]) and np.allclose(traj.q[-1], q[-1])


def test_a_path_too_large_for_the_arm_reports_the_frames_out_of_reach(
    desk4: Rig, cmu: Clip
) -> None:
    mapping = Mapping(0.02, np.array([0.15, 0.0, 0.2]))
    outcome = follow(desk4, cmu, SITE, mapping=mapping, frames=slice(1, 40))
    missed = np.flatnonzero(~outcome.reached)
    assert 0 < len(missed) < len(outcome.frames)
    assert np.all(outcome.ik_err[missed] > desk4.solver.pos_tol)
    assert np.all(np.linalg.norm(outcome.targets[missed] - [0, 0, 0.1], axis=1) > 0.3)
    assert len(outcome.tracking_err) > 0


def test_a_given_mapping_puts_the_box_centre_at_the_offset() -> None:
    path = np.array([[0.0, 0.0, 0.0], [10.0, 4.0, -2.0], [5.0, 1.0, 1.0]])
    mapped = Mapping(0.01, np.array([0.2, 0.1, 0.3])).apply(path)
    assert np.allclose(0.5 * (mapped.min(axis=0) + mapped.max(axis=0)), [0.2, 0.1, 0.3])
    assert np.allclose(np.ptp(mapped, axis=0), [0.1, 0.04, 0.03])
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match="--scale"):
            Mapping(bad, np.zeros(3))
    with pytest.raises(InputError, match="--offset"):
        Mapping(1.0, np.zeros(2))


def test_path_deviation_is_the_distance_off_the_captured_path(fitted: FollowOutcome) -> None:
    assert np.all(fitted.path_deviation <= fitted.tracking_err + 1e-12)
    assert fitted.path_deviation.max() < 0.005
    on = replace(fitted, achieved=fitted.targets)
    assert np.allclose(on.path_deviation, 0.0, atol=1e-12)
    line = replace(
        fitted,
        targets=np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
        achieved=np.array([[0.5, 0.01, 0.0], [2.0, 0.0, 0.0], [-0.1, 0.0, 0.2]]),
    )
    assert np.allclose(line.path_deviation, [0.01, 1.0, np.hypot(0.1, 0.2)])
