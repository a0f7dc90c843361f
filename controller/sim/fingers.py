"""A model's fingers: a slide finger joint and the finger coupled to it by a joint equality, or a
hinge jaw (a leaf body) closing against the fixed jaw of its parent body; the gap between their
pads (collision geoms) and where an object goes between them.

The gap is MuJoCo's own distance between collision geoms (mj_geomDistance): for slides between
the two fingers (the nearest pair), so the grasp validation measures widths as the
configuration's ``open_width``/``closed_width`` mean them; for a hinge jaw, whose geoms overlap
the parent's at the hinge, through the object held (``gap_through``). Metres, radians; world
frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from reachctl.controller.errors import ModelError

_EQ_JOINT = int(mujoco.mjtEq.mjEQ_JOINT)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)


@dataclass(frozen=True)
class Fingers:
    """Finger joint ``joint`` and its twin (index ``twin``, coupled so that q_twin = c0 + c1 q),
    or a hinge jaw (``twin`` None) against its parent body's fixed jaw."""

    joint: int
    twin: int | None
    c0: float
    c1: float
    geoms: tuple[tuple[int, ...], tuple[int, ...]]
    """Collision geoms of the finger and of its twin (of the fixed jaw's body)."""
    bodies: tuple[str, str]

    @property
    def hinge(self) -> bool:
        return self.twin is None

    @property
    def joints(self) -> tuple[int, ...]:
        return (self.joint,) if self.twin is None else (self.joint, self.twin)

    def set(self, model: mujoco.MjModel, data: mujoco.MjData, q: float) -> None:
        """Put the finger at ``q`` (m or rad) and the twin where the equality holds it."""
        data.qpos[model.jnt_qposadr[self.joint]] = q
        if self.twin is not None:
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

    def gap_through(
        self, model: mujoco.MjModel, data: mujoco.MjData, geom: int, width: float
    ) -> float:
        """The jaws' gap (m) across an object geom ``width`` m wide between them: its width less
        its overlap with the nearest geom of each jaw."""
        fromto = np.zeros(6)
        near = [
            min(mujoco.mj_geomDistance(model, data, geom, k, 1.0, fromto) for k in side)
            for side in self.geoms
        ]
        return float(width + sum(min(d, 0.0) for d in near))

    def frame(
        self, model: mujoco.MjModel, data: mujoco.MjData, closed: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where an object goes between the open jaws in ``data``: (start, across, out), a
        point (m), the unit direction in which the jaws close on it and the unit direction
        along the fingers, away from their parent body (world). Slides: from the pads' nearest
        points, across the slide. A hinge jaw: from its hinge, out along the jaw as it lies at
        the ``closed`` angle, across towards the open jaw; mid-jaw along the hinge."""
        body = int(model.jnt_bodyid[self.joint])
        axis = data.xaxis[self.joint].copy()
        if self.twin is not None:
            start = self.gap(model, data)[1]
            out = data.xpos[body] - data.xpos[int(model.body_parentid[body])]
            out -= axis * (out @ axis)
            return start, axis, out / np.linalg.norm(out)
        start = data.xanchor[self.joint].copy()
        shut = mujoco.MjData(model)
        shut.qpos[:] = data.qpos
        self.set(model, shut, closed)
        mujoco.mj_kinematics(model, shut)
        out = np.mean(shut.geom_xpos[list(self.geoms[0])], axis=0) - shut.xanchor[self.joint]
        start += axis * (out @ axis)  # mid-jaw along the hinge
        out -= axis * (out @ axis)
        out /= np.linalg.norm(out)
        across = np.cross(shut.xaxis[self.joint], out)
        tip = np.mean(data.geom_xpos[list(self.geoms[0])], axis=0) - start
        return start, across if across @ tip > 0 else -across, out


def _collision_geoms(model: mujoco.MjModel, body: int) -> tuple[int, ...]:
    return tuple(
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g])
    )


def _hinge_jaw(model: mujoco.MjModel, j: int, name: str) -> Fingers:
    bodies = (int(model.jnt_bodyid[j]), int(model.body_parentid[model.jnt_bodyid[j]]))
    geoms = (_collision_geoms(model, bodies[0]), _collision_geoms(model, bodies[1]))
    if not all(geoms):
        raise ModelError(f"the jaws of {name!r} have no collision geoms")
    names = tuple(
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in bodies
    )
    return Fingers(j, None, 0.0, 0.0, geoms, (names[0], names[1]))


def find_fingers(model: mujoco.MjModel, name: str) -> Fingers:
    """The finger joint ``name``: a slide and its twin, or a hinge jaw whose body carries no
    other body; ModelError for another joint, a slide with no linear joint equality with a
    second finger, or fingers without collision geoms."""
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    kind = int(model.jnt_type[j]) if j >= 0 else -1
    leaf = j >= 0 and not any(model.body_parentid[1:] == model.jnt_bodyid[j])
    if kind == _HINGE and leaf:
        return _hinge_jaw(model, j, name)
    if kind != _SLIDE:
        raise ModelError(
            f"{name!r} is not a finger joint of the model (a slide, or a hinge of a jaw body)"
        )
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
