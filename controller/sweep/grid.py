"""A regular grid of points in the world frame, metres: three axes, each START:STOP:STEP
(both ends included when STOP lies on a step) or a single value. Point i of the grid is the
i-th in C order (x slowest, z fastest), so any range of points is cheap to make anywhere."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reachctl.controller.errors import InputError

MAX_POINTS = 5_000_000
_SLACK = 1e-9


@dataclass(frozen=True)
class Axis:
    """Values start, start + step, ... up to stop (m)."""

    start: float
    stop: float
    step: float

    @property
    def count(self) -> int:
        if self.step == 0.0:
            return 1
        return math.floor((self.stop - self.start) / self.step + _SLACK) + 1

    def values(self) -> np.ndarray:
        return self.start + self.step * np.arange(self.count)


def parse_axis(text: str, name: str) -> Axis:
    """``X0:X1:DX`` or ``X``; InputError naming the axis and what is allowed."""
    parts = text.split(":")
    allowed = f"--grid {name}: expected START:STOP:STEP or one value (m), got {text!r}"
    if len(parts) not in (1, 3):
        raise InputError(allowed)
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(allowed) from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"--grid {name}: values must be finite, got {text!r}")
    if len(values) == 1:
        return Axis(values[0], values[0], 0.0)
    start, stop, step = values
    if step <= 0:
        raise InputError(f"--grid {name}: STEP must be positive, got {step:g}")
    if stop < start:
        raise InputError(f"--grid {name}: STOP {stop:g} is below START {start:g}")
    return Axis(start, stop, step)


@dataclass(frozen=True)
class Grid:
    x: Axis
    y: Axis
    z: Axis

    @staticmethod
    def parse(texts: list[str] | tuple[str, ...]) -> Grid:
        if len(texts) != 3:
            raise InputError(f"--grid: expected three axes X Y Z, got {len(texts)}")
        grid = Grid(*(parse_axis(t, n) for t, n in zip(texts, "xyz")))
        if grid.size > MAX_POINTS:
            raise InputError(
                f"--grid: {grid.size} points, more than {MAX_POINTS}; take a coarser step"
            )
        return grid

    @property
    def axes(self) -> tuple[Axis, Axis, Axis]:
        return self.x, self.y, self.z

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.x.count, self.y.count, self.z.count

    @property
    def size(self) -> int:
        return self.x.count * self.y.count * self.z.count

    def points(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Points ``start`` to ``stop`` (default all), (M, 3) m."""
        index = np.arange(start, self.size if stop is None else stop)
        i, j, k = np.unravel_index(index, self.shape)
        return np.stack([self.x.values()[i], self.y.values()[j], self.z.values()[k]], axis=1)
