"""The restart atlas and the hard full-pose targets it is for: solutions near the joint limits
and near a singularity, whose basins uniform restarts rarely hit."""

from __future__ import annotations

import numpy as np
import pytest

from reachctl.controller.ik import solve
from reachctl.controller.ik.atlas import ROT_WEIGHT, atlas
from reachctl.controller.ik.kernel.restarts import nearest
from reachctl.controller.ik.packed import packed
from reachctl.controller.ik.target import Target
from reachctl.controller.model.arm import Arm, load_arm
from sim_tests.ik.helpers import fk_target, mujoco_errors, mujoco_pose


@pytest.fixture(scope="module")
def arm6() -> Arm:
    return load_arm("arm6")


def test_atlas_poses_are_mujocos_and_within_limits(arm6: Arm) -> None:
    book = atlas(arm6)
    lo, hi = arm6.span
    assert np.all((book.q >= lo) & (book.q <= hi))
    for k in range(0, len(book.q), 509):
        pos, rot = mujoco_pose(arm6, book.q[k])
        assert np.allclose(book.pos[k], pos, atol=1e-12)
        quat = Target.make(pos, rot=rot).quat
        assert abs(abs(float(book.quat[k] @ quat)) - 1.0) < 1e-12


def _pose_distance(arm: Arm, q: np.ndarray, target: Target) -> float:
    """The atlas's pose distance, from MuJoCo's FK of ``q``."""
    pos, rot = mujoco_pose(arm, q)
    quat = Target.make(pos, rot=rot).quat
    return float(np.sum((pos - target.pos) ** 2) + ROT_WEIGHT * (1.0 - (quat @ target.quat) ** 2))


def ranked(arm: Arm, target: Target, count: int) -> np.ndarray:
    """The solvers' ranking of the packed atlas: the ``count`` configurations nearest
    ``target``, nearest first."""
    table = packed(arm).atlas
    dist, near = np.zeros(len(table)), np.zeros(count)
    taken = nearest(table, target.pos, target.quat, True, dist, near, count)
    return table[near[:taken].astype(int), : arm.dof]


def test_nearest_ranks_by_pose_distance(arm6: Arm) -> None:
    book = atlas(arm6)
    entry = 1234
    target = Target.make(book.pos[entry], quat=book.quat[entry])
    near = ranked(arm6, target, 8)
    assert near.shape == (8, arm6.dof)
    assert np.array_equal(near[0], book.q[entry])
    dist = [_pose_distance(arm6, q, target) for q in near]
    assert dist == sorted(dist)
    others = np.delete(book.q, entry, axis=0)[::97]
    assert min(_pose_distance(arm6, q, target) for q in others) >= dist[-1] - 1e-12


@pytest.mark.parametrize(
    "q",
    [
        pytest.param([-2.21, 1.88, 1.19, 2.03, 0.12, -1.68], id="shoulder-and-elbow-near-limits"),
        pytest.param([-2.63, -0.64, 1.52, -2.76, 1.83, -1.39], id="elbow-near-limit"),
        pytest.param([2.79, -1.39, 1.1, -2.77, -0.26, -0.44], id="wrist-centre-near-base-axis"),
        pytest.param([-0.66, 1.96, 1.32, -2.19, 0.55, 1.23], id="shoulder-near-limit"),
    ],
)
def test_hard_full_pose_targets_are_solved_within_120_steps(arm6: Arm, q: list[float]) -> None:
    target = fk_target(arm6, np.array(q), orientation=True)
    res = solve(arm6, target, None, "dls", max_iter=120, time_limit=None)
    assert res.converged, res.status
    pos_err, rot_err = mujoco_errors(arm6, res.q, target)
    assert pos_err <= 1e-5 * 1.0001 and rot_err <= 1e-5 * 1.0001
    assert arm6.within_limits(res.q)
