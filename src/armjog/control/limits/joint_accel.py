"""A joint's acceleration: |Δq̇| ≤ ``joints.NAME.max_accel_dps2``·Δt.

Soft: where a position limit cannot be kept otherwise (a tip already at speed meeting
a wall it was not braking for), the solve gives these rows up for that tick and says so.
"""

from __future__ import annotations

import numpy as np

from armjog.control.limits.limit import Constraint, Limit, StepContext


class JointAccel(Limit):
    """Every joint's |Δq_i/Δt − q̇_i| ≤ a_i·Δt (accelerations in rad/s², joint order)."""

    hard = False

    def __init__(self, names: tuple[str, ...], max_accel: np.ndarray) -> None:
        self.max_accel = np.asarray(max_accel, dtype=float)
        self.key = "joint_accel"
        self._keys = tuple(f"joints.{n}.max_accel_dps2" for n in names) * 2
        n = len(names)
        self._g = np.vstack((np.eye(n), -np.eye(n)))
        self._room: dict[float, np.ndarray] = {}  # by Δt: a_i·Δt², twice

    def constraint(self, ctx: StepContext) -> Constraint:
        dt = ctx.dt
        room = self._room.get(dt)
        if room is None:
            one = self.max_accel * dt * dt
            room = self._room[dt] = np.concatenate((one, one))
        # (now + room, room − now) with now = q̇·Δt, the last step
        return Constraint(self._g, np.dot(self._g, ctx.rate * dt) + room, self._keys)
