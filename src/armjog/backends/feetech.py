"""Feetech STS serial bus servos (STS3215 as in the LeRobot SO-100/SO-101) via
``feetech-servo-sdk`` (``scservo_sdk``).

STS control table (little-endian, "protocol end" 0): Torque_Enable 40 (1 byte),
Goal_Position 42 (2), Present_Position 56 (2), Operating_Mode 33 (1; 0 = position),
Min/Max_Position_Limit 9/11 (2), Homing_Offset 31 (2, sign-magnitude, sign bit 11).
Positions are 0..4095 ticks per turn; Goal_Position and Present_Position are
sign-magnitude too (sign bit 15: −20 is 0x8014), since a homing offset can put the
present position below 0, and connect writes it back as the goal. Goals go out in one
``GroupSyncWrite``, positions come back through ``GroupSyncRead`` (one status packet
per servo; the error byte flags voltage 1, angle 2, overheat 4, overcurrent 8,
overload 32).

A joint may give ``homing_offset_raw`` (written by ``armjog calibrate --import-lerobot``):
connect then checks the servo still holds that offset, since ticks mean nothing
otherwise.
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

STS_SPEC = BusSpec(
    vendor="Feetech",
    torque_address=40,
    goal_address=42,
    goal_size=2,
    present_address=56,
    present_size=2,
    raw_bounds=(0, 4095),
)
ADDR_MIN_POSITION_LIMIT = 9
ADDR_MAX_POSITION_LIMIT = 11
ADDR_HOMING_OFFSET = 31
ADDR_OPERATING_MODE = 33
#: STS3215's model number (address 3).
STS3215_MODEL = 777

ERROR_FAULTS = {4: "overheating", 8: "overcurrent", 32: "overload"}
ERROR_WARNINGS = {1: "input voltage out of range", 2: "angle sensor error"}

BACKEND_KEYS = {
    **BUS_BACKEND_KEYS,
    "port": "the bus adapter's serial port, e.g. /dev/ttyACM0",
    "baud_rate": "the servos' baud rate (1000000 as shipped)",
}
#: What each key is when the table does not give it.
BACKEND_DEFAULTS = {**BUS_BACKEND_DEFAULTS, "baud_rate": 1_000_000}
JOINT_ADDRESS = ("id", 0, 252, "the servo's id on the bus (1..6 on an SO-101)")
EXTRA_JOINT_KEYS = {"homing_offset_raw": "Homing_Offset the servo must hold, ticks"}


def decode_sign_magnitude(value: int, sign_bit: int) -> int:
    """Feetech's signed registers: bit ``sign_bit`` is the sign, the bits below the size."""
    magnitude = value & ((1 << sign_bit) - 1)
    return -magnitude if value & (1 << sign_bit) else magnitude


def encode_sign_magnitude(value: int, sign_bit: int) -> int:
    """The inverse of :func:`decode_sign_magnitude`: |value|, with bit ``sign_bit`` set if
    negative (as Feetech's ``WritePosEx``; not two's complement)."""
    magnitude = abs(int(value))
    if magnitude >= 1 << sign_bit:
        raise BackendError(
            f"{value} does not fit a sign-magnitude register with sign bit {sign_bit}"
        )
    return magnitude | (1 << sign_bit) if value < 0 else magnitude


class FeetechBackend(BusServoBackend):
    """STS-series servos on one bus. Arguments as :class:`~armjog.backends._bus.BusServoBackend`,
    plus ``homing_offsets`` (``{joint: ticks}``) to verify on connect."""

    kind = "feetech"
    spec = STS_SPEC
    sdk_module = "scservo_sdk"

    def __init__(
        self,
        port: str,
        baud_rate: int,
        ids: dict[str, int],
        calibration: Calibration,
        clock: Callable[[], float],
        *,
        on_stop: str = "hold",
        check_interval_s: float = 0.1,
        homing_offsets: dict[str, int] | None = None,
        serial_number: str | None = None,
    ) -> None:
        super().__init__(
            port,
            baud_rate,
            ids,
            calibration,
            clock,
            on_stop=on_stop,
            check_interval_s=check_interval_s,
            serial_number=serial_number,
        )
        self.homing_offsets = dict(homing_offsets or {})

    def _packet_handler(self) -> Any:
        return self.sdk.PacketHandler(0)  # STS: little-endian words

    def _decode_present(self, data: list[int]) -> int:
        return decode_sign_magnitude(data[0] | (data[1] << 8), 15)

    def _encode_goal(self, ticks: int) -> list[int]:
        return list(encode_sign_magnitude(ticks, 15).to_bytes(2, "little"))

    def _check_status(self, name: str, error: int) -> None:
        faults = [text for bit, text in ERROR_FAULTS.items() if error & bit]
        if faults:
            raise BackendIOError(
                f"{self._where(name)} reports {', '.join(faults)} and protects itself; "
                "let it cool down or lighten the load, then reconnect"
            )
        warnings = [text for bit, text in ERROR_WARNINGS.items() if error & bit]
        if warnings:
            self.servo_warnings[name] = ", ".join(warnings)
        else:
            self.servo_warnings.pop(name, None)

    def _connect_checks(self) -> None:
        for name in self.ids:
            mode = self.read_register(name, ADDR_OPERATING_MODE, 1)
            if mode != 0:
                raise BackendError(
                    f"{self._where(name)} is in operating mode {mode}, not 0 (position); "
                    "set Operating_Mode to 0 (e.g. with lerobot-setup-motors or FD.exe)"
                )
            lo = self.read_register(name, ADDR_MIN_POSITION_LIMIT, 2)
            hi = self.read_register(name, ADDR_MAX_POSITION_LIMIT, 2)
            if lo or hi:  # both 0: the servo applies no limits
                self._check_position_limits(name, lo, hi, "Min/Max_Position_Limit")
            if name in self.homing_offsets:
                raw = self.read_register(name, ADDR_HOMING_OFFSET, 2)
                offset = decode_sign_magnitude(raw, 11)
                if offset != self.homing_offsets[name]:
                    raise BackendError(
                        f"{self._where(name)} holds Homing_Offset {offset}, but the calibration "
                        f"was made with {self.homing_offsets[name]}; its ticks no longer mean the "
                        "same angles. Recalibrate (armjog calibrate, or lerobot-calibrate and "
                        "--import-lerobot)"
                    )


def problems(config: Any) -> list[tuple[str, str]]:
    """Problems of the ``[backend]`` table and the joints' keys for Feetech."""
    r = KeyReader(config.backend, "backend", BACKEND_KEYS)
    r.unknown()
    check_bus_keys(r, baud_range=(4800, 1_000_000))
    out = r.problems
    known = {**joint_known_keys("id", BUS_KEYS), **EXTRA_JOINT_KEYS}
    out += unknown_joint_keys(config.joints, known, "feetech")
    out += read_addresses(config.joints, *JOINT_ADDRESS)[1]
    for name, jc in config.joints.items():
        jr = KeyReader(jc.hardware, f"joints.{name}", EXTRA_JOINT_KEYS)
        jr.integer("homing_offset_raw", None, lo=-2047, hi=2047)
        out += jr.problems
    out += read_calibration(
        config.joints, "ticks", config.elbow, bounds=STS_SPEC.raw_bounds, pair=pair_joints(config)
    )[1]
    return out


def from_config(
    config: Any, clock: Callable[[], float], calibration: Calibration
) -> FeetechBackend:
    """Build from a config already checked with :func:`problems`."""
    b = config.backend
    ids, _ = read_addresses(config.joints, *JOINT_ADDRESS)
    offsets = {
        name: int(jc.hardware["homing_offset_raw"])
        for name, jc in config.joints.items()
        if "homing_offset_raw" in jc.hardware
    }
    return FeetechBackend(
        str(b.get("port", "")),
        int(b.get("baud_rate", BACKEND_DEFAULTS["baud_rate"])),
        ids,
        calibration,
        clock,
        on_stop=str(b.get("on_stop", BACKEND_DEFAULTS["on_stop"])),
        check_interval_s=float(b.get("check_interval_s", BACKEND_DEFAULTS["check_interval_s"])),
        serial_number=b.get("serial_number"),
        homing_offsets=offsets,
    )
