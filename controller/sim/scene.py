"""The scene an arm is validated in: the floor and light that the bundled arms' ``scene.xml``
have, added (through mujoco.MjSpec) to a model that comes without them, such as a URDF.

The floor is the plane z = 0 of the world, named ``floor`` as in the bundled scenes (contact
reports name it); the light shines straight down from 2.5 m.
"""

from __future__ import annotations

import mujoco

from reachctl.controller.model.arm import Arm
from reachctl.controller.model.urdf import is_urdf

FLOOR = "floor"


def needs_scene(arm: Arm) -> bool:
    """Whether the arm's model file has no scene of its own (a URDF never has one)."""
    return is_urdf(arm.source)


def add_scene(spec: mujoco.MjSpec) -> None:
    """Add the floor (a checkered plane at z = 0), a light and the headlight of the bundled
    scenes to ``spec``. Turns ``compiler.discardvisual`` off (a URDF's default), which would
    drop the floor's material; a URDF's visual geoms were dropped when it was read."""
    spec.compiler.discardvisual = False
    headlight = spec.visual.headlight
    headlight.diffuse[:] = [0.6, 0.6, 0.6]
    headlight.ambient[:] = [0.3, 0.3, 0.3]
    headlight.specular[:] = [0.0, 0.0, 0.0]
    spec.visual.global_.azimuth = 135.0
    spec.visual.global_.elevation = -25.0
    spec.add_texture(
        name="floor_checker",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.32, 0.36, 0.4],
        rgb2=[0.22, 0.26, 0.3],
        width=256,
        height=256,
    )
    material = spec.add_material(name=FLOOR, texuniform=True, texrepeat=[5, 5], reflectance=0.1)
    material.textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = "floor_checker"
    world = spec.worldbody
    world.add_light(name="top", pos=[0, 0, 2.5], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7])
    world.add_geom(
        name=FLOOR,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        material=FLOOR,
    )
