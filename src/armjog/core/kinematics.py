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

:func:`_damped` evaluates this in a form that stays accurate for any pair of lengths: in
the frame of the longer link (length L, the other ℓ = ρL, ρ ≤ 1, at angle d from it),
with s = sin d, c = cos d and the velocity's components (v_n, v_t) along and across the
longer link, everything is a function of ρ, s, c with no squares of lengths::

    σ1²/L² = (1 + ρ²)/2 + √(((1 − ρ²)/2)² + ρ²c²),   σ2²/L² = ρ²s² L²/σ1²,  m = 1 − σ2²/L²
    e1 = (m, ρc), e2 = (ρc, −m)  (eigenvectors of JᵀJ, |e1|² = |e2|² = m² + ρ²c²)
    e1·Jᵀv/L = m v_t + ρ²c (c v_t − s v_n),      e2·Jᵀv/L = ρ (m s v_n + c v_t σ2²/L²)

The weak term is exactly 0 at s = 0, and never divides by a vanishing σ2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from armjog.core._validate import as_float_arrays, check_length, check_max_rate
from armjog.errors import InputError

Elbow = Literal["absolute", "relative"]

#: ``status`` values, by code. "ok": the exact inverse was used, the request is met.
#: "near_singular": inside the damping band; the request's component along the links is
#: attenuated (``achieved_vx``/``achieved_vy`` say what the rates really produce).
#: "singular": at the singularity itself (|sin(β − α)| ≤ SINGULAR_EPS); the component
#: along the links cannot be produced at all and is dropped.
STATUSES: tuple[str, ...] = ("ok", "near_singular", "singular")
STATUS_OK, STATUS_NEAR_SINGULAR, STATUS_SINGULAR = STATUSES

#: |sin(β − α)| at or below which a pose counts as exactly singular.
SINGULAR_EPS = 1e-9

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

    __slots__ = ("_band", "_lam2_max", "elbow", "l1", "l2")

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
            raise InputError(
                f"elbow must be 'absolute' or 'relative', got {elbow!r}", "elbow"
            )
        self.elbow: Elbow = elbow
        band = float(singular_band)
        if not 0.0 < band < 1.0:
            raise InputError(
                f"singular_band must be in (0, 1) (a value of |sin(β − α)|), got {band!r}",
                "singular_band",
            )
        self._band = band
        # σ2² at the band's edge: σ1σ2 = ℓ1ℓ2 w and σ1² + σ2² = ℓ1² + ℓ2².
        half_trace = 0.5 * (self.l1**2 + self.l2**2)
        disc = math.hypot(0.5 * (self.l1**2 - self.l2**2), self.l1 * self.l2 * math.sqrt(1 - band**2))
        self._lam2_max = (self.l1 * self.l2 * band) ** 2 / (half_trace + disc)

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
        if isinstance(alpha, _SCALARS) and isinstance(beta, _SCALARS):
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
        if isinstance(alpha, _SCALARS):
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
        if isinstance(alpha, _SCALARS) and isinstance(beta, _SCALARS):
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
        r2 = x * x + y * y
        cos_d = (r2 - self.l1**2 - self.l2**2) / (2.0 * self.l1 * self.l2)
        if not -1.0 - 1e-12 <= cos_d <= 1.0 + 1e-12:
            raise InputError(
                f"point ({x!r}, {y!r}) is out of reach: its distance from the base "
                f"{math.sqrt(r2):.6g} must be within [{self.inner_reach:.6g}, {self.reach:.6g}]",
                "x, y",
            )
        d = math.copysign(math.acos(min(1.0, max(-1.0, cos_d))), elbow_sign)
        alpha = math.atan2(y, x) - math.atan2(self.l2 * math.sin(d), self.l1 + self.l2 * math.cos(d))
        return alpha, self.from_absolute(alpha, alpha + d)

    # ------------------------------------------------------------------ velocities
    def joint_rates(
        self, alpha: Any, beta: Any, vx: Any, vy: Any, max_rate: Any = None
    ) -> Any:
        """Joint rates (dα/dt, dβ/dt) that move the tip with velocity (vx, vy).

        Exact inverse of :meth:`jacobian` outside the damping band, selectively damped
        least squares inside it (see the module docstring). If ``max_rate`` (rad/s, one
        number or one per joint) is given and a joint would exceed it, both rates are
        multiplied by the same factor ``scale`` = min_i(max_rate_i / |rate_i|), so the
        tip keeps its direction.

        Args:
            alpha: Angle of link 1 from the horizontal, rad.
            beta: Second angle in this arm's convention, rad.
            vx: Requested tip velocity along x, length/s.
            vy: Requested tip velocity along y, length/s.
            max_rate: None, or the largest allowed |rate| per joint in rad/s.

        Returns:
            :class:`JointRates` for scalar input, :class:`JointRatesArray` for arrays.

        Raises:
            InputError: NaN/inf input (naming the argument and, for arrays, the index of
                the first bad element), shapes that do not broadcast, a bad ``max_rate``.
        """
        if (
            isinstance(alpha, _SCALARS)
            and isinstance(beta, _SCALARS)
            and isinstance(vx, _SCALARS)
            and isinstance(vy, _SCALARS)
            and math.isfinite(alpha + beta + vx + vy)
        ):
            return self._joint_rates_scalar(alpha, beta, vx, vy, max_rate)
        return self._joint_rates_array(alpha, beta, vx, vy, max_rate)

    def _joint_rates_scalar(
        self, alpha: float, beta: float, vx: float, vy: float, max_rate: Any
    ) -> JointRates:
        l1 = self.l1
        l2 = self.l2
        relative = self.elbow == "relative"
        b = alpha + beta if relative else beta
        sa = math.sin(alpha)
        ca = math.cos(alpha)
        sb = math.sin(b)
        cb = math.cos(b)
        sd = sb * ca - cb * sa  # sin(β − α)
        if sd >= self._band or sd <= -self._band:
            status = STATUS_OK
            ar = (cb * vx + sb * vy) / (l1 * sd)
            br = -(ca * vx + sa * vy) / (l2 * sd)
        else:
            ar, br = _damped(l1, l2, self._band, self._lam2_max, sa, ca, sb, cb, sd, vx, vy)
            status = STATUS_SINGULAR if abs(sd) <= SINGULAR_EPS else STATUS_NEAR_SINGULAR
        scale = 1.0
        if max_rate is not None:
            mr = check_max_rate(max_rate) or (math.inf, math.inf)
            own_br = br - ar if relative else br
            if abs(ar) > mr[0]:
                scale = mr[0] / abs(ar)
            if abs(own_br) > mr[1]:
                scale = min(scale, mr[1] / abs(own_br))
            ar *= scale
            br *= scale
        achieved_vx = -l1 * sa * ar - l2 * sb * br
        achieved_vy = l1 * ca * ar + l2 * cb * br
        if relative:
            br = br - ar
        return tuple.__new__(JointRates, (ar, br, status, scale, achieved_vx, achieved_vy))

    def _joint_rates_array(
        self, alpha: Any, beta: Any, vx: Any, vy: Any, max_rate: Any
    ) -> Any:
        a, b, vx_, vy_ = as_float_arrays(alpha=alpha, beta=beta, vx=vx, vy=vy)
        mr = check_max_rate(max_rate)
        if a.ndim == 0:  # 0-d arrays or numpy scalars that are not floats: scalar result
            r = self._joint_rates_scalar(float(a), float(b), float(vx_), float(vy_), mr)
            return r
        from armjog.core import _batch

        return _batch.joint_rates_batch(
            self.l1, self.l2, self.elbow == "relative", self._band, self._lam2_max,
            a, b, vx_, vy_, mr,
        )


def _damped(
    l1: float, l2: float, band: float, lam2_max: float,
    sa: float, ca: float, sb: float, cb: float, sd: float, vx: float, vy: float,
) -> tuple[float, float]:
    """Selectively damped least squares for absolute angles (see the module docstring).

    Returns (dα/dt, dβ_abs/dt).
    """
    w = abs(sd)
    cd = ca * cb + sa * sb  # cos(β − α)
    g1 = l1 * (ca * vy - sa * vx)  # (Jᵀ v)_1
    g2 = l2 * (cb * vy - sb * vx)  # (Jᵀ v)_2
    l1l2cd = l1 * l2 * cd
    s1sq = 0.5 * (l1 * l1 + l2 * l2) + math.hypot(0.5 * (l1 * l1 - l2 * l2), l1l2cd)
    s2sq = (l1 * l2 * sd) ** 2 / s1sq
    lam2 = lam2_max * (1.0 - (w / band) ** 2)
    # P2 = (JᵀJ − σ1² I) / (σ2² − σ1²), applied to g.
    inv_gap = 1.0 / (s2sq - s1sq)
    h1 = ((l1 * l1 - s1sq) * g1 + l1l2cd * g2) * inv_gap
    h2 = (l1l2cd * g1 + (l2 * l2 - s1sq) * g2) * inv_gap
    weak = 1.0 / (s2sq + lam2)
    return (g1 - h1) / s1sq + h1 * weak, (g2 - h2) / s1sq + h2 * weak
