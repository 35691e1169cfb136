"""The Firmata backend through the real command line (``armjog drive`` in a subprocess)
against the StandardFirmata peer: a board that goes silent while the port stays open
(a hung sketch) is a fault, and the reconnect attempts, each waiting up to
``connect_timeout_s`` for the board, run on the backend's own thread: the loop ticks and
reports at its full rate throughout, and reconnects once the board answers again."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
import time

import pytest

from peers.cli import PATIENT_CLI, finish, start_drive
from peers.configs import HEAD, PWM_JOINTS
from peers.firmata import FirmataPeer

RATE_HZ = 50
BACKEND = """
kind = "firmata"
port = "{port}"
connect_timeout_s = 3.0
io_timeout_s = 0.3
heartbeat_s = 0.05
"""
COMMANDS = [
    {"t": 0.0, "stop": True},
    {"t": 0.3, "vx": 0.01, "vy": 0.0},
    {"t": 0.6, "stop": True},
    {"t": 8.0, "stop": True},
]


def test_a_silent_board_does_not_stall_the_loop(tmp_path):
    arm = tmp_path / "arm.toml"
    log = tmp_path / "log.jsonl"
    joints = PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10")
    with FirmataPeer() as peer:
        text = HEAD + joints + f"\n[control]\nrate_hz = {RATE_HZ}\n"
        arm.write_text(text + "\n[backend]\n" + BACKEND.format(port=peer.path), encoding="utf-8")
        process = start_drive(arm, COMMANDS, log)
        assert peer.wait_for(lambda: len(peer.pulses) == 2, timeout=20)
        time.sleep(1.0)
        peer.silent = True  # reads and drops everything; the port stays open
        time.sleep(4.5)  # the heartbeat fault, then reconnect attempts of 3 s each
        with peer.lock:
            peer.events.clear()
        peer.silent = False
        stderr, lines = finish(process, log)
        with peer.lock:
            configs = [e for e in peer.events if e[0] == "servo_config"]

    faulted = [i for i, t in enumerate(lines) if t["status"] == "fault"]
    assert faulted, "the silent board was never a fault"
    first, last = faulted[0], faulted[-1]
    assert "stopped answering" in lines[first]["fault"]
    # reconnected: the servos were configured again, and the run ended without a fault
    assert last < len(lines) - 1 and lines[-1]["fault"] is None
    assert len(configs) == 2
    # the loop kept ticking and reporting through the fault and every reconnect attempt
    t = [line["t"] for line in lines[first : last + 2]]
    gaps = [b - a for a, b in itertools.pairwise(t)]
    assert max(gaps) < 0.5, f"telemetry stalled {max(gaps):.2f} s during the reconnect"
    span = t[-1] - t[0]
    assert span > 3.0
    assert len(t) >= 0.6 * span * RATE_HZ, f"{len(t)} ticks in {span:.2f} s"
    assert any("waiting for the Firmata board" in (t["fault"] or "") for t in lines)
    # said on stderr once each: the failed attempt (3 s of silence) and the reconnect
    assert stderr.count("could not reconnect yet") == 1, stderr
    assert stderr.count("reconnected after the fault") == 1, stderr
    # no state file: the first pulses jumped, said once (not again after the reconnect)
    assert stderr.count("had no known pulse") == 1, stderr


def test_check_config_says_which_pulse_ends_are_off_the_4_us_grid(tmp_path):
    """``armjog check-config``: the file is fine (exit 0), and a note names each end off
    the Servo library's 4 µs grid, what the board would keep and the values to set."""
    joints = PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10")  # 550..2450, 700..2300
    arm = tmp_path / "arm.toml"
    arm.write_text(HEAD + joints + '\n[backend]\nkind = "firmata"\nport = "/dev/ttyACM0"\n')
    result = subprocess.run(
        [sys.executable, PATIENT_CLI, "check-config", str(arm)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == f"{arm}: ok"
    notes = [line for line in lines if line.startswith("  note: ")]
    assert len(notes) == 2, result.stdout  # beta's 700 and 2300 are on the grid
    assert "joints.alpha.pulse_max_us: 2450 µs is off StandardFirmata's 4 µs grid" in notes[1]
    assert "(2450 would become 2448)" in notes[1]
    assert "set pulse_max_us = 2448 or 2452" in notes[1]
    assert "set pulse_min_us = 548 or 552" in notes[0]


def test_the_slow_start_reports_where_the_servos_are_driven(tmp_path):
    """A state file says alpha's servo was left at 1500 µs (90°); the start pose is 60°.
    While the slow start ramps it there (20°/s), the telemetry follows the pulses, not
    the start pose the targets already are."""
    arm = tmp_path / "arm.toml"
    log = tmp_path / "log.jsonl"
    joints = PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10")
    state = {
        "joints": {
            "alpha": {"address": "pin 9", "units": 1500},
            "beta": {"address": "pin 10", "units": 1167},
        }
    }
    (tmp_path / "arm.state.json").write_text(json.dumps(state), encoding="utf-8")
    with FirmataPeer() as peer:
        backend = BACKEND.format(port=peer.path) + 'state_file = "arm.state.json"\n'
        arm.write_text(HEAD + joints + "\n[control]\nrate_hz = 50\n[backend]\n" + backend)
        _, lines = finish(
            start_drive(arm, [{"t": 0.0, "stop": True}, {"t": 2.5, "stop": True}], log), log
        )
    starting = [math.degrees(t["alpha"]) for t in lines if t["status"] == "starting"]
    assert len(starting) > 20, [t["status"] for t in lines[:5]]
    assert starting[0] > 89.0  # where the servo was, not the start pose
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(starting))
    assert 59.9 < starting[-1] < 62.0
    assert math.degrees(lines[-1]["alpha"]) == pytest.approx(60.0)
