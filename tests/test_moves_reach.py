"""Before moving: the whole path is checked on one elbow branch, and refused with where
it fails and why; on request the unreachable part goes through joint space."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from armjog.control.settings import jog_settings
from armjog.errors import PathError
from armjog.moves import Arc, Line, Planner, waypoint_path
from test_moves_support import GRIPPER_ARM, SERIAL_ARM, arm, desk, follow, new_loop, pose

START = (math.radians(60.0), math.radians(120.0))


def _tip() -> tuple[float, float]:
    return desk().arm.tip(*START)


HIGH_FLOOR = GRIPPER_ARM.replace("floor_m = 0.0", "floor_m = 0.15")


@pytest.mark.parametrize(
    ("config", "end", "limit", "words"),
    [
        (HIGH_FLOOR, (-0.1, 0.05), "workspace.floor_m", "mm, below workspace.floor_m = 150.0 mm"),
        (None, (0.3, 0.4), "reach", "beyond the reach l1 + l2 = 0.35 m"),
        (None, (0.05, -0.05), "reach", "inside the inner reach |l1 - l2| = 0.05 m"),
        (None, (0.0, 0.03), "joints.beta.max_deg", "beta = 210.37° is above"),
        (None, (0.3, 0.05), "joints.alpha.min_deg", "below joints.alpha.min_deg = 0.00°"),
    ],
)
def test_refusal_says_where_and_which_limit(
    config: str | None, end: tuple[float, float], limit: str, words: str
) -> None:
    cfg = desk() if config is None else arm(config)
    with pytest.raises(PathError) as info:
        Planner(cfg).plan([Line(_tip(), end)], START)
    message = str(info.value)
    assert limit in message and words in message
    assert "segment 1 of 1 (line)" in message and "% along it" in message
    assert "point (" in message
    assert info.value.where.startswith("segment 1 of 1")


def test_refusal_names_the_segment_and_fraction() -> None:
    path = list(waypoint_path([_tip(), (-0.1, 0.25), (-0.1, 0.0)], 0.0))
    with pytest.raises(PathError) as info:
        Planner(desk()).plan(path, START)
    message = str(info.value)
    assert "segment 2 of 2 (line), 51.1% along it (s = 0.1278 of 0.25 m)" in message
    assert "point (-0.1, 0.1222) m" in message and "joints.beta.max_deg" in message


def test_an_arc_dipping_below_the_floor_between_samples_is_caught() -> None:
    # Its lowest point (y = -1e-5 m) is found exactly, not only on the sampling grid.
    tip = _tip()
    center = (tip[0], 0.15)
    radius = math.hypot(tip[0] - center[0], tip[1] - center[1])
    arc = Arc(center, radius, math.pi / 2, 2 * math.pi)
    cfg = desk()
    with pytest.raises(PathError):
        Planner(cfg).plan([arc], START)


def test_box_and_link_angle_limits_of_a_serial_arm() -> None:
    cfg = arm(SERIAL_ARM)
    q = (cfg.start["alpha"], cfg.start["beta"])
    tip = cfg.arm.tip(*q)
    with pytest.raises(PathError, match=re.escape("outside workspace.box")):
        Planner(cfg).plan([Line(tip, (0.0, 0.26))], q)
    with pytest.raises(PathError, match=re.escape("beta = -8.83° is above joints.beta.max_deg")):
        Planner(cfg).plan([Line(tip, (0.3, 0.1))], q)


def test_path_must_start_at_the_tip() -> None:
    with pytest.raises(PathError, match="start the path at the tip"):
        Planner(desk()).plan([Line((0.0, 0.2), (0.1, 0.2))], START)


def test_speed_above_the_limit_is_refused() -> None:
    with pytest.raises(PathError, match=re.escape("max_tip_speed_mps = 0.25")):
        Planner(desk()).plan([Line(_tip(), (-0.1, 0.2))], START, speed_mps=0.5)


def test_joint_route_goes_round_a_joint_limit() -> None:
    """A line whose middle breaks beta's limit is refused, then routed."""
    cfg = desk()
    loop = new_loop(cfg)
    planner = Planner(cfg)
    tip = loop.controller.tip()  # type: ignore[union-attr]
    first = planner.plan([Line(tip, (0.009, 0.091))], pose(loop))
    follow(loop, first.trajectory())
    path = [Line((0.009, 0.091), (-0.195, 0.146))]
    with pytest.raises(PathError, match=re.escape("joints.beta.max_deg")):
        planner.plan(path, pose(loop))
    plan = planner.plan(path, pose(loop), route="joint")
    assert plan.routed
    assert [r.kind for r in plan.runs] == ["cartesian", "joint", "cartesian"]
    joints: list[tuple[float, float]] = []
    loop.add_listener(lambda tel: joints.append((tel["alpha"], tel["beta"])))
    run = follow(loop, plan.trajectory())
    # Every tick within the limits (the controller never had to clamp), on the target.
    q = np.array(joints)
    s = jog_settings(cfg)
    for lim in s.limits:
        for pose_, tip_ in zip(q, run.tip, strict=True):
            assert lim.excess(s.model, pose_, tip_) <= 1e-9, lim.key
    assert set(run.status) <= {"ok", "stopped", "near_singular"}
    assert run.tip[-1] == pytest.approx((-0.195, 0.146), abs=1e-9)


def test_joint_route_changes_elbow_branch_through_the_straight_arm() -> None:
    """(0.3, 0.05) is out of reach on the start branch (alpha < 0) but not on the other;
    the route goes through the stretched pose, where the controller takes the preferred
    branch, and arrives."""
    cfg = desk()
    loop = new_loop(cfg)
    plan = Planner(cfg).plan([Line(loop.controller.tip(), (0.3, 0.05))], pose(loop), route="joint")  # type: ignore[union-attr]
    assert "dwell" in [r.kind for r in plan.runs]
    start_sign = math.copysign(1, math.sin(pose(loop)[1] - pose(loop)[0]))
    run = follow(loop, plan.trajectory())
    a, b = pose(loop)
    assert math.copysign(1, math.sin(b - a)) == -start_sign
    assert run.tip[-1] == pytest.approx((0.3, 0.05), abs=1e-9)
    # The path followed is the planned one (within 0.1% of the reach).
    poly = plan.polyline()
    d = np.min(
        np.hypot(run.tip[:, None, 0] - poly[None, :, 0], run.tip[:, None, 1] - poly[None, :, 1]),
        axis=1,
    )
    assert d.max() <= 1e-3 * cfg.arm.reach


def test_unreachable_on_both_branches_says_so() -> None:
    with pytest.raises(PathError, match="other elbow branch"):
        Planner(desk()).plan([Line(_tip(), (0.2, 0.1))], START, route="joint")


def test_joint_route_cannot_go_below_the_floor() -> None:
    with pytest.raises(PathError, match="floor"):
        Planner(arm(HIGH_FLOOR)).plan([Line(_tip(), (-0.1, 0.05))], START, route="joint")


def test_absurdly_long_paths_are_refused_before_sampling() -> None:
    """A target a kilometre away is refused at once, not sampled into memory."""
    from armjog.config import default_config
    from armjog.moves.service import preview_target

    cfg = default_config()
    result = preview_target(cfg, None, 1e6, 0.0)
    assert result["ok"] is False and "times this arm's reach" in result["error"]
    start = (cfg.start["alpha"], cfg.start["beta"])
    with pytest.raises(PathError, match="times this arm's reach"):
        Planner(cfg).plan([Line(cfg.arm.tip(*start), (1e6, 0.0))], start)
