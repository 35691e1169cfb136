"""Path accuracy through the real jog loop on the simulated clock: the tip stays within
0.1% of the reach of the ideal path at the default speed, and the controller never has
to cut a step (no 'scaled' or 'at_limit' ticks, joint rates within their limits)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armjog.moves import Arc, Line, Planner, distance_to_path_m, waypoint_path
from test_moves_support import SERIAL_ARM, arm, desk, follow, new_loop, pose

#: Required: path error at most this fraction of the reach.
TOLERANCE = 1e-3


def _paths(tip: tuple[float, float]) -> dict[str, list]:
    x, y = tip
    return {
        "line": [Line(tip, (-0.2, 0.2))],
        "line_to_the_edge_of_reach": [Line(tip, (-0.3, 0.17))],
        "full_circle": [Arc.about(tip, (x - 0.06, y - 0.06), sweep_rad=2 * math.pi)],
        "three_point_arc": [Arc.through(tip, (-0.05, 0.33), (-0.15, 0.28))],
        "waypoints": list(
            waypoint_path([tip, (-0.1, 0.3), (-0.2, 0.2), (-0.1, 0.15), (0.0, 0.2)], 0.005)
        ),
        "sharp_waypoints": list(waypoint_path([tip, (-0.1, 0.3), (-0.2, 0.2)], 0.0)),
    }


@pytest.mark.parametrize("name", list(_paths((0.0, 0.0))))
def test_path_error_within_a_thousandth_of_the_reach(name: str) -> None:
    config = desk()
    loop = new_loop(config)
    path = _paths(loop.controller.tip())[name]  # type: ignore[union-attr]
    plan = Planner(config).plan(path, pose(loop))
    run = follow(loop, plan.trajectory())
    reach = config.arm.reach
    error = distance_to_path_m(path, run.tip).max() / reach
    servo_error = distance_to_path_m(path, run.servo_tip).max() / reach
    print(f"{name}: path error {error:.2e} of the reach (servos {servo_error:.2e})")
    assert error <= TOLERANCE
    assert servo_error <= TOLERANCE
    # The controller never had to step in: the plan is within every limit.
    assert set(run.status) <= {"ok", "stopped", "near_singular"}, set(
        zip(run.status, run.limit, strict=True)
    )
    limits = np.array([config.joints["alpha"].max_rate, config.joints["beta"].max_rate])
    assert np.all(np.abs(run.rates) <= limits * (1 + 1e-9))
    # It ends exactly at the end of the path.
    assert run.tip[-1] == pytest.approx(path[-1].end, abs=1e-9 * reach)


def test_default_speed_is_reached_on_a_long_line() -> None:
    config = desk()
    loop = new_loop(config)
    path = [Line(loop.controller.tip(), (-0.2, 0.2))]  # type: ignore[union-attr]
    plan = Planner(config).plan(path, pose(loop))
    speeds = plan.speeds()
    assert speeds.max() <= config.max_tip_speed
    run = follow(loop, plan.trajectory())
    tip_speed = np.hypot(*np.diff(run.tip, axis=0).T) * config.rate_hz
    assert tip_speed.max() <= config.max_tip_speed
    assert tip_speed.max() >= 0.8 * speeds.max()


def test_serial_arm_with_a_box() -> None:
    config = arm(SERIAL_ARM)
    loop = new_loop(config)
    tip = loop.controller.tip()  # type: ignore[union-attr]
    path = list(waypoint_path([tip, (0.15, 0.15), (0.2, 0.05), (0.1, 0.05)], 0.003))
    plan = Planner(config).plan(path, pose(loop))
    run = follow(loop, plan.trajectory())
    error = distance_to_path_m(path, run.tip).max() / config.arm.reach
    print(f"serial arm waypoints: path error {error:.2e} of the reach")
    assert error <= TOLERANCE
    assert set(run.status) <= {"ok", "stopped", "near_singular"}


@pytest.mark.parametrize("speed_mps", [0.02, 0.1])
def test_slower_moves_are_as_accurate(speed_mps: float) -> None:
    config = desk()
    loop = new_loop(config)
    path = [Line(loop.controller.tip(), (-0.2, 0.2))]  # type: ignore[union-attr]
    plan = Planner(config).plan(path, pose(loop), speed_mps=speed_mps)
    assert plan.speeds().max() == pytest.approx(speed_mps)
    run = follow(loop, plan.trajectory())
    assert distance_to_path_m(path, run.tip).max() / config.arm.reach <= TOLERANCE
