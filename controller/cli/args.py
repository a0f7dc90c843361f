"""Command-line options that several commands take, defined once (not a command)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from reachctl.controller.cluster.executor import EXECUTORS, Executor, make_executor
from reachctl.controller.errors import InputError
from reachctl.controller.pipeline.reach import PATHS


def add_json(parser: argparse.ArgumentParser, what: str = "print one JSON object") -> None:
    """--json."""
    parser.add_argument("--json", action="store_true", help=what)


def add_picture(parser: argparse.ArgumentParser, flag: str, what: str) -> None:
    """An option that names a PNG file to write."""
    parser.add_argument(flag, type=Path, metavar="FILE.png", help=what)


def add_config_port(parser: argparse.ArgumentParser) -> None:
    """--config FILE (required) and --port, as the commands that talk to the servos take them."""
    parser.add_argument("--config", type=Path, required=True, metavar="FILE")
    parser.add_argument("--port", help="serial port (default: the config's [bus] port)")


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """--config, --model, --port, --reboot and --json, as the servo commands take them."""
    add_config_port(parser)
    add_model_override(parser)
    parser.add_argument(
        "--reboot", action="store_true", help="first reboot servos that report a hardware error"
    )
    add_json(parser)


def add_target(parser: Any, *, required: bool = False, what: str | None = None) -> None:
    """--target X Y Z, on a parser or a group of one."""
    parser.add_argument(
        "--target", type=float, nargs=3, required=required, metavar=("X", "Y", "Z"), help=what
    )


def add_quat(parser: argparse.ArgumentParser, what: str) -> None:
    """--quat W X Y Z."""
    parser.add_argument("--quat", type=float, nargs=4, metavar=("W", "X", "Y", "Z"), help=what)


def add_q0(parser: argparse.ArgumentParser, what: str) -> None:
    """--q0 Q ...: a start configuration in chain order."""
    parser.add_argument("--q0", type=float, nargs="+", metavar="Q", help=what)


def add_chain_arguments(parser: argparse.ArgumentParser, *, with_model: bool = False) -> None:
    """--ee and --base: where the chain ends and starts (``with_model``: only with a model)."""
    ee_default, base_default = (
        ("(with MODEL)", "(with MODEL)")
        if with_model
        else ("(default: site 'ee')", "(default: the world)")
    )
    parser.add_argument("--ee", help=f"end-effector site or body {ee_default}")
    parser.add_argument("--base", help=f"the body the chain starts from {base_default}")


def add_motion_arguments(parser: argparse.ArgumentParser) -> None:
    """The target and how to move there: the options that ``reach`` and ``drive`` share."""
    add_target(parser, required=True, what="end-effector position, world frame, m")
    add_quat(parser, "end-effector orientation (default: position only)")
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="motion time in s (default: the fastest within the limits)",
    )
    parser.add_argument(
        "--path",
        choices=PATHS,
        default="joint",
        help="joint-space profile or Cartesian straight line (default: joint)",
    )


def add_model_override(parser: argparse.ArgumentParser) -> None:
    """--model PATH: the MJCF or URDF file (or bundled arm) used instead of the configuration's."""
    parser.add_argument(
        "--model",
        dest="config_model",
        metavar="PATH",
        help="with --config: this MJCF or URDF file (or bundled arm) instead of the config's",
    )


def add_model_or_config(parser: argparse.ArgumentParser, what: str) -> None:
    """MODEL (``what`` it may name) or --config FILE, and --model PATH to replace the config's."""
    parser.add_argument("model", nargs="?", help=what)
    parser.add_argument("--config", type=Path, help="an arm configuration (TOML) instead")
    add_model_override(parser)


def add_servo_models(parser: argparse.ArgumentParser, note: str = "") -> None:
    """--servo MODEL|JOINT=MODEL, repeated, with MODEL (``note`` ends the help)."""
    parser.add_argument(
        "--servo",
        action="append",
        metavar="MODEL|JOINT=MODEL",
        help="with MODEL: the servo model of every joint, or of one joint (repeat the option"
        f"{note})",
    )


def model_or_config(args: argparse.Namespace) -> tuple[str | None, dict[str, str]]:
    """Check that MODEL or --config FILE is given, each with only the options that go with it
    (add_model_or_config, add_chain_arguments, add_servo_models); the --servo entries
    (servo_option)."""
    if (args.model is None) == (args.config is None):
        raise InputError("give either MODEL or --config FILE")
    if args.config is not None and (args.ee or args.base or args.servo):
        raise InputError("--ee, --base and --servo come from the configuration with --config")
    if args.config is None and args.config_model is not None:
        raise InputError("--model PATH replaces the model of --config FILE; without one give MODEL")
    return servo_option(args.servo)


def servo_option(entries: list[str] | None) -> tuple[str | None, dict[str, str]]:
    """``--servo MODEL`` and ``--servo JOINT=MODEL`` entries: (the model of every joint not
    named, or None; joint name -> model)."""
    default: str | None = None
    joints: dict[str, str] = {}
    for entry in entries or ():
        joint, eq, model = entry.partition("=")
        if not eq:
            if default is not None:
                raise InputError(f"--servo: two servo models for every joint: {default}, {entry}")
            default = entry
        elif not joint or not model or joint in joints:
            raise InputError(
                f"--servo: expected MODEL or JOINT=MODEL once per joint, got {entry!r}"
            )
        else:
            joints[joint] = model
    return default, joints


def add_executor(parser: argparse.ArgumentParser) -> None:
    """--executor, --address and --jobs: where chunks of work run."""
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help='local worker processes (default) or a Dask cluster (pip install "reachctl[cluster]")',
    )
    parser.add_argument(
        "--address",
        metavar="HOST:PORT",
        help="with --executor dask: the scheduler of a running cluster (default: start a local"
        " one of --jobs workers)",
    )
    parser.add_argument(
        "--jobs",
        "-j",
        type=int,
        default=os.cpu_count() or 1,
        help="workers (default: one per core)",
    )


def executor_from(args: argparse.Namespace) -> Executor:
    """The executor that --executor, --address and --jobs name."""
    return make_executor(args.executor, args.jobs, args.address)
