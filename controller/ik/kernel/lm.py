"""One Levenberg-Marquardt descent on a packed chain, compiled (the rules of :mod:`ik.lm`).

Each step linearises at q and minimises |e + J dq|² + λ|dq|² within the joint limits: the box-
constrained QP of (JᵀJ + λI, Jᵀe) (:func:`linalg.box_qp`), tried again with λ grown until a step
lowers |e|². For a position target on a chain of more than three joints the same step is first
solved in row space, a 3×3 system (:func:`_row_step`), and kept where it lies within the box
(most steps): the QP is formed only when it does not. A joint whose range is a full turn is left
out of the box (the solve wraps it). A redundant chain is pulled towards q0 in the damped null
space of J: adding -λ·c/(1 + λ)·(q0 - q) to Jᵀe moves it by about c·(q0 - q) along the null
space. After ACCEL_AFTER steps each step gets its geodesic acceleration (Transtrum and Sethna):
the curvature along dq from one more forward kinematics at h·dq, a = -(2/h)(JᵀJ + λI)⁻¹Jᵀ((e(q +
h·dq) - e)/h - J dq), added as a/2 where 2|a| ≤ ACCEL_RATIO·|dq|, then kept within the box.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from reachctl.controller.ik.kernel.clock import past
from reachctl.controller.ik.kernel.fk import forward, jacobian, pose_error
from reachctl.controller.ik.kernel.joints import angle_within
from reachctl.controller.ik.kernel.linalg import box_qp, cholesky, cholesky_solve
from reachctl.controller.ik.kernel.work import Work, carve
from reachctl.controller.ik.lm import (
    LAMBDA_MAX,
    LAMBDA_MIN,
    LAMBDA_PER_ERROR,
    LAMBDA_SHRINK,
    NU_START,
    PATIENT_ERROR,
    STALL_RATIO,
    STALL_WINDOW,
    STEP_CAP,
    SURE_GAIN,
)
from reachctl.controller.ik.packed import BOX_LOWER, BOX_UPPER, LOWER, SLIDE, UPPER, WRAPS

PULL_UNTIL = 1e-4
"""Below this |e|² the pull is left out of the step: it would move the chain by less than
NULL_GAIN·|e| (0.2 %) of its distance to q0."""
ACCEL_AFTER = 10
"""Steps of a descent after which each step gets its geodesic acceleration."""
ACCEL_PROBE = 0.1
"""Fraction h of the step at which the curvature along it is probed."""
ACCEL_RATIO = 0.75
"""Largest 2|a|/|dq| for which the acceleration a is added."""


@numba.njit(cache=True)
def evaluate(
    frames: np.ndarray,
    joints: np.ndarray,
    ws: np.ndarray,
    q: np.ndarray,
    tp: np.ndarray,
    full: bool,
    rotations: bool = False,
) -> tuple[float, float, float]:
    """FK of ``q`` into ``w`` (with each joint frame's rotation, w.rots, if ``rotations``: what
    a forward kinematics from a later joint starts from) and its pose error w.e: (|e|², squared
    position and orientation errors)."""
    w = carve(ws)
    forward(
        frames,
        joints,
        q,
        0,
        w.rots if rotations else w.rots[:0],
        w.anchors,
        w.axes,
        w.ee,
        w.cos,
        w.sin,
    )
    pos2, rot2 = pose_error(w.ee, tp, w.trot, full, w.e)
    return pos2 + rot2, pos2, rot2


@numba.njit(cache=True)
def root_turn(
    joints: np.ndarray, ws: np.ndarray, q: np.ndarray, tp: np.ndarray, near: float
) -> float:
    """The CCD turn (rad) of the first joint, a hinge, that points the end effector at ``tp``
    from ``q`` (FK in ``w``), within its limits; 0 for a slide or where the end effector or the
    target lies within ``near`` m of the axis."""
    w = carve(ws)
    if joints[0, SLIDE] != 0.0:
        return 0.0
    k0, k1, k2 = w.axes[0, 0], w.axes[0, 1], w.axes[0, 2]
    p0, p1, p2 = w.anchors[0, 0], w.anchors[0, 1], w.anchors[0, 2]
    ax, ay, az = w.ee[9] - p0, w.ee[10] - p1, w.ee[11] - p2
    bx, by, bz = tp[0] - p0, tp[1] - p1, tp[2] - p2
    cax, cay, caz = k1 * az - k2 * ay, k2 * ax - k0 * az, k0 * ay - k1 * ax
    cbx, cby, cbz = k1 * bz - k2 * by, k2 * bx - k0 * bz, k0 * by - k1 * bx
    near2 = near * near
    if cax * cax + cay * cay + caz * caz < near2 or cbx * cbx + cby * cby + cbz * cbz < near2:
        return 0.0
    cos_term = cax * cbx + cay * cby + caz * cbz
    sin_term = (
        k0 * (cay * cbz - caz * cby) + k1 * (caz * cbx - cax * cbz) + k2 * (cax * cby - cay * cbx)
    )
    turned = angle_within(
        q[0] + math.atan2(sin_term, cos_term),
        joints[0, LOWER],
        joints[0, UPPER],
        joints[0, WRAPS] != 0.0,
    )
    return turned - q[0]


@numba.njit(cache=True, inline="always")
def damping_taken(lam: float, err: float, err_new: float, predicted: float, sure: bool) -> float:
    """λ after a taken step (Nielsen's rule, :func:`ik.lm.damping_taken`; ``sure``: no
    prediction needed)."""
    if sure:
        lam *= LAMBDA_SHRINK
    else:
        actual = err - err_new
        gain = actual / predicted if predicted > actual else 1.0
        shrink = 1.0 - (2.0 * gain - 1.0) ** 3
        lam *= shrink if shrink > LAMBDA_SHRINK else LAMBDA_SHRINK
    return lam if lam > LAMBDA_MIN else LAMBDA_MIN


@numba.njit(cache=True, inline="always")
def _gradient(w: Work, rows: int, n: int) -> None:
    """w.grad = Jᵀe over the task's ``rows``."""
    jac, e = w.jac, w.e
    for i in range(n):
        s = 0.0
        for r in range(rows):
            s += jac[r, i] * e[r]
        w.grad[i] = s


@numba.njit(cache=True, inline="always")
def _normal(w: Work, rows: int, n: int) -> None:
    """w.a = JᵀJ over the task's ``rows``."""
    jac = w.jac
    for i in range(n):
        for k in range(i, n):
            s = 0.0
            for r in range(rows):
                s += jac[r, i] * jac[r, k]
            w.a[i, k] = s
            w.a[k, i] = s


@numba.njit(cache=True, inline="always")
def _gram(w: Work, n: int, pulled: bool) -> None:
    """w.gram = J Jᵀ of the position rows and w.jz = J z (0 unless ``pulled``)."""
    jac, g = w.jac, w.gram
    at = 0
    for r in range(3):
        for c in range(r, 3):
            s = 0.0
            for i in range(n):
                s += jac[r, i] * jac[c, i]
            g[at] = s
            at += 1
        s = 0.0
        if pulled:
            for i in range(n):
                s += jac[r, i] * w.z[i]
        w.jz[r] = s


@numba.njit(cache=True, inline="always")
def _row_step(joints: np.ndarray, w: Work, pull: float, lam: float) -> bool:
    """The step of a position target on a redundant chain by its 3×3 row-space system, when it
    lies within the box: dq = c·z - Jᵀ(JJᵀ + λI)⁻¹(e + c·Jz), c = pull/(1 + λ), which equals
    -(JᵀJ + λI)⁻¹(Jᵀe - λc·z) (push-through: (JᵀJ + λI)⁻¹Jᵀ = Jᵀ(JJᵀ + λI)⁻¹, and
    (JᵀJ + λI)⁻¹ = (I - Jᵀ(JJᵀ + λI)⁻¹J)/λ). Into w.dq; False where JJᵀ + λI is not positive
    definite or the step leaves the box (the full QP is due)."""
    g, jac, e, jz = w.gram, w.jac, w.e, w.jz
    c = pull / (1.0 + lam)
    d0 = g[0] + lam  # JJᵀ + λI = L D Lᵀ
    if not d0 > 0.0:
        return False
    l10, l20 = g[1] / d0, g[2] / d0
    d1 = g[3] + lam - l10 * g[1]
    if not d1 > 0.0:
        return False
    l21 = (g[4] - l20 * g[1]) / d1
    d2 = g[5] + lam - l20 * g[2] - l21 * l21 * d1
    if not d2 > 0.0:
        return False
    y0 = e[0] + c * jz[0]
    y1 = e[1] + c * jz[1] - l10 * y0
    y2 = e[2] + c * jz[2] - l20 * y0 - l21 * y1
    x2 = y2 / d2
    x1 = y1 / d1 - l21 * x2
    x0 = y0 / d0 - l10 * x1 - l20 * x2
    inside = True
    for i in range(w.q.shape[0]):
        dq = c * w.z[i] - (jac[0, i] * x0 + jac[1, i] * x1 + jac[2, i] * x2)
        w.dq[i] = dq
        inside = inside and joints[i, BOX_LOWER] - w.q[i] <= dq <= joints[i, BOX_UPPER] - w.q[i]
    return inside


@numba.njit(cache=True)
def _accelerate(
    frames: np.ndarray, joints: np.ndarray, ws: np.ndarray, tp: np.ndarray, full: bool, rows: int
) -> None:
    """Add the geodesic acceleration to w.dq (w.al the damped JᵀJ, w.e_here the error at q)."""
    w = carve(ws)
    n = w.q.shape[0]
    for i in range(n):
        w.trial[i] = w.q[i] + ACCEL_PROBE * w.dq[i]
    evaluate(frames, joints, ws, w.trial, tp, full)
    for r in range(rows):
        s = 0.0
        for i in range(n):
            s += w.jac[r, i] * w.dq[i]
        w.probe[r] = w.e[r] - w.e_here[r] - ACCEL_PROBE * s
    for i in range(n):
        s = 0.0
        for r in range(rows):
            s += w.jac[r, i] * w.probe[r]
        w.curve[i] = s
    for i in range(n):
        for k in range(n):
            w.chol[i, k] = w.al[i, k]
    if not cholesky(w.chol):
        return
    cholesky_solve(w.chol, w.curve, w.accel)
    scale = -2.0 / (ACCEL_PROBE * ACCEL_PROBE)
    acc2, dq2 = 0.0, 0.0
    for i in range(n):
        w.accel[i] *= scale
        acc2 += w.accel[i] * w.accel[i]
        dq2 += w.dq[i] * w.dq[i]
    if 2.0 * math.sqrt(acc2) <= ACCEL_RATIO * math.sqrt(dq2):
        for i in range(n):
            w.dq[i] = min(max(w.dq[i] + 0.5 * w.accel[i], w.box_lo[i]), w.box_hi[i])


@numba.njit(cache=True, inline="always")
def _setup_step(joints: np.ndarray, w: Work, pull: float, lam: float) -> None:
    """The damped matrix w.al = JᵀJ + λI, the box of the step and the pulled gradient."""
    n = w.q.shape[0]
    for i in range(n):
        for k in range(n):
            w.al[i, k] = w.a[i, k]
        w.al[i, i] += lam
        w.box_lo[i] = joints[i, BOX_LOWER] - w.q[i]
        w.box_hi[i] = joints[i, BOX_UPPER] - w.q[i]
        w.gpull[i] = w.grad[i] - lam * pull / (1.0 + lam) * w.z[i] if pull else w.grad[i]


@numba.njit(cache=True, inline="always")
def _record(hist: np.ndarray, count: int, err: float) -> int:
    """Append sqrt(err) to the history (if recorded and room is left): the new count."""
    if count < hist.shape[0]:
        hist[count] = math.sqrt(err)
        return count + 1
    return count


@numba.njit(cache=True, inline="always")
def _linearise(
    joints: np.ndarray, w: Work, q0: np.ndarray, err: float, pull_gain: float, rows: int,
    curved: bool,
) -> tuple[float, bool]:  # fmt: skip
    """The Jacobian, Jᵀe, the pull towards ``q0`` (w.z) and either JJᵀ (a position target on a
    redundant chain, solved in row space) or JᵀJ at w.q: (the pull's gain, whether row space)."""
    n = w.q.shape[0]
    jacobian(joints, w.anchors, w.axes, w.ee, w.jac)
    _gradient(w, rows, n)
    pull = 0.0
    if pull_gain and err > PULL_UNTIL:
        pull = pull_gain * min(1.0, math.sqrt(err))
        for i in range(n):
            w.z[i] = q0[i] - w.q[i]
    if curved:
        w.e_here[:] = w.e
    rowwise = rows == 3 and n > 3 and not curved
    if rowwise:
        _gram(w, n, pull != 0.0)
    else:
        _normal(w, rows, n)
    return pull, rowwise


@numba.njit(cache=True, inline="always")
def _step(
    joints: np.ndarray, w: Work, rows: int, pull: float, lam: float, rowwise: bool
) -> tuple[bool, bool]:
    """The step w.dq at λ: in row space where it stays within the box, else the box-constrained
    QP (JᵀJ formed on the first need). (Whether a step was found, whether still row space.)"""
    if rowwise:
        if _row_step(joints, w, pull, lam):
            return True, True
        _normal(w, rows, w.q.shape[0])
    _setup_step(joints, w, pull, lam)
    return box_qp(w.al, w.gpull, w.box_lo, w.box_hi, w.dq, w.free, w.chol), False


@numba.njit(cache=True)
def descend(
    frames: np.ndarray, joints: np.ndarray, ws: np.ndarray, s: tuple, budget: int, stall: bool,
    err: float, hist: np.ndarray, count: int,
) -> tuple[float, bool, int, int]:  # fmt: skip
    """One LM descent from w.q (FK and w.e already at it, |e|² ``err``) of at most ``budget``
    steps; with ``stall`` a slow one stops. ``s`` = (tp, full, pull gain, λ start, tolerance
    (pos², rot², both², either²), deadline, q0). Returns (|e|², converged, steps, history
    count), w.q the last configuration with FK and w.e at it."""
    w = carve(ws)
    tp, full, pull_gain, lam, tol, deadline, q0 = s
    lam = max(min(lam, LAMBDA_PER_ERROR * err), LAMBDA_MIN)
    pos2_tol, rot2_tol, both2, either2 = tol
    n, rows = w.q.shape[0], 6 if full else 3
    nu, steps = NU_START, 0
    window_err, window_end = err, STALL_WINDOW if stall else budget
    while True:
        if err <= both2 or (err <= either2 and _met(w, pos2_tol, rot2_tol)):
            return err, True, steps, count
        if steps >= window_end:
            if err > STALL_RATIO * window_err and err > PATIENT_ERROR:
                return err, False, steps, count
            window_err, window_end = err, steps + STALL_WINDOW
        if steps >= budget or past(deadline, w.clock):
            return err, False, steps, count
        curved = steps >= ACCEL_AFTER
        pull, rowwise = _linearise(joints, w, q0, err, pull_gain, rows, curved)
        while True:
            stepped, rowwise = _step(joints, w, rows, pull, lam, rowwise)
            if stepped:
                err_new, norm = _try(frames, joints, ws, tp, full, rows, curved)
                steps += 1
                if err_new < err:
                    sure = err_new <= SURE_GAIN * err
                    grad_step = 0.0
                    for i in range(n):
                        grad_step += w.grad[i] * w.dq[i]
                    lam = damping_taken(lam, err, err_new, lam * norm * norm - grad_step, sure)
                    nu, err = NU_START, err_new
                    count = _record(hist, count, err)
                    break
                for i in range(n):
                    w.q[i] -= w.dq[i]
                count = _record(hist, count, err)
            lam, nu = lam * nu, 2.0 * nu
            if lam > LAMBDA_MAX or steps >= budget:
                evaluate(frames, joints, ws, w.q, tp, full)
                return err, False, steps, count


@numba.njit(cache=True, inline="always")
def _try(
    frames: np.ndarray, joints: np.ndarray, ws: np.ndarray, tp: np.ndarray, full: bool, rows: int,
    curved: bool,
) -> tuple[float, float]:  # fmt: skip
    """Accelerate (if ``curved``) and cap the step w.dq, move w.q by it and evaluate: (the new
    |e|², |dq|)."""
    w = carve(ws)
    if curved:
        _accelerate(frames, joints, ws, tp, full, rows)
    dq, q = w.dq, w.q
    sq = 0.0
    for i in range(dq.shape[0]):
        sq += dq[i] * dq[i]
    norm = math.sqrt(sq)
    if norm > STEP_CAP:
        dq *= STEP_CAP / norm
        norm = STEP_CAP
    q += dq
    err_new, _, _ = evaluate(frames, joints, ws, w.q, tp, full)
    return err_new, norm


@numba.njit(cache=True, inline="always")
def _met(w: Work, pos2_tol: float, rot2_tol: float) -> bool:
    """Whether the error w.e is within both tolerances."""
    e = w.e
    pos2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    rot2 = e[3] * e[3] + e[4] * e[4] + e[5] * e[5]
    return pos2 <= pos2_tol and rot2 <= rot2_tol
