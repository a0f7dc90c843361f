"""Hinges whose range covers (nearly) a full turn: a solver wraps them instead of clamping.

A waist or wrist roll limited to about ±π is not stopped at π: the same angle is reached from
the other end of the range. Clamping such a joint at its limit would stall a solver whose target
lies just across; wrapping by 2π keeps it moving. A gap left by a range a little short of 2π
(±3.14158 rad leaves 3e-5 rad) is closed by taking the nearer end of the range
(:func:`ik.kernel.joints.angle_within`).
"""

from __future__ import annotations

import math

import numpy as np

from reachctl.controller.ik.memo import per_arm
from reachctl.controller.model.arm import Arm

FULL_TURN = 2.0 * math.pi - 1e-3
"""A hinge with at least this range wraps."""


def _wrapping(arm: Arm) -> np.ndarray:
    """(dof,) True for hinges whose limited range is at least FULL_TURN."""
    span = np.where(arm.limited, arm.upper - arm.lower, 0.0)
    wraps = ~arm.is_slide & (span >= FULL_TURN)
    wraps.setflags(write=False)
    return wraps


wrapping = per_arm(_wrapping)
"""``wrapping(arm)``: which joints wrap."""
