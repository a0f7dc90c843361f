"""``reachctl workspace MODEL|--config FILE --grid X Y Z``: where the arm reaches in a grid of
targets, how well (manipulability, joint-limit margin) and, with ``--validate``, whether the
reach from home to each point passes the physics validation. Exit status 0, 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from reachctl.controller.cli.args import (
    add_chain_arguments,
    add_executor,
    add_json,
    add_model_or_config,
    add_picture,
    add_quat,
    add_servo_models,
    executor_from,
    model_or_config,
)
from reachctl.controller.cli.sweep_report import run_chunks, workspace_json, workspace_text
from reachctl.controller.errors import InputError
from reachctl.controller.sweep.grid import Grid
from reachctl.controller.sweep.rigs import RigSpec
from reachctl.controller.sweep.workspace import (
    CHUNK,
    WorkspaceSpec,
    assemble,
    workspace_work,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "workspace",
        help="map where the arm reaches over a grid of targets (IK, manipulability, validation)",
        description="Solve IK from home for every point of a grid (batched), with the"
        " manipulability and joint-limit margin of each answer and, with --validate, the"
        " physics validation of the reach from home. Metres, radians, world frame.",
    )
    add_model_or_config(parser, "a bundled arm name or an MJCF file")
    add_chain_arguments(parser, with_model=True)
    add_servo_models(parser)
    parser.add_argument(
        "--grid",
        nargs=3,
        required=True,
        metavar=("X0:X1:DX", "Y0:Y1:DY", "Z0:Z1:DZ"),
        help="the grid, world frame, m: START:STOP:STEP or one value per axis",
    )
    add_quat(parser, "end-effector orientation at every point (default: position only)")
    parser.add_argument(
        "--validate", action="store_true", help="validate the reach from home to each point"
    )
    parser.add_argument(
        "--duration", type=float, metavar="S", help="with --validate: seconds of each reach"
    )
    parser.add_argument("--out", type=Path, metavar="MAP.npz", help="write the map here")
    add_picture(parser, "--plot", "save slices of the map with a colour bar")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="with --out: keep the chunks already in MAP.chunks.jsonl from an interrupted run",
    )
    parser.add_argument(
        "--chunk", type=int, default=CHUNK, help=f"points per chunk (default {CHUNK})"
    )
    parser.add_argument("--seed", type=int, default=0, help="IK restarts: chunk i uses seed+i")
    add_executor(parser)
    add_json(parser)
    # A grid axis such as -0.6:0.6:0.05 is a value, not an option.
    parser._negative_number_matcher = re.compile(r"^-\.?\d")
    parser.set_defaults(run=run)


def _rig_spec(args: argparse.Namespace) -> RigSpec:
    default, joints = model_or_config(args)
    return RigSpec(
        model=args.model,
        config=None if args.config is None else str(args.config),
        config_model=args.config_model,
        ee=args.ee,
        base=args.base,
        servo=tuple(sorted(joints.items())) if joints else default,
        default_servo=default if joints else None,
    )


def _check_outputs(args: argparse.Namespace) -> Path | None:
    """The chunks file beside --out; every output's folder must exist before any work."""
    for path in (args.out, args.plot):
        if path is not None and not path.parent.is_dir():
            raise InputError(f"{path}: no such folder {path.parent}")
    if args.plot is not None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise InputError("--plot needs matplotlib: pip install 'reachctl[plot]'") from None
    if args.resume and args.out is None:
        raise InputError("--resume continues the map of --out MAP.npz: give --out")
    return None if args.out is None else args.out.with_suffix(".chunks.jsonl")


def _title(name: str, spec: WorkspaceSpec) -> str:
    what = "position only" if spec.quat is None else f"quat {' '.join(f'{v:g}' for v in spec.quat)}"
    if spec.validate:
        seconds = "fastest" if spec.duration is None else f"{spec.duration:g} s"
        what += f"; validated: {seconds} reaches from home"
    return f"{name} workspace ({what})"


def run(args: argparse.Namespace) -> int:
    grid = Grid.parse(args.grid)
    if args.duration is not None and not args.duration > 0:
        raise InputError(f"--duration must be positive, got {args.duration:g}")
    rig_spec, rig = _rig_spec(args).resolved()
    quat = None if args.quat is None else tuple(args.quat)
    spec = WorkspaceSpec(rig_spec, grid, quat, args.validate, args.duration, args.seed, args.chunk)
    chunks_file = _check_outputs(args)
    executor = executor_from(args)
    done, elapsed, run_info = run_chunks(
        workspace_work(spec), executor, "pt", rig.arm.name, results=chunks_file, resume=args.resume
    )
    wmap = assemble(spec, done.chunks, rig.arm.joint_names)
    summary = workspace_json(rig.arm.name, spec, wmap, elapsed, run_info)
    print(json.dumps(summary) if args.json else workspace_text(summary, wmap))
    sys.stdout.flush()
    if args.out is not None:
        wmap.save(args.out)
        print(f"wrote {args.out}", file=sys.stderr)
        if chunks_file is not None:
            chunks_file.unlink(missing_ok=True)
    if args.plot is not None:
        from reachctl.controller.sweep.picture import save_map_picture

        save_map_picture(wmap, args.plot, _title(rig.arm.name, spec))
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0
