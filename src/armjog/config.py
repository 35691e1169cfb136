"""Arm configuration: a TOML file read into frozen dataclasses, with every problem reported.

The file's keys carry their units (``_deg``, ``_dps``, ``_m``, ``_s``); the dataclasses
hold SI units and radians. :func:`load_config` reads a file, :func:`default_config`
gives the built-in desk arm, :func:`check_config` lists every problem at once.
Tables a backend owns (``[backend]`` and any key of a joint not listed in
:data:`JOINT_KEYS`) are kept as raw dicts for the backend to read.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from armjog.core import TwoLinkArm
from armjog.core.kinematics import DEFAULT_SINGULAR_BAND
from armjog.core.spatial import CylindricalArm
from armjog.errors import ConfigError, InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The two joints the planar kinematics drive; other joints (base, wrist, gripper) may
#: be added and are held still by the jog loop.
ARM_JOINTS = ("alpha", "beta")

ARM_KEYS = {
    "l1": "link 1 length, m",
    "l2": "link 2 length, m",
    "elbow": '"absolute" or "relative"',
    "elbow_preference": '"up" or "down"',
    "singular_band": "damping band in |sin(beta - alpha)|, (0, 1)",
    "link_angle_min_deg": "smallest allowed beta_abs - alpha, deg (parallel linkages)",
    "link_angle_max_deg": "largest allowed beta_abs - alpha, deg (parallel linkages)",
}
#: The arm kinds: "planar" (the default: the pair alone, in the x-y plane) and
#: "cylindrical" (a base yaw, the pair in the arm's vertical plane, a tool).
ARM_KINDS = ("planar", "cylindrical")
#: The ``[arm]`` keys of a cylindrical arm, besides :data:`ARM_KEYS`.
SPATIAL_ARM_KEYS = {
    "kind": '"planar" (the default) or "cylindrical"',
    "tool": '"wrist" (on a wrist pitch joint) or "level" (kept level by the linkage)',
    "shoulder_radial_m": "the shoulder axis' distance out from the yaw axis, m",
    "shoulder_height_m": "the shoulder axis' height above the frame's origin, m",
    "tool_length_m": "wrist tool: the wrist axis to the tool point, m",
    "tool_radial_m": "level tool: the tool point's radial offset from the wrist point, m",
    "tool_height_m": "level tool: the tool point's height above the wrist point, m",
    "tool_lateral_m": "the tool point's offset along the pair's axes from the yaw axis' plane, m",
    "axis_band_m": "half-width of the damping band about the yaw axis, m",
    "roles": "table naming the joint of each role: yaw, alpha, beta, pitch, roll, gripper",
    "urdf": "table relating the URDF's joints and frame to this file's (import-urdf)",
}
#: The joint roles of a cylindrical arm (``[arm.roles]``), with their default joint.
ROLE_KEYS = {
    "yaw": "the base yaw joint (required)",
    "alpha": 'the pair\'s first joint (default "alpha")',
    "beta": 'the pair\'s second joint (default "beta")',
    "pitch": 'the wrist pitch joint (required for tool = "wrist")',
    "roll": "the wrist roll joint (optional; moved by joint commands)",
    "gripper": "the gripper joint (optional; moved by joint commands)",
}
URDF_KEYS = {
    "file": "the URDF the file was made from",
    "base_link": "the URDF link the model's frame is fixed to",
    "tip_link": "the URDF link whose origin is the tool point",
    "origin_m": "[x, y, z] of the model frame's origin in the base link's frame, m",
    "heading_deg": "the angle of the model's x axis from the base link's x axis, deg",
    "joints": "table: for each URDF joint, {joint, sign, zero_deg}",
}
URDF_JOINT_KEYS = ("joint", "sign", "zero_deg")
#: The ``[workspace]`` keys of a cylindrical arm, besides :data:`WORKSPACE_KEYS`.
SPATIAL_WORKSPACE_KEYS = {
    "keep_out_radius_m": "the tool point's least horizontal distance from the yaw axis, m",
}
JOINT_KEYS = {
    "min_deg": "lower angle limit, deg",
    "max_deg": "upper angle limit, deg",
    "max_rate_dps": "speed limit, deg/s",
    "max_accel_dps2": "acceleration limit, deg/s^2",
}
WORKSPACE_KEYS = {
    "floor_m": "lowest allowed tip y, m",
    "max_tip_speed_mps": "tip speed limit, m/s",
    "max_tip_accel_mps2": "tip acceleration limit, m/s^2 (default from the joints)",
    "box": "table with x_min_m, x_max_m, y_min_m, y_max_m",
}
BOX_KEYS = ("x_min_m", "x_max_m", "y_min_m", "y_max_m")
#: A cylindrical arm's box may also bound z (both keys, or neither).
BOX_Z_KEYS = ("z_min_m", "z_max_m")
CONTROL_KEYS = {
    "rate_hz": "control loop rate, Hz",
    "command_timeout_s": "stop if no command for this long, s",
    "realtime_priority": "SCHED_FIFO priority 1..99 for the loop thread (Linux; optional)",
}
START_KEYS = {"alpha_deg": "start angle, deg", "beta_deg": "start angle, deg"}
TABLES = ("arm", "joints", "workspace", "control", "start", "backend", "gamepad")

#: ISO 10218-1 reduced speed for teaching/jogging: 250 mm/s.
ISO_REDUCED_SPEED_MPS = 0.25

#: What an optional key is when the file does not give it, in the file's units (a joint's
#: keys under ``joints.*``). Keys not here and not in :data:`REQUIRED_KEYS` are off when
#: not given (no floor, no box, no link-angle limits, the normal scheduling priority).
DEFAULTS: dict[str, float | str] = {
    "arm.elbow": "absolute",
    "arm.elbow_preference": "up",
    "arm.singular_band": DEFAULT_SINGULAR_BAND,
    "joints.*.max_rate_dps": 90.0,
    "joints.*.max_accel_dps2": 360.0,
    "workspace.max_tip_speed_mps": ISO_REDUCED_SPEED_MPS,
    "control.rate_hz": 200.0,
    "control.command_timeout_s": 0.1,
    "backend.kind": "sim",
    "arm.kind": "planar",
    "arm.shoulder_radial_m": 0.0,
    "arm.shoulder_height_m": 0.0,
    "arm.tool_radial_m": 0.0,
    "arm.tool_height_m": 0.0,
    "arm.tool_lateral_m": 0.0,
    "arm.roles.alpha": "alpha",
    "arm.roles.beta": "beta",
    "arm.urdf.heading_deg": 0.0,
}
#: Optional keys whose default depends on the rest of the file.
DERIVED_DEFAULTS = {
    "workspace.max_tip_accel_mps2": "what the joints' acceleration limits allow",
    "start.*": "the middle of the joint's limits",
    "arm.tool": "required (cylindrical arms)",
    "arm.tool_length_m": 'required for tool = "wrist"',
    "arm.axis_band_m": "5% of l1 + l2",
    "arm.roles.yaw": "required",
    "arm.roles.pitch": 'required for tool = "wrist"',
    "arm.urdf.origin_m": "`[0, 0, 0]`",
}
#: Keys every arm file must give.
REQUIRED_KEYS = ("arm.l1", "arm.l2", "joints.*.min_deg", "joints.*.max_deg")


@dataclass(frozen=True)
class JointConfig:
    """Limits of one joint, in rad, rad/s, rad/s²; ``hardware`` holds backend keys."""

    name: str
    min_rad: float
    max_rad: float
    max_rate: float
    max_accel: float
    hardware: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box the tip must stay in, m (z: cylindrical arms; None: unbounded)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    z_min: float | None = None
    z_max: float | None = None


@dataclass(frozen=True)
class UrdfJoint:
    """How a URDF joint relates to a joint of the file: angle = sign · urdf + zero."""

    joint: str
    sign: float
    zero: float


@dataclass(frozen=True)
class UrdfFrame:
    """What ``armjog import-urdf`` found: the model frame in the URDF's base link, and
    each URDF joint's relation to the file's joints."""

    file: str | None
    base_link: str
    tip_link: str
    origin: tuple[float, float, float]
    heading: float
    joints: dict[str, UrdfJoint]


@dataclass(frozen=True)
class SpatialGeometry:
    """A cylindrical arm's geometry and joint roles beyond the pair's (m, rad).

    ``roles`` maps each role given (yaw, alpha, beta, pitch, roll, gripper) to its joint.
    """

    tool: str
    shoulder_radial: float
    shoulder_height: float
    tool_length: float | None
    tool_radial: float
    tool_height: float
    tool_lateral: float
    axis_band: float | None
    roles: dict[str, str]
    urdf: UrdfFrame | None = None

    @property
    def model_joints(self) -> tuple[str, ...]:
        """The joints in the model's q: yaw, alpha, beta, and pitch for a wrist tool."""
        order = (
            ("yaw", "alpha", "beta", "pitch") if self.tool == "wrist" else ("yaw", "alpha", "beta")
        )
        return tuple(self.roles[k] for k in order)


@dataclass(frozen=True)
class ArmConfig:
    """A whole arm: geometry, joint limits, workspace, control settings, start pose."""

    l1: float
    l2: float
    elbow: str
    elbow_preference: str
    singular_band: float
    joints: dict[str, JointConfig]
    floor: float | None
    max_tip_speed: float
    max_tip_accel: float | None
    box: Box | None
    link_angle_min: float | None
    link_angle_max: float | None
    rate_hz: float
    command_timeout: float
    start: dict[str, float]
    backend: dict[str, Any]
    source: str = "<built-in>"
    #: SCHED_FIFO priority for the loop's thread (Linux), or None for the normal one.
    realtime_priority: int | None = None
    #: The ``[gamepad]`` table as written, for ``armjog drive --gamepad``
    #: (:mod:`armjog.input.gamepad` reads and checks it).
    gamepad: dict[str, Any] = field(default_factory=dict)
    #: "planar" or "cylindrical" (:data:`ARM_KINDS`).
    kind: str = "planar"
    #: A cylindrical arm's geometry and joint roles; None for a planar arm.
    spatial: SpatialGeometry | None = None
    #: A cylindrical arm's keep-out radius about the yaw axis (the tool point's horizontal
    #: distance from it must stay at least this), m; None for none.
    keep_out_radius: float | None = None

    @property
    def arm(self) -> TwoLinkArm:
        """The kinematic model."""
        return TwoLinkArm(self.l1, self.l2, self.elbow, self.singular_band)  # type: ignore[arg-type]

    @property
    def spatial_model(self) -> CylindricalArm | None:
        """A cylindrical arm's model (q: its yaw, pair and pitch joints); None if planar."""
        g = self.spatial
        if g is None:
            return None
        return CylindricalArm(
            self.l1,
            self.l2,
            self.elbow,  # type: ignore[arg-type]
            shoulder_radial=g.shoulder_radial,
            shoulder_height=g.shoulder_height,
            tool=g.tool,  # type: ignore[arg-type]
            tool_radial=g.tool_radial,
            tool_height=g.tool_height,
            tool_length=g.tool_length,
            tool_lateral=g.tool_lateral,
            singular_band=self.singular_band,
            axis_band=g.axis_band,
            joint_names=g.model_joints,
        )

    @property
    def dt(self) -> float:
        """Control period, s."""
        return 1.0 / self.rate_hz

    def to_dict(self) -> dict[str, Any]:
        """Geometry and limits for clients (degrees where the file has degrees); a
        cylindrical arm adds ``kind``, ``spatial`` and ``keep_out_radius_m``."""
        out = self._planar_dict()
        g = self.spatial
        if g is not None:
            out["kind"] = self.kind
            out["spatial"] = {
                "tool": g.tool,
                "shoulder_radial_m": g.shoulder_radial,
                "shoulder_height_m": g.shoulder_height,
                "tool_length_m": g.tool_length,
                "tool_radial_m": g.tool_radial,
                "tool_height_m": g.tool_height,
                "tool_lateral_m": g.tool_lateral,
                "axis_band_m": g.axis_band,
                "roles": dict(g.roles),
            }
            out["keep_out_radius_m"] = self.keep_out_radius
            if self.box is not None and out["box"] is not None:
                out["box"]["z_min_m"] = self.box.z_min
                out["box"]["z_max_m"] = self.box.z_max
        return out

    def _planar_dict(self) -> dict[str, Any]:
        return {
            "l1": self.l1,
            "l2": self.l2,
            "elbow": self.elbow,
            "elbow_preference": self.elbow_preference,
            "singular_band": self.singular_band,
            "joints": {
                j.name: {
                    "min_deg": math.degrees(j.min_rad),
                    "max_deg": math.degrees(j.max_rad),
                    "max_rate_dps": math.degrees(j.max_rate),
                    "max_accel_dps2": math.degrees(j.max_accel),
                }
                for j in self.joints.values()
            },
            "floor_m": self.floor,
            "max_tip_speed_mps": self.max_tip_speed,
            "max_tip_accel_mps2": self.max_tip_accel,
            "box": None
            if self.box is None
            else dict(
                zip(
                    BOX_KEYS,
                    (self.box.x_min, self.box.x_max, self.box.y_min, self.box.y_max),
                    strict=True,
                )
            ),
            "link_angle_min_deg": None
            if self.link_angle_min is None
            else math.degrees(self.link_angle_min),
            "link_angle_max_deg": None
            if self.link_angle_max is None
            else math.degrees(self.link_angle_max),
            "rate_hz": self.rate_hz,
            "command_timeout_s": self.command_timeout,
            "realtime_priority": self.realtime_priority,
            "start_deg": {k: math.degrees(v) for k, v in self.start.items()},
            "backend": self.backend.get("kind", "sim"),
        }


class _Reader:
    """Collects problems while reading typed values out of nested tables."""

    def __init__(self) -> None:
        self.problems: list[tuple[str, str]] = []

    def problem(self, key: str, message: str) -> None:
        self.problems.append((key, message))

    def table(self, data: dict[str, Any], key: str) -> dict[str, Any]:
        value = data.get(key, {})
        if not isinstance(value, dict):
            self.problem(key, f"must be a table ([{key}]), got {type(value).__name__}")
            return {}
        return value

    def unknown(self, table: dict[str, Any], prefix: str, known: Any) -> None:
        for key in table:
            if key not in known:
                hint = ", ".join(sorted(known))
                self.problem(f"{prefix}.{key}", f"unknown key; known keys here: {hint}")

    def number(
        self,
        table: dict[str, Any],
        prefix: str,
        key: str,
        default: float | None = None,
        *,
        positive: bool = False,
        required: bool = False,
        hint: str = "",
    ) -> float | None:
        full = f"{prefix}.{key}"
        if key not in table:
            if required:
                self.problem(full, f"missing; give {hint or 'a number'}")
            return default
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.problem(full, f"must be a number ({hint}), got {value!r}")
            return default
        number = float(value)
        if not math.isfinite(number):
            self.problem(full, f"must be finite ({hint}), got {value!r}")
            return default
        if positive and number <= 0:
            self.problem(full, f"must be positive ({hint}), got {value!r}")
            return default
        return number

    def choice(
        self, table: dict[str, Any], prefix: str, key: str, options: tuple[str, ...], default: str
    ) -> str:
        value = table.get(key, default)
        if value not in options:
            allowed = " or ".join(repr(o) for o in options)
            self.problem(f"{prefix}.{key}", f"must be {allowed}, got {value!r}")
            return default
        return str(value)


DEFAULT_CONFIG_TOML = Path(__file__).with_name("data") / "desk_arm.toml"


def _default(key: str) -> float:
    return float(DEFAULTS[key])


def parse_config(data: dict[str, Any], source: str = "config") -> ArmConfig:
    """Build an :class:`ArmConfig` from parsed TOML, raising one :class:`ConfigError`
    that lists every problem found."""
    r = _Reader()
    for key in data:
        if key not in TABLES:
            r.problem(key, f"unknown table; known tables: {', '.join(TABLES)}")
    arm = r.table(data, "arm")
    kind = r.choice(arm, "arm", "kind", ARM_KINDS, "planar")
    if kind == "planar":
        for key in arm:
            if key in SPATIAL_ARM_KEYS and key != "kind":
                r.problem(f"arm.{key}", 'is for a cylindrical arm: add kind = "cylindrical"')
        r.unknown(arm, "arm", {**ARM_KEYS, "kind": "", **SPATIAL_ARM_KEYS})
    else:
        r.unknown(arm, "arm", {**ARM_KEYS, **SPATIAL_ARM_KEYS})
    l1 = r.number(arm, "arm", "l1", 0.2, positive=True, required=True, hint=ARM_KEYS["l1"])
    l2 = r.number(arm, "arm", "l2", 0.15, positive=True, required=True, hint=ARM_KEYS["l2"])
    elbow = r.choice(arm, "arm", "elbow", ("absolute", "relative"), str(DEFAULTS["arm.elbow"]))
    preference = r.choice(
        arm, "arm", "elbow_preference", ("up", "down"), str(DEFAULTS["arm.elbow_preference"])
    )
    band = r.number(
        arm, "arm", "singular_band", float(DEFAULTS["arm.singular_band"]), positive=True
    )
    if band is not None and band >= 1:
        r.problem("arm.singular_band", f"must be below 1, got {band!r}")
        band = DEFAULT_SINGULAR_BAND
    link_min = r.number(arm, "arm", "link_angle_min_deg", hint=ARM_KEYS["link_angle_min_deg"])
    link_max = r.number(arm, "arm", "link_angle_max_deg", hint=ARM_KEYS["link_angle_max_deg"])
    if link_min is not None and link_max is not None and link_min >= link_max:
        r.problem(
            "arm.link_angle_min_deg",
            f"must be below arm.link_angle_max_deg ({link_min} >= {link_max})",
        )

    joints_table = r.table(data, "joints")
    joints: dict[str, JointConfig] = {}
    spatial = _parse_spatial(arm, r, joints_table) if kind == "cylindrical" else None
    model_joints = ARM_JOINTS if spatial is None else spatial.model_joints
    for name in ARM_JOINTS if spatial is None else ():
        if name not in joints_table:
            r.problem(
                f"joints.{name}",
                f"missing; add a [joints.{name}] table with " + ", ".join(JOINT_KEYS),
            )
    for name, table in joints_table.items():
        prefix = f"joints.{name}"
        if not isinstance(table, dict):
            r.problem(prefix, f"must be a table ([{prefix}])")
            continue
        lo = r.number(table, prefix, "min_deg", required=True, hint=JOINT_KEYS["min_deg"])
        hi = r.number(table, prefix, "max_deg", required=True, hint=JOINT_KEYS["max_deg"])
        rate = r.number(
            table,
            prefix,
            "max_rate_dps",
            _default("joints.*.max_rate_dps"),
            positive=True,
            hint="deg/s",
        )
        accel = r.number(
            table,
            prefix,
            "max_accel_dps2",
            _default("joints.*.max_accel_dps2"),
            positive=True,
            hint="deg/s^2",
        )
        if lo is not None and hi is not None and lo >= hi:
            r.problem(f"{prefix}.min_deg", f"must be below {prefix}.max_deg ({lo} >= {hi})")
        hardware = {k: v for k, v in table.items() if k not in JOINT_KEYS}
        joints[name] = JointConfig(
            name,
            math.radians(lo if lo is not None else -180.0),
            math.radians(hi if hi is not None else 180.0),
            math.radians(rate or _default("joints.*.max_rate_dps")),
            math.radians(accel or _default("joints.*.max_accel_dps2")),
            hardware,
        )

    ws = r.table(data, "workspace")
    r.unknown(ws, "workspace", {**WORKSPACE_KEYS, **SPATIAL_WORKSPACE_KEYS})
    floor = r.number(ws, "workspace", "floor_m", hint=WORKSPACE_KEYS["floor_m"])
    tip_speed = r.number(
        ws,
        "workspace",
        "max_tip_speed_mps",
        _default("workspace.max_tip_speed_mps"),
        positive=True,
        hint="m/s",
    )
    tip_accel = r.number(ws, "workspace", "max_tip_accel_mps2", None, positive=True, hint="m/s^2")
    keep_out = None
    if "keep_out_radius_m" in ws and spatial is None:
        r.problem(
            "workspace.keep_out_radius_m", 'is for a cylindrical arm (arm.kind = "cylindrical")'
        )
    elif spatial is not None:
        keep_out = r.number(ws, "workspace", "keep_out_radius_m", None, positive=True, hint="m")
    box = None
    if "box" in ws:
        bt = ws["box"]
        box_keys = BOX_KEYS if spatial is None else BOX_KEYS + BOX_Z_KEYS
        if not isinstance(bt, dict):
            r.problem("workspace.box", "must be a table with " + ", ".join(BOX_KEYS))
        else:
            r.unknown(bt, "workspace.box", box_keys)
            vals = [r.number(bt, "workspace.box", k, required=True, hint="m") for k in BOX_KEYS]
            zs: list[float | None] = [None, None]
            if spatial is not None and any(k in bt for k in BOX_Z_KEYS):
                zs = [
                    r.number(
                        bt,
                        "workspace.box",
                        k,
                        required=True,
                        hint="m (z_min_m and z_max_m together)",
                    )
                    for k in BOX_Z_KEYS
                ]
                if zs[0] is not None and zs[1] is not None and zs[0] >= zs[1]:
                    r.problem(
                        "workspace.box.z_min_m", f"must be below z_max_m ({zs[0]} >= {zs[1]})"
                    )
            if all(v is not None for v in vals):
                x0, x1, y0, y1 = (float(v) for v in vals)  # type: ignore[arg-type]
                if x0 >= x1:
                    r.problem("workspace.box.x_min_m", f"must be below x_max_m ({x0} >= {x1})")
                if y0 >= y1:
                    r.problem("workspace.box.y_min_m", f"must be below y_max_m ({y0} >= {y1})")
                box = Box(x0, x1, y0, y1, zs[0], zs[1])

    control = r.table(data, "control")
    r.unknown(control, "control", CONTROL_KEYS)
    rate_hz = r.number(
        control, "control", "rate_hz", _default("control.rate_hz"), positive=True, hint="Hz"
    )
    if rate_hz is not None and not 1 <= rate_hz <= 2000:
        r.problem("control.rate_hz", f"must be within 1..2000 Hz, got {rate_hz}")
        rate_hz = _default("control.rate_hz")
    timeout = r.number(
        control,
        "control",
        "command_timeout_s",
        _default("control.command_timeout_s"),
        positive=True,
        hint="s",
    )
    priority = control.get("realtime_priority")
    if priority is not None and (
        isinstance(priority, bool) or not isinstance(priority, int) or not 1 <= priority <= 99
    ):
        r.problem(
            "control.realtime_priority",
            f"must be a whole number 1..99 (a SCHED_FIFO priority; 50 is usual), got {priority!r}",
        )
        priority = None

    start_t = r.table(data, "start")
    r.unknown(start_t, "start", {**START_KEYS, **{f"{n}_deg": "" for n in joints}})
    start: dict[str, float] = {}
    #: Joints whose start angle is not known: not a number, or not given and the
    #: middle of limits that have a problem of their own.
    unknown_start: set[str] = set()
    for name, jc in joints.items():
        default = 0.5 * (math.degrees(jc.min_rad) + math.degrees(jc.max_rad))
        limits_bad = {f"joints.{name}.min_deg", f"joints.{name}.max_deg"} & {
            k for k, _ in r.problems
        }
        before = len(r.problems)
        value = r.number(start_t, "start", f"{name}_deg", default, hint="deg")
        if len(r.problems) > before or (f"{name}_deg" not in start_t and limits_bad):
            unknown_start.add(name)
        start[name] = math.radians(value if value is not None else default)
        if not jc.min_rad <= start[name] <= jc.max_rad:
            r.problem(
                f"start.{name}_deg",
                f"{math.degrees(start[name]):g} is outside joints.{name} limits "
                f"[{math.degrees(jc.min_rad):g}, {math.degrees(jc.max_rad):g}]",
            )

    backend = r.table(data, "backend")
    backend = dict(backend) if backend else {}
    backend.setdefault("kind", DEFAULTS["backend.kind"])

    cfg = ArmConfig(
        l1=l1 or 0.2,
        l2=l2 or 0.15,
        elbow=elbow,
        elbow_preference=preference,
        singular_band=band or DEFAULT_SINGULAR_BAND,
        joints=joints,
        floor=floor,
        max_tip_speed=tip_speed or _default("workspace.max_tip_speed_mps"),
        max_tip_accel=tip_accel,
        box=box,
        link_angle_min=None if link_min is None else math.radians(link_min),
        link_angle_max=None if link_max is None else math.radians(link_max),
        rate_hz=rate_hz or _default("control.rate_hz"),
        command_timeout=timeout or _default("control.command_timeout_s"),
        realtime_priority=priority,
        start=start,
        backend=backend,
        gamepad=dict(r.table(data, "gamepad")),
        source=source,
        kind=kind,
        spatial=spatial,
        keep_out_radius=keep_out,
    )
    if spatial is not None:
        if all(n in joints for n in model_joints):
            _check_spatial_start(cfg, r, unknown_start)
    elif all(n in joints for n in ARM_JOINTS):
        _check_start_pose(cfg, r, unknown_start)
    if r.problems:
        raise ConfigError(r.problems, source)
    return cfg


def _parse_spatial(
    arm: dict[str, Any], r: _Reader, joints_table: dict[str, Any]
) -> SpatialGeometry:
    """A cylindrical arm's ``[arm]`` keys beyond the pair's, and its ``[arm.roles]``:
    every role's joint must have a ``[joints.NAME]`` table, and no joint two roles."""
    tool = r.choice(arm, "arm", "tool", ("wrist", "level"), "wrist")
    if "tool" not in arm:
        r.problem("arm.tool", 'missing; give "wrist" (a wrist pitch joint) or "level"')

    def offset(key: str) -> float:
        value = r.number(arm, "arm", key, 0.0, hint=SPATIAL_ARM_KEYS[key])
        return 0.0 if value is None else value

    radial, height = offset("shoulder_radial_m"), offset("shoulder_height_m")
    lateral = offset("tool_lateral_m")
    length = None
    tool_radial = tool_height = 0.0
    if tool == "wrist":
        length = r.number(
            arm,
            "arm",
            "tool_length_m",
            0.1,
            positive=True,
            required=True,
            hint=SPATIAL_ARM_KEYS["tool_length_m"],
        )
        for key in ("tool_radial_m", "tool_height_m"):
            if key in arm:
                r.problem(f"arm.{key}", 'is for tool = "level"; a wrist tool has tool_length_m')
    else:
        if "tool_length_m" in arm:
            r.problem(
                "arm.tool_length_m",
                'is for tool = "wrist"; a level tool has tool_radial_m, tool_height_m',
            )
        tool_radial, tool_height = offset("tool_radial_m"), offset("tool_height_m")
    band = r.number(arm, "arm", "axis_band_m", None, positive=True, hint="m")

    roles_t = r.table(arm, "roles") if "roles" in arm else {}
    if "roles" in arm and not roles_t:
        r.problem("arm.roles", 'must name at least the yaw joint, e.g. yaw = "shoulder_pan"')
    r.unknown(roles_t, "arm.roles", ROLE_KEYS)
    roles: dict[str, str] = {}
    for role in ROLE_KEYS:
        value = roles_t.get(role, role if role in ("alpha", "beta") else None)
        if value is None:
            if role == "yaw" or (role == "pitch" and tool == "wrist"):
                r.problem(
                    f"arm.roles.{role}",
                    f'missing; name {ROLE_KEYS[role]}, e.g. {role} = "NAME" with a '
                    "[joints.NAME] table",
                )
            continue
        if not isinstance(value, str) or not value:
            r.problem(f"arm.roles.{role}", f"must be a joint's name (a string), got {value!r}")
            continue
        if role == "pitch" and tool == "level":
            r.problem("arm.roles.pitch", 'a level tool has no pitch joint: use tool = "wrist"')
            continue
        if value not in joints_table:
            r.problem(
                f"arm.roles.{role}",
                f"names joint {value!r}, which has no [joints.{value}] table; known joints: "
                + (", ".join(joints_table) or "none"),
            )
        elif value in roles.values():
            other = next(k for k, v in roles.items() if v == value)
            r.problem(f"arm.roles.{role}", f"joint {value!r} is already the {other} joint")
            continue
        roles[role] = value
    for role in ("yaw", "alpha", "beta") + (("pitch",) if tool == "wrist" else ()):
        roles.setdefault(role, role)  # a placeholder where a problem is already reported

    urdf = _parse_urdf(arm, r, joints_table) if "urdf" in arm else None
    return SpatialGeometry(
        tool, radial, height, length, tool_radial, tool_height, lateral, band, roles, urdf
    )


def _parse_urdf(arm: dict[str, Any], r: _Reader, joints_table: dict[str, Any]) -> UrdfFrame | None:
    """``[arm.urdf]``: where the model's frame sits in the URDF and how its joints relate."""
    t = r.table(arm, "urdf")
    r.unknown(t, "arm.urdf", URDF_KEYS)
    names = {}
    for key in ("file", "base_link", "tip_link"):
        value = t.get(key, "")
        if not isinstance(value, str) or (key != "file" and not value):
            r.problem(f"arm.urdf.{key}", f"must be a string ({URDF_KEYS[key]}), got {value!r}")
            value = ""
        names[key] = value
    origin = t.get("origin_m", [0.0, 0.0, 0.0])
    if not (
        isinstance(origin, list)
        and len(origin) == 3
        and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in origin
        )
    ):
        r.problem(
            "arm.urdf.origin_m", f"must be three finite numbers [x, y, z] (m), got {origin!r}"
        )
        origin = [0.0, 0.0, 0.0]
    heading = r.number(t, "arm.urdf", "heading_deg", 0.0, hint="deg") or 0.0
    joints: dict[str, UrdfJoint] = {}
    jt = r.table(t, "joints") if "joints" in t else {}
    for urdf_name, entry in jt.items():
        prefix = f"arm.urdf.joints.{urdf_name}"
        if not isinstance(entry, dict):
            r.problem(prefix, "must be a table {joint = NAME, sign = 1 or -1, zero_deg = ...}")
            continue
        r.unknown(entry, prefix, URDF_JOINT_KEYS)
        joint = entry.get("joint")
        if not isinstance(joint, str) or joint not in joints_table:
            r.problem(f"{prefix}.joint", f"must name a joint of [joints], got {joint!r}")
            continue
        sign = entry.get("sign", 1.0)
        if sign not in (1, -1):
            r.problem(f"{prefix}.sign", f"must be 1 or -1, got {sign!r}")
            sign = 1.0
        zero = r.number(entry, prefix, "zero_deg", 0.0, hint="deg") or 0.0
        joints[urdf_name] = UrdfJoint(joint, float(sign), math.radians(zero))
    return UrdfFrame(
        names["file"] or None,
        names["base_link"],
        names["tip_link"],
        (float(origin[0]), float(origin[1]), float(origin[2])),
        math.radians(heading),
        joints,
    )


def _check_spatial_start(cfg: ArmConfig, r: _Reader, unknown_start: set[str]) -> None:
    """A cylindrical arm's model must build and its start pose satisfy the workspace
    limits (the floor as z, the box, the keep-out radius, the link angles): checked as
    :func:`_check_start_pose` does for a planar arm, leaving out a check whose values
    have problems of their own."""
    bad = {key for key, _ in r.problems}
    if any(k.startswith("arm.") for k in bad):
        return
    try:
        model = cfg.spatial_model
    except InputError as exc:  # geometry the checks above let through
        r.problem("arm", str(exc))
        return
    assert model is not None
    if unknown_start & set(model.joint_names):
        return
    q = [cfg.start[n] for n in model.joint_names]
    x, y, z = (float(v) for v in model.forward(q)[:3])
    if cfg.floor is not None and "workspace.floor_m" not in bad and z < cfg.floor:
        r.problem(
            "start", f"the start pose puts the tool at z = {z:.4g} m, below workspace.floor_m"
        )
    b = cfg.box
    if b is not None and not any(k.startswith("workspace.box") for k in bad):
        inside = b.x_min <= x <= b.x_max and b.y_min <= y <= b.y_max
        if b.z_min is not None and b.z_max is not None:
            inside = inside and b.z_min <= z <= b.z_max
        if not inside:
            r.problem(
                "start",
                f"the start pose puts the tool at ({x:.4g}, {y:.4g}, {z:.4g}) m, outside "
                "workspace.box",
            )
    if cfg.keep_out_radius is not None and math.hypot(x, y) < cfg.keep_out_radius:
        r.problem(
            "start",
            f"the start pose puts the tool {math.hypot(x, y):.4g} m from the yaw axis, inside "
            "workspace.keep_out_radius_m",
        )
    a, b_ = q[1], q[2]
    d = cfg.arm.to_absolute(a, b_) - a
    if cfg.link_angle_min is not None and d < cfg.link_angle_min:
        r.problem("start", "the start pose's link angle is below arm.link_angle_min_deg")
    if cfg.link_angle_max is not None and d > cfg.link_angle_max:
        r.problem("start", "the start pose's link angle is above arm.link_angle_max_deg")


def _check_start_pose(cfg: ArmConfig, r: _Reader, unknown_start: set[str]) -> None:
    """The start pose must satisfy the workspace limits too.

    Checked alongside the file's other problems, so that check-config reports them all
    at once: a check is left out only where a value it needs has a problem of its own
    (``cfg`` holds a default there, and the check would speak of a pose or a limit the
    file does not give). ``unknown_start``: the joints whose start angle is not known.
    """
    if unknown_start & set(ARM_JOINTS):
        return
    bad = {key for key, _ in r.problems}

    def known(*keys: str) -> bool:
        return not any(p == k or p.startswith(k + ".") for k in keys for p in bad)

    arm = cfg.arm
    a, b = cfg.start["alpha"], cfg.start["beta"]
    x, y = arm.tip(a, b)
    geometry = known("arm.l1", "arm.l2")
    if geometry and cfg.floor is not None and y < cfg.floor:
        r.problem("start", f"the start pose puts the tip at y = {y:.4g} m, below workspace.floor_m")
    if (
        geometry
        and cfg.box is not None
        and known("workspace.box")
        and not (cfg.box.x_min <= x <= cfg.box.x_max and cfg.box.y_min <= y <= cfg.box.y_max)
    ):
        r.problem(
            "start", f"the start pose puts the tip at ({x:.4g}, {y:.4g}) m, outside workspace.box"
        )
    if not known("arm.elbow", "arm.link_angle_min_deg", "arm.link_angle_max_deg"):
        return
    d = arm.to_absolute(a, b) - a
    if cfg.link_angle_min is not None and d < cfg.link_angle_min:
        r.problem("start", "the start pose's link angle is below arm.link_angle_min_deg")
    if cfg.link_angle_max is not None and d > cfg.link_angle_max:
        r.problem("start", "the start pose's link angle is above arm.link_angle_max_deg")


def load_config(path: str | Path | None = None) -> ArmConfig:
    """Read an arm file; ``None`` gives the built-in desk arm.

    Raises:
        ConfigError: listing every problem (a TOML syntax error is one problem, with its
            line and column).
    """
    if path is None:
        return default_config()
    return parse_config(read_arm_file(path), str(path))


def read_arm_file(path: str | Path) -> dict[str, Any]:
    """An arm file's TOML, parsed but not checked (:func:`parse_config` checks it), so
    that ``armjog check-config`` can read what it needs of a file with problems without
    reading it again.

    Raises:
        ConfigError: the file cannot be read, is not UTF-8 text or not valid TOML (one
            problem, with its line and column).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError([("file", f"cannot read {p}: {exc.strerror or exc}")], str(p)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(
            [("file", f"{p} is not UTF-8 text (byte {exc.start}); save it as UTF-8")], str(p)
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(
            [("toml", f"not valid TOML: {exc}{_opened_at(text, exc)}")], str(p)
        ) from None


_AT = re.compile(r"\(at line (\d+), column (\d+)\)$")


def _opened_at(text: str, exc: tomllib.TOMLDecodeError) -> str:
    """Where the array the error is in was opened, if on an earlier line; else "".

    tomllib finds an unclosed array only where the next key stands, lines after the
    ``[`` missing its ``]`` ("Unclosed array" or, after a trailing comma, "Invalid
    value" at that key). The brackets are counted up to the error's position, skipping
    strings and comments; a ``[`` at the start of a line outside any value is a table
    header, not an array. For an error other than "Unclosed array" the array is named
    only if a ``]`` put before the error's line lets the parse go past it.
    """
    match = _AT.search(str(exc))
    if match is None:
        return ""
    line, column = int(match.group(1)), int(match.group(2))
    line_start = 0  # lines as tomllib counts them: split at "\n" only
    for _ in range(line - 1):
        line_start = text.find("\n", line_start) + 1
        if line_start == 0:
            return ""
    end = line_start + column - 1
    # the innermost one open from an earlier line (one on the error's line, such as a
    # table header read as a nested array, is what tomllib already points at)
    earlier = [i for i in _open_brackets(text[:end]) if text.count("\n", 0, i) + 1 < line]
    if not earlier or text[earlier[-1]] != "[":
        return ""
    at_line = text.count("\n", 0, earlier[-1]) + 1
    at_column = earlier[-1] - (text.rfind("\n", 0, earlier[-1]) + 1) + 1
    if not str(exc).startswith("Unclosed array"):
        # e.g. "Invalid value": the missing ']' only if adding one lets the parse go on
        try:
            tomllib.loads(text[:line_start] + "]\n" + text[line_start:])
        except tomllib.TOMLDecodeError as again:
            later = _AT.search(str(again))
            if later is None or int(later.group(1)) <= line + 1:
                return ""
    return f"; the array opened at line {at_line}, column {at_column} has no closing ']'"


def _open_brackets(text: str) -> list[int]:
    """Offsets of the value brackets (``[``, ``{``) still open at the end of ``text``."""
    stack: list[int] = []
    i, n = 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if c == "\n":
            line_start = True
            i += 1
            continue
        if c in " \t\r":
            i += 1
            continue
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c in "\"'":
            quote = text[i : i + 3] if text[i : i + 3] in ('"""', "'''") else c
            j = i + len(quote)
            while j < n and not text.startswith(quote, j):
                if c == '"' and text[j] == "\\":
                    j += 1
                elif len(quote) == 1 and text[j] == "\n":
                    break  # an unclosed one-line string: its own error
                j += 1
            i = j + len(quote)
            line_start = False
            continue
        if c == "[" and line_start and not stack:  # a table header: [t] or [[t]]
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        line_start = False
        if c in "[{":
            stack.append(i)
        elif c in "]}" and stack:
            stack.pop()
        i += 1
    return stack


def default_config() -> ArmConfig:
    """The built-in desk arm (the same as ``examples/desk_arm.toml``)."""
    data = tomllib.loads(DEFAULT_CONFIG_TOML.read_text(encoding="utf-8"))
    return parse_config(data, "<built-in desk arm>")


def check_config(path: str | Path) -> list[tuple[str, str]]:
    """Every problem in an arm file, as ``(key, message)`` pairs; empty if it is fine."""
    try:
        load_config(path)
    except ConfigError as exc:
        return exc.problems
    return []
