"""``reachctl sweep SWEEP.toml``: a task suite on every design variant of its arm (link
lengths, servo models, payload), a table of variants against outcomes.

Results go to a JSON Lines file as chunks finish (``--results``); ``--resume`` keeps what an
interrupted run wrote. Exit status 0, 1 when a chunk of tasks could not be run (error rows),
2 for a bad sweep file.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from reachctl.controller.cli.args import add_executor, add_json, executor_from
from reachctl.controller.cli.sweep_report import progress, sweep_json, sweep_text
from reachctl.controller.cluster.work import execute
from reachctl.controller.sweep.design import load_sweep, sweep_work


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "sweep",
        help="run a task suite on design variants of its arm (lengths, servos, payload)",
        description="Compile every combination of the sweep file's parameters (link lengths,"
        " servo models, payload at the end effector) through MjSpec, run the suite's tasks on"
        " each and print a table of variants against outcomes.",
    )
    parser.add_argument("sweep", type=Path, help="a TOML sweep file")
    parser.add_argument(
        "--results",
        type=Path,
        metavar="FILE.jsonl",
        help="where rows are written as chunks finish (default: SWEEP.results.jsonl in the"
        " current folder)",
    )
    parser.add_argument(
        "--resume", action="store_true", help="keep the chunks already in the results file"
    )
    add_executor(parser)
    add_json(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    sweep = load_sweep(args.sweep)
    results = args.results or Path(f"{args.sweep.stem}.results.jsonl")
    work = sweep_work(sweep)
    executor = executor_from(args)
    advance, close = progress(sum(work.sizes), "task", sweep.name)
    started = time.perf_counter()
    try:
        done = execute(
            work,
            executor,
            results=results,
            resume=args.resume,
            progress=lambda index, _rows: advance(work.sizes[index]),
        )
    finally:
        close()
    elapsed = time.perf_counter() - started
    run_info = {
        "executor": executor.name,
        "workers": executor.workers,
        "results": str(results),
        "resumed": done.resumed,
        "resumed_items": done.resumed_items,
        "retried": done.tally.retried,
        "failed": done.tally.failed,
    }
    summary = sweep_json(sweep, done.chunks, elapsed, run_info)
    print(json.dumps(summary) if args.json else sweep_text(summary))
    return 1 if summary["errors"] else 0
