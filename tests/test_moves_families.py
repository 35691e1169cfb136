"""Seeded random programs through the real ``armjog run --clock sim`` on every example
arm, planar and cylindrical: each is either refused before anything moves, with the
step's line and the limit (by its config key) or the reach named, or it runs with the
tip within 0.1 % of the reach of the planned path on every tick, no position limit of
the controller's (nor its braking) holding it back on any tick, ends where it was
planned to, and holds every joint range, the floor, the box and the keep-out radius on
every tick (checked from the arm file's numbers, not through the planner's code)."""

from __future__ import annotations

import json
import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from armjog.config import ArmConfig, load_config
from armjog.moves.program import load_program, plan_program
from cli_support import armjog_command
from family_support import EXAMPLES

pytestmark = pytest.mark.families

ARMS = sorted(p for p in EXAMPLES.glob("*.toml") if not p.name.endswith(".program.toml"))

#: Programs per arm.
PROGRAMS = 4

#: The keys a refusal may name (the limits' config keys, the reach, the singular pose).
REFUSAL = re.compile(
    r"joints\.\w+\.(?:min|max)_deg|arm\.link_angle_(?:min|max)_deg|workspace\.floor_m"
    r"|workspace\.box|workspace\.keep_out_radius_m|beyond the reach|inside the inner reach"
    r"|singular pose|zero speed|this side of the base"
)


#: The keys of the limits on motion alone (joint rates and accelerations).
MOTION_KEY = re.compile(r"\.max_(?:rate_dps|accel_dps2)$")


def _model_joints(cfg: ArmConfig) -> tuple[str, ...]:
    return cfg.spatial.model_joints if cfg.spatial is not None else ("alpha", "beta")


def _task_of(cfg: ArmConfig, q: np.ndarray) -> np.ndarray:
    from armjog.control.settings import jog_settings

    return np.asarray(jog_settings(cfg).model.forward(q))


def _random_pose(
    cfg: ArmConfig, rng: np.random.Generator, near: np.ndarray | None, spread: float
) -> tuple[np.ndarray, list[float], float | None]:
    """A random pose within the joint ranges (near ``near``, by ``spread`` rad, or
    anywhere), its tip point and its tool pitch (deg, an arm with a wrist), rounded:
    most paths to it can be followed, some cannot."""
    names = _model_joints(cfg)
    lo = np.array([cfg.joints[n].min_rad for n in names]) + 0.05
    hi = np.array([cfg.joints[n].max_rad for n in names]) - 0.05
    for _ in range(500):
        if near is None:
            q = rng.uniform(lo, hi)
        else:
            q = np.clip(near + rng.normal(scale=spread, size=len(names)), lo, hi)
        p = _task_of(cfg, q)
        tip = p[:3] if cfg.spatial is not None else p[:2]
        if cfg.floor is not None and tip[-1] < cfg.floor + 0.005:
            continue
        if cfg.box is not None and not (
            cfg.box.x_min < tip[0] < cfg.box.x_max and cfg.box.y_min < tip[1] < cfg.box.y_max
        ):
            continue
        r = math.hypot(tip[0], tip[1])
        if cfg.keep_out_radius is not None and r < cfg.keep_out_radius + 0.01:
            continue
        pitch = round(math.degrees(math.remainder(p[3], 2 * math.pi)), 2) if len(p) > 3 else None
        return q, [round(float(v), 4) for v in tip], pitch
    raise AssertionError("no random pose within the limits")


def _program(cfg: ArmConfig, rng: np.random.Generator) -> str:
    """A move_to a random pose's tip, then a few lines, three-point arcs and waypoints
    to nearby poses' tips."""
    lines = ["[program]", f"speed_mps = {round(0.6 * cfg.max_tip_speed, 3)}", ""]
    q, point, pitch = _random_pose(cfg, rng, None, 0.0)
    lines += ["[[step]]", f"move_to = {point}"]
    if pitch is not None:
        lines.append(f"pitch_deg = {pitch}")
    for _ in range(int(rng.integers(2, 5))):
        kind = rng.choice(["line_to", "arc", "waypoints"])
        q_a, a, pitch = _random_pose(cfg, rng, q, 0.25)
        lines += ["", "[[step]]"]
        if kind == "line_to":
            lines.append(f"line_to = {a}")
            q = q_a
        else:
            q, b, pitch = _random_pose(cfg, rng, q_a, 0.25)
            if kind == "arc":
                lines.append(f"arc = {{ via = {a}, to = {b} }}")
            else:
                lines += [f"waypoints = [{a}, {b}]", f"corner_m = {round(0.02 * cfg.l1, 4)}"]
        if pitch is not None:  # the end pose's pitch, turned to along the way
            lines.append(f"pitch_deg = {pitch}")
        lines.append('route = "joint"' if rng.random() < 0.5 else 'route = "cartesian"')
    return "\n".join(lines) + "\n"


def _distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    a, b = poly[:-1], poly[1:]
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=1), 1e-30)
    out = np.empty(len(points))
    for k, p in enumerate(points):
        t = np.clip(np.sum((p - a) * ab, axis=1) / length2, 0.0, 1.0)
        out[k] = np.min(np.linalg.norm(p - (a + t[:, None] * ab), axis=1))
    return out


def _check_limits(cfg: ArmConfig, ticks: list[dict]) -> None:
    """Every joint range, the floor, the box and the keep-out on every tick, from the
    arm file's numbers."""
    names = _model_joints(cfg)
    tol = 1e-9
    for k in ticks:
        joints = k.get("joints") or {}
        for name in names:
            angle = joints.get(name, k.get(name))
            if angle is None:  # the planar pair's own keys
                angle = k["alpha"] if name == names[0] else k["beta"]
            j = cfg.joints[name]
            assert j.min_rad - tol <= angle <= j.max_rad + tol, (k["t"], name, angle)
        up = k["z"] if cfg.spatial is not None else k["y"]
        if cfg.floor is not None:
            assert up >= cfg.floor - tol, (k["t"], "floor", up)
        b = cfg.box
        if b is not None:
            assert (
                b.x_min - tol <= k["x"] <= b.x_max + tol
                and b.y_min - tol <= k["y"] <= b.y_max + tol
            )
            if cfg.spatial is not None and b.z_min is not None and b.z_max is not None:
                assert b.z_min - tol <= k["z"] <= b.z_max + tol
        if cfg.keep_out_radius is not None:
            assert math.hypot(k["x"], k["y"]) >= cfg.keep_out_radius - 1e-7, (k["t"], "keep-out")


@pytest.mark.parametrize("arm_file", ARMS, ids=lambda p: p.stem)
def test_random_programs_run_on_their_path_or_are_refused_with_a_reason(
    arm_file: Path, tmp_path: Path
) -> None:
    cfg = load_config(arm_file)
    rng = np.random.default_rng(sum(arm_file.stem.encode()))
    reach = cfg.l1 + cfg.l2
    ran = refused = 0
    worst = 0.0
    for i in range(PROGRAMS):
        prog = tmp_path / f"p{i}.program.toml"
        prog.write_text(_program(cfg, rng))
        log = tmp_path / f"p{i}.jsonl"
        r = subprocess.run(
            [
                *armjog_command(),
                "run",
                str(prog),
                "--config",
                str(arm_file),
                "--backend",
                "sim",
                "--clock",
                "sim",
                "--quiet",
                "--log",
                str(log),
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        if r.returncode != 0:
            # Refused before moving: the line of the step and the reason, no traceback.
            assert r.returncode == 2, r.stderr
            assert "Traceback" not in r.stderr
            assert re.search(rf"{re.escape(str(prog))}:\d+: step \d+", r.stderr), r.stderr
            assert REFUSAL.search(r.stderr), r.stderr
            assert not log.exists() or not log.read_text().strip()
            refused += 1
            continue
        ran += 1
        plan = plan_program(load_program(prog), cfg)
        ticks = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
        keys = ("x", "y", "z") if cfg.spatial is not None else ("x", "y")
        tips = np.array([[k[c] for c in keys] for k in ticks])
        poly = np.concatenate([p.polyline() for p in plan.plans()])
        error = _distance_to_polyline(tips, poly)
        assert error.max() <= 1e-3 * reach, (prog.read_text(), float(error.max()))
        # Planned within every position limit and its braking speed: none holds a tick
        # back (the rates' and accelerations' rows may clip a tick at a sharp corner).
        held = [
            (k["t"], k["limits"])
            for k in ticks
            if any(not MOTION_KEY.search(key) for key in k.get("limits") or ())
        ]
        assert not held, (prog.read_text(), held[:3])
        worst = max(worst, float(error.max()) / reach)
        end = plan.plans()[-1].end_tip
        assert np.linalg.norm(tips[-1] - np.asarray(end)) <= 1e-6 * reach
        _check_limits(cfg, ticks)
        if cfg.spatial is not None and cfg.spatial.tool == "wrist":
            pitch = np.array([k["pitch"] for k in ticks])
            assert np.all(np.isfinite(pitch))
    print(
        f"{arm_file.stem}: {ran} ran (path error up to {worst:.3g} of the reach), {refused} refused"
    )
    assert ran + refused == PROGRAMS
