"""Clocks for the jog loop: a fixed-rate limiter on the real clock, and a simulated one."""

from __future__ import annotations

import logging
import os
import time
from typing import Protocol

log = logging.getLogger(__name__)

#: The last part of each wait is spent spinning on perf_counter, s.
SPIN_S = 0.0003


def set_realtime_priority(priority: int) -> str | None:
    """Run the calling thread under SCHED_FIFO at ``priority`` (1..99, Linux), so
    ordinary processes can no longer delay its ticks. Threads it starts later inherit it.

    Returns:
        None if it took effect, else why not (the thread keeps its normal priority).
    """
    if not hasattr(os, "sched_setscheduler"):
        return "SCHED_FIFO is only available on Linux"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return (
            "not permitted: SCHED_FIFO needs root, the CAP_SYS_NICE capability "
            "(sudo setcap cap_sys_nice+ep on the Python binary) or an rtprio limit for "
            "your user in /etc/security/limits.conf"
        )
    except OSError as exc:
        return f"the system refused it: {exc.strerror or exc}"
    return None


class Clock(Protocol):
    """What the loop needs of a clock: the time, and a way to wait for the next tick."""

    dt: float
    #: Ticks that began late (always 0 on a simulated clock).
    late_ticks: int

    def now(self) -> float:
        """Seconds on this clock."""

    def sleep(self) -> None:
        """Wait until the next tick is due."""

    def restart(self) -> None:
        """Start the schedule now (when the loop starts ticking)."""


class RateLimiter:
    """Ticks at a fixed rate on :func:`time.perf_counter`, and counts late ticks.

    ``sleep()`` waits until the next tick time t_k = t_0 + k·Δt. A tick that starts more
    than ``late_after`` of a period after its time is late: it is counted, its lateness
    recorded, and the schedule restarts from now (no burst of catch-up ticks).

    Args:
        frequency_hz: Tick rate, Hz.
        late_after: Fraction of a period after which a tick counts as late.
    """

    def __init__(self, frequency_hz: float, late_after: float = 0.5) -> None:
        if not frequency_hz > 0:
            raise ValueError(f"frequency_hz must be positive, got {frequency_hz!r}")
        self.dt = 1.0 / frequency_hz
        self.late_after = late_after
        self._next = time.perf_counter() + self.dt
        self.late_ticks = 0
        self.ticks = 0
        #: Lateness of the latest tick (how long after its due time it began), s.
        self.lateness = 0.0

    def now(self) -> float:
        return time.perf_counter()

    def restart(self) -> None:
        """Start the schedule now: the next tick is due one period from now (a loop
        calls this when it starts ticking, not when it is built)."""
        self._next = time.perf_counter() + self.dt

    @property
    def slack(self) -> float:
        """Time left until the next tick is due, s (negative when behind)."""
        return self._next - time.perf_counter()

    def sleep(self) -> None:
        """Wait for the next tick time (see the class)."""
        remaining = self._next - time.perf_counter()
        # Sleep most of the way, then spin the last bit: OS sleeps overshoot ~0.1 ms.
        if remaining > SPIN_S:
            time.sleep(remaining - SPIN_S)
        while time.perf_counter() < self._next:
            pass
        now = time.perf_counter()
        self.lateness = now - self._next
        self.ticks += 1
        if self.lateness > self.late_after * self.dt:
            self.late_ticks += 1
            log.debug("tick %d late by %.3f ms", self.ticks, self.lateness * 1e3)
            self._next = now + self.dt
        else:
            self._next += self.dt


class SimClock:
    """A simulated clock: ``sleep()`` advances time by one period at once.

    Runs the loop as fast as the CPU allows, for tests and scripts; time starts at 0.
    """

    def __init__(self, frequency_hz: float, start_s: float = 0.0) -> None:
        self.dt = 1.0 / frequency_hz
        self._ticks = 0
        self._start = start_s
        self.late_ticks = 0
        self.lateness = 0.0

    def now(self) -> float:
        return self._start + self._ticks * self.dt

    def sleep(self) -> None:
        self._ticks += 1

    def restart(self) -> None:
        """Nothing to do: simulated time only moves by ``sleep()``."""

    def advance(self, seconds: float) -> None:
        """Move the clock on by ``seconds`` (rounded to whole ticks)."""
        self._ticks += max(0, round(seconds / self.dt))
