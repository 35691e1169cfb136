"""The interface every backend implements: a set of position-controlled joints.

A backend knows nothing of Cartesian space. It takes joint targets in the arm model's
angles (radians, in the config's elbow convention, keyed by joint name) and turns them
into whatever its hardware wants (pulse widths, raw encoder ticks), applying the
calibration. It does not assume two joints: a base, a wrist or a gripper are just more
names in :attr:`Backend.joint_names`. :class:`HardwareBackend` is what the backends on
real hardware add: faults, and no talking to a device until it is connected again.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import logging
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

from armjog.backends.calibration import Calibration, MotorCommand, check_overshoot
from armjog.errors import BackendError, BackendIOError, ConfigError, MissingExtraError

log = logging.getLogger(__name__)

#: Slack (relative to the units) around a motor's resting position when its range is
#: widened to it: the units computed back from the controller's angles differ from the
#: measured ones by rounding only, and that must not count as a clamp.
ADMIT_SLACK = 1e-9


def import_extra(module: str, kind: str) -> Any:
    """Import one of the ``kind`` backend's optional libraries, or raise
    :class:`~armjog.errors.MissingExtraError` naming its extra (``armjog[kind]``)."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(f"the {kind} backend", kind, exc) from exc


class Backend(ABC):
    """Position-controlled joints.

    Lifecycle: ``connect()`` once, then ``write_targets()`` every control tick (and
    ``read_positions()`` where :attr:`can_read`), ``stop()`` to stop commanding motion,
    ``close()`` at the end. Methods raise :class:`armjog.errors.BackendIOError` when the
    hardware does not answer; the jog loop then stops commanding and tries
    ``connect()`` again.
    """

    #: Short name used in configs and telemetry ("sim", "feetech", ...).
    kind: str = "abstract"

    def __init__(self, joint_names: tuple[str, ...]) -> None:
        self.joint_names = tuple(joint_names)

    @property
    def can_read(self) -> bool:
        """Whether :meth:`read_positions` reports real positions (bus servos do; hobby
        servos on PWM cannot)."""
        return False

    @property
    def released(self) -> bool:
        """True while the joints are limp by the stop policy (``on_stop = "torque_off"``,
        after a stop or a fault that released them) and nothing has commanded them
        since. The loop then writes no targets until a motion is commanded: the next
        write takes the joints again, and a reconnect in between leaves them limp."""
        return False

    @property
    def settling(self) -> bool:
        """True while the backend is still bringing the joints to the loop's targets on
        its own (a slow start of hobby servos); the loop holds jog commands meanwhile."""
        return False

    @abstractmethod
    def connect(self) -> None:
        """Open the port or bus and make the joints ready. Must not move them."""

    def driven_positions(self) -> dict[str, float] | None:
        """While :attr:`settling`: the model angles (rad) the joints are being driven to
        now, on their way to the targets; None where not settling or unknown."""
        return None

    def read_positions(self) -> dict[str, float] | None:
        """Present joint angles in rad, or None where the hardware cannot report them."""
        return None

    @abstractmethod
    def write_targets(self, targets_rad: Mapping[str, float]) -> None:
        """Command joint targets (rad, model angles). Missing names keep their target."""

    @abstractmethod
    def stop(self) -> None:
        """Stop commanding motion: hold the present position, or release torque if the
        backend was configured to."""

    @abstractmethod
    def close(self) -> None:
        """Release the port or bus. Safe to call twice."""

    def status(self) -> dict[str, object]:
        """Backend-specific health for telemetry (connected, errors, clamped joints)."""
        return {"kind": self.kind}

    def _target_value(self, name: str, value: float) -> float:
        """One target of :meth:`write_targets`, checked: a joint of this arm, finite."""
        if name not in self.joint_names:
            raise BackendError(
                f"unknown joint {name!r}; this arm has {', '.join(self.joint_names)}"
            )
        if not math.isfinite(value):
            raise BackendError(f"joint {name!r}: target must be finite, got {value!r}")
        return float(value)


class DeviceFaultError(BackendIOError):
    """A fault the device reported, or showed, over a link that still carries commands
    (a PCA9685 that lost its settings, a board silent on a port that still takes writes):
    ``on_stop = "torque_off"`` can still be sent before the link is closed."""


class ConnectPendingError(BackendIOError):
    """A connect attempt still under way on the backend's own thread (a reconnect that
    must not hold up the loop's ticks): no fault of its own; try again later."""


def describe_io_error(exc: BaseException) -> str:
    """An I/O error in words, with its errno's name: ``Input/output error (EIO)``, not
    the tuple ``(5, 'Input/output error')`` that a ``termios.error`` prints (pyserial's
    flush raises one when the adapter vanishes)."""
    code, text = getattr(exc, "errno", None), getattr(exc, "strerror", None)
    if text is None and len(exc.args) == 2 and isinstance(exc.args[0], int):
        code, text = exc.args
    if not isinstance(text, str) or not text:
        return str(exc) or type(exc).__name__
    name = errno.errorcode.get(code, "") if isinstance(code, int) else ""
    if isinstance(exc, OSError) and exc.filename is not None:
        text = f"{text}: {exc.filename}"
    return f"{text} ({name})" if name else text


class HardwareBackend(Backend):
    """A backend on a port or bus that can fail (the hobby-servo and bus-servo backends).

    A fault (a :class:`~armjog.errors.BackendIOError` the subclass passes to
    :meth:`_fault`) is counted, closes the transport and marks the backend disconnected:
    from then on reads and writes raise (:meth:`_require_connected`) until
    :meth:`connect` succeeds again.

    ``on_stop = "torque_off"`` also holds for a fault while connected: if the link still
    carries commands (a servo's error byte, one servo silent while others answer, a
    PCA9685 that lost its settings), the joints are released *before* the transport is
    closed (:meth:`_release_on_fault`); the error raised, :attr:`last_fault` and
    ``status()["after_fault"]`` say what became of them. A dead link (an unplugged
    adapter, a port that fails, a bus on which no servo answers) cannot release anything:
    the servos keep their last goal (hobby servos their last pulse, or none if the board
    lost power) until their power is cut, and the message says so.
    """

    #: ``"hold"`` or ``"torque_off"``, as the subclasses are configured.
    on_stop = "hold"
    #: The motor units: ``"us"`` (pulse widths) or ``"ticks"`` (bus servos).
    units = "ticks"

    def __init__(self, calibration: Calibration) -> None:
        """Refuse a calibration the jog limits reach past.

        Raises:
            ConfigError: the jog limits reach past the calibrated range of a motor
                (:attr:`~armjog.backends.calibration.Calibration.jog_limit_problems`): a
                jog there would be a fault, so it is said now, before anything moves.
        """
        if calibration.jog_limit_problems:
            raise ConfigError(list(calibration.jog_limit_problems), "the arm file")
        super().__init__(calibration.names)
        self.calibration = calibration
        self.connected = False
        self.faults = 0
        self.last_fault: str | None = None
        #: What became of the joints at the last fault with ``on_stop = "torque_off"``.
        self.after_fault: str | None = None
        #: The joints the last command clamped into their calibrated ranges.
        self.clamped: tuple[str, ...] = ()
        #: Commands that clamped a joint, so far.
        self.clamp_events = 0
        #: Motors that rested outside their calibrated range when last measured at rest
        #: (:meth:`_admit`): ``{joint: (lower, upper)}``, the range widened to where it
        #: rested, in units, tightened as the motor comes back inside (never outward).
        self.admitted: dict[str, tuple[float, float]] = {}
        #: Why each motor in :attr:`admitted` is there, in words.
        self.outside_notes: dict[str, str] = {}
        self._reconnecting = False  # a fault closed the link; connect() is a reconnect
        self._failure_said = False

    def motor_ranges(self) -> list[tuple[str, tuple[str, str], dict[str, float], float, float]]:
        """Each motor's calibrated range as a range of its motor angle, for the jog
        controller's limits: (label, the arm file's keys of its lower and upper end,
        {joint: c} with motor angle = Σ c·joint angle, lower and upper angle in rad)."""
        if self.units == "us":
            lo_key, hi_key = "pulse_min_us", "pulse_max_us"
        else:
            lo_key, hi_key = "raw_min", "raw_max"
        out = []
        for name, j in self.calibration.joints.items():
            ends = sorted((j.motor_angle_from_units(j.lower), j.motor_angle_from_units(j.upper)))
            coefficients = {name: 1.0, **{k: float(c) for k, c in j.coupling.items()}}
            keys = (f"joints.{name}.{lo_key}", f"joints.{name}.{hi_key}")
            if j.direction < 0:  # the lower motor angle is the upper end in units
                keys = (keys[1], keys[0])
            out.append((self._motor_label(name), keys, coefficients, ends[0], ends[1]))
        return out

    def _said_connected(self) -> None:
        """Connected: after a fault, say it (as a warning, once per fault)."""
        self.connected = True
        if self._reconnecting:
            self._reconnecting = False
            log.warning("the %s backend reconnected after the fault", self.kind)

    def _said_failed(self, exc: BaseException) -> None:
        """A reconnect failed: say why once per fault (the loop tries again every second;
        the telemetry's fault shows the latest reason)."""
        if self._reconnecting and not self._failure_said:
            self._failure_said = True
            log.warning(
                "the %s backend could not reconnect yet (%s); trying again every second",
                self.kind,
                exc,
            )

    def _motor_command(self, model: dict[str, float], unit: str) -> MotorCommand:
        """The motor units (``unit``: "µs", "ticks") for the model angles ``model``,
        each clamped into its calibrated range; clamps are counted in :attr:`clamped`
        and :attr:`clamp_events`.

        Raises:
            BackendIOError: a motor clamped far beyond its range (see
                :func:`~armjog.backends.calibration.check_overshoot`); nothing is sent.
        """
        command = self.calibration.units_from_model(model, self.admitted)
        if command.clamped:
            self.clamp_events += 1
        self.clamped = command.clamped
        refused = check_overshoot(command, self.calibration, unit, self.admitted)
        if refused is not None:  # not sent; the link is fine, so no fault of the transport
            raise self._refused(refused)
        self._tighten(command.units)
        return command

    def _motor_label(self, name: str) -> str:
        """How messages name joint ``name``'s motor (its servo id, pin or channel)."""
        return f"joint {name}'s motor"

    def _admit(self, units: Mapping[str, float], unit: str) -> None:
        """The motors measured at ``units`` (at rest, before any command) that rest
        outside their calibrated range: each one's range is widened to exactly where it
        rests, so that holding it there is no clamp (a move nobody asked for) and no
        fault. The jog controller admits the pose the same way and lets a jog only bring
        it back inside; :meth:`_tighten` narrows the range as it comes. Each such motor
        is named in :attr:`outside_notes` (and its message logged as a warning)."""
        self.admitted = {}
        self.outside_notes = {}
        for name, value in units.items():
            j = self.calibration.joints.get(name)
            if j is None or j.lower <= value <= j.upper:
                continue
            slack = ADMIT_SLACK * max(1.0, abs(value))  # rounding of the way back from rad
            self.admitted[name] = (min(j.lower, value - slack), max(j.upper, value + slack))
            over = (j.lower - value if value < j.lower else value - j.upper) / j.units_per_rad
            deg = math.degrees(j.motor_angle_from_units(value))
            lo_deg, hi_deg = sorted(
                math.degrees(j.motor_angle_from_units(u)) for u in (j.lower, j.upper)
            )
            note = (
                f"{self._motor_label(name)} rests at {value:g} {unit} ({deg:.2f} deg), "
                f"{math.degrees(over):.2f} deg {'below' if value < j.lower else 'above'} its "
                f"calibrated range [{j.lower:g}, {j.upper:g}] {unit} "
                f"([{lo_deg:.2f}, {hi_deg:.2f}] deg): "
                "it is held where it is; only a jog that brings it back inside moves it "
                "(one further out is held), and the range tightens as it comes in"
            )
            self.outside_notes[name] = note
            log.warning("%s", note)

    def _tighten(self, units: Mapping[str, float]) -> None:
        """After a command of ``units``: narrow each widened range to it (never outward);
        a motor back inside its calibrated range has that range again."""
        for name, (lower, upper) in list(self.admitted.items()):
            j = self.calibration.joints[name]
            value = units.get(name)
            if value is None:
                continue
            slack = ADMIT_SLACK * max(1.0, abs(value))
            lower = min(j.lower, max(lower, value - slack))
            upper = max(j.upper, min(upper, value + slack))
            if lower >= j.lower and upper <= j.upper:
                del self.admitted[name]
                self.outside_notes.pop(name, None)
                log.info("%s is back inside its calibrated range", self._motor_label(name))
            else:
                self.admitted[name] = (lower, upper)

    @abstractmethod
    def _close_transport(self) -> None:
        """Release the port or bus; must not raise."""

    def _release_on_fault(self) -> str:
        """Release every joint over a link that still carries commands, after a fault;
        say what became of them. Must not raise."""
        return "the joints could not be released: this backend cannot do it after a fault"

    def close(self) -> None:
        with contextlib.suppress(BackendIOError):
            self.stop()
        self._close_transport()
        self.connected = False

    def _fault(self, exc: BackendIOError, *, link_ok: bool = False) -> BackendIOError:
        """Count the fault, release the joints if configured to and the link allows
        (``link_ok``: the device answered or still takes commands), close the transport.

        Returns:
            The error to raise: ``exc`` itself, or (after a fault while connected with
            ``on_stop = "torque_off"``) one whose message adds what became of the joints.
        """
        self.faults += 1
        if self.connected:  # what the reconnects say, once each (_said_connected, _said_failed)
            self._reconnecting, self._failure_said = True, False
        note = None
        if self.connected and self.on_stop == "torque_off":
            if link_ok:
                note = self._release_on_fault()
            else:
                note = (
                    "the link is dead, so the joints could not be released "
                    '(on_stop = "torque_off"): they keep their last command until their '
                    "power is cut"
                )
            self.after_fault = note
        self.connected = False
        self._close_transport()
        if note is None:
            self.last_fault = str(exc)
            return exc
        error = BackendIOError(f"{exc}; {note}")
        error.__cause__ = exc
        self.last_fault = str(error)
        return error

    def _refused(self, message: str) -> BackendIOError:
        """A command not sent because it would take the arm off the model (a motor clamped
        far beyond its range): counted and reported like a fault, but the link is fine and
        stays open, so the loop's stop() still holds or releases the joints."""
        self.faults += 1
        self.last_fault = message
        return BackendIOError(message)

    def _require_connected(self) -> None:
        if not self.connected:
            raise BackendIOError(
                f"the {self.kind} backend is not connected"
                + (f" (last fault: {self.last_fault})" if self.last_fault else "")
                + "; call connect()"
            )
