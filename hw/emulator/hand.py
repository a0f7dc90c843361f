"""A scripted hand that moves torque-off servos, as a person calibrating an arm does.

The hand holds a joint along a track: keyframes (time, angle), times in seconds since the
plant started (the bus's start), angles in the inner plant's frame (radians of the joint as
the model has it, under a MountedPlant). Between keyframes it moves the joint at constant
speed; from the first keyframe to the last it holds the joint, then lets go. It only moves a
joint whose servo has torque off (Actuation.OFF): a powered servo wins over the hand.

HandPlant wraps a plant that can be back-driven (BackDrivable: after each step the hand puts
the joint where its track says, with the track's speed). ``reachctl sim-servo --hand FILE``
reads the tracks from ``[[servo]]`` tables (hw.emulator.servo_files) with ``id`` and
``moves = [[t, angle], ...]``; ``reach`` starts a move from where a joint is, for tests that
move the hand as they go.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

from reachctl.hw.emulator.plant import Actuation, JointCommand, JointState
from reachctl.hw.emulator.servo_files import ServoFileError, number, read_servo_entries


@runtime_checkable
class BackDrivable(Protocol):
    """A plant whose joints a hand can move (hw.emulator.plant.Plant, plus back_drive)."""

    def step(self, dt: float, commands: Sequence[JointCommand]) -> None: ...

    def observe(self, joint: int) -> JointState: ...

    def back_drive(self, joint: int, position: float, velocity: float) -> None:
        """Put ``joint`` at ``position`` (rad), moving at ``velocity`` (rad/s), at once."""
        ...


@dataclass(frozen=True)
class Track:
    """Keyframes (s, rad) in time order: where the hand holds one joint."""

    times: tuple[float, ...]
    angles: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.times or len(self.times) != len(self.angles):
            raise ServoFileError("a track needs keyframes, each a time and an angle")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ServoFileError(f"track times must increase, got {list(self.times)}")

    def at(self, t: float) -> tuple[float, float] | None:
        """(angle, speed) at ``t``, or None when the hand does not hold the joint."""
        times, angles = self.times, self.angles
        if not times[0] <= t <= times[-1]:
            return None
        i = min(bisect.bisect_right(times, t), len(times) - 1)
        if i == 0:
            return angles[0], 0.0
        t0, t1, a0, a1 = times[i - 1], times[i], angles[i - 1], angles[i]
        if math.isinf(t1):
            return a0, 0.0
        speed = (a1 - a0) / (t1 - t0)
        return a0 + speed * (t - t0), speed


class HandPlant:
    """``inner`` with a hand holding the joints of ``tracks`` (joint index -> Track)."""

    def __init__(self, inner: BackDrivable, tracks: Mapping[int, Track] | None = None) -> None:
        if not isinstance(inner, BackDrivable):
            raise TypeError(f"{type(inner).__name__} cannot be moved by a hand (no back_drive)")
        self.inner = inner
        self.tracks: dict[int, Track] = dict(tracks or {})
        self.time = 0.0
        """Seconds the plant has been stepped."""

    def step(self, dt: float, commands: Sequence[JointCommand]) -> None:
        self.inner.step(dt, commands)
        self.time += dt
        for joint, track in self.tracks.items():
            held = track.at(self.time)
            if held is not None and commands[joint].actuation is Actuation.OFF:
                self.inner.back_drive(joint, *held)

    def observe(self, joint: int) -> JointState:
        return self.inner.observe(joint)

    def reach(self, joint: int, angle: float, duration: float, hold: float = math.inf) -> None:
        """Move ``joint`` from where it is now to ``angle`` (rad) in ``duration`` s, then hold
        it there ``hold`` s (by default until the track is replaced)."""
        now = self.time
        start = self.inner.observe(joint).position
        self.tracks[joint] = Track(
            (now, now + max(duration, 1e-6), now + max(duration, 1e-6) + hold),
            (start, angle, angle),
        )


def load_tracks(path: str | Path) -> dict[int, Track]:
    """Servo ID -> its Track, from a ``--hand`` file; ServoFileError for a mistake."""
    tracks = {}
    for dxl_id, entry in read_servo_entries(path, ("moves",)).items():
        where = f"{path}: servo {dxl_id}: moves"
        moves = entry.get("moves")
        if not isinstance(moves, list) or not moves:
            raise ServoFileError(f"{where}: must be a list of [time, angle] pairs")
        pairs = []
        for k, move in enumerate(moves):
            if not isinstance(move, list) or len(move) != 2:
                raise ServoFileError(f"{where}[{k}]: must be [time, angle], got {move!r}")
            pairs.append((number(move[0], f"{where}[{k}]"), number(move[1], f"{where}[{k}]")))
        try:
            tracks[dxl_id] = Track(tuple(t for t, _ in pairs), tuple(a for _, a in pairs))
        except ServoFileError as exc:
            raise ServoFileError(f"{where}: {exc}") from None
    return tracks
