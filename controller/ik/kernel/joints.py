"""Joint values brought within their limits, compiled: wrapping full-turn hinges, clipping."""

from __future__ import annotations

import math

import numba
import numpy as np

from reachctl.controller.ik.packed import LOWER, UPPER, WRAPS


@numba.njit(cache=True)
def angle_within(value: float, lower: float, upper: float, wraps: bool) -> float:
    """One joint's ``value`` within [lower, upper]: wrapped by 2πk first if it wraps (into the
    gap of a range short of 2π: to the nearer end), then clipped."""
    if wraps:
        turn = 2.0 * math.pi
        value = lower + np.fmod(value - lower, turn)
        if value < lower:
            value += turn
        if value > upper:
            return upper if value - upper <= lower + turn - value else lower
    return min(max(value, lower), upper)


@numba.njit(cache=True)
def within(joints: np.ndarray, q: np.ndarray) -> None:
    """Every joint of ``q`` brought within its limits in place (:func:`angle_within`)."""
    for k in range(q.shape[0]):
        q[k] = angle_within(q[k], joints[k, LOWER], joints[k, UPPER], joints[k, WRAPS] != 0.0)


@numba.njit(cache=True)
def outside(joints: np.ndarray, q: np.ndarray) -> bool:
    """Whether a joint of ``q`` that wraps has left its range."""
    for k in range(q.shape[0]):
        if joints[k, WRAPS] != 0.0 and not joints[k, LOWER] <= q[k] <= joints[k, UPPER]:
            return True
    return False
