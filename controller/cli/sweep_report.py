"""The text and JSON of workspace maps and design sweeps, and their run behind a progress bar
(tqdm, on a terminal only), as ``reachctl workspace`` and ``reachctl sweep`` print them (not a
command)."""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from reachctl.controller.cluster.executor import Executor
from reachctl.controller.cluster.work import Done, Work, execute
from reachctl.controller.sim.report import REASONS
from reachctl.controller.sweep.design import Sweep
from reachctl.controller.sweep.workspace import WorkspaceMap, WorkspaceSpec


def progress(total: int, unit: str, what: str) -> tuple[Callable[[int], None], Callable[[], None]]:
    """(advance(n), close()) of a bar with rate and time left, on stderr when it is a terminal
    (nothing otherwise, so that --json and piped output stay clean)."""
    from tqdm import tqdm

    bar = tqdm(
        total=total,
        unit=unit,
        desc=what,
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
        dynamic_ncols=True,
        leave=True,
    )
    return bar.update, bar.close


def run_chunks(
    work: Work, executor: Executor, unit: str, what: str, *, results: Path | None, resume: bool
) -> tuple[Done, float, dict[str, Any]]:
    """Execute ``work`` on ``executor`` (cluster.work.execute) behind a progress bar of its
    items (``unit``, labelled ``what``): what came back, the seconds it took, and the run's
    facts (executor, workers, chunks resumed, retried and failed) as the summaries take them."""
    advance, close = progress(sum(work.sizes), unit, what)
    started = time.perf_counter()
    try:
        done = execute(
            work,
            executor,
            results=results,
            resume=resume,
            progress=lambda index, _rows: advance(work.sizes[index]),
        )
    finally:
        close()
    elapsed = time.perf_counter() - started
    run = {
        "executor": executor.name,
        "workers": executor.workers,
        "resumed": done.resumed,
        "resumed_items": done.resumed_items,
        "retried": done.tally.retried,
        "failed": done.tally.failed,
    }
    return done, elapsed, run


def _span(values: np.ndarray) -> str:
    return f"{values[0]:+.3f}..{values[-1]:+.3f}" if len(values) > 1 else f"{values[0]:+.3f}"


def workspace_json(
    name: str, spec: WorkspaceSpec, wmap: WorkspaceMap, elapsed: float, run: dict[str, Any]
) -> dict[str, Any]:
    """The map's summary as one JSON object (the arrays are in the npz)."""
    reached = wmap.reached
    manip = wmap.manipulability[reached]
    out: dict[str, Any] = {
        "arm": name,
        "points": len(reached),
        "shape": [int(n) for n in wmap.shape],
        "quat": None if spec.quat is None else list(spec.quat),
        "reached": int(reached.sum()),
        "manipulability": {
            "min": float(manip.min()) if manip.size else None,
            "median": float(np.median(manip)) if manip.size else None,
            "max": float(manip.max()) if manip.size else None,
        },
        "min_limit_margin": float(wmap.limit_margin[reached].min()) if reached.any() else None,
        "errors": int(np.count_nonzero(wmap.error != "")),
        "elapsed": elapsed,
        **run,
    }
    if wmap.outcome is not None:
        out["outcomes"] = dict(Counter(wmap.outcome.tolist()))
    return out


def workspace_text(summary: dict[str, Any], wmap: WorkspaceMap) -> str:
    """The summary as lines of text."""
    axes = [np.unique(wmap.points[:, k]) for k in range(3)]
    n, reached = summary["points"], summary["reached"]
    shape = " × ".join(str(s) for s in summary["shape"])
    lines = [
        f"{summary['arm']}: {n} points ({shape}; x {_span(axes[0])}, y {_span(axes[1])},"
        f" z {_span(axes[2])} m), "
        + ("position only" if summary["quat"] is None else f"quat {summary['quat']}"),
        f"  reached {reached} ({100 * reached / max(n, 1):.1f}%)",
    ]
    manip = summary["manipulability"]
    if manip["max"] is not None:
        lines.append(
            f"  manipulability {manip['min']:.4g} to {manip['max']:.4g} (median"
            f" {manip['median']:.4g}); smallest joint-limit margin"
            f" {summary['min_limit_margin']:.3f}"
        )
    if "outcomes" in summary:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(summary["outcomes"].items()))
        lines.append(f"  validated from home: {counts}")
    if summary["errors"]:
        lines.append(f"  {summary['errors']} points not computed (errors: see the npz)")
    lines.append(_run_line(summary, n, "points"))
    return "\n".join(lines)


def _run_line(summary: dict[str, Any], items: int, unit: str) -> str:
    elapsed = summary["elapsed"]
    workers = summary["workers"]
    line = (
        f"{elapsed:.1f} s on {workers} {summary['executor']} worker{'s' if workers > 1 else ''}"
        f" ({(items - summary['resumed_items']) / max(elapsed, 1e-9):.0f} {unit}/s)"
    )
    extra = [f"{summary[k]} chunks {k}" for k in ("resumed", "retried", "failed") if summary.get(k)]
    return line + (f"; {', '.join(extra)}" if extra else "")


def _counts(outcomes: dict[str, int]) -> Counter[str]:
    """Tasks per outcome word: ``pass``, each reason a task failed for, ``error``."""
    counts: Counter[str] = Counter()
    for outcome, n in outcomes.items():
        for word in outcome.split(","):
            counts[word] += n
    return counts


def sweep_json(
    sweep: Sweep, chunks: list[Any], elapsed: float, run: dict[str, Any]
) -> dict[str, Any]:
    """Every variant with its parameters, counts and rows, as one JSON object."""
    rows = [row for chunk in chunks for row in chunk]
    variants = []
    for v, variant in enumerate(sweep.variants):
        mine = [r for r in rows if r["variant"] == v]
        efforts = [r["report"]["peak_effort_ratio"] for r in mine if r["report"]]
        variants.append(
            {
                "name": variant.name,
                "lengths": dict(variant.lengths),
                "servo": variant.servo,
                "joint_servos": dict(variant.joint_servos),
                "payload": variant.payload,
                "tasks": len(mine),
                "as_expected": sum(r["matched"] for r in mine),
                "outcomes": dict(Counter(r["outcome"] for r in mine)),
                "peak_effort_ratio": max(efforts) if efforts else None,
                "rows": mine,
            }
        )
    return {
        "sweep": sweep.name,
        "file": str(sweep.path),
        "suite": sweep.suite.name,
        "variants": variants,
        "errors": sum(r["outcome"] == "error" for r in rows),
        "elapsed": elapsed,
        **run,
    }


def sweep_text(summary: dict[str, Any]) -> str:
    """The table of variants against outcomes (tasks that passed, that failed for each
    reason), the tasks not as expected under each."""
    variants = summary["variants"]
    counts = [_counts(v["outcomes"]) for v in variants]
    seen = {word for c in counts for word in c}
    outcomes = [w for w in ("pass", *REASONS, "error") if w in seen]
    width = max([len("variant"), *(len(v["name"]) for v in variants)])
    cols = [max(len(o), 4) + 2 for o in outcomes]
    head = f"{'variant':<{width}}  {'expected':>9}" + "".join(
        f"{o:>{c}}" for o, c in zip(outcomes, cols)
    )
    lines = [f"{summary['sweep']}: suite {summary['suite']}", head + f"{'effort %':>10}"]
    for v, count in zip(variants, counts):
        effort = v["peak_effort_ratio"]
        lines.append(
            f"{v['name']:<{width}}  {v['as_expected']:>4}/{v['tasks']:<4}"
            + "".join(f"{count[o]:>{c}}" for o, c in zip(outcomes, cols))
            + (f"{100 * effort:>10.0f}" if effort is not None else f"{'-':>10}")
        )
        odd = [f"{r['task']} ({r['outcome']})" for r in v["rows"] if not r["matched"]]
        if odd:
            lines.append(f"{'':<{width}}    not as expected: {', '.join(odd)}")
    tasks = sum(v["tasks"] for v in variants)
    lines.append(_run_line(summary, tasks, "tasks"))
    return "\n".join(lines)
