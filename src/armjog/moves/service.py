"""Moves for a user interface (the web page), independent of any server: validate a
target or a program and return what to draw as JSON-friendly data, start it on a jog
loop, and write keyframes as a program.

All results are plain dicts, lists, floats and strings (``json.dumps`` takes them as
they are). Positions are m, durations s, speeds m/s. Errors are returned as
``{"ok": False, ...}`` by the ``preview_*`` functions, and raised (:class:`PathError`,
:class:`ProgramError`) by the ones that start motion.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig
from armjog.control.loop import JogLoop
from armjog.errors import InputError, PathError
from armjog.moves.paths import Line, check_point
from armjog.moves.planner import Plan, Planner, Route
from armjog.moves.program import (
    ProgramError,
    ProgramPlan,
    parse_program,
    plan_program,
)
from armjog.moves.teach import program_from_keyframes
from armjog.moves.trajectory import MoveTrajectory, Timeline

#: Most points per drawn polyline.
MAX_POINTS = 200

#: Decimals of metres in drawn points (0.1 mm).
DECIMALS = 4


def polyline(xy: NDArray[np.float64], max_points: int = MAX_POINTS) -> list[list[float]]:
    """``xy`` (n, 2) or (n, 3) thinned to at most ``max_points`` (first and last kept),
    rounded."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) > max_points:
        keep = np.unique(np.r_[np.linspace(0, len(xy) - 1, max_points).round().astype(int)])
        xy = xy[keep]
    return [[float(v) for v in row] for row in np.round(xy, DECIMALS)]


def _pose(config: ArmConfig, pose: Mapping[str, float] | None) -> dict[str, float]:
    out = dict(config.start)
    if pose is not None:
        out.update({k: float(v) for k, v in pose.items()})
    return out


def _plan_dict(plan: Plan) -> dict[str, Any]:
    return {
        "duration_s": plan.duration_s,
        "routed": plan.routed,
        "path": polyline(plan.polyline()),
        "end": [round(v, DECIMALS) for v in plan.end_tip],
        "peak_speed_mps": float(np.max(plan.speeds())) if plan.runs else 0.0,
    }


# ---------------------------------------------------------------------- a target
def pose_vector(planner: Planner, pose: Mapping[str, float]) -> NDArray[np.float64]:
    """The model's q from a pose (joint name → rad).

    Raises:
        PathError: a joint of the model is missing.
    """
    names = planner.model.joint_names
    missing = [n for n in names if n not in pose]
    if missing:
        raise PathError(f"the pose lacks the joint(s) {', '.join(missing)}", "start")
    return np.array([float(pose[n]) for n in names])


def plan_target(
    config: ArmConfig,
    pose: Mapping[str, float] | None,
    x: float,
    y: float,
    z: float | None = None,
    *,
    speed_mps: float | None = None,
    route: Route = "joint",
    pitch_deg: float | None = None,
) -> Plan:
    """The move from ``pose`` (joint name → rad; default the config's start) to the tip
    position (x, y) m on a planar arm, (x, y, z) on a spatial one (with the tool's pitch
    ``pitch_deg`` at the end on an arm with a wrist pitch joint; default: held): a
    straight line, routed through joint space where needed (``route="joint"``, the
    default) or refused (``route="cartesian"``).

    Raises:
        PathError: the target cannot be reached, saying where and why.
    """
    try:
        target = check_point("target", (x, y) if z is None else (x, y, z))
    except InputError as exc:
        raise PathError(str(exc), "target") from None
    planner = Planner(config)
    if len(target) != planner.dims:
        names = ", ".join(planner.model.task_names[i] for i in planner.tip_axes)
        raise PathError(
            f"target {list(target)} has {len(target)} coordinates but this arm's tip has "
            f"{planner.dims} ({names})",
            "target",
        )
    q = pose_vector(planner, _pose(config, pose))
    here = planner.tip(planner.model.forward(q))
    pitch = None if pitch_deg is None else math.radians(pitch_deg)
    return planner.plan([Line(here, target)], q, speed_mps=speed_mps, route=route, pitch_rad=pitch)


def preview_target(
    config: ArmConfig,
    pose: Mapping[str, float] | None,
    x: float,
    y: float,
    z: float | None = None,
    *,
    speed_mps: float | None = None,
    route: Route = "joint",
    pitch_deg: float | None = None,
) -> dict[str, Any]:
    """Check a click-to-go target without moving.

    Returns:
        ``{"ok": True, "duration_s", "routed", "path": [[x, y], ...], "end", "peak_speed_mps"}``
        or ``{"ok": False, "error": message, "where": where}``.
    """
    try:
        plan = plan_target(
            config, pose, x, y, z, speed_mps=speed_mps, route=route, pitch_deg=pitch_deg
        )
    except PathError as exc:
        return {"ok": False, "error": str(exc), "where": exc.where}
    return {"ok": True, **_plan_dict(plan)}


def _pose_of(loop: JogLoop) -> dict[str, float]:
    if loop.controller is None:
        raise PathError("the arm is not connected yet", "start")
    if not loop.at_rest():
        raise PathError("the arm is moving; stop it first (a move starts from rest)", "start")
    pose = dict(loop.targets)
    pose.update(zip(loop.controller.model.joint_names, loop.controller.q.tolist(), strict=True))
    return pose


def go_to(
    loop: JogLoop,
    x: float,
    y: float,
    z: float | None = None,
    *,
    speed_mps: float | None = None,
    route: Route = "joint",
    pitch_deg: float | None = None,
) -> MoveTrajectory:
    """Plan a move of the tip to (x, y) m (a planar arm) or (x, y, z) (a spatial one)
    from where the arm rests and start it.

    Returns the trajectory being followed: ``pause()``, ``resume()``, ``stop()``,
    ``status()``. Any jog or stop command cancels it too.

    Raises:
        PathError: the arm is moving, or the target cannot be reached.
    """
    plan = plan_target(
        loop.config, _pose_of(loop), x, y, z, speed_mps=speed_mps, route=route, pitch_deg=pitch_deg
    )
    trajectory = plan.trajectory()
    loop.follow(trajectory, source="go_to")
    return trajectory


# ---------------------------------------------------------------------- a program
def _program_dict(plan: ProgramPlan) -> dict[str, Any]:
    steps = []
    for ps in plan.steps:
        item = ps.item
        entry: dict[str, Any] = {
            "index": ps.step.index,
            "line": ps.step.line,
            "kind": ps.step.kind,
            "label": ps.step.label,
            "duration_s": item.duration_s,
        }
        if ps.plan is not None:
            entry.update(_plan_dict(ps.plan))
        else:
            p = item.point_at(0.0)
            entry["at"] = [round(p[i], DECIMALS) for i in plan.tip_axes]
        steps.append(entry)
    plans = plan.plans()
    whole = (
        np.concatenate([p.polyline() for p in plans])
        if plans
        else np.zeros((0, len(plan.tip_axes)))
    )
    return {
        "ok": True,
        "name": plan.program.name,
        "duration_s": plan.duration_s,
        "steps": steps,
        "path": polyline(whole, 4 * MAX_POINTS),
        "notes": list(plan.notes),
    }


def preview_program(
    config: ArmConfig,
    text: str,
    pose: Mapping[str, float] | None = None,
    *,
    source: str = "program",
) -> dict[str, Any]:
    """Check a program's text and plan it from ``pose`` (default: the config's start),
    without moving: what the page draws before it runs.

    Returns:
        ``{"ok": True, "name", "duration_s", "steps": [{"index", "line", "kind",
        "label", "duration_s", "path", ...}], "path", "notes"}``, or
        ``{"ok": False, "error": message, "problems": [{"line", "key", "message"}]}``.
    """
    try:
        plan = plan_program(parse_program(text, source), config, _pose(config, pose))
    except ProgramError as exc:
        return {
            "ok": False,
            "error": str(exc),
            "problems": [
                {"line": p.line, "key": p.key, "message": p.message} for p in exc.problems
            ],
        }
    return _program_dict(plan)


def start_program(loop: JogLoop, text: str, *, source: str = "program") -> Timeline:
    """Parse, plan (from where the arm rests) and start a program on ``loop``.

    Returns the running :class:`Timeline`: ``pause()``, ``resume()``, ``stop()``,
    ``set_speed_scale(f)``, ``status()`` (step, label, progress, paused, finished).

    Raises:
        ProgramError: a problem in the text or a step that cannot be done (with its
            line); PathError: the arm is moving.
    """
    plan = plan_program(parse_program(text, source), loop.config, _pose_of(loop), loop.set_joint)
    timeline = plan.timeline()
    loop.follow(timeline, source="program")
    return timeline


# ---------------------------------------------------------------------- keyframes
def keyframes_to_program(
    keyframes: Sequence[Mapping[str, Any]],
    *,
    name: str = "keyframes",
    speed_mps: float | None = None,
    gripper: Mapping[str, Any] | None = None,
    config: ArmConfig | None = None,
) -> str:
    """TOML text of a program through ``keyframes`` (see
    :func:`armjog.moves.teach.program_from_keyframes`, ``config`` the arm's), checked to
    parse back.

    Raises:
        InputError: a malformed keyframe (its index and key in the message).
    """
    text = program_from_keyframes(
        keyframes, name=name, speed_mps=speed_mps, gripper=gripper, config=config
    )
    parse_program(text, name)
    return text
