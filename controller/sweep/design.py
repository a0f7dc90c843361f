"""Design sweeps: a task suite run on every variant of its arm.

A sweep file names the suite (its arm is the base) and the parameters to vary::

    [sweep]
    name = "planar2-links"        # default: the file's stem
    suite = "planar2_tasks.toml"  # relative to the sweep file
    chunk = 4                     # tasks per chunk (default: the whole suite)

    [vary]                        # every combination, in this order
    "length.link2" = [0.20, 0.25, 0.30]   # m: the distance of body link2 from its parent
    servo = ["xm430_w350", "xl430_w250"]  # every joint; "servo.JOINT" for one joint
    payload = [0.0, 0.2]                  # kg at the end effector

Chunk (v, k) runs chunk k of the suite's tasks on variant v; a worker compiles each variant
once (``cluster.work.cached``). Rows come back in variant, then task order.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from reachctl.controller.cluster.log import fingerprint
from reachctl.controller.cluster.work import Work, cached
from reachctl.controller.config.toml import TomlTable, read_toml
from reachctl.controller.errors import ConfigError, ReachctlError
from reachctl.controller.suites.load import Suite, Task, load_suite
from reachctl.controller.suites.run import run_task
from reachctl.controller.sweep.rigs import EndEffector, Variant, variant_rig

PARAMETERS = ("length.BODY", "servo", "servo.JOINT", "payload")
MAX_VARIANTS = 100_000


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep: the suite (with its tasks) and the variants of its arm."""

    path: Path
    name: str
    suite: Suite
    ee: EndEffector
    variants: tuple[Variant, ...]
    chunk: int


def _values(table: TomlTable, key: str) -> list[Any]:
    values = table.get(key, list)
    if not values:
        raise ConfigError(table.path, table.key(key), "must list at least one value")
    if key == "servo" or key.startswith("servo."):
        if not all(isinstance(v, str) for v in values):
            raise ConfigError(table.path, table.key(key), "must be a list of servo model names")
        return values
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise ConfigError(table.path, table.key(key), f"must be a list of numbers, got {values!r}")
    low, high = (0.0, 100.0) if key == "payload" else (1e-4, 10.0)
    for v in values:
        if not low <= v <= high or (key != "payload" and v <= 0):
            unit = "kg" if key == "payload" else "m"
            raise ConfigError(
                table.path, table.key(key), f"{v!r} is out of range ({low:g} to {high:g} {unit})"
            )
    return [float(v) for v in values]


def _variant(pairs: tuple[tuple[str, Any], ...]) -> Variant:
    lengths = tuple((k.removeprefix("length."), v) for k, v in pairs if k.startswith("length."))
    joints = tuple(
        sorted((k.removeprefix("servo."), v) for k, v in pairs if k.startswith("servo."))
    )
    every = next((v for k, v in pairs if k == "servo"), None)
    payload = next((v for k, v in pairs if k == "payload"), 0.0)
    name = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in pairs)
    return Variant(name or "base", lengths, every, joints, payload)


def _vary(table: TomlTable, suite: Suite) -> list[tuple[str, list[Any]]]:
    axes = []
    for key in table.data:
        head, _, tail = key.partition(".")
        known = (head == "length" and tail) or head == "servo" or key == "payload"
        if not known:
            raise ConfigError(
                table.path, table.key(key), f"unknown parameter (allowed: {', '.join(PARAMETERS)})"
            )
        if head == "servo" and suite.from_config:
            raise ConfigError(
                table.path, table.key(key), "the suite's configuration names the servos"
            )
        axes.append((key, _values(table, key)))
    return axes


def _check(
    sweep_path: Path, suite: Suite, ee: EndEffector, axes: list[tuple[str, list[Any]]]
) -> None:
    """Build the arm once with each value of each parameter: a value that cannot be built is
    reported with its key before any work starts."""
    for key, values in axes:
        for value in values:
            try:
                variant_rig(suite, ee, _variant(((key, value),)))
            except ReachctlError as exc:
                raise ConfigError(sweep_path, f"vary.{key}", f"{value!r}: {exc}") from None


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file and its suite (ConfigError naming the file and the key)."""
    path = Path(path)
    root = read_toml(path)
    root.check_keys(("sweep", "vary"))
    top = TomlTable(path, "sweep", root.get("sweep", dict))
    top.check_keys(("name", "suite", "chunk"))
    suite_path = path.parent / top.get("suite", str, what="the task suite to run")
    if not suite_path.is_file():
        raise ConfigError(path, "sweep.suite", f"{suite_path}: no such file")
    suite = load_suite(suite_path)
    rig = suite.rig()
    ee = EndEffector.of(rig.arm)
    axes = _vary(TomlTable(path, "vary", root.get("vary", dict, {})), suite)
    count = 1
    for _, values in axes:
        count *= len(values)
    if count > MAX_VARIANTS:
        raise ConfigError(path, "vary", f"{count} variants, more than {MAX_VARIANTS}")
    _check(path, suite, ee, axes)
    chunk = int(top.number("chunk", len(suite.tasks), 1, 1e6))
    variants = tuple(
        _variant(tuple(zip([k for k, _ in axes], combo)))
        for combo in itertools.product(*(values for _, values in axes))
    )
    return Sweep(path, top.get("name", str, path.stem), suite, ee, variants, chunk)


@dataclass(frozen=True)
class SweepJob:
    """Tasks ``tasks`` of the suite on variant ``index``."""

    suite: Suite
    """Without its tasks."""
    ee: EndEffector
    variant: Variant
    index: int
    tasks: tuple[Task, ...]


def _row(job: SweepJob, task: Task, result: Any) -> dict[str, Any]:
    return {
        "variant": job.index,
        "task": task.name,
        "expect": task.expect,
        "outcome": result.outcome,
        "matched": result.matched,
        "error": result.error or None,
        "report": result.report,
    }


def run_chunk(job: SweepJob) -> list[dict[str, Any]]:
    """The chunk's tasks on its variant, compiled once per worker."""
    key = ("variant", job.suite, job.ee, job.variant)
    rig = cached(key, lambda: variant_rig(job.suite, job.ee, job.variant))
    return [_row(job, t, run_task(rig, t, job.suite.allow_contacts)) for t in job.tasks]


def failed_chunk(job: SweepJob, message: str) -> list[dict[str, Any]]:
    """Error rows for the tasks of a chunk that kept failing."""
    return [
        {
            "variant": job.index,
            "task": t.name,
            "expect": t.expect,
            "outcome": "error",
            "matched": False,
            "error": message,
            "report": {},
        }
        for t in job.tasks
    ]


def sweep_work(sweep: Sweep) -> Work:
    """The chunks of ``sweep``: variant by variant, ``chunk`` tasks each."""
    base = replace(sweep.suite, tasks=())
    tasks, size = sweep.suite.tasks, sweep.chunk
    jobs = [
        SweepJob(base, sweep.ee, variant, v, tasks[i : i + size])
        for v, variant in enumerate(sweep.variants)
        for i in range(0, len(tasks), size)
    ]
    mark = fingerprint("sweep", jobs)
    return Work("sweep", run_chunk, jobs, [len(j.tasks) for j in jobs], failed_chunk, mark)


def comparable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows without what depends on the machine (each report's ``wall_time``): what must
    be the same on any executor and any number of workers, to the last digit."""
    return [
        {**r, "report": {k: v for k, v in r["report"].items() if k != "wall_time"}} for r in rows
    ]
