"""Arm files for backend tests, written inline so each test shows what it configures,
and the few helpers the backend tests share."""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest

from armjog.config import ArmConfig, load_config
from armjog.errors import BackendIOError

HEAD = """
[arm]
l1 = 0.20
l2 = 0.15
elbow = "absolute"

[start]
alpha_deg = 60.0
beta_deg = 120.0
"""


def write_config(tmp_path: Path, joints: str, backend: str, name: str = "arm.toml") -> Path:
    path = tmp_path / name
    path.write_text(HEAD + joints + "\n[backend]\n" + backend, encoding="utf-8")
    return path


def config(tmp_path: Path, joints: str, backend: str) -> ArmConfig:
    return load_config(write_config(tmp_path, joints, backend))


PWM_JOINTS = """
[joints.alpha]   # link 1
min_deg = 5.0
max_deg = 175.0
{alpha_addr}
pulse_min_us = 550.0
pulse_max_us = 2450.0
pulse_zero_us = 500.0
us_per_deg = 11.1111

[joints.beta]
min_deg = 20.0
max_deg = 160.0
{beta_addr}
pulse_min_us = 700.0
pulse_max_us = 2300.0
pulse_zero_us = 2500.0
us_per_deg = 11.1111
direction = -1
"""

BUS_JOINTS = """
[joints.alpha]
min_deg = 5.0
max_deg = 175.0
id = 1
raw_min = 1000
raw_max = 3100
raw_zero = 1024

[joints.beta]           # its motor turns beta - alpha, within [-155, 155] deg
min_deg = 20.0
max_deg = 160.0
id = 2
raw_min = 200
raw_max = 3900
raw_zero = 2048
motor_angle = "relative"

[joints.gripper]
min_deg = -90.0
max_deg = 0.0
id = 6
raw_min = 2000
raw_max = 3200
raw_zero = 2048
direction = -1
"""


def write_until_fault(
    backend: Any, targets: Mapping[str, float], match: str, within_s: float = 1.0
) -> None:
    """Write ``targets`` every 5 ms, as the jog loop would, until the backend raises a
    BackendIOError matching ``match``: it must within ``within_s`` of the first write."""
    start = time.monotonic()
    with pytest.raises(BackendIOError, match=match):
        while time.monotonic() - start < within_s + 2:
            backend.write_targets(targets)
            time.sleep(0.005)
    elapsed = time.monotonic() - start
    assert elapsed < within_s, f"the fault took {elapsed:.2f} s"


class ManualClock:
    """A clock the test advances by hand, s."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


#: The review's case: an elbow motor turning beta - alpha (motor_angle = "relative" in a
#: model with absolute angles), calibrated over 1000..3000 ticks, which is link angles
#: -92.1..83.7 deg; no arm.link_angle_min_deg/max_deg, so the joint limits allow more.
COUPLED_JOINTS = """
[joints.alpha]
min_deg = 5.0
max_deg = 175.0
id = 1
raw_min = 1000
raw_max = 3100
raw_zero = 1024

[joints.beta]
min_deg = 20.0
max_deg = 200.0
id = 2
raw_min = 1000
raw_max = 3000
raw_zero = 2048
motor_angle = "relative"
"""


def reconnect(backend: Any, within_s: float = 10.0) -> None:
    """Call ``connect()`` until it succeeds, as the jog loop does: a reconnect of the
    Firmata backend runs on its own thread and says so (ConnectPendingError) until the
    board has answered."""
    from armjog.backends.base import ConnectPendingError

    deadline = time.monotonic() + within_s
    while True:
        try:
            backend.connect()
            return
        except ConnectPendingError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.01)
