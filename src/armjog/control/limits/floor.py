"""The table: the tool point's height ≥ ``workspace.floor_m``."""

from __future__ import annotations

from armjog.control.limits.limit import (
    TOL,
    Array,
    Constraint,
    Push,
    Rows,
    StepContext,
    TipWall,
    Vec,
    WallAt,
    wall_caps,
    wall_rows,
)
from armjog.core.model import ArmModel, Floats


class Floor(TipWall):
    """p[up_axis] ≥ floor (m), braking at ``accel`` m/s² toward it; ``speed`` is the
    tip's speed limit, m/s (far from the floor the row cannot bind)."""

    key = "workspace.floor_m"
    linear = False

    def __init__(
        self,
        floor_m: float,
        accel: float,
        speed: float,
        push: Push | None = None,
    ) -> None:
        self.floor_m, self.accel, self.speed = floor_m, accel, speed
        self.push = push

    def constraint(self, ctx: StepContext) -> Constraint | None:
        axis = ctx.model.up_axis
        return wall_rows(ctx, axis, self.floor_m, -1.0, self.accel, self.key, self.speed, self.push)

    def walls_at(self, model: ArmModel, q: Vec, p: Vec, jac: Rows) -> list[WallAt]:
        up = model.up_axis
        return [(tuple([-x for x in jac[up]]), p[up] - self.floor_m)]

    def excess(self, model: ArmModel, q: Floats, p: Floats) -> float:
        return self.floor_m - float(p[model.up_axis])

    def step_excess(self, ctx: StepContext, q_new: Vec, p_new: Vec) -> float:
        up = ctx.model.up_axis
        return self.floor_m - p_new[up] - max(0.0, self.floor_m - ctx.p[up])

    def excess_many(self, model: ArmModel, q: Array, p: Array) -> Array:
        return self.floor_m - p[:, model.up_axis]

    def approach_caps(
        self,
        model: ArmModel,
        q: Array,
        p: Array,
        dq: Array,
        dp: Array,
        dt: float,
        share: float,
    ) -> Array:
        bounds: list[tuple[int, float | None, float | None]] = [(model.up_axis, self.floor_m, None)]
        return wall_caps(model, q, p, dp, bounds, self.accel, self.push, dt, share)

    def describe(self, model: ArmModel, q: Array) -> str | None:
        height = float(model.forward(q)[model.up_axis])
        if height >= self.floor_m - TOL:
            return None
        axis = model.task_names[model.up_axis]
        return (
            f"the tip is at {axis} = {height * 1000:.1f} mm, below {self.key} = "
            f"{self.floor_m * 1000:.1f} mm"
        )
