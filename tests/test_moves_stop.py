"""STOP during a planned move, through the real jog loop on the simulated backend, on
every example arm: a seeded random family of moves (to random reachable points, by
either route) stopped part way. After STOP the tool point goes only onward along its
last motion and comes to rest within its braking time."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from armjog.config import load_config
from armjog.errors import InputError, PathError
from armjog.moves.service import go_to
from family_support import EXAMPLES
from test_moves_support import new_loop

ARMS = sorted(p for p in EXAMPLES.glob("*.toml") if not p.name.endswith(".program.toml"))

#: Moves per arm.
MOVES = 12


def _tip(tel: dict) -> np.ndarray:
    return np.array([tel[k] for k in ("x", "y", "z") if k in tel])


@pytest.mark.parametrize("arm_file", ARMS, ids=[p.stem for p in ARMS])
def test_stop_during_a_move_goes_only_onward(arm_file: Path) -> None:
    cfg = load_config(arm_file)
    loop = new_loop(cfg)
    s = loop.settings
    model, clock, dt = s.model, loop.clock, cfg.dt
    names = model.joint_names
    rng = random.Random(f"move-stop-{arm_file.stem}")
    stopped = 0
    for _ in range(6 * MOVES):
        if stopped == MOVES:
            break
        q = [rng.uniform(cfg.joints[n].min_rad, cfg.joints[n].max_rad) for n in names]
        goal = model.forward_floats(q)[: len(model.tip_axes)]
        try:
            go_to(loop, *goal, route=rng.choice(("joint", "line")))
        except (PathError, InputError):
            continue  # (a point the planner refuses, saying why: no move to stop)
        ticks = []
        for _ in range(round(rng.uniform(0.1, 1.5) / dt)):
            clock.sleep()
            ticks.append(loop.tick())
        if not loop.moving_on_path:
            continue  # (over before the stop)
        stopped += 1
        loop.stop()
        last = _tip(ticks[-1]) - _tip(ticks[-2])
        rates = np.array([ticks[-1]["joints"][n] - ticks[-2]["joints"][n] for n in names]) / dt
        stop_s = max(
            cfg.max_tip_speed / s.tip_accel, float(np.max(np.abs(rates) / np.asarray(s.max_accel)))
        )
        prev = _tip(ticks[-1])
        for i in range(int(3.0 * stop_s / dt) + 10):
            clock.sleep()
            tel = loop.tick()
            here = _tip(tel)
            assert float((here - prev) @ last) >= -1e-12 * float(np.linalg.norm(last)), (
                "back",
                i,
                here - prev,
            )
            prev = here
            if loop.at_rest():
                break
        assert loop.at_rest(), "still moving"
        assert i * dt <= stop_s + 3 * dt, (i * dt, stop_s)
    assert stopped == MOVES, stopped
