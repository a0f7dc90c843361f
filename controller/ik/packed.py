"""An arm's chain packed once into contiguous arrays, the input of the compiled kernels.

``packed(arm)`` (built on first use, kept with the arm) holds the chain as three float64 tables
read from the Arm (whose figures are MuJoCo's compiled arrays): ``frames`` (dof + 1, 12), the
fixed transforms from the previous joint frame (or the world) to the next, each joint frame
turned so that its axis is its z axis (a hinge's motion is then a turn about z, a slide's a
shift along z) and then about that axis so that the transform between two joints is a shift
and a twist about x (:func:`_frames`): the first and last rows hold a row-major rotation
(columns 0-8), the others the twist (COS_TWIST, SIN_TWIST, and a turn after a slide), every
row its shift (columns 9-11); ``joints`` (dof, JOINT_COLUMNS), one row per joint with the columns
named below; ``atlas`` (ATLAS_SIZE, dof + 7), the restart atlas's
configurations, end-effector positions and quaternions (:mod:`ik.atlas`). It also holds the
preallocated buffers of one solve, so that a single solve allocates nothing but its result.
No numba here: the packing is plain numpy, the kernels live in :mod:`ik.kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reachctl.controller.ik.atlas import atlas
from reachctl.controller.ik.memo import per_arm
from reachctl.controller.ik.reach import reach
from reachctl.controller.ik.wrap import wrapping
from reachctl.controller.model.arm import Arm

Q_REF = 0
"""Column of ``joints``: the joint's motion in its packed frame is q - Q_REF (MuJoCo's qpos0,
for a hinge less the turn of the frame after it: :func:`_frames`)."""
LOWER, UPPER = 1, 2
"""Joint limits (∓inf where not limited)."""
BOX_LOWER, BOX_UPPER = 3, 4
"""The limits an LM step keeps to: the joint limits, ∓inf for a joint that wraps."""
SPAN_LOWER, SPAN_UPPER = 5, 6
"""The range restarts are drawn from: the limits, or [-π, π] for an unlimited joint."""
SLIDE = 7
"""1 for a slide, 0 for a hinge."""
WRAPS = 8
"""1 for a hinge whose range is a full turn (it wraps instead of stopping)."""
JOINT_COLUMNS = 9
COS_TWIST, SIN_TWIST, COS_TURN, SIN_TURN = 0, 1, 2, 3
"""Columns of the rows 1 to dof - 1 of ``frames``: the twist about x (cos, sin) after the shift,
and the turn about z before it when the joint before is a slide (:func:`_frames`)."""

POS_TOL, ROT_TOL, TIME_LIMIT, MAX_ITER, SEED = 0, 1, 2, 3, 4
"""Entries of a solve's parameters (float64): tolerances (m, rad), seconds (inf: none), the
iteration cap and the seed of the restarts."""
UNREACHABLE, FULL = 5, 6
"""1 when the target is known to be out of reach (the kernels add the test of the reach's
bounds themselves, :func:`ik.kernel.dls.beyond`); 1 for a target with orientation."""
NULL_GAIN, DESCENT_STEPS, LAMBDA_START, ATLAS_RESTARTS, FACE_TARGET = 7, 8, 9, 10, 11
"""dls: the pull's gain, steps per descent, λ at a descent's start, restarts from the atlas,
the first joint's least turn to face the target (0: none)."""
WEIGHT, END_WEIGHT, STALL_RATIO = 12, 13, 14
"""ccd and fabrik: the orientation weight (m²), FABRIK's end-effector weight, the stall ratio
of the run of passes."""
PATIENT_ERROR, PATIENT_RATIO = 15, 16
"""The stall test's patience: below this error (m, rad) the run restarts only below that gain."""
METHOD = 17
"""ccd and fabrik: which of the two (:data:`ik.kernel.passes.CCD`, ``FABRIK``)."""
TARGET = 18
"""From here (solve_batch's rows; a single solve is handed these as arrays of their own): the
target position (3, m), orientation (4, w x y z; the identity for a position target) and the
start configuration (dof)."""


def parameters(dof: int) -> int:
    """Length of a solve's parameters."""
    return TARGET + 7 + dof


NO_ROTATION = (1.0, 0.0, 0.0, 0.0)
"""The orientation written for a target without one."""


RESULT_SIZE = 6
"""A solve's result row, after its configuration in the kernel's output: status code,
iterations, position error (m), orientation error (rad), entries of the history written,
seconds spent."""
BAD_INPUT = -1
"""The status code of a single solve whose start is not finite or whose arrays have the wrong
lengths (nothing is solved)."""
HEADER = 4
"""``chain`` starts with the dof, the atlas's rows and the reach's outer and inner bounds (m,
:class:`ik.reach.Reach`), then holds frames, joints, atlas, parameters, output and work, in
that order (:func:`ik.kernel.work.unpack`)."""


def work_size(dof: int, atlas_size: int) -> int:
    """Length of the float64 work buffer of one solve (:func:`ik.kernel.work.carve`)."""
    return 68 * dof + 6 * dof * dof + atlas_size + 110


def chain_size(dof: int, atlas_size: int) -> int:
    """Length of ``Packed.chain``."""
    tables = (dof + 1) * 12 + dof * JOINT_COLUMNS + atlas_size * (dof + 7)
    return HEADER + tables + parameters(dof) + dof + RESULT_SIZE + work_size(dof, atlas_size)


@dataclass(frozen=True, eq=False)
class Packed:
    """One arm's chain as the kernels read it, with the buffers of a single solve (shared by
    the arm's single solves: one thread at a time; solve_batch has buffers of its own). The
    tables and buffers are views into ``chain``, the one array a single solve's kernel takes."""

    dof: int
    chain: np.ndarray
    """(:func:`chain_size`,) float64: the header, then every table and buffer below."""
    frames: np.ndarray
    joints: np.ndarray
    atlas: np.ndarray
    params: np.ndarray
    """(:func:`parameters`,) the last single solve's settings (its target and start are
    handed to the kernel apart)."""
    out: np.ndarray
    """(dof + RESULT_SIZE,) the last single solve's configuration and result row."""
    answer: np.ndarray
    row: np.ndarray
    """Views of ``out``: the configuration (dof,) and the result row (RESULT_SIZE,)."""
    work: np.ndarray
    """(work_size,) float64 scratch of one solve."""
    history: np.ndarray
    """(0,) placeholder passed when no history is recorded."""
    mid: np.ndarray
    """(dof,) mid-range, the default start."""
    settings: list[object]
    """[what the settings in ``params`` were made from, the solve that reads them, whether the
    arm is planar], so that a solve with the same ones does not check and write them again
    (:func:`ik.solve.solve`)."""


def _aligning(axes: np.ndarray) -> np.ndarray:
    """(k, 3, 3) rotations taking z onto each unit axis (k, 3): the least turn, about z × a,
    for an axis with a·z >= 0; for one pointing down, a half turn about x after the least turn
    onto its mirror (so that 1 + a·z never nears 0). Exact for the axes along ±x, ±y and ±z."""
    flip = np.diag([1.0, -1.0, -1.0])
    down = axes[:, 2] < 0.0
    up = np.where(down[:, None], axes @ flip, axes)
    skew = np.zeros((len(axes), 3, 3))
    skew[:, 0, 2], skew[:, 1, 2] = up[:, 0], up[:, 1]
    skew -= skew.transpose(0, 2, 1)
    turn = np.eye(3) + skew + skew @ skew / (1.0 + up[:, 2])[:, None, None]
    turn[down] = flip @ turn[down]
    return turn


def _about_z(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(k, 3, 3) turns about z with cosines ``c`` and sines ``s`` (k,)."""
    turn = np.zeros((len(c), 3, 3))
    turn[:, 0, 0], turn[:, 0, 1], turn[:, 1, 0], turn[:, 1, 1] = c, -s, s, c
    turn[:, 2, 2] = 1.0
    return turn


def _frames(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """The frames table and each joint's turn γ (rad, added to its motion).

    The fixed transforms between joint frames turned to their axes are F_k' = A_(k-1)ᵀ F_k A_k
    (A_k of :func:`_aligning`, the world and the end effector unturned). Each joint frame k >= 1
    is then turned about its axis by the β_k that zeroes the first entry of the third row of
    F_k's rotation: R_k'' = Rz(-β_(k-1)) R_k' Rz(β_k) = Rz(γ_k) Rx(α_k) (a rotation whose third
    row starts with 0 has that form). The turn Rz(γ_k) commutes with the previous joint's motion
    and moves before the shift (which it turns by -γ_k): a hinge adds γ_k to its angle (its
    Q_REF less γ_k), a slide keeps it as COS_TURN, SIN_TURN (1, 0 after a hinge)."""
    n = arm.dof
    rot = np.asarray(arm.fixed_rot, dtype=float).reshape(n + 1, 3, 3)
    pos = np.asarray(arm.fixed_pos, dtype=float).reshape(n + 1, 3)
    turns = _aligning(np.asarray(arm.axes, dtype=float).reshape(n, 3))
    after = np.concatenate([turns, np.eye(3)[None]])
    before = np.concatenate([np.eye(3)[None], turns])
    rot = before.transpose(0, 2, 1) @ rot @ after
    pos = np.einsum("kji,kj->ki", before, pos)
    row, cos_b, sin_b = rot[1:n, 2, :2], np.ones(n), np.zeros(n)  # β_0 = 0
    length = np.hypot(row[:, 0], row[:, 1])
    tilted = length > 0.0
    cos_b[1:][tilted] = row[tilted, 1] / length[tilted]
    sin_b[1:][tilted] = -row[tilted, 0] / length[tilted]
    spin = _about_z(cos_b, sin_b)  # Rz(β_k), k = 0 .. n-1
    left = spin.transpose(0, 2, 1)  # Rz(-β_(k-1)) of frame k = 1 .. n
    rot[1:] = left @ rot[1:]
    rot[1:n] = rot[1:n] @ spin[1:]
    pos[1:] = np.einsum("kij,kj->ki", left, pos[1:])
    cos_g, sin_g = rot[1:n, 0, 0], rot[1:n, 1, 0]  # the first column of Rz(γ) Rx(α)
    pos[1:n] = np.einsum("kji,kj->ki", _about_z(cos_g, sin_g), pos[1:n])
    slide = np.asarray(arm.is_slide, dtype=bool)[: n - 1]
    table = np.zeros((n + 1, 12))
    table[:, 9:] = pos
    table[[0, n], :9] = rot[[0, n]].reshape(2, 9)
    table[1:n, COS_TWIST], table[1:n, SIN_TWIST] = rot[1:n, 2, 2], rot[1:n, 2, 1]
    table[1:n, COS_TURN] = np.where(slide, cos_g, 1.0)
    table[1:n, SIN_TURN] = np.where(slide, sin_g, 0.0)
    offset = np.zeros(n)
    offset[: n - 1] = np.where(slide, 0.0, np.arctan2(sin_g, cos_g))
    return table, offset


def _joints(arm: Arm, offset: np.ndarray) -> np.ndarray:
    """The joints table; ``offset``: each joint's turn γ in its packed frame (rad)."""
    wraps = wrapping(arm)
    span_lo, span_hi = arm.span
    table = np.empty((arm.dof, JOINT_COLUMNS))
    table[:, Q_REF] = np.asarray(arm.q_ref, dtype=float) - offset
    table[:, LOWER] = arm.lower
    table[:, UPPER] = arm.upper
    table[:, BOX_LOWER] = np.where(wraps, -np.inf, arm.lower)
    table[:, BOX_UPPER] = np.where(wraps, np.inf, arm.upper)
    table[:, SPAN_LOWER] = span_lo
    table[:, SPAN_UPPER] = span_hi
    table[:, SLIDE] = arm.is_slide
    table[:, WRAPS] = wraps
    return table


def _build(arm: Arm) -> Packed:
    book = atlas(arm)
    table = np.hstack([book.q, book.pos, book.quat])
    dof, rows = arm.dof, table.shape[0]
    chain = np.zeros(chain_size(dof, rows))
    bounds = reach(arm)
    chain[:HEADER] = dof, rows, bounds.outer, bounds.inner
    parts, at = [], HEADER
    for size in (12 * (dof + 1), JOINT_COLUMNS * dof, table.size, parameters(dof),
                 dof + RESULT_SIZE, work_size(dof, rows)):  # fmt: skip
        parts.append(chain[at : at + size])
        at += size
    frames, joints, atlas_, params, out, work = parts
    frame_table, offset = _frames(arm)
    frames[:] = frame_table.ravel()
    joints[:] = _joints(arm, offset).ravel()
    atlas_[:] = table.ravel()
    packed = Packed(
        dof=dof,
        chain=chain,
        frames=frames.reshape(dof + 1, 12),
        joints=joints.reshape(dof, JOINT_COLUMNS),
        atlas=atlas_.reshape(rows, dof + 7),
        params=params,
        out=out,
        answer=out[:dof],
        row=out[dof:],
        work=work,
        history=np.zeros(0),
        mid=np.array(arm.mid, dtype=float),
        settings=[None, None, False],
    )
    for table_ in (packed.frames, packed.joints, packed.atlas):
        table_.setflags(write=False)
    return packed


packed = per_arm(_build)
"""``packed(arm)``: the arm's Packed chain, built on first use."""


def built(arm: Arm) -> Packed | None:
    """The arm's Packed chain if it has been built, else None (nothing is built)."""
    value = arm.memo.get(_build)
    return value if isinstance(value, Packed) else None
