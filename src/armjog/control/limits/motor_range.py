"""A motor's calibrated range: lo ≤ m(q) ≤ hi for its motor angle m.

The motor angle is linear in the joint angles, m = c·q (c = e_i for a motor on its own
joint; a parallel linkage's elbow motor turns β − α, c = (−1, 1)). The calibrated range
(``pulse_min_us``/``pulse_max_us``, ``raw_min``/``raw_max``) is never to be left; a motor
resting past it (a servo powered up beyond its range) is admitted like any pose outside
a limit: it may only come back in.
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


class MotorRange(Limit):
    """lo ≤ c·q ≤ hi (motor angle, rad) for the motor named ``label``, braking at
    ``accel`` rad/s²; ``keys`` are the arm file's keys of its (lower, upper) end."""

    def __init__(
        self,
        label: str,
        keys: tuple[str, str],
        coefficients: np.ndarray,
        lo: float,
        hi: float,
        accel: float,
    ) -> None:
        self.label, self.keys = label, keys
        self.key = keys[0]
        self.c = np.asarray(coefficients, dtype=float)
        self.lo, self.hi, self.accel = lo, hi, accel
        self._brake = BRAKE_SHARE * accel
        self._c = tuple(self.c.tolist())
        self._g = (self._c, tuple(-x for x in self._c))

    def constraint(self, ctx: StepContext) -> Constraint:
        m = dot(self._c, ctx.q)
        h = (
            ctx.dt * braking_speed(self.hi - m, self._brake, ctx.dt),
            ctx.dt * braking_speed(m - self.lo, self._brake, ctx.dt),
        )
        return Constraint(self._g, h, (self.keys[1], self.keys[0]))

    def approach_caps(
        self, model: ArmModel, q: Array, p: Array, dq: Array, dp: Array, dt: float, share: float
    ) -> Array:
        return range_approach_caps(
            q @ self.c, dq @ self.c, self.lo, self.hi, share * self._brake, dt
        )

    def breach_key(self, model: ArmModel, q: Array) -> str:
        m = float(np.dot(self.c, q))
        return self.keys[1] if m - self.hi > self.lo - m else self.keys[0]

    def excess(self, model: ArmModel, q: Floats, p: Floats) -> float:
        m = dot(self._c, q)
        return max(m - self.hi, self.lo - m)

    def excess_many(self, model: ArmModel, q: Array, p: Array) -> Array:
        m = q @ self.c
        return np.maximum(m - self.hi, self.lo - m)

    def describe(self, model: ArmModel, q: Array) -> str | None:
        m = float(np.dot(self.c, q))
        if self.lo - TOL <= m <= self.hi + TOL:
            return None
        return (
            f"{self.label} is at motor angle {math.degrees(m):.2f}°, outside its calibrated "
            f"range {math.degrees(self.lo):.2f}° to {math.degrees(self.hi):.2f}° "
            f"({self.keys[0]}, {self.keys[1]})"
        )
