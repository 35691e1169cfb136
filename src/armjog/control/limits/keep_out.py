"""The keep-out cylinder: the tool point's horizontal distance from the yaw axis
≥ ``workspace.keep_out_radius_m`` (a cylindrical arm's base and shoulder motors)."""

from __future__ import annotations

import math

import numpy as np

from armjog.control.limits.limit import (
    TOL,
    Array,
    Constraint,
    Limit,
    StepContext,
    braking_speed,
    range_approach_caps,
)
from armjog.core.model import ArmModel, Floats


class KeepOut(Limit):
    """hypot(x, y) ≥ ``radius_m`` for the tool point (task axes 0 and 1 about the yaw
    axis at x = y = 0), braking at ``accel`` m/s² toward it; ``speed`` is the tip's
    speed limit, m/s (far from the cylinder the row cannot bind)."""

    key = "workspace.keep_out_radius_m"
    linear = False

    def __init__(self, radius_m: float, accel: float, speed: float) -> None:
        self.radius, self.accel, self.speed = radius_m, accel, speed

    def constraint(self, ctx: StepContext) -> Constraint | None:
        x, y = ctx.p[0], ctx.p[1]
        r = math.hypot(x, y)
        if r == 0.0:  # on the axis: every step goes out (or stays)
            return None
        v = braking_speed(r - self.radius, self.accel, ctx.dt)
        if v > 2.0 * self.speed:
            return None
        # The speed toward the axis, −(x, y)/r · ṗ, at most the braking speed.
        g = tuple(-(x * jx + y * jy) / r for jx, jy in zip(ctx.jac[0], ctx.jac[1], strict=True))
        return Constraint((g,), (ctx.dt * v,), (self.key,))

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
        return range_approach_caps(r, rate, self.radius, None, share * self.accel, dt)

    def describe(self, model: ArmModel, q: Array) -> str | None:
        p = model.forward(q)
        r = math.hypot(float(p[0]), float(p[1]))
        if r >= self.radius - TOL:
            return None
        return (
            f"the tip is {r * 1000:.1f} mm from the yaw axis, inside {self.key} = "
            f"{self.radius * 1000:.1f} mm"
        )
