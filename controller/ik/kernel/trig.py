"""cos and sin of the joint turns of forward kinematics, compiled, all of a chain's at once.

Each angle is reduced by its nearest multiple k of π/2 in three parts (Cody and Waite: the first
two parts carry 33 bits, so that k times them is exact for |k| < 2²⁰), then fdlibm's minimax
polynomials on [-π/4, π/4] (error below 2⁻⁵⁸ relative) are swapped and signed by k's quadrant,
without branches: the loop runs in SIMD lanes. The results are within about an ulp of the C
library's, at about half the cost of its sincos calls, which run one joint at a time. A chain
with an angle beyond LARGE goes to the C library.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from reachctl.controller.ik.packed import Q_REF

PIO2_1 = 1.57079632673412561417e00
"""π/2 to its first 33 bits."""
PIO2_2 = 6.07710050630396597660e-11
"""The next 33 bits of π/2."""
PIO2_3 = 2.02226624871116645580e-21
"""The rest of π/2 to double precision."""
TWO_OVER_PI = 6.36619772367581382433e-01
LARGE = 1e5
"""Largest |angle| (rad) reduced here."""
SIN = (
    -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
    2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10,
)  # fmt: skip
"""sin r = r + r³(S1 + r²(S2 + ... + r² S6)) on [-π/4, π/4]."""
COS = (
    4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
    -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11,
)  # fmt: skip
"""cos r = 1 - r²/2 + r⁴(C1 + r²(C2 + ... + r² C6)) on [-π/4, π/4]."""


@numba.njit(cache=True, inline="always")
def _reduced(cs: np.ndarray, sn: np.ndarray, start: int, n: int) -> None:
    """cs[k], sn[k] = cos, sin of cs[k] for k in [start, n), |cs[k]| <= LARGE."""
    s1, s2, s3, s4, s5, s6 = SIN
    c1, c2, c3, c4, c5, c6 = COS
    for k in range(start, n):
        t = cs[k]
        turns = np.floor(t * TWO_OVER_PI + 0.5)
        r = ((t - turns * PIO2_1) - turns * PIO2_2) - turns * PIO2_3
        z = r * r
        s = r + r * z * (s1 + z * (s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)))))
        c = 1.0 - 0.5 * z + z * z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))))
        quadrant = turns - 4.0 * np.floor(0.25 * turns)
        odd = quadrant == 1.0 or quadrant == 3.0
        sine, cosine = c if odd else s, s if odd else c
        sn[k] = -sine if quadrant >= 2.0 else sine
        cs[k] = -cosine if quadrant == 1.0 or quadrant == 2.0 else cosine


@numba.njit(cache=True, inline="always")
def joint_turns(
    joints: np.ndarray, q: np.ndarray, start: int, cs: np.ndarray, sn: np.ndarray
) -> None:
    """cs[k], sn[k] = cos, sin of q[k] - joints[k, Q_REF] (rad) for the joints from ``start``
    on (a slide's entries are computed and not used)."""
    n = q.shape[0]
    largest = 0.0
    for k in range(start, n):
        t = q[k] - joints[k, Q_REF]
        cs[k] = t
        largest = max(largest, abs(t))
    if largest <= LARGE:
        _reduced(cs, sn, start, n)
        return
    for k in range(start, n):
        t = cs[k]
        cs[k], sn[k] = math.cos(t), math.sin(t)
