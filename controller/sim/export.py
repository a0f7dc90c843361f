"""The MJCF that reachctl validates an arm with, written out: the arm's model (a URDF as MuJoCo
imports it, static links kept), the servos' actuators (sim.actuators) and, for a model without
a scene, the floor and light (sim.scene), in one file that loads on its own.

``export_mjcf`` writes ``OUT/NAME.xml`` and copies every mesh into ``OUT/meshes/``; the file
names them relative to itself. Nothing is written unless all of it can be: the model is
compiled, written and loaded back in a scratch folder first, and files already there are
refused unless ``overwrite``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco

from reachctl.controller.errors import InputError, ModelError
from reachctl.controller.model.arm import Arm
from reachctl.controller.sim.actuators import JointServo, ServoNote, fitted_spec

MESH_DIR = "meshes"


@dataclass(frozen=True)
class Export:
    """What ``export_mjcf`` wrote."""

    xml: Path
    meshes: tuple[Path, ...]
    note: ServoNote
    """The servos' actuators it holds (added or replacing the model's own)."""
    model: mujoco.MjModel
    """The written file, compiled back."""


def _mesh_names(spec: mujoco.MjSpec) -> dict[Path, str]:
    """Each mesh file of ``spec`` -> its name in MESH_DIR (its own, numbered where two
    different files share one)."""
    names: dict[Path, str] = {}
    for mesh in spec.meshes:
        source = Path(mesh.file)
        if not mesh.file or source in names:
            continue
        name, n = source.name, 1
        while name in names.values():
            n += 1
            name = f"{source.stem}_{n}{source.suffix}"
        names[source] = name
    return names


def _writable(out_dir: Path, files: Sequence[Path], overwrite: bool) -> None:
    """InputError unless ``files`` can be written into ``out_dir`` (made if absent)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: exists and is not a folder")
    existing = out_dir
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{out_dir}: cannot write there ({existing} is not a writable folder)")
    taken = [f for f in files if f.exists()]
    if taken and not overwrite:
        raise InputError(f"{taken[0]}: exists (give --force to replace the files written)")


def _stage(spec: mujoco.MjSpec, stage: Path, xml_name: str, names: dict[Path, str]) -> None:
    """Copy the meshes into ``stage``, write the MJCF there and check that it loads."""
    (stage / MESH_DIR).mkdir()
    for source, name in names.items():
        shutil.copyfile(source, stage / MESH_DIR / name)
    for mesh in spec.meshes:
        if mesh.file:
            mesh.file = f"{MESH_DIR}/{names[Path(mesh.file)]}"
    spec.meshdir = ""
    spec.modelfiledir = f"{stage}{os.sep}"
    try:
        (stage / xml_name).write_text(spec.to_xml(), encoding="utf-8")
        mujoco.MjModel.from_xml_path(str(stage / xml_name))
    except ValueError as exc:
        raise ModelError(f"the MJCF of {xml_name} does not compile: {exc}") from None


def export_mjcf(
    arm: Arm,
    servos: Sequence[JointServo],
    out_dir: str | Path,
    name: str | None = None,
    overwrite: bool = False,
) -> Export:
    """Write the MJCF that validation runs ``arm`` with (``servos`` on its chain) as
    ``out_dir/NAME.xml`` (NAME default: the model file's stem) with its meshes in
    ``out_dir/meshes``. InputError where that cannot be done (nothing written)."""
    out_dir = Path(out_dir)
    spec, note = fitted_spec(arm, servos)
    names = _mesh_names(spec)
    xml_name = f"{name or (arm.source.stem if arm.source else arm.name)}.xml"
    files = [out_dir / xml_name, *(out_dir / MESH_DIR / n for n in names.values())]
    _writable(out_dir, files, overwrite)
    with tempfile.TemporaryDirectory(prefix="reachctl-import-") as scratch:
        stage = Path(scratch)
        _stage(spec, stage, xml_name, names)
        folders = [d for d in (out_dir / MESH_DIR, out_dir, *out_dir.parents) if not d.exists()]
        written: list[Path] = []
        try:
            (out_dir / MESH_DIR).mkdir(parents=True, exist_ok=True)
            for f in files:
                shutil.copyfile(stage / f.relative_to(out_dir), f)
                written.append(f)
        except OSError as exc:
            for f in written:
                f.unlink(missing_ok=True)
            for d in folders:
                if d.is_dir():
                    d.rmdir()
            raise InputError(f"{out_dir}: cannot write there: {exc.strerror}") from None
    model = mujoco.MjModel.from_xml_path(str(files[0]))
    return Export(files[0], tuple(files[1:]), note, model)
