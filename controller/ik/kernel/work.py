"""The views one solve carves out of its float64 work buffer (:data:`ik.packed.Packed.work`).

The views are made from the buffer's address (``numba.carray``): arrays without a reference
count of their own, so that handing them between the kernel's functions costs no atomic
operations, and carving one allocates nothing. They are valid while the buffer lives, which the
caller of a kernel holds.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

from reachctl.controller.ik.packed import HEADER, JOINT_COLUMNS, RESULT_SIZE, TARGET

NEAREST = 32
"""Most atlas entries a solve restarts from."""


class Work(NamedTuple):
    """Scratch of one solve, every entry a view into one buffer (nothing is allocated)."""

    q: np.ndarray
    dq: np.ndarray
    z: np.ndarray
    best: np.ndarray
    start: np.ndarray
    trial: np.ndarray
    grad: np.ndarray
    gpull: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    curve: np.ndarray
    accel: np.ndarray
    q0: np.ndarray
    """The start within the limits (the null-space pull's goal)."""
    free: np.ndarray
    cos: np.ndarray
    """(dof,) the cosines of the joint turns (:func:`fk.forward`'s scratch)."""
    before: np.ndarray
    sin: np.ndarray
    """(dof,) their sines."""
    e: np.ndarray
    e_here: np.ndarray
    probe: np.ndarray
    gram: np.ndarray
    """(6,) J Jᵀ of a position target's rows (xx, xy, xz, yy, yz, zz)."""
    jz: np.ndarray
    """(6,) J z of a position target's rows (the first three entries): the pull's direction
    seen by the task."""
    jac: np.ndarray
    a: np.ndarray
    al: np.ndarray
    chol: np.ndarray
    anchors: np.ndarray
    axes: np.ndarray
    rots: np.ndarray
    """(dof, 9) each joint frame's rotation before its motion (:func:`fk.forward`)."""
    ee: np.ndarray
    """(12,) end-effector rotation (row-major) and position."""
    trot: np.ndarray
    """(9,) the target's rotation, row-major."""
    dist: np.ndarray
    near: np.ndarray
    clock: np.ndarray
    """(2,) int64 timespec of :func:`clock.now`."""
    rng: np.ndarray
    """(1,) uint64 state of :func:`restarts.uniform`."""
    points: np.ndarray
    reached: np.ndarray
    lengths: np.ndarray
    saved: np.ndarray
    """(15·dof + 12,) a copy of the forward kinematics (rots, anchors, axes, ee) to go back to."""


def _address_of(typingctx: Any, buffer: Any, offset: Any, kind: Any) -> Any:
    """The address of ``buffer[offset]`` as a pointer to ``kind`` (np.float64, np.int64, ...)."""
    del typingctx
    sig = types.CPointer(kind.dtype)(buffer, offset, kind)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        array = context.make_array(signature.args[0])(context, builder, args[0])
        pointer = builder.gep(array.data, [args[1]])
        return builder.bitcast(pointer, context.get_value_type(signature.return_type))

    return sig, codegen


_address: Any = intrinsic(_address_of)


@numba.njit(cache=True)
def _vector(ws: np.ndarray, at: int, size: int) -> np.ndarray:
    return numba.carray(_address(ws, at, np.float64), size)


@numba.njit(cache=True)
def _matrix(ws: np.ndarray, at: int, rows: int, cols: int) -> np.ndarray:
    return numba.carray(_address(ws, at, np.float64), (rows, cols))


@numba.njit(cache=True)
def bare(table: np.ndarray) -> np.ndarray:
    """A view of the C-contiguous 2-D ``table`` without a reference count (as the Work's): rows
    taken from it by several threads cost no atomic operations on one shared count."""
    return _matrix(table, 0, table.shape[0], table.shape[1])


WORK_HEADER = 2
"""A work buffer starts with the chain's dof and the atlas's size (:func:`labelled`)."""


@numba.njit(cache=True)
def labelled(ws: np.ndarray, n: int, atlas_size: int) -> np.ndarray:
    """``ws`` with its header written: the work buffer of a chain of ``n`` joints and an atlas
    of ``atlas_size`` entries, which the kernel's functions take and :func:`carve`."""
    ws[0], ws[1] = n, atlas_size
    return ws


@numba.njit(cache=True, inline="always")
def carve(ws: np.ndarray) -> Work:
    """The Work in a :func:`labelled` buffer. The kernel's functions take the buffer and carve
    it where they start: the views of one Work handed between functions would be copied member
    by member at every call, the buffer is one array."""
    n, atlas_size = int(ws[0]), int(ws[1])
    six, jac = WORK_HEADER + 17 * n, WORK_HEADER + 17 * n + 30
    mat, frame = jac + 6 * n, jac + 6 * n + 3 * n * n
    ee = frame + 6 * n
    dist = ee + 21
    ints = dist + atlas_size + NEAREST
    pts = ints + 4
    h = WORK_HEADER
    return Work(
        _vector(ws, h, n), _vector(ws, h + n, n), _vector(ws, h + 2 * n, n),
        _vector(ws, h + 3 * n, n), _vector(ws, h + 4 * n, n), _vector(ws, h + 5 * n, n),
        _vector(ws, h + 6 * n, n), _vector(ws, h + 7 * n, n), _vector(ws, h + 8 * n, n),
        _vector(ws, h + 9 * n, n), _vector(ws, h + 10 * n, n), _vector(ws, h + 11 * n, n),
        _vector(ws, h + 12 * n, n), _vector(ws, h + 13 * n, n), _vector(ws, h + 14 * n, n),
        _vector(ws, h + 15 * n, n), _vector(ws, h + 16 * n, n),
        _vector(ws, six, 6), _vector(ws, six + 6, 6), _vector(ws, six + 12, 6),
        _vector(ws, six + 18, 6), _vector(ws, six + 24, 6),
        _matrix(ws, jac, 6, n),
        _matrix(ws, mat, n, n), _matrix(ws, mat + n * n, n, n),
        _matrix(ws, mat + 2 * n * n, n, n),
        _matrix(ws, frame, n, 3), _matrix(ws, frame + 3 * n, n, 3),
        _matrix(ws, pts + 6 * (n + 1) + n, n, 9),
        _vector(ws, ee, 12), _vector(ws, ee + 12, 9),
        _vector(ws, dist, atlas_size), _vector(ws, dist + atlas_size, NEAREST),
        numba.carray(_address(ws, ints, np.int64), 2),
        numba.carray(_address(ws, ints + 2, np.uint64), 1),
        _matrix(ws, pts, n + 1, 3), _matrix(ws, pts + 3 * (n + 1), n + 1, 3),
        _vector(ws, pts + 6 * (n + 1), n),
        _vector(ws, pts + 6 * (n + 1) + 10 * n, 15 * n + 12),
    )  # fmt: skip


@numba.njit(cache=True)
def unpack(
    chain: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(frames, joints, atlas, parameters, output, work) of a packed chain
    (:attr:`ik.packed.Packed.chain`), views made from its address like the Work's."""
    n, rows = int(chain[0]), int(chain[1])
    at = HEADER
    frames = _matrix(chain, at, n + 1, 12)
    at += 12 * (n + 1)
    joints = _matrix(chain, at, n, JOINT_COLUMNS)
    at += JOINT_COLUMNS * n
    atlas = _matrix(chain, at, rows, n + 7)
    at += rows * (n + 7)
    par = _vector(chain, at, TARGET + 7 + n)
    at += TARGET + 7 + n
    out = _vector(chain, at, n + RESULT_SIZE)
    at += n + RESULT_SIZE
    return frames, joints, atlas, par, out, _vector(chain, at, chain.shape[0] - at)
