"""Why a target cannot be reached, as data the page can put in a user's words.

The planner's message says where along the path a limit is broken and by how much
("unreachable at segment 1 of 1 (line), 100.0% along it ... beta would be 297.67°"):
right, but written for a log. :func:`refusal` looks at the target point itself, with
the arm's model and the very limit objects the controller enforces
(:func:`~armjog.control.settings.jog_settings`), and names the one limit that keeps the
tip from it, with the numbers a sentence needs:

- ``{"limit": "reach", "side": "max" | "min", "gap_m", "nearest_m", ...}``: too far
  from the base, or too near it: how far the nearest point the tip can reach is from
  the point, and that point; a planar arm's also ``distance_m`` and ``bound_m`` (the
  point's distance from the base and the reach), a spatial arm's ``"from": "shoulder"``;
- ``{"limit": "workspace.floor_m", "bound_m"}``: below the floor;
- ``{"limit": "workspace.box", "box": {...}}``: outside the allowed box;
- ``{"limit": "joints.<j>.min_deg" | "joints.<j>.max_deg" | "arm.link_angle_..._deg",
  "would_deg", "bound_deg"}``: in reach, but every elbow pose that puts the tip there
  breaks a joint (or link-angle) limit; the smallest such breach;
- ``{"limit": <another limit's key>}``: every such pose breaks that limit (the keep-out
  about a spatial arm's base, say);
- ``{"limit": <the first limit key in the planner's message> | None, "on_the_way": True}``:
  the point itself is allowed, the way there is not.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from armjog.config import BOX_KEYS, BOX_Z_KEYS, ArmConfig
from armjog.control.limits import TOL, Box, Floor, JointPosition, Limit, LinkAngle
from armjog.control.settings import jog_settings
from armjog.errors import InputError
from armjog.moves.reach import pose_limits

#: Limit keys as the planner's messages write them, the first one found is reported.
_KEY = re.compile(
    r"joints\.\w+\.(?:min|max)_deg|arm\.link_angle_(?:min|max)_deg|workspace\.floor_m"
    r"|workspace\.box|workspace\.keep_out_radius_m|beyond the reach|inside the inner reach"
)

#: Tolerance on the point's checks, m.
_EPS = 1e-9


def refusal(
    config: ArmConfig, point: Sequence[float], error: str = "", pitch_rad: float | None = None
) -> dict[str, Any]:
    """Which limit keeps the tip from ``point`` (x, y[, z]), m, with a wrist arm's tool
    at ``pitch_rad`` (see the module docstring)."""
    settings = jog_settings(config)
    model = settings.model
    p = [float(v) for v in point]
    if len(model.task_names) > len(p):  # a wrist arm's pitch
        p.append(0.0 if pitch_rad is None else float(pitch_rad))
    task = np.array(p)
    tip = list(model.tip_axes)
    nearest = np.asarray(model.project_reach(task), dtype=float)
    gap = float(np.linalg.norm(nearest[tip] - task[tip]))
    if gap > _EPS:
        return _reach(config, task, nearest, gap)
    limits = pose_limits(settings)
    for lim in limits:  # the walls of the task space first: the point alone breaks them
        if isinstance(lim, Floor) and lim.excess(model, (), task) > TOL:
            return {"limit": lim.key, "bound_m": lim.floor_m}
        if isinstance(lim, Box) and lim.excess(model, (), task) > TOL:
            box = config.box
            assert box is not None
            keys = BOX_KEYS + (BOX_Z_KEYS if box.z_min is not None else ())
            values = {k: getattr(box, k.removesuffix("_m")) for k in keys}
            return {"limit": lim.key, "box": values}
    breaches = [_pose_breach(settings, limits, task, branch) for branch in (1.0, -1.0)]
    if all(b is not None for b in breaches):
        least = min((b for b in breaches if b is not None), key=lambda b: b["breach"])
        return {k: v for k, v in least.items() if k != "breach"}
    found = _KEY.search(error)
    key = None if found is None else found.group(0)
    key = {"beyond the reach": "reach", "inside the inner reach": "reach"}.get(key or "", key)
    return {"limit": key, "on_the_way": True}


def _reach(config: ArmConfig, task: Any, nearest: Any, gap: float) -> dict[str, Any]:
    """The reach's refusal: too far, or too near, from the base (a planar arm: with the
    distances) or from the shoulder (a spatial one: the pair's annulus about it is swept
    round the yaw axis, moved by the tool's offset)."""
    spatial = config.spatial is not None
    out: dict[str, Any] = {"limit": "reach", "gap_m": gap}
    out["nearest_m"] = [float(v) for v in nearest[: 3 if spatial else 2]]
    arm = config.arm
    if not spatial:
        r = math.hypot(task[0], task[1])
        side = "max" if r > arm.reach else "min"
        bound = arm.reach if side == "max" else arm.inner_reach
        return {**out, "side": side, "distance_m": r, "bound_m": bound}
    g = config.spatial
    assert g is not None
    yaw = math.atan2(task[1], task[0])
    shoulder = np.array(
        [g.shoulder_radial * math.cos(yaw), g.shoulder_radial * math.sin(yaw), g.shoulder_height]
    )
    far = float(np.linalg.norm(task[:3] - shoulder)) > float(np.linalg.norm(nearest[:3] - shoulder))
    return {**out, "side": "max" if far else "min", "from": "shoulder"}


def _pose_breach(
    settings: Any, limits: list[Limit], task: Any, branch: float
) -> dict[str, Any] | None:
    """The largest limit breach of the pose on elbow branch ``branch`` that puts the
    tip at ``task``, or None if that pose keeps every limit."""
    model = settings.model
    ranges = next((lim for lim in limits if isinstance(lim, JointPosition)), None)
    near = np.zeros(len(model.joint_names))
    if ranges is not None:
        near = 0.5 * (ranges.lo + ranges.hi)
    try:
        q = np.asarray(model.inverse(task, branch, near), dtype=float)
    except InputError:  # pragma: no cover - within the reach, checked above
        return None
    if ranges is not None:  # each angle a whole number of turns as near its range as it gets
        q = q + 2.0 * math.pi * np.round((near - q) / (2.0 * math.pi))
    p_q = model.forward(q)
    found: list[tuple[float, dict[str, Any]]] = []
    for lim in limits:
        excess = lim.excess(model, q, p_q)
        if excess <= TOL:
            continue
        if isinstance(lim, JointPosition):
            for name, value, lo, hi in zip(lim.names, q, lim.lo, lim.hi, strict=True):
                for bound, side in ((lo, "min"), (hi, "max")):
                    breach = bound - value if side == "min" else value - bound
                    if breach > TOL:
                        entry = {
                            "limit": f"joints.{name}.{side}_deg",
                            "would_deg": math.degrees(value),
                        }
                        found.append((breach, {**entry, "bound_deg": math.degrees(bound)}))
        elif isinstance(lim, LinkAngle):
            value = lim.value(q.tolist())
            for bound, side in ((lim.lo, "min"), (lim.hi, "max")):
                if bound is None:
                    continue
                breach = bound - value if side == "min" else value - bound
                if breach > TOL:
                    entry = {
                        "limit": f"arm.link_angle_{side}_deg",
                        "would_deg": math.degrees(value),
                        "bound_deg": math.degrees(bound),
                    }
                    found.append((breach, entry))
        else:
            found.append((excess, {"limit": lim.breach_key(model, q)}))
    worst = max(found, key=lambda b: b[0], default=None)
    return None if worst is None else {**worst[1], "breach": worst[0]}
