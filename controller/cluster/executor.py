"""Where chunks of work run: in local worker processes (the default, no extra dependency) or
on a Dask cluster (``pip install "reachctl[cluster]"``), one interface for both.

An executor takes a picklable function and one job at a time and hands back futures; ``run``
keeps a few jobs per worker in flight, yields each job's rows as it finishes, retries a failed
job (an exception, or a worker that died under it) a bounded number of times and then yields
the rows ``failed(job, message)`` makes of it, so no job is ever dropped. It closes the
executor on any exit, Ctrl-C included.
"""

from __future__ import annotations

import asyncio
import concurrent.futures as cf
import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from reachctl.controller.errors import InputError, ReachctlError

EXECUTORS = ("local", "dask")
RETRIES = 2
"""Default number of times a failed job is run again before it becomes error rows."""
CLUSTER_HINT = 'pip install "reachctl[cluster]"'


class Executor(Protocol):
    """Runs ``fn(job)`` on its workers."""

    name: str
    workers: int
    """Jobs that can run at the same time."""

    def submit(self, fn: Callable[[Any], Any], job: Any) -> Any:
        """A future of ``fn(job)`` (``result()`` raises what the job raised)."""
        ...

    def wait_any(self, futures: Sequence[Any]) -> set[Any]:
        """The futures among ``futures`` that are done, waiting for at least one."""
        ...

    def close(self) -> None: ...


class InlineFuture:
    """The result of a job run in this process, at once."""

    def __init__(self, fn: Callable[[Any], Any], job: Any) -> None:
        self._value: Any = None
        self._error: BaseException | None = None
        try:
            self._value = fn(job)
        except Exception as exc:
            self._error = exc

    def result(self) -> Any:
        if self._error is not None:
            raise self._error
        return self._value


class InlineExecutor:
    """One worker: this process."""

    name = "local"
    workers = 1

    def submit(self, fn: Callable[[Any], Any], job: Any) -> InlineFuture:
        return InlineFuture(fn, job)

    def wait_any(self, futures: Sequence[Any]) -> set[Any]:
        return set(futures)

    def close(self) -> None:
        pass


def _stop_job(signum: int, frame: object) -> None:
    raise SystemExit(f"stopped by signal {signum}")


def _quiet_worker() -> None:
    """Ctrl-C reaches the whole process group: the parent stops the workers itself, by
    SIGTERM, which ends the job that is running (the worker then exits as it would at the end,
    tidying up what it holds)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop_job)


class ProcessExecutor:
    """``workers`` local processes (forkserver where there is one, else spawn), started at the
    first job; a pool broken by a dead worker is replaced at the next submit."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: cf.ProcessPoolExecutor | None = None

    def _start(self, preload: str) -> cf.ProcessPoolExecutor:
        context: multiprocessing.context.BaseContext
        if "forkserver" in multiprocessing.get_all_start_methods():
            server = multiprocessing.get_context("forkserver")
            server.set_forkserver_preload([preload])
            context = server
        else:
            context = multiprocessing.get_context("spawn")
        return cf.ProcessPoolExecutor(self.workers, context, initializer=_quiet_worker)

    def submit(self, fn: Callable[[Any], Any], job: Any) -> cf.Future[Any]:
        if self._pool is None:
            self._pool = self._start(fn.__module__)
        try:
            return self._pool.submit(fn, job)
        except cf.process.BrokenProcessPool:
            self._stop()
            self._pool = self._start(fn.__module__)
            return self._pool.submit(fn, job)

    def wait_any(self, futures: Sequence[Any]) -> set[Any]:
        done, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
        return set(done)

    def _stop(self) -> None:
        """Stop the workers; a job still running is ended first (SIGTERM, see _quiet_worker)."""
        if self._pool is None:
            return
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        if any(p.is_alive() for p in processes) and self._running():
            for process in processes:
                process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None

    def _running(self) -> bool:
        items = getattr(self._pool, "_pending_work_items", None)
        return bool(items)

    def close(self) -> None:
        self._stop()


class DaskExecutor:
    """A Dask client: of the scheduler at ``address``, or of a LocalCluster of ``workers``
    single-threaded processes that it starts (and on which a job whose worker dies is not
    rescheduled by Dask itself: ``run`` retries it)."""

    name = "dask"

    def __init__(self, address: str | None, workers: int) -> None:
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError(
                f"--executor dask needs dask and distributed: {CLUSTER_HINT}"
            ) from None
        self._cluster = None
        if address is None:
            try:
                with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                    self._cluster = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=":0",
                        silence_logs=50,
                    )
            except Exception as exc:
                raise ReachctlError(f"could not start a local Dask cluster: {exc}") from None
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(address, timeout=10)
            except OSError as exc:
                raise InputError(f"--address {address}: no Dask scheduler there ({exc})") from None
        threads = self._client.nthreads()
        self.workers = max(1, sum(threads.values()))

    def submit(self, fn: Callable[[Any], Any], job: Any) -> Any:
        return self._client.submit(fn, job, pure=False)

    def wait_any(self, futures: Sequence[Any]) -> set[Any]:
        from distributed import wait

        done, _ = wait(list(futures), return_when="FIRST_COMPLETED")
        return set(done)

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(kind: str, jobs: int, address: str | None = None) -> Executor:
    """The executor ``kind`` (EXECUTORS) with ``jobs`` workers; ``address``: dask only."""
    if kind not in EXECUTORS:
        raise InputError(f"unknown executor {kind!r} (allowed: {', '.join(EXECUTORS)})")
    if jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    if kind == "local":
        if address is not None:
            raise InputError("--address names a Dask scheduler: give it with --executor dask")
        return InlineExecutor() if jobs == 1 else ProcessExecutor(jobs)
    return DaskExecutor(address, jobs)


@dataclass
class Tally:
    """What ``run`` did: jobs finished, jobs run again, jobs given up on."""

    done: int = 0
    retried: int = 0
    failed: int = 0


def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def run(
    executor: Executor,
    fn: Callable[[Any], Any],
    jobs: Sequence[Any],
    failed: Callable[[Any, str], Any],
    *,
    retries: int = RETRIES,
    tally: Tally | None = None,
) -> Iterator[tuple[int, Any]]:
    """Yield (index, ``fn(jobs[index])``) as jobs finish, in no fixed order; a job that fails
    ``retries + 1`` times yields (index, ``failed(job, message)``). Closes ``executor``."""
    count = tally if tally is not None else Tally()
    pending = iter(range(len(jobs)))
    attempts = [0] * len(jobs)
    flying: dict[Any, int] = {}

    def launch(index: int) -> None:
        attempts[index] += 1
        flying[executor.submit(fn, jobs[index])] = index

    try:
        for index in pending:
            launch(index)
            if len(flying) >= 2 * executor.workers:
                break
        while flying:
            for future in executor.wait_any(list(flying)):
                index = flying.pop(future)
                try:
                    rows = future.result()
                except (Exception, asyncio.CancelledError) as exc:
                    if attempts[index] <= retries:
                        count.retried += 1
                        launch(index)
                        continue
                    count.failed += 1
                    rows = failed(jobs[index], f"failed {attempts[index]} times: {_describe(exc)}")
                count.done += 1
                yield index, rows
                nxt = next(pending, None)
                if nxt is not None:
                    launch(nxt)
    finally:
        executor.close()
