"""A skeleton chain as a reachctl arm: its FK is the skeleton's (and MuJoCo's); the arm solvers
reach frame L's End Site from frame K's pose; range-of-motion limits hold every captured frame."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reachctl.controller import ik
from reachctl.controller.errors import InputError
from reachctl.controller.ik.target import Target
from reachctl.controller.mocap.chain import range_of_motion, skeleton_chain, skeleton_size
from reachctl.controller.mocap.clip import Clip, Units
from reachctl.controller.mocap.fk import skeleton_fk
from reachctl.controller.model.kinematics import forward_batch

UNITS = Units(0.0254, z_up=True)
"""The CMU skeleton's units are taken as inches here (its lengths fit a person)."""
SITE = "RightHandIndex1_End"


@pytest.mark.parametrize("start", [None, "RightArm"])
def test_chain_fk_is_the_skeletons_on_every_frame(cmu: Clip, start: str | None) -> None:
    frame = 37
    chain = skeleton_chain(cmu, SITE, start=start, frame=frame, units=UNITS)
    arm = chain.arm
    expected_dof = 30 if start is None else 15
    assert arm.dof == expected_dof and arm.ee == SITE
    assert arm.joint_names[:3] == (
        ("Hips_Zrotation", "Hips_Yrotation", "Hips_Xrotation")
        if start is None
        else ("RightArm_Zrotation", "RightArm_Yrotation", "RightArm_Xrotation")
    )
    pose = skeleton_fk(cmu, np.array([frame]), UNITS)
    k = pose.names.index(SITE)
    got = forward_batch(arm, chain.angles(cmu, [frame]))
    assert np.allclose(got.pos[0], pose.pos[0, k], atol=1e-12)
    assert np.allclose(got.rot[0], pose.rot[0, k], atol=1e-12)
    data = mujoco.MjData(arm.model)
    data.qpos[:] = arm.qpos(chain.angles(cmu, [frame])[0])
    mujoco.mj_kinematics(arm.model, data)
    assert np.allclose(data.site_xpos[arm.ee_id], pose.pos[0, k], atol=1e-12)


def test_chain_moves_like_the_skeleton_where_the_start_stays(cmu: Clip) -> None:
    """From the RightArm, built at frame 10: at another frame's angles the hand is where the
    skeleton's is relative to the RightArm's frame at that frame."""
    chain = skeleton_chain(cmu, SITE, start="RightArm", frame=10)
    pose = skeleton_fk(cmu, np.array([10, 50]))
    arm_k = cmu.skeleton.index("RightShoulder")
    hand = forward_batch(chain.arm, chain.angles(cmu, [50])).pos[0]
    local = pose.rot[0, arm_k].T @ (hand - pose.pos[0, arm_k])
    expected = pose.rot[1, arm_k].T @ (pose.pos[1, cmu.skeleton.index(SITE)] - pose.pos[1, arm_k])
    assert np.allclose(local, expected, atol=1e-9 * skeleton_size(cmu))


@pytest.mark.parametrize(
    ("method", "with_rot"),
    [("ccd", False), ("fabrik", False), ("dls", False), ("dls", True), ("ccd", True)],
)
def test_solvers_reach_frame_l_from_frame_k(cmu: Clip, method: str, with_rot: bool) -> None:
    """Ground truth from the capture: frame L's End Site is reachable (frame L's angles reach
    it). The solvers reach it from frame K's pose; their angles need not be frame L's (30
    hinges for a 6-D target: the null space is 24-dimensional), only the End Site must match."""
    first, last = 20, 60
    chain = skeleton_chain(cmu, SITE, frame=last, units=UNITS, limit_margin=0.2)
    pose = skeleton_fk(cmu, np.array([last]), UNITS)
    site = pose.names.index(SITE)
    target = Target.make(pose.pos[0, site], rot=pose.rot[0, site] if with_rot else None)
    q_k, q_l = chain.angles(cmu, [first, last])
    result = ik.solve(chain.arm, target, q0=q_k, method=method, time_limit=None)
    assert result.converged, (result.status, result.pos_err, result.rot_err)
    assert result.pos_err <= 1e-5 and (not with_rot or result.rot_err <= 1e-5)
    reached = forward_batch(chain.arm, result.q[None])
    assert np.linalg.norm(reached.pos[0] - pose.pos[0, site]) <= 1e-5
    assert chain.arm.within_limits(result.q)
    apart = np.abs(result.q - q_l)
    assert apart.max() > 1e-3  # the null space: another pose with the same End Site
    assert np.linalg.norm(forward_batch(chain.arm, q_l[None]).pos[0] - pose.pos[0, site]) < 1e-12


def test_fabrik_with_orientation_is_a_result_not_an_exception(cmu: Clip) -> None:
    chain = skeleton_chain(cmu, SITE, frame=60, units=UNITS, limit_margin=0.2)
    pose = skeleton_fk(cmu, np.array([60]), UNITS)
    site = pose.names.index(SITE)
    target = Target.make(pose.pos[0, site], rot=pose.rot[0, site])
    result = ik.solve(
        chain.arm,
        target,
        q0=chain.angles(cmu, [20])[0],
        method="fabrik",
        time_limit=None,
        max_iter=100,
    )
    assert result.status.value in ("converged", "iteration_limit")
    assert np.all(np.isfinite(result.q)) and chain.arm.within_limits(result.q)
    assert result.pos_err < 0.01


def test_range_of_motion_limits_hold_every_captured_frame(cmu: Clip) -> None:
    margin = np.radians(5)
    chain = skeleton_chain(cmu, SITE, units=UNITS, limit_margin=margin)
    angles = chain.angles(cmu)
    arm = chain.arm
    assert np.all(arm.limited)
    assert np.allclose(arm.lower, angles.min(axis=0) - margin)
    assert np.allclose(arm.upper, angles.max(axis=0) + margin)
    assert np.all(arm.within_limits(angles))
    lower, upper = range_of_motion(cmu, chain.columns, 0.0)
    assert np.all(angles >= lower - 1e-12) and np.all(angles <= upper + 1e-12)
    unlimited = skeleton_chain(cmu, SITE, units=UNITS)
    assert not unlimited.arm.limited.any()


def test_chain_errors_name_the_choices(cmu: Clip) -> None:
    with pytest.raises(
        InputError, match=r"no joint or End Site named 'RightHand_End'.*RightHandIndex1_End"
    ):
        skeleton_chain(cmu, "RightHand_End")
    with pytest.raises(InputError, match="'LeftArm' is not on the way"):
        skeleton_chain(cmu, SITE, start="LeftArm")
    with pytest.raises(InputError, match="margin"):
        skeleton_chain(cmu, SITE, limit_margin=-1.0)
    with pytest.raises(InputError, match="frame 75 is outside"):
        skeleton_chain(cmu, SITE, frame=75)
