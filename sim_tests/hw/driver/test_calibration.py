"""The driver's calibration arithmetic (hw.driver.calibration): a joint's zero and direction from
what it read, and LeRobot's calibration in zero/direction terms, checked against the tick
conversion the bus uses (hw.driver.ticks) and hand-worked cases."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from reachctl.hw.driver.calibration import LeRobotMotor, from_lerobot, remounted
from reachctl.hw.driver.errors import BusInputError
from reachctl.hw.driver.settings import JointSettings
from reachctl.hw.driver.ticks import TickMap, register_frame

SERVO = "xm430_w350"
RAD = 2 * math.pi / 4096


def joint(zero: int, direction: int, reverse: bool = False, offset: int = 0) -> JointSettings:
    return JointSettings(
        "j", 1, SERVO, zero, direction, -3.0, 3.0, 1.0, 1.0, reverse=reverse, homing_offset=offset
    )


@given(
    true_zero=st.integers(0, 4095),
    true_direction=st.sampled_from([1, -1]),
    old_zero=st.integers(0, 4095),
    old_direction=st.sampled_from([1, -1]),
    reverse=st.booleans(),
    offset=st.integers(-1024, 1024),
    reference=st.floats(-1.5, 1.5),
)
def test_remounted_recovers_the_mount_from_a_register_reading(
    true_zero: int,
    true_direction: int,
    old_zero: int,
    old_direction: int,
    reverse: bool,
    offset: int,
    reference: float,
) -> None:
    """The servo's register at the reference pose, as the firmware counts it, read through the
    old configuration's TickMap, gives back the true zero and direction."""
    encoder = round(true_zero + true_direction * reference / RAD)
    register = 4096 - encoder + offset if reverse else encoder + offset
    old = joint(old_zero, old_direction, reverse, offset)
    reading = float(TickMap.from_joints([old]).radians([register])[0])
    sign = true_direction * old_direction
    assert remounted(old, reading, reference, sign) == (true_zero, true_direction)


def test_remounted_refuses_a_sign_that_is_not_one() -> None:
    with pytest.raises(BusInputError, match="sign must be 1 or -1"):
        remounted(joint(2048, 1), 0.0, 0.0, 0)


@pytest.mark.parametrize(
    ("motor", "zero", "direction"),
    [
        # Present = actual + offset: the middle 2000 reads actual 3000
        (LeRobotMotor(0, -1000, 1000, 3000), 3000, 1),
        # reverse: Present = 4096 - actual + offset, so actual = 4096 - (2000 - 200)
        (LeRobotMotor(1, 200, 1500, 2500), 2296, -1),
        # Koch's full-turn joints: 0..4095 about the half-turn homing
        (LeRobotMotor(0, 400, 0, 4095), 1647, 1),
    ],
)
def test_lerobot_motor_in_zero_and_direction(
    motor: LeRobotMotor, zero: int, direction: int
) -> None:
    imported = from_lerobot(SERVO, motor)
    assert (imported.zero, imported.direction) == (zero, direction)
    # the bus, with the servo's Drive Mode and Homing Offset, reads 0 rad at the range's middle
    # and counts up with Present Position, as LeRobot's normalised positions do
    middle = (motor.range_min + motor.range_max) // 2
    frame = register_frame(SERVO, zero, direction, imported.reverse, imported.homing_offset)
    assert frame == (middle, 1)
    assert imported.lower == pytest.approx((motor.range_min - middle) * RAD)
    assert imported.upper == pytest.approx((motor.range_max - middle) * RAD)
    assert not imported.dropped_offset


def test_an_offset_position_mode_ignores_is_dropped_keeping_the_zero() -> None:
    imported = from_lerobot(SERVO, LeRobotMotor(0, 1989, 2500, 3500))
    assert imported.dropped_offset and imported.homing_offset == 0
    assert imported.zero == (3000 - 1989) % 4096


@pytest.mark.parametrize(
    ("motor", "problem"),
    [
        (LeRobotMotor(0, 0, 3000, 1000), "min below max"),
        (LeRobotMotor(0, 0, -5, 1000), "must be ticks 0..4095"),
        (LeRobotMotor(0, 2_000_000, 0, 1000), "homing_offset 2000000 is outside"),
        (LeRobotMotor(-1, 0, 0, 1000), "drive_mode -1"),
    ],
)
def test_values_no_dynamixel_holds_are_refused(motor: LeRobotMotor, problem: str) -> None:
    with pytest.raises(BusInputError, match=problem):
        from_lerobot(SERVO, motor)
