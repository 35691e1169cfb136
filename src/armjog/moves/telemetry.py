"""Reading telemetry logs: the JSON lines ``armjog drive --log`` and ``armjog run --log``
write, one object per control tick (``t`` s, ``alpha``/``beta`` rad, ``alpha_rate``/
``beta_rate`` rad/s, ``x``/``y`` m, ``cmd_vx``/``cmd_vy`` m/s, ``status``, ..., and for
arms with more joints ``joints``: every joint's target, {name: rad}). A cylindrical arm's
lines also have ``z``, ``ref_z`` m, ``cmd_vz`` m/s and ``yaw`` rad, and with a wrist
pitch joint ``pitch`` rad (the tool's) and ``cmd_pitch_dps`` deg/s; ``alpha``/``beta``
are its pair's joints."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.config import ARM_JOINTS, ArmConfig
from armjog.errors import ArmjogError

#: Keys every record must have, as finite numbers.
REQUIRED = ("t", "alpha", "beta", "x", "y")
#: Numeric keys read when present (NaN where a record lacks one); the second line is a
#: cylindrical arm's (z, ref_z m, cmd_vz m/s, yaw and pitch rad, cmd_pitch_dps deg/s).
OPTIONAL = (
    *("alpha_rate", "beta_rate", "cmd_vx", "cmd_vy", "scale"),
    *("z", "ref_z", "cmd_vz", "yaw", "pitch", "cmd_pitch_dps"),
)


#: Keys written per tick (the loop's telemetry has a few more).
LOG_KEYS = (
    "t",
    "alpha",
    "beta",
    "alpha_rate",
    "beta_rate",
    "x",
    "y",
    "cmd_vx",
    "cmd_vy",
    "status",
    "limit",
    "limits",
    "scale",
    "fault",
)


#: A cylindrical arm's keys besides :data:`LOG_KEYS`, and its wrist's.
SPATIAL_LOG_KEYS = ("z", "yaw", "ref_z", "cmd_vz")
WRIST_LOG_KEYS = ("pitch", "cmd_pitch_dps")


def log_keys(config: ArmConfig) -> tuple[str, ...]:
    """The keys a log line has: :data:`LOG_KEYS`, a cylindrical arm's
    :data:`SPATIAL_LOG_KEYS` (and :data:`WRIST_LOG_KEYS` with a wrist pitch joint), and
    ``joints`` ({name: rad}, every joint's target) when the arm has joints beyond the
    planar pair."""
    keys: tuple[str, ...] = LOG_KEYS
    if config.spatial is not None:
        keys += SPATIAL_LOG_KEYS + (WRIST_LOG_KEYS if config.spatial.tool == "wrist" else ())
    return keys + (("joints",) if set(config.joints) - set(ARM_JOINTS) else ())


def log_line(telemetry: dict[str, Any], keys: tuple[str, ...]) -> str:
    """One log line: the ``keys`` of a tick's telemetry as a JSON object, and a newline."""
    return json.dumps({k: telemetry[k] for k in keys}) + "\n"


class TelemetryError(ArmjogError, ValueError):
    """A telemetry log cannot be read; the message names the line and the key."""


@dataclass(frozen=True)
class Telemetry:
    """A log as arrays, one entry per tick.

    Attributes:
        columns: ``t``, ``alpha``, ``beta``, ``x``, ``y`` and the :data:`OPTIONAL` keys,
            as float arrays (units as in the log).
        status: The ``status`` of each tick ("" where absent).
        limit: The ``limit`` of each tick ("" where absent).
        source: The file's name.
        joints: Each joint named in the records' ``joints``, its targets in rad (NaN
            where a record lacks it); empty for logs of the planar pair alone.
    """

    columns: dict[str, NDArray[np.float64]]
    status: list[str]
    limit: list[str]
    source: str = "telemetry"
    joints: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    def __getitem__(self, key: str) -> NDArray[np.float64]:
        return self.columns[key]

    def __len__(self) -> int:
        return len(self.columns["t"])

    @property
    def xy(self) -> NDArray[np.float64]:
        """Tip positions, shape (n, 2), m."""
        return np.stack([self.columns["x"], self.columns["y"]], axis=-1)

    @property
    def spatial(self) -> bool:
        """True for a cylindrical arm's log (its records have ``z``)."""
        return bool(np.isfinite(self.columns["z"]).any())

    @property
    def xyz(self) -> NDArray[np.float64]:
        """A cylindrical arm's tool point positions, shape (n, 3), m (z NaN in a planar
        arm's log)."""
        return np.stack([self.columns["x"], self.columns["y"], self.columns["z"]], axis=-1)


def parse_telemetry(lines: list[str], source: str = "telemetry") -> Telemetry:
    """Parse JSON lines (blank lines are skipped).

    Raises:
        TelemetryError: a line that is not a JSON object, lacks a required key or has a
            non-finite number, naming the line; or no records at all.
    """
    records: list[dict[str, Any]] = []
    for number, text in enumerate(lines, start=1):
        if not text.strip():
            continue
        try:
            rec = json.loads(text)
        except json.JSONDecodeError as exc:
            raise TelemetryError(f"{source}:{number}: not JSON ({exc.msg})") from None
        if not isinstance(rec, dict):
            raise TelemetryError(f"{source}:{number}: must be a JSON object per line")
        for key in REQUIRED:
            value = rec.get(key)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise TelemetryError(
                    f"{source}:{number}: key {key!r} must be a finite number, got {value!r} "
                    f"(a telemetry line has {', '.join(REQUIRED)}; write one with "
                    "`armjog drive --log FILE`)"
                )
        joints = rec.get("joints", {})
        if not isinstance(joints, dict) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in joints.values()
        ):
            raise TelemetryError(
                f"{source}:{number}: key 'joints' must be an object of joint angles in rad, "
                f'like {{"gripper": 0.5}}, got {joints!r}'
            )
        records.append(rec)
    if not records:
        raise TelemetryError(f"{source}: no telemetry records (JSON lines) in it")
    columns = {k: np.array([float(r[k]) for r in records]) for k in REQUIRED}
    for key in OPTIONAL:
        columns[key] = np.array(
            [float(r[key]) if isinstance(r.get(key), (int, float)) else math.nan for r in records]
        )
    status = [str(r.get("status") or "") for r in records]
    limit = [str(r.get("limit") or "") for r in records]
    names = dict.fromkeys(name for r in records for name in r.get("joints", {}))
    joints = {
        name: np.array([float(r.get("joints", {}).get(name, math.nan)) for r in records])
        for name in names
    }
    return Telemetry(columns, status, limit, source, joints)


def load_telemetry(path: str | Path) -> Telemetry:
    """Read a telemetry file (see :func:`parse_telemetry`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise TelemetryError(f"{p}: cannot read it: {exc.strerror or exc}") from None
    return parse_telemetry(text.splitlines(), str(p))
