"""Programs in space: [x, y, z] points on a cylindrical arm, [x, y] on a planar one, the
wrong form refused naming the step and the point; pitch_deg; refusals with where and
why; a 3D program through the real loop within the path bound."""

from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from armjog.config import default_config, load_config, parse_config, read_arm_file
from armjog.moves.program import ProgramError, StepPathError, parse_program, plan_program

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def so101():  # type: ignore[no-untyped-def]
    return load_config(EXAMPLES / "so101_feetech.toml")


def mearm():  # type: ignore[no-untyped-def]
    return load_config(EXAMPLES / "mearm_pca9685.toml")


def program(*steps: str) -> str:
    return "\n".join(f"[[step]]\n{textwrap.dedent(s).strip()}\n" for s in steps)


def test_a_2d_point_on_a_spatial_arm_is_refused_naming_it() -> None:
    text = program("move_to = [0.2, 0.0, 0.15]", "line_to = [0.2, 0.1]")
    with pytest.raises(ProgramError) as info:
        plan_program(parse_program(text, "p.toml"), so101())
    message = str(info.value)
    assert "p.toml:5: step 2: line_to: [0.2, 0.1] is a point [x, y]" in message
    assert "is a cylindrical arm" in message and "as [x, y, z] in m" in message


def test_a_3d_point_on_a_planar_arm_is_refused_naming_it() -> None:
    text = program("move_to = [-0.1, 0.2]", "arc = { via = [-0.15, 0.22, 0.0], to = [-0.2, 0.2] }")
    with pytest.raises(ProgramError) as info:
        plan_program(parse_program(text, "p.toml"), default_config())
    message = str(info.value)
    assert "step 2: arc.via: [-0.15, 0.22, 0.0] is a point [x, y, z]" in message
    assert "planar arm: give its points as [x, y]" in message


def test_pitch_on_an_arm_without_a_wrist_is_refused() -> None:
    text = program("move_to = [0.15, 0.0, 0.1]\npitch_deg = -30")
    with pytest.raises(StepPathError) as info:
        plan_program(parse_program(text, "p.toml"), mearm())
    assert "p.toml:3: step 1" in str(info.value) and "no wrist pitch joint" in str(info.value)


def test_pitch_deg_turns_the_tool_along_the_path_and_in_place() -> None:
    config = so101()
    text = program(
        "move_to = [0.22, 0.05, 0.15]\npitch_deg = -30",
        "move_to = [0.22, 0.05, 0.15]\npitch_deg = -10",  # in place
        "line_to = [0.24, 0.0, 0.12]",  # held
    )
    plan = plan_program(parse_program(text), config)
    moves = plan.plans()
    assert math.degrees(moves[0].end_point[3]) == pytest.approx(-30.0)
    assert moves[1].end_tip == pytest.approx((0.22, 0.05, 0.15))
    assert math.degrees(moves[1].end_point[3]) == pytest.approx(-10.0)
    pitches = [moves[2].point_at(t)[3] for t in np.linspace(0, moves[2].duration_s, 20)]
    assert np.allclose(np.degrees(pitches), -10.0)


@pytest.mark.parametrize(
    ("steps", "words"),
    [
        (["line_to = [0.5, 0.0, 0.235]"], "beyond the reach l1 + l2 = 0.251 m"),
        (["line_to = [0.3246, 0.0, 0.005]"], "below workspace.floor_m = 20.0 mm"),
        (
            ["move_to = [0.25, 0.0, 0.15]", "arc = { center = [0.0, 0.0, 0.15], sweep_deg = 120 }"],
            "shoulder_pan = 105.10° is above joints.shoulder_pan.max_deg = 105.00°",
        ),
        (
            ["move_to = [0.2, 0.0, 0.12]\npitch_deg = -45", "line_to = [0.03, 0.0, 0.12]"],
            "above joints.shoulder_lift.max_deg = 170.00°",
        ),
    ],
)
def test_unreachable_3d_paths_are_refused_with_where_and_why(steps: list[str], words: str) -> None:
    with pytest.raises(StepPathError) as info:
        plan_program(parse_program(program(*steps), "p.toml"), so101())
    message = str(info.value)
    assert words in message and "% along it" in message and "point (" in message, message
    last = program(*steps).splitlines().index(steps[-1].splitlines()[0]) + 1
    assert f"p.toml:{last}: step {len(steps)} (" in message


def test_the_keep_out_radius_is_kept_by_a_planned_line() -> None:
    data = read_arm_file(EXAMPLES / "so101_feetech.toml")
    data["workspace"]["keep_out_radius_m"] = 0.2
    config = parse_config(data, "so101 with a 0.2 m keep-out")
    text = program("line_to = [0.0, 0.25, 0.235]")  # passes 0.198 m from the yaw axis
    with pytest.raises(
        StepPathError, match=re.escape("inside workspace.keep_out_radius_m = 200.0 mm")
    ):
        plan_program(parse_program(text), config)
    plan_program(parse_program(text), so101())  # 0.06 m: fine


def test_an_arc_about_the_base_keeps_its_height_and_radius() -> None:
    config = so101()
    text = program(
        "move_to = [0.22, 0.0, 0.12]\npitch_deg = -45",
        "arc = { center = [0.0, 0.0, 0.12], to = [0.0, 0.22, 0.12] }",
    )
    plan = plan_program(parse_program(text), config)
    arc = plan.plans()[1]
    pts = np.array([arc.point_at(t)[:3] for t in np.linspace(0, arc.duration_s, 50)])
    assert np.allclose(pts[:, 2], 0.12) and np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 0.22)


def test_the_bin_to_bin_example_runs_within_the_path_bound(tmp_path: Path) -> None:
    """The 3D example program through the real ``armjog run`` on the SO-101: the tool
    within 0.1 % of the reach of the planned path on every tick, the pitch held at the
    planned -45° along the arc round the base, the part released in the second bin."""
    import json
    import subprocess
    import sys

    program = EXAMPLES / "bin_to_bin.program.toml"
    config = so101()
    log = tmp_path / "run.jsonl"
    r = subprocess.run(
        [sys.executable, "-m", "armjog.cli.main", "run", str(program), "--config",
         str(EXAMPLES / "so101_feetech.toml"), "--backend", "sim", "--clock", "sim",
         "--quiet", "--log", str(log)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    ticks = [json.loads(line) for line in log.read_text().splitlines()]
    tips = np.array([[k["x"], k["y"], k["z"]] for k in ticks])
    plan = plan_program(parse_program(program.read_text(), str(program)), config)
    poly = np.concatenate([p.polyline() for p in plan.plans()])
    error = float(np.max(_distance_to_polyline(tips, poly)))
    reach = config.l1 + config.l2
    print(f"bin to bin: path error {error / reach:.3g} of the reach ({error * 1e6:.3g} µm)")
    assert error <= 1e-3 * reach
    yaw = np.array([k["yaw"] for k in ticks])
    assert math.degrees(yaw[-1] - yaw[0]) == pytest.approx(90.0, abs=0.1)  # a quarter turn
    # Round the base (at 0.12 m up, 0.22 m out) the tool points 45° down all the way.
    arc = [
        k
        for k in ticks
        if abs(k["z"] - 0.12) < 1e-6 and abs(math.hypot(k["x"], k["y"]) - 0.22) < 1e-6
    ]
    assert len(arc) > 100
    assert all(abs(math.degrees(k["pitch"]) + 45.0) < 0.1 for k in arc)
    gripper = [k["joints"]["gripper"] for k in ticks]
    assert math.degrees(min(gripper)) == pytest.approx(5.0, abs=0.5)  # closed on the part
    assert math.degrees(gripper[-1]) == pytest.approx(60.0, abs=0.5)  # and let go


def _distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    a, b = poly[:-1], poly[1:]
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=1), 1e-30)
    out = np.empty(len(points))
    for k, p in enumerate(points):
        t = np.clip(np.sum((p - a) * ab, axis=1) / length2, 0.0, 1.0)
        out[k] = np.min(np.linalg.norm(p - (a + t[:, None] * ab), axis=1))
    return out


def test_a_point_reached_only_over_the_base_is_refused_not_jumped_to() -> None:
    """The PincherX's tool at pitch 135°: along the move_to's line the point leaves the
    reach from the front, and further on only the arm's plane turned half a turn
    (reaching over the base from behind) gets there. The joints would jump between the
    two (the run that was planned left the path by 0.18 m): refused, saying so."""
    config = load_config(EXAMPLES / "pincherx100_dynamixel.toml")
    text = program("move_to = [0.139, 0.1265, 0.3265]\npitch_deg = 135.46")
    with pytest.raises(StepPathError) as info:
        plan_program(parse_program(text, "p.toml"), config)
    message = str(info.value)
    assert "p.toml:2: step 1 (" in message, message
    assert "out of reach there from this side of the base" in message, message
