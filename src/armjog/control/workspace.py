"""Where the tip may be: reach, floor, box, joint limits and link-angle limits.

Pure geometry, no time. :meth:`Workspace.project` moves a wanted tip position to the
nearest point it can find that satisfies every limit (sliding along the limit it hit),
and :meth:`Workspace.solve` gives the joint angles for a tip position on a chosen elbow
branch, unwrapped to the joint ranges.

**A pose outside the limits** (bus servos powered up just past a soft limit, a tip
resting on the table below ``floor_m``) is admitted rather than frozen:
:meth:`Workspace.admit` widens each limit the pose breaks to the pose itself, and
:meth:`Workspace.tighten`, after every step, ratchets each widened bound back toward
its configured value as far as the pose has come, never outward. With g_i(q) the
excess of limit i (β − β_max, floor − y, x − x_max, …; ≤ 0 when it holds), the
allowed poses are then those with g_i(q′) ≤ max(0, min of g_i over the poses so far):
no broken limit gets worse, none that holds is broken. Every check the controller
makes against the workspace (joint clamps, projections, braking distances, bisections)
simply sees a wall at the pose, and the tip slides along it. Once the pose is back
inside, every bound is the configured value again (the same floats) and nothing
differs from an arm that started inside. The reach is never broken by a real pose.
"""

from __future__ import annotations

import math
from typing import TypeVar

from armjog.config import ArmConfig, Box
from armjog.core import TwoLinkArm

TAU = 2.0 * math.pi

T = TypeVar("T")

#: Tolerance of the limit checks (rad or m): a pose this close to a limit is on it.
TOL = 1e-12


def _set(value: T | None) -> T:
    assert value is not None  # a configured limit's bound
    return value


def _deg(rad: float) -> str:
    return f"{math.degrees(rad):.2f}°"


def unwrap_near(angle: float, reference: float) -> float:
    """``angle`` plus the multiple of 2π that brings it closest to ``reference``."""
    return angle + TAU * round((reference - angle) / TAU)


class Workspace:
    """The set of allowed tip positions and joint angles of one arm."""

    def __init__(self, config: ArmConfig, arm: TwoLinkArm | None = None) -> None:
        self.arm = arm or config.arm
        self.config = config
        ja, jb = config.joints["alpha"], config.joints["beta"]
        self.a_lo, self.a_hi = ja.min_rad, ja.max_rad
        self.b_lo, self.b_hi = jb.min_rad, jb.max_rad
        self.floor = config.floor
        self.box = config.box
        self.d_lo = config.link_angle_min
        self.d_hi = config.link_angle_max
        self.r_max = self.arm.reach
        self.r_min = self.arm.inner_reach
        self.relative = self.arm.elbow == "relative"
        #: The configured bounds; the attributes above may be widened to admit a pose
        #: that is outside them (:meth:`admit`).
        self.configured = (
            self.a_lo,
            self.a_hi,
            self.b_lo,
            self.b_hi,
            self.d_lo,
            self.d_hi,
            self.floor,
            self.box,
        )

    def tip(self, alpha: float, beta: float) -> tuple[float, float]:
        """Tip position, as :meth:`TwoLinkArm.tip` for floats, without its input checks
        (the control loop's hot path; its inputs are its own)."""
        l1, l2 = self.arm.l1, self.arm.l2
        b = alpha + beta if self.relative else beta
        return l1 * math.cos(alpha) + l2 * math.cos(b), l1 * math.sin(alpha) + l2 * math.sin(b)

    # ------------------------------------------------------------------ checks
    def tip_violation(self, x: float, y: float, tol: float = 1e-12) -> str | None:
        """The name of the Cartesian limit (x, y) breaks, or None."""
        r = math.hypot(x, y)
        if r > self.r_max * (1 + tol) + tol:
            return "reach"
        if self.floor is not None and y < self.floor - tol:
            return "workspace.floor_m"
        b = self.box
        if b is not None and not (
            b.x_min - tol <= x <= b.x_max + tol and b.y_min - tol <= y <= b.y_max + tol
        ):
            return "workspace.box"
        return None

    def joint_violation(self, alpha: float, beta: float, tol: float = 1e-12) -> str | None:
        """The name of the joint limit (alpha, beta) breaks, or None."""
        if alpha < self.a_lo - tol:
            return "joints.alpha.min_deg"
        if alpha > self.a_hi + tol:
            return "joints.alpha.max_deg"
        if beta < self.b_lo - tol:
            return "joints.beta.min_deg"
        if beta > self.b_hi + tol:
            return "joints.beta.max_deg"
        d = beta if self.relative else beta - alpha
        if self.d_lo is not None and d < self.d_lo - tol:
            return "arm.link_angle_min_deg"
        if self.d_hi is not None and d > self.d_hi + tol:
            return "arm.link_angle_max_deg"
        return None

    def violation(self, alpha: float, beta: float) -> str | None:
        """The first limit the pose (alpha, beta) breaks, or None if it is allowed."""
        v = self.joint_violation(alpha, beta)
        if v is not None:
            return v
        return self.tip_violation(*self.tip(alpha, beta))

    # ------------------------------------------------------------------ outside
    def admit(self, alpha: float, beta: float) -> str | None:
        """Start from the configured limits, widening each one the pose (alpha, beta)
        breaks to exactly the pose. Returns the first broken limit's name (the order of
        :meth:`violation`), or None when the pose is inside (nothing is widened)."""
        return self._widen(alpha, beta, fresh=True)

    def tighten(self, alpha: float, beta: float) -> str | None:
        """After a step to (alpha, beta): move each widened bound back toward its
        configured value as far as the pose has come (never outward, so a step within
        the tolerance of a check cannot creep outward tick by tick); a limit the pose
        satisfies again gets its configured value. Returns the first limit still
        broken, or None when the pose is back inside: every bound is configured again."""
        return self._widen(alpha, beta, fresh=False)

    def _widen(self, alpha: float, beta: float, fresh: bool) -> str | None:
        a_lo, a_hi, b_lo, b_hi, d_lo, d_hi, floor, box = self.configured
        x, y = self.tip(alpha, beta)
        d = beta if self.relative else beta - alpha
        broken: str | None = None

        def lower(limit: float, now: float, q: float, name: str) -> float:
            # q must not go below the bound: a broken one stays at the best q so far.
            nonlocal broken
            if q >= limit - TOL:
                return limit
            broken = broken or name
            return q if fresh else min(limit, max(now, q))

        def upper(limit: float, now: float, q: float, name: str) -> float:
            nonlocal broken
            if q <= limit + TOL:
                return limit
            broken = broken or name
            return q if fresh else max(limit, min(now, q))

        self.a_lo = lower(a_lo, self.a_lo, alpha, "joints.alpha.min_deg")
        self.a_hi = upper(a_hi, self.a_hi, alpha, "joints.alpha.max_deg")
        self.b_lo = lower(b_lo, self.b_lo, beta, "joints.beta.min_deg")
        self.b_hi = upper(b_hi, self.b_hi, beta, "joints.beta.max_deg")
        # A bound that is configured is never None (only its value is widened).
        if d_lo is not None:
            self.d_lo = lower(d_lo, _set(self.d_lo), d, "arm.link_angle_min_deg")
        if d_hi is not None:
            self.d_hi = upper(d_hi, _set(self.d_hi), d, "arm.link_angle_max_deg")
        if floor is not None:
            self.floor = lower(floor, _set(self.floor), y, "workspace.floor_m")
        if box is not None:
            b = _set(self.box)
            widened = Box(
                lower(box.x_min, b.x_min, x, "workspace.box"),
                upper(box.x_max, b.x_max, x, "workspace.box"),
                lower(box.y_min, b.y_min, y, "workspace.box"),
                upper(box.y_max, b.y_max, y, "workspace.box"),
            )
            self.box = box if widened == box else widened
        return broken

    def within_walls(self, x: float, y: float) -> tuple[float, float]:
        """(x, y) clamped to the floor and the box only, and unchanged (the same
        floats) when it is within them."""
        if self.floor is not None and y < self.floor:
            y = self.floor
        b = self.box
        if b is not None:
            x, y = min(b.x_max, max(b.x_min, x)), min(b.y_max, max(b.y_min, y))
        return x, y

    def describe_broken(self, alpha: float, beta: float) -> list[str]:
        """Every configured limit the pose (alpha, beta) breaks, each said in words with
        its config key, the pose's value and the limit's (for a warning)."""
        a_lo, a_hi, b_lo, b_hi, d_lo, d_hi, floor, box = self.configured
        x, y = self.tip(alpha, beta)
        d = beta if self.relative else beta - alpha
        link = "β" if self.relative else "β − α"
        out = []
        for q, lo, hi, what, key in (
            (alpha, a_lo, a_hi, "α", "joints.alpha"),
            (beta, b_lo, b_hi, "β", "joints.beta"),
        ):
            if q < lo - TOL:
                out.append(f"{what} = {_deg(q)} is below {key}.min_deg = {_deg(lo)}")
            elif q > hi + TOL:
                out.append(f"{what} = {_deg(q)} is above {key}.max_deg = {_deg(hi)}")
        if d_lo is not None and d < d_lo - TOL:
            out.append(
                f"the link angle {link} = {_deg(d)} is below arm.link_angle_min_deg = {_deg(d_lo)}"
            )
        if d_hi is not None and d > d_hi + TOL:
            out.append(
                f"the link angle {link} = {_deg(d)} is above arm.link_angle_max_deg = {_deg(d_hi)}"
            )
        if floor is not None and y < floor - TOL:
            out.append(
                f"the tip is at y = {y * 1000:.1f} mm, below workspace.floor_m = "
                f"{floor * 1000:.1f} mm"
            )
        if box is not None and not (
            box.x_min - TOL <= x <= box.x_max + TOL and box.y_min - TOL <= y <= box.y_max + TOL
        ):
            out.append(
                f"the tip at ({x * 1000:.1f}, {y * 1000:.1f}) mm is outside workspace.box "
                f"(x {box.x_min * 1000:.1f} to {box.x_max * 1000:.1f} mm, "
                f"y {box.y_min * 1000:.1f} to {box.y_max * 1000:.1f} mm)"
            )
        return out

    # ------------------------------------------------------------------ solving
    def solve(
        self, x: float, y: float, sign: float, near: tuple[float, float]
    ) -> tuple[float, float]:
        """Joint angles for tip (x, y) on elbow branch ``sign`` (the sign of
        sin(β_abs − α)), each unwrapped to lie closest to ``near``. The point must be
        within the annulus (callers project first)."""
        arm = self.arm
        r = math.hypot(x, y)
        if r > self.r_max:
            x, y = x * self.r_max / r, y * self.r_max / r
        elif r < self.r_min:
            if r == 0.0:
                x, y = self.r_min, 0.0
            else:
                x, y = x * self.r_min / r, y * self.r_min / r
        a, b = arm.inverse(x, y, sign)
        a = unwrap_near(a, near[0])
        b = unwrap_near(b, near[1])
        return a, b

    def _alpha_for(self, x: float, y: float, d: float) -> float:
        """α putting the tip in the direction of (x, y) when β_abs − α = d."""
        l1, l2 = self.arm.l1, self.arm.l2
        return math.atan2(y, x) - math.atan2(l2 * math.sin(d), l1 + l2 * math.cos(d))

    def _beta_abs(self, alpha: float, beta: float) -> float:
        return alpha + beta if self.relative else beta

    def _from_abs(self, alpha: float, beta_abs: float) -> float:
        return beta_abs - alpha if self.relative else beta_abs

    def clamp_joints(
        self, x: float, y: float, alpha: float, beta: float
    ) -> tuple[float, float, str | None]:
        """If (alpha, beta), the IK of (x, y), breaks a joint or link-angle limit, move
        the pose along that limit to where the tip comes closest to (x, y).

        With α held at a limit the tip lies on the circle of radius ℓ2 about the elbow;
        with β held (absolute) it lies on the circle of radius ℓ1 about ℓ2·e_β; with the
        link angle d held it lies on a circle about the base. Returns the new pose and
        the name of the limit that was hit (None if none).
        """
        l1, l2 = self.arm.l1, self.arm.l2
        hit = None
        for _ in range(3):
            v = self.joint_violation(alpha, beta, tol=0.0)
            if v is None:
                break
            hit = v
            if v.startswith("joints.alpha"):
                alpha = self.a_lo if v.endswith("min_deg") else self.a_hi
                ex, ey = l1 * math.cos(alpha), l1 * math.sin(alpha)
                b_abs = math.atan2(y - ey, x - ex)
                b_abs = unwrap_near(b_abs, self._beta_abs(alpha, beta))
                beta = self._from_abs(alpha, b_abs)
            elif v.startswith("joints.beta"):
                beta = self.b_lo if v.endswith("min_deg") else self.b_hi
                if self.relative:
                    new_a = self._alpha_for(x, y, beta)
                else:
                    bx, by = l2 * math.cos(beta), l2 * math.sin(beta)
                    new_a = math.atan2(y - by, x - bx)
                alpha = unwrap_near(new_a, alpha)
            else:
                d = self.d_lo if v.endswith("min_deg") else self.d_hi
                if d is None:  # pragma: no cover - joint_violation names only set limits
                    break
                alpha = unwrap_near(self._alpha_for(x, y, d), alpha)
                beta = self._from_abs(alpha, alpha + d)
        # Both joints at limits may leave a pose still outside: keep it clamped.
        alpha = min(self.a_hi, max(self.a_lo, alpha))
        beta = min(self.b_hi, max(self.b_lo, beta))
        return alpha, beta, hit

    def project_tip(self, x: float, y: float) -> tuple[float, float, str | None]:
        """Nearest point satisfying reach, floor and box (in that order, twice)."""
        hit = None
        for _ in range(2):
            r = math.hypot(x, y)
            if r > self.r_max:
                x, y, hit = x * self.r_max / r, y * self.r_max / r, "reach"
            elif r < self.r_min:
                if r == 0.0:
                    x, y = self.r_min, 0.0
                else:
                    x, y = x * self.r_min / r, y * self.r_min / r
                hit = "reach"
            if self.floor is not None and y < self.floor:
                y, hit = self.floor, "workspace.floor_m"
            b = self.box
            if b is not None:
                cx, cy = min(b.x_max, max(b.x_min, x)), min(b.y_max, max(b.y_min, y))
                if (cx, cy) != (x, y):
                    x, y, hit = cx, cy, "workspace.box"
        return x, y, hit
