"""A model's fingers: a slide finger joint, the finger coupled to it by a joint equality, the gap
between their pads (collision geoms) and how it varies with the joint.

The gap is MuJoCo's own distance between the two fingers' collision geoms (mj_geomDistance,
the nearest pair), so the grasp validation measures widths as the configuration's
``open_width``/``closed_width`` mean them. Metres, radians; world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from reachctl.controller.errors import ModelError

_EQ_JOINT = int(mujoco.mjtEq.mjEQ_JOINT)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


@dataclass(frozen=True)
class Fingers:
    """Finger joint ``joint`` and its twin (index ``twin``, coupled so that q_twin = c0 + c1 q)."""

    joint: int
    twin: int
    c0: float
    c1: float
    geoms: tuple[tuple[int, ...], tuple[int, ...]]
    """Collision geoms of the finger and of its twin."""
    bodies: tuple[str, str]

    @property
    def joints(self) -> tuple[int, int]:
        return self.joint, self.twin

    def set(self, model: mujoco.MjModel, data: mujoco.MjData, q: float) -> None:
        """Put the finger at ``q`` (m) and the twin where the equality holds it."""
        data.qpos[model.jnt_qposadr[self.joint]] = q
        data.qpos[model.jnt_qposadr[self.twin]] = self.c0 + self.c1 * q

    def gap(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, np.ndarray]:
        """The pads' distance (m, negative when they overlap) and the midpoint of the nearest
        points (world, m), for the positions in ``data`` (after mj_kinematics)."""
        best, mid = np.inf, np.zeros(3)
        fromto = np.zeros(6)
        for g1 in self.geoms[0]:
            for g2 in self.geoms[1]:
                distance = mujoco.mj_geomDistance(model, data, g1, g2, 1.0, fromto)
                if distance < best:
                    best, mid = distance, 0.5 * (fromto[:3] + fromto[3:])
        return float(best), mid

    def slope(self, model: mujoco.MjModel) -> tuple[float, float]:
        """(gap at the joint's lower limit, d gap / d q) of the parallel fingers."""
        data = mujoco.MjData(model)
        low, high = (float(v) for v in model.jnt_range[self.joint])
        gaps = []
        for q in (low, high):
            self.set(model, data, q)
            mujoco.mj_kinematics(model, data)
            gaps.append(self.gap(model, data)[0])
        return gaps[0], (gaps[1] - gaps[0]) / (high - low)


def _collision_geoms(model: mujoco.MjModel, body: int) -> tuple[int, ...]:
    return tuple(
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g])
    )


def find_fingers(model: mujoco.MjModel, name: str) -> Fingers:
    """The slide finger joint ``name`` and its twin; ModelError for a joint that is no slide,
    has no linear joint equality with a second finger, or fingers without collision geoms."""
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if j < 0 or int(model.jnt_type[j]) != _SLIDE:
        raise ModelError(f"{name!r} is not a slide joint of the model (a finger measures widths)")
    for e in range(model.neq):
        a, b = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        if int(model.eq_type[e]) != _EQ_JOINT or j not in (a, b):
            continue
        c0, c1, *higher = (float(v) for v in model.eq_data[e, :5])
        if b < 0 or any(higher) or c1 == 0.0:
            continue
        twin, (t0, t1) = (b, ((-c0 / c1), 1.0 / c1)) if a == j else (a, (c0, c1))
        bodies = (int(model.jnt_bodyid[j]), int(model.jnt_bodyid[twin]))
        geoms = (_collision_geoms(model, bodies[0]), _collision_geoms(model, bodies[1]))
        if not all(geoms):
            raise ModelError(f"the fingers of {name!r} have no collision geoms")
        names = tuple(
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in bodies
        )
        return Fingers(j, twin, t0, t1, geoms, (names[0], names[1]))
    raise ModelError(f"{name!r} has no linear joint equality with a second finger")
