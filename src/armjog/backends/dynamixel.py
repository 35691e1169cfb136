"""ROBOTIS Dynamixel servos (X series and others with the same table) via
``dynamixel-sdk``, protocol 2.0.

X-series control table: Operating Mode 11 (1 byte; 3 = position, 4 = extended
position, 5 = current-based position), Max/Min Position Limit 48/52 (4), Torque Enable
64 (1), Hardware Error Status 70 (1), Goal Position 116 (4), Present Position 132 (4;
both signed 32-bit, two's complement: extended position mode takes negative goals).
4096 ticks per turn. Goals go out in one ``GroupSyncWrite`` (instruction 0x83),
positions come back through ``GroupSyncRead`` (0x82, one status packet per servo). A
status packet's error byte with bit 7 set is a hardware alert: the servo has turned its
torque off; the Hardware Error Status says why (input voltage 1, overheating 4, motor
encoder 8, electrical shock 16, overload 32).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from armjog.backends._bus import (
    BUS_BACKEND_DEFAULTS,
    BUS_BACKEND_KEYS,
    BusServoBackend,
    BusSpec,
    check_bus_keys,
)
from armjog.backends._keys import KeyReader, joint_known_keys, read_addresses, unknown_joint_keys
from armjog.backends.calibration import BUS_KEYS, Calibration, pair_joints, read_calibration
from armjog.errors import BackendError, BackendIOError

X_SPEC = BusSpec(
    vendor="Dynamixel",
    torque_address=64,
    goal_address=116,
    goal_size=4,
    present_address=132,
    present_size=4,
    raw_bounds=(0, 4095),
)
ADDR_OPERATING_MODE = 11
ADDR_MAX_POSITION_LIMIT = 48
ADDR_MIN_POSITION_LIMIT = 52
ADDR_HARDWARE_ERROR = 70
POSITION_MODES = {3: "position", 4: "extended position", 5: "current-based position"}
HARDWARE_ERRORS = {
    1: "input voltage",
    4: "overheating",
    8: "motor encoder",
    16: "electrical shock",
    32: "overload",
}
ALERT_BIT = 0x80

BACKEND_KEYS = {
    **BUS_BACKEND_KEYS,
    "port": "the U2D2 (or other adapter) serial port, e.g. /dev/ttyUSB0",
    "baud_rate": "the servos' baud rate (57600 as shipped)",
}
#: What each key is when the table does not give it.
BACKEND_DEFAULTS = {**BUS_BACKEND_DEFAULTS, "baud_rate": 57600}
JOINT_ADDRESS = ("id", 0, 252, "the servo's id on the bus (1 as shipped; give each its own)")


class DynamixelBackend(BusServoBackend):
    """Dynamixel protocol 2.0 servos on one bus. Arguments as
    :class:`~armjog.backends._bus.BusServoBackend`."""

    kind = "dynamixel"
    spec = X_SPEC
    sdk_module = "dynamixel_sdk"

    def _packet_handler(self) -> Any:
        return self.sdk.PacketHandler(2.0)

    def _decode_present(self, data: list[int]) -> int:
        return int.from_bytes(bytes(data[:4]), "little", signed=True)

    def _encode_goal(self, ticks: int) -> list[int]:
        return list(int(ticks).to_bytes(4, "little", signed=True))  # two's complement

    def _check_status(self, name: str, error: int) -> None:
        if error & ALERT_BIT:
            detail = "unknown"
            try:
                data, result, _ = self._ph.readTxRx(
                    self._port, self.ids[name], ADDR_HARDWARE_ERROR, 1
                )
                if result == self.sdk.COMM_SUCCESS:
                    bits = data[0]
                    detail = ", ".join(t for b, t in HARDWARE_ERRORS.items() if bits & b) or "none"
            except OSError:
                pass
            raise BackendIOError(
                f"{self._where(name)} raised a hardware alert ({detail}) and turned its torque "
                "off; fix the cause, power-cycle or reboot the servo, then reconnect"
            )
        if error & 0x7F:
            raise BackendIOError(
                f"{self._where(name)} reports: {self._ph.getRxPacketError(error & 0x7F)}"
            )

    def _connect_checks(self) -> None:
        for name in self.ids:
            mode = self.read_register(name, ADDR_OPERATING_MODE, 1)
            if mode not in POSITION_MODES:
                raise BackendError(
                    f"{self._where(name)} is in operating mode {mode}, not a position mode "
                    "(3, 4 or 5); set Operating Mode to 3 with torque off (e.g. in "
                    "Dynamixel Wizard)"
                )
            hi = self.read_register(name, ADDR_MAX_POSITION_LIMIT, 4)
            lo = self.read_register(name, ADDR_MIN_POSITION_LIMIT, 4)
            if mode == 3:  # modes 4 and 5 do not apply the limits
                self._check_position_limits(name, lo, hi, "Min/Max Position Limit")


def problems(config: Any) -> list[tuple[str, str]]:
    """Problems of the ``[backend]`` table and the joints' keys for Dynamixel."""
    r = KeyReader(config.backend, "backend", BACKEND_KEYS)
    r.unknown()
    check_bus_keys(r, baud_range=(9600, 4_500_000))
    out = r.problems
    out += unknown_joint_keys(config.joints, joint_known_keys("id", BUS_KEYS), "dynamixel")
    out += read_addresses(config.joints, *JOINT_ADDRESS)[1]
    out += read_calibration(
        config.joints, "ticks", config.elbow, bounds=X_SPEC.raw_bounds, pair=pair_joints(config)
    )[1]
    return out


def from_config(
    config: Any, clock: Callable[[], float], calibration: Calibration
) -> DynamixelBackend:
    """Build from a config already checked with :func:`problems`."""
    b = config.backend
    ids, _ = read_addresses(config.joints, *JOINT_ADDRESS)
    return DynamixelBackend(
        str(b.get("port", "")),
        int(b.get("baud_rate", BACKEND_DEFAULTS["baud_rate"])),
        ids,
        calibration,
        clock,
        on_stop=str(b.get("on_stop", BACKEND_DEFAULTS["on_stop"])),
        check_interval_s=float(b.get("check_interval_s", BACKEND_DEFAULTS["check_interval_s"])),
        serial_number=b.get("serial_number"),
    )
