"""Skeleton forward kinematics against hand-worked cases (channel orders, position channels on
every joint, units), against pybvh on every frame of the shared clip and of a clip with mixed
channel orders, and the End Site velocity from the chain Jacobian against finite differences."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from reachctl.controller.errors import InputError
from reachctl.controller.mocap.bvh import parse_bvh
from reachctl.controller.mocap.chain import skeleton_chain, skeleton_size
from reachctl.controller.mocap.clip import Clip, Units
from reachctl.controller.mocap.fk import (
    _globals,
    _values,
    channel_rates,
    site_jacobian,
    site_velocity,
    skeleton_fk,
)
from sim_tests.conftest import shared_clip
from sim_tests.mocap.conftest import chain_bvh
from sim_tests.mujoco_truth import mujoco_kinematics

S30, C30, H = 0.5, np.sqrt(3) / 2, np.sqrt(0.5)


@pytest.mark.parametrize(
    ("channels", "values", "child", "end"),
    [
        # R = Rz(90) Rx(90): x -> y; y -> z
        ("3 Zrotation Xrotation Yrotation", "90 90 0", (0, 1, 0), (0, 1, 1)),
        # R = Rx(90) Rz(90): x -> z; y -> -x
        ("3 Xrotation Zrotation Yrotation", "90 90 0", (0, 0, 1), (-1, 0, 1)),
        # R = Ry(90) Rx(90): x -> -z; y -> x
        ("3 Yrotation Zrotation Xrotation", "90 0 90", (0, 0, -1), (1, 0, -1)),
        # R = Ry(30) Rx(-45): x -> (cos 30, 0, -sin 30); y -> (-sin 30 · √½, √½, -cos 30 · √½)
        ("2 Yrotation Xrotation", "30 -45", (C30, 0, -S30), (C30 - S30 * H, H, -S30 - C30 * H)),
    ],
    ids=["ZXY", "XZY", "YZX", "YX"],
)
def test_channel_orders_against_hand_worked_cases(
    channels: str, values: str, child: tuple, end: tuple
) -> None:
    clip = parse_bvh(chain_bvh(channels, [values]))
    pose = skeleton_fk(clip)
    assert pose.names == ("Root", "Child", "Child_End")
    assert np.allclose(pose.pos[0], [(0, 0, 0), child, end], atol=1e-12)


def test_position_channels_replace_the_offset_on_every_joint() -> None:
    six = "6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
    clip = parse_bvh(
        chain_bvh(
            six,
            ["1 2 3 90 0 0 2 0 0 0 0 90"],
            child_channels=six,
            child_offset="9 9 9",
            root_offset="50 50 50",
        )
    )
    # Root at (1, 2, 3) turned Rz(90); Child at Root + Rz(90)(2, 0, 0) = (1, 4, 3), turned
    # Rx(90): the End Site's (0, 1, 0) -> Rx -> (0, 0, 1) -> Rz -> (0, 0, 1).
    assert np.allclose(skeleton_fk(clip).pos[0], [(1, 2, 3), (1, 4, 3), (1, 4, 4)], atol=1e-12)


def test_a_partial_position_channel_replaces_its_component_only() -> None:
    clip = parse_bvh(
        chain_bvh(
            "3 Zrotation Yrotation Xrotation",
            ["0 0 0 7"],
            child_channels="1 Yposition",
            child_offset="9 9 9",
        )
    )
    assert np.allclose(skeleton_fk(clip).pos[0], [(0, 0, 0), (9, 7, 9), (9, 8, 9)])


def test_units_scale_and_turn_y_up_to_z_up() -> None:
    clip = parse_bvh(chain_bvh("3 Zrotation Xrotation Yrotation", ["90 90 0"]))
    pose = skeleton_fk(clip, units=Units(0.01, z_up=True))
    # (x, y, z) y up -> (x, -z, y) z up, times 0.01: End (0, 1, 1) -> (0, -0.01, 0.01)
    assert np.allclose(pose.pos[0, 2], [0, -0.01, 0.01])
    file = skeleton_fk(clip)
    assert np.allclose(
        pose.rot[0, 1] @ [0, 1, 0], Units(1, True).matrix @ file.rot[0, 1] @ [0, 1, 0]
    )


def _pybvh_positions(path: object) -> tuple[np.ndarray, list[str]]:
    pybvh = pytest.importorskip("pybvh")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = pybvh.read_bvh_file(path, world_up="+y")
    return reference.node_positions(), [n.name for n in reference.nodes]


def test_fk_agrees_with_pybvh_on_every_frame_of_the_shared_clip(cmu: Clip) -> None:
    expected, names = _pybvh_positions(shared_clip())
    pose = skeleton_fk(cmu)
    assert [
        n.removeprefix("EndSite") + "_End" if n.startswith("EndSite") else n for n in names
    ] == list(pose.names)
    assert pose.pos.shape == expected.shape == (75, 38, 3)
    assert np.abs(pose.pos - expected).max() <= 1e-9 * skeleton_size(cmu)


def test_fk_agrees_with_pybvh_with_mixed_channel_orders(tmp_path, cmu: Clip) -> None:
    rng = np.random.default_rng(7)
    text = shared_clip().read_text()
    orders = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]

    def permute(_: re.Match) -> str:
        order = orders[rng.integers(len(orders))]
        return "CHANNELS 3 " + " ".join(f"{a}rotation" for a in order)

    text = re.sub(r"CHANNELS 3 Zrotation Yrotation Xrotation", permute, text)
    head, _ = text.split("MOTION")
    frames = rng.uniform(-180, 180, (20, cmu.skeleton.channel_count))
    frames[:, :3] = rng.uniform(-50, 50, (20, 3))
    body = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in frames)
    path = tmp_path / "mixed.bvh"
    path.write_text(f"{head}MOTION\nFrames: 20\nFrame Time: 0.01\n{body}\n")
    clip = parse_bvh(path.read_text())
    assert len({j.order for j in clip.skeleton.joints[1:]}) == 6
    expected, _ = _pybvh_positions(path)
    assert np.abs(skeleton_fk(clip).pos - expected).max() <= 1e-9 * skeleton_size(clip)


def _smooth_clip() -> Clip:
    """1000 Hz, 2 s of sinusoids on a root with position channels and two more joints."""
    t = np.arange(2000) / 1000.0
    columns = [
        10 * np.sin(t),
        5 * np.cos(2 * t),
        3 * t,  # root position
        40 * np.sin(1.3 * t),
        30 * np.cos(0.7 * t),
        20 * np.sin(2.1 * t),  # root Z X Y
        60 * np.sin(1.7 * t + 1),
        45 * np.cos(1.1 * t),  # child Y X
    ]
    frames = [" ".join(f"{v:.12f}" for v in row) for row in np.array(columns).T]
    text = chain_bvh(
        "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        frames,
        child_channels="2 Yrotation Xrotation",
        child_offset="4 2 1",
    ).replace("Frame Time: 0.01", "Frame Time: 0.001")
    return parse_bvh(text)


def test_site_velocity_matches_finite_differences_of_a_smooth_capture() -> None:
    clip = _smooth_clip()
    velocity = site_velocity(clip, "Child_End")
    pos = skeleton_fk(clip).pos[:, 2]
    fd = np.gradient(pos, clip.frame_time, axis=0)
    inner = slice(2, -2)
    peak = np.linalg.norm(fd, axis=1).max()
    assert np.abs(velocity[inner] - fd[inner]).max() < 1e-5 * peak


def test_jacobian_times_rates_is_the_derivative_of_fk(cmu: Clip) -> None:
    frame = np.array([30])
    chain = site_jacobian(cmu, "LeftHandIndex1_End", frame)
    rates = channel_rates(cmu)[frame][:, chain.columns][0]
    values = _values(cmu, frame)
    h = 1e-6
    step = np.zeros_like(values)
    step[0, chain.columns] = h * rates
    k = cmu.skeleton.index("LeftHandIndex1_End")
    ahead, behind = (
        _globals(cmu.skeleton, values + step)[0],
        _globals(cmu.skeleton, values - step)[0],
    )
    derivative = (ahead[0, k] - behind[0, k]) / (2 * h)
    assert np.allclose(chain.jac[0, :3] @ rates, derivative, rtol=1e-6, atol=1e-6)


def test_site_velocity_matches_finite_differences_of_the_shared_capture(cmu: Clip) -> None:
    site = "RightHandIndex1_End"
    velocity = site_velocity(cmu, site)
    pos = skeleton_fk(cmu).pos[:, cmu.skeleton.index(site)]
    fd = np.gradient(pos, cmu.frame_time, axis=0)
    inner = np.arange(3, cmu.frames - 1)  # frame 0 is a T-pose, frame 1 jumps from it
    err = np.linalg.norm(velocity[inner] - fd[inner], axis=1) / np.linalg.norm(fd, axis=1).max()
    # both are second order in the frame time: they agree within 2% of the peak speed but
    # where the root's Z angle leaps (its Y stays within 10° of -90°, near gimbal lock, where Z
    # and X turn fast and opposite: up to 80° in a frame), which differences of angles follow
    # badly
    assert np.median(err) < 0.002
    assert np.percentile(err, 90) < 0.02
    leaps = np.flatnonzero(np.abs(np.diff(cmu.motion[:, 3])) > 30.0)
    far = inner[err > 0.02]
    assert len(far) <= 8
    assert all(np.min(np.abs(leaps - f)) <= 2 for f in far), (far, leaps)


def test_the_chain_jacobian_is_mujocos(cmu: Clip) -> None:
    site, frame = "LeftToeBase_End", 40
    units = Units(0.0254, z_up=True)
    chain = skeleton_chain(cmu, site, frame=frame, units=units)
    arm = chain.arm
    mj_jac = mujoco_kinematics(arm, chain.angles(cmu, [frame])[0])[3]
    ours = site_jacobian(cmu, site, np.array([frame]), units=units)
    hinges = ours.jac[0][:, ours.rotational]
    assert tuple(np.array(ours.channels)[ours.rotational]) == arm.joint_names
    assert np.allclose(hinges[:3], mj_jac[:3], atol=1e-12)
    assert np.allclose(hinges[3:], mj_jac[3:], atol=1e-12)


def test_frames_outside_the_clip_are_refused(cmu: Clip) -> None:
    with pytest.raises(InputError, match="outside the clip"):
        skeleton_fk(cmu, np.array([0, 75]))
    with pytest.raises(InputError, match="frame indices"):
        site_velocity(cmu, "Head_End", np.array([0.5]))
    assert skeleton_fk(cmu, [3, 4]).pos.shape == (2, 38, 3)
