"""A gamepad's axes and buttons as jog commands, in the layout of ROS's teleop_twist_joy
and the Interbotix joystick nodes. No I/O: :class:`Teleop` takes one :class:`Snapshot`
of the pad at a time and says what to command.

The layout (an Xbox-style pad as Linux reports it; the arm file's ``[gamepad]`` table
remaps every entry, see :data:`KEYS`):

- **enable** (LB, held): nothing moves unless it (or turbo) is held; letting go stops;
- **turbo** (RB, held): enables too, at the full ``max_tip_speed_mps``;
- **left stick**: the tip — on a planar arm x (right) and y (up), in the arm's plane; on
  a spatial arm in the horizontal plane, seen from behind the arm: up is forward (+x),
  right is to the right (−y);
- **triggers**: the tip up (RT, +z) and down (LT, −z), on a spatial arm;
- **right stick** (up/down): the tool's pitch (up = tool tip up), on a spatial arm with a
  wrist pitch joint (``tool = "wrist"``); a planar arm has neither z nor a pitch, and
  there the triggers and the right stick do nothing;
- **D-pad** up/down: the speed, in steps of ``speed_step`` of ``max_tip_speed_mps``;
- **A** closes the gripper, **X** opens it (enable held);
- **B** is STOP: it stops the arm and stays latched until it is released and the sticks
  and triggers are back at rest;
- **Start** goes home, to the start pose (enable held; releasing enable stops it).

A stick's reading inside ``deadzone`` counts as 0, and outside it the rest is stretched
back to 0..1, so full deflection is full speed. A trigger counts only once it has been
seen at rest: some drivers report 0 (half pressed) until a trigger is first touched.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

#: The ``[gamepad]`` keys: meaning, default. Axis, button and hat numbers are SDL's
#: (``armjog gamepad`` shows them live).
KEYS: dict[str, tuple[str, Any]] = {
    "deadzone": ("stick readings below this count as 0, 0..0.9", 0.1),
    "speed_fraction": ("starting speed, fraction of max_tip_speed_mps, 0.05..1", 0.5),
    "speed_step": ("D-pad speed step, fraction of max_tip_speed_mps", 0.1),
    "pitch_dps": ("tool pitch rate at full right stick, deg/s (arms with a pitch)", 45.0),
    "axis_x": (
        "the left stick's right-left axis (right = +): x on a planar arm, -y on a spatial one",
        0,
    ),
    "axis_y": (
        "the left stick's up-down axis (up = +): y on a planar arm, x (forward) on a spatial one",
        1,
    ),
    "axis_up": ("trigger axis for up, +z (RT; spatial arms)", 5),
    "axis_down": ("trigger axis for down, -z (LT; spatial arms)", 2),
    "axis_pitch": ("axis for the tool's pitch (right stick, up = +; arms with a wrist)", 4),
    "invert_x": ("true if the right-left axis reads + to the left", False),
    "invert_y": ("true if the up-down axis reads + upward (SDL reads - upward)", False),
    "invert_pitch": ("true if the pitch axis reads + upward", False),
    "button_enable": ("dead-man button, held for motion (LB)", 4),
    "button_turbo": ("held for motion at full speed (RB)", 5),
    "button_stop": ("STOP, latched until released and the sticks are at rest (B)", 1),
    "button_home": ("go to the start pose, with enable held (Start)", 7),
    "button_gripper_open": ("open the gripper, with enable held (X)", 2),
    "button_gripper_close": ("close the gripper, with enable held (A)", 0),
    "hat_speed": ("hat (D-pad) whose up/down step the speed", 0),
    "gripper_joint": ("the gripper's joint in the arm file", "gripper"),
    "open_deg": ("gripper angle when open, deg (default: the joint's max_deg)", None),
    "closed_deg": ("gripper angle when closed, deg (default: the joint's min_deg)", None),
}

#: The keys that only a spatial arm uses (z), and only one with a wrist pitch joint.
Z_KEYS = ("axis_up", "axis_down")
PITCH_KEYS = ("axis_pitch", "invert_pitch", "pitch_dps")

#: An SDL trigger reads -1 at rest and +1 pressed.
TRIGGER_REST = -1.0
#: A trigger reading at most this counts as "seen at rest".
TRIGGER_REST_BAND = -0.9
#: Speed fractions the D-pad keeps to.
MIN_SPEED_FRACTION = 0.05
MAX_SPEED_FRACTION = 1.0


@dataclass(frozen=True)
class Layout:
    """The ``[gamepad]`` table read: which axis and button does what, and the scales."""

    deadzone: float = 0.1
    speed_fraction: float = 0.5
    speed_step: float = 0.1
    pitch_dps: float = 45.0
    axis_x: int = 0
    axis_y: int = 1
    axis_up: int = 5
    axis_down: int = 2
    axis_pitch: int = 4
    invert_x: bool = False
    invert_y: bool = False
    invert_pitch: bool = False
    button_enable: int = 4
    button_turbo: int = 5
    button_stop: int = 1
    button_home: int = 7
    button_gripper_open: int = 2
    button_gripper_close: int = 0
    hat_speed: int = 0
    gripper_joint: str = "gripper"
    open_deg: float | None = None
    closed_deg: float | None = None


def read_layout(table: Mapping[str, Any] | None) -> tuple[Layout, list[tuple[str, str]]]:
    """The layout a ``[gamepad]`` table gives, and its problems as ``(key, message)``
    (every problem, each with what would be right; a key with a problem keeps its
    default)."""
    problems: list[tuple[str, str]] = []
    values: dict[str, Any] = {}
    for key, value in (table or {}).items():
        full = f"gamepad.{key}"
        if key not in KEYS:
            problems.append((full, f"unknown key; known keys here: {', '.join(sorted(KEYS))}"))
            continue
        meaning, default = KEYS[key]
        problem = _check(key, value, default)
        if problem:
            problems.append((full, f"{problem} ({meaning}), got {value!r}"))
        else:
            values[key] = float(value) if isinstance(default, float) or default is None else value
    layout = Layout(**values)
    if layout.speed_fraction < MIN_SPEED_FRACTION:
        problems.append(("gamepad.speed_fraction", f"must be at least {MIN_SPEED_FRACTION}"))
        layout = Layout(**{**values, "speed_fraction": KEYS["speed_fraction"][1]})
    return layout, problems


def _check(key: str, value: Any, default: Any) -> str:
    if isinstance(default, bool):
        return "" if isinstance(value, bool) else "must be true or false"
    if isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 255
        return "" if ok else "must be a whole number 0..255 (SDL's index)"
    if isinstance(default, str):
        return "" if isinstance(value, str) and value else "must be a joint name"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return "must be a number"
    if key == "deadzone" and not 0 <= value <= 0.9:
        return "must be within 0..0.9"
    if key in ("speed_fraction", "speed_step") and not 0 < value <= 1:
        return "must be within (0, 1]"
    if key == "pitch_dps" and value <= 0:
        return "must be positive"
    return ""


def gripper_problems(
    layout: Layout, joints: Mapping[str, tuple[float, float]], *, explicit: bool
) -> list[tuple[str, str]]:
    """Problems of the gripper keys against the arm's joints (``{name: (min_deg,
    max_deg)}``). A missing gripper joint is a problem only if the table names one
    (``explicit``): without one, the gripper buttons do nothing."""
    if layout.gripper_joint not in joints:
        if not explicit:
            return []
        return [
            (
                "gamepad.gripper_joint",
                f"no joint {layout.gripper_joint!r} in this arm; joints: " + ", ".join(joints),
            )
        ]
    lo, hi = joints[layout.gripper_joint]
    out = []
    for key in ("open_deg", "closed_deg"):
        value = getattr(layout, key)
        if value is not None and not lo <= value <= hi:
            out.append(
                (
                    f"gamepad.{key}",
                    f"{value:g} is outside joints.{layout.gripper_joint} limits "
                    f"[{lo:g}, {hi:g}] deg",
                )
            )
    return out


@dataclass(frozen=True)
class Snapshot:
    """One reading of the pad: axes in -1..1, buttons pressed, hats as (x, y) in -1..1."""

    axes: tuple[float, ...]
    buttons: tuple[bool, ...]
    hats: tuple[tuple[int, int], ...] = ()

    def axis(self, index: int) -> float:
        return float(self.axes[index]) if 0 <= index < len(self.axes) else 0.0

    def button(self, index: int) -> bool:
        return bool(self.buttons[index]) if 0 <= index < len(self.buttons) else False

    def hat(self, index: int) -> tuple[int, int]:
        return self.hats[index] if 0 <= index < len(self.hats) else (0, 0)


ActionKind = Literal["jog", "stop", "home", "gripper", "none"]


@dataclass(frozen=True)
class Action:
    """What to command now. ``jog``: tip velocity (vx, vy, vz) in m/s and pitch rate in
    deg/s (vz and pitch for arms that have them); ``stop``; ``home``; ``gripper`` with
    ``gripper`` = ``"open"`` or ``"close"``; ``none`` (nothing new). ``note`` is for the
    user (a latched STOP, a speed change), or empty."""

    kind: ActionKind
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    pitch_dps: float = 0.0
    gripper: str = ""
    note: str = ""


def shape(value: float, deadzone: float) -> float:
    """A stick reading with the deadzone taken out: 0 inside it, and the rest stretched
    back to -1..1, clipped there."""
    magnitude = abs(value)
    if magnitude <= deadzone:
        return 0.0
    return math.copysign(min(1.0, (magnitude - deadzone) / (1.0 - deadzone)), value)


@dataclass
class Teleop:
    """The gamepad's state machine: one :meth:`update` per reading of the pad.

    Args:
        layout: Which axis and button does what.
        max_tip_speed_mps: The arm's ``workspace.max_tip_speed_mps``; the stick's full
            deflection is this times the speed fraction (turbo: times 1).
        has_z: The arm is spatial: its tip moves in x, y and z; the left stick is the
            horizontal plane seen from behind the arm (up forward, right to the right),
            the triggers up and down. Otherwise (a planar arm) the left stick is x
            (right) and y (up) in the arm's plane, and the triggers do nothing.
        has_pitch: The arm has a tool pitch (the right stick does nothing otherwise).
    """

    layout: Layout
    max_tip_speed_mps: float
    has_z: bool = False
    has_pitch: bool = False
    speed_fraction: float = field(init=False)
    #: Nothing moves until STOP is released with the sticks at rest: after STOP, and
    #: when the pad is (re)connected.
    latched: bool = field(init=False, default=True)
    latch_reason: str = field(init=False, default="connected")
    #: Motion was commanded (a jog, or home) that letting go of enable must stop.
    _moving: bool = field(init=False, default=False)
    _jogging: bool = field(init=False, default=False)
    _triggers_seen_at_rest: set[int] = field(init=False, default_factory=set)
    _previous: Snapshot = field(init=False, default_factory=lambda: Snapshot((), ()))

    def __post_init__(self) -> None:
        self.speed_fraction = self.layout.speed_fraction

    def reconnected(self) -> None:
        """The pad came back (or was first opened): nothing moves until the sticks are
        seen at rest with STOP released."""
        self.latched = True
        self.latch_reason = "connected"
        self._moving = self._jogging = False
        self._triggers_seen_at_rest.clear()
        self._previous = Snapshot((), ())

    def _trigger(self, snap: Snapshot, axis: int) -> float:
        value = snap.axis(axis) if axis < len(snap.axes) else TRIGGER_REST
        if value <= TRIGGER_REST_BAND:
            self._triggers_seen_at_rest.add(axis)
        if axis not in self._triggers_seen_at_rest:
            return 0.0
        return shape((value - TRIGGER_REST) / 2.0, self.layout.deadzone)

    def at_rest(self, snap: Snapshot) -> bool:
        """Both sticks inside the deadzone, the triggers at rest (or never seen at rest:
        not in use yet), STOP released."""
        lay = self.layout
        sticks = (lay.axis_x, lay.axis_y, lay.axis_pitch)
        return (
            all(shape(snap.axis(a), lay.deadzone) == 0.0 for a in sticks)
            and all(self._trigger(snap, a) == 0.0 for a in (lay.axis_up, lay.axis_down))
            and not snap.button(lay.button_stop)
        )

    def velocity(self, snap: Snapshot, turbo: bool) -> tuple[float, float, float, float]:
        """(vx, vy, vz) in m/s and the pitch rate in deg/s the sticks ask for."""
        lay = self.layout
        x = shape(snap.axis(lay.axis_x), lay.deadzone) * (-1.0 if lay.invert_x else 1.0)
        # SDL reads a stick pushed up as negative.
        y = -shape(snap.axis(lay.axis_y), lay.deadzone) * (-1.0 if lay.invert_y else 1.0)
        z = self._trigger(snap, lay.axis_up) - self._trigger(snap, lay.axis_down)
        pitch = -shape(snap.axis(lay.axis_pitch), lay.deadzone)
        pitch *= -1.0 if lay.invert_pitch else 1.0
        planar = math.hypot(x, y)
        if planar > 1.0:  # a stick's corner is no faster than its edge
            x, y = x / planar, y / planar
        if self.has_z:  # seen from behind the arm: up is forward (+x), right is -y
            x, y = y, -x
        speed = self.max_tip_speed_mps * (1.0 if turbo else self.speed_fraction)
        z = z if self.has_z else 0.0
        pitch = pitch if self.has_pitch else 0.0
        return x * speed, y * speed, z * speed, pitch * lay.pitch_dps

    def update(self, snap: Snapshot) -> list[Action]:
        """What to command for this reading, in order (often nothing)."""
        lay = self.layout
        before, self._previous = self._previous, snap
        pressed = {b for b in range(len(snap.buttons)) if snap.button(b) and not before.button(b)}
        for axis in (lay.axis_up, lay.axis_down):
            self._trigger(snap, axis)  # notes the triggers seen at rest, even while latched
        actions: list[Action] = []

        if snap.button(lay.button_stop):
            if not (self.latched and self.latch_reason == "STOP"):
                note = "STOP: latched until it is released with the sticks at rest"
                actions.append(Action("stop", note=note))
            self.latched, self.latch_reason = True, "STOP"
            self._moving = self._jogging = False
            return actions
        if self.latched:
            if not self.at_rest(snap):
                return actions
            if self.latch_reason == "STOP":
                actions.append(Action("none", note="STOP released"))
            self.latched = False

        hat_y = snap.hat(lay.hat_speed)[1]
        if hat_y and hat_y != before.hat(lay.hat_speed)[1]:
            self.speed_fraction = min(
                MAX_SPEED_FRACTION,
                max(MIN_SPEED_FRACTION, self.speed_fraction + lay.speed_step * hat_y),
            )
            speed = self.speed_fraction * self.max_tip_speed_mps
            actions.append(Action("none", note=f"speed {speed:.3f} m/s"))

        turbo = snap.button(lay.button_turbo)
        if not (snap.button(lay.button_enable) or turbo):
            if self._moving:
                actions.append(Action("stop"))
            self._moving = self._jogging = False
            return actions
        if lay.button_home in pressed:
            actions.append(Action("home"))
            self._moving = True
        if lay.button_gripper_open in pressed:
            actions.append(Action("gripper", gripper="open"))
        if lay.button_gripper_close in pressed:
            actions.append(Action("gripper", gripper="close"))
        vx, vy, vz, pitch = self.velocity(snap, turbo)
        if vx or vy or vz or pitch:
            actions.append(Action("jog", vx, vy, vz, pitch))
            self._moving = self._jogging = True
        elif self._jogging:  # the sticks came back to rest
            actions.append(Action("stop"))
            self._moving = self._jogging = False
        return actions


def unused_keys(table: Mapping[str, Any] | None, *, has_z: bool, has_pitch: bool) -> list[str]:
    """The keys of a ``[gamepad]`` table that do nothing on this arm: the z triggers on a
    planar arm, the pitch keys on an arm without a wrist pitch joint."""
    unused: tuple[str, ...] = () if has_z else Z_KEYS
    unused += () if has_pitch else PITCH_KEYS
    return [k for k in (table or {}) if k in unused]


def check_table(table: Any, joints: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Every problem of an arm file's ``[gamepad]`` table (``table`` as parsed; None if
    the file has none), against its joints (name → anything with ``min_rad`` and
    ``max_rad``, None where unknown)."""
    if not isinstance(table, Mapping):  # none, or not a table (parse_config says so)
        return []
    layout, problems = read_layout(table)
    limits = {
        name: (math.degrees(j.min_rad), math.degrees(j.max_rad))
        for name, j in joints.items()
        if j.min_rad is not None and j.max_rad is not None
    }
    if layout.gripper_joint in joints and layout.gripper_joint not in limits:
        return problems  # its limits have problems of their own
    return problems + gripper_problems(layout, limits, explicit="gripper_joint" in table)
