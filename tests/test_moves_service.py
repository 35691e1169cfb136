"""The server-independent pieces for the web page: previews as JSON, go-to and programs
started on a loop, keyframes written as a program."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from armjog.errors import InputError, PathError
from armjog.moves.program import ProgramError
from armjog.moves.service import (
    go_to,
    keyframes_to_program,
    preview_program,
    preview_target,
    start_program,
)
from test_moves_support import desk, follow, new_loop

SQUARE = (Path(__file__).resolve().parent.parent / "examples" / "square.program.toml").read_text()


def test_preview_target_is_json_with_the_path() -> None:
    out = preview_target(desk(), None, -0.1, 0.2)
    json.dumps(out)
    assert out["ok"] and not out["routed"] and out["duration_s"] > 0
    assert out["path"][0] == [0.025, 0.3031] and out["path"][-1] == [-0.1, 0.2]
    assert len(out["path"]) <= 200


def test_preview_target_refusal_says_why() -> None:
    out = preview_target(desk(), None, 0.0, -0.2)
    json.dumps(out)
    assert not out["ok"]
    assert "workspace.floor_m" in out["error"] and out["where"].startswith("segment 1")
    assert preview_target(desk(), None, float("nan"), 0.1)["ok"] is False


def test_preview_program_lists_steps_with_lines_and_paths() -> None:
    out = preview_program(desk(), SQUARE, source="square")
    json.dumps(out)
    assert out["ok"] and out["name"] == "square and circle"
    assert [s["line"] for s in out["steps"]] == [17, 20, 28, 31, 35, 38]
    assert out["steps"][2]["kind"] == "wait_s" and out["steps"][2]["at"] == [0.145, 0.295]
    assert len(out["steps"][1]["path"]) > 10
    assert out["duration_s"] == pytest.approx(sum(s["duration_s"] for s in out["steps"]))


def test_preview_program_problems_have_lines() -> None:
    out = preview_program(desk(), "[[step]]\nline_to = [0.1]\n")
    json.dumps(out)
    assert out["ok"] is False
    assert out["problems"] == [
        {
            "line": 2,
            "key": "step 1: line_to",
            "message": "must be a point [x, y] in m (a planar arm) or [x, y, z] (a spatial "
            "arm), got [0.1]",
        }
    ]


def test_go_to_moves_there_and_refuses_while_moving() -> None:
    loop = new_loop(desk())
    traj = go_to(loop, -0.1, 0.2)
    loop.clock.sleep()
    loop.tick()
    with pytest.raises(PathError, match="the arm is moving"):
        go_to(loop, 0.0, 0.2)
    run = follow(loop, traj)
    assert run.tip[-1] == pytest.approx((-0.1, 0.2), abs=1e-9)
    assert traj.status()["finished"] is True


def test_start_program_pause_resume_and_status() -> None:
    loop = new_loop(desk())
    timeline = start_program(loop, SQUARE)
    for _ in range(300):
        loop.clock.sleep()
        loop.tick()
    timeline.pause()
    for _ in range(400):
        loop.clock.sleep()
        loop.tick()
    state = timeline.status()
    json.dumps(state)
    assert state["paused"] and state["speed_factor"] == 0.0 and 0 < state["progress"] < 1
    assert loop.moving_on_path  # paused, not ended
    timeline.resume()
    follow(loop, timeline)
    assert timeline.finished and loop.at_rest()


def test_start_program_raises_program_errors() -> None:
    loop = new_loop(desk())
    with pytest.raises(ProgramError, match=r"program:2: step 1: wait_s"):
        start_program(loop, "[[step]]\nwait_s = 'soon'\n")


def test_keyframes_to_program_round_trips() -> None:
    text = keyframes_to_program([{"x": -0.1, "y": 0.2}, {"x": -0.15, "y": 0.25, "wait_s": 1}])
    out = preview_program(desk(), text)
    assert out["ok"] and [s["kind"] for s in out["steps"]] == ["move_to", "move_to", "wait_s"]
    with pytest.raises(InputError, match="keyframe 1"):
        keyframes_to_program([{"x": 0.1, "y": 0.2}, {"x": "a", "y": 0}])
