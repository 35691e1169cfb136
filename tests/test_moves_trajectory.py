"""Following a plan: pause, resume, slow down, stop on the path; a jog cancels it."""

from __future__ import annotations

import numpy as np
import pytest

from armjog.moves import Line, Planner, distance_to_path_m
from armjog.moves.trajectory import Timeline, hold
from test_moves_support import desk, follow, new_loop, pose


def _line_plan(loop):  # type: ignore[no-untyped-def]
    path = [Line(loop.controller.tip(), (-0.2, 0.2))]
    return path, Planner(loop.config).plan(path, pose(loop))


def _tick(loop, n: int) -> list[dict]:  # type: ignore[no-untyped-def]
    out = []
    for _ in range(n):
        loop.clock.sleep()
        out.append(loop.tick())
    return out


def test_pause_holds_on_the_path_and_resume_finishes() -> None:
    loop = new_loop(desk())
    path, plan = _line_plan(loop)
    traj = plan.trajectory()
    loop.follow(traj)
    first = _tick(loop, 100)
    traj.pause()
    assert traj.paused
    slowing = _tick(loop, int(traj.ramp_s * loop.config.rate_hz) + 40)
    tips = np.array([[t["x"], t["y"]] for t in first + slowing])
    # Standing still, on the path, part way.
    assert np.hypot(*(tips[-1] - tips[-20])) == 0.0
    assert 0.0 < traj.progress() < 1.0
    assert distance_to_path_m(path, tips).max() <= 1e-3 * loop.config.arm.reach
    # The slow-down kept the joint accelerations within the limits.
    rates = np.array([[t["alpha_rate"], t["beta_rate"]] for t in first + slowing])
    accel = np.abs(np.diff(rates, axis=0)) * loop.config.rate_hz
    assert np.all(
        accel
        <= np.array(
            [j.max_accel for j in (loop.config.joints["alpha"], loop.config.joints["beta"])]
        )
        * 1.001
    )
    traj.resume()
    run = follow(loop, traj)
    assert traj.finished and traj.ended is None
    assert run.tip[-1] == pytest.approx((-0.2, 0.2), abs=1e-9)


def test_stop_slows_down_on_the_path_and_ends_there() -> None:
    loop = new_loop(desk())
    path, plan = _line_plan(loop)
    traj = plan.trajectory()
    loop.follow(traj)
    _tick(loop, 150)
    traj.stop()
    run = follow(loop, traj)
    assert traj.ended == "stopped" and not loop.moving_on_path
    assert traj.progress() < 1.0
    assert distance_to_path_m(path, run.tip).max() <= 1e-3 * loop.config.arm.reach
    assert loop.at_rest()


def test_speed_scale_slows_the_move() -> None:
    loop = new_loop(desk())
    _, plan = _line_plan(loop)
    traj = plan.trajectory()
    traj.set_speed_scale(0.5)
    loop.follow(traj)
    ticks = len(follow(loop, traj, settle_s=0.0).tip)
    assert ticks * loop.dt >= 1.5 * plan.duration_s
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        traj.set_speed_scale(0.0)


def test_a_jog_cancels_the_move() -> None:
    loop = new_loop(desk())
    _, plan = _line_plan(loop)
    traj = plan.trajectory()
    loop.follow(traj)
    _tick(loop, 50)
    loop.jog(0.0, 0.01, hold=True)
    tel = _tick(loop, 2)
    assert not loop.moving_on_path and not traj.finished
    assert tel[-1]["mode"] == "jog"


def test_progress_and_telemetry_mode() -> None:
    loop = new_loop(desk())
    _, plan = _line_plan(loop)
    loop.follow(plan.trajectory())
    tel = _tick(loop, 60)
    assert tel[-1]["mode"] == "move"
    assert 0.0 < tel[-1]["progress"] < 1.0
    progress = [t["progress"] for t in tel]
    assert progress == sorted(progress)


def test_on_start_callbacks_fire_once_in_order() -> None:
    calls: list[str] = []
    items = [
        hold((0.0, 0.3), 0.02, "a", 1, lambda: calls.append("a")),
        hold((0.0, 0.3), 0.0, "b", 2, lambda: calls.append("b")),
        hold((0.0, 0.3), 0.02, "c", 3, lambda: calls.append("c")),
    ]
    tl = Timeline(items)
    while tl.sample(0.005) is not None:
        pass
    assert calls == ["a", "b", "c"]
    assert tl.finished and tl.progress() == 1.0
    assert tl.status()["finished"] is True
