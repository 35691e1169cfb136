"""Speed profiles, checked independently of how they were built: the joint rates the
core's velocity map gives for the planned tip velocity stay within the margins of the
rate limits; accelerations (finite differences at the control period) within theirs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armjog.control.settings import jog_settings
from armjog.moves import Arc, Line, Planner, waypoint_path
from armjog.moves.profile import ACCEL_MARGIN, RATE_MARGIN
from test_moves_support import SERIAL_ARM, arm, desk


def _cases():  # type: ignore[no-untyped-def]
    cfg = desk()
    q = (cfg.start["alpha"], cfg.start["beta"])
    tip = cfg.arm.tip(*q)
    yield "line", cfg, q, [Line(tip, (-0.3, 0.17))]
    yield "circle", cfg, q, [Arc.about(tip, (tip[0] - 0.06, tip[1] - 0.06), sweep_rad=2 * math.pi)]
    yield "corners", cfg, q, list(waypoint_path([tip, (-0.1, 0.3), (-0.2, 0.2)], 0.002))
    s = arm(SERIAL_ARM)
    qs = (s.start["alpha"], s.start["beta"])
    ts = s.arm.tip(*qs)
    yield "serial", s, qs, list(waypoint_path([ts, (0.15, 0.15), (0.2, 0.05)], 0.003))


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_planned_rates_via_the_core_map_are_within_the_limits(case) -> None:  # type: ignore[no-untyped-def]
    _, cfg, q, path = case
    plan = Planner(cfg).plan(path, q)
    limits = np.array([cfg.joints["alpha"].max_rate, cfg.joints["beta"].max_rate])
    arm_ = cfg.arm
    for run in plan.runs:
        xy, joints, speed = run.xy, run.joints, run.profile.speeds_at_samples()
        tangent = np.gradient(xy, axis=0)
        tangent /= np.maximum(np.hypot(tangent[:, :1], tangent[:, 1:]), 1e-300)
        v = tangent * speed[:, None]
        r = arm_.joint_rates(joints[:, 0], joints[:, 1], v[:, 0], v[:, 1])
        rates = np.abs(np.stack([r.alpha_rate, r.beta_rate], axis=-1))
        assert np.all(rates <= RATE_MARGIN * limits * 1.01)
        assert speed.max() <= cfg.max_tip_speed


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_sampled_accelerations_are_within_the_limits(case) -> None:  # type: ignore[no-untyped-def]
    _, cfg, q, path = case
    plan = Planner(cfg).plan(path, q)
    dt = 1.0 / cfg.rate_hz
    t = np.arange(0.0, plan.duration_s, dt)
    pts = np.array([plan.point_at(float(x)) for x in t])
    # The joint angles the controller's model gives for each point, on the start's branch.
    model = jog_settings(cfg).model
    near = np.asarray(q)
    rows = []
    for p in pts:
        near = model.inverse(p, model.branch(np.asarray(q)), near)
        rows.append(near)
    joints = np.array(rows)
    accel = np.abs(np.diff(joints, 2, axis=0)) / dt**2
    limits = np.array([cfg.joints["alpha"].max_accel, cfg.joints["beta"].max_accel])
    # Within the planner's margin, plus the discretisation of constant-acceleration cells.
    assert np.all(accel <= ACCEL_MARGIN * limits * 1.1)
    tip_speed = np.hypot(*np.diff(pts, axis=0).T) / dt
    assert tip_speed.max() <= cfg.max_tip_speed


def test_a_line_has_a_trapezoidal_profile() -> None:
    cfg = desk()
    q = (cfg.start["alpha"], cfg.start["beta"])
    tip = cfg.arm.tip(*q)
    plan = Planner(cfg).plan([Line(tip, (-0.2, 0.2))], q, speed_mps=0.05)
    profile = plan.runs[0].profile
    v = profile.speeds_at_samples()
    assert v[0] == 0.0 and v[-1] == 0.0
    cruise = np.isclose(v, 0.05)
    assert cruise.mean() > 0.8  # mostly cruising at the asked speed
    first, last = np.argmax(cruise), len(v) - 1 - np.argmax(cruise[::-1])
    assert np.all(np.diff(v[: first + 1]) >= 0) and np.all(np.diff(v[last:]) <= 0)
