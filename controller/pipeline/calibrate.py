"""The calibration session on the bus: torque off, then the steps a person follows, each
confirmed, while every joint's angle is sampled (pipeline.calibration derives the result).

Steps: the model's reference pose (its ``home`` keyframe, else zero); then, joint by joint in
chain order, its positive end and its negative end. Between two confirmations a Watch reads
the joints every ``period`` s in a thread of its own and keeps the latest angles and, per
joint, the least and greatest seen, so that nothing a person does between prompts is missed.
A confirmation is a callable that shows the step and returns once it is done (the CLI's asks
for Enter; ``scripted`` follows an answers file). The servos are
left torque off, also on an error or a signal (the bus's safe state). Radians.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from reachctl.controller.config.schema import ArmConfig
from reachctl.controller.errors import InputError
from reachctl.controller.pipeline.calibration import MOVED, JointMoves
from reachctl.hw.driver.bus import DynamixelBus

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PERIOD = 0.02
"""Seconds between two readings of the joints while waiting for a confirmation."""
STILL = 0.003
"""rad: joints that stay within this of where they were are holding still."""
ANSWER_KEYS = ("wait", "still", "timeout")


@dataclass(frozen=True)
class Step:
    """One thing a person is asked to do: hold the reference pose (``joint`` -1), or turn one
    joint (its chain index) to one end of its travel (``end`` +1 positive, -1 negative)."""

    joint: int = -1
    end: int = 0
    axis: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """The joint's axis, world frame at the reference pose (right-handed: positive)."""
    limit: float = 0.0
    """rad: the model's limit at that end."""


def steps(config: ArmConfig) -> list[Step]:
    """The reference pose (the model's home), then each joint's positive and negative end."""
    arm = config.arm
    data = mujoco.MjData(arm.model)
    data.qpos[:] = arm.qpos(arm.home)
    mujoco.mj_kinematics(arm.model, data)
    out = [Step()]
    for k in range(arm.dof):
        x, y, z = (float(v) for v in data.xaxis[arm.model.dof_jntid[arm.dof_adr[k]]])
        out.append(Step(k, 1, (x, y, z), float(arm.upper[k])))
        out.append(Step(k, -1, (x, y, z), float(arm.lower[k])))
    return out


class Watch:
    """The joints' angles, read in a thread of its own until ``stop``; see the module docstring."""

    def __init__(self, bus: DynamixelBus, period: float = PERIOD) -> None:
        self._bus = bus
        self.period = period
        """Seconds between two readings."""
        self._lock = threading.Lock()
        self._error: BaseException | None = None
        self.latest = bus.read().position
        self.low = self.latest.copy()
        self.high = self.latest.copy()
        self.readings = 1
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="calibration watch", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            try:
                q = self._bus.read().position
            except BaseException as exc:
                self._error = exc
                return
            with self._lock:
                self.latest = q
                self.low = np.minimum(self.low, q)
                self.high = np.maximum(self.high, q)
                self.readings += 1

    def now(self) -> tuple[np.ndarray, int]:
        """The latest angles (rad) and how many readings there were; re-raises the thread's
        bus error."""
        if self._error is not None:
            raise self._error
        with self._lock:
            return self.latest.copy(), self.readings

    def extremes(self, k: int) -> tuple[float, float]:
        """The least and greatest angle (rad) of joint ``k`` since the last reset."""
        with self._lock:
            return float(self.low[k]), float(self.high[k])

    def reset(self) -> None:
        """Start the least and greatest angles afresh from the latest."""
        with self._lock:
            self.low, self.high = self.latest.copy(), self.latest.copy()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()
        if self._error is not None:
            raise self._error


Confirm = Callable[[Step, Watch], None]
"""Returns once the person has done ``step`` (or raises to stop the session)."""


@dataclass(frozen=True)
class Answer:
    """How a script confirms one step: after ``wait`` s, or once the step's joint has moved
    (more than pipeline.calibration.MOVED from the pose of the previous step; at the reference
    pose no move is needed) and then the arm held still for ``still`` s; in any case after
    ``timeout`` s."""

    wait: float | None = None
    still: float = 0.5
    timeout: float = 30.0


def _answer(path: Path, where: str, table: Any, default: Answer) -> Answer:
    if not isinstance(table, dict):
        raise InputError(f"{path}: {where}: expected a table of {', '.join(ANSWER_KEYS)}")
    unknown = sorted(set(table) - set(ANSWER_KEYS))
    if unknown:
        allowed = ", ".join((*ANSWER_KEYS, "[[step]]" if where == "top" else ""))
        raise InputError(
            f"{path}: {where}: unknown key {unknown[0]!r} (allowed: {allowed.strip(', ')})"
        )
    values = {**default.__dict__, **table}
    for key in ANSWER_KEYS:
        value = values[key]
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1e4
        ):
            raise InputError(f"{path}: {where}.{key}: must be seconds 0..1e4, got {value!r}")
    return Answer(values["wait"], float(values["still"]), float(values["timeout"]))


def load_answers(path: Path) -> tuple[Answer, list[Answer]]:
    """(the default Answer, one per step in order) from an answers file (TOML: ``wait``,
    ``still``, ``timeout`` at the top as defaults, ``[[step]]`` tables overriding them)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot read the answers: {exc}") from None
    per_step = data.pop("step", [])
    default = _answer(path, "top", data, Answer())
    if not isinstance(per_step, list):
        raise InputError(f"{path}: step: expected [[step]] tables")
    return default, [_answer(path, f"step[{i}]", t, default) for i, t in enumerate(per_step)]


def _moved_and_still(watch: Watch, start: np.ndarray, answer: Answer, joint: int) -> None:
    """Return once ``joint`` (-1: none) has moved from ``start`` and the arm then held still
    for ``answer.still`` s, judged on fresh readings (at least half those the Watch's period
    makes in that time: a late reading never passes for a still arm); or at the timeout."""
    deadline = time.monotonic() + answer.timeout
    moved = joint < 0
    fresh = max(2, round(0.5 * answer.still / watch.period))
    anchor, count = watch.now()
    anchor_time = time.monotonic()
    while time.monotonic() < deadline:
        time.sleep(watch.period)
        q, readings = watch.now()
        moved = moved or bool(abs(q[joint] - start[joint]) > MOVED)
        if np.max(np.abs(q - anchor)) > STILL or not moved:
            anchor, count, anchor_time = q, readings, time.monotonic()
        elif time.monotonic() - anchor_time >= answer.still and readings - count >= fresh:
            return


def scripted(path: Path) -> Confirm:
    """A Confirm that answers each step as the answers file at ``path`` says (load_answers)."""
    default, answers = load_answers(path)
    done = [0]
    last: list[np.ndarray] = []

    def confirm(step: Step, watch: Watch) -> None:
        answer = answers[done[0]] if done[0] < len(answers) else default
        start = last[0] if last else watch.now()[0]
        if answer.wait is not None:
            time.sleep(answer.wait)
        else:
            _moved_and_still(watch, start, answer, step.joint)
        last[:] = [watch.now()[0]]
        done[0] += 1

    return confirm


def run_session(
    bus: DynamixelBus,
    config: ArmConfig,
    confirm: Confirm,
    check: Callable[[int, float, JointMoves], object] | None = None,
    period: float = PERIOD,
) -> tuple[np.ndarray, list[JointMoves]]:
    """Torque off, then every step confirmed: (the angles at the reference pose, what each
    joint read), rad under the configuration as it was. ``check(k, reading, moves)`` is called
    once joint ``k`` has been moved (to refuse it at once)."""
    bus.torque_off()
    watch = Watch(bus, period)
    try:
        plan = steps(config)
        confirm(plan[0], watch)
        reference = watch.now()[0]
        ends: dict[tuple[int, int], float] = {}
        moves = []
        for step in plan[1:]:
            k = step.joint
            if step.end == 1:
                watch.reset()
            confirm(step, watch)
            ends[k, step.end] = float(watch.now()[0][k])
            if step.end == -1:
                moves.append(JointMoves(ends[k, 1], ends[k, -1], *watch.extremes(k)))
                if check is not None:
                    check(k, float(reference[k]), moves[-1])
    finally:
        watch.stop()
    return reference, moves
