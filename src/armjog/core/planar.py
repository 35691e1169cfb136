r"""The planar pair as an :class:`~armjog.core.model.ArmModel`: q = (α, β), p = (x, y).

A thin view of :class:`~armjog.core.kinematics.TwoLinkArm` on joint vectors, for the
controller, the limits and the planner. Floats only, no input checks: the hot path's
inputs are the controller's own (the public, checked API is :class:`TwoLinkArm`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from armjog.core._rates import damped
from armjog.core.kinematics import STATUS_OK, TwoLinkArm
from armjog.core.model import BRANCH_EPS, Floats, Vector

TAU = 2.0 * math.pi

_sin, _cos, _atan2, _acos, _copysign = math.sin, math.cos, math.atan2, math.acos, math.copysign
_INF = math.inf
_hypot = math.hypot


def unwrap_near(angle: float, reference: float) -> float:
    """``angle`` plus the multiple of 2π that brings it closest to ``reference``."""
    return angle + TAU * round((reference - angle) / TAU)


def _finite_floats(alpha: object, beta: object, vx: object, vy: object) -> bool:
    """Whether all four are finite plain floats: the written-out rates' domain (anything
    else goes to the core, which checks it and says what is wrong)."""
    return (
        type(alpha) is float
        and type(beta) is float
        and type(vx) is float
        and type(vy) is float
        and alpha * 0.0 + beta * 0.0 + vx * 0.0 + vy * 0.0 == 0.0  # NaN unless all finite
    )


class PlanarModel:
    """The two-link arm in its plane, x forward, y up (m); joints in the arm file's
    elbow convention (``absolute``: β from the horizontal; ``relative``: β from link 1).

    Args:
        arm: The arm's geometry and convention.
        joint_names: The names of the two joints in the arm file, in order.
    """

    task_names: tuple[str, ...] = ("x", "y")
    tip_axes: tuple[int, ...] = (0, 1)
    up_axis = 1

    def __init__(self, arm: TwoLinkArm, joint_names: tuple[str, ...] = ("alpha", "beta")) -> None:
        self.arm = arm
        self.joint_names: tuple[str, ...] = joint_names
        self.l1, self.l2 = arm.l1, arm.l2
        self.relative = arm.elbow == "relative"
        self.reach = arm.reach
        self.inner_reach = arm.inner_reach
        self.pair: tuple[float, float] = (arm.l1, arm.l2)
        self.pair_angle = np.array((0.0, 1.0) if self.relative else (-1.0, 1.0))
        # What the written-out inverse reads, in one attribute: the reach, TwoLinkArm's
        # own constants, the lengths and whether there is no inverse (a link ratio
        # beyond 1e308).
        unit, a, b, a2, b2, two_ab, relative = arm._inv
        self._fast_inverse = (
            self.reach,
            self.inner_reach,
            unit,
            a2,
            b2,
            two_ab,
            relative,
            self.l1,
            self.l2,
            a * b == 0.0,
        )

    # ------------------------------------------------------------------ positions
    def beta_abs(self, q: Floats) -> float:
        """Link 2's angle from the horizontal, rad."""
        return float(q[0] + q[1]) if self.relative else float(q[1])

    def forward(self, q: Vector) -> Vector:
        """(x, y) = (ℓ1 cos α + ℓ2 cos β_abs, ℓ1 sin α + ℓ2 sin β_abs), m."""
        return np.array(self.forward_floats(q.tolist()))

    def forward_floats(self, q: Sequence[float]) -> tuple[float, float]:
        """:meth:`forward` on plain floats."""
        a, b = q
        if self.relative:
            b = a + b
        return (
            self.l1 * math.cos(a) + self.l2 * math.cos(b),
            self.l1 * math.sin(a) + self.l2 * math.sin(b),
        )

    def jacobian(self, q: Vector) -> Vector:
        """∂(x, y)/∂(α, β): [[−ℓ1 sin α, −ℓ2 sin β], [ℓ1 cos α, ℓ2 cos β]] (absolute),
        times [[1, 0], [1, 1]] for a relative elbow."""
        return np.array(self.jacobian_floats(q.tolist()))

    def jacobian_floats(self, q: Sequence[float]) -> tuple[tuple[float, float], ...]:
        """:meth:`jacobian` on plain floats, by rows."""
        a, b = q
        if self.relative:
            b = a + b
        j01, j11 = -self.l2 * math.sin(b), self.l2 * math.cos(b)
        j00, j10 = -self.l1 * math.sin(a), self.l1 * math.cos(a)
        if self.relative:
            j00, j10 = j00 + j01, j10 + j11
        return ((j00, j01), (j10, j11))

    def singularity(self, q: Floats) -> float:
        """|sin(β_abs − α)|: 0 with the links in line (stretched or folded)."""
        a = q[0]
        return abs(math.sin((a + q[1] if self.relative else q[1]) - a))

    def rates(self, q: Vector, v: Vector) -> tuple[Vector, bool]:
        """Joint rates for tip velocity v (m/s) by the core's map (exact, or damped in
        the singular band), and whether the pose is in the band."""
        rates, banded = self.rates_floats(q.tolist(), v.tolist())
        return np.array(rates), banded

    def rates_floats(
        self, q: Sequence[float], v: Sequence[float]
    ) -> tuple[tuple[float, float], bool]:
        """:meth:`rates` on plain floats: :meth:`TwoLinkArm.joint_rates
        <armjog.core.kinematics.TwoLinkArm.joint_rates>`' scalar path written out (the
        same operations; anything else, a non-finite number say, goes to it)."""
        alpha, beta, vx, vy = q[0], q[1], v[0], v[1]
        if _finite_floats(alpha, beta, vx, vy):
            l1, l2, band, relative, damp = self.arm._fast
            b = alpha + beta if relative else beta
            if -_INF < b < _INF:  # (α + β_rel overflowed: the core reduces the angles)
                sa, ca, sb, cb = _sin(alpha), _cos(alpha), _sin(b), _cos(b)
                sd = sb * ca - cb * sa  # sin(β − α)
                if sd >= band or sd <= -band:
                    ar = (cb * vx + sb * vy) / (l1 * sd)
                    br = -(ca * vx + sa * vy) / (l2 * sd)
                    return ((ar, br - ar) if relative else (ar, br)), False
                ar, br = damped(damp, sa, ca, sb, cb, sd, vx, vy)
                return ((ar, br - ar) if relative else (ar, br)), True
        r = self.arm.joint_rates(alpha, beta, vx, vy)
        return (r.alpha_rate, r.beta_rate), r.status != STATUS_OK

    def rates_banded(self, q: Sequence[float], v: Sequence[float]) -> bool:
        """Whether :meth:`rates_floats` says the pose is in the singular band (without
        working out the rates)."""
        alpha, beta, vx, vy = q[0], q[1], v[0], v[1]
        if _finite_floats(alpha, beta, vx, vy):
            _, _, band, relative, _ = self.arm._fast
            b = alpha + beta if relative else beta
            if -_INF < b < _INF:
                sd = _sin(b) * _cos(alpha) - _cos(b) * _sin(alpha)
                return not (sd >= band or sd <= -band)
        return self.rates_floats(q, v)[1]

    # ------------------------------------------------------------------ branches
    def branch(self, q: Floats) -> float:
        """The sign of sin(β_abs − α), or 0 within BRANCH_EPS of a straight pose."""
        a = q[0]
        s = math.sin((a + q[1] if self.relative else q[1]) - a)  # sin(β_abs − α)
        if abs(s) < BRANCH_EPS:
            return 0.0
        return 1.0 if s > 0.0 else -1.0

    def preferred_branch(self, p: Floats, preference: str) -> float:
        """The branch that puts the elbow ``"up"`` or ``"down"`` of the base-to-tip line.

        The elbow is counter-clockwise of that line iff sin(β − α) < 0; "up" is above
        it: counter-clockwise when reaching toward +x, clockwise toward −x, and toward
        +x when reaching straight up.
        """
        phi = math.atan2(float(p[1]), float(p[0]))
        c = math.cos(phi)
        up = -1.0 if c > 1e-9 else 1.0 if c < -1e-9 else (1.0 if math.sin(phi) > 0 else -1.0)
        return up if preference == "up" else -up

    # ------------------------------------------------------------------ inverse
    def project_reach(self, p: Vector) -> Vector:
        """The nearest point of the annulus |ℓ1 − ℓ2| ≤ r ≤ ℓ1 + ℓ2 (p itself inside)."""
        x, y = p.tolist()
        nx, ny = self.project_reach_floats((x, y))
        return p if nx == x and ny == y else np.array((nx, ny))

    def project_reach_floats(self, p: Sequence[float]) -> tuple[float, ...]:
        """:meth:`project_reach` on plain floats (``p`` itself, as a tuple, inside)."""
        x, y = p
        r = math.hypot(x, y)
        if r > self.reach:
            return x * self.reach / r, y * self.reach / r
        if r <= self.inner_reach:
            if r == 0.0:
                return self.inner_reach, 0.0
            return x * self.inner_reach / r, y * self.inner_reach / r
        return x, y

    def inverse(self, p: Vector, branch: float, near: Vector) -> Vector:
        """(α, β) putting the tip at p on elbow branch ``branch`` (the sign of
        sin(β_abs − α)), each angle unwrapped to lie closest to ``near``; a p outside
        the annulus is taken at its nearest point of it (:meth:`project_reach`)."""
        return np.array(self.inverse_floats(p.tolist(), branch, near.tolist()))

    def inverse_floats(
        self, p: Sequence[float], branch: float, near: Sequence[float]
    ) -> tuple[float, float]:
        """:meth:`inverse` on plain floats: :meth:`project_reach_floats`, then
        :meth:`TwoLinkArm.inverse <armjog.core.kinematics.TwoLinkArm.inverse>` (its
        arithmetic written out here, in a tick's most frequent call), then unwrapped."""
        reach, inner, unit, a2, b2, two_ab, relative, l1, l2, no_inverse = self._fast_inverse
        x, y = p
        r = _hypot(x, y)
        if r > reach:
            x, y = x * reach / r, y * reach / r
        elif r <= inner:
            x, y = (x * inner / r, y * inner / r) if r != 0.0 else (inner, 0.0)
        sign = branch if branch != 0.0 else -1.0
        xs, ys = x / unit, y / unit
        # (2.0, out of range, for links whose ratio is beyond 1e308: no inverse)
        cos_d = 2.0 if no_inverse else (xs * xs + ys * ys - a2 - b2) / two_ab
        if not -1.0 - 1e-12 <= cos_d <= 1.0 + 1e-12:
            alpha, beta = self.arm.inverse(x, y, sign)  # (it raises, saying why)
        else:
            d = _copysign(_acos(1.0 if cos_d > 1.0 else -1.0 if cos_d < -1.0 else cos_d), sign)
            alpha = _atan2(y, x) - _atan2(l2 * _sin(d), l1 + l2 * _cos(d))
            beta = (alpha + d) - alpha if relative else alpha + d
        a0, b0 = near
        return (
            alpha + TAU * round((a0 - alpha) / TAU),
            beta + TAU * round((b0 - beta) / TAU),
        )

    def inverse_many(self, p: NDArray[np.float64], branch: float) -> NDArray[np.float64]:
        """:meth:`inverse` of many points at once, p of shape (n, 2): (α, β) per row on
        branch ``branch`` (0 taken as −1), α in (−π, π] and not unwrapped; a row of NaN
        for a point outside the annulus (this one does not project)."""
        x, y = p[:, 0], p[:, 1]
        l1, l2 = self.l1, self.l2
        cos_d = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        inside = np.abs(cos_d) <= 1.0 + 1e-12
        d = math.copysign(1.0, branch if branch != 0.0 else -1.0) * np.arccos(
            np.clip(cos_d, -1.0, 1.0)
        )
        alpha = np.arctan2(y, x) - np.arctan2(l2 * np.sin(d), l1 + l2 * np.cos(d))
        q = np.stack((alpha, d if self.relative else alpha + d), axis=-1)
        q[~inside] = np.nan
        return q
