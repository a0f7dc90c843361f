"""Captured motion as reach targets: an End Site's path over a clip, mapped into an arm's
workspace, solved frame by frame with warm starts, timed within the servos' limits (slowed
where they cannot keep up), validated in MuJoCo; the outcome says what to stream.

The path is taken with the clip's y up turned to the arm's z up, then put into the arm's world
frame by a Mapping (pipeline.path_fit), given or fitted. Metres, radians, seconds; world frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from reachctl.controller import ik
from reachctl.controller.ik.target import IKResult, Target
from reachctl.controller.mocap.clip import Clip, Units
from reachctl.controller.mocap.fk import skeleton_fk
from reachctl.controller.model.arm import Arm
from reachctl.controller.model.kinematics import forward_batch
from reachctl.controller.motion.timing import TimedPath, time_path
from reachctl.controller.motion.trajectory import Trajectory, joint_trajectory
from reachctl.controller.pipeline.path_fit import Mapping, fit_path
from reachctl.controller.pipeline.reach import ReachOutcome
from reachctl.controller.pipeline.rig import Rig
from reachctl.controller.sim.tolerances import Tolerances
from reachctl.controller.sim.validate import validate


@dataclass(frozen=True)
class FollowOutcome:
    """What following a path did: every frame's target and IK answer, the timed motion, the
    validation (as a reach of the last frame's target, with what to stream; it fails as
    ``unreachable`` when a frame is out of reach) and the simulated end effector along the
    path."""

    site: str
    frames: np.ndarray
    """(F,) the clip's frame of each target."""
    mapping: Mapping
    targets: np.ndarray
    """(F, 3) m, world frame."""
    solved: tuple[IKResult, ...]
    timed: TimedPath
    approach: float
    """s of the joint move from the start to the first frame's answer, before the path."""
    reach: ReachOutcome
    times: np.ndarray
    """(S,) s from the start of the motion: the end of each control period on the path."""
    achieved: np.ndarray
    """(S, 3) the simulated end effector at those times."""
    wanted: np.ndarray
    """(S, 3) the captured path at the same point of it (its targets interpolated)."""
    tracking_err: np.ndarray
    """(S,) m, its distance from the captured path's point of the same time (lagging along the
    path counts)."""

    @property
    def path_deviation(self) -> np.ndarray:
        """(S,) m, the simulated end effector's distance from the nearest point of the captured
        path (its targets joined by straight segments): how far off the path, lag aside."""
        start, step = self.targets[:-1], np.diff(self.targets, axis=0)
        if len(step) == 0:
            return np.linalg.norm(self.achieved - self.targets[0], axis=1)
        rel = self.achieved[:, None] - start[None]
        length2 = np.maximum(np.einsum("kj,kj->k", step, step), 1e-300)
        t = np.clip(np.einsum("skj,kj->sk", rel, step) / length2, 0.0, 1.0)
        gap = rel - t[..., None] * step[None]
        return np.sqrt(np.einsum("skj,skj->sk", gap, gap).min(axis=1))

    @property
    def ok(self) -> bool:
        return self.reach.ok

    @property
    def reached(self) -> np.ndarray:
        """(F,) True where IK reached the frame's target within the solver's tolerance."""
        return np.array([r.converged for r in self.solved])

    @property
    def ik_err(self) -> np.ndarray:
        """(F,) m, distance of each frame's IK answer from its target."""
        return np.array([r.pos_err for r in self.solved])


def captured_path(clip: Clip, site: str, frames: slice | None = None) -> tuple[np.ndarray, ...]:
    """(frame indices (F,), End Site positions (F, 3)) in the file's units, turned z up."""
    picked = clip.frame_range(frames)
    pose = skeleton_fk(clip, picked, Units(z_up=True))
    return picked, pose.pos[:, clip.skeleton.index(site, "End Site or joint")]


def solve_path(
    rig: Rig, targets: np.ndarray, start: np.ndarray, *, until_miss: bool = False
) -> tuple[IKResult, ...]:
    """IK of every target, each from the answer before (the first from ``start``); with
    ``until_miss`` it stops after the first target not reached."""
    options = rig.solver
    solve = partial(
        ik.solve,
        rig.arm,
        method="dls" if options.method == "auto" else options.method,
        pos_tol=options.pos_tol,
        rot_tol=options.rot_tol,
        time_limit=options.time_limit,
    )
    results: list[IKResult] = []
    q = start
    for point in targets:
        result = solve(Target.make(point), q0=q)
        results.append(result)
        if until_miss and not result.converged:
            break
        q = result.q
    return tuple(results)


def _motion(
    rig: Rig, start: np.ndarray, q: np.ndarray, period: float
) -> tuple[Trajectory, TimedPath, float]:
    """The move from ``start`` to the first answer, then the timed path: one trajectory."""
    approach = joint_trajectory(
        np.stack([start, q[0]]), rig.limits, rate=rig.rate, profile=rig.profile
    )
    timed = time_path(q, period, rig.limits, rate=rig.rate)
    path = timed.trajectory
    shift = approach.duration + (1.0 / rig.rate if approach.duration > 0 else 0.0)
    if approach.duration == 0:
        return path, timed, 0.0
    joined = Trajectory(
        np.concatenate([approach.times, shift + path.times]),
        np.concatenate([approach.q, path.q]),
        np.concatenate([approach.qd, path.qd]),
        np.concatenate([approach.qdd, path.qdd]),
    )
    return joined, timed, shift


def _along_path(
    outcome_times: np.ndarray, shift: float, timed: TimedPath, targets: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Which trace samples are on the path, and the captured target at each of them."""
    on_path = outcome_times >= shift
    u = np.interp(outcome_times[on_path] - shift, timed.trajectory.times, timed.u)
    frames = np.arange(len(targets))
    wanted = np.stack([np.interp(u, frames, targets[:, i]) for i in range(3)], axis=1)
    return on_path, wanted


def follow(
    rig: Rig,
    clip: Clip,
    site: str,
    *,
    mapping: Mapping | None = None,
    frames: slice | None = None,
    q0: object = None,
    tolerances: Tolerances | None = None,
) -> FollowOutcome:
    """Follow ``site``'s path over ``frames`` of ``clip`` with ``rig``'s arm from ``q0``
    (default home): ``mapping`` None fits the path into the arm's reachable workspace."""
    arm: Arm = rig.arm
    start = arm.home.copy() if q0 is None else arm.clip(arm.check_q(q0))
    picked, path = captured_path(clip, site, frames)
    if mapping is None:
        mapping = fit_path(rig, path, start, partial(solve_path, rig, until_miss=True))
    targets = mapping.apply(path)
    solved = solve_path(rig, targets, start)
    q = np.stack([r.q for r in solved])
    trajectory, timed, shift = _motion(rig, start, q, clip.frame_time)
    tol = tolerances or Tolerances()
    final = Target.make(targets[-1])
    report = validate(arm, trajectory, final, rig.limits, tol, keep_trace=True)
    missed = [r.pos_err for r in solved if not r.converged]
    if missed:
        report = report.with_failures(
            f"unreachable: {len(missed)} of {len(solved)} frames out of reach (IK up to"
            f" {1e3 * max(missed):.1f} mm away); the path cannot be followed"
        )
    reach = ReachOutcome(final, solved[-1], trajectory, report, tol)
    assert report.trace is not None
    on_path, wanted = _along_path(report.trace.times, shift, timed, targets)
    achieved = forward_batch(arm, report.trace.q_sim[on_path]).pos
    err = np.linalg.norm(achieved - wanted, axis=1)
    return FollowOutcome(
        site,
        picked,
        mapping,
        targets,
        solved,
        timed,
        shift,
        reach,
        report.trace.times[on_path],
        achieved,
        wanted,
        err,
    )
