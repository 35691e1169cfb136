r"""Velocity kinematics of a planar two-link arm.

Conventions (see the README figure):

* ``elbow="absolute"`` (the paper's): α and β are the angles of link 1 and link 2 from
  the horizontal x axis, counter-clockwise positive, in radians.
* ``elbow="relative"`` (the usual serial convention): the second angle is the elbow
  joint's own angle, β_rel = β_abs − α.

Forward kinematics (the paper's eq. 1), with absolute angles::

    x = ℓ1 cos α + ℓ2 cos β
    y = ℓ1 sin α + ℓ2 sin β

Its Jacobian (eq. 3) and determinant::

    J = [[-ℓ1 sin α, -ℓ2 sin β],
         [ ℓ1 cos α,  ℓ2 cos β]]        det J = ℓ1 ℓ2 sin(β − α)

so the arm is singular only where β − α = kπ (stretched straight or folded back);
sin α = 0 is not special. Away from that, the exact inverse is::

    dα/dt =  (cos β · vx + sin β · vy) / (ℓ1 sin(β − α))
    dβ/dt = −(cos α · vx + sin α · vy) / (ℓ2 sin(β − α))

which equals the paper's eq. (7) (with its ``dx/dy`` read as ``dx/dt``) wherever
eq. (7) is defined, and is also defined at sin α = 0.

Inside the damping band |sin(β − α)| < ``singular_band`` the rates come from
*selectively damped* least squares: with JᵀJ = σ1² P1 + σ2² P2 (P1, P2 the projectors on
its eigenvectors, σ1 ≥ σ2),

    ω = P1 Jᵀv / σ1²  +  P2 Jᵀv / (σ2² + λ²),     λ² = σb² (1 − (w / w_b)²)

where w = |sin(β − α)|, w_b is the band and σb is σ2 at the band's edge. Only the weak
direction (along the links) is damped: the strong one (perpendicular to the links) is
produced exactly, even at the singularity itself. λ² is 0 at the band's edge, so rates
are continuous in the angles, and σ2² + λ² ≥ σb² min(1, σ1b²/σ1²) > 0 (σ1b is σ1 at the
edge), so they stay bounded.

:func:`armjog.core._rates.damped` evaluates this in a form that stays accurate for any
pair of lengths. In the frame of the longer link (length L; the other has length ρL,
ρ ≤ 1, at angle d from it; s = sin d, c = cos d; (v_n, v_t) the velocity along and across
the longer link) nothing squares a length::

    σ1²/L² = (1 + ρ²)/2 + √(((1 − ρ²)/2)² + ρ²c²)      σ2²/L² = ρ²s² / (σ1²/L²)
    e1 = (m, ρc),  e2 = (ρc, −m),  m = 1 − σ2²/L²      (eigenvectors of JᵀJ)
    e1·Jᵀv = L (m v_t + ρ²c (c v_t − s v_n))          e2·Jᵀv = ρL (m s v_n + c v_t σ2²/L²)

so the weak term is exactly 0 at s = 0 and nothing divides by a vanishing σ2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from armjog.core._rates import SINGULAR_EPS, damped
from armjog.core._validate import (
    as_float_arrays,
    check_length,
    check_max_rate,
    check_max_rate_pair,
)
from armjog.errors import InputError

Elbow = Literal["absolute", "relative"]

#: ``status`` values, by code. "ok": the exact inverse was used, the request is met.
#: "near_singular": inside the damping band; the request's component along the links is
#: attenuated (``achieved_vx``/``achieved_vy`` say what the rates really produce).
#: "singular": at the singularity itself (|sin(β − α)| ≤ SINGULAR_EPS); the component
#: along the links cannot be produced at all and is dropped.
STATUSES: tuple[str, ...] = ("ok", "near_singular", "singular")
STATUS_OK, STATUS_NEAR_SINGULAR, STATUS_SINGULAR = STATUSES


#: Default half-width of the damping band, in |sin(β − α)| (about 2.9 degrees).
DEFAULT_SINGULAR_BAND = 0.05


class JointRates(NamedTuple):
    """Joint rates for one state (floats in, floats out).

    Attributes:
        alpha_rate: dα/dt in rad/s.
        beta_rate: dβ/dt in rad/s, in the arm's elbow convention.
        status: One of :data:`STATUSES`.
        scale: Factor in (0, 1] applied to both rates to respect ``max_rate``; 1.0 if none.
        achieved_vx: x velocity of the tip that the returned rates produce (length/s).
        achieved_vy: y velocity of the tip that the returned rates produce (length/s).
    """

    alpha_rate: float
    beta_rate: float
    status: str
    scale: float
    achieved_vx: float
    achieved_vy: float


@dataclass(frozen=True, eq=False)
class JointRatesArray:
    """Joint rates for arrays of states; the same attributes as :class:`JointRates`.

    ``status`` is built on first access from ``status_code`` (an index into
    :data:`STATUSES`, one uint8 per element), so the batch path does not pay for a
    string per element unless someone asks.
    """

    alpha_rate: NDArray[np.float64]
    beta_rate: NDArray[np.float64]
    status_code: NDArray[np.uint8]
    scale: NDArray[np.float64]
    achieved_vx: NDArray[np.float64]
    achieved_vy: NDArray[np.float64]

    @cached_property
    def status(self) -> NDArray[np.str_]:
        """One status string per element (see :data:`STATUSES`)."""
        return np.asarray(STATUSES)[self.status_code]


_SCALARS = (float, int)


def _finite_numbers(alpha: Any, beta: Any) -> bool:
    """True if both are Python numbers (float or int) and finite: the scalar fast path.

    Anything else goes to the array path, which converts, checks and names what is bad.
    """
    return (
        isinstance(alpha, _SCALARS)
        and isinstance(beta, _SCALARS)
        and alpha - alpha == 0.0  # NaN and ±inf give NaN
        and beta - beta == 0.0
    )


class TwoLinkArm:
    """A planar two-link arm: forward kinematics, Jacobian, and the velocity map.

    Args:
        l1: Length of link 1 (base to elbow), any unit; velocities are in that unit per s.
        l2: Length of link 2 (elbow to tip), same unit.
        elbow: ``"absolute"`` (both angles from the horizontal, the paper's convention) or
            ``"relative"`` (second angle measured from link 1).
        singular_band: Half-width of the damping band in |sin(β − α)|, in (0, 1).

    Example:
        >>> arm = TwoLinkArm(0.2, 0.15)
        >>> r = arm.joint_rates(math.radians(30), math.radians(75), 0.05, 0.0)
        >>> round(math.degrees(r.alpha_rate), 3), round(math.degrees(r.beta_rate), 3), r.status
        (5.243, -23.391, 'ok')
    """

    __slots__ = ("_band", "_damp", "_fast", "_inv", "elbow", "l1", "l2")

    def __init__(
        self,
        l1: float,
        l2: float,
        elbow: Elbow = "absolute",
        singular_band: float = DEFAULT_SINGULAR_BAND,
    ) -> None:
        self.l1 = check_length("l1", l1)
        self.l2 = check_length("l2", l2)
        if elbow not in ("absolute", "relative"):
            raise InputError(f"elbow must be 'absolute' or 'relative', got {elbow!r}", "elbow")
        self.elbow: Elbow = elbow
        try:
            band = float(singular_band)
        except (TypeError, ValueError):
            band = math.nan
        if not 0.0 < band < 1.0:
            raise InputError(
                "singular_band must be a number in (0, 1) (a value of |sin(β − α)|), "
                f"got {singular_band!r}",
                "singular_band",
            )
        self._band = band
        # Constants of _rates.damped, in the frame of the longer link: ρ = ℓ_short/ℓ_long,
        # (1 + ρ²)/2, (1 − ρ²)/2 and σ1²/ℓ_long² at the band's edge (where c² = 1 − band²).
        big1 = self.l1 >= self.l2
        l_big, l_small = (self.l1, self.l2) if big1 else (self.l2, self.l1)
        ratio = l_small / l_big
        half_sum = 0.5 * (1.0 + ratio * ratio)
        half_diff = 0.5 * (1.0 - ratio * ratio)
        s1sq_band = half_sum + math.sqrt(half_diff**2 + ratio * ratio * (1.0 - band * band))
        self._damp: tuple[bool, float, float, float, float, float, float, float] = (
            big1,
            l_big,
            l_small,
            ratio,
            half_sum,
            half_diff,
            band,
            s1sq_band,
        )
        # What the scalar path reads, in one attribute lookup.
        self._fast = (self.l1, self.l2, band, elbow == "relative", self._damp)
        # What inverse reads: the lengths in units of the longer link, their squares
        # and 2ab.
        unit = max(self.l1, self.l2)
        a, b = self.l1 / unit, self.l2 / unit
        self._inv = (unit, a, b, a * a, b * b, 2.0 * a * b, elbow == "relative")

    def __repr__(self) -> str:
        return (
            f"TwoLinkArm(l1={self.l1!r}, l2={self.l2!r}, elbow={self.elbow!r}, "
            f"singular_band={self._band!r})"
        )

    @property
    def singular_band(self) -> float:
        """Half-width of the damping band, in |sin(β − α)|."""
        return self._band

    @property
    def reach(self) -> float:
        """Largest distance of the tip from the base, ℓ1 + ℓ2."""
        return self.l1 + self.l2

    @property
    def inner_reach(self) -> float:
        """Smallest distance of the tip from the base, |ℓ1 − ℓ2|."""
        return abs(self.l1 - self.l2)

    # ------------------------------------------------------------------ conventions
    def to_absolute(self, alpha: Any, beta: Any) -> Any:
        """β in absolute form: β_abs = β (absolute) or α + β (relative)."""
        return beta if self.elbow == "absolute" else alpha + beta

    def from_absolute(self, alpha: Any, beta_abs: Any) -> Any:
        """β in this arm's convention, from the absolute angle of link 2."""
        return beta_abs if self.elbow == "absolute" else beta_abs - alpha

    # ------------------------------------------------------------------ positions
    def tip(self, alpha: Any, beta: Any) -> tuple[Any, Any]:
        """Tip position (x, y) = (ℓ1 cos α + ℓ2 cos β_abs, ℓ1 sin α + ℓ2 sin β_abs).

        Floats in give floats out; arrays broadcast.
        """
        if _finite_numbers(alpha, beta):
            b = self.to_absolute(alpha, beta)
            return (
                self.l1 * math.cos(alpha) + self.l2 * math.cos(b),
                self.l1 * math.sin(alpha) + self.l2 * math.sin(b),
            )
        a, b = as_float_arrays(alpha=alpha, beta=beta)
        b = self.to_absolute(a, b)
        return self.l1 * np.cos(a) + self.l2 * np.cos(b), self.l1 * np.sin(a) + self.l2 * np.sin(b)

    def elbow_point(self, alpha: Any) -> tuple[Any, Any]:
        """Position of the elbow joint, (ℓ1 cos α, ℓ1 sin α)."""
        if _finite_numbers(alpha, 0.0):
            return self.l1 * math.cos(alpha), self.l1 * math.sin(alpha)
        (a,) = as_float_arrays(alpha=alpha)
        return self.l1 * np.cos(a), self.l1 * np.sin(a)

    def jacobian(self, alpha: Any, beta: Any) -> NDArray[np.float64]:
        """∂(x, y)/∂(α, β) in this arm's convention; shape (..., 2, 2).

        Absolute: [[-ℓ1 sin α, -ℓ2 sin β], [ℓ1 cos α, ℓ2 cos β]]. Relative: the same
        times [[1, 0], [1, 1]], because β_abs = α + β_rel.
        """
        a, b = as_float_arrays(alpha=alpha, beta=beta)
        b = self.to_absolute(a, b)
        jac = np.empty((*a.shape, 2, 2))
        jac[..., 0, 0] = -self.l1 * np.sin(a)
        jac[..., 0, 1] = -self.l2 * np.sin(b)
        jac[..., 1, 0] = self.l1 * np.cos(a)
        jac[..., 1, 1] = self.l2 * np.cos(b)
        if self.elbow == "relative":
            jac[..., :, 0] += jac[..., :, 1]
        return jac

    def manipulability(self, alpha: Any, beta: Any) -> Any:
        """|sin(β_abs − α)| = |det J| / (ℓ1 ℓ2), in [0, 1]; 0 at a singularity."""
        if _finite_numbers(alpha, beta):
            return abs(math.sin(self.to_absolute(alpha, beta) - alpha))
        a, b = as_float_arrays(alpha=alpha, beta=beta)
        return np.abs(np.sin(self.to_absolute(a, b) - a))

    def inverse(self, x: float, y: float, elbow_sign: float = -1.0) -> tuple[float, float]:
        """Joint angles that put the tip at (x, y), in this arm's convention.

        With d = β_abs − α: cos d = (x² + y² − ℓ1² − ℓ2²) / (2 ℓ1 ℓ2), the sign of sin d
        is ``elbow_sign``, and α = atan2(y, x) − atan2(ℓ2 sin d, ℓ1 + ℓ2 cos d).
        ``elbow_sign=-1`` puts the elbow counter-clockwise of the base-to-tip line (above
        it when reaching toward +x).

        Raises:
            InputError: if (x, y) is outside the annulus |ℓ1 − ℓ2| ≤ r ≤ ℓ1 + ℓ2.
        """
        # in units of the longer link: no overflow
        unit, a, b, a2, b2, two_ab, relative = self._inv
        xs, ys = x / unit, y / unit
        if a * b == 0.0:
            raise InputError(
                f"the link lengths {self.l1!r} and {self.l2!r} differ by too much (a ratio "
                "beyond 1e308) for a position inverse",
                "l1, l2",
            )
        cos_d = (xs * xs + ys * ys - a2 - b2) / two_ab
        if not -1.0 - 1e-12 <= cos_d <= 1.0 + 1e-12:
            raise InputError(
                f"point ({x!r}, {y!r}) is out of reach: its distance from the base "
                f"{math.hypot(x, y):.6g} must be within "
                f"[{self.inner_reach:.6g}, {self.reach:.6g}]",
                "x, y",
            )
        d = math.copysign(
            math.acos(1.0 if cos_d > 1.0 else -1.0 if cos_d < -1.0 else cos_d), elbow_sign
        )
        l1, l2 = self.l1, self.l2
        alpha = math.atan2(y, x) - math.atan2(l2 * math.sin(d), l1 + l2 * math.cos(d))
        return alpha, (alpha + d) - alpha if relative else alpha + d

    # ------------------------------------------------------------------ velocities
    def joint_rates(self, alpha: Any, beta: Any, vx: Any, vy: Any, max_rate: Any = None) -> Any:
        """Joint rates (dα/dt, dβ/dt) that move the tip with velocity (vx, vy).

        Exact inverse of :meth:`jacobian` outside the damping band, selectively damped
        least squares inside it (see the module docstring). If ``max_rate`` (rad/s, one
        number or one per joint) is given and a joint would exceed it, both rates are
        multiplied by the same factor ``scale`` = min(1, min_i(max_rate_i / |rate_i|)), so
        the tip keeps its direction.

        For finite input the result is finite (never NaN) whenever the rates themselves
        fit in a float, which holds for any |v| / (min(ℓ1, ℓ2) · singular_band) < 1e300.

        Args:
            alpha: Angle of link 1 from the horizontal, rad.
            beta: Second angle in this arm's convention, rad.
            vx: Requested tip velocity along x, length/s.
            vy: Requested tip velocity along y, length/s.
            max_rate: None, or the largest allowed |rate| per joint in rad/s (one number
                for both joints, or a pair; ``math.inf`` for no limit on a joint).

        Returns:
            :class:`JointRates` for scalar input, :class:`JointRatesArray` for arrays.

        Raises:
            InputError: NaN/inf input (naming the argument and, for arrays, the index of
                the first bad element), shapes that do not broadcast, a bad ``max_rate``.
        """
        if not (
            type(alpha) is float
            and type(beta) is float
            and type(vx) is float
            and type(vy) is float
            and alpha * 0.0 + beta * 0.0 + vx * 0.0 + vy * 0.0 == 0.0  # NaN unless all finite
        ):
            return self._joint_rates_array(alpha, beta, vx, vy, max_rate)
        # The scalar path, written out in full: it is the one a control loop calls.
        l1, l2, band, relative, damp = self._fast
        b = alpha + beta if relative else beta
        try:
            sa = _sin(alpha)
            ca = _cos(alpha)
            sb = _sin(b)
            cb = _cos(b)
        except ValueError:  # α + β_rel overflowed to inf: reduce the angles first
            return self._joint_rates_array(alpha, beta, vx, vy, max_rate)
        sd = sb * ca - cb * sa  # sin(β − α)
        if sd >= band or sd <= -band:
            status = "ok"
            ar = (cb * vx + sb * vy) / (l1 * sd)
            br = -(ca * vx + sa * vy) / (l2 * sd)
        else:
            ar, br = damped(damp, sa, ca, sb, cb, sd, vx, vy)
            status = "singular" if -SINGULAR_EPS <= sd <= SINGULAR_EPS else "near_singular"
        scale = 1.0
        if max_rate is not None:
            if type(max_rate) is float and max_rate > 0.0:  # the common case, checked inline
                mr0 = mr1 = max_rate
            else:
                mr0, mr1 = check_max_rate_pair(max_rate)
            abs_ar = abs(ar)
            abs_br = abs(br - ar if relative else br)
            if abs_ar > mr0:
                scale = mr0 / abs_ar
            if abs_br > mr1 and mr1 / abs_br < scale:
                scale = mr1 / abs_br
            if scale < 1.0:
                ar *= scale
                br *= scale
        achieved_vx = -l1 * sa * ar - l2 * sb * br
        achieved_vy = l1 * ca * ar + l2 * cb * br
        if relative:
            br = br - ar
        return _new_tuple(JointRates, (ar, br, status, scale, achieved_vx, achieved_vy))

    def _joint_rates_array(self, alpha: Any, beta: Any, vx: Any, vy: Any, max_rate: Any) -> Any:
        a, b, vx_, vy_ = as_float_arrays(alpha=alpha, beta=beta, vx=vx, vy=vy)
        mr = check_max_rate(max_rate)
        if self.elbow == "relative":
            a, b = _no_overflow(a, b)
        if a.ndim == 0:  # ints, numpy scalars, 0-d arrays: now checked, the scalar path
            return self.joint_rates(float(a), float(b), float(vx_), float(vy_), mr)
        from armjog.core import _batch

        return _batch.joint_rates_batch(self, a, b, vx_, vy_, mr)


_sin = math.sin
_cos = math.cos
_new_tuple = tuple.__new__


def _no_overflow(a: Any, b: Any) -> tuple[Any, Any]:
    """Relative angles whose sum α + β_rel overflows, reduced mod 2π so it does not.

    Such angles (|α|, |β| near 1e308) mean nothing physically; this only keeps the promise
    that finite input never gives NaN. Anything else is returned unchanged.
    """
    with np.errstate(over="ignore"):
        if np.isfinite(a + b).all():
            return a, b
    return np.fmod(a, 2 * math.pi), np.fmod(b, 2 * math.pi)
