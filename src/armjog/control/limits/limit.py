r"""The interface every limit implements, and the braking law they share.

A limit says, for the next tick, which joint steps Δq (rad, over the period Δt) it
allows — a linear inequality ``G·Δq ≤ h`` (:class:`Constraint`, as in mink) built at the
pose ``q`` — and, exactly, how far a pose is past it (:meth:`Limit.excess`, ≤ 0 inside).

**A pose outside a limit is admitted.** Every limit allows a step from q to q′ iff
g(q′) ≤ max(0, g(q)), with g its excess: no broken limit gets worse and none that holds
is broken. Its rows say the same to first order (the braking speed toward a limit
already passed is 0), and :meth:`Limit.step_excess` checks it exactly. So a bus servo
that powers up past a soft limit, or a tip resting below the floor, is not frozen:
nothing moves without a command, and a jog may only bring it back in.

**Braking.** Position limits cap the speed toward them by :func:`braking_speed` of the
distance left, so the arm arrives at rest with every deceleration within its limit.
Each brakes at :data:`BRAKE_SHARE` of the deceleration it is given: two limits braking
at once (a corner of two walls, a wall met while a joint brakes for its stop, the
floor along a joint stop) ask the joints for both decelerations together, and at the
full deceleration each those would not fit in the joints' accelerations.

**A stop near a wall.** Braking a joint for its stop may itself drive the tip toward a
wall (a folded arm sliding along the floor into β's stop: β braking turns the tip down,
and α alone must turn it back, through a reach half β's). Then the other joints give
the wall what that braking takes from it, and the stop brakes at what they can give
(:func:`stop_accel`), so the two fit in the joints' accelerations together.
"""

from __future__ import annotations

import functools
import math
import operator
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import NamedTuple, TypeVar

import numpy as np
from numpy.typing import NDArray

from armjog.core.model import ArmModel, Floats

Array = NDArray[np.float64]

#: The share of its deceleration a position limit brakes at (see the module).
BRAKE_SHARE = 0.5

#: Tolerance of the exact checks (rad or m): a pose this close to a limit is on it.
TOL = 1e-12


def braking_speed(distance: float, accel: float, dt: float) -> float:
    """Largest speed v from which a stop within ``distance`` is possible when the speed
    drops by u = accel·Δt each tick.

    Moving v, v − u, …, v − n·u for n + 1 ticks (n = ⌊v/u⌋) covers
    Δt·((n + 1)·v − u·n(n + 1)/2); setting that to the distance d gives
    v = (d/Δt + u·n(n + 1)/2) / (n + 1), with n chosen so that n·u ≤ v ≤ (n + 1)·u.
    It is exact for the discrete ticks (≈ √(2·a·d) for large d). 0 for d ≤ 0.
    """
    if distance <= 0.0:
        return 0.0
    u = accel * dt
    d = distance / dt
    n = int(_sqrt(2.0 * d / u + 0.25) - 0.5)  # (≥ 0: the root is)
    v = 0.0
    for _ in (1, 2, 3, 4):  # (a constant tuple: cheaper than range(4) in a tick)
        v = (d + u * n * (n + 1) / 2.0) / (n + 1)
        if v < n * u and n > 0:
            n -= 1
        elif v > (n + 1) * u:
            n += 1
        else:
            return v
    return v


_sqrt = math.sqrt


def stopping_distance(speed: float, accel: float, dt: float) -> float:
    """Distance covered after this tick while braking from ``speed`` at ``accel``:
    Δt·Σ_{k=1..n} (v − k·u), n = ⌊v/u⌋, u = accel·Δt — so that
    ``braking_speed(stopping_distance(v) + v·Δt) == v``."""
    u = accel * dt
    if speed <= 0.0 or u <= 0.0:
        return 0.0
    n = int(speed / u)
    return dt * (n * speed - u * n * (n + 1) / 2.0)


def braking_speed_many(distance: Array, accel: float, dt: float) -> Array:
    """:func:`braking_speed` of each of the distances (the same law, on arrays)."""
    distance = np.asarray(distance, dtype=float)
    u = accel * dt
    d = np.maximum(distance, 0.0) / dt
    n = np.maximum(0.0, np.floor(np.sqrt(2.0 * d / u + 0.25) - 0.5))
    v = d
    for _ in range(4):
        v = (d + u * n * (n + 1.0) / 2.0) / (n + 1.0)
        lower = (v < n * u) & (n > 0.0)
        higher = v > (n + 1.0) * u
        if not (lower.any() or higher.any()):
            break
        n = n - lower + higher
    return np.where(distance > 0.0, v, 0.0)


def range_approach_caps(
    value: Array,
    rate: Array,
    lo: float | None,
    hi: float | None,
    accel: float,
    dt: float,
) -> Array:
    """The largest path speeds ṡ at which a coordinate ``value`` (per sample, changing
    by ``rate`` per unit of the path parameter) moves toward ``lo`` or ``hi`` no faster
    than its braking speed at ``accel`` (inf where it moves toward neither)."""
    caps = np.full(len(value), np.inf)
    if hi is not None:
        up = rate > 0.0
        caps[up] = braking_speed_many(hi - value[up], accel, dt) / rate[up]
    if lo is not None:
        down = rate < 0.0
        caps[down] = np.minimum(
            caps[down], braking_speed_many(value[down] - lo, accel, dt) / -rate[down]
        )
    return caps


@functools.lru_cache(maxsize=256)
def braking_distance(speed: float, accel: float, dt: float) -> float:
    """A distance from which on :func:`braking_speed` is over ``speed``: a hair more
    than ``stopping_distance(speed) + speed·Δt``, the distance whose braking speed is
    ``speed`` (braking_speed grows with the distance). Lets a limit far from binding
    skip its rows without working out the braking speed."""
    return (stopping_distance(speed, accel, dt) + speed * dt) * (1.0 + 1e-9) + 1e-300


#: :func:`braking_distance` without its cache, for speeds that change every tick.
_braking_distance = braking_distance.__wrapped__


#: A vector of plain floats (a tick works on these: a tiny numpy array costs more than
#: its arithmetic), and a matrix as a tuple of its rows.
Vec = tuple[float, ...]
Rows = tuple[Vec, ...]

#: A wall at a pose: its row g (g·q̇ is the tip's speed toward it) and the distance left.
WallAt = tuple[Vec, float]


def dot(a: Floats, b: Floats) -> float:
    """a·b of two vectors of floats (of one length), summed in order from 0 (as
    ``sum`` does: written out for two, the planar pair's length)."""
    if len(a) == 2:
        return 0.0 + a[0] * b[0] + a[1] * b[1]
    return sum(map(operator.mul, a, b))


_T = TypeVar("_T")


def picker(axes: Sequence[int]) -> Callable[[Sequence[_T]], tuple[_T, ...]]:
    """A getter of the entries ``axes`` of a tuple, as a tuple: a slice where they are
    contiguous (the tool point's lead the task point on every model). A C call, not one
    of Python: a tick picks parts a dozen times."""
    first = axes[0]
    if list(axes) == list(range(first, first + len(axes))):
        return operator.itemgetter(slice(first, first + len(axes)))
    return operator.itemgetter(*axes)  # (two or more: a tuple)


class StepContext(NamedTuple):
    """What the limits read to build a tick's constraints (plain floats).

    Attributes:
        model: The arm model.
        q: Joint angles now, rad.
        rate: Joint rates of the last tick, rad/s.
        dt: The period, s.
        p: The task point now (``model.forward(q)``).
        jac: ``model.jacobian(q)``, by rows.
        branch: The elbow branch the tick's target is on, ±1 (the sign of sin d).
    """

    model: ArmModel
    q: Vec
    rate: Vec
    dt: float
    p: Vec
    jac: Rows
    branch: float


#: Row k of a box on the joints' steps bounds one joint, on a side: ``2·joint`` for
#: Δq_joint ≤ h_k, ``2·joint + 1`` for −Δq_joint ≤ h_k.
Bound = int


class Constraint(NamedTuple):
    """Rows ``G·Δq ≤ h`` on the tick's joint step (G by rows, plain floats);
    ``keys[i]`` names row i's limit. ``bounds`` is given when every row bounds one
    joint (the joint's range, rate, acceleration): row k is the box side ``bounds[k]``."""

    G: Rows
    h: Vec
    keys: tuple[str, ...]
    bounds: tuple[Bound, ...] | None = None


#: ``tuple_new(Constraint, (G, h, keys, bounds))`` makes a :class:`Constraint`, as
#: ``Constraint(G, h, keys, bounds)`` does, without the call of Python the NamedTuple's
#: own ``__new__`` is (in a tick's limits, it cost as much as their rows).
tuple_new = tuple.__new__


def box_rows(n: int) -> tuple[Rows, tuple[Bound, ...]]:
    """The rows Δq_i ≤ ·, then −Δq_i ≤ ·, for n joints, and their box sides."""
    eye = tuple(tuple(1.0 if j == i else 0.0 for j in range(n)) for i in range(n))
    rows = eye + tuple(tuple(-x for x in row) for row in eye)
    return rows, tuple(2 * i for i in range(n)) + tuple(2 * i + 1 for i in range(n))


class Limit(ABC):
    """One limit of the arm (a joint's range, the floor, …), named by its config key."""

    #: The arm file's key for this limit (``"joints.alpha.max_deg"``, ``"workspace.floor_m"``).
    key: str
    #: False for limits the solve may give up when nothing else is feasible (the
    #: acceleration limits: a wall outranks them).
    hard: bool = True
    #: True for a rule that gives way first, before the soft limits, when the rows
    #: cannot all hold, by at most :meth:`give_way` (the jog rule no_going_back: a jump
    #: in the joints' rates is worse than a step a hair back).
    yields: bool = False
    #: True when the rows are exact (the limit is linear in q): no check on the pose.
    linear: bool = True

    @abstractmethod
    def constraint(self, ctx: StepContext) -> Constraint | None:
        """The rows this limit puts on the next step, or None when it cannot bind."""

    def give_way(self, ctx: StepContext) -> float:
        """For a limit that :attr:`yields`: the most its rows' bounds may be raised by
        this tick (their units)."""
        return 0.0

    def excess(self, model: ArmModel, q: Floats, p: Floats) -> float:
        """How far the pose q (task point p) is past this limit (m or rad; ≤ 0: inside).
        Limits on motion alone (rates, accelerations) are never "past" at a pose."""
        return -math.inf

    def excess_many(self, model: ArmModel, q: Array, p: Array) -> Array:
        """:meth:`excess` of each pose: q of shape (n, joints), p (n, task) → (n,).
        For checking a planned path along its samples; limits vectorise it."""
        return np.array([self.excess(model, qi, pi) for qi, pi in zip(q, p, strict=True)])

    def step_excess(self, ctx: StepContext, q_new: Vec, p_new: Vec) -> float:
        """By how much the step to q_new (task point p_new) breaks g(q′) ≤ max(0, g(q))
        exactly (≤ 0: it does not). For the limits that are not :attr:`linear`."""
        before = self.excess(ctx.model, ctx.q, ctx.p)
        return self.excess(ctx.model, q_new, p_new) - max(0.0, before)

    def approach_caps(
        self,
        model: ArmModel,
        q: Array,
        p: Array,
        dq: Array,
        dp: Array,
        dt: float,
        share: float,
    ) -> Array:
        """For a path through the poses q (n, joints) with task points p, moving dq and
        dp per unit of its parameter s: the largest ṡ at each pose at which the speed
        toward this limit is within the braking speed the tick allows at ``share`` of
        its deceleration (inf where it cannot bind). A planned move kept under these
        caps is never braked by the limit (the planner's speed profile)."""
        return np.full(len(q), np.inf)

    def describe(self, model: ArmModel, q: Array) -> str | None:
        """The pose's breach of this limit in words with its key, or None if inside."""
        return None

    def breach_key(self, model: ArmModel, q: Array) -> str:
        """The config key to report for a pose past (or at) this limit: for a limit with
        two ends, the key of the end it is nearer."""
        return self.key


#: A wall never brakes at less than this share of the tip's deceleration, however
#: little the joints can give toward it (else a joint on its stop could freeze the tip
#: far from the wall).
PUSH_FLOOR = 0.25

#: What the joints at pose q can give to turn down the speed g·q̇ toward a wall, per s
#: (:meth:`~armjog.control.limits.JointPosition.push` of the arm's joints).
Push = Callable[[Vec, Vec, float], float]


def wall_accel(accel: float, push: Push | None, q: Vec, g: Vec, dt: float) -> float:
    """The deceleration a wall with row g brakes at: :data:`BRAKE_SHARE` of ``accel``
    (the tip's), or of what the joints can give toward it at q where that is less (a
    folded arm with the elbow on its stop turns the tip down by the shoulder alone,
    through the short reach), but no less than :data:`PUSH_FLOOR` of ``accel``."""
    if push is not None:
        accel = max(PUSH_FLOOR * accel, min(accel, push(q, g, dt)))
    return BRAKE_SHARE * accel


def capped_wall_speed(
    ctx: StepContext, g: Vec, distance: float, accel: float, push: Push | None, cap: float
) -> float:
    """The braking speed toward a wall of row g at ``distance`` (m), braking at
    :func:`wall_accel` of ``accel`` and ``push``; ``cap`` where that is less (from the
    distance braking from ``cap`` needs at the least deceleration on, without ``push``)."""
    dt = ctx.dt
    least = BRAKE_SHARE * accel * (1.0 if push is None else PUSH_FLOOR)
    # (not cached: the cap changes every tick, and would push out the cached distances
    # of the walls' constant speeds)
    if distance >= _braking_distance(cap, least, dt) * (1.0 + 1e-9):
        return cap
    return min(cap, braking_speed(distance, wall_accel(accel, push, ctx.q, g, dt), dt))


class TipWall(Limit):
    """A limit on the tip (floor, box, keep-out): it brakes the tip toward each of its
    walls at :func:`wall_accel` of ``accel`` (the tip's deceleration, m/s²) and ``push``
    (what the joints can give toward it). A joint stop whose braking drives the tip
    toward one of them brakes at less (:func:`stop_accel`)."""

    accel: float
    push: Push | None

    @abstractmethod
    def walls_at(self, model: ArmModel, q: Vec, p: Vec, jac: Rows) -> list[WallAt]:
        """Each wall at the pose q (task point p, Jacobian ``jac`` by rows) as its row g
        (g·q̇ is the tip's speed toward it, m/s) and the distance left to it, m, in an
        order fixed by the limit."""

    def wall_speed(self, ctx: StepContext, g: Vec, distance: float, cap: float) -> float:
        """The braking speed toward the wall of row g at ``distance`` (m/s) at the tick's
        pose, or ``cap`` where that is less than it."""
        return capped_wall_speed(ctx, g, distance, self.accel, self.push, cap)


def most_decel(w: Vec, g: Vec, accel: Floats) -> float:
    """The largest w·q̈ the joints give (each |q̈_j| ≤ ``accel[j]``) with g·q̈ ≤ 0: how
    fast a stop can turn down its speed −w·q̇ while the tip's speed toward the wall of
    row g does not grow. From the box's best corner, the joints give g·q̈ back in the
    order of what that costs of w·q̈ (the least first) until g·q̈ ≤ 0."""
    x = [
        math.copysign(a, wj) if wj else -math.copysign(a, gj)
        for wj, gj, a in zip(w, g, accel, strict=True)
    ]
    over = dot(g, x)
    best = dot(w, x)
    if over <= 0.0:
        return best
    costs = sorted(
        (abs(wj / gj), 2.0 * a * abs(gj))
        for wj, gj, a in zip(w, g, accel, strict=True)
        if wj and gj and (wj > 0.0) == (gj > 0.0)
    )
    for cost, room in costs:
        back = min(room, over)
        best -= cost * back
        over -= back
        if over <= 0.0:
            break
    return best


def stop_accel(
    ctx: StepContext,
    n: Vec,
    accel: float,
    joint_accel: Floats,
    walls: Sequence[TipWall],
    distance: float,
) -> float:
    """The deceleration a stop brakes at: :data:`BRAKE_SHARE` of ``accel`` (its own,
    in the units of n·q), or of less where braking it drives the tip into a wall.

    n·q̇ is the joints' speed toward the stop, ``distance`` (n·q units) the distance
    left, ``joint_accel`` the joints' accelerations, ``walls`` the limits on the tip.
    For each wall of row g, bringing the stop's speed v to rest adds u = −g·n·v/|n|² to
    the tip's speed s = g·q̇ toward the wall (u > 0: it drives the tip toward it); the
    wall's braking speed v_w at the pose absorbs what that leaves under it. The share
    c = (s + u − v_w)/u of u it cannot absorb (clipped to 0..1) must come from the other
    joints: the stop then brakes at (1 − c)·accel + c·L, L what the joints can give it
    with the tip's speed toward the wall not growing (:func:`most_decel`), the less of L
    at the pose and at the pose on the stop (the reach a folded arm turns the tip by
    shrinks toward the stop). Never below :data:`PUSH_FLOOR` of ``accel``: a wall does
    not freeze a joint far from its stop."""
    toward = dot(n, ctx.rate)
    if toward <= 0.0 or not walls:
        return BRAKE_SHARE * accel
    norm2 = dot(n, n)
    w: Vec | None = None
    decel = accel
    on_stop: list[list[WallAt]] | None = None
    for k, wall in enumerate(walls):
        for j, (g, dist) in enumerate(wall.walls_at(ctx.model, ctx.q, ctx.p, ctx.jac)):
            u = -dot(g, n) * toward / norm2
            if u <= 0.0:
                continue
            s = dot(g, ctx.rate)
            c = (s + u - wall.wall_speed(ctx, g, dist, s + u)) / u
            if c <= 0.0:
                continue
            if w is None:
                w = tuple([-x for x in n])
            most = most_decel(w, g, joint_accel)
            if on_stop is None:
                q = tuple([qi + x * distance / norm2 for qi, x in zip(ctx.q, n, strict=True)])
                p, jac = ctx.model.forward_floats(q), ctx.model.jacobian_floats(q)
                on_stop = [lim.walls_at(ctx.model, q, p, jac) for lim in walls]
            if j < len(on_stop[k]):
                most = min(most, most_decel(w, on_stop[k][j][0], joint_accel))
            c = min(c, 1.0)
            decel = min(decel, (1.0 - c) * accel + c * most)
    return BRAKE_SHARE * max(PUSH_FLOOR * accel, decel)


def wall_rows(
    ctx: StepContext,
    axis: int,
    bound: float,
    side: float,
    accel: float,
    key: str,
    speed: float,
    push: Push | None = None,
) -> Constraint | None:
    """One row for a plane ``side·(p[axis] − bound) ≤ 0`` of the task space: the speed
    toward it at most the braking speed for the distance left (0 once on or past it),
    braking at :func:`wall_accel`.
    None where that speed is over twice ``speed`` (the tip's speed limit): the row
    cannot bind this tick."""
    dt = ctx.dt
    distance = side * (bound - float(ctx.p[axis]))
    top = 2.0 * speed
    if push is None:
        accel = BRAKE_SHARE * accel
        if distance >= braking_distance(top, accel, dt):
            return None
        g = tuple([side * j for j in ctx.jac[axis]])
    else:
        # wall_accel gives at least BRAKE_SHARE·PUSH_FLOOR·accel, and the distance
        # braking from twice the speed needs only shrinks as the deceleration grows:
        # from the distance it needs at that least one on (and a margin over the
        # rounding of the check below), no row (what the joints can give is not needed)
        least = BRAKE_SHARE * (PUSH_FLOOR * accel)
        if distance >= braking_distance(top, least, dt) * (1.0 + 1e-9):
            return None
        g = tuple([side * x for x in ctx.jac[axis]])
        # (wall_accel(accel, push, ctx.q, g, dt), written out)
        accel = BRAKE_SHARE * max(PUSH_FLOOR * accel, min(accel, push(ctx.q, g, dt)))
    v = braking_speed(distance, accel, dt)
    if v > top:
        return None
    return tuple_new(Constraint, ((g,), (dt * v,), (key,), None))


def wall_caps(
    model: ArmModel,
    q: Array,
    p: Array,
    dp: Array,
    bounds: list[tuple[int, float | None, float | None]],
    accel: float,
    push: Push | None,
    dt: float,
    share: float,
) -> Array:
    """:meth:`Limit.approach_caps` for planes p[axis] ≤ hi and ≥ lo, each braking at
    ``share`` of :func:`wall_accel` at each pose."""
    caps = np.full(len(q), np.inf)
    for axis, lo, hi in bounds:
        if push is None:
            a = np.full(len(q), BRAKE_SHARE * accel)
            b = a
        else:
            jac = [model.jacobian_floats(tuple(x)) for x in q.tolist()]
            rows = [j[axis] for j in jac]
            a = np.array(
                [
                    wall_accel(accel, push, tuple(x), r, dt)
                    for x, r in zip(q.tolist(), rows, strict=True)
                ]
            )
            b = np.array(
                [
                    wall_accel(accel, push, tuple(x), tuple(-v for v in r), dt)
                    for x, r in zip(q.tolist(), rows, strict=True)
                ]
            )
        for i in range(len(q)):
            c = range_approach_caps(
                p[i : i + 1, axis], dp[i : i + 1, axis], None, hi, share * a[i], dt
            )
            c = np.minimum(
                c,
                range_approach_caps(
                    p[i : i + 1, axis], dp[i : i + 1, axis], lo, None, share * b[i], dt
                ),
            )
            caps[i] = min(caps[i], float(c[0]))
    return caps
