"""Workspace maps: for every point of a grid, batched IK (``ik.solve_batch``) from home, the
manipulability and joint-limit margin of the answer and, asked to, the physics validation of
the reach to it from home. World frame, metres, radians, N·m.

The grid is cut into chunks of ``chunk`` points in grid order; chunk i is solved with seed
``seed + i``, so the map is the same on any executor and any number of workers.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from reachctl.controller.cluster.log import fingerprint
from reachctl.controller.cluster.work import Work, cached
from reachctl.controller.errors import InputError, ReachctlError
from reachctl.controller.ik import solve_batch
from reachctl.controller.ik.target import Target
from reachctl.controller.model.arm import Arm
from reachctl.controller.model.kinematics import jacobian_batch
from reachctl.controller.motion.trajectory import joint_trajectory
from reachctl.controller.pipeline.rig import Rig
from reachctl.controller.sim.tolerances import Tolerances
from reachctl.controller.sim.validate import validate
from reachctl.controller.sweep.grid import Grid
from reachctl.controller.sweep.rigs import RigSpec

CHUNK = 256
"""Default points per chunk."""


def manipulability(jac: np.ndarray) -> np.ndarray:
    """Yoshikawa's measure of Jacobians (N, rows, dof): √det(J Jᵀ) (√det(Jᵀ J) for a chain
    of fewer joints than rows), computed as the product of J's singular values, which keeps
    its precision near a singularity where the determinant loses it."""
    return np.prod(np.linalg.svd(jac, compute_uv=False), axis=1)


def limit_margin(arm: Arm, q: np.ndarray) -> np.ndarray:
    """The smallest distance (rad, m for slides) of any limited joint of ``q`` (N, dof) from
    its limits; inf for a chain without limits."""
    margin = np.minimum(q - arm.lower, arm.upper - q)
    margin = np.where(arm.limited, margin, np.inf)
    return np.min(margin, axis=1)


@dataclass(frozen=True)
class WorkspaceSpec:
    """What to map: the rig, the grid, the orientation (w, x, y, z; None: position only)."""

    rig: RigSpec
    grid: Grid
    quat: tuple[float, ...] | None = None
    validate: bool = False
    duration: float | None = None
    """Seconds of each validated reach (None: the fastest within the limits)."""
    seed: int = 0
    chunk: int = CHUNK

    def __post_init__(self) -> None:
        if self.chunk < 1:
            raise InputError(f"--chunk must be at least 1, got {self.chunk}")
        if self.quat is not None:
            Target.make((0.0, 0.0, 0.0), self.quat)

    def bounds(self, index: int) -> tuple[int, int]:
        start = index * self.chunk
        return start, min(start + self.chunk, self.grid.size)

    @property
    def chunks(self) -> int:
        return -(-self.grid.size // self.chunk)


@dataclass(frozen=True)
class WorkspaceJob:
    spec: WorkspaceSpec
    index: int


def _validate_points(
    rig: Rig, points: np.ndarray, q: np.ndarray, reached: np.ndarray, spec: WorkspaceSpec
) -> dict[str, list[Any]]:
    """The validation of the reach from home to each reached point (others: unreachable)."""
    n, dof = len(points), rig.arm.dof
    outcome = ["unreachable"] * n
    effort = np.full(n, np.nan)
    hold = np.full((n, dof), np.nan)
    hold_ratio = np.full(n, np.nan)
    for i in np.flatnonzero(reached):
        try:
            trajectory = joint_trajectory(
                np.stack([rig.arm.home, q[i]]),
                rig.limits,
                rate=rig.rate,
                profile=rig.profile,
                duration=spec.duration,
            )
            report = validate(
                rig.arm, trajectory, Target.make(points[i], spec.quat), rig.limits, Tolerances()
            )
        except ReachctlError as exc:
            outcome[i] = f"error: {exc}"
            continue
        outcome[i] = "pass" if report.ok else ",".join(report.reasons)
        effort[i], hold_ratio[i] = report.peak_effort_ratio, report.hold_ratio
        hold[i] = report.hold_torque
    return {
        "outcome": outcome,
        "peak_effort_ratio": effort.tolist(),
        "hold_torque": hold.tolist(),
        "hold_ratio": hold_ratio.tolist(),
    }


def map_points(rig: Rig, points: np.ndarray, spec: WorkspaceSpec, seed: int) -> dict[str, Any]:
    """The columns of the map at ``points`` (M, 3), as JSON-able lists."""
    arm, n = rig.arm, len(points)
    quat = None if spec.quat is None else np.tile(spec.quat, (n, 1))
    solved = solve_batch(
        arm,
        points,
        quat,
        q0=arm.home,
        pos_tol=rig.solver.pos_tol,
        rot_tol=rig.solver.rot_tol,
        seed=seed,
    )
    rows = 3 if spec.quat is None else 6
    jac = jacobian_batch(arm, solved.q)[:, :rows]
    columns: dict[str, Any] = {
        "reached": solved.converged.tolist(),
        "q": solved.q.tolist(),
        "pos_err": solved.pos_err.tolist(),
        "rot_err": solved.rot_err.tolist(),
        "status": solved.status.tolist(),
        "manipulability": manipulability(jac).tolist(),
        "limit_margin": limit_margin(arm, solved.q).tolist(),
        "error": [""] * n,
    }
    if spec.validate:
        columns.update(_validate_points(rig, points, solved.q, solved.converged, spec))
    return columns


def run_chunk(job: WorkspaceJob) -> dict[str, Any]:
    """One chunk of the map, on a worker (its rig built once per worker)."""
    spec = job.spec
    rig = cached(("rig", spec.rig), spec.rig.load)
    start, stop = spec.bounds(job.index)
    return map_points(rig, spec.grid.points(start, stop), spec, spec.seed + job.index)


def failed_chunk(job: WorkspaceJob, message: str) -> dict[str, Any]:
    """The columns of a chunk that kept failing: nothing reached, the error on every point."""
    start, stop = job.spec.bounds(job.index)
    n, dof = stop - start, job.spec.rig.dof
    nan = [float("nan")] * n
    columns: dict[str, Any] = {
        "reached": [False] * n,
        "q": [[float("nan")] * dof] * n,
        **{key: nan for key in ("pos_err", "rot_err", "manipulability", "limit_margin")},
        "status": [-1] * n,
        "error": [message] * n,
    }
    if job.spec.validate:
        columns.update(outcome=["error"] * n, peak_effort_ratio=nan, hold_ratio=nan)
        columns["hold_torque"] = [[float("nan")] * dof] * n
    return columns


def workspace_work(spec: WorkspaceSpec) -> Work:
    """The chunks of the map of ``spec``."""
    jobs = [WorkspaceJob(spec, i) for i in range(spec.chunks)]
    sizes = [b - a for a, b in map(spec.bounds, range(spec.chunks))]
    mark = fingerprint("workspace", [spec])
    return Work("workspace", run_chunk, jobs, sizes, failed_chunk, mark)


@dataclass(frozen=True)
class WorkspaceMap:
    """The map: row i is grid point i. Metres, radians, N·m, world frame."""

    points: np.ndarray
    reached: np.ndarray
    q: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    status: np.ndarray
    manipulability: np.ndarray
    limit_margin: np.ndarray
    error: np.ndarray
    shape: np.ndarray
    """(3,) points along x, y and z."""
    joint_names: np.ndarray
    quat: np.ndarray
    """(4,) the target orientation, NaN for position-only."""
    outcome: np.ndarray | None = None
    peak_effort_ratio: np.ndarray | None = None
    hold_torque: np.ndarray | None = None
    hold_ratio: np.ndarray | None = None

    def save(self, path: Path) -> None:
        """Write the map as a compressed npz (one array per field; no pickles)."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        try:
            np.savez_compressed(path, **{k: v for k, v in arrays.items() if v is not None})
        except OSError as exc:
            raise InputError(f"{path}: {exc.strerror or exc}") from None


def assemble(
    spec: WorkspaceSpec, chunks: list[dict[str, Any]], joints: tuple[str, ...]
) -> WorkspaceMap:
    """The map from its chunks' columns, in grid order."""

    def column(key: str, dtype: Any = float) -> np.ndarray:
        return np.concatenate([np.asarray(c[key], dtype=dtype) for c in chunks])

    validated = spec.validate
    return WorkspaceMap(
        points=spec.grid.points(),
        reached=column("reached", bool),
        q=column("q").reshape(-1, len(joints)),
        pos_err=column("pos_err"),
        rot_err=column("rot_err"),
        status=column("status", np.int8),
        manipulability=column("manipulability"),
        limit_margin=column("limit_margin"),
        error=column("error", str),
        shape=np.array(spec.grid.shape),
        joint_names=np.array(joints),
        quat=np.full(4, np.nan) if spec.quat is None else np.array(spec.quat),
        outcome=column("outcome", str) if validated else None,
        peak_effort_ratio=column("peak_effort_ratio") if validated else None,
        hold_torque=column("hold_torque").reshape(-1, len(joints)) if validated else None,
        hold_ratio=column("hold_ratio") if validated else None,
    )
