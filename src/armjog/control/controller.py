r"""The jog controller: one tick turns a commanded tip velocity into joint targets.

No clock, no I/O: :meth:`JogController.step` takes the command and the period Δt and
returns the new joint targets. Each tick:

1. **Limit the command**: |v| ≤ v_max (the tip speed limit); then, with ω = J⁺v from
   the core (exact, or damped near a singularity), if a joint would exceed its rate
   limit, v is scaled down uniformly so the tip keeps its direction.
2. **Commanded point** p_cmd ← p_cmd + v·Δt: the exact integral of the command, kept
   in the allowed region (reach, floor, box, joint and link-angle limits). Where a step
   would leave the region, the point goes to the nearest allowed point instead, so the
   tip slides along the limit with what remains of the command.
3. **Reference** p_ref follows p_cmd with |dv/dt| ≤ a_tip and a speed toward p_cmd of
   at most the braking speed √(2·a_tip·|p_cmd − p_ref|) (discrete form in
   :func:`braking_speed`): it slows smoothly into every limit, never passes p_cmd, and
   lands on it exactly when the command stops — so commands that sum to zero bring the
   tip back where it started (no drift).
4. **Closed loop**: the joint goals are the exact inverse kinematics of p_ref on the
   current elbow branch; at a singularity (stretched or folded) the branch is the
   configured ``elbow_preference``, so an inward command bends the elbow instead of
   stalling. Each joint moves toward its goal within its rate, acceleration and braking
   limits; a step that would break the floor or the box is shortened by bisection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from armjog.config import ArmConfig
from armjog.control.workspace import Workspace
from armjog.core import TwoLinkArm
from armjog.core.kinematics import STATUS_OK

#: Tick statuses. ok: the command is met. scaled: slowed to respect a speed or rate
#: limit. near_singular: near a singularity, part of the command is damped.
#: at_limit: a position limit (joint, link angle, floor, box, reach) is active and the
#: tip slides along it. stopped: no motion is commanded. timeout: the watchdog stopped
#: the arm (no fresh command). rejected: the last command was malformed; treated as stop.
#: fault: the backend failed; no motion is commanded.
TICK_STATUSES = (
    "ok", "scaled", "near_singular", "at_limit", "stopped", "timeout", "rejected", "fault",
)

#: |sin(β − α)| below which the elbow branch is taken from the preference.
BRANCH_EPS = 1e-6

#: Largest lead of the reference over the tip, as a fraction of the reach.
MAX_LEAD = 0.02

#: A joint step below this (rad) from rest is no step: targets stay exactly unchanged.
JOINT_EPS = 1e-12

#: Rate limits are met with this margin, so second-order effects stay inside them.
RATE_MARGIN = 0.98

#: The reference snaps onto the commanded point within this fraction of the reach.
SNAP = 1e-12


@dataclass(frozen=True)
class Tick:
    """What one controller tick did (angles rad, rates rad/s, positions m)."""

    alpha: float
    beta: float
    alpha_rate: float
    beta_rate: float
    x: float
    y: float
    ref_x: float
    ref_y: float
    vx: float
    vy: float
    status: str
    limit: str | None
    scale: float


def braking_speed(distance: float, accel: float, dt: float) -> float:
    """Largest speed from which a stop within ``distance`` is possible at ``accel``,
    decelerating by accel·Δt per tick: v·Δt/2 + v²/(2a) = d."""
    if distance <= 0.0:
        return 0.0
    return accel * (math.sqrt(0.25 * dt * dt + 2.0 * distance / accel) - 0.5 * dt)


class JogController:
    """Time-free jog controller for the planar arm (joints ``alpha`` and ``beta``).

    Args:
        config: Arm geometry and limits.
        alpha: Initial angle of link 1, rad.
        beta: Initial second angle, rad, in the config's elbow convention.
    """

    def __init__(self, config: ArmConfig, alpha: float, beta: float) -> None:
        self.config = config
        self.arm: TwoLinkArm = config.arm
        self.ws = Workspace(config, self.arm)
        ja, jb = config.joints["alpha"], config.joints["beta"]
        self.max_rate = (ja.max_rate, jb.max_rate)
        self.max_accel = (ja.max_accel, jb.max_accel)
        self.v_max = config.max_tip_speed
        # Tip acceleration the joints can give at mid reach.
        self.a_tip = min(self.max_accel) * 0.5 * self.arm.reach
        self.max_lead = MAX_LEAD * self.arm.reach
        self.reset(alpha, beta)

    # ------------------------------------------------------------------ state
    def reset(self, alpha: float, beta: float) -> None:
        """Start from the pose (alpha, beta) at rest, with the reference on the tip."""
        self.alpha = float(alpha)
        self.beta = float(beta)
        self.rate = (0.0, 0.0)
        self.v = (0.0, 0.0)
        self.ref = self.arm.tip(self.alpha, self.beta)
        self.cmd = self.ref
        self.sign = self._branch_sign(self.alpha, self.beta, self.ref)
        self.goal = (self.alpha, self.beta)

    def at_rest(self) -> bool:
        """True when nothing moves: rates zero and the reference on the commanded point."""
        return self.rate == (0.0, 0.0) and self.v == (0.0, 0.0) and self.ref == self.cmd

    def tip(self) -> tuple[float, float]:
        """The tip position of the current targets, m."""
        return self.arm.tip(self.alpha, self.beta)

    def _preferred_sign(self, ref: tuple[float, float]) -> float:
        """Sign of sin(β − α) that puts the elbow on the configured side.

        The elbow is counter-clockwise of the base-to-tip line iff sin(β − α) < 0;
        "up" means above that line: counter-clockwise when reaching toward +x,
        clockwise toward −x, and toward +x when reaching straight up.
        """
        phi = math.atan2(ref[1], ref[0])
        c = math.cos(phi)
        up = -1.0 if c > 1e-9 else 1.0 if c < -1e-9 else (1.0 if math.sin(phi) > 0 else -1.0)
        return up if self.config.elbow_preference == "up" else -up

    def _branch_sign(self, alpha: float, beta: float, ref: tuple[float, float]) -> float:
        s = math.sin(self.arm.to_absolute(alpha, beta) - alpha)
        if abs(s) < BRANCH_EPS:
            return self._preferred_sign(ref)
        return 1.0 if s > 0 else -1.0

    # ------------------------------------------------------------------ tick
    def step(self, vx: float, vy: float, dt: float) -> Tick:
        """Advance one tick with commanded tip velocity (vx, vy) m/s over ``dt`` s.

        The caller validates the command (finite numbers); a stop is (0, 0).
        """
        arm = self.arm
        ws = self.ws
        limit: str | None = None
        scaled = False
        if vx == 0.0 and vy == 0.0 and self.at_rest():
            x, y = arm.tip(self.alpha, self.beta)
            return Tick(self.alpha, self.beta, 0.0, 0.0, x, y, x, y, 0.0, 0.0, "stopped", None, 1.0)

        # 1. Speed limit, then rate limits by uniform scaling (direction kept).
        speed = math.hypot(vx, vy)
        if speed > self.v_max:
            vx, vy = vx * self.v_max / speed, vy * self.v_max / speed
            scaled = True
            limit = "workspace.max_tip_speed_mps"
        r = arm.joint_rates(self.alpha, self.beta, vx, vy)
        near_singular = r.status != STATUS_OK
        k = 1.0
        for w, m in ((r.alpha_rate, self.max_rate[0]), (r.beta_rate, self.max_rate[1])):
            if abs(w) * k > RATE_MARGIN * m:
                k = RATE_MARGIN * m / abs(w)
        if k < 1.0:
            vx, vy = vx * k, vy * k
            scaled = True
            limit = limit or "joint_rate"

        # 2. The commanded point: exact integral, kept in the allowed region.
        tx, ty = arm.tip(self.alpha, self.beta)
        cx, cy = self.cmd
        hit = None
        if vx != 0.0 or vy != 0.0:
            cx, cy, hit = self._constrain(cx + vx * dt, cy + vy * dt)
            if hit is not None:
                limit = hit
            cx, cy = self._leash(cx, cy, tx, ty)
            self.cmd = (cx, cy)

        # 3. The reference: bounded acceleration, braking speed toward the point.
        sx, sy = self.ref
        ex, ey = cx - sx, cy - sy
        dist = math.hypot(ex, ey)
        wx = wy = 0.0
        if dist > 0.0:
            want = min(self.v_max, braking_speed(dist, self.a_tip, dt), dist / dt)
            wx, wy = ex * want / dist, ey * want / dist
        dvx, dvy = wx - self.v[0], wy - self.v[1]
        dv = math.hypot(dvx, dvy)
        dv_max = self.a_tip * dt
        if dv > dv_max:
            dvx, dvy = dvx * dv_max / dv, dvy * dv_max / dv
        nx, ny = sx + (self.v[0] + dvx) * dt, sy + (self.v[1] + dvy) * dt
        if math.hypot(cx - nx, cy - ny) <= SNAP * arm.reach:
            nx, ny = cx, cy
        nx, ny, _ = ws.project_tip(nx, ny)
        nx, ny = self._leash(nx, ny, tx, ty)
        self.v = ((nx - sx) / dt, (ny - sy) / dt)
        self.ref = (nx, ny)

        return self._close_loop(nx, ny, dt, hit, limit, near_singular, scaled, k, vx, vy)

    def track(self, x: float, y: float, dt: float) -> Tick:
        """Advance one tick with the reference placed at (x, y) m directly.

        For planned moves whose path is already smooth and within the limits (the
        moves layer checks that): the point is still kept in the allowed region and
        the joints still obey every rate, acceleration and position limit.
        """
        sx, sy = self.ref
        nx, ny, hit = self._constrain(x, y)
        self.cmd = (nx, ny)
        self.v = ((nx - sx) / dt, (ny - sy) / dt)
        self.ref = (nx, ny)
        r = self.arm.joint_rates(self.alpha, self.beta, self.v[0], self.v[1])
        return self._close_loop(
            nx, ny, dt, hit, hit, r.status != STATUS_OK, False, 1.0, self.v[0], self.v[1]
        )

    def _close_loop(
        self,
        nx: float,
        ny: float,
        dt: float,
        hit: str | None,
        limit: str | None,
        near_singular: bool,
        scaled: bool,
        k: float,
        vx: float,
        vy: float,
    ) -> Tick:
        """Step 4: joints toward the exact IK of the reference (nx, ny), within limits."""
        arm = self.arm
        ws = self.ws
        self.sign = self._branch_sign(self.alpha, self.beta, (nx, ny))
        ga, gb = ws.solve(nx, ny, self.sign, (self.alpha, self.beta))
        ga, gb, jhit = ws.clamp_joints(nx, ny, ga, gb)
        ff_a, ff_b = (ga - self.goal[0]) / dt, (gb - self.goal[1]) / dt
        self.goal = (ga, gb)
        new_a, rate_a = self._joint_step(0, self.alpha, ga, ff_a, self.rate[0], dt)
        new_b, rate_b = self._joint_step(1, self.beta, gb, ff_b, self.rate[1], dt)
        broken = ws.violation(new_a, new_b)
        if broken is not None:
            new_a, new_b = self._bisect(new_a, new_b)
            rate_a, rate_b = (new_a - self.alpha) / dt, (new_b - self.beta) / dt
            jhit = jhit or broken
        if jhit is not None:
            limit = jhit
        self.alpha, self.beta = new_a, new_b
        self.rate = (rate_a, rate_b)

        x, y = arm.tip(new_a, new_b)
        moving = rate_a != 0.0 or rate_b != 0.0 or vx != 0.0 or vy != 0.0
        if hit is not None or jhit is not None:
            status = "at_limit"
        elif near_singular and moving:
            status = "near_singular"
        elif scaled:
            status = "scaled"
        elif moving:
            status = "ok"
        else:
            status = "stopped"
        return Tick(new_a, new_b, rate_a, rate_b, x, y, nx, ny, vx, vy, status, limit, k)

    # ------------------------------------------------------------------ helpers
    def _leash(self, x: float, y: float, tx: float, ty: float) -> tuple[float, float]:
        """Keep (x, y) within ``max_lead`` of the tip (tx, ty): never run away from an
        arm that cannot follow (this is the one place a limit may cost exactness)."""
        lead = math.hypot(x - tx, y - ty)
        if lead > self.max_lead:
            return tx + (x - tx) * self.max_lead / lead, ty + (y - ty) * self.max_lead / lead
        return x, y

    def _constrain(self, x: float, y: float) -> tuple[float, float, str | None]:
        """Nearest allowed point to (x, y): Cartesian limits, then joint limits on the
        elbow branch the arm would take there."""
        ws = self.ws
        x, y, hit = ws.project_tip(x, y)
        sign = self._branch_sign(self.alpha, self.beta, (x, y))
        a, b = ws.solve(x, y, sign, (self.alpha, self.beta))
        a2, b2, jhit = ws.clamp_joints(x, y, a, b)
        if jhit is not None:
            x, y = self.arm.tip(a2, b2)
            x, y, _ = ws.project_tip(x, y)
            if ws.violation(a2, b2) is not None:  # a corner of two limits: stay put
                return self.cmd[0], self.cmd[1], jhit
            hit = jhit
        return x, y, hit

    def _joint_step(
        self, i: int, q: float, goal: float, goal_rate: float, prev_rate: float, dt: float
    ) -> tuple[float, float]:
        """Move joint i from q toward a goal moving at goal_rate.

        rate = goal_rate + e/Δt with the error part e/Δt capped by the braking speed
        for |e|, so a jump of the goal is approached without overshoot; then
        |rate| ≤ max rate, |Δrate| ≤ a·Δt, and braking before both position limits.
        Returns (new q, rate).
        """
        ws = self.ws
        lo, hi = (ws.a_lo, ws.a_hi) if i == 0 else (ws.b_lo, ws.b_hi)
        m, a = self.max_rate[i], self.max_accel[i]
        e = goal - q
        correction = e / dt
        brake = braking_speed(abs(e), a, dt)
        if abs(correction) > brake:
            correction = math.copysign(brake, e)
        want = goal_rate + correction
        want = max(-m, min(m, want))
        want = min(want, braking_speed(hi - q, a, dt))
        want = max(want, -braking_speed(q - lo, a, dt))
        rate = max(prev_rate - a * dt, min(prev_rate + a * dt, want))
        if abs(rate) * dt < JOINT_EPS and abs(prev_rate) * dt < JOINT_EPS:
            rate = 0.0  # arrived: hold the target exactly instead of dithering by ulps
        new_q = min(hi, max(lo, q + rate * dt))
        return new_q, (new_q - q) / dt

    def _bisect(self, a1: float, b1: float) -> tuple[float, float]:
        """Largest fraction of the step from the current pose toward (a1, b1) that
        keeps every limit (the current pose is allowed)."""
        a0, b0 = self.alpha, self.beta
        lo, hi = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if self.ws.violation(a0 + mid * (a1 - a0), b0 + mid * (b1 - b0)) is None:
                lo = mid
            else:
                hi = mid
        return a0 + lo * (a1 - a0), b0 + lo * (b1 - b0)
