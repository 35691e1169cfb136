"""What a loaded machine does to timing tests, measured instead of guessed.

The peers are threads of the test process. On a machine with more runnable work than
CPUs (other test runs, busy loops), a thread can wait tens of milliseconds for a CPU:
then a peer answers late, and a loop on the real clock misses its ticks, through no
fault of the code under test. Two remedies, both keeping what the tests check:

* :func:`patient_sdks`: the vendor SDKs wait longer for a status packet (they give a
  real servo, which answers within a millisecond, only the USB adapter's latency);
* :func:`run_queue_wait_s`: how long threads waited for a CPU (Linux's
  ``/proc/self/task/TID/schedstat``, second field: time runnable but not running), so
  a timing bound can leave out the time the machine took away.
"""

from __future__ import annotations

import importlib
import os
import threading
from collections.abc import Iterable
from typing import Any

#: The SDKs' ``LATENCY_TIMER`` in these tests, ms; a status packet is awaited
#: ``2 × LATENCY_TIMER + 2`` ms (+ the bytes' time). The SDKs' own 16 ms (34 ms in all)
#: is what a USB adapter needs; a peer thread on a loaded machine needed up to 111 ms
#: (two CPUs, other test runs and two busy loops), and once, at a load of 5 to 8 on two
#: CPUs, more than 0.5 s (a ping after a replug); 500 (1 s) leaves room. It costs time
#: only where a test makes a servo silent on purpose.
PEER_LATENCY_TIMER_MS = 500
#: The longest wait for a status packet with :func:`patient_sdks`, s.
PEER_REPLY_TIMEOUT_S = (2 * PEER_LATENCY_TIMER_MS + 2) / 1000

SDK_PORT_MODULES = ("scservo_sdk.port_handler", "dynamixel_sdk.port_handler")


def patient_sdks(monkeypatch: Any) -> None:
    """Make both vendor SDKs wait :data:`PEER_REPLY_TIMEOUT_S` for a status packet
    (through pytest's ``monkeypatch``, so only for the test that asks)."""
    for name in SDK_PORT_MODULES:
        monkeypatch.setattr(importlib.import_module(name), "LATENCY_TIMER", PEER_LATENCY_TIMER_MS)


def _schedstat(thread_ids: Iterable[int], field: int) -> float:
    total = 0
    for tid in thread_ids:
        try:
            with open(f"/proc/self/task/{tid}/schedstat", encoding="ascii") as f:
                total += int(f.read().split()[field])
        except (OSError, IndexError, ValueError):
            continue
    return total / 1e9


def run_queue_wait_s(thread_ids: Iterable[int]) -> float:
    """Total time the given threads (native ids) of this process have spent runnable but
    waiting for a CPU, s; 0 for a thread gone or where the kernel does not tell."""
    return _schedstat(thread_ids, 1)


def process_thread_ids() -> tuple[int, ...]:
    """Native ids of this process's threads now. A thread of a server in this process
    that waits for a CPU while it holds the GIL holds up every other thread, the loop's
    too: its wait counts against a rate the loop could not keep."""
    try:
        return tuple(int(name) for name in os.listdir("/proc/self/task"))
    except OSError:
        return ()


def cpu_time_s(thread_ids: Iterable[int]) -> float:
    """Total CPU time the given threads (native ids) of this process have run, s (0 where
    the kernel does not tell)."""
    return _schedstat(thread_ids, 0)


class TickRecorder:
    """A jog-loop listener: keeps every tick's telemetry and, with it, how long the loop's
    thread and the ``others`` (a peer's thread) waited for a CPU since the tick before,
    and the loop thread's CPU time.

    The wait is read in the loop's thread, after each tick; the first tick's wait counts
    from when the recorder was made.
    """

    def __init__(self, others: Iterable[int] = ()) -> None:
        self.others = tuple(others)
        self.seen: list[dict[str, Any]] = []
        self.waits: list[float] = []
        #: The loop thread's CPU time after each tick, s.
        self.cpu: list[float] = []
        self._loop_tid: int | None = None
        self._last = run_queue_wait_s(self.others)

    def __call__(self, telemetry: dict[str, Any]) -> None:
        if self._loop_tid is None:
            self._loop_tid = threading.get_native_id()
            self._last += run_queue_wait_s([self._loop_tid])
        now = run_queue_wait_s([self._loop_tid, *self.others])
        self.seen.append(telemetry)
        self.waits.append(max(0.0, now - self._last))
        self.cpu.append(cpu_time_s([self._loop_tid]))
        self._last = now

    def late_ticks_not_excused(self, late_after_s: float) -> int:
        """Ticks counted late (``late_ticks`` grew) while the threads had waited less
        than ``late_after_s`` for a CPU since the tick before: lateness the code made."""
        count = 0
        previous = 0
        for telemetry, wait in zip(self.seen, self.waits, strict=True):
            if telemetry["late_ticks"] > previous and wait < late_after_s:
                count += telemetry["late_ticks"] - previous
            previous = telemetry["late_ticks"]
        return count
