"""The kernel's forward kinematics, Jacobian and pose error against MuJoCo's own (mj_kinematics,
mj_comPos, mj_jacSite / mj_jacBody, mju_subQuat) to 1e-12 on every bundled arm, the shared
scenes and random chains compiled by MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reachctl.controller.ik.kernel.fk import forward, jacobian, pose_error, quat_to_matrix
from reachctl.controller.ik.packed import COS_TWIST, SIN_TURN, SIN_TWIST, packed
from reachctl.controller.model.arm import Arm, load_arm
from sim_tests.mujoco_truth import mujoco_kinematics

TOL = 1e-12


def worst_deviation(arm: Arm, frames: np.ndarray, q: np.ndarray) -> float:
    """The largest deviation of the kernel's anchors, axes, end-effector pose and Jacobian
    (with the chain ``frames``) from MuJoCo's over the configurations ``q`` (N, dof)."""
    joints = packed(arm).joints
    data = mujoco.MjData(arm.model)
    rots = np.zeros((arm.dof, 9))
    anchors, axes, ee, jac = (
        np.zeros((arm.dof, 3)),
        np.zeros((arm.dof, 3)),
        np.zeros(12),
        np.zeros((6, arm.dof)),
    )
    scratch = np.zeros(arm.dof), np.zeros(arm.dof)
    worst = 0.0
    for row in q:
        _, pos, mat, mj_jac = mujoco_kinematics(arm, row, data)
        forward(frames, joints, row, 0, rots, anchors, axes, ee, *scratch)
        jacobian(joints, anchors, axes, ee, jac)
        worst = max(
            worst,
            np.abs(ee[9:] - pos).max(),
            np.abs(ee[:9] - mat.reshape(-1)).max(),
            np.abs(anchors - data.xanchor[arm.joint_ids]).max(),
            np.abs(axes - data.xaxis[arm.joint_ids]).max(),
            np.abs(jac - mj_jac).max(),
        )
    return float(worst)


def test_the_kernel_is_mujoco_on_every_arm(any_arm: Arm) -> None:
    q = np.random.default_rng(1).uniform(*any_arm.span, size=(200, any_arm.dof))
    assert worst_deviation(any_arm, packed(any_arm).frames, q) <= TOL


def test_forward_from_a_joint_on_is_the_whole_forward(any_arm: Arm) -> None:
    # FABRIK moves one joint at a time and evaluates the chain again from that joint only.
    arm, p = any_arm, packed(any_arm)
    rng = np.random.default_rng(5)
    whole = [np.zeros((arm.dof, 9)), np.zeros((arm.dof, 3)), np.zeros((arm.dof, 3)), np.zeros(12)]
    part = [np.zeros((arm.dof, 9)), np.zeros((arm.dof, 3)), np.zeros((arm.dof, 3)), np.zeros(12)]
    scratch = np.zeros(arm.dof), np.zeros(arm.dof)
    lower, upper = arm.span
    for _ in range(20):
        q = rng.uniform(lower, upper)
        forward(p.frames, p.joints, q, 0, *part, *scratch)
        start = int(rng.integers(arm.dof))
        q[start:] = rng.uniform(lower[start:], upper[start:])
        forward(p.frames, p.joints, q, start, *part, *scratch)
        forward(p.frames, p.joints, q, 0, *whole, *scratch)
        for a, b in zip(part, whole):
            assert np.array_equal(a, b)


def test_the_check_sees_a_perturbed_transform() -> None:
    # The comparison is not vacuous: a fixed translation off by 1e-9 m, a twist between joint
    # frames or the end effector's frame turned by 1e-9 rad, is seen.
    arm = load_arm("arm6")
    q = np.random.default_rng(2).uniform(*arm.span, size=(5, arm.dof))
    moved = packed(arm).frames.copy()
    moved[3, 10] += 1e-9
    assert worst_deviation(arm, moved, q) > 5e-10
    twisted = packed(arm).frames.copy()
    alpha = np.arctan2(twisted[2, SIN_TWIST], twisted[2, COS_TWIST]) + 1e-9
    twisted[2, COS_TWIST], twisted[2, SIN_TWIST] = np.cos(alpha), np.sin(alpha)
    assert worst_deviation(arm, twisted, q) > 1e-10
    turned = packed(arm).frames.copy()
    c, s = np.cos(1e-9), np.sin(1e-9)
    turned[-1, :9] = (
        turned[-1, :9].reshape(3, 3) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    ).ravel()
    assert worst_deviation(arm, turned, q) > 1e-10


def _unit(v: list[float]) -> np.ndarray:
    a = np.asarray(v)
    return a / np.linalg.norm(a)


_VECTOR = st.lists(st.floats(-0.4, 0.4), min_size=3, max_size=3)
_DIRECTION = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) > 0.1
)
_QUAT = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 0.1
)
_LINK = st.tuples(_VECTOR, _QUAT, st.booleans(), _DIRECTION, _VECTOR, st.floats(-1.0, 1.0))


def _fmt(v: object) -> str:
    return " ".join(f"{x:.17g}" for x in np.asarray(v, dtype=float))


def random_chain(links: list[tuple], site: tuple) -> str:
    """The MJCF of a serial chain: per link a body (pos, quat), a hinge or slide joint (axis,
    anchor offset, ref), and at the end a site (pos, quat)."""
    xml, close = [], []
    for k, (pos, quat, slide, axis, anchor, ref) in enumerate(links):
        kind = "slide" if slide and k % 3 == 2 else "hinge"
        xml.append(
            f'<body pos="{_fmt(pos)}" quat="{_fmt(_unit(quat))}">'
            f'<inertial pos="0 0 0" mass="1" diaginertia="1e-3 1e-3 1e-3"/>'
            f'<joint name="j{k}" type="{kind}" axis="{_fmt(axis)}" pos="{_fmt(anchor)}"'
            f' ref="{ref:.17g}" range="-2.5 2.5"/>'
        )
        close.append("</body>")
    xml.append(f'<site name="ee" pos="{_fmt(site[0])}" quat="{_fmt(_unit(site[1]))}"/>')
    body = "".join(xml) + "".join(close)
    return f'<mujoco><compiler angle="radian"/><worldbody>{body}</worldbody></mujoco>'


@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(links=st.lists(_LINK, min_size=1, max_size=7), site=st.tuples(_VECTOR, _QUAT))
def test_the_kernel_is_mujoco_on_random_chains(links: list[tuple], site: tuple) -> None:
    arm = load_arm(mujoco.MjModel.from_xml_string(random_chain(links, site)))
    q = np.random.default_rng(3).uniform(*arm.span, size=(20, arm.dof))
    assert worst_deviation(arm, packed(arm).frames, q) <= TOL


@pytest.mark.parametrize(
    ("axis", "site_quat"),
    [
        ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 1.2e-7)),  # MuJoCo puts the site in its body's frame
        ((0.0, 0.001953125, -1.0), (1.0, 0.0, 0.0, 0.0)),  # an axis within 0.002 rad of -z
    ],
)
def test_near_degenerate_frames_are_mujocos(
    axis: tuple[float, ...], site_quat: tuple[float, ...]
) -> None:
    # Found by the random chains' shrinking: a site turned by 2.4e-7 rad, which the compiler
    # takes as its body's frame (site_sameframe), and an axis nearly opposite z, whose frame
    # the packing turns to z.
    link = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], False, list(axis), [0.0, 0.0, 0.0], 0.0)
    arm = load_arm(
        mujoco.MjModel.from_xml_string(random_chain([link], ([0.0, 0.0, 0.0], list(site_quat))))
    )
    q = np.random.default_rng(3).uniform(*arm.span, size=(20, arm.dof))
    assert worst_deviation(arm, packed(arm).frames, q) <= TOL


def test_slides_between_twisted_hinges_are_mujocos() -> None:
    # A slide keeps the turn about its axis that the packing gives a hinge's angle.
    rng = np.random.default_rng(8)
    links = [
        (rng.uniform(-0.3, 0.3, 3).tolist(), rng.normal(size=4).tolist(), True,
         rng.normal(size=3).tolist(), rng.uniform(-0.1, 0.1, 3).tolist(), 0.3)
        for _ in range(6)
    ]  # fmt: skip
    site = (rng.uniform(-0.1, 0.1, 3).tolist(), rng.normal(size=4).tolist())
    arm = load_arm(mujoco.MjModel.from_xml_string(random_chain(links, site)))
    assert np.count_nonzero(arm.is_slide) == 2
    assert abs(packed(arm).frames[3, SIN_TURN]) > 1e-3  # the slide j2 keeps a turn
    q = np.random.default_rng(3).uniform(*arm.span, size=(50, arm.dof))
    assert worst_deviation(arm, packed(arm).frames, q) <= TOL


def test_the_pose_error_is_mujocos(any_arm: Arm) -> None:
    # The orientation error's size is the angle MuJoCo's mju_subQuat gives; the position error
    # is the end effector's offset from the target.
    arm = any_arm
    p = packed(arm)
    rng = np.random.default_rng(4)
    anchors, axes, ee = np.zeros((arm.dof, 3)), np.zeros((arm.dof, 3)), np.zeros(12)
    trot, e, quat, rotvec = np.zeros(9), np.zeros(6), np.zeros(4), np.zeros(3)
    scratch = np.zeros(arm.dof), np.zeros(arm.dof)
    for row in rng.uniform(*arm.span, size=(50, arm.dof)):
        target_pos = rng.normal(size=3)
        target_quat = _unit(rng.normal(size=4).tolist())
        quat_to_matrix(target_quat, trot)
        forward(p.frames, p.joints, row, 0, np.zeros((arm.dof, 9)), anchors, axes, ee, *scratch)
        pos2, rot2 = pose_error(ee, target_pos, trot, True, e)
        mujoco.mju_mat2Quat(quat, ee[:9].copy())
        mujoco.mju_subQuat(rotvec, target_quat, quat)
        assert np.sqrt(rot2) == pytest.approx(np.linalg.norm(rotvec), abs=1e-12)
        assert np.allclose(e[:3], ee[9:] - target_pos, atol=1e-15)
        assert pos2 == pytest.approx(float(e[:3] @ e[:3]), rel=1e-15)
        assert pose_error(ee, target_pos, trot, False, e)[1] == 0.0
