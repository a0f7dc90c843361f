"""The kernel's joint-turn cos and sin against the C library's (numpy's), over wide ranges, at
the quadrant boundaries and beyond the reduced range."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from reachctl.controller.ik.kernel.trig import LARGE, PIO2_1, PIO2_2, PIO2_3, joint_turns
from reachctl.controller.ik.packed import JOINT_COLUMNS, Q_REF


@numba.njit(cache=False)
def _turns(angles: np.ndarray, width: int, cs: np.ndarray, sn: np.ndarray) -> None:
    """cos and sin of ``angles`` by joint_turns on chains of ``width`` joints (Q_REF 0.25)."""
    joints = np.zeros((width, JOINT_COLUMNS))
    joints[:, Q_REF] = 0.25
    c, s = np.zeros(width), np.zeros(width)
    for at in range(0, angles.shape[0], width):
        joint_turns(joints, angles[at : at + width] + 0.25, 0, c, s)
        cs[at : at + width] = c
        sn[at : at + width] = s


def _both(angles: np.ndarray, width: int = 6) -> tuple[np.ndarray, np.ndarray]:
    cs, sn = np.zeros_like(angles), np.zeros_like(angles)
    _turns(angles, width, cs, sn)
    return cs, sn


@pytest.mark.parametrize("span", [7.0, 100.0, LARGE])
def test_cos_and_sin_are_the_c_librarys(span: float) -> None:
    angles = np.random.default_rng(0).uniform(-span, span, 600_000)
    angles = (angles + 0.25) - 0.25  # what the kernel sees after its offset
    cs, sn = _both(angles)
    assert np.abs(cs - np.cos(angles)).max() <= 4.5e-16
    assert np.abs(sn - np.sin(angles)).max() <= 4.5e-16


def test_quadrant_boundaries_are_the_c_librarys() -> None:
    # Each multiple of π/4 up to ±20,000 rad and one ulp either side: the reduction's choice of
    # quadrant flips there.
    base = np.arange(-25_000, 25_000) * (np.pi / 4)
    angles = np.concatenate([base, np.nextafter(base, np.inf), np.nextafter(base, -np.inf)])
    angles = (angles + 0.25) - 0.25
    cs, sn = _both(angles)
    assert np.abs(cs - np.cos(angles)).max() <= 4.5e-16
    assert np.abs(sn - np.sin(angles)).max() <= 4.5e-16


def test_a_chain_beyond_the_reduced_range_uses_the_c_library() -> None:
    angles = np.array([0.5, -1.0, 3.0 * LARGE, 2.0, 1e12, -7.0])
    cs, sn = _both(angles)
    angles = (angles + 0.25) - 0.25
    assert np.abs(cs - np.cos(angles)).max() <= 4.5e-16
    assert np.abs(sn - np.sin(angles)).max() <= 4.5e-16


def test_the_parts_of_half_pi_carry_33_bits_and_sum_to_it() -> None:
    for part in (PIO2_1, PIO2_2):
        mantissa = int(np.float64(part).hex().split(".")[1].split("p")[0], 16)
        assert mantissa & ((1 << 20) - 1) == 0  # the low 20 of 52 bits are zero
    assert np.pi / 2 == PIO2_1 + PIO2_2 + PIO2_3
