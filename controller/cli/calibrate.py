"""``reachctl calibrate --config FILE``: each joint's zero, direction and usable range, found by
moving the arm by hand with torque off, or imported from LeRobot (``--import FILE``).

With torque off the command asks for the model's reference pose, then each joint's positive
and negative end, one at a time (Enter confirms; ``--answers FILE`` confirms from a file for
scripts). It derives each joint's zero, direction and range (pipeline.calibration), prints a
table of old and new values and writes them into the configuration, keeping its comments and
layout. An inconsistent result (a joint that did not move, a direction that contradicts the
movement, too short a travel) is one line naming the joint and why, exit status 2, nothing
written. The servos are left torque off.
"""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from reachctl.controller.cli.args import add_config_port, add_model_override
from reachctl.controller.cli.servos import add_configure, eeprom_notice
from reachctl.controller.config.edit import write_joint_keys
from reachctl.controller.config.load import load_config
from reachctl.controller.config.schema import ArmConfig
from reachctl.controller.errors import InputError
from reachctl.controller.pipeline.bus import open_bus
from reachctl.controller.pipeline.calibrate import Confirm, Step, Watch, run_session, scripted
from reachctl.controller.pipeline.calibration import (
    MARGIN,
    MIN_TRAVEL,
    JointCalibration,
    derive,
    derive_joint,
    imported,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "calibrate",
        help="find each joint's zero, direction and range by hand (torque off), or import them",
        description="With torque off, move the arm as asked: to the model's reference pose, then"
        " each joint to both ends of its travel. The joints' zero, direction and usable range"
        " are written into the configuration (comments and layout kept). Exit status 0 written,"
        " 2 bad input or an inconsistent calibration (nothing written).",
    )
    add_config_port(parser)
    add_model_override(parser)
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--answers",
        type=Path,
        metavar="FILE",
        help="confirm the steps from this TOML file instead of Enter (wait, still, timeout)",
    )
    source.add_argument(
        "--import",
        dest="import_file",
        type=Path,
        metavar="FILE",
        help="read LeRobot's calibration JSON instead of moving the arm (no servos needed)",
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=MARGIN,
        metavar="RAD",
        help=f"kept inside each end of the travel seen (default {MARGIN} rad)",
    )
    parser.add_argument(
        "--min-travel",
        type=float,
        default=MIN_TRAVEL,
        metavar="FRACTION",
        help=f"least share of the model's range a joint must travel (default {MIN_TRAVEL})",
    )
    add_configure(parser)
    parser.set_defaults(run=run)


def say(line: str) -> None:
    print(line, flush=True)


def _show(step: Step, watch: Watch, done: threading.Event) -> None:
    """Keep the angle being moved (or every angle, at the reference pose) on one line."""
    while not done.wait(0.1):
        q, _ = watch.now()
        if step.joint < 0:
            text = " ".join(f"{v:+.3f}" for v in q)
        else:
            low, high = watch.extremes(step.joint)
            text = f"{q[step.joint]:+.3f} rad (seen {low:+.3f} to {high:+.3f})"
        print(f"\r  now {text} ", end="", flush=True)


def prompt(config: ArmConfig, step: Step) -> str:
    """What the person is asked to do at ``step``."""
    arm = config.arm
    if step.joint < 0:
        pose = ", ".join(f"{n} {q:+.3f}" for n, q in zip(arm.joint_names, arm.home))
        return f"Move the arm to its reference pose ({pose} rad) and hold it there."
    about = ", ".join(f"{round(v, 2) + 0.0:+.2f}" for v in step.axis)
    way = "positive" if step.end > 0 else "negative"
    return (
        f"Joint {step.joint + 1}/{arm.dof} {arm.joint_names[step.joint]}: turn it the {way} way"
        f" (right-handed about ({about}), world frame at the reference pose; the model's limit"
        f" is {step.limit:+.3f} rad) to the end of its travel and hold it there."
    )


def shown(config: ArmConfig, confirm: Confirm, note: str) -> Confirm:
    """``confirm`` after the step's prompt, then ``note`` (if any) once it is confirmed."""

    def confirm_shown(step: Step, watch: Watch) -> None:
        say(prompt(config, step))
        confirm(step, watch)
        if note:
            say(note)

    return confirm_shown


def interactive(step: Step, watch: Watch) -> None:
    """Wait for Enter on stdin; on a terminal, show the angles meanwhile."""
    say("  Press Enter when done.")
    done = threading.Event()
    if sys.stdout.isatty():
        threading.Thread(target=_show, args=(step, watch, done), daemon=True).start()
    try:
        input()
    except EOFError:
        raise InputError("stdin ended before every step was confirmed") from None
    finally:
        done.set()


def table(config: ArmConfig, results: Sequence[JointCalibration]) -> str:
    """Old and new zero, direction and range of every joint, one line each."""
    width = max(len("joint"), *(len(r.name) for r in results))
    lines = [f"{'joint':<{width}}  {'zero':<12}  {'direction':<9}  {'min (rad)':<18}  max (rad)"]
    for old, new in zip(config.joints, results):
        zero = f"{old.zero} → {new.zero}"
        sense = f"{old.direction:+d} → {new.direction:+d}"
        low = f"{old.min:+.4f} → {new.min:+.4f}"
        high = f"{old.max:+.4f} → {new.max:+.4f}"
        lines.append(f"{new.name:<{width}}  {zero:<12}  {sense:<9}  {low:<18}  {high}")
        for key, was, now in (
            ("drive_mode", old.drive_mode, new.drive_mode),
            ("homing_offset", old.homing_offset, new.homing_offset),
        ):
            if was != now:
                lines.append(f"{'':<{width}}  {key} {was} → {now}")
        if new.note:
            lines.append(f"{'':<{width}}  {new.note}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config, args.config_model)
    if not 0 <= args.margin < 1 or not 0 < args.min_travel <= 1:
        raise InputError(
            f"--margin {args.margin} must be 0 to 1 rad and --min-travel {args.min_travel}"
            " a fraction above 0, at most 1"
        )
    limits = {"margin": args.margin, "min_travel": args.min_travel}
    if args.import_file is not None:
        results = imported(config, args.import_file, **limits)
        source = f"from {args.import_file}"
    else:
        if args.answers is None:
            confirm = shown(config, interactive, "")
        else:
            confirm = shown(config, scripted(args.answers), "  confirmed (answers file)")
        notice = eeprom_notice("calibrate")
        with open_bus(
            config, args.port, safe_state="torque_off", configure=args.configure, notify=notice
        ) as bus:
            say(f"torque off on {len(bus.ids)} servos (hold the arm): move it by hand as asked.")
            reference, moves = run_session(
                bus,
                config,
                confirm,
                lambda k, reading, moved: derive_joint(config, k, reading, moved, **limits),
            )
        results = derive(config, reference, moves, **limits)
        source = "by hand"
    print(table(config, results))
    changes = {r.name: r.keys(old) for old, r in zip(config.joints, results)}
    write_joint_keys(config.path, changes, args.config_model)
    keys = sorted({key for values in changes.values() for key in values})
    print(
        f"wrote {config.path}: {', '.join(keys)} of {len(results)} joints, calibrated {source}"
        " (its comments and layout kept)"
    )
    return 0
