"""``reachctl sweep SWEEP.toml``: a task suite on every design variant of its arm (link
lengths, servo models, payload), a table of variants against outcomes.

Results go to a JSON Lines file as chunks finish (``--results``); ``--resume`` keeps what an
interrupted run wrote. Exit status 0, 1 when a chunk of tasks could not be run (error rows),
2 for a bad sweep file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from reachctl.controller.cli.args import add_executor, add_json, executor_from
from reachctl.controller.cli.sweep_report import run_chunks, sweep_json, sweep_text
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
    done, elapsed, run_info = run_chunks(
        work, executor_from(args), "task", sweep.name, results=results, resume=args.resume
    )
    summary = sweep_json(sweep, done.chunks, elapsed, {**run_info, "results": str(results)})
    print(json.dumps(summary) if args.json else sweep_text(summary))
    return 1 if summary["errors"] else 0
