"""URDF files as arm models, compiled by MuJoCo's own URDF importer (mujoco.MjSpec).

Three things MuJoCo's importer does not do for an arm are done on its MjSpec before compiling:

* static bodies are kept (``compiler.fusestatic`` off): the end-effector frame of most URDFs is
  a link on a fixed joint, which MuJoCo would otherwise fuse into its parent; kept, it is a body
  that the chain can end at (``--ee gripper_frame_link``);
* a moving link does not collide with its parent link, also where the parent is welded to the
  world (a static base link: MuJoCo's parent filter spares only jointed parents);
* every mesh file is found: a ``package://PKG/...`` name, an absolute path (or ``file://``
  URI) from another machine or a relative one is looked for below the URDF's folder (and its
  ``meshdir``, when a ``<mujoco><compiler meshdir=...>`` extension gives one) and each folder
  of the mesh search path, by the longest tail of its path found there
  (``package://so101/assets/a.stl`` as ``so101/assets/a.stl``, then ``assets/a.stl``, then
  ``a.stl``); a mesh found nowhere is a ModelError naming it.

A URDF has no actuators and no floor: sim.actuators adds the servos' and sim.scene the scene.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path, PurePosixPath

import mujoco

from reachctl.controller.errors import ModelError

URDF_SUFFIX = ".urdf"
PACKAGE = "package://"
FILE_URI = "file://"


def is_urdf(path: str | Path | None) -> bool:
    """Whether ``path`` names a URDF file (by its suffix)."""
    return path is not None and Path(path).suffix.lower() == URDF_SUFFIX


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def _tail_parts(name: str) -> tuple[tuple[str, ...], Path | None]:
    """(the path parts of a mesh name, whose tails are looked for below the roots; for an
    absolute path or a ``file://`` URI, the file it names on this machine)."""
    if name.startswith(PACKAGE):
        return PurePosixPath(name[len(PACKAGE) :]).parts, None
    path = PurePosixPath(name.removeprefix(FILE_URI))
    if path.is_absolute():
        return path.parts[1:], Path(path)
    return path.parts, None


def find_mesh(name: str, roots: Sequence[Path]) -> Path | None:
    """The file that the mesh ``name`` of a URDF means, looked for below ``roots`` (see the
    module docstring); None where it is nowhere."""
    parts, as_given = _tail_parts(name)
    if as_given is not None and as_given.is_file():
        return as_given
    for start in range(len(parts)):
        for root in roots:
            candidate = root.joinpath(*parts[start:])
            if candidate.is_file():
                return candidate.resolve()
    return None


def mesh_roots(path: Path, meshdir: str, mesh_path: Sequence[str | Path]) -> tuple[Path, ...]:
    """The folders a URDF's meshes are looked for in: its ``meshdir`` below its folder, its
    folder, then the mesh search path."""
    here = path.resolve().parent
    roots = [here / meshdir] if meshdir else []
    return (*roots, here, *(Path(p) for p in mesh_path))


def _exclude_adjacent(spec: mujoco.MjSpec) -> None:
    """Exclude contacts between each moving link and its parent link. MuJoCo filters them
    except where the parent is welded to the world, as a URDF's static base link is, whose
    collision meshes overlap the first link's at the joint."""
    world = spec.worldbody
    for body in spec.bodies:
        parent = body.parent
        if body.joints and parent.name != world.name:
            spec.add_exclude(bodyname1=parent.name, bodyname2=body.name)


def urdf_spec(path: str | Path, mesh_path: Sequence[str | Path] = ()) -> mujoco.MjSpec:
    """The MjSpec of the URDF file ``path``: static bodies kept, every mesh file resolved to an
    absolute path (``mesh_path``: folders searched after the URDF's own). ModelError for a file
    MuJoCo cannot read and for a mesh that is nowhere."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such URDF file")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise ModelError(f"{path}: not a URDF MuJoCo can read: {_one_line(exc)}") from None
    spec.compiler.fusestatic = False
    _exclude_adjacent(spec)
    roots = mesh_roots(path, spec.meshdir, mesh_path)
    for mesh in spec.meshes:
        if not mesh.file:
            continue
        found = find_mesh(mesh.file, roots)
        if found is None:
            raise ModelError(
                f"{path}: mesh file {mesh.file!r} not found (looked in"
                f" {', '.join(map(str, roots))}; give its folder with mesh_path in the config"
                " or --mesh-path)"
            )
        mesh.file = str(found)
    spec.meshdir = ""
    return spec


def source_spec(source: str | Path, mesh_path: Sequence[str | Path] = ()) -> mujoco.MjSpec:
    """The MjSpec of an arm's model file: an MJCF as it is, a URDF through ``urdf_spec``."""
    if is_urdf(source):
        return urdf_spec(source, mesh_path)
    try:
        return mujoco.MjSpec.from_file(str(source))
    except ValueError as exc:
        raise ModelError(f"{source}: {_one_line(exc)}") from None


def compile_urdf(path: str | Path, mesh_path: Sequence[str | Path] = ()) -> mujoco.MjModel:
    """The compiled model of the URDF file ``path`` (see ``urdf_spec``)."""
    spec = urdf_spec(path, mesh_path)
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"{path}: {_one_line(exc)}") from None
