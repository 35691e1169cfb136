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

A spatial arm's log (``z`` beside ``x`` and ``y``, every joint in ``joints``) becomes a
program of [x, y, z] points; on an arm with a wrist pitch joint each motion ends at the
tool pitch it was recorded with (``pitch_deg``), the pitch turning in proportion to the
distance along it.

Where the log has a gripper joint (``armjog drive`` logs every joint's target for arms
with more joints than the model's), each time the gripper moved becomes a gripper step
at that point of the program, so a recorded pick and place replays whole.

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

from armjog.config import ArmConfig, default_config
from armjog.control.settings import jog_settings
from armjog.core.model import BRANCH_EPS, ArmModel
from armjog.errors import InputError
from armjog.moves.planner import elbow_side
from armjog.moves.telemetry import Telemetry

Array = NDArray[np.float64]

#: Default largest distance of the program's path from the recorded one, m.
TOLERANCE_M = 0.0005

#: Slowest and fastest taught speeds, m/s.
MIN_SPEED_MPS = 0.005

#: A motion's end pitch is written when it differs from the pitch before by more, deg
#: (where a wrist stop gave the pitch up, the replay must come to the same pose).
PITCH_STEP_DEG = 1e-6


# ---------------------------------------------------------------------- TOML writing
def _value(v: Any) -> str:
    """A TOML value: numbers to 9 decimals (1 nm, 1 ns), strings, arrays, inline tables."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise InputError(f"cannot write a non-finite number {v!r}", "value")
        text = f"{v:.9f}".rstrip("0")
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
        length = float(np.linalg.norm(ab))
        if length == 0.0:
            d = np.linalg.norm(seg - a, axis=1)
        else:
            t = np.clip(((seg - a) @ ab) / (length * length), 0.0, 1.0)
            d = np.linalg.norm(seg - (a + t[:, None] * ab), axis=1)
        k = int(np.argmax(d))
        if d[k] > tolerance_m:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    return np.flatnonzero(keep)


def _rests(t: Array, xy: Array, rest_speed: float, min_wait: float) -> list[tuple[int, int]]:
    """Index ranges [i, j] where the tip stays within ``rest_speed·Δt`` per tick for at
    least ``min_wait`` s."""
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    dt = np.maximum(np.diff(t), 1e-9)
    still = step / dt < rest_speed
    return [(i, j) for i, j in _runs(still) if t[j] - t[i] >= min_wait]


def _runs(flags: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Each run of True in ``flags`` (one flag per step between records) as the record
    indices (i, j) it spans: flags[i:j] are all True."""
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _gripper_events(angle: Array) -> list[tuple[int, int]]:
    """Index ranges [s, e] over which a joint's target moved: it changed from record s
    to record s + 1, …, to record e, and not from e to e + 1."""
    known = np.isfinite(angle)
    moved = known[1:] & known[:-1] & (np.abs(np.diff(np.where(known, angle, 0.0))) > 1e-9)
    return _runs(moved)


def _gripper_table(
    name: str, angle: Array, events: list[tuple[int, int]], comments: list[str]
) -> tuple[dict[str, Any], list[str]]:
    """The program's ``[gripper]`` table and each event's action ("open" when the angle
    grew, "close" when it shrank: the program's own defaults open at the joint's
    max_deg). Each angle is the median of where those events ended; a spread of more
    than a degree is noted in the comments."""
    actions = ["open" if angle[e] > angle[s] else "close" for s, e in events]
    table: dict[str, Any] = {"joint": name}
    for action, key in (("open", "open_deg"), ("close", "closed_deg")):
        ends = [
            math.degrees(angle[e]) for (_, e), a in zip(events, actions, strict=True) if a == action
        ]
        if ends:
            table[key] = round(float(np.median(ends)), 2)
            if max(ends) - min(ends) > 1.0:
                comments.append(
                    f"The gripper was {'opened' if action == 'open' else 'closed'} to "
                    f"{min(ends):.1f}–{max(ends):.1f} deg; the program uses {table[key]:g}."
                )
    return table, actions


def program_from_log(
    log: Telemetry,
    *,
    config: ArmConfig | None = None,
    tolerance_m: float = TOLERANCE_M,
    rest_speed_mps: float = 0.002,
    min_wait_s: float = 0.3,
    gripper_joint: str = "gripper",
    name: str = "",
) -> str:
    """A program that replays the tip path of a recorded log (see the module docstring).

    Where the log has the ``gripper_joint`` (an arm with a gripper records every joint's
    target), each time it moved becomes a ``gripper = "open"`` or ``"close"`` step at
    that point of the program, with a ``[gripper]`` table of the angles it moved to; a
    rest around it is split into the waits before and after. Other joints beyond the
    model's cannot be set by a program: if they moved, a comment says so.

    Args:
        log: The recording.
        config: The arm (its max_tip_speed caps the taught speeds), or None.
        tolerance_m: Largest distance of the simplified path from the recording, m.
        rest_speed_mps: Slower than this, the tip is at rest, m/s.
        min_wait_s: Rests at least this long become ``wait_s`` steps, s.
        gripper_joint: The name of the gripper joint in the log.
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
    if len(t) == 0:
        raise InputError(f"{log.source}: no usable records (all faulted)", "log")
    arm_name = config.source if config is not None else "the built-in desk arm"
    model = jog_settings(config or default_config()).model
    tip_axes = list(model.tip_axes)
    q = _joints_of(log, model, arm_name)[ok]
    task = np.array([model.forward(row) for row in q])
    xy = _tips_of(log, len(tip_axes), arm_name)[ok]
    off = float(np.max(np.linalg.norm(task[:, tip_axes] - xy, axis=1)))
    if off > 1e-6 * model.reach:
        raise InputError(
            f"{log.source}: its joint angles do not give its tip positions on {arm_name} "
            f"(up to {off * 1000:.3g} mm apart); pass the arm file it was recorded with "
            "(--config FILE)",
            "config",
        )
    rest = [i for i in range(len(model.task_names)) if i not in tip_axes]
    pitch = np.degrees(task[:, rest[0]]) if rest else None
    planar = len(tip_axes) == 2
    max_speed = config.max_tip_speed if config is not None else math.inf
    comments = [
        f"Taught from {log.source}: {len(log)} records over {float(t[-1] - t[0]):.2f} s,",
        f"simplified to within {tolerance_m * 1000:g} mm of the recorded tip path.",
    ]
    gripper: dict[str, Any] = {}
    grips: list[tuple[int, int, str]] = []
    if gripper_joint in log.joints:
        angle = log.joints[gripper_joint][ok]
        events = _gripper_events(angle)
        if events:
            gripper, actions = _gripper_table(gripper_joint, angle, events, comments)
            grips = [(s, e, a) for (s, e), a in zip(events, actions, strict=True)]
    for other, values in log.joints.items():
        if other not in (*model.joint_names, gripper_joint) and _gripper_events(values[ok]):
            comments.append(
                f"Joint {other} moved during the recording; a program cannot set it, so "
                "the replay leaves it where it is."
            )

    # The program as a timeline of steps over record indices: waits (rests), gripper
    # actions, and the motions that fill the gaps between them.
    items: list[tuple[int, int, str]] = []  # (start, end, "wait" | "open" | "close")
    pending = list(grips)
    for i, j in _rests(t, xy, rest_speed_mps, min_wait_s):
        cursor = i
        inside = [g for g in pending if i <= g[0] <= j]
        for s, e, action in inside:
            items += [(cursor, s, "wait"), (s, s, action)]
            cursor = min(max(e, s), j)
        items.append((cursor, j, "wait"))
        pending = [g for g in pending if g not in inside]
    items += [(s, s, action) for s, _, action in pending]  # while the tip moved
    # Where the elbow went over to the other side (through a straight or folded pose,
    # as the controller does there), the program changes it at that point too.
    flips = _elbow_flips(model, q)
    sides = {k: elbow_side(model, q[k]) or "" for k in [0, *(k + 1 for k in flips)]}
    items += [(k, k, f"elbow {sides[k + 1]}") for k in flips]
    items.sort(key=lambda item: (item[0], item[2] == "wait"))

    def pt(k: int) -> list[float]:
        return _pt(xy[k], planar)

    first: dict[str, Any] = {"move_to": pt(0)}
    if sides[0]:
        first["elbow"] = sides[0]
    held = None
    if pitch is not None:
        held = round(float(pitch[0]), 7)
        first["pitch_deg"] = held
    steps: list[dict[str, Any]] = [first]

    def motion(i: int, j: int) -> None:
        nonlocal held
        step = _motion(t[i : j + 1], xy[i : j + 1], tolerance_m, max_speed, planar)
        if step is None:
            return
        if pitch is not None and held is not None:
            end = round(float(pitch[j]), 7)
            if abs(end - held) > PITCH_STEP_DEG:
                step["pitch_deg"] = held = end
        steps.append(step)

    pos = 0
    for start, end, kind in items:
        if start > pos:
            motion(pos, start)
        if kind == "wait":
            wait = round(float(t[end] - t[start]), 2)
            if wait >= 0.05:
                steps.append({"wait_s": wait})
        elif kind.startswith("elbow "):
            steps.append({"move_to": pt(start), "elbow": kind.split()[1]})
        else:
            steps.append({"gripper": kind})
        pos = max(pos, end)
    if pos < len(t) - 1:
        motion(pos, len(t) - 1)
    # A rest at the very end is no step.
    while steps and "wait_s" in steps[-1]:
        steps.pop()
    settings: dict[str, Any] = {"name": name or f"taught from {log.source}"}
    return format_program(steps, settings, comments, gripper)


def _joints_of(log: Telemetry, model: ArmModel, arm_name: str) -> Array:
    """The model's q at every record, shape (n, joints): each joint from the log's
    column of that name, else from its ``joints``."""
    columns = []
    for name in model.joint_names:
        if name in log.columns:
            columns.append(log[name])
        elif name in log.joints:
            columns.append(log.joints[name])
        else:
            raise InputError(
                f"{log.source}: it has no angles of joint {name!r} of {arm_name}; pass the "
                "arm file it was recorded with (--config FILE)",
                "config",
            )
    q = np.stack(columns, axis=-1)
    if not np.isfinite(q).all():
        k = int(np.argmax(~np.isfinite(q).all(axis=1)))
        raise InputError(
            f"{log.source}: record {k + 1} lacks a joint angle of {arm_name} "
            f"({', '.join(model.joint_names)})",
            "log",
        )
    return q


def _tips_of(log: Telemetry, dims: int, arm_name: str) -> Array:
    """The logged tip points, shape (n, dims): x, y and for a spatial arm z."""
    keys = ("x", "y", "z")[:dims]
    if any(k not in log.columns or not np.isfinite(log[k]).all() for k in keys):
        raise InputError(
            f"{log.source}: its records lack {', '.join(keys)}; {arm_name} moves its tip in "
            f"{', '.join(keys)} (a log of another arm? pass the arm file it was recorded "
            "with, --config FILE)",
            "config",
        )
    return np.stack([log[k] for k in keys], axis=-1)


def _elbow_flips(model: ArmModel, q: Array) -> list[int]:
    """Records k after which the elbow is on the other branch than before: the sign of
    sin d (d = c·q, the pair's link angle) differs between the last non-singular record
    up to k and record k + 1 (it can only change through a straight or folded pose).
    Where the tip passes straight above the base the side's name changes with the
    branch the same: no flip."""
    s = np.sin(q @ model.pair_angle)
    sigma = np.where(np.abs(s) < BRANCH_EPS, 0.0, np.sign(s))
    flips = []
    last = 0.0
    for k, g in enumerate(sigma):
        if g == 0.0:
            continue
        if last != 0.0 and g != last:
            flips.append(k - 1)
        last = g
    return flips


def _motion(
    t: Array, xy: Array, tolerance_m: float, max_speed: float, planar: bool = True
) -> dict[str, Any] | None:
    """One motion of the recording as a ``line_to`` or ``waypoints`` step at its
    recorded speed (the 95th percentile), or None if the tip hardly moved."""
    kept = simplify(xy, tolerance_m)
    pts = xy[kept]
    length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    if len(pts) < 2 or length <= tolerance_m:
        return None
    speeds = np.linalg.norm(np.diff(xy, axis=0), axis=1) / np.maximum(np.diff(t), 1e-9)
    v = float(np.percentile(speeds, 95))
    v = min(max(round(v, 3), MIN_SPEED_MPS), max_speed)
    step: dict[str, Any]
    if len(pts) == 2:
        step = {"line_to": _pt(pts[1], planar)}
    else:
        step = {"waypoints": [_pt(p, planar) for p in pts[1:]], "corner_m": tolerance_m}
    step["speed_mps"] = v
    return step


def _pt(p: Array | Sequence[float], planar: bool = True) -> list[float]:
    """A planar point to the µm, rounded toward the base: a tip recorded on the reach
    circle (the stretched arm) or on the floor stays on it, not a µm past it. A spatial
    point to the nm (within the planner's tolerance of every limit it was recorded on:
    no one direction of rounding keeps a point on the reach, the floor and a keep-out
    radius at once)."""
    if planar:
        return [math.trunc(float(v) * 1e6) / 1e6 for v in (p[0], p[1])]
    return [round(float(v), 9) for v in p]


def program_from_keyframes(
    keyframes: Sequence[Mapping[str, Any]],
    *,
    name: str = "keyframes",
    speed_mps: float | None = None,
    gripper: Mapping[str, Any] | None = None,
) -> str:
    """A program through keyframes marked while jogging (for the web page).

    Each keyframe is a mapping with ``x``, ``y`` (m; and ``z`` on a spatial arm, with
    ``pitch_deg``, the tool's pitch, on one with a wrist), and optionally ``gripper``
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
        unknown = set(kf) - {
            "x",
            "y",
            "z",
            "pitch_deg",
            "gripper",
            "wait_s",
            "line",
            "label",
            "route",
        }
        if unknown:
            raise InputError(
                f"keyframe {i}: unknown key(s) {', '.join(sorted(unknown))}; "
                "known: x, y, z, pitch_deg, gripper, wait_s, line, route, label",
                "keyframes",
                (i,),
            )
        xy = []
        for key in ("x", "y", "z") if kf.get("z") is not None else ("x", "y"):
            v = kf.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(
                    f"keyframe {i}: {key} must be a finite number in m, got {v!r}",
                    "keyframes",
                    (i,),
                )
            xy.append(round(float(v), 6))
        step: dict[str, Any] = {"line_to" if kf.get("line") else "move_to": xy}
        if kf.get("pitch_deg") is not None:
            pitch = kf["pitch_deg"]
            if (
                isinstance(pitch, bool)
                or not isinstance(pitch, (int, float))
                or not math.isfinite(pitch)
            ):
                raise InputError(
                    f"keyframe {i}: pitch_deg must be a finite angle in deg, got {pitch!r}",
                    "keyframes",
                    (i,),
                )
            step["pitch_deg"] = round(float(pitch), 4)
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
