r"""A cylindrical arm: base yaw, the paper's pair in the arm's vertical plane, a tool.

Every common desktop arm (SO-100/101, Koch, MeArm, uArm, Dobot, PincherX/ReactorX) is one:

* a **yaw** ψ about the vertical z axis (x forward, y left, z up, metres: REP 103);
* the **shoulder** axis, horizontal, ``shoulder_radial`` out from the yaw axis and
  ``shoulder_height`` above the frame's origin, in the arm's vertical plane (the plane
  through the yaw axis at angle ψ);
* the paper's **pair** in that plane: α and β as :class:`~armjog.core.TwoLinkArm`
  (``elbow="absolute"``: both angles from the horizontal; ``"relative"``: β from link 1),
  positive upward, so the wrist point sits at radial distance and height

      u_w = a + ℓ1 cos α + ℓ2 cos β_abs        z_w = h + ℓ1 sin α + ℓ2 sin β_abs

* the **tool**, one of

  - ``tool="level"``, kept level by the linkage (Dobot, uArm, MeArm): the tool point is
    a constant (``tool_radial``, ``tool_height``) from the wrist point; task
    ``("x", "y", "z")``, joints (ψ, α, β);
  - ``tool="wrist"``, on a wrist pitch joint θ: the tool point is ``tool_length`` along
    the tool axis at pitch φ above the horizontal, φ = β_abs + θ (relative elbow: the
    wrist joint is measured from link 2) or φ = θ (absolute: from the horizontal, as every
    angle of that convention); task ``("x", "y", "z", "pitch")``, joints (ψ, α, β, θ).

  A wrist roll and a gripper are not part of the model: they do not move the tool point.

So the tool point is at signed radial distance u and height z in the arm's plane,
u = u_w + t_u, z = z_w + t_z (t = the tool's offset: constant, or ``tool_length``·(cos φ,
sin φ)), and x = u cos ψ − d sin ψ, y = u sin ψ + d cos ψ, where d (``tool_lateral``,
usually 0) is the tool point's offset along the pair's axes from the plane through the
yaw axis. u < 0 means the tool point is behind the yaw axis (reaching over it).

The velocity map's exact inverse, in closed form. Split the request (vx, vy) into its
radial and tangential parts, v_r = vx cos ψ + vy sin ψ and v_t = vy cos ψ − vx sin ψ;
then

    dψ/dt = v_t / u                     (= (x·vy − y·vx)/r² with r = |u| when d = 0)
    (v_r + d·dψ/dt + L sin φ · dφ/dt,  vz − L cos φ · dφ/dt)
                                        → the pair's exact 2×2 inverse → dα/dt, dβ/dt
    dθ/dt = dφ/dt − dβ_abs/dt   (relative)          dθ/dt = dφ/dt   (absolute)

(with L = 0 for a level tool). It is singular where the pair is (sin(β_abs − α) = 0: the
pair's selectively damped band, as :class:`~armjog.core.TwoLinkArm`) and where the tool
point is over the yaw axis (u = 0). Within ``axis_band`` (metres) of the axis the yaw rate
is damped least squares on the 1×1 problem u·dψ/dt = v_t with λ² = u_b² − u² (u_b the
band), which gives

    dψ/dt = v_t · u / u_b²          for |u| < u_b

continuous at the band's edge, bounded by |v_t| / u_b, exactly 0 on the axis; the radial,
vertical and pitch parts stay exact there. Each element's ``status`` reports the pair's
band (:data:`~armjog.core.kinematics.STATUSES`), ``axis_status`` the axis band
(:data:`AXIS_STATUSES`); ``achieved_*`` say what the returned rates really produce.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from armjog.core._rates import SINGULAR_EPS, damped
from armjog.core._validate import as_float_arrays, check_finite_scalar, check_length
from armjog.core.kinematics import DEFAULT_SINGULAR_BAND, STATUSES, Elbow, TwoLinkArm
from armjog.core.model import BRANCH_EPS
from armjog.errors import InputError

Tool = Literal["level", "wrist"]

#: ``axis_status`` values, by code. "ok": the exact yaw rate. "near_axis": the tool point
#: is within ``axis_band`` of the yaw axis; the tangential part of the request is
#: attenuated. "on_axis": it is on the axis (|u| ≤ AXIS_EPS · axis_band): no yaw rate.
AXIS_STATUSES: tuple[str, ...] = ("ok", "near_axis", "on_axis")

#: |u| / axis_band at or below which the tool point counts as on the yaw axis.
AXIS_EPS = 1e-9

#: Default half-width of the axis band, as a fraction of the pair's reach ℓ1 + ℓ2.
DEFAULT_AXIS_BAND_FRACTION = 0.05

_TWO_PI = 2.0 * math.pi

#: Below this many elements the numpy path is used even when numba is available.
_NUMBA_MIN_SIZE = 2048


class SpatialRates(NamedTuple):
    """Joint rates for one state of a :class:`CylindricalArm` (floats in, floats out).

    Attributes:
        yaw_rate: dψ/dt, rad/s.
        alpha_rate: dα/dt, rad/s.
        beta_rate: dβ/dt in the arm's elbow convention, rad/s.
        wrist_rate: dθ/dt of the wrist pitch joint, rad/s (0.0 for a level tool).
        status: The pair's band, one of :data:`~armjog.core.kinematics.STATUSES`.
        axis_status: The yaw axis band, one of :data:`AXIS_STATUSES`.
        scale: Factor in (0, 1] applied to every rate to respect ``max_rate``.
        achieved_vx, achieved_vy, achieved_vz: The tool point's velocity the returned
            rates produce, m/s.
        achieved_pitch_rate: dφ/dt they produce, rad/s (0.0 for a level tool).
    """

    yaw_rate: float
    alpha_rate: float
    beta_rate: float
    wrist_rate: float
    status: str
    axis_status: str
    scale: float
    achieved_vx: float
    achieved_vy: float
    achieved_vz: float
    achieved_pitch_rate: float


@dataclass(frozen=True, eq=False)
class SpatialRatesArray:
    """Joint rates for arrays of states; the attributes of :class:`SpatialRates`.

    ``status`` and ``axis_status`` are built on first access from ``status_code`` and
    ``axis_code`` (indices into :data:`~armjog.core.kinematics.STATUSES` and
    :data:`AXIS_STATUSES`, one uint8 per element).
    """

    yaw_rate: NDArray[np.float64]
    alpha_rate: NDArray[np.float64]
    beta_rate: NDArray[np.float64]
    wrist_rate: NDArray[np.float64]
    status_code: NDArray[np.uint8]
    axis_code: NDArray[np.uint8]
    scale: NDArray[np.float64]
    achieved_vx: NDArray[np.float64]
    achieved_vy: NDArray[np.float64]
    achieved_vz: NDArray[np.float64]
    achieved_pitch_rate: NDArray[np.float64]

    @cached_property
    def status(self) -> NDArray[np.str_]:
        """The pair's status per element (see :data:`~armjog.core.kinematics.STATUSES`)."""
        return np.asarray(STATUSES)[self.status_code]

    @cached_property
    def axis_status(self) -> NDArray[np.str_]:
        """The axis band's status per element (see :data:`AXIS_STATUSES`)."""
        return np.asarray(AXIS_STATUSES)[self.axis_code]


def _offset(name: str, value: Any) -> float:
    return check_finite_scalar(name, value, "an offset in metres")


def _unwrap(angle: float, near: float) -> float:
    """``angle`` + 2πk closest to ``near``."""
    return angle + _TWO_PI * round((near - angle) / _TWO_PI)


def _nearest_in_annulus(
    u: float, z: float, cu: float, cz: float, inner: float, outer: float
) -> tuple[float, float]:
    """The point of the annulus about (cu, cz) with radii [inner, outer] nearest (u, z)."""
    du, dz = u - cu, z - cz
    d = math.hypot(du, dz)
    if inner <= d <= outer:
        return u, z
    if d > outer:
        return cu + du * outer / d, cz + dz * outer / d
    if d == 0.0:  # the centre of the hole: every direction is as near; take forward
        return cu + inner, cz
    return cu + du * inner / d, cz + dz * inner / d


class CylindricalArm:
    """A base yaw, the paper's pair in the arm's vertical plane, and a tool (see the module).

    Implements :class:`~armjog.core.model.ArmModel`: q = (ψ, α, β) or (ψ, α, β, θ) in
    the order of ``joint_names``, p = (x, y, z) or (x, y, z, φ).

    Args:
        l1: Length of link 1 (shoulder axis to elbow axis), m.
        l2: Length of link 2 (elbow axis to the wrist point), m.
        elbow: ``"absolute"`` or ``"relative"``, as :class:`~armjog.core.TwoLinkArm`.
        shoulder_radial: The shoulder axis' distance out from the yaw axis, m.
        shoulder_height: The shoulder axis' height above the frame's origin, m.
        tool: ``"level"`` (kept level by the linkage) or ``"wrist"`` (on a pitch joint).
        tool_radial: Level tool: the tool point's radial offset from the wrist point, m.
        tool_height: Level tool: its vertical offset from the wrist point, m.
        tool_length: Wrist tool: the wrist axis to the tool point along the tool axis, m.
        tool_lateral: The tool point's offset along the pair's axes from the arm's
            vertical plane through the yaw axis, m (+: to the left of the arm); 0 for most.
        singular_band: The pair's damping band, in |sin(β_abs − α)|, in (0, 1).
        axis_band: Half-width of the yaw axis band, m (default 5% of ℓ1 + ℓ2).
        joint_names: The names of the joints in q (the arm file's); default
            ``("yaw", "alpha", "beta")`` plus ``"wrist"`` for a wrist tool.

    Example:
        >>> arm = CylindricalArm(0.116, 0.135, "relative", shoulder_radial=0.03,
        ...                      shoulder_height=0.119, tool="wrist", tool_length=0.159)
        >>> r = arm.joint_rates(0.3, 0.9, -1.6, 0.0, 0.05, 0.0, wrist=0.7)
        >>> [round(math.degrees(w), 3) for w in r[:4]], r.status, r.axis_status
        ([7.511, -5.584, 9.484, -3.9], 'ok', 'ok')
    """

    def __init__(
        self,
        l1: float,
        l2: float,
        elbow: Elbow = "absolute",
        *,
        shoulder_radial: float = 0.0,
        shoulder_height: float = 0.0,
        tool: Tool = "level",
        tool_radial: float = 0.0,
        tool_height: float = 0.0,
        tool_length: float | None = None,
        tool_lateral: float = 0.0,
        singular_band: float = DEFAULT_SINGULAR_BAND,
        axis_band: float | None = None,
        joint_names: tuple[str, ...] | None = None,
    ) -> None:
        self.pair = TwoLinkArm(l1, l2, elbow, singular_band)
        self.l1, self.l2, self.elbow = self.pair.l1, self.pair.l2, self.pair.elbow
        self.shoulder_radial = _offset("shoulder_radial", shoulder_radial)
        self.shoulder_height = _offset("shoulder_height", shoulder_height)
        if tool not in ("level", "wrist"):
            raise InputError(f"tool must be 'level' or 'wrist', got {tool!r}", "tool")
        self.tool: Tool = tool
        if tool == "wrist":
            if tool_length is None:
                raise InputError(
                    "a wrist tool needs tool_length (m, the wrist axis to the tool point)",
                    "tool_length",
                )
            self.tool_length = check_length("tool_length", tool_length)
            if tool_radial != 0.0 or tool_height != 0.0:
                raise InputError(
                    "tool_radial and tool_height are for a level tool; a wrist tool is "
                    "tool_length along its axis",
                    "tool_radial" if tool_radial != 0.0 else "tool_height",
                )
            self.tool_radial = self.tool_height = 0.0
        else:
            if tool_length is not None:
                raise InputError(
                    "tool_length is for a wrist tool; a level tool has tool_radial and tool_height",
                    "tool_length",
                )
            self.tool_length = 0.0
            self.tool_radial = _offset("tool_radial", tool_radial)
            self.tool_height = _offset("tool_height", tool_height)
        self.tool_lateral = _offset("tool_lateral", tool_lateral)
        if axis_band is None:
            band = DEFAULT_AXIS_BAND_FRACTION * self.pair.reach
        else:
            band = check_length("axis_band", axis_band)
        self.axis_band = band
        wrist = tool == "wrist"
        default = ("yaw", "alpha", "beta", "wrist") if wrist else ("yaw", "alpha", "beta")
        names = tuple(default if joint_names is None else joint_names)
        if len(names) != len(default) or len(set(names)) != len(names):
            raise InputError(
                f"joint_names must be {len(default)} distinct names (yaw, the pair"
                f"{', the wrist' if wrist else ''}), got {joint_names!r}",
                "joint_names",
            )
        self.joint_names: tuple[str, ...] = names
        self.task_names: tuple[str, ...] = ("x", "y", "z", "pitch") if wrist else ("x", "y", "z")
        self.tip_axes: tuple[int, ...] = (0, 1, 2)
        self.up_axis = 2
        self.reach = self.pair.reach
        self.inner_reach = self.pair.inner_reach
        # d = β_abs − α = c·q, the angle between the pair's links (q = ψ, α, β[, θ]).
        c = (0.0, 0.0, 1.0) if self.elbow == "relative" else (0.0, -1.0, 1.0)
        self.pair_angle = np.array(c + ((0.0,) if wrist else ()))
        # What the scalar path reads, in one attribute lookup.
        self._fast = (
            self.pair._fast,
            self.shoulder_radial,
            self.shoulder_height,
            wrist,
            self.tool_length,
            self.tool_radial,
            self.tool_height,
            band,
            band * band,
            AXIS_EPS * band,
            self.tool_lateral,
        )

    def __repr__(self) -> str:
        tool = (
            f"tool_length={self.tool_length!r}"
            if self.tool == "wrist"
            else f"tool_radial={self.tool_radial!r}, tool_height={self.tool_height!r}"
        )
        return (
            f"CylindricalArm(l1={self.l1!r}, l2={self.l2!r}, elbow={self.elbow!r}, "
            f"shoulder_radial={self.shoulder_radial!r}, "
            f"shoulder_height={self.shoulder_height!r}, tool={self.tool!r}, {tool}, "
            f"tool_lateral={self.tool_lateral!r}, "
            f"singular_band={self.pair.singular_band!r}, axis_band={self.axis_band!r}, "
            f"joint_names={self.joint_names!r})"
        )

    @property
    def has_wrist(self) -> bool:
        """True for a tool on a wrist pitch joint (q and p have a fourth element)."""
        return self.tool == "wrist"

    # ------------------------------------------------------------------ positions
    def pitch(self, alpha: Any, beta: Any, wrist: Any) -> Any:
        """The tool's pitch φ above the horizontal: β_abs + θ (relative) or θ (absolute)."""
        return self.pair.to_absolute(alpha, beta) + wrist if self.elbow == "relative" else wrist

    def wrist_from_pitch(self, alpha: Any, beta: Any, pitch: Any) -> Any:
        """The wrist joint angle θ that gives the tool pitch φ (inverse of :meth:`pitch`)."""
        return pitch - self.pair.to_absolute(alpha, beta) if self.elbow == "relative" else pitch

    def _tool_offset(self, phi: Any) -> tuple[Any, Any]:
        if self.tool == "wrist":
            return self.tool_length * np.cos(phi), self.tool_length * np.sin(phi)
        return self.tool_radial, self.tool_height

    def plane_points(self, q: Any) -> dict[str, tuple[Any, Any]]:
        """The arm's points in its vertical plane, (u, z) each (u radial from the yaw axis):
        ``shoulder``, ``elbow``, ``wrist`` (the pair's end) and ``tool`` (the tool point)."""
        qa = np.asarray(q, dtype=np.float64)
        a, b = qa[..., 1], qa[..., 2]
        ba = self.pair.to_absolute(a, b)
        su, sz = self.shoulder_radial, self.shoulder_height
        eu, ez = su + self.l1 * np.cos(a), sz + self.l1 * np.sin(a)
        wu, wz = eu + self.l2 * np.cos(ba), ez + self.l2 * np.sin(ba)
        phi = self.pitch(a, b, qa[..., 3]) if self.has_wrist else 0.0
        tu, tz = self._tool_offset(phi)
        return {
            "shoulder": (su + 0.0 * a, sz + 0.0 * a),
            "elbow": (eu, ez),
            "wrist": (wu, wz),
            "tool": (wu + tu, wz + tz),
        }

    def forward(self, q: Any) -> NDArray[np.float64]:
        """The task point p = (x, y, z[, φ]) of q; q of shape (..., n) gives (..., m)."""
        qa = self._q(q)
        u, z = self.plane_points(qa)["tool"]
        psi = qa[..., 0]
        d = self.tool_lateral
        parts = [u * np.cos(psi) - d * np.sin(psi), u * np.sin(psi) + d * np.cos(psi), z]
        if self.has_wrist:
            parts.append(self.pitch(qa[..., 1], qa[..., 2], qa[..., 3]))
        return np.stack(parts, axis=-1)

    def radial(self, q: Any) -> Any:
        """The tool point's signed radial distance u from the yaw axis (r = |u|), m."""
        return self.plane_points(self._q(q))["tool"][0]

    def jacobian(self, q: Any) -> NDArray[np.float64]:
        """∂p/∂q, shape (..., m, n): rows x, y, z[, φ]; columns ψ, α, β[, θ]."""
        qa = self._q(q)
        psi, a, b = qa[..., 0], qa[..., 1], qa[..., 2]
        ba = self.pair.to_absolute(a, b)
        u, _ = self.plane_points(qa)["tool"]
        n = len(self.joint_names)
        # ∂(u, z)/∂(α, β_abs, φ) of the in-plane chain, then the conventions' chain rule.
        du = [-self.l1 * np.sin(a), -self.l2 * np.sin(ba)]
        dz = [self.l1 * np.cos(a), self.l2 * np.cos(ba)]
        jac = np.zeros((*psi.shape, n, n))
        cp, sp = np.cos(psi), np.sin(psi)
        # In-plane columns, in the arm's own joints: d/dα, d/dβ (own), d/dθ.
        if self.elbow == "relative":
            cols_u = [du[0] + du[1], du[1]]
            cols_z = [dz[0] + dz[1], dz[1]]
        else:
            cols_u, cols_z = du, dz
        cols_phi = [0.0 * a, 0.0 * a]
        if self.has_wrist:
            phi = self.pitch(a, b, qa[..., 3])
            lu, lz = -self.tool_length * np.sin(phi), self.tool_length * np.cos(phi)
            # φ = β_abs + θ (relative: ∂φ/∂α = ∂φ/∂β_rel = ∂φ/∂θ = 1) or φ = θ.
            dphi = [1.0, 1.0, 1.0] if self.elbow == "relative" else [0.0, 0.0, 1.0]
            cols_u = [cols_u[0] + lu * dphi[0], cols_u[1] + lu * dphi[1], lu * dphi[2]]
            cols_z = [cols_z[0] + lz * dphi[0], cols_z[1] + lz * dphi[1], lz * dphi[2]]
            cols_phi = [dphi[0] + 0.0 * a, dphi[1] + 0.0 * a, dphi[2] + 0.0 * a]
        d = self.tool_lateral
        jac[..., 0, 0] = -u * sp - d * cp  # ∂(x, y)/∂ψ = (−y, x)
        jac[..., 1, 0] = u * cp - d * sp
        for j, (cu, cz) in enumerate(zip(cols_u, cols_z, strict=True), start=1):
            jac[..., 0, j] = cp * cu
            jac[..., 1, j] = sp * cu
            jac[..., 2, j] = cz
            if self.has_wrist:
                jac[..., 3, j] = cols_phi[j - 1]
        return jac

    def rates(self, q: Any, v: Any) -> tuple[NDArray[np.float64], bool]:
        """Joint rates (joint order) for task velocity v (task order) by the closed form
        of :meth:`joint_rates`, and whether the pose is in the pair's band or the axis'."""
        r = self.velocity(q, v)
        return qdot(self, r), r.status != "ok" or r.axis_status != "ok"

    def singularity(self, q: Any) -> float:
        """|sin(β_abs − α)| of the pair: 0 at the straight and folded poses."""
        qa = self._q(q)
        return float(self.pair.manipulability(float(qa[1]), float(qa[2])))

    def branch(self, q: Any) -> float:
        """sign(sin(β_abs − α)), or 0 within ``BRANCH_EPS`` of a straight or folded pose."""
        qa = self._q(q)
        s = math.sin(float(self.pair.to_absolute(qa[1], qa[2])) - float(qa[1]))
        if abs(s) < BRANCH_EPS:
            return 0.0
        return 1.0 if s > 0 else -1.0

    def _pair_target(self, u: float, z: float, phi: float) -> tuple[float, float]:
        """The wrist point relative to the shoulder, for the tool point at (u, z), pitch φ."""
        tu, tz = self._tool_offset(phi)
        return u - self.shoulder_radial - float(tu), z - self.shoulder_height - float(tz)

    def _task(self, p: Any) -> tuple[float, float, float, float]:
        pa = np.asarray(p, dtype=np.float64).reshape(-1)
        m = len(self.task_names)
        if pa.shape != (m,) or not np.isfinite(pa).all():
            raise InputError(f"p must be {m} finite numbers {self.task_names}, got {p!r}", "p")
        return float(pa[0]), float(pa[1]), float(pa[2]), float(pa[3]) if m == 4 else 0.0

    def _q(self, q: Any) -> NDArray[np.float64]:
        try:
            qa = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError):
            qa = np.full(0, np.nan)
        n = len(self.joint_names)
        if qa.ndim == 0 or qa.shape[-1] != n or not np.isfinite(qa).all():
            raise InputError(
                f"q must hold {n} finite joint angles (rad) {self.joint_names} along its "
                f"last axis, got {q!r}",
                "q",
            )
        return qa

    def preferred_branch(self, p: Any, preference: str) -> float:
        """The branch that bends the elbow to ``preference`` ("up" or "down") of the
        shoulder-to-wrist line, reaching p from the front (u ≥ 0): "up" is −1 when the
        wrist point is ahead of the shoulder, +1 behind it, −1 straight above it (as the
        planar arm's rule, in the arm's plane)."""
        if preference not in ("up", "down"):
            raise InputError(f"preference must be 'up' or 'down', got {preference!r}", "preference")
        x, y, z, phi = self._task(p)
        du, dz = self._pair_target(math.hypot(x, y), z, phi)
        ang = math.atan2(dz, du)
        c = math.cos(ang)
        up = -1.0 if c > 1e-9 else 1.0 if c < -1e-9 else (1.0 if math.sin(ang) > 0 else -1.0)
        return up if preference == "up" else -up

    def inverse(
        self, p: Any, branch: float, near: Any, side: float | None = None
    ) -> NDArray[np.float64]:
        """The joint angles that put the tool at p, on elbow branch ``branch`` (±1; 0 is
        taken as −1): ψ, α and β each within π of ``near``'s; the wrist angle θ is the
        one whose pitch is p's own φ (not reduced mod 2π), so forward(q) = p.

        The tool point is reached from the side of the yaw axis ``near`` is on (u ≥ 0
        in front, u < 0 over the axis), or from the other side if only that one reaches;
        with ``side`` (+1 in front, −1 over the axis) from that side only.

        Raises:
            InputError: if p cannot be reached from either side (from ``side``).
        """
        x, y, z, phi = self._task(p)
        qn = self._q(near).reshape(-1)
        d = self.tool_lateral
        r = math.hypot(x, y)
        theta = math.atan2(y, x) if r > 0.0 else float(qn[0]) + math.atan2(d, 1.0)
        # |u| = √(r² − d²): the tool point's distance from the yaw axis in the arm's plane.
        excess = (r - d) * (r + d)
        if excess < -1e-12 * max(r * r, 1e-300):
            raise InputError(
                f"point {tuple(round(v, 6) for v in (x, y, z))} is out of reach: it is "
                f"{r:.6g} m from the yaw axis, less than the tool's lateral offset "
                f"{abs(d):.6g} m",
                "p",
            )
        u_abs = math.sqrt(max(excess, 0.0))
        sides: tuple[float, ...]
        if side is None:
            sides = (1.0, -1.0) if float(self.radial(qn)) >= 0.0 else (-1.0, 1.0)
        else:
            sides = (-1.0,) if side < 0.0 else (1.0,)
        sign = -1.0 if branch == 0 else math.copysign(1.0, branch)
        error: InputError | None = None
        for s_ in sides:
            wu, wz = self._pair_target(s_ * u_abs, z, phi)
            try:
                a, b = self.pair.inverse(wu, wz, sign)
            except InputError as e:
                error = error or e
                continue
            psi = theta - math.atan2(d, s_ * u_abs)  # (x, y) = R(ψ)·(u, d)
            a = _unwrap(a, float(qn[1]))
            b = _unwrap(b, float(qn[2]))
            q = [_unwrap(psi, float(qn[0])), a, b]
            if self.has_wrist:  # θ from φ itself: forward(q) gives back p's pitch exactly
                q.append(float(self.wrist_from_pitch(a, b, phi)))
            return np.array(q)
        assert error is not None
        raise InputError(
            f"point {tuple(round(v, 6) for v in (x, y, z))} is out of reach"
            + (f" at pitch {math.degrees(phi):.3g}°" if self.has_wrist else "")
            + f": the wrist point must lie within [{self.inner_reach:.6g}, {self.reach:.6g}] m"
            " of the shoulder axis",
            "p",
        )

    def inverse_many(
        self, p: NDArray[np.float64], branch: float, side: Any = None
    ) -> NDArray[np.float64]:
        """:meth:`inverse` of many task points at once, p of shape (n, task): the joint
        angles per row on elbow branch ``branch`` (0 taken as −1), not unwrapped (ψ and
        α within 2π of 0, β and θ as the arm's convention makes them of those); a row
        of NaN where p cannot be reached.

        The tool point is reached from in front of the yaw axis (u ≥ 0) where it can
        be, else from over it (as :meth:`inverse` with a ``near`` in front); with
        ``side`` (+1 in front, −1 over the axis; one value, or one per row) from that
        side only. A point on the yaw axis itself takes ψ = atan2(d, 1) (d the lateral
        offset), as :meth:`inverse` with ``near``'s ψ = 0.
        """
        pa = np.asarray(p, dtype=np.float64)
        m = len(self.task_names)
        if pa.ndim != 2 or pa.shape[1] != m:
            raise InputError(
                f"p must have shape (n, {m}) (rows of {self.task_names}), got {pa.shape}", "p"
            )
        x, y, z = pa[:, 0], pa[:, 1], pa[:, 2]
        phi = pa[:, 3] if m == 4 else np.zeros(len(pa))
        d = self.tool_lateral
        r = np.hypot(x, y)
        theta = np.where(r > 0.0, np.arctan2(y, x), math.atan2(d, 1.0))
        excess = (r - d) * (r + d)
        off_axis = excess >= -1e-12 * np.maximum(r * r, 1e-300)
        u_abs = np.sqrt(np.maximum(excess, 0.0))
        tu, tz = self._tool_offset(phi)
        cu = self.shoulder_radial + tu
        wz = z - self.shoulder_height - tz
        sign = -1.0 if branch == 0 else math.copysign(1.0, branch)
        l1, l2 = self.l1, self.l2
        unit = max(l1, l2)  # as TwoLinkArm.inverse: in units of the longer link
        a_, b_ = l1 / unit, l2 / unit
        zs = wz / unit

        F = NDArray[np.float64]

        def solve(s: F) -> tuple[NDArray[np.bool_], F, F, F]:
            wu = s * u_abs - cu
            xs = wu / unit
            cos_d = (xs * xs + zs * zs - a_ * a_ - b_ * b_) / (2.0 * a_ * b_)
            ok = off_axis & (np.abs(cos_d) <= 1.0 + 1e-12)
            dd = sign * np.arccos(np.clip(cos_d, -1.0, 1.0))
            alpha = np.arctan2(wz, wu) - np.arctan2(l2 * np.sin(dd), l1 + l2 * np.cos(dd))
            psi = theta - np.arctan2(d, s * u_abs)
            return ok, psi, alpha, alpha + dd

        if side is None:
            ok, psi, alpha, beta_abs = solve(np.ones(len(pa)))
            ok_back, psi_back, alpha_back, beta_back = solve(np.full(len(pa), -1.0))
            use = ~ok & ok_back
            ok = ok | use
            psi = np.where(use, psi_back, psi)
            alpha = np.where(use, alpha_back, alpha)
            beta_abs = np.where(use, beta_back, beta_abs)
        else:
            s = np.where(
                np.broadcast_to(np.asarray(side, dtype=np.float64), (len(pa),)) < 0.0, -1.0, 1.0
            )
            ok, psi, alpha, beta_abs = solve(s)
        beta = self.pair.from_absolute(alpha, beta_abs)
        cols = [psi, alpha, beta]
        if self.has_wrist:
            cols.append(self.wrist_from_pitch(alpha, beta, phi))
        q = np.stack(cols, axis=-1)
        q[~ok] = np.nan
        return q

    def project_reach(self, p: Any) -> NDArray[np.float64]:
        """A nearest point of the reachable set, the pitch held: the pair's annulus about
        the shoulder, swept round the yaw axis (either side of it). With a lateral tool
        offset d the point is moved in the arm's plane through it (its distance from the
        yaw axis kept ≥ |d|), which is the nearest point to within d²/r."""
        x, y, z, phi = self._task(p)
        d = self.tool_lateral
        r = math.hypot(x, y)
        theta = math.atan2(y, x) if r > 0.0 else 0.0
        excess = (r - d) * (r + d)  # r² − d² = u²: < 0 nearer the axis than |d|
        u_abs = math.sqrt(max(excess, 0.0))
        tu, tz = self._tool_offset(phi)
        cu = self.shoulder_radial + float(tu)
        cz = self.shoulder_height + float(tz)
        best: tuple[float, float, float, float] | None = None
        for side in (1.0, -1.0):  # the arm's plane in front of the axis, then behind it
            nu, nz = _nearest_in_annulus(side * u_abs, z, cu, cz, self.inner_reach, self.reach)
            if excess >= 0.0 and nu == side * u_abs and nz == z:  # p itself, to the bit
                return np.array([x, y, z, phi] if self.has_wrist else [x, y, z])
            psi = theta - math.atan2(d, side * u_abs)
            px = nu * math.cos(psi) - d * math.sin(psi)
            py = nu * math.sin(psi) + d * math.cos(psi)
            dist = math.hypot(px - x, py - y, nz - z)
            if best is None or dist < best[0]:
                best = (dist, px, py, nz)
        assert best is not None
        out = [best[1], best[2], best[3]]
        if self.has_wrist:
            out.append(phi)
        return np.array(out)

    # The same maps on plain floats (the controller's tick; see armjog.core.model).
    def forward_floats(self, q: Sequence[float]) -> tuple[float, ...]:
        return tuple(self.forward(q).tolist())

    def jacobian_floats(self, q: Sequence[float]) -> tuple[tuple[float, ...], ...]:
        return tuple(map(tuple, self.jacobian(q).tolist()))

    def inverse_floats(
        self, p: Sequence[float], branch: float, near: Sequence[float]
    ) -> tuple[float, ...]:
        return tuple(self.inverse(p, branch, near).tolist())

    def project_reach_floats(self, p: Sequence[float]) -> tuple[float, ...]:
        return tuple(self.project_reach(p).tolist())

    def rates_floats(
        self, q: Sequence[float], v: Sequence[float]
    ) -> tuple[tuple[float, ...], bool]:
        rates, banded = self.rates(q, v)
        return tuple(rates.tolist()), banded

    def rates_banded(self, q: Sequence[float], v: Sequence[float]) -> bool:
        return self.rates_floats(q, v)[1]

    # ------------------------------------------------------------------ velocities
    def joint_rates(
        self,
        psi: Any,
        alpha: Any,
        beta: Any,
        vx: Any,
        vy: Any,
        vz: Any,
        wrist: Any = None,
        pitch_rate: Any = None,
        max_rate: Any = None,
    ) -> Any:
        """Joint rates that move the tool point at (vx, vy, vz) and its pitch at ``pitch_rate``.

        The exact inverse of :meth:`jacobian` outside the bands, damped inside them (see
        the module docstring). If ``max_rate`` (rad/s: one number, or one per joint of q)
        is given and a joint would exceed it, every rate is multiplied by the same factor
        ``scale`` so the tool keeps its direction.

        Args:
            psi, alpha, beta: The yaw and the pair's angles (the arm's elbow convention), rad.
            vx, vy, vz: The tool point's requested velocity, m/s.
            wrist: The wrist joint's angle θ, rad: required for a wrist tool, None else.
            pitch_rate: dφ/dt requested, rad/s (a wrist tool; None means 0 = hold φ).
            max_rate: None, or the largest |rate| per joint, rad/s (inf: no limit).

        Returns:
            :class:`SpatialRates` for scalars, :class:`SpatialRatesArray` for arrays.

        Raises:
            InputError: NaN/inf input (naming it, and for arrays the first bad element's
                index), shapes that do not broadcast, a ``wrist`` or ``pitch_rate`` on a
                level tool or no ``wrist`` on a wrist tool, a bad ``max_rate``.
        """
        pr = 0.0 if pitch_rate is None else pitch_rate
        th = 0.0 if wrist is None else wrist
        if not (
            type(psi) is float
            and type(alpha) is float
            and type(beta) is float
            and type(vx) is float
            and type(vy) is float
            and type(vz) is float
            and type(th) is float
            and type(pr) is float
            and (wrist is None) != self._fast[3]
            and (pitch_rate is None or self._fast[3])
            and (max_rate is None or (type(max_rate) is float and max_rate > 0.0))
            and psi * 0.0
            + alpha * 0.0
            + beta * 0.0
            + vx * 0.0
            + vy * 0.0
            + vz * 0.0
            + th * 0.0
            + pr * 0.0
            == 0.0
        ):
            return self._joint_rates_checked(
                psi, alpha, beta, vx, vy, vz, wrist, pitch_rate, max_rate
            )
        return self._scalar(psi, alpha, beta, vx, vy, vz, th, pr, max_rate)

    def _scalar(
        self,
        psi: float,
        alpha: float,
        beta: float,
        vx: float,
        vy: float,
        vz: float,
        th: float,
        pr: float,
        mr: Any,
    ) -> SpatialRates:
        """The scalar path on checked floats; ``mr`` None, a float or a tuple per joint."""
        pair, su, _sz, wrist, length, tr, _th, band, band_sq, on_axis, lat = self._fast
        l1, l2, pband, relative, damp = pair
        b = alpha + beta if relative else beta
        try:
            sa = _sin(alpha)
            ca = _cos(alpha)
            sb = _sin(b)
            cb = _cos(b)
            sp = _sin(psi)
            cp = _cos(psi)
            if wrist:
                phi = b + th if relative else th
                sf = _sin(phi) * length
                cf = _cos(phi) * length
            else:
                sf = 0.0
                cf = tr
        except ValueError:  # a sum of huge angles overflowed: reduce them first
            f = math.fmod
            return self._scalar(
                f(psi, _TWO_PI),
                f(alpha, _TWO_PI),
                f(beta, _TWO_PI),
                vx,
                vy,
                vz,
                f(th, _TWO_PI),
                pr,
                mr,
            )
        u = su + l1 * ca + l2 * cb + cf  # cf: L cos φ, or the level tool's radial offset
        vr = cp * vx + sp * vy
        vt = cp * vy - sp * vx
        if u >= band or u <= -band:
            axis = "ok"
            yr = vt / u
        else:
            yr = vt * u / band_sq
            axis = "on_axis" if -on_axis <= u <= on_axis else "near_axis"
        # The wrist point's velocity in the plane (the tool's share taken out).
        vrw = vr + sf * pr + lat * yr
        vzw = vz - cf * pr if wrist else vz
        sd = sb * ca - cb * sa
        if sd >= pband or sd <= -pband:
            status = "ok"
            ar = (cb * vrw + sb * vzw) / (l1 * sd)
            br = -(ca * vrw + sa * vzw) / (l2 * sd)
        else:
            ar, br = damped(damp, sa, ca, sb, cb, sd, vrw, vzw)
            status = "singular" if -SINGULAR_EPS <= sd <= SINGULAR_EPS else "near_singular"
        scale = 1.0
        if mr is not None:
            own_b = abs(br - ar if relative else br)
            wr = abs(pr - br if relative else pr) if wrist else 0.0
            if type(mr) is float:  # one limit for all: the largest rate decides
                top = abs(yr)
                a_ = abs(ar)
                if a_ > top:
                    top = a_
                if own_b > top:
                    top = own_b
                if wr > top:
                    top = wr
                if top > mr:
                    scale = mr / top
            else:
                for rate, limit in zip((abs(yr), abs(ar), own_b, wr), mr, strict=True):
                    if rate > limit and limit / rate < scale:
                        scale = limit / rate
            if scale < 1.0:
                yr *= scale
                ar *= scale
                br *= scale
                pr *= scale
        avr = -l1 * sa * ar - l2 * sb * br - lat * yr
        avz = l1 * ca * ar + l2 * cb * br
        if wrist:
            avr -= sf * pr
            avz += cf * pr
            wr = pr - br if relative else pr
        else:
            wr = 0.0
        avt = u * yr
        return _new_tuple(
            SpatialRates,
            (
                yr,
                ar,
                br - ar if relative else br,
                wr,
                status,
                axis,
                scale,
                cp * avr - sp * avt,
                sp * avr + cp * avt,
                avz,
                pr,
            ),
        )

    def _max_rate(self, max_rate: Any) -> tuple[float, float, float, float] | None:
        if max_rate is None:
            return None
        n = len(self.joint_names)
        try:
            values = [float(v) for v in np.asarray(max_rate, dtype=np.float64).reshape(-1)]
        except (TypeError, ValueError, OverflowError):
            values = []
        if len(values) == 1:
            values = values * n
        if len(values) != n:
            raise InputError(
                f"max_rate must be None, one number, or {n} numbers (one per joint "
                f"{self.joint_names}, rad/s), got {max_rate!r}",
                "max_rate",
            )
        if not all(v > 0.0 for v in values):  # also rejects NaN
            raise InputError(
                f"max_rate must be positive (rad/s; inf for no limit), got {max_rate!r}",
                "max_rate",
            )
        if n == 3:
            values.append(math.inf)
        return values[0], values[1], values[2], values[3]

    def _joint_rates_checked(
        self,
        psi: Any,
        alpha: Any,
        beta: Any,
        vx: Any,
        vy: Any,
        vz: Any,
        wrist: Any,
        pitch_rate: Any,
        max_rate: Any,
    ) -> Any:
        if self.has_wrist and wrist is None:
            raise InputError(
                "this arm's tool is on a wrist joint: give wrist= (its angle, rad)", "wrist"
            )
        if not self.has_wrist and wrist is not None:
            raise InputError(
                "this arm has no wrist pitch joint (its tool is kept level): wrist= must be None",
                "wrist",
            )
        if not self.has_wrist and pitch_rate is not None:
            raise InputError(
                "this arm has no wrist pitch joint (its tool is kept level): it cannot "
                "take a pitch rate; pitch_rate must be None",
                "pitch_rate",
            )
        mr = self._max_rate(max_rate)
        args: dict[str, Any] = {
            "psi": psi,
            "alpha": alpha,
            "beta": beta,
            "vx": vx,
            "vy": vy,
            "vz": vz,
        }
        if self.has_wrist:
            args["wrist"] = wrist
            args["pitch_rate"] = 0.0 if pitch_rate is None else pitch_rate
        arrays = as_float_arrays(**args)
        if arrays[0].ndim == 0:
            f = [float(a) for a in arrays]
            th, pr = (f[6], f[7]) if self.has_wrist else (0.0, 0.0)
            return self._scalar(f[0], f[1], f[2], f[3], f[4], f[5], th, pr, mr)
        return self._batch(arrays, mr)

    def _batch(
        self, arrays: list[NDArray[np.float64]], mr: tuple[float, float, float, float] | None
    ) -> SpatialRatesArray:
        """The array path: compiled (numba) for large batches where available, else the
        scalar path's equations vectorised with numpy."""
        if arrays[0].size >= _NUMBA_MIN_SIZE:
            from armjog.core import _spatial_batch

            if _spatial_batch.available():
                compiled = _spatial_batch.joint_rates_numba(self, arrays, mr)
                if compiled is not None:
                    return compiled
        return self._batch_numpy(arrays, mr)

    def _batch_numpy(
        self, arrays: list[NDArray[np.float64]], mr: tuple[float, float, float, float] | None
    ) -> SpatialRatesArray:
        """The scalar path's equations, vectorised with numpy."""
        pair, su, _sz, wrist, length, tr, _th, band, band_sq, on_axis, lat = self._fast
        l1, l2, pband, relative, damp = pair
        psi, a, b = (_reduced(x) for x in arrays[:3])
        vx, vy, vz = arrays[3:6]
        if wrist:
            th = _reduced(arrays[6])
            pr = np.array(arrays[7], dtype=np.float64)
        else:
            pr = np.zeros(a.shape)
        if relative:
            b = a + b
        sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
        sp, cp = np.sin(psi), np.cos(psi)
        if wrist:
            phi = b + th if relative else th
            sf, cf = np.sin(phi) * length, np.cos(phi) * length
        else:
            sf, cf = np.zeros(a.shape), np.full(a.shape, tr)
        u = su + l1 * ca + l2 * cb + cf
        vr = cp * vx + sp * vy
        vt = cp * vy - sp * vx
        near_axis = np.abs(u) < band
        with np.errstate(divide="ignore", invalid="ignore"):
            yr = np.where(near_axis, vt * u / band_sq, vt / u)
        axis_code = near_axis.astype(np.uint8) + (np.abs(u) <= on_axis)
        vrw = vr + sf * pr + lat * yr
        vzw = vz - cf * pr if wrist else vz
        sd = sb * ca - cb * sa
        near = np.abs(sd) < pband
        with np.errstate(divide="ignore", invalid="ignore"):
            ar = (cb * vrw + sb * vzw) / (l1 * sd)
            br = -(ca * vrw + sa * vzw) / (l2 * sd)
        code = near.astype(np.uint8)
        if near.any():
            idx = np.nonzero(near)
            sd_ = sd[idx]
            ar[idx], br[idx] = damped(
                damp, sa[idx], ca[idx], sb[idx], cb[idx], sd_, vrw[idx], vzw[idx]
            )
            code[idx] += np.abs(sd_) <= SINGULAR_EPS
        if mr is not None:
            own_b = br - ar if relative else br
            wr = (pr - br if relative else pr) if wrist else np.zeros(a.shape)
            scale = np.ones(a.shape)
            with np.errstate(divide="ignore", over="ignore"):
                for rate, limit in ((yr, mr[0]), (ar, mr[1]), (own_b, mr[2]), (wr, mr[3])):
                    scale = np.minimum(scale, limit / np.abs(rate))
            yr = yr * scale
            ar = ar * scale
            br = br * scale
            pr = pr * scale
        else:
            scale = np.ones(a.shape)
        avr = -l1 * sa * ar - l2 * sb * br - sf * pr - lat * yr
        avz = l1 * ca * ar + l2 * cb * br + (cf * pr if wrist else 0.0)
        wr = (pr - br if relative else pr) if wrist else np.zeros(a.shape)
        avt = u * yr
        return SpatialRatesArray(
            yr,
            ar,
            br - ar if relative else br,
            wr,
            code,
            axis_code,
            scale,
            cp * avr - sp * avt,
            sp * avr + cp * avt,
            avz,
            pr if wrist else np.zeros(a.shape),
        )

    def velocity(self, q: Any, pdot: Any, max_rate: Any = None) -> SpatialRates:
        """:meth:`joint_rates` for one joint vector q and task velocity ṗ (vectors, in the
        orders of ``joint_names`` and ``task_names``); :func:`qdot` gives q̇ back as a
        vector."""
        qa = self._q(q).reshape(-1)
        m = len(self.task_names)
        pd = np.asarray(pdot, dtype=np.float64).reshape(-1)
        if pd.shape != (m,):
            raise InputError(f"pdot must be {m} numbers {self.task_names}, got {pdot!r}", "pdot")
        q_ = [float(v) for v in qa]
        v_ = [float(v) for v in pd]
        wrist = q_[3] if self.has_wrist else None
        pitch_rate = v_[3] if self.has_wrist else None
        r = self.joint_rates(q_[0], q_[1], q_[2], v_[0], v_[1], v_[2], wrist, pitch_rate, max_rate)
        assert isinstance(r, SpatialRates)
        return r


def qdot(arm: CylindricalArm, rates: SpatialRates) -> NDArray[np.float64]:
    """The joint rates as a vector in the order of ``arm.joint_names``."""
    out = [rates.yaw_rate, rates.alpha_rate, rates.beta_rate]
    if arm.has_wrist:
        out.append(rates.wrist_rate)
    return np.array(out)


def _reduced(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles reduced mod 2π where a sum of them could overflow (|x| ≥ 1e300), else x.

    Such angles mean nothing physically; this only keeps finite input from giving NaN.
    """
    if x.size and np.abs(x).max() >= 1e300:
        return np.fmod(x, _TWO_PI)
    return x


_sin = math.sin
_cos = math.cos
_new_tuple = tuple.__new__
