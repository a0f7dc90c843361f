"""``reachctl calibrate`` end to end on the emulator: servos mounted with random zero offsets
and directions behind the arm's MuJoCo scene (the twin), a scripted hand that moves the
torque-off joints through the steps, the real dynamixel SDK on a pty; then ``drive`` with the
calibrated configuration, measured where the twin's arm really is."""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from reachctl.controller.config.load import load_config
from reachctl.controller.model.kinematics import forward
from reachctl.controller.pipeline.bus import emulated_servos
from reachctl.controller.pipeline.calibration import MARGIN
from reachctl.controller.pipeline.emulated import emulated_arm
from reachctl.controller.sim.tolerances import Tolerances
from reachctl.hw.emulator.hand import HandPlant
from reachctl.hw.emulator.pty import emulated_bus
from sim_tests.cli.calibrate_helpers import (
    ANSWERS,
    assert_refused,
    calibration_tracks,
    ends,
    random_mounts,
)
from sim_tests.hw.bus_helpers import config_file, setups, torque_enabled
from sim_tests.hw.emulator.helpers import TORQUE_ENABLE, sdk_port

TARGET = (0.2, 0.05, 0.12)
TICK = 2 * np.pi / 4096
"""rad: the travel seen is read in whole ticks."""


def reachctl(*args: str) -> subprocess.Popen[str]:
    """``reachctl ARGS`` in a process of its own, its output piped."""
    return subprocess.Popen(
        [sys.executable, "-m", "reachctl", *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _untouched(before: str, after: str, keys: tuple[str, ...]) -> tuple[list[str], list[str]]:
    """The lines of both texts that are not ``key = ...`` lines for ``keys``."""

    def keep(text: str) -> list[str]:
        return [line for line in text.splitlines() if line.split(" = ")[0] not in keys]

    return keep(before), keep(after)


@pytest.mark.parametrize(
    ("seed", "reversed_joints"), [(3, ()), (11, ("joint1", "joint3"))], ids=["normal", "reverse"]
)
def test_calibration_recovers_random_mounts_and_drive_then_reaches(
    seed: int,
    reversed_joints: tuple[str, ...],
    tmp_path: Path,
) -> None:
    """Servos in Drive Mode reverse (as the configuration says) count against their turn; the
    zero found is still the encoder's tick at 0 rad."""
    path = config_file(tmp_path, "desk4", watchdog=0.5)
    text = path.read_text().replace('model = "desk4"', 'model = "desk4"   # the bundled arm')
    for name in reversed_joints:
        text = text.replace(f'name = "{name}"\n', f'name = "{name}"\ndrive_mode = "reverse"\n')
    path.write_text(text)
    answers = tmp_path / "answers.toml"
    answers.write_text(ANSWERS)
    config = load_config(path)
    assert [j.name for j in config.joints if j.drive_mode == "reverse"] == list(reversed_joints)
    mounts = random_mounts(config, seed)
    assert {m.direction for m in mounts.values()} == {1, -1}
    hold = calibration_tracks(config, start=1e5)  # the reference pose until calibrate is ready
    plant = emulated_arm(config, physics=True, mounts=mounts, tracks=hold)
    hand = plant.inner
    assert isinstance(hand, HandPlant)
    servos = emulated_servos(config)  # in the configuration's Drive Modes
    # the commands in processes of their own: this one's emulator thread keeps the GIL
    with emulated_bus(servos, config.bus.baud, plant=plant, record=False) as bus:
        child = reachctl(
            "calibrate", "--config", str(path), "--port", bus.port, "--answers", str(answers)
        )
        assert child.stdout is not None
        first = child.stdout.readline()
        with bus.locked():
            hand.tracks = dict(enumerate(calibration_tracks(config, origin=hand.time).values()))
        out, err = child.communicate(timeout=120)
        out = first + out
        assert child.returncode == 0, out + err
        calibrated = load_config(path)
        drive = reachctl(
            "drive",
            "--config",
            str(path),
            "--port",
            bus.port,
            *("--target", *map(str, TARGET), "--duration", "1.5", "--json"),
        )
        report, err = drive.communicate(timeout=120)
        code, result = drive.returncode, json.loads(report or "{}")
        with bus.locked():
            q = np.array([hand.observe(k).position for k in range(config.arm.dof)])
    for joint, new in zip(config.joints, calibrated.joints):
        assert (new.zero, new.direction) == (mounts[joint.id].zero, mounts[joint.id].direction)
    for k, new in enumerate(calibrated.joints):
        upper, lower = ends(config, k)
        assert new.min == pytest.approx(lower + MARGIN, abs=TICK)
        assert new.max == pytest.approx(upper - MARGIN, abs=TICK)
    lines = out.splitlines()
    assert lines[0].startswith("torque off on 4 servos (hold the arm)")
    assert any(line.startswith("joint1 ") and "→" in line for line in lines)
    assert lines[-1].startswith(f"wrote {path}: direction, max, min, zero of 4 joints")
    keys = ("zero", "direction", "min", "max")
    written = path.read_text()
    before, after = _untouched(text, written, keys)
    assert before == after and 'model = "desk4"   # the bundled arm' in after
    assert code == 0, (result, err)
    # where the arm is in the twin (the joints' true angles), not what the servos report
    reached = np.linalg.norm(forward(config.arm, q).pos - np.array(TARGET))
    assert reached <= Tolerances().pos
    assert result["final_pos_err"] <= Tolerances().pos


def _lines(child: subprocess.Popen[str]) -> queue.Queue[str]:
    """The child's stdout, line by line, read in a thread ("" at its end)."""
    lines: queue.Queue[str] = queue.Queue()

    def read() -> None:
        assert child.stdout is not None
        for line in child.stdout:
            lines.put(line)
        lines.put("")

    threading.Thread(target=read, daemon=True).start()
    return lines


def _prompt(lines: queue.Queue[str], timeout: float = 30.0) -> str | None:
    """The lines up to the next one that asks for Enter (None: the output ended first);
    queue.Empty after ``timeout`` s."""
    text = ""
    while "Press Enter" not in text:
        line = lines.get(timeout=timeout)
        if not line:
            return None
        text += line
    return text


def _stderr_at_end(child: subprocess.Popen[str]) -> str:
    """All the child's stderr, once it has ended (within 30 s)."""
    err = child.stderr.read() if child.stderr else ""
    child.wait(timeout=30)
    return err


def test_a_joint_that_did_not_move_is_refused_interactively(tmp_path: Path) -> None:
    """Enter pressed on stdin at each prompt while the hand leaves joint3 where it is."""
    path = config_file(tmp_path, "desk4")
    before = path.read_bytes()
    config = load_config(path)
    mounts = random_mounts(config, 5)
    plant = emulated_arm(config, physics=False, mounts=mounts)
    hand = plant.inner
    assert isinstance(hand, HandPlant)
    with emulated_bus(setups(config), config.bus.baud, plant=plant, record=False) as bus:
        child = reachctl("calibrate", "--config", str(path), "--port", bus.port)
        assert child.stdin is not None and child.stdout is not None
        lines = _lines(child)
        try:
            prompts = []
            for k, end in [(-1, 0)] + [(k, e) for k in range(4) for e in (1, -1)]:
                prompt = _prompt(lines)
                if prompt is None:
                    break
                prompts.append(prompt)
                with bus.locked():
                    if k < 0:
                        for j in range(4):
                            hand.reach(j, float(config.arm.home[j]), 0.3)
                    elif k != 2:
                        hand.reach(k, ends(config, k)[0 if end == 1 else 1], 0.3)
                time.sleep(0.6)
                child.stdin.write("\n")
                child.stdin.flush()
            err = _stderr_at_end(child)
        finally:
            child.kill()
        torque = torque_enabled(bus, config)
    assert child.returncode == 2, err
    errors = [line for line in err.splitlines() if "error" in line]
    assert errors == err.splitlines()[-1:], err  # one line, the last
    assert errors[0].startswith("reachctl calibrate: error: joint 'joint3' did not move")
    assert "Joint 3/4 joint3: turn it the positive way" in prompts[5]
    assert len(prompts) == 7  # refused once joint3 had been asked for both ends
    assert path.read_bytes() == before
    assert torque == [0, 0, 0, 0]


def test_a_signal_while_waiting_leaves_the_servos_torque_off(tmp_path: Path) -> None:
    """Torque was on (another program held the arm); calibrate lets go, and Ctrl-C at the first
    prompt ends it with the servos still torque off and nothing written."""
    path = config_file(tmp_path, "desk4")
    before = path.read_bytes()
    config = load_config(path)
    plant = emulated_arm(config, physics=False)
    with emulated_bus(setups(config), config.bus.baud, plant=plant, record=False) as bus:
        with sdk_port(bus) as (handler, ph):
            for j in config.joints:
                assert ph.write1ByteTxRx(handler, j.id, TORQUE_ENABLE, 1)[:2] == (0, 0)
        child = reachctl("calibrate", "--config", str(path), "--port", bus.port)
        try:
            assert _prompt(_lines(child)) is not None
            child.send_signal(signal.SIGINT)
            err = _stderr_at_end(child)
        finally:
            child.kill()
        torque = torque_enabled(bus, config)
    assert child.returncode == 130, err
    assert err.splitlines()[-1] == "reachctl calibrate: interrupted"
    assert torque == [0, 0, 0, 0]
    assert path.read_bytes() == before


@pytest.mark.parametrize(
    ("answers", "problem"),
    [
        ("stil = 0.3\n", "top: unknown key 'stil' (allowed: wait, still, timeout, [[step]])"),
        ("[[step]]\nwait = -1\n", "step[0].wait: must be seconds 0..1e4, got -1"),
        ("still = [\n", "cannot read the answers"),
    ],
)
def test_a_bad_answers_file_is_one_line_before_any_servo_is_touched(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], answers: str, problem: str
) -> None:
    path = config_file(tmp_path, "desk4")
    bad = tmp_path / "answers.toml"
    bad.write_text(answers)
    # no emulator on this port: the answers are refused before the bus is opened
    args = ["calibrate", "--config", str(path), "--port", "/dev/null/none", "--answers", str(bad)]
    assert_refused(capsys, args, path, bad, problem)
