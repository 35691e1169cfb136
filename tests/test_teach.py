"""Teach and replay: a recorded jog becomes a program whose run retraces the recorded
tip path; keyframes become a program."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armjog.errors import InputError
from armjog.moves import Line, distance_to_path_m
from armjog.moves.program import parse_program
from armjog.moves.teach import TOLERANCE_M, program_from_keyframes, simplify
from armjog.moves.telemetry import TelemetryError, load_telemetry, parse_telemetry

ARMJOG = [sys.executable, "-m", "armjog.cli.main"]

#: A jog on the built-in desk arm: left, a rest, down, a diagonal (m/s, s).
COMMANDS = [
    {"t": 0.0, "vx": -0.05, "vy": 0.0},
    {"t": 2.0, "stop": True},
    {"t": 2.6, "vx": 0.0, "vy": -0.05},
    {"t": 4.6, "vx": 0.03, "vy": 0.03},
    {"t": 5.6, "vx": 0.04, "vy": -0.01},
    {"t": 6.6, "stop": True},
]


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*ARMJOG, *args], cwd=cwd, capture_output=True, text=True, timeout=60)


def _polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    segs = [Line(tuple(a), tuple(b)) for a, b in itertools.pairwise(polyline) if np.any(a != b)]
    return distance_to_path_m(segs, points)


def _moving(xy: np.ndarray) -> np.ndarray:
    """Points where the tip moved since the last tick (drop the rests)."""
    step = np.hypot(*np.diff(xy, axis=0).T)
    return xy[1:][step > 1e-7]


def test_a_replay_retraces_the_recorded_tip_path(tmp_path: Path) -> None:
    commands = tmp_path / "jog.jsonl"
    commands.write_text("".join(json.dumps(c) + "\n" for c in COMMANDS))
    rec = _run(
        "drive", "--clock", "sim", "--commands", str(commands), "--log", "rec.jsonl", cwd=tmp_path
    )
    assert rec.returncode == 0, rec.stderr
    taught = _run("teach", "rec.jsonl", "-o", "taught.program.toml", cwd=tmp_path)
    assert taught.returncode == 0, taught.stderr
    text = (tmp_path / "taught.program.toml").read_text()
    program = parse_program(text)
    kinds = [s.kind for s in program.steps]
    assert kinds[0] == "move_to" and "wait_s" in kinds
    replay = _run(
        "run",
        "taught.program.toml",
        "--backend",
        "sim",
        "--clock",
        "sim",
        "--log",
        "replay.jsonl",
        "--quiet",
        cwd=tmp_path,
    )
    assert replay.returncode == 0, replay.stderr
    recorded = load_telemetry(tmp_path / "rec.jsonl").xy
    replayed = load_telemetry(tmp_path / "replay.jsonl").xy
    there = _polyline_distance(_moving(recorded), replayed).max()
    back = _polyline_distance(_moving(replayed), recorded).max()
    print(f"replay: recorded→replayed {there * 1e3:.3f} mm, replayed→recorded {back * 1e3:.3f} mm")
    assert max(there, back) <= 2 * TOLERANCE_M
    # The rest became a wait of about its length.
    wait = next(s.value for s in program.steps if s.kind == "wait_s")
    assert wait == pytest.approx(0.6, abs=0.2)


def test_simplify_keeps_every_point_within_the_tolerance() -> None:
    rng = np.random.default_rng(2345)
    t = np.linspace(0, 3, 600)
    xy = np.stack([0.1 * np.cos(t) + 1e-4 * rng.standard_normal(600), 0.1 * np.sin(2 * t)], axis=-1)
    kept = simplify(xy, 5e-4)
    assert kept[0] == 0 and kept[-1] == len(xy) - 1
    assert 5 < len(kept) < 200
    assert _polyline_distance(xy, xy[kept]).max() <= 5e-4 + 1e-12


def test_keyframes_become_a_program() -> None:
    text = program_from_keyframes(
        [
            {"x": -0.1, "y": 0.25, "gripper": "open"},
            {"x": -0.1, "y": 0.15, "line": True, "wait_s": 0.5},
            {"x": -0.2, "y": 0.2, "gripper": "close", "label": "drop"},
        ],
        name="marked",
        speed_mps=0.1,
        gripper={"open_deg": 60.0, "closed_deg": 5.0},
    )
    prog = parse_program(text)
    assert prog.name == "marked" and prog.speed_mps == 0.1
    assert prog.gripper == {"open_deg": 60.0, "closed_deg": 5.0}
    assert [s.kind for s in prog.steps] == [
        "move_to",
        "gripper",
        "line_to",
        "wait_s",
        "move_to",
        "gripper",
    ]
    assert prog.steps[4].label == "drop"


@pytest.mark.parametrize(
    ("keyframe", "words"),
    [
        ({"x": 0.1}, "keyframe 0: y must be a finite number"),
        ({"x": 0.1, "y": float("nan")}, "finite"),
        ({"x": 0.1, "y": 0.2, "gripper": "shut"}, 'gripper must be "open" or "close"'),
        ({"x": 0.1, "y": 0.2, "speed": 3}, "unknown key(s) speed"),
    ],
)
def test_bad_keyframes_are_named(keyframe: dict, words: str) -> None:
    with pytest.raises(InputError) as info:
        program_from_keyframes([keyframe])
    assert words in str(info.value)


def test_telemetry_errors_name_the_line() -> None:
    good = json.dumps({"t": 0, "alpha": 1, "beta": 2, "x": 0.1, "y": 0.2})
    with pytest.raises(TelemetryError, match=r"log:2: key 'x' must be a finite number"):
        parse_telemetry([good, json.dumps({"t": 0, "alpha": 1, "beta": 2, "y": 0.2})], "log")
    with pytest.raises(TelemetryError, match=r"log:1: not JSON"):
        parse_telemetry(["{oops"], "log")
    with pytest.raises(TelemetryError, match="no telemetry records"):
        parse_telemetry(["", " "], "log")
