"""Timing a sampled joint path: within the limits, through the samples, no overshoot, as fast as
captured where the servos keep up and slowed where they cannot."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reachctl.controller.errors import InputError
from reachctl.controller.motion.limits import JointLimits
from reachctl.controller.motion.timing import hermite, time_path

LIMITS = JointLimits(
    lower=np.full(2, -np.pi),
    upper=np.full(2, np.pi),
    max_velocity=np.array([2.0, 1.0]),
    max_acceleration=np.array([8.0, 4.0]),
    stall_torque=np.ones(2),
)
RATE = 100.0


def _rates_within(timed, limits: JointLimits) -> None:
    traj = timed.trajectory
    qd = np.gradient(traj.q, traj.times, axis=0)
    assert np.all(np.abs(traj.qd) <= limits.max_velocity * (1 + 1e-9))
    assert np.all(np.abs(traj.qdd) <= limits.max_acceleration * (1 + 1e-9))
    assert np.all(np.abs(qd[1:-1]) <= limits.max_velocity * 1.05)
    assert np.allclose(traj.qd[[0, -1]], 0.0) and np.allclose(traj.qdd[[0, -1]], 0.0)


def test_a_slow_path_runs_as_captured_between_its_ramps() -> None:
    t = np.arange(0, 20.0, 0.1)
    q = np.stack([0.3 * np.sin(0.5 * t), 0.2 * np.cos(0.3 * t)], axis=1)
    timed = time_path(q, 0.1, LIMITS, rate=RATE)
    assert np.allclose(timed.slowdown, 1.0)
    assert timed.captured_duration == pytest.approx(19.9)
    assert 1.0 < timed.time_scale < 1.1  # only the ramps from rest and back
    _rates_within(timed, LIMITS)
    assert np.allclose(timed.trajectory.q[0], q[0]) and np.allclose(timed.trajectory.q[-1], q[-1])
    assert timed.u[0] == 0.0 and timed.u[-1] == len(q) - 1


def test_a_fast_path_is_slowed_where_the_servos_cannot_keep_up() -> None:
    t = np.arange(0, 2.0, 0.01)
    fast = np.where(t < 1.0, 3.0 * t, 3.0)  # 3 rad/s on joint 0 (limit 2) for 1 s, then still
    q = np.stack([fast, 0.1 * t], axis=1)
    timed = time_path(q, 0.01, LIMITS, rate=RATE)
    assert timed.slowdown[50] == pytest.approx(1.5)
    assert timed.slowdown[150] == pytest.approx(1.0)
    assert timed.time_scale > 1.25
    _rates_within(timed, LIMITS)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=40),
    st.floats(0.005, 0.2),
)
def test_any_path_keeps_the_limits_and_never_overshoots(values: list[float], period: float) -> None:
    q = np.stack([np.cumsum(values), np.cumsum(values[::-1]) * 0.5], axis=1)
    timed = time_path(q, period, LIMITS, rate=RATE)
    _rates_within(timed, LIMITS)
    k = np.clip(np.floor(timed.u).astype(int), 0, len(q) - 2)
    low = np.minimum(q[k], q[k + 1]) - 1e-9
    high = np.maximum(q[k], q[k + 1]) + 1e-9
    assert np.all((timed.trajectory.q >= low) & (timed.trajectory.q <= high))


def test_hermite_passes_through_the_samples() -> None:
    q = np.array([[0.0, 1.0], [1.0, 0.5], [0.5, 0.5], [2.0, -1.0]])
    assert np.allclose(hermite(q, np.arange(4.0)), q)


def test_one_and_two_samples() -> None:
    one = time_path(np.zeros((1, 2)), 0.01, LIMITS, rate=RATE)
    assert one.trajectory.duration == 0.0 and one.time_scale == 1.0
    two = time_path(np.array([[0.0, 0.0], [0.5, 0.0]]), 0.01, LIMITS, rate=RATE)
    assert np.allclose(two.trajectory.q[-1], [0.5, 0.0])
    _rates_within(two, LIMITS)


@pytest.mark.parametrize(
    ("q", "period", "words"),
    [(np.zeros((3, 3)), 0.01, "shape"), (np.zeros((3, 2)), 0.0, "period")],
)
def test_bad_input(q: np.ndarray, period: float, words: str) -> None:
    with pytest.raises(InputError, match=words):
        time_path(q, period, LIMITS, rate=RATE)
