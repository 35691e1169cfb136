"""A joint braking for its stop while the tip slides along a wall: the stop brakes at what
the other joints can give it with the tip kept on the wall, so no acceleration is given
up (``Tick.relaxed``) on the way into the corner.

On the boxed test arm folded to the right (β near its −170° stop, the tip on the box's
wall y = 0), β braking for its stop turns the tip down into the wall, and α alone must
turn it back up, through a reach about half β's: at β's own share of its deceleration,
α needed about 1.03 times its acceleration limit on each of the last ticks into the
corner (benchmarks/bench_reversal.py --no-floor counted 71 such ticks, 1 in 1,711).
"""

from __future__ import annotations

import dataclasses
import math
import random

from armjog.config import ArmConfig
from armjog.control.controller import JogController
from armjog.control.settings import jog_model
from jog_support import BOXED

#: Histories in the family.
HISTORIES = 24


def on_the_wall(cfg: ArmConfig, beta: float) -> float:
    """The α (rad) that puts the tip on y = 0 with β (rad), folded to the right."""
    model = jog_model(cfg)
    lo, hi = 0.0, math.pi / 2.0  # y < 0 at α = 0, > 0 at α = 90° for these β
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if model.forward_floats((mid, beta))[1] < 0.0:
            lo = mid
        else:
            hi = mid
    return hi


def over_ticks(cfg: ArmConfig, beta_deg: float, phi_deg: float, speed: float) -> tuple[int, float]:
    """From rest with the tip on the wall, hold a command down into it and along it
    toward β's stop for 1.5 s: the ticks whose change of a joint's rate is over its
    acceleration limit (every limit held on each), and β at the end, rad."""
    ctl = JogController(cfg, on_the_wall(cfg, math.radians(beta_deg)), math.radians(beta_deg))
    assert ctl.broken() == []
    step = [cfg.joints[j].max_accel * cfg.dt * (1.0 + 1e-9) for j in ("alpha", "beta")]
    ux, uy = math.cos(math.radians(phi_deg)), math.sin(math.radians(phi_deg))
    rate = (0.0, 0.0)
    over = 0
    for _ in range(round(1.5 / cfg.dt)):
        t = ctl.step(speed * ux, speed * uy, cfg.dt)
        assert ctl.broken() == []
        if any(abs(r - r0) > s for r, r0, s in zip(t.rate, rate, step, strict=True)):
            over += 1
        rate = tuple(t.rate)
    return over, float(t.q[1])


def test_sliding_along_the_wall_into_a_joint_stop_keeps_the_accelerations() -> None:
    """A seeded family: β 5° to 20° from its stop, the command 15° to 75° below −x (into
    the wall and along it toward the corner), at 30 % to 100 % of the tip's speed limit,
    without the floor (the wall y = 0 is the box's). Every history reaches the corner."""
    cfg = dataclasses.replace(BOXED, floor=None)
    rng = random.Random("stop-wall")
    lo = cfg.joints["beta"].min_rad
    over = reached = 0
    for _ in range(HISTORIES):
        beta_deg = math.degrees(lo) + rng.uniform(5.0, 20.0)
        phi_deg = 180.0 + rng.uniform(15.0, 75.0)
        speed = rng.uniform(0.3, 1.0) * cfg.max_tip_speed
        n, beta = over_ticks(cfg, beta_deg, phi_deg, speed)
        over += n
        reached += beta - lo < math.radians(0.01)
    assert reached == HISTORIES
    assert over == 0, over
