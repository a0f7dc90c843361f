"""One single solve's kernel called at little cost, and its IKResult.

A single solve's kernel (:func:`ik.kernel.dls.solve`, :func:`ik.kernel.passes.solve_passes`)
takes five float64 vectors: the arm's packed chain (its settings already in the chain's
parameters), the target position and quaternion, the start and the history. Its explicit
signature spares the call numba's type dispatch; arrays it refuses (another dtype, a view with
strides, read-only; a :class:`Target` holds fitting ones) are copied into fitting ones. The
kernel checks the lengths and that the start is finite; a start that is not is reported by
:meth:`Arm.check_q`'s error.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from reachctl.controller.errors import InputError
from reachctl.controller.ik import packed as pk
from reachctl.controller.ik.target import STATUSES, IKResult, Target
from reachctl.controller.model.arm import Arm

Kernel = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
"""A single solve's kernel: (chain, position, quaternion, start, history)."""

_NO_ROTATION = np.array(pk.NO_ROTATION)
"""The quaternion handed to the kernel for a position target (its settings say so)."""


def _fitting(
    arm: Arm, target: Target, quat: np.ndarray, q0: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Writable contiguous float64 copies of the target and the start (checked)."""
    start = arm.check_q(q0)
    return np.array(target.pos, dtype=float), np.array(quat, dtype=float), np.array(start)


def call(
    arm: Arm,
    p: pk.Packed,
    kernel: Kernel,
    method: str,
    target: Target,
    q0: object,
    hist: np.ndarray,
) -> IKResult:
    """Run ``kernel`` on ``target`` from ``q0`` (dof,) with the settings in ``p.params``;
    ``hist`` is the history's buffer (``p.history``: none is kept)."""
    quat = _NO_ROTATION if target.quat is None else target.quat
    if type(q0) is not np.ndarray:
        q0 = arm.check_q(q0)
    try:
        kernel(p.chain, target.pos, quat, q0, hist)  # type: ignore[arg-type]
    except TypeError:  # refused by the kernel's signature
        kernel(p.chain, *_fitting(arm, target, quat, q0), hist)
    status, iterations, pos_err, rot_err, recorded, elapsed = p.row.tolist()
    if status == pk.BAD_INPUT:
        arm.check_q(q0)  # raises for the start
        raise InputError(
            f"target must have a position (3,) and an orientation (4,), got shapes"
            f" {np.shape(target.pos)} and {np.shape(quat)}"
        )
    return IKResult.made(
        p.answer.copy(),
        STATUSES[int(status)],
        int(iterations),
        (pos_err, rot_err),
        elapsed,
        method,
        tuple(hist[: int(recorded)].tolist()) if hist.size else (),
    )
