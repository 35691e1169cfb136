"""What the hobby-servo backends (Firmata, PCA9685) share: calibration, slow start, hold.

A hobby servo takes a pulse width and goes there at its own full speed; it cannot say
where it is. So on connect this backend does not know the pose, unless it was told the
pulses it sent last (a :class:`~armjog.backends.pose_state.PoseStateFile`, or the PCA9685's
own registers). Until every joint has reached its first target once, it moves each known
joint toward its target at no more than ``startup_speed_dps``; a joint whose pose is
unknown gets its first target directly (it jumps; :meth:`status` lists it under
``"jumped"``). After that, targets pass straight through, clamped to the calibrated range.
"""

from __future__ import annotations

import logging
import math
from abc import abstractmethod
from collections.abc import Callable, Mapping
from typing import Any

from armjog.backends._keys import COMMON_BACKEND_DEFAULTS, COMMON_BACKEND_KEYS, ON_STOP, KeyReader
from armjog.backends.base import ConnectPendingError, DeviceFaultError, HardwareBackend
from armjog.backends.calibration import Calibration
from armjog.backends.pose_state import PoseStateFile
from armjog.errors import BackendError, BackendIOError

log = logging.getLogger(__name__)

#: Longest time step the start ramp integrates at once, s: after a pause in the writes the
#: ramp resumes slowly instead of catching up in one step.
MAX_RAMP_STEP_S = 0.05

#: Defaults of :data:`PWM_BACKEND_KEYS`.
PWM_BACKEND_DEFAULTS: dict[str, Any] = {**COMMON_BACKEND_DEFAULTS, "startup_speed_dps": 20.0}
#: ``[backend]`` keys of both hobby-servo backends, besides the ones of their hardware.
PWM_BACKEND_KEYS = {
    **COMMON_BACKEND_KEYS,
    "startup_speed_dps": "speed of the slow start from the last known pose, deg/s",
    "state_file": "JSON file remembering the last pulses (relative to the config file)",
}


def check_pwm_keys(r: KeyReader) -> None:
    """Check a hobby-servo ``[backend]`` table's ``startup_speed_dps``, ``on_stop`` and
    ``state_file``."""
    r.number("startup_speed_dps", PWM_BACKEND_DEFAULTS["startup_speed_dps"])
    r.choice("on_stop", ON_STOP, PWM_BACKEND_DEFAULTS["on_stop"])
    r.string("state_file")


class PwmServoBackend(HardwareBackend):
    """Hobby servos driven by pulse widths in µs.

    Args:
        calibration: Maps model angles to pulse widths; its joints are this backend's.
        clock: Time in s, for the start ramp.
        addresses: ``{joint: "pin 9"}``, for messages and the state file.
        startup_speed_dps: Speed of the start ramp, deg/s of motor angle.
        on_stop: ``"hold"`` (keep sending the last pulse) or ``"torque_off"`` (stop pulsing).
        pulse_bounds_us: What the hardware accepts at all (for ``armjog calibrate``).
        state: Where to remember the last pulses, or None.
    """

    units = "us"

    def __init__(
        self,
        calibration: Calibration,
        clock: Callable[[], float],
        addresses: Mapping[str, str],
        *,
        startup_speed_dps: float,
        on_stop: str,
        pulse_bounds_us: tuple[float, float],
        state: PoseStateFile | None = None,
    ) -> None:
        super().__init__(calibration)
        self._clock = clock
        self.addresses = dict(addresses)
        self._ramp_rad_s = math.radians(startup_speed_dps)
        self.on_stop = on_stop
        self.pulse_bounds_us = pulse_bounds_us
        self._state = state
        self._sent: dict[str, float] = {}  # last pulse sent per joint, µs
        self._target_units: dict[str, float] | None = None
        self._target_model: dict[str, float] | None = None
        self._ramping = True
        self._ramp_t: float | None = None
        self._released = False
        self.jumped: tuple[str, ...] = ()

    # -- what a transport provides -------------------------------------------------------
    @abstractmethod
    def _open(self) -> None:
        """Open the port or bus and check the device answers; raise BackendIOError."""

    def _pulses_on_device(self) -> dict[str, float]:
        """Pulse widths the device is already producing (µs), where it can tell."""
        return {}

    @abstractmethod
    def _send(self, pulses_us: Mapping[str, float]) -> None:
        """Produce these pulse widths (some or all joints). Skipping unchanged ones is up to
        the transport, but after :meth:`_release` or :meth:`_open` every pulse is new."""

    @abstractmethod
    def _release(self) -> None:
        """Stop producing pulses on every joint (servos go limp)."""

    def _poll(self) -> None:
        """Called on every write: check the device is still there (raise BackendIOError;
        :class:`~armjog.backends.base.DeviceFaultError` where the link still takes commands)."""

    def _release_after_fault(self) -> str:
        """Stop the pulses after a fault over a link that still takes commands; what
        became of them. Default: :meth:`_release`."""
        self._release()
        return "the servos were released (no pulses)"

    # and _close_transport(), as every HardwareBackend

    # -- Backend ---------------------------------------------------------------------------
    def connect(self) -> None:
        """Open the device. Sends nothing that moves a servo: the first pulses go out with
        the first :meth:`write_targets`, ramping from the last known pulses."""
        self._close_transport()
        self.connected = False
        try:
            self._open()
            known = {} if self._sent or self._state is None else self._state.load()
            known.update(self._pulses_on_device())
        except ConnectPendingError:
            raise  # still under way: no fault, and nothing of the last fault to change
        except BackendIOError as exc:
            self._said_failed(exc)
            raise self._fault(exc)  # noqa: B904 - the same error
        for name, value in known.items():
            self._sent.setdefault(name, value)
        self._said_connected()
        released = self._released  # by on_stop = "torque_off": limp until commanded
        self._start_ramp()
        self._released = released

    def _start_ramp(self) -> None:
        self._ramping = True
        self._ramp_t = None
        self._released = False

    def write_targets(self, targets_rad: Mapping[str, float]) -> None:
        self._require_connected()
        merged = dict(self._target_model or {})
        for name, value in targets_rad.items():
            merged[name] = self._target_value(name, value)
        missing = [n for n in self.joint_names if n not in merged]
        if missing:
            raise BackendError(
                f"the first write must give every joint; missing {', '.join(missing)}"
            )
        command = self._motor_command(merged, "µs")
        self._target_model = merged
        self._target_units = command.units
        self._output(command.units)

    def _output(self, desired: Mapping[str, float]) -> None:
        now = self._clock()
        if self._ramping:
            dt = 0.0 if self._ramp_t is None else min(MAX_RAMP_STEP_S, max(0.0, now - self._ramp_t))
            self._ramp_t = now
            out: dict[str, float] = {}
            jumped = []
            for name in self.joint_names:
                goal = desired[name]
                if name not in self._sent:
                    jumped.append(name)
                    out[name] = goal
                    continue
                step = self._ramp_rad_s * self.calibration.joints[name].units_per_rad * dt
                last = self._sent[name]
                out[name] = last + max(-step, min(step, goal - last))
            new = sorted(set(jumped) - set(self.jumped))
            if new:
                self.jumped = tuple(sorted(set(self.jumped) | set(new)))
                log.warning(
                    "%s had no known pulse (no state_file, or nothing in it for %s): the "
                    "first pulse moved %s at the servo's own full speed, not the slow start",
                    ", ".join(f"{n} ({self.addresses.get(n, '?')})" for n in new),
                    "them" if len(new) > 1 else "it",
                    "them" if len(new) > 1 else "it",
                )
            if all(abs(out[n] - desired[n]) < 1e-9 for n in self.joint_names):
                self._ramping = False
        else:
            out = dict(desired)
        self._transmit(out)
        self._released = False

    def _transmit(self, pulses: Mapping[str, float]) -> None:
        try:
            self._poll()
            self._send(pulses)
        except BackendIOError as exc:
            raise self._fault(exc, link_ok=isinstance(exc, DeviceFaultError))  # noqa: B904
        self._sent.update(pulses)
        if self._state is not None:
            self._state.save(self._sent)

    def stop(self) -> None:
        """Hold: freeze at the last pulse sent (the servos keep it). Torque off: stop the
        pulses. Raises BackendIOError if the device cannot be reached."""
        if not self.connected:
            return
        if self._sent and len(self._sent) == len(self.joint_names):
            self._target_units = dict(self._sent)
            self._target_model = self.calibration.model_from_units(self._sent)
        if self.on_stop == "torque_off":
            try:
                self._release()
            except BackendIOError as exc:
                raise self._fault(exc)  # noqa: B904 - the same error
            self._start_ramp()  # limp servos may sag: ramp again from the last pulse
            self._released = True
        if self._state is not None:
            self._state.save(self._sent, force=True)

    def _release_on_fault(self) -> str:
        try:
            note = self._release_after_fault()
        except BackendIOError as exc:
            return (
                f"the servos could not be released ({exc}): they keep their last pulse "
                "until their power is cut"
            )
        self._start_ramp()
        self._released = True
        return note

    @property
    def settling(self) -> bool:
        """Ramping to the targets; not while released (no pulses go out then)."""
        return self._ramping and not self._released

    @property
    def released(self) -> bool:
        return self._released and self.on_stop == "torque_off"

    def driven_positions(self) -> dict[str, float] | None:
        """The angles of the pulses last sent, while the slow start ramps."""
        if not self.settling or set(self._sent) != set(self.joint_names):
            return None
        return self.calibration.model_from_units(self._sent)

    def status(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "connected": self.connected,
            "can_read": False,
            "startup_ramp": self._ramping,
            "pose_known": sorted(self._sent),
            "jumped": list(self.jumped),
            "clamped": list(self.clamped),
            "clamp_events": self.clamp_events,
            "released": self._released,
            "pulses_us": {k: round(v, 1) for k, v in self._sent.items()},
            "faults": self.faults,
            "last_fault": self.last_fault,
            "after_fault": self.after_fault,
        }

    # -- raw access for armjog calibrate -----------------------------------------------------
    def read_units(self) -> dict[str, float] | None:
        """Hobby servos cannot report; the last pulses sent are in :meth:`sent_units`."""
        return None

    def sent_units(self) -> dict[str, float]:
        """The last pulse sent per joint, µs (known ones only)."""
        return dict(self._sent)

    def write_units(self, pulses_us: Mapping[str, float]) -> None:
        """Send pulse widths directly, bypassing the calibration (clamped only to what the
        hardware accepts). Joints not given keep theirs."""
        self._require_connected()
        lo, hi = self.pulse_bounds_us
        out = dict(self._sent)
        for name, value in pulses_us.items():
            out[name] = min(max(float(value), lo), hi)
        self._ramping = False  # joints never sent and not asked for stay unpowered
        self._transmit(out)

    def set_torque(self, enabled: bool) -> None:
        """Torque off stops the pulses; on resumes the last ones."""
        self._require_connected()
        if enabled:
            self._transmit(dict(self._sent))
            self._released = False
        else:
            self._release()
            self._released = True
