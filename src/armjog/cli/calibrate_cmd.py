"""``armjog calibrate``: find each joint's limits and zero on the real arm, one joint at a
time, and write them into the arm file keeping its comments and layout (tomlkit).

Line commands (type, then Enter), so a script can drive it through a pipe::

    +  -         move by one step (+++ for three); hobby servos step in µs, bus servos in ticks
    g N          go to N (µs or ticks) slowly, at --speed-dps
    step N       set the step
    free / hold  torque off (move the joint by hand) / on again   (bus servos only)
    (Enter)      show where the joint is
    low / high   mark the present position as the joint's low / high limit
    at DEG       mark: the motor angle is DEG degrees now (mark two angles to also get the
                 direction and, for hobby servos, the µs per degree)
    done         finish this joint; skip: leave it unchanged; quit: stop, write nothing

``--import-lerobot CALIB.json`` instead reads a LeRobot SO-100/SO-101 calibration
(``{motor: {id, drive_mode, homing_offset, range_min, range_max}}``).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from armjog.backends.calibration import DEFAULT_TICKS_PER_REV, DEFAULT_US_PER_DEG
from armjog.config import load_config
from armjog.errors import ArmjogError, BackendError, ConfigError, MissingExtraError

#: Step of +/- by default: 10 µs (about 1° on a hobby servo) or 10 ticks (0.9°).
DEFAULT_STEP = 10.0
#: LeRobot's half-turn homing puts the "middle" pose at this raw position.
LEROBOT_HOMING_TICKS = 2047
LEROBOT_KEYS = ("id", "drive_mode", "homing_offset", "range_min", "range_max")
#: Default LeRobot SO-100/SO-101 motor for the planar joints.
LEROBOT_DEFAULT_MAP = {"alpha": "shoulder_lift", "beta": "elbow_flex"}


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
        "--speed-dps", type=float, default=10.0, help="speed of 'g' moves, deg/s (default 10)"
    )
    p.add_argument("--yes", action="store_true", help="write without asking")
    p.add_argument(
        "--import-lerobot", metavar="CALIB_JSON", help="import a LeRobot calibration file instead"
    )
    p.add_argument(
        "--map",
        action="append",
        default=[],
        metavar="JOINT=MOTOR",
        help="which LeRobot motor drives a joint (default alpha=shoulder_lift, "
        "beta=elbow_flex, and same-named joints)",
    )
    p.add_argument(
        "--angle-at-homing",
        action="append",
        default=[],
        metavar="JOINT=DEG",
        help="the joint's motor angle in the pose you held when lerobot-calibrate asked for "
        "the middle of the range (that pose reads 2047 ticks)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    path = Path(args.config)
    updates: dict[str, dict[str, Any]] | None
    if args.import_lerobot:
        updates, notes = import_lerobot(
            path, Path(args.import_lerobot), args.map, args.angle_at_homing
        )
    else:
        updates, notes = interactive(path, args, sys.stdin, sys.stdout)
    if updates is None:
        print("nothing written")
        return 1
    if not updates:
        print("nothing to write")
        return 0
    print(summary(updates))
    for note in notes:
        print(note)
    if not args.yes and not ask(f"write these to {path}? [y/N] ", sys.stdin, sys.stdout):
        print("nothing written")
        return 1
    write_updates(path, updates)
    print(f"wrote {path} (the previous version is in {path.name}.bak)")
    return 0


# -- the file ---------------------------------------------------------------------------------
def _tomlkit() -> Any:
    try:
        import tomlkit
    except ImportError as exc:
        raise MissingExtraError("armjog calibrate", "calibrate", exc) from exc
    return tomlkit


def write_updates(path: Path, updates: dict[str, dict[str, Any]]) -> None:
    """Set ``[joints.NAME]`` keys in the file, keeping everything else as it was."""
    tomlkit = _tomlkit()
    text = path.read_text(encoding="utf-8")
    doc = tomlkit.parse(text)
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
    shutil.copyfile(path, path.with_name(path.name + ".bak"))
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(tomlkit.dumps(doc), encoding="utf-8")
    tmp.replace(path)


def summary(updates: dict[str, dict[str, Any]]) -> str:
    lines = ["new calibration:"]
    for name, keys in updates.items():
        lines.append(f"  [joints.{name}] " + ", ".join(f"{k} = {v!r}" for k, v in keys.items()))
    return "\n".join(lines)


def ask(prompt: str, stdin: TextIO, stdout: TextIO) -> bool:
    stdout.write(prompt)
    stdout.flush()
    return stdin.readline().strip().lower() in ("y", "yes")


# -- LeRobot import -------------------------------------------------------------------------
def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise ConfigError([(what, f"expected NAME=VALUE, got {item!r}")], "command line")
        out[key.strip()] = value.strip()
    return out


def import_lerobot(
    path: Path, calib_path: Path, maps: list[str], angles: list[str]
) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Calibration keys from a LeRobot SO-100/SO-101 calibration JSON.

    LeRobot's half-turn homing writes ``homing_offset`` into each servo so that the pose
    held during calibration reads 2047; ``range_min``/``range_max`` are the recorded
    travel in those ticks. The model angle of that pose is not in the file: give it with
    ``--angle-at-homing``, or check the guessed zero with ``armjog calibrate``.
    """
    config = load_config(path)
    try:
        data = json.loads(calib_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError([("file", f"cannot read {calib_path}: {exc}")], str(calib_path)) from None
    problems = []
    if not isinstance(data, dict):
        problems.append(("file", "expected an object {motor: {id, drive_mode, ...}}"))
        data = {}
    for motor, entry in data.items():
        if not isinstance(entry, dict):
            problems.append((motor, "expected an object with " + ", ".join(LEROBOT_KEYS)))
            continue
        for key in LEROBOT_KEYS:
            if not isinstance(entry.get(key), int) or isinstance(entry.get(key), bool):
                problems.append(
                    (f"{motor}.{key}", f"missing or not a whole number: {entry.get(key)!r}")
                )
    if problems:
        raise ConfigError(problems, str(calib_path))
    mapping = {j: m for j, m in LEROBOT_DEFAULT_MAP.items() if j in config.joints and m in data}
    mapping.update({j: j for j in config.joints if j in data})
    mapping.update(_pairs(maps, "--map"))
    bad = [
        (f"--map {j}", f"no joint {j!r} in the config") for j in mapping if j not in config.joints
    ]
    bad += [
        (f"--map {j}", f"no motor {m!r} in {calib_path.name}; it has {', '.join(data)}")
        for j, m in mapping.items()
        if m not in data
    ]
    given = {k: float(v) for k, v in _pairs(angles, "--angle-at-homing").items()}
    bad += [(f"--angle-at-homing {j}", "not a mapped joint") for j in given if j not in mapping]
    if bad:
        raise ConfigError(bad, "command line")
    k_deg = DEFAULT_TICKS_PER_REV / 360.0
    updates: dict[str, dict[str, Any]] = {}
    notes = []
    for joint, motor in mapping.items():
        entry = data[motor]
        direction = -1 if entry["drive_mode"] else 1
        if joint in given:
            zero = LEROBOT_HOMING_TICKS - direction * k_deg * given[joint]
        else:
            jc = config.joints[joint]
            angle = 0.5 * (math.degrees(jc.min_rad) + math.degrees(jc.max_rad))
            middle = 0.5 * (entry["range_min"] + entry["range_max"])
            zero = middle - direction * k_deg * angle
            notes.append(
                f"CHECK {joint}: the zero is a guess (the middle of its jog limits, {angle:g} deg, "
                f"at the middle of the recorded range, {middle:g} ticks) and so is the "
                f"direction {direction:+d}; give --angle-at-homing, or run 'armjog calibrate "
                f"--config {path} --joint {joint}', 'free', and mark two angles with 'at DEG'"
            )
        keys: dict[str, Any] = {
            "id": entry["id"],
            "raw_min": entry["range_min"],
            "raw_max": entry["range_max"],
            "raw_zero": round(zero, 1),
            "direction": direction,
            "homing_offset_raw": entry["homing_offset"],
        }
        if joint == "beta" and motor == "elbow_flex":
            keys["motor_angle"] = "relative"  # the SO-10x elbow servo sits at the elbow
        updates[joint] = keys
    if config.backend.get("kind") != "feetech":
        notes.append('note: set [backend] kind = "feetech" and port = "..." to drive this arm')
    return updates, notes


# -- interactive ------------------------------------------------------------------------------
class JointSession:
    """Marks for one joint, and what they make of its calibration keys."""

    def __init__(self, name: str, units: str, hardware: dict[str, Any]) -> None:
        self.name = name
        self.units = units
        self.hardware = hardware
        self.low: float | None = None
        self.high: float | None = None
        self.angles: list[tuple[float, float]] = []  # (units, deg)

    @property
    def units_per_deg(self) -> float:
        if self.units == "us":
            return float(self.hardware.get("us_per_deg", DEFAULT_US_PER_DEG))
        return float(self.hardware.get("ticks_per_rev", DEFAULT_TICKS_PER_REV)) / 360.0

    def keys(self) -> tuple[dict[str, Any], list[str]]:
        """The new keys and notes; raises ValueError if the marks do not make sense."""
        pwm = self.units == "us"
        lo_key, hi_key, zero_key = (
            ("pulse_min_us", "pulse_max_us", "pulse_zero_us")
            if pwm
            else ("raw_min", "raw_max", "raw_zero")
        )
        out: dict[str, Any] = {}
        notes: list[str] = []
        fmt = (lambda v: round(v, 1)) if pwm else (lambda v: round(v))
        if (self.low is None) != (self.high is None):
            raise ValueError("mark both limits ('low' and 'high'), or neither")
        if self.low is not None and self.high is not None:
            lo, hi = sorted((self.low, self.high))
            if hi - lo < 1:
                raise ValueError(f"the limits are the same ({lo:g}); move between marks")
            out[lo_key], out[hi_key] = fmt(lo), fmt(hi)
        direction = int(self.hardware.get("direction", 1))
        k = self.units_per_deg
        if len(self.angles) >= 2:
            us = [u for u, _ in self.angles]
            ds = [d for _, d in self.angles]
            mu, md = sum(us) / len(us), sum(ds) / len(ds)
            var = sum((d - md) ** 2 for d in ds)
            if var < 1e-6:
                raise ValueError("mark two different angles")
            slope = sum((u - mu) * (d - md) for u, d in self.angles) / var
            direction = 1 if slope > 0 else -1
            if pwm:
                k = abs(slope)
                out["us_per_deg"] = round(k, 4)
            elif not 0.9 < abs(slope) / k < 1.1:
                notes.append(
                    f"CHECK {self.name}: the marks give {abs(slope):.3f} ticks/deg, the servo has "
                    f"{k:.3f}; were the angles measured right?"
                )
            out["direction"] = direction
        if self.angles:
            zero = sum(u - direction * k * d for u, d in self.angles) / len(self.angles)
            out[zero_key] = fmt(zero)
        return out, notes


def _say(stdout: TextIO, text: str) -> None:
    stdout.write(text + "\n")
    stdout.flush()


def interactive(
    path: Path, args: argparse.Namespace, stdin: TextIO, stdout: TextIO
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
    backend.connect()
    updates: dict[str, dict[str, Any]] = {}
    notes: list[str] = []
    try:
        _say(stdout, f"armjog calibrate: {kind}, joints {', '.join(names)}; 'help' lists commands")
        for name in names:
            session = JointSession(name, backend.units, dict(config.joints[name].hardware))
            result = _joint_loop(backend, session, args, stdin, stdout)
            if result == "quit":
                return None, []
            if result == "done":
                keys, more = session.keys()
                if keys:
                    updates[name] = keys
                notes += more
    finally:
        try:
            backend.stop()
        except BackendError as exc:
            _say(stdout, f"warning: stop failed: {exc}")
        backend.close()
    return updates, notes


HELP = __doc__.split("::", 1)[1].split("``--import", 1)[0].rstrip() if __doc__ else ""


def _joint_loop(
    backend: Any, s: JointSession, args: argparse.Namespace, stdin: TextIO, stdout: TextIO
) -> str:
    bus = backend.units == "ticks"
    word = "µs" if not bus else "ticks"
    lo, hi = backend.pulse_bounds_us if not bus else backend.spec.raw_bounds
    step = float(args.step)

    def where() -> float | None:
        if bus:
            return float(backend.read_units()[s.name])
        return backend.sent_units().get(s.name)

    _say(stdout, f"joint {s.name}:")
    pos = where()
    if pos is None:
        j = backend.calibration.joints[s.name]
        start = 0.5 * (j.lower + j.upper)
        _say(
            stdout,
            f"  the servo's position is unknown: Enter sends {start:g} {word} "
            "(it moves there at its own speed; nothing can slow a hobby servo's first pulse)",
        )
        if not stdin.readline():
            return "quit"
        backend.write_units({s.name: start})
        pos = start
    _say(stdout, f"  at {pos:g} {word}")

    def now(last: float) -> float:
        current = where()
        return last if current is None else current

    def go(target: float) -> float:
        target = min(max(target, lo), hi)
        current = where()
        if current is None:
            current = target
        rate = float(args.speed_dps) * s.units_per_deg  # units/s
        period = 0.02
        while abs(target - current) > 1e-9:
            current += max(-rate * period, min(rate * period, target - current))
            backend.write_units({s.name: current})
            time.sleep(period)
        return target

    while True:
        stdout.write(f"{s.name} [{pos:g} {word}]> ")
        stdout.flush()
        line = stdin.readline()
        if not line:
            _say(stdout, "")
            return "quit"
        cmd = line.strip()
        try:
            if cmd == "":
                pos = now(pos)
                _say(stdout, f"  at {pos:g} {word}")
            elif set(cmd) == {"+"} or set(cmd) == {"-"}:
                sign = 1 if cmd[0] == "+" else -1
                # from where the joint is now: it may have been moved by hand
                pos = min(max(now(pos) + sign * step * len(cmd), lo), hi)
                backend.write_units({s.name: pos})
            elif cmd.startswith("g "):
                pos = go(float(cmd[2:]))
            elif cmd.startswith("step "):
                step = abs(float(cmd[5:]))
                _say(stdout, f"  step = {step:g} {word}")
            elif cmd in ("free", "hold"):
                if not bus:
                    _say(stdout, "  hobby servos cannot report a position moved by hand; use + - g")
                    continue
                backend.set_torque(cmd == "hold")
                _say(stdout, "  torque " + ("on" if cmd == "hold" else "off: move it by hand"))
            elif cmd in ("low", "high"):
                pos = now(pos)
                setattr(s, cmd, pos)
                _say(stdout, f"  {cmd} limit = {pos:g} {word}")
            elif cmd.startswith("at "):
                deg = float(cmd[3:])
                if not math.isfinite(deg):
                    raise ValueError("the angle must be a finite number of degrees")
                pos = now(pos)
                s.angles.append((pos, deg))
                _say(stdout, f"  marked {deg:g} deg at {pos:g} {word}")
            elif cmd == "done":
                s.keys()  # raises if the marks make no sense
                return "done"
            elif cmd in ("skip", "quit"):
                return cmd
            elif cmd in ("help", "?"):
                _say(stdout, HELP)
            else:
                _say(stdout, f"  unknown command {cmd!r}; 'help' lists them")
        except ValueError as exc:
            _say(stdout, f"  {exc}")
        except ArmjogError:
            raise
