"""Moving one joint for ``armjog calibrate``, in motor units, safely.

Every move is a ramp at a set speed, one small goal at a time; a bus servo is read back
after every goal, and the move stops, saying why, when

* a key is pressed (the caller's ``stop`` returns True) or Ctrl-C comes;
* the servo reports a fault or does not answer (the backend raises BackendIOError);
* the servo stops following: its position lags the goal by more than
  :data:`MAX_LAG_DEG` (a position limit of the servo, an obstacle), or it settles short
  of the target.

Where it stopped, the goal is set to where the servo is, so it does not keep pushing.
Only the joint being calibrated is ever written: others keep what they hold.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from armjog.errors import BackendIOError

#: One goal every this many s.
PERIOD_S = 0.02
#: A bus servo lagging its goal by more than this (motor angle) is not following.
MAX_LAG_DEG = 5.0
#: At the end of a ramp, the servo must come within this of the target ...
REACHED_DEG = 1.0
#: ... within this time, s.
SETTLE_S = 1.5


@dataclass(frozen=True)
class MoveResult:
    """How a move ended.

    Attributes:
        outcome: ``"reached"``, ``"stopped"`` (a key or Ctrl-C), ``"short"`` (the servo
            stopped following or settled short), ``"fault"`` (the servo or bus failed).
        position: Where the joint is (a bus servo's last reading, a hobby servo's last
            pulse), or None if unknown (a fault).
        message: What to tell the user.
    """

    outcome: str
    position: float | None
    message: str


class JointMotor:
    """One joint of a connected backend, in its units (µs or ticks).

    Args:
        backend: A connected bus-servo or hobby-servo backend.
        name: The joint.
        units_per_deg: Motor units per degree of motor angle.
        to_deg: Motor angle (deg) of a position in units, for messages.
        clock, sleep: Time, s (tests may pass their own).
    """

    def __init__(
        self,
        backend: Any,
        name: str,
        units_per_deg: float,
        to_deg: Callable[[float], float],
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.backend = backend
        self.name = name
        self.units_per_deg = units_per_deg
        self.to_deg = to_deg
        self.clock = clock
        self.sleep = sleep
        self.bus = backend.units == "ticks"
        self.word = "ticks" if self.bus else "µs"
        #: Torque off on this joint (bus servos only).
        self.free = False

    def label(self, units: float) -> str:
        return f"{units:.6g} {self.word} ({self.to_deg(units):.1f}°)"

    def position(self) -> float | None:
        """Where the joint is (read from a bus servo), or the last pulse sent (hobby
        servo; None before the first)."""
        if self.bus:
            return float(self.backend.read_units()[self.name])
        return self.backend.sent_units().get(self.name)

    def set_free(self, free: bool) -> None:
        """Torque off on this joint only, or back on without a jump (goal = present
        first). Bus servos only."""
        self.backend.set_torque(not free, [self.name])
        self.free = free

    def move_to(
        self,
        target: float,
        speed_dps: float,
        *,
        stop: Callable[[], bool] = lambda: False,
        show: Callable[[float, float], None] = lambda position, goal: None,
    ) -> MoveResult:
        """Ramp to ``target`` at ``speed_dps`` (already checked against the range).

        Args:
            target: Motor units.
            speed_dps: Degrees of motor angle per s.
            stop: Polled every step: True stops the move.
            show: Called every step with the position and the goal.
        """
        start = self.position()
        if start is None:
            raise ValueError("the position is unknown: nothing to ramp from")
        step = max(1e-9, speed_dps * self.units_per_deg * PERIOD_S)
        max_lag = MAX_LAG_DEG * self.units_per_deg
        goal = start
        position = start
        try:
            while True:
                if stop():
                    return self._halt("stopped", f"stopped at {self.label(position)}: a key")
                goal += max(-step, min(step, target - goal))
                self.backend.write_units({self.name: goal})
                self.free = False
                if self.bus:
                    position = float(self.backend.read_units()[self.name])
                    if abs(goal - position) > max_lag:
                        return self._halt(
                            "short",
                            f"the servo stopped following at {self.label(position)} (the goal "
                            f"was {goal:.6g} {self.word}): {self._why_short(position, target)}; "
                            "the move was stopped there",
                        )
                else:
                    position = goal
                show(position, goal)
                if goal == target:
                    break
                self.sleep(PERIOD_S)
            if self.bus:
                return self._settle(target, stop, show)
            return MoveResult("reached", target, f"at {self.label(target)}")
        except KeyboardInterrupt:
            return self._halt("stopped", "stopped: Ctrl-C")
        except BackendIOError as exc:
            return MoveResult("fault", None, f"the move was stopped: {exc}. Your marks are kept.")

    def _settle(
        self, target: float, stop: Callable[[], bool], show: Callable[[float, float], None]
    ) -> MoveResult:
        tolerance = REACHED_DEG * self.units_per_deg
        deadline = self.clock() + SETTLE_S
        while True:
            position = float(self.backend.read_units()[self.name])
            show(position, target)
            if abs(position - target) <= tolerance:
                return MoveResult("reached", position, f"at {self.label(position)}")
            if stop():
                return self._halt("stopped", f"stopped at {self.label(position)}: a key")
            if self.clock() > deadline:
                return self._halt(
                    "short",
                    f"the servo stopped at {self.label(position)}, short of the goal "
                    f"{target:.6g} {self.word}: {self._why_short(position, target)}",
                )
            self.sleep(PERIOD_S)

    def _why_short(self, position: float, target: float) -> str:
        limits = getattr(self.backend, "position_limits", {}).get(self.name)
        if limits is not None:
            lo, hi = limits
            if (target > hi and position >= hi - REACHED_DEG * self.units_per_deg) or (
                target < lo and position <= lo + REACHED_DEG * self.units_per_deg
            ):
                return (
                    f"the servo's own position limit is {hi if target > hi else lo} ticks "
                    f"(it takes goals in [{lo}, {hi}]): widen its Min/Max Position Limit to "
                    "go further"
                )
        return "it is held back (a mechanical stop, something in the way, or a position limit)"

    def _halt(self, outcome: str, message: str) -> MoveResult:
        """Stop where the joint is now: its goal set to its position."""
        position: float | None
        try:
            position = self.position()
            if position is not None and math.isfinite(position):
                self.backend.write_units({self.name: position})
        except BackendIOError as exc:
            return MoveResult("fault", None, f"{message}; then: {exc}")
        return MoveResult(outcome, position, message)
