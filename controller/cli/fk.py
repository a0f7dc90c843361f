"""``reachctl fk MODEL --q ...``: the end-effector pose and the joint positions."""

from __future__ import annotations

import argparse
import json

import numpy as np

from reachctl.controller.cli.args import add_chain_arguments, add_json
from reachctl.controller.model.arm import load_arm
from reachctl.controller.model.kinematics import forward


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("fk", help="forward kinematics at given joint values")
    parser.add_argument("model", help="a bundled arm name, an MJCF or a URDF file")
    parser.add_argument(
        "--q",
        type=float,
        nargs="+",
        required=True,
        metavar="Q",
        help="joint values in chain order (rad, or m for slides)",
    )
    add_chain_arguments(parser)
    add_json(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    arm = load_arm(args.model, ee=args.ee, base=args.base)
    pose = forward(arm, arm.check_q(args.q))
    points = pose.points
    quat = pose.quat
    if args.json:
        print(
            json.dumps(
                {
                    "pos": points[-1].tolist(),
                    "quat": quat.tolist(),
                    "joints": points.tolist(),
                    "joint_names": list(arm.joint_names),
                }
            )
        )
        return 0

    def row(values: np.ndarray) -> str:
        return "  ".join(f"{round(float(v), 6) + 0.0:+.6f}" for v in values)

    print(f"{arm.name}: end effector {arm.ee_kind} {arm.ee!r} (world frame, m)")
    print("  pos   " + row(points[-1]))
    print("  quat  " + row(quat) + "   (w, x, y, z)")
    names = (*arm.joint_names, arm.ee)
    width = max(map(len, names)) + 2
    for name, point in zip(names, points):
        print(f"  {name:<{width}}" + row(point))
    return 0
