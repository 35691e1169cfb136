"""The calibration map (pure: no I/O): model angles ↔ motor units, clamping, and the
problems reported for the joints' calibration keys."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from armjog.backends import registry
from armjog.backends.calibration import (
    MAX_CLAMP_RAD,
    Calibration,
    JointCalibration,
    check_overshoot,
    coupled_limit_problems,
    coupled_motor_range,
    coupling_for_motor_angle,
    limit_problems,
    pair_joints,
    read_calibration,
)
from armjog.config import load_config, parse_config
from armjog.errors import InputError
from peers.configs import BUS_JOINTS, COUPLED_JOINTS, HEAD, PWM_JOINTS, config

if sys.version_info >= (3, 11):
    import tomllib
else:  # the package's own fallback (pyproject: tomli before 3.11)
    import tomli as tomllib

K_TICKS = 4096 / (2 * math.pi)


def four_joints() -> Calibration:
    """Base, shoulder, a relative-elbow motor, a gripper: nothing assumes two joints."""
    return Calibration(
        {
            "base": JointCalibration("base", 2048, K_TICKS, 1, 0, 4095),
            "alpha": JointCalibration("alpha", 1024, K_TICKS, 1, 900, 3200),
            "beta": JointCalibration("beta", 2048, K_TICKS, -1, 100, 4000, {"alpha": -1.0}),
            "gripper": JointCalibration("gripper", 3000, K_TICKS, -1, 1500, 3100),
        }
    )


def test_pinned_values_of_the_map():
    """u = zero + direction · k · (q_own + Σ c q_other), in ticks."""
    cal = four_joints()
    q = {"base": 0.0, "alpha": math.pi / 2, "beta": math.pi / 2 + math.pi / 4, "gripper": 0.5}
    cmd = cal.units_from_model(q)
    assert cmd.units["alpha"] == pytest.approx(1024 + 1024)
    # the elbow motor turns beta_abs - alpha = 45 deg, direction -1: 2048 - 512
    assert cmd.units["beta"] == pytest.approx(2048 - 512)
    assert cmd.units["gripper"] == pytest.approx(3000 - 0.5 * K_TICKS)
    assert cmd.clamped == ()


def test_round_trip_within_range():
    rng = np.random.default_rng(2345)
    cal = four_joints()
    for _ in range(200):
        q = {
            "base": rng.uniform(-1.5, 1.5),
            "alpha": rng.uniform(0.2, 2.5),
            "gripper": rng.uniform(-0.1, 0.5),
        }
        q["beta"] = q["alpha"] + rng.uniform(-2.5, 2.5)
        cmd = cal.units_from_model(q)
        if cmd.clamped:
            continue
        back = cal.model_from_units(cmd.units)
        for name in q:
            assert back[name] == pytest.approx(q[name], abs=1e-12)


def test_clamps_to_the_calibrated_range_and_says_which():
    cal = four_joints()
    cmd = cal.units_from_model({"base": 0.0, "alpha": 4.0, "beta": 4.0, "gripper": -2.0})
    assert cmd.clamped == ("alpha", "gripper")
    assert cmd.units["alpha"] == 3200
    assert cmd.units["gripper"] == 3100
    # each clamp keeps its own joint's numbers (they were parallel tuples, zipped
    # non-strictly: a mismatch would have paired a joint with another's overshoot)
    alpha, gripper = cmd.clamps
    assert alpha.name == "alpha" and alpha.wanted == pytest.approx(1024 + 4.0 * K_TICKS)
    assert alpha.overshoot_rad == pytest.approx(4.0 - (3200 - 1024) / K_TICKS)
    assert gripper.name == "gripper" and gripper.wanted == pytest.approx(3000 + 2.0 * K_TICKS)
    assert gripper.overshoot_rad == pytest.approx((3000 + 2.0 * K_TICKS - 3100) / K_TICKS)
    for name, j in cal.joints.items():
        assert j.lower <= cmd.units[name] <= j.upper


def test_non_finite_and_missing_angles_are_rejected():
    cal = four_joints()
    with pytest.raises(InputError, match="'alpha': angle must be finite"):
        cal.units_from_model({"base": 0.0, "alpha": math.nan, "beta": 0.0, "gripper": 0.0})
    with pytest.raises(InputError, match="missing joint"):
        cal.units_from_model({"alpha": 0.0})


def test_a_coupling_that_cannot_be_undone_is_rejected():
    joints = {
        "a": JointCalibration("a", 0, 1, 1, -10, 10, {"b": 1.0}),
        "b": JointCalibration("b", 0, 1, 1, -10, 10, {"a": 1.0}),
    }
    with pytest.raises(InputError, match="singular"):
        Calibration(joints)


@pytest.mark.parametrize(
    ("motor", "elbow", "expected"),
    [
        ("absolute", "absolute", {}),
        ("relative", "relative", {}),
        ("relative", "absolute", {"alpha": -1.0}),
        ("absolute", "relative", {"alpha": 1.0}),
    ],
)
def test_motor_angle_coupling(motor, elbow, expected):
    assert coupling_for_motor_angle(motor, elbow) == expected


def test_config_keys_read_into_a_calibration(tmp_path):
    cfg = config(tmp_path, BUS_JOINTS, 'kind = "sim"')
    cal, problems = read_calibration(cfg.joints, "ticks", cfg.elbow)
    assert problems == []
    assert cal is not None and cal.names == ("alpha", "beta", "gripper")
    assert cal.joints["beta"].coupling == {"alpha": -1.0}
    assert cal.joints["gripper"].direction == -1


def test_every_problem_of_the_keys_is_reported(tmp_path):
    joints = """
[joints.alpha]
min_deg = 0.0
max_deg = 180.0
pulse_min_us = 2400.0
pulse_max_us = 600.0
direction = 2
motor_angle = "relative"

[joints.beta]
min_deg = -30.0
max_deg = 210.0
pulse_min_us = 300.0
pulse_max_us = 2400.0
pulse_zero_us = "1500"
coupling = {gamma = 1.0}
"""
    cfg = config(tmp_path, joints, 'kind = "sim"')
    cal, problems = read_calibration(cfg.joints, "us", cfg.elbow, bounds=(544, 2908))
    keys = [k for k, _ in problems]
    assert cal is None
    assert "joints.alpha.pulse_zero_us" in keys  # missing
    assert "joints.alpha.pulse_min_us" in keys  # min >= max
    assert "joints.alpha.direction" in keys
    assert "joints.alpha.motor_angle" in keys  # only beta's motor
    assert "joints.beta.pulse_min_us" in keys  # below what the hardware accepts
    assert "joints.beta.pulse_zero_us" in keys  # not a number
    assert "joints.beta.coupling.gamma" in keys
    messages = dict(problems)
    assert "armjog calibrate" in messages["joints.alpha.pulse_zero_us"]


def test_provisional_fills_missing_keys_for_calibrating(tmp_path):
    joints = "[joints.alpha]\nmin_deg = 0.0\nmax_deg = 180.0\n"
    joints += "[joints.beta]\nmin_deg = 0.0\nmax_deg = 180.0\n"
    cfg = config(tmp_path, joints, 'kind = "sim"')
    cal, problems = read_calibration(
        cfg.joints, "ticks", cfg.elbow, provisional=True, bounds=(0, 4095)
    )
    assert problems == [] and cal is not None
    assert (cal.joints["alpha"].lower, cal.joints["alpha"].upper) == (0, 4095)


def test_jog_limits_outside_the_calibrated_range_are_a_problem(tmp_path):
    cfg = config(tmp_path, PWM_JOINTS.format(alpha_addr="", beta_addr=""), 'kind = "sim"')
    cal, _ = read_calibration(cfg.joints, "us", cfg.elbow)
    assert cal is not None
    assert limit_problems(cal, cfg.joints, "us") == []
    wide = PWM_JOINTS.format(alpha_addr="", beta_addr="").replace(
        "max_deg = 175.0", "max_deg = 180.0"
    )
    cfg = config(tmp_path, wide, 'kind = "sim"')
    ((key, message),) = limit_problems(cal, cfg.joints, "us")
    assert key == "joints.alpha.max_deg"  # the end that is past, not always min_deg
    assert message.startswith(
        "joints.alpha.max_deg = 180 is past the calibrated range of joint alpha's motor, "
        "which ends at 175.5 deg (joints.alpha.pulse_min_us..pulse_max_us = [550, 2450] µs "
        "is [4.5, 175.5] deg)"
    )
    assert "Set joints.alpha.max_deg = 175.5 (or lower)" in message
    # kept with the calibration, which a backend refuses to be built on
    cal, problems = read_calibration(cfg.joints, "us", cfg.elbow)
    assert problems == [] and cal is not None
    assert cal.jog_limit_problems == ((key, message),)
    cal, _ = read_calibration(cfg.joints, "us", cfg.elbow, provisional=True)
    assert cal is not None and cal.jog_limit_problems == ()  # calibrating fixes it


def test_a_jog_limit_problem_names_the_motor_by_its_address(tmp_path):
    for address, label in (
        ("pin = 9", "the servo on pin 9"),
        ("channel = 3", "the servo on channel 3"),
    ):
        joints = PWM_JOINTS.format(alpha_addr=address, beta_addr="").replace(
            "min_deg = 5.0", "min_deg = 0.0"
        )
        cfg = config(tmp_path, joints, 'kind = "sim"')
        cal, _ = read_calibration(cfg.joints, "us", cfg.elbow)
        assert cal is not None
        ((key, message),) = cal.jog_limit_problems
        assert key == "joints.alpha.min_deg"
        assert f"past the calibrated range of {label}, which ends at 4.5 deg" in message
        assert "Set joints.alpha.min_deg = 4.5 (or higher)" in message


def coupled_config(tmp_path, head_extra: str = "", joints: str = COUPLED_JOINTS):
    """COUPLED_JOINTS under HEAD, with ``head_extra`` added to [arm]."""
    cfg_text = HEAD.replace('elbow = "absolute"\n', 'elbow = "absolute"\n' + head_extra)
    path = tmp_path / "coupled.toml"
    path.write_text(cfg_text + joints + '\n[backend]\nkind = "sim"\n', encoding="utf-8")
    from armjog.config import load_config

    return load_config(path)


def test_a_coupled_motor_must_cover_the_link_angles_the_limits_allow(tmp_path):
    """Elbow motor over 1000..3000 ticks = link angles -92.1..83.7 deg; with no link-angle
    limits the joint limits allow beta - alpha from 20 - 175 to 200 - 5 deg."""
    cfg = coupled_config(tmp_path)
    cal, _ = read_calibration(cfg.joints, "ticks", cfg.elbow)
    assert cal is not None
    lo, hi = coupled_motor_range(cal.joints["beta"], cfg.joints, cfg.elbow, None, None)
    assert (math.degrees(lo), math.degrees(hi)) == pytest.approx((-155.0, 195.0))
    problems = dict(coupled_limit_problems(cal, cfg.joints, "ticks", cfg.elbow, None, None))
    assert set(problems) == {"arm.link_angle_min_deg", "arm.link_angle_max_deg"}
    assert "set arm.link_angle_min_deg = -92.1 (or higher)" in problems["arm.link_angle_min_deg"]
    assert "set arm.link_angle_max_deg = 83.6 (or lower)" in problems["arm.link_angle_max_deg"]
    assert "joints.beta.raw_min..raw_max = [1000, 3000]" in problems["arm.link_angle_max_deg"]
    assert "is not set" in problems["arm.link_angle_max_deg"]
    # what it says is right: with those limits the controller keeps the motor in range
    fixed = coupled_config(tmp_path, "link_angle_min_deg = -92.1\nlink_angle_max_deg = 83.6\n")
    args = (fixed.elbow, fixed.link_angle_min, fixed.link_angle_max)
    assert coupled_limit_problems(cal, fixed.joints, "ticks", *args) == []
    wide = coupled_config(tmp_path, "link_angle_min_deg = -60.0\nlink_angle_max_deg = 90.0\n")
    args = (wide.elbow, wide.link_angle_min, wide.link_angle_max)
    ((key, message),) = coupled_limit_problems(cal, wide.joints, "ticks", *args)
    assert key == "arm.link_angle_max_deg" and "(arm.link_angle_max_deg = 90)" in message


def test_joint_limits_alone_may_keep_a_coupled_motor_in_range(tmp_path):
    """alpha 40..120 and beta 60..130 keep beta - alpha within -60..90 deg: still past
    83.7 at the top, until a link-angle limit of 80 deg cuts that corner off."""
    joints = COUPLED_JOINTS.replace("min_deg = 5.0", "min_deg = 40.0")
    joints = joints.replace("max_deg = 175.0", "max_deg = 120.0")
    joints = joints.replace("min_deg = 20.0", "min_deg = 60.0").replace(
        "max_deg = 200.0", "max_deg = 130.0"
    )
    cfg = coupled_config(tmp_path, joints=joints)
    cal, _ = read_calibration(cfg.joints, "ticks", cfg.elbow)
    assert cal is not None
    assert coupled_limit_problems(cal, cfg.joints, "ticks", cfg.elbow, None, None)
    assert coupled_limit_problems(cal, cfg.joints, "ticks", cfg.elbow, None, math.radians(80)) == []


def test_a_generic_coupling_names_the_joint_limits(tmp_path):
    """A model with relative angles and a motor turning link 2's absolute angle: the
    motor angle is beta + alpha, which no single limit bounds."""
    text = HEAD.replace('elbow = "absolute"', 'elbow = "relative"').replace(
        "beta_deg = 120.0", "beta_deg = 60.0"
    )
    joints = COUPLED_JOINTS.replace('motor_angle = "relative"', 'motor_angle = "absolute"')
    joints = joints.replace("min_deg = 20.0", "min_deg = 10.0").replace(
        "max_deg = 200.0", "max_deg = 150.0"
    )
    path = tmp_path / "rel.toml"
    path.write_text(text + joints + '\n[backend]\nkind = "sim"\n', encoding="utf-8")
    from armjog.config import load_config

    cfg = load_config(path)
    cal, _ = read_calibration(cfg.joints, "ticks", cfg.elbow)
    assert cal is not None and cal.joints["beta"].coupling == {"alpha": 1.0}
    ((key, message),) = coupled_limit_problems(cal, cfg.joints, "ticks", cfg.elbow, None, None)
    assert key == "joints.beta.motor_angle"
    assert "turns beta + alpha, which the jog limits let reach [15, 325] deg" in message
    assert "joints.beta.min_deg/max_deg, joints.alpha.min_deg/max_deg" in message
    assert 'elbow = "absolute"' in message


def test_only_a_large_clamp_is_refused():
    cal = four_joints()
    q = {"base": 0.0, "alpha": (3200 - 1024) / K_TICKS, "beta": 0.0, "gripper": 0.3}
    small = dict(q, alpha=q["alpha"] + 0.9 * MAX_CLAMP_RAD)
    large = dict(q, alpha=q["alpha"] + 1.1 * MAX_CLAMP_RAD)
    for angles, refused in ((small, False), (large, True)):
        q_all = dict(angles, beta=angles["alpha"] + 0.5)
        command = cal.units_from_model(q_all)
        assert command.clamped == ("alpha",)
        why = check_overshoot(command, cal, "ticks")
        assert (why is not None) == refused
    assert "1.1 deg beyond its calibrated range [900, 3200] ticks" in str(why)


def test_a_spatial_arms_pair_is_its_roles_joints():
    """On a cylindrical arm the pair's joints are the ones [arm.roles] names (here the
    MeArm's shoulder and elbow): motor_angle belongs to the elbow joint, its coupling
    is to the shoulder, and check-config names them in the link-angle problem."""
    example = Path(__file__).resolve().parent.parent / "examples" / "mearm_pca9685.toml"
    assert pair_joints(load_config(example)) == ("shoulder", "elbow")
    data = tomllib.loads(example.read_text(encoding="utf-8"))
    data["joints"]["elbow"]["motor_angle"] = "relative"  # an elbow servo at the elbow
    cfg = parse_config(data, "mearm")
    cal, problems = read_calibration(cfg.joints, "us", cfg.elbow, pair=pair_joints(cfg))
    assert problems == [] and cal is not None
    assert dict(cal.joints["elbow"].coupling) == {"shoulder": -1.0}
    found = dict(registry.validate_backend(cfg, "pca9685"))
    assert "joint elbow's motor turns the link angle elbow - shoulder" in found.get(
        "arm.link_angle_min_deg", ""
    ), found
    data["joints"]["base"]["motor_angle"] = "relative"
    found = dict(registry.validate_backend(parse_config(data, "mearm"), "pca9685"))
    assert "only the pair's second joint (elbow)" in found["joints.base.motor_angle"]
