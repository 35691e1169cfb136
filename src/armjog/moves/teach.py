r"""Teach and replay: a recorded telemetry log, or keyframes marked while jogging, become a
program.

:func:`program_from_log` splits the recorded tip path at rests (the tip slower than
``rest_speed_mps`` for at least ``min_wait_s``; these become ``wait_s`` steps) and
simplifies each motion between rests with the Ramer–Douglas–Peucker algorithm: the
polyline keeps a recorded point wherever the chord would pass farther than
``tolerance_m`` from the recording. Each motion becomes a ``waypoints`` step with
corners rounded by ``corner_m = tolerance_m``, at the motion's recorded speed (its 95th
percentile), so the replayed path stays within about 2·tolerance_m of the recorded one.
The program is then planned on the arm from its start pose, like ``armjog run --check``
does: where the recording slid along a joint stop or the reach, a chord or a rounded
corner of the simplified path may cut across it, and that motion gets ``route =
"joint"`` (the stretch that cannot be followed goes through joint space, as the
recording did), so what teach writes, run accepts.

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

import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig, default_config
from armjog.control.limits import TOL, JointPosition
from armjog.control.settings import jog_settings
from armjog.core.model import BRANCH_EPS, ArmModel
from armjog.errors import InputError
from armjog.moves.planner import elbow_side
from armjog.moves.telemetry import Telemetry

Array = NDArray[np.float64]

#: Default largest distance of the program's path from the recorded one, m.
TOLERANCE_M = 0.0005

#: Where the planner cannot follow a motion's simplified path, it is simplified again
#: within its tolerance / REFINE, down to MIN_TOLERANCE_M, then given route = "joint".
REFINE = 4.0
MIN_TOLERANCE_M = 2e-5
MIN_RECORDS = 8

#: How far inside its joints' stops a taught point at a corner of them is moved, rad.
NUDGE_RAD = 1e-7

#: Slowest and fastest taught speeds, m/s.
MIN_SPEED_MPS = 0.005

#: Largest difference of the replay's pitch from the recorded one along a motion, deg.
PITCH_TOL_DEG = 0.2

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
            if k.startswith("_"):  # the teacher's own notes
                continue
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

    write = _Points(config or default_config())

    def pt(k: int) -> list[float]:  # a point along a motion, at its recorded pitch
        return write(xy[k], q[k], None if pitch is None else float(pitch[k]), False)[0]

    start_point, held = write(xy[0], q[0], None if pitch is None else float(pitch[0]))
    first: dict[str, Any] = {"move_to": start_point}
    if sides[0]:
        first["elbow"] = sides[0]
    if held is not None:
        first["pitch_deg"] = held
    steps: list[dict[str, Any]] = [first]

    def make(i: int, j: int, tol: float, before: float | None) -> dict[str, Any] | None:
        """The motion over records i..j within ``tol``, the pitch ``before`` it held."""
        step = _motion(t[i : j + 1], xy[i : j + 1], tol, max_speed, lambda k: pt(i + k))
        if step is None:
            return None
        step["_motion"] = (i, j, tol, before)  # (for _replayable; not written)
        if pitch is not None and before is not None:
            # The end point and its pitch rounded together (the pitch held if unchanged).
            turned = abs(float(pitch[j]) - before) > PITCH_STEP_DEG
            end, written = write(xy[j], q[j], float(pitch[j]) if turned else before, turned)
            if "line_to" in step:
                step["line_to"] = end
            else:
                step["waypoints"][-1] = end
            if turned and written is not None:
                step["pitch_deg"] = written
        return step

    def motion(i: int, j: int) -> None:
        nonlocal held
        # A replayed motion turns the pitch in proportion to the distance along it: it
        # is split where the recorded pitch strays from that by more than PITCH_TOL_DEG.
        ends = (
            [i, j]
            if pitch is None
            else [i + k for k in _pitch_breaks(xy[i : j + 1], pitch[i : j + 1])]
        )
        for a, b in itertools.pairwise(ends):
            step = make(a, b, tolerance_m, held)
            if step is not None:
                held = step.get("pitch_deg", held)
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
            at = write(xy[start], q[start], held, False)[0]  # (a move_to holds the pitch)
            steps.append({"move_to": at, "elbow": kind.split()[1]})
        else:
            steps.append({"gripper": kind})
        pos = max(pos, end)
    if pos < len(t) - 1:
        motion(pos, len(t) - 1)
    # A rest at the very end is no step.
    while steps and "wait_s" in steps[-1]:
        steps.pop()
    settings: dict[str, Any] = {"name": name or f"taught from {log.source}"}
    return _replayable(steps, settings, comments, gripper, config or default_config(), make)


def _pitch_breaks(xy: Array, pitch_deg: Array) -> list[int]:
    """Indices (first and last included) that split a motion so that on each piece the
    recorded pitch is within :data:`PITCH_TOL_DEG` of the pitch turning in proportion to
    the distance along it (Ramer–Douglas–Peucker on the pitch over the distance)."""
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))))
    keep = {0, len(s) - 1}
    stack = [(0, len(s) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        span = s[j] - s[i]
        f = (s[i + 1 : j] - s[i]) / span if span > 0.0 else np.linspace(0.0, 1.0, j - i + 1)[1:-1]
        off = np.abs(pitch_deg[i + 1 : j] - (pitch_deg[i] + f * (pitch_deg[j] - pitch_deg[i])))
        k = int(np.argmax(off))
        if off[k] > PITCH_TOL_DEG:
            keep.add(i + 1 + k)
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return sorted(keep)


def _replayable(
    steps: list[dict[str, Any]],
    settings: dict[str, Any],
    comments: list[str],
    gripper: dict[str, Any],
    config: ArmConfig,
    make: Callable[[int, int, float, float | None], dict[str, Any] | None],
) -> str:
    """The program's text, planned on ``config`` from its start pose. A motion whose
    simplified path the planner cannot follow (a chord across a joint stop, a corner
    past the reach, where the recording slid along it) is simplified again closer to
    the recording (``make(i, j, tolerance, pitch before)`` over its records i..j), down
    to :data:`MIN_TOLERANCE_M`; then split in halves down to :data:`MIN_RECORDS`
    records; a piece that still cannot be followed gets ``route = "joint"``: it goes
    through joint space, as the recording did, over a few millimetres at most.

    Raises:
        InputError: a step that cannot be planned even so (not expected of a recording
            made on this arm), naming it.
    """
    from armjog.moves.program import StepPathError, parse_program, plan_program

    while True:
        text = format_program(steps, settings, comments, gripper)
        try:
            plan_program(parse_program(text, "the taught program"), config)
        except StepPathError as exc:
            k = exc.step - 1
            step = steps[k]
            if "_motion" not in step or step.get("route") == "joint":
                raise InputError(
                    f"the taught program cannot be replayed on {config.source}: {exc}; "
                    "was the log recorded with this arm file?",
                    "log",
                ) from None
            i, j, tol, before = step["_motion"]
            if tol / REFINE >= MIN_TOLERANCE_M:
                pieces = [make(i, j, tol / REFINE, before)]
            elif j - i >= 2 * MIN_RECORDS:
                first = make(i, (i + j) // 2, tol, before)
                mid = before if first is None else first.get("pitch_deg", before)
                pieces = [first, make((i + j) // 2, j, tol, mid)]
            else:
                step["route"] = "joint"
                continue
            steps[k : k + 1] = [piece for piece in pieces if piece is not None]
            continue
        return text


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
    t: Array,
    xy: Array,
    tolerance_m: float,
    max_speed: float,
    pt: Callable[[int], list[float]],
) -> dict[str, Any] | None:
    """One motion of the recording as a ``line_to`` or ``waypoints`` step at its
    recorded speed (the 95th percentile), or None if the tip hardly moved; ``pt(k)``
    writes its record k's point."""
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
        step = {"line_to": pt(int(kept[1]))}
    else:
        step = {"waypoints": [pt(int(k)) for k in kept[1:]], "corner_m": tolerance_m}
    step["speed_mps"] = v
    return step


class _Points:
    """Writes taught points rounded (a planar arm's to the µm, a spatial arm's to the nm,
    a pitch to 1e-7°) so that each is still allowed where the recorded one was: of the
    corners of the rounding's cell, the nearest where the pose on the recorded elbow
    branch (or, with none, on either) keeps every limit of the arm (on a joint stop, the
    reach or the floor, rounding to the nearest would put it a hair past); where no
    corner does, the point rounded toward the base."""

    def __init__(self, config: ArmConfig, decimals: int | None = None) -> None:
        from armjog.moves.reach import pose_limits

        settings = jog_settings(config)
        self.model = settings.model
        self.limits = pose_limits(settings)
        self.decimals = decimals or (6 if len(self.model.tip_axes) == 2 else 9)
        ranges = next((lim for lim in settings.limits if isinstance(lim, JointPosition)), None)
        self.near = np.zeros(len(self.model.joint_names))
        self.ranges = None if ranges is None else (ranges.lo, ranges.hi)
        if ranges is not None:
            self.near = 0.5 * (ranges.lo + ranges.hi)

    def __call__(
        self,
        p: Array | Sequence[float],
        q: Array | None = None,
        pitch_deg: float | None = None,
        round_pitch: bool = True,
        nudge: bool = True,
    ) -> tuple[list[float], float | None]:
        """``p`` (the tool point, m) and a wrist arm's ``pitch_deg`` rounded (the pitch
        only if ``round_pitch``: else it is the one the program holds there); ``q`` the
        recorded pose, if any."""
        tip = [float(v) for v in p[: len(self.model.tip_axes)]]
        exact = np.array(tip + ([] if pitch_deg is None else [math.radians(pitch_deg)]))
        # The branches the point is allowed on keep it (a move_to keeps the branch the
        # arm is on; where it is allowed on none, any branch will do).
        need = self._branches(exact, q)

        def fits(task: Array, poses: Array | None = q) -> bool:
            ok = self._branches(task, poses)
            return bool(ok) and need <= ok

        # (finer, down to the nm, where no corner of the cell is allowed: at a corner of
        # two limits the allowed set is a thin wedge)
        for decimals in range(self.decimals, 10):
            cells = [_cell(v, decimals) for v in tip]
            if pitch_deg is not None:
                cells.append(_cell(pitch_deg, 7) if round_pitch else (pitch_deg, pitch_deg))
            corners = sorted(
                {tuple(c) for c in itertools.product(*cells)},
                key=lambda c: math.dist(c[: len(tip)], tip),
            )
            for corner in corners:
                task = np.array(corner)
                if pitch_deg is not None:
                    task[-1] = math.radians(corner[-1])
                if fits(task):
                    return list(corner[: len(tip)]), None if pitch_deg is None else corner[-1]
        # At a corner of the joints' box no cell may have an allowed corner: the pose
        # moved inside by a hair (NUDGE_RAD), as near the mark as that gets.
        if self.ranges is not None and nudge:
            for branch in sorted(need) or self._candidates(q):
                try:
                    pose = self.model.inverse(exact, branch, self.near if q is None else q)
                except InputError:
                    continue
                lo, hi = self.ranges
                inside = np.clip(pose, lo + NUDGE_RAD, hi - NUDGE_RAD)
                moved = self.model.forward(inside)
                out = self(moved[: len(tip)], inside, pitch_deg, round_pitch, nudge=False)
                if branch in self._branches(np.array(out[0] + exact[len(tip) :].tolist()), None):
                    return out
        scale = 10.0**self.decimals
        pitch = None if pitch_deg is None else round(pitch_deg, 7)
        return [math.trunc(v * scale) / scale for v in tip], pitch

    def _candidates(self, q: Array | None) -> tuple[float, ...]:
        """The elbow branches to try: the recorded pose's, or both."""
        if q is None or self.model.branch(q) == 0.0:
            return (1.0, -1.0)
        return (self.model.branch(q),)

    def _branches(self, task: Array, q: Array | None) -> set[float]:
        """The elbow branches (of :meth:`_candidates`) whose pose at ``task`` keeps every
        limit."""
        model = self.model
        if float(np.max(np.abs(model.project_reach(task) - task))) > 1e-9 * model.reach:
            return set()
        near = self.near if q is None else q
        out = set()
        for branch in self._candidates(q):
            try:
                pose = model.inverse(task, branch, near)
            except InputError:
                continue
            if q is None:  # each angle a whole number of turns as near its range as it gets
                pose = pose + 2.0 * math.pi * np.round((self.near - pose) / (2.0 * math.pi))
            at = model.forward(pose)
            if all(lim.excess(model, pose, at) <= TOL for lim in self.limits):
                out.add(branch)
        return out


def _cell(v: float, decimals: int) -> tuple[float, float]:
    """The two ends of the rounding cell of ``v`` at ``decimals``."""
    scale = 10.0**decimals
    return math.floor(v * scale) / scale, math.ceil(v * scale) / scale


def program_from_keyframes(
    keyframes: Sequence[Mapping[str, Any]],
    *,
    name: str = "keyframes",
    speed_mps: float | None = None,
    gripper: Mapping[str, Any] | None = None,
    config: ArmConfig | None = None,
) -> str:
    """A program through keyframes marked while jogging (for the web page).

    Each keyframe is a mapping with ``x``, ``y`` (m; and ``z`` on a spatial arm, with
    ``pitch_deg``, the tool's pitch, on one with a wrist), and optionally ``gripper``
    ("open"/"close", done on arrival), ``wait_s`` (s, waited on arrival), ``route``
    ("joint" to allow going round, the default for move_to; "cartesian" with
    ``"line": true`` for a straight line that must be followed) and ``line`` (bool:
    write ``line_to`` instead of ``move_to``).

    With the arm's ``config`` each point is rounded (to the µm; a pitch to 1e-7°) where
    it stays allowed, as the point marked was (a mark on a joint stop or the reach is
    not rounded a hair past it); without, to the µm (and the pitch to 1e-4°).

    Raises:
        InputError: a keyframe that is not such a mapping, naming its index and key.
    """
    steps: list[dict[str, Any]] = []
    write = None if config is None else _Points(config, decimals=6)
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
        kind = "line_to" if kf.get("line") else "move_to"
        step: dict[str, Any] = {kind: xy}
        pitch_deg = None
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
            pitch_deg = round(float(pitch), 4)
        if write is not None:  # (the marked values, rounded where they stay allowed)
            at = [float(kf[key]) for key in ("x", "y", "z")[: len(xy)]]
            pitch = None if pitch_deg is None else float(kf["pitch_deg"])
            step[kind], pitch_deg = write(at, None, pitch)
        if pitch_deg is not None:
            step["pitch_deg"] = pitch_deg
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
