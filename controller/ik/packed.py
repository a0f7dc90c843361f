"""An arm's chain packed once into contiguous arrays, the input of the compiled kernels.

``packed(arm)`` (built on first use, kept with the arm) holds the chain as three float64 tables
read from the Arm (whose figures are MuJoCo's compiled arrays): ``frames`` (dof + 1, 12), the
fixed transforms as a row-major rotation (columns 0-8) and a translation (9-11), from the
previous joint frame (or the world) to the next; ``joints`` (dof, JOINT_COLUMNS), one row per
joint with the columns named below; ``atlas`` (ATLAS_SIZE, dof + 7), the restart atlas's
configurations, end-effector positions and quaternions (:mod:`ik.atlas`). It also holds the
preallocated buffers of one solve, so that a single solve allocates nothing but its result.
No numba here: the packing is plain numpy, the kernels live in :mod:`ik.kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reachctl.controller.ik.atlas import atlas
from reachctl.controller.ik.memo import per_arm
from reachctl.controller.ik.wrap import wrapping
from reachctl.controller.model.arm import Arm

AXIS = 0
"""Columns 0-2 of ``joints``: the unit joint axis in the joint's own frame."""
Q_REF = 3
"""MuJoCo's qpos0 of the joint: its motion is q - Q_REF."""
LOWER, UPPER = 4, 5
"""Joint limits (∓inf where not limited)."""
BOX_LOWER, BOX_UPPER = 6, 7
"""The limits an LM step keeps to: the joint limits, ∓inf for a joint that wraps."""
SPAN_LOWER, SPAN_UPPER = 8, 9
"""The range restarts are drawn from: the limits, or [-π, π] for an unlimited joint."""
SLIDE = 10
"""1 for a slide, 0 for a hinge."""
WRAPS = 11
"""1 for a hinge whose range is a full turn (it wraps instead of stopping)."""
JOINT_COLUMNS = 12

POS_TOL, ROT_TOL, TIME_LIMIT, MAX_ITER, SEED = 0, 1, 2, 3, 4
"""Entries of a solve's parameters (float64): tolerances (m, rad), seconds (inf: none), the
iteration cap and the seed of the restarts."""
UNREACHABLE, FULL = 5, 6
"""1 when the target is known to be out of reach; 1 for a target with orientation."""
NULL_GAIN, DESCENT_STEPS, LAMBDA_START, ATLAS_RESTARTS, FACE_TARGET = 7, 8, 9, 10, 11
"""dls: the pull's gain, steps per descent, λ at a descent's start, restarts from the atlas,
the first joint's least turn to face the target (0: none)."""
WEIGHT, END_WEIGHT, STALL_RATIO = 12, 13, 14
"""ccd and fabrik: the orientation weight (m²), FABRIK's end-effector weight, the stall ratio
of the run of passes."""
PATIENT_ERROR, PATIENT_RATIO = 15, 16
"""The stall test's patience: below this error (m, rad) the run restarts only below that gain."""
TARGET = 17
"""From here: the target position (3, m), orientation (4, w x y z; the identity for a position
target) and the start configuration (dof)."""


def parameters(dof: int) -> int:
    """Length of a solve's parameters."""
    return TARGET + 7 + dof


def place(par: np.ndarray, pos: np.ndarray, quat: np.ndarray | None, q0: np.ndarray) -> None:
    """Write a target (position, orientation or None) and a start into parameters ``par``."""
    par[TARGET : TARGET + 3] = pos
    par[TARGET + 3 : TARGET + 7] = NO_ROTATION if quat is None else quat
    par[TARGET + 7 :] = q0


NO_ROTATION = (1.0, 0.0, 0.0, 0.0)
"""The orientation written for a target without one."""


RESULT_SIZE = 5
"""A solve's result row, after its configuration in the kernel's output: status code,
iterations, position error (m), orientation error (rad), entries of the history written."""


def work_size(dof: int, atlas_size: int) -> int:
    """Length of the float64 work buffer of one solve (:func:`ik.kernel.work.carve`)."""
    return 52 * dof + 6 * dof * dof + atlas_size + 96


@dataclass(frozen=True, eq=False)
class Packed:
    """One arm's chain as the kernels read it, with the buffers of a single solve (shared by
    the arm's single solves: one thread at a time; solve_batch has buffers of its own)."""

    dof: int
    frames: np.ndarray
    joints: np.ndarray
    atlas: np.ndarray
    work: np.ndarray
    """(work_size,) float64 scratch of one solve."""
    out: np.ndarray
    """(dof + RESULT_SIZE,) the last single solve's configuration and result row."""
    history: np.ndarray
    """(0,) placeholder passed when no history is recorded."""
    params: np.ndarray
    """(:func:`parameters`,) the last single solve's parameters."""
    settings: list[object]
    """[what the settings in ``params`` were made from], so that a solve with the same ones
    does not write them again."""


def _frames(arm: Arm) -> np.ndarray:
    rot = np.asarray(arm.fixed_rot, dtype=float).reshape(arm.dof + 1, 9)
    return np.ascontiguousarray(np.hstack([rot, arm.fixed_pos]))


def _joints(arm: Arm) -> np.ndarray:
    wraps = wrapping(arm)
    span_lo, span_hi = arm.span
    table = np.empty((arm.dof, JOINT_COLUMNS))
    table[:, AXIS : AXIS + 3] = arm.axes
    table[:, Q_REF] = arm.q_ref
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
    table = np.ascontiguousarray(np.hstack([book.q, book.pos, book.quat]))
    packed = Packed(
        dof=arm.dof,
        frames=_frames(arm),
        joints=_joints(arm),
        atlas=table,
        work=np.zeros(work_size(arm.dof, table.shape[0])),
        out=np.zeros(arm.dof + RESULT_SIZE),
        history=np.zeros(0),
        params=np.zeros(parameters(arm.dof)),
        settings=[None],
    )
    for table_ in (packed.frames, packed.joints, packed.atlas):
        table_.setflags(write=False)
    return packed


packed = per_arm(_build)
"""``packed(arm)``: the arm's Packed chain, built on first use."""
