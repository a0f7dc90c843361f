"""The executors for real: local processes and a Dask LocalCluster run the same jobs to the same
results; a worker that kills itself is replaced and its job run again; a job that keeps failing
becomes its error rows; Ctrl-C closes the cluster; the results file resumes without duplicate or
missing chunks."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import psutil
import pytest

from reachctl.controller.cluster import executor as ex
from reachctl.controller.cluster.log import fingerprint
from reachctl.controller.cluster.work import Work, cached, execute
from reachctl.controller.errors import InputError

EXECUTORS = ("inline", "local", "dask")


def make(kind: str, address: str) -> ex.Executor:
    if kind == "inline":
        return ex.make_executor("local", 1)
    if kind == "local":
        return ex.make_executor("local", 2)
    return ex.make_executor("dask", 2, address)


def square(job: dict[str, Any]) -> list[int]:
    """Rows of a job; on a worker, the pid it ran in is cached once per process."""
    pid = cached("pid", os.getpid)
    assert pid == os.getpid()
    return [job["index"] ** 2, job["index"] + 1]


def die_once(job: dict[str, Any]) -> list[int]:
    """Kill this worker process (no clean-up, no exception) the first time job 3 runs."""
    marker = Path(job["marker"])
    if job["index"] == 3 and not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(9)
    return square(job)


def always_fails(job: dict[str, Any]) -> list[int]:
    if job["index"] == 2:
        raise RuntimeError("this job cannot be done")
    return square(job)


def failed(job: dict[str, Any], message: str) -> list[str]:
    return [f"error: {message}"]


def work(fn: Any, count: int, marker: Path | None = None) -> Work:
    jobs = [{"index": i, "marker": str(marker)} for i in range(count)]
    return Work("test", fn, jobs, [2] * count, failed, fingerprint("test", jobs))


def expected(count: int) -> list[list[int]]:
    return [[i * i, i + 1] for i in range(count)]


@pytest.mark.parametrize("kind", EXECUTORS)
def test_every_executor_gives_the_rows_in_job_order(kind: str, dask_address: str) -> None:
    done = execute(work(square, 12), make(kind, dask_address))
    assert done.chunks == expected(12)
    assert (done.tally.done, done.tally.retried, done.tally.failed) == (12, 0, 0)


@pytest.mark.parametrize("kind", ("local", "dask"))
def test_a_killed_worker_is_replaced_and_its_job_run_again(
    kind: str, dask_address: str, tmp_path: Path
) -> None:
    marker = tmp_path / "killed"
    done = execute(work(die_once, 10, marker), make(kind, dask_address))
    killed = int(marker.read_text())
    assert not psutil.pid_exists(killed) or psutil.Process(killed).status() == "zombie"
    assert killed != os.getpid()
    assert done.chunks == expected(10)  # nothing dropped, nothing an error
    assert done.tally.retried >= 1 and done.tally.failed == 0


@pytest.mark.parametrize("kind", EXECUTORS)
def test_a_job_that_keeps_failing_becomes_its_error_rows(kind: str, dask_address: str) -> None:
    done = execute(work(always_fails, 6), make(kind, dask_address), retries=2)
    rows = expected(6)
    assert done.chunks[:2] == rows[:2] and done.chunks[3:] == rows[3:]
    assert done.chunks[2] == ["error: failed 3 times: RuntimeError: this job cannot be done"]
    assert (done.tally.retried, done.tally.failed) == (2, 1)


def _interrupt_after(count: int) -> Any:
    seen: list[int] = []

    def progress(index: int, rows: Any) -> None:
        seen.append(index)
        if len(seen) == count:
            raise KeyboardInterrupt

    return progress


def _children() -> set[int]:
    return {p.pid for p in psutil.Process().children(recursive=True) if p.is_running()}


def test_ctrl_c_closes_the_cluster_it_started() -> None:
    pytest.importorskip("distributed")
    before = _children()
    executor = ex.make_executor("dask", 2)
    assert len(_children() - before) >= 2  # the two worker processes
    with pytest.raises(KeyboardInterrupt):
        execute(work(square, 40), executor, progress=_interrupt_after(3))
    psutil.wait_procs([psutil.Process(p) for p in _children() - before], timeout=10)
    assert not (_children() - before)


def test_ctrl_c_stops_the_local_workers() -> None:
    before = _children()
    executor = ex.make_executor("local", 2)
    with pytest.raises(KeyboardInterrupt):
        execute(work(square, 40), executor, progress=_interrupt_after(3))
    workers = [p for p in psutil.Process().children(recursive=True) if p.pid not in before]
    _, alive = psutil.wait_procs(
        [p for p in workers if "forkserver" not in " ".join(p.cmdline())], timeout=10
    )
    assert not alive


def _chunks_in(path: Path) -> list[int]:
    """The chunks of the complete lines of a results file."""
    chunks = []
    for line in path.read_text().splitlines()[1:]:
        try:
            chunks.append(json.loads(line)["chunk"])
        except json.JSONDecodeError:
            assert line in ("", '{"chunk": 19, "rows": [36')
    return chunks


def test_an_interrupted_run_resumes_with_every_chunk_once(
    dask_address: str, tmp_path: Path
) -> None:
    results = tmp_path / "results.jsonl"
    with pytest.raises(KeyboardInterrupt):
        execute(work(square, 20), make("local", ""), results=results, progress=_interrupt_after(5))
    first = _chunks_in(results)
    assert len(first) == 5
    with results.open("a") as f:
        f.write('{"chunk": 19, "rows": [36')  # a line cut short by the interruption
    done = execute(work(square, 20), make("dask", dask_address), results=results, resume=True)
    assert done.resumed == 5 and done.tally.done == 15
    assert done.chunks == expected(20)
    assert sorted(_chunks_in(results)) == list(range(20))  # no chunk twice, none missing
    again = execute(work(square, 20), make("inline", ""), results=results, resume=True)
    assert again.resumed == 20 and again.tally.done == 0 and again.chunks == expected(20)


def test_resume_refuses_the_results_of_other_work(tmp_path: Path) -> None:
    results = tmp_path / "results.jsonl"
    execute(work(square, 3), make("inline", ""), results=results)
    with pytest.raises(InputError, match="different work; drop --resume"):
        execute(work(square, 4), make("inline", ""), results=results, resume=True)
    results.write_text("not json\n")
    with pytest.raises(InputError, match="not a reachctl results file"):
        execute(work(square, 3), make("inline", ""), results=results, resume=True)


def test_bad_executor_options_are_refused() -> None:
    with pytest.raises(InputError, match="unknown executor 'ray'"):
        ex.make_executor("ray", 2)
    with pytest.raises(InputError, match="--jobs must be at least 1"):
        ex.make_executor("local", 0)
    with pytest.raises(InputError, match="give it with --executor dask"):
        ex.make_executor("local", 2, "tcp://127.0.0.1:1")
