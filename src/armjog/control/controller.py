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
5. **No going back**: sliding along a limit never includes moving backwards. Under a
   jog command, a step whose tip displacement has a negative component along the
   command (beyond rounding) is not taken — unless the tip was already moving back
   (braking after a change of command). Instead the joints brake, their rates scaled
   down alike within their accelerations, and hold at rest until a step toward the
   goal no longer goes back. This is the corner rule: where the only joint motion left
   (a joint on its stop, the elbow branch kept) would move the tip back, e.g. at the
   folded pose with alpha on its stop, the tip stops there instead of sliding back.
   When the joints are already fast as the step turns back, the braking itself may
   still take the tip back a little (a joint reaching its stop while braking).

**Starting outside the limits.** Bus servos report where they are, which may be just
past a soft limit (an elbow at −5° with ``joints.beta.max_deg = −10``) or with the tip
on the table below ``floor_m``. Such a pose is not frozen: every limit it breaks is
widened to the pose itself (:meth:`Workspace.admit`), and after each step it is
tightened again as far as the pose has come back (:meth:`Workspace.tighten`). With
g_i(q) ≤ 0 the condition of limit i (e.g. g = β − β_max, g = floor − y), a step
q → q′ is allowed iff g_i(q′) ≤ max(0, min over the poses so far of g_i): no broken
limit gets worse and no satisfied one is broken. Every step above then works as it does
at a wall (the tip slides with what remains of the command, joints brake before the
widened bound), nothing moves without a command, and every tick reports ``at_limit``
with ``limit`` the first broken limit until the pose is inside; from then on the limits
are the configured ones again and nothing differs from an arm that started inside.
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
#: fault: the backend failed; no motion is commanded. starting: hobby servos are
#: still creeping to the start pose; jog commands wait.
TICK_STATUSES = (
    "starting",
    "ok",
    "scaled",
    "near_singular",
    "at_limit",
    "stopped",
    "timeout",
    "rejected",
    "fault",
)

#: |sin(β − α)| below which the elbow branch is taken from the preference.
BRANCH_EPS = 1e-6

#: Largest lead of the reference over the tip, as a fraction of the reach.
MAX_LEAD = 0.02

#: The joint goal of a tick is at most this many ticks of full tip speed ahead.
GOAL_TICKS = 4.0

#: Default tip acceleration, as a share of what the weaker joint gives through the
#: shorter link (so the joints can follow it everywhere but near a singularity).
TIP_ACCEL_SHARE = 0.9

#: After this many ticks without any motion while the reference is elsewhere, the
#: controller gives the unreachable rest of the reference up.
STALL_TICKS = 20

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
    """Largest speed v from which a stop within ``distance`` is possible when the speed
    drops by u = accel·Δt each tick.

    Moving v, v − u, …, v − n·u for n + 1 ticks (n = ⌊v/u⌋) covers
    Δt·((n + 1)·v − u·n(n + 1)/2); setting that to the distance d gives
    v = (d/Δt + u·n(n + 1)/2) / (n + 1), with n chosen so that n·u ≤ v ≤ (n + 1)·u.
    It is exact for the discrete ticks (≈ √(2·a·d) for large d), so a joint or the
    reference arrives at a limit with every deceleration within the limit.
    """
    if distance <= 0.0:
        return 0.0
    u = accel * dt
    d = distance / dt
    n = max(0, int(math.sqrt(2.0 * d / u + 0.25) - 0.5))
    for _ in range(4):
        v = (d + u * n * (n + 1) / 2.0) / (n + 1)
        if v < n * u and n > 0:
            n -= 1
        elif v > (n + 1) * u:
            n += 1
        else:
            break
    return v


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
        # Tip acceleration: the configured one, or most of what the weaker joint gives
        # through the shorter link, so the joints can follow it away from singularities.
        self.a_tip = config.max_tip_accel or TIP_ACCEL_SHARE * min(self.max_accel) * min(
            self.arm.l1, self.arm.l2
        )
        self.max_lead = MAX_LEAD * self.arm.reach
        # The commanded point may lead the reference by the braking distance at full
        # speed (the follower's natural lag) plus the same margin.
        self.cmd_lead = self.v_max**2 / (2.0 * self.a_tip) + self.max_lead
        # How far ahead of the tip one tick's joint goal may be, m.
        self.goal_reach = GOAL_TICKS * self.v_max * config.dt
        self.reset(alpha, beta)

    # ------------------------------------------------------------------ state
    def reset(self, alpha: float, beta: float) -> None:
        """Start from the pose (alpha, beta) at rest, with the reference on the tip."""
        self.alpha = float(alpha)
        self.beta = float(beta)
        self.rate = (0.0, 0.0)
        self.v = (0.0, 0.0)
        self.ref = self.ws.tip(self.alpha, self.beta)
        self.cmd = self.ref
        self.sign = self._branch_sign(self.alpha, self.beta, self.ref)
        self.goal = (self.alpha, self.beta)
        self.stalled = 0
        self.last_step = (0.0, 0.0)  # the tip's displacement in the last tick, m
        self.holding = False  # braking: the only motion left would go back
        #: The first limit the pose breaks (a config key), or None: inside the limits.
        #: A pose outside is admitted by widening the broken limits to it; each step may
        #: then not make them worse, and they tighten as the pose comes back in.
        self.outside = self.ws.admit(self.alpha, self.beta)

    def outside_notice(self) -> str | None:
        """What is wrong when the pose is outside its limits, in words (for a warning),
        or None when it is inside."""
        if self.outside is None:
            return None
        broken = "; ".join(self.ws.describe_broken(self.alpha, self.beta))
        return (
            f"the arm is outside its limits: {broken}. It moves only as far as a jog "
            "takes it back inside (a step that would go further out is cut as at a wall); "
            f"until it is inside, the status is at_limit with limit {self.outside}"
        )

    def at_rest(self) -> bool:
        """True when nothing moves: rates zero and the reference on the commanded point."""
        return self.rate == (0.0, 0.0) and self.v == (0.0, 0.0) and self.ref == self.cmd

    def tip(self) -> tuple[float, float]:
        """The tip position of the current targets, m."""
        return self.ws.tip(self.alpha, self.beta)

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
            x, y = ws.tip(self.alpha, self.beta)
            if self.outside is not None:
                status, limit = "at_limit", self.outside
            else:
                status = "stopped"
            return Tick(self.alpha, self.beta, 0.0, 0.0, x, y, x, y, 0.0, 0.0, status, limit, 1.0)

        # 1. Speed limit, then rate limits by uniform scaling (direction kept).
        speed = math.hypot(vx, vy)
        if speed > self.v_max:
            vx, vy = vx * self.v_max / speed, vy * self.v_max / speed
            scaled = True
            limit = "workspace.max_tip_speed_mps"
        k, near_singular = self._rate_scale(vx, vy)
        if k < 1.0:
            vx, vy = vx * k, vy * k
            scaled = True
            limit = limit or "joint_rate"

        # 2. The commanded point: exact integral, kept in the allowed region.
        tx, ty = ws.tip(self.alpha, self.beta)
        cx, cy = self.cmd
        hit = None
        if vx != 0.0 or vy != 0.0:
            cx, cy, hit = self._constrain(cx + vx * dt, cy + vy * dt)
            if hit is not None:
                limit = hit
            cx, cy = self._leash(cx, cy, *self.ref, self.cmd_lead)
            self.cmd = (cx, cy)

        # 3. The reference: bounded acceleration, braking speed toward the point.
        sx, sy = self.ref
        ex, ey = cx - sx, cy - sy
        dist = math.hypot(ex, ey)
        wx = wy = 0.0
        if dist > 0.0:
            want = min(self.v_max, braking_speed(dist, self.a_tip, dt), dist / dt)
            wx, wy = ex * want / dist, ey * want / dist
            wx, wy = self._brake_walls(sx, sy, wx, wy, dt)
            # The reference's own velocity must be one the joints can give.
            f, _ = self._rate_scale(wx, wy)
            wx, wy = wx * f, wy * f
        dvx, dvy = wx - self.v[0], wy - self.v[1]
        dv = math.hypot(dvx, dvy)
        dv_max = self.a_tip * dt
        if dv > dv_max:
            dvx, dvy = dvx * dv_max / dv, dvy * dv_max / dv
        nx, ny = sx + (self.v[0] + dvx) * dt, sy + (self.v[1] + dvy) * dt
        nx, ny, _ = ws.project_tip(nx, ny)
        # Snap after projecting: the commanded point is allowed already, and projecting
        # it again may move it by an ulp (on the reach circles), so that the reference
        # never landed on it and the arm never came to rest.
        if math.hypot(cx - nx, cy - ny) <= SNAP * arm.reach:
            nx, ny = cx, cy
        nx, ny = self._leash(nx, ny, tx, ty, self.max_lead)
        self.v = ((nx - sx) / dt, (ny - sy) / dt)
        self.ref = (nx, ny)

        return self._close_loop(
            nx, ny, dt, hit, limit, near_singular, scaled, k, vx, vy, guard=True
        )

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
        guard: bool = False,
    ) -> Tick:
        """Step 4: joints toward the exact IK of the reference (nx, ny), within limits."""
        ws = self.ws
        # The goal is the reference, or when the tip lags far behind it, the point a
        # short way toward it on the straight line: a long straight step in joint space
        # would bend the tip's path (into a wall, or just off the line).
        gx, gy = self._leash(nx, ny, *ws.tip(self.alpha, self.beta), self.goal_reach)
        self.sign = self._branch_sign(self.alpha, self.beta, (gx, gy))
        ga, gb = ws.solve(gx, gy, self.sign, (self.alpha, self.beta))
        ga, gb, jhit = ws.clamp_joints(gx, gy, ga, gb)
        ff_a, ff_b = (ga - self.goal[0]) / dt, (gb - self.goal[1]) / dt
        self.goal = (ga, gb)
        want_a = self._want_rate(0, self.alpha, ga, ff_a, dt)
        want_b = self._want_rate(1, self.beta, gb, ff_b, dt)
        # The tip speed limit holds for the joints' own motion too (catching up after
        # a limit, bending out of a singularity): slow both wanted rates alike.
        j00, j01, j10, j11 = self._jac()
        tip_speed = math.hypot(j00 * want_a + j01 * want_b, j10 * want_a + j11 * want_b)
        if tip_speed > self.v_max:
            f = self.v_max / tip_speed
            want_a, want_b = want_a * f, want_b * f
            limit = limit or "workspace.max_tip_speed_mps"
            scaled = True
        new_a, new_b, rate_a, rate_b = self._apply_rates(want_a, want_b, dt)
        if jhit is None and (rate_a != 0.0 or rate_b != 0.0):
            jhit = self._stop_name(new_a, new_b)  # a joint moving along its stop
        # ... and exactly, for the chord of the step (second order in Δt).
        x0, y0 = ws.tip(self.alpha, self.beta)
        x1, y1 = ws.tip(new_a, new_b)
        chord = math.hypot(x1 - x0, y1 - y0)
        for _ in range(3):  # the chord is nonlinear in the step: iterate
            if chord <= self.v_max * dt:
                break
            f = self.v_max * dt / chord
            new_a = self.alpha + f * (new_a - self.alpha)
            new_b = self.beta + f * (new_b - self.beta)
            rate_a, rate_b = rate_a * f, rate_b * f
            limit = "workspace.max_tip_speed_mps"  # it cut the step last
            scaled = True
            x1, y1 = ws.tip(new_a, new_b)
            chord = math.hypot(x1 - x0, y1 - y0)
        broken = ws.violation(new_a, new_b)
        if broken is not None:
            new_a, new_b = self._slide_step(new_a, new_b, gx, gy)
            rate_a, rate_b = (new_a - self.alpha) / dt, (new_b - self.beta) / dt
            jhit = broken  # this limit cut the step: it is the one to report
        if guard and (vx != 0.0 or vy != 0.0):
            back = self._no_going_back(new_a, new_b, vx, vy, dt)
            if back is not None:
                new_a, new_b = back
                rate_a, rate_b = (new_a - self.alpha) / dt, (new_b - self.beta) / dt
                limit = limit or "workspace"
        else:
            self.holding = False
        if jhit is not None:
            limit = jhit
        tip_now = ws.tip(new_a, new_b)
        tip_then = ws.tip(self.alpha, self.beta)
        self.last_step = (tip_now[0] - tip_then[0], tip_now[1] - tip_then[1])
        behind = math.hypot(self.ref[0] - tip_now[0], self.ref[1] - tip_now[1])
        if (
            new_a == self.alpha
            and new_b == self.beta
            and self.rate == (0.0, 0.0)
            and behind > SNAP * self.arm.reach
        ):
            self.stalled += 1
            if self.stalled >= STALL_TICKS:
                # Wedged in a corner of limits (e.g. the floor at a folded pose): the
                # rest of the reference cannot be reached; let it go so the arm rests.
                self.ref = self.cmd = tip_now
                self.v = (0.0, 0.0)
                limit = limit or "workspace"
        else:
            self.stalled = 0
        self.alpha, self.beta = new_a, new_b
        self.rate = (rate_a, rate_b)
        if self.outside is not None:
            # Outside the limits: the step kept the widened ones; tighten them to it,
            # and keep the commanded point within a floor or box side that moved in
            # (the reference, projected each tick, could never land on it otherwise).
            self.outside = ws.tighten(new_a, new_b)
            self.cmd = ws.within_walls(*self.cmd)

        x, y = ws.tip(new_a, new_b)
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
        if self.outside is not None:  # reported until the pose is back inside
            status, limit = "at_limit", self.outside
        return Tick(new_a, new_b, rate_a, rate_b, x, y, nx, ny, vx, vy, status, limit, k)

    # ------------------------------------------------------------------ helpers
    def _no_going_back(
        self, new_a: float, new_b: float, vx: float, vy: float, dt: float
    ) -> tuple[float, float] | None:
        """None when the step to (new_a, new_b) does not move the tip back against the
        command (vx, vy); else the braking step that replaces it.

        A step whose tip displacement has a negative component along the command
        (beyond rounding) is not taken when the tip was not already moving back (as
        it does, braking, after a change of command): the joints brake instead, their
        rates scaled down alike within their accelerations (so the tip goes on along
        its last, forward, direction while it slows), and hold once at rest until a
        step toward the goal no longer goes back.
        """
        ws = self.ws
        eps = SNAP * self.arm.reach
        speed = math.hypot(vx, vy)
        ux, uy = vx / speed, vy / speed
        x0, y0 = ws.tip(self.alpha, self.beta)
        x1, y1 = ws.tip(new_a, new_b)
        if (x1 - x0) * ux + (y1 - y0) * uy >= -eps:
            self.holding = False
            return None
        if not self.holding and self.last_step[0] * ux + self.last_step[1] * uy < -eps:
            return None  # already moving back: the ordinary deceleration
        self.holding = True
        pa, pb = self.rate
        s = 0.0
        for p, a in ((pa, self.max_accel[0]), (pb, self.max_accel[1])):
            if p != 0.0:
                s = max(s, 1.0 - a * dt / abs(p))
        if s * max(abs(pa), abs(pb)) * dt < JOINT_EPS:
            return self.alpha, self.beta
        a1 = min(ws.a_hi, max(ws.a_lo, self.alpha + s * pa * dt))
        b1 = min(ws.b_hi, max(ws.b_lo, self.beta + s * pb * dt))
        if ws.violation(a1, b1) is not None:
            a1, b1 = self._bisect(a1, b1)
        return a1, b1

    def _rate_scale(self, vx: float, vy: float) -> tuple[float, bool]:
        """The factor k ≤ 1 that keeps ω = J⁺(k·v) within RATE_MARGIN of every joint's
        rate limit, and whether the pose is near a singularity."""
        r = self.arm.joint_rates(self.alpha, self.beta, vx, vy)
        k = 1.0
        for w, m in ((r.alpha_rate, self.max_rate[0]), (r.beta_rate, self.max_rate[1])):
            if abs(w) * k > RATE_MARGIN * m:
                k = RATE_MARGIN * m / abs(w)
        return k, r.status != STATUS_OK

    def _brake_walls(
        self, px: float, py: float, vx: float, vy: float, dt: float
    ) -> tuple[float, float]:
        """Cap the velocity component toward each Cartesian wall (floor, box sides,
        outer and inner reach) by the braking speed for the distance to it, so the
        reference comes to a wall at rest even when it chases a point sliding along."""
        ws = self.ws
        a = self.a_tip
        if ws.floor is not None and vy < 0.0:
            vy = -min(-vy, braking_speed(py - ws.floor, a, dt))
        b = ws.box
        if b is not None:
            if vx > 0.0:
                vx = min(vx, braking_speed(b.x_max - px, a, dt))
            elif vx < 0.0:
                vx = -min(-vx, braking_speed(px - b.x_min, a, dt))
            if vy > 0.0:
                vy = min(vy, braking_speed(b.y_max - py, a, dt))
            elif vy < 0.0:
                vy = -min(-vy, braking_speed(py - b.y_min, a, dt))
        r = math.hypot(px, py)
        if r > 0.0:
            ux, uy = px / r, py / r
            vr = vx * ux + vy * uy
            cap = vr
            if vr > 0.0:
                cap = min(vr, braking_speed(ws.r_max - r, a, dt))
            elif vr < 0.0 and ws.r_min > 0.0:
                cap = -min(-vr, braking_speed(r - ws.r_min, a, dt))
            vx, vy = vx + (cap - vr) * ux, vy + (cap - vr) * uy
        return vx, vy

    @staticmethod
    def _leash(x: float, y: float, tx: float, ty: float, length: float) -> tuple[float, float]:
        """Keep (x, y) within ``length`` of (tx, ty): never run away from an arm that
        cannot follow (the one place where a limit costs the integral its exactness)."""
        lead = math.hypot(x - tx, y - ty)
        if lead > length:
            return tx + (x - tx) * length / lead, ty + (y - ty) * length / lead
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
            x, y = self.ws.tip(a2, b2)
            x, y, _ = ws.project_tip(x, y)
            if ws.violation(a2, b2) is not None:  # a corner of two limits: stay put
                return self.cmd[0], self.cmd[1], jhit
            hit = jhit
        return x, y, hit

    def _jac(self) -> tuple[float, float, float, float]:
        """The Jacobian at the current targets, row-major, in the config's convention."""
        l1, l2 = self.arm.l1, self.arm.l2
        a = self.alpha
        b = self.arm.to_absolute(a, self.beta)
        j00, j01 = -l1 * math.sin(a), -l2 * math.sin(b)
        j10, j11 = l1 * math.cos(a), l2 * math.cos(b)
        if self.arm.elbow == "relative":
            return j00 + j01, j01, j10 + j11, j11
        return j00, j01, j10, j11

    def _want_rate(self, i: int, q: float, goal: float, goal_rate: float, dt: float) -> float:
        """Rate joint i wants toward a goal moving at goal_rate.

        rate = goal_rate + e/Δt, with e = (goal − goal_rate·Δt) − q the lag behind the
        previous goal, so a tracked goal is met exactly, one tick after another; the
        error part is capped by the braking speed for |e| (a jump of the goal is
        approached without overshoot), then capped by the
        max rate and by the braking speeds before both position limits.
        """
        ws = self.ws
        lo, hi = (ws.a_lo, ws.a_hi) if i == 0 else (ws.b_lo, ws.b_hi)
        m, a = self.max_rate[i], self.max_accel[i]
        if abs(goal_rate) > m:
            goal_rate = 0.0  # not a motion but a jump (a new branch): brake toward it
        # The lag behind where the goal was one tick ago; goal_rate carries it on.
        e = goal - goal_rate * dt - q
        correction = e / dt
        brake = braking_speed(abs(e), a, dt)
        if abs(correction) > brake:
            correction = math.copysign(brake, e)
        want = max(-m, min(m, goal_rate + correction))
        want = min(want, braking_speed(hi - q, a, dt))
        return max(want, -braking_speed(q - lo, a, dt))

    def _keep_braking(self, i: int, q: float, rate: float, prev: float, dt: float) -> float:
        """Joint i's rate within its braking speeds before both position limits (as far
        as its own acceleration allows): uniform scaling must not spoil a stop."""
        ws = self.ws
        lo, hi = (ws.a_lo, ws.a_hi) if i == 0 else (ws.b_lo, ws.b_hi)
        a = self.max_accel[i]
        up = braking_speed(hi - q, a, dt)
        down = braking_speed(q - lo, a, dt)
        if rate > up:
            rate = max(up, prev - a * dt)
        elif rate < -down:
            rate = min(-down, prev + a * dt)
        return rate

    def _apply_rates(
        self, want_a: float, want_b: float, dt: float
    ) -> tuple[float, float, float, float]:
        """New rates toward the wanted ones with |Δrate_i| ≤ a_i·Δt, the change scaled
        uniformly so its direction is kept (clipping each joint alone would bend the
        tip's path, e.g. into a wall); then the steps, kept within the position limits.
        Returns (new alpha, new beta, alpha rate, beta rate)."""
        ws = self.ws
        (pa, pb), (aa, ab) = self.rate, self.max_accel
        da, db = want_a - pa, want_b - pb
        g = 1.0
        if abs(da) > aa * dt:
            g = aa * dt / abs(da)
        if abs(db) * g > ab * dt:
            g = ab * dt / abs(db)
        rate_a = self._keep_braking(0, self.alpha, pa + g * da, pa, dt)
        rate_b = self._keep_braking(1, self.beta, pb + g * db, pb, dt)
        if abs(rate_a) * dt < JOINT_EPS and abs(pa) * dt < JOINT_EPS:
            rate_a = 0.0  # arrived: hold the target exactly instead of dithering by ulps
        if abs(rate_b) * dt < JOINT_EPS and abs(pb) * dt < JOINT_EPS:
            rate_b = 0.0
        new_a = min(ws.a_hi, max(ws.a_lo, self.alpha + rate_a * dt))
        new_b = min(ws.b_hi, max(ws.b_lo, self.beta + rate_b * dt))
        return new_a, new_b, (new_a - self.alpha) / dt, (new_b - self.beta) / dt

    def _stop_name(self, new_a: float, new_b: float) -> str | None:
        """The joint limit a pose sits on, if any (the step was stopped there)."""
        ws = self.ws
        for q, lo, hi, name in (
            (new_a, ws.a_lo, ws.a_hi, "alpha"),
            (new_b, ws.b_lo, ws.b_hi, "beta"),
        ):
            if q <= lo:
                return f"joints.{name}.min_deg"
            if q >= hi:
                return f"joints.{name}.max_deg"
        return None

    def _slide_step(self, a1: float, b1: float, gx: float, gy: float) -> tuple[float, float]:
        """A step toward (a1, b1), whose tip goal is (gx, gy), that breaks no limit.

        A straight step in joint space bends the tip's path, so on a wall it may poke
        out even when its end point would not. Instead the tip steps straight toward
        the goal, as far as the joint step would have moved it, projected onto the
        allowed region (it slides along the wall) — shortened by bisection until the
        joints keep their rate and acceleration limits. If no such step moves at all,
        the joint step is shortened by bisection; if that cannot move either, the full
        slide is taken within the rate limits alone (a wall outranks acceleration).
        """
        ws = self.ws
        dt = self.config.dt
        x0, y0 = ws.tip(self.alpha, self.beta)
        x1, y1 = ws.tip(a1, b1)
        step = math.hypot(x1 - x0, y1 - y0)
        sx, sy = self._leash(gx, gy, x0, y0, step)

        def pose(f: float) -> tuple[float, float, bool, bool]:
            px, py, _ = ws.project_tip(x0 + f * (sx - x0), y0 + f * (sy - y0))
            sign = self._branch_sign(self.alpha, self.beta, (px, py))
            a2, b2 = ws.solve(px, py, sign, (self.alpha, self.beta))
            ra, rb = (a2 - self.alpha) / dt, (b2 - self.beta) / dt
            ok_rate = (
                ws.violation(a2, b2) is None
                and abs(ra) <= self.max_rate[0]
                and abs(rb) <= self.max_rate[1]
            )
            ok_accel = (
                abs(ra - self.rate[0]) <= self.max_accel[0] * dt
                and abs(rb - self.rate[1]) <= self.max_accel[1] * dt
            )
            return a2, b2, ok_rate, ok_rate and ok_accel

        a2, b2, full_ok_rate, ok = pose(1.0)
        if ok:
            return a2, b2
        lo, hi, best = 0.0, 1.0, None
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            am, bm, _, ok = pose(mid)
            if ok:
                lo, best = mid, (am, bm)
            else:
                hi = mid
        if best is not None and (best[0], best[1]) != (self.alpha, self.beta):
            return best
        a3, b3 = self._bisect(a1, b1)
        if (a3, b3) != (self.alpha, self.beta) or not full_ok_rate:
            return a3, b3
        return a2, b2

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
