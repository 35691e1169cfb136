"""Seeded random families of jog histories, run through the real ``armjog drive``.

A history is a list of segments (a constant command, or a stop, for some seconds);
:func:`drive` writes it as a command file, runs ``armjog drive --clock sim`` on an arm
file with the simulated backend, and returns the telemetry, one dict per tick.
"""

from __future__ import annotations

import json
import math
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armjog.config import ArmConfig, load_config
from cli_support import armjog_command

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def planar_examples() -> list[Path]:
    """Every example arm file (the arms with the planar pair as their model)."""
    out = []
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.name.endswith(".program.toml"):
            continue
        cfg = load_config(path)
        if getattr(cfg, "kind", "planar") == "planar":
            out.append(path)
    return out


def spatial_examples() -> list[Path]:
    """Every example arm file with a cylindrical arm."""
    out = []
    for path in sorted(EXAMPLES.glob("*.toml")):
        if not path.name.endswith(".program.toml") and load_config(path).kind == "cylindrical":
            out.append(path)
    return out


@dataclass(frozen=True)
class Segment:
    """Hold (vx, vy[, vz]) m/s and ``pitch_dps`` deg/s — or stop, if ``stop`` — for
    ``seconds``."""

    vx: float
    vy: float
    seconds: float
    stop: bool = False
    #: A label the test looks the segment up by.
    tag: str = ""
    vz: float = 0.0
    pitch_dps: float = 0.0


def commands(segments: list[Segment]) -> tuple[str, list[tuple[float, float, Segment]]]:
    """The command file's text, and each segment's (start, end) time on the script."""
    lines, spans = [], []
    t = 0.0
    for seg in segments:
        if seg.stop:
            lines.append(json.dumps({"t": round(t, 6), "stop": True}))
        else:
            line = {"t": round(t, 6), "vx": seg.vx, "vy": seg.vy}
            if seg.vz or seg.pitch_dps:  # (a planar arm's lines as they always were)
                line.update(vz=seg.vz, pitch_dps=seg.pitch_dps)
            lines.append(json.dumps(line))
        spans.append((t, t + seg.seconds, seg))
        t = round(t + seg.seconds, 6)
    lines.append(json.dumps({"t": round(t, 6), "stop": True}))
    return "\n".join(lines) + "\n", spans


def drive(
    arm_file: Path, segments: list[Segment], tmp: Path, name: str = "run"
) -> tuple[list[dict], list[tuple[float, float, Segment]]]:
    """Run the history through ``armjog drive --clock sim --backend sim``."""
    text, spans = commands(segments)
    cmd_file = tmp / f"{name}.commands.jsonl"
    log = tmp / f"{name}.log.jsonl"
    cmd_file.write_text(text)
    r = subprocess.run(
        [
            *armjog_command(),
            "drive",
            "--config",
            str(arm_file),
            "--backend",
            "sim",
            "--clock",
            "sim",
            "--commands",
            str(cmd_file),
            "--log",
            str(log),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    ticks = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    return ticks, spans


def window(ticks: list[dict], t0: float, t1: float) -> list[dict]:
    """The ticks with t0 < t ≤ t1 (a segment applied at t0 acts from the next tick)."""
    return [k for k in ticks if t0 < k["t"] <= t1 + 1e-9]


def tip(tick: dict) -> np.ndarray:
    return np.array((tick["x"], tick["y"]))


def unit(angle: float) -> tuple[float, float]:
    return math.cos(angle), math.sin(angle)


def toward(cfg: ArmConfig, angle: float, speed: float) -> tuple[float, float]:
    """A command of ``speed`` (a share of the arm's tip speed limit) in direction angle."""
    ux, uy = unit(angle)
    v = speed * cfg.max_tip_speed
    return v * ux, v * uy


def braking_m(speed: float, accel: float, dt: float) -> float:
    """How far a reference at ``speed`` goes on after this tick braking at ``accel``:
    the speed drops by accel·Δt a tick, Σ (v − k·a·Δt)·Δt over the ticks it is > 0."""
    drop = accel * dt
    n = int(speed / drop) if drop > 0.0 else 0
    return sum((speed - k * drop) * dt for k in range(1, n + 1))


def landing_after_stop(
    start: np.ndarray, at_stop: np.ndarray, before_stop: np.ndarray, accel: float, dt: float
) -> np.ndarray | None:
    """Where the reference must come to rest after STOP when it cannot land on
    ``start`` (the exact integral of a zero-sum stream) moving only onward: ``start``
    nearer ahead along its motion at STOP (from ``before_stop`` to ``at_stop``, one
    tick) than its braking distance. Then it stops on its line of motion, braking from
    its speed. None when it can land on ``start``."""
    v = (at_stop - before_stop) / dt
    speed = float(np.linalg.norm(v))
    if speed == 0.0:
        return None
    u = v / speed
    braking = braking_m(speed, accel, dt)
    if float((start - at_stop) @ u) >= braking:
        return None
    return at_stop + u * braking
