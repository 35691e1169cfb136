"""Why a target cannot be reached, as data the page can put in a user's words.

The planner's message says where along the path a limit is broken and by how much
("unreachable at segment 1 of 1 (line), 100.0% along it ... beta would be 297.67°"):
right, but written for a log. :func:`refusal` looks at the target point itself and
names the one limit that keeps the tip from it, with the numbers a sentence needs:

- ``{"limit": "reach", "side": "max" | "min", "distance_m", "bound_m"}``: too far from
  the base, or too near it;
- ``{"limit": "workspace.floor_m", "bound_m"}``: below the floor;
- ``{"limit": "workspace.box", "box": {...}}``: outside the allowed box;
- ``{"limit": "joints.<j>.min_deg" | "joints.<j>.max_deg" | "arm.link_angle_..._deg",
  "would_deg", "bound_deg"}``: in reach, but every elbow pose that puts the tip there
  breaks a joint (or link-angle) limit; the smallest such breach;
- ``{"limit": <the first limit key in the planner's message> | None, "on_the_way": True}``:
  the point itself is allowed, the way there is not.
"""

from __future__ import annotations

import math
import re
from typing import Any

from armjog.config import BOX_KEYS, ArmConfig
from armjog.errors import InputError

#: Limit keys as the planner's messages write them, the first one found is reported.
_KEY = re.compile(
    r"joints\.\w+\.(?:min|max)_deg|arm\.link_angle_(?:min|max)_deg|workspace\.floor_m"
    r"|workspace\.box|beyond the reach|inside the inner reach"
)

#: Tolerance on the point's checks, m and rad.
_EPS = 1e-9


def refusal(config: ArmConfig, x: float, y: float, error: str = "") -> dict[str, Any]:
    """Which limit keeps the tip from (x, y), m (see the module docstring)."""
    arm = config.arm
    r = math.hypot(x, y)
    if r > arm.reach + _EPS:
        return {"limit": "reach", "side": "max", "distance_m": r, "bound_m": arm.reach}
    if r < arm.inner_reach - _EPS:
        return {"limit": "reach", "side": "min", "distance_m": r, "bound_m": arm.inner_reach}
    if config.floor is not None and y < config.floor - _EPS:
        return {"limit": "workspace.floor_m", "bound_m": config.floor}
    box = config.box
    if box is not None and not (
        box.x_min - _EPS <= x <= box.x_max + _EPS and box.y_min - _EPS <= y <= box.y_max + _EPS
    ):
        values = (box.x_min, box.x_max, box.y_min, box.y_max)
        return {"limit": "workspace.box", "box": dict(zip(BOX_KEYS, values, strict=True))}
    breaches = [_pose_breach(config, x, y, sign) for sign in (-1.0, 1.0)]
    if all(b is not None for b in breaches):
        least = min((b for b in breaches if b is not None), key=lambda b: b["breach_rad"])
        return {k: v for k, v in least.items() if k != "breach_rad"}
    found = _KEY.search(error)
    key = None if found is None else found.group(0)
    key = {"beyond the reach": "reach", "inside the inner reach": "reach"}.get(key or "", key)
    return {"limit": key, "on_the_way": True}


def _pose_breach(config: ArmConfig, x: float, y: float, sign: float) -> dict[str, Any] | None:
    """The largest limit breach of the pose on elbow branch ``sign`` that puts the tip
    at (x, y), or None if that pose keeps every joint and link-angle limit."""
    arm = config.arm
    try:
        alpha, beta = arm.inverse(x, y, sign)
    except InputError:  # pragma: no cover - within the annulus, checked above
        return None
    breaches: list[tuple[float, dict[str, Any]]] = []

    def check(key: str, value: float, low: float | None, high: float | None) -> None:
        for bound, side in ((low, "min"), (high, "max")):
            if bound is None:
                continue
            breach = bound - value if side == "min" else value - bound
            if breach > _EPS:
                limit = f"{key}.{side}_deg" if key.startswith("joints") else f"{key}_{side}_deg"
                entry = {"limit": limit, "would_deg": math.degrees(value)}
                breaches.append((breach, {**entry, "bound_deg": math.degrees(bound)}))

    for name, value in (("alpha", alpha), ("beta", beta)):
        j = config.joints[name]
        check(f"joints.{name}", _nearest(value, j.min_rad, j.max_rad), j.min_rad, j.max_rad)
    if config.link_angle_min is not None or config.link_angle_max is not None:
        d = arm.to_absolute(alpha, beta) - alpha
        check("arm.link_angle", d, config.link_angle_min, config.link_angle_max)
    worst = max(breaches, key=lambda b: b[0], default=None)
    return None if worst is None else {**worst[1], "breach_rad": worst[0]}


def _nearest(angle: float, low: float, high: float) -> float:
    """``angle`` plus a whole number of turns, as near the range [low, high] as it gets."""
    mid = 0.5 * (low + high)
    return angle + 2.0 * math.pi * round((mid - angle) / (2.0 * math.pi))
