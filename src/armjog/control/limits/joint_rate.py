"""A joint's speed: |q̇| ≤ ``joints.NAME.max_rate_dps``."""

from __future__ import annotations

import numpy as np

from armjog.control.limits.limit import Constraint, Limit, StepContext, box_rows


class JointRate(Limit):
    """Every joint's |Δq_i| ≤ max_rate_i·Δt (rates in rad/s, in joint order)."""

    def __init__(self, names: tuple[str, ...], max_rate: np.ndarray) -> None:
        self.max_rate = np.asarray(max_rate, dtype=float)
        self.key = "joint_rate"
        self._keys = tuple(self.joint_key(n) for n in names) * 2
        self._g, self._sides = box_rows(len(names))
        self._rows: dict[float, Constraint] = {}  # by Δt: the rows do not change

    @staticmethod
    def joint_key(name: str) -> str:
        """The arm file's key of joint ``name``'s rate limit."""
        return f"joints.{name}.max_rate_dps"

    def constraint(self, ctx: StepContext) -> Constraint:
        rows = self._rows.get(ctx.dt)
        if rows is None:
            h = (ctx.dt * self.max_rate).tolist()
            rows = self._rows[ctx.dt] = Constraint(self._g, tuple(h + h), self._keys, self._sides)
        return rows
