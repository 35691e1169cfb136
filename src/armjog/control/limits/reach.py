r"""The pair's reach: the elbow stays on its branch, between stretched and folded.

The pair's end (the wrist point, or the tip of a planar arm) is within
|ℓ1 − ℓ2| ≤ r ≤ ℓ1 + ℓ2 of the shoulder axis, r² = ℓ1² + ℓ2² + 2ℓ1ℓ2·cos d, with
d = β_abs − α the angle between the links (``model.pair_angle``·q). The ends of that
range are the stretched pose (d = 0) and the folded one (d = ±π), where the tick's
elbow branch s (the sign of sin d) ends. So the limit is, in joint space,
0 ≤ s·d ≤ π (s·d taken in (−π, π]), braking at :data:`BRAKE_SHARE` of the pair's joint
acceleration, as every position limit does: the elbow arrives at the straight pose at
rest, and the tip slides along the reach circle instead of stopping dead on it. (An
absolute elbow's d = β − α turns by both joints, so a joint braking for its own stop
may drive d toward an end: β braking for its lower stop while the folded arm turns
toward it. At the pair's whole acceleration the other joint would then have to
give the reach's deceleration and undo β's, 1.5 times its own.) Linear in q, so its
rows are exact.
"""

from __future__ import annotations

import math

import numpy as np

from armjog.control.limits.limit import (
    BRAKE_SHARE,
    Array,
    Constraint,
    Limit,
    Rows,
    StepContext,
    Vec,
    braking_distance,
    braking_speed,
    dot,
    range_approach_caps,
    tuple_new,
)
from armjog.core.model import ArmModel

_TAU = 2.0 * math.pi


class Reach(Limit):
    """0 ≤ s·d ≤ π for the tick's branch s, braking at ``accel`` rad/s².

    ``max_rate``: the joints' rate limits (rad/s, joint order), when a
    :class:`~armjog.control.limits.JointRate` row bounds every step: then an end whose
    braking speed is over the fastest the joints can turn d, Σ|cᵢ|·max_rateᵢ, gives no
    row (it cannot bind)."""

    key = "reach"
    _keys = (key,)  # (a row's)
    _keys2 = (key, key)  # (both rows')

    def __init__(self, accel: float, max_rate: Array | None = None) -> None:
        self.accel = accel
        self._brake = BRAKE_SHARE * accel
        #: By branch: the rows' G (to the straight end, to the folded), and each alone.
        self._g: dict[float, tuple[Rows, Rows, Rows]] = {}
        self._c: Vec | None = None  # the model's pair_angle
        self._max_rate = None if max_rate is None else np.asarray(max_rate, dtype=float)
        #: By Δt: the distance to an end from which on its row cannot bind.
        self._far: dict[float, float] = {}

    def constraint(self, ctx: StepContext) -> Constraint | None:
        c = self._c
        if c is None:
            c = self._c = tuple(ctx.model.pair_angle.tolist())
        s = ctx.branch
        rows = self._g.get(s)
        if rows is None:
            g = (tuple(-s * x for x in c), tuple(s * x for x in c))
            rows = self._g[s] = (g, g[:1], g[1:])
        both, straight, folded = rows
        sd = math.remainder(s * dot(c, ctx.q), _TAU)  # s·d in [−π, π]
        if sd < 0.0:  # a hair on the other side of a straight or folded pose: on its end
            sd = math.pi if sd < -0.5 * math.pi else 0.0
        dt = ctx.dt
        far = self._far.get(dt)
        if far is None:
            far = self._far[dt] = self._far_from_ends(c, dt)
        if sd < far and math.pi - sd < far:
            to_straight = dt * braking_speed(sd, self._brake, dt)
            to_folded = dt * braking_speed(math.pi - sd, self._brake, dt)
            return tuple_new(Constraint, (both, (to_straight, to_folded), self._keys2, None))
        if sd < far:
            h = dt * braking_speed(sd, self._brake, dt)
            return tuple_new(Constraint, (straight, (h,), self._keys, None))
        if math.pi - sd < far:
            h = dt * braking_speed(math.pi - sd, self._brake, dt)
            return tuple_new(Constraint, (folded, (h,), self._keys, None))
        return None

    def _far_from_ends(self, c: Vec, dt: float) -> float:
        """The distance (rad of d) from an end beyond which its braking speed is over
        Σ|cᵢ|·max_rateᵢ (with a margin of 1e-6 of it): no step the rate rows allow
        reaches the row's bound (inf: always a row)."""
        if self._max_rate is None:
            return math.inf
        fastest = float(np.abs(np.asarray(c)) @ self._max_rate)
        if not math.isfinite(fastest) or fastest <= 0.0:
            return math.inf
        return braking_distance(fastest * (1.0 + 1e-6), self._brake, dt)

    def approach_caps(
        self, model: ArmModel, q: Array, p: Array, dq: Array, dp: Array, dt: float, share: float
    ) -> Array:
        d = q @ model.pair_angle
        s = np.where(np.sin(d) < 0.0, -1.0, 1.0)  # each pose's branch
        sd = np.remainder(s * d + math.pi, 2.0 * math.pi) - math.pi
        sd = np.where(sd < 0.0, np.where(sd < -0.5 * math.pi, math.pi, 0.0), sd)
        rate = s * (dq @ model.pair_angle)
        return range_approach_caps(sd, rate, 0.0, math.pi, share * self._brake, dt)
