r"""The jog controller: one tick turns a commanded tip velocity into a joint step.

No clock, no I/O: :meth:`JogController.step` takes the command and the period Δt and
returns a :class:`Tick` saying what it did. The joints are a vector q (the model's
order) and the tool a task point p = FK(q); each tick:

1. **The command** v (in task order: the tool point's x, y[, z] in m/s, and a wrist
   arm's pitch in rad/s) is capped at ``max_tip_speed_mps`` (the tool point's speed)
   and at the wrist joint's rate (the pitch's) and, if a joint would exceed its rate
   limit at this pose (ω = J⁺v from the core, exact or damped near a singularity),
   scaled down uniformly: the tip keeps its direction.
2. **The commanded point** p_cmd ← p_cmd + v·Δt: the exact integral of the command,
   but never further ahead than the reference can land on within its braking time
   from top speed (a lag made after a turn at full speed is given up, not made up
   after STOP). Along a joint's wall (its range, the link angle, a motor's range) it
   moves into the wall only as fast as the tip does (and a tenth of the rest), so the
   reference turns along the wall with all its acceleration.
3. **The reference** moves toward p_cmd with |dv/dt| ≤ a_tip and at most the braking
   speed for the distance left (:func:`~armjog.control.limits.braking_speed`; a wrist
   arm's pitch likewise, with its own rate and acceleration), so it lands on p_cmd
   exactly when the command stops: commands that sum to zero bring the tip back where
   it started (no drift). STOP during a turn leaves the point off the reference's
   line: it lands there only if it can moving onward (:meth:`JogController._landing`),
   else it stops on its line. Its next point, brought within the reach, is the tick's
   goal.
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

import functools
import math
import operator
from collections.abc import Callable, Sequence
from enum import Enum
from typing import NamedTuple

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
from armjog.control.limits.limit import Array, Vec, dot, picker, tuple_new
from armjog.control.limits.no_going_back import NoGoingBack
from armjog.control.settings import JogSettings, jog_settings
from armjog.control.step import Builder, Metric, Problem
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

#: Along a joint's wall the commanded point moves into it as fast as the tip does and
#: by this share of the command's rest (:func:`_into_walls`): it presses on, so the
#: wall binds every tick and the solve keeps the tip on it exactly.
WALL_PRESS = 0.1

#: After a limited tick the reference leads the tip along its motion by at most the
#: speed its acceleration gives in this time, s (:meth:`JogController._followed`).
FOLLOW_LEAD_S = 0.1

#: Re-solves with tightened rows before a step that still breaks a Cartesian limit
#: exactly is shortened by bisection.
RESOLVES = 4

#: Limits whose activity means the command was slowed, not stopped at a wall.
_SPEED_KEYS = ("max_rate_dps", "max_accel_dps2", "max_tip_speed_mps", "joint_rate")

#: Limits whose rows are no wall to slide along (:meth:`JogController._wall_normals`).
_NO_WALLS = (NoGoingBack.key, "reach")


#: A getter of some entries of a vector of floats, as a tuple (:func:`picker`).
_Pick = Callable[[Sequence[float]], Vec]


class Tick(NamedTuple):
    """What one controller tick did: joint angles (rad) and rates (rad/s) in the
    model's joint order; task points (m: where the tool point is, and the reference's
    goal); the command after its caps, m/s; the status, every active limit's key
    (first: the one to report), the command's scale, and whether the accelerations were
    given up.

    The vectors are held as given (the controller's tuples of floats, ``*_floats``);
    ``q``, ``rate``, ``p``, ``ref`` and ``v`` give each as a new array (a tick made per
    period and read in part costs less so)."""

    q_floats: Sequence[float]
    rate_floats: Sequence[float]
    p_floats: Sequence[float]
    ref_floats: Sequence[float]
    v_floats: Sequence[float]
    status: str
    limits: tuple[str, ...]
    scale: float
    relaxed: bool = False

    def __repr__(self) -> str:
        return (
            f"Tick(q={self.q!r}, rate={self.rate!r}, p={self.p!r}, ref={self.ref!r}, "
            f"v={self.v!r}, status={self.status!r}, limits={self.limits!r}, "
            f"scale={self.scale!r}, relaxed={self.relaxed!r})"
        )

    @property
    def q(self) -> Array:
        return np.array(self.q_floats, dtype=float)

    @property
    def rate(self) -> Array:
        return np.array(self.rate_floats, dtype=float)

    @property
    def p(self) -> Array:
        return np.array(self.p_floats, dtype=float)

    @property
    def ref(self) -> Array:
        return np.array(self.ref_floats, dtype=float)

    @property
    def v(self) -> Array:
        return np.array(self.v_floats, dtype=float)

    @property
    def limit(self) -> str | None:
        """The first active limit's key, or None."""
        return self.limits[0] if self.limits else None

    # The planar arm's names, for its telemetry.
    @property
    def alpha(self) -> float:
        return float(self.q_floats[0])

    @property
    def beta(self) -> float:
        return float(self.q_floats[1])

    @property
    def alpha_rate(self) -> float:
        return float(self.rate_floats[0])

    @property
    def beta_rate(self) -> float:
        return float(self.rate_floats[1])

    @property
    def x(self) -> float:
        return float(self.p_floats[0])

    @property
    def y(self) -> float:
        return float(self.p_floats[1])

    @property
    def ref_x(self) -> float:
        return float(self.ref_floats[0])

    @property
    def ref_y(self) -> float:
        return float(self.ref_floats[1])

    @property
    def vx(self) -> float:
        return float(self.v_floats[0])

    @property
    def vy(self) -> float:
        return float(self.v_floats[1])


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
        #: The tool point's part of a task vector, as a tuple.
        self._tip_of: _Pick = picker(self._tip)
        #: A wrist arm's pitch: its task index, rate limit (rad/s) and the key naming it.
        self._pitch = s.pitch_axis
        self.w_max = s.max_pitch_rate or 0.0
        # The metric's task rows: the tool point, and the pitch scaled by the reach.
        self._rows = self._tip + ([] if self._pitch is None else [self._pitch])
        self._row_scale = [1.0] * len(self._rows)
        # The reference's parts, each with its own speed and acceleration: the tool
        # point (m), and the pitch (rad).
        self._parts: list[tuple[list[int], _Pick, float, float, float]] = [
            (self._tip, self._tip_of, self.v_max, self.a_tip, SNAP * self.model.reach)
        ]
        if self._pitch is not None:
            self._row_scale[-1] = self.model.reach
            self._pitch_key = JointRate.joint_key(self.model.joint_names[-1])
            pitch = [self._pitch]
            self._parts.append((pitch, picker(pitch), self.w_max, s.pitch_accel or 0.0, SNAP))
        #: J square over the tool point's axes (no pitch axis): see :meth:`_wall_normals`.
        self._square = len(self._rows) == len(self._tip) == len(self.model.joint_names)
        self._wall_rows: dict[tuple[tuple[str, ...], tuple[int, ...]], list[tuple[int, bool]]] = {}
        #: The last layout :meth:`_wall_normals` met, and its wall rows.
        self._last_wall_rows: tuple[object, list[tuple[int, bool]]] = (None, [])
        self._metric = Metric(self.model, self._rows, self._row_scale)
        self._position = [
            lim for lim in self.limits if not isinstance(lim, (JointRate, JointAccel))
        ]
        #: The limits whose rows are not exact (checked on the pose), with their index.
        self._nonlinear = [(i, lim) for i, lim in enumerate(self.limits) if not lim.linear]
        #: The jog rule (its direction set on each tick it holds), the limits with it,
        #: and those checked on the pose with it.
        tip_axes = self.model.tip_axes
        self._rule = NoGoingBack(tip_axes, (1.0,) + (0.0,) * (len(tip_axes) - 1))
        self._ruled = (*self.limits, self._rule)
        self._nonlinear_ruled = [*self._nonlinear, (len(self.limits), self._rule)]
        #: The tick's problem, without the rule and with it.
        self._build, self._build_ruled = Builder(self.limits), Builder(self._ruled)
        self._rate_list = np.asarray(s.max_rate, dtype=float).tolist()
        #: The rates the command's scaling keeps within (:data:`RATE_MARGIN` of each).
        self._rate_cap = [RATE_MARGIN * m for m in self._rate_list]
        self._accel_list = np.asarray(s.max_accel, dtype=float).tolist()
        self._accel_keys = [JointAccel.joint_key(n) for n in self.model.joint_names]
        joints = self.limits[0] if self.limits else None
        #: The joints' ranges (lo, hi lists, rad), when the first limit is theirs.
        self._range = (
            (joints.lo.tolist(), joints.hi.tolist()) if isinstance(joints, JointPosition) else None
        )
        self.relaxed_ticks = 0
        #: Within these of each other (m), task points are one (SNAP of the reach), or
        #: close (a thousand times that).
        self._snap_reach = SNAP * self.model.reach
        self._close_reach = SNAP * 1e3 * self.model.reach
        #: The tip's last step along the command at least this (m): not moving back.
        self._back_tol = -SNAP * self.model.reach
        #: The longest the reference takes to turn round, s: its braking time from top
        #: speed (after that, a tip moving back against the command is not braking).
        self._turn_s = self.v_max / self.a_tip
        self.band = s.singular_band
        #: Whether the model's rates say the pose is in the band.
        self._rates_banded: Callable[[Vec, Vec], bool] = self.model.rates_banded
        #: The share of the reference's step the joints could follow last tick.
        self._follow = 1.0
        #: A position limit was active last tick (the tip slides along it).
        self._sliding = False
        #: The walls the tip moved along last tick: unit normals into them (tool axes).
        self._walls: tuple[Vec, ...] = ()
        start = q[0] if len(q) == 1 and not isinstance(q[0], (int, float)) else q
        self.reset(np.asarray(start, dtype=float))

    # ------------------------------------------------------------------ state
    # The tick works on plain floats (tuples): the pose _q, rates _rate, task point _p,
    # commanded point _cmd, the reference's velocity _v and its last step _last. The
    # public attributes of the same names give them as arrays.
    def reset(self, q: Sequence[float] | Array) -> None:
        """Start from pose q (rad) at rest, with the reference on the tip."""
        self._q: Vec = tuple(float(x) for x in q)
        self._rate: Vec = (0.0,) * len(self._q)
        self._p: Vec = self.model.forward_floats(self._q)
        self._cmd: Vec = self._p
        self._v: Vec = (0.0,) * len(self._p)
        self._last: Vec = self._v
        #: The rows active in the last tick's solve (the next one tries them first).
        self._warm: solver.RowIds = ((), (), ())
        self._yielded = False  # whether the last tick's jog rule gave way
        #: The jog's direction (the tool point's unit command), and how long it has held, s.
        self._u: Vec | None = None
        self._held = 0.0
        self._walls = ()
        #: The last tick was commanded to move, by a jog or a planned move (the next
        #: still one is STOP's first).
        self._jogging = False
        #: After STOP, each part's landing split (:class:`_Split`), or None: none split.
        self._split: list[_Split | None] | None = None
        #: The pose started outside a limit and has not come back inside yet (a pose
        #: inside never leaves: every step keeps every limit).
        self._was_outside = bool(self.broken())

    @property
    def q(self) -> Array:
        """Joint angles now, rad (model order)."""
        return np.array(self._q)

    @property
    def rate(self) -> Array:
        """Joint rates of the last tick, rad/s."""
        return np.array(self._rate)

    @property
    def p(self) -> Array:
        """The task point now."""
        return np.array(self._p)

    @property
    def cmd(self) -> Array:
        """The commanded point."""
        return np.array(self._cmd)

    @property
    def v(self) -> Array:
        """The reference's velocity (task units per s)."""
        return np.array(self._v)

    @property
    def last_step(self) -> Array:
        """The task point's step in the last tick."""
        return np.array(self._last)

    @property
    def arm(self) -> TwoLinkArm:
        """The planar arm's :class:`~armjog.core.TwoLinkArm` (planar models only)."""
        arm = getattr(self.model, "arm", None)
        if not isinstance(arm, TwoLinkArm):
            raise AttributeError("this arm's model is not the planar pair; use .model")
        return arm

    @property
    def alpha(self) -> float:
        return self._q[0]

    @property
    def beta(self) -> float:
        return self._q[1]

    def broken(self, q: Sequence[float] | Array | None = None) -> list[Limit]:
        """The limits the pose (default: now) is past, in the order they are reported."""
        if q is None:
            pose, p = self._q, self._p
        else:
            pose = tuple(float(x) for x in q)
            p = self.model.forward_floats(pose)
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
        return not any(self._rate) and not any(self._v) and self._cmd == self._p

    def tip(self) -> tuple[float, ...]:
        """The tool point of the current pose, m (the task point's Cartesian part)."""
        return self._tip_of(self._p)

    # ------------------------------------------------------------------ ticks
    def step(self, *command: float, dt: float | None = None) -> Tick:
        """Advance one tick with commanded task velocity (vx, vy[, …]) over ``dt`` s:
        ``step(vx, vy, dt)``. A stop is all zeros. The caller validates the command."""
        if dt is None:
            *vel, dt = command
            v = tuple(map(float, vel))
        else:
            v = tuple(map(float, command))
        if len(v) < len(self._p):  # (the axes not given: 0)
            v += (0.0,) * (len(self._p) - len(v))
        return self._jog(v, float(dt))

    def track(self, *point: float, dt: float | None = None) -> Tick:
        """Advance one tick with the reference placed at ``point`` directly:
        ``track(x, y, dt)``. For planned moves whose path is already smooth and within
        the limits; the joints still keep every limit."""
        if dt is None:
            *xy, dt = point
        else:
            xy = list(point)
        goal = list(self._p)
        goal[: len(xy)] = [float(x) for x in xy]
        zero = (0.0,) * len(self._p)
        self._jogging, self._split = True, None  # (a STOP next lands onward: _landing)
        self._u = None  # (a jog after the move starts its direction afresh)
        return self._advance(tuple(goal), float(dt), None, None, False, 1.0, zero)

    def _jog(self, v: Vec, dt: float) -> Tick:
        if not any(v) and self.at_rest():
            broken = self.broken() if self._was_outside else []
            if broken:
                return self._rest(Status.AT_LIMIT, (broken[0].breach_key(self.model, self.q),))
            return self._rest(Status.STOPPED, ())
        # 1. The command: speed cap, then the joints' rate limits, direction kept.
        caps: list[str] = []
        speed = _hypot(*self._tip_of(v))
        if speed > self.v_max:
            v = _scale(v, self.v_max / speed)
            caps.append("workspace.max_tip_speed_mps")
            speed = self.v_max
        if self._pitch is not None and abs(v[self._pitch]) > self.w_max:
            v = _scale(v, self.w_max / abs(v[self._pitch]))
            caps.append(self._pitch_key)
            speed = _hypot(*self._tip_of(v))
        k, banded = 1.0, False
        if any(v):
            if self._sliding:
                # Along a wall the tip moves with the command's part along its motion:
                # the rates of that part, not of the full command (into the wall, they
                # would slow it for nothing), scale the command. (Unscaled, the
                # reference would run on ahead of the joints and, after a change,
                # brake from a speed the tip never had.)
                over, banded = self._sliding_over(v)
            else:
                omega, banded = self.model.rates_floats(self._q, v)
                over = max(map(operator.truediv, map(abs, omega), self._rate_cap))
            if over > 1.0:
                k = 1.0 / over
                v = _scale(v, k)
                caps.append("joint_rate")
        # 2. The commanded point, no further ahead of the tip than the reference, from
        # its speed now, can still land on within its braking time from top speed
        # (:func:`_lead_within_braking`): a lag it could make up only later (after a
        # turn at full speed) would be made up after STOP.
        if any(v):
            # Along a joint's wall, into it only as fast as the tip goes: the reference
            # turns along the wall with all its acceleration (a command mostly into
            # the wall would turn it at a fraction, and the tip, sliding on, would go
            # back against the command past the 0.3 s the jog rule allows).
            ahead = v
            if self._walls:
                last_v = _div(self._last, dt)
                ahead = _into_walls(v, self._tip, self._tip_of, self._walls, last_v, WALL_PRESS)
            cmd = [c + x * dt for c, x in zip(self._cmd, ahead)]  # noqa: B905 (per task axis)
            for axes, pick, top, accel, _ in self._parts:
                lag = [cmd[i] - self._p[i] for i in axes]
                dist = _hypot(*lag)
                most = _lead_within_braking(_hypot(*pick(self._v)), top, accel, dt)
                if dist > most:
                    for i, x in zip(axes, lag, strict=True):
                        cmd[i] = self._p[i] + x * (most / dist)
            self._cmd = tuple(cmd)
            self._split = None  # (a landing after STOP ends with a new command)
        elif self._sliding:
            # STOP along a wall: the reference's velocity into it (kept for the slide)
            # is nothing to brake from; it brakes from the tip's own motion, onward.
            self._v = _div(self._last, dt)
            cmd = list(self._p)
            for axes, pick, _, accel, _ in self._parts:
                part = pick(self._v)
                moving = _hypot(*part)
                if moving > 0.0:
                    for i, x in zip(axes, part, strict=True):
                        cmd[i] += x * (stopping_distance(moving, accel, dt) / moving)
            self._cmd = tuple(cmd)
        elif self._jogging:
            # STOP: the exact integral is kept if the reference can land on it moving
            # only onward (:meth:`_landing`).
            self._cmd, self._split = self._landing(dt)
        self._jogging = any(v)
        # 3. The reference: bounded acceleration, braking speed toward the point (the
        # tool point's and the pitch's each within their own).
        p = self._p
        e = _sub(self._cmd, p)
        if len(self._parts) == 1 and self._split is None:
            v_ref, on = _reference(e, self._v, self.v_max, self.a_tip, dt, self._parts[0][4])
            goal = tuple([a + b * dt for a, b in zip(p, v_ref)])  # noqa: B905 (per task axis)
            if on:
                goal, v_ref = self._cmd, (0.0,) * len(v_ref)
        else:
            ref = [0.0] * len(e)
            parts = []
            splits = self._split or [None] * len(self._parts)
            for (axes, pick, top, accel, snap), split in zip(self._parts, splits, strict=True):
                e_part, v_part = pick(e), pick(self._v)
                if split is None:
                    part, on = _reference(e_part, v_part, top, accel, dt, snap)
                else:
                    part, on = _split_reference(e_part, v_part, split, dt, snap)
                for i, x in zip(axes, part, strict=True):
                    ref[i] = x
                parts.append((axes, on))
            target = [a + b * dt for a, b in zip(p, ref, strict=True)]
            for axes, on in parts:
                if on:
                    for i in axes:
                        target[i], ref[i] = self._cmd[i], 0.0
            goal, v_ref = tuple(target), tuple(ref)
        rule: NoGoingBack | None = None
        if speed > 0.0:
            tip_v = self._tip_of(v)
            u = _div(tip_v, _hypot(*tip_v))
            if self._u is not None and dot(u, self._u) >= 1.0 - 1e-12:
                self._held += dt
            else:
                self._u, self._held = u, 0.0
            # not while the tip is already moving back (braking after a change, for at
            # most the reference's braking time from top speed), unless it is the
            # rule's own giving way last tick
            if (
                self._yielded
                or self._held > self._turn_s
                or dot(u, self._tip_of(self._last)) >= self._back_tol
            ):
                rule = self._rule
                rule.u = u
        else:
            self._u = None
        return self._advance(goal, dt, v_ref, rule, banded, k, v, tuple(caps))

    def _sliding_over(self, v: Vec) -> tuple[float, bool]:
        """How far the command's part along the tip's last step asks the joints past
        :data:`RATE_MARGIN` of their rates (> 1: by that factor; 0 when it has none),
        and whether the pose is in the singular band (the model's rates say it of the
        pose, whatever the velocity)."""
        moved = self._tip_of(self._last)
        length = _hypot(*moved)
        along = 0.0 if length == 0.0 else dot(self._tip_of(v), moved) / length
        if along <= 0.0:
            return 0.0, self._rates_banded(self._q, v)
        part = list(v)
        for i, x in zip(self._tip, moved):  # noqa: B905 (per tip axis)
            part[i] = x * (along / length)
        omega, banded = self.model.rates_floats(self._q, tuple(part))
        return max(map(operator.truediv, map(abs, omega), self._rate_cap)), banded

    def _wall_normals(self, ctx: StepContext, problem: Problem, step: Vec) -> tuple[Vec, ...]:
        """The unit normal into the joints' wall the step is on (a joint's range, the
        link angle, a motor's range: a row of q alone, tight at the step), over the tool
        point's axes: for the row g·Δq ≤ h, the task direction J⁻ᵀg. Only where that is
        exact and the tip can slide: J square over the tool point's axes (no pitch
        axis) and one such wall alone. None where a Cartesian wall (floor, box,
        keep-out) is tight too: there the command is kept whole (cut too, the
        acceleration was given up more often: the boxed test arm's stream, 34 → 59
        ticks). The reach is not one: at the straight or folded pose J is singular."""
        if not self._square:
            return ()
        last_layout, rows = self._last_wall_rows
        if problem.layout is not last_layout:  # (the same layout as last tick's, mostly)
            kept = self._wall_rows.get((problem.keys, problem.soft))
            rows = self._wall_rows_of(problem) if kept is None else kept
            self._last_wall_rows = (problem.layout, rows)
        wall: Vec | None = None
        G, h = problem.G, problem.h
        for r, cartesian in rows:
            if dot(G[r], step) < h[r] - 1e-12:
                continue
            if cartesian or wall is not None:
                return ()
            wall = G[r]
        if wall is None:
            return ()
        n = _solve_transposed(ctx.jac, wall)
        tip = self._tip_of(n)
        size = _hypot(*tip)
        return (_div(tip, size),) if size > 0.0 else ()

    def _wall_rows_of(self, problem: Problem) -> list[tuple[int, bool]]:
        """The problem's rows that may be a wall for :meth:`_wall_normals` (hard, of no
        speed limit, no jog rule, not the reach), each with whether it is Cartesian
        (floor, box, keep-out); kept by the problem's keys and soft rows."""
        rows = [
            (r, key.startswith("workspace."))
            for r, key in enumerate(problem.keys)
            if not (key.endswith(_SPEED_KEYS) or key in _NO_WALLS or r in problem.soft)
        ]
        if len(self._wall_rows) >= 1024:  # (a few recur)
            self._wall_rows.clear()
        self._wall_rows[(problem.keys, problem.soft)] = rows
        return rows

    def held(self) -> Tick:
        """A tick that holds the pose, for a loop that commands nothing (a fault)."""
        return self._rest(Status.STOPPED, ())

    def _rest(self, status: Status, limits: tuple[str, ...]) -> Tick:
        self._last = zero = (0.0,) * len(self._p)
        self._walls, self._u = (), None
        return Tick(
            self._q,
            (0.0,) * len(self._q),
            self._p,
            self._p,
            zero,
            status.value,
            limits,
            1.0,
        )

    def _advance(
        self,
        goal: Vec,
        dt: float,
        v_ref: Vec | None,
        rule: NoGoingBack | None,
        banded: bool,
        k: float,
        v: Vec,
        caps: tuple[str, ...] = (),
    ) -> Tick:
        """Steps 4–6: the target to the goal, the solve, the reference after it.
        ``v_ref`` is the reference's velocity (None for a planned move); ``rule``
        the jog rule, aimed along the command, where it holds."""
        model = self.model
        q, p = self._q, self._p
        reached = model.project_reach_floats(goal)
        hit_reach = reached != goal
        branch, full_step = model.branch(q), None
        if not branch:
            branch, full_step = self._singular_branch(reached, q)
        reached, target, followed = self._followable(
            reached, branch, dt, model.singularity(q) < self.band, full_step, v_ref is None
        )
        onward = None
        if v_ref is not None and not any(v) and not any(v_ref):
            target, onward = self._onward(target, dt)
        ctx = tuple_new(
            StepContext, (model, q, self._rate, dt, p, model.jacobian_floats(q), branch)
        )  # (StepContext(...), without the call of Python its __new__ is)
        build = self._build
        if rule is not None:
            rule.follow(_sub(reached, p), target)  # it admits the reference's own step
            build = self._build_ruled
        weigh = functools.partial(self._metric, ctx.jac)
        problem = build(ctx, target, weigh)
        sol = solver.solve(problem, self._warm)
        self._warm = sol.rows
        self._yielded = sol.yielded
        # (a rule that gave way is not held to its row)
        checked = self._nonlinear_ruled if rule and not sol.yielded else self._nonlinear
        step, active, p_new = self._exact(ctx, problem, sol, checked)
        step, p_new, slowed = self._tip_speed(ctx, step, p_new)
        if slowed:
            active.append("workspace.max_tip_speed_mps")
        if hit_reach and "reach" not in active:
            active.append("reach")
        if onward is not None and onward not in active:
            active.append(onward)
        if max(map(abs, step)) < JOINT_EPS and max(map(abs, self._rate)) * dt < JOINT_EPS:
            step = (0.0,) * len(step)  # arrived: hold exactly instead of dithering by ulps
            p_new = None
        # The re-solves and the bisection for exactness, and the speed cut, put position
        # first: say so when the step they leave breaks an acceleration row. (The target
        # itself, taken as it is, keeps every row.)
        relaxed = sol.relaxed
        if not relaxed and (sol.solved or step is not sol.step):
            relaxed = solver.breaks(problem, problem.soft, step, 1e-12)
        q_new = _add(q, step)
        if p_new is None:
            p_new = model.forward_floats(q_new)
        self._last = _sub(p_new, p)
        if not followed:
            active.append("joint_rate")
        if v_ref is None:  # a planned move: its next point is its own
            self._v = _div(self._last, dt)
            self._cmd = p_new
            self._walls = ()
        elif active or not _dist(p_new, goal) <= self._close_reach:
            # A limit changed the step: the reference is where the joints went; its
            # velocity goes on (a wall takes what it cannot give, so sliding along it
            # keeps the command's part along it), and the commanded point is where it
            # would come to rest braking from there: nothing to catch up later.
            self._walls = self._wall_normals(ctx, problem, step)
            self._split = None
            before = self._v
            self._v = v_ref = self._followed(v_ref, dt)
            if any(v):
                self._v = v_ref = self._turned(v_ref, before, v, dt)
            cmd = list(p_new)
            for axes, pick, _, accel, _ in self._parts:
                part = pick(v_ref)
                speed = _hypot(*part)
                if speed > 0.0:
                    ahead = stopping_distance(speed, accel, dt) / speed
                    for i, x in zip(axes, part):  # noqa: B905 (per axis)
                        cmd[i] += x * ahead
            self._cmd = tuple(cmd)
        else:
            self._v = v_ref  # the exact integral goes on
            self._walls = ()
        if relaxed:
            self.relaxed_ticks += 1
        rate = _div(step, dt)
        self._q, self._p, self._rate = q_new, p_new, rate
        if not any(rate) and not any(self._v) and _dist(self._cmd, p_new) <= self._close_reach:
            self._cmd = p_new
        status, reported = self._status(active, caps, banded, any(step) or any(v))
        self._sliding = status is Status.AT_LIMIT
        found = (q_new, rate, p_new, reached, v, status._value_, reported, k, relaxed)
        return tuple_new(Tick, found)  # (Tick(*found); .value, a property, costs a µs)

    def _followed(self, v_ref: Vec, dt: float) -> Vec:
        """The reference's velocity after a limited tick: along the tip's last step, each
        part (tool point, pitch) no faster than the tip went by more than its
        acceleration gives in :data:`FOLLOW_LEAD_S`; across that step (into a wall, or
        turning) as it is. A reference that ran on at a speed the tip did not follow
        (at the folded pose on the floor, the tip slid at 1% of it) would, after a
        change of command, brake from that speed while the tip, following, still went
        back."""
        out: list[float] | None = None
        for axes, pick, _, accel, _ in self._parts:
            moved = pick(self._last)
            length = _hypot(*moved)
            if length == 0.0:
                continue
            over = dot(pick(v_ref), moved) / length - length / dt - accel * FOLLOW_LEAD_S
            if over > 0.0:
                if out is None:
                    out = list(v_ref)
                for i, x in zip(axes, moved, strict=True):
                    out[i] -= over * x / length
        return v_ref if out is None else tuple(out)

    def _turned(self, v_ref: Vec, before: Vec, v: Vec, dt: float) -> Vec:
        """The reference's velocity after a limited tick, each part's motion that is not
        along the command ``v`` (across it, or back against it) braked by what the
        part's acceleration gives in a tick beyond the change from ``before`` (its
        velocity last tick) this tick's reference made; its speed along the command is
        left to the reference. (The commanded point, set anew where the reference would
        come to rest, pulls it round by one tick's command alone: so slowly that, after
        a change of command, the tip went on back along the inner reach circle past the
        jog rule's time.)"""
        out: list[float] | None = None
        for axes, pick, _, accel, _ in self._parts:
            part = pick(v_ref)
            room = accel * dt - _dist(part, pick(before))
            if room <= 0.0:
                continue
            want = pick(v)
            speed2 = dot(want, want)
            if speed2 == 0.0:
                continue
            along = max(0.0, dot(part, want) / speed2)
            dv: Vec = tuple([along * x - y for x, y in zip(want, part, strict=True)])
            size = _hypot(*dv)
            if size == 0.0:
                continue
            if size > room:
                dv = _scale(dv, room / size)
            if out is None:
                out = list(v_ref)
            for i, x in zip(axes, dv, strict=True):
                out[i] += x
        return v_ref if out is None else tuple(out)

    def _followable(
        self,
        goal: Vec,
        branch: float,
        dt: float,
        banded: bool,
        full_step: Vec | None = None,
        planned: bool = False,
    ) -> tuple[Vec, Vec, bool]:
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
        target step and whether f = 1. ``full_step``: the joint step to ``goal`` on the
        branch, when the caller has it already; ``planned``: the goal is a planned
        move's point.
        """
        model, q, p = self.model, self._q, self._p
        to_goal = _sub(goal, p)
        distance = _hypot(*to_goal)
        if distance <= self._snap_reach:
            # The goal is the tip itself: hold. (At a straight pose the inverse of the
            # tip's own point, a few ulps off the circle, bends the elbow by √ulps: the
            # joints would dither there at rest.) But a planned move's pose a hair off
            # the straight or folded pose, on a branch still, whose point is on it (to
            # change branch there) takes the step: the tip's motion there is second
            # order, and holding would leave the elbow on the old branch.
            if planned and banded and model.branch(q):
                step = _sub(model.inverse_floats(goal, branch, q), q)
                if not model.branch(_add(q, step)):
                    return goal, step, True
            return goal, (0.0,) * len(q), True
        inverse = model.inverse_floats
        if full_step is None:  # (else given: the joint step to the goal on the branch)
            full_step = _sub(inverse(goal, branch, q), q)
        if not banded:
            return goal, full_step, True
        box = self._step_box(dt)
        within = [(lo - 1e-15, hi + 1e-15) for lo, hi in box]

        def fits(step: Vec) -> bool:
            for s, (lo, hi) in zip(step, within):  # noqa: B905, SIM110 (per joint; no generator)
                if not lo <= s <= hi:
                    return False
            return True

        if fits(full_step):
            self._follow = 1.0
            return goal, full_step, True
        # A joint on its stop (or braking from speed so that it cannot stay put) that
        # the step drives on against it: no share of the step fits either (but one of
        # a few ulps).
        if _pushed(full_step, box) is not None:
            self._follow = 1.0
            return goal, full_step, True
        project = model.project_reach_floats
        planar = len(p) == 2 and len(q) == 2
        if planar:  # (the planar pair's vectors written out below: the same operations)
            (p0, p1), (d0, d1), (q0, q1) = p, to_goal, q

        def share(f: float) -> tuple[Vec, Vec, bool]:
            """The point f of the way to the goal (within the reach: it is not convex),
            the joint step to it, and whether the joints can follow that step."""
            if planar:
                point = project((p0 + f * d0, p1 + f * d1))
                a, b = inverse(point, branch, q)
                step: Vec = (a - q0, b - q1)
            else:
                point = project(tuple([a + f * b for a, b in zip(p, to_goal)]))  # noqa: B905
                step = _sub(inverse(point, branch, q), q)
            for s, (lo, hi) in zip(step, within):  # noqa: B905 (per joint)
                if not lo <= s <= hi:
                    return point, step, False
            return point, step, True

        # From a little above the last tick's share (it changes slowly), then halving.
        f_bad, f, found = 1.0, min(0.5, 4.0 * self._follow), None
        for _ in range(FOLLOW_HALVINGS):
            point, step, ok = share(f)
            if ok:
                found = (f, point, step)
                break
            f_bad, f = f, 0.5 * f
        if found is None:
            self._follow = 1.0
            return goal, full_step, True
        f_ok, point, step = found
        for _ in range(FOLLOW_BISECTIONS):
            mid = 0.5 * (f_ok + f_bad)
            mid_point, mid_step, ok = share(mid)
            if ok:
                f_ok, point, step = mid, mid_point, mid_step
            else:
                f_bad = mid
        if f_ok * distance <= self._snap_reach:
            # A share that moves the tip by rounding only (a joint a few ulps short of
            # its stop lets that much through) is no share: the solve slides instead.
            self._follow = 1.0
            return goal, full_step, True
        self._follow = f_ok
        return point, step, False

    def _landing(self, dt: float) -> tuple[Vec, list[_Split | None] | None]:
        """The commanded point at STOP, and each part's landing split. A part of the
        reference (the tool point, the pitch) keeps its point, the exact integral, if it
        lands on it within its braking time from top speed, every step onward: not
        against the tip's last step nor its own first one. Braking as it does when
        moving (:func:`_reference`), or else with its acceleration split between its
        line of motion and across it (:func:`_split_for`). Where neither lands so (the
        point is nearer ahead than the braking distance, or too far to the side), the
        point moves onto the line of motion: the nearest to it the reference can stop
        at. (STOP while the reference still turns toward a new command leaves the
        point off its line, where braking onto it curves, overshoots and comes back.)"""
        cmd = list(self._cmd)
        splits: list[_Split | None] = []
        for axes, pick, top, accel, snap in self._parts:
            splits.append(None)
            v = pick(self._v)
            speed = _hypot(*v)
            if speed == 0.0 or accel <= 0.0:
                continue
            e = tuple([self._cmd[i] - self._p[i] for i in axes])
            u = pick(self._last)
            u = u if any(u) else v
            ticks = int(top / (accel * dt)) + 3
            if _lands_onward(
                e,
                v,
                u,
                ticks,
                dt,
                snap,
                functools.partial(_reference, top=top, accel=accel, dt=dt, snap=snap),
            ):
                continue
            w = _div(v, speed)
            split = _split_for(e, v, top, accel, dt)
            if split is not None and _lands_onward(
                e,
                v,
                u,
                ticks,
                dt,
                snap,
                functools.partial(_split_reference, split=split, dt=dt, snap=snap),
            ):
                splits[-1] = split
                continue
            ahead = max(stopping_distance(speed, accel, dt), dot(e, w))
            for i, x in zip(axes, w, strict=True):
                cmd[i] = self._p[i] + x * ahead
        return tuple(cmd), (splits if any(s is not None for s in splits) else None)

    def _onward(self, target: Vec, dt: float) -> tuple[Vec, str | None]:
        """After STOP, with the reference at rest: a target the joints cannot stop at
        this tick (a joint would change its rate by more than its acceleration) gives
        way to all joints braking together along their rates, as fast as the joint
        slowest to stop allows; that joint's acceleration key (where every joint can
        stop this tick, the key of the first whose acceleration kept it from the
        target). On one line in joint space, the tip goes on along its last motion
        (each joint braking alone at its own acceleration turns it: near the folded
        pose the desk arm's tip turned 90° and went back)."""
        rate = self._rate
        if not any(rate):
            return target, None
        tol = 1e-12 * dt
        missed = None
        for i, (s, r, a) in enumerate(zip(target, rate, self._accel_list)):  # noqa: B905
            if abs(s - r * dt) > a * dt * dt + tol:
                missed = i
                break
        if missed is None:
            return target, None
        share, slowest = 1.0, missed
        for i, (r, a) in enumerate(zip(rate, self._accel_list)):  # noqa: B905 (per joint)
            if r and a * dt / abs(r) < share:
                share, slowest = a * dt / abs(r), i
        keep = (1.0 - share) * dt
        return tuple([r * keep for r in rate]), self._accel_keys[slowest]

    def _step_box(self, dt: float) -> list[tuple[float, float]]:
        """Each joint's (lo, hi) step this tick (rad) within its rate, acceleration and
        range: what the joints can follow."""
        boxes = []
        rng = self._range
        for i, (m, a, r) in enumerate(
            zip(self._rate_list, self._accel_list, self._rate)  # noqa: B905 (per joint)
        ):
            # (max and min of two, written out: the same value, a call less each)
            lo, x = -m * dt, (r - a * dt) * dt
            lo = x if x > lo else lo
            hi, x = m * dt, (r + a * dt) * dt
            hi = x if x < hi else hi
            if rng is not None:
                q = self._q[i]
                x = rng[0][i] - q
                lo = x if x > lo else lo
                x = rng[1][i] - q
                hi = x if x < hi else hi
            boxes.append((lo, hi))
        return boxes

    def _singular_branch(self, goal: Vec, q: Vec) -> tuple[float, Vec]:
        """The branch to leave a straight or folded pose on: the arm file's
        ``elbow_preference``, unless a joint on its stop keeps the elbow from bending
        that way and the other way is free; and the joint step to ``goal`` on it."""
        preferred = self.model.preferred_branch(goal, self.settings.elbow_preference)
        inverse = self.model.inverse_floats
        step = _sub(inverse(goal, preferred, q), q)
        if self._range is None:
            return preferred, step
        lo, hi = self._range
        if _blocked(q, step, lo, hi):
            other = _sub(inverse(goal, -preferred, q), q)
            if not _blocked(q, other, lo, hi):
                return -preferred, other
        return preferred, step

    def _status(
        self, active: list[str], caps: tuple[str, ...], banded: bool, moving: bool
    ) -> tuple[Status, tuple[str, ...]]:
        """The tick's status and its limits: a pose outside names the limit it is past
        first; walls before the jog rule; speed limits only when no wall is active."""
        walls = []
        for key in active:  # (a loop: a comprehension is a call of its own)
            if not key.endswith(_SPEED_KEYS):
                walls.append(key)
        if len(walls) > 1 and NoGoingBack.key in walls:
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
        checked: list[tuple[int, Limit]],
    ) -> tuple[Vec, list[str], Vec | None]:
        """The solution's step, solved again with tightened rows while it breaks a limit
        exactly (the Cartesian rows are first-order: the pose may dip past by the
        second-order term); shortened by bisection toward 0 if that does not settle.
        ``checked``: the limits whose rows are not exact, each with its index among the
        problem's limits. Returns the step, the active limits' keys and the task point
        it reaches (None when not worked out)."""
        step, active = sol.step, list(sol.active)
        model = ctx.model
        if not checked:
            return step, active, None
        for _ in range(RESOLVES):
            q_new = _add(ctx.q, step)
            p_new = model.forward_floats(q_new)
            bad = []
            for i, lim in checked:
                ex = lim.step_excess(ctx, q_new, p_new)
                if ex > 0.0:
                    bad.append((i, ex))
            if not bad:
                return step, active, p_new
            h = list(problem.h)
            for i, ex in bad:
                # the row's first-order motion must make up what the pose overshot
                for r in (r for r, owner in enumerate(problem.owner) if owner == i):
                    h[r] = min(h[r], dot(problem.G[r], step) - 1.5 * ex - TOL)
                    if problem.keys[r] not in active:
                        active.append(problem.keys[r])
            problem = problem.with_h(tuple(h))
            again = solver.solve(problem)
            step = again.step
            if again.yielded:  # (a rule that gave way is not held to its row)
                checked = [(i, lim) for i, lim in checked if not lim.yields]
        lo, hi = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            q_mid = tuple(a + mid * b for a, b in zip(ctx.q, step, strict=True))
            p_mid = model.forward_floats(q_mid)
            if all(lim.step_excess(ctx, q_mid, p_mid) <= 0.0 for _, lim in checked):
                lo = mid
            else:
                hi = mid
        return _scale(step, lo), active, None

    def _tip_speed(
        self, ctx: StepContext, step: Vec, p_new: Vec | None
    ) -> tuple[Vec, Vec | None, bool]:
        """The step shortened until the tool point's chord is within the speed limit;
        the task point it reaches (``p_new``: that of ``step``, if known)."""
        limit = self.v_max * ctx.dt * (1.0 + 1e-9)
        slowed = False
        for _ in range(3):
            if p_new is None:
                p_new = self.model.forward_floats(_add(ctx.q, step))
            chord = _dist(self._tip_of(p_new), self._tip_of(ctx.p))
            if chord <= limit:
                break
            step = _scale(step, self.v_max * ctx.dt / chord)
            p_new = None
            slowed = True
        return step, p_new, slowed


def _reference(
    e: Vec, v: Vec, top: float, accel: float, dt: float, snap: float
) -> tuple[Vec, bool]:
    """The reference's next velocity for the error ``e`` to its commanded point and its
    velocity ``v`` now: toward the point at most ``top`` and the braking speed for the
    distance, changed by at most ``accel``·Δt; and whether it is on the point (within
    ``snap``, and moving less)."""
    dist = _hypot(*e)
    if dist > snap:
        w = min(top, braking_speed(dist, accel, dt), dist / dt)
        want = _scale(e, w / dist)
    else:
        want = (0.0,) * len(e)
    dv = _sub(want, v)
    dv_norm = _hypot(*dv)
    if dv_norm > accel * dt:
        dv = _scale(dv, accel * dt / dv_norm)
    v_ref = _add(v, dv)
    return v_ref, dist <= snap and _hypot(*v_ref) * dt <= snap


def _lands_onward(
    e: Vec,
    v: Vec,
    u: Vec,
    ticks: int,
    dt: float,
    snap: float,
    law: Callable[[Vec, Vec], tuple[Vec, bool]],
) -> bool:
    """Whether the reference at velocity ``v``, ``e`` short of its point, lands on it
    by ``law`` (its next velocity and whether it is on the point) within ``ticks``,
    every step onward: not against ``u`` (the tip's last step) nor its own first."""
    tol = 1e-3 * snap
    first: Vec | None = None
    for _ in range(ticks):
        v, on = law(e, v)
        step = e if on else _scale(v, dt)
        if first is None:
            first = step
        if dot(step, u) < -tol or dot(step, first) < -tol:
            return False
        if on:
            return True
        e = _sub(e, step)
    return False


class _Split(NamedTuple):
    """A landing after STOP on two lines: along the reference's motion (unit ``along``)
    braking at ``accel_along``, and across it toward the point (unit ``across``) at
    ``accel_across`` and at most ``top_across``; the two accelerations within the
    reference's own (their squares sum to its square)."""

    along: Vec
    across: Vec
    top: float
    accel_along: float
    accel_across: float
    top_across: float


def _split_for(e: Vec, v: Vec, top: float, accel: float, dt: float) -> _Split | None:
    """The split landing on the point ``e`` ahead from velocity ``v``: the least
    acceleration along the motion that stops it within the point's distance along it
    (found by bisection), the rest across. None when that takes all of ``accel`` (the
    point is nearer ahead than the braking distance) or the point is on the line."""
    speed = _hypot(*v)
    along = _div(v, speed)
    ahead = dot(e, along)
    side = _sub(e, _scale(along, ahead))
    width = _hypot(*side)
    if width == 0.0 or stopping_distance(speed, accel, dt) >= ahead:
        return None
    lo, hi = 0.0, accel  # (stopping within ``ahead`` at hi, not at lo)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if stopping_distance(speed, mid, dt) <= ahead:
            hi = mid
        else:
            lo = mid
    across = math.sqrt(max(accel * accel - hi * hi, 0.0))
    if across == 0.0:
        return None
    return _Split(
        along, _div(side, width), top, hi, across, math.sqrt(max(top * top - speed * speed, 0.0))
    )


def _split_reference(e: Vec, v: Vec, split: _Split, dt: float, snap: float) -> tuple[Vec, bool]:
    """:func:`_reference` on the split's two lines, each with its own acceleration."""
    (a,), on_a = _reference(
        (dot(e, split.along),), (dot(v, split.along),), split.top, split.accel_along, dt, snap
    )
    (b,), on_b = _reference(
        (dot(e, split.across),),
        (dot(v, split.across),),
        split.top_across,
        split.accel_across,
        dt,
        snap,
    )
    return _add(_scale(split.along, a), _scale(split.across, b)), on_a and on_b


def _into_walls(
    v: Vec,
    axes: Sequence[int],
    pick: _Pick,
    walls: tuple[Vec, ...],
    tip_v: Vec,
    press: float,
) -> Vec:
    """``v`` moving into each wall (a unit normal over ``axes``, whose entries ``pick``
    gives) no faster than the tip (velocity ``tip_v``) does, and ``press`` of the rest."""
    for normal in walls:
        excess = (1.0 - press) * (dot(pick(v), normal) - dot(pick(tip_v), normal))
        if excess > 0.0:
            out = list(v)
            for i, n in zip(axes, normal, strict=True):
                out[i] -= excess * n
            v = tuple(out)
    return v


def _lead_within_braking(speed: float, top: float, accel: float, dt: float) -> float:
    """The farthest a reference moving at ``speed`` toward its point can be from it and
    still come to rest on it within ``top``/``accel``, the time braking from its top
    speed takes: speeding up to a peak p at ``accel`` then braking takes (2p − speed)/a,
    at most top/a for p = (top + speed)/2, and covers (p² − speed²)/(2a) and then the
    braking distance from p (the discrete ticks': :func:`stopping_distance` + p·Δt).
    At ``speed`` = ``top`` it is that braking distance: the steady lag of a jog at top
    speed, which the bound leaves as it is."""
    peak = 0.5 * (top + min(speed, top))
    ramp = max(0.0, peak * peak - speed * speed) / (2.0 * accel)
    return ramp + stopping_distance(peak, accel, dt) + peak * dt


def _pushed(step: Vec, box: list[tuple[float, float]]) -> tuple[int, bool] | None:
    """The first joint whose box (lo, hi) of steps ends at 0 (within :data:`JOINT_EPS`:
    on its stop) or short of it on the side the step goes past, and that side (True:
    the upper end), or None."""
    for i, (s, (lo, hi)) in enumerate(zip(step, box)):  # noqa: B905 (per joint)
        if hi <= JOINT_EPS and s > hi + 1e-15:
            return i, True
        if lo >= -JOINT_EPS and s < lo - 1e-15:
            return i, False
    return None


def _solve_transposed(jac: Sequence[Sequence[float]], g: Vec) -> Vec:
    """The least-squares n of Jᵀn = g for square J by rows (numpy's ``lstsq``: where
    J's singular values are apart by more than 1/(2ε), the smaller counts as zero)."""
    if len(g) != 2:
        n = np.linalg.lstsq(np.array(jac).T, np.array(g), rcond=None)[0]
        return tuple(float(x) for x in n)
    (a, b), (c, d) = jac
    det = a * d - b * c
    frob = a * a + b * b + c * c + d * d
    top = 0.5 * (frob + math.sqrt(max(frob * frob - 4.0 * det * det, 0.0)))  # σ_max²
    if abs(det) > _RANK_TOL * top:
        return ((d * g[0] - c * g[1]) / det, (a * g[1] - b * g[0]) / det)
    if top == 0.0:
        return (0.0, 0.0)
    # Rank one: Jᵀ = σ v uᵀ, so its pseudo-inverse is J / σ².
    return ((a * g[0] + b * g[1]) / top, (c * g[0] + d * g[1]) / top)


_RANK_TOL = 2.0 * np.finfo(float).eps  # lstsq's rcond for a 2 × 2 matrix


# Vectors of plain floats (tuples, of one length; the planar pair's written out: the
# same operations, in a tick's most frequent calls).
def _add(a: Sequence[float], b: Sequence[float]) -> Vec:
    if len(a) == 2:
        return (a[0] + b[0], a[1] + b[1])
    return tuple(map(operator.add, a, b))


def _sub(a: Sequence[float], b: Sequence[float]) -> Vec:
    if len(a) == 2:
        return (a[0] - b[0], a[1] - b[1])
    return tuple(map(operator.sub, a, b))


def _scale(a: Sequence[float], f: float) -> Vec:
    if len(a) == 2:
        return (f * a[0], f * a[1])
    return tuple(map(f.__mul__, a))


def _div(a: Sequence[float], d: float) -> Vec:
    if len(a) == 2:
        return (a[0] / d, a[1] / d)
    return tuple(map(d.__rtruediv__, a))


def _blocked(q: Vec, step: Vec, lo: Vec, hi: Vec) -> bool:
    """Whether ``step`` drives a joint on its stop (within 1e-9 rad) on against it."""
    for v, s, low, high in zip(q, step, lo, hi):  # noqa: B905 (per joint)
        if (v >= high - 1e-9 and s > 0.0) or (v <= low + 1e-9 and s < 0.0):
            return True
    return False


# The norm of a vector and the distance of two (as math.hypot of their difference:
# the same operations), called as they are.
_hypot, _dist = math.hypot, math.dist


__all__ = ["TICK_STATUSES", "JogController", "Status", "Tick", "braking_speed"]
