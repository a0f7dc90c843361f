"""One CCD sweep and one constrained FABRIK pass on a packed chain, compiled (:mod:`ik.ccd`,
:mod:`ik.fabrik` give the methods; :mod:`kernel.passes` runs them)."""

from __future__ import annotations

import math

import numba
import numpy as np

from reachctl.controller.ik.kernel.fk import forward
from reachctl.controller.ik.kernel.joints import angle_within
from reachctl.controller.ik.kernel.work import carve
from reachctl.controller.ik.packed import LOWER, SLIDE, UPPER, WRAPS

CCD_STEP_CAP = math.pi / 4
"""Largest turn of one joint in one CCD visit, rad (``ik.ccd.STEP_CAP``)."""
ON_AXIS = 1e-6
"""A point closer than this (m) to a joint's axis counts as on it: the joint cannot move it."""


@numba.njit(cache=True)
def _rotate(
    k0: float, k1: float, k2: float, c: float, s: float, v0: float, v1: float, v2: float
) -> tuple[float, float, float]:
    """v turned about the unit axis k by the angle of cosine ``c`` and sine ``s`` (Rodrigues)."""
    kv = k0 * v0 + k1 * v1 + k2 * v2
    x0, x1, x2 = k1 * v2 - k2 * v1, k2 * v0 - k0 * v2, k0 * v1 - k1 * v0
    return (
        v0 * c + x0 * s + k0 * kv * (1.0 - c),
        v1 * c + x1 * s + k1 * kv * (1.0 - c),
        v2 * c + x2 * s + k2 * kv * (1.0 - c),
    )


@numba.njit(cache=True)
def _orientation_terms(ws: np.ndarray, k0: float, k1: float, k2: float, weight: float) -> tuple:
    """CCD's orientation terms (A_o, B_o) times ``weight``: the end-effector axes d_i (the
    columns of w.ee's rotation) against the target's c_i (the columns of w.trot)."""
    w = carve(ws)
    cos_term = sin_term = 0.0
    ee, g = w.ee, w.trot
    for i in range(3):
        d0, d1, d2 = ee[i], ee[3 + i], ee[6 + i]
        g0, g1, g2 = g[i], g[3 + i], g[6 + i]
        kd, kg = k0 * d0 + k1 * d1 + k2 * d2, k0 * g0 + k1 * g1 + k2 * g2
        cos_term += weight * (d0 * g0 + d1 * g1 + d2 * g2 - kd * kg)
        sin_term += weight * (
            k0 * (d1 * g2 - d2 * g1) + k1 * (d2 * g0 - d0 * g2) + k2 * (d0 * g1 - d1 * g0)
        )
    return cos_term, sin_term


@numba.njit(cache=True)
def ccd_sweep(
    joints: np.ndarray, ws: np.ndarray, q: np.ndarray, tp: np.ndarray, weight: float
) -> None:
    """One sweep from the last joint to the root, updating ``q`` in place; w (FK at q) has the
    anchors and axes, and its end-effector pose is carried along analytically. ``weight`` > 0:
    with the orientation terms."""
    w = carve(ws)
    ee = w.ee
    for j in range(q.shape[0] - 1, -1, -1):
        k0, k1, k2 = w.axes[j, 0], w.axes[j, 1], w.axes[j, 2]
        if joints[j, SLIDE] != 0.0:
            move = k0 * (tp[0] - ee[9]) + k1 * (tp[1] - ee[10]) + k2 * (tp[2] - ee[11])
            new = min(max(q[j] + move, joints[j, LOWER]), joints[j, UPPER])
            move = new - q[j]
            q[j] = new
            ee[9], ee[10], ee[11] = ee[9] + k0 * move, ee[10] + k1 * move, ee[11] + k2 * move
            continue
        p0, p1, p2 = w.anchors[j, 0], w.anchors[j, 1], w.anchors[j, 2]
        ax, ay, az = ee[9] - p0, ee[10] - p1, ee[11] - p2
        bx, by, bz = tp[0] - p0, tp[1] - p1, tp[2] - p2
        ka, kb = k0 * ax + k1 * ay + k2 * az, k0 * bx + k1 * by + k2 * bz
        cos_term = ax * bx + ay * by + az * bz - ka * kb
        sin_term = k0 * (ay * bz - az * by) + k1 * (az * bx - ax * bz) + k2 * (ax * by - ay * bx)
        if weight > 0.0:
            co, so = _orientation_terms(ws, k0, k1, k2, weight)
            cos_term, sin_term = cos_term + co, sin_term + so
        if cos_term == 0.0 and sin_term == 0.0:
            continue
        turn = max(-CCD_STEP_CAP, min(CCD_STEP_CAP, math.atan2(sin_term, cos_term)))
        new = angle_within(q[j] + turn, joints[j, LOWER], joints[j, UPPER], joints[j, WRAPS] != 0)
        turn = new - q[j]
        if turn == 0.0:
            continue
        q[j] = new
        c, s = math.cos(turn), math.sin(turn)
        lx, ly, lz = _rotate(k0, k1, k2, c, s, ax, ay, az)
        ee[9], ee[10], ee[11] = p0 + lx, p1 + ly, p2 + lz
        if weight > 0.0:
            for i in range(3):
                ee[i], ee[3 + i], ee[6 + i] = _rotate(k0, k1, k2, c, s, ee[i], ee[3 + i], ee[6 + i])


@numba.njit(cache=True)
def _reach_inward(ws: np.ndarray, n: int, tp: np.ndarray, wrist: bool) -> None:
    """FABRIK's forward-reaching pass into w.reached: the end effector on the target (and the
    last anchor on w.reached[n - 1], the wrist, if given), each point then pulled along the
    line to its neighbour at the link length, back to the root."""
    w = carve(ws)
    pts, out, lengths = w.points, w.reached, w.lengths
    out[n, 0], out[n, 1], out[n, 2] = tp[0], tp[1], tp[2]
    for i in range((n - 2) if wrist else (n - 1), -1, -1):
        u0, u1, u2 = pts[i, 0] - out[i + 1, 0], pts[i, 1] - out[i + 1, 1], pts[i, 2] - out[i + 1, 2]
        norm = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if norm < 1e-15:
            u0, u1, u2 = (
                pts[i, 0] - pts[i + 1, 0],
                pts[i, 1] - pts[i + 1, 1],
                pts[i, 2] - pts[i + 1, 2],
            )
            norm = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            if norm < 1e-15:
                u0 = u1 = u2 = 0.0
                norm = 1.0
        d = lengths[i] / norm
        out[i, 0], out[i, 1], out[i, 2] = (
            out[i + 1, 0] + d * u0,
            out[i + 1, 1] + d * u1,
            out[i + 1, 2] + d * u2,
        )


@numba.njit(cache=True)
def stretched(frames: np.ndarray, ws: np.ndarray, n: int, tp: np.ndarray) -> None:
    """The chain laid straight from the root towards an out-of-reach target, into w.reached."""
    w = carve(ws)
    out, lengths = w.reached, w.lengths
    out[0, 0], out[0, 1], out[0, 2] = frames[0, 9], frames[0, 10], frames[0, 11]
    u0, u1, u2 = tp[0] - out[0, 0], tp[1] - out[0, 1], tp[2] - out[0, 2]
    norm = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    if norm < 1e-15:
        u0, u1, u2, norm = 0.0, 0.0, 1.0, 1.0
    for k in range(n):
        d = lengths[k] / norm
        for c, u in ((0, u0), (1, u1), (2, u2)):
            out[k + 1, c] = out[k, c] + d * u


@numba.njit(cache=True)
def _points(ws: np.ndarray, n: int) -> None:
    """w.points: the anchors, then the end effector (from w's FK)."""
    w = carve(ws)
    for i in range(n):
        for c in range(3):
            w.points[i, c] = w.anchors[i, c]
    for c in range(3):
        w.points[n, c] = w.ee[9 + c]


@numba.njit(cache=True)
def _fit(ws: np.ndarray, i: int, n: int, end_weight: float) -> tuple[float, float]:
    """(cos, sin) terms of joint i's turn: the weighted fit of the points beyond it onto
    w.reached (the end effector weighs ``end_weight``; 0: the next anchor alone)."""
    w = carve(ws)
    pts, goal = w.points, w.reached
    p0, p1, p2 = pts[i, 0], pts[i, 1], pts[i, 2]
    k0, k1, k2 = w.axes[i, 0], w.axes[i, 1], w.axes[i, 2]
    cos_term = sin_term = 0.0
    for j in range(i + 1, n + 1 if end_weight else i + 2):
        a0, a1, a2 = pts[j, 0] - p0, pts[j, 1] - p1, pts[j, 2] - p2
        ka = k0 * a0 + k1 * a1 + k2 * a2
        if a0 * a0 + a1 * a1 + a2 * a2 - ka * ka < ON_AXIS * ON_AXIS:
            continue
        b0, b1, b2 = goal[j, 0] - p0, goal[j, 1] - p1, goal[j, 2] - p2
        kb = k0 * b0 + k1 * b1 + k2 * b2
        weight = (end_weight or 1.0) if j == n else 1.0
        cos_term += weight * (a0 * b0 + a1 * b1 + a2 * b2 - ka * kb)
        sin_term += weight * (
            k0 * (a1 * b2 - a2 * b1) + k1 * (a2 * b0 - a0 * b2) + k2 * (a0 * b1 - a1 * b0)
        )
    return cos_term, sin_term


@numba.njit(cache=True)
def fabrik_pass(
    frames: np.ndarray, joints: np.ndarray, ws: np.ndarray, q: np.ndarray, tp: np.ndarray,
    end_weight: float, far: bool, wrist: bool,
) -> None:  # fmt: skip
    """One constrained FABRIK pass from ``q`` (w's FK at q), updating ``q``: the reaching
    positions (the chain stretched if ``far``; w.reached[n - 1] preset to the wrist if
    ``wrist``), then each joint from the root out turned to its fit, FK after each turn."""
    w = carve(ws)
    n = q.shape[0]
    _points(ws, n)
    if far:
        stretched(frames, ws, n, tp)
    else:
        _reach_inward(ws, n, tp, wrist)
    for i in range(n):
        if i:
            forward(frames, joints, q, i - 1, w.rots, w.anchors, w.axes, w.ee, w.cos, w.sin)
            _points(ws, n)
        cos_term, sin_term = _fit(ws, i, n, end_weight)
        if cos_term == 0.0 and sin_term == 0.0:
            continue
        q[i] = angle_within(
            q[i] + math.atan2(sin_term, cos_term), joints[i, LOWER], joints[i, UPPER],
            joints[i, WRAPS] != 0.0,
        )  # fmt: skip
