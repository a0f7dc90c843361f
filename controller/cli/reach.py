"""``reachctl reach MODEL|--config FILE --target X Y Z``: solve, plan, validate in MuJoCo.

Exit status 0 when the validation passes, 1 when it fails (the reasons printed), 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import sys

from reachctl.controller.cli.args import (
    add_chain_arguments,
    add_json,
    add_model_or_config,
    add_motion_arguments,
    add_picture,
    add_q0,
    add_servo_models,
    model_or_config,
)
from reachctl.controller.cli.output import outcome_json, outcome_text
from reachctl.controller.config.load import load_config
from reachctl.controller.ik import METHODS
from reachctl.controller.ik.target import Target
from reachctl.controller.motion.limits import DEFAULT_SERVO
from reachctl.controller.motion.trajectory import PROFILES
from reachctl.controller.pipeline.reach import ReachOutcome, reach
from reachctl.controller.pipeline.rig import Rig, load_rig
from reachctl.controller.sim.tolerances import Tolerances

_DEFAULTS = Tolerances()


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "reach",
        help="solve IK for a target, plan the motion and validate it in MuJoCo",
        description="Solve IK for a target, plan a timed motion from home (or --q0) within the"
        " joint limits and validate it in MuJoCo physics. Exit status 0 when it passes, 1 when"
        " the validation fails (reasons printed), 2 for bad input.",
    )
    add_model_or_config(parser, "a bundled arm name, an MJCF or a URDF file")
    add_motion_arguments(parser)
    _add_rig_arguments(parser)
    for flag, name, metavar, what in (
        ("--tolerance", "pos", "M", "final position tolerance, m"),
        ("--rot-tolerance", "rot", "RAD", "final orientation tolerance"),
    ):
        default = getattr(_DEFAULTS, name)
        parser.add_argument(
            flag, type=float, default=default, metavar=metavar, help=f"{what} (default {default:g})"
        )
    parser.add_argument(
        "--allow-contact",
        nargs=2,
        action="append",
        default=[],
        metavar=("A", "B"),
        help="a geom or body pair allowed to touch",
    )
    add_picture(parser, "--render", "save a picture of the final pose with the target marked")
    add_picture(parser, "--plot", "save a plot of the joints and the end-effector error over time")
    add_json(parser)
    parser.set_defaults(run=run)


def _add_rig_arguments(parser: argparse.ArgumentParser) -> None:
    """How to solve and move, and the arm's chain and servos with MODEL."""
    parser.add_argument(
        "--method", choices=METHODS, help="IK method (default: the config's, else auto)"
    )
    add_q0(parser, "start configuration in chain order (default: home)")
    parser.add_argument(
        "--profile", choices=PROFILES, help="speed profile (default: the config's, else quintic)"
    )
    parser.add_argument(
        "--rate", type=float, metavar="HZ", help="control rate (default: the config's, else 100)"
    )
    add_chain_arguments(parser, with_model=True)
    add_servo_models(parser, f"; default {DEFAULT_SERVO}, said to be assumed")


def _rig(args: argparse.Namespace) -> Rig:
    default, joints = model_or_config(args)
    return load_rig(
        args.model,
        config=None if args.config is None else load_config(args.config, args.config_model),
        ee=args.ee,
        base=args.base,
        servo=joints or default,
        default_servo=default if joints else None,
        rate=args.rate,
        profile=args.profile,
        method=args.method,
    )


def run(args: argparse.Namespace) -> int:
    rig = _rig(args)
    tolerances = Tolerances(pos=args.tolerance, rot=args.rot_tolerance)
    outcome = reach(
        rig.arm,
        Target.make(args.target, args.quat),
        rig.limits,
        q0=args.q0,
        solver=rig.solver,
        path=args.path,
        profile=rig.profile,
        duration=args.duration,
        rate=rig.rate,
        tolerances=tolerances,
        allowed_contacts=args.allow_contact,
        keep_trace=args.plot is not None,
        suggest=True,
    )
    if args.json:
        print(json.dumps(outcome_json(rig, outcome)))
    else:
        print(outcome_text(rig, outcome))
    sys.stdout.flush()
    _pictures(args, rig, outcome)
    return 0 if outcome.ok else 1


def _pictures(args: argparse.Namespace, rig: Rig, outcome: ReachOutcome) -> None:
    """The picture and the plot that ``--render`` and ``--plot`` ask for."""
    if args.render is not None:
        from reachctl.controller.sim.render import render_pose

        render_pose(rig.arm, outcome.report.final_qpos, outcome.target.pos, args.render)
        print(f"wrote {args.render}", file=sys.stderr)
    if args.plot is not None:
        from reachctl.controller.sim.render import plot_run

        title = f"{rig.arm.name} reach"
        plot_run(outcome.report, args.plot, title=title, pos_tol=args.tolerance)
        print(f"wrote {args.plot}", file=sys.stderr)
