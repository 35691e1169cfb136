"""A motor's calibrated range is a limit the jog limits must respect: a jog limit past
it is named (the limit, the servo, where its range ends, what to set) by check-config
and when the backend is built, before anything moves, instead of becoming a fault when
a jog gets there. Against the Feetech protocol peer."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time

import pytest

from armjog.backends import registry
from armjog.config import load_config
from armjog.control.clock import RateLimiter
from armjog.control.loop import JogLoop
from armjog.errors import ConfigError
from peers.bus_servos import FeetechPeer
from peers.configs import BUS_JOINTS, write_config
from peers.machine import patient_sdks

K_DEG = 4096 / 360
#: The gripper (servo id 6, direction -1, zero 2048) is calibrated over 2000..3200 ticks:
#: model angles -101.2..4.219 deg. A jog limit of 30 deg is past its end.
WIDE = BUS_JOINTS.replace("max_deg = 0.0", "max_deg = 30.0")
#: BUS_JOINTS' start pose (alpha 60, beta 120 deg; beta's motor turns beta - alpha) and
#: the gripper at the middle of its limits, ticks.
PRESENT = {1: round(1024 + 60 * K_DEG), 2: round(2048 + 60 * K_DEG), 6: round(2048 + 30 * K_DEG)}


@pytest.fixture(autouse=True)
def _patient_sdks(monkeypatch):
    patient_sdks(monkeypatch)


def check_config(path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "armjog.cli.main", "check-config", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_check_config_names_the_limit_the_servo_and_the_value_to_set(tmp_path):
    path = write_config(tmp_path, WIDE, 'kind = "feetech"\nport = "/dev/null"')
    result = check_config(path)
    assert result.returncode == 1, result.stdout + result.stderr
    lines = [line.strip() for line in result.stdout.splitlines()[1:]]
    assert len(lines) == 1, lines  # once, though two checks reach it
    assert lines[0].startswith(
        "joints.gripper.max_deg: joints.gripper.max_deg = 30 is past the calibrated range "
        "of servo id 6, which ends at 4.219 deg"
    )
    assert "joints.gripper.raw_min..raw_max = [2000, 3200] ticks" in lines[0]
    assert "Set joints.gripper.max_deg = 4.2 (or lower)" in lines[0]
    # what it says is right: with that value the file is fine
    path.write_text(path.read_text().replace("max_deg = 30.0", "max_deg = 4.2"))
    result = check_config(path)
    assert result.returncode == 0, result.stdout


def test_both_ends_past_the_range_are_two_problems(tmp_path):
    joints = WIDE.replace("min_deg = -90.0", "min_deg = -120.0")
    path = write_config(tmp_path, joints, 'kind = "feetech"\nport = "/dev/null"')
    problems = dict(registry.validate_backend(load_config(path)))
    assert "ends at -101.2 deg" in problems["joints.gripper.min_deg"]
    assert "Set joints.gripper.min_deg = -101.2 (or higher)" in problems["joints.gripper.min_deg"]
    assert "ends at 4.219 deg" in problems["joints.gripper.max_deg"]


def test_the_backend_is_not_built_and_nothing_is_sent(tmp_path):
    """It used to be built and connected; the jog then drove the gripper into a clamp of
    more than 1 deg, which the backend refused: a fault, the arm stopped mid-jog."""
    with FeetechPeer(list(PRESENT), PRESENT) as peer:
        path = write_config(tmp_path, WIDE, f'kind = "feetech"\nport = "{peer.path}"')
        cfg = load_config(path)
        with pytest.raises(ConfigError) as info:
            registry.make_backend(cfg, time.monotonic)
        ((key, message),) = info.value.problems
        assert key == "joints.gripper.max_deg" and "servo id 6" in message
        with peer.lock:
            assert peer.log == []  # not a byte on the bus

        # the value it names lets the loop take the gripper to its limit without a fault
        edge = re.search(r"Set joints\.gripper\.max_deg = (\S+)", message).group(1)
        path.write_text(path.read_text().replace("max_deg = 30.0", f"max_deg = {edge}"))
        cfg = load_config(path)
        clock = RateLimiter(cfg.rate_hz)
        loop = JogLoop(cfg, registry.make_backend(cfg, clock.now), clock)
        seen: list[dict] = []
        loop.add_listener(seen.append)
        loop.connect()
        loop.start()
        try:
            loop.set_joint("gripper", math.radians(float(edge)))
            goal = round(2048 - float(edge) * K_DEG)  # direction -1
            assert peer.wait_for(lambda: peer.goal(6) == goal, timeout=10.0), peer.goal(6)
        finally:
            loop.shutdown()
        assert not [t for t in seen if t["status"] == "fault"]
        assert min(peer.goal_history[6]) >= 2000  # never clamped


def test_calibrating_is_not_refused_for_the_limits(tmp_path):
    """armjog calibrate (provisional) is how a range too narrow for the limits is fixed."""
    path = write_config(tmp_path, WIDE, 'kind = "feetech"\nport = "/dev/null"')
    backend = registry.make_backend(load_config(path), time.monotonic, provisional=True)
    assert backend.kind == "feetech"
