"""The keep-out cylinder: the tool point's horizontal distance from the yaw axis
≥ ``workspace.keep_out_radius_m`` (a cylindrical arm's base and shoulder motors)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from armjog.control.limits.limit import (
    BRAKE_SHARE,
    PUSH_FLOOR,
    TOL,
    Array,
    Constraint,
    Push,
    Rows,
    StepContext,
    TipWall,
    Vec,
    WallAt,
    braking_distance,
    braking_speed,
    range_approach_caps,
    wall_accel,
)
from armjog.core.model import ArmModel, Floats


class KeepOut(TipWall):
    """hypot(x, y) ≥ ``radius_m`` for the tool point (task axes 0 and 1 about the yaw
    axis at x = y = 0), braking toward it at :func:`~armjog.control.limits.limit.wall_accel`
    of ``accel`` (the tip's deceleration, m/s²) and ``push`` (what the joints can give
    toward it), as the floor and the box do; ``speed`` is the tip's speed limit, m/s
    (far from the cylinder the row cannot bind)."""

    key = "workspace.keep_out_radius_m"
    linear = False

    def __init__(
        self, radius_m: float, accel: float, speed: float, push: Push | None = None
    ) -> None:
        self.radius, self.accel, self.speed = radius_m, accel, speed
        self.push = push
        #: The least deceleration it brakes at (see wall_accel).
        self._least = BRAKE_SHARE * accel * (1.0 if push is None else PUSH_FLOOR)

    def constraint(self, ctx: StepContext) -> Constraint | None:
        x, y = ctx.p[0], ctx.p[1]
        r = math.hypot(x, y)
        if r == 0.0:  # on the axis: every step goes out (or stays)
            return None
        distance = r - self.radius
        top = 2.0 * self.speed
        if distance >= braking_distance(top, self._least, ctx.dt):
            return None  # beyond the braking distance at the least deceleration
        # The speed toward the axis, −(x, y)/r · ṗ, at most the braking speed.
        g = _row(ctx.jac, x, y, r)
        v = braking_speed(distance, wall_accel(self.accel, self.push, ctx.q, g, ctx.dt), ctx.dt)
        if v > top:
            return None
        return Constraint((g,), (ctx.dt * v,), (self.key,))

    def walls_at(self, model: ArmModel, q: Vec, p: Vec, jac: Rows) -> list[WallAt]:
        r = math.hypot(p[0], p[1])
        if r == 0.0:  # on the axis: every step goes out (or stays)
            return []
        return [(_row(jac, p[0], p[1], r), r - self.radius)]

    def excess(self, model: ArmModel, q: Floats, p: Floats) -> float:
        return self.radius - math.hypot(float(p[0]), float(p[1]))

    def excess_many(self, model: ArmModel, q: Array, p: Array) -> Array:
        return self.radius - np.hypot(p[:, 0], p[:, 1])

    def approach_caps(
        self, model: ArmModel, q: Array, p: Array, dq: Array, dp: Array, dt: float, share: float
    ) -> Array:
        r = np.hypot(p[:, 0], p[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(r > 0.0, (p[:, 0] * dp[:, 0] + p[:, 1] * dp[:, 1]) / r, 0.0)
        caps = np.full(len(q), np.inf)
        for i, (pose, point, radius) in enumerate(zip(q.tolist(), p.tolist(), r, strict=True)):
            if radius == 0.0:
                continue
            pose = tuple(pose)
            g = _row(model.jacobian_floats(pose), point[0], point[1], float(radius))
            accel = share * wall_accel(self.accel, self.push, pose, g, dt)
            caps[i] = range_approach_caps(
                r[i : i + 1], rate[i : i + 1], self.radius, None, accel, dt
            )[0]
        return caps

    def describe(self, model: ArmModel, q: Array) -> str | None:
        p = model.forward(q)
        r = math.hypot(float(p[0]), float(p[1]))
        if r >= self.radius - TOL:
            return None
        return (
            f"the tip is {r * 1000:.1f} mm from the yaw axis, inside {self.key} = "
            f"{self.radius * 1000:.1f} mm"
        )


def _row(jac: Sequence[Sequence[float]], x: float, y: float, r: float) -> tuple[float, ...]:
    """The row g of the speed toward the yaw axis, g·q̇ = −(x, y)/r · ṗ (Jacobian by rows)."""
    return tuple(-(x * jx + y * jy) / r for jx, jy in zip(jac[0], jac[1], strict=True))
