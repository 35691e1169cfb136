"""``armjog drive``: run the jog loop on timed commands, write telemetry as JSON lines."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import threading
from collections.abc import Iterator
from typing import IO, Any

from armjog.cli import gamepad_cmd
from armjog.cli.common import (
    add_config_arguments,
    load_any,
    open_backend,
    open_log,
    signals_as_interrupt,
)
from armjog.config import ArmConfig
from armjog.control.clock import RateLimiter, SimClock
from armjog.control.commands import TimedCommand, parse_command
from armjog.control.loop import JogLoop, Telemetry
from armjog.errors import CommandError
from armjog.moves.telemetry import log_keys, log_line

#: With the sim clock, give up waiting for the arm to come to rest after this long, s.
MAX_SETTLE_S = 30.0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "drive",
        help="run the jog loop on timed commands (JSON lines), write telemetry",
        description='Read commands as JSON lines ({"t": 0.5, "vx": 0.05, "vy": 0.0}, '
        '{"t": 2.0, "stop": true}; a cylindrical arm also takes "vz" in m/s and "pitch_dps", '
        "the tool's pitch rate in deg/s), run the jog loop and write one telemetry JSON line "
        "per tick. Lines with t are a script: each holds until the next. Lines without t "
        "(real clock only) mean now, and the watchdog stops the arm if they go stale.",
    )
    add_config_arguments(p)
    p.add_argument("--commands", metavar="FILE|-", default="-", help="command file, - for stdin")
    p.add_argument("--log", metavar="FILE", help="telemetry file (default: stdout)")
    p.add_argument(
        "--clock",
        choices=("real", "sim"),
        default="real",
        help="real: run in real time; sim: as fast as possible (default: real)",
    )
    gamepad_cmd.add_drive_argument(p)
    p.set_defaults(func=run)


def _lines(source: str) -> Iterator[tuple[int, str]]:
    stream: IO[str]
    with contextlib.ExitStack() as stack:
        stream = sys.stdin if source == "-" else stack.enter_context(open(source, encoding="utf-8"))
        for number, text in enumerate(stream, start=1):
            if text.strip():
                yield number, text


class _Writer:
    """Writes telemetry lines; notes a closed pipe (``| head``) so the run can end.

    An arm with joints beyond the planar pair (a gripper, a wrist) gets their targets
    too, as ``"joints": {name: rad}``, so a recording keeps what they did. On hardware,
    a line also has the backend's status (``"backend"``: faults, clamps, servos outside
    their range) on the first tick and whenever it changed.
    """

    def __init__(self, out: IO[str], config: ArmConfig) -> None:
        self.out = out
        self.broken = False
        self.keys = log_keys(config)
        self._status: object = None

    def __call__(self, telemetry: Telemetry) -> None:
        if self.broken:
            return
        keys = self.keys
        status = telemetry.get("backend")
        if status and status.get("kind") != "sim" and status != self._status:
            self._status = status
            keys = (*keys, "backend")
        try:
            self.out.write(log_line(telemetry, keys))
        except BrokenPipeError:
            self.broken = True
            # Further writes, and the flush at exit, go nowhere instead of failing.
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self.out.fileno())


def run(args: argparse.Namespace) -> int:
    config = load_any(args)
    out: IO[str]
    with contextlib.ExitStack() as stack:
        out = stack.enter_context(open_log(args.log)) if args.log else sys.stdout
        if args.gamepad is not None:
            return gamepad_cmd.drive(config, args, _Writer(out, config))
        try:
            lines = _lines(args.commands)
            if args.clock == "sim":
                return _run_sim(config, args, lines, out)
            return _run_real(config, args, lines, out)
        except OSError as exc:
            print(f"armjog drive: error: cannot read {args.commands}: {exc}", file=sys.stderr)
            return 2


class _RejectedLineError(CommandError):
    """A line that cannot be carried out, and the time its ``t`` gives (None: none that
    can be read): it is rejected then, not before."""

    def __init__(self, message: str, t: float | None = None) -> None:
        super().__init__(message)
        self.t = t


def _line_time(text: str) -> float | None:
    """The ``t`` of a rejected line, if it has one that can be read (a finite number,
    not negative); else None."""
    try:
        data = json.loads(text)
    except ValueError:
        return None
    t = data.get("t") if isinstance(data, dict) else None
    if isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) and t >= 0:
        return float(t)
    return None


def _parse(lines: Iterator[tuple[int, str]]) -> Iterator[TimedCommand | _RejectedLineError]:
    for number, text in lines:
        try:
            yield parse_command(text, number)
        except CommandError as exc:
            yield _RejectedLineError(str(exc), _line_time(text))


class _Rejections:
    """Counts the command lines rejected (each said on stderr as it happens, and treated
    as stop): a run with any ends with exit status 1 and says how many."""

    def __init__(self) -> None:
        self.count = 0

    def __call__(self, exc: CommandError) -> None:
        self.count += 1
        print(f"armjog drive: rejected {exc}; treated as stop", file=sys.stderr)

    def status(self) -> int:
        """The exit status: 0, or 1 (with a line saying why) if any line was rejected."""
        if not self.count:
            return 0
        lines = "line was" if self.count == 1 else "lines were"
        print(
            f"armjog drive: {self.count} command {lines} rejected (each one a stop, see "
            "above); exit status 1",
            file=sys.stderr,
        )
        return 1


def _run_sim(config: Any, args: argparse.Namespace, lines: Any, out: IO[str]) -> int:
    clock = SimClock(config.rate_hz)
    loop = JogLoop(config, open_backend(config, clock, args.backend), clock)
    report = _Rejections()
    writer = _Writer(out, config)
    loop.add_listener(writer)
    loop.connect()
    items: list[TimedCommand | CommandError] = list(_parse(lines))
    last_t = 0.0
    timeline: list[tuple[float, TimedCommand | CommandError]] = []
    for item in items:
        if isinstance(item, _RejectedLineError):  # at its own time, if it says one in order
            if item.t is not None and item.t >= last_t:
                last_t = item.t
            timeline.append((last_t, item))
            continue
        if isinstance(item, TimedCommand) and item.t is not None:
            if item.t < last_t:
                report(
                    CommandError(
                        f"line {item.line}: t = {item.t} goes back in time (after {last_t})"
                    )
                )
                timeline.append((last_t, CommandError(f"line {item.line}: time goes back")))
                continue
            last_t = item.t
        timeline.append((last_t, item))
    progress = _Progress(last_t)
    for t, item in timeline:
        _advance(loop, clock, t, progress)
        if writer.broken:
            break
        if isinstance(item, CommandError):
            report(item)
            loop.reject(str(item), source="commands", at=t)
        else:
            _apply(loop, item, report, hold=True, at=t)
    # Then until the arm is at rest (a last command that keeps moving is stopped).
    tip_commands = [item for _, item in timeline if not _is_joint(item)]
    if not loop.at_rest() and tip_commands and not _is_stop(tip_commands[-1]):
        print("armjog drive: the commands end without a stop; stopping", file=sys.stderr)
        loop.stop(source="end of commands", at=clock.now())
    deadline = clock.now() + MAX_SETTLE_S
    while not writer.broken:  # at least one tick sees the last command; each a period on
        clock.sleep()
        loop.tick()
        if loop.at_rest() or clock.now() >= deadline:
            break
    progress.done()
    loop.shutdown()
    return report.status()


def _is_stop(item: TimedCommand | CommandError) -> bool:
    return isinstance(item, TimedCommand) and item.stop


def _is_joint(item: TimedCommand | CommandError) -> bool:
    return isinstance(item, TimedCommand) and item.joint is not None


def _apply(
    loop: JogLoop,
    item: TimedCommand,
    report: _Rejections,
    hold: bool,
    at: float | None = None,
) -> None:
    """Give the loop one parsed line: a jog, a stop, or a joint's new angle (a bad one,
    e.g. outside that joint's limits, is reported and treated as stop)."""
    if item.joint is None:
        if item.stop:
            loop.stop(source="commands", at=at)
        else:
            try:
                loop.jog(
                    item.vx, item.vy, item.vz, item.pitch_dps, source="commands", hold=hold, at=at
                )
            except CommandError as exc:  # an axis the arm lacks: counted as rejected = stop
                report(CommandError(f"line {item.line}: {exc}"))
        return
    try:
        loop.set_joint(item.joint, item.angle_rad)
    except CommandError as exc:
        error = CommandError(f"line {item.line}: {exc}")
        report(error)
        loop.reject(str(error), source="commands", at=at)


def _advance(loop: JogLoop, clock: SimClock, t: float, progress: _Progress) -> None:
    while clock.now() < t - 1e-12:
        clock.sleep()
        loop.tick()
        progress.update(clock.now())


class _Progress:
    """Progress of a sim-clock run on stderr: a line at every tenth of the simulated
    time, for scripts of 10 s or more (shorter ones finish before anyone waits)."""

    def __init__(self, total_s: float) -> None:
        self.total = total_s
        self.enabled = total_s >= 10.0
        self.next_tenth = 1

    def update(self, t: float) -> None:
        if self.enabled and t >= self.next_tenth * self.total / 10.0:
            print(
                f"armjog drive: simulated {t:.1f} of {self.total:.1f} s ({10 * self.next_tenth}%)",
                file=sys.stderr,
            )
            self.next_tenth += 1

    def done(self) -> None:
        if self.enabled:
            print("armjog drive: done", file=sys.stderr)


def _run_real(config: Any, args: argparse.Namespace, lines: Any, out: IO[str]) -> int:
    clock = RateLimiter(config.rate_hz)
    loop = JogLoop(config, open_backend(config, clock, args.backend), clock)
    report = _Rejections()
    writer = _Writer(out, config)
    loop.add_listener(writer)
    loop.connect()
    start = clock.now()
    finished = threading.Event()

    def reader() -> None:
        for item in _parse(lines):
            if item.t is not None:  # scripted: wait for its time (a rejected line's too)
                delay = start + item.t - clock.now()
                if delay > 0 and finished.wait(delay):
                    return
            if isinstance(item, _RejectedLineError):
                report(item)
                loop.reject(str(item), source="commands")
                continue
            _apply(loop, item, report, hold=item.t is not None)
        loop.stop(source="end of commands")
        finished.set()

    thread = threading.Thread(target=reader, name="armjog-commands", daemon=True)
    thread.start()
    loop.enter_realtime()  # this thread ticks (the reader started before keeps its priority)
    try:
        with signals_as_interrupt():
            while not writer.broken:  # at least one tick, then until input ends and all rests
                clock.sleep()
                loop.tick()
                if finished.is_set() and loop.at_rest():
                    break
    except KeyboardInterrupt:
        print("armjog drive: interrupted; stopping the arm", file=sys.stderr)
        finished.set()
        loop.stop(source="interrupt")
        deadline = clock.now() + 5.0
        while not loop.at_rest() and clock.now() < deadline:
            clock.sleep()
            loop.tick()
    finally:
        loop.shutdown()
    return report.status()
