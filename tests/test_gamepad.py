"""The gamepad: the layout's state machine on its own (no SDL), the ``[gamepad]`` table's
checks, and ``armjog drive --gamepad`` end to end on a virtual SDL pad (sdl_virtual.py)
driving the simulated arm on the real clock.

The end-to-end test runs armjog's main in this process (SDL's virtual pads exist in the
process that made them); it ends the drive as Ctrl-C would, with SIGINT.
"""

from __future__ import annotations

import json
import math
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armjog.cli import gamepad_cmd
from armjog.cli.gamepad_cmd import describe
from armjog.cli.main import main
from armjog.config import DEFAULT_CONFIG_TOML
from armjog.control.loop import JogLoop
from armjog.input.gamepad import (
    KEYS,
    Layout,
    Snapshot,
    Teleop,
    check_table,
    read_layout,
    shape,
    unused_keys,
)

REST = (0.0, 0.0, -1.0, 0.0, 0.0, -1.0)  # sticks centred, triggers (2, 5) released
NO_BUTTONS = (False,) * 11


def snap(axes: tuple[float, ...] = REST, pressed: tuple[int, ...] = (), hat_y: int = 0) -> Snapshot:
    buttons = tuple(i in pressed for i in range(11))
    return Snapshot(axes, buttons, ((0, hat_y),))


def with_axis(axis: int, value: float, axes: tuple[float, ...] = REST) -> tuple[float, ...]:
    out = list(axes)
    out[axis] = value
    return tuple(out)


def started(teleop: Teleop) -> Teleop:
    assert teleop.update(snap()) == []  # centred: unlatched, nothing to do
    assert not teleop.latched
    return teleop


# ------------------------------------------------------------------ the state machine
def test_nothing_moves_without_enable_and_letting_go_stops() -> None:
    t = started(Teleop(Layout(), max_tip_speed_mps=0.25))
    right = with_axis(0, 1.0)
    assert t.update(snap(right)) == []  # stick pushed, enable not held
    (jog,) = t.update(snap(right, pressed=(4,)))
    assert jog.kind == "jog" and jog.vx == pytest.approx(0.125) and jog.vy == 0.0
    (stop,) = t.update(snap(right))  # enable let go with the stick still pushed
    assert stop.kind == "stop"
    assert t.update(snap(right)) == []


def test_stick_directions_speeds_deadzone_and_turbo() -> None:
    t = started(Teleop(Layout(deadzone=0.2), max_tip_speed_mps=0.2))
    (up,) = t.update(snap(with_axis(1, -1.0), pressed=(4,)))  # SDL: pushed up is negative
    assert (up.vx, up.vy) == (0.0, pytest.approx(0.1))
    assert t.update(snap(with_axis(1, 0.15), pressed=(4,)))[0].kind == "stop"  # in deadzone
    (half,) = t.update(snap(with_axis(0, -0.6), pressed=(4,)))
    assert half.vx == pytest.approx(-0.5 * 0.1)  # (0.6 - 0.2) / (1 - 0.2) of the speed
    (corner,) = t.update(snap(with_axis(1, 1.0, with_axis(0, 1.0)), pressed=(5,)))  # turbo
    assert math.hypot(corner.vx, corner.vy) == pytest.approx(0.2)  # no faster than an edge
    assert corner.vx > 0 and corner.vy < 0


def test_stop_latches_until_released_with_the_sticks_at_rest() -> None:
    t = started(Teleop(Layout(), max_tip_speed_mps=0.25))
    right = with_axis(0, 1.0)
    t.update(snap(right, pressed=(4,)))
    (stop,) = t.update(snap(right, pressed=(4, 1)))
    assert stop.kind == "stop" and "latched" in stop.note
    assert t.update(snap(right, pressed=(4, 1))) == []  # held: said once
    assert t.update(snap(right, pressed=(4,))) == []  # released, stick still pushed
    assert t.latched
    (released,) = t.update(snap(pressed=(4,)))  # centred: unlatched
    assert released.kind == "none" and not t.latched
    assert t.update(snap(right, pressed=(4,)))[0].kind == "jog"


def test_a_reconnected_pad_waits_for_the_sticks_at_rest() -> None:
    t = started(Teleop(Layout(), max_tip_speed_mps=0.25))
    t.reconnected()
    assert t.update(snap(with_axis(0, 1.0), pressed=(4,))) == []
    assert t.update(snap(pressed=(4,))) == []
    assert t.update(snap(with_axis(0, 1.0), pressed=(4,)))[0].kind == "jog"


def test_dpad_steps_the_speed_within_bounds() -> None:
    t = started(Teleop(Layout(speed_fraction=0.5, speed_step=0.25), max_tip_speed_mps=0.2))
    assert t.update(snap(hat_y=1))[0].note == "speed 0.150 m/s"
    assert t.update(snap(hat_y=1)) == []  # held: one step per press
    t.update(snap())
    t.update(snap(hat_y=1))
    assert t.speed_fraction == 1.0  # not past full speed
    for _ in range(6):
        t.update(snap())
        t.update(snap(hat_y=-1))
    assert t.speed_fraction == pytest.approx(0.05)
    (jog,) = t.update(snap(with_axis(0, 1.0), pressed=(4,)))
    assert jog.vx == pytest.approx(0.05 * 0.2)


def test_gripper_and_home_need_enable_and_fire_once_per_press() -> None:
    t = started(Teleop(Layout(), max_tip_speed_mps=0.25))
    assert t.update(snap(pressed=(0,))) == []  # A without enable
    t.update(snap())
    (close,) = t.update(snap(pressed=(4, 0)))
    assert (close.kind, close.gripper) == ("gripper", "close")
    assert t.update(snap(pressed=(4, 0))) == []
    (open_,) = t.update(snap(pressed=(4, 2)))
    assert open_.gripper == "open"
    (home,) = t.update(snap(pressed=(4, 7)))
    assert home.kind == "home"
    assert t.update(snap(pressed=(4,))) == []  # centred sticks do not cancel the move home
    assert t.update(snap())[0].kind == "stop"  # letting go of enable does


def test_triggers_and_pitch_only_for_arms_that_have_them() -> None:
    pulled = with_axis(5, 1.0, with_axis(4, -1.0))  # RT full, right stick up
    planar = started(Teleop(Layout(), max_tip_speed_mps=0.2))
    assert planar.update(snap(pulled, pressed=(4,))) == []
    spatial = started(Teleop(Layout(), max_tip_speed_mps=0.2, has_z=True, has_pitch=True))
    (jog,) = spatial.update(snap(pulled, pressed=(4,)))
    assert jog.vz == pytest.approx(0.1) and jog.pitch_dps == pytest.approx(45.0)
    (down,) = spatial.update(snap(with_axis(2, 1.0), pressed=(4,)))  # LT: down
    assert down.vz == pytest.approx(-0.1) and down.pitch_dps == 0.0


def test_on_a_spatial_arm_the_left_stick_is_the_horizontal_plane_seen_from_behind() -> None:
    """x forward, y left (REP 103): stick up moves the tip forward (+x), stick right to
    the right (-y); on a planar arm the same stick is x (right) and y (up)."""
    spatial = started(Teleop(Layout(), max_tip_speed_mps=0.2, has_z=True))
    (up,) = spatial.update(snap(with_axis(1, -1.0), pressed=(4,)))  # SDL: up is negative
    assert (up.vx, up.vy, up.vz) == (pytest.approx(0.1), 0.0, 0.0)
    (right,) = spatial.update(snap(with_axis(0, 1.0), pressed=(4,)))
    assert (right.vx, right.vy) == (0.0, pytest.approx(-0.1))
    assert right.pitch_dps == 0.0
    (corner,) = spatial.update(snap(with_axis(1, -1.0, with_axis(0, -1.0)), pressed=(5,)))
    assert math.hypot(corner.vx, corner.vy) == pytest.approx(0.2)  # forward and left
    assert corner.vx > 0 and corner.vy > 0
    level = started(Teleop(Layout(), max_tip_speed_mps=0.2, has_z=True, has_pitch=False))
    (jog,) = level.update(snap(with_axis(5, 1.0, with_axis(4, -1.0)), pressed=(4,)))
    assert jog.vz == pytest.approx(0.1) and jog.pitch_dps == 0.0  # no wrist: no pitch
    planar = started(Teleop(Layout(), max_tip_speed_mps=0.2))
    (up,) = planar.update(snap(with_axis(1, -1.0), pressed=(4,)))
    assert (up.vx, up.vy) == (0.0, pytest.approx(0.1))


def test_keys_an_arm_cannot_use_are_named() -> None:
    table = {"axis_up": 3, "axis_pitch": 2, "pitch_dps": 30.0, "deadzone": 0.2}
    assert unused_keys(table, has_z=False, has_pitch=False) == [
        "axis_up",
        "axis_pitch",
        "pitch_dps",
    ]
    assert unused_keys(table, has_z=True, has_pitch=False) == ["axis_pitch", "pitch_dps"]
    assert unused_keys(table, has_z=True, has_pitch=True) == []
    assert unused_keys(None, has_z=False, has_pitch=False) == []


def test_a_trigger_counts_only_once_seen_at_rest() -> None:
    """Some drivers report an untouched trigger as 0 (half pressed), not -1."""
    t = Teleop(Layout(), max_tip_speed_mps=0.2, has_z=True)
    quirky = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    t.update(snap(quirky))
    assert not t.latched  # an unseen trigger does not keep the pad latched
    assert t.update(snap(quirky, pressed=(4,))) == []  # nor moves the arm
    t.update(snap(with_axis(5, -1.0, quirky), pressed=(4,)))
    (jog,) = t.update(snap(with_axis(5, 0.0, quirky), pressed=(4,)))
    assert jog.vz == pytest.approx(0.5 * 0.2 * (0.5 - 0.1) / 0.9)  # RT half pressed


def test_shape() -> None:
    assert shape(0.1, 0.1) == 0.0
    assert shape(-1.0, 0.1) == -1.0
    assert shape(0.55, 0.1) == pytest.approx(0.5)
    assert shape(1.2, 0.0) == 1.0


def test_the_docs_show_what_armjog_gamepad_prints() -> None:
    page = (Path(__file__).resolve().parents[1] / "docs" / "gamepad.md").read_text()
    block = page.split("<!-- example: gamepad-lines -->\n```text\n")[1].split("```")[0]
    right = with_axis(0, 1.0)
    assert block.splitlines() == [describe(snap(right)), describe(snap(right, pressed=(4,)))]


# ------------------------------------------------------------------ the [gamepad] table
def test_table_problems_name_the_key_and_what_is_right() -> None:
    joints = {"gripper": type("J", (), {"min_rad": 0.0, "max_rad": math.radians(60)})()}
    problems = dict(
        check_table(
            {
                "deadzone": 1.5,
                "axis_x": -1,
                "button_stop": "B",
                "invert_y": 1,
                "closed_deg": 90,
                "turbo": 5,
            },
            joints,
        )
    )
    assert "within 0..0.9" in problems["gamepad.deadzone"]
    assert "whole number 0..255" in problems["gamepad.axis_x"]
    assert "got 'B'" in problems["gamepad.button_stop"]
    assert "true or false" in problems["gamepad.invert_y"]
    assert "outside joints.gripper limits [0, 60]" in problems["gamepad.closed_deg"]
    assert "known keys here" in problems["gamepad.turbo"]
    assert check_table({"gripper_joint": "claw"}, joints) == [
        ("gamepad.gripper_joint", "no joint 'claw' in this arm; joints: gripper")
    ]
    assert check_table({}, {}) == [] and check_table(None, {}) == []


def test_every_key_has_a_layout_field_and_its_default() -> None:
    layout, problems = read_layout({})
    assert problems == []
    for key, (_, default) in KEYS.items():
        assert getattr(layout, key) == default, key


def test_check_config_reports_gamepad_problems(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    arm = tmp_path / "arm.toml"
    arm.write_text(
        DEFAULT_CONFIG_TOML.read_text() + "\n[gamepad]\ndeadzone = 2\nbutton_enable = 6\n"
    )
    assert main(["check-config", str(arm)]) == 1
    out = capsys.readouterr().out
    assert "gamepad.deadzone: must be within 0..0.9 (stick readings below" in out
    assert "button_enable" not in out


# ------------------------------------------------------------------ end to end, on SDL
ARM = DEFAULT_CONFIG_TOML.read_text().replace(
    "[start]\n",
    "[joints.gripper]\nmin_deg = 0.0\nmax_deg = 60.0\nmax_rate_dps = 180.0\n\n"
    "[start]\ngripper_deg = 30.0\n",
)


@pytest.fixture
def ctrl_c() -> Iterator[None]:
    """SIGINT raising KeyboardInterrupt in the main thread, as in a terminal. A process
    started in the background by a shell without job control (``pytest … &`` in a
    script) begins with SIGINT ignored, and Python then leaves it ignored: the SIGINT
    these tests send would be lost and the drive would tick on for ever."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _wait_for_thread(name: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not any(t.name == name for t in threading.enumerate()):
        assert time.monotonic() < deadline, f"no {name} thread"
        time.sleep(0.01)


@pytest.mark.usefixtures("ctrl_c")
def test_drive_with_a_virtual_gamepad(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from sdl_virtual import VirtualPad

    loops: list[JogLoop] = []

    class SeenLoop(JogLoop):  # the real loop; the test notes its clock's origin and ticks
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.ticks_seen = 0
            self.add_listener(self.count)
            loops.append(self)

        def count(self, telemetry: Any) -> None:
            self.ticks_seen += 1

    monkeypatch.setattr(gamepad_cmd, "JogLoop", SeenLoop)

    arm = tmp_path / "arm.toml"
    arm.write_text(ARM)
    log = tmp_path / "run.jsonl"
    pad = VirtualPad()
    marks: dict[str, float] = {}  # phase name -> perf_counter when it began
    failure: list[BaseException] = []

    def phase(name: str, seconds: float) -> None:
        """Hold the pad as it is for ``seconds`` of the loop's time (its ticks): a busy
        machine ticks late, and the phase lasts as many ticks all the same."""
        marks[name] = time.perf_counter()
        end = loops[0].ticks_seen + round(seconds * 200)
        deadline = time.monotonic() + 20 * seconds
        while loops[0].ticks_seen < end and time.monotonic() < deadline:
            time.sleep(0.002)

    def scenario() -> None:
        nonlocal pad
        try:
            _wait_for_thread("armjog-gamepad")
            while not loops or loops[0].ticks_seen < 100:
                time.sleep(0.01)
            pad.stick(x=1.0)
            phase("no enable", 0.5)
            pad.button(4, True)
            phase("right", 1.0)
            pad.stick()  # each direction from rest, so the tip starts along it
            phase("rest 1", 0.4)
            pad.stick(y=1.0)
            phase("down", 1.0)
            pad.stick()
            phase("rest 2", 0.4)
            pad.stick(y=-1.0)
            phase("up", 0.8)
            pad.stick(x=1.0)
            pad.button(1, True)
            phase("stop", 0.5)
            pad.button(1, False)
            phase("latched", 0.5)
            pad.stick()
            phase("centred", 0.3)
            pad.stick(x=-1.0)
            phase("left", 1.0)
            pad.stick()
            pad.button(0, True)
            phase("close", 0.8)
            pad.button(0, False)
            pad.button(2, True)
            phase("open", 0.8)
            pad.button(2, False)
            pad.stick(x=1.0)
            phase("before unplug", 0.8)
            pad.unplug()
            phase("unplugged", 0.8)
            pad = VirtualPad()  # plugged back: sticks centred, enable not held
            phase("plugged", 0.4)
            pad.button(4, True)
            pad.stick(x=-1.0)
            phase("after replug", 1.0)
            pad.stick()
            pad.button(4, False)
            phase("end", 0.3)
        except BaseException as exc:  # pragma: no cover - reported below
            failure.append(exc)
        finally:
            os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=scenario, daemon=True)
    thread.start()
    code = main(["drive", "--gamepad", "--config", str(arm), "--log", str(log)])
    thread.join(10)
    pad.unplug()
    assert not failure, failure
    assert code == 0
    err = capfd.readouterr().err
    assert "gamepad 0: " in err and "hold button 4 (enable) to move" in err
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    t = np.array([r["t"] for r in rows])
    x, y = np.array([r["x"] for r in rows]), np.array([r["y"] for r in rows])
    cmd_vx = np.array([r["cmd_vx"] for r in rows])
    gripper = np.degrees([r["joints"]["gripper"] for r in rows])

    # The log's t is the loop's clock (perf_counter) from the loop's t0.
    (loop,) = loops
    offset = loop.t0
    said = [line for line in err.splitlines() if "gamepad unplugged at t = " in line]
    assert len(said) == 1 and "the arm stops" in said[0], err
    order = list(marks)

    def window(name: str, skip_s: float = 0.25) -> np.ndarray:
        """The phase's ticks, less its first ``skip_s`` of loop time (the arm speeding
        up or slowing down: 1/rate_hz a tick, however late the ticks come)."""
        start = marks[name] - offset
        end = marks[order[order.index(name) + 1]] - offset - 0.03
        inside = np.flatnonzero((t >= start) & (t <= end))
        keep = np.zeros(len(t), dtype=bool)
        keep[inside[round(skip_s * 200) :]] = True
        return keep

    def velocity(name: str) -> tuple[float, float]:
        w = window(name)
        assert w.sum() > 20, name
        # Per tick of the loop's time (1/rate_hz each): a machine too busy to tick on
        # time runs the loop slower, not the tip faster per tick.
        ticks = np.flatnonzero(w) / 200.0
        return float(np.polyfit(ticks, x[w], 1)[0]), float(np.polyfit(ticks, y[w], 1)[0])

    speed = 0.5 * 0.25 * (32767 / 32768 - 0.1) / 0.9  # speed_fraction × max, full stick
    assert np.ptp(x[window("no enable", 0.05)]) == 0.0  # stick pushed, no enable: still
    for name, expected in [
        ("right", (speed, 0.0)),
        ("down", (0.0, -speed)),
        ("up", (0.0, speed)),
        ("left", (-speed, 0.0)),
        ("after replug", (-speed, 0.0)),
    ]:
        vx, vy = velocity(name)
        assert vx == pytest.approx(expected[0], abs=0.02 * speed), name
        assert vy == pytest.approx(expected[1], abs=0.02 * speed), name
    # STOP: at rest, and still while latched with the stick pushed and enable held.
    latched = window("latched", 0.0)
    assert np.ptp(x[latched]) < 1e-9 and np.all(cmd_vx[latched] == 0.0)
    assert "STOP: latched" in err and "STOP released" in err
    # The gripper buttons: closed to its min_deg, opened to its max_deg.
    assert gripper[window("close", 0.0)][0] > 20.0  # from the start pose's 30 deg
    assert gripper[window("close", 0.0)][-1] == pytest.approx(0.0, abs=1e-9)
    assert gripper[window("open", 0.0)][-1] == pytest.approx(60.0, abs=1e-9)
    # Unplugged mid-jog: the command stops within the watchdog timeout (0.1 s), and the
    # arm comes to rest.
    moving = window("before unplug")
    assert cmd_vx[moving][-1] == pytest.approx(speed, rel=1e-3)
    t_detach = marks["unplugged"] - offset
    timeout_s = 0.1  # the arm's control.command_timeout_s
    assert cmd_vx[t >= t_detach + timeout_s][0] == 0.0  # stopped, by the tool or the watchdog
    rest = window("unplugged", 0.5)
    assert np.ptp(x[rest]) < 1e-9
    assert "gamepad back at t = " in err


@pytest.mark.usefixtures("ctrl_c")
def test_drive_a_spatial_arm_with_a_virtual_gamepad(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The whole SO-101 (examples/so101_feetech.toml, simulated): the left stick pushed
    up moves the tool point forward (+x), pushed right to the right (-y), RT up (+z),
    each at the speed the layout gives (within 2 %) with the pitch held; the right stick
    pushed up commands the tool's pitch up at pitch_dps, and the tool turns up about a
    tool point that stays put."""
    from sdl_virtual import AXIS_MAX, AXIS_MIN, VirtualPad

    loops: list[JogLoop] = []

    class SeenLoop(JogLoop):  # the real loop; the test counts its ticks
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.ticks_seen = 0
            self.add_listener(self.count)
            loops.append(self)

        def count(self, telemetry: Any) -> None:
            self.ticks_seen += 1

    monkeypatch.setattr(gamepad_cmd, "JogLoop", SeenLoop)
    example = Path(__file__).resolve().parents[1] / "examples" / "so101_feetech.toml"
    arm = tmp_path / "so101.toml"
    arm.write_text(example.read_text() + "\n[gamepad]\npitch_dps = 30.0\n")
    log = tmp_path / "run.jsonl"
    pad = VirtualPad()
    rate_hz = 100  # the example's control.rate_hz
    marks: dict[str, float] = {}
    failure: list[BaseException] = []

    def phase(name: str, seconds: float) -> None:
        marks[name] = time.perf_counter()
        end = loops[0].ticks_seen + round(seconds * rate_hz)
        deadline = time.monotonic() + 20 * seconds
        while loops[0].ticks_seen < end and time.monotonic() < deadline:
            time.sleep(0.002)

    def scenario() -> None:
        try:
            _wait_for_thread("armjog-gamepad")
            while not loops or loops[0].ticks_seen < 50:
                time.sleep(0.01)
            pad.button(4, True)
            phase("rest 0", 0.2)
            pad.stick(y=-1.0)  # SDL: pushed up is negative
            phase("forward", 0.8)
            pad.stick()
            phase("rest 1", 0.4)
            pad.stick(x=1.0)
            phase("right", 0.8)
            pad.stick()
            phase("rest 2", 0.4)
            pad.set_axis(5, AXIS_MAX)  # RT
            phase("up", 0.8)
            pad.set_axis(5, AXIS_MIN)
            phase("rest 3", 0.4)
            pad.set_axis(4, AXIS_MIN)  # right stick up
            phase("pitch up", 0.8)
            pad.set_axis(4, 0)
            pad.button(4, False)
            phase("end", 0.3)
        except BaseException as exc:  # pragma: no cover - reported below
            failure.append(exc)
        finally:
            os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=scenario, daemon=True)
    thread.start()
    code = main(["drive", "--gamepad", "--config", str(arm), "--backend", "sim", "--log", str(log)])
    thread.join(10)
    pad.unplug()
    assert not failure, failure
    assert code == 0
    err = capfd.readouterr().err
    assert "triggers 5/2 up/down, axis 4 the tool's pitch" in err, err
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    t = np.array([r["t"] for r in rows])
    xyz = np.array([[r["x"], r["y"], r["z"]] for r in rows])
    pitch = np.degrees([r["pitch"] for r in rows])
    cmd_pitch = np.array([r["cmd_pitch_dps"] for r in rows])
    (loop,) = loops
    order = list(marks)

    def window(name: str, skip_s: float = 0.25) -> np.ndarray:
        start = marks[name] - loop.t0
        end = marks[order[order.index(name) + 1]] - loop.t0 - 0.03
        inside = np.flatnonzero((t >= start) & (t <= end))
        keep = np.zeros(len(t), dtype=bool)
        keep[inside[round(skip_s * rate_hz) :]] = True
        return keep

    def rates(name: str) -> np.ndarray:
        """d(x, y, z, pitch)/dt per tick of loop time (m/s, deg/s)."""
        w = window(name)
        assert w.sum() > 20, name
        ticks = np.flatnonzero(w) / rate_hz
        values = np.column_stack([xyz[w], pitch[w]])
        return np.array([np.polyfit(ticks, values[:, i], 1)[0] for i in range(4)])

    speed = 0.5 * 0.10 * (32767 / 32768 - 0.1) / 0.9  # speed_fraction × max, full stick
    for name, expected in [
        ("forward", (speed, 0.0, 0.0, 0.0)),
        ("right", (0.0, -speed, 0.0, 0.0)),
        ("up", (0.0, 0.0, speed, 0.0)),
    ]:
        got = rates(name)
        assert got[:3] == pytest.approx(expected[:3], abs=0.02 * speed), (name, got)
        assert abs(got[3]) < 0.02, (name, got)  # the pitch held on a translation
    # The right stick commands the pitch rate at pitch_dps; the tool turns up about the
    # tool point, which stays put (the arm's joint rates then bound how fast: the SO-101's
    # wrist point swings on the 0.159 m tool).
    w = window("pitch up")
    assert cmd_pitch[w] == pytest.approx(30.0, rel=0.02)
    got = rates("pitch up")
    assert got[3] > 5.0, got
    assert np.ptp(xyz[w], axis=0).max() < 1e-3, np.ptp(xyz[w], axis=0)
