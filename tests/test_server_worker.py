"""The program worker: a real child process (a fresh interpreter) whose calls are
bounded in time and memory."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator

import pytest

from armjog.server.worker import Worker, WorkerError


@pytest.fixture
def worker() -> Iterator[Worker]:
    w = Worker(time_limit_s=1.0, memory_bytes=64 * 2**20)
    try:
        yield w
    finally:
        w.close()


def test_a_call_runs_in_another_process(worker: Worker) -> None:
    assert worker.call(math.sqrt, 16.0) == 4.0
    pid = worker.pid
    assert pid is not None and pid != os.getpid()
    assert worker.call(os.getpid) == pid


def test_a_call_past_its_time_ends_the_child_and_the_next_call_gets_a_new_one(
    worker: Worker,
) -> None:
    first = (worker.call(os.getpid), worker.starts)
    start = time.monotonic()
    with pytest.raises(WorkerError) as error:
        worker.call(time.sleep, 30.0)
    took = time.monotonic() - start
    assert error.value.kind == "time" and "longer than 1 s" in str(error.value)
    assert took < 10.0  # ended at its limit, not after the sleep
    assert worker.call(math.sqrt, 4.0) == 2.0
    assert (worker.call(os.getpid), worker.starts) != first


def test_a_call_past_its_memory_fails_and_the_child_answers_on(worker: Worker) -> None:
    with pytest.raises(WorkerError) as error:
        worker.call(bytearray, 512 * 2**20)
    assert error.value.kind == "memory" and "more than 64 MB" in str(error.value)
    assert worker.call(math.sqrt, 9.0) == 3.0


def test_a_child_that_dies_is_reported_and_replaced(worker: Worker) -> None:
    with pytest.raises(WorkerError) as error:
        worker.call(os._exit, 3)
    assert error.value.kind == "crashed"
    assert worker.call(math.sqrt, 1.0) == 1.0


def test_an_exception_is_reported_by_name(worker: Worker) -> None:
    with pytest.raises(WorkerError) as error:
        worker.call(math.sqrt, -1.0)
    assert error.value.kind == "error" and "ValueError: math domain error" in str(error.value)


def test_a_closed_worker_refuses_calls(worker: Worker) -> None:
    worker.call(math.sqrt, 1.0)
    worker.close()
    assert worker.pid is None
    with pytest.raises(WorkerError, match="closed"):
        worker.call(math.sqrt, 1.0)
