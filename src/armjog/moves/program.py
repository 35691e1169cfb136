r"""Programs: a TOML file of steps, checked line by line, planned into one trajectory.

A program looks like this (positions in m in the arm's base frame, speeds in m/s; points
are [x, y] for a planar arm and [x, y, z] for a spatial one, x forward, y left, z up)::

    [program]
    name = "square"
    speed_mps = 0.1           # default speed of moves (optional)
    corner_m = 0.002          # default corner rounding of waypoint paths (optional)

    [gripper]                 # optional: the joint and its open/closed angles
    joint = "gripper"
    open_deg = 60.0
    closed_deg = 5.0

    [[step]]
    move_to = [0.10, 0.20]    # get there: a straight line, or through joint space
    elbow = "up"              # optional: end with the elbow above the base-to-tip line
                              # (pitch_deg = 0: the tool's pitch at the end, arms with a
                              # wrist pitch joint; any motion step takes it)
    [[step]]
    line_to = [0.10, 0.10]    # a straight line, or an error saying where it fails
    speed_mps = 0.05          # for this step only
    [[step]]
    arc = { via = [0.15, 0.05], to = [0.20, 0.10] }   # or { center = [x, y], to = [x, y],
    [[step]]                                          #      direction = "ccw" | "cw" }
    waypoints = [[0.2, 0.2], [0.1, 0.2]]              # or { center = ..., sweep_deg = 90 }
                                                      # (in space: axis = [x, y, z] too)
    [[step]]
    gripper = "close"
    [[step]]
    wait_s = 0.5
    [[step]]
    speed_mps = 0.2           # a step of its own: the speed of the moves after it

Every step has exactly one action key (:data:`ACTIONS`) and may carry options
(:data:`OPTIONS`). :func:`parse_program` reports every problem at once, each with its
line and key (:class:`ProgramError`); :func:`plan_program` then plans every step from
the arm's pose on and stops at the first one that cannot be done
(:class:`StepPathError`, again with the line).
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armjog.config import ArmConfig
from armjog.errors import ArmjogError, InputError, PathError
from armjog.moves.paths import Arc, Line, Point, Segment, check_point, waypoint_path
from armjog.moves.planner import Plan, Planner
from armjog.moves.trajectory import Item, Timeline, hold, move, ramp_time_s

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Action keys: exactly one per step.
ACTIONS: dict[str, str] = {
    "move_to": "[x, y] (planar arm) or [x, y, z] in m: go there (a line, or through joint "
    "space where needed)",
    "line_to": "[x, y] or [x, y, z] in m: a straight line there",
    "arc": "{via = P, to = P} or {center = P, to = P, "
    'direction = "ccw"|"cw"} or {center = P, sweep_deg = angle}, P a point [x, y] or '
    "[x, y, z] (in space an arc about a center turns about axis = [x, y, z], default up)",
    "waypoints": "[[x, y], ...] or [[x, y, z], ...] in m: lines through them, corners "
    "rounded by corner_m",
    "wait_s": "seconds to wait, 0 to 3600",
    "gripper": '"open" or "close"',
    "speed_mps": "the speed of the moves after this step, m/s (alone in its step)",
}
#: Options a motion step may carry.
OPTIONS: dict[str, str] = {
    "speed_mps": "speed of this step, m/s",
    "route": '"cartesian" (refuse unreachable paths) or "joint" (go round through joint space)',
    "corner_m": "corner rounding of waypoints, m",
    "elbow": 'move_to only: "up" or "down", the side the elbow ends on (default: as it is)',
    "pitch_deg": "the tool's pitch at the end of the step, deg above the horizontal (arms "
    "with a wrist pitch joint; it turns in proportion to the distance; default: held)",
    "label": "a name for the step, shown in progress and errors",
}
MOTIONS = ("move_to", "line_to", "arc", "waypoints")
PROGRAM_KEYS = {
    "name": "a name for the program",
    "speed_mps": "default speed of moves, m/s",
    "corner_m": "default corner rounding of waypoint paths, m",
    "route": 'default route of line_to, arc and waypoints: "cartesian" or "joint"',
}
GRIPPER_KEYS = {
    "joint": 'name of the gripper joint in the arm config (default "gripper")',
    "open_deg": "angle of the open gripper, deg (default: the joint's max_deg)",
    "closed_deg": "angle of the closed gripper, deg (default: the joint's min_deg)",
}
TABLES = ("program", "gripper", "step")
ARC_KEYS = ("via", "to", "center", "direction", "sweep_deg", "axis")

#: Longest wait step, s: longer is a typo (a millisecond count), not a plan.
MAX_WAIT_S = 3600.0

#: Gripper steps wait this long after the joint's ramp is done, s.
GRIPPER_SETTLE_S = 0.05

#: Deepest nesting of arrays and inline tables (a list of points nests 2 deep).
MAX_NESTING = 20

#: Most parts of a dotted key or table name (``step.arc`` has 2).
MAX_KEY_PARTS = 16

#: Most digits in one run of a number (a float's integer or fraction part).
MAX_NUMBER_DIGITS = 100


# ---------------------------------------------------------------------- errors
@dataclass(frozen=True)
class Problem:
    """One problem in a program file: its line (1-based; 0 if unknown), key, message."""

    line: int
    key: str
    message: str

    def format(self, source: str) -> str:
        where = f"{source}:{self.line}" if self.line else source
        return f"{where}: {self.key}: {self.message}" if self.key else f"{where}: {self.message}"


class ProgramError(ArmjogError, ValueError):
    """A program file is invalid.

    Attributes:
        problems: Every problem found, each with its line and key.
        source: The file's name.
    """

    def __init__(self, problems: list[Problem], source: str = "program") -> None:
        self.problems = list(problems)
        self.source = source
        if len(self.problems) == 1:
            text = self.problems[0].format(source)
        else:
            text = f"{source}: {len(self.problems)} problems\n" + "\n".join(
                "  " + p.format(source) for p in self.problems
            )
        super().__init__(text)

    @property
    def line(self) -> int:
        """Line of the first problem."""
        return self.problems[0].line if self.problems else 0


class StepPathError(ProgramError, PathError):
    """A step of a program cannot be carried out within the arm's limits.

    Attributes:
        step: The step's 1-based index; line: its line; where: as in :class:`PathError`.
    """

    def __init__(self, step: int, line: int, key: str, message: str, where: str, source: str):
        self.step = step
        self.where = where
        ProgramError.__init__(self, [Problem(line, key, message)], source)


# ---------------------------------------------------------------------- line locator
_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\"' ]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*')\s*(\.|=)")


class KeyLines:
    """Maps a key path in a TOML document to the line it is on.

    TOML parsers report line numbers only for syntax errors; this scans the text for
    table headers (``[program]``, ``[[step]]`` — the n-th one is ``("step", n)``) and
    ``key =`` lines at the start of a line, skipping the insides of multi-line arrays,
    inline tables and strings. Paths look like ``("step", 2, "line_to")``.
    """

    def __init__(self, text: str) -> None:
        self.lines: dict[tuple[Any, ...], int] = {}
        counts: dict[str, int] = {}
        table: tuple[Any, ...] = ()
        depth = 0
        in_string: str | None = None
        for number, raw in enumerate(text.splitlines(), start=1):
            if in_string is None and depth == 0:
                m = _HEADER.match(raw)
                if m:
                    name = m.group(2).strip().strip("\"'")
                    if m.group(1) == "[[":
                        counts[name] = counts.get(name, 0) + 1
                        table = (name, counts[name])
                        self.lines.setdefault((name,), number)
                    else:
                        table = tuple(name.split("."))
                    self.lines.setdefault(table, number)
                    continue
                k = _KEY.match(raw)
                if k:
                    key = k.group(1).strip("\"'")
                    self.lines.setdefault((*table, key), number)
            depth, in_string = _scan(raw, depth, in_string)

    def line(self, *path: Any) -> int:
        """The line of ``path``, or of its nearest enclosing table; 0 if unknown."""
        p = tuple(path)
        while p:
            if p in self.lines:
                return self.lines[p]
            p = p[:-1]
        return 0


def _scan(raw: str, depth: int, in_string: str | None) -> tuple[int, str | None]:
    """Bracket depth and open multi-line string after one line of TOML."""
    i = 0
    n = len(raw)
    while i < n:
        if in_string is not None:
            j = raw.find(in_string, i)
            if j < 0:
                return depth, in_string
            i = j + len(in_string)
            in_string = None
            continue
        c = raw[i]
        if c == "#":
            break
        if raw.startswith('"""', i) or raw.startswith("'''", i):
            in_string = raw[i : i + 3]
            i += 3
            continue
        if c in "\"'":
            j = i + 1
            while j < n and raw[j] != c:
                j += 2 if c == '"' and raw[j] == "\\" else 1
            i = j + 1
            continue
        if c in "[{":
            depth += 1
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1
    return depth, in_string


_BARE_KEY_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def shape_problems(text: str) -> list[Problem]:
    """What makes ``text`` costly to parse, found in one pass before any TOML parser
    sees it: arrays or inline tables nested more than :data:`MAX_NESTING` deep, a
    dotted key of more than :data:`MAX_KEY_PARTS` parts, a number of more than
    :data:`MAX_NUMBER_DIGITS` digits (TOML parsers recurse on nesting, take time and
    memory that grow with the square of a dotted key's length, and refuse integers
    past 4300 digits with an error that has no line). At most one problem of each
    kind, with its line. Strings and comments are skipped; time is linear in the text.
    """
    problems: dict[str, Problem] = {}

    def note(kind: str, line: int, message: str) -> None:
        problems.setdefault(kind, Problem(line, "", message))

    depth = 0
    in_string: str | None = None  # the delimiter of an open multi-line string
    for number, raw in enumerate(text.splitlines(), start=1):
        header = in_string is None and depth == 0 and raw.lstrip().startswith("[")
        dots = digits = 0
        i, n = 0, len(raw)
        while i < n:
            if in_string is not None:
                j = raw.find(in_string, i)
                if j < 0:
                    break
                i, in_string = j + 3, None
                continue
            c = raw[i]
            if c == "#":
                break
            if c in "\"'":
                if raw.startswith(c * 3, i):
                    in_string = c * 3
                    i += 3
                    continue
                j = i + 1
                while j < n and raw[j] != c:
                    j += 2 if c == '"' and raw[j] == "\\" else 1
                i = j + 1
                digits = 0
                continue
            if c.isdigit() or c == "_":
                digits += 1
                if digits > MAX_NUMBER_DIGITS:
                    note(
                        "digits",
                        number,
                        f"a number with more than {MAX_NUMBER_DIGITS} digits; positions are "
                        "in m and speeds in m/s (e.g. 0.25)",
                    )
            else:
                digits = 0
            if c == ".":
                dots += 1
                if dots >= MAX_KEY_PARTS:
                    note(
                        "dots",
                        number,
                        f"a dotted key of more than {MAX_KEY_PARTS} parts; a program's keys "
                        "have one or two (step.arc, program.speed_mps)",
                    )
            elif c not in _BARE_KEY_CHARS and c not in " \t":
                dots = 0
            if not header and c in "[{":
                depth += 1
                if depth > MAX_NESTING:
                    note(
                        "depth",
                        number,
                        f"arrays or inline tables nested more than {MAX_NESTING} deep; a "
                        "program needs at most 2 (a list of points [[x, y], ...])",
                    )
            elif not header and c in "]}":
                depth = max(0, depth - 1)
            i += 1
    return list(problems.values())


# ---------------------------------------------------------------------- steps
@dataclass(frozen=True)
class Step:
    """One parsed step.

    Attributes:
        index: 1-based position in the program.
        line: Line of its ``[[step]]`` header.
        kind: The action key (one of :data:`ACTIONS`).
        value: The action's value, validated: a point, a list of points, an arc
            description, seconds, "open"/"close", or a speed.
        options: Validated options (speed_mps, route, corner_m, label).
        key_lines: Lines of the step's keys, for messages.
    """

    index: int
    line: int
    kind: str
    value: Any
    options: dict[str, Any] = field(default_factory=dict)
    key_lines: dict[str, int] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """A short description: the label option, or the action and its target."""
        if "label" in self.options:
            return str(self.options["label"])
        v = self.value
        if self.kind in ("move_to", "line_to"):
            return f"{self.kind} {_fmt(v)}"
        if self.kind == "arc":
            end = v.get("to")
            return "arc" if end is None else f"arc to {_fmt(end)}"
        if self.kind == "waypoints":
            return f"waypoints ({len(v)} points)"
        if self.kind == "wait_s":
            return f"wait {v:g} s"
        if self.kind == "gripper":
            return f"gripper {v}"
        return f"speed {v:g} m/s"

    def line_of(self, key: str) -> int:
        return self.key_lines.get(key, self.line)


def _fmt(p: Point) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in p) + ")"


@dataclass(frozen=True)
class Program:
    """A parsed program: settings and steps (see the module docstring)."""

    steps: tuple[Step, ...]
    name: str = ""
    speed_mps: float | None = None
    corner_m: float = 0.0
    route: str = "cartesian"
    gripper: dict[str, Any] = field(default_factory=dict)
    source: str = "program"
    lines: dict[str, int] = field(default_factory=dict)


class _Checker:
    def __init__(self, keys: KeyLines) -> None:
        self.keys = keys
        self.problems: list[Problem] = []

    def problem(self, path: tuple[Any, ...], key: str, message: str) -> None:
        self.problems.append(Problem(self.keys.line(*path), key, message))

    def number(
        self,
        value: Any,
        path: tuple[Any, ...],
        key: str,
        what: str,
        *,
        minimum: float = 0.0,
        strict: bool = True,
    ) -> float | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.problem(path, key, f"must be a number ({what}), got {value!r}")
            return None
        number = float(value)
        if not math.isfinite(number) or number < minimum or (strict and number == minimum):
            bound = f"> {minimum:g}" if strict else f">= {minimum:g}"
            self.problem(path, key, f"must be a finite number {bound} ({what}), got {value!r}")
            return None
        return number

    def point(self, value: Any, path: tuple[Any, ...], key: str) -> Point | None:
        try:
            return check_point(key, value)
        except InputError:
            self.problem(
                path,
                key,
                f"must be a point [x, y] in m (a planar arm) or [x, y, z] (a spatial arm), "
                f"got {value!r}",
            )
            return None


def parse_program(text: str, source: str = "program") -> Program:
    """Parse and validate a program's text (no arm needed).

    Raises:
        ProgramError: listing every problem, each with its line and key.
    """
    shape = shape_problems(text)
    if shape:
        raise ProgramError(shape, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        line = int(m.group(1)) if m else 0
        if not m and "end of document" in str(exc):
            line = len(text.splitlines())
        raise ProgramError([Problem(line, "", f"not valid TOML: {exc}")], source) from None
    except (ValueError, RecursionError, MemoryError) as exc:  # past what the scan catches
        reason = type(exc).__name__ if isinstance(exc, MemoryError) else str(exc)
        raise ProgramError(
            [Problem(0, "", f"cannot be read as a program ({reason}); keep it to plain steps")],
            source,
        ) from None
    keys = KeyLines(text)
    ck = _Checker(keys)
    for key in data:
        if key not in TABLES:
            hint = "; steps are [[step]] tables" if key in ("steps", "steps_", "move") else ""
            ck.problem((key,), key, f"unknown table or key; known: {', '.join(TABLES)}{hint}")

    settings = data.get("program", {})
    name, speed, corner, route = "", None, 0.0, "cartesian"
    if not isinstance(settings, dict):
        ck.problem(("program",), "program", "must be a table [program]")
        settings = {}
    for key, value in settings.items():
        path = ("program", key)
        if key == "name":
            name = str(value)
        elif key == "speed_mps":
            speed = ck.number(value, path, "program.speed_mps", "m/s")
        elif key == "corner_m":
            corner = ck.number(value, path, "program.corner_m", "m", strict=False) or 0.0
        elif key == "route":
            if value not in ("cartesian", "joint"):
                ck.problem(path, "program.route", f'must be "cartesian" or "joint", got {value!r}')
            else:
                route = value
        else:
            ck.problem(path, f"program.{key}", "unknown key; known: " + ", ".join(PROGRAM_KEYS))

    gripper = data.get("gripper", {})
    if not isinstance(gripper, dict):
        ck.problem(("gripper",), "gripper", "must be a table [gripper]")
        gripper = {}
    grip: dict[str, Any] = {}
    for key, value in gripper.items():
        path = ("gripper", key)
        if key == "joint":
            if not isinstance(value, str):
                ck.problem(path, "gripper.joint", f"must be a joint name, got {value!r}")
            else:
                grip["joint"] = value
        elif key in ("open_deg", "closed_deg"):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                ck.problem(path, f"gripper.{key}", f"must be an angle in deg, got {value!r}")
            else:
                grip[key] = float(value)
        else:
            ck.problem(path, f"gripper.{key}", "unknown key; known: " + ", ".join(GRIPPER_KEYS))

    raw_steps = data.get("step", [])
    if not isinstance(raw_steps, list) or any(not isinstance(s, dict) for s in raw_steps):
        ck.problem(("step",), "step", "steps must be [[step]] tables (an array of tables)")
        raw_steps = []
    steps = []
    for i, raw in enumerate(raw_steps, start=1):
        step = _parse_step(ck, i, raw)
        if step is not None:
            steps.append(step)
    if not raw_steps and not ck.problems:
        ck.problems.append(
            Problem(0, "step", "no steps; add [[step]] tables (see `armjog run --help`)")
        )
    if ck.problems:
        raise ProgramError(ck.problems, source)
    lines = {k: keys.line("program", k) for k in settings}
    lines.update({f"gripper.{k}": keys.line("gripper", k) for k in gripper})
    return Program(tuple(steps), name, speed, corner, route, grip, source, lines)


def _parse_step(ck: _Checker, i: int, raw: dict[str, Any]) -> Step | None:
    head = ("step", i)
    n_before = len(ck.problems)
    actions = [k for k in raw if k in ACTIONS]
    motion = [k for k in actions if k in MOTIONS]
    key_lines = {k: ck.keys.line("step", i, k) for k in raw}
    for key in raw:
        if key not in ACTIONS and key not in OPTIONS:
            ck.problem(
                (*head, key),
                f"step {i}: {key}",
                "unknown key; actions: " + ", ".join(ACTIONS) + "; options: " + ", ".join(OPTIONS),
            )
    # speed_mps is an action alone, an option next to a motion.
    if motion and "speed_mps" in actions:
        actions.remove("speed_mps")
    if len(actions) != 1:
        found = ", ".join(actions) if actions else "none"
        ck.problem(
            head, f"step {i}", f"needs exactly one action ({', '.join(ACTIONS)}); found {found}"
        )
        return None
    kind = actions[0]
    value: Any = raw[kind]
    where = (*head, kind)
    name = f"step {i}: {kind}"
    if kind in ("move_to", "line_to"):
        value = ck.point(value, where, name)
    elif kind == "waypoints":
        if not isinstance(value, list) or not value:
            ck.problem(where, name, f"must be a list of points [[x, y], ...] in m, got {value!r}")
            value = None
        else:
            pts = [ck.point(p, where, f"{name}[{j}]") for j, p in enumerate(value)]
            value = None if any(p is None for p in pts) else pts
    elif kind == "arc":
        value = _parse_arc(ck, where, name, value)
    elif kind == "wait_s":
        value = ck.number(value, where, name, "s", strict=False)
        if value is not None and value > MAX_WAIT_S:
            ck.problem(where, name, f"must be at most {MAX_WAIT_S:g} s (an hour), got {value!r}")
            value = None
    elif kind == "gripper":
        if value not in ("open", "close"):
            ck.problem(where, name, f'must be "open" or "close", got {value!r}')
    elif kind == "speed_mps":
        value = ck.number(value, where, name, "m/s")
    options: dict[str, Any] = {}
    for key in OPTIONS:
        if key not in raw or (key == "speed_mps" and kind == "speed_mps"):
            continue
        path, label = (*head, key), f"step {i}: {key}"
        if kind not in MOTIONS and key != "label":
            ck.problem(path, label, f"only motion steps ({', '.join(MOTIONS)}) take {key}")
        elif key == "speed_mps":
            options[key] = ck.number(raw[key], path, label, "m/s")
        elif key == "corner_m":
            options[key] = ck.number(raw[key], path, label, "m", strict=False)
        elif key == "route":
            if raw[key] not in ("cartesian", "joint"):
                ck.problem(path, label, f'must be "cartesian" or "joint", got {raw[key]!r}')
            options[key] = raw[key]
        elif key == "pitch_deg":
            v = raw[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                ck.problem(path, label, f"must be an angle in deg, got {v!r}")
            elif abs(v) > 180:
                ck.problem(path, label, f"must be within ±180 deg, got {v!r}")
            options[key] = v
        elif key == "elbow":
            if kind != "move_to":
                ck.problem(path, label, "only move_to takes elbow (a path keeps its branch)")
            elif raw[key] not in ("up", "down"):
                ck.problem(path, label, f'must be "up" or "down", got {raw[key]!r}')
            options[key] = raw[key]
        else:
            options[key] = str(raw[key])
    if len(ck.problems) > n_before:
        return None
    return Step(i, ck.keys.line(*head), kind, value, options, key_lines)


def _parse_arc(ck: _Checker, where: tuple[Any, ...], name: str, value: Any) -> Any:
    if not isinstance(value, dict):
        ck.problem(where, name, "must be a table: " + ACTIONS["arc"])
        return None
    out: dict[str, Any] = {}
    for key, v in value.items():
        label = f"{name}.{key}"
        if key in ("via", "to", "center"):
            out[key] = ck.point(v, where, label)
        elif key == "axis":
            axis = ck.point(v, where, label)
            if axis is not None and (len(axis) != 3 or not any(axis)):
                ck.problem(where, label, f"must be a direction [x, y, z] (not zero), got {v!r}")
            out[key] = axis
        elif key == "direction":
            if v not in ("ccw", "cw"):
                ck.problem(where, label, f'must be "ccw" or "cw", got {v!r}')
            out[key] = v
        elif key == "sweep_deg":
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v == 0
                or abs(v) > 360
            ):
                ck.problem(
                    where, label, f"must be a nonzero angle within ±360 deg (+ is ccw), got {v!r}"
                )
            out[key] = v
        else:
            ck.problem(where, label, "unknown key; known: " + ", ".join(ARC_KEYS))
    about = set(out) - {"axis"}
    forms = set(out) == {"via", "to"} or (
        about in ({"center", "to"}, {"center", "to", "direction"}, {"center", "sweep_deg"})
    )
    if not forms and not any(p.key.startswith(name) for p in ck.problems):
        ck.problem(where, name, "give one of: " + ACTIONS["arc"] + f"; got keys {sorted(out)}")
    return out


def load_program(path: str | Path) -> Program:
    """Read and parse a program file.

    Raises:
        ProgramError: the file cannot be read, or has problems (with line numbers).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProgramError(
            [Problem(0, "", f"cannot read it: {exc.strerror or exc}")], str(p)
        ) from None
    return parse_program(text, str(p))


# ---------------------------------------------------------------------- planning
@dataclass(frozen=True)
class PlannedStep:
    """What one step became: its item on the timeline, and its move plan if it has one."""

    step: Step
    item: Item
    plan: Plan | None = None


@dataclass(frozen=True)
class ProgramPlan:
    """A program planned from a start pose.

    Attributes:
        program: The program.
        steps: One :class:`PlannedStep` per step (speed steps have zero duration).
        gripper_joint: The gripper joint used, or None.
        notes: Remarks for ``--check`` (defaults that were assumed).
    """

    program: Program
    steps: tuple[PlannedStep, ...]
    gripper_joint: str | None
    notes: tuple[str, ...]
    ramp_s: float
    #: The indices of the tip's coordinates in the items' task points.
    tip_axes: tuple[int, ...] = (0, 1)

    @property
    def duration_s(self) -> float:
        """Estimated total time, s."""
        return sum(s.item.duration_s for s in self.steps)

    def timeline(self) -> Timeline:
        """A fresh trajectory for :meth:`JogLoop.follow` that runs the whole program."""
        return Timeline([s.item for s in self.steps], self.ramp_s)

    def plans(self) -> list[Plan]:
        return [s.plan for s in self.steps if s.plan is not None]


def _segments(step: Step, start: Point, corner_m: float) -> list[Segment]:
    v = step.value
    if step.kind in ("move_to", "line_to"):
        return [Line(start, v)]
    if step.kind == "waypoints":
        return list(waypoint_path([start, *v], corner_m))
    if "via" in v:
        return [Arc.through(start, v["via"], v["to"])]
    axis = v.get("axis")
    if "sweep_deg" in v:
        return [Arc.about(start, v["center"], sweep_rad=math.radians(v["sweep_deg"]), axis=axis)]
    return [Arc.about(start, v["center"], v["to"], direction=v.get("direction", "ccw"), axis=axis)]


def _points(step: Step) -> list[tuple[str, Point]]:
    """The step's points, each with the key it is under."""
    v = step.value
    if step.kind in ("move_to", "line_to"):
        return [(step.kind, v)]
    if step.kind == "waypoints":
        return [(f"waypoints[{i}]", p) for i, p in enumerate(v)]
    if step.kind == "arc":
        return [(f"arc.{k}", v[k]) for k in ("via", "to", "center") if k in v]
    return []


def dimension_problems(program: Program, config: ArmConfig, dims: int) -> list[Problem]:
    """Every point of ``program`` that is not of this arm's form ([x, y] for a planar
    arm, [x, y, z] for a spatial one), each with its line."""
    want = "[x, y]" if dims == 2 else "[x, y, z]"
    other = "[x, y, z]" if dims == 2 else "[x, y]"
    kind = "planar arm" if dims == 2 else f"{config.kind} arm (its tip moves in x, y and z)"
    problems = []
    for step in program.steps:
        for key, p in _points(step):
            if len(p) != dims:
                problems.append(
                    Problem(
                        step.line_of(step.kind),
                        f"step {step.index}: {key}",
                        f"{list(p)} is a point {other} but {config.source} is a {kind}: "
                        f"give its points as {want} in m",
                    )
                )
    return problems


def plan_program(
    program: Program,
    config: ArmConfig,
    start_pose: dict[str, float] | None = None,
    set_joint: Callable[[str, float], None] | None = None,
) -> ProgramPlan:
    """Plan every step from ``start_pose`` (joint name → rad; default the config's).

    Args:
        program: A parsed program.
        config: The arm.
        start_pose: Joint angles now, rad (at least the model's joints).
        set_joint: Called as ``set_joint(name, angle_rad)`` when a gripper step starts
            (the loop's :meth:`~armjog.control.loop.JogLoop.set_joint`); None to plan only.

    Raises:
        StepPathError: the first step that cannot be done, with its line and why.
    """
    src = program.source
    pose = dict(config.start if start_pose is None else start_pose)
    notes: list[str] = []
    planner = Planner(config)
    model = planner.model
    problems = dimension_problems(program, config, planner.dims)
    if problems:
        raise ProgramError(problems, src)

    def fail(step: Step, key: str, message: str, where: str = "") -> StepPathError:
        return StepPathError(
            step.index,
            step.line_of(key),
            f"step {step.index} ({step.label})",
            message,
            where,
            src,
        )

    def speed_of(value: float | None, step: Step | None, key: str) -> float | None:
        if value is None:
            return None
        try:
            return planner.check_speed(value)
        except PathError as exc:
            if step is None:
                raise StepPathError(
                    0, program.lines.get("speed_mps", 0), "program.speed_mps", str(exc), "", src
                ) from None
            raise fail(step, key, str(exc)) from None

    speed = speed_of(program.speed_mps, None, "speed_mps")
    grip_joint, grip_angles = _gripper(program, config, notes, model.joint_names)
    missing = [n for n in model.joint_names if n not in pose]
    if missing:
        raise StepPathError(
            0, 0, "start", f"the start pose lacks the joint(s) {', '.join(missing)}", "start", src
        )
    q = np.array([pose[n] for n in model.joint_names], dtype=float)
    grip_angle = pose.get(grip_joint) if grip_joint else None
    planned: list[PlannedStep] = []
    for step in program.steps:
        here = tuple(model.forward(q).tolist())
        if step.kind == "speed_mps":
            speed = speed_of(step.value, step, "speed_mps")
            planned.append(PlannedStep(step, hold(here, 0.0, step.label, step.index)))
            continue
        if step.kind == "wait_s":
            planned.append(PlannedStep(step, hold(here, step.value, step.label, step.index)))
            continue
        if step.kind == "gripper":
            if grip_joint is None:
                joints = [n for n in config.joints if n not in model.joint_names]
                name = program.gripper.get("joint", "gripper")
                raise fail(
                    step,
                    "gripper",
                    f"this arm has no joint {name!r} to open or close (joints outside the "
                    f"arm's model: {', '.join(joints) or 'none'}); add a [joints.{name}] table "
                    "(min_deg, max_deg, max_rate_dps) to the arm config, or name the joint "
                    "in the program's [gripper] table",
                )
            goal = grip_angles[step.value]
            jc = config.joints[grip_joint]
            duration = abs(goal - (grip_angle if grip_angle is not None else goal)) / jc.max_rate
            grip_angle = goal
            on_start = None
            if set_joint is not None:
                name_ = grip_joint

                def on_start(name: str = name_, angle: float = goal) -> None:
                    set_joint(name, angle)

            planned.append(
                PlannedStep(
                    step,
                    hold(here, duration + GRIPPER_SETTLE_S, step.label, step.index, on_start),
                )
            )
            continue
        # A motion.
        step_speed = speed_of(step.options.get("speed_mps"), step, "speed_mps") or speed
        route = step.options.get("route", "joint" if step.kind == "move_to" else program.route)
        corner = step.options.get("corner_m")
        pitch = step.options.get("pitch_deg")
        try:
            segments = _segments(
                step, planner.tip(here), program.corner_m if corner is None else corner
            )
            plan = planner.plan(
                segments,
                q,
                speed_mps=step_speed,
                route=route,
                elbow=step.options.get("elbow"),
                pitch_rad=None if pitch is None else math.radians(pitch),
            )
        except (PathError, InputError) as exc:
            key = "pitch_deg" if getattr(exc, "where", "") == "pitch" else step.kind
            raise fail(step, key, str(exc), getattr(exc, "where", "")) from None
        q = np.asarray(plan.end_pose)
        planned.append(PlannedStep(step, move(plan, step.label, step.index), plan))
    plans = [p.plan for p in planned if p.plan is not None]
    return ProgramPlan(
        program,
        tuple(planned),
        grip_joint,
        tuple(notes),
        ramp_time_s(plans),
        planner.tip_axes,
    )


def _gripper(
    program: Program, config: ArmConfig, notes: list[str], model_joints: tuple[str, ...]
) -> tuple[str | None, dict[str, float]]:
    """The gripper joint and its open/closed angles (rad), or (None, {})."""
    name = program.gripper.get("joint", "gripper")
    uses = any(s.kind == "gripper" for s in program.steps)
    if name not in config.joints or name in model_joints:
        return None, {}  # a gripper step reports it, with its line
    jc = config.joints[name]
    angles = {}
    for action, key, default, which in (
        ("open", "open_deg", jc.max_rad, "max_deg"),
        ("close", "closed_deg", jc.min_rad, "min_deg"),
    ):
        if key in program.gripper:
            angle = math.radians(program.gripper[key])
            if not jc.min_rad - 1e-12 <= angle <= jc.max_rad + 1e-12:
                raise StepPathError(
                    0,
                    program.lines.get(f"gripper.{key}", 0),
                    f"gripper.{key}",
                    f"{program.gripper[key]:g} deg is outside joints.{name} limits "
                    f"[{math.degrees(jc.min_rad):g}, {math.degrees(jc.max_rad):g}] deg",
                    "",
                    program.source,
                )
        else:
            angle = default
            if uses:
                notes.append(
                    f"gripper {action} = {math.degrees(default):g} deg (joints.{name}.{which}); "
                    f"set [gripper] {key} in the program to change it"
                )
        angles[action] = angle
    return name, angles
