"""Values derived from an arm once and kept with it: ``per_arm``."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar, cast

from reachctl.controller.model.arm import Arm

_T = TypeVar("_T")


def per_arm(build: Callable[[Arm], _T]) -> Callable[[Arm], _T]:
    """``build`` memoised per arm: the value is made on first use and kept in ``arm.memo``."""

    def get(arm: Arm) -> _T:
        value = arm.memo.get(build)
        if value is None:
            value = arm.memo[build] = build(arm)
        return cast(_T, value)

    get.__doc__ = build.__doc__
    return get
