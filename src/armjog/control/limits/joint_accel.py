"""A joint's acceleration: |Δq̇| ≤ ``joints.NAME.max_accel_dps2``·Δt.

Soft: where a position limit cannot be kept otherwise (a tip already at speed meeting
a wall it was not braking for), the solve gives these rows up for that tick and says so.
"""

from __future__ import annotations

import numpy as np

from armjog.control.limits.limit import Constraint, Limit, StepContext, box_rows, tuple_new


class JointAccel(Limit):
    """Every joint's |Δq_i/Δt − q̇_i| ≤ a_i·Δt (accelerations in rad/s², joint order)."""

    hard = False

    def __init__(self, names: tuple[str, ...], max_accel: np.ndarray) -> None:
        self.max_accel = np.asarray(max_accel, dtype=float)
        self.key = "joint_accel"
        self._keys = tuple(self.joint_key(n) for n in names) * 2
        self._g, self._sides = box_rows(len(names))
        self._room: dict[float, list[float]] = {}  # by Δt: a_i·Δt²

    @staticmethod
    def joint_key(name: str) -> str:
        """The arm file's key of joint ``name``'s acceleration limit."""
        return f"joints.{name}.max_accel_dps2"

    def constraint(self, ctx: StepContext) -> Constraint:
        dt = ctx.dt
        room = self._room.get(dt)
        if room is None:
            room = self._room[dt] = (self.max_accel * dt * dt).tolist()
        # (now + room, room − now) with now = q̇·Δt, the last step
        up, down = [], []
        for r, m in zip(ctx.rate, room):  # noqa: B905 (per joint)
            now = r * dt
            up.append(now + m)
            down.append(m - now)
        return tuple_new(Constraint, (self._g, (*up, *down), self._keys, self._sides))
