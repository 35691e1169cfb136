"""A parallel linkage's link angle: ``arm.link_angle_min_deg`` ≤ c·q ≤ ``arm.link_angle_max_deg``.

The link angle is β − α for the paper's absolute angles and β itself for a relative
elbow: a fixed linear function c·q of the joints.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from armjog.control.limits.limit import (
    BRAKE_SHARE,
    TOL,
    Array,
    Constraint,
    Limit,
    StepContext,
    TipWall,
    braking_speed,
    dot,
    range_approach_caps,
    stop_accel,
)
from armjog.core.model import ArmModel, Floats


class LinkAngle(Limit):
    """lo ≤ c·q ≤ hi (rad; either end may be None), braking at :data:`BRAKE_SHARE` of
    ``accel`` rad/s²; at less where that braking drives the tip into a wall of
    :attr:`walls` (:func:`stop_accel`)."""

    #: (either end: :meth:`breach_key` names the one a pose is at)
    key = "arm.link_angle_min_deg"

    def __init__(
        self, coefficients: np.ndarray, lo: float | None, hi: float | None, accel: float
    ) -> None:
        self.c = np.asarray(coefficients, dtype=float)
        self.lo, self.hi, self.accel = lo, hi, accel
        self._brake = BRAKE_SHARE * accel
        c = tuple(self.c.tolist())
        up = (c,) if hi is not None else ()
        down = (tuple(-x for x in c),) if lo is not None else ()
        self._c, self._g = c, up + down
        #: The limits on the tip whose walls braking the link angle may drive it into,
        #: and the joints' accelerations, rad/s² (:meth:`set_walls`).
        self.walls: tuple[TipWall, ...] = ()
        self._joint_accel: tuple[float, ...] = ()

    def set_walls(self, walls: Sequence[TipWall], joint_accel: Sequence[float]) -> None:
        """The limits on the tip (floor, box, keep-out) whose walls braking the link
        angle may drive the tip into, and the joints' accelerations (rad/s²)."""
        self.walls = tuple(walls)
        self._joint_accel = tuple(float(a) for a in joint_accel)

    def value(self, q: Floats) -> float:
        return dot(self._c, q)

    def constraint(self, ctx: StepContext) -> Constraint:
        d = self.value(ctx.q)
        h, keys = [], []
        if self.hi is not None:
            accel = self._accel(ctx, self._g[0], self.hi - d)
            h.append(ctx.dt * braking_speed(self.hi - d, accel, ctx.dt))
            keys.append("arm.link_angle_max_deg")
        if self.lo is not None:
            accel = self._accel(ctx, self._g[-1], d - self.lo)
            h.append(ctx.dt * braking_speed(d - self.lo, accel, ctx.dt))
            keys.append("arm.link_angle_min_deg")
        return Constraint(self._g, tuple(h), tuple(keys))

    def _accel(self, ctx: StepContext, n: tuple[float, ...], distance: float) -> float:
        """The deceleration the end whose row is n (n·q̇ the speed toward it) brakes at."""
        if not self.walls:
            return self._brake
        return stop_accel(ctx, n, self.accel, self._joint_accel, self.walls, distance)

    def excess(self, model: ArmModel, q: Floats, p: Floats) -> float:
        d = self.value(q)
        up = d - self.hi if self.hi is not None else -math.inf
        down = self.lo - d if self.lo is not None else -math.inf
        return max(up, down)

    def excess_many(self, model: ArmModel, q: Array, p: Array) -> Array:
        d = q @ self.c
        up = d - self.hi if self.hi is not None else np.full(len(d), -math.inf)
        down = self.lo - d if self.lo is not None else np.full(len(d), -math.inf)
        return np.maximum(up, down)

    def approach_caps(
        self, model: ArmModel, q: Array, p: Array, dq: Array, dp: Array, dt: float, share: float
    ) -> Array:
        return range_approach_caps(
            q @ self.c, dq @ self.c, self.lo, self.hi, share * self._brake, dt
        )

    def breach_key(self, model: ArmModel, q: Array) -> str:
        d = self.value(q)
        up = d - self.hi if self.hi is not None else -math.inf
        down = self.lo - d if self.lo is not None else -math.inf
        return "arm.link_angle_max_deg" if up > down else "arm.link_angle_min_deg"

    def describe(self, model: ArmModel, q: Array) -> str | None:
        d = self.value(q)
        if self.hi is not None and d > self.hi + TOL:
            return (
                f"the link angle {math.degrees(d):.2f}° is above arm.link_angle_max_deg = "
                f"{math.degrees(self.hi):.2f}°"
            )
        if self.lo is not None and d < self.lo - TOL:
            return (
                f"the link angle {math.degrees(d):.2f}° is below arm.link_angle_min_deg = "
                f"{math.degrees(self.lo):.2f}°"
            )
        return None
