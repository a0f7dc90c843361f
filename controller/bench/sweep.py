"""``reachctl bench sweep``: a design sweep (config/sweeps/arm7_design.toml: 12 variants of
arm7 on its 6 tasks) on local worker processes and on a Dask LocalCluster, with 1 and 2
workers, in this run: tasks per second, the start-up of each executor, and the per-job round
trip of a job that does nothing (the executor's own overhead). Before the timed run every
worker has imported reachctl and run one task (its first-call costs paid). The rows of every
run are compared with the first (the wall times left out): they must be identical. The Dask
runs need the ``cluster`` extra.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from reachctl.controller.bundled import config_dir
from reachctl.controller.cluster.executor import Executor, make_executor
from reachctl.controller.cluster.work import Done, Work, execute
from reachctl.controller.sweep.design import comparable, load_sweep, sweep_work

RUNS = (("local", 1), ("local", 2), ("dask", 1), ("dask", 2))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sweep",
        default=str(config_dir() / "sweeps" / "arm7_design.toml"),
        help="the sweep file to run",
    )
    parser.add_argument(
        "--noops", type=int, default=200, help="empty jobs timed per executor (default 200)"
    )


def noop(job: int) -> int:
    """A job that does nothing: its round trip is the executor's overhead."""
    return job


def _noop_work(count: int) -> Work:
    return Work("noop", noop, list(range(count)), [1] * count, lambda job, _: job, "noop")


def _warm_work(work: Work, count: int) -> Work:
    """``count`` copies of the first task of the first chunk: enough for every worker to run
    one while the others are busy."""
    first = replace(work.jobs[0], tasks=work.jobs[0].tasks[:1])
    return replace(work, jobs=[first] * count, sizes=[1] * count)


class _Held:
    """An executor that ``execute`` does not close, so that one can be timed several times."""

    def __init__(self, inner: Executor) -> None:
        self.inner = inner
        self.name = inner.name
        self.workers = inner.workers

    def submit(self, fn: Callable[[Any], Any], job: Any) -> Any:
        return self.inner.submit(fn, job)

    def wait_any(self, futures: Sequence[Any]) -> set[Any]:
        return self.inner.wait_any(futures)

    def close(self) -> None:
        pass


def _timed(work: Work, executor: Executor) -> tuple[float, Done]:
    start = time.perf_counter()
    done = execute(work, _Held(executor))
    return time.perf_counter() - start, done


def _one(kind: str, workers: int, work: Work, noops: int) -> tuple[dict[str, float], list[Any]]:
    start = time.perf_counter()
    executor = make_executor(kind, workers)
    try:
        _timed(_noop_work(4 * workers), executor)  # the workers started and importing
        startup = time.perf_counter() - start
        _timed(_warm_work(work, 3 * workers), executor)
        noop_time, _ = _timed(_noop_work(noops), executor)
        elapsed, done = _timed(work, executor)
    finally:
        executor.close()
    tasks = sum(work.sizes)
    return {
        "startup_s": startup,
        "elapsed_s": elapsed,
        "tasks_per_s": tasks / elapsed,
        "ms_per_task": 1e3 * elapsed * workers / tasks,
        "noop_ms": 1e3 * noop_time / noops,
        "retried": done.tally.retried,
        "failed": done.tally.failed,
    }, done.chunks


def run(args: argparse.Namespace) -> dict[str, Any]:
    sweep = load_sweep(args.sweep)
    work = sweep_work(sweep)
    tasks, jobs = sum(work.sizes), len(work.jobs)
    print(f"sweep {sweep.name}: {len(sweep.variants)} variants × {len(sweep.suite.tasks)} tasks")
    print(f"  {tasks} tasks in {jobs} chunks; noop: {args.noops} empty jobs")
    print(
        f"  {'executor':<9}{'workers':>8}{'start s':>9}{'tasks/s':>9}{'ms/task':>9}"
        f"{'noop ms':>9}  rows"
    )
    figures: dict[str, Any] = {"tasks": tasks, "chunks": jobs}
    reference: list[Any] | None = None
    for kind, workers in RUNS:
        one, chunks = _one(kind, workers, work, args.noops)
        rows = comparable([r for chunk in chunks for r in chunk])
        reference = reference if reference is not None else rows
        one["identical"] = rows == reference
        figures[f"{kind}_{workers}"] = one
        print(
            f"  {kind:<9}{workers:>8}{one['startup_s']:>9.2f}{one['tasks_per_s']:>9.1f}"
            f"{one['ms_per_task']:>9.1f}{one['noop_ms']:>9.2f}  "
            + ("identical" if one["identical"] else "DIFFERENT")
            + (
                f" ({one['retried']} chunks retried, {one['failed']} failed)"
                if one["retried"]
                else ""
            )
        )
    for workers in (1, 2):
        local, dask = figures[f"local_{workers}"], figures[f"dask_{workers}"]
        overhead = (dask["elapsed_s"] - local["elapsed_s"]) * workers / tasks
        figures[f"dask_overhead_ms_per_task_{workers}"] = 1e3 * overhead
        print(
            f"  dask against local with {workers} worker{'s' if workers > 1 else ''}:"
            f" {1e3 * overhead:+.2f} ms per task (worker time), noop round trip"
            f" {dask['noop_ms']:.2f} ms against {local['noop_ms']:.2f} ms"
        )
    speedup = figures["local_2"]["tasks_per_s"] / figures["local_1"]["tasks_per_s"]
    figures["speedup_2_workers_local"] = speedup
    figures["speedup_2_workers_dask"] = (
        figures["dask_2"]["tasks_per_s"] / figures["dask_1"]["tasks_per_s"]
    )
    print(f"  2 workers / 1: local {speedup:.2f}×, dask {figures['speedup_2_workers_dask']:.2f}×")
    return figures
