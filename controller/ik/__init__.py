"""Inverse kinematics: one ``solve`` interface over several methods, and ``solve_batch``.

Methods: "analytic" (closed-form planar 2/3-link, with link reduction and a base yaw), "ccd",
"fabrik", "dls" (damped least squares with restarts) and "auto". World frame, metres, radians,
quaternions (w, x, y, z). The iterative methods and solve_batch run compiled kernels
(``ik.kernel``, numba) on each arm's packed chain (``ik.packed``); they are loaded on the first
solve, so that importing this package does not load numba.

Imports: numba (in ``ik.kernel``), ``controller.model`` and ``controller.errors`` only.
"""

from reachctl.controller.ik.batch import BatchResult, solve_batch
from reachctl.controller.ik.solve import METHODS, solve
from reachctl.controller.ik.target import IKResult, MethodNotApplicable, Status, Target

__all__ = [
    "METHODS",
    "BatchResult",
    "IKResult",
    "MethodNotApplicable",
    "Status",
    "Target",
    "solve",
    "solve_batch",
]
