"""The jog controller on a cylindrical arm's model: settings, straight lines in 3D, the
held pitch, pitch commands, the keep-out cylinder, the yaw axis."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from armjog.config import ArmConfig, load_config
from armjog.control.controller import JogController
from armjog.control.limits import (
    Box,
    Floor,
    JointPosition,
    KeepOut,
    StepContext,
    braking_speed,
)
from armjog.control.limits.limit import BRAKE_SHARE, wall_accel
from armjog.control.settings import jog_settings
from armjog.core.planar import PlanarModel
from armjog.core.spatial import CylindricalArm
from family_support import EXAMPLES

SPATIAL = ["so101_feetech", "mearm_pca9685", "pincherx100_dynamixel"]


def config(name: str) -> ArmConfig:
    return load_config(EXAMPLES / f"{name}.toml")


def controller(cfg: ArmConfig) -> JogController:
    model = cfg.spatial_model
    assert model is not None
    return JogController(cfg, [cfg.start[n] for n in model.joint_names])


@pytest.mark.parametrize("name", SPATIAL)
def test_settings_hold_every_model_joint_and_the_3d_limits(name: str) -> None:
    cfg = config(name)
    s = jog_settings(cfg)
    model = s.model
    assert isinstance(model, CylindricalArm)
    assert model.joint_names == cfg.spatial.model_joints  # type: ignore[union-attr]
    names = model.joint_names
    assert np.array_equal(s.max_rate, [cfg.joints[n].max_rate for n in names])
    assert np.array_equal(s.max_accel, [cfg.joints[n].max_accel for n in names])
    joints = s.limits[0]
    assert isinstance(joints, JointPosition) and joints.names == names
    assert np.array_equal(joints.lo, [cfg.joints[n].min_rad for n in names])
    kinds = {type(lim) for lim in s.limits}
    assert (Floor in kinds) == (cfg.floor is not None)
    assert (KeepOut in kinds) == (cfg.keep_out_radius is not None)
    boxes = [lim for lim in s.limits if isinstance(lim, Box)]
    if cfg.box is not None:
        assert [axis for axis, _, _ in boxes[0].bounds] == [0, 1, 2]
    if model.has_wrist:
        assert s.pitch_axis == 3
        # the wrist's rate, and at most what turns the wrist point at the tip's speed
        wrist = cfg.joints[names[3]].max_rate
        assert s.max_pitch_rate == min(wrist, cfg.max_tip_speed / s.model.tool_length)
    else:
        assert s.pitch_axis is None and s.max_pitch_rate is None


def test_a_planar_arm_keeps_its_planar_settings() -> None:
    s = jog_settings(config("desk_arm"))
    assert isinstance(s.model, PlanarModel) and s.pitch_axis is None
    assert s.model.joint_names == ("alpha", "beta")


@pytest.mark.parametrize("name", SPATIAL)
def test_a_constant_command_moves_along_a_straight_line_and_holds_the_pitch(name: str) -> None:
    """From the start pose, where no limit binds: on the line within 1e-3 of the reach
    (here within 1e-12), the pitch exactly held; the reverse command brings the tip
    back to within 1e-6 of the reach."""
    cfg = config(name)
    ctl = controller(cfg)
    p0 = ctl.p.copy()
    v = np.array([0.02, 0.01, -0.015, 0.0][: len(p0)])
    u = v[:3] / np.linalg.norm(v[:3])
    for _ in range(150):
        t = ctl.step(*v, dt=cfg.dt)
        d = t.p[:3] - p0[:3]
        assert np.linalg.norm(d - np.dot(d, u) * u) <= 1e-12 * ctl.model.reach, t
        assert t.status == "ok", t
        if len(p0) == 4:
            assert abs(t.p[3] - p0[3]) <= 1e-12
    for _ in range(150):
        ctl.step(*(-v), dt=cfg.dt)
    for _ in range(400):
        ctl.step(*(0.0 * v), dt=cfg.dt)
    assert ctl.at_rest()
    assert np.linalg.norm(ctl.p - p0) <= 1e-6 * ctl.model.reach


@pytest.mark.parametrize("name", ["so101_feetech", "pincherx100_dynamixel"])
def test_a_pitch_command_turns_the_tool_about_its_point(name: str) -> None:
    cfg = config(name)
    ctl = controller(cfg)
    p0 = ctl.p.copy()
    w = math.radians(20.0)
    for _ in range(100):
        t = ctl.step(0.0, 0.0, 0.0, w, dt=cfg.dt)
        assert np.linalg.norm(t.p[:3] - p0[:3]) <= 1e-12, t
    for _ in range(200):
        t = ctl.step(0.0, 0.0, 0.0, 0.0, dt=cfg.dt)
    assert ctl.at_rest()
    # one second at 20°/s; the reference's ramps put it within the ramp's share
    assert t.p[3] - p0[3] == pytest.approx(w * 1.0, rel=1e-9, abs=1e-9)


def test_a_pitch_command_over_the_wrist_rate_is_capped_and_says_so() -> None:
    cfg = config("so101_feetech")
    ctl = controller(cfg)
    top = cfg.joints["wrist_flex"].max_rate
    for _ in range(50):  # (half a second: 45° of the wrist's 90°)
        t = ctl.step(0.0, 0.0, 0.0, 3.0 * top, dt=cfg.dt)
        assert abs(t.v[3]) <= top * (1 + 1e-12)
        assert abs(t.rate[3]) <= top * (1 + 1e-9)
    assert t.status == "scaled" and t.limit == "joints.wrist_flex.max_rate_dps", t


def _toward_axis(cfg: ArmConfig, ctl: JogController, turn_deg: float = 0.0) -> np.ndarray:
    th = math.atan2(-ctl.p[1], -ctl.p[0]) + math.radians(turn_deg)
    s = 0.8 * cfg.max_tip_speed
    v = np.zeros(len(ctl.p))
    v[:2] = s * math.cos(th), s * math.sin(th)
    return v


def test_at_the_axis_the_keep_out_stops_the_tip_and_a_sideways_command_slides_round() -> None:
    cfg = config("so101_feetech")
    radius = cfg.keep_out_radius
    assert radius is not None
    ctl = controller(cfg)
    v = _toward_axis(cfg, ctl)
    for _ in range(800):
        t = ctl.step(*v, dt=cfg.dt)
        assert math.hypot(t.p[0], t.p[1]) >= radius - 1e-12
    assert "workspace.keep_out_radius_m" in t.limits, t
    assert math.hypot(t.p[0], t.p[1]) == pytest.approx(radius, abs=1e-6)
    # In and to the side: the tip slides round the cylinder, never inside it.
    heading = math.atan2(t.p[1], t.p[0])
    side = np.array(v)
    side[:2] = v[:2] + np.array((-v[1], v[0]))
    for _ in range(300):
        t = ctl.step(*side, dt=cfg.dt)
        assert math.hypot(t.p[0], t.p[1]) >= radius - 1e-12
    turned = math.remainder(math.atan2(t.p[1], t.p[0]) - heading, 2 * math.pi)
    assert abs(turned) > math.radians(30.0), (math.degrees(turned), t)


@pytest.mark.parametrize("turn_deg", [0.0, 2.0, -20.0])
def test_straight_at_the_axis_without_a_keep_out_passes_it_within_the_yaw_rate(
    turn_deg: float,
) -> None:
    cfg = dataclasses.replace(config("so101_feetech"), keep_out_radius=None)
    ctl = controller(cfg)
    v = _toward_axis(cfg, ctl, turn_deg)
    u = v[:2] / np.linalg.norm(v[:2])
    yaw_rate = cfg.joints["shoulder_pan"].max_rate
    start = float(np.dot(u, ctl.p[:2]))
    assert start < 0.0  # the axis (0, 0) is ahead
    for _ in range(1500):
        t = ctl.step(*v, dt=cfg.dt)
        assert abs(t.rate[0]) <= yaw_rate * (1 + 1e-9), t
    # past the axis, along the command
    assert float(np.dot(u, t.p[:2])) > 0.02, t


def test_the_keep_out_limit_row_brakes_toward_the_cylinder() -> None:
    cfg = config("so101_feetech")
    ctl = controller(cfg)
    model = ctl.model
    lim = KeepOut(0.06, 1.0, 0.1)
    q = ctl.q
    p = model.forward(q)
    r = math.hypot(p[0], p[1])
    assert lim.excess(model, q, p) == pytest.approx(0.06 - r)
    assert lim.describe(model, q) is None
    assert lim.constraint(StepContext(model, q, ctl.rate, 0.01, p, model.jacobian(q), -1.0)) is None
    near = KeepOut(r - 1e-4, 1.0, 0.1)
    c = near.constraint(StepContext(model, q, ctl.rate, 0.01, p, model.jacobian(q), -1.0))
    assert c is not None and c.keys == ("workspace.keep_out_radius_m",)
    # the row is the first-order approach to the axis, capped by the braking speed
    dq = np.random.default_rng(1).normal(size=len(q)) * 1e-7
    p2 = model.forward(q + dq)
    closer = r - math.hypot(p2[0], p2[1])
    assert float(c.G[0] @ dq) == pytest.approx(closer, rel=1e-5)
    assert c.h[0] == pytest.approx(0.01 * braking_speed(1e-4, BRAKE_SHARE, 0.01), rel=1e-9)
    inside = KeepOut(r + 0.01, 1.0, 0.1)
    words = inside.describe(model, q)
    assert words is not None and "workspace.keep_out_radius_m" in words
    assert f"{r * 1000:.1f} mm" in words


@pytest.mark.parametrize("name", SPATIAL)
def test_the_keep_out_brakes_like_the_floor_within_what_the_joints_can_give(name: str) -> None:
    """The keep-out's row brakes at wall_accel, as the floor's and the box's: half the
    tip's deceleration, or half what the joints can give toward the axis at the pose
    where that is less (never below a quarter of the tip's), leaving the rest for a second
    limit braking at once."""
    cfg = config(name)
    ctl = controller(cfg)
    model, dt = ctl.model, cfg.dt
    push = ctl.settings.limits[0].push  # type: ignore[attr-defined]
    rng = np.random.default_rng(7)
    lo, hi = ctl.settings.limits[0].lo, ctl.settings.limits[0].hi  # type: ignore[attr-defined]
    less = 0
    for _ in range(200):
        q = tuple(rng.uniform(lo, hi))
        p = model.forward_floats(q)
        r = math.hypot(p[0], p[1])
        d = float(rng.uniform(1e-4, 5e-3))
        lim = KeepOut(r - d, ctl.a_tip, cfg.max_tip_speed, push)
        ctx = StepContext(model, q, (0.0,) * len(q), dt, p, model.jacobian_floats(q), -1.0)
        c = lim.constraint(ctx)
        g = tuple(
            -(p[0] * jx + p[1] * jy) / r
            for jx, jy in zip(*model.jacobian_floats(q)[:2], strict=True)
        )
        a = wall_accel(ctl.a_tip, push, q, g, dt)
        assert a <= BRAKE_SHARE * ctl.a_tip * (1 + 1e-12)
        less += a < BRAKE_SHARE * ctl.a_tip * 0.99
        v = braking_speed(d, a, dt)
        if v > 2.0 * cfg.max_tip_speed:
            assert c is None
            continue
        assert c is not None and c.G[0] == pytest.approx(g, rel=1e-12, abs=1e-15)
        assert c.h[0] == pytest.approx(dt * v, rel=1e-12)
    assert less > 0  # some poses where the joints give less than the tip's share
