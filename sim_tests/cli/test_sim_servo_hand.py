"""``reachctl sim-servo --mount FILE --hand FILE``: servos mounted as a file says, moved by a
scripted hand, in a process of their own (the twin with --physics, else the kinematic plant)."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim_tests.cli.test_sim_servo_cli import start
from sim_tests.conftest import ROOT
from sim_tests.hw.bus_helpers import sim_servo
from sim_tests.hw.emulator.helpers import PRESENT_POSITION, sdk_port, signed

RAD = 2 * math.pi / 4096
MOUNT = "[[servo]]\nid = 11\nzero = 1500\ndirection = -1\n[[servo]]\nid = 12\nzero = 2600\n"
HAND = "[[servo]]\nid = 11\nmoves = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.8], [1e5, 0.8]]\n"


@pytest.mark.parametrize("physics", [False, True], ids=["kinematic", "twin"])
def test_the_hand_moves_the_mounted_servos(tmp_path: Path, physics: bool) -> None:
    (tmp_path / "mount.toml").write_text(MOUNT)
    (tmp_path / "hand.toml").write_text(HAND)
    flags = ["--mount", str(tmp_path / "mount.toml"), "--hand", str(tmp_path / "hand.toml")]
    config = ROOT / "config" / "desk4.toml"
    context = sim_servo(config, *flags) if physics else _kinematic(config, *flags)
    with context as port, sdk_port(port) as (handler, ph):
        deadline = time.monotonic() + 20
        while True:
            value, comm, _ = ph.read4ByteTxRx(handler, 11, PRESENT_POSITION)
            if comm == 0 and signed(value) == round(1500 - 0.8 / RAD):
                break
            assert time.monotonic() < deadline, signed(value)
            time.sleep(0.1)
        value, comm, _ = ph.read4ByteTxRx(handler, 12, PRESENT_POSITION)
    # joint2 is not in the hand: the twin's arm rests at home (-1 rad) less a little sag; the
    # kinematic plant starts every servo at its middle tick
    expected = 2600 - 1.0 / RAD if physics else 2048
    assert comm == 0 and abs(signed(value) - expected) <= (30 if physics else 0)


class _kinematic:
    """``reachctl sim-servo FLAGS`` (no --physics) for the block; the pty path."""

    def __init__(self, config: Path, *flags: str) -> None:
        self.child = start("--config", str(config), *flags)

    def __enter__(self) -> str:
        assert self.child.stdout is not None
        port = self.child.stdout.readline().strip()
        assert port, self.child.communicate(timeout=10)
        return port

    def __exit__(self, *_: object) -> None:
        self.child.terminate()
        self.child.wait(timeout=10)


def test_a_bad_hand_file_is_one_line_and_exit_2(tmp_path: Path) -> None:
    (tmp_path / "hand.toml").write_text("[[servo]]\nid = 99\nmoves = [[0, 0.0]]\n")
    child = subprocess.run(
        [
            sys.executable,
            "-m",
            "reachctl",
            "sim-servo",
            "--config",
            str(ROOT / "config" / "desk4.toml"),
            "--hand",
            str(tmp_path / "hand.toml"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert child.returncode == 2
    assert child.stderr.count("\n") == 1
    assert "--hand: servo 99 is no joint's" in child.stderr
