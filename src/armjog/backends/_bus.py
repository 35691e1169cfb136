"""What the serial bus-servo backends (Feetech, Dynamixel) share.

Both vendors' SDKs have the same shape — ``PortHandler``, ``PacketHandler``,
``GroupSyncWrite``, ``GroupSyncRead`` and ``COMM_SUCCESS`` — so one class drives both,
told the addresses and sizes by a :class:`BusSpec`.

Connect never moves a joint: it pings every id, reads the present positions, writes them
as the goals, and only then enables torque (not after the stop policy released the
servos: they stay limp until :meth:`BusServoBackend.write_targets` is called). A sync
write has no reply, so while writing, the present positions are also read every
``check_interval_s``; a servo that does not answer, or reports overload or overheating,
raises
:class:`~armjog.errors.BackendIOError` and the backend stops talking until
:meth:`connect` succeeds again. With ``on_stop = "torque_off"`` such a fault first
broadcasts torque off to every servo on the bus and reads each one's Torque Enable back
(the fault's message says which were released and which did not answer); a port that
fails (an unplugged adapter) cannot carry it, and the servos keep their last goal.
"""

from __future__ import annotations

import contextlib
import math
from abc import abstractmethod
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from armjog.backends._keys import COMMON_BACKEND_DEFAULTS, COMMON_BACKEND_KEYS, ON_STOP, KeyReader
from armjog.backends.base import HardwareBackend, describe_io_error, import_extra
from armjog.backends.calibration import Calibration
from armjog.backends.ports import port_of
from armjog.errors import BackendError, BackendIOError

try:  # pyserial's flush() raises termios.error, not an OSError, when the adapter vanishes
    from termios import error as _termios_error

    IO_ERRORS: tuple[type[BaseException], ...] = (OSError, _termios_error)
except ImportError:  # pragma: no cover - Windows
    IO_ERRORS = (OSError,)

#: ``[backend]`` keys of both bus-servo backends; each adds ``port`` and ``baud_rate``,
#: whose hints name its adapter and its servos' baud rate as shipped.
#: Defaults of :data:`BUS_BACKEND_KEYS`.
BUS_BACKEND_DEFAULTS: dict[str, Any] = {**COMMON_BACKEND_DEFAULTS, "check_interval_s": 0.1}
BUS_BACKEND_KEYS = {
    **COMMON_BACKEND_KEYS,
    "check_interval_s": "how often positions are read back while writing, s",
    "serial_number": "the adapter's USB serial number (armjog ports lists it): found on "
    "every connect, whatever its path",
}


def check_bus_keys(r: KeyReader, baud_range: tuple[int, int]) -> None:
    """Check a bus-servo ``[backend]`` table's ``port``, ``baud_rate`` (within the rates
    the vendor's servos can be set to), ``check_interval_s`` and ``on_stop``."""
    serial_number = r.string("serial_number")
    r.string("port", required=serial_number is None and "serial_number" not in r.table)
    r.integer("baud_rate", None, lo=baud_range[0], hi=baud_range[1])
    r.number("check_interval_s", BUS_BACKEND_DEFAULTS["check_interval_s"])
    r.choice("on_stop", ON_STOP, BUS_BACKEND_DEFAULTS["on_stop"])


@dataclass(frozen=True)
class BusSpec:
    """A servo family's control table, as far as this backend uses it.

    Attributes:
        vendor: For messages ("Feetech", "Dynamixel").
        torque_address: Torque enable register (1 byte).
        goal_address: Goal position register.
        goal_size: Its size in bytes.
        present_address: Present position register.
        present_size: Its size in bytes.
        raw_bounds: Goal positions the servo accepts in position mode, ticks.
    """

    vendor: str
    torque_address: int
    goal_address: int
    goal_size: int
    present_address: int
    present_size: int
    raw_bounds: tuple[int, int]


class BusServoBackend(HardwareBackend):
    """Serial bus servos with position feedback.

    Args:
        port: Serial port path.
        baud_rate: The servos' baud rate.
        ids: ``{joint: servo id}``.
        calibration: Model angles ↔ ticks.
        clock: Time in s (for the periodic check).
        on_stop: ``"hold"`` or ``"torque_off"``.
        check_interval_s: How often :meth:`write_targets` also reads positions, s.
        serial_number: The adapter's USB serial number, looked up on every connect
            (then ``port`` is only where it was last found).
    """

    spec: BusSpec
    #: The vendor SDK's module (the backend's extra).
    sdk_module: str

    def __init__(
        self,
        port: str,
        baud_rate: int,
        ids: Mapping[str, int],
        calibration: Calibration,
        clock: Callable[[], float],
        *,
        on_stop: str = "hold",
        check_interval_s: float = 0.1,
        serial_number: str | None = None,
    ) -> None:
        super().__init__(calibration)
        self.sdk = import_extra(self.sdk_module, self.kind)
        self.port = port
        #: The adapter's USB serial number: where given, its port is looked up on every
        #: connect (:func:`~armjog.backends.ports.port_of`), so a replug that changes the
        #: path is found again.
        self.serial_number = serial_number
        self.baud_rate = baud_rate
        self.ids = dict(ids)
        self._clock = clock
        self.on_stop = on_stop
        self.check_interval_s = check_interval_s
        self._port: Any = None
        self._ph: Any = None
        self._writer: Any = None
        self._reader: Any = None
        self._target_model: dict[str, float] = {}
        self._last_check = -math.inf
        self.models: dict[str, int] = {}
        self.present_ticks: dict[str, int] = {}
        self.servo_warnings: dict[str, str] = {}
        #: The servos' own goal limits read on connect, ``{joint: (lo, hi)}`` ticks.
        self.position_limits: dict[str, tuple[int, int]] = {}
        #: Refuse to connect if a servo's own limits do not hold the calibrated range.
        #: ``armjog calibrate`` turns it off: calibrating is how that range gets fixed.
        self.require_position_limits = True
        self.torque_on = False
        #: Released by the stop policy (a torque-off stop or fault): a reconnect keeps
        #: the torque off; the next write_targets turns it on.
        self._limp = False

    units = "ticks"

    # -- what a vendor provides --------------------------------------------------------------
    @abstractmethod
    def _packet_handler(self) -> Any:
        """The SDK's packet handler for this protocol."""

    @abstractmethod
    def _decode_present(self, data: list[int]) -> int:
        """Present position bytes → ticks."""

    @abstractmethod
    def _encode_goal(self, ticks: int) -> list[int]:
        """Ticks → goal position bytes, as the servo reads them (negative ones too: connect
        writes back a present position, which may be below 0)."""

    @abstractmethod
    def _check_status(self, name: str, error: int) -> None:
        """Look at a status packet's error byte; raise BackendIOError on a fault."""

    def _connect_checks(self) -> None:
        """Vendor checks after the ping (operating mode, homing offset); raise on a problem."""

    def _check_position_limits(self, name: str, lo: int, hi: int, register: str) -> None:
        """The servo's own goal limits, ``[lo, hi]`` ticks, must hold the calibrated range
        (a goal outside them is not reached); ``register`` names them in the vendor's words."""
        self.position_limits[name] = (lo, hi)
        j = self.calibration.joints[name]
        if self.require_position_limits and not (lo <= j.lower and j.upper <= hi):
            raise BackendError(
                f"{self._where(name)} limits its goals to [{lo}, {hi}] ticks, but the "
                f"calibrated range is [{j.lower:g}, {j.upper:g}]; narrow raw_min/raw_max or "
                f"widen the servo's {register}"
            )

    # -- SDK helpers -----------------------------------------------------------------------
    def _motor_label(self, name: str) -> str:
        return self._where(name)

    def _where(self, name: str) -> str:
        return f"{self.spec.vendor} servo id {self.ids[name]} (joint {name}) on {self.port}"

    def _comm(self, result: int, what: str) -> None:
        if result != self.sdk.COMM_SUCCESS:
            raise BackendIOError(f"{what}: {self._ph.getTxRxResult(result)}")

    def read_register(self, name: str, address: int, size: int) -> int:
        """One register of one servo, unsigned little-endian (raises BackendIOError)."""
        data, result, error = self._ph.readTxRx(self._port, self.ids[name], address, size)
        self._comm(result, f"reading address {address} of {self._where(name)}")
        self._check_status(name, error)
        return int.from_bytes(bytes(data[:size]), "little")

    def write_register(self, name: str, address: int, size: int, value: int) -> None:
        """Write one register of one servo, unsigned little-endian, and wait for its status
        (raises BackendIOError). A signed register's value must be encoded first: the
        vendors differ (Feetech: sign-magnitude, Dynamixel: two's complement)."""
        if not 0 <= value < 1 << (8 * size):
            raise BackendError(f"{value} does not fit {size} unsigned byte(s) (address {address})")
        data = list(int(value).to_bytes(size, "little"))
        result, error = self._ph.writeTxRx(self._port, self.ids[name], address, size, data)
        self._comm(result, f"writing address {address} of {self._where(name)}")
        self._check_status(name, error)

    def _sync_write(self, address: int, size: int, data: Mapping[str, list[int]]) -> None:
        writer = self.sdk.GroupSyncWrite(self._port, self._ph, address, size)
        for name, payload in data.items():
            writer.addParam(self.ids[name], payload)
        self._comm(writer.txPacket(), f"sync write to the {self.spec.vendor} servos on {self.port}")

    def _write_goals(self, ticks: Mapping[str, int]) -> None:
        data = {name: self._encode_goal(int(value)) for name, value in ticks.items()}
        self._sync_write(self.spec.goal_address, self.spec.goal_size, data)

    def _write_torque(self, enabled: bool, names: Iterable[str] | None = None) -> None:
        """Torque on or off for ``names`` (default: every joint)."""
        on = {name: [int(enabled)] for name in (self.ids if names is None else names)}
        self._sync_write(self.spec.torque_address, 1, on)

    def _read_present(self) -> dict[str, int]:
        reader = self._reader
        self._comm(reader.txPacket(), f"sync read request on {self.port}")
        out: dict[str, int] = {}
        for name, sid in self.ids.items():
            data, result, error = self._ph.readRx(self._port, sid, self.spec.present_size)
            if result != self.sdk.COMM_SUCCESS:
                self._port.is_using = False
                raise BackendIOError(
                    f"{self._where(name)} did not answer a position read: "
                    f"{self._ph.getTxRxResult(result)}"
                )
            self._check_status(name, error)
            out[name] = self._decode_present(list(data))
        self.present_ticks = out
        self._last_check = self._clock()
        return out

    # -- Backend ---------------------------------------------------------------------------
    @property
    def can_read(self) -> bool:
        return True

    def connect(self) -> None:
        """Open the port, ping every servo, set goal = present, then enable torque, unless
        ``on_stop = "torque_off"`` released the servos (a stop, or a fault while the bus
        answered): a reconnect must not stiffen a limp arm by itself."""
        self._close_transport()
        self.connected = False
        try:
            present = self._guard(self._bring_up)
        except BackendError as exc:  # a fault closed the port already; a servo set up
            self._close_transport()  # wrong is no fault of the bus (not counted), but
            self._said_failed(exc)  # closes it too
            raise
        self._admit(present, "ticks")
        self._target_model = self.calibration.model_from_units(present)
        self._said_connected()

    def _bring_up(self) -> dict[str, int]:
        self._open_port()
        for name, sid in self.ids.items():
            model, result, error = self._ph.ping(self._port, sid)
            self._comm(result, f"{self._where(name)} does not answer a ping")
            self._check_status(name, error)
            self.models[name] = int(model)
        self._connect_checks()
        present = self._read_present()
        self._write_goals(present)
        if self._limp:  # released by on_stop = "torque_off": limp until commanded again
            self.torque_on = False
        else:
            self._write_torque(True)
            self.torque_on = True
        return present

    def _open_port(self) -> None:
        self._port = self.sdk.PortHandler(port_of(self))
        try:
            opened = self._port.openPort()
        except Exception as exc:  # pyserial raises SerialException (an OSError) or ValueError
            self._port = None
            raise BackendIOError(
                f"cannot open the {self.spec.vendor} bus port {self.port}: {exc}"
            ) from exc
        if not opened:
            self._port = None
            raise BackendIOError(f"cannot open the {self.spec.vendor} bus port {self.port}")
        try:
            ok = self._port.setBaudRate(self.baud_rate)
        except Exception as exc:
            raise BackendIOError(f"cannot set {self.baud_rate} baud on {self.port}: {exc}") from exc
        if not ok:
            raise BackendError(
                f"{self.baud_rate} baud is not one the {self.spec.vendor} SDK supports"
            )
        self._ph = self._packet_handler()
        self._reader = self.sdk.GroupSyncRead(
            self._port, self._ph, self.spec.present_address, self.spec.present_size
        )
        for sid in self.ids.values():
            self._reader.addParam(sid)

    def read_positions(self) -> dict[str, float]:
        """Present model angles, rad (one sync read)."""
        self._require_connected()
        return self.calibration.model_from_units(self._guard(self._read_present))

    def write_targets(self, targets_rad: Mapping[str, float]) -> None:
        """Sync-write goals (clamped). After a torque-off stop, joints not given are
        re-based on their present position first (they may have been moved by hand), so
        turning torque back on moves only the joints asked for."""
        self._require_connected()
        if not self.torque_on:
            present = self._guard(self._read_present)
            self._admit(present, "ticks")  # (a hand may have moved it past its range)
            self._target_model = self.calibration.model_from_units(present)
        merged = dict(self._target_model)
        for name, value in targets_rad.items():
            merged[name] = self._target_value(name, value)
        command = self._motor_command(merged, "ticks")
        goals = {name: round(u) for name, u in command.units.items()}
        self._guard(lambda: self._write_goals(goals))
        self._target_model = merged
        if not self.torque_on:
            self._guard(lambda: self._write_torque(True))
            self.torque_on = True
        self._limp = False
        if self._clock() - self._last_check >= self.check_interval_s:
            self._guard(self._read_present)

    def stop(self) -> None:
        """Hold: goal = present position. Torque off: release every servo."""
        if not self.connected:
            return
        if self.on_stop == "torque_off":
            self._guard(lambda: self._write_torque(False))
            self.torque_on = False
            self._limp = True
            present = self._guard(self._read_present)
        else:
            present = self._guard(self._read_present)
            self._guard(lambda: self._write_goals(present))
        self._target_model = self.calibration.model_from_units(present)

    @property
    def released(self) -> bool:
        return self._limp and not self.torque_on

    def status(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "connected": self.connected,
            "can_read": True,
            "port": self.port,
            "torque_on": self.torque_on,
            "present_ticks": dict(self.present_ticks),
            "models": dict(self.models),
            "servo_warnings": dict(self.servo_warnings),
            "outside_range": dict(self.outside_notes),
            "clamped": list(self.clamped),
            "clamp_events": self.clamp_events,
            "faults": self.faults,
            "last_fault": self.last_fault,
            "after_fault": self.after_fault,
        }

    # -- raw access for armjog calibrate -----------------------------------------------------
    def read_units(self) -> dict[str, float]:
        """Present positions, ticks."""
        self._require_connected()
        return {k: float(v) for k, v in self._guard(self._read_present).items()}

    def write_units(self, ticks: Mapping[str, float]) -> None:
        """Goal positions in ticks, bypassing the calibration (clamped to what the servo
        accepts); enables torque on the joints given."""
        self._require_connected()
        lo, hi = self.spec.raw_bounds
        goals = {n: round(min(max(float(v), lo), hi)) for n, v in ticks.items()}
        self._guard(lambda: self._write_goals(goals))
        self._guard(lambda: self._write_torque(True, goals))
        self._limp = False

    def set_torque(self, enabled: bool, names: Iterable[str] | None = None) -> None:
        """Torque on (after goal = present, so nothing jumps) or off, on ``names`` only
        (default: every joint)."""
        self._require_connected()
        chosen = list(self.ids if names is None else names)
        if enabled:
            present = self._guard(self._read_present)
            self._guard(lambda: self._write_goals({n: present[n] for n in chosen}))
        self._guard(lambda: self._write_torque(enabled, chosen))
        if names is None:
            self.torque_on = enabled
        if enabled:
            self._limp = False

    # -- helpers ---------------------------------------------------------------------------
    def _guard(self, action: Callable[[], Any]) -> Any:
        try:
            return action()
        except BackendIOError as exc:  # the port works: a servo's error byte, or silence
            raise self._fault(exc, link_ok=True)  # noqa: B904 - the same error, or one naming it
        except IO_ERRORS as exc:  # pyserial's SerialException when the adapter vanishes
            error = BackendIOError(
                f"the {self.spec.vendor} bus on {self.port} failed: {describe_io_error(exc)}"
            )
            raise self._fault(error) from exc

    def _release_on_fault(self) -> str:
        """Broadcast torque off, then read every servo's Torque Enable back."""
        port, ph = self._port, self._ph
        if port is None or ph is None:
            return "the bus port is closed, so the servos could not be released"
        with contextlib.suppress(Exception):  # a late reply must not pass for an answer below
            port.ser.reset_input_buffer()
        port.is_using = False
        address = self.spec.torque_address
        try:
            sent = ph.write1ByteTxOnly(port, self.sdk.BROADCAST_ID, address, 0)
        except IO_ERRORS as exc:
            sent = None
            why = str(exc)
        else:
            why = "" if sent == self.sdk.COMM_SUCCESS else ph.getTxRxResult(sent)
        if sent != self.sdk.COMM_SUCCESS:
            return (
                f"torque off could not be sent ({why}): the servos keep their last goal "
                "until their power is cut"
            )
        self.torque_on = False
        self._limp = True
        released, silent, holding = [], [], []
        for name, sid in self.ids.items():
            try:
                data, result, _ = ph.readTxRx(port, sid, address, 1)
            except IO_ERRORS:
                data, result = [], None
            if result != self.sdk.COMM_SUCCESS or not data:
                silent.append(name)
            elif data[0]:
                holding.append(name)
            else:
                released.append(name)
        if not released and not holding:
            return (
                "torque off was broadcast, but no servo answers (the bus looks dead: power, "
                "cable?), so it may not have arrived: a dead bus cannot release the servos; "
                "they keep their last goal until their power is cut"
            )
        if not silent and not holding:
            return 'torque off on every servo (on_stop = "torque_off"; each one read back)'
        parts = [f"torque off broadcast; released: {self._ids_of(released) or 'none'}"]
        if silent:
            parts.append(f"no answer from {self._ids_of(silent)}, which may still hold torque")
        if holding:
            parts.append(f"{self._ids_of(holding)} still report torque on")
        return "; ".join(parts)

    def _ids_of(self, names: Iterable[str]) -> str:
        return ", ".join(f"id {self.ids[n]} ({n})" for n in names)

    def _close_transport(self) -> None:
        port, self._port = self._port, None
        if port is not None and getattr(port, "ser", None) is not None:
            with contextlib.suppress(
                Exception
            ):  # a vanished adapter may fail to close; nothing left to do
                port.closePort()
