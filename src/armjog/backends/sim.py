"""A simulated arm: position-controlled servos that follow their targets at a bounded rate."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

from armjog.backends.base import Backend
from armjog.errors import BackendError

if TYPE_CHECKING:
    from armjog.config import ArmConfig

#: The simulated servos' speed, as a multiple of each joint's jog rate limit.
SIM_SERVO_SPEED_SHARE = 2.0


class SimBackend(Backend):
    """Kinematic model of position servos.

    Each joint moves toward its latest target at up to its maximum rate:
    q ← q + clip(q_target − q, −ω_max Δt, ω_max Δt), with Δt taken from ``clock`` between
    calls, so the model runs on the real clock or on a simulated one alike.

    Args:
        start_rad: Initial angle of every joint, rad.
        max_rate_rad_s: Servo speed per joint, rad/s (the servo's, not the jog limit).
        clock: Function returning the time in s (``time.perf_counter`` or a sim clock).
    """

    kind = "sim"

    def __init__(
        self,
        start_rad: Mapping[str, float],
        max_rate_rad_s: Mapping[str, float],
        clock: Callable[[], float],
    ) -> None:
        super().__init__(tuple(start_rad))
        self._position = {name: float(v) for name, v in start_rad.items()}
        self._target = dict(self._position)
        self._rate = {name: float(max_rate_rad_s[name]) for name in self.joint_names}
        self._clock = clock
        self._last_t: float | None = None
        self.connected = False
        self.writes = 0

    @property
    def can_read(self) -> bool:
        return True

    def connect(self) -> None:
        self.connected = True
        self._last_t = self._clock()

    def _advance(self) -> None:
        now = self._clock()
        dt = 0.0 if self._last_t is None else max(0.0, now - self._last_t)
        self._last_t = now
        for name in self.joint_names:
            err = self._target[name] - self._position[name]
            step = self._rate[name] * dt
            self._position[name] += max(-step, min(step, err))

    def read_positions(self) -> dict[str, float]:
        self._require_connected()
        self._advance()
        return dict(self._position)

    def write_targets(self, targets_rad: Mapping[str, float]) -> None:
        self._require_connected()
        self._advance()
        for name, value in targets_rad.items():
            self._target[name] = self._target_value(name, value)
        self.writes += 1

    def targets(self) -> dict[str, float]:
        """The latest targets written, rad."""
        return dict(self._target)

    def stop(self) -> None:
        if self.connected:
            self._advance()
            self._target = dict(self._position)

    def close(self) -> None:
        self.stop()
        self.connected = False

    def _require_connected(self) -> None:
        if not self.connected:
            raise BackendError("the simulated arm is not connected; call connect() first")

    def status(self) -> dict[str, object]:
        return {"kind": self.kind, "connected": self.connected}


def make_sim_backend(config: ArmConfig, now: Callable[[], float] = time.perf_counter) -> SimBackend:
    """The simulated arm for ``config``, at its start pose, timed by ``now`` (the jog
    loop's clock: ``clock.now``): servos :data:`SIM_SERVO_SPEED_SHARE` × faster than the
    jog rate limits."""
    rates = {name: SIM_SERVO_SPEED_SHARE * j.max_rate for name, j in config.joints.items()}
    return SimBackend(config.start, rates, now)
