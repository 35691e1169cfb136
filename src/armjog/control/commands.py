"""Timed jog commands as JSON lines: ``{"t": 0.5, "vx": 0.05, "vy": 0.0}``.

Keys: ``t`` (s from the start; optional with the real clock, where a line without it
means now), ``vx`` and ``vy`` (m/s) and, for a cylindrical arm, ``vz`` (m/s) and
``pitch_dps`` (the tool's pitch rate, deg/s; both optional, default 0: a wrist arm
holds its pitch), or ``"stop": true``, or ``"joint"`` and ``"deg"``
to move a joint outside the planar pair (a gripper, a wrist) to an angle in degrees:
``{"t": 3.0, "joint": "gripper", "deg": 10}``; a joint line leaves the tip's command as
it was. Unknown keys are errors, so a typo never moves the arm.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from armjog.control.loop import check_velocity
from armjog.errors import CommandError

KEYS = {"t", "vx", "vy", "vz", "pitch_dps", "stop", "joint", "deg"}


@dataclass(frozen=True)
class TimedCommand:
    """One parsed line. ``t`` is None for "now"; ``stop`` means every velocity 0;
    ``vz`` m/s and ``pitch_dps`` deg/s as given (the loop checks the arm has them).

    A joint line has ``joint`` (its name) and ``angle_rad`` set, and no tip command.
    """

    t: float | None
    vx: float
    vy: float
    stop: bool
    line: int
    joint: str | None = None
    angle_rad: float = 0.0
    vz: float = 0.0
    pitch_dps: float = 0.0


def parse_command(text: str, line: int) -> TimedCommand:
    """Parse one JSON line; raise :class:`CommandError` naming the line and the problem."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CommandError(f"line {line}: not JSON ({exc.msg}): {text.strip()[:80]!r}") from None
    if not isinstance(data, dict):
        raise CommandError(
            f'line {line}: must be a JSON object like {{"t": 0.5, "vx": 0.05, "vy": 0}}'
        )
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise CommandError(
            f"line {line}: unknown key(s) {', '.join(unknown)}; known: t, vx, vy, vz, pitch_dps, "
            "stop, joint, deg"
        )
    t = data.get("t")
    if t is not None:
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
            raise CommandError(f"line {line}: t must be a time in s, >= 0, got {t!r}")
        t = float(t)
    if "joint" in data or "deg" in data:
        return _joint_command(data, t, line)
    if data.get("stop") is True:
        if {"vx", "vy", "vz", "pitch_dps"} & set(data):
            raise CommandError(f"line {line}: a stop line takes no vx/vy/vz/pitch_dps")
        return TimedCommand(t, 0.0, 0.0, True, line)
    if "stop" in data and data["stop"] is not False:
        raise CommandError(f"line {line}: stop must be true or false, got {data['stop']!r}")
    if "vx" not in data or "vy" not in data:
        raise CommandError(
            f"line {line}: needs both vx and vy (m/s; 0 for none), with vz (m/s) and "
            'pitch_dps (deg/s) where the arm has them, or "stop": true'
        )
    try:
        vx, vy = check_velocity(data["vx"], data["vy"])
        extra = [_number(name, data.get(name, 0.0), units) for name, units in _EXTRA]
    except CommandError as exc:
        raise CommandError(f"line {line}: {exc}") from None
    return TimedCommand(t, vx, vy, False, line, vz=extra[0], pitch_dps=extra[1])


_EXTRA = (("vz", "m/s"), ("pitch_dps", "deg/s"))


def _number(name: str, value: object, units: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CommandError(f"{name} must be a number in {units}, got {value!r}")
    if not math.isfinite(value):
        raise CommandError(f"{name} must be finite ({units}), got {value!r}")
    return float(value)


def _joint_command(data: dict[str, object], t: float | None, line: int) -> TimedCommand:
    """A line like ``{"joint": "gripper", "deg": 10}``."""
    name, deg = data.get("joint"), data.get("deg")
    if set(data) - {"t", "joint", "deg"}:
        raise CommandError(f"line {line}: a joint line takes only t, joint and deg")
    if not isinstance(name, str) or not name:
        raise CommandError(f'line {line}: joint must be a joint name like "gripper", got {name!r}')
    if isinstance(deg, bool) or not isinstance(deg, (int, float)) or not math.isfinite(deg):
        raise CommandError(
            f"line {line}: deg must be the joint's angle in degrees (a finite number), got {deg!r}"
        )
    return TimedCommand(t, 0.0, 0.0, False, line, name, math.radians(deg))
