"""``reachctl solve MODEL --target X Y Z | --targets FILE.csv``: inverse kinematics.

Exit status 0 when every target converged, 1 when one did not (unreachable, iteration or time
limit), 2 for bad input. ``--json`` prints one JSON object per target, in input order.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from reachctl.controller.cli.args import (
    add_chain_arguments,
    add_json,
    add_picture,
    add_q0,
    add_quat,
    add_target,
)
from reachctl.controller.cli.output import progress_bar
from reachctl.controller.errors import InputError, ReachctlError
from reachctl.controller.ik import METHODS, IKResult, Target, solve
from reachctl.controller.ik.solve import prepare
from reachctl.controller.model.arm import Arm, load_arm

_POSITION = ("x", "y", "z")
_POSE = ("x", "y", "z", "qw", "qx", "qy", "qz")
PROGRESS_MIN = 50
"""A run of this many targets or more shows a progress bar, when stderr is a terminal."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "solve",
        help="joint values that put the end effector on a target (IK)",
        description="Solve inverse kinematics for one target (--target, --quat) or for every row"
        " of a CSV file (--targets; header x,y,z or x,y,z,qw,qx,qy,qz). World frame, metres,"
        " radians, quaternions w x y z. Exit status 0 when all converged, 1 when one did not,"
        " 2 for bad input.",
    )
    parser.add_argument("model", help="a bundled arm name, an MJCF or a URDF file")
    group = parser.add_mutually_exclusive_group(required=True)
    add_target(group)
    group.add_argument("--targets", type=Path, metavar="FILE.csv", help="one target per row")
    add_quat(parser, "target orientation (with --target)")
    parser.add_argument(
        "--method",
        nargs="+",
        default=["auto"],
        choices=METHODS,
        metavar="M",
        help=f"one of {', '.join(METHODS)} (default auto); several with --target compare them",
    )
    add_q0(parser, "start configuration, chain order (default mid-range)")
    add_chain_arguments(parser)
    parser.add_argument("--pos-tol", type=float, default=1e-5, help="m (default 1e-5)")
    parser.add_argument("--rot-tol", type=float, default=1e-5, help="rad (default 1e-5)")
    parser.add_argument("--max-iter", type=int, help="iteration cap (default per method)")
    parser.add_argument(
        "--time-limit",
        type=float,
        default=0.005,
        help="seconds per solve (default 0.005; 0 for none)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the random restarts")
    add_json(parser, "one JSON object per target")
    add_picture(parser, "--plot", "draw the error against the iteration of each method")
    parser.set_defaults(run=run)


def read_targets(path: Path) -> list[Target]:
    """Targets from a CSV file with a header x,y,z or x,y,z,qw,qx,qy,qz (any order)."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{path}: {exc.strerror or exc}") from None
    reader = csv.DictReader(text.splitlines())
    header = tuple(name.strip().lower() for name in (reader.fieldnames or ()))
    if set(header) not in (set(_POSITION), set(_POSE)):
        raise InputError(
            f"{path}: header must be x,y,z or x,y,z,qw,qx,qy,qz, got {','.join(header) or 'none'}"
        )
    reader.fieldnames = list(header)
    targets = []
    for line, row in enumerate(reader, start=2):
        if None in row or any(v is None for v in row.values()):
            raise InputError(f"{path}:{line}: expected {len(header)} values")
        try:
            values = {k: float(v) for k, v in row.items()}
        except ValueError:
            raise InputError(f"{path}:{line}: not a number in {dict(row)}") from None
        try:
            quat = [values[k] for k in _POSE[3:]] if len(header) == 7 else None
            targets.append(Target.make([values[k] for k in _POSITION], quat=quat))
        except InputError as exc:
            raise InputError(f"{path}:{line}: {exc}") from None
    if not targets:
        raise InputError(f"{path}: no targets")
    return targets


def _record(result: IKResult) -> dict[str, object]:
    return {
        "q": result.q.tolist(),
        "status": result.status.value,
        "pos_err": result.pos_err,
        "rot_err": result.rot_err,
        "iterations": result.iterations,
        "time_us": result.time * 1e6,
        "method": result.method,
    }


def _print_result(arm: Arm, target: Target, result: IKResult) -> None:
    print(
        f"{arm.name}: {result.method} {result.status.value} after {result.iterations}"
        f" iteration(s), {result.time * 1e6:.0f} µs"
    )
    quat = "" if target.quat is None else "   quat " + " ".join(f"{v:+.6f}" for v in target.quat)
    print("  target " + "  ".join(f"{v:+.6f}" for v in target.pos) + " m" + quat)
    rot = "" if target.quat is None else f"   rot_err {result.rot_err:.3e} rad"
    print(f"  pos_err {result.pos_err:.3e} m{rot}")
    width = max(map(len, arm.joint_names)) + 2
    for name, value in zip(arm.joint_names, result.q):
        print(f"  {name:<{width}}{value:+.6f}")
    for k, other in enumerate(result.solutions):
        print(f"  solution {k + 1}: " + " ".join(f"{v:+.6f}" for v in other))


def plot_histories(path: Path, results: list[IKResult], title: str) -> None:
    """Save the error of every iteration of each result, log scale, to ``path``."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ReachctlError("--plot needs matplotlib: pip install 'reachctl[plot]'") from None
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for result in results:
        errors = np.maximum(np.asarray(result.history, dtype=float), 1e-16)
        label = f"{result.method} ({result.status.value}, {len(errors) - 1} it)"
        ax.semilogy(np.arange(len(errors)), errors, marker=".", label=label)
    ax.set_xlabel("iteration (dls: step tried; ccd, fabrik: pass)")
    ax.set_ylabel("error: √(pos_err² + rot_err²)  (m, rad)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=120)
    except OSError as exc:
        raise InputError(f"{path}: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)


def run(args: argparse.Namespace) -> int:
    arm = load_arm(args.model, ee=args.ee, base=args.base)
    prepare(arm)
    q0 = None if args.q0 is None else arm.check_q(args.q0)
    options = {
        "pos_tol": args.pos_tol,
        "rot_tol": args.rot_tol,
        "max_iter": args.max_iter,
        "time_limit": args.time_limit if args.time_limit > 0 else None,
        "seed": args.seed,
    }
    if args.targets is not None:
        return _solve_file(args, arm, q0, options)
    target = Target.make(args.target, quat=args.quat)
    record = args.plot is not None
    results = [solve(arm, target, q0, m, record=record, **options) for m in args.method]
    for result in results:
        if args.json:
            print(json.dumps(_record(result)))
        else:
            _print_result(arm, target, result)
    if args.plot is not None:
        where = " ".join(f"{v:+.3f}" for v in target.pos)
        plot_histories(args.plot, results, f"{arm.name}: target ({where}) m")
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0 if all(r.converged for r in results) else 1


def _solve_file(
    args: argparse.Namespace, arm: Arm, q0: np.ndarray | None, options: dict[str, Any]
) -> int:
    """``--targets``: one line (or JSON object) per row of the file, then a count."""
    if args.quat is not None:
        raise InputError("--quat goes with --target; put orientations in the CSV file")
    if len(args.method) != 1:
        raise InputError("--targets takes one --method")
    if args.plot is not None:
        raise InputError("--plot goes with --target (one target, several methods)")
    targets = read_targets(args.targets)
    show = progress_bar(unit="targets", flagged="not converged", least=PROGRESS_MIN)
    converged = 0
    for i, target in enumerate(targets):
        result = solve(arm, target, q0, args.method[0], **options)
        converged += result.converged
        if args.json:
            print(json.dumps(_record(result)))
        else:
            print(
                f"{i + 1:>6} {result.status.value:<15} {result.pos_err:.2e} m"
                f" {result.rot_err:.2e} rad {result.iterations:>5} it"
                f" {result.time * 1e6:>8.0f} µs  " + " ".join(f"{v:+.5f}" for v in result.q)
            )
        if show is not None:
            show(i + 1, len(targets), i + 1 - converged)
    if not args.json:
        print(f"{arm.name}: {converged} of {len(targets)} targets converged")
    return 0 if converged == len(targets) else 1
