"""Hobby servos on a PCA9685 16-channel PWM board over I²C (Adafruit's driver).

The PCA9685 counts 4096 ticks per PWM period; at ``pwm_frequency_hz`` = 50 one tick is
about 4.9 µs (the resolution of this backend, ≈ 0.44° on a 11.1 µs/deg servo). A pulse
of ``p`` µs is ``round(p · f · 4096 / 10⁶)`` ticks, with the frequency ``f`` the chip
really runs at: ``reference_clock_hz / 4096 / (prescale + 1)`` (the chip's oscillator
is nominally 25 MHz; measure and set ``reference_clock_hz`` for exact pulses).

Unlike Firmata, the board keeps producing its pulses while the host program restarts,
and its registers say which: on connect the pulses already running are read back and
the slow start begins from there (no jump). A board that lost power starts with every
output off, and then the first pulse of each servo is a jump.

Blinka (``board``/``busio``) finds the I²C pins of a Raspberry Pi; tests pass their
own I²C bus object instead.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

from armjog.backends._keys import KeyReader, joint_known_keys, read_addresses, unknown_joint_keys
from armjog.backends._pwm import (
    PWM_BACKEND_DEFAULTS,
    PWM_BACKEND_KEYS,
    PwmServoBackend,
    check_pwm_keys,
)
from armjog.backends.base import DeviceFaultError, describe_io_error, import_extra
from armjog.backends.calibration import PWM_KEYS, Calibration, pair_joints, read_calibration
from armjog.backends.pose_state import PoseStateFile
from armjog.errors import BackendError, BackendIOError

MODE1_SLEEP = 0x10
MODE1_AI = 0x20
MODE1_RESTART = 0x80
#: Pulse widths any hobby servo is given, µs (for armjog calibrate).
PULSE_BOUNDS_US = (400.0, 2700.0)
#: How often the chip's settings are checked while writing, s.
CHECK_INTERVAL_S = 0.5

BACKEND_KEYS = {
    **PWM_BACKEND_KEYS,
    "i2c_address": "the board's I2C address (64 = 0x40 unless the A0..A5 pads are bridged)",
    "pwm_frequency_hz": "servo pulse frequency, Hz (50)",
    "reference_clock_hz": "the chip's oscillator, Hz (25000000 nominal)",
}
#: What each key is when the table does not give it.
BACKEND_DEFAULTS = {
    **PWM_BACKEND_DEFAULTS,
    "i2c_address": 0x40,
    "pwm_frequency_hz": 50.0,
    "reference_clock_hz": 25_000_000,
}
JOINT_ADDRESS = ("channel", 0, 15, "the PCA9685 output 0..15 the servo is plugged into")


#: What to do on a board where Blinka has no I2C, for the error that says so.
BLINKA_HINT = (
    "on a Raspberry Pi (or another board Blinka supports), enable I2C (sudo raspi-config > "
    "Interface Options > I2C); on a PC, plug in a USB-to-I2C adapter that Blinka supports "
    "and set its variable before starting armjog (an MCP2221: BLINKA_MCP2221=1; an FT232H: "
    "BLINKA_FT232H=1); where Blinka detects the board wrongly, BLINKA_FORCEBOARD and "
    "BLINKA_FORCECHIP name it"
)


def _detected_board(board: Any) -> str:
    """The board and chip Blinka detected, for messages."""
    board_id = getattr(board, "board_id", None) or "unknown"
    try:
        from adafruit_platformdetect import Detector

        with contextlib.redirect_stdout(sys.stderr):
            chip_id = Detector().chip.id
    except Exception:  # detection is only for the message
        chip_id = "unknown"
    return f"board {board_id}, chip {chip_id}"


def _default_i2c() -> Any:
    """The Raspberry Pi's I²C bus through Blinka. Blinka prints its warnings to stdout,
    which may carry telemetry (``armjog drive``): they go to stderr instead."""
    try:
        with contextlib.redirect_stdout(sys.stderr):
            import board
            import busio
    except (ImportError, NotImplementedError, RuntimeError) as exc:
        raise BackendError(
            f"cannot find this computer's I2C pins through Blinka ({exc}); the pca9685 backend "
            "runs on a Raspberry Pi (or another board Blinka supports) with I2C enabled "
            "(sudo raspi-config > Interface Options > I2C)"
        ) from exc
    try:
        with contextlib.redirect_stdout(sys.stderr):
            return busio.I2C(board.SCL, board.SDA)
    except (ImportError, AttributeError, NotImplementedError) as exc:
        # Blinka knows the board, but not its I2C pins (a PC: "cannot import name
        # 'i2cPorts'" from inside busio.I2C())
        raise BackendError(
            f"Blinka does not support I2C on this computer ({_detected_board(board)}: "
            f"{type(exc).__name__}: {exc}), so the pca9685 backend cannot reach the board; "
            + BLINKA_HINT
        ) from exc
    except (OSError, ValueError, RuntimeError) as exc:
        raise BackendIOError(f"cannot open the I2C bus: {describe_io_error(exc)}") from exc


class PCA9685Backend(PwmServoBackend):
    """Servos on PCA9685 channels.

    Args:
        channels: ``{joint: channel}``.
        calibration: Model angles ↔ pulse widths.
        clock: Time in s.
        i2c_address: The board's address (0x40 by default).
        pwm_frequency_hz: Servo frame rate, Hz.
        reference_clock_hz: The chip's oscillator frequency, Hz.
        i2c_factory: Makes the ``busio.I2C``-like bus; default: Blinka's on a Pi.
        startup_speed_dps, on_stop, state: See :class:`PwmServoBackend`.
    """

    kind = "pca9685"

    def __init__(
        self,
        channels: Mapping[str, int],
        calibration: Calibration,
        clock: Callable[[], float],
        *,
        i2c_address: int = 0x40,
        pwm_frequency_hz: float = 50.0,
        reference_clock_hz: int = 25_000_000,
        i2c_factory: Callable[[], Any] | None = None,
        startup_speed_dps: float = 20.0,
        on_stop: str = "hold",
        state: PoseStateFile | None = None,
    ) -> None:
        super().__init__(
            calibration,
            clock,
            {name: f"channel {ch}" for name, ch in channels.items()},
            startup_speed_dps=startup_speed_dps,
            on_stop=on_stop,
            pulse_bounds_us=PULSE_BOUNDS_US,
            state=state,
        )
        self._driver = import_extra("adafruit_pca9685", "pca9685")
        self.channels = dict(channels)
        self.i2c_address = i2c_address
        self.pwm_frequency_hz = pwm_frequency_hz
        self.reference_clock_hz = reference_clock_hz
        self._i2c_factory = i2c_factory or _default_i2c
        self._i2c: Any = None
        self._pca: Any = None
        self._prescale = int(reference_clock_hz / 4096.0 / pwm_frequency_hz + 0.5) - 1
        self.frequency_hz = reference_clock_hz / 4096.0 / (self._prescale + 1)
        self._on_chip: dict[str, int] = {}
        self._running: dict[str, float] = {}
        self._last_check = 0.0

    def ticks_from_pulse(self, pulse_us: float) -> int:
        """LEDn_OFF count for a pulse: round(p · f · 4096 / 10⁶), with ON at 0."""
        return max(1, min(4095, round(pulse_us * 1e-6 * self.frequency_hz * 4096)))

    def _open(self) -> None:
        try:
            self._i2c = self._i2c_factory()
            # the driver's constructor probes the address and writes MODE1 = 0 (awake, no
            # auto-increment); the outputs keep whatever they were producing
            self._pca = self._driver.PCA9685(
                self._i2c, address=self.i2c_address, reference_clock_speed=self.reference_clock_hz
            )
            running = self._prescale == self._pca.prescale_reg
            if running:
                self._pca.mode1_reg = MODE1_AI  # keep running; multi-byte access needs AI
                self._running = self._read_running()
            else:
                self._running = {}
                self._pca.frequency = self.pwm_frequency_hz  # sleeps ~5 ms, then restarts
        except ValueError as exc:  # the driver's "No I2C device at address"
            raise BackendIOError(
                f"no PCA9685 answers at I2C address 0x{self.i2c_address:02x}: {exc}"
            ) from exc
        except OSError as exc:
            raise BackendIOError(f"I2C error talking to the PCA9685: {exc}") from exc
        self._on_chip.clear()
        self._last_check = self._clock()

    def _read_running(self) -> dict[str, float]:
        """Pulses the chip already produces, µs (channels full-off or full-on are left out)."""
        out = {}
        for name, ch in self.channels.items():
            on, off = self._pca.pwm_regs[ch]
            if on & 0x1000 or off & 0x1000:
                continue
            ticks = (off - on) % 4096
            if ticks:
                out[name] = ticks * 1e6 / (4096 * self.frequency_hz)
        return out

    def _pulses_on_device(self) -> dict[str, float]:
        return dict(self._running)

    def _poll(self) -> None:
        now = self._clock()
        if now - self._last_check < CHECK_INTERVAL_S:
            return
        self._last_check = now
        try:
            mode1, prescale = self._pca.mode1_reg, self._pca.prescale_reg
        except (OSError, ValueError) as exc:
            raise BackendIOError(f"the PCA9685 stopped answering on I2C: {exc}") from exc
        if mode1 & MODE1_SLEEP or prescale != self._prescale:
            raise DeviceFaultError(
                "the PCA9685 lost its settings (a power glitch on its logic supply?); "
                f"MODE1 = 0x{mode1:02x}, prescale = {prescale}"
            )

    def _send(self, pulses_us: Mapping[str, float]) -> None:
        try:
            for name, value in pulses_us.items():
                ticks = self.ticks_from_pulse(value)
                if self._on_chip.get(name) != ticks:
                    self._pca.channels[self.channels[name]].duty_cycle = ticks << 4
                    self._on_chip[name] = ticks
        except OSError as exc:
            raise BackendIOError(f"I2C error writing to the PCA9685: {exc}") from exc

    def _release(self) -> None:
        try:
            for ch in self.channels.values():
                self._pca.channels[ch].duty_cycle = 0  # LEDn_OFF full-off bit
        except OSError as exc:
            raise BackendIOError(f"I2C error writing to the PCA9685: {exc}") from exc
        self._on_chip.clear()

    def _release_after_fault(self) -> str:
        """Every output full off, after the chip lost its settings (it still answers):
        auto-increment first (a reset chip has it off, and LEDn writes need it)."""
        try:
            mode1 = self._pca.mode1_reg
            self._pca.mode1_reg = (mode1 & ~MODE1_RESTART) | MODE1_AI
            self._release()
            off = [n for n, ch in self.channels.items() if self._pca.pwm_regs[ch][1] & 0x1000]
        except (OSError, ValueError) as exc:
            raise BackendIOError(f"I2C error writing to the PCA9685: {exc}") from exc
        if len(off) < len(self.channels):
            still = ", ".join(n for n in self.channels if n not in off)
            return f"full off written, but {still} still read back as pulsing"
        return "every output set to full off (read back): the servos are limp"

    def _close_transport(self) -> None:
        i2c, self._i2c, self._pca = self._i2c, None, None
        if i2c is not None and hasattr(i2c, "deinit"):
            with contextlib.suppress(Exception):  # nothing left to do with a bus that is going away
                i2c.deinit()

    def status(self) -> dict[str, object]:
        return {
            **super().status(),
            "i2c_address": self.i2c_address,
            "frequency_hz": round(self.frequency_hz, 3),
        }


def problems(config: Any) -> list[tuple[str, str]]:
    """Problems of the ``[backend]`` table and the joints' keys for the PCA9685."""
    r = KeyReader(config.backend, "backend", BACKEND_KEYS)
    r.unknown()
    r.integer("i2c_address", BACKEND_DEFAULTS["i2c_address"], lo=0x03, hi=0x77)
    r.number("pwm_frequency_hz", BACKEND_DEFAULTS["pwm_frequency_hz"], lo=24, hi=1526)
    r.integer(
        "reference_clock_hz", BACKEND_DEFAULTS["reference_clock_hz"], lo=1_000_000, hi=50_000_000
    )
    check_pwm_keys(r)
    out = r.problems
    out += unknown_joint_keys(config.joints, joint_known_keys("channel", PWM_KEYS), "pca9685")
    out += read_addresses(config.joints, *JOINT_ADDRESS)[1]
    out += read_calibration(
        config.joints, "us", config.elbow, bounds=PULSE_BOUNDS_US, pair=pair_joints(config)
    )[1]
    return out


def from_config(
    config: Any,
    clock: Callable[[], float],
    calibration: Calibration,
    state: PoseStateFile | None,
    i2c_factory: Callable[[], Any] | None = None,
) -> PCA9685Backend:
    """Build from a config already checked with :func:`problems`."""
    b = config.backend
    channels, _ = read_addresses(config.joints, *JOINT_ADDRESS)
    return PCA9685Backend(
        channels,
        calibration,
        clock,
        i2c_address=int(b.get("i2c_address", BACKEND_DEFAULTS["i2c_address"])),
        pwm_frequency_hz=float(b.get("pwm_frequency_hz", BACKEND_DEFAULTS["pwm_frequency_hz"])),
        reference_clock_hz=int(b.get("reference_clock_hz", BACKEND_DEFAULTS["reference_clock_hz"])),
        i2c_factory=i2c_factory,
        startup_speed_dps=float(b.get("startup_speed_dps", BACKEND_DEFAULTS["startup_speed_dps"])),
        on_stop=str(b.get("on_stop", BACKEND_DEFAULTS["on_stop"])),
        state=state,
    )
