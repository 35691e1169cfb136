"""Where the tip may be: reach, floor, box, joint limits and link-angle limits.

Pure geometry, no time. :meth:`Workspace.project` moves a wanted tip position to the
nearest point it can find that satisfies every limit (sliding along the limit it hit),
and :meth:`Workspace.solve` gives the joint angles for a tip position on a chosen elbow
branch, unwrapped to the joint ranges.
"""

from __future__ import annotations

import math

from armjog.config import ArmConfig
from armjog.core import TwoLinkArm

TAU = 2.0 * math.pi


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
