"""``reachctl bench ik``: IK solve rate and time per solve, TRAC-IK's protocol, with peers.

Per arm: N random configurations within the limits, their FK as targets (reachable by
construction), the seed at mid-limits, a per-solve time limit (5 ms), failures counted in the
mean. Full pose at 1e-5 m and 1e-5 rad for dls ("pose" rows); position at 1e-4 m for ccd,
fabrik, dls and, where it applies, analytic ("position" rows). A "pose, warm" row seeds each
solve from the previous solution along a random walk of targets, as a control loop would.
A "pose, at answer" row seeds each solve at its own solution: the fixed cost of one ``solve``
call. Every row's median is also given as a multiple of one mj_kinematics call of the arm's
model timed during the row (``ref µs``), the figure that carries across machines; "≤1 ms %" is
the share solved within 1 ms. Every result is checked with MuJoCo's own mj_kinematics on the
arm's model, after its row's solves (which run back to back, like the reference's calls). With
the ``bench`` extra installed, the peers (:mod:`bench.ik_peers`: ikpy, mink, Robotics
Toolbox's C++ ik_LM, TRAC-IK) solve the first ``--peer-n`` of the same targets in the
same run (their speed ratio is taken over that subset), also checked with MuJoCo, each peer's
FK compared with MuJoCo's first. First of all, solve_batch on 10,000 position targets on 2
threads (before a peer has started threads of its own).
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import mujoco
import numpy as np

from reachctl.controller.bench.ik_peers import Truth, installed
from reachctl.controller.bundled import SHARED_SCENES, shared_scene
from reachctl.controller.ik import Target, solve, solve_batch
from reachctl.controller.ik.analytic import applies as analytic_applies
from reachctl.controller.model.arm import Arm, load_arm
from reachctl.controller.model.kinematics import forward_batch

POSE_ARMS = ("arm6", "arm7", "iiwa14")
POSITION_ARMS = ("chain10", "arm6", "desk4")
POSE_TOL = 1e-5
POSITION_TOL = 1e-4
REFERENCE_EVERY = 250
"""Every this many solves a row times 100 mj_kinematics of the arm's model: the machine's speed
during the row (their median is printed beside it)."""
BATCH_THREADS = 2
"""Threads of the solve_batch row (the goal is stated for 2 cores)."""
BATCH_RUNS = 5
"""Runs of the solve_batch row, each after its own reference (2,000 mj_kinematics); the medians
of the times and of the ratios are printed."""
BATCH_REST = 0.05
"""Seconds of rest before a run's reference, so that the threads of the run before have stopped
spinning and do not slow it."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, default=10_000, help="targets per arm (default 10000)")
    parser.add_argument(
        "--peer-n", type=int, default=500, help="of those, how many each peer solves too"
    )
    parser.add_argument("--no-peers", action="store_true", help="skip the peers")
    parser.add_argument("--time-limit", type=float, default=0.005, help="seconds per solve")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--pose-arms", nargs="*", default=list(POSE_ARMS), metavar="ARM")
    parser.add_argument("--position-arms", nargs="*", default=list(POSITION_ARMS), metavar="ARM")
    parser.add_argument(
        "--batch-n", type=int, default=10_000, help="targets of the batch run (0: none)"
    )


def _load(name: str) -> Arm:
    if name in SHARED_SCENES:
        return load_arm(*shared_scene(name))
    return load_arm(name)


def _targets(arm: Arm, n: int, rng: np.random.Generator, pose: bool) -> tuple[np.ndarray, list]:
    lo, hi = arm.span
    q = rng.uniform(lo, hi, size=(n, arm.dof))
    fk = forward_batch(arm, q)
    quats = fk.quat
    return q, [Target.make(p, quat=qq if pose else None) for p, qq in zip(fk.pos, quats)]


def _walk(arm: Arm, n: int, rng: np.random.Generator) -> list[Target]:
    """Targets along a random walk in joint space (steps of about 0.05 rad per joint)."""
    lo, hi = arm.span
    q = np.empty((n, arm.dof))
    q[0] = arm.mid
    for i in range(1, n):
        q[i] = np.clip(q[i - 1] + rng.normal(0.0, 0.05, arm.dof), lo, hi)
    fk = forward_batch(arm, q)
    return [Target.make(p, quat=qq) for p, qq in zip(fk.pos, fk.quat)]


def _summary(times: list[float], ok: list[bool], iters: list[int] | None) -> dict:
    t = np.asarray(times) * 1e6
    fast = np.asarray(ok) & (t <= 1000.0)
    return {"n": len(t), "solved": float(np.mean(ok)), "median_us": float(np.median(t)),
            "mean_us": float(t.mean()), "p95_us": float(np.percentile(t, 95)),
            "solved_1ms": float(np.mean(fast)),
            "mean_iter": None if iters is None else float(np.mean(iters))}  # fmt: skip


def _reference_us(truth: Truth, calls: int = 100) -> float:
    """µs per mj_kinematics of the arm's model in a Python loop, over ``calls`` calls."""
    model, data = truth.arm.model, truth.data
    start = time.perf_counter()
    for _ in range(calls):
        mujoco.mj_kinematics(model, data)
    return (time.perf_counter() - start) / calls * 1e6


def _solved(arm: Arm, truth: Truth, targets: list[Target], solutions: list[np.ndarray],
            tol: float, limits: bool = True) -> list[bool]:  # fmt: skip
    """Which solutions MuJoCo's FK puts within ``tol`` of their targets (and, with ``limits``,
    within the joint limits: ours; the peers keep to their own bounds)."""
    ok = []
    for q, target in zip(solutions, targets):
        pos_err, rot_err = truth.errors(q, target)
        ok.append(pos_err <= tol * 1.0001 and rot_err <= tol * 1.0001
                  and (not limits or bool(arm.within_limits(q, 1e-12))))  # fmt: skip
    return ok


def _ours(arm: Arm, targets: list[Target], method: str, tol: float, time_limit: float, truth: Truth,
          seeds: str | list[np.ndarray] = "mid") -> tuple[dict, list, list]:  # fmt: skip
    """Our row: each solve seeded at mid-range, from the previous solution ("warm") or from the
    given ``seeds``; also the times (s) and the solutions. The solves run back to back, as the
    reference's calls do; MuJoCo checks them afterwards."""
    times, iters, references, solutions = [], [], [], []
    q0 = arm.mid
    for i, target in enumerate(targets):
        if not isinstance(seeds, str):
            q0 = seeds[i]
        if i % REFERENCE_EVERY == 0:
            references.append(_reference_us(truth))
        start = time.perf_counter()
        res = solve(arm, target, q0, method, pos_tol=tol, rot_tol=tol, time_limit=time_limit)
        times.append(time.perf_counter() - start)
        iters.append(res.iterations)
        solutions.append(res.q)
        if seeds == "warm":
            q0 = res.q
    row = _summary(times, _solved(arm, truth, targets, solutions, tol), iters)
    row["reference_us"] = float(np.median(references))
    row["vs_reference"] = row["median_us"] / row["reference_us"]
    return row, times, solutions


def _peer(cls: type, arm: Arm, targets: list[Target], tol: float, time_limit: float,
          truth: Truth, rng: np.random.Generator) -> dict:  # fmt: skip
    peer = cls(arm, truth, rng)
    times, solutions = [], []
    for target in targets:
        start = time.perf_counter()
        solutions.append(peer.solve(target, arm.mid, tol, time_limit))
        times.append(time.perf_counter() - start)
    row = _summary(times, _solved(arm, truth, targets, solutions, tol, limits=False), None)
    row["fk_check_m"] = peer.fk_check
    return row


def _print_row(arm: str, mode: str, method: str, row: dict, ratio: str = "") -> None:
    iters = f"{'-':>8}" if row["mean_iter"] is None else f"{row['mean_iter']:8.1f}"
    reference = row.get("reference_us")
    ref = f"{'-':>7}" if reference is None else f"{reference:7.2f}"
    times = f"{'-':>6}" if reference is None else f"{row['median_us'] / reference:6.1f}"
    print(f"{arm:<9}{mode:<17}{method:<11}{row['n']:>6}{100 * row['solved']:>8.2f}"
          f"{100 * row['solved_1ms']:>8.2f}{row['median_us']:>9.1f}{row['mean_us']:>9.1f}"
          f"{row['p95_us']:>9.1f}{iters}{ref}{times}  {ratio}")  # fmt: skip


def _print_header(args: argparse.Namespace) -> None:
    print(
        f"{args.n} targets per arm from FK of random configurations, seed at mid-limits, "
        f"{1e3 * args.time_limit:g} ms limit; solved = MuJoCo FK within tolerance and limits"
    )
    print(
        "ref µs: one mj_kinematics of the arm's model in a Python loop, timed during the row"
        " (the machine's speed then); ×ref: the median over it"
    )
    print(
        f"{'arm':<9}{'mode':<17}{'method':<11}{'n':>6}{'solved%':>8}{'≤1ms%':>8}{'median':>9}"
        f"{'mean':>9}{'p95 µs':>9}{'mean it':>8}{'ref µs':>7}{'×ref':>6}"
        "  median of peer / ours"
    )


def _plan(args: argparse.Namespace) -> list[tuple[str, str, str, float]]:
    """(arm, mode, method, tolerance) of every row of ours, in order."""
    plan = [(name, "pose", "dls", POSE_TOL) for name in args.pose_arms]
    for name in args.position_arms:
        methods = ["ccd", "fabrik", "dls"]
        if analytic_applies(_load(name)):
            methods.append("analytic")
        plan += [(name, "position", m, POSITION_TOL) for m in methods]
    return plan


def _peer_rows(peers: list[Any], arm: Arm, targets: list[Target], times: list[float],
               tol: float, args: argparse.Namespace, truth: Truth,
               rng: np.random.Generator) -> list[tuple[str, dict]]:  # fmt: skip
    """Each peer on the first ``args.peer_n`` targets, with its median over ours."""
    subset = targets[: args.peer_n]
    ours_subset = float(np.median(np.asarray(times[: args.peer_n]) * 1e6))
    rows = []
    for cls in peers:
        peer_row = _peer(cls, arm, subset, tol, args.time_limit, truth, rng)
        peer_row["speedup_median"] = peer_row["median_us"] / ours_subset
        rows.append((cls.name, peer_row))
    return rows


def _extra_rows(arm: Arm, name: str, targets: list[Target], solutions: list[np.ndarray],
                args: argparse.Namespace, truth: Truth, seed: int) -> list[dict]:  # fmt: skip
    """Ours along a random walk, each solve seeded from the previous solution ("pose, warm"),
    and each target seeded at its own solution ("pose, at answer": the fixed cost)."""
    walk = _walk(arm, args.n, np.random.default_rng([args.seed, 99, seed]))
    rows = []
    for mode, these, seeds in (
        ("pose, warm", walk, "warm"),
        ("pose, at answer", targets, solutions),
    ):
        row, _, _ = _ours(arm, these, "dls", POSE_TOL, args.time_limit, truth, seeds)
        _print_row(name, mode, "dls", row)
        rows.append({"arm": name, "mode": mode, "method": "dls", "tol": POSE_TOL, **row})
    return rows


def _one_row(name: str, mode: str, method: str, tol: float, args: argparse.Namespace,
             peers: list[Any], rng: np.random.Generator, index: int) -> list[dict]:  # fmt: skip
    """Our row of (name, mode, method) with its peers (pose rows) and, for the first pose row
    of an arm, its warm and at-answer rows."""
    arm = _load(name)
    truth = Truth(arm)
    pose = mode == "pose"
    _, targets = _targets(arm, args.n, np.random.default_rng([args.seed, index]), pose)
    solve(arm, targets[0], None, method, pos_tol=tol, rot_tol=tol)  # warm the caches
    row, times, solutions = _ours(arm, targets, method, tol, args.time_limit, truth)
    peer_rows = _peer_rows(peers if pose else [], arm, targets, times, tol, args, truth, rng)
    _print_row(
        name, mode, method, row, ", ".join(f"{r['speedup_median']:.2f}× {n}" for n, r in peer_rows)
    )
    rows = [{"arm": name, "mode": mode, "method": method, "tol": tol, **row}]
    for peer_name, peer_row in peer_rows:
        _print_row(
            name, mode, peer_name, peer_row, f"(its FK vs MuJoCo {peer_row['fk_check_m']:.1e})"
        )
        rows.append({"arm": name, "mode": mode, "method": peer_name, "tol": tol, **peer_row})
    if pose:
        rows += _extra_rows(arm, name, targets, solutions, args, truth, index)
    return rows


def run(args: argparse.Namespace) -> dict:
    rng = np.random.default_rng(args.seed)
    batch = _batch(args) if args.batch_n > 0 else None  # before any peer starts its threads
    peers, skipped = installed(args.no_peers)
    _print_header(args)
    rows: list[dict[str, object]] = []
    for name, mode, method, tol in _plan(args):
        rows += _one_row(name, mode, method, tol, args, peers, rng, len(rows))
    print(
        "peers: built from the arm's fixed transforms (ikpy a URDF-link chain, Robotics Toolbox"
        " an ETS with its C++ ik_LM, TRAC-IK a URDF written from them; mink on the MjModel),"
        " each one's FK checked against MuJoCo (the worst deviation is printed). ikpy and"
        " ik_LM have no time limit; mink and TRAC-IK run to the same limit; one seed each."
    )
    for line in skipped:
        print(line)
    print("timings vary with the machine's load: compare the ratios within one run")
    settings = {"n": args.n, "peer_n": args.peer_n, "time_limit": args.time_limit}
    return {**settings, "rows": rows, "batch": batch, "skipped_peers": skipped}


def _batch(args: argparse.Namespace) -> dict:
    import numba  # solve_batch's threads

    arm = _load("arm6")
    threads = max(1, min(BATCH_THREADS, os.cpu_count() or 1, numba.get_num_threads()))
    numba.set_num_threads(threads)
    q, _ = _targets(arm, args.batch_n, np.random.default_rng([args.seed, 7]), False)
    pos = forward_batch(arm, q).pos
    truth = Truth(arm)
    solve_batch(arm, pos[:100])
    runs, ratios = [], []
    for _ in range(BATCH_RUNS):
        time.sleep(BATCH_REST)
        reference = _reference_us(truth, 2000)
        start = time.perf_counter()
        res = solve_batch(arm, pos, pos_tol=POSE_TOL)
        runs.append((time.perf_counter() - start) / args.batch_n * 1e6)
        ratios.append(runs[-1] / reference)
    per_solve, ratio = float(np.median(runs)), float(np.median(ratios))
    print(
        f"solve_batch: arm6, {args.batch_n} position targets at 1e-5 m on {threads} threads"
        f" (median of {BATCH_RUNS} runs): {per_solve:.2f} µs per solve = {ratio:.1f}× ref"
        f" ({per_solve / ratio:.2f} µs), {100 * res.converged.mean():.2f} % converged,"
        f" {res.iterations.mean():.1f} steps"
    )
    return {"arm": "arm6", "n": args.batch_n, "threads": threads, "per_solve_us": per_solve,
            "reference_us": per_solve / ratio, "vs_reference": ratio,
            "solves_per_s": 1e6 / per_solve, "converged": float(res.converged.mean())}  # fmt: skip
