r"""Speed profiles along a path: as fast as every limit allows, rest to rest.

A path is sampled at parameters s_0 < … < s_{n−1} (arc length in m for Cartesian runs,
a joint-space parameter for joint runs). Each coordinate c (the tip's x, y[, z], and each
joint angle) is a function c(s) with derivatives c′ and c″ along the path. Moving with
ṡ and s̈ (write x = ṡ², u = s̈), its velocity and acceleration are

    ċ = c′ ṡ,        c̈ = c′ u + c″ x.

The limits — tip speed v_max, tip acceleration A, joint rates ω_i, joint accelerations
a_i — are met with margins (:data:`RATE_MARGIN`, :data:`ACCEL_MARGIN`) by splitting
each acceleration budget in half between the two terms of c̈:

    x ≤ v_max² / |p′|²,   x ≤ (m_r ω_i / c′_i)²,        (speed caps)
    x ≤ (A/2) / |p″|,     x ≤ (m_a a_i / 2) / |c″_i|,   (curvature caps)
    |u| ≤ (A/2) / |p′|,   |u| ≤ (m_a a_i / 2) / |c′_i|. (acceleration bound u_max)

Then |c̈_i| ≤ |c′_i||u| + |c″_i| x ≤ m_a a_i holds everywhere. With u constant over
each cell, x_{k+1} − x_k = 2 u_k h_k: a forward pass from x_0 = 0 (accelerate) and a
backward pass from x_{n−1} = 0 (brake) give the fastest profile under the caps, both in
closed form with a running minimum::

    x_k ← C_k + min_{j ≤ k} (cap_j − C_j),   C_k = Σ_{j<k} 2 u_j h_j     (forward)

and the same from the other end. The result is trapezoidal on a straight line (ramp up
at the acceleration bound, cruise at v_max, ramp down) and slows wherever the joints
would otherwise need more than they have: near a singularity, near a joint limit, in a
tight curve. Time over a cell is 2h/(ṡ_k + ṡ_{k+1}); within it s(τ) = s_k + ṡ_k τ + ½u_k τ².
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from armjog.errors import PathError

Array = NDArray[np.float64]

#: Planned joint rates stay within this fraction of the limits.
RATE_MARGIN = 0.9

#: Planned joint and tip accelerations stay within this fraction of the limits.
ACCEL_MARGIN = 0.8


@dataclass(frozen=True)
class Limits:
    """What a profile must respect (SI units; one entry per joint in the tuples)."""

    #: Largest tip speed, m/s.
    tip_speed_mps: float
    #: Largest tip acceleration, m/s².
    tip_accel_mps2: float
    #: Joint rate limits, rad/s.
    joint_rate_rad_s: tuple[float, ...]
    #: Joint acceleration limits, rad/s².
    joint_accel_rad_s2: tuple[float, ...]


class Profile:
    """A rest-to-rest speed profile along sampled parameters, and its time law.

    Args:
        s: Path parameters of the samples, strictly increasing, shape (n,), n ≥ 3.
        tip: Tip positions at the samples, shape (n, 2) or (n, 3), m.
        joints: Joint angles at the samples, shape (n, k), rad.
        limits: The limits to respect.
        speed_cap: The largest ṡ at each sample, shape (n,), or None (the position
            limits' braking speeds, which the planner works out from the limits).

    Raises:
        PathError: if some interior sample needs zero speed (a joint would need an
            infinite rate there), so the move could never pass it.
    """

    def __init__(
        self,
        s: Array,
        tip: Array,
        joints: Array,
        limits: Limits,
        speed_cap: Array | None = None,
    ) -> None:
        s = np.asarray(s, dtype=float)
        if s.ndim != 1 or len(s) < 3 or np.any(np.diff(s) <= 0.0):
            raise ValueError("a profile needs at least 3 strictly increasing parameters")
        self.s = s
        dp = np.gradient(tip, s, axis=0, edge_order=2)
        ddp = np.gradient(dp, s, axis=0, edge_order=2)
        dq = np.gradient(joints, s, axis=0, edge_order=2)
        ddq = np.gradient(dq, s, axis=0, edge_order=2)
        self.tip_gain = np.linalg.norm(dp, axis=1)  # |p′|: tip speed per unit ṡ
        self.joint_gain = dq  # c′_i: joint rate per unit ṡ

        with np.errstate(divide="ignore", invalid="ignore"):
            half_a = 0.5 * limits.tip_accel_mps2 * ACCEL_MARGIN
            cap = np.minimum(
                limits.tip_speed_mps**2 / self.tip_gain**2,
                half_a / np.linalg.norm(ddp, axis=1),
            )
            u_max = half_a / self.tip_gain
            for i, (w, a) in enumerate(
                zip(limits.joint_rate_rad_s, limits.joint_accel_rad_s2, strict=True)
            ):
                ha = 0.5 * a * ACCEL_MARGIN
                cap = np.minimum(cap, (RATE_MARGIN * w / dq[:, i]) ** 2)
                cap = np.minimum(cap, ha / np.abs(ddq[:, i]))
                u_max = np.minimum(u_max, ha / np.abs(dq[:, i]))
            if speed_cap is not None:
                cap = np.minimum(cap, np.square(speed_cap))
        cap = np.nan_to_num(cap, nan=0.0, posinf=1e300)
        u_max = np.nan_to_num(u_max, nan=0.0, posinf=1e300)
        cap[0] = cap[-1] = 0.0
        self.cap = cap

        h = np.diff(s)
        u_cell = np.minimum(u_max[:-1], u_max[1:])
        step = 2.0 * u_cell * h  # largest change of x over each cell
        c_fwd = np.concatenate([[0.0], np.cumsum(step)])
        x = c_fwd + np.minimum.accumulate(cap - c_fwd)
        c_bwd = np.concatenate([np.cumsum(step[::-1])[::-1], [0.0]])
        x = c_bwd + np.minimum.accumulate((x - c_bwd)[::-1])[::-1]
        x = np.maximum(x, 0.0)
        x[0] = x[-1] = 0.0
        v = np.sqrt(x)
        pair = v[:-1] + v[1:]
        if np.any(pair <= 0.0):
            k = int(np.argmax(pair <= 0.0))
            raise PathError(
                f"the path needs zero speed near parameter {s[k]:.6g} (sample {k} of {len(s)}): "
                "a joint would need an infinite rate there (a singularity or a corner); "
                "move the path away from it",
                where=f"parameter {s[k]:.6g}",
            )
        dt = 2.0 * h / pair
        self.v = v  # ṡ at the samples
        self.accel = (x[1:] - x[:-1]) / (2.0 * h)  # s̈ over each cell
        self.t = np.concatenate([[0.0], np.cumsum(dt)])
        self.duration_s = float(self.t[-1])
        self._t_list = self.t.tolist()
        self._s_list = s.tolist()
        self._v_list = v.tolist()
        self._a_list = self.accel.tolist()

    def param_at(self, t_s: float) -> float:
        """The path parameter at time ``t_s`` (clamped to [0, duration])."""
        if t_s <= 0.0:
            return self._s_list[0]
        if t_s >= self.duration_s:
            return self._s_list[-1]
        k = bisect.bisect_right(self._t_list, t_s) - 1
        tau = t_s - self._t_list[k]
        s = self._s_list[k] + self._v_list[k] * tau + 0.5 * self._a_list[k] * tau * tau
        return min(max(s, self._s_list[k]), self._s_list[k + 1])

    def speeds_at_samples(self) -> Array:
        """Tip speed |p′|·ṡ at each sample, m/s."""
        return np.asarray(self.tip_gain * self.v)

    def peak_joint_rate(self) -> Array:
        """Largest |ċ_i| over the samples, rad/s, per joint."""
        return np.asarray(np.max(np.abs(self.joint_gain * self.v[:, None]), axis=0))


class TimeLaw(Protocol):
    """What a plan needs of a profile: its duration and the parameter at a time."""

    duration_s: float

    def param_at(self, t_s: float) -> float: ...

    def speeds_at_samples(self) -> Array: ...

    def peak_joint_rate(self) -> Array: ...


class Dwell:
    """Standing still for ``duration_s`` (same interface as :class:`Profile`)."""

    def __init__(self, duration_s: float) -> None:
        self.duration_s = float(duration_s)
        self.s = np.zeros(2)

    def param_at(self, t_s: float) -> float:
        return 0.0

    def speeds_at_samples(self) -> Array:
        return np.zeros(2)

    def peak_joint_rate(self) -> Array:
        return np.zeros(2)
