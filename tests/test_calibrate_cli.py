"""``armjog calibrate`` through the real entry point in a subprocess, its stdin scripted,
against protocol peers on ptys (a Feetech bus: the joint is moved "by hand" between
commands; a StandardFirmata board: the joint is moved by the commands), and the LeRobot
import. The arm file is rewritten with its comments kept."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import tomllib

from armjog.backends import registry
from armjog.config import load_config
from peers.bus_servos import FeetechPeer
from peers.firmata import FirmataPeer

FEETECH_FILE = """\
# my SO-101, calibrated by hand
[arm]
l1 = 0.116   # m
l2 = 0.135
elbow = "relative"

[joints.alpha]           # shoulder_lift
min_deg = 0.0
max_deg = 180.0
id = 2

[joints.beta]
min_deg = -150.0
max_deg = -10.0
id = 3
raw_min = 300
raw_max = 2000
raw_zero = 2048          # keep this comment
direction = 1

[start]
alpha_deg = 60.0
beta_deg = -90.0

[backend]
kind = "feetech"
port = "{port}"
"""

FIRMATA_FILE = """\
# desk arm
[arm]
l1 = 0.20
l2 = 0.15

[joints.alpha]
min_deg = 10.0
max_deg = 100.0
pin = 9   # D9

[joints.beta]
min_deg = 20.0
max_deg = 160.0
pin = 10

[backend]
kind = "firmata"
port = "{port}"
"""


#: The real command line, with the SDKs as patient as in-process tests (a peer thread of
#: this process may answer a ping late on a loaded machine).
PATIENT_CLI = str(Path(__file__).resolve().parent / "peers" / "patient_cli.py")


class Cli:
    """``armjog calibrate`` in a subprocess; :meth:`expect` waits for text on stdout."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, PATIENT_CLI, "calibrate", *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
        )
        self.out = ""
        self._seen = 0
        self._lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        while True:
            ch = self.proc.stdout.read(1)
            if not ch:
                return
            with self._lock:
                self.out += ch

    def expect(self, text: str, timeout: float = 10.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                i = self.out.find(text, self._seen)
                if i >= 0:
                    chunk = self.out[self._seen : i + len(text)]
                    self._seen = i + len(text)
                    return chunk
            time.sleep(0.005)
        raise AssertionError(f"no {text!r} in output:\n{self.out}")

    def send(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def finish(self, timeout: float = 20.0) -> int:
        try:
            return self.proc.wait(timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()


def test_bus_servo_joint_by_hand(tmp_path):
    """Torque off, the joint moved by hand to each mark (the peer's present position
    changes between commands), two angles marked: limits, zero and direction result."""
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = tmp_path / "so101.toml"
        path.write_text(FEETECH_FILE.format(port=peer.path), encoding="utf-8")
        cli = Cli("--config", str(path), "--joint", "alpha")
        cli.expect("alpha [2048 ticks]> ")
        cli.send("free")
        cli.expect("move it by hand")
        assert peer.wait_for(lambda: peer.torque(2) == 0)
        for ticks, command in ((1000, "low"), (3100, "high"), (1024, "at 0"), (2048, "at 90")):
            cli.expect("]> ")
            with peer.lock:
                peer.set_present(2, ticks)
            cli.send(command)
        cli.expect("]> ")
        cli.send("done")
        cli.expect("? [y/N] ")
        cli.send("y")
        assert cli.finish() == 0, cli.out
    text = path.read_text(encoding="utf-8")
    assert "# my SO-101, calibrated by hand" in text and "# keep this comment" in text
    alpha = tomllib.loads(text)["joints"]["alpha"]
    assert alpha == {
        "min_deg": 0.0,
        "max_deg": 180.0,
        "id": 2,
        "raw_min": 1000,
        "raw_max": 3100,
        "raw_zero": 1024,
        "direction": 1,
    }
    assert (tmp_path / "so101.toml.bak").read_text() == FEETECH_FILE.format(port=peer.path)
    assert registry.validate_backend(load_config(path)) == []


def test_hobby_servo_moved_slowly_by_commands(tmp_path):
    """The servo's position is unknown: Enter sends the middle of the range; 'g N' ramps
    at --speed-dps; the marks give the µs per degree as well."""
    with FirmataPeer() as peer:
        path = tmp_path / "desk.toml"
        path.write_text(FIRMATA_FILE.format(port=peer.path), encoding="utf-8")
        cli = Cli("--config", str(path), "--joint", "alpha", "--speed-dps", "400", "--yes")
        cli.expect("Enter sends")
        cli.send("")
        for command in (
            "g 1000",
            "low",
            "g 2000",
            "high",
            "g 1050",
            "at 0",
            "g 2050",
            "at 90",
            "-",
            "+",
            "done",
        ):
            cli.expect("]> ")
            cli.send(command)
        assert cli.finish() == 0, cli.out
        with peer.lock:
            pulses = [e[2] for e in peer.events if e[:2] == ("pulse", 9)]
    assert pulses[0] == round(0.5 * (544 + 2908))  # the middle of what Firmata can send
    steps = [abs(b - a) for a, b in itertools.pairwise(pulses)]
    assert max(steps) <= 400 * 2000 / 180 * 0.02 + 1  # the ramp: speed × 20 ms per step
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert alpha["pulse_min_us"] == 1000.0 and alpha["pulse_max_us"] == 2000.0
    assert alpha["pulse_zero_us"] == 1050.0
    assert alpha["us_per_deg"] == pytest.approx(1000 / 90, abs=1e-3)
    assert alpha["direction"] == 1
    assert "pin = 9   # D9" in path.read_text()


def test_quit_writes_nothing(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = tmp_path / "so101.toml"
        path.write_text(FEETECH_FILE.format(port=peer.path), encoding="utf-8")
        before = path.read_text()
        cli = Cli("--config", str(path))
        cli.expect("]> ")
        cli.send("low")
        cli.send("quit")
        assert cli.finish() == 1
        assert "nothing written" in cli.out
        assert path.read_text() == before


def test_a_wrong_mark_is_explained_and_the_joint_stays_open(tmp_path):
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = tmp_path / "so101.toml"
        path.write_text(FEETECH_FILE.format(port=peer.path), encoding="utf-8")
        cli = Cli("--config", str(path), "--joint", "alpha")
        cli.expect("]> ")
        cli.send("low")
        cli.expect("]> ")
        cli.send("done")
        cli.expect("mark both limits")
        cli.send("at nan")
        cli.expect("finite")
        cli.send("quit")
        assert cli.finish() == 1


def test_import_lerobot_calibration(tmp_path):
    """A calibration JSON as lerobot-calibrate writes it for an SO-101 follower."""
    calib = {
        "shoulder_pan": {
            "id": 1,
            "drive_mode": 0,
            "homing_offset": -120,
            "range_min": 884,
            "range_max": 3320,
        },
        "shoulder_lift": {
            "id": 2,
            "drive_mode": 0,
            "homing_offset": 1003,
            "range_min": 756,
            "range_max": 3353,
        },
        "elbow_flex": {
            "id": 3,
            "drive_mode": 0,
            "homing_offset": -998,
            "range_min": 868,
            "range_max": 3061,
        },
        "wrist_flex": {
            "id": 4,
            "drive_mode": 0,
            "homing_offset": 47,
            "range_min": 805,
            "range_max": 3153,
        },
        "wrist_roll": {
            "id": 5,
            "drive_mode": 0,
            "homing_offset": 12,
            "range_min": 0,
            "range_max": 4095,
        },
        "gripper": {
            "id": 6,
            "drive_mode": 0,
            "homing_offset": 1400,
            "range_min": 1899,
            "range_max": 3363,
        },
    }
    (tmp_path / "follower.json").write_text(json.dumps(calib, indent=4))
    path = tmp_path / "arm.toml"
    # absolute angles: the elbow servo turns beta - alpha, so the link-angle limits must
    # keep it, and the start pose, within its recorded range (-6.4..186.4 deg with the
    # guessed zero)
    path.write_text(
        FEETECH_FILE.format(port="/dev/ttyACM0")
        .replace(
            'elbow = "relative"',
            'elbow = "absolute"\nlink_angle_min_deg = 0.0\nlink_angle_max_deg = 180.0',
        )
        .replace("min_deg = -150.0\nmax_deg = -10.0", "min_deg = -30.0\nmax_deg = 210.0")
        .replace("beta_deg = -90.0", "beta_deg = 120.0")
        + "\n[joints.gripper]   # the jaw\nmin_deg = 0.0\nmax_deg = 90.0\n",
        encoding="utf-8",
    )
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "armjog.cli.main",
            "calibrate",
            "--config",
            str(path),
            "--import-lerobot",
            str(tmp_path / "follower.json"),
            "--angle-at-homing",
            "alpha=90",
            "--yes",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "CHECK beta" in result.stdout and "CHECK alpha" not in result.stdout
    data = tomllib.loads(path.read_text())["joints"]
    assert (
        data["alpha"]["id"] == 2
        and data["alpha"]["raw_min"] == 756
        and data["alpha"]["raw_max"] == 3353
    )
    assert data["alpha"]["homing_offset_raw"] == 1003
    assert data["alpha"]["raw_zero"] == pytest.approx(2047 - 4096 / 360 * 90, abs=0.05)
    assert data["beta"]["motor_angle"] == "relative" and data["beta"]["id"] == 3
    assert data["gripper"]["id"] == 6 and data["gripper"]["raw_max"] == 3363
    assert "# the jaw" in path.read_text()
    assert registry.validate_backend(load_config(path)) == []


def test_import_rejects_a_malformed_file(tmp_path):
    (tmp_path / "bad.json").write_text(json.dumps({"shoulder_lift": {"id": 2}}))
    path = tmp_path / "arm.toml"
    path.write_text(FEETECH_FILE.format(port="/dev/null"), encoding="utf-8")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "armjog.cli.main",
            "calibrate",
            "--config",
            str(path),
            "--import-lerobot",
            str(tmp_path / "bad.json"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "shoulder_lift.range_min" in result.stderr


def test_a_step_after_moving_by_hand_starts_from_where_the_joint_is(tmp_path):
    """Torque off, moved by hand to 1000, then '+': the goal is 1010, not the old position
    plus a step (which would make the joint jump back)."""
    with FeetechPeer([2, 3], {2: 2048, 3: 1000}) as peer:
        path = tmp_path / "so101.toml"
        path.write_text(FEETECH_FILE.format(port=peer.path), encoding="utf-8")
        cli = Cli("--config", str(path), "--joint", "alpha", "--step", "10")
        cli.expect("]> ")
        cli.send("free")
        cli.expect("]> ")
        with peer.lock:
            peer.set_present(2, 1000)
        cli.send("+")
        cli.expect("]> ")
        assert peer.wait_for(lambda: peer.torque(2) == 1 and peer.goal(2) == 1010)
        assert 2058 not in peer.goal_history[2]
        cli.send("quit")
        assert cli.finish() == 1
