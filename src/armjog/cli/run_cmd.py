"""``armjog run PROGRAM``: check a program, then run it on the jog loop; ``armjog teach``:
turn a recorded telemetry log into a program."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import IO, Any

from armjog.cli.common import (
    add_config_arguments,
    check_log_writable,
    open_backend,
    open_log,
    signals_as_interrupt,
)
from armjog.config import ArmConfig, load_config
from armjog.control.clock import Clock, RateLimiter, SimClock
from armjog.control.loop import JogLoop, Telemetry
from armjog.errors import ArmjogError
from armjog.moves.program import ProgramPlan, load_program, plan_program
from armjog.moves.teach import TOLERANCE_M, program_from_log
from armjog.moves.telemetry import load_telemetry, log_keys, log_line
from armjog.moves.trajectory import Timeline

#: After the program, give the arm this long to come to rest, s.
SETTLE_S = 5.0

EXAMPLE = """\
example program (positions in m, speeds in m/s; [x, y] points for a planar arm, [x, y, z]
for a spatial one, with pitch_deg = the tool's pitch at a step's end on a wrist arm):

  [program]
  speed_mps = 0.1

  [[step]]
  move_to = [-0.10, 0.25]
  [[step]]
  line_to = [-0.10, 0.15]
  [[step]]
  arc = { center = [-0.15, 0.15], to = [-0.20, 0.15], direction = "ccw" }
  [[step]]
  wait_s = 0.5
  [[step]]
  gripper = "close"      # needs a [joints.gripper] in the arm config
"""


class ProgramStoppedError(ArmjogError):
    """The program stopped before its end (the arm was stopped)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run",
        help="run a program of moves (TOML): move_to, line_to, arc, waypoints, wait, gripper",
        description="Check a program (every step against every limit), then run it on the "
        "jog loop with a progress bar. Stops at the first error.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("program", metavar="PROGRAM", help="program file (TOML)")
    add_config_arguments(p)
    p.add_argument(
        "--check",
        action="store_true",
        help="validate every step and its reachability, estimate the duration, move nothing",
    )
    p.add_argument(
        "--clock",
        choices=("real", "sim"),
        default="real",
        help="real: run in real time; sim: as fast as possible (sim backend only)",
    )
    p.add_argument("--log", metavar="FILE", help="write telemetry JSON lines (as armjog drive)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)

    t = subparsers.add_parser(
        "teach",
        help="turn a recorded telemetry log into a program that replays its tip path",
        description="Read telemetry (armjog drive --log FILE) and write a program: rests "
        "become waits, each motion a waypoint path within the tolerance of the recording.",
    )
    t.add_argument("telemetry", metavar="TELEMETRY", help="telemetry JSON lines")
    t.add_argument("-o", "--output", metavar="PROGRAM", help="program file (default: stdout)")
    t.add_argument(
        "--config",
        metavar="FILE",
        help="the arm TOML file the log was recorded with (its model and speed limit; "
        "default: the built-in desk arm)",
    )
    t.add_argument(
        "--tolerance-mm",
        type=float,
        default=TOLERANCE_M * 1000,
        help="largest distance from the recorded path, mm (default %(default)g)",
    )
    t.add_argument(
        "--min-wait-s",
        type=float,
        default=0.3,
        help="rests at least this long become waits, s (default %(default)g)",
    )
    t.add_argument(
        "--gripper",
        metavar="JOINT",
        default="gripper",
        help="the gripper joint in the log: its moves become gripper steps (default %(default)s)",
    )
    t.set_defaults(func=teach)


# ---------------------------------------------------------------------- teach
def teach(args: argparse.Namespace) -> int:
    log = load_telemetry(args.telemetry)
    config = load_config(args.config) if args.config else None
    text = program_from_log(
        log,
        config=config,
        tolerance_m=args.tolerance_mm / 1000.0,
        min_wait_s=args.min_wait_s,
        gripper_joint=args.gripper,
        name=Path(args.telemetry).stem,
    )
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"armjog teach: wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


# ---------------------------------------------------------------------- run
def _summary(plan: ProgramPlan, out: IO[str]) -> None:
    prog = plan.program
    steps = plan.steps
    title = f" ({prog.name})" if prog.name else ""
    print(
        f"{prog.source}{title}: ok, {len(steps)} steps, estimated {plan.duration_s:.2f} s",
        file=out,
    )
    print(f"  {'step':>4}  {'line':>4}  {'time':>8}  action", file=out)
    for ps in steps:
        extra = ""
        if ps.plan is not None and ps.plan.routed:
            extra = "  (through joint space)"
        print(
            f"  {ps.step.index:>4}  {ps.step.line:>4}  {ps.item.duration_s:>6.2f} s  "
            f"{ps.step.label}{extra}",
            file=out,
        )
    for note in plan.notes:
        print(f"  note: {note}", file=out)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)  # either kind of arm
    program = load_program(args.program)
    if args.check:
        plan = plan_program(program, config)
        _summary(plan, sys.stdout)
        print("  (planned from the config's start pose; nothing moved)", file=sys.stdout)
        return 0
    clock: Clock = SimClock(config.rate_hz) if args.clock == "sim" else RateLimiter(config.rate_hz)
    if args.log:
        check_log_writable(args.log)
    log = _LogSink(args.log, config) if args.log else None
    try:
        loop = JogLoop(config, open_backend(config, clock, args.backend), clock)
        if log is not None:
            loop.add_listener(log.write)
        loop.connect()
        try:
            with signals_as_interrupt():
                return _execute(loop, config, program, args, log)
        finally:
            loop.shutdown()
    finally:
        if log is not None:
            log.close()


class _LogSink:
    """``--log FILE``: telemetry lines are kept in memory until the program is planned
    from the pose the arm is in, then FILE is opened (emptied) and gets them all; a
    program refused at that point leaves an earlier log of the same name as it was."""

    def __init__(self, path: str, config: ArmConfig) -> None:
        self.path = path
        self.keys = log_keys(config)
        self.pending: list[str] = []
        self.file: IO[str] | None = None

    def write(self, telemetry: Telemetry) -> None:
        line = log_line(telemetry, self.keys)
        if self.file is None:
            self.pending.append(line)
        else:
            self.file.write(line)

    def start(self) -> None:
        self.file = open_log(self.path)
        self.file.writelines(self.pending)
        self.pending.clear()

    def close(self) -> None:
        if self.file is not None:
            self.file.close()


def _execute(
    loop: JogLoop,
    config: ArmConfig,
    program: Any,
    args: argparse.Namespace,
    log: _LogSink | None = None,
) -> int:
    clock = loop.clock
    loop.enter_realtime()  # this thread ticks
    # Hobby servos creep to the start pose on their own first: wait for them.
    deadline = clock.now() + SETTLE_S
    while getattr(loop.backend, "settling", False) and clock.now() < deadline:
        clock.sleep()
        loop.tick()
    plan = plan_program(program, config, dict(loop.targets), loop.set_joint)
    if log is not None:
        log.start()
    timeline = plan.timeline()
    bar = _Progress(plan, timeline, enabled=not args.quiet)
    loop.follow(timeline, source="program")
    try:
        while not timeline.finished:
            clock.sleep()
            tel = loop.tick()
            bar.update()
            _check_tick(loop, timeline, tel)
        deadline = clock.now() + SETTLE_S
        while not loop.at_rest() and clock.now() < deadline:
            clock.sleep()
            loop.tick()
    except KeyboardInterrupt:
        bar.done()
        print("armjog run: interrupted; stopping on the path", file=sys.stderr)
        timeline.stop()
        # The ramp down the path, for that much loop time (ticks, not the real clock: a
        # loaded machine ticking late would be cut off mid-ramp); then the stop, which
        # shutdown brakes to rest.
        ticks = math.ceil(max(2.0, 2.0 * timeline.ramp_s) / loop.dt)
        wall_deadline = time.monotonic() + 5 * max(2.0, 2.0 * timeline.ramp_s)
        while loop.moving_on_path and ticks > 0 and time.monotonic() < wall_deadline:
            clock.sleep()
            loop.tick()
            ticks -= 1
        loop.stop(source="interrupt")
        return 130
    bar.done()
    if not args.quiet:
        print(
            f"armjog run: done, {len(plan.steps)} steps in {timeline.elapsed_s:.2f} s "
            "(planned time)",
            file=sys.stderr,
        )
    return 0


def _check_tick(loop: JogLoop, timeline: Timeline, tel: Telemetry) -> None:
    """Stop at the first error: a backend fault, or the move cancelled from outside."""
    item = timeline.current
    where = f"step {item.step} ({item.label})" if item is not None and item.step else "the program"
    if tel.get("fault"):
        loop.stop(source="program")
        raise ProgramStoppedError(
            f"{where}: the backend failed ({tel['fault']}); the arm was stopped"
        )
    if not loop.moving_on_path and not timeline.finished:
        raise ProgramStoppedError(
            f"{where}: the move was cancelled (a jog or stop command); stopped there"
        )


class _Progress:
    """A progress bar on stderr (a line per step when stderr is not a terminal)."""

    WIDTH = 30

    def __init__(self, plan: ProgramPlan, timeline: Timeline, enabled: bool) -> None:
        self.plan = plan
        self.timeline = timeline
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.next_draw = 0.0
        self.step = -1
        self.count = len(plan.steps)

    def update(self) -> None:
        if not self.enabled:
            return
        item = self.timeline.current
        index = item.step if item is not None else 0
        if not self.tty:
            if index != self.step and item is not None:
                self.step = index
                print(f"armjog run: step {index}/{self.count}: {item.label}", file=sys.stderr)
            return
        now = time.monotonic()
        if now < self.next_draw and index == self.step:
            return
        self.next_draw = now + 0.1
        self.step = index
        frac = self.timeline.progress()
        filled = math.floor(frac * self.WIDTH)
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        label = item.label if item is not None else ""
        text = (
            f"\r[{bar}] {100 * frac:3.0f}%  step {index}/{self.count} {label[:32]:<32} "
            f"{self.timeline.elapsed_s:6.1f}/{self.timeline.duration_s:.1f} s"
        )
        sys.stderr.write(text)
        sys.stderr.flush()

    def done(self) -> None:
        if self.enabled and self.tty:
            self.next_draw = 0.0
            self.step = -1
            self.update()  # the final state, not the last throttled one
            sys.stderr.write("\n")
            sys.stderr.flush()
