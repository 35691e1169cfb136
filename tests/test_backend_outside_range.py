"""Bus servos (Feetech, Dynamixel) that power up resting a little past their calibrated
range, driven through the real command line (``armjog drive`` in a subprocess) against
the protocol peers: nothing moves before a command (the only goal is the present
position), a jog that would take the servo further out is held, one back inside works,
and the messages name the servo, where it rests (ticks and degrees) and its range."""

from __future__ import annotations

import math

import pytest

from peers.bus_servos import DynamixelPeer, FeetechPeer
from peers.cli import finish, start_drive

#: raw_min of alpha is 0 deg, which is also its jog limit min_deg: a servo resting below
#: raw_min is below the jog limit too, as every servo past its calibrated range is (the
#: jog limits lie inside it). Jogging down (vy < 0) lowers alpha there, up raises it.
ARM = """\
[arm]
l1 = 0.20
l2 = 0.15
elbow = "relative"

[joints.alpha]
min_deg = 0.0
max_deg = 170.0
id = 1
raw_min = 1000
raw_max = 3000
raw_zero = 1000

[joints.beta]
min_deg = -150.0
max_deg = -10.0
id = 2
raw_min = 300
raw_max = 2000
raw_zero = 2048

[control]
rate_hz = 100

[start]
alpha_deg = 45.0
beta_deg = -90.0

[backend]
kind = "{kind}"
port = "{port}"
baud_rate = {baud}
"""

KINDS = {"feetech": (FeetechPeer, 1_000_000), "dynamixel": (DynamixelPeer, 57600)}
TICKS_PER_DEG = 4096 / 360
#: Before 1.5 s nothing is commanded; then down (further out) for 1 s; then up (inward).
COMMANDS = [
    {"t": 0.0, "stop": True},
    {"t": 1.5, "vx": 0.0, "vy": -0.03},
    {"t": 2.5, "stop": True},
    {"t": 3.0, "vx": 0.0, "vy": 0.03},
    {"t": 4.0, "stop": True},
]


@pytest.mark.parametrize("below_deg", [0.4, 1.3])
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_servo_resting_below_its_range(kind, below_deg, tmp_path):
    peer_cls, baud = KINDS[kind]
    resting = 1000 - round(below_deg * TICKS_PER_DEG)  # 995 or 985 ticks
    beta = 2048 - 1024  # -90 deg
    arm = tmp_path / "arm.toml"
    log = tmp_path / "log.jsonl"
    with peer_cls([1, 2], {1: resting, 2: beta}) as peer:
        arm.write_text(ARM.format(kind=kind, port=peer.path, baud=baud), encoding="utf-8")
        stderr, lines = finish(start_drive(arm, COMMANDS, log), log)
        with peer.lock:
            goals = list(peer.goal_history[1])
            times = list(peer.goal_times[1])
        assert peer.bad_packets == 0
    assert all(t["status"] != "fault" for t in lines), [t["fault"] for t in lines if t["fault"]]

    # nothing moves without a command: for the first second after connect (no command
    # before 1.5 s), the only goal alpha's servo gets is where it rests
    first = [g for g, when in zip(goals, times, strict=True) if when - times[0] < 1.0]
    assert len(first) > 20 and set(first) == {resting}, sorted(set(first))
    # the jog down would take it further out: held, never a goal below where it rests
    assert min(goals) == resting
    resting_rad = math.radians((resting - 1000) / TICKS_PER_DEG)
    down = [t for t in lines if t["cmd_vy"] < 0]
    assert down and all(t["alpha"] >= resting_rad - 1e-9 for t in down)
    assert all(t["status"] == "at_limit" and t["limit"] == "joints.alpha.min_deg" for t in down)
    # the jog up brings it back inside, and further
    assert max(goals) > 1000 + 2 * TICKS_PER_DEG
    assert lines[-1]["status"] != "at_limit"
    # said once, naming the servo, where it rests and the range
    said = [line for line in stderr.splitlines() if "rests at" in line]
    assert len(said) == 1, stderr
    deg = (resting - 1000) / TICKS_PER_DEG
    assert "servo id 1 (joint alpha)" in said[0]
    assert f"rests at {resting} ticks ({deg:.2f} deg)" in said[0]
    assert f"{-deg:.2f} deg below its calibrated range [1000, 3000] ticks" in said[0]
    # the drive log has the backend's status (when it changed): the servo outside, then not
    statuses = [t["backend"] for t in lines if "backend" in t]
    assert "servo id 1 (joint alpha)" in statuses[0]["outside_range"]["alpha"]
    assert statuses[-1]["outside_range"] == {}
    assert len(statuses) <= len(lines) / 10
