"""Calibration results in radians: each joint's zero, direction and usable range from what was
read while a person moved the arm, or from LeRobot's calibration file, and the checks that
refuse an inconsistent result (CalibrationRefused, naming the joint and why).

Readings are joint angles under the configuration as it was (its zero and direction); the tick
arithmetic is the driver's (hw.driver.calibration). The usable range is the travel seen,
``margin`` inside its ends, within the model's limits; it must cover at least ``min_travel``
of the model's range and stay within one turn of the servo as mounted.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reachctl.controller.config.schema import ArmConfig, JointConfig
from reachctl.controller.errors import InputError
from reachctl.controller.pipeline.bus import bus_joints
from reachctl.hw.driver.calibration import LeRobotMotor, from_lerobot, remounted
from reachctl.hw.driver.errors import BusInputError
from reachctl.hw.driver.ticks import servo_range

MARGIN = 0.05
"""rad kept inside each end of the travel seen (about 3°)."""
MIN_TRAVEL = 0.5
"""The smallest fraction of the model's range that the usable range may cover."""
MOVED = 0.05
"""rad: a joint that came no further from the reference pose than this did not move."""
ANGLE_DIGITS = 4
"""Decimals of the range written (rad), rounded inward."""
LEROBOT_KEYS = ("id", "drive_mode", "homing_offset", "range_min", "range_max")


class CalibrationRefused(InputError):
    """A calibration result that is inconsistent; nothing is written."""


@dataclass(frozen=True)
class JointMoves:
    """What was read for one joint (rad, under the configuration as it was)."""

    positive: float
    """At its positive end, when confirmed."""
    negative: float
    """At its negative end, when confirmed."""
    low: float
    """The least angle seen while it was being moved."""
    high: float
    """The greatest."""


@dataclass(frozen=True)
class JointCalibration:
    """One joint's new zero (ticks), direction and usable range (rad)."""

    name: str
    zero: int
    direction: int
    min: float
    max: float
    drive_mode: str
    homing_offset: int
    note: str = ""

    def keys(self, old: JointConfig) -> dict[str, object]:
        """The configuration keys to write: zero, direction, min, max, and Drive Mode and
        Homing Offset where they change."""
        keys: dict[str, object] = {
            "zero": self.zero,
            "direction": self.direction,
            "min": self.min,
            "max": self.max,
        }
        if self.drive_mode != old.drive_mode:
            keys["drive_mode"] = self.drive_mode
        if self.homing_offset != old.homing_offset:
            keys["homing_offset"] = self.homing_offset
        return keys


def usable_range(
    config: ArmConfig,
    k: int,
    seen: tuple[float, float],
    margin: float,
    min_travel: float,
    remedy: str = "move it to both ends of its travel",
) -> tuple[float, float]:
    """The usable range (rad) of joint ``k`` for the travel ``seen`` (rad, new frame);
    CalibrationRefused, saying ``remedy``, where it is too short."""
    joint, arm = config.joints[k], config.arm
    model_lo, model_hi = float(arm.lower[k]), float(arm.upper[k])
    lo = max(model_lo, seen[0] + margin)
    hi = min(model_hi, seen[1] - margin)
    scale = 10**ANGLE_DIGITS
    lo, hi = math.ceil(lo * scale) / scale, math.floor(hi * scale) / scale
    share = max(hi - lo, 0.0) / (model_hi - model_lo)
    if share < min_travel:
        raise CalibrationRefused(
            f"joint {joint.name!r}: the travel seen, {seen[0]:.3f} to {seen[1]:.3f} rad less"
            f" {margin:g} rad at each end, covers {share:.0%} of the model's range"
            f" {model_lo:.3f} to {model_hi:.3f} rad (at least {min_travel:.0%}, --min-travel):"
            f" {remedy}"
        )
    return lo, hi


def _checked_turn(joint: JointConfig, result: JointCalibration) -> JointCalibration:
    """``result``, if its range stays within the servo's turn as mounted."""
    zero, lo, hi = result.zero, result.min, result.max
    reverse = result.drive_mode == "reverse"
    reach = servo_range(joint.servo, zero, result.direction, reverse, result.homing_offset)
    if lo < reach[0] - 1e-9 or hi > reach[1] + 1e-9:
        raise CalibrationRefused(
            f"joint {joint.name!r}: its range {lo:.3f} to {hi:.3f} rad crosses the servo's"
            f" turn (it reads {reach[0]:.3f} to {reach[1]:.3f} rad with zero {zero}): turn the"
            " horn by a spline or set homing_offset so that the travel stays within one turn"
        )
    return result


def _sense(joint: JointConfig, reference: float, moves: JointMoves) -> int:
    """+1 if the joint reads its positive end above the reference, -1 if below."""
    ups = [
        math.copysign(1.0, end - reference) * way
        for end, way in ((moves.positive, 1.0), (moves.negative, -1.0))
        if abs(end - reference) > MOVED
    ]
    if not ups or moves.high - moves.low <= MOVED:
        raise CalibrationRefused(
            f"joint {joint.name!r} did not move: it read {moves.low:.3f} to {moves.high:.3f} rad,"
            f" never more than {MOVED:g} rad from the reference pose; move it to both ends of"
            " its travel"
        )
    if len(set(ups)) > 1:
        raise CalibrationRefused(
            f"joint {joint.name!r}: its positive and negative ends ({moves.positive:.3f} and"
            f" {moves.negative:.3f} rad) lie on the same side of the reference pose"
            f" ({reference:.3f} rad): the direction contradicts the movement; move it the way"
            " each prompt names"
        )
    return int(ups[0])


def derive_joint(
    config: ArmConfig,
    k: int,
    reading: float,
    moves: JointMoves,
    *,
    margin: float = MARGIN,
    min_travel: float = MIN_TRAVEL,
) -> JointCalibration:
    """Joint ``k``'s calibration: it read ``reading`` (rad) at the model's home pose, then
    ``moves``; CalibrationRefused for an inconsistency."""
    joint = config.joints[k]
    reference = float(config.arm.home[k])
    sign = _sense(joint, reading, moves)
    zero, direction = remounted(bus_joints(config)[k], reading, reference, sign)
    ends = sorted(sign * (v - reading) + reference for v in (moves.low, moves.high))
    lo, hi = usable_range(config, k, (ends[0], ends[1]), margin, min_travel)
    result = JointCalibration(
        joint.name, zero, direction, lo, hi, joint.drive_mode, joint.homing_offset
    )
    return _checked_turn(joint, result)


def derive(
    config: ArmConfig,
    reading: np.ndarray,
    moves: Sequence[JointMoves],
    *,
    margin: float = MARGIN,
    min_travel: float = MIN_TRAVEL,
) -> tuple[JointCalibration, ...]:
    """Each joint's calibration (derive_joint): ``reading`` (rad, (dof,)) at the model's home
    pose, ``moves`` per joint in chain order; CalibrationRefused for the first inconsistency."""
    return tuple(
        derive_joint(config, k, float(reading[k]), m, margin=margin, min_travel=min_travel)
        for k, m in enumerate(moves)
    )


def _motor(path: Path, name: str, entry: object) -> LeRobotMotor:
    if not isinstance(entry, dict) or sorted(entry) != sorted(LEROBOT_KEYS):
        raise InputError(
            f"{path}: motor {name!r}: expected the keys {', '.join(LEROBOT_KEYS)}, got {entry!r}"
        )
    if not all(type(entry[key]) is int for key in LEROBOT_KEYS):
        raise InputError(f"{path}: motor {name!r}: every value must be an integer, got {entry}")
    return LeRobotMotor(*(entry[key] for key in LEROBOT_KEYS[1:]))


def read_lerobot(path: Path, config: ArmConfig) -> dict[int, tuple[str, LeRobotMotor]]:
    """Joint index -> (motor name, calibration) from LeRobot's calibration JSON, each motor
    matched to a joint by name, else by servo ID; InputError for a bad file."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: not a LeRobot calibration JSON file: {exc}") from None
    if not isinstance(data, dict) or not data:
        raise InputError(f"{path}: expected an object of motors by name, got {data!r:.60}")
    names = [j.name for j in config.joints]
    ids = [j.id for j in config.joints]
    found: dict[int, tuple[str, LeRobotMotor]] = {}
    for name, entry in data.items():
        motor = _motor(path, name, entry)
        if name in names:
            k = names.index(name)
        elif entry["id"] in ids:
            k = ids.index(entry["id"])
        else:
            continue
        found[k] = (name, motor)
    missing = [n for k, n in enumerate(names) if k not in found]
    if missing:
        raise InputError(
            f"{path}: no motor for the joints {', '.join(missing)} (matched by name or servo ID;"
            f" the file has {', '.join(data)})"
        )
    return found


def imported(
    config: ArmConfig, path: Path, *, margin: float = MARGIN, min_travel: float = MIN_TRAVEL
) -> tuple[JointCalibration, ...]:
    """Each joint's calibration from LeRobot's calibration JSON at ``path`` (read_lerobot);
    the usable range is its recorded range, as the travel seen."""
    results = []
    for k, (name, motor) in sorted(read_lerobot(path, config).items()):
        joint = config.joints[k]
        try:
            calibration = from_lerobot(joint.servo, motor)
        except BusInputError as exc:
            raise InputError(f"{path}: motor {name!r}: {exc}") from None
        seen = (calibration.lower, calibration.upper)
        remedy = "its range in the file is too short for this model"
        lo, hi = usable_range(config, k, seen, margin, min_travel, remedy)
        note = (
            f"homing offset {motor.homing_offset} is beyond what Position mode applies: 0 kept"
            if calibration.dropped_offset
            else ""
        )
        result = JointCalibration(
            joint.name,
            calibration.zero,
            calibration.direction,
            lo,
            hi,
            "reverse" if calibration.reverse else "normal",
            calibration.homing_offset,
            note,
        )
        results.append(_checked_turn(joint, result))
    return tuple(results)
