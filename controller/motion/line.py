"""Cartesian straight lines: the end effector on a segment (and one fixed turn), IK at every
sample seeded from the one before, timed within the joint limits.

Radians, rad/s, rad/s², seconds; metres for the end-effector path, world frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from reachctl.controller import ik
from reachctl.controller.errors import InputError
from reachctl.controller.ik.target import Target
from reachctl.controller.model.arm import Arm
from reachctl.controller.model.kinematics import ChainPose, forward
from reachctl.controller.model.rotations import matrix_slerp
from reachctl.controller.motion.limits import JointLimits
from reachctl.controller.motion.trajectory import (
    Trajectory,
    check_rate,
    joint_trajectory,
    sample_times,
    sampled,
    unit_profile,
)

LINE_MARGIN = 1.02
"""A Cartesian line's duration over the shortest its finite-difference rates allow."""
LINE_PASSES = 4
"""At most this many samplings of a line to find its duration."""


@dataclass(frozen=True)
class LinePlan:
    """A Cartesian straight line: its trajectory, or where and why it cannot be followed."""

    trajectory: Trajectory | None
    problem: str = ""
    """Empty when the line was planned; else what went wrong and where."""
    fraction: float = 1.0
    """How far along the line (0..1) the plan got."""

    @property
    def ok(self) -> bool:
        return self.trajectory is not None


@dataclass(frozen=True)
class _Samples:
    """One sampling of the line: times (K,), path fractions s (K,), positions (K, 3), targets."""

    times: np.ndarray
    s: np.ndarray
    pos: np.ndarray
    targets: list[Target]


def _sample_line(start: ChainPose, target: Target, duration: float, rate: float) -> _Samples:
    """Targets along the line with a quintic time law over ``duration`` seconds."""
    times = sample_times(duration, rate)
    tau = np.minimum(times / duration, 1.0)
    s = unit_profile("quintic", tau, np.full_like(tau, 0.5))[0]
    pos = start.pos + s[:, None] * (target.pos - start.pos)
    goal_rot = target.rot
    if goal_rot is None:
        targets = [Target.make(p) for p in pos]
    else:
        rots = matrix_slerp(start.rot, goal_rot, s)
        targets = [Target.make(p, rot=r) for p, r in zip(pos, rots)]
    return _Samples(times, s, pos, targets)


def _solve_line(
    solve: Callable[..., ik.IKResult], q_start: np.ndarray, targets: list[Target]
) -> tuple[np.ndarray, int, ik.IKResult | None]:
    """IK at every target, each seeded from the previous answer; stops at the first failure."""
    q = np.empty((len(targets), len(q_start)))
    q[0] = q_start
    for k in range(1, len(targets)):
        result = solve(targets[k], q0=q[k - 1])
        if not result.converged:
            return q[:k], k, result
        q[k] = result.q
    return q, len(targets), None


def _first_jump(q: np.ndarray, s: np.ndarray, jump_ratio: float, min_jump: float) -> int | None:
    """The first step whose joint motion per unit of path is a jump, or None."""
    step = np.abs(np.diff(q, axis=0)).max(axis=1)
    path_step = np.diff(s)
    moving = path_step > 1e-12
    per_path = np.where(moving, step / np.where(moving, path_step, 1.0), 0.0)
    typical = float(np.median(per_path[moving])) if moving.any() else 0.0
    jumps = np.flatnonzero((per_path > jump_ratio * typical) & (step > min_jump))
    return int(jumps[0]) if len(jumps) else None


def _jump_problem(q: np.ndarray, line: _Samples, k: int, length: float, limits: JointLimits) -> str:
    step = np.abs(q[k + 1] - q[k])
    j = int(np.argmax(step))
    return (
        f"joint {limits.name(j)} jumps {step[j]:.3f} rad between t = {line.times[k]:.2f} s"
        f" and {line.times[k + 1]:.2f} s ({100 * line.s[k]:.0f}% of the line,"
        f" {1e3 * length * line.s[k]:.0f} mm along it, pos {np.round(line.pos[k], 4).tolist()})"
    )


def cartesian_line(
    arm: Arm,
    q_start: object,
    target: Target,
    limits: JointLimits,
    *,
    rate: float,
    duration: float | None = None,
    method: str = "dls",
    pos_tol: float = 1e-4,
    rot_tol: float = 1e-3,
    time_limit: float = 0.05,
    jump_ratio: float = 10.0,
    min_jump: float = 0.02,
) -> LinePlan:
    """The end effector on a straight line from its pose at ``q_start`` to ``target``.

    The position moves along the segment and, when the target has an orientation, the
    orientation turns about one fixed axis, both with a quintic time law. IK runs at every
    sample seeded from the previous one. A step whose joint motion per unit of path is more than
    ``jump_ratio`` times the median (and more than ``min_jump`` rad) is a jump: the line cannot
    be followed continuously and the plan says where. With ``duration`` None the line takes the
    shortest time within the joint limits (estimated from the sampled joint path). The IK
    ``method`` should stay near its seed: "auto" means "dls" here, since a closed form may pick
    another branch of a redundant arm at every sample.
    """
    rate = check_rate(rate)
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InputError(f"a straight line needs a positive duration in seconds, got {duration}")
    q0 = arm.check_q(q_start)
    start = forward(arm, q0)
    solve = partial(
        ik.solve,
        arm,
        method="dls" if method == "auto" else method,
        pos_tol=pos_tol,
        rot_tol=rot_tol,
        time_limit=time_limit,
    )
    end = solve(target, q0=q0)
    if not end.converged:
        return LinePlan(None, f"no IK solution at the end of the line ({end.status.value})", 0.0)
    if duration is None:
        guess = joint_trajectory(np.stack([q0, end.q]), limits, rate=rate).duration
        duration_try = max(guess, 2.0 / rate)
    else:
        duration_try = duration

    line_pass = partial(_line_pass, solve, q0, start, target, limits, rate, duration)
    for _ in range(LINE_PASSES):
        plan, duration_try = line_pass(duration_try, (jump_ratio, min_jump))
        if plan is not None:
            return plan
    return LinePlan(
        None, f"the line's timing did not settle within the joint limits ({duration_try:.2f} s)"
    )


def _line_pass(
    solve: Callable[..., ik.IKResult],
    q0: np.ndarray,
    start: ChainPose,
    target: Target,
    limits: JointLimits,
    rate: float,
    duration: float | None,
    duration_try: float,
    jump: tuple[float, float],
) -> tuple[LinePlan | None, float]:
    """One sampling of the line over ``duration_try`` seconds: a plan (or why there is none),
    or None and the next duration to try."""
    line = _sample_line(start, target, duration_try, rate)
    q, reached, failed = _solve_line(solve, q0, line.targets)
    if failed is not None:
        where = reached / max(len(line.targets) - 1, 1)
        problem = (
            f"IK fails at {100 * where:.0f}% of the line, t = {line.times[reached]:.2f} s,"
            f" pos {np.round(line.pos[reached], 4).tolist()} ({failed.status.value})"
        )
        return LinePlan(None, problem, float(line.s[reached])), duration_try
    k = _first_jump(q, line.s, *jump)
    if k is not None:
        length = float(np.linalg.norm(target.pos - start.pos))
        return LinePlan(
            None, _jump_problem(q, line, k, length, limits), float(line.s[k])
        ), duration_try
    trajectory, stretch = sampled(q, line.times, limits)
    if duration is not None:
        if stretch > 1.0 + 1e-9:
            raise InputError(
                f"a {duration:g} s straight line is too fast: it needs about"
                f" {duration * stretch:.2f} s within the joint limits"
            )
        return LinePlan(trajectory), duration
    retimed = math.ceil(duration_try * stretch * LINE_MARGIN * rate - 1e-9) / rate
    if stretch <= 1.0 and (stretch >= LINE_MARGIN**-2 or retimed >= duration_try - 1e-12):
        return LinePlan(trajectory), duration_try
    return None, retimed
