"""Shared by the calibration tests: servos mounted at random, and the hand's script that walks
an arm through ``reachctl calibrate``'s steps (the reference pose, then each joint to its
positive and its negative end), and the check that a bad file is refused."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from reachctl.controller.cli.main import main
from reachctl.controller.config.schema import ArmConfig
from reachctl.hw.emulator.hand import Track
from reachctl.hw.emulator.mounting import Mount

START = 4.0
"""Seconds the hand holds the reference pose before the first joint moves."""
MOVE = 0.5
"""Seconds of each move."""
DWELL = 1.0
"""Seconds the hand holds each end."""
INSIDE = 0.03
"""rad: how far inside the model's limits the hand stops (the arm's end stops)."""


def assert_refused(
    capsys: pytest.CaptureFixture[str], argv: list[str], config: Path, bad: Path, problem: str
) -> None:
    """``reachctl ARGV`` exits 2 with one line that names ``bad`` and says ``problem``, and
    leaves the configuration file ``config`` as it was."""
    before = config.read_bytes()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and problem in err and str(bad) in err
    assert config.read_bytes() == before


def random_mounts(config: ArmConfig, seed: int) -> dict[int, Mount]:
    """Servo ID -> a Mount with a random zero (the joint's range still within one turn) and a
    random direction."""
    rng = np.random.default_rng(seed)
    mounts = {}
    for k, joint in enumerate(config.joints):
        rad = joint.spec.rad_per_tick
        reach = max(abs(config.arm.lower[k]), abs(config.arm.upper[k])) / rad
        low, high = math.ceil(reach) + 1, 4095 - math.ceil(reach) - 1
        mounts[joint.id] = Mount(int(rng.integers(low, high + 1)), int(rng.choice([-1, 1])))
    return mounts


def ends(config: ArmConfig, k: int) -> tuple[float, float]:
    """Where the hand takes joint ``k``: just inside the model's upper and lower limits."""
    return float(config.arm.upper[k]) - INSIDE, float(config.arm.lower[k]) + INSIDE


def calibration_tracks(
    config: ArmConfig, skip: int | None = None, origin: float = 0.0, start: float = START
) -> dict[int, Track]:
    """Servo ID -> the hand's track through calibrate's steps from ``origin`` (s, hand time)
    on, the first joint moving ``start`` s later, every joint held at the reference pose when
    not being moved (joint ``skip`` is never moved)."""
    home = config.arm.home
    tracks = {}
    step = 2 * MOVE + 2 * DWELL
    for k in range(config.arm.dof):
        t0 = origin + start + k * step
        upper, lower = ends(config, k)
        if k == skip:
            keys = [(origin, home[k]), (1e6, home[k])]
        else:
            keys = [
                (origin, home[k]),
                (t0, home[k]),
                (t0 + MOVE, upper),
                (t0 + MOVE + DWELL, upper),
                (t0 + 2 * MOVE + DWELL, lower),
                (t0 + 2 * MOVE + 2 * DWELL, lower),
                (t0 + 3 * MOVE + 2 * DWELL, home[k]),
                (1e6, home[k]),
            ]
        tracks[config.joints[k].id] = Track(
            tuple(t for t, _ in keys), tuple(float(q) for _, q in keys)
        )
    return tracks


ANSWERS = """\
# Confirm each step once the arm has moved and held still for 0.3 s.
still = 0.3
timeout = 20.0
"""
