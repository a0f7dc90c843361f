"""The gripper on the emulator (a real pty, the real SDK): closing on an object stops at it with
the current at the grip limit, closing on nothing reaches closed, bad input sends nothing.

Expected register values are worked out here from the e-manual's units (Goal Current 2.69 mA
on an XM430-W350, Present Load 0.1 % of the stall torque on an XL430-W250, Goal PWM 885 =
100 %), not with the driver's conversions.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

from reachctl.controller.cli.main import main
from reachctl.controller.config.load import load_config
from reachctl.controller.pipeline.grip import emulated_gripper, grip
from reachctl.hw.emulator.pty import emulated_bus
from sim_tests.conftest import CONFIGS

RAD_PER_TICK = 2 * math.pi / 4096
GRIPPER = """
[gripper]
id = 20
servo = "{servo}"
zero = {zero}
direction = {direction}
open = 0.8
closed = -0.4
current = 0.5
"""


def gripper_config(tmp_path: Path, servo: str = "xm430_w350", **changes: object) -> Path:
    """config/arm6.toml with a [gripper] table (``changes`` replace its lines)."""
    table = GRIPPER.format(
        servo=servo, zero=changes.pop("zero", 2048), direction=changes.pop("direction", 1)
    )
    for key, value in changes.items():
        lines = [line for line in table.splitlines() if not line.startswith(f"{key} =")]
        if value is not None:
            lines.append(f"{key} = {json.dumps(value)}")
        table = "\n".join(lines) + "\n"
    path = tmp_path / "arm6_gripper.toml"
    path.write_text((CONFIGS / "arm6.toml").read_text() + table)
    return path


def read_signed(port: str, dxl_id: int, address: int) -> int:
    """Two bytes at ``address`` read with the SDK itself, as two's complement."""
    handler = PortHandler(port)
    assert handler.openPort() and handler.setBaudRate(1_000_000)
    try:
        value, comm, error = PacketHandler(2.0).read2ByteTxRx(handler, dxl_id, address)
    finally:
        handler.closePort()
    assert (comm, error) == (COMM_SUCCESS, 0)
    return value - 0x10000 if value & 0x8000 else value


@pytest.mark.parametrize(("zero", "direction"), [(2048, 1), (1500, -1)])
def test_closing_on_an_object_stops_there_at_the_current_limit(
    tmp_path: Path, zero: int, direction: int
) -> None:
    config = load_config(gripper_config(tmp_path, zero=zero, direction=direction))
    setup, jaws = emulated_gripper(config, object_angle=0.2)
    with emulated_bus([setup], 1_000_000, plant=jaws) as bus:
        done = grip(config, "close", port=bus.port)
        registers = bus.snapshot(20).registers
        present = read_signed(bus.port, 20, 126)
    goal_current = round(0.5 / 2.69e-3)  # 186 units of 2.69 mA
    assert registers["Operating Mode"] == 5  # Current-based Position Control
    assert registers["Goal Current"] == goal_current
    # Present Current settles at the limit, signed the way the jaws push (closing is negative
    # in the servo's frame for direction +1, positive for -1)
    assert present == -direction * goal_current
    assert registers["Present Current"] == present
    result = done.result
    assert result.holding and result.settled and result.sensed
    assert abs(result.position - 0.2) <= RAD_PER_TICK  # stopped at the object, to the tick
    assert result.current == pytest.approx(goal_current * 2.69e-3, abs=1e-9)
    assert result.limit == pytest.approx(goal_current * 2.69e-3)
    # leaving, the grip stays: torque on, the goal still the closed angle (its tick rounded
    # towards open, inside the limits)
    closed = zero + direction * -0.4 / RAD_PER_TICK
    inward = math.ceil(closed) if direction > 0 else math.floor(closed)
    assert registers["Torque Enable"] == 1
    assert registers["Goal Position"] == inward


def test_closing_on_nothing_reaches_closed_and_says_so(tmp_path: Path) -> None:
    config = load_config(gripper_config(tmp_path))
    setup, jaws = emulated_gripper(config)
    with emulated_bus([setup], 1_000_000, plant=jaws) as bus:
        done = grip(config, "close", port=bus.port)
        present = read_signed(bus.port, 20, 126)
        held = bus.snapshot(20).registers["Goal Position"]
    assert not done.result.holding and done.result.settled
    assert abs(done.result.position - -0.4) <= RAD_PER_TICK
    assert abs(present) <= 2  # no squeeze: a few mA of friction at most
    assert held == math.ceil(2048 + -0.4 / RAD_PER_TICK)


def test_an_xl430_closes_in_position_mode_capped_by_goal_pwm(tmp_path: Path) -> None:
    config = load_config(gripper_config(tmp_path, servo="xl430_w250"))
    setup, jaws = emulated_gripper(config, object_angle=0.0)
    with emulated_bus([setup], 1_000_000, plant=jaws) as bus:
        done = grip(config, "close", port=bus.port)
        registers = bus.snapshot(20).registers
        load = read_signed(bus.port, 20, 126)
    goal_pwm = round(0.5 / 1.3 * 885)  # 340: 0.5 A of a 1.3 A stall current
    assert registers["Operating Mode"] == 3  # the XL430 has no mode 5
    assert registers["Goal PWM"] == goal_pwm
    assert load == -round(goal_pwm / 885 * 1000)  # Present Load, 0.1 % of the stall torque
    assert done.result.holding and not done.result.sensed
    assert done.result.current == pytest.approx(0.5, abs=1.3e-3)
    assert abs(done.result.position) <= RAD_PER_TICK


def test_opening_after_a_grip_lets_go(tmp_path: Path) -> None:
    config = load_config(gripper_config(tmp_path))
    setup, jaws = emulated_gripper(config, object_angle=0.2)
    with emulated_bus([setup], 1_000_000, plant=jaws) as bus:
        grip(config, "close", port=bus.port)
        opened = grip(config, "open", port=bus.port)
        present = read_signed(bus.port, 20, 126)
    assert not opened.result.holding
    assert abs(opened.result.position - 0.8) <= RAD_PER_TICK
    assert abs(present) <= 2


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"id": None}, "gripper.id: missing"),
        ({"servo": "xm999"}, "gripper.servo: 'xm999' is not allowed"),
        ({"closed": 0.8}, "gripper.closed: 0.8 is the open angle too"),
        ({"current": 3.5}, "gripper.current: 3.5 A is beyond what xm430_w350 can hold"),
        ({"id": 1}, "gripper.id: 1 must be in 0..252 and not a joint's"),
        ({"open_width": 0.05}, "gripper.open_width: a width needs a slide finger joint"),
        ({"joint": "joint1"}, "gripper.joint: 'joint1' is not a finger joint"),
    ],
)
def test_a_bad_gripper_table_is_one_line_exit_2_nothing_sent(
    tmp_path: Path, capsys, changes: dict[str, object], words: str
) -> None:
    path = gripper_config(tmp_path, **changes)
    with emulated_bus([(20, "xm430_w350")], 1_000_000) as bus:
        code = main(["grip", "close", "--config", str(path), "--port", bus.port])
        received = bus.received()
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and words in err, err
    assert received == []


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--angle", "1.2"], "angle 1.2 rad is outside the gripper's -0.4000 to 0.8000 rad"),
        (["--width", "0.02"], "has no open_width and closed_width"),
        (["close", "--current", "4"], "current 4.0 A is outside 0 to 2.300 A"),
        ([], "give one of open, close, a width (m) or an angle (rad)"),
    ],
)
def test_a_bad_grip_is_one_line_exit_2_nothing_sent(
    tmp_path: Path, capsys, args: list[str], words: str
) -> None:
    path = gripper_config(tmp_path)
    with emulated_bus([(20, "xm430_w350")], 1_000_000) as bus:
        code = main(["grip", *args, "--config", str(path), "--port", bus.port])
        received = bus.received()
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and words in err, err
    assert received == []
