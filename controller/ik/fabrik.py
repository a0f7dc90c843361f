"""FABRIK (Aristidou & Lasenby 2011), constrained to hinges, on the chain of joint anchors.

The chain is the points p_0..p_{n-1} (joint anchors) and p_n (the end effector), with the fixed
distances d_i = |p_{i+1} - p_i|. If the target T is farther from p_0 than Σ d_i it cannot be
reached and the chain is stretched along the line towards it. Otherwise each pass reaches:
- forward (inward): p'_n = T, then each p'_i = p'_{i+1} + d_i·(p_i - p'_{i+1})/|p_i - p'_{i+1}|;
  with a target orientation the last anchor is put where that orientation places it;
- backward (outward), constrained: the root stays; joint i, a hinge, can only swing the points
  beyond it on circles about its axis, so it turns by the angle that brings them closest to
  where the forward pass put them: for one point, the signed angle between the projections of
  p_j - p_i and p'_j - p_i onto the plane normal to the axis; for several, the weighted
  least-squares fit (the end effector weighs most), clamped to the joint limits (a full-turn
  joint wraps instead). A point on the axis (coinciding anchors, a spherical wrist, the end
  effector on a wrist roll) does not count: a joint that moves none of the points keeps its
  angle. The joint angles come out of this pass directly, and forward kinematics places the
  points for the next joint. The pass is compiled (:mod:`ik.kernel.sweeps`).
Passes repeat until the end effector is within tolerance, accelerated by extrapolation
(:mod:`ik.passes`); a run that stalls restarts, first from the configurations of
the restart atlas (:mod:`ik.atlas`) whose end effectors lie nearest the target, then
from random configurations within the limits (seeded). Slides change link lengths, which FABRIK
keeps fixed: an arm with a slide is refused.
"""

from __future__ import annotations

import numpy as np

from reachctl.controller.ik.passes import Stall, run
from reachctl.controller.ik.reach import reach
from reachctl.controller.ik.target import Budget, IKResult, MethodNotApplicable, Target
from reachctl.controller.model.arm import Arm

MAX_ITER = 5000
"""Default cap on passes (one forward and one backward reaching), over all restarts."""
STALL_RATIO = 0.5
"""A run whose error has not dropped below STALL_RATIO of its value STALL_PASSES ago restarts
(:mod:`ik.passes`)."""
PATIENT_ERROR = 1e-3
PATIENT_RATIO = 0.9
"""Closer than PATIENT_ERROR (m, rad) a run restarts only below that gain: it is converging."""
ATLAS_RESTARTS = 16
"""Restarts taken from the atlas (its entries nearest the target) before uniform draws."""
END_WEIGHT = 20.0
"""Weight of the end effector in each joint's fit, against 1 for each joint anchor."""
_STALL = Stall(STALL_RATIO, PATIENT_ERROR, PATIENT_RATIO)


def check_arm(arm: Arm) -> None:
    """Raise MethodNotApplicable for an arm with a slide joint."""
    if arm.is_slide.any():
        name = arm.joint_names[int(np.argmax(arm.is_slide))]
        raise MethodNotApplicable(
            f"fabrik does not apply to {arm.name}: joint {name!r} is a slide, which changes a"
            " link length FABRIK keeps fixed (use ccd or dls)"
        )


def solve_fabrik(
    arm: Arm,
    target: Target,
    q0: np.ndarray,
    budget: Budget,
) -> IKResult:
    """Constrained FABRIK passes from ``q0`` until within tolerance, restarting on a stall.

    Each joint's fit weighs the end effector END_WEIGHT against 1 for each joint anchor; a
    planar chain (no twist) fits the next anchor alone, as FABRIK does, since any other weight
    pulls the passes to a fixed point off the target."""
    check_arm(arm)
    end_weight = 0.0 if reach(arm).plane_axis is not None else END_WEIGHT
    return run(
        arm, target, q0, budget, "fabrik", _STALL, atlas_restarts=ATLAS_RESTARTS,
        end_weight=end_weight,
    )  # fmt: skip
