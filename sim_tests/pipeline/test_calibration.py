"""Calibration results in radians (pipeline.calibration): what is refused and why, from
readings worked out by hand for desk4 (zero 2048, direction +1 as shipped; home
(0, -1, 0.3, 0.7) rad)."""

from __future__ import annotations

import math
import re

import pytest

from reachctl.controller.config.load import load_config
from reachctl.controller.pipeline.calibration import (
    CalibrationRefused,
    JointMoves,
    derive_joint,
)
from sim_tests.conftest import CONFIGS

RAD = 2 * math.pi / 4096


@pytest.fixture(scope="module")
def desk4():  # type: ignore[no-untyped-def]
    return load_config(CONFIGS / "desk4.toml")


def test_a_joint_turned_against_its_servo(desk4) -> None:  # type: ignore[no-untyped-def]
    """joint2 reads +0.2 rad at home (-1 rad): its servo sits 0.2 rad + 1 rad the other way
    round; turned positive it reads less."""
    moves = JointMoves(positive=-2.0, negative=2.2, low=-2.05, high=2.25)
    result = derive_joint(desk4, 1, 0.2, moves)
    assert result.direction == -1
    # the angle is -(encoder - zero)·RAD, -1 rad at the home tick 2048 + 0.2/RAD
    assert result.zero == round(2048 + 0.2 / RAD - 1.0 / RAD)
    # seen: -(v - 0.2) - 1 for v in (-2.05, 2.25) -> 1.25 and -3.05; the model's -1.79..1.57
    assert result.min == pytest.approx(-1.79, abs=1e-4)
    assert result.max == pytest.approx(1.25 - 0.05, abs=1e-4)


@pytest.mark.parametrize(
    ("moves", "problem"),
    [
        (JointMoves(0.31, 0.29, 0.28, 0.32), "joint 'joint3' did not move"),
        (JointMoves(1.2, 0.9, 0.3, 1.25), "the direction contradicts the movement"),
        # usable 0.1..0.6 rad of the model's -0.94..1.38: 0.5 / 2.32
        (JointMoves(0.6, 0.1, 0.05, 0.65), "covers 22% of the model's range"),
    ],
    ids=["still", "same-side", "short"],
)
def test_inconsistent_moves_are_refused_naming_the_joint(desk4, moves, problem) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(CalibrationRefused, match=re.escape(problem)):
        derive_joint(desk4, 2, 0.3, moves)


def test_a_travel_across_the_servos_turn_is_refused(desk4) -> None:  # type: ignore[no-untyped-def]
    """joint1 reading 2.5 rad at home (0): its zero would be 2048 + 2.5/RAD = 3678, and
    ±2.7 rad from there leaves the 0..4095 ticks."""
    moves = JointMoves(positive=5.3, negative=-0.3, low=-0.3, high=5.3)
    with pytest.raises(CalibrationRefused, match="crosses the servo's turn"):
        derive_joint(desk4, 0, 2.5, moves)
