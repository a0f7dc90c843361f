"""The restart atlas: configurations within the limits with their end-effector poses.

A descent that stalls is better restarted from a configuration whose end effector already lies
near the target than from a uniform draw: near-limit solutions (an elbow close to its stop, a
wrist centre near the base axis) have small basins that uniform draws rarely hit, while a
configuration with a nearby pose is often in them. ``atlas(arm)`` draws ATLAS_SIZE
configurations once per arm (a fixed seed, so solves repeat); the compiled solvers rank them by
the pose distance |p - t|² + ROT_WEIGHT·(1 - (quat·target quat)²) (the position alone for a
target without orientation) and restart from the nearest first (:mod:`ik.kernel.restarts`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reachctl.controller.ik.memo import per_arm
from reachctl.controller.model.arm import Arm
from reachctl.controller.model.kinematics import forward_batch

ATLAS_SIZE = 4096
"""Configurations in an arm's atlas."""
ROT_WEIGHT = 0.05
"""Weight (m²) of the orientation term 1 - (quat·target quat)² in the pose distance."""
ATLAS_SEED = 0x9E3779B97F4A7C15
"""Seed of the draws (a constant unlike the small seeds of tests and benchmarks)."""


@dataclass(frozen=True, eq=False)
class Atlas:
    """Configurations (N, dof) drawn uniformly within the limits (±π for unlimited hinges), with
    their end-effector positions (N, 3) (world frame, m) and orientations (N, 4) (w, x, y, z)."""

    q: np.ndarray
    pos: np.ndarray
    quat: np.ndarray


def _build(arm: Arm) -> Atlas:
    lower, upper = arm.span
    q = np.random.default_rng(ATLAS_SEED).uniform(lower, upper, (ATLAS_SIZE, arm.dof))
    pose = forward_batch(arm, q)
    return Atlas(q=q, pos=pose.pos, quat=pose.quat)


atlas = per_arm(_build)
"""``atlas(arm)``: the arm's Atlas, built on first use."""
