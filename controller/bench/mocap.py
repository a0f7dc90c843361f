"""``reachctl bench mocap``: skeleton forward kinematics, frames per second on the shared clip
(and on it repeated, for a long capture), beside pybvh's forward kinematics (the ``bench``
extra) on the same frames in the same run, with the largest difference between the two."""

from __future__ import annotations

import argparse
import importlib.util
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from reachctl.controller.bundled import shared_mocap
from reachctl.controller.errors import InputError
from reachctl.controller.mocap.bvh import read_bvh
from reachctl.controller.mocap.chain import skeleton_size
from reachctl.controller.mocap.clip import Clip
from reachctl.controller.mocap.fk import site_velocity, skeleton_fk


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "clip", nargs="?", type=Path, help="a BVH clip (default: the shared CMU clip)"
    )
    parser.add_argument(
        "--repeat", type=int, default=100, help="the long capture: the clip this many times"
    )
    parser.add_argument(
        "--site", default="RightHandIndex1_End", help="End Site of the velocity row"
    )


def _best(repeats: int, fn: Callable[[], object]) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return float(best)


def _peer(path: Path, clip: Clip, repeat: int) -> dict[str, float] | None:
    """pybvh's frames per second (uncached FK) on the clip and on it repeated, and its
    largest difference from ours, or None without pybvh."""
    if importlib.util.find_spec("pybvh") is None:
        return None
    import pybvh
    from pybvh.spatial_coord import frames_to_node_positions

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = pybvh.read_bvh_file(path, world_up="+y")
    root, angles = reference.root_pos, reference.joint_angles
    long_root, long_angles = np.tile(root, (repeat, 1)), np.tile(angles, (repeat, 1, 1))

    def fk(r: np.ndarray, a: np.ndarray) -> np.ndarray:
        return frames_to_node_positions(reference, root_pos=r, joint_angles=a, centered="world")

    diff = float(np.abs(fk(root, angles) - skeleton_fk(clip).pos).max())
    return {
        "clip_fps": clip.frames / _best(20, lambda: fk(root, angles)),
        "long_fps": clip.frames * repeat / _best(3, lambda: fk(long_root, long_angles)),
        "max_diff": diff,
    }


def run(args: argparse.Namespace) -> dict:
    path = args.clip or shared_mocap()
    if not Path(path).is_file():
        raise InputError(f"{path}: no such clip (give one, or set REACHCTL_SCENES)")
    if args.repeat < 1:
        raise InputError(f"--repeat must be at least 1, got {args.repeat}")
    clip = read_bvh(path)
    long = Clip(clip.skeleton, np.tile(clip.motion, (args.repeat, 1)), clip.frame_time)
    ours = {
        "clip_fps": clip.frames / _best(20, lambda: skeleton_fk(clip)),
        "long_fps": long.frames / _best(3, lambda: skeleton_fk(long)),
        "velocity_fps": clip.frames / _best(20, lambda: site_velocity(clip, args.site)),
    }
    peer = _peer(Path(path), clip, args.repeat)
    nodes = len(clip.skeleton.nodes)
    print(f"{path}: {clip.frames} frames, {nodes} nodes; long capture ×{args.repeat}")
    print(f"{'':<28}{'clip fps':>12}{'long fps':>12}")
    print(f"{'reachctl skeleton_fk':<28}{ours['clip_fps']:>12,.0f}{ours['long_fps']:>12,.0f}")
    if peer is None:
        print("pybvh: not installed (pip install 'reachctl[bench]')")
    else:
        print(
            f"{'pybvh 0.9 (uncached FK)':<28}{peer['clip_fps']:>12,.0f}{peer['long_fps']:>12,.0f}"
        )
        print(
            f"reachctl / pybvh: {ours['clip_fps'] / peer['clip_fps']:.2f}× on the clip,"
            f" {ours['long_fps'] / peer['long_fps']:.2f}× on the long capture; largest"
            f" difference {peer['max_diff']:.1e} ({peer['max_diff'] / skeleton_size(clip):.1e}"
            " of the skeleton's size)"
        )
    print(f"{args.site} velocity (Jacobian × captured rates): {ours['velocity_fps']:,.0f} frames/s")
    return {
        "clip": str(path),
        "frames": clip.frames,
        "repeat": args.repeat,
        "reachctl": ours,
        "pybvh": peer,
    }
