"""The joints' ranges: ``joints.NAME.min_deg`` ≤ q ≤ ``joints.NAME.max_deg``."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from armjog.control.limits.limit import (
    BRAKE_SHARE,
    PUSH_FLOOR,
    TOL,
    Array,
    Bound,
    Constraint,
    Limit,
    Rows,
    StepContext,
    TipWall,
    box_rows,
    braking_distance,
    braking_speed,
    range_approach_caps,
    stop_accel,
    tuple_new,
)
from armjog.core.model import ArmModel, Floats


class JointPosition(Limit):
    """Each joint within [lo_i, hi_i] rad, braking at :data:`BRAKE_SHARE` of a_i rad/s²
    into either end, so it arrives there at rest (arrays in joint order); at less where
    that braking drives the tip into a wall of :attr:`walls` (:func:`stop_accel`)."""

    key = "joints"

    def __init__(
        self,
        names: tuple[str, ...],
        lo: Array,
        hi: Array,
        accel: Array,
        max_rate: Array,
    ) -> None:
        self.names = names
        self.max_rate = np.asarray(max_rate, dtype=float).tolist()
        self.lo, self.hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        self.accel = np.asarray(accel, dtype=float)
        n = len(names)
        #: Row i bounds joint i's step from above, row n + i from below.
        self._g, self._sides = box_rows(n)
        self._max = tuple(f"joints.{name}.max_deg" for name in names)
        self._min = tuple(f"joints.{name}.min_deg" for name in names)
        self._keys = self._max + self._min
        self._far: dict[float, list[float]] = {}  # by Δt: see constraint
        #: By the rows a tick's constraint has (their indices): their G, keys and sides.
        self._parts: dict[tuple[int, ...], tuple[Rows, tuple[str, ...], tuple[Bound, ...]]] = {}
        self._bounds = list(
            zip(
                self.lo.tolist(), self.hi.tolist(), (BRAKE_SHARE * self.accel).tolist(), strict=True
            )
        )
        #: Per joint, the whole acceleration the braking share is of (for :meth:`push`).
        self._full = [a / BRAKE_SHARE for _, _, a in self._bounds]
        #: The limits on the tip whose walls a joint's braking may drive it into.
        self.walls: tuple[TipWall, ...] = ()
        self._least_far: dict[float, list[float]] = {}  # by Δt: see constraint
        #: By Δt: what :meth:`constraint` reads of each joint (:meth:`_joints_for`).
        self._joints: dict[float, list[tuple[float, float, float, float, float, float]]] = {}

    def set_walls(self, walls: Sequence[TipWall]) -> None:
        """The limits on the tip (floor, box, keep-out) whose walls the joints' braking
        for their stops may drive the tip into."""
        self.walls = tuple(walls)
        self._joints.clear()  # (what it reads of each joint depends on the walls)

    def constraint(self, ctx: StepContext) -> Constraint | None:
        """Rows only for the ends whose braking speed is under the joint's rate limit
        (further away, the rate limit is the tighter bound)."""
        dt = ctx.dt
        joints = self._joints.get(dt) or self._joints_for(dt)
        rows: list[int] = []
        h: list[float] = []
        n = len(self.names)
        walls = bool(self.walls)
        for i, (v, r, (lo, hi, a, m, far_i, wide_i)) in enumerate(
            zip(ctx.q, ctx.rate, joints)  # noqa: B905 (per joint)
        ):
            # (moving toward an end near a wall, it brakes at :meth:`_toward`'s)
            if hi - v < (wide_i if r > 0.0 else far_i):
                toward = self._toward(ctx, i, hi - v) if r > 0.0 and walls else a
                up = braking_speed(hi - v, toward, dt)
                if up < m:
                    rows.append(i)
                    h.append(dt * up)
            if v - lo < (wide_i if r < 0.0 else far_i):
                toward = self._toward(ctx, n + i, v - lo) if r < 0.0 and walls else a
                down = braking_speed(v - lo, toward, dt)
                if down < m:
                    rows.append(n + i)
                    h.append(dt * down)
        if not rows:
            return None
        pattern = tuple(rows)
        parts = self._parts.get(pattern)
        if parts is None:  # (the rows' G, keys and sides: a few patterns recur)
            g, keys, sides = self._g, self._keys, self._sides
            parts = self._parts[pattern] = (
                tuple([g[r] for r in rows]),
                tuple([keys[r] for r in rows]),
                tuple([sides[r] for r in rows]),
            )
        return tuple_new(Constraint, (parts[0], tuple(h), parts[1], parts[2]))

    def push(self, q: Sequence[float], g: Sequence[float], dt: float) -> float:
        """How fast the joints at pose ``q`` (rad) can turn down the speed g·q̇ toward a
        wall whose row is g·Δq ≤ h, per s: Σ|gᵢ|·aᵢ, each joint's share cut in
        proportion to its room within the braking zone of the stop that turn drives
        it toward (none on that stop: a joint resting on or braking for its stop has
        no acceleration toward it to give)."""
        total = 0.0
        far = self._far.get(dt) or self._far_for(dt)
        rows = zip(g, q, self._bounds, self._full, far)  # noqa: B905 (per joint)
        for gi, v, (lo, hi, _), full, far_i in rows:
            if gi == 0.0:
                continue
            room = (v - lo) if gi > 0.0 else (hi - v)
            share = 1.0 if room >= far_i else max(0.0, room) / far_i
            total += abs(gi) * full * share
        return total

    def _toward(self, ctx: StepContext, row: int, distance: float) -> float:
        """The deceleration the end of ``row`` brakes at with the joint moving toward it
        and walls to mind: :func:`stop_accel`'s."""
        full = self._full[row % len(self.names)]
        # (row's G is n of n·q̇, the joint's speed toward its end)
        return stop_accel(ctx, self._g[row], full, self._full, self.walls, distance)

    def _joints_for(self, dt: float) -> list[tuple[float, float, float, float, float, float]]:
        """Per joint: its range (lo, hi), its braking share of deceleration, its rate
        limit, the distance from an end beyond which its braking speed is over that
        limit, and the same braking at the least deceleration :func:`stop_accel` gives
        (of a joint moving toward the end near a wall; where there are walls)."""
        far = self._far_for(dt)
        wide = self._least_far_for(dt) if self.walls else far
        joints = self._joints[dt] = [
            (lo, hi, a, m, far_i, wide_i)
            for (lo, hi, a), m, far_i, wide_i in zip(
                self._bounds, self.max_rate, far, wide, strict=True
            )
        ]
        return joints

    def _least_far_for(self, dt: float) -> list[float]:
        """Per joint, the distance from a stop beyond which its braking speed at the least
        deceleration :func:`stop_accel` gives is over its rate limit."""
        far = self._least_far.get(dt)
        if far is None:
            far = self._least_far[dt] = [
                braking_distance(m, PUSH_FLOOR * a, dt)
                for m, (_, _, a) in zip(self.max_rate, self._bounds, strict=True)
            ]
        return far

    def _far_for(self, dt: float) -> list[float]:
        """Per joint, the distance from a stop beyond which its braking speed is over
        its rate limit (it has no rows there)."""
        far = self._far.get(dt)
        if far is None:
            far = self._far[dt] = [
                braking_distance(m, a, dt)
                for m, (_, _, a) in zip(self.max_rate, self._bounds, strict=True)
            ]
        return far

    def excess(self, model: ArmModel, q: Floats, p: Floats) -> float:
        return float(np.max(np.maximum(q - self.hi, self.lo - q)))

    def excess_many(self, model: ArmModel, q: Array, p: Array) -> Array:
        return np.max(np.maximum(q - self.hi, self.lo - q), axis=1)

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
        caps = np.full(len(q), np.inf)
        for i, (lo, hi, a) in enumerate(self._bounds):
            caps = np.minimum(caps, range_approach_caps(q[:, i], dq[:, i], lo, hi, share * a, dt))
        return caps

    def breach_key(self, model: ArmModel, q: Array) -> str:
        over = q - self.hi
        under = self.lo - q
        i = int(np.argmax(np.maximum(over, under)))
        return self._max[i] if over[i] > under[i] else self._min[i]

    def describe(self, model: ArmModel, q: Array) -> str | None:
        words = []
        for i, name in enumerate(self.names):
            v = float(q[i])
            if v > self.hi[i] + TOL:
                words.append(
                    f"{name} = {math.degrees(v):.2f}° is above {self._max[i]} = "
                    f"{math.degrees(self.hi[i]):.2f}°"
                )
            elif v < self.lo[i] - TOL:
                words.append(
                    f"{name} = {math.degrees(v):.2f}° is below {self._min[i]} = "
                    f"{math.degrees(self.lo[i]):.2f}°"
                )
        return "; ".join(words) or None
