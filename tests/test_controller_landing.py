"""STOP during a turn, in-process on every example arm: a seeded random family.

Direct turns in whole ticks, then STOP while the reference may still be turning toward
the last command. After STOP every step of the tool point goes onward along its last
motion, the arm is at rest within its braking time, and where no limit bound (at
moderate speeds), the tool point lands on the exact integral of the commands, or,
where that lies nearer ahead than the braking distance along the motion at STOP, on
that line braking from there.
(The same promises through ``armjog drive`` are the families' in test_jog_families.py
and test_spatial_families.py; this family is wider, on the controller alone.)
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from armjog.config import load_config
from armjog.control.controller import JogController
from armjog.control.settings import jog_settings
from family_support import EXAMPLES, landing_after_stop

ARMS = sorted(p for p in EXAMPLES.glob("*.toml") if not p.name.endswith(".program.toml"))

#: Histories per arm.
HISTORIES = 60


def _unit(rng: random.Random, n: int) -> np.ndarray:
    while True:
        u = np.array([rng.gauss(0.0, 1.0) for _ in range(n)])
        size = float(np.linalg.norm(u))
        if size > 1e-3:
            return u / size


@pytest.mark.parametrize("arm_file", ARMS, ids=[p.stem for p in ARMS])
def test_after_stop_during_a_turn_the_tip_goes_only_onward(arm_file: Path) -> None:
    cfg = load_config(arm_file)
    s = jog_settings(cfg)
    model = s.model
    home = [cfg.start[n] for n in model.joint_names]
    ctl = JogController(s, home)
    axes = len(model.tip_axes)
    dt = cfg.dt
    reach = model.reach
    rng = random.Random(f"landing-{arm_file.stem}")
    brake_s = cfg.max_tip_speed / s.tip_accel
    judged = landed_aside = 0
    for _ in range(HISTORIES):
        start = np.array(ctl.tip())
        integral = start.copy()
        # Brisk histories, up to the speed limit, are judged on going onward only: the
        # commanded point's lag after a turn at speed may be given up (the lead bound).
        brisk = rng.random() < 0.5
        free = not brisk
        top = 1.0 if brisk else 0.3
        for _ in range(rng.randint(1, 4)):
            v = rng.uniform(0.05, top) * cfg.max_tip_speed * _unit(rng, axes)
            for _ in range(rng.randint(4, 40)):
                t = ctl.step(*v, dt=dt)
                integral += v * dt
                free = free and not t.limits
        before, at_stop = np.array(t.p[:axes]) - ctl.last_step[:axes], np.array(t.p[:axes])
        last = at_stop - before
        speed = float(np.linalg.norm(last)) / dt
        rates = np.abs(ctl.rate)
        stop_s = max(brake_s, float(np.max(rates / np.asarray(s.max_accel))))
        prev = at_stop
        for i in range(int(3.0 * stop_s / dt) + 10):
            t = ctl.step(*([0.0] * axes), dt=dt)
            here = np.array(t.p[:axes])
            step = here - prev
            assert float(step @ last) >= -1e-12 * max(speed, 1e-9) * dt, ("back", i, step)
            free = free and not t.limits
            prev = here
            if ctl.at_rest():
                break
        assert ctl.at_rest(), "still moving"
        assert i * dt <= stop_s + 3 * dt, (i * dt, stop_s)
        if free:
            judged += 1
            aside = landing_after_stop(integral, at_stop, before, s.tip_accel, dt)
            end = integral if aside is None else aside
            landed_aside += aside is not None
            assert float(np.linalg.norm(prev - end)) <= 1e-6 * reach, (aside is not None, prev)
        if not math.isfinite(float(np.sum(ctl.q))):
            raise AssertionError("pose not finite")
        ctl.reset(home)
    print(arm_file.stem, "judged", judged, "of", HISTORIES, "landed aside", landed_aside)
    assert judged >= HISTORIES // 6, judged


#: Histories per arm of STOP while sliding along the reach.
REACH_HISTORIES = 30


@pytest.mark.parametrize("arm_file", ARMS, ids=[p.stem for p in ARMS])
def test_after_stop_while_sliding_along_the_reach_the_tip_goes_only_onward(
    arm_file: Path,
) -> None:
    """Pushed out to the reach, then sent another way at up to 1.5 times the speed limit
    (sliding along the reach or turning off it), STOP after a random time: every step
    after goes onward along the last motion and the arm comes to rest within its
    braking time. (On the code before, where STOP during a turn landed on the exact
    integral, this family went back on 2 of the 8 arms; 40 histories of another seed
    went back on 6, by up to 45 µm.)"""
    cfg = load_config(arm_file)
    s = jog_settings(cfg)
    home = [cfg.start[n] for n in s.model.joint_names]
    ctl = JogController(s, home)
    axes = len(s.model.tip_axes)
    dt = cfg.dt
    rng = random.Random(f"reach-stop-{arm_file.stem}")
    for _ in range(REACH_HISTORIES):
        ctl.reset(home)
        v = rng.uniform(0.5, 1.0) * cfg.max_tip_speed * _unit(rng, axes)
        for _ in range(round(rng.uniform(1.5, 4.0) / dt)):
            ctl.step(*v, dt=dt)
        v = rng.uniform(0.3, 1.5) * cfg.max_tip_speed * _unit(rng, axes)
        for _ in range(rng.randint(5, round(1.0 / dt))):
            t = ctl.step(*v, dt=dt)
        last = np.array(ctl.last_step[:axes])
        speed = float(np.linalg.norm(last)) / dt
        stop_s = max(
            cfg.max_tip_speed / s.tip_accel,
            float(np.max(np.abs(ctl.rate) / np.asarray(s.max_accel))),
        )
        prev = np.array(t.p[:axes])
        for i in range(int(3.0 * stop_s / dt) + 10):
            t = ctl.step(*([0.0] * axes), dt=dt)
            here = np.array(t.p[:axes])
            assert float((here - prev) @ last) >= -1e-12 * max(speed, 1e-9) * dt, ("back", i)
            prev = here
            if ctl.at_rest():
                break
        assert ctl.at_rest(), "still moving"
        assert i * dt <= stop_s + 3 * dt, (i * dt, stop_s)
