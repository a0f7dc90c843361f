"""Closed-form IK of planar 2- and 3-link chains, optionally after a base yaw joint.

A chain whose hinges are all parallel (axis a) moves in a plane: link k's direction in that
plane is φ_k + Σ_{i≤k} s_i m_i, with φ_k its angle at zero motion, s_i = ±1 the sense of
joint i's axis along a and m_i = q_i - qpos0_i. Two links of in-plane lengths d1, d2 reach
(x, y) when (d1 - d2)² ≤ x² + y² ≤ (d1 + d2)², with
    β2 = ±acos((x² + y² - d1² - d2²) / (2 d1 d2)),
    β1 = atan2(y, x) - atan2(d2 sin β2, d1 + d2 cos β2)
(β1 the first link's direction, β2 the second's relative to it): the two elbow solutions.
Three links reduce to two at the wrist point T' = T - d3·u: u from the target orientation when
given, else the point at distance d3 from T closest to the root; if that choice is out of reach
or of the limits, the other wrist points around T are searched. A base yaw joint (desk4) is
solved first: it must turn the arm's plane through the target (two solutions, front and back).
Solutions are wrapped by 2π into the limits; the one closest to ``q0`` is returned.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from reachctl.controller.ik.memo import per_arm
from reachctl.controller.ik.target import Budget, IKResult, MethodNotApplicable, Status, Target
from reachctl.controller.model.arm import Arm
from reachctl.controller.model.kinematics import forward
from reachctl.controller.model.rotations import rotate_about_axis, rotation_angle

_PARALLEL = 1.0 - 1e-9
_TINY = 1e-12
WRIST_SAMPLES = 180
"""Wrist directions tried when the preferred wrist point of a 3-link chain fails."""


@dataclass(frozen=True, eq=False)
class Planar:
    """The planar geometry of an arm at zero motion of every joint (world frame, m, rad)."""

    yaw: bool
    """Whether joint 0 is a base yaw joint before the planar chain."""
    first: int
    """Index of the first planar joint."""
    root: np.ndarray
    """Anchor of the first planar joint."""
    axis: np.ndarray
    """The planar joints' common axis a."""
    basis: np.ndarray
    """(2, 3): in-plane unit vectors e1, e2 with e1 × e2 = a."""
    lengths: np.ndarray
    """In-plane length of each planar link (the last one to the end effector)."""
    phi: np.ndarray
    """In-plane direction of each link at zero motion."""
    signs: np.ndarray
    """+1 where the joint axis is a, -1 where it is -a."""
    height: float
    """Offset of the end effector from the root along a (constant)."""
    last_local: np.ndarray
    """The last planar link (last joint anchor to end effector) in the end-effector frame."""
    yaw_anchor: np.ndarray
    yaw_axis: np.ndarray
    q_ref: np.ndarray


def _structure(arm: Arm) -> Planar | str:
    """The planar structure of ``arm``, or the reason it has none."""
    if arm.is_slide.any():
        return f"joint {arm.joint_names[int(np.argmax(arm.is_slide))]!r} is a slide"
    pose = forward(arm, arm.q_ref)
    axes = pose.joint_axes
    for yaw in (False, True):
        first = int(yaw)
        count = arm.dof - first
        if count not in (2, 3):
            continue
        axis = axes[first]
        dots = axes[first:] @ axis
        if np.any(np.abs(dots) < _PARALLEL):
            continue
        if yaw and abs(float(axes[0] @ axis)) > _PARALLEL:
            continue
        points = pose.points[first:]
        links = np.diff(points, axis=0)
        e1 = np.cross(axis, [1.0, 0.0, 0.0])
        if np.linalg.norm(e1) < 0.1:
            e1 = np.cross(axis, [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        inplane = links @ np.stack([e1, e2]).T
        return Planar(
            yaw=yaw,
            first=first,
            root=points[0],
            axis=axis,
            basis=np.stack([e1, e2]),
            lengths=np.linalg.norm(inplane, axis=1),
            phi=np.arctan2(inplane[:, 1], inplane[:, 0]),
            signs=np.sign(dots),
            height=float((pose.pos - points[0]) @ axis),
            last_local=pose.rot.T @ links[-1],
            yaw_anchor=pose.joint_pos[0],
            yaw_axis=axes[0],
            q_ref=arm.q_ref.copy(),
        )
    names = ", ".join(f"{n!r}" for n in arm.joint_names)
    return (
        f"its {arm.dof} joints ({names}) are neither 2 or 3 parallel hinges nor a yaw joint"
        " followed by 2 or 3 parallel hinges"
    )


_planar = per_arm(_structure)


def applies(arm: Arm) -> bool:
    """Whether ``arm`` has a planar structure the closed form covers."""
    return isinstance(_planar(arm), Planar)


def planar_structure(arm: Arm) -> Planar:
    """The planar structure of ``arm``; raises MethodNotApplicable saying why it has none."""
    found = _planar(arm)
    if isinstance(found, str):
        raise MethodNotApplicable(
            f"analytic IK does not apply to {arm.name}: {found} (use ccd, fabrik or dls)"
        )
    return found


def two_link(
    x: np.ndarray, y: np.ndarray, d1: float, d2: float, free: tuple[float, float] = (0.0, 0.0)
) -> tuple[np.ndarray, ...]:
    """Both elbow solutions (β1, β2) of a planar 2-link chain for targets (x, y) (arrays).

    Returns β1 (2, ...), β2 (2, ...) (row 0 elbow +, row 1 elbow -) and ``valid`` (...): the
    target within (d1 - d2)² ≤ x² + y² ≤ (d1 + d2)². Outside, β2 is clipped: the arm stretched
    (or folded) towards the target. A zero-length link leaves an angle free: it takes its value
    from ``free`` (β1, β2), and the other link points at the target.
    """
    r2 = x * x + y * y
    heading = np.arctan2(y, x)
    shape = (2, *np.shape(x))
    if d1 < _TINY or d2 < _TINY:
        valid = np.abs(np.sqrt(r2) - max(d1, d2)) <= 1e-9
        if d2 < _TINY:
            beta1, beta2 = heading, np.full(np.shape(x), free[1])
        else:
            beta1, beta2 = np.full(np.shape(x), free[0]), heading - free[0]
        return np.broadcast_to(beta1, shape), np.broadcast_to(beta2, shape), valid
    c2 = (r2 - d1 * d1 - d2 * d2) / (2.0 * d1 * d2)
    valid = np.abs(c2) <= 1.0 + 1e-12
    beta2_pos = np.arccos(np.clip(c2, -1.0, 1.0))
    beta2 = np.stack([beta2_pos, -beta2_pos])
    beta1 = heading - np.arctan2(d2 * np.sin(beta2), d1 + d2 * np.cos(beta2))
    return beta1, beta2, valid


def _share(motion: np.ndarray, arm: Arm, p: Planar, i: int, j: int) -> None:
    """Joints i and j around a zero-length link turn the chain about one point: only
    s_i m_i + s_j m_j matters. Move the split into both joints' limits where possible."""
    si, sj = p.signs[i - p.first], p.signs[j - p.first]
    total = (si * motion[..., i] + sj * motion[..., j] + np.pi) % (2.0 * np.pi) - np.pi
    lo_i, hi_i = arm.lower[i] - p.q_ref[i], arm.upper[i] - p.q_ref[i]
    lo_j, hi_j = arm.lower[j] - p.q_ref[j], arm.upper[j] - p.q_ref[j]
    # m_j = sj (total - si m_i) within [lo_j, hi_j]  <=>  m_i within [a, b]:
    ends = si * (total[..., None] - sj * np.array([lo_j, hi_j]))
    a = np.maximum(ends.min(axis=-1), lo_i)
    b = np.minimum(ends.max(axis=-1), hi_i)
    new_i = np.where(a <= b, np.clip(motion[..., i], a, b), motion[..., i])
    motion[..., i] = new_i
    motion[..., j] = sj * (total - si * new_i)


def _edge_headings(flat: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(Y, 4) last-link directions that put the wrist point exactly on the inner and the outer
    edge of the first two links' annulus (where the sampled directions cannot land exactly;
    with a zero-length link the annulus is a circle and only these reach)."""
    d1, d2, d3 = (float(v) for v in lengths)
    dist = np.hypot(flat[:, 0], flat[:, 1])[:, None]
    heading = np.arctan2(flat[:, 1], flat[:, 0])[:, None]
    radii = np.array([abs(d1 - d2), d1 + d2])[None]
    with np.errstate(divide="ignore", invalid="ignore"):
        cosine = (dist**2 + d3**2 - radii**2) / (2.0 * d3 * dist)
    spread = np.arccos(np.clip(np.nan_to_num(cosine, nan=2.0), -1.0, 1.0))
    return np.concatenate([heading - spread, heading + spread], axis=1)


def _wrap(values: np.ndarray, q0: np.ndarray, arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """Hinge values (M, dof) shifted by 2πk to the representative within the limits closest
    to ``q0``; and which rows then lie within the limits."""
    k0 = np.round((q0 - values) / (2.0 * np.pi))
    options = values[None] + 2.0 * np.pi * (k0[None] + np.array([0.0, -1.0, 1.0])[:, None, None])
    inside = (options >= arm.lower - 1e-12) & (options <= arm.upper + 1e-12)
    score = np.where(inside, np.abs(options - q0), np.inf)
    pick = np.argmin(score, axis=0)
    wrapped = np.take_along_axis(options, pick[None], axis=0)[0]
    return wrapped, np.isfinite(np.take_along_axis(score, pick[None], axis=0)[0]).all(axis=1)


def _yaws(p: Planar, target: Target, q0: np.ndarray) -> tuple[np.ndarray, ...]:
    """The base yaw motions (Y,) that turn the arm's plane through the target, whether each
    does so exactly (Y,), and the target relative to the planar root after each (Y, 3). Without
    a yaw joint: one motion 0 and the target as it is."""
    if not p.yaw:
        return np.zeros(1), np.ones(1, dtype=bool), (target.pos - p.root)[None]
    r = target.pos - p.yaw_anchor
    along = (r @ p.yaw_axis) * p.yaw_axis
    perp = r - along
    alpha = float(p.axis @ perp)
    beta = -float(p.axis @ np.cross(p.yaw_axis, perp))
    needed = p.height - float(p.axis @ (p.yaw_anchor - p.root)) - float(p.axis @ along)
    radius = math.hypot(alpha, beta)
    if radius < _TINY:
        yaws = np.array([q0[0] - p.q_ref[0]])
        yaw_ok = np.array([abs(needed) <= 1e-9])
    else:
        gamma = math.atan2(beta, alpha)
        ratio = needed / radius
        spread = math.acos(max(-1.0, min(1.0, ratio)))
        yaws = np.array([gamma + spread, gamma - spread])
        yaw_ok = np.full(2, abs(ratio) <= 1.0 + 1e-12)
    return yaws, yaw_ok, p.yaw_anchor + rotate_about_axis(p.yaw_axis, -yaws, r) - p.root


def _wrists(
    p: Planar, target: Target, yaws: np.ndarray, flat: np.ndarray, scan: bool
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray | None]:
    """For the target in the plane ``flat`` (Y, 2) after each yaw: the last link's directions
    (Y, W) (None for two links), the wrist points' coordinates wx, wy (Y, W) the first two links
    must reach, and the direction towards the target of a position target (Y, 1), else None.
    With ``scan`` a position target's wrist directions sweep the circle around it."""
    if len(p.lengths) != 3:
        return None, flat[:, :1], flat[:, 1:], None
    toward = None
    if target.quat is not None:
        last = target.rot @ p.last_local
        last = rotate_about_axis(p.yaw_axis, -yaws, last) if p.yaw else last[None]
        ldir = last @ p.basis.T
        heading3 = np.arctan2(ldir[:, 1], ldir[:, 0])[:, None]  # (Y, 1)
    else:
        toward = np.arctan2(flat[:, 1], flat[:, 0])[:, None]
        if scan:
            grid = toward + np.linspace(0.0, 2.0 * np.pi, WRIST_SAMPLES, endpoint=False)
            heading3 = np.concatenate([grid, _edge_headings(flat, p.lengths)], axis=1)
        else:
            heading3 = toward
    wx = flat[:, :1] - p.lengths[2] * np.cos(heading3)
    wy = flat[:, 1:] - p.lengths[2] * np.sin(heading3)
    return heading3, wx, wy, toward


def _motions(
    p: Planar, arm: Arm, q0: np.ndarray, yaws: np.ndarray, wrists: tuple
) -> tuple[np.ndarray, np.ndarray]:
    """Joint motions (2, Y, W, dof) of both elbows for each yaw and wrist point, and whether the
    first two links reach the wrist point (Y, W)."""
    heading3, wx, wy, _ = wrists
    phi, signs, lengths, f = p.phi, p.signs, p.lengths, p.first
    start = q0[f : f + 2] - p.q_ref[f : f + 2]  # a zero-length link keeps its joint at q0
    free = (phi[0] + signs[0] * start[0], phi[1] - phi[0] + signs[1] * start[1])
    beta1, beta2, valid = two_link(wx, wy, float(lengths[0]), float(lengths[1]), free)
    motion = np.empty((2, *wx.shape, arm.dof))
    if p.yaw:
        motion[..., 0] = yaws[None, :, None]
    motion[..., f] = signs[0] * (beta1 - phi[0])
    motion[..., f + 1] = signs[1] * (beta2 - (phi[1] - phi[0]))
    if heading3 is not None:
        motion[..., f + 2] = signs[2] * ((heading3[None] - phi[2]) - (beta1 + beta2 - phi[1]))
    for k in range(len(lengths) - 1):
        if lengths[k] < _TINY:
            _share(motion, arm, p, f + k, f + k + 1)
    return motion, valid


def _candidates(
    p: Planar, arm: Arm, target: Target, q0: np.ndarray, scan: bool
) -> tuple[np.ndarray, ...]:
    """Candidate configurations (M, dof), whether each is exact (M,), and the preferred rank."""
    yaws, yaw_ok, rel = _yaws(p, target, q0)
    flat = rel @ p.basis.T  # (Y, 2) target in the plane
    axial_ok = np.abs(rel @ p.axis - p.height) <= 1e-9
    wrists = _wrists(p, target, yaws, flat, scan)
    motion, valid = _motions(p, arm, q0, yaws, wrists)
    shape = motion.shape[:-1]
    exact = np.broadcast_to(valid[None] & (yaw_ok & axial_ok)[None, :, None], shape)
    heading3, toward = wrists[0], wrists[3]
    if heading3 is not None and toward is not None:
        # Preference: the wrist direction closest to the one towards the root.
        turn = np.abs((heading3 - toward + np.pi) % (2.0 * np.pi) - np.pi)
        rank = np.broadcast_to(turn[None], shape)
    else:
        rank = np.zeros(shape)
    values = (motion + p.q_ref).reshape(-1, arm.dof)
    return values, exact.reshape(-1), rank.reshape(-1)


def _new_data(arm: Arm) -> mujoco.MjData:
    data = mujoco.MjData(arm.model)
    data.qpos[:] = arm.home_qpos
    return data


_data = per_arm(_new_data)
"""``_data(arm)``: an MjData of the arm's own model, joints off the chain at home (not thread
safe)."""


def _errors(arm: Arm, q: np.ndarray, target: Target) -> tuple[float, float]:
    """(position error m, orientation error rad, 0 without one) of ``q`` for ``target``, by
    mj_kinematics of the arm's own model."""
    data = _data(arm)
    data.qpos[arm.qpos_adr] = q
    mujoco.mj_kinematics(arm.model, data)
    if arm.ee_kind == "site":
        pos, mat = data.site_xpos[arm.ee_id], data.site_xmat[arm.ee_id]
    else:
        pos, mat = data.xpos[arm.ee_id], data.xmat[arm.ee_id]
    pos_err = math.dist(pos.tolist(), target.pos.tolist())
    if target.rot is None:
        return pos_err, 0.0
    return pos_err, float(rotation_angle(mat.reshape(3, 3), target.rot))


def solve_analytic(
    arm: Arm,
    target: Target,
    q0: np.ndarray,
    budget: Budget,
) -> IKResult:
    """The closed-form solution closest to ``q0``; ``solutions`` holds every exact one found
    within the limits (both elbows, both yaws, for the preferred wrist point)."""
    start = time.perf_counter()
    q0 = arm.clip(q0)
    p = planar_structure(arm)
    values, exact, rank = _candidates(p, arm, target, q0, scan=False)
    wrapped, inside = _wrap(values, q0, arm)
    good = exact & inside
    if not good.any() and len(p.lengths) == 3 and target.quat is None:
        # The wrist point towards the root fails: search the others around the target.
        values, exact, rank = _candidates(p, arm, target, q0, scan=True)
        wrapped, inside = _wrap(values, q0, arm)
        good = exact & inside
    solutions: list[np.ndarray] = []
    if good.any():
        best_rank = rank[good].min()
        pool = np.flatnonzero(good & (rank <= best_rank + 1e-12))
        solutions = [wrapped[i].copy() for i in pool]
        if target.quat is not None:
            rot_ok = [_errors(arm, q, target)[1] <= budget.rot_tol for q in solutions]
            if any(rot_ok):
                pool = pool[np.array(rot_ok)]
        choice = pool[np.argmin(np.linalg.norm(wrapped[pool] - q0, axis=1))]
        q = wrapped[choice]
    else:
        # No exact solution within the limits: the pose closest to the target, clipped.
        clipped = np.clip(wrapped, arm.lower, arm.upper)
        preferred = clipped[rank <= 1e-12]
        errors = [_errors(arm, c, target) for c in preferred]
        q = preferred[int(np.argmin([e[0] + e[1] for e in errors]))]
    pos_err, rot_err = _errors(arm, q, target)
    if pos_err <= budget.pos_tol and (target.quat is None or rot_err <= budget.rot_tol):
        status = Status.CONVERGED
    else:
        status = Status.UNREACHABLE
    return IKResult(
        q=q.copy(),
        status=status,
        iterations=1,
        pos_err=pos_err,
        rot_err=rot_err,
        time=time.perf_counter() - start,
        method="analytic",
        history=(math.hypot(pos_err, rot_err),) if budget.record else (),
        solutions=tuple(solutions),
    )
