"""Teach and replay: a recorded jog becomes a program whose run retraces the recorded
tip path; keyframes become a program."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armjog import TwoLinkArm
from armjog.errors import InputError
from armjog.moves.program import parse_program
from armjog.moves.teach import TOLERANCE_M, program_from_keyframes, program_from_log, simplify
from armjog.moves.telemetry import TelemetryError, load_telemetry, parse_telemetry
from replay_support import moving, polyline_distance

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
    there = polyline_distance(moving(recorded), replayed).max()
    back = polyline_distance(moving(replayed), recorded).max()
    print(f"replay: recorded→replayed {there * 1e3:.3f} mm, replayed→recorded {back * 1e3:.3f} mm")
    assert max(there, back) <= 2 * TOLERANCE_M
    # The rest became a wait of about its length.
    wait = next(s.value for s in program.steps if s.kind == "wait_s")
    assert wait == pytest.approx(0.6, abs=0.2)


#: A pick on the SO-101 example: over the object, open, down, close, up (m/s, s, deg).
PICK = [
    {"t": 0.0, "vx": -0.04, "vy": 0.0},
    {"t": 1.0, "stop": True},
    {"t": 1.4, "joint": "gripper", "deg": 60},
    {"t": 2.6, "vx": 0.0, "vy": -0.03},
    {"t": 3.4, "stop": True},
    {"t": 3.8, "joint": "gripper", "deg": 8},
    {"t": 5.0, "vx": 0.0, "vy": 0.03},
    {"t": 5.8, "stop": True},
]


def test_a_recorded_pick_replays_with_its_gripper_actions(tmp_path: Path) -> None:
    so101 = str(Path(__file__).parents[1] / "examples" / "so101_planar_feetech.toml")
    arm = ("--config", so101, "--backend", "sim", "--clock", "sim")
    commands = tmp_path / "pick.jsonl"
    commands.write_text("".join(json.dumps(c) + "\n" for c in PICK))
    rec = _run("drive", *arm, "--commands", str(commands), "--log", "rec.jsonl", cwd=tmp_path)
    assert rec.returncode == 0, rec.stderr
    taught = _run("teach", "rec.jsonl", "--config", so101, "-o", "pick.program.toml", cwd=tmp_path)
    assert taught.returncode == 0, taught.stderr
    program = parse_program((tmp_path / "pick.program.toml").read_text())
    kinds = [(s.kind, s.value) if s.kind == "gripper" else s.kind for s in program.steps]
    assert [k for k in kinds if k != "wait_s"] == [
        "move_to",
        "line_to",
        ("gripper", "open"),
        "line_to",
        ("gripper", "close"),
        "line_to",
    ]
    assert program.gripper == {"joint": "gripper", "open_deg": 60.0, "closed_deg": 8.0}
    replay = _run(
        "run", "pick.program.toml", *arm, "--log", "replay.jsonl", "--quiet", cwd=tmp_path
    )
    assert replay.returncode == 0, replay.stderr
    recorded = load_telemetry(tmp_path / "rec.jsonl")
    replayed = load_telemetry(tmp_path / "replay.jsonl")
    there = polyline_distance(moving(recorded.xy), replayed.xy).max()
    back = polyline_distance(moving(replayed.xy), recorded.xy).max()
    assert max(there, back) <= 2 * TOLERANCE_M

    def grip_moves(log: Any) -> list[tuple[float, float, np.ndarray]]:
        """(angle before, angle after, tip where it started) of each gripper motion."""
        g = np.degrees(log.joints["gripper"])
        moving = np.flatnonzero(np.abs(np.diff(g)) > 1e-9)
        starts = [moving[0], *moving[1:][np.diff(moving) > 1]]
        ends = [*moving[:-1][np.diff(moving) > 1], moving[-1]]
        return [(g[s], g[e + 1], log.xy[s]) for s, e in zip(starts, ends, strict=True)]

    want, got = grip_moves(recorded), grip_moves(replayed)
    assert len(want) == len(got) == 2
    for (a0, a1, p), (b0, b1, q) in zip(want, got, strict=True):
        assert (b0, b1) == pytest.approx((a0, a1), abs=1e-6)
        assert np.hypot(*(p - q)) <= 2 * TOLERANCE_M  # at the same place on the path


def _records(n: int, **extra: Any) -> list[dict[str, Any]]:
    """Log records of the built-in desk arm turning alpha slowly (consistent tips)."""
    arm = TwoLinkArm(0.2, 0.15)
    out = []
    for i in range(n):
        a, b = 1.0 + 0.01 * i, 2.0
        x, y = arm.tip(a, b)
        out.append({"t": i * 0.01, "alpha": a, "beta": b, "x": x, "y": y, **extra})
    return out


def test_teach_notes_joints_a_program_cannot_set() -> None:
    records = _records(20)
    for i, r in enumerate(records):
        r["joints"] = {"wrist_flex": 0.01 * min(i, 5)}
    text = program_from_log(parse_telemetry([json.dumps(r) for r in records], "log"))
    assert "Joint wrist_flex moved during the recording" in text
    assert "[gripper]" not in text


def test_teach_refuses_a_log_of_another_arm() -> None:
    """Angles that do not give the logged tips on the arm: the wrong --config (or none
    for an SO-101 log) would make the elbow steps nonsense; say which file to pass."""
    records = _records(20)
    for r in records:
        r["x"] += 0.01
    with pytest.raises(InputError) as info:
        program_from_log(parse_telemetry([json.dumps(r) for r in records], "rec.jsonl"))
    message = str(info.value)
    assert "rec.jsonl: its joint angles do not give its tip positions on the built-in" in message
    assert "10 mm apart" in message and "--config FILE" in message


#: Up to the straight-arm pose (the start's elbow is clockwise of the base-to-tip line,
#: "down" for a tip right of the base), a little way along the reach, still right of the
#: base, then down: the jog controller leaves the straight pose on elbow_preference
#: ("up"), so the elbow ends on the other branch than it started on.
OVER_THE_TOP = [
    {"t": 0.0, "vx": 0.0, "vy": 0.1},
    {"t": 1.1, "vx": -0.1, "vy": 0.0},
    {"t": 1.25, "vx": 0.0, "vy": -0.1},
    {"t": 2.25, "stop": True},
]


def test_a_replay_ends_on_the_recorded_elbow_branch(tmp_path: Path) -> None:
    commands = tmp_path / "cross.jsonl"
    commands.write_text("".join(json.dumps(c) + "\n" for c in OVER_THE_TOP))
    rec = _run(
        "drive", "--clock", "sim", "--commands", str(commands), "--log", "rec.jsonl", cwd=tmp_path
    )
    assert rec.returncode == 0, rec.stderr
    taught = _run("teach", "rec.jsonl", "-o", "cross.program.toml", cwd=tmp_path)
    assert taught.returncode == 0, taught.stderr
    program = parse_program((tmp_path / "cross.program.toml").read_text())
    elbows = [s.options.get("elbow") for s in program.steps if s.kind == "move_to"]
    assert elbows[0] is not None and len(elbows) >= 2  # the start, and the change
    replay = _run(
        "run", "cross.program.toml", "--backend", "sim", "--clock", "sim",
        "--log", "replay.jsonl", "--quiet", cwd=tmp_path,
    )  # fmt: skip
    assert replay.returncode == 0, replay.stderr
    recorded = load_telemetry(tmp_path / "rec.jsonl")
    replayed = load_telemetry(tmp_path / "replay.jsonl")

    def branch(log: Any, k: int) -> float:
        return float(np.sign(np.sin(log["beta"][k] - log["alpha"][k])))  # absolute elbow

    assert branch(recorded, 0) != branch(recorded, -1)  # the recording did change branch
    assert branch(replayed, -1) == branch(recorded, -1)
    assert np.allclose(
        [replayed["alpha"][-1], replayed["beta"][-1]],
        [recorded["alpha"][-1], recorded["beta"][-1]],
        atol=1e-3,
    )  # the same pose, not only the same tip
    there = polyline_distance(moving(recorded.xy), replayed.xy).max()
    print(f"replay over the top: recorded→replayed {there * 1e3:.3f} mm")
    assert there <= 2 * TOLERANCE_M


def test_simplify_keeps_every_point_within_the_tolerance() -> None:
    rng = np.random.default_rng(2345)
    t = np.linspace(0, 3, 600)
    xy = np.stack([0.1 * np.cos(t) + 1e-4 * rng.standard_normal(600), 0.1 * np.sin(2 * t)], axis=-1)
    kept = simplify(xy, 5e-4)
    assert kept[0] == 0 and kept[-1] == len(xy) - 1
    assert 5 < len(kept) < 200
    assert polyline_distance(xy, xy[kept]).max() <= 5e-4 + 1e-12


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
    bad = json.dumps({"t": 0, "alpha": 1, "beta": 2, "x": 0.1, "y": 0.2, "joints": {"g": None}})
    with pytest.raises(TelemetryError, match=r"log:2: key 'joints' must be an object of joint"):
        parse_telemetry([good, bad], "log")


def test_the_elbow_side_is_worked_out_only_where_the_program_names_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At the start and after each change of branch: not at every record of the log."""
    from armjog.moves import teach

    commands = tmp_path / "cross.jsonl"
    commands.write_text("".join(json.dumps(c) + "\n" for c in OVER_THE_TOP))
    rec = _run(
        "drive", "--clock", "sim", "--commands", str(commands), "--log", "rec.jsonl", cwd=tmp_path
    )
    assert rec.returncode == 0, rec.stderr
    calls: list[Any] = []
    real = teach.elbow_side

    def counted(model: Any, q: Any) -> Any:
        calls.append(q)
        return real(model, q)

    monkeypatch.setattr(teach, "elbow_side", counted)
    log = load_telemetry(tmp_path / "rec.jsonl")
    program = parse_program(program_from_log(log))
    named = [s.options["elbow"] for s in program.steps if "elbow" in s.options]
    assert len(named) >= 2  # the start, and the change
    assert len(calls) == len(named) < len(log["alpha"]) / 10


@pytest.mark.parametrize(
    "arm_file",
    ["desk_arm", "dynamixel_arm", "desk_arm_firmata", "so101_planar_feetech", "mearm_pca9685"],
)
def test_a_mark_on_a_joint_stop_becomes_a_point_the_program_reaches(arm_file: str) -> None:
    """Marks at poses with joints on their stops (one or two at once), written with the
    arm file, plan from the start pose: each point is rounded where it stays allowed (to
    the µm it could land a hair past the stop, and the program was refused)."""
    import math
    import random

    from armjog.config import load_config
    from armjog.control.settings import jog_settings
    from armjog.moves.program import plan_program
    from armjog.moves.reach import allowed

    config = load_config(Path(__file__).resolve().parents[1] / "examples" / f"{arm_file}.toml")
    settings = jog_settings(config)
    model = settings.model
    rng = random.Random(f"marks-{arm_file}")
    marks = 0
    while marks < 20:
        q = []
        for name in model.joint_names:
            j = config.joints[name]
            q.append(rng.choice([j.min_rad, j.max_rad, rng.uniform(j.min_rad, j.max_rad)]))
        p = model.forward(np.array(q))
        if not allowed(settings, p):
            continue
        marks += 1
        mark: dict[str, Any] = {"x": float(p[0]), "y": float(p[1])}
        if config.spatial is not None:
            mark["z"] = float(p[2])
            if len(p) > 3:
                mark["pitch_deg"] = math.degrees(p[3])
        text = program_from_keyframes([mark], config=config)
        plan_program(parse_program(text), config)  # raises if refused
