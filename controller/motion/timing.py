"""A joint path sampled at a fixed period (a captured motion) timed within the joint limits:
as fast as captured where the servos keep up, slowed where they cannot, at rest at both ends.

The path q(u) runs through the samples at u = 0, 1, ..., M-1 (monotone cubic Hermite between
them, so no joint overshoots its samples and the limits they keep). Its speed u̇ (samples per
second) is capped at each sample by the captured speed 1/period, by every joint's speed limit
and by half its acceleration limit over the path's curvature (|q''| u̇²); forward and backward
passes then keep the change of u̇² within the other half (|q'| ü), starting and ending at rest.
Resampled at the control rate, the finite-difference rates are checked against the limits and
the speeds lowered until they hold. Radians, rad/s, rad/s², seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reachctl.controller.errors import InputError
from reachctl.controller.motion.limits import JointLimits
from reachctl.controller.motion.trajectory import (
    Trajectory,
    check_rate,
    hold,
    sample_times,
    sampled,
)

ACCEL_SHARE = 0.5
"""The part of each joint's acceleration limit left for the path's curvature (the rest for
speeding up and slowing down along it)."""
PASSES = 8
"""At most this many resamplings to bring the rates within the limits."""
MARGIN = 0.98
"""Speeds are lowered to this fraction of what the check allowed."""


@dataclass(frozen=True)
class TimedPath:
    """A timed joint path: the trajectory, the path parameter of each of its samples and how
    much slower than captured it runs."""

    trajectory: Trajectory
    u: np.ndarray
    """(N,) the path parameter (sample index, fractional) of each trajectory sample."""
    captured_duration: float
    """s the samples span at their own period."""
    slowdown: np.ndarray
    """(M,) at each sample, captured speed over the speed the limits allow there (1 where the
    servos keep up); the ends' ramps from and to rest are not counted."""

    @property
    def time_scale(self) -> float:
        """Planned duration over captured duration (1 when as captured; the ramps from and to
        rest make it more than 1)."""
        if self.captured_duration == 0.0:
            return 1.0
        return self.trajectory.duration / self.captured_duration


def _tangents(q: np.ndarray) -> np.ndarray:
    """(M, dof) tangents that keep the Hermite path monotone between samples (Fritsch and
    Carlson): zero where the path turns back, else the harmonic mean of the secants."""
    secant = np.diff(q, axis=0)
    tangent = np.zeros_like(q)
    before, after = secant[:-1], secant[1:]
    same = before * after > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = 2.0 * before * after / (before + after)
    tangent[1:-1] = np.where(same, harmonic, 0.0)
    return tangent


def hermite(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(N, dof) the monotone cubic Hermite path through ``q`` (M, dof) at parameters ``u``
    (N,) in [0, M-1]: between two samples every joint stays between their values."""
    tangent = _tangents(q) if len(q) > 1 else np.zeros_like(q)
    k = np.clip(np.floor(u).astype(int), 0, max(len(q) - 2, 0))
    t = (u - k)[:, None]
    nxt = np.minimum(k + 1, len(q) - 1)
    h00 = 2 * t**3 - 3 * t**2 + 1
    h10 = t**3 - 2 * t**2 + t
    h01 = -2 * t**3 + 3 * t**2
    h11 = t**3 - t**2
    return h00 * q[k] + h10 * tangent[k] + h01 * q[nxt] + h11 * tangent[nxt]


def _speed_caps(q: np.ndarray, period: float, limits: JointLimits) -> tuple[np.ndarray, ...]:
    """Per sample: the largest path speed (samples/s) and path acceleration (samples/s²)."""
    tangent = _tangents(q)
    d1 = np.maximum(np.abs(tangent), np.abs(np.gradient(q, axis=0)))
    d2 = np.abs(np.gradient(tangent, axis=0))
    with np.errstate(divide="ignore"):
        by_speed = np.min(limits.max_velocity / d1, axis=1)
        by_curve = np.sqrt(np.min(ACCEL_SHARE * limits.max_acceleration / d2, axis=1))
        accel = np.min((1.0 - ACCEL_SHARE) * limits.max_acceleration / d1, axis=1)
    return np.minimum(np.minimum(by_speed, by_curve), 1.0 / period), accel


def _speeds(cap: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """Path speeds within ``cap``, from rest to rest, changing u̇² by at most 2·accel a step."""
    v = cap.copy()
    v[0] = v[-1] = 0.0
    for k in range(len(v) - 1):
        v[k + 1] = min(v[k + 1], math.sqrt(v[k] ** 2 + 2.0 * accel[k]))
    for k in range(len(v) - 1, 0, -1):
        v[k - 1] = min(v[k - 1], math.sqrt(v[k] ** 2 + 2.0 * accel[k]))
    return v


def _parameter(v: np.ndarray, rate: float) -> np.ndarray:
    """The path parameter at the control times, with u̇ changing linearly in time between
    samples (speeds ``v`` at u = 0, 1, ...)."""
    steps = 2.0 / (v[:-1] + v[1:])
    starts = np.concatenate([[0.0], np.cumsum(steps)])
    times = sample_times(float(starts[-1]), rate)
    k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(steps) - 1)
    tau = np.minimum(times - starts[k], steps[k])
    accel = (v[k + 1] - v[k]) / steps[k]
    return np.minimum(k + v[k] * tau + 0.5 * accel * tau**2, len(v) - 1.0)


def time_path(q: object, period: float, limits: JointLimits, *, rate: float) -> TimedPath:
    """The joint path through the samples ``q`` (M, dof), captured ``period`` s apart, timed
    within ``limits`` and sampled at ``rate`` Hz (see the module docstring)."""
    rate = check_rate(rate)
    samples = np.asarray(q, dtype=float)
    if samples.ndim != 2 or samples.shape[1] != limits.dof or len(samples) < 1:
        raise InputError(f"a joint path must have shape (M, {limits.dof}), got {samples.shape}")
    if not (math.isfinite(period) and period > 0):
        raise InputError(f"the sample period must be positive seconds, got {period}")
    captured = (len(samples) - 1) * period
    if len(samples) == 1:
        return TimedPath(hold(samples[0], 0.0, rate), np.zeros(1), 0.0, np.ones(1))
    if len(samples) == 2:  # a point between, so that the path can leave rest and return to it
        timed = time_path(
            hermite(samples, np.array([0.0, 0.5, 1.0])), period / 2, limits, rate=rate
        )
        return TimedPath(timed.trajectory, timed.u / 2, captured, timed.slowdown[[0, 2]])
    cap, accel = _speed_caps(samples, period, limits)
    slowdown = 1.0 / (period * cap)
    for _ in range(PASSES):
        u = _parameter(_speeds(cap, accel), rate)
        points = hermite(samples, u)
        trajectory, excess = sampled(points, np.arange(len(points)) / rate, limits)
        if excess <= 1.0:
            break
        cap, accel = cap * (MARGIN / excess), accel * (MARGIN / excess) ** 2
    else:
        raise InputError(
            f"the path's timing did not settle within the joint limits ({PASSES} passes)"
        )
    return TimedPath(trajectory, u, captured, slowdown)
