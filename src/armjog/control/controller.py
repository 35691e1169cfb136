r"""The jog controller: one tick turns a commanded tip velocity into a joint step.

No clock, no I/O: :meth:`JogController.step` takes the command and the period Δt and
returns a :class:`Tick` saying what it did. The joints are a vector q (the model's
order) and the tool a task point p = FK(q); each tick:

1. **The command** v (in task order: the tool point's x, y[, z] in m/s, and a wrist
   arm's pitch in rad/s) is capped at ``max_tip_speed_mps`` (the tool point's speed)
   and at the wrist joint's rate (the pitch's) and, if a joint would exceed its rate
   limit at this pose (ω = J⁺v from the core, exact or damped near a singularity),
   scaled down uniformly: the tip keeps its direction.
2. **The commanded point** p_cmd ← p_cmd + v·Δt: the exact integral of the command.
3. **The reference** moves toward p_cmd with |dv/dt| ≤ a_tip and at most the braking
   speed for the distance left (:func:`~armjog.control.limits.braking_speed`; a wrist
   arm's pitch likewise, with its own rate and acceleration), so it lands on p_cmd
   exactly when the command stops: commands that sum to zero bring the tip back where
   it started (no drift). Its next point, brought within the reach, is
   the tick's goal.
4. **The target** is the joint step Δq* to the exact inverse kinematics of the goal on
   the current elbow branch — the closed form, position-level. At a straight or folded
   pose (the branch undefined) it is the arm file's ``elbow_preference``: there no
   joint motion moves the tip along the links to first order, so a solve on
   velocities alone would stall; the position-level target bends the elbow.
5. **One solve** (:mod:`armjog.control.step`, :mod:`armjog.control.solve`): the step
   sent is the one closest to Δq* that every limit allows at once — joint ranges,
   rates and accelerations, link angle, floor, box, reach, calibrated motor ranges, and
   under a jog, no going back. When nothing binds it is Δq* exactly. The Cartesian
   limits are then checked on the exact pose; a step that breaks one by the
   linearisation's second-order error is solved again with that row tightened.
6. **The reference follows the joints.** When a limit changed the step, the exact
   integral is given up: the reference is put where the joints went, its velocity
   goes on (what a wall cannot give it takes, so the tip slides along the wall with the
   command's part along it), and p_cmd is put where the reference would come to rest
   braking from there. So there is no lead to catch up after a stop, and nothing moves
   but onward along the last motion.

**Starting outside the limits.** A pose past a limit (a bus servo powered up beyond a
soft limit, a tip resting below ``floor_m``) is admitted: each limit allows a step
q → q′ iff g(q′) ≤ max(0, g(q)) for its excess g (:mod:`armjog.control.limits.limit`).
Nothing moves without a command, a jog may only bring it back in, and every tick
reports ``at_limit`` naming the broken limit until the pose is inside.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from armjog.config import ArmConfig
from armjog.control import solve as solver
from armjog.control.limits import (
    TOL,
    JointAccel,
    JointPosition,
    JointRate,
    Limit,
    StepContext,
    braking_speed,
    stopping_distance,
)
from armjog.control.limits.limit import Array
from armjog.control.limits.no_going_back import NoGoingBack
from armjog.control.settings import JogSettings, jog_settings
from armjog.control.step import Problem, build, metric
from armjog.core import TwoLinkArm


class Status(str, Enum):
    """What a tick did. ok: the command is met. scaled: slowed to respect a speed or
    rate limit. near_singular: near a singularity, part of the command is damped.
    at_limit: a position limit is active and the tip slides along it. stopped: no
    motion is commanded. timeout: the watchdog stopped the arm (no fresh command).
    rejected: the last command was malformed; treated as stop. fault: the backend
    failed; no motion is commanded. starting: hobby servos are still creeping to the
    start pose; jog commands wait."""

    STARTING = "starting"
    OK = "ok"
    SCALED = "scaled"
    NEAR_SINGULAR = "near_singular"
    AT_LIMIT = "at_limit"
    STOPPED = "stopped"
    TIMEOUT = "timeout"
    REJECTED = "rejected"
    FAULT = "fault"


TICK_STATUSES = tuple(s.value for s in Status)

#: Rate limits are met with this margin by the command's scaling (step 1).
RATE_MARGIN = 0.98

#: A joint step below this (rad) from rest is no step: the targets stay unchanged.
JOINT_EPS = 1e-12

#: The reference is on the commanded point within this fraction of the reach.
SNAP = 1e-12

#: Halvings, then bisections, of the reference's step in search of one the joints can
#: follow this tick (:meth:`JogController._followable`).
FOLLOW_HALVINGS = 16
FOLLOW_BISECTIONS = 8

#: Re-solves with tightened rows before a step that still breaks a Cartesian limit
#: exactly is shortened by bisection.
RESOLVES = 4

#: Limits whose activity means the command was slowed, not stopped at a wall.
_SPEED_KEYS = ("max_rate_dps", "max_accel_dps2", "max_tip_speed_mps", "joint_rate")


@dataclass(frozen=True)
class Tick:
    """What one controller tick did: joint angles q (rad) and rates (rad/s) in the
    model's joint order; task points p and ``ref`` (m, the reference's goal); the
    command after its caps, m/s; the status, every active limit's key (first: the one
    to report), the command's scale, and whether the accelerations were given up."""

    q: Array
    rate: Array
    p: Array
    ref: Array
    v: Array
    status: str
    limits: tuple[str, ...]
    scale: float
    relaxed: bool = False

    @property
    def limit(self) -> str | None:
        """The first active limit's key, or None."""
        return self.limits[0] if self.limits else None

    # The planar arm's names, for its telemetry.
    @property
    def alpha(self) -> float:
        return float(self.q[0])

    @property
    def beta(self) -> float:
        return float(self.q[1])

    @property
    def alpha_rate(self) -> float:
        return float(self.rate[0])

    @property
    def beta_rate(self) -> float:
        return float(self.rate[1])

    @property
    def x(self) -> float:
        return float(self.p[0])

    @property
    def y(self) -> float:
        return float(self.p[1])

    @property
    def ref_x(self) -> float:
        return float(self.ref[0])

    @property
    def ref_y(self) -> float:
        return float(self.ref[1])

    @property
    def vx(self) -> float:
        return float(self.v[0])

    @property
    def vy(self) -> float:
        return float(self.v[1])


class JogController:
    """Time-free jog controller on joint vectors.

    Args:
        config: The arm file, or the :class:`JogSettings` made from it.
        *q: The start pose, rad, in the model's joint order (or one sequence of them).
        extra_limits: Limits beyond the file's (a backend's motor ranges); only with an
            :class:`ArmConfig`.
    """

    def __init__(
        self,
        config: ArmConfig | JogSettings,
        *q: float | Sequence[float],
        extra_limits: Sequence[Limit] = (),
    ) -> None:
        s = config if isinstance(config, JogSettings) else jog_settings(config, extra_limits)
        #: The arm file, when the controller was made from one.
        self.config = config if isinstance(config, ArmConfig) else None
        self.settings = s
        self.model = s.model
        self.limits = s.limits
        self.v_max = s.max_tip_speed
        self.a_tip = s.tip_accel
        self.max_rate, self.max_accel = s.max_rate, s.max_accel
        self._tip = list(self.model.tip_axes)
        #: A wrist arm's pitch: its task index, rate limit (rad/s) and the key naming it.
        self._pitch = s.pitch_axis
        self.w_max = s.max_pitch_rate or 0.0
        # The metric's task rows: the tool point, and the pitch scaled by the reach.
        self._rows = self._tip + ([] if self._pitch is None else [self._pitch])
        self._row_scale = np.ones(len(self._rows))
        # The reference's parts, each with its own speed and acceleration: the tool
        # point (m), and the pitch (rad).
        self._parts = [(self._tip, self.v_max, self.a_tip, SNAP * self.model.reach)]
        if self._pitch is not None:
            self._row_scale[-1] = self.model.reach
            self._pitch_key = f"joints.{self.model.joint_names[-1]}.max_rate_dps"
            self._parts.append(([self._pitch], self.w_max, s.pitch_accel or 0.0, SNAP))
        self._position = [
            lim for lim in self.limits if not isinstance(lim, (JointRate, JointAccel))
        ]
        self._rate_list = np.asarray(s.max_rate, dtype=float).tolist()
        self._accel_list = np.asarray(s.max_accel, dtype=float).tolist()
        joints = self.limits[0] if self.limits else None
        #: The joints' ranges (lo, hi lists, rad), when the first limit is theirs.
        self._range = (
            (joints.lo.tolist(), joints.hi.tolist()) if isinstance(joints, JointPosition) else None
        )
        self.relaxed_ticks = 0
        self.band = s.singular_band
        #: The share of the reference's step the joints could follow last tick.
        self._follow = 1.0
        #: A position limit was active last tick (the tip slides along it).
        self._sliding = False
        start = q[0] if len(q) == 1 and not isinstance(q[0], (int, float)) else q
        self.reset(np.asarray(start, dtype=float))

    # ------------------------------------------------------------------ state
    def reset(self, q: Sequence[float] | Array) -> None:
        """Start from pose q (rad) at rest, with the reference on the tip."""
        self.q = np.array(q, dtype=float)
        self.rate = np.zeros(len(self.q))
        self.p = self.model.forward(self.q)
        self.cmd = self.p.copy()
        self.v = np.zeros(len(self.p))
        self.last_step = np.zeros(len(self.p))
        #: The pose started outside a limit and has not come back inside yet (a pose
        #: inside never leaves: every step keeps every limit).
        self._was_outside = bool(self.broken())

    @property
    def arm(self) -> TwoLinkArm:
        """The planar arm's :class:`~armjog.core.TwoLinkArm` (planar models only)."""
        arm = getattr(self.model, "arm", None)
        if not isinstance(arm, TwoLinkArm):
            raise AttributeError("this arm's model is not the planar pair; use .model")
        return arm

    @property
    def alpha(self) -> float:
        return float(self.q[0])

    @property
    def beta(self) -> float:
        return float(self.q[1])

    def broken(self, q: Array | None = None) -> list[Limit]:
        """The limits the pose (default: now) is past, in the order they are reported."""
        pose, p = (self.q, self.p) if q is None else (q, self.model.forward(q))
        return [lim for lim in self._position if lim.excess(self.model, pose, p) > TOL]

    @property
    def outside(self) -> str | None:
        """The first limit the pose is past (its config key), or None: inside."""
        broken = self.broken()
        return broken[0].breach_key(self.model, self.q) if broken else None

    def describe_broken(self) -> list[str]:
        """Every limit the pose is past, each in words with its config key, the pose's
        value and the limit's (for a warning)."""
        words = (lim.describe(self.model, self.q) for lim in self.broken())
        return [w for w in words if w is not None]

    def outside_notice(self) -> str | None:
        """What is wrong when the pose is outside its limits, in words, or None."""
        if not self.broken():
            return None
        words = "; ".join(self.describe_broken())
        return (
            f"the arm is outside its limits: {words}. It moves only as far as a jog takes it "
            "back inside (a step that would go further out is cut as at a wall); until it "
            f"is inside, the status is at_limit with limit {self.outside}"
        )

    def at_rest(self) -> bool:
        """True when nothing moves: rates zero and the reference on the commanded point."""
        return not self.rate.any() and not self.v.any() and bool(np.all(self.cmd == self.p))

    def tip(self) -> tuple[float, ...]:
        """The tool point of the current pose, m (the task point's Cartesian part)."""
        return tuple(float(self.p[i]) for i in self._tip)

    # ------------------------------------------------------------------ ticks
    def step(self, *command: float, dt: float | None = None) -> Tick:
        """Advance one tick with commanded task velocity (vx, vy[, …]) over ``dt`` s:
        ``step(vx, vy, dt)``. A stop is all zeros. The caller validates the command."""
        if dt is None:
            *vel, dt = command
        else:
            vel = list(command)
        v = np.zeros(len(self.p))
        v[: len(vel)] = vel
        return self._jog(v, float(dt))

    def track(self, *point: float, dt: float | None = None) -> Tick:
        """Advance one tick with the reference placed at ``point`` directly:
        ``track(x, y, dt)``. For planned moves whose path is already smooth and within
        the limits; the joints still keep every limit."""
        if dt is None:
            *xy, dt = point
        else:
            xy = list(point)
        goal = self.p.copy()
        goal[: len(xy)] = xy
        return self._advance(goal, float(dt), None, (), False, 1.0, np.zeros(len(self.p)))

    def _jog(self, v: Array, dt: float) -> Tick:
        if not v.any() and self.at_rest():
            broken = self.broken() if self._was_outside else []
            if broken:
                return self._rest(Status.AT_LIMIT, (broken[0].breach_key(self.model, self.q),))
            return self._rest(Status.STOPPED, ())
        # 1. The command: speed cap, then the joints' rate limits, direction kept.
        caps: list[str] = []
        speed = _norm(v[self._tip])
        if speed > self.v_max:
            v = v * (self.v_max / speed)
            caps.append("workspace.max_tip_speed_mps")
            speed = self.v_max
        if self._pitch is not None and abs(v[self._pitch]) > self.w_max:
            v = v * (self.w_max / abs(v[self._pitch]))
            caps.append(self._pitch_key)
            speed = _norm(v[self._tip])
        k, banded = 1.0, False
        if v.any():
            omega, banded = self.model.rates(self.q, v)
            over = np.abs(omega) / (RATE_MARGIN * self.max_rate)
            # Not while sliding along a wall: the tip moves with the command's part
            # along it, whose joint rates the solve keeps within their limits; the full
            # command's rates (into the wall) would slow it for nothing.
            if over.max() > 1.0 and not self._sliding:
                k = 1.0 / float(over.max())
                v = v * k
                caps.append("joint_rate")
        # 2. The commanded point.
        if v.any():
            self.cmd = self.cmd + v * dt
        # 3. The reference: bounded acceleration, braking speed toward the point (the
        # tool point's and the pitch's each within their own).
        e = self.cmd - self.p
        if len(self._parts) == 1:
            v_ref, on = _reference(e, self.v, self.v_max, self.a_tip, dt, self._parts[0][3])
            goal = self.p + v_ref * dt
            if on:
                goal, v_ref = self.cmd, np.zeros_like(v_ref)
        else:
            v_ref = np.zeros_like(e)
            parts = []
            for axes, top, accel, snap in self._parts:
                v_ref[axes], on = _reference(e[axes], self.v[axes], top, accel, dt, snap)
                parts.append((axes, on))
            goal = self.p + v_ref * dt
            for axes, on in parts:
                if on:
                    goal[axes], v_ref[axes] = self.cmd[axes], 0.0
        back: tuple[Limit, ...] = ()
        if speed > 0.0:
            u = v[self._tip] / _norm(v[self._tip])
            # not while the tip is already moving back (braking after a change)
            if float(np.dot(u, self.last_step[self._tip])) >= -SNAP * self.model.reach:
                back = (NoGoingBack(self.model.tip_axes, u),)
        return self._advance(goal, dt, v_ref, back, banded, k, v, tuple(caps))

    def held(self) -> Tick:
        """A tick that holds the pose, for a loop that commands nothing (a fault)."""
        return self._rest(Status.STOPPED, ())

    def _rest(self, status: Status, limits: tuple[str, ...]) -> Tick:
        self.last_step = np.zeros(len(self.p))
        z = np.zeros(len(self.q))
        return Tick(
            self.q.copy(),
            z,
            self.p.copy(),
            self.p.copy(),
            np.zeros(len(self.p)),
            status.value,
            limits,
            1.0,
        )

    def _advance(
        self,
        goal: Array,
        dt: float,
        v_ref: Array | None,
        extra: tuple[Limit, ...],
        banded: bool,
        k: float,
        v: Array,
        caps: tuple[str, ...] = (),
    ) -> Tick:
        """Steps 4–6: the target to the goal, the solve, the reference after it.
        ``v_ref`` is the reference's velocity (None for a planned move)."""
        model = self.model
        q, p = self.q, self.p
        reached = model.project_reach(goal)
        hit_reach = reached.tolist() != goal.tolist()
        branch = model.branch(q) or self._singular_branch(reached, q)
        reached, target, followed = self._followable(reached, branch, dt, self._banded(q))
        ctx = StepContext(model, q, self.rate, dt, p, model.jacobian(q), branch)
        limits = (*self.limits, *extra)
        problem = build(ctx, target, metric(ctx, self._rows, self._row_scale), limits)
        sol = solver.solve(problem)
        step, active, p_new = self._exact(ctx, problem, sol, limits)
        step, p_new, slowed = self._tip_speed(ctx, step, p_new)
        if slowed:
            active.append("workspace.max_tip_speed_mps")
        if hit_reach and "reach" not in active:
            active.append("reach")
        if max(max(map(abs, step.tolist())), max(map(abs, self.rate.tolist())) * dt) < JOINT_EPS:
            step = np.zeros_like(step)  # arrived: hold exactly instead of dithering by ulps
            p_new = None
        # The re-solves and the bisection for exactness, and the speed cut, put position
        # first: say so when the step they leave breaks an acceleration row. (The target
        # itself, taken as it is, keeps every row.)
        relaxed = sol.relaxed
        if not relaxed and (sol.solved or step is not sol.step):
            soft = ~problem.hard
            relaxed = bool((np.dot(problem.G[soft], step) > problem.h[soft] + 1e-12).any())
        q_new = q + step
        if p_new is None:
            p_new = model.forward(q_new)
        self.last_step = p_new - p
        if not followed:
            active.append("joint_rate")
        if v_ref is None:  # a planned move: its next point is its own
            self.v = self.last_step / dt
            self.cmd = p_new.copy()
        elif active or not _close(p_new, goal, model.reach):
            # A limit changed the step: the reference is where the joints went; its
            # velocity goes on (a wall takes what it cannot give, so sliding along it
            # keeps the command's part along it), and the commanded point is where it
            # would come to rest braking from there: nothing to catch up later.
            self.v = v_ref
            self.cmd = p_new.copy()
            for axes, _, accel, _ in self._parts:
                part = v_ref[axes]
                speed = _norm(part)
                if speed > 0.0:
                    self.cmd[axes] += part * (stopping_distance(speed, accel, dt) / speed)
        else:
            self.v = v_ref  # the exact integral goes on
        if relaxed:
            self.relaxed_ticks += 1
        self.q, self.p, self.rate = q_new, p_new, step / dt
        if not self.rate.any() and not self.v.any() and _close(self.cmd, p_new, model.reach):
            self.cmd = p_new.copy()
        status, reported = self._status(active, caps, banded, bool(step.any() or v.any()))
        self._sliding = status is Status.AT_LIMIT
        return Tick(
            q_new.copy(),
            self.rate,
            p_new.copy(),
            reached,
            v,
            status.value,
            reported,
            k,
            relaxed,
        )

    def _followable(
        self, goal: Array, branch: float, dt: float, banded: bool
    ) -> tuple[Array, Array, bool]:
        """The reference's next point as far toward ``goal`` as the joints can follow.

        The target is the exact inverse kinematics of p + f·(goal − p); f = 1 unless
        the pose is in the singular band and that step needs more than the joints'
        rates, accelerations or ranges give this tick: near the stretched or folded
        pose a short tip step needs a long joint step (it grows as √f there), and a
        straight part of it in joint space would leave the tip's line (dip under the
        floor, say). Then f is the largest on a halving grid, refined by bisection,
        whose target the joints can reach, so the tip moves on the line toward the goal
        at the exact pose of a point of it. Where no f works (a joint on its stop, or
        braking from speed) the full target goes to the solve. Returns the point, the
        target step and whether f = 1.
        """
        model, q, p = self.model, self.q, self.p
        full_step = model.inverse(goal, branch, q) - q
        if not banded:
            return goal, full_step, True
        box = self._step_box(dt)

        def fits(step: Array) -> bool:
            pairs = zip(step.tolist(), box, strict=True)
            return all(lo - 1e-15 <= s <= hi + 1e-15 for s, (lo, hi) in pairs)

        if fits(full_step):
            self._follow = 1.0
            return goal, full_step, True
        # A joint on its stop (or braking from speed so that it cannot stay put) that
        # the step drives on against it: no share of the step fits either (but one of
        # a few ulps).
        if _pushed(full_step, box) is not None:
            self._follow = 1.0
            return goal, full_step, True
        # From a little above the last tick's share (it changes slowly), then halving.
        f_bad, f, found = 1.0, min(0.5, 4.0 * self._follow), None
        to_goal = goal - p
        for _ in range(FOLLOW_HALVINGS):
            point = model.project_reach(p + f * to_goal)  # (the reach is not convex)
            step = model.inverse(point, branch, q) - q
            if fits(step):
                found = (f, point, step)
                break
            f_bad, f = f, 0.5 * f
        if found is None:
            self._follow = 1.0
            return goal, full_step, True
        f_ok, point, step = found
        for _ in range(FOLLOW_BISECTIONS):
            mid = 0.5 * (f_ok + f_bad)
            mid_point = model.project_reach(p + mid * to_goal)
            mid_step = model.inverse(mid_point, branch, q) - q
            if fits(mid_step):
                f_ok, point, step = mid, mid_point, mid_step
            else:
                f_bad = mid
        if f_ok * _norm(to_goal) <= SNAP * model.reach:
            # A share that moves the tip by rounding only (a joint a few ulps short of
            # its stop lets that much through) is no share: the solve slides instead.
            self._follow = 1.0
            return goal, full_step, True
        self._follow = f_ok
        return point, step, False

    def _step_box(self, dt: float) -> list[tuple[float, float]]:
        """Each joint's (lo, hi) step this tick (rad) within its rate, acceleration and
        range: what the joints can follow."""
        rates = self.rate.tolist()
        boxes = []
        for i, (m, a, r) in enumerate(zip(self._rate_list, self._accel_list, rates, strict=True)):
            lo = max(-m * dt, (r - a * dt) * dt)
            hi = min(m * dt, (r + a * dt) * dt)
            if self._range is not None:
                q = float(self.q[i])
                lo = max(lo, self._range[0][i] - q)
                hi = min(hi, self._range[1][i] - q)
            boxes.append((lo, hi))
        return boxes

    def _singular_branch(self, goal: Array, q: Array) -> float:
        """The branch to leave a straight or folded pose on: the arm file's
        ``elbow_preference``, unless a joint on its stop keeps the elbow from bending
        that way and the other way is free."""
        preferred = self.model.preferred_branch(goal, self.settings.elbow_preference)
        if self._range is None:
            return preferred
        lo, hi = self._range
        now = q.tolist()

        def blocked(branch: float) -> bool:
            step = (self.model.inverse(goal, branch, q) - q).tolist()
            return any(
                (v >= h - 1e-9 and s > 0.0) or (v <= low + 1e-9 and s < 0.0)
                for v, s, low, h in zip(now, step, lo, hi, strict=True)
            )

        if blocked(preferred) and not blocked(-preferred):
            return -preferred
        return preferred

    def _banded(self, q: Array) -> bool:
        """Whether the pose is in the singular band (stretched or folded, nearly)."""
        return self.model.singularity(q) < self.band

    def _status(
        self, active: list[str], caps: tuple[str, ...], banded: bool, moving: bool
    ) -> tuple[Status, tuple[str, ...]]:
        """The tick's status and its limits: a pose outside names the limit it is past
        first; walls before the jog rule; speed limits only when no wall is active."""
        walls = [key for key in active if not key.endswith(_SPEED_KEYS)]
        walls.sort(key=lambda key: key == NoGoingBack.key)
        broken = self.broken() if self._was_outside else []
        self._was_outside = bool(broken)
        if broken:
            first = broken[0].breach_key(self.model, self.q)
            return Status.AT_LIMIT, (first, *[key for key in walls if key != first])
        if walls:
            return Status.AT_LIMIT, tuple(walls)
        speed = tuple(dict.fromkeys((*caps, *active)))
        if banded and moving:
            return Status.NEAR_SINGULAR, speed
        if speed:
            return Status.SCALED, speed
        return (Status.OK if moving else Status.STOPPED), ()

    def _exact(
        self,
        ctx: StepContext,
        problem: Problem,
        sol: solver.Solution,
        limits: Sequence[Limit],
    ) -> tuple[Array, list[str], Array | None]:
        """The solution's step, solved again with tightened rows while it breaks a limit
        exactly (the Cartesian rows are first-order: the pose may dip past by the
        second-order term); shortened by bisection toward 0 if that does not settle.
        Returns the step, the active limits' keys and the task point it reaches (None
        when not worked out)."""
        step, active = sol.step, list(sol.active)
        checked = [(i, lim) for i, lim in enumerate(limits) if not lim.linear]
        model = ctx.model
        if not checked:
            return step, active, None
        for _ in range(RESOLVES):
            q_new = ctx.q + step
            p_new = model.forward(q_new)
            bad = [(i, lim.step_excess(ctx, q_new, p_new)) for i, lim in checked]
            bad = [(i, ex) for i, ex in bad if ex > 0.0]
            if not bad:
                return step, active, p_new
            h = problem.h.copy()
            for i, ex in bad:
                # the row's first-order motion must make up what the pose overshot
                for r in np.flatnonzero(problem.owner == i):
                    h[r] = min(h[r], float(np.dot(problem.G[r], step)) - 1.5 * ex - TOL)
                    if problem.keys[r] not in active:
                        active.append(problem.keys[r])
            problem = problem.with_h(h)
            step = solver.solve(problem).step
        lo, hi = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            q_mid = ctx.q + mid * step
            p_mid = model.forward(q_mid)
            if all(lim.step_excess(ctx, q_mid, p_mid) <= 0.0 for _, lim in checked):
                lo = mid
            else:
                hi = mid
        return lo * step, active, None

    def _tip_speed(
        self, ctx: StepContext, step: Array, p_new: Array | None
    ) -> tuple[Array, Array | None, bool]:
        """The step shortened until the tool point's chord is within the speed limit;
        the task point it reaches (``p_new``: that of ``step``, if known)."""
        limit = self.v_max * ctx.dt * (1.0 + 1e-9)
        slowed = False
        for _ in range(3):
            if p_new is None:
                p_new = self.model.forward(ctx.q + step)
            chord = _norm((p_new - ctx.p)[self._tip])
            if chord <= limit:
                break
            step = step * (self.v_max * ctx.dt / chord)
            p_new = None
            slowed = True
        return step, p_new, slowed


def _reference(
    e: Array, v: Array, top: float, accel: float, dt: float, snap: float
) -> tuple[Array, bool]:
    """The reference's next velocity for the error ``e`` to its commanded point and its
    velocity ``v`` now: toward the point at most ``top`` and the braking speed for the
    distance, changed by at most ``accel``·Δt; and whether it is on the point (within
    ``snap``, and moving less)."""
    dist = _norm(e)
    want = np.zeros_like(e)
    if dist > snap:
        w = min(top, braking_speed(dist, accel, dt), dist / dt)
        want = e * (w / dist)
    dv = want - v
    dv_norm = _norm(dv)
    if dv_norm > accel * dt:
        dv *= accel * dt / dv_norm
    v_ref = v + dv
    return v_ref, dist <= snap and _norm(v_ref) * dt <= snap


def _pushed(step: Array, box: list[tuple[float, float]]) -> tuple[int, bool] | None:
    """The first joint whose box (lo, hi) of steps ends at 0 (within :data:`JOINT_EPS`:
    on its stop) or short of it on the side the step goes past, and that side (True:
    the upper end), or None."""
    for i, (s, (lo, hi)) in enumerate(zip(step.tolist(), box, strict=True)):
        if hi <= JOINT_EPS and s > hi + 1e-15:
            return i, True
        if lo >= -JOINT_EPS and s < lo - 1e-15:
            return i, False
    return None


def _norm(v: Array) -> float:
    return math.hypot(*v.tolist())


def _close(a: Array, b: Array, reach: float) -> bool:
    return _norm(a - b) <= SNAP * 1e3 * reach


__all__ = ["TICK_STATUSES", "JogController", "Status", "Tick", "braking_speed"]
