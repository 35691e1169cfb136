"""A parallel linkage's link angle: ``arm.link_angle_min_deg`` ≤ c·q ≤ ``arm.link_angle_max_deg``.

The link angle is β − α for the paper's absolute angles and β itself for a relative
elbow: a fixed linear function c·q of the joints.
"""

from __future__ import annotations

import math

import numpy as np

from armjog.control.limits.limit import (
    BRAKE_SHARE,
    TOL,
    Array,
    Constraint,
    Limit,
    StepContext,
    braking_speed,
    dot,
    range_approach_caps,
)
from armjog.core.model import ArmModel, Floats


class LinkAngle(Limit):
    """lo ≤ c·q ≤ hi (rad; either end may be None), braking at ``accel`` rad/s²."""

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

    def value(self, q: Floats) -> float:
        return dot(self._c, q)

    def constraint(self, ctx: StepContext) -> Constraint:
        d = self.value(ctx.q)
        h, keys = [], []
        if self.hi is not None:
            h.append(ctx.dt * braking_speed(self.hi - d, self._brake, ctx.dt))
            keys.append("arm.link_angle_max_deg")
        if self.lo is not None:
            h.append(ctx.dt * braking_speed(d - self.lo, self._brake, ctx.dt))
            keys.append("arm.link_angle_min_deg")
        return Constraint(self._g, tuple(h), tuple(keys))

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
