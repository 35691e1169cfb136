"""Moves through the server, on a real uvicorn over loopback: previews, go-to, programs
(start, pause, resume, stop), keyframes, the driver-only rules, the bounds on requests,
and what stops a move (a jog, STOP, the driver leaving or going silent)."""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from websockets.sync.client import ClientConnection, connect

from armjog.errors import CommandError
from armjog.moves.program import parse_program
from armjog.server import moves as server_moves
from armjog.server import schema
from armjog.server.runner import BackgroundServer
from browser_support import (
    TIMEOUT_S,
    recv_until,
    running_server,
    tip,
    wait_at_rest,
    wait_until,
    ws_url,
)
from program_support import SHORT
from test_moves_support import GRIPPER_ARM, arm

TOKEN = "moves-test-token-0123456789ab"


@contextlib.contextmanager
def client(server: BackgroundServer, **kwargs: Any) -> Iterator[tuple[ClientConnection, str, str]]:
    """A socket, its key and its role."""
    with connect(
        ws_url(server), open_timeout=TIMEOUT_S, max_queue=None, close_timeout=5, **kwargs
    ) as ws:
        role = recv_until(ws, lambda m: m["type"] == "welcome")["role"]
        key = recv_until(ws, lambda m: m["type"] == "client_key")["key"]
        yield ws, key, role


@contextlib.contextmanager
def keep_alive(ws: ClientConnection) -> Iterator[None]:
    """Send "alive" four times a second, as the page does while a move runs."""
    done = threading.Event()

    def beat() -> None:
        while not done.wait(0.25):
            with contextlib.suppress(Exception):
                ws.send('{"type": "alive"}')

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def post(
    server: BackgroundServer, path: str, body: Any, key: str | None = None, **kwargs: Any
) -> httpx.Response:
    headers = kwargs.pop("headers", {})
    if key is not None:
        headers[schema.CLIENT_KEY_HEADER] = key
    return httpx.post(server.base + path, json=body, headers=headers, timeout=TIMEOUT_S, **kwargs)


def move_of(server: BackgroundServer) -> dict[str, Any]:
    return server.arm_server.moves.describe() or {}


def wait_move(server: BackgroundServer, *states: str) -> dict[str, Any]:
    return wait_until(
        lambda: (m := move_of(server)).get("state") in states and m,
        what=f"the move to be {' or '.join(states)}",
    )


def error_with(code: str) -> Any:
    return lambda m: m["type"] == "error" and m["code"] == code


# ---------------------------------------------------------------------- the schema
@pytest.mark.parametrize("kind", ["program_pause", "program_resume", "program_stop", "alive"])
def test_new_socket_messages_parse_and_are_listed(kind: str) -> None:
    message = schema.parse_client_message(json.dumps({"type": kind}))
    assert message.type == kind and kind in schema.MESSAGE_TYPES
    with pytest.raises(CommandError, match=rf"{kind}: unknown key 'now'"):
        schema.parse_client_message(json.dumps({"type": kind, "now": True}))


@pytest.mark.parametrize(
    ("model", "body", "match"),
    [
        (schema.TargetRequest, b"nope", r"not JSON"),
        (schema.TargetRequest, b"[1]", r"must be a JSON object with x, y, z, pitch_deg, speed_mps"),
        (schema.TargetRequest, b'{"x": 0.1}', r"missing 'y'"),
        (schema.TargetRequest, b'{"x": "a", "y": 0}', r"x must be a finite number, got 'a'"),
        (schema.TargetRequest, b'{"x": 1e999, "y": 0}', r"x must be a finite number"),
        (schema.TargetRequest, b'{"x": 0, "y": 0, "w": 1}', r"unknown key 'w'"),
        (schema.TargetRequest, b'{"x": 0, "y": 0, "z": "a"}', r"z must be a finite number"),
        (schema.TargetRequest, b'{"x": 0, "y": 0, "speed_mps": 0}', r"speed_mps: .*greater than 0"),
        (schema.ProgramRequest, b'{"text": 3}', r"text: .*valid string"),
        (schema.ProgramRequest, b'{"text": "", "source": "a\\nb"}', r"source: .*pattern"),
        (schema.KeyframesRequest, b'{"keyframes": []}', r"keyframes: .*at least 1"),
        (
            schema.KeyframesRequest,
            b'{"keyframes": [{"x": 0, "y": 0}, {"x": 0}]}',
            r"missing 'keyframes.1.y'",
        ),
        (
            schema.KeyframesRequest,
            b'{"keyframes": [{"x": 0, "y": 0, "gripper": "half"}]}',
            r"keyframes.0.gripper: .*'open' or 'close'",
        ),
        (
            schema.KeyframesRequest,
            b'{"keyframes": [{"x": 0, "y": 0, "wait_s": -1}]}',
            r"keyframes.0.wait_s: .*greater than or equal to 0",
        ),
    ],
)
def test_bodies_are_validated_with_messages_naming_the_field(
    model: type[Any], body: bytes, match: str
) -> None:
    with pytest.raises(CommandError, match=match):
        schema.parse_body(model, body)


def test_too_many_keyframes_are_refused_by_the_schema() -> None:
    frames = [{"x": 0.0, "y": 0.2}] * (schema.MAX_KEYFRAMES + 1)
    with pytest.raises(CommandError, match=rf"keyframes: too long: at most {schema.MAX_KEYFRAMES}"):
        schema.parse_body(schema.KeyframesRequest, json.dumps({"keyframes": frames}).encode())


# ---------------------------------------------------------------------- previews
def test_preview_target_draws_the_path_from_the_tip(server: BackgroundServer) -> None:
    r = post(server, "/api/target/preview", {"x": -0.1, "y": 0.2, "speed_mps": 0.1})
    assert r.status_code == 200
    out = r.json()
    assert out["ok"] and not out["routed"]
    assert out["start"] == [0.025, 0.3031] and out["path"][0] == [0.025, 0.3031]
    assert out["path"][-1] == [-0.1, 0.2] and out["end"] == [-0.1, 0.2]
    length = math.dist((0.025, 0.3031), (-0.1, 0.2))
    assert length / 0.1 < out["duration_s"] < length / 0.1 + 1.0  # cruise at 0.1 m/s
    assert out["peak_speed_mps"] <= 0.1 + 1e-9
    assert wait_at_rest(server)["x"] == pytest.approx(0.025)  # nothing moved


def test_preview_target_says_why_a_point_cannot_be_reached(server: BackgroundServer) -> None:
    out = post(server, "/api/target/preview", {"x": 0.2, "y": -0.02}).json()
    assert out["ok"] is False and "workspace.floor_m" in out["error"]
    assert out["where"].startswith("segment 1")
    # Far away: refused before planning (the planner samples every 0.2% of the reach).
    start = time.monotonic()
    out = post(server, "/api/target/preview", {"x": 1e6, "y": 0.2}).json()
    assert time.monotonic() - start < 5.0
    assert out["ok"] is False and "outside the arm's workspace" in out["error"]


def test_preview_program_lists_steps_with_lines_and_the_path(server: BackgroundServer) -> None:
    r = post(server, "/api/program/preview", {"text": SHORT, "source": "short.toml"})
    assert r.status_code == 200
    out = r.json()
    assert out["ok"] and out["name"] == "short"
    assert [(s["line"], s["kind"]) for s in out["steps"]] == [
        (5, "move_to"),
        (8, "line_to"),
        (12, "wait_s"),
    ]
    assert out["path"][0] == [0.025, 0.3031] and out["path"][-1] == [-0.1, 0.15]
    assert out["duration_s"] == pytest.approx(sum(s["duration_s"] for s in out["steps"]))


def test_preview_program_problems_have_lines_and_keys(server: BackgroundServer) -> None:
    text = '[program]\nspeed = 1\n[[step]]\nline_to = [0.1]\n[[step]]\nwait_s = "soon"\n'
    out = post(server, "/api/program/preview", {"text": text, "source": "bad.toml"}).json()
    assert out["ok"] is False and out["error"].startswith("bad.toml: 3 problems")
    assert [(p["line"], p["key"]) for p in out["problems"]] == [
        (2, "program.speed"),
        (4, "step 1: line_to"),
        (6, "step 2: wait_s"),
    ]
    # A step the arm cannot do: its line, and why.
    text = "[[step]]\nmove_to = [-0.2, 0.15]\n[[step]]\nline_to = [-0.2, -0.02]\n"
    out = post(server, "/api/program/preview", {"text": text}).json()
    assert out["ok"] is False
    (problem,) = out["problems"]
    assert problem["line"] == 4 and problem["key"].startswith("step 2 (line_to")
    assert "above joints.beta.max_deg" in problem["message"]
    syntax = post(server, "/api/program/preview", {"text": "[[step]\nwait_s = 1\n"}).json()
    assert syntax["ok"] is False and syntax["problems"][0]["line"] == 1


def test_programs_too_large_or_too_costly_to_plan_are_refused(server: BackgroundServer) -> None:
    big = "# " + "x" * schema.MAX_PROGRAM_BYTES + "\n[[step]]\nwait_s = 1\n"
    r = post(server, "/api/program/preview", {"text": big})
    assert r.status_code == 413
    assert f"the limit is {schema.MAX_PROGRAM_BYTES} bytes" in r.json()["error"]
    many = "[[step]]\nwait_s = 0\n" * (server_moves.MAX_PROGRAM_STEPS + 1)
    out = post(server, "/api/program/preview", {"text": many}).json()
    assert out["ok"] is False
    assert out["problems"][0]["line"] == 2 * server_moves.MAX_PROGRAM_STEPS + 1
    assert f"at most {server_moves.MAX_PROGRAM_STEPS} steps" in out["problems"][0]["message"]
    far = "[[step]]\nmove_to = [-0.1, 0.2]\n[[step]]\nline_to = [5.0, 0.1]\n"
    out = post(server, "/api/program/preview", {"text": far}).json()
    assert out["problems"] == [
        {
            "line": 4,
            "key": "step 2: line_to",
            "message": "(5, 0.1) m is outside the arm's workspace, which lies within "
            "x -0.35 to 0.35 m, y 0 to 0.35 m",
        }
    ]
    zigzag = ", ".join(f"[{0.2 if i % 2 else -0.2}, 0.2]" for i in range(300))
    start = time.monotonic()
    out = post(server, "/api/program/preview", {"text": f"[[step]]\nwaypoints = [{zigzag}]\n"})
    assert time.monotonic() - start < 5.0
    problem = out.json()["problems"][0]
    assert problem["line"] == 2 and "path is longer than 105 m" in problem["message"]


def test_bodies_beyond_the_limit_are_refused_before_they_are_read(
    server: BackgroundServer,
) -> None:
    r = httpx.post(
        server.base + "/api/program/preview",
        content=b"{" + b" " * (schema.MAX_BODY_BYTES + 10) + b"}",
        headers={"content-type": "application/json"},
        timeout=TIMEOUT_S,
    )
    assert r.status_code == 413 and "larger than the limit" in r.json()["error"]

    def chunks() -> Iterator[bytes]:  # no Content-Length: counted as it arrives
        for _ in range(schema.MAX_BODY_BYTES // 4096 + 2):
            yield b" " * 4096

    r = httpx.post(
        server.base + "/api/program/preview",
        content=chunks(),
        headers={"content-type": "application/json"},
        timeout=TIMEOUT_S,
    )
    assert r.status_code == 413
    r = post(server, "/api/target/preview", {"x": "left", "y": 0})
    assert r.status_code == 422
    assert r.json() == {
        "ok": False,
        "code": "invalid",
        "error": "x must be a finite number, got 'left'",
    }


# ---------------------------------------------------------------------- access
def test_move_requests_need_the_page_origin_and_json(server: BackgroundServer) -> None:
    evil = {"origin": "http://evil.example"}
    r = post(server, "/api/target/preview", {"x": -0.1, "y": 0.2}, headers=evil)
    assert r.status_code == 403 and "another origin" in r.text
    r = httpx.post(
        server.base + "/api/target/preview",
        content=b'{"x": -0.1, "y": 0.2}',
        headers={"content-type": "text/plain"},  # what a form on another site can send
        timeout=TIMEOUT_S,
    )
    assert r.status_code == 415 and "application/json" in r.text
    own = {"origin": server.base}
    assert post(server, "/api/target/preview", {"x": -0.1, "y": 0.2}, headers=own).json()["ok"]
    r = httpx.get(server.base + "/api/target/preview", timeout=TIMEOUT_S)
    assert r.status_code == 405


def test_off_loopback_move_requests_need_the_token() -> None:
    with running_server(host="127.0.0.2", token=TOKEN) as server:
        body = {"text": SHORT}
        r = post(server, "/api/program/preview", body)
        assert r.status_code == 401 and TOKEN not in r.text
        bearer = {"authorization": f"Bearer {TOKEN}"}
        assert post(server, "/api/program/preview", body, headers=bearer).json()["ok"]
        with client(server, additional_headers=bearer) as (ws, key, _):
            r = post(server, "/api/target/go", {"x": -0.1, "y": 0.2}, key)
            assert r.status_code == 401  # the key is no token
            with keep_alive(ws):
                r = post(server, "/api/target/go", {"x": -0.1, "y": 0.2}, key, headers=bearer)
                assert r.status_code == 200 and r.json()["ok"]
                wait_move(server, "finished")


# ---------------------------------------------------------------------- go to
def test_go_to_moves_the_tip_there_and_tells_every_client(server: BackgroundServer) -> None:
    with client(server) as (driver, key, role), client(server) as (viewer, viewer_key, _):
        assert role == "driver"
        r = post(server, "/api/target/go", {"x": -0.1, "y": 0.2})
        assert r.status_code == 403 and r.json()["code"] == "no_client"
        r = post(server, "/api/target/go", {"x": -0.1, "y": 0.2}, viewer_key)
        assert r.status_code == 403 and r.json()["code"] == "not_driver"
        assert wait_at_rest(server)["x"] == pytest.approx(0.025)
        with keep_alive(driver):
            r = post(server, "/api/target/go", {"x": -0.1, "y": 0.2, "speed_mps": 0.2}, key)
            assert r.status_code == 200
            out = r.json()
            assert out["ok"] and out["move"]["kind"] == "go_to"
            assert out["move"]["state"] == "running" and out["move"]["target"] == [-0.1, 0.2]
            assert out["path"][0] == [0.025, 0.3031] and out["path"][-1] == [-0.1, 0.2]
            for ws in (driver, viewer):
                notice = recv_until(ws, lambda m: m["type"] == "move")
                assert notice["move"]["id"] == out["move"]["id"] and notice["path"] == out["path"]
            state = recv_until(viewer, lambda m: m["type"] == "state" and m["move"] is not None)
            assert state["move"]["name"] == "go to (-100, 200) mm"
            done = wait_move(server, "finished")
            assert done["progress"] == 1.0 and done["reason"] is None
        assert math.dist(tip(server), (-0.1, 0.2)) < 1e-6
        assert wait_at_rest(server)["status"] == "stopped"
        assert httpx.get(server.base + "/api/state", timeout=TIMEOUT_S).json()["move"]["path"]


def test_go_to_refusals(server: BackgroundServer) -> None:
    with client(server) as (ws, key, _), keep_alive(ws):
        r = post(server, "/api/target/go", {"x": 0.2, "y": -0.02}, key)
        assert r.status_code == 422 and "workspace.floor_m" in r.json()["error"]
        r = post(server, "/api/target/go", {"x": 9.0, "y": 0.0}, key)
        assert r.status_code == 422 and "outside the arm's workspace" in r.json()["error"]
        assert post(server, "/api/target/go", {"x": -0.1, "y": 0.2, "speed_mps": 0.05}, key).json()[
            "ok"
        ]
        r = post(server, "/api/target/go", {"x": 0.1, "y": 0.2}, key)
        assert r.status_code == 409 and "go-to move is running: stop it first" in r.json()["error"]
        r = post(server, "/api/program/start", {"text": SHORT}, key)
        assert r.status_code == 409
        ws.send('{"type": "stop"}')
        assert wait_move(server, "cancelled")["reason"].startswith("STOP from 127.0.0.1")


def test_a_stop_that_arrives_while_planning_wins(
    server: BackgroundServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = server_moves.go_to

    def slow_go_to(loop: Any, x: float, y: float, **kwargs: Any) -> Any:
        server.arm_server.moves.note_command("STOP")  # as the event loop does for a stop
        time.sleep(0.05)
        return real(loop, x, y, **kwargs)

    monkeypatch.setattr(server_moves, "go_to", slow_go_to)
    with client(server) as (ws, key, _), keep_alive(ws):
        r = post(server, "/api/target/go", {"x": -0.1, "y": 0.2}, key)
        assert r.status_code == 409 and r.json()["code"] == "cancelled"
        rest = wait_at_rest(server)
        assert math.dist((rest["x"], rest["y"]), (0.025, 0.3031)) < 0.002
        assert not server.loop.moving_on_path


# ---------------------------------------------------------------------- programs
def test_program_runs_pauses_resumes_and_finishes(server: BackgroundServer) -> None:
    with client(server) as (ws, key, _), client(server) as (viewer, viewer_key, _), keep_alive(ws):
        r = post(server, "/api/program/start", {"text": SHORT}, viewer_key)
        assert r.status_code == 403
        ws.send('{"type": "program_pause"}')
        assert "no move in progress" in recv_until(ws, error_with("no_move"))["message"]
        r = post(server, "/api/program/start", {"text": SHORT, "source": "short.toml"}, key)
        assert r.status_code == 200
        out = r.json()
        assert out["move"]["kind"] == "program" and out["move"]["name"] == "short"
        assert out["move"]["steps"] == 3 and out["path"][-1] == [-0.1, 0.15]
        wait_until(lambda: move_of(server)["step"] == 2, what="the line_to step")
        viewer.send('{"type": "program_pause"}')  # viewers cannot
        recv_until(viewer, error_with("not_driver"))
        assert move_of(server)["state"] == "running"
        ws.send('{"type": "program_pause"}')
        paused = wait_move(server, "paused")
        assert 0.0 < paused["progress"] < 1.0
        wait_at_rest(server)
        here = tip(server)
        time.sleep(0.3)
        assert math.dist(tip(server), here) < 1e-9  # held on the path
        assert here[0] == pytest.approx(-0.1, abs=1e-6) and 0.15 < here[1] < 0.25
        state = recv_until(
            ws, lambda m: m["type"] == "state" and (m["move"] or {}).get("state") == "paused"
        )
        assert state["move"]["label"].startswith("line_to")
        ws.send('{"type": "program_resume"}')
        # running for the rest of the line and the 0.2 s wait; a poller kept off the CPU
        # that long sees it finished (which it only is if it resumed)
        wait_move(server, "running", "finished")
        done = wait_move(server, "finished")
        assert done["progress"] == 1.0
    assert math.dist(tip(server), (-0.1, 0.15)) < 1e-6


def test_program_stop_ends_it_on_its_path(server: BackgroundServer) -> None:
    with client(server) as (ws, key, _), keep_alive(ws):
        assert post(server, "/api/program/start", {"text": SHORT}, key).json()["ok"]
        wait_until(lambda: move_of(server)["step"] == 2, what="the line_to step")
        ws.send('{"type": "program_stop"}')
        stopped = wait_move(server, "stopped")
        assert stopped["reason"] == "stopped on its path" and stopped["progress"] < 1.0
        rest = wait_at_rest(server)
        assert rest["x"] == pytest.approx(-0.1, abs=1e-6)  # on the line x = -0.1
        assert not server.loop.moving_on_path
        ws.send('{"type": "program_resume"}')  # over: nothing to resume
        recv_until(ws, error_with("no_move"))


def test_program_start_refusals_carry_lines(server: BackgroundServer) -> None:
    with client(server) as (_ws, key, _):
        r = post(server, "/api/program/start", {"text": "[[step]]\nline_to = [0.1]\n"}, key)
        assert r.status_code == 422
        out = r.json()
        assert out["code"] == "invalid_program"
        assert out["problems"] == [
            {
                "line": 2,
                "key": "step 1: line_to",
                "message": "must be a point [x, y] in m (a planar arm) or [x, y, z] (a "
                "spatial arm), got [0.1]",
            }
        ]
        text = "[[step]]\nwait_s = 0\n[[step]]\nline_to = [0.0, -0.1]\n"
        r = post(server, "/api/program/start", {"text": text, "source": "dig.toml"}, key)
        assert r.status_code == 422 and r.json()["error"].startswith("dig.toml:4: step 2")
        assert not server.loop.moving_on_path


def test_a_jog_cancels_a_running_program(server: BackgroundServer) -> None:
    with client(server) as (ws, key, _), keep_alive(ws):
        assert post(server, "/api/program/start", {"text": SHORT}, key).json()["ok"]
        wait_move(server, "running")
        ws.send('{"type": "jog", "vx": 0.0, "vy": 0.0}')
        assert wait_move(server, "cancelled")["reason"] == "a jog"
        wait_at_rest(server)


def test_the_driver_leaving_stops_a_paused_program(server: BackgroundServer) -> None:
    with client(server) as (_viewer, _vk, _):
        pass  # the first client drove; it left, so the seat is free
    with client(server) as (ws, key, role):
        assert role == "driver"
        with keep_alive(ws):
            assert post(server, "/api/program/start", {"text": SHORT}, key).json()["ok"]
            ws.send('{"type": "program_pause"}')
            wait_move(server, "paused")
    # The socket closed while paused: the program must not wait there to be resumed.
    assert wait_move(server, "cancelled")["reason"] == "the driver disconnected"
    assert not server.loop.moving_on_path
    wait_at_rest(server)


def test_a_take_over_cancels_the_move(server: BackgroundServer) -> None:
    with client(server) as (ws, key, _), client(server) as (other, _ok, _):
        with keep_alive(ws):
            assert post(server, "/api/program/start", {"text": SHORT}, key).json()["ok"]
            wait_move(server, "running")
            other.send('{"type": "take_over"}')
            assert "took over" in wait_move(server, "cancelled")["reason"]
        r = post(server, "/api/program/start", {"text": SHORT}, key)
        assert r.status_code == 403 and r.json()["code"] == "not_driver"


def test_a_silent_driver_has_its_move_stopped(server: BackgroundServer) -> None:
    with client(server) as (ws, key, _):
        assert post(server, "/api/program/start", {"text": SHORT}, key).json()["ok"]
        ws.send('{"type": "program_pause"}')  # paused: no motion, but no watchdog either
        wait_move(server, "paused")
        error = recv_until(ws, error_with("move_stopped"))  # no alive for 2 s
        assert "send alive" in error["message"] and error["stopped"] is True
        assert wait_move(server, "cancelled")["reason"] == "the driver's page went silent"
        wait_at_rest(server)


# ---------------------------------------------------------------------- keyframes
def test_keyframes_become_a_program_that_runs(server: BackgroundServer) -> None:
    frames = [{"x": -0.1, "y": 0.2}, {"x": -0.1, "y": 0.25, "wait_s": 0.3, "label": "up"}]
    r = post(
        server,
        "/api/program/from_keyframes",
        {"keyframes": frames, "name": "my marks", "speed_mps": 0.2},
    )
    assert r.status_code == 200
    out = r.json()
    assert out["filename"] == "my_marks.program.toml"
    program = parse_program(out["text"])
    assert program.name == "my marks" and program.speed_mps == 0.2
    assert [s.kind for s in program.steps] == ["move_to", "move_to", "wait_s"]
    preview = post(server, "/api/program/preview", {"text": out["text"]}).json()
    assert preview["ok"] and preview["path"][-1] == [-0.1, 0.25]
    with client(server) as (ws, key, _), keep_alive(ws):
        assert post(server, "/api/program/start", {"text": out["text"]}, key).json()["ok"]
        wait_move(server, "finished")
    assert math.dist(tip(server), (-0.1, 0.25)) < 1e-6
    # A gripper step on an arm without a gripper: the program says so, with its line.
    text = post(
        server,
        "/api/program/from_keyframes",
        {"keyframes": [{"x": -0.1, "y": 0.2, "gripper": "open"}]},
    ).json()["text"]
    problem = post(server, "/api/program/preview", {"text": text}).json()["problems"][0]
    assert "no joint 'gripper'" in problem["message"] and problem["line"] > 0
    frames = [{"x": 0.0, "y": 0.2}] * (schema.MAX_KEYFRAMES + 1)
    r = post(server, "/api/program/from_keyframes", {"keyframes": frames})
    assert r.status_code == 422 and f"at most {schema.MAX_KEYFRAMES}" in r.json()["error"]


def test_state_describes_the_limits_for_the_page(server: BackgroundServer) -> None:
    state = httpx.get(server.base + "/api/state", timeout=TIMEOUT_S).json()
    assert state["move"] is None
    limits = state["server"]
    assert limits["max_program_bytes"] == schema.MAX_PROGRAM_BYTES
    assert limits["max_keyframes"] == schema.MAX_KEYFRAMES
    assert limits["client_key_header"] == schema.CLIENT_KEY_HEADER


def test_keyframes_with_gripper_actions_run_on_an_arm_with_a_gripper() -> None:
    with running_server(config=arm(GRIPPER_ARM)) as server:
        assert (
            "gripper"
            in httpx.get(server.base + "/api/state", timeout=TIMEOUT_S).json()["arm"]["joints"]
        )
        frames = [
            {"x": -0.1, "y": 0.2, "gripper": "open"},
            {"x": -0.1, "y": 0.25, "gripper": "close"},
        ]
        text = post(server, "/api/program/from_keyframes", {"keyframes": frames}).json()["text"]
        preview = post(server, "/api/program/preview", {"text": text}).json()
        assert preview["ok"]
        assert [s["kind"] for s in preview["steps"]] == ["move_to", "gripper"] * 2
        with client(server) as (ws, key, _), keep_alive(ws):
            assert post(server, "/api/program/start", {"text": text}, key).json()["ok"]
            wait_until(
                lambda: server.loop.telemetry["joints"]["gripper"] > math.radians(80),
                what="the gripper to open",
            )
            wait_move(server, "finished")
        assert server.loop.telemetry["joints"]["gripper"] == pytest.approx(0.0)  # closed
