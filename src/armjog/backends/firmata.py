"""Hobby servos on an Arduino running StandardFirmata, over a serial port (pyserial).

The Firmata messages are written here, not through a client library (the protocol is
small and the maintained Python clients wrap it in their own threads):

* ``SERVO_CONFIG`` sysex ``F0 70 pin minLSB minMSB maxLSB maxMSB F7`` attaches a servo;
* pulse widths in **µs** go out as an analog message ``E0|pin LSB MSB`` (pins 0..15) or
  an ``EXTENDED_ANALOG`` sysex ``F0 6F pin b0 b1 b2 F7`` (pins 16..127). StandardFirmata
  passes them to ``Servo.write()``, which takes values ≥ 544 as µs (below that it would
  read whole degrees: far too coarse for jogging), so pulses are kept ≥ 544 µs;
* ``REPORT_VERSION`` (``F9``) is the heartbeat: the board answers ``F9 major minor``;
  silence for ``io_timeout_s`` is a fault;
* torque off: ``SET_PIN_MODE`` to OUTPUT (which detaches the servo) and the pin low.

What it cannot do: know where a servo is. See :mod:`armjog.backends._pwm` for the slow
start, and note that opening the port resets most Arduinos (DTR): servos go limp for
the second or two the bootloader takes, and on ``SERVO_CONFIG`` the Arduino Servo
library starts at its default 1500 µs until the first pulse width arrives a few
milliseconds later — a twitch toward the middle that no host software can prevent.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from armjog.backends._keys import KeyReader, joint_known_keys, read_addresses, unknown_joint_keys
from armjog.backends._pwm import (
    PWM_BACKEND_DEFAULTS,
    PWM_BACKEND_KEYS,
    PwmServoBackend,
    check_pwm_keys,
)
from armjog.backends.base import (
    ConnectPendingError,
    DeviceFaultError,
    describe_io_error,
    import_extra,
)
from armjog.backends.calibration import PWM_KEYS, Calibration, pair_joints, read_calibration
from armjog.backends.ports import port_of
from armjog.backends.pose_state import PoseStateFile
from armjog.errors import BackendIOError

ANALOG_MESSAGE = 0xE0
REPORT_VERSION = 0xF9
SET_PIN_MODE = 0xF4
SET_DIGITAL_PIN_VALUE = 0xF5
START_SYSEX = 0xF0
END_SYSEX = 0xF7
SERVO_CONFIG = 0x70
EXTENDED_ANALOG = 0x6F
PIN_MODE_OUTPUT = 0x01

#: ``Servo.write(v)`` takes v < 544 as degrees, so the smallest pulse we can send in µs.
MIN_PULSE_US = 544.0
#: Largest pulse the AVR Servo library can be configured for (2400 + 127·4 µs).
MAX_PULSE_US = 2908.0
#: SERVO_CONFIG min/max must fit the AVR Servo library's int8 offsets in 4 µs steps from
#: 544 and 2400: min in 36..1052, max in 1892..2908.
CONFIG_MIN_RANGE_US = (36, 1052)
CONFIG_MAX_RANGE_US = (1892, 2908)
#: The AVR Servo library keeps its limits as int8 offsets in 4 µs steps:
#: ``min = 544 - 4·((544 - min_us) / 4)`` and ``max = 2400 - 4·((2400 - max_us) / 4)``,
#: C's division truncating toward zero, so ``SERVO_CONFIG`` max 2450 becomes 2448 on the
#: board, and the board clamps every pulse into those limits.
SERVO_STEP_US = 4


def board_limit_us(value_us: int, end: str) -> int:
    """What the AVR Servo library keeps of a ``SERVO_CONFIG`` ``end`` ("min" or "max")
    limit of ``value_us``: the limit the board really enforces."""
    base = int(MIN_PULSE_US) if end == "min" else 2400
    offset = abs(base - value_us) // SERVO_STEP_US  # truncated toward zero, as in C
    return base - SERVO_STEP_US * offset if value_us < base else base + SERVO_STEP_US * offset


def config_limit_us(calibrated_us: float, end: str) -> int:
    """The ``SERVO_CONFIG`` limit to send for a calibrated range ending at
    ``calibrated_us``: the nearest value on the Servo library's 4 µs grid that does not
    cut the range (at or below a min, at or above a max), which the board keeps as it is;
    within what the library can hold. armjog itself keeps the pulses within the range."""
    base = int(MIN_PULSE_US) if end == "min" else 2400
    steps = (calibrated_us - base) / SERVO_STEP_US
    value = base + SERVO_STEP_US * (
        math.floor(steps + 1e-9) if end == "min" else math.ceil(steps - 1e-9)
    )
    lo, hi = CONFIG_MIN_RANGE_US if end == "min" else CONFIG_MAX_RANGE_US
    return min(max(value, lo), hi)


def inward_on_grid_us(value_us: float, end: str) -> int:
    """The nearest pulse on the Servo library's 4 µs grid inside a calibrated range
    ending at ``value_us`` (at or above a "min", at or below a "max"): an end the board
    keeps as it is (``armjog calibrate`` writes the ends so)."""
    base = int(MIN_PULSE_US) if end == "min" else 2400
    steps = (value_us - base) / SERVO_STEP_US
    return base + SERVO_STEP_US * (
        math.ceil(steps - 1e-9) if end == "min" else math.floor(steps + 1e-9)
    )


def grid_notes(joints: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Calibrated pulse ends off the Servo library's 4 µs grid, one note each: the board
    then enforces a limit just outside the end (armjog keeps the pulses within it), and
    for the board itself to stop there the end must be on the grid."""
    notes = []
    for name, joint in joints.items():
        hw = joint.hardware
        for key, end in (("pulse_min_us", "min"), ("pulse_max_us", "max")):
            value = hw.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                continue
            if not math.isfinite(value) or float(value) == board_limit_us(round(value), end):
                continue
            base = int(MIN_PULSE_US) if end == "min" else 2400
            below = base + SERVO_STEP_US * math.floor((value - base) / SERVO_STEP_US)
            kept = board_limit_us(round(value), end)
            notes.append(
                (
                    f"joints.{name}.{key}",
                    f"{value:g} µs is off StandardFirmata's 4 µs grid: its Servo library keeps "
                    f"SERVO_CONFIG limits in 4 µs steps from {base} µs ({round(value)} would "
                    f"become {kept}). armjog sends {config_limit_us(float(value), end)} µs, just "
                    f"outside the calibrated end, and keeps the pulses within {value:g} itself; "
                    f"for the board to enforce the end too, set {key} = {below} or "
                    f"{below + SERVO_STEP_US}",
                )
            )
    return notes


BACKEND_KEYS = {
    **PWM_BACKEND_KEYS,
    "port": "the Arduino's serial port, e.g. /dev/ttyACM0 or COM3",
    "serial_number": "the Arduino's USB serial number (armjog ports lists it): found on "
    "every connect, whatever its path",
    "baud_rate": "StandardFirmata's baud rate (57600)",
    "connect_timeout_s": "how long to wait for the board after opening the port, s",
    "io_timeout_s": "silence after a heartbeat that counts as a fault, s",
    "heartbeat_s": "how often to ask the board for its version, s",
}
#: What each key is when the table does not give it.
BACKEND_DEFAULTS = {
    **PWM_BACKEND_DEFAULTS,
    "baud_rate": 57600,
    "connect_timeout_s": 5.0,
    "io_timeout_s": 1.0,
    "heartbeat_s": 0.25,
}
JOINT_ADDRESS = ("pin", 2, 127, "the Arduino pin of the servo's signal wire, e.g. 9")


#: A connect attempt whose backend has been closed this long (not reopened at once, as a
#: reconnect does) gives up and closes its port, s.
ABANDON_AFTER_S = 0.5


def scan_messages(buf: bytearray) -> tuple[int, int] | None:
    """Consume the whole Firmata messages at the start of ``buf`` (an incomplete one is
    left for more bytes); the last version report among them, or None."""
    found = None
    i = 0
    while i < len(buf):
        byte = buf[i]
        if byte == REPORT_VERSION:
            if len(buf) - i < 3:
                break
            found = (buf[i + 1], buf[i + 2])
            i += 3
        elif byte == START_SYSEX:
            end = buf.find(END_SYSEX, i)
            if end < 0:
                break
            i = end + 1
        elif 0x80 <= byte < 0xF0:
            if len(buf) - i < 3:
                break
            i += 3  # digital / analog reports: 3 bytes; not used
        else:
            i += 1
    del buf[:i]
    return found


class _Attempt:
    """One connect attempt on its own thread: open the port, wait for the board's version.

    Its result (:attr:`ser` and :attr:`version`, or :attr:`error`) is taken by the
    backend's next :meth:`FirmataBackend.connect` (:attr:`claimed`); one nobody takes
    because the backend was closed for good closes its port.
    """

    def __init__(self, backend: FirmataBackend) -> None:
        self.backend = backend
        self.started = time.monotonic()
        self.done = threading.Event()
        self.ser: Any = None
        self.rx = bytearray()
        self.version: tuple[int, int] | None = None
        self.error: BackendIOError | None = None
        self.claimed = False
        self._thread = threading.Thread(
            target=self._run, name="armjog-firmata-connect", daemon=True
        )

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        backend = self.backend
        try:
            backend._attempt_connect(self)
        except BackendIOError as exc:
            self.error = exc
        except Exception as exc:  # an attempt's thread must end with a result, whatever it is
            self.error = BackendIOError(f"connecting to {backend.port} failed: {exc!r}")
        if self.error is not None and self.ser is not None:
            with contextlib.suppress(Exception):
                self.ser.close()
            self.ser = None
        self.done.set()
        while self.ser is not None:  # until taken, or the backend was closed for good
            with backend._attempt_lock:
                if self.claimed:
                    return
                if backend._abandoned():
                    if backend._attempt is self:
                        backend._attempt = None
                    ser, self.ser = self.ser, None
                    self.claimed = True
                    with contextlib.suppress(Exception):
                        ser.close()
                    return
            time.sleep(0.05)


def _lsb_msb(value: int) -> list[int]:
    return [value & 0x7F, (value >> 7) & 0x7F]


def servo_config_message(pin: int, min_us: int, max_us: int) -> bytes:
    """``SERVO_CONFIG``: attach a servo on ``pin`` with the given pulse range, µs."""
    return bytes([START_SYSEX, SERVO_CONFIG, pin, *_lsb_msb(min_us), *_lsb_msb(max_us), END_SYSEX])


def pulse_message(pin: int, pulse_us: int) -> bytes:
    """A pulse width in µs for a servo pin: analog message, or extended analog past pin 15."""
    if pin <= 15:
        return bytes([ANALOG_MESSAGE | pin, *_lsb_msb(pulse_us)])
    return bytes(
        [START_SYSEX, EXTENDED_ANALOG, pin, *_lsb_msb(pulse_us), (pulse_us >> 14) & 0x7F, END_SYSEX]
    )


class FirmataBackend(PwmServoBackend):
    """Servos on StandardFirmata pins.

    Args:
        port: Serial port path.
        pins: ``{joint: pin}``.
        calibration: Model angles ↔ pulse widths.
        clock: Time in s.
        baud_rate: StandardFirmata's is 57600.
        connect_timeout_s: Wait this long for the board to answer after opening the port
            (an Uno resets and takes about 2 s).
        io_timeout_s: A heartbeat unanswered this long is a fault.
        heartbeat_s: Interval between heartbeats, s.
        startup_speed_dps, on_stop, state: See :class:`PwmServoBackend`.
        serial_number: The board's USB serial number, looked up on every connect (then
            ``port`` is only where it was last found).
    """

    kind = "firmata"

    def __init__(
        self,
        port: str,
        pins: Mapping[str, int],
        calibration: Calibration,
        clock: Callable[[], float],
        *,
        baud_rate: int = 57600,
        connect_timeout_s: float = 5.0,
        io_timeout_s: float = 1.0,
        heartbeat_s: float = 0.25,
        startup_speed_dps: float = 20.0,
        on_stop: str = "hold",
        state: PoseStateFile | None = None,
        serial_number: str | None = None,
    ) -> None:
        super().__init__(
            calibration,
            clock,
            {name: f"pin {pin}" for name, pin in pins.items()},
            startup_speed_dps=startup_speed_dps,
            on_stop=on_stop,
            pulse_bounds_us=(MIN_PULSE_US, MAX_PULSE_US),
            state=state,
        )
        self._serial_mod = import_extra("serial", "firmata")
        self.port = port
        #: The board's USB serial number: where given, its port is looked up on every
        #: connect (:func:`~armjog.backends.ports.port_of`), so a replug is found again.
        self.serial_number = serial_number
        self.pins = dict(pins)
        self.baud_rate = baud_rate
        self.connect_timeout_s = connect_timeout_s
        self.io_timeout_s = io_timeout_s
        self.heartbeat_s = heartbeat_s
        self._ser: Any = None
        self._rx = bytearray()
        self._attached: set[str] = set()
        self._on_board: dict[str, int] = {}
        self._heartbeat_sent: float | None = None
        self._last_heartbeat = 0.0
        self.firmata_version: tuple[int, int] | None = None
        self._attempt_lock = threading.RLock()
        self._attempt: _Attempt | None = None
        self._closed_since: float | None = None
        self._answered_before = False

    # -- transport -------------------------------------------------------------------------
    def _open(self) -> None:
        """Take the port from a connect attempt (:class:`_Attempt`, its own thread).

        The first connect waits for it (up to ``connect_timeout_s``: an Uno resets when
        the port opens). Once the board has answered before, a reconnect does not wait:
        the jog loop calls :meth:`connect` from its ticking thread, which must go on
        ticking and reporting while a board that opens but stays silent is waited for;
        until the attempt ends, :class:`~armjog.backends.base.ConnectPendingError` says
        so, and the next call takes its result (a failure starts the next attempt).
        """
        with self._attempt_lock:
            self._closed_since = None
            attempt = self._attempt
            if attempt is None:
                attempt = self._attempt = _Attempt(self)
                attempt.start()
        budget = 0.0 if self._answered_before else self.connect_timeout_s + 2.0
        attempt.done.wait(budget)
        with self._attempt_lock:
            if not attempt.done.is_set():
                raise ConnectPendingError(
                    f"waiting for the Firmata board on {self.port} to answer "
                    f"({time.monotonic() - attempt.started:.1f} of {self.connect_timeout_s:g} s)"
                )
            self._attempt = None
            attempt.claimed = True
        if attempt.error is not None:
            if self._answered_before:  # the next call finds the next attempt under way
                with self._attempt_lock:
                    self._attempt = _Attempt(self)
                    self._attempt.start()
            raise attempt.error
        self._ser = attempt.ser
        self._rx = attempt.rx
        self.firmata_version = attempt.version
        self._answered_before = True
        self._attached.clear()
        self._on_board.clear()
        self._heartbeat_sent = None
        self._last_heartbeat = time.monotonic()

    def _attempt_connect(self, attempt: _Attempt) -> None:
        """Open the port and wait for the board's version report (on the attempt's thread;
        touches nothing of the backend but the attempt)."""
        path = port_of(self)
        try:
            ser = self._serial_mod.Serial(
                path, self.baud_rate, timeout=0, write_timeout=self.io_timeout_s
            )
        except (OSError, ValueError, self._serial_mod.SerialException) as exc:
            raise BackendIOError(
                f"cannot open the Arduino's port {self.port}: {describe_io_error(exc)}"
            ) from exc
        attempt.ser = ser
        deadline = time.monotonic() + self.connect_timeout_s
        next_query = time.monotonic()  # a stray byte only hurries a bootloader on
        while not self._abandoned():
            try:
                waiting = ser.in_waiting
                if waiting:
                    attempt.rx += ser.read(waiting)
                version = scan_messages(attempt.rx)
                if version is not None:
                    attempt.version = version
                    return
                now = time.monotonic()
                if now >= deadline:
                    break
                if now >= next_query:
                    ser.write(bytes([REPORT_VERSION]))
                    next_query = now + 0.5
            except (OSError, self._serial_mod.SerialException) as exc:
                raise BackendIOError(
                    f"talking to the Arduino on {self.port} failed: {describe_io_error(exc)}"
                ) from exc
            time.sleep(0.005)
        raise BackendIOError(
            f"no Firmata board answers on {self.port} within {self.connect_timeout_s:g} s; "
            "is StandardFirmata uploaded (Arduino IDE: File > Examples > Firmata) and "
            f"the baud rate {self.baud_rate}?"
        )

    def _abandoned(self) -> bool:
        """Closed for good: closed (not by a reconnect's close-then-connect) this long ago."""
        with self._attempt_lock:
            since = self._closed_since
        return since is not None and time.monotonic() - since > ABANDON_AFTER_S

    def close(self) -> None:
        super().close()
        with self._attempt_lock:
            self._closed_since = time.monotonic()

    def _write(self, data: bytes) -> None:
        try:
            self._ser.write(data)
        except (OSError, self._serial_mod.SerialException) as exc:
            raise BackendIOError(
                f"writing to the Arduino on {self.port} failed: {describe_io_error(exc)}"
            ) from exc

    def _read_versions(self) -> bool:
        """Read what the board sent; True if it contained a version report."""
        try:
            waiting = self._ser.in_waiting
            if waiting:
                self._rx += self._ser.read(waiting)
        except (OSError, self._serial_mod.SerialException) as exc:
            raise BackendIOError(
                f"reading from the Arduino on {self.port} failed: {describe_io_error(exc)}"
            ) from exc
        version = scan_messages(self._rx)
        if version is not None:
            self.firmata_version = version
        return version is not None

    def _poll(self) -> None:
        now = time.monotonic()
        if self._read_versions():
            self._heartbeat_sent = None
            self._last_heartbeat = now
        if self._heartbeat_sent is not None and now - self._heartbeat_sent > self.io_timeout_s:
            raise DeviceFaultError(  # the port itself still takes writes
                f"the Arduino on {self.port} stopped answering "
                f"(no reply to a heartbeat within {self.io_timeout_s:g} s)"
            )
        if self._heartbeat_sent is None and now - self._last_heartbeat >= self.heartbeat_s:
            self._write(bytes([REPORT_VERSION]))
            self._heartbeat_sent = now

    def _send(self, pulses_us: Mapping[str, float]) -> None:
        out = bytearray()
        for name, value in pulses_us.items():
            pin = self.pins[name]
            us = round(value)
            if name not in self._attached:
                j = self.calibration.joints[name]
                # on the Servo library's 4 µs grid (kept as sent), not cutting the range
                lo, hi = config_limit_us(j.lower, "min"), config_limit_us(j.upper, "max")
                # config and first pulse in one write: the Servo library's 1500 µs default
                # lasts as short as possible
                out += servo_config_message(pin, lo, hi)
                out += pulse_message(pin, us)
                self._attached.add(name)
            elif self._on_board.get(name) != us:
                out += pulse_message(pin, us)
            self._on_board[name] = us
        if out:
            self._write(bytes(out))

    def _release(self) -> None:
        out = bytearray()
        for _name, pin in self.pins.items():
            out += bytes([SET_PIN_MODE, pin, PIN_MODE_OUTPUT, SET_DIGITAL_PIN_VALUE, pin, 0])
        self._write(bytes(out))
        self._attached.clear()
        self._on_board.clear()

    def _release_after_fault(self) -> str:
        self._release()
        return (
            "the servo pins were set to OUTPUT low (detached), but the board does not answer, "
            "so that cannot be confirmed"
        )

    def _close_transport(self) -> None:
        ser, self._ser = self._ser, None
        if ser is not None:
            with contextlib.suppress(
                Exception
            ):  # closing a vanished port may fail; nothing left to do
                ser.close()

    def status(self) -> dict[str, object]:
        return {**super().status(), "port": self.port, "firmata_version": self.firmata_version}


def problems(config: Any) -> list[tuple[str, str]]:
    """Problems of the ``[backend]`` table and the joints' keys for Firmata."""
    r = KeyReader(config.backend, "backend", BACKEND_KEYS)
    r.unknown()
    serial_number = r.string("serial_number")
    r.string("port", required=serial_number is None and "serial_number" not in r.table)
    r.integer("baud_rate", BACKEND_DEFAULTS["baud_rate"], lo=300, hi=4_000_000)
    for key in ("connect_timeout_s", "io_timeout_s", "heartbeat_s"):
        r.number(key, BACKEND_DEFAULTS[key])
    check_pwm_keys(r)
    out = r.problems
    out += unknown_joint_keys(config.joints, joint_known_keys("pin", PWM_KEYS), "firmata")
    out += read_addresses(config.joints, *JOINT_ADDRESS)[1]
    out += read_calibration(
        config.joints,
        "us",
        config.elbow,
        bounds=(MIN_PULSE_US, MAX_PULSE_US),
        pair=pair_joints(config),
    )[1]
    return out


def from_config(
    config: Any, clock: Callable[[], float], calibration: Calibration, state: PoseStateFile | None
) -> FirmataBackend:
    """Build from a config already checked with :func:`problems`."""
    b = config.backend
    pins, _ = read_addresses(config.joints, *JOINT_ADDRESS)
    return FirmataBackend(
        str(b.get("port", "")),
        pins,
        calibration,
        clock,
        baud_rate=int(b.get("baud_rate", BACKEND_DEFAULTS["baud_rate"])),
        connect_timeout_s=float(b.get("connect_timeout_s", BACKEND_DEFAULTS["connect_timeout_s"])),
        io_timeout_s=float(b.get("io_timeout_s", BACKEND_DEFAULTS["io_timeout_s"])),
        heartbeat_s=float(b.get("heartbeat_s", BACKEND_DEFAULTS["heartbeat_s"])),
        startup_speed_dps=float(b.get("startup_speed_dps", BACKEND_DEFAULTS["startup_speed_dps"])),
        on_stop=str(b.get("on_stop", BACKEND_DEFAULTS["on_stop"])),
        state=state,
        serial_number=b.get("serial_number"),
    )
