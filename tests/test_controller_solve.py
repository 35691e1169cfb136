"""The tick's solve (armjog.control.solve) against a brute-force answer, on seeded random
two-joint problems built through armjog.control.step.build from limit objects; and the
builder a controller keeps against a new one on every tick of seeded jogs.

The reference enumerates every active set of at most two rows (on two joints the
minimiser of a strictly convex quadratic over half-planes lies on at most two of their
lines) and keeps the best candidate that keeps the rows: it shares no code with the
solve. The problems mix what a tick has: hard rows that Δq = 0 keeps (a wall, a joint's
range), an acceleration box around the last step (soft; it may leave 0 out), and one row
of a rule that yields (the jog rule), with how far it may give way.
"""

from __future__ import annotations

import itertools
import math
import random
from pathlib import Path

import numpy as np
import pytest

from armjog.config import load_config
from armjog.control.controller import JogController
from armjog.control.limits.limit import Constraint, Limit, StepContext
from armjog.control.limits.no_going_back import GIVE_WAY_MPS, NoGoingBack
from armjog.control.settings import jog_settings
from armjog.control.solve import solve
from armjog.control.step import build
from family_support import planar_examples, spatial_examples

#: A row holds in the reference within this (rad or m per tick).
TOL = 1e-11


class FixedRows(Limit):
    """Rows given as they are (a test limit)."""

    linear = True

    def __init__(self, key: str, G, h, *, hard: bool = True, give: float | None = None):
        self.key = key
        self.rows = Constraint(tuple(map(tuple, G)), tuple(h), (key,) * len(h))
        self.hard = hard
        self.yields = give is not None
        self._give = give or 0.0

    def constraint(self, ctx: StepContext) -> Constraint:
        return self.rows

    def give_way(self, ctx: StepContext) -> float:
        return self._give


def brute_min(W: np.ndarray, target: np.ndarray, G: np.ndarray, h: np.ndarray):
    """The minimiser of ½(x − t)ᵀW(x − t) over G·x ≤ h, or None if no point keeps the
    rows (enumerating the active sets of at most two rows)."""
    cands = [target]
    Winv = np.linalg.inv(W)
    for i in range(len(h)):
        g = G[i]
        cands.append(target - Winv @ g * ((g @ target - h[i]) / (g @ Winv @ g)))
    for i, j in itertools.combinations(range(len(h)), 2):
        A = G[[i, j]]
        if abs(np.linalg.det(A)) < 1e-12 * np.linalg.norm(A[0]) * np.linalg.norm(A[1]):
            continue
        cands.append(np.linalg.solve(A, h[[i, j]]))
    best = None
    for x in cands:
        if np.all(G @ x <= h + TOL):
            cost = (x - target) @ W @ (x - target)
            if best is None or cost < best[0]:
                best = (cost, x)
    return None if best is None else best[1]


def least_over(G: np.ndarray, h: np.ndarray, g: np.ndarray, b: float) -> float | None:
    """The least g·x − b over the polygon G·x ≤ h (bounded here: it has a box), from
    its vertices; None if the polygon is empty."""
    best = None
    for i, j in itertools.combinations(range(len(h)), 2):
        A = G[[i, j]]
        if abs(np.linalg.det(A)) < 1e-12:
            continue
        x = np.linalg.solve(A, h[[i, j]])
        if np.all(G @ x <= h + TOL):
            v = g @ x - b
            best = v if best is None else min(best, v)
    return best


def random_problem(rng: random.Random):
    """A tick-like problem: metric, target, and its limits (hard, soft box, rule)."""
    a = rng.uniform(0.1, 0.4)
    c = rng.uniform(-0.35, 0.35)
    d = rng.uniform(0.05, 0.4)
    J = np.array([[a, c], [0.0, d]])
    W = J.T @ J + 1e-7 * np.eye(2)
    scale = 0.01  # rad per tick
    target = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1)]) * scale
    hard_G, hard_h = [], []
    for _ in range(rng.randint(1, 3)):  # walls Δq = 0 keeps
        phi = rng.uniform(0, 2 * math.pi)
        hard_G.append([math.cos(phi), math.sin(phi)])
        hard_h.append(rng.choice([0.0, rng.uniform(0, 0.5) * scale]))
    phi = rng.uniform(0, 2 * math.pi)
    rule_g = np.array([0.2 * math.cos(phi), 0.2 * math.sin(phi)])  # m per rad
    last = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1)]) * scale
    if rng.random() < 0.6:  # the last step went back along the rule: 0 out of the box
        last = rule_g / np.linalg.norm(rule_g) * rng.uniform(0.2, 1.0) * scale
    room = rng.uniform(0.05, 0.3) * scale
    box_G = [[1, 0], [0, 1], [-1, 0], [0, -1]]
    box_h = [last[0] + room, last[1] + room, room - last[0], room - last[1]]
    give = rng.choice([1e-6, 3e-6, 3e-5])
    # the rule's bound: the rows can all hold, or need it raised by less than its give,
    # or by more (its bound ≥ 0, as the jog rule's is)
    firm = least_over(np.array(hard_G + box_G), np.array(hard_h + box_h), rule_g, 0.0)
    if firm is None:
        rule_h = rng.uniform(0, 0.2) * scale * 0.2
    else:
        short = rng.choice(
            [
                -rng.uniform(0, 0.2) * scale * 0.2,
                rng.uniform(0, 1) * give,
                give * rng.uniform(1.01, 10.0),
            ]
        )
        rule_h = max(0.0, firm - short)
    limits = [
        FixedRows("wall", hard_G, hard_h),
        FixedRows("box", box_G, box_h, hard=False),
        FixedRows("rule", [rule_g.tolist()], [rule_h], give=give),
    ]
    return W, target, limits, give


def built(W, target, limits):
    ctx = StepContext(None, (0.0, 0.0), (0.0, 0.0), 0.005, (0.0, 0.0), ((1, 0), (0, 1)), 1.0)
    Wt = tuple(map(tuple, W.tolist()))
    return build(ctx, tuple(target.tolist()), lambda: Wt, limits)


@pytest.mark.parametrize("seed", range(4))
def test_the_solve_gives_way_in_order_on_random_problems(seed: int) -> None:
    """Each problem's answer is the reference's: with every row when they can all hold;
    else with the rule raised by the least the others allow, when that is within its
    give (``yielded``: the accelerations kept); else with the hard rows alone, the
    rule's among them (``relaxed``)."""
    rng = random.Random(f"solve-{seed}")
    seen = {"all": 0, "yielded": 0, "relaxed": 0}
    for _ in range(400):
        W, target, limits, give = random_problem(rng)
        problem = built(W, target, limits)
        G, h = np.array(problem.G), np.array(problem.h)
        sol = solve(problem)
        x = np.array(sol.step)
        hard = np.array(problem.hard)
        rule = np.array([r in problem.layout.yielding for r in range(len(h))])
        firm = ~rule
        every = brute_min(W, target, G, h)
        if every is not None:
            seen["all"] += 1
            assert not sol.relaxed and not sol.yielded
            assert np.allclose(x, every, atol=1e-10), (x, every)
            continue
        over = least_over(G[firm], h[firm], G[rule][0], h[rule][0])
        if over is not None and over <= give - 1e-13:
            seen["yielded"] += 1
            assert sol.yielded and not sol.relaxed, (over, give)
            assert np.all(G[firm] @ x <= h[firm] + 1e-10)  # the accelerations kept
            raised = G[rule][0] @ x - h[rule][0]
            assert raised <= max(over, 0.0) + 1e-10, (raised, over)  # by the least
            continue
        seen["relaxed"] += 1
        assert sol.relaxed and not sol.yielded
        hard_only = brute_min(W, target, G[hard], h[hard])
        assert hard_only is not None  # Δq = 0 keeps every hard row
        assert np.all(G[hard] @ x <= h[hard] + 1e-10)  # the rule's row kept too
        assert np.allclose(x, hard_only, atol=1e-10), (x, hard_only)
    # every tier met (else the family does not test what it says)
    assert all(n >= 20 for n in seen.values()), seen


#: Every example arm file, planar and cylindrical.
ARM_FILES = planar_examples() + spatial_examples()


@pytest.mark.parametrize("arm_file", ARM_FILES, ids=lambda p: p.stem)
def test_only_the_jog_rule_gives_way_and_by_its_speed_a_tick(arm_file: Path) -> None:
    """On every example arm, the problem built from the arm's limits and the jog rule
    (at a pose near its start) lets the rule's row alone give way, by GIVE_WAY_MPS·Δt."""
    cfg = load_config(arm_file)
    s = jog_settings(cfg)
    model = s.model
    q = tuple(float(cfg.start[name]) + 0.01 for name in model.joint_names)
    p = model.forward_floats(q)
    dt = cfg.dt
    u = [0.0] * len(model.tip_axes)
    u[0] = 1.0
    rule = NoGoingBack(model.tip_axes, tuple(u))
    rate = (0.0,) * len(q)
    ctx = StepContext(model, q, rate, dt, p, model.jacobian_floats(q), model.branch(q) or 1.0)
    problem = build(ctx, rate, lambda: (), (*s.limits, rule))
    rule_rows = tuple(r for r, key in enumerate(problem.keys) if key == NoGoingBack.key)
    assert rule_rows and problem.layout.yielding == rule_rows
    assert problem.give == pytest.approx((GIVE_WAY_MPS * dt,) * len(rule_rows))


class _BuiltFresh:
    """A controller's problem builder that also builds each tick's problem anew (a new
    builder, nothing kept across ticks) and counts where the two differ."""

    def __init__(self, kept) -> None:
        self.kept, self.limits = kept, kept.limits
        self.ticks = self.differ = 0

    def __call__(self, ctx, target, weigh):
        got = self.kept(ctx, target, weigh)
        self.ticks += 1
        self.differ += got != build(ctx, target, weigh, self.limits)
        return got


@pytest.mark.parametrize("arm_file", ARM_FILES, ids=lambda p: p.stem)
def test_a_kept_builder_builds_every_tick_as_a_new_one_would(arm_file: Path) -> None:
    """The builder a controller keeps reuses what it found on earlier ticks (the limits'
    constraints, the rows' layouts, last tick's layout): over a seeded random jog with
    stops, on every example arm, each tick's problem equals the one a new builder makes
    (rows, bounds, keys, owners, soft and yielding rows, how far the rule may give way)."""
    cfg = load_config(arm_file)
    ctl = JogController(cfg, *[cfg.start[name] for name in jog_settings(cfg).model.joint_names])
    ctl._build = plain = _BuiltFresh(ctl._build)
    ctl._build_ruled = ruled = _BuiltFresh(ctl._build_ruled)
    rng = random.Random(f"kept-builder-{arm_file.stem}")
    axes = len(ctl.model.task_names)
    for _ in range(40):
        v = [0.0] * axes
        if rng.random() > 0.2:  # (else a stop)
            v = [rng.uniform(-0.15, 0.15) for _ in range(axes)]
        for _ in range(rng.randint(5, 60)):
            ctl.step(*v, cfg.dt)
    assert plain.ticks > 100 and ruled.ticks > 100
    assert plain.differ == ruled.differ == 0
