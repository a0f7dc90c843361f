"""Cyclic Coordinate Descent: from the last joint to the root, turn each joint to bring the end
effector onto the target.

For a hinge at anchor p with unit axis k, the end-effector vector a = E - p and the target
vector b = T - p are projected onto the plane normal to k; the joint turns by their signed angle
θ = atan2(k·(a×b), a·b - (k·a)(k·b)), the rotation (cos θ/2, k sin θ/2) that lines the
projections up. With an orientation target and a weight w, the same angle also turns the
end-effector axes d_i towards the target axes c_i: θ = atan2(B_p + w B_o, A_p + w A_o) with
A_o = Σ c_i·d_i - (k·c_i)(k·d_i) and B_o = k·Σ d_i×c_i, the optimum of the weighted sum. A slide
moves by k·(T - E). Each turn is capped (CCD's known large single rotations) and clamped to the
joint limits (a full-turn joint wraps instead), which keeps every pass from increasing the
error. A pass needs one forward kinematics: a joint's anchor and axis depend only on the joints
before it, which the pass has not moved yet, and the end effector is carried along
analytically. The sweep is compiled (:mod:`ik.kernel.sweeps`); the run of passes
(:mod:`ik.passes`) is accelerated by extrapolation, and a run that stalls restarts from a
random configuration within the limits (seeded).
"""

from __future__ import annotations

import numpy as np

from reachctl.controller.ik.kernel.sweeps import CCD_STEP_CAP
from reachctl.controller.ik.memo import per_arm
from reachctl.controller.ik.passes import Stall, run
from reachctl.controller.ik.target import Budget, IKResult, Target
from reachctl.controller.model.arm import Arm

MAX_ITER = 5000
"""Default cap on passes, over all restarts."""
STEP_CAP = CCD_STEP_CAP
"""Largest turn of one joint in one visit, rad."""
STALL_RATIO = 0.9
"""A run whose error has not dropped below STALL_RATIO of its value STALL_PASSES ago restarts
(:mod:`ik.passes`)."""
_STALL = Stall(STALL_RATIO)


def _weight(arm: Arm) -> float:
    """(reach/4)², m²: the orientation terms weigh like a position error of a quarter reach."""
    return (arm.reach / 4.0) ** 2


_default_weight = per_arm(_weight)


def solve_ccd(
    arm: Arm,
    target: Target,
    q0: np.ndarray,
    budget: Budget,
    *,
    orientation_weight: float | None = None,
) -> IKResult:
    """CCD passes from ``q0`` until within tolerance, restarting when a run stalls.

    ``orientation_weight`` (m², default (reach/4)²) weighs the orientation terms against the
    position terms when the target has an orientation.
    """
    weight = _default_weight(arm) if orientation_weight is None else orientation_weight
    return run(arm, target, q0, budget, "ccd", Stall(STALL_RATIO), atlas_restarts=0, weight=weight)
