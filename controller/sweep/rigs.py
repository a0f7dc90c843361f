"""What a worker needs to build a rig, as a small picklable value: a model or configuration
(``RigSpec``), or a suite's arm changed by a design variant (``Variant``: link lengths, servo
models, a payload at the end effector), edited and compiled through ``mujoco.MjSpec``."""

from __future__ import annotations

import hashlib
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from reachctl.controller.bundled import bundled_models
from reachctl.controller.config.load import load_config
from reachctl.controller.errors import InputError
from reachctl.controller.model.arm import Arm
from reachctl.controller.pipeline.rig import Rig, load_rig
from reachctl.controller.suites.load import Suite

SWEEP_TIME_LIMIT = 600.0
"""s: the IK time limit in a sweep, where the iteration caps bound each solve instead, so that
a result does not depend on how busy the worker is."""
PAYLOAD_RADIUS = 0.01
"""m: the payload is a sphere this size at the end effector, touching nothing."""


@dataclass(frozen=True)
class RigSpec:
    """A bundled arm or MJCF file (``model``, with ``ee``, ``base``, ``servo``) or an arm
    configuration file (``config``, optionally with ``config_model`` in place of its model);
    paths absolute, so that any worker can load them."""

    model: str | None = None
    config: str | None = None
    config_model: str | None = None
    ee: str | None = None
    base: str | None = None
    servo: str | tuple[tuple[str, str], ...] | None = None
    default_servo: str | None = None
    dof: int = 0
    """The chain's joints (filled by ``resolved``)."""

    def load(self) -> Rig:
        servo = dict(self.servo) if isinstance(self.servo, tuple) else self.servo
        return load_rig(
            self.model,
            config=None if self.config is None else load_config(self.config, self.config_model),
            ee=self.ee,
            base=self.base,
            servo=servo,
            default_servo=self.default_servo,
        )

    def resolved(self) -> tuple[RigSpec, Rig]:
        """This spec with absolute paths and its dof, and its rig (loaded here once, so that a
        bad model or configuration is reported before any work is sent out)."""
        spec = replace(
            self,
            model=_absolute(self.model),
            config=_absolute(self.config),
            config_model=_absolute(self.config_model),
        )
        rig = spec.load()
        return replace(spec, dof=rig.arm.dof), rig


def _absolute(source: str | None) -> str | None:
    if source is None or source in bundled_models():
        return source
    return str(Path(source).resolve())


@dataclass(frozen=True)
class Variant:
    """A change of a suite's arm: ``lengths`` (body, m: the distance of the body's frame from
    its parent's; the geoms and masses stay where they are), ``servo`` (one model for every
    joint) and ``joint_servos`` (joint, model) (with a model suite; what they do not name
    keeps the suite's), ``payload`` (kg at the end effector)."""

    name: str
    lengths: tuple[tuple[str, float], ...] = ()
    servo: str | None = None
    joint_servos: tuple[tuple[str, str], ...] = ()
    payload: float = 0.0

    def servos(
        self, suite_servo: str | tuple[tuple[str, str], ...] | None
    ) -> tuple[str | dict[str, str] | None, str | None]:
        """load_rig's (servo, default_servo) for a suite whose servo is ``suite_servo``."""
        every = self.servo or (suite_servo if isinstance(suite_servo, str) else None)
        joints = dict(suite_servo) if isinstance(suite_servo, tuple) and not self.servo else {}
        joints.update(self.joint_servos)
        return (joints, every) if joints else (every, None)


@dataclass(frozen=True)
class EndEffector:
    """Where a payload goes: the arm's end-effector site or body."""

    name: str
    kind: str
    """"site" or "body"."""

    @staticmethod
    def of(arm: Arm) -> EndEffector:
        return EndEffector(arm.ee, arm.ee_kind)


def _ee_body(spec: mujoco.MjSpec, ee: EndEffector) -> tuple[mujoco.MjsBody, np.ndarray]:
    if ee.kind == "site":
        site = spec.site(ee.name)
        return site.parent, np.array(site.pos)
    return spec.body(ee.name), np.zeros(3)


_FOLDER: list[tempfile.TemporaryDirectory[str]] = []


def _folder() -> Path:
    """This process's folder of variant files (removed when it exits)."""
    if not _FOLDER:
        _FOLDER.append(tempfile.TemporaryDirectory(prefix="reachctl-variants-"))
    return Path(_FOLDER[0].name)


def variant_file(source: Path, ee: EndEffector, variant: Variant) -> Path:
    """The MJCF file ``source`` with the variant's lengths and a payload at ``ee``, edited
    through MjSpec, compiled once to check it and written to a file of its own (asset folders
    made absolute), from which the servos' actuators are fitted as from any model file."""
    spec = mujoco.MjSpec.from_file(str(source))
    for name, length in variant.lengths:
        body = spec.body(name)
        if body is None:
            raise InputError(f"variant {variant.name}: no body named {name!r} in {source}")
        offset = np.array(body.pos, dtype=float)
        norm = float(np.linalg.norm(offset))
        if norm == 0.0:
            raise InputError(
                f"variant {variant.name}: body {name!r} sits on its parent's frame: no length"
            )
        body.pos = offset * (length / norm)
    if variant.payload > 0.0:
        body, pos = _ee_body(spec, ee)
        body.add_geom(
            name="sweep_payload",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[PAYLOAD_RADIUS, 0.0, 0.0],
            pos=pos,
            mass=variant.payload,
            contype=0,
            conaffinity=0,
            group=3,
        )
    for attr in ("meshdir", "texturedir"):
        folder = source.parent / getattr(spec, attr)
        setattr(spec, attr, str(folder.resolve()) + "/")
    try:
        spec.compile()
    except ValueError as exc:
        raise InputError(f"variant {variant.name}: {' '.join(str(exc).split())}") from None
    text = spec.to_xml()
    path = _folder() / f"{hashlib.sha256(text.encode()).hexdigest()[:20]}.xml"
    path.write_text(text, encoding="utf-8")
    return path


def variant_rig(suite: Suite, ee: EndEffector, variant: Variant) -> Rig:
    """The rig of ``suite`` (its arm's end effector ``ee``) with ``variant``'s changes, its IK
    bounded by iterations, not time (SWEEP_TIME_LIMIT)."""
    overrides = dict(suite.overrides)
    if suite.from_config:
        config = load_config(suite.source)
        if config.arm.source is None:
            raise InputError(f"{suite.source}: its arm has no model file to change")
        changed = load_config(suite.source, str(variant_file(config.arm.source, ee, variant)))
        rig = load_rig(config=changed, overrides=overrides, rate=suite.rate)
    else:
        source = bundled_models().get(suite.source, Path(suite.source))
        model = variant_file(source, ee, variant)
        servo, default_servo = variant.servos(suite.servo)
        rig = load_rig(
            model,
            ee=suite.ee,
            base=suite.base,
            servo=servo,
            default_servo=default_servo,
            actuators=suite.actuators,
            overrides=overrides,
            rate=suite.rate,
        )
    return replace(rig, solver=replace(rig.solver, time_limit=SWEEP_TIME_LIMIT))
