"""The working box: each of the tool point's coordinates within ``workspace.box``."""

from __future__ import annotations

import numpy as np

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


class Box(TipWall):
    """lo_k ≤ p[axis_k] ≤ hi_k for each bounded axis (m), braking at ``accel`` m/s².

    Args:
        bounds: ``(task axis index, lo, hi)`` per bounded coordinate.
        accel: The tip's braking deceleration, m/s².
        speed: The tip's speed limit, m/s (far from a side its row cannot bind).
    """

    key = "workspace.box"
    linear = False

    def __init__(
        self,
        bounds: list[tuple[int, float, float]],
        accel: float,
        speed: float,
        push: Push | None = None,
    ) -> None:
        self.bounds, self.accel, self.speed = bounds, accel, speed
        self.push = push

    def constraint(self, ctx: StepContext) -> Constraint | None:
        rows = []
        for axis, lo, hi in self.bounds:
            for bound, side in ((hi, 1.0), (lo, -1.0)):
                row = wall_rows(ctx, axis, bound, side, self.accel, self.key, self.speed, self.push)
                if row is not None:
                    rows.append(row)
        if not rows:
            return None
        return Constraint(
            tuple(r.G[0] for r in rows),
            tuple(r.h[0] for r in rows),
            (self.key,) * len(rows),
        )

    def walls_at(self, model: ArmModel, q: Vec, p: Vec, jac: Rows) -> list[WallAt]:
        """Each side: hi then lo of each bounded axis."""
        out: list[WallAt] = []
        for axis, lo, hi in self.bounds:
            out.append((jac[axis], hi - p[axis]))
            out.append((tuple([-x for x in jac[axis]]), p[axis] - lo))
        return out

    def excess(self, model: ArmModel, q: Floats, p: Floats) -> float:
        return max(max(float(p[a]) - hi, lo - float(p[a])) for a, lo, hi in self.bounds)

    def excess_many(self, model: ArmModel, q: Array, p: Array) -> Array:
        return np.max(
            [np.maximum(p[:, a] - hi, lo - p[:, a]) for a, lo, hi in self.bounds],
            axis=0,
        )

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
        bounds: list[tuple[int, float | None, float | None]] = list(self.bounds)
        return wall_caps(model, q, p, dp, bounds, self.accel, self.push, dt, share)

    def describe(self, model: ArmModel, q: Array) -> str | None:
        p = model.forward(q)
        if self.excess(model, q, p) <= TOL:
            return None
        at = ", ".join(f"{float(p[a]) * 1000:.1f}" for a in model.tip_axes)
        sides = ", ".join(
            f"{model.task_names[a]} {lo * 1000:.1f} to {hi * 1000:.1f} mm"
            for a, lo, hi in self.bounds
        )
        return f"the tip at ({at}) mm is outside {self.key} ({sides})"
