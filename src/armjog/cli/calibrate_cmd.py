"""``armjog calibrate``: find each joint's limits and zero on the real arm, one joint at a
time, and write them into the arm file keeping its comments and layout (tomlkit).

Line commands (type, then Enter)::

    +  -         move one step (+++ for three), slowly, as every move
    g N UNIT     go to N ticks, µs or deg (motor angle): 'g 2048 ticks', 'g 90 deg'
    step N [UNIT]  set the step (ticks or µs if no unit; 'step 2 deg')
    (a key)      during a move: stop it (Ctrl-C too); the marks are kept
    free / hold  torque off on this joint only (move it by hand) / on again, where it is
    sweep        free this joint and move it by hand through its range: the lowest and
                 highest positions it reached become the limits (bus servos)
    check        move a little and ask which way it went: checks the direction
    (Enter)      show where the joint is
    low / high   mark the present position as the joint's low / high limit
    at DEG       mark: the motor angle is DEG degrees now (mark two angles to also get the
                 direction and, for hobby servos, the µs per degree)
    done         finish this joint; skip: leave it unchanged
    write        finish here and write what is done; quit: stop, write nothing

A goal past the file's range is only sent once you confirm it (to find a new range);
nothing is sent past what the hardware takes. The new file is checked as
``armjog check-config`` would before it is written, and not written if it has new
problems; the previous versions are kept as FILE.bak, FILE.bak.1, ...

``--import-lerobot CALIB`` instead reads a LeRobot SO-100/SO-101 calibration (the JSON
file, or the robot id given to lerobot-calibrate).
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from armjog.cli.calibrate.console import Console
from armjog.cli.calibrate.lerobot import import_lerobot, joint_roles
from armjog.cli.calibrate.marks import JointMarks, unit_keys
from armjog.cli.calibrate.motion import JointMotor, MoveResult
from armjog.config import ArmConfig, load_config, parse_config
from armjog.errors import ArmjogError, BackendError, BackendIOError, ConfigError, MissingExtraError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Step of +/- by default: 10 µs (about 1° on a hobby servo) or 10 ticks (0.9°).
DEFAULT_STEP = 10.0
#: How far ``check`` turns the joint, deg of motor angle.
CHECK_DEG = 3.0
#: Backups kept: FILE.bak, FILE.bak.1, ... FILE.bak.(BACKUPS - 1).
BACKUPS = 5
#: How often a sweep reads the servo, s.
SWEEP_PERIOD_S = 0.05


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "calibrate",
        help="find joint limits and zeros on the real arm and write them to the arm file",
        description="Move one joint at a time, slowly, to mark its limits and zero; the "
        "result is written into the arm file, keeping its comments. Or import a LeRobot "
        "SO-100/SO-101 calibration JSON.",
    )
    p.add_argument("--config", metavar="FILE", required=True, help="arm TOML file to update")
    p.add_argument("--joint", action="append", metavar="NAME", help="only this joint (repeatable)")
    p.add_argument("--backend", metavar="KIND", help="override the config's [backend] kind")
    p.add_argument("--step", type=float, default=DEFAULT_STEP, help="step of + and -, µs or ticks")
    p.add_argument(
        "--speed-dps", type=float, default=10.0, help="speed of every move, deg/s (default 10)"
    )
    p.add_argument("--yes", action="store_true", help="write without asking")
    p.add_argument(
        "--import-lerobot",
        metavar="CALIB",
        help="import a LeRobot calibration instead: its JSON file, or the robot's id (looked "
        "up in LeRobot's calibration/robots/so_follower/ and so101_follower/)",
    )
    p.add_argument(
        "--map",
        action="append",
        default=[],
        metavar="JOINT=MOTOR",
        help="which LeRobot motor drives a joint (default: by the joint's role, "
        "yaw=shoulder_pan, alpha=shoulder_lift, beta=elbow_flex, pitch=wrist_flex, "
        "roll=wrist_roll, gripper=gripper; then same-named joints)",
    )
    p.add_argument(
        "--angle-at-homing",
        action="append",
        default=[],
        metavar="JOINT=DEG",
        help="armjog's motor angle of the joint in the pose you held when lerobot-calibrate "
        "asked for the middle of the range (that pose reads 2047 ticks); without it the "
        "SO-101's published geometry (or the file's [arm.urdf.joints]) gives the yaw, "
        "alpha, beta, pitch and roll joints",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    path = Path(args.config)
    console = Console.standard()
    updates: dict[str, dict[str, Any]] | None
    if not math.isfinite(args.speed_dps) or args.speed_dps <= 0:
        raise ConfigError(
            [("--speed-dps", f"must be above 0, got {args.speed_dps}")], "command line"
        )
    if not math.isfinite(args.step) or args.step <= 0:
        raise ConfigError([("--step", f"must be above 0, got {args.step}")], "command line")
    if args.import_lerobot:
        updates, notes = import_lerobot(path, args.import_lerobot, args.map, args.angle_at_homing)
        kind = "feetech"
    else:
        kind = args.backend or load_config(path).backend.get("kind", "sim")
        updates, notes = interactive(path, args, console)
    if updates is None:
        print("nothing written")
        return 1
    if not updates:
        print("nothing to write")
        return 0
    text = render_updates(path, updates)
    fitted = jog_limits_to_fit(text, str(path), kind, set(updates))
    if fitted:
        # the jog limits brought in to the new range, unless that gives the file problems
        # of its own (the start pose outside them): then they are warned of, as is
        trial = {name: dict(keys) for name, keys in updates.items()}
        for name, key, value, _ in fitted:
            trial[name][key] = value
        trial_text = render_updates(path, trial)
        if not new_problems(path, trial_text, kind)[0]:
            updates, text = trial, trial_text
            notes += [note for *_, note in fitted]
    print(summary(updates))
    for note in notes:
        print(note)
    blocking, warnings = new_problems(path, text, kind)
    if blocking:
        print(f"not written: with these values {path} would have new problems:")
        for key, message in blocking:
            print(f"  {key}: {message}")
        return 1
    if not args.yes and not console.ask(f"write these to {path}? [y/N] "):
        print("nothing written")
        return 1
    write_text(path, text)
    print(f"wrote {path} (the previous version is in {path.name}.bak, older ones in .bak.1 ...)")
    if warnings:
        print(
            f"warning: {path} still has problems; armjog run, drive and serve refuse it "
            "until they are fixed (armjog check-config lists them):"
        )
        for key, message in warnings:
            print(f"  {key}: {message}")
    return 0


# -- the file ---------------------------------------------------------------------------------
def _tomlkit() -> Any:
    try:
        import tomlkit
    except ImportError as exc:
        raise MissingExtraError("armjog calibrate", "calibrate", exc) from exc
    return tomlkit


def render_updates(path: Path, updates: dict[str, dict[str, Any]]) -> str:
    """The file's text with ``[joints.NAME]`` keys set, everything else as it was."""
    tomlkit = _tomlkit()
    doc = tomlkit.parse(path.read_text(encoding="utf-8"))
    joints = doc.setdefault("joints", tomlkit.table(is_super_table=True))
    for name, keys in updates.items():
        if name not in joints:
            joints[name] = tomlkit.table()
        table = joints[name]
        for key, value in keys.items():
            if key in table:
                comment = table[key].trivia.comment if hasattr(table[key], "trivia") else ""
                table[key] = value
                if comment and hasattr(table[key], "comment"):
                    table[key].comment(comment.lstrip("# ").rstrip())
            else:
                table[key] = value
    return str(tomlkit.dumps(doc))


def _joint_maps(config: ArmConfig, kind: str) -> dict[str, Any] | None:
    """The joints' calibration maps that ``config`` gives backend ``kind`` (each joint whose
    keys have no problem), or None for a backend without calibrated units."""
    from armjog.backends import registry
    from armjog.backends.calibration import pair_joints, read_joint_calibrations

    if kind not in registry.UNITS:
        return None
    maps, _ = read_joint_calibrations(
        config.joints,
        registry.UNITS[kind],  # type: ignore[arg-type]
        config.elbow,
        pair=pair_joints(config),
    )
    return maps


def _problems_of(text: str, source: str, kind: str) -> tuple[list[tuple[str, str]], set[str]]:
    """check-config's problems of an arm file's text for backend ``kind``, and which of
    them are jog limits reaching past a calibrated range."""
    from armjog.backends import registry
    from armjog.backends.calibration import limit_problems

    try:
        config = parse_config(tomllib.loads(text), source)
    except ConfigError as exc:
        return list(exc.problems), set()
    except tomllib.TOMLDecodeError as exc:
        return [("toml", str(exc))], set()
    found = registry.validate_backend(config, kind)
    maps = _joint_maps(config, kind)
    if maps is None:
        return found, set()
    limits = limit_problems(maps, config.joints, registry.UNITS[kind])  # type: ignore[arg-type]
    limits += registry._coupled_problems(maps, config, kind)
    return found, {key for key, _ in limits}


def jog_limits_to_fit(
    text: str, source: str, kind: str, joints: set[str]
) -> list[tuple[str, str, float, str]]:
    """The jog limits of ``joints`` that reach past the calibrated range in ``text``
    (which check-config would refuse), each brought in to the range: ``(joint, key,
    value in deg, what to say)``."""
    from armjog.backends import registry
    from armjog.backends.calibration import limits_past_range

    try:
        config = parse_config(tomllib.loads(text), source)
    except (ConfigError, tomllib.TOMLDecodeError):
        return []  # new_problems names what is wrong
    maps = _joint_maps(config, kind)
    if maps is None:
        return []
    units = registry.UNITS[kind]
    return [
        (
            past.joint,
            f"{past.end}_deg",
            past.edge_deg,
            f"{past.key} = {past.edge_deg:.1f} (it was {past.limit_deg:g}): the jog limit "
            f"reached past the new range, which ends at {past.range_end_deg:.4g} deg",
        )
        for past in limits_past_range(maps, config.joints, units)  # type: ignore[arg-type]
        if past.joint in joints
    ]


def new_problems(
    path: Path, text: str, kind: str
) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """What stops ``text`` from replacing the file (problems it does not have now, other
    than jog limits reaching past a new range), and what to warn of once written (jog
    limits past the range, problems the file had already)."""
    before, _ = _problems_of(path.read_text(encoding="utf-8"), str(path), kind)
    after, limits = _problems_of(text, str(path), kind)
    blocking = [p for p in after if p not in before and p[0] not in limits]
    warnings = [p for p in after if p not in blocking]
    return blocking, warnings


def write_text(path: Path, text: str) -> None:
    """Replace the file (atomically), keeping the previous versions as FILE.bak (newest),
    FILE.bak.1, ... FILE.bak.(BACKUPS - 1)."""
    bak = path.with_name(path.name + ".bak")
    for i in range(BACKUPS - 2, 0, -1):
        older = path.with_name(f"{path.name}.bak.{i}")
        if older.exists():
            older.replace(path.with_name(f"{path.name}.bak.{i + 1}"))
    if bak.exists():
        bak.replace(path.with_name(f"{path.name}.bak.1"))
    shutil.copyfile(path, bak)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def summary(updates: dict[str, dict[str, Any]]) -> str:
    lines = ["new calibration:"]
    for name, keys in updates.items():
        lines.append(f"  [joints.{name}] " + ", ".join(f"{k} = {v!r}" for k, v in keys.items()))
    return "\n".join(lines)


# -- interactive ------------------------------------------------------------------------------
def interactive(
    path: Path, args: argparse.Namespace, console: Console
) -> tuple[dict[str, dict[str, Any]] | None, list[str]]:
    """Run the line-command flow; None if the user quit."""
    from armjog.backends import registry

    config = load_config(path)
    kind = args.backend or config.backend.get("kind", "sim")
    if kind == "sim":
        raise ConfigError(
            [("backend.kind", 'calibrate needs real servos; set [backend] kind (e.g. "feetech")')],
            str(path),
        )
    names = args.joint or list(config.joints)
    unknown = [n for n in names if n not in config.joints]
    if unknown:
        raise ConfigError(
            [("--joint", f"no joint {', '.join(unknown)}; the arm has {', '.join(config.joints)}")],
            "command line",
        )
    backend: Any = registry.make_backend(config, time.monotonic, kind, provisional=True)
    if backend.units == "ticks":
        backend.require_position_limits = False  # calibrating is how the range gets fixed
    backend.connect()
    updates: dict[str, dict[str, Any]] = {}
    notes: list[str] = []
    roles = joint_roles(config)
    try:
        console.say(
            f"armjog calibrate: {kind}, joints {', '.join(names)}; 'help' lists commands; "
            "a key stops a move"
        )
        for name in names:
            session = JointSession(
                backend, name, dict(config.joints[name].hardware), args, console, roles.get(name)
            )
            result = session.run(finished=list(updates))
            if result == "quit":
                return None, []
            if result in ("done", "write"):
                keys, more = session.marks.keys()
                if kind == "firmata":
                    more += on_firmata_grid(name, keys)
                if keys:
                    updates[name] = keys
                notes += more
            if result == "write":
                break
    finally:
        if backend.connected and getattr(backend, "on_stop", "hold") == "torque_off":
            console.say('releasing every servo now (on_stop = "torque_off"): hold the arm')
        try:
            if backend.connected:
                backend.stop()
        except BackendError as exc:
            console.say(f"warning: stop failed: {exc}")
        backend.close()
    return updates, notes


def on_firmata_grid(name: str, keys: dict[str, Any]) -> list[str]:
    """Move the marked pulse ends of joint ``name`` onto StandardFirmata's 4 µs grid,
    inward (the min up, the max down), so that the board enforces the ends itself;
    returns a note for each end moved."""
    from armjog.backends.firmata import inward_on_grid_us

    notes = []
    for key, end in (("pulse_min_us", "min"), ("pulse_max_us", "max")):
        value = keys.get(key)
        if value is None:
            continue
        grid = inward_on_grid_us(float(value), end)
        if grid != value:
            keys[key] = float(grid)
            notes.append(
                f"{name}: {key} {value:g} -> {grid} µs, inward onto StandardFirmata's 4 µs grid "
                "(its Servo library keeps limits in 4 µs steps: the board enforces this end too)"
            )
    return notes


HELP = __doc__.split("::", 1)[1].split("A goal past", 1)[0].strip("\n") if __doc__ else ""

_AMOUNT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\d\s].*)?$")
_UNIT_WORDS = {
    "ticks": "ticks",
    "tick": "ticks",
    "t": "ticks",
    "us": "us",
    "µs": "us",
    "deg": "deg",
    "degrees": "deg",
    "°": "deg",
    "d": "deg",
}


class RefusedError(ValueError):
    """A command that cannot be carried out as typed; the message says why."""


#: How each joint role's angle grows, for ``check`` (armjog's conventions: x forward,
#: y left, z up; the pair's and the pitch's angles up positive for a link pointing
#: forward). Joints without a role (a planar arm's others) are told the pair's words.
ANGLE_SENSE = {
    "yaw": "Angles grow counter-clockwise seen from above: the arm swings to its left",
    "roll": "A roll's angle grows the way the file chose (armjog sets no sense for it)",
    "gripper": "A gripper's angle grows the way the file chose (e.g. opening)",
}
PAIR_SENSE = (
    "Angles grow counterclockwise seen with the arm reaching to your right: up, for a link "
    "pointing forward"
)


class JointSession:
    """The commands for one joint (``role``: its role on the arm, None if it has none)."""

    def __init__(
        self,
        backend: Any,
        name: str,
        hardware: dict[str, Any],
        args: argparse.Namespace,
        console: Console,
        role: str | None = None,
    ) -> None:
        self.backend = backend
        self.name = name
        self.role = role
        self.hardware = hardware
        self.console = console
        self.speed_dps = float(args.speed_dps)
        self.step = float(args.step)
        self.bus = backend.units == "ticks"
        self.word = "ticks" if self.bus else "µs"
        self.unit = "ticks" if self.bus else "us"
        self.marks = JointMarks(name, backend.units, hardware)
        self.cal = backend.calibration.joints[name]
        lo_key, hi_key, zero_key = unit_keys(backend.units)
        self.has_range = lo_key in hardware and hi_key in hardware
        self.has_zero = zero_key in hardware
        self.hw_bounds = tuple(backend.spec.raw_bounds if self.bus else backend.pulse_bounds_us)
        self.window = (self.cal.lower, self.cal.upper)  # goals allowed without asking
        self.motor = JointMotor(backend, name, self.marks.units_per_deg, self.deg)

    # -- units --------------------------------------------------------------------------
    def deg(self, units: float) -> float:
        """Motor angle (deg) of a position, by the file's calibration."""
        return math.degrees(self.cal.motor_angle_from_units(units))

    def units_of(self, deg: float) -> float:
        return self.cal.units_from_motor_angle(math.radians(deg))

    def label(self, units: float) -> str:
        return f"{units:.6g} {self.word} ({self.deg(units):.1f}°)"

    def amount(self, text: str, what: str, bare: str | None) -> tuple[float, str]:
        """A number with its unit: ``("units" | "deg")``; ``bare`` is what a number alone
        means (None: it needs a unit)."""
        example = f"'{what} 2048 ticks'" if self.bus else f"'{what} 1500 us'"
        m = _AMOUNT.match(text)
        if not m:
            raise RefusedError(
                f"'{what}' needs a number and its unit, e.g. {example} or '{what} 90 deg' "
                f"(motor angle); got {text.strip()!r}"
            )
        value = float(m.group(1))
        word = (m.group(2) or "").strip().lower()
        if not math.isfinite(value):
            raise RefusedError(f"{text.strip()!r} is not a finite number")
        if not word:
            if bare is None:
                raise RefusedError(
                    f"{value:g} what? Give the unit: '{what} {value:g} {self.word}', or "
                    f"'{what} {value:g} deg' (motor angle by the file's calibration)"
                )
            return value, bare
        unit = _UNIT_WORDS.get(word)
        if unit is None:
            raise RefusedError(f"unknown unit {word!r}; use {self.word} or deg")
        if unit in ("ticks", "us"):
            if unit != self.unit:
                raise RefusedError(f"this joint's servo counts in {self.word}, not {word}")
            return value, "units"
        return value, "deg"

    # -- the hardware ---------------------------------------------------------------------
    def connected(self) -> bool:
        """Connect again after a fault (connect never moves a servo); False if it fails."""
        if self.backend.connected:
            return True
        try:
            self.backend.connect()
        except ArmjogError as exc:
            self.console.say(f"  not connected: {exc}. Fix it and try again; your marks are kept")
            return False
        self.motor.free = False
        self.console.say("  connected again (every servo holds where it is)")
        return True

    def position(self) -> float | None:
        try:
            return self.motor.position()
        except BackendIOError as exc:
            self.console.say(f"  {exc}. Your marks are kept")
            return None

    def checked_target(self, target: float) -> float | None:
        """``target`` if it may be sent: within what the hardware takes, and within the
        file's range or confirmed to go past it; else None (said why)."""
        lo, hi = self.hw_bounds
        if not lo <= target <= hi:
            self.console.say(
                f"  not moved: {target:.6g} {self.word} is outside what the "
                f"{self.backend.kind} servo takes, [{lo:g}, {hi:g}] {self.word}"
            )
            return None
        wlo, whi = self.window
        if wlo <= target <= whi:
            return target
        past = wlo - target if target < wlo else target - whi
        where = "the file's range" if self.has_range else "the servo's whole travel"
        question = (
            f"  {target:.6g} {self.word} ({self.deg(target):.1f}°) is past {where} "
            f"[{self.cal.lower:g}, {self.cal.upper:g}] by {past:.6g} {self.word} "
            f"({past / self.marks.units_per_deg:.1f}°): go there, to find a new range? [y/N] "
        )
        if not self.console.ask(question):
            self.console.say("  not moved")
            return None
        self.window = (min(wlo, target), max(whi, target))
        return target

    def move(self, target: float) -> None:
        if not self.connected():
            return
        checked = self.checked_target(target)
        if checked is None:
            return
        with self.console.keys():
            result = self.motor.move_to(
                checked,
                self.speed_dps,
                stop=self.console.key_pressed,
                show=lambda pos, goal: self.console.status(
                    f"  → {goal:.0f} {self.word}: at {self.label(pos)}   (a key stops)"
                ),
            )
        self.report(result)

    def report(self, result: MoveResult) -> None:
        self.console.say(f"  {result.message}")

    # -- the loop ---------------------------------------------------------------------------
    def banner(self) -> None:
        c = self.cal
        where = f"servo id {self.hardware['id']}" if "id" in self.hardware else ""
        for key in ("pin", "channel"):
            if key in self.hardware:
                where = f"{key} {self.hardware[key]}"
        lo_deg, hi_deg = sorted((self.deg(c.lower), self.deg(c.upper)))
        rng = (
            f"range [{c.lower:g}, {c.upper:g}] {self.word} = [{lo_deg:.1f}, {hi_deg:.1f}]°"
            if self.has_range
            else f"no range in the file yet (the servo's whole travel, [{c.lower:g}, {c.upper:g}])"
        )
        zero = (
            f"zero {c.zero:g} {self.word}, direction {c.direction:+d}"
            if self.has_zero
            else "no zero in the file yet (degrees count from the middle of its travel)"
        )
        self.console.say(f"joint {self.name}{f' ({where})' if where else ''}: {rng}; {zero}")
        if self.has_zero:
            self.console.say(
                "  before you trust these: 'check' turns it 3° and asks which way it went"
            )
        limits = getattr(self.backend, "position_limits", {}).get(self.name)
        if limits is not None and (limits[0] > c.lower or limits[1] < c.upper):
            self.console.say(
                f"  note: the servo itself takes goals in [{limits[0]}, {limits[1]}] ticks only "
                "(its Min/Max Position Limit): it will not go past them; widen them to "
                "calibrate further, or armjog will refuse the range until they hold it"
            )

    def prompt(self) -> str:
        pos = self.position() if self.bus and self.backend.connected else None
        if not self.bus:
            pos = self.backend.sent_units().get(self.name) if self.backend.connected else None
        state = "?" if pos is None else f"{pos:.6g} {self.word} = {self.deg(pos):.1f}°"
        free = ", free" if self.motor.free else ""
        return f"{self.name} [{state}{free}]> "

    def run(self, finished: list[str]) -> str:
        """Commands until ``done``, ``skip``, ``write`` or ``quit`` (returned)."""
        self.banner()
        if not self.bus and self.backend.sent_units().get(self.name) is None:
            start = 0.5 * (self.cal.lower + self.cal.upper)
            self.console.say(
                f"  the servo's position is unknown: Enter sends {start:g} µs (it moves there at "
                "its own speed; nothing can slow a hobby servo's first pulse)"
            )
            if self.console.readline() is None:
                return "quit"
            self.backend.write_units({self.name: start})
        while True:
            try:
                line = self.console.readline(self.prompt())
            except KeyboardInterrupt:
                self.console.say("")
                line = "quit"
            if line is None:
                lost = self._unwritten(finished)
                self.console.say(
                    "\ninput ended" + (f": the marks of {lost} are not written" if lost else "")
                )
                self._take_back()
                return "quit"
            cmd = line.strip()
            try:
                outcome = self.command(cmd, finished)
            except RefusedError as exc:
                self.console.say(f"  {exc}")
                continue
            except ValueError as exc:
                self.console.say(f"  {exc}")
                continue
            except BackendIOError as exc:
                self.console.say(f"  {exc}. Your marks are kept")
                continue
            if outcome is not None:
                self._take_back()
                return outcome

    def _unwritten(self, finished: list[str]) -> str:
        names = list(finished) + ([self.name] if self.marks.any else [])
        return ", ".join(names)

    def _take_back(self) -> None:
        """A joint left free is taken back where it is (no jump), and said so."""
        if self.motor.free and self.backend.connected:
            try:
                self.motor.set_free(False)
                self.console.say(f"  joint {self.name} holds again where it is (torque on)")
            except BackendIOError as exc:
                self.console.say(f"  joint {self.name} could not be taken back: {exc}")

    def command(self, cmd: str, finished: list[str]) -> str | None:
        if cmd == "":
            pos = self.position()
            if pos is not None:
                self.console.say(f"  at {self.label(pos)}")
        elif set(cmd) == {"+"} or set(cmd) == {"-"}:
            if not self.connected():
                return None
            pos = self.position()
            if pos is None:
                return None
            sign = 1 if cmd[0] == "+" else -1
            self.move(pos + sign * self.step * len(cmd))  # from where it is: moved by hand?
        elif cmd == "g" or cmd.startswith("g "):
            value, unit = self.amount(cmd[1:], "g", None)
            self.move(value if unit == "units" else self.units_of(value))
        elif cmd == "step" or cmd.startswith("step "):
            value, unit = self.amount(cmd[4:], "step", "units")
            step = abs(value) * (self.marks.units_per_deg if unit == "deg" else 1.0)
            if step <= 0:
                raise RefusedError("the step must be above 0")
            self.step = step
            per_deg = self.marks.units_per_deg
            self.console.say(f"  step = {step:.6g} {self.word} ({step / per_deg:.2f}°)")
        elif cmd in ("free", "hold"):
            if not self.bus:
                raise RefusedError("hobby servos cannot report a position moved by hand; use + - g")
            if self.connected():
                self.motor.set_free(cmd == "free")
                if cmd == "free":
                    self.console.say(
                        f"  torque off on joint {self.name} only: move it by hand (the other "
                        "joints hold)"
                    )
                else:
                    self.console.say("  torque on: it holds where it is")
        elif cmd == "sweep":
            self.sweep()
        elif cmd == "check":
            self.check_direction()
        elif cmd in ("low", "high"):
            pos = self.position()
            if pos is not None:
                setattr(self.marks, cmd, pos)
                self.console.say(f"  {cmd} limit = {self.label(pos)}")
        elif cmd == "at" or cmd.startswith("at "):
            try:
                deg = float(cmd[2:])
            except ValueError:
                raise RefusedError(
                    f"'at' needs the angle in degrees, e.g. 'at 90'; got {cmd[2:].strip()!r}"
                ) from None
            if not math.isfinite(deg):
                raise RefusedError("the angle must be a finite number of degrees")
            pos = self.position()
            if pos is not None:
                self.console.say("  " + self.marks.mark_angle(pos, deg))
        elif cmd == "done":
            self.marks.keys()  # raises if the marks make no sense
            return "done"
        elif cmd == "skip":
            return "skip"
        elif cmd == "write":
            if self.marks.any:
                self.marks.keys()
            return "write"
        elif cmd == "quit":
            lost = self._unwritten(finished)
            if lost and not self.console.ask(
                f"  quit without writing the marks of {lost}? ('write' writes them) [y/N] "
            ):
                return None
            return "quit"
        elif cmd in ("help", "?"):
            self.console.say(HELP)
        else:
            raise RefusedError(f"unknown command {cmd!r}; 'help' lists them")
        return None

    def sweep(self) -> None:
        """Free the joint; record the lowest and highest positions it is moved to by hand
        until a key; take it back; offer them as the limits."""
        if not self.bus:
            raise RefusedError("hobby servos cannot report a position moved by hand")
        if not self.connected():
            return
        self.motor.set_free(True)
        self.console.say(
            f"  sweep: torque off on joint {self.name} only; move it by hand to both ends of "
            "its travel, then press a key (Enter)"
        )
        lo = hi = None
        try:
            with self.console.keys():
                while True:
                    pos = float(self.backend.read_units()[self.name])
                    lo = pos if lo is None else min(lo, pos)
                    hi = pos if hi is None else max(hi, pos)
                    self.console.status(
                        f"  sweep {self.name}: min {lo:.6g} | now {pos:.6g} | max {hi:.6g} "
                        f"{self.word}   ({self.deg(pos):.1f}°)"
                    )
                    if self.console.key_pressed(line_on_pipe=True):
                        break
                    time.sleep(SWEEP_PERIOD_S)
        except KeyboardInterrupt:
            pass
        except BackendIOError as exc:
            self.console.say(f"  the sweep was stopped: {exc}. Your marks are kept")
            return
        self.console.end_status()
        self._take_back()
        if lo is None or hi is None or hi - lo < 1:
            self.console.say("  it was not moved: no limits found")
            return
        self.console.say(f"  swept from {self.label(lo)} to {self.label(hi)}")
        if self.console.ask("  mark these as the low and high limits? [Y/n] ", default=True):
            self.marks.low, self.marks.high = lo, hi
            self.console.say(f"  low limit = {lo:.6g}, high limit = {hi:.6g} {self.word}")

    def check_direction(self) -> None:
        """Turn the joint a little the way its angle grows (by the file), ask which way it
        went, turn it back."""
        if not self.connected():
            return
        start = self.position()
        if start is None:
            return
        delta = self.cal.direction * self.marks.units_per_deg * CHECK_DEG
        grows = True
        lo, hi = self.window
        if not lo <= start + delta <= hi:
            delta, grows = -delta, False
        if not lo <= start + delta <= hi:
            raise RefusedError("no room to turn it 3° either way inside the range; move it first")
        self.console.say(
            f"  check: joint {self.name} turns {CHECK_DEG:g}° the way its angle "
            f"{'grows' if grows else 'falls'} by the file (direction {self.cal.direction:+d}), "
            f"then back. {ANGLE_SENSE.get(self.role or '', PAIR_SENSE)}"
        )
        self.move(start + delta)
        answer = self.console.readline(
            f"  did it turn the way its angle {'grows' if grows else 'falls'}? "
            "[y / n: the other way / Enter: not sure] "
        )
        self.move(start)
        answer = (answer or "").strip().lower()
        if answer in ("y", "yes"):
            self.console.say(f"  direction {self.cal.direction:+d} confirmed")
        elif answer in ("n", "no"):
            self.marks.direction = -self.cal.direction
            self.console.say(
                f"  the file's direction is wrong: it will be written as "
                f"{self.marks.direction:+d}; mark the zero again ('at DEG' at an angle you know)"
            )
        else:
            self.console.say("  nothing changed; 'check' again, or mark two angles with 'at DEG'")


def main() -> None:  # pragma: no cover - for python -m
    from armjog.cli.main import main as cli_main

    sys.exit(cli_main(["calibrate", *sys.argv[1:]]))
