r"""Where a planned path may go: the jog loop's limits, checked on whole arrays of poses.

The same limits as the jog controller's (:mod:`armjog.control.limits`, under the same names,
which are the config keys): joint angles, the link angle β_abs − α, the reach annulus
|ℓ1 − ℓ2| ≤ r ≤ ℓ1 + ℓ2, the floor and the box. A path is checked on *one continuous
elbow branch*: with d = β_abs − α,

    cos d = (x² + y² − ℓ1² − ℓ2²) / (2 ℓ1 ℓ2),   d = σ·acos(cos d),
    α = atan2(y, x) − atan2(ℓ2 sin d, ℓ1 + ℓ2 cos d),   β_abs = α + d,

with σ = sign(sin d) fixed for the whole move and α, β unwrapped along the path starting
from the arm's pose — exactly the joint angles the controller's closed loop will produce.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig
from armjog.core.model import BRANCH_EPS

Array = NDArray[np.float64]

#: Limits are met within this tolerance (rad for angles, m for positions).
TOL = 1e-9

#: Violation codes, in the order they are checked; 0 means allowed.
LIMIT_NAMES: tuple[str, ...] = (
    "",
    "joints.alpha.min_deg",
    "joints.alpha.max_deg",
    "joints.beta.min_deg",
    "joints.beta.max_deg",
    "arm.link_angle_min_deg",
    "arm.link_angle_max_deg",
    "reach",
    "reach",
    "workspace.floor_m",
    "workspace.box",
    "singularity",
)
(
    OK,
    ALPHA_MIN,
    ALPHA_MAX,
    BETA_MIN,
    BETA_MAX,
    LINK_MIN,
    LINK_MAX,
    REACH_OUT,
    REACH_IN,
    FLOOR,
    BOX,
    BRANCH_SWITCH,
) = range(len(LIMIT_NAMES))


@dataclass(frozen=True)
class JointPath:
    """Joint angles along sampled tip points on one elbow branch.

    Attributes:
        alpha: α per point, rad (unwrapped).
        beta: β per point in the config's elbow convention, rad (unwrapped).
        reach: Violation code per point for the reach annulus (0, REACH_OUT, REACH_IN);
            out-of-reach points get the angles of the nearest reachable point.
    """

    alpha: Array
    beta: Array
    reach: NDArray[np.int_]


def _deg(rad: float) -> str:
    return f"{math.degrees(rad):.2f}°"


class PoseLimits:
    """Vectorised limit checks and inverse kinematics for one arm configuration."""

    def __init__(self, config: ArmConfig) -> None:
        self.config = config
        self.arm = config.arm
        self.l1, self.l2 = self.arm.l1, self.arm.l2
        self.relative = self.arm.elbow == "relative"
        ja, jb = config.joints["alpha"], config.joints["beta"]
        self.a_lo, self.a_hi = ja.min_rad, ja.max_rad
        self.b_lo, self.b_hi = jb.min_rad, jb.max_rad
        self.d_lo, self.d_hi = config.link_angle_min, config.link_angle_max
        self.floor = config.floor
        self.box = config.box
        self.r_max = self.arm.reach
        self.r_min = self.arm.inner_reach

    # ------------------------------------------------------------------ branches
    def preferred_sign(self, x: float, y: float) -> float:
        """The elbow branch σ the controller takes at a singular pose reaching (x, y):
        the config's ``elbow_preference`` (see :meth:`elbow_sign`)."""
        return self.elbow_sign(x, y, self.config.elbow_preference)

    @staticmethod
    def elbow_sign(x: float, y: float, side: str) -> float:
        """The elbow branch σ = sign(sin(β_abs − α)) that bends the elbow to ``side``
        ("up" or "down") of the base-to-tip line when reaching (x, y): "up" is σ = −1
        reaching toward +x, +1 toward −x, and −1 straight up (as
        ``JogController._preferred_sign``)."""
        phi = math.atan2(y, x)
        c = math.cos(phi)
        up = -1.0 if c > 1e-9 else 1.0 if c < -1e-9 else (1.0 if math.sin(phi) > 0 else -1.0)
        return up if side == "up" else -up

    def elbow_side(self, alpha: float, beta: float) -> str | None:
        """Which side the elbow of the pose (α, β) is on: "up", "down", or None at a
        singular pose (straight or folded), where it is on neither."""
        s = math.sin(self.arm.to_absolute(alpha, beta) - alpha)
        if abs(s) < BRANCH_EPS:
            return None
        x, y = self.arm.tip(alpha, beta)
        return "up" if (1.0 if s > 0 else -1.0) == self.elbow_sign(x, y, "up") else "down"

    def branch_sign(self, alpha: float, beta: float) -> float:
        """σ = sign(sin(β_abs − α)) of a pose; the preferred branch if it is singular."""
        s = math.sin(self.arm.to_absolute(alpha, beta) - alpha)
        if abs(s) < BRANCH_EPS:
            return self.preferred_sign(*self.arm.tip(alpha, beta))
        return 1.0 if s > 0 else -1.0

    # ------------------------------------------------------------------ kinematics
    def inverse(self, xy: Array, sign: float, near: tuple[float, float]) -> JointPath:
        """Joint angles for the points ``xy`` (shape (n, 2), m) on branch ``sign``,
        unwrapped continuously along the points, the first one nearest ``near``."""
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        cos_d = (r2 - self.l1 * self.l1 - self.l2 * self.l2) / (2.0 * self.l1 * self.l2)
        reach = np.zeros(len(x), dtype=int)
        reach[cos_d > 1.0 + 1e-12] = REACH_OUT
        reach[cos_d < -1.0 - 1e-12] = REACH_IN
        d = sign * np.arccos(np.clip(cos_d, -1.0, 1.0))
        alpha = np.arctan2(y, x) - np.arctan2(self.l2 * np.sin(d), self.l1 + self.l2 * np.cos(d))
        alpha = np.unwrap(alpha)
        alpha += 2.0 * math.pi * round((near[0] - alpha[0]) / (2.0 * math.pi))
        beta_abs = alpha + d
        beta = d if self.relative else beta_abs
        beta = np.unwrap(beta)
        beta += 2.0 * math.pi * round((near[1] - beta[0]) / (2.0 * math.pi))
        return JointPath(alpha, beta, reach)

    def forward(self, alpha: Array, beta: Array) -> Array:
        """Tip points (n, 2) in m for joint angles in the config's convention."""
        b = alpha + beta if self.relative else beta
        return np.stack(
            [
                self.l1 * np.cos(alpha) + self.l2 * np.cos(b),
                self.l1 * np.sin(alpha) + self.l2 * np.sin(b),
            ],
            axis=-1,
        )

    def link_angle(self, alpha: Array, beta: Array) -> Array:
        """d = β_abs − α, rad."""
        return beta if self.relative else beta - alpha

    # ------------------------------------------------------------------ checks
    def violations(
        self, alpha: Array, beta: Array, xy: Array, reach: NDArray[np.int_] | None = None
    ) -> NDArray[np.int_]:
        """The first limit each pose breaks, as a code into :data:`LIMIT_NAMES` (0: none).

        Reach, floor and box first (no elbow branch can help with those), then the
        joint and link-angle limits.
        """
        n = len(alpha)
        code = np.zeros(n, dtype=int)

        def mark(mask: NDArray[np.bool_], value: int) -> None:
            code[(code == OK) & mask] = value

        # Cartesian limits first: they hold on either branch, so they are the reason.
        x, y = xy[:, 0], xy[:, 1]
        if reach is not None:
            mark(reach == REACH_OUT, REACH_OUT)
            mark(reach == REACH_IN, REACH_IN)
        else:
            r = np.hypot(x, y)
            mark(r > self.r_max + TOL, REACH_OUT)
            mark(r < self.r_min - TOL, REACH_IN)
        if self.floor is not None:
            mark(y < self.floor - TOL, FLOOR)
        b = self.box
        if b is not None:
            outside = (
                (x < b.x_min - TOL)
                | (x > b.x_max + TOL)
                | (y < b.y_min - TOL)
                | (y > b.y_max + TOL)
            )
            mark(outside, BOX)
        mark(alpha < self.a_lo - TOL, ALPHA_MIN)
        mark(alpha > self.a_hi + TOL, ALPHA_MAX)
        mark(beta < self.b_lo - TOL, BETA_MIN)
        mark(beta > self.b_hi + TOL, BETA_MAX)
        d = self.link_angle(alpha, beta)
        if self.d_lo is not None:
            mark(d < self.d_lo - TOL, LINK_MIN)
        if self.d_hi is not None:
            mark(d > self.d_hi + TOL, LINK_MAX)
        return code

    def describe(self, code: int, alpha: float, beta: float, x: float, y: float) -> str:
        """What limit ``code`` means at this pose, with the value and the limit."""
        name = LIMIT_NAMES[code]
        d = beta if self.relative else beta - alpha
        if code == ALPHA_MIN:
            return f"alpha would be {_deg(alpha)}, below {name} = {_deg(self.a_lo)}"
        if code == ALPHA_MAX:
            return f"alpha would be {_deg(alpha)}, above {name} = {_deg(self.a_hi)}"
        if code == BETA_MIN:
            return f"beta would be {_deg(beta)}, below {name} = {_deg(self.b_lo)}"
        if code == BETA_MAX:
            return f"beta would be {_deg(beta)}, above {name} = {_deg(self.b_hi)}"
        if code == LINK_MIN and self.d_lo is not None:
            return f"the link angle would be {_deg(d)}, below {name} = {_deg(self.d_lo)}"
        if code == LINK_MAX and self.d_hi is not None:
            return f"the link angle would be {_deg(d)}, above {name} = {_deg(self.d_hi)}"
        r = math.hypot(x, y)
        if code == REACH_OUT:
            return (
                f"the point is {r:.4g} m from the base, beyond the reach "
                f"l1 + l2 = {self.r_max:.4g} m"
            )
        if code == REACH_IN:
            return (
                f"the point is {r:.4g} m from the base, inside the inner reach "
                f"|l1 - l2| = {self.r_min:.4g} m"
            )
        if code == FLOOR and self.floor is not None:
            return f"y = {y:.4g} m is below {name} = {self.floor:.4g} m"
        if code == BOX and self.box is not None:
            b = self.box
            return (
                f"the point is outside {name} x in [{b.x_min:.4g}, {b.x_max:.4g}] m, "
                f"y in [{b.y_min:.4g}, {b.y_max:.4g}] m"
            )
        if code == BRANCH_SWITCH:
            return (
                "the path passes through a singular pose (arm straight or folded) where "
                "the controller would switch to the preferred elbow branch; keep the path "
                "off the edge of the reach"
            )
        return name or "ok"


__all__ = ["LIMIT_NAMES", "TOL", "JointPath", "PoseLimits"]
