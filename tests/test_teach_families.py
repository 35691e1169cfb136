"""Teach from random jogs near the limits, on every example arm: what ``armjog teach``
writes, ``armjog run`` accepts and replays along the recording.

Each history is a seeded random stream of commands (any direction, up to the arm's top
speed, held long enough to run into the stops, the reach and the floor and slide along
them, with stops between) through the real ``armjog drive``; its log goes through the
real ``armjog teach`` and the program through ``armjog run --check`` and a replay on the
simulated arm, which retraces the recorded tip path within twice teach's tolerance.
Before teach planned what it writes, half of such programs were refused (a chord of the
simplified path across a joint stop, a point rounded a µm past one).
"""

from __future__ import annotations

import math
import random
import subprocess
from pathlib import Path

import numpy as np
import pytest

from armjog.config import load_config
from armjog.moves.teach import TOLERANCE_M
from armjog.moves.telemetry import load_telemetry
from cli_support import armjog_command
from family_support import Segment, commands, planar_examples, spatial_examples
from replay_support import moving, polyline_distance

ARMS = planar_examples() + spatial_examples()

#: Histories per arm.
HISTORIES = 2


def _history(rng: random.Random, max_speed: float, spatial: bool, wrist: bool) -> list[Segment]:
    segments = []
    for _ in range(8):
        if rng.random() < 0.3:
            segments.append(Segment(0.0, 0.0, rng.uniform(0.3, 1.0), stop=True))
            continue
        speed = rng.uniform(0.02, max_speed)
        seconds = rng.uniform(0.3, 2.0)
        if spatial:
            v = np.array([rng.gauss(0.0, 1.0) for _ in range(3)])
            v *= speed / float(np.linalg.norm(v))
            pitch = rng.choice([0.0, 0.0, 20.0, -20.0]) if wrist else 0.0
            segments.append(Segment(v[0], v[1], seconds, vz=v[2], pitch_dps=pitch))
        else:
            a = rng.uniform(0.0, 2.0 * math.pi)
            segments.append(Segment(speed * math.cos(a), speed * math.sin(a), seconds))
    return segments


def _armjog(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*armjog_command(), *args], cwd=cwd, capture_output=True, text=True, timeout=600
    )


@pytest.mark.families
@pytest.mark.parametrize("arm_file", ARMS, ids=[a.stem for a in ARMS])
def test_what_teach_writes_run_accepts_and_replays(arm_file: Path, tmp_path: Path) -> None:
    config = load_config(arm_file)
    spatial = config.spatial is not None
    wrist = spatial and config.spatial.tool == "wrist"  # type: ignore[union-attr]
    arm = str(arm_file)
    for k in range(HISTORIES):
        rng = random.Random(f"teach-{arm_file.name}-{k}")
        text, _ = commands(_history(rng, config.max_tip_speed, spatial, wrist))
        (tmp_path / f"{k}.jsonl").write_text(text)
        rec = _armjog(
            "drive", "--config", arm, "--backend", "sim", "--clock", "sim",
            "--commands", f"{k}.jsonl", "--log", f"{k}.rec.jsonl", cwd=tmp_path,
        )  # fmt: skip
        assert rec.returncode == 0, rec.stderr
        taught = _armjog(
            "teach", f"{k}.rec.jsonl", "--config", arm, "-o", f"{k}.program.toml", cwd=tmp_path
        )
        assert taught.returncode == 0, (k, taught.stderr)
        check = _armjog("run", f"{k}.program.toml", "--config", arm, "--check", cwd=tmp_path)
        assert check.returncode == 0, (k, check.stderr)
        replay = _armjog(
            "run", f"{k}.program.toml", "--config", arm, "--backend", "sim", "--clock", "sim",
            "--log", f"{k}.replay.jsonl", "--quiet", cwd=tmp_path,
        )  # fmt: skip
        assert replay.returncode == 0, (k, replay.stderr)
        recorded = load_telemetry(tmp_path / f"{k}.rec.jsonl")
        replayed = load_telemetry(tmp_path / f"{k}.replay.jsonl")
        a, b = (log.xyz if spatial else log.xy for log in (recorded, replayed))
        there = float(polyline_distance(moving(a), b).max())
        back = float(polyline_distance(moving(b), a).max())
        print(
            f"{arm_file.stem} {k}: recorded→replayed {there * 1e3:.3f} mm, back {back * 1e3:.3f} mm"
        )
        assert max(there, back) <= 2 * TOLERANCE_M, (k, there, back)
