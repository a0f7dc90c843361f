"""Chunked work, start to finish: the chunks not yet in the results file run on an executor,
each one written as it finishes, and the rows of every chunk come back in chunk order, so
that what a sweep returns does not depend on the executor, the workers or an interruption.

Worker processes keep what a chunk builds (a compiled model, a rig) in ``cached``, so a
worker compiles a model once however many of its chunks it runs.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from reachctl.controller.cluster import executor as ex
from reachctl.controller.cluster.log import ResultsLog

T = TypeVar("T")
CACHE_SIZE = 8
"""Built values a worker keeps (the most recently used)."""
_CACHE: OrderedDict[Hashable, Any] = OrderedDict()
_LOCK = threading.Lock()


def cached(key: Hashable, build: Callable[[], T]) -> T:
    """``build()`` once per worker (and thread) for ``key``; later calls get the same value."""
    full = (key, threading.get_ident())
    with _LOCK:
        if full in _CACHE:
            _CACHE.move_to_end(full)
            return _CACHE[full]
    value = build()
    with _LOCK:
        _CACHE[full] = value
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return value


@dataclass(frozen=True)
class Work:
    """``run(job)`` for every job: JSON-able rows of ``sizes[i]`` items for job i;
    ``failed(job, message)`` the rows of a job that kept failing."""

    kind: str
    run: Callable[[Any], Any]
    jobs: Sequence[Any]
    sizes: Sequence[int]
    failed: Callable[[Any, str], Any]
    fingerprint: str


@dataclass
class Done:
    """The rows of every chunk in chunk order, and how they came."""

    chunks: list[Any]
    resumed: int = 0
    """Chunks read back from the results file."""
    resumed_items: int = 0
    tally: ex.Tally = field(default_factory=ex.Tally)


def execute(
    work: Work,
    executor: ex.Executor,
    *,
    results: Path | None = None,
    resume: bool = False,
    progress: Callable[[int, Any], None] | None = None,
    retries: int = ex.RETRIES,
) -> Done:
    """Run the chunks of ``work`` not yet in ``results`` (with ``resume``) on ``executor``,
    writing each to ``results`` as it finishes; ``progress(index, rows)`` after each chunk
    (first the ones read back). The
    executor is closed on return and on any error or Ctrl-C."""
    log = None
    try:
        if results is not None:
            log = ResultsLog(results, work.kind, work.fingerprint, resume)
        done: dict[int, Any] = dict(log.done) if log is not None else {}
        resumed = len(done)
        if progress is not None:
            for index in sorted(done):
                progress(index, done[index])
        todo = [i for i in range(len(work.jobs)) if i not in done]
        tally = ex.Tally()
        stream = ex.run(
            executor,
            work.run,
            [work.jobs[i] for i in todo],
            work.failed,
            retries=retries,
            tally=tally,
        )
        for k, rows in stream:
            index = todo[k]
            done[index] = rows
            if log is not None:
                log.add(index, rows)
            if progress is not None:
                progress(index, rows)
    finally:
        executor.close()
        if log is not None:
            log.close()
    items = sum(work.sizes[i] for i in range(len(work.jobs)) if i not in todo)
    return Done([done[i] for i in range(len(work.jobs))], resumed, items, tally)
