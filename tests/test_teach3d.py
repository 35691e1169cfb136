"""Teach on a spatial arm: a jog of the whole SO-101 in x, y, z (and the tool's pitch)
through the real ``armjog drive`` becomes a program of [x, y, z] points whose run
through the real ``armjog run`` retraces the recorded tool path within 0.5 mm."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armjog.moves.program import parse_program
from armjog.moves.telemetry import load_telemetry
from replay_support import moving, polyline_distance

ARMJOG = [sys.executable, "-m", "armjog.cli.main"]
SO101 = Path(__file__).resolve().parents[1] / "examples" / "so101_feetech.toml"

#: A jog of the tool point: out and left, a rest, down, round, up with the pitch turning
#: (m/s, deg/s), a rest, the gripper closed, back.
COMMANDS = [
    {"t": 0.0, "vx": -0.03, "vy": 0.04, "vz": 0.0},
    {"t": 1.5, "stop": True},
    {"t": 2.2, "vx": 0.0, "vy": 0.0, "vz": -0.04},
    {"t": 3.4, "vx": 0.03, "vy": 0.02, "vz": 0.01},
    {"t": 4.6, "vx": 0.0, "vy": -0.03, "vz": 0.03, "pitch_dps": -15.0},
    {"t": 6.0, "stop": True},
    {"t": 6.5, "joint": "gripper", "deg": 40.0},
    {"t": 7.5, "vx": 0.02, "vy": -0.03, "vz": -0.02},
    {"t": 9.0, "stop": True},
]


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*ARMJOG, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_a_replay_retraces_a_3d_jog(tmp_path: Path) -> None:
    commands = tmp_path / "jog.jsonl"
    commands.write_text("".join(json.dumps(c) + "\n" for c in COMMANDS))
    config = ["--config", str(SO101)]
    rec = _run(
        "drive", *config, "--backend", "sim", "--clock", "sim", "--commands", str(commands),
        "--log", "rec.jsonl", cwd=tmp_path,
    )  # fmt: skip
    assert rec.returncode == 0, rec.stderr
    taught = _run("teach", "rec.jsonl", *config, "-o", "taught.program.toml", cwd=tmp_path)
    assert taught.returncode == 0, taught.stderr
    text = (tmp_path / "taught.program.toml").read_text()
    program = parse_program(text)
    assert all(len(s.value) == 3 for s in program.steps if s.kind in ("move_to", "line_to"))
    assert any("pitch_deg" in s.options for s in program.steps[1:])  # the pitch turned
    assert any(s.kind == "gripper" for s in program.steps)
    replay = _run(
        "run", "taught.program.toml", *config, "--backend", "sim", "--clock", "sim",
        "--log", "replay.jsonl", "--quiet", cwd=tmp_path,
    )  # fmt: skip
    assert replay.returncode == 0, replay.stderr
    recorded = load_telemetry(tmp_path / "rec.jsonl")
    replayed = load_telemetry(tmp_path / "replay.jsonl")
    there = polyline_distance(moving(recorded.xyz), replayed.xyz).max()
    back = polyline_distance(moving(replayed.xyz), recorded.xyz).max()
    print(f"replay within {there * 1000:.3f} mm of the recording, recording {back * 1000:.3f} mm")
    assert there <= 0.5e-3 and back <= 0.5e-3
    # the pitch, where the recording held it, is held on the replay too
    assert np.degrees(np.ptp(replayed["pitch"][:50])) < 0.1
    assert replayed.joints["gripper"][-1] == pytest.approx(recorded.joints["gripper"][-1])


def test_a_log_of_another_kind_of_arm_is_refused_naming_it(tmp_path: Path) -> None:
    commands = tmp_path / "jog.jsonl"
    commands.write_text(json.dumps({"t": 0.0, "vx": 0.02, "vy": 0.0}) + "\n")
    rec = _run(
        "drive", "--clock", "sim", "--commands", str(commands), "--log", "rec.jsonl", cwd=tmp_path
    )
    assert rec.returncode == 0, rec.stderr
    taught = _run("teach", "rec.jsonl", "--config", str(SO101), cwd=tmp_path)
    assert taught.returncode == 2
    assert "shoulder_pan" in taught.stderr and "Traceback" not in taught.stderr
