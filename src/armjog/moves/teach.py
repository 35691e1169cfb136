r"""Teach and replay: a recorded telemetry log, or keyframes marked while jogging, become a
program.

:func:`program_from_log` splits the recorded tip path at rests (the tip slower than
``rest_speed_mps`` for at least ``min_wait_s``; these become ``wait_s`` steps) and
simplifies each motion between rests with the Ramer–Douglas–Peucker algorithm: the
polyline keeps a recorded point wherever the chord would pass farther than
``tolerance_m`` from the recording. Each motion becomes a ``waypoints`` step with
corners rounded by ``corner_m = tolerance_m``, at the motion's recorded speed (its 95th
percentile), so the replayed path stays within about 2·tolerance_m of the recorded one.
The program is then planned like any other: where the recording slid along a joint limit
a chord of the simplified path may cut across it, and ``armjog run --check`` says where;
a smaller tolerance follows the recording more closely.

:func:`program_from_keyframes` writes one ``move_to`` per keyframe, with the gripper
actions and waits marked on it. Both return TOML text that :func:`parse_program` reads.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig
from armjog.errors import InputError
from armjog.moves.telemetry import Telemetry

Array = NDArray[np.float64]

#: Default largest distance of the program's path from the recorded one, m.
TOLERANCE_M = 0.0005

#: Slowest and fastest taught speeds, m/s.
MIN_SPEED_MPS = 0.005


# ---------------------------------------------------------------------- TOML writing
def _value(v: Any) -> str:
    """A TOML value: numbers to 10 µm (or 1 µs), strings, arrays, inline tables."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise InputError(f"cannot write a non-finite number {v!r}", "value")
        text = f"{v:.6f}".rstrip("0")
        text = text + "0" if text.endswith(".") else text
        return "0.0" if text in ("-0.0", "-0") else text
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise InputError(f"cannot write {v!r} as TOML", "value")


def format_program(
    steps: Sequence[Mapping[str, Any]],
    settings: Mapping[str, Any] | None = None,
    comments: Sequence[str] = (),
    gripper: Mapping[str, Any] | None = None,
) -> str:
    """TOML text of a program: ``[program]`` settings, ``[gripper]``, ``[[step]]`` tables.

    Long waypoint lists are written one point per line.
    """
    out = [f"# {c}" for c in comments]
    if settings:
        out += ["", "[program]"] + [f"{k} = {_value(v)}" for k, v in settings.items()]
    if gripper:
        out += ["", "[gripper]"] + [f"{k} = {_value(v)}" for k, v in gripper.items()]
    for step in steps:
        out += ["", "[[step]]"]
        for k, v in step.items():
            if k == "waypoints" and len(v) > 3:
                out.append("waypoints = [")
                out += [f"  {_value(p)}," for p in v]
                out.append("]")
            else:
                out.append(f"{k} = {_value(v)}")
    return "\n".join(out).lstrip("\n") + "\n"


# ---------------------------------------------------------------------- simplification
def simplify(points: Array, tolerance_m: float) -> NDArray[np.int_]:
    """Indices of the points Ramer–Douglas–Peucker keeps for ``tolerance_m`` (m).

    The first and last points are kept; a stretch between two kept points is kept
    whole if every point in it lies within tolerance of their chord, else it is split
    at the farthest point.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = p[i], p[j]
        seg = p[i + 1 : j]
        ab = b - a
        length = math.hypot(ab[0], ab[1])
        if length == 0.0:
            d = np.hypot(seg[:, 0] - a[0], seg[:, 1] - a[1])
        else:
            t = np.clip(((seg - a) @ ab) / (length * length), 0.0, 1.0)
            foot = a + t[:, None] * ab
            d = np.hypot(seg[:, 0] - foot[:, 0], seg[:, 1] - foot[:, 1])
        k = int(np.argmax(d))
        if d[k] > tolerance_m:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    return np.flatnonzero(keep)


def _rests(t: Array, xy: Array, rest_speed: float, min_wait: float) -> list[tuple[int, int]]:
    """Index ranges [i, j] where the tip stays within ``rest_speed·Δt`` per tick for at
    least ``min_wait`` s."""
    step = np.hypot(np.diff(xy[:, 0]), np.diff(xy[:, 1]))
    dt = np.maximum(np.diff(t), 1e-9)
    still = step / dt < rest_speed
    rests = []
    i = 0
    n = len(still)
    while i < n:
        if not still[i]:
            i += 1
            continue
        j = i
        while j < n and still[j]:
            j += 1
        if t[j] - t[i] >= min_wait:
            rests.append((i, j))
        i = j
    return rests


def program_from_log(
    log: Telemetry,
    *,
    config: ArmConfig | None = None,
    tolerance_m: float = TOLERANCE_M,
    rest_speed_mps: float = 0.002,
    min_wait_s: float = 0.3,
    name: str = "",
) -> str:
    """A program that replays the tip path of a recorded log (see the module docstring).

    Args:
        log: The recording.
        config: The arm (its max_tip_speed caps the taught speeds), or None.
        tolerance_m: Largest distance of the simplified path from the recording, m.
        rest_speed_mps: Slower than this, the tip is at rest, m/s.
        min_wait_s: Rests at least this long become ``wait_s`` steps, s.
        name: The program's name.

    Returns:
        TOML text of the program.
    """
    if not (math.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError(
            f"tolerance_m must be a positive length in m, got {tolerance_m!r}", "tolerance_m"
        )
    ok = np.array([s != "fault" for s in log.status]) if log.status else np.ones(len(log), bool)
    t = log["t"][ok]
    xy = log.xy[ok]
    if len(t) == 0:
        raise InputError(f"{log.source}: no usable records (all faulted)", "log")
    max_speed = config.max_tip_speed if config is not None else math.inf
    rests = _rests(t, xy, rest_speed_mps, min_wait_s)
    # Motions run between rests: from the end of one rest to the start of the next.
    bounds = [0]
    waits: list[float] = []
    for i, j in rests:
        bounds += [i, j]
        waits.append(float(t[j] - t[i]))
    bounds.append(len(t) - 1)
    steps: list[dict[str, Any]] = [{"move_to": _pt(xy[0])}]
    for m in range(len(bounds) // 2):
        a, b = bounds[2 * m], bounds[2 * m + 1]
        if b > a:
            seg = xy[a : b + 1]
            kept = simplify(seg, tolerance_m)
            pts = seg[kept]
            length = float(np.sum(np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))))
            if length > tolerance_m:
                speeds = np.hypot(np.diff(seg[:, 0]), np.diff(seg[:, 1])) / np.maximum(
                    np.diff(t[a : b + 1]), 1e-9
                )
                v = float(np.percentile(speeds, 95))
                v = min(max(round(v, 3), MIN_SPEED_MPS), max_speed)
                step: dict[str, Any]
                if len(pts) == 2:
                    step = {"line_to": _pt(pts[1])}
                else:
                    step = {"waypoints": [_pt(p) for p in pts[1:]], "corner_m": tolerance_m}
                step["speed_mps"] = v
                steps.append(step)
        if m < len(waits) and m < len(bounds) // 2 - 1:
            steps.append({"wait_s": round(waits[m], 2)})
    # A rest at the very end is no step.
    while steps and "wait_s" in steps[-1]:
        steps.pop()
    comments = [
        f"Taught from {log.source}: {len(log)} records over {float(t[-1] - t[0]):.2f} s,",
        f"simplified to within {tolerance_m * 1000:g} mm of the recorded tip path.",
    ]
    settings: dict[str, Any] = {"name": name or f"taught from {log.source}"}
    return format_program(steps, settings, comments)


def _pt(p: Array | Sequence[float]) -> list[float]:
    return [round(float(p[0]), 6), round(float(p[1]), 6)]


def program_from_keyframes(
    keyframes: Sequence[Mapping[str, Any]],
    *,
    name: str = "keyframes",
    speed_mps: float | None = None,
    gripper: Mapping[str, Any] | None = None,
) -> str:
    """A program through keyframes marked while jogging (for the web page).

    Each keyframe is a mapping with ``x``, ``y`` (m), and optionally ``gripper``
    ("open"/"close", done on arrival), ``wait_s`` (s, waited on arrival), ``route``
    ("joint" to allow going round, the default for move_to; "cartesian" with
    ``"line": true`` for a straight line that must be followed) and ``line`` (bool:
    write ``line_to`` instead of ``move_to``).

    Raises:
        InputError: a keyframe that is not such a mapping, naming its index and key.
    """
    steps: list[dict[str, Any]] = []
    if not keyframes:
        raise InputError("no keyframes to write; mark at least one", "keyframes")
    for i, kf in enumerate(keyframes):
        if not isinstance(kf, Mapping):
            raise InputError(
                f"keyframe {i} must be an object with x and y (m), got {kf!r}", "keyframes", (i,)
            )
        unknown = set(kf) - {"x", "y", "gripper", "wait_s", "line", "label", "route"}
        if unknown:
            raise InputError(
                f"keyframe {i}: unknown key(s) {', '.join(sorted(unknown))}; "
                "known: x, y, gripper, wait_s, line, route, label",
                "keyframes",
                (i,),
            )
        xy = []
        for key in ("x", "y"):
            v = kf.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(
                    f"keyframe {i}: {key} must be a finite number in m, got {v!r}",
                    "keyframes",
                    (i,),
                )
            xy.append(round(float(v), 6))
        step: dict[str, Any] = {"line_to" if kf.get("line") else "move_to": xy}
        if kf.get("route") is not None:
            if kf["route"] not in ("cartesian", "joint"):
                raise InputError(
                    f'keyframe {i}: route must be "cartesian" or "joint", got {kf["route"]!r}',
                    "keyframes",
                    (i,),
                )
            step["route"] = kf["route"]
        if kf.get("label"):
            step["label"] = str(kf["label"])
        steps.append(step)
        if kf.get("gripper") is not None:
            if kf["gripper"] not in ("open", "close"):
                raise InputError(
                    f'keyframe {i}: gripper must be "open" or "close", got {kf["gripper"]!r}',
                    "keyframes",
                    (i,),
                )
            steps.append({"gripper": kf["gripper"]})
        if kf.get("wait_s") is not None:
            w = kf["wait_s"]
            if (
                isinstance(w, bool)
                or not isinstance(w, (int, float))
                or not math.isfinite(w)
                or w < 0
            ):
                raise InputError(
                    f"keyframe {i}: wait_s must be seconds >= 0, got {w!r}", "keyframes", (i,)
                )
            steps.append({"wait_s": float(w)})
    settings: dict[str, Any] = {"name": name}
    if speed_mps is not None:
        settings["speed_mps"] = float(speed_mps)
    return format_program(
        steps, settings, [f"{len(keyframes)} keyframes marked while jogging."], gripper
    )
