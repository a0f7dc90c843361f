"""The peers of ``reachctl bench ik`` and MuJoCo's forward kinematics every result is checked with.

Each peer is built from the arm's own fixed transforms (the figures MuJoCo compiled), so that all
solve the same chain: ikpy (a chain of URDF links), Robotics Toolbox for Python (an ETS whose
joints are Rz / tz after a fixed rotation taking z onto the joint's axis; its C++ ``ik_LM``),
TRAC-IK (pytracik, on a URDF written from the transforms) and mink (on the arm's MjModel itself).
Joint values of a peer are q - q_ref (MuJoCo's qpos0), its limits shifted alike. Each peer's FK
is compared with MuJoCo's on random configurations and the worst deviation printed.
"""

from __future__ import annotations

import functools
import importlib.util
import operator
import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from reachctl.controller.ik.target import Target
from reachctl.controller.model.arm import Arm
from reachctl.controller.model.rotations import quat_from_matrix, rpy_from_matrix

PEER_ITER = 500
"""Iteration cap of mink's loop (the time limit normally ends it first)."""
FK_CHECKS = 20
"""Random configurations on which each peer's FK is compared with MuJoCo's."""


@dataclass
class Truth:
    """The arm's own MjModel and an MjData: MuJoCo's FK of a result."""

    arm: Arm

    def __post_init__(self) -> None:
        self.data = mujoco.MjData(self.arm.model)
        self.quat = np.empty(4)
        self.rotvec = np.empty(3)

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position and rotation matrix at ``q`` (mj_kinematics)."""
        d, arm = self.data, self.arm
        d.qpos[:] = arm.qpos(q)
        mujoco.mj_kinematics(arm.model, d)
        if arm.ee_kind == "site":
            return d.site_xpos[arm.ee_id], d.site_xmat[arm.ee_id].reshape(3, 3)
        return d.xpos[arm.ee_id], d.xmat[arm.ee_id].reshape(3, 3)

    def errors(self, q: np.ndarray, target: Target) -> tuple[float, float]:
        pos, mat = self.pose(q)
        pos_err = float(np.linalg.norm(pos - target.pos))
        if target.quat is None:
            return pos_err, 0.0
        mujoco.mju_mat2Quat(self.quat, mat.reshape(-1))
        mujoco.mju_subQuat(self.rotvec, target.quat, self.quat)
        return pos_err, float(np.linalg.norm(self.rotvec))

    def fk_deviation(self, fk: Any, rng: np.random.Generator) -> float:
        """The worst deviation (m, and of the rotation's entries) of a peer's ``fk(q)`` -> 4×4
        from MuJoCo's over FK_CHECKS random configurations."""
        worst = 0.0
        lower, upper = self.arm.span
        for q in rng.uniform(lower, upper, size=(FK_CHECKS, self.arm.dof)):
            frame = np.asarray(fk(q))
            pos, rot = self.pose(q)
            worst = max(worst, float(np.abs(frame[:3, 3] - pos).max()))
            worst = max(worst, float(np.abs(frame[:3, :3] - rot).max()))
        return worst


def _transform(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rot, pos
    return out


class Ikpy:
    """ikpy on a chain built from the arm's fixed transforms (its MJCF import mis-reads default
    axes and childclass ranges); no time limit (its optimiser runs to its own end)."""

    name = "ikpy"
    module = "ikpy"

    def __init__(self, arm: Arm, truth: Truth, rng: np.random.Generator) -> None:
        from ikpy.chain import Chain
        from ikpy.link import OriginLink, URDFLink

        lower, upper = arm.span
        links = [OriginLink()]
        for k in range(arm.dof):
            kind = "prismatic" if arm.is_slide[k] else "revolute"
            axis = arm.axes[k]
            links.append(URDFLink(
                name=arm.joint_names[k], origin_translation=arm.fixed_pos[k],
                origin_orientation=rpy_from_matrix(arm.fixed_rot[k]),
                rotation=None if arm.is_slide[k] else axis,
                translation=axis if arm.is_slide[k] else None,
                bounds=(lower[k] - arm.q_ref[k], upper[k] - arm.q_ref[k]), joint_type=kind,
            ))  # fmt: skip
        links.append(URDFLink(name="ee", origin_translation=arm.fixed_pos[-1],
                              origin_orientation=rpy_from_matrix(arm.fixed_rot[-1]),
                              joint_type="fixed"))  # fmt: skip
        self.chain = Chain(links, active_links_mask=[False, *([True] * arm.dof), False])
        self.arm = arm
        self.fk_check = truth.fk_deviation(
            lambda q: self.chain.forward_kinematics(self._full(q)), rng
        )

    def _full(self, q: np.ndarray) -> np.ndarray:
        return np.concatenate([[0.0], q - self.arm.q_ref, [0.0]])

    def solve(self, target: Target, q0: np.ndarray, tol: float, time_limit: float) -> np.ndarray:
        del tol, time_limit
        out = self.chain.inverse_kinematics(
            target_position=target.pos, target_orientation=target.rot,
            orientation_mode="all" if target.quat is not None else None,
            initial_position=self._full(q0),
        )  # fmt: skip
        return np.clip(np.asarray(out)[1:-1] + self.arm.q_ref, self.arm.lower, self.arm.upper)


class Mink:
    """mink on the arm's MjModel: one FrameTask (position and orientation cost 1, lm_damping 1
    as in its examples), solve_ik with damping 1e-3 and the configuration limit, integrated in
    place until within tolerance, the time limit or PEER_ITER steps; its FK is MuJoCo's."""

    name = "mink"
    module = "mink"

    def __init__(self, arm: Arm, truth: Truth, rng: np.random.Generator) -> None:
        del truth, rng
        import mink

        self.mink = mink
        self.arm = arm
        self.config = mink.Configuration(arm.model)
        self.task = mink.FrameTask(frame_name=arm.ee, frame_type=arm.ee_kind, position_cost=1.0,
                                   orientation_cost=1.0, lm_damping=1.0)  # fmt: skip
        self.limits = [mink.ConfigurationLimit(arm.model)]
        self.fk_check = 0.0

    def solve(self, target: Target, q0: np.ndarray, tol: float, time_limit: float) -> np.ndarray:
        mink = self.mink
        self.task.set_orientation_cost(1.0 if target.quat is not None else 0.0)
        wxyz = target.quat if target.quat is not None else np.array([1.0, 0.0, 0.0, 0.0])
        self.task.set_target(mink.SE3(np.concatenate([wxyz, target.pos])))
        self.config.update(self.arm.qpos(q0))
        deadline = time.perf_counter() + time_limit
        for _ in range(PEER_ITER):
            err = self.task.compute_error(self.config)
            if np.linalg.norm(err[:3]) <= tol and (
                target.quat is None or np.linalg.norm(err[3:]) <= tol
            ):
                break
            if time.perf_counter() > deadline:
                break
            vel = mink.solve_ik(self.config, [self.task], 0.01, "daqp", 1e-3, limits=self.limits)
            self.config.integrate_inplace(vel, 0.01)
        return np.clip(self.config.q[self.arm.qpos_adr], self.arm.lower, self.arm.upper)


def _z_onto(axis: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis onto the unit ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, axis), float(axis @ z)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


class Rtb:
    """Robotics Toolbox for Python's C++ Levenberg-Marquardt (``ETS.ik_LM``, Chan's damping, its
    defaults of 30 iterations and 100 searches, joint limits on) on an ETS of the arm's fixed
    transforms; its tolerance is on ½|e|², set to ½·tol² so that |e| ≤ tol. No time limit."""

    name = "rtb ik_LM"
    module = "roboticstoolbox"

    def __init__(self, arm: Arm, truth: Truth, rng: np.random.Generator) -> None:
        import roboticstoolbox as rtb

        lower, upper = arm.span
        carry, items = np.eye(4), list[Any]()
        for k in range(arm.dof):
            onto = _z_onto(arm.axes[k])
            fixed = rtb.ET.SE3(carry @ _transform(arm.fixed_rot[k] @ onto, arm.fixed_pos[k]))
            limits = [lower[k] - arm.q_ref[k], upper[k] - arm.q_ref[k]]
            joint = (rtb.ET.tz if arm.is_slide[k] else rtb.ET.Rz)(qlim=limits)
            items += [fixed, joint]
            carry = _transform(onto.T, np.zeros(3))
        items.append(rtb.ET.SE3(carry @ _transform(arm.fixed_rot[-1], arm.fixed_pos[-1])))
        ets: Any = functools.reduce(operator.mul, items)
        self.ets, self.arm = ets, arm
        self.fk_check = truth.fk_deviation(lambda q: ets.fkine(q - arm.q_ref).A, rng)

    def solve(self, target: Target, q0: np.ndarray, tol: float, time_limit: float) -> np.ndarray:
        del time_limit
        goal = _transform(np.eye(3) if target.rot is None else target.rot, target.pos)
        mask = None if target.quat is not None else np.array([1.0, 1, 1, 0, 0, 0])
        sol = self.ets.ik_LM(goal, q0=q0 - self.arm.q_ref, tol=0.5 * tol * tol, mask=mask)
        return np.clip(np.asarray(sol.q) + self.arm.q_ref, self.arm.lower, self.arm.upper)


def urdf(arm: Arm) -> str:
    """A URDF of the arm's chain from its fixed transforms: links base, l0.., ee; joint k's
    value is q - q_ref, within the shifted limits."""

    def xyz(v: np.ndarray) -> str:
        return " ".join(f"{x:.17g}" for x in v)

    lower, upper = arm.span
    parts, parent = ['<robot name="chain"><link name="base"/>'], "base"
    for k in range(arm.dof):
        kind = "prismatic" if arm.is_slide[k] else "revolute"
        lo, hi = lower[k] - arm.q_ref[k], upper[k] - arm.q_ref[k]
        parts.append(
            f'<link name="l{k}"/><joint name="j{k}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="l{k}"/><origin xyz="{xyz(arm.fixed_pos[k])}"'
            f' rpy="{xyz(rpy_from_matrix(arm.fixed_rot[k]))}"/><axis xyz="{xyz(arm.axes[k])}"/>'
            f'<limit lower="{lo:.17g}" upper="{hi:.17g}" effort="1" velocity="1"/></joint>'
        )
        parent = f"l{k}"
    parts.append(
        f'<link name="ee"/><joint name="ee_fixed" type="fixed"><parent link="{parent}"/>'
        f'<child link="ee"/><origin xyz="{xyz(arm.fixed_pos[-1])}"'
        f' rpy="{xyz(rpy_from_matrix(arm.fixed_rot[-1]))}"/></joint></robot>'
    )
    return "".join(parts)


class TracIk:
    """TRAC-IK (pytracik) on a URDF of the arm's transforms: Speed mode, the same time limit and
    tolerance (its epsilon), full pose only (it has no position-only mode)."""

    name = "trac-ik"
    module = "pytracik"

    def __init__(self, arm: Arm, truth: Truth, rng: np.random.Generator) -> None:
        import pytracik

        self.pytracik = pytracik
        self.arm = arm
        self.description = urdf(arm)
        self.solvers: dict[tuple[float, float], Any] = {}
        self.fk_check = truth.fk_deviation(
            lambda q: pytracik.fk(self._solver(0.005, 1e-5), q - arm.q_ref), rng
        )

    def _solver(self, time_limit: float, tol: float) -> Any:
        key = (time_limit, tol)
        if key not in self.solvers:
            speed = self.pytracik.SolveType.Speed
            self.solvers[key] = self.pytracik.TRAC_IK(
                "base", "ee", self.description, time_limit, tol, speed
            )
        return self.solvers[key]

    def solve(self, target: Target, q0: np.ndarray, tol: float, time_limit: float) -> np.ndarray:
        rot = np.eye(3) if target.rot is None else target.rot
        w, x, y, z = quat_from_matrix(rot)
        solver = self._solver(time_limit, tol)
        out = self.pytracik.ik(solver, q0 - self.arm.q_ref, *target.pos, x, y, z, w)
        q = np.asarray(out[1:]) + self.arm.q_ref if out[0] > 0 else q0
        return np.clip(q, self.arm.lower, self.arm.upper)


PEERS = (Ikpy, Mink, Rtb, TracIk)
"""Every peer, in the order of the table."""


def installed(no_peers: bool) -> tuple[list[Any], list[str]]:
    """The peers whose package is installed (none with ``no_peers``), and a line for each that
    is skipped, saying why."""
    if no_peers:
        return [], []
    found, skipped = [], []
    for peer in PEERS:
        if importlib.util.find_spec(peer.module) is None:
            skipped.append(f"{peer.name}: skipped, {peer.module} is not installed (bench extra)")
        else:
            found.append(peer)
    return found, skipped
