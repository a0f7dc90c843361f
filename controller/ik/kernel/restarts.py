"""Where a compiled solve restarts: the atlas entries nearest the target, then uniform draws.

The atlas (:mod:`ik.atlas`, packed as rows of q, position, quaternion) is ranked by the same
pose distance as ``Atlas.nearest``: |p - t|² + ROT_WEIGHT (1 - (quat·target quat)²). Uniform
draws within each joint's span come from splitmix64, seeded per solve (results repeat).
"""

from __future__ import annotations

import numba
import numpy as np

from reachctl.controller.ik.atlas import ROT_WEIGHT
from reachctl.controller.ik.packed import SPAN_LOWER, SPAN_UPPER

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@numba.njit(cache=True)
def mix(x: np.uint64) -> np.uint64:
    """splitmix64's output function of state ``x``."""
    z = x
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@numba.njit(cache=True)
def uniform(joints: np.ndarray, state: np.ndarray, out: np.ndarray) -> None:
    """A configuration drawn uniformly within the joints' spans into ``out``; ``state`` (1,)
    uint64 is advanced."""
    for k in range(out.shape[0]):
        state[0] = state[0] + _GOLDEN
        u = np.float64(mix(state[0]) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
        lo, hi = joints[k, SPAN_LOWER], joints[k, SPAN_UPPER]
        out[k] = lo + u * (hi - lo)


@numba.njit(cache=True)
def nearest(
    atlas: np.ndarray, tp: np.ndarray, tq: np.ndarray, full: bool, dist: np.ndarray,
    near: np.ndarray, count: int,
) -> int:  # fmt: skip
    """The indices (as floats) of the ``count`` atlas entries nearest the target into
    ``near``, nearest first; returns how many (at most the atlas's size)."""
    n = atlas.shape[1] - 7
    size = atlas.shape[0]
    for i in range(size):
        dx, dy, dz = atlas[i, n] - tp[0], atlas[i, n + 1] - tp[1], atlas[i, n + 2] - tp[2]
        d = dx * dx + dy * dy + dz * dz
        if full:
            c = atlas[i, n + 3] * tq[0] + atlas[i, n + 4] * tq[1]
            c += atlas[i, n + 5] * tq[2] + atlas[i, n + 6] * tq[3]
            d += ROT_WEIGHT * (1.0 - c * c)
        dist[i] = d
    taken = min(count, size)
    for k in range(taken):  # insertion into the sorted prefix of the smallest
        near[k] = -1.0
    filled = 0
    for i in range(size):
        d = dist[i]
        if filled == taken and d >= dist[int(near[taken - 1])]:
            continue
        at = filled if filled < taken else taken - 1
        while at > 0 and dist[int(near[at - 1])] > d:
            if at < taken:
                near[at] = near[at - 1]
            at -= 1
        near[at] = i
        if filled < taken:
            filled += 1
    return taken
