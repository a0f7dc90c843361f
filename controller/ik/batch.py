"""``solve_batch``: damped least squares on N targets, in parallel on every core.

The same compiled solve as :func:`ik.solve` with method "dls" (:mod:`ik.kernel.dls`: the LM
core of :mod:`ik.lm`, box-constrained steps, restarts from the atlas, then uniform draws), run
for every target in one kernel call that spreads the targets over numba's threads
(``numba.get_num_threads()``, one work buffer each) in chunks of CHUNK targets. There is no
time limit; ``max_iter`` caps the steps per target. Target i's restarts are seeded by ``seed``
and i: the results do not depend on the number of threads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reachctl.controller.errors import InputError
from reachctl.controller.ik import packed as pk
from reachctl.controller.ik.target import STATUSES, Budget, Status
from reachctl.controller.model.arm import Arm

MAX_ITER = 200
"""Default cap on the steps tried per target, over all restarts."""
CHUNK = 16
"""Targets a thread takes at a time: threads that come free take the next chunk, so that a
thread slowed by other work on its core does not hold up the batch."""


@dataclass(frozen=True)
class BatchResult:
    """Outcomes of N solves; row i answers target i. Radians and metres."""

    q: np.ndarray
    """(N, dof) joint values, within the limits."""
    status: np.ndarray
    """(N,) int8 status codes (``Status.code``, indices into ``STATUSES``)."""
    pos_err: np.ndarray
    """(N,) m."""
    rot_err: np.ndarray
    """(N,) rad (0 for position targets)."""
    iterations: np.ndarray
    """(N,) steps tried per target, over its restarts."""

    @property
    def converged(self) -> np.ndarray:
        return self.status == Status.CONVERGED.code

    def statuses(self) -> list[Status]:
        """The status of every row as a Status."""
        return [STATUSES[code] for code in self.status.tolist()]


def _check(
    arm: Arm, pos: object, quat: object, q0: object
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    p = np.asarray(pos, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"target positions must have shape (N, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("target positions must be finite")
    qt = None
    if quat is not None:
        qt = np.asarray(quat, dtype=float)
        if qt.shape != (p.shape[0], 4):
            raise InputError(
                f"target quaternions must have shape ({p.shape[0]}, 4), got {qt.shape}"
            )
        if not np.all(np.isfinite(qt)):
            raise InputError("target quaternions must be finite")
        norm = np.linalg.norm(qt, axis=1, keepdims=True)
        if np.any(norm < 1e-9):
            raise InputError("target quaternions must not be zero")
        qt = qt / norm
    if q0 is None:
        start = np.broadcast_to(arm.mid, (p.shape[0], arm.dof))
    else:
        start = np.asarray(q0, dtype=float)
        start = np.broadcast_to(
            arm.check_q(start) if start.ndim == 1 else start, (p.shape[0], arm.dof)
        )
        arm.check_q_batch(start)
    return p, qt, np.clip(start, arm.lower, arm.upper)


def solve_batch(
    arm: Arm,
    pos: object,
    quat: object = None,
    q0: object = None,
    method: str = "dls",
    *,
    pos_tol: float = 1e-5,
    rot_tol: float = 1e-5,
    max_iter: int = MAX_ITER,
    seed: int | None = None,
) -> BatchResult:
    """Solve N targets: positions ``pos`` (N, 3) m, optional orientations ``quat`` (N, 4)
    (w, x, y, z), from ``q0`` (dof,) or (N, dof) (default mid-range). ``max_iter`` caps the
    steps per target; ``seed`` (None: 0) fixes the restarts. Only ``method="dls"``."""
    if method != "dls":
        raise InputError(f"solve_batch supports method 'dls' only, not {method!r}")
    import numba  # with the compiled kernels: loaded on the first solve, not on import

    from reachctl.controller.ik.dls import fill
    from reachctl.controller.ik.kernel.dls import solve_many

    tp, tq, q = _check(arm, pos, quat, q0)
    n, dof = tp.shape[0], arm.dof
    p = pk.packed(arm)
    settings = np.zeros(pk.TARGET)
    budget = Budget(pos_tol, rot_tol, max_iter, math.inf, 0 if seed is None else seed)
    fill(settings, budget, tq is not None)
    par = np.empty((n, pk.parameters(dof)))
    par[:, : pk.TARGET] = settings  # the kernel tests the reach's bounds
    par[:, pk.TARGET : pk.TARGET + 3] = tp
    par[:, pk.TARGET + 3 : pk.TARGET + 7] = pk.NO_ROTATION if tq is None else tq
    par[:, pk.TARGET + 7 :] = q
    out = np.zeros((n, dof + pk.RESULT_SIZE))
    work = np.zeros((numba.get_num_threads(), p.work.size))
    with numba.parallel_chunksize(CHUNK):  # handed out as threads come free
        solve_many(p.chain, work, par, out)
    return BatchResult(
        q=out[:, :dof].copy(),
        status=out[:, dof].astype(np.int8),
        pos_err=out[:, dof + 2].copy(),
        rot_err=out[:, dof + 3].copy(),
        iterations=out[:, dof + 1].astype(np.int64),
    )
