r"""Trajectories the jog loop follows: planned moves, waits and gripper actions on a clock
of their own, which can be paused, resumed, slowed and stopped.

Each tick the loop calls :meth:`Timeline.sample` with its period Δt. The timeline keeps
its own time τ and a speed factor k ∈ [0, 1] (1: as planned, 0: paused):

    k ← k + clip(k_goal − k, −Δt/T_ramp, Δt/T_ramp),     τ ← τ + k·Δt,

and returns the planned point at τ; a tick that would pass a point where the plan comes
to rest lands on it exactly (the controller switches elbow branch only at an exact
singular pose). Time-scaling a planned path by k keeps it on the path; it scales joint
rates by k and adds k̇·ċ to the accelerations, so ramping k over
T_ramp = max_i(ċ_i,peak / (f·a_i)), f = :data:`armjog.moves.planner.RAMP_SHARE` (the
share of each acceleration limit the planner leaves unused), pauses and resumes within
the limits.
"""

from __future__ import annotations

import bisect
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from armjog.moves.paths import Point
from armjog.moves.planner import MIN_RAMP_S, Plan


@dataclass(frozen=True)
class Item:
    """One step of a timeline.

    Attributes:
        duration_s: How long it takes, s.
        point_at: The task point (the model's task coordinates: the tip in m, and the
            tool's pitch in rad on an arm with a wrist) at a time 0…duration_s into it.
        label: What it is, for progress reports ("line_to (0.2, 0.1)").
        step: 1-based index of the program step it belongs to (0: none).
        on_start: Called once, in the loop's thread, when the item begins (a gripper
            action sets its joint here).
        plan: The planned move, for moves.
    """

    duration_s: float
    point_at: Callable[[float], Point]
    label: str = ""
    step: int = 0
    on_start: Callable[[], None] | None = None
    plan: Plan | None = None


def hold(
    point: Point,
    duration_s: float,
    label: str = "wait",
    step: int = 0,
    on_start: Callable[[], None] | None = None,
) -> Item:
    """An item that keeps the task point at ``point`` for ``duration_s``."""
    return Item(max(0.0, duration_s), lambda _t: point, label, step, on_start)


def move(plan: Plan, label: str = "move", step: int = 0) -> Item:
    """An item that carries out a planned move."""
    return Item(plan.duration_s, plan.point_at, label, step, None, plan)


def ramp_time_s(plans: Sequence[Plan]) -> float:
    """The longest pause ramp any of ``plans`` needs (see :attr:`Plan.ramp_s`), s."""
    return max([MIN_RAMP_S, *(p.ramp_s for p in plans)])


class Timeline:
    """A sequence of :class:`Item` to follow with :meth:`JogLoop.follow`.

    Thread-safe controls (:meth:`pause`, :meth:`resume`, :meth:`stop`,
    :meth:`set_speed_scale`) may be called from any thread; :meth:`sample` runs in the
    loop's thread.

    Args:
        items: What to do, in order.
        ramp_s: Time to go from full speed to a standstill when paused, s.
    """

    def __init__(self, items: Sequence[Item], ramp_s: float = MIN_RAMP_S) -> None:
        self.items = tuple(items)
        self.ramp_s = max(MIN_RAMP_S, float(ramp_s))
        self._starts: list[float] = []
        t = 0.0
        for item in self.items:
            self._starts.append(t)
            t += item.duration_s
        self.duration_s = t
        # Times the tip must be exactly at: where a run ends at rest, and item ends.
        pins = set(self._starts[1:])
        for start, item in zip(self._starts, self.items, strict=True):
            if item.plan is not None:
                pins.update(start + t_end for t_end in item.plan.run_ends_s())
        self._pins = sorted(pins)
        self._lock = threading.Lock()
        self._tau = 0.0
        self._k = 1.0
        self._k_goal = 1.0
        self._scale = 1.0
        self._stopping = False
        self._started = 0  # items whose on_start has run
        self._index = 0
        self._final_sent = False
        self.finished = False
        #: Why it ended early ("stopped"), or None.
        self.ended: str | None = None

    # ------------------------------------------------------------------ controls
    def pause(self) -> None:
        """Slow to a standstill on the path (within the limits) and hold there."""
        with self._lock:
            self._k_goal = 0.0

    def resume(self) -> None:
        """Speed back up to the planned speed (or the speed scale) after a pause."""
        with self._lock:
            if not self._stopping:
                self._k_goal = self._scale

    def set_speed_scale(self, scale: float) -> None:
        """Run at ``scale`` (0 < scale ≤ 1) times the planned speed from now on."""
        if not (math.isfinite(scale) and 0.0 < scale <= 1.0):
            raise ValueError(f"speed scale must be in (0, 1], got {scale!r}")
        with self._lock:
            self._scale = float(scale)
            if self._k_goal > 0.0:
                self._k_goal = self._scale

    def stop(self) -> None:
        """Slow to a standstill on the path, then end (the arm rests there)."""
        with self._lock:
            self._stopping = True
            self._k_goal = 0.0

    @property
    def paused(self) -> bool:
        """True while paused (or slowing down to pause)."""
        return self._k_goal == 0.0 and not self._stopping

    # ------------------------------------------------------------------ the loop's side
    def sample(self, dt: float) -> Point | None:
        """Advance by ``dt`` s (times the speed factor) and return the task point."""
        if self.finished:
            return None
        with self._lock:
            goal = self._k_goal
            stopping = self._stopping
        step = dt / self.ramp_s
        self._k = min(goal, self._k + step) if self._k < goal else max(goal, self._k - step)
        if stopping and self._k == 0.0:
            self.finished = True
            self.ended = "stopped"
            return None
        tau = min(self.duration_s, self._tau + self._k * dt)
        i = bisect.bisect_right(self._pins, self._tau)
        if i < len(self._pins) and self._pins[i] < tau:
            tau = self._pins[i]  # land exactly on a point where the plan is at rest
        self._tau = tau
        while self._started < len(self.items) and self._starts[self._started] <= self._tau:
            callback = self.items[self._started].on_start
            self._started += 1
            if callback is not None:
                callback()
        if self._tau >= self.duration_s:
            if self._final_sent:
                self.finished = True
                return None
            self._final_sent = True
        return self.point_at(self._tau)

    def point_at(self, t_s: float) -> Point:
        """The planned task point at timeline time ``t_s``."""
        if not self.items:
            return (math.nan, math.nan)
        k = max(0, bisect.bisect_right(self._starts, t_s) - 1)
        self._index = k
        return self.items[k].point_at(min(t_s - self._starts[k], self.items[k].duration_s))

    def progress(self) -> float:
        """Fraction of the planned time done, 0 to 1."""
        if self.duration_s <= 0.0:
            return 1.0 if self.finished else 0.0
        return min(1.0, self._tau / self.duration_s)

    @property
    def elapsed_s(self) -> float:
        """Timeline time done, s (planned seconds, not wall time)."""
        return self._tau

    @property
    def current(self) -> Item | None:
        """The item in progress."""
        return self.items[self._index] if self.items else None

    def status(self) -> dict[str, Any]:
        """JSON-friendly state for a user interface."""
        item = self.current
        return {
            "progress": self.progress(),
            "elapsed_s": self._tau,
            "duration_s": self.duration_s,
            "step": item.step if item else 0,
            "label": item.label if item else "",
            "paused": self.paused,
            "speed_factor": self._k,
            "finished": self.finished,
            "ended": self.ended,
        }


class MoveTrajectory(Timeline):
    """One planned move as a trajectory."""

    def __init__(self, plan: Plan, ramp_s: float | None = None) -> None:
        super().__init__([move(plan)], plan.ramp_s if ramp_s is None else ramp_s)
        self.plan = plan
