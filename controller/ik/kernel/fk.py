"""Forward kinematics, the geometric Jacobian and the pose error of a packed chain, compiled.

The end-effector pose is F0 M0(q0) F1 M1(q1) ... F(n-1) M(n-1)(q(n-1)) Fn, the fixed transforms
F of ``frames`` and the joint motions M (a turn about z by q - Q_REF for a hinge, a shift along
z for a slide; each joint frame has its joint's axis as z). F0 and Fn are general; F1 to F(n-1)
are a shift, then a twist about x (:mod:`ik.packed`), and after a slide a turn about z first. A
joint's anchor is the position after F_k, its world axis the third column of the frame's
rotation. World frame, metres, radians; rotations row-major in flat arrays.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from reachctl.controller.ik.kernel.trig import joint_turns
from reachctl.controller.ik.packed import COS_TURN, COS_TWIST, Q_REF, SIN_TURN, SIN_TWIST, SLIDE


@numba.njit(cache=True)
def _times(r: tuple, m: tuple) -> tuple:
    """The product of two row-major 3×3 rotations given as 9-tuples."""
    return (
        r[0] * m[0] + r[1] * m[3] + r[2] * m[6], r[0] * m[1] + r[1] * m[4] + r[2] * m[7],
        r[0] * m[2] + r[1] * m[5] + r[2] * m[8], r[3] * m[0] + r[4] * m[3] + r[5] * m[6],
        r[3] * m[1] + r[4] * m[4] + r[5] * m[7], r[3] * m[2] + r[4] * m[5] + r[5] * m[8],
        r[6] * m[0] + r[7] * m[3] + r[8] * m[6], r[6] * m[1] + r[7] * m[4] + r[8] * m[7],
        r[6] * m[2] + r[7] * m[5] + r[8] * m[8],
    )  # fmt: skip


@numba.njit(cache=True, inline="always")
def _turned(r: tuple, c: float, s: float) -> tuple:
    """The row-major rotation ``r`` (9-tuple) times a turn about z with cosine c and sine s."""
    return (
        c * r[0] + s * r[1], c * r[1] - s * r[0], r[2],
        c * r[3] + s * r[4], c * r[4] - s * r[3], r[5],
        c * r[6] + s * r[7], c * r[7] - s * r[6], r[8],
    )  # fmt: skip


@numba.njit(cache=True)
def _rotation(frames: np.ndarray, k: int) -> tuple:
    """Row k's first 9 entries (a rotation, row-major) as a 9-tuple."""
    f = frames
    return (f[k, 0], f[k, 1], f[k, 2], f[k, 3], f[k, 4], f[k, 5], f[k, 6], f[k, 7], f[k, 8])


@numba.njit(cache=True, inline="always")
def forward(
    frames: np.ndarray, joints: np.ndarray, q: np.ndarray, start: int, rots: np.ndarray,
    anchors: np.ndarray, axes: np.ndarray, ee: np.ndarray, cs: np.ndarray, sn: np.ndarray,
) -> None:  # fmt: skip
    """Joint anchors and world axes (dof, 3), each joint frame's rotation before its motion
    ``rots`` (dof, 9, row-major) and the end-effector pose ``ee`` (12,): rotation row-major, then
    position, at configuration ``q``. From joint ``start`` on: the entries of the joints before
    it are kept (they do not depend on the joints from ``start`` on; ``rots`` must hold those of
    an earlier call). An empty ``rots`` (0, 9) is not written: a solver that never starts from
    a joint is spared its stores. ``cs``, ``sn`` (dof,): scratch for the turns' cos and sin."""
    keep, n = rots.shape[0] != 0, q.shape[0]
    joint_turns(joints, q, start, cs, sn)
    if start == 0:
        r = _rotation(frames, 0)
        px, py, pz = frames[0, 9], frames[0, 10], frames[0, 11]
    else:
        r = _rotation(rots, start)
        px, py, pz = anchors[start, 0], anchors[start, 1], anchors[start, 2]
    for k in range(start, n):
        wx, wy, wz = r[2], r[5], r[8]
        anchors[k, 0], anchors[k, 1], anchors[k, 2] = px, py, pz
        axes[k, 0], axes[k, 1], axes[k, 2] = wx, wy, wz
        if keep:
            for i in range(9):
                rots[k, i] = r[i]
        if joints[k, SLIDE] != 0.0:
            t = q[k] - joints[k, Q_REF]
            px, py, pz = px + wx * t, py + wy * t, pz + wz * t
            c, s = (frames[k + 1, COS_TURN], frames[k + 1, SIN_TURN]) if k + 1 < n else (1.0, 0.0)
        else:
            c, s = cs[k], sn[k]
        r = _turned(r, c, s)
        fx, fy, fz = frames[k + 1, 9], frames[k + 1, 10], frames[k + 1, 11]
        px += r[0] * fx + r[1] * fy + r[2] * fz
        py += r[3] * fx + r[4] * fy + r[5] * fz
        pz += r[6] * fx + r[7] * fy + r[8] * fz
        if k + 1 < n:
            c, s = frames[k + 1, COS_TWIST], frames[k + 1, SIN_TWIST]
            r = (
                r[0], c * r[1] + s * r[2], c * r[2] - s * r[1],
                r[3], c * r[4] + s * r[5], c * r[5] - s * r[4],
                r[6], c * r[7] + s * r[8], c * r[8] - s * r[7],
            )  # fmt: skip
        else:
            r = _times(r, _rotation(frames, n))
    for i in range(9):
        ee[i] = r[i]
    ee[9], ee[10], ee[11] = px, py, pz


@numba.njit(cache=True, inline="always")
def jacobian(
    joints: np.ndarray, anchors: np.ndarray, axes: np.ndarray, ee: np.ndarray, jac: np.ndarray
) -> None:
    """The geometric Jacobian ``jac`` (6, dof) (rows 0-2 linear, 3-5 angular velocity, world
    frame) at the end effector, from :func:`forward`'s anchors, axes and pose."""
    ex, ey, ez = ee[9], ee[10], ee[11]
    for k in range(anchors.shape[0]):
        wx, wy, wz = axes[k, 0], axes[k, 1], axes[k, 2]
        if joints[k, SLIDE] != 0.0:
            jac[0, k], jac[1, k], jac[2, k] = wx, wy, wz
            jac[3, k] = jac[4, k] = jac[5, k] = 0.0
            continue
        lx, ly, lz = ex - anchors[k, 0], ey - anchors[k, 1], ez - anchors[k, 2]
        jac[0, k] = wy * lz - wz * ly
        jac[1, k] = wz * lx - wx * lz
        jac[2, k] = wx * ly - wy * lx
        jac[3, k], jac[4, k], jac[5, k] = wx, wy, wz


@numba.njit(cache=True)
def quat_to_matrix(quat: np.ndarray, rot: np.ndarray) -> None:
    """The rotation ``rot`` (9,) row-major of a unit quaternion (w, x, y, z)."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    rot[0], rot[1], rot[2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    rot[3], rot[4], rot[5] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    rot[6], rot[7], rot[8] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@numba.njit(cache=True)
def _relative_rotvec(ee: np.ndarray, trot: np.ndarray) -> tuple[float, float, float]:
    """The rotation vector (world frame, rad) of R·Rtᵀ, R the end effector's rotation and Rt
    the target's: by the quaternion of that product (Shepperd's branches), the shorter way."""
    m00 = ee[0] * trot[0] + ee[1] * trot[1] + ee[2] * trot[2]
    m01 = ee[0] * trot[3] + ee[1] * trot[4] + ee[2] * trot[5]
    m02 = ee[0] * trot[6] + ee[1] * trot[7] + ee[2] * trot[8]
    m10 = ee[3] * trot[0] + ee[4] * trot[1] + ee[5] * trot[2]
    m11 = ee[3] * trot[3] + ee[4] * trot[4] + ee[5] * trot[5]
    m12 = ee[3] * trot[6] + ee[4] * trot[7] + ee[5] * trot[8]
    m20 = ee[6] * trot[0] + ee[7] * trot[1] + ee[8] * trot[2]
    m21 = ee[6] * trot[3] + ee[7] * trot[4] + ee[8] * trot[5]
    m22 = ee[6] * trot[6] + ee[7] * trot[7] + ee[8] * trot[8]
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    sin_half = math.sqrt(x * x + y * y + z * z)
    if sin_half < 1e-300:
        return 0.0, 0.0, 0.0
    scale = 2.0 * math.atan2(sin_half, w) / sin_half
    return scale * x, scale * y, scale * z


@numba.njit(cache=True, inline="always")
def pose_error(
    ee: np.ndarray, tp: np.ndarray, trot: np.ndarray, full: bool, e: np.ndarray
) -> tuple[float, float]:
    """The pose error ``e`` (6,): position minus target (m), then the rotation vector from the
    target's orientation to the end effector's (rad, 0 without ``full``); returns the squared
    position and orientation errors."""
    e[0], e[1], e[2] = ee[9] - tp[0], ee[10] - tp[1], ee[11] - tp[2]
    pos2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    if not full:
        e[3] = e[4] = e[5] = 0.0
        return pos2, 0.0
    e[3], e[4], e[5] = _relative_rotvec(ee, trot)
    return pos2, e[3] * e[3] + e[4] * e[4] + e[5] * e[5]
