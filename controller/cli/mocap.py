"""``reachctl mocap info|fk|ik CLIP.bvh``: what a BVH clip holds, its skeleton's forward
kinematics at one frame, and a skeleton chain solved from frame K's pose to frame L's End Site
(the capture as ground truth for the arm solvers).

``fk --json`` prints ``{"names": [...], "positions": [[x, y, z], ...]}``, every joint and End
Site in file order (or the one ``--joint``), in the file's units and axes unless ``--scale``
or ``--z-up`` convert them.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np

from reachctl.controller import ik
from reachctl.controller.cli.args import add_json
from reachctl.controller.ik import METHODS
from reachctl.controller.ik.target import Target
from reachctl.controller.mocap.bvh import read_bvh
from reachctl.controller.mocap.chain import skeleton_chain, skeleton_size
from reachctl.controller.mocap.clip import POSITION_CONVENTION, Clip, Units
from reachctl.controller.mocap.fk import skeleton_fk


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("mocap", help="read a BVH motion-capture clip: info, skeleton FK")
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    info = actions.add_parser(
        "info", help="joints, End Sites, frames, rate, size and channel orders of a clip"
    )
    info.add_argument("clip", type=Path, metavar="CLIP.bvh")
    add_json(info)
    info.set_defaults(run=run_info)
    fk = actions.add_parser("fk", help="global positions of the joints and End Sites at a frame")
    fk.add_argument("clip", type=Path, metavar="CLIP.bvh")
    fk.add_argument("--frame", type=int, required=True, metavar="K", help="frame index from 0")
    fk.add_argument("--joint", metavar="NAME", help="only this joint or End Site (Joint_End)")
    fk.add_argument(
        "--scale", type=float, default=1.0, metavar="S", help="multiply positions (default 1)"
    )
    fk.add_argument("--z-up", action="store_true", help="turn the file's y up to z up")
    add_json(fk, "print {names, positions} as one JSON object")
    fk.set_defaults(run=run_fk)
    _add_ik(actions)


def _add_ik(actions: argparse._SubParsersAction) -> None:
    ik_parser = actions.add_parser(
        "ik",
        help="solve a skeleton chain from frame K's pose to frame L's End Site (ground truth)",
        description="The chain from the root (or --start) to an End Site as an arm, one hinge"
        " per rotation channel; solve it from frame K's angles to frame L's End Site and say how"
        " far each joint ended from frame L's angles. Exit status 0 reached, 1 not.",
    )
    ik_parser.add_argument("clip", type=Path, metavar="CLIP.bvh")
    ik_parser.add_argument("--site", required=True, metavar="NAME", help="End Site (Joint_End)")
    ik_parser.add_argument("--start", metavar="JOINT", help="first joint (default: the root)")
    ik_parser.add_argument("--from", dest="first", type=int, required=True, metavar="K")
    ik_parser.add_argument("--to", dest="last", type=int, required=True, metavar="L")
    ik_parser.add_argument("--method", choices=METHODS, default="dls")
    ik_parser.add_argument(
        "--orientation", action="store_true", help="also frame L's End Site orientation"
    )
    ik_parser.add_argument(
        "--limits",
        type=float,
        metavar="DEG",
        help="limit each hinge to the clip's range of motion widened by DEG (default: none)",
    )
    add_json(ik_parser)
    ik_parser.set_defaults(run=run_ik)


def _orders(clip: Clip) -> list[tuple[str, list[str]]]:
    """(channel order, joints with it), the commonest first."""
    joints = clip.skeleton.joints
    counts = Counter(j.order for j in joints)
    return [
        (order, [j.name for j in joints if j.order == order]) for order, _ in counts.most_common()
    ]


def info_json(clip: Clip) -> dict[str, object]:
    skeleton = clip.skeleton
    return {
        "file": str(clip.source),
        "joints": [j.name for j in skeleton.joints],
        "end_sites": [e.name for e in skeleton.end_sites],
        "frames": clip.frames,
        "frame_time": clip.frame_time,
        "rate": clip.rate,
        "duration": clip.duration,
        "channels": skeleton.channel_count,
        "size": skeleton_size(clip),
        "channel_orders": {j.name: list(j.channels) for j in skeleton.joints},
        "convention": POSITION_CONVENTION,
    }


def info_text(clip: Clip) -> str:
    skeleton = clip.skeleton
    lines = [
        f"{clip.source}: {len(skeleton.joints)} joints, {len(skeleton.end_sites)} End Sites,"
        f" {clip.frames} frames at {clip.rate:.6g} Hz ({clip.frame_time:g} s a frame,"
        f" {clip.duration:.3f} s), {skeleton.channel_count} channels",
        f"  size {skeleton_size(clip):.4g} file units (the first frame's bounding-box diagonal;"
        " the file says nothing of units or which way is up)",
        f"  reading: {POSITION_CONVENTION}",
        "  channel orders (positions/rotations):",
    ]
    for order, names in _orders(clip):
        shown = ", ".join(names) if len(names) <= 4 else f"{len(names)} joints"
        lines.append(f"    {order:<10}{shown}")
    lines.append(f"  End Sites: {', '.join(e.name for e in skeleton.end_sites)}")
    lines.append("  hierarchy:")
    depth = {-1: -1}
    for k, node in enumerate(skeleton.nodes):
        depth[k] = depth[node.parent] + 1
        offset = ", ".join(f"{v:g}" for v in node.offset)
        channels = "" if node.end_site else f"  {node.order}"
        lines.append(f"    {'  ' * depth[k]}{node.name}{channels}  offset ({offset})")
    return "\n".join(lines)


def run_info(args: argparse.Namespace) -> int:
    clip = read_bvh(args.clip)
    print(json.dumps(info_json(clip)) if args.json else info_text(clip))
    return 0


def run_fk(args: argparse.Namespace) -> int:
    clip = read_bvh(args.clip)
    frame = clip.check_frame(args.frame)
    units = Units(args.scale, args.z_up)
    pose = skeleton_fk(clip, np.array([frame]), units)
    picked = range(len(pose.names))
    if args.joint is not None:
        picked = range(clip.skeleton.index(args.joint), clip.skeleton.index(args.joint) + 1)
    names = [pose.names[k] for k in picked]
    positions = pose.pos[0, list(picked)]
    if args.json:
        print(json.dumps({"names": names, "positions": positions.tolist()}))
        return 0
    axes = "z up" if args.z_up else "the file's axes"
    print(
        f"{clip.source}: frame {frame} of {clip.frames} (t = {frame * clip.frame_time:.4f} s),"
        f" world positions × {args.scale:g} of the file's units, {axes}"
    )
    width = max(map(len, names)) + 2
    for name, point in zip(names, positions):
        print(f"  {name:<{width}}" + "  ".join(f"{v:+11.5f}" for v in point))
    return 0


def run_ik(args: argparse.Namespace) -> int:
    clip = read_bvh(args.clip)
    first, last = clip.check_frame(args.first), clip.check_frame(args.last)
    margin = None if args.limits is None else float(np.radians(args.limits))
    chain = skeleton_chain(clip, args.site, start=args.start, frame=last, limit_margin=margin)
    pose = skeleton_fk(clip, np.array([last]))
    site = clip.skeleton.index(args.site)
    rot = pose.rot[0, site] if args.orientation else None
    target = Target.make(pose.pos[0, site], rot=rot)
    q_first, q_last = chain.angles(clip, [first, last])
    result = ik.solve(chain.arm, target, q0=q_first, method=args.method, time_limit=None)
    apart = result.q - q_last
    names = chain.arm.joint_names
    if args.json:
        print(
            json.dumps(
                {
                    "status": result.status.value,
                    "iterations": result.iterations,
                    "pos_err": result.pos_err,
                    "rot_err": result.rot_err,
                    "time": result.time,
                    "joints": {
                        n: {"solved": float(q), "captured": float(c), "apart": float(d)}
                        for n, q, c, d in zip(names, result.q, q_last, apart)
                    },
                }
            )
        )
        return 0 if result.converged else 1
    worst = int(np.argmax(np.abs(apart)))
    print(
        f"{clip.source}: {args.site} chain of {chain.arm.dof} hinges, frame {first} -> frame"
        f" {last}'s End Site{' pose' if args.orientation else ''} (file units)"
    )
    print(
        f"  {args.method}: {result.status.value} in {result.iterations} iterations,"
        f" {1e3 * result.time:.1f} ms; End Site {result.pos_err:.2e} units from frame {last}'s"
        + (f", {result.rot_err:.2e} rad" if args.orientation else "")
    )
    print(
        f"  joints from frame {last}'s angles: largest {abs(apart[worst]):.3f} rad"
        f" ({names[worst]}), median {np.median(np.abs(apart)):.3f} rad; the chain has"
        f" {chain.arm.dof} hinges for a {6 if args.orientation else 3}-D target, so another"
        " pose with the same End Site is as good an answer (the null space)"
    )
    print(f"    {'hinge (rad)':<24}{'solved':>9}{'frame ' + str(last):>10}{'apart':>9}")
    for name, q, c, d in zip(names, result.q, q_last, apart):
        print(f"    {name:<24}{q:+9.3f}{c:+10.3f}{d:+9.3f}")
    return 0 if result.converged else 1
