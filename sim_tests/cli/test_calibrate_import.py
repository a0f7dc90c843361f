"""``reachctl calibrate --import FILE``: LeRobot's calibration JSON into the configuration.

The file is made as LeRobot makes it, on the emulator: servos mounted at random, their Drive
Mode and Homing Offset as LeRobot leaves them, the range read from Present Position with the
hand at both ends. Imported, the configuration opens the bus without touching the EEPROM and
reads the joints' true angles."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from reachctl.controller.cli.main import main
from reachctl.controller.config.load import load_config
from reachctl.controller.pipeline.bus import open_bus
from reachctl.controller.pipeline.emulated import emulated_arm
from reachctl.hw.emulator.hand import HandPlant
from reachctl.hw.emulator.mounting import Mount
from reachctl.hw.emulator.pty import emulated_bus
from reachctl.hw.emulator.servo_setup import ServoSetup
from sim_tests.cli.calibrate_helpers import assert_refused
from sim_tests.hw.bus_helpers import config_file

TICK = 2 * np.pi / 4096
SPAN = 0.9
"""rad each side of 0 that LeRobot's recorded range spans."""


def _lerobot_file(
    tmp_path: Path, seed: int
) -> tuple[Path, Path, list[ServoSetup], dict[int, Mount]]:
    """A desk4 configuration, LeRobot's file for servos mounted at random, the servos' set-ups
    and their mounts (by ID)."""
    path = config_file(tmp_path, "desk4", watchdog=0.5)
    config = load_config(path)
    rng = np.random.default_rng(seed)
    mounts, servos, offsets = {}, [], {}
    for j in config.joints:
        mount = Mount(int(rng.integers(1200, 2900)), int(rng.choice([-1, 1])))
        raw0 = mount.zero if mount.direction == 1 else 4096 - mount.zero
        offsets[j.id] = int(np.clip(2047 - raw0 + rng.integers(-30, 30), -1024, 1024))
        drive = 0 if mount.direction == 1 else 1
        eeprom = (("Drive Mode", drive), ("Homing Offset", offsets[j.id]))
        mounts[j.id] = mount
        servos.append(ServoSetup(j.id, j.servo, eeprom=eeprom))
    plant = emulated_arm(config, physics=False, mounts=mounts)
    hand = plant.inner
    assert isinstance(hand, HandPlant)
    calibration = {}
    with emulated_bus(servos, config.bus.baud, plant=plant, record=False) as bus:
        ends = {}
        for angle in (-SPAN, SPAN):
            with bus.locked():
                for k in range(4):
                    hand.reach(k, angle, 0.05)
            time.sleep(0.3)
            ends[angle] = [bus.snapshot(j.id).registers["Present Position"] for j in config.joints]
    for k, j in enumerate(config.joints):
        low, high = sorted((ends[-SPAN][k], ends[SPAN][k]))
        calibration[j.name if k != 1 else f"motor{k}"] = {
            "id": j.id,
            "drive_mode": 0 if mounts[j.id].direction == 1 else 1,
            "homing_offset": offsets[j.id],
            "range_min": low,
            "range_max": high,
        }
    lerobot = tmp_path / "follower.json"
    lerobot.write_text(json.dumps(calibration, indent=4))
    return path, lerobot, servos, mounts


def test_import_reads_the_true_angles_without_touching_the_eeprom(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, lerobot, servos, mounts = _lerobot_file(tmp_path, 7)
    args = ["calibrate", "--import", str(lerobot), "--config", str(path), "--min-travel", "0.3"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith(f"wrote {path}: ")
    config = load_config(path)
    for joint in config.joints:
        assert joint.drive_mode == ("normal" if mounts[joint.id].direction == 1 else "reverse")
        assert joint.min == pytest.approx(-SPAN + 0.05, abs=TICK)
        assert joint.max == pytest.approx(SPAN - 0.05, abs=TICK)
    q = np.array([0.3, -0.4, 0.5, -0.2])
    plant = emulated_arm(config, physics=False, mounts=mounts)
    hand = plant.inner
    assert isinstance(hand, HandPlant)
    with emulated_bus(servos, config.bus.baud, plant=plant, record=False) as bus:
        with bus.locked():
            for k in range(4):
                hand.reach(k, float(q[k]), 0.05)
        time.sleep(0.3)
        with open_bus(config, bus.port, safe_state="torque_off") as servo_bus:
            read = servo_bus.read().position
            written = "; ".join(servo_bus.eeprom_changes)
    # opened without --configure: the servos' Drive Mode and Homing Offset are the file's
    assert "Drive Mode" not in written and "Homing Offset" not in written
    assert np.allclose(read, q, atol=TICK)


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        ("{not json", "not a LeRobot calibration JSON file"),
        ('{"joint1": {"id": 11}}', "expected the keys id, drive_mode"),
        (
            '{"joint1": {"id": 11, "drive_mode": 0, "homing_offset": 0, "range_min": 3000,'
            ' "range_max": 1000}}',
            "no motor for the joints joint2",
        ),
        ("[1, 2]", "expected an object of motors by name"),
    ],
    ids=["syntax", "keys", "missing-joints", "not-an-object"],
)
def test_a_bad_lerobot_file_is_one_line_exit_2_and_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, problem: str
) -> None:
    path = config_file(tmp_path, "desk4")
    bad = tmp_path / "calibration.json"
    bad.write_text(content)
    assert_refused(
        capsys, ["calibrate", "--import", str(bad), "--config", str(path)], path, bad, problem
    )


def test_a_range_no_servo_reads_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = config_file(tmp_path, "desk4")
    before = path.read_bytes()
    motor = {"drive_mode": 0, "homing_offset": 0, "range_min": 3000, "range_max": 1000}
    calibration = {f"joint{k}": {"id": 10 + k, **motor} for k in range(1, 5)}
    bad = tmp_path / "calibration.json"
    bad.write_text(json.dumps(calibration))
    assert main(["calibrate", "--import", str(bad), "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert "motor 'joint1': range_min 3000 and range_max 1000" in err and err.count("\n") == 1
    assert path.read_bytes() == before
