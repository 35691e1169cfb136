"""Reading typed keys out of the ``[backend]`` table and the joints' hardware keys,
collecting every problem as a ``(dotted key, message)`` pair."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

#: Keys every backend's ``[backend]`` table may hold.
COMMON_BACKEND_KEYS = {
    "kind": '"sim", "firmata", "pca9685", "feetech" or "dynamixel"',
    "on_stop": '"hold" (keep the position) or "torque_off" (let the joints go limp)',
}
ON_STOP = ("hold", "torque_off")
#: What each common key is when the table does not give it (the arm-file reference shows
#: every backend's ``BACKEND_DEFAULTS``; a key in neither is required or off, as its
#: meaning says).
COMMON_BACKEND_DEFAULTS: dict[str, Any] = {"kind": "sim", "on_stop": "hold"}
#: What a key with no value of its own means when it is not given.
NOT_GIVEN = {
    "port": "required, unless serial_number is given",
    "serial_number": "none (the port is used as it is)",
    "state_file": "none (no pulses are remembered)",
}


class KeyReader:
    """Typed reads from one table; problems accumulate in :attr:`problems`."""

    def __init__(self, table: Mapping[str, Any], prefix: str, known: Mapping[str, str]) -> None:
        self.table = table
        self.prefix = prefix
        self.known = known
        self.problems: list[tuple[str, str]] = []

    def _key(self, key: str) -> str:
        return f"{self.prefix}.{key}"

    def unknown(self, extra_known: Mapping[str, str] | None = None) -> None:
        known = {**self.known, **(extra_known or {})}
        for key in self.table:
            if key not in known:
                self.problems.append(
                    (self._key(key), f"unknown key; known keys here: {', '.join(sorted(known))}")
                )

    def string(self, key: str, default: str | None = None, *, required: bool = False) -> str | None:
        if key not in self.table:
            if required:
                self.problems.append((self._key(key), f"missing; give {self.known.get(key, key)}"))
            return default
        value = self.table[key]
        if not isinstance(value, str) or not value:
            self.problems.append((self._key(key), f"must be a non-empty string, got {value!r}"))
            return default
        return value

    def number(
        self,
        key: str,
        default: float,
        *,
        positive: bool = True,
        lo: float = -math.inf,
        hi: float = math.inf,
    ) -> float:
        if key not in self.table:
            return default
        value = self.table[key]
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            self.problems.append(
                (self._key(key), f"must be a number ({self.known.get(key, '')}), got {value!r}")
            )
            return default
        if (positive and value <= 0) or not lo <= value <= hi:
            where = "positive" if positive and value <= 0 else f"within [{lo:g}, {hi:g}]"
            self.problems.append(
                (self._key(key), f"must be {where} ({self.known.get(key, '')}), got {value!r}")
            )
            return default
        return float(value)

    def integer(
        self, key: str, default: int | None, *, lo: int, hi: int, required: bool = False
    ) -> int | None:
        if key not in self.table:
            if required:
                self.problems.append((self._key(key), f"missing; give {self.known.get(key, key)}"))
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            self.problems.append(
                (
                    self._key(key),
                    f"must be a whole number in {lo}..{hi} ({self.known.get(key, '')}), "
                    f"got {value!r}",
                )
            )
            return default
        return int(value)

    def choice(self, key: str, options: tuple[str, ...], default: str) -> str:
        value = self.table.get(key, default)
        if value not in options:
            allowed = " or ".join(repr(o) for o in options)
            self.problems.append((self._key(key), f"must be {allowed}, got {value!r}"))
            return default
        return str(value)


def read_addresses(
    joints: Mapping[str, Any], key: str, lo: int, hi: int, what: str
) -> tuple[dict[str, int], list[tuple[str, str]]]:
    """Each joint's ``pin``/``channel``/``id``: required, in range, and all different."""
    problems: list[tuple[str, str]] = []
    out: dict[str, int] = {}
    seen: dict[int, str] = {}
    for name, jc in joints.items():
        r = KeyReader(jc.hardware, f"joints.{name}", {key: what})
        value = r.integer(key, None, lo=lo, hi=hi, required=True)
        problems += r.problems
        if value is None:
            continue
        if value in seen:
            problems.append(
                (f"joints.{name}.{key}", f"{key} {value} is already used by joint {seen[value]}")
            )
        seen[value] = name
        out[name] = value
    return out, problems


def joint_known_keys(address_key: str, calibration_keys: Mapping[str, str]) -> dict[str, str]:
    """Hardware keys a joint may hold for one kind of backend."""
    from armjog.backends.calibration import COMMON_KEYS

    return {address_key: "motor address", **calibration_keys, **COMMON_KEYS}


def unknown_joint_keys(
    joints: Mapping[str, Any], known: Mapping[str, str], kind: str
) -> list[tuple[str, str]]:
    problems = []
    for name, jc in joints.items():
        for key in jc.hardware:
            if key not in known:
                problems.append(
                    (
                        f"joints.{name}.{key}",
                        f"unknown key for the {kind} backend; known: {', '.join(sorted(known))} "
                        "(and min_deg, max_deg, max_rate_dps, max_accel_dps2)",
                    )
                )
    return problems
