"""Helpers for the moves tests: arms written inline, and following a plan through the
real jog loop on the simulated clock."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from armjog.config import ArmConfig, default_config, parse_config
from armjog.control.clock import SimClock
from armjog.control.loop import JogLoop, Trajectory
from jog_support import sim_loop

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The built-in desk arm plus a gripper joint.
GRIPPER_ARM = """
[arm]
l1 = 0.20
l2 = 0.15
[joints.alpha]
min_deg = 0.0
max_deg = 180.0
[joints.beta]
min_deg = -30.0
max_deg = 210.0
[joints.gripper]
min_deg = 0.0
max_deg = 90.0
max_rate_dps = 180.0
[workspace]
floor_m = 0.0
[start]
alpha_deg = 60.0
beta_deg = 120.0
gripper_deg = 10.0
"""

#: A serial arm (relative elbow) with a box and link-angle limits, as an SO-101.
SERIAL_ARM = """
[arm]
l1 = 0.116
l2 = 0.135
elbow = "relative"
elbow_preference = "down"
link_angle_min_deg = -150.0
link_angle_max_deg = -10.0
[joints.alpha]
min_deg = 0.0
max_deg = 180.0
max_rate_dps = 45.0
max_accel_dps2 = 180.0
[joints.beta]
min_deg = -150.0
max_deg = -10.0
max_rate_dps = 45.0
max_accel_dps2 = 180.0
[workspace]
floor_m = 0.0
max_tip_speed_mps = 0.10
[workspace.box]
x_min_m = -0.05
x_max_m = 0.25
y_min_m = 0.0
y_max_m = 0.25
[control]
rate_hz = 100
[start]
alpha_deg = 60.0
beta_deg = -90.0
"""


def desk() -> ArmConfig:
    return default_config()


def arm(text: str) -> ArmConfig:
    return parse_config(tomllib.loads(text), "test")


@dataclass
class Followed:
    """What the loop did while following: per tick tip of the targets and of the
    simulated servos (m), joint rates (rad/s), statuses."""

    tip: np.ndarray
    servo_tip: np.ndarray
    rates: np.ndarray
    status: list[str]
    limit: list[str | None]
    loop: JogLoop


def new_loop(config: ArmConfig) -> JogLoop:
    loop = sim_loop(config, SimClock(config.rate_hz))
    loop.connect()
    return loop


def follow(
    loop: JogLoop, trajectory: Trajectory, settle_s: float = 0.3, max_s: float = 60.0
) -> Followed:
    """Follow ``trajectory`` tick by tick until it ends, then ``settle_s`` more."""
    clock = loop.clock
    config = loop.config
    tips, servo, rates, status, limit = [], [], [], [], []

    def record(tel: dict) -> None:
        tips.append((tel["x"], tel["y"]))
        pos = loop.backend.read_positions()
        servo.append(config.arm.tip(pos["alpha"], pos["beta"]))
        rates.append((tel["alpha_rate"], tel["beta_rate"]))
        status.append(tel["status"])
        limit.append(tel["limit"])

    loop.add_listener(record)
    loop.follow(trajectory)
    end = clock.now() + max_s
    clock.sleep()
    loop.tick()
    while loop.moving_on_path and clock.now() < end:
        clock.sleep()
        loop.tick()
    done = clock.now() + settle_s
    while clock.now() < done:
        clock.sleep()
        loop.tick()
    loop.remove_listener(record)
    return Followed(np.array(tips), np.array(servo), np.array(rates), status, limit, loop)


def pose(loop: JogLoop) -> tuple[float, float]:
    assert loop.controller is not None
    return loop.controller.alpha, loop.controller.beta


def test_support_configs_parse() -> None:
    for text in (GRIPPER_ARM, SERIAL_ARM):
        cfg = arm(text)
        assert math.isfinite(cfg.arm.reach)
