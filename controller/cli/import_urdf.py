"""``reachctl import ROBOT.urdf --config ARM.toml -o ARM_DIR/``: write the MJCF that reachctl
validates the arm with (the URDF as MuJoCo imports it, the configuration's servos as its
actuators, the floor and light) into ARM_DIR, with copies of its meshes, to look at and keep.

Exit status 0 when written, 2 for bad input (nothing written).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from reachctl.controller.cli.args import add_json
from reachctl.controller.cli.output import actuators_text
from reachctl.controller.config.load import load_config
from reachctl.controller.errors import InputError
from reachctl.controller.model.urdf import is_urdf
from reachctl.controller.sim.actuators import config_servos
from reachctl.controller.sim.export import MESH_DIR, Export, export_mjcf
from reachctl.controller.sim.scene import needs_scene


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "import",
        help="write the MJCF of a URDF arm that reachctl validates with",
        description="Compile a URDF with MuJoCo's importer (fixed-joint links kept as bodies,"
        " meshes found), give its chain the configuration's servos as actuators, add the floor"
        " and light, and write it as one MJCF file with copies of its meshes. Exit status 0"
        " when written, 2 for bad input (nothing written).",
    )
    parser.add_argument("urdf", type=Path, metavar="ROBOT.urdf", help="the arm's URDF file")
    parser.add_argument(
        "--config",
        type=Path,
        required=True,
        metavar="FILE",
        help="the arm configuration (TOML): its servos, end effector and mesh_path",
    )
    parser.add_argument(
        "-o", "--out", type=Path, required=True, metavar="ARM_DIR", help="the folder to write"
    )
    parser.add_argument(
        "--mesh-path",
        action="append",
        type=Path,
        default=[],
        metavar="DIR",
        help="a folder to look for the URDF's meshes in (package:// and absolute paths"
        " included), after the URDF's own folder and the configuration's mesh_path; repeat it",
    )
    parser.add_argument("--force", action="store_true", help="replace files already in ARM_DIR")
    add_json(parser)
    parser.set_defaults(run=run)


def _text(export: Export, urdf: Path, config: Path, scene: bool) -> str:
    model, arm_dir = export.model, export.xml.parent
    relative = os.path.relpath(export.xml.resolve(), config.resolve().parent)
    if Path(relative).parts.count(os.pardir) > 1:  # far from the configuration: say where
        relative = str(export.xml.resolve())
    lines = [
        f"{urdf} -> {export.xml}: {model.nbody - 1} bodies, {model.njnt} joints,"
        f" {model.nu} actuators, {model.ngeom} geoms",
        actuators_text(export.note),
        "scene: floor and light added" if scene else "scene: the model's own",
        f"meshes: {len(export.meshes)} copied to {arm_dir / MESH_DIR}",
        f'use it: model = "{relative}" in [arm] of {config}, or --model {export.xml}',
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if not is_urdf(args.urdf):
        raise InputError(f"{args.urdf}: import takes a URDF file (ROBOT.urdf)")
    config = load_config(args.config, args.urdf, mesh_path=args.mesh_path)
    export = export_mjcf(config.arm, config_servos(config), args.out, overwrite=args.force)
    scene = needs_scene(config.arm)
    if args.json:
        print(
            json.dumps(
                {
                    "xml": str(export.xml),
                    "meshes": [str(m) for m in export.meshes],
                    "ee": config.arm.ee,
                    "joints": list(config.arm.joint_names),
                    "added": list(export.note.added),
                    "replaced": list(export.note.replaced),
                    "scene_added": scene,
                }
            )
        )
    else:
        print(_text(export, args.urdf, args.config, scene))
    return 0
