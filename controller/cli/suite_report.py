"""The text, JSON and JUnit XML of a suite's results, as ``reachctl check`` writes them (not a
command)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

from reachctl.controller.cli.output import (
    actuators_text,
    assumed_text,
    would_pass_json,
    would_pass_text,
)
from reachctl.controller.suites.load import Suite
from reachctl.controller.suites.results import TaskResult


def servos_line(suite: Suite) -> str:
    """What drives the suite's arm, said once, and the servo model assumed if it names none."""
    line = f"{suite.name}: {actuators_text(suite.servo_note)}"
    if suite.servo_assumed and suite.servo_note is not None:
        line += f"; {assumed_text(suite.servo_note)} (give servo in [suite])"
    return line


def summary_table(suite: Suite, results: list[TaskResult]) -> str:
    """The results as a text table, one line per task, and a closing count."""
    width = max([len("task"), *(len(r.task.name) for r in results)])
    outcome_width = max([len("outcome"), *(len(r.outcome) for r in results)]) + 2
    lines = [
        f"{'task':<{width}}  {'expect':<12}{'outcome':<{outcome_width}}{'pos err mm':>11}"
        f"{'settle s':>10}{'effort %':>10}{'ms':>8}  result"
    ]
    for r in results:
        rep = r.report
        pos = rep.get("final_pos_err")
        settle = rep.get("settle_time")
        effort = rep.get("peak_effort_ratio")
        lines.append(
            f"{r.task.name:<{width}}  {r.task.expect:<12}{r.outcome:<{outcome_width}}"
            f"{'-' if pos is None else f'{1e3 * pos:.1f}':>11}"
            f"{'-' if settle is None else f'{settle:.2f}':>10}"
            f"{'-' if effort is None else f'{100 * effort:.0f}':>10}"
            f"{1e3 * r.wall_time:>8.0f}  {'ok' if r.matched else 'UNEXPECTED'}"
        )
        if not r.matched:
            for reason in (r.error,) if r.error else r.failures or ("passed",):
                lines.append(f"{'':<{width}}    {reason}")
            for line in would_pass_text(r.would_pass):
                lines.append(f"{'':<{width}}    {line}")
    unexpected = sum(not r.matched for r in results)
    lines.append(
        f"{suite.name}: {len(results)} tasks, {len(results) - unexpected} as expected,"
        f" {unexpected} unexpected"
    )
    return "\n".join(lines)


def junit_xml(suite: Suite, results: list[TaskResult], elapsed: float) -> ET.ElementTree:
    """JUnit XML: one testcase per task, a failure where the outcome is not the expected one."""
    failures = sum(not r.matched and not r.error for r in results)
    errors = sum(bool(r.error) for r in results)
    root = ET.Element(
        "testsuites",
        name="reachctl check",
        tests=str(len(results)),
        failures=str(failures),
        errors=str(errors),
        time=f"{elapsed:.3f}",
    )
    node = ET.SubElement(
        root,
        "testsuite",
        name=suite.name,
        tests=str(len(results)),
        failures=str(failures),
        errors=str(errors),
        time=f"{elapsed:.3f}",
        file=str(suite.path),
    )
    for r in results:
        case = ET.SubElement(
            node, "testcase", classname=suite.name, name=r.task.name, time=f"{r.wall_time:.3f}"
        )
        if r.error:
            ET.SubElement(case, "error", message=r.error).text = r.error
        elif not r.matched:
            message = f"expected {r.task.expect}, got {r.outcome}"
            ET.SubElement(case, "failure", message=message).text = "\n".join(
                r.failures or ("the reach passed",)
            )
        if r.failures:
            ET.SubElement(case, "system-out").text = "\n".join(r.failures)
    ET.indent(root)
    return ET.ElementTree(root)


def check_json(
    suite: Suite, results: list[TaskResult], elapsed: float, jobs: int, executor: str = "local"
) -> dict[str, Any]:
    """The results as one JSON object: the counts, then each task with its report."""
    unexpected = [r for r in results if not r.matched]
    return {
        "suite": suite.name,
        "file": str(suite.path),
        "ok": not unexpected,
        "servos": servos_line(suite),
        "tasks": len(results),
        "unexpected": len(unexpected),
        "elapsed": elapsed,
        "jobs": jobs,
        "executor": executor,
        "results": [
            {
                "name": r.task.name,
                "expect": r.task.expect,
                "outcome": r.outcome,
                "matched": r.matched,
                "error": r.error or None,
                "report": r.report,
                "would_pass": would_pass_json(r.would_pass),
            }
            for r in results
        ],
    }
