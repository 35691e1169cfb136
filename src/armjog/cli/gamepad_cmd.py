"""``armjog gamepad``: the live axes and buttons of a gamepad; ``armjog drive --gamepad``:
jog the arm with one (:mod:`armjog.input.gamepad` has the layout)."""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from armjog.cli.common import open_backend, signals_as_interrupt
from armjog.config import ArmConfig
from armjog.control.clock import RateLimiter
from armjog.control.loop import JogLoop, Telemetry
from armjog.errors import ArmjogError, CommandError, ConfigError, InputError
from armjog.input.gamepad import (
    Action,
    Layout,
    Snapshot,
    Teleop,
    check_table,
    read_layout,
    unused_keys,
)

#: How often the pad is read and a held jog resent, s (well inside the watchdog's
#: ``command_timeout_s``, 0.1 s by default).
POLL_S = 0.01


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "gamepad",
        help="show a gamepad's live axes and buttons (to set up [gamepad] in the arm file)",
        description="List the gamepads SDL finds, then print the axes, buttons and hats of "
        "one of them each time they change, with SDL's numbers, which the arm file's "
        "[gamepad] table uses. No window is opened. Ctrl-C quits.",
    )
    p.add_argument("index", metavar="INDEX", nargs="?", type=int, default=0, help="which pad")
    p.add_argument("--seconds", type=float, help="quit after this long (default: run until Ctrl-C)")
    p.set_defaults(func=run_show)


def add_drive_argument(p: argparse.ArgumentParser) -> None:
    """``armjog drive``'s ``--gamepad [INDEX]``."""
    p.add_argument(
        "--gamepad",
        metavar="INDEX",
        nargs="?",
        type=int,
        const=0,
        help="jog with a gamepad (the first, or the INDEX-th) instead of --commands: hold LB "
        "to move, left stick x/y, on a spatial arm the triggers up/down (z) and the right "
        "stick the tool's pitch; B is STOP, Start goes home (the arm file's [gamepad] "
        "table remaps them; needs armjog[gamepad])",
    )


def describe(snap: Snapshot) -> str:
    axes = " ".join(f"{i}:{v:+.2f}" for i, v in enumerate(snap.axes))
    pressed = " ".join(str(i) for i, b in enumerate(snap.buttons) if b) or "-"
    hats = " ".join(f"{i}:{x:+d},{y:+d}" for i, (x, y) in enumerate(snap.hats)) or "-"
    return f"axes {axes} | buttons pressed {pressed} | hats {hats}"


def run_show(args: argparse.Namespace) -> int:
    from armjog.input.sdl import SdlGamepad

    pad = SdlGamepad(args.index)
    pads = pad.pads()
    print(f"armjog gamepad: {len(pads)} gamepad(s) found")
    for info in pads:
        print(f"  {info}")
    if not pad.connected:
        raise InputError(
            f"no gamepad at index {args.index}; plug one in (found {len(pads)})", "INDEX"
        )
    end = math.inf if args.seconds is None else time.monotonic() + args.seconds
    last = ""
    try:
        while time.monotonic() < end:
            snap = pad.read()
            line = "unplugged" if snap is None else describe(snap)
            if line != last:
                print(line, flush=True)
                last = line
            time.sleep(POLL_S)
    except KeyboardInterrupt:
        pass
    return 0


def _say(message: str) -> None:
    print(f"armjog drive: {message}", file=sys.stderr, flush=True)


class GamepadDriver:
    """Reads the pad on its own thread and gives the loop what :class:`Teleop` says."""

    def __init__(self, loop: JogLoop, layout: Layout, index: int) -> None:
        from armjog.input.sdl import SdlGamepad

        self.loop = loop
        self.layout = layout
        self.config: ArmConfig = loop.config
        spatial = self.config.spatial
        self.has_z = spatial is not None
        self.has_pitch = spatial is not None and spatial.tool == "wrist"
        self.teleop = Teleop(
            layout, self.config.max_tip_speed, has_z=self.has_z, has_pitch=self.has_pitch
        )
        self.index = index
        self.pad: SdlGamepad | None = None
        self.finished = threading.Event()
        self.ready = threading.Event()
        #: Set once the loop is connected: reading starts then.
        self.go = threading.Event()
        self.error: BaseException | None = None
        self._home_pending = False
        self.thread = threading.Thread(target=self._run, name="armjog-gamepad", daemon=True)

    def start(self) -> None:
        """Open the pad (on the reading thread) and start reading; raises if it cannot."""
        self.thread.start()
        self.ready.wait()
        if self.error is not None:
            raise self.error

    def _t(self) -> str:
        return f"t = {self.loop.clock.now() - self.loop.t0:.3f} s"

    def _run(self) -> None:
        from armjog.input.sdl import SdlGamepad

        try:
            self.pad = SdlGamepad(self.index)
            if not self.pad.connected:
                found = self.pad.pads()
                listing = "; ".join(str(p) for p in found) or "none"
                raise InputError(
                    f"no gamepad at index {self.index} (found: {listing}); plug one in, "
                    "and `armjog gamepad` shows what SDL sees",
                    "--gamepad",
                )
        except BaseException as exc:
            self.error = exc
            self.ready.set()
            return
        lay = self.layout
        if self.has_z:
            axes = (
                f"axis {lay.axis_y} forward/back, axis {lay.axis_x} right/left, triggers "
                f"{lay.axis_up}/{lay.axis_down} up/down"
                + (f", axis {lay.axis_pitch} the tool's pitch" if self.has_pitch else "")
            )
        else:
            axes = f"axis {lay.axis_x} x, axis {lay.axis_y} y"
        _say(
            f"gamepad {self.pad.info}; hold button {lay.button_enable} (enable) to move "
            f"({axes}), button {lay.button_stop} is STOP; centre the sticks to start. "
            "Ctrl-C quits"
        )
        self.ready.set()
        self.go.wait()
        try:
            self._read_until_finished()
        except Exception as exc:  # the arm must not be left jogging on a dead reader
            self.loop.stop(source="gamepad")
            _say(f"reading the gamepad failed ({exc!r}); the arm stops. Restart to carry on")

    def _read_until_finished(self) -> None:
        pad = self.pad
        connected = True
        while pad is not None and not self.finished.wait(POLL_S):
            snap = pad.read()
            if snap is None:
                if connected:
                    self.loop.stop(source="gamepad unplugged")
                    self.teleop.reconnected()
                    self._home_pending = False
                    _say(
                        f"gamepad unplugged at {self._t()}; the arm stops. Plug it back in "
                        "and centre the sticks to carry on"
                    )
                    connected = False
                continue
            if not connected:
                connected = True
                _say(f"gamepad back at {self._t()}; centre the sticks to carry on")
            for action in self.teleop.update(snap):
                self._apply(action)
            if self._home_pending and self.loop.at_rest():
                self._home_pending = False
                self._go_home()

    def _apply(self, action: Action) -> None:
        if action.note:
            _say(action.note)
        if action.kind == "jog":
            self._home_pending = False
            velocity: tuple[float, ...] = (action.vx, action.vy)
            if self.has_z:  # JogLoop.jog(vx, vy, vz, pitch_dps) on a spatial arm
                velocity += (action.vz, action.pitch_dps)
            self.loop.jog(*velocity, source="gamepad")
        elif action.kind == "stop":
            self._home_pending = False
            self.loop.stop(source="gamepad")
        elif action.kind == "home":
            if not self.loop.at_rest():
                self.loop.stop(source="gamepad")
            self._home_pending = True
        elif action.kind == "gripper":
            self._gripper(action.gripper)

    def _go_home(self) -> None:
        from armjog.moves.service import go_to

        start = self.config.start
        model = self.config.spatial_model
        try:
            if model is None:
                x, y = self.config.arm.tip(start["alpha"], start["beta"])
                go_to(self.loop, float(x), float(y))
                where = f"({x:.3f}, {y:.3f}) m"
            else:  # the start pose's tool point, and its pitch on an arm with a wrist
                p = model.forward(np.array([start[n] for n in model.joint_names]))
                pitch = math.degrees(float(p[3])) if len(p) > 3 else None
                go_to(self.loop, float(p[0]), float(p[1]), float(p[2]), pitch_deg=pitch)
                where = f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m" + (
                    "" if pitch is None else f", pitch {pitch:.1f} deg"
                )
        except ArmjogError as exc:
            _say(f"cannot go home: {exc}")
            return
        _say(f"going home, to {where}; let go of enable to stop")

    def _gripper(self, which: str) -> None:
        name = self.layout.gripper_joint
        joint = self.config.joints.get(name)
        if joint is None:
            _say(f"no joint {name!r} in this arm: the gripper buttons do nothing")
            return
        if which == "open":
            deg = self.layout.open_deg
            angle = joint.max_rad if deg is None else math.radians(deg)
        else:
            deg = self.layout.closed_deg
            angle = joint.min_rad if deg is None else math.radians(deg)
        try:
            self.loop.set_joint(name, angle)
        except CommandError as exc:
            _say(f"gripper: {exc}")
            return
        _say(f"gripper {which}: {name} to {math.degrees(angle):g} deg")


def drive(config: ArmConfig, args: argparse.Namespace, writer: Callable[[Telemetry], Any]) -> int:
    """``armjog drive --gamepad``: the jog loop on the real clock, driven by the pad,
    until Ctrl-C (or SIGTERM, SIGHUP)."""
    if args.clock != "real":
        raise InputError("--gamepad runs on the real clock; leave out --clock sim", "--clock")
    problems = check_table(config.gamepad or None, config.joints)
    if problems:
        raise ConfigError(problems, config.source)
    layout, _ = read_layout(config.gamepad)
    spatial = config.spatial
    unused = unused_keys(
        config.gamepad,
        has_z=spatial is not None,
        has_pitch=spatial is not None and spatial.tool == "wrist",
    )
    if unused:
        what = (
            "this arm is planar: it moves in x and y only"
            if spatial is None
            else "this arm has no wrist pitch joint"
        )
        _say(f"note: [gamepad] {', '.join(unused)} do nothing here: {what}")
    clock = RateLimiter(config.rate_hz)
    loop = JogLoop(config, open_backend(config, clock, args.backend), clock)
    loop.add_listener(writer)
    driver = GamepadDriver(loop, layout, args.gamepad)
    driver.start()  # the pad first: without one, the arm is not connected at all
    try:
        loop.connect()
        driver.go.set()
        loop.enter_realtime()
        with signals_as_interrupt():
            while not getattr(writer, "broken", False):
                clock.sleep()
                loop.tick()
    except KeyboardInterrupt:
        _say("interrupted; stopping the arm")
        driver.finished.set()
        loop.stop(source="interrupt")
        deadline = clock.now() + 5.0
        while not loop.at_rest() and clock.now() < deadline:
            clock.sleep()
            loop.tick()
    finally:
        driver.finished.set()
        driver.go.set()
        loop.shutdown()
    return 0
