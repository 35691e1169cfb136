"""Arm files from URDF: recognise a cylindrical arm in a robot description.

A URDF's kinematic tree is read with the standard library's XML parser (a URDF's
kinematics are a few attributes of ``<joint>`` elements: ``origin``, ``axis``,
``limit``, ``parent``, ``child``, ``mimic``; meshes, inertia and transmissions are not
needed). :func:`recognise` walks the chain from the root link to the tip link at the
zero pose and checks it is the structure :class:`~armjog.core.spatial.CylindricalArm`
models: a vertical yaw axis, the pair's two horizontal axes parallel to each other, then
optionally a wrist pitch axis parallel to them, a roll axis along the tool, and a
gripper joint off the chain (or after the roll). The first joint that breaks the pattern
is named in the error.

The model's frame: the origin on the yaw axis at the height of the base link's origin,
z up the yaw axis, x along the arm's plane at the yaw joint's zero (toward the tool).
Each URDF joint relates to the file's joint angle by ``angle = sign · q_urdf + zero``;
:func:`arm_file_text` records that, and the frame, in ``[arm.urdf]``.
"""

from __future__ import annotations

import math
import textwrap
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from armjog.errors import ArmjogError

#: Axes closer than this to parallel (or perpendicular), rad, count as such; URDFs
#: exported from CAD give π/2 as 1.5708 (4e-6 off).
ANGLE_TOL = 1e-3
#: A tool point farther than this from the roll axis is reported, m.
ON_AXIS_TOL = 1e-6

F64 = NDArray[np.float64]


class UrdfError(ArmjogError, ValueError):
    """A URDF that cannot be read, or is not an arm armjog can model."""


@dataclass(frozen=True)
class Joint:
    """One ``<joint>``: the parts of it that are kinematics."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float | None
    upper: float | None
    velocity: float | None
    mimic: str | None

    @property
    def moves(self) -> bool:
        return self.type in ("revolute", "continuous", "prismatic", "planar", "floating")


@dataclass(frozen=True)
class Robot:
    """A URDF's joints and links."""

    name: str
    joints: dict[str, Joint]
    links: tuple[str, ...]

    def children(self, link: str) -> list[Joint]:
        return [j for j in self.joints.values() if j.parent == link]

    @property
    def root(self) -> str:
        children = {j.child for j in self.joints.values()}
        roots = [link for link in self.links if link not in children]
        if len(roots) != 1:
            raise UrdfError(f"the URDF must have one root link, it has {len(roots)}: {roots}")
        return roots[0]

    def chain(self, tip: str) -> list[Joint]:
        """The joints from the root link to ``tip``, in order."""
        by_child = {j.child: j for j in self.joints.values()}
        if tip not in self.links:
            raise UrdfError(f"no link {tip!r} in the URDF; its links: {', '.join(self.links)}")
        out: list[Joint] = []
        link = tip
        while link in by_child:
            joint = by_child[link]
            out.append(joint)
            link = joint.parent
        return out[::-1]


def _floats(text: str | None, n: int, default: tuple[float, ...], what: str) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{what} must be {n} finite numbers, got {text!r}")
    return values


def read_urdf(path: str | Path) -> Robot:
    """Parse a URDF file's links and joints.

    Raises:
        UrdfError: the file cannot be read or parsed, or a joint is malformed.
    """
    p = Path(path)
    try:
        root = ET.parse(p).getroot()
    except OSError as exc:
        raise UrdfError(f"cannot read {p}: {exc.strerror or exc}") from None
    except ET.ParseError as exc:
        raise UrdfError(f"{p} is not valid XML: {exc}") from None
    return parse_urdf(root)


def parse_urdf(root: ET.Element) -> Robot:
    """A :class:`Robot` from a parsed ``<robot>`` element."""
    if root.tag != "robot":
        raise UrdfError(f"the root element must be <robot>, got <{root.tag}>")
    links = tuple(str(e.get("name")) for e in root.findall("link"))
    joints: dict[str, Joint] = {}
    for e in root.findall("joint"):
        name = e.get("name") or "?"
        what = f"joint {name!r}"
        parent, child = e.find("parent"), e.find("child")
        if parent is None or child is None or not parent.get("link") or not child.get("link"):
            raise UrdfError(f"{what} needs <parent link=...> and <child link=...>")
        origin = e.find("origin")
        xyz = _floats(
            None if origin is None else origin.get("xyz"), 3, (0.0, 0.0, 0.0), what + " origin xyz"
        )
        rpy = _floats(
            None if origin is None else origin.get("rpy"), 3, (0.0, 0.0, 0.0), what + " origin rpy"
        )
        axis_e = e.find("axis")
        axis = _floats(
            None if axis_e is None else axis_e.get("xyz"), 3, (1.0, 0.0, 0.0), what + " axis"
        )
        limit = e.find("limit")

        def lim(key: str, limit: ET.Element | None = limit, what: str = what) -> float | None:
            if limit is None or limit.get(key) is None:
                return None
            return _floats(limit.get(key), 1, (0.0,), f"{what} limit {key}")[0]

        mimic = e.find("mimic")
        joints[name] = Joint(
            name,
            e.get("type") or "fixed",
            str(parent.get("link")),
            str(child.get("link")),
            (xyz[0], xyz[1], xyz[2]),
            (rpy[0], rpy[1], rpy[2]),
            (axis[0], axis[1], axis[2]),
            lim("lower"),
            lim("upper"),
            lim("velocity"),
            None if mimic is None else mimic.get("joint"),
        )
    return Robot(root.get("name") or "robot", joints, links)


# ---------------------------------------------------------------------------- transforms


def rpy_matrix(r: float, p: float, y: float) -> F64:
    """URDF's fixed-axis roll-pitch-yaw: Rz(y)·Ry(p)·Rx(r)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def origin_transform(joint: Joint) -> F64:
    """The 4×4 transform of a joint's ``<origin>`` (parent link → joint frame)."""
    m = np.eye(4)
    m[:3, :3] = rpy_matrix(*joint.rpy)
    m[:3, 3] = joint.xyz
    return m


# ---------------------------------------------------------------------------- recognising


@dataclass(frozen=True)
class Role:
    """A URDF joint given a role: angle in the file = sign · q_urdf + zero (rad)."""

    role: str
    joint: Joint
    sign: float
    zero: float

    def limits(self) -> tuple[float, float]:
        """The URDF's limits as file angles (rad), ±π where the URDF gives none."""
        lo = (
            -math.pi
            if self.joint.lower is None or self.joint.type == "continuous"
            else self.joint.lower
        )
        hi = (
            math.pi
            if self.joint.upper is None or self.joint.type == "continuous"
            else self.joint.upper
        )
        a, b = self.sign * lo + self.zero, self.sign * hi + self.zero
        return min(a, b), max(a, b)


@dataclass
class ImportedArm:
    """What :func:`recognise` found: the geometry (m), the roles, the frame."""

    robot: str
    base_link: str
    tip_link: str
    tool: str
    l1: float
    l2: float
    shoulder_radial: float
    shoulder_height: float
    tool_length: float | None
    tool_radial: float
    tool_height: float
    tool_lateral: float
    origin: tuple[float, float, float]
    heading: float
    roles: dict[str, Role] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _unit(v: F64) -> F64:
    return v / np.linalg.norm(v)


def _angle(a: F64, b: F64) -> float:
    """The angle between two lines (not directions), in [0, π/2]."""
    c = abs(float(np.dot(_unit(a), _unit(b))))
    return math.acos(min(1.0, c))


def default_tip(robot: Robot) -> str:
    """The leaf link reached by a fixed joint with the most moving joints on its path
    (ties: the longest path): a URDF's tool frame, not a finger or a sensor."""
    best: tuple[int, int, str] | None = None
    for link in robot.links:
        if robot.children(link):
            continue
        chain = robot.chain(link)
        if not chain or chain[-1].moves:
            continue
        key = (sum(j.moves for j in chain), len(chain), link)
        if best is None or key[:2] > best[:2]:
            best = key
    if best is None:
        raise UrdfError("no tool frame found (a leaf link on a fixed joint); give --tip LINK")
    return best[2]


def recognise(robot: Robot, tip: str | None = None) -> ImportedArm:
    """Find the cylindrical arm in ``robot``, its tool point at ``tip``'s origin.

    Raises:
        UrdfError: naming the joint that breaks the pattern (or the link that is missing).
    """
    tip = tip or default_tip(robot)
    chain = robot.chain(tip)
    # Every joint's frame in the base link at the zero pose.
    frames: list[tuple[Joint, F64]] = []
    m = np.eye(4)
    for j in chain:
        m = m @ origin_transform(j)
        frames.append((j, m.copy()))
    tip_pos = m[:3, 3].copy()
    moving = [(j, f) for j, f in frames if j.moves]
    for j, _ in moving:
        if j.type not in ("revolute", "continuous"):
            raise UrdfError(
                f"joint {j.name!r} is {j.type}: armjog models revolute joints only "
                "(a yaw, the pair, a wrist pitch, a roll)"
            )
        if j.mimic:
            raise UrdfError(
                f"joint {j.name!r} mimics {j.mimic!r}: a parallel linkage; write its arm "
                'file by hand (elbow = "absolute", tool = "level")'
            )
    if len(moving) < 3:
        raise UrdfError(
            f"the chain to {tip!r} has {len(moving)} moving joint(s); a cylindrical arm "
            "needs a yaw and the pair"
        )

    def axis_of(f: F64, j: Joint) -> F64:
        return _unit(f[:3, :3] @ np.array(j.axis))

    (j1, f1), (j2, f2), (j3, f3) = moving[:3]
    up = np.array([0.0, 0.0, 1.0])
    a1 = axis_of(f1, j1)
    if _angle(a1, up) > ANGLE_TOL:
        raise UrdfError(
            f"joint {j1.name!r}, the first moving joint, must turn about the vertical "
            f"(the base link's z); its axis is {np.round(a1, 4).tolist()}"
        )
    a2, a3 = axis_of(f2, j2), axis_of(f3, j3)
    if abs(math.pi / 2 - _angle(a2, up)) > ANGLE_TOL:
        raise UrdfError(
            f"joint {j2.name!r} (the shoulder) must turn about a horizontal axis; its axis "
            f"is {np.round(a2, 4).tolist()}"
        )
    if _angle(a3, a2) > ANGLE_TOL:
        raise UrdfError(
            f"joint {j3.name!r} (the elbow) must turn about an axis parallel to "
            f"{j2.name!r}'s; its axis is {np.round(a3, 4).tolist()}, "
            f"{j2.name!r}'s {np.round(a2, 4).tolist()}"
        )
    # The model's frame: left = the pair's axis direction, forward = left × up.
    left = _unit(a2 - np.dot(a2, up) * up)
    forward = np.cross(left, up)
    p1 = f1[:3, 3]
    origin = p1 - p1[2] * a1 / a1[2]  # the yaw axis at the base link's z = 0
    origin[2] = 0.0
    if np.dot(tip_pos - origin, forward) < 0.0 and np.dot(f3[:3, 3] - f2[:3, 3], forward) < 0.0:
        left, forward = -left, -forward

    def plane(p: F64) -> tuple[float, float, float]:
        d = p - origin
        return float(np.dot(d, forward)), float(np.dot(d, up)), float(np.dot(d, left))

    # Positive model angles raise the arm: a turn about −left.
    def sign_about_left(a: F64) -> float:
        return -1.0 if np.dot(a, left) > 0 else 1.0

    rest = moving[3:]
    pitch: tuple[Joint, F64] | None = None
    roll: tuple[Joint, F64] | None = None
    if rest and _angle(axis_of(rest[0][1], rest[0][0]), a2) <= ANGLE_TOL:
        pitch, rest = rest[0], rest[1:]
    if rest:
        jr, fr = rest[0]
        ar = axis_of(fr, jr)
        if abs(math.pi / 2 - _angle(ar, a2)) > ANGLE_TOL:
            raise UrdfError(
                f"joint {jr.name!r} after the "
                + ("wrist pitch" if pitch else "pair")
                + f" turns about {np.round(ar, 4).tolist()}: neither parallel to the pair's "
                "axes (a pitch) nor across them (a roll)"
            )
        roll, rest = rest[0], rest[1:]
    gripper_on_chain: Joint | None = None
    if rest:
        if len(rest) > 1 or roll is None:
            raise UrdfError(
                f"joint {rest[0][0].name!r} does not fit the pattern: after the pair come at "
                "most a wrist pitch, a roll and a gripper"
            )
        gripper_on_chain = rest[0][0]

    notes: list[str] = []
    if roll is not None:  # the tool point: the roll axis' point nearest the tip
        jr, fr = roll
        ar, pr = axis_of(fr, jr), fr[:3, 3]
        foot = pr + np.dot(tip_pos - pr, ar) * ar
        off = float(np.linalg.norm(tip_pos - foot))
        if off > ON_AXIS_TOL:
            notes.append(
                f"{tip} is {off * 1000:.2f} mm off the {jr.name} axis: the tool point is "
                f"the point of that axis nearest it, so rolling does not move it"
            )
        tool_point = foot
    else:
        tool_point = tip_pos

    su, sz, _ = plane(f2[:3, 3])
    eu, ez, _ = plane(f3[:3, 3])
    l1 = math.hypot(eu - su, ez - sz)
    alpha0 = math.atan2(ez - sz, eu - su)
    tu, tz, lateral = plane(tool_point)
    roles: dict[str, Role] = {"yaw": Role("yaw", j1, 1.0 if np.dot(a1, up) > 0 else -1.0, 0.0)}
    roles["alpha"] = Role("alpha", j2, sign_about_left(a2), alpha0)
    if pitch is not None:
        jp, fp = pitch
        wu, wz, _ = plane(fp[:3, 3])
        l2 = math.hypot(wu - eu, wz - ez)
        beta0 = math.atan2(wz - ez, wu - eu)
        length = math.hypot(tu - wu, tz - wz)
        phi0 = math.atan2(tz - wz, tu - wu)
        roles["beta"] = Role("beta", j3, sign_about_left(a3), beta0 - alpha0)
        roles["pitch"] = Role("pitch", jp, sign_about_left(axis_of(fp, jp)), phi0 - beta0)
        tool, tool_radial, tool_height = "wrist", 0.0, 0.0
        tool_length: float | None = length
        if length < 1e-9:
            raise UrdfError(f"the tool point is on joint {jp.name!r}'s axis; give --tip LINK")
    else:  # the tool point rides on link 2: a longer link 2, a tool offset of 0
        l2 = math.hypot(tu - eu, tz - ez)
        beta0 = math.atan2(tz - ez, tu - eu)
        roles["beta"] = Role("beta", j3, sign_about_left(a3), beta0 - alpha0)
        tool, tool_radial, tool_height, tool_length = "level", 0.0, 0.0, None
        notes.append(
            "no wrist pitch joint: the tool point is fixed to link 2 (l2 reaches it), "
            "and the tool turns with link 2"
        )
    if roll is not None:
        roles["roll"] = Role("roll", roll[0], 1.0, 0.0)
    gripper = gripper_on_chain
    if gripper is None:  # a moving joint off the chain, on a link after the pair's
        after = {j.child for j in chain[chain.index(j3) :]}
        candidates = [
            j
            for j in robot.joints.values()
            if j.parent in after and j.moves and j not in chain and not j.mimic
        ]
        candidates.sort(key=lambda j: j.type == "prismatic")  # a motor's joint before a finger's
        gripper = candidates[0] if candidates else None
    if gripper is not None:
        roles["gripper"] = Role("gripper", gripper, 1.0, 0.0)
    if l1 < 1e-9 or l2 < 1e-9:
        raise UrdfError(f"joints {j2.name!r} and {j3.name!r} sit on one axis: no pair")
    heading = math.atan2(float(forward[1]), float(forward[0]))
    return ImportedArm(
        robot.name,
        robot.root,
        tip,
        tool,
        l1,
        l2,
        su,
        sz,
        tool_length,
        tool_radial,
        tool_height,
        lateral,
        (float(origin[0]), float(origin[1]), float(origin[2])),
        heading,
        roles,
        notes,
    )


# ---------------------------------------------------------------------------- writing

#: The jogging speed written for a joint whose URDF allows more, deg/s.
JOG_RATE_DPS = 60.0


def _g(x: float) -> str:
    """A float for TOML, 9 significant digits, never '-0'."""
    text = f"{x:.9g}"
    if text in ("-0", "0"):
        return "0.0"
    return text if any(c in text for c in ".en") else text + ".0"


def arm_file_text(arm: ImportedArm, source: str) -> str:
    """The arm file of an imported arm: geometry, roles, limits, start, comments."""
    r = arm.roles
    lines = [
        f"# {arm.robot}: a cylindrical arm, imported by `armjog import-urdf` from {source}.",
        f"# The model's frame: origin on the {r['yaw'].joint.name} axis at the height of",
        f"# {arm.base_link}'s origin, z up, x along the arm at the {r['yaw'].joint.name} zero.",
        "# Angles: each joint's angle here = sign * the URDF's angle + zero ([arm.urdf.joints]).",
        "# alpha and beta are the lines between the axes (alpha from the horizontal, up",
        "# positive; beta from link 1); pitch is the tool's angle from link 2.",
    ]
    for note in arm.notes:
        lines += textwrap.wrap(f"Note: {note}.", 86, initial_indent="# ", subsequent_indent="# ")
    lines += [
        "# The backend is the simulator: add the servos' [backend] and calibration keys.",
        "",
        "[arm]",
        'kind = "cylindrical"',
        f'tool = "{arm.tool}"',
        f"l1 = {_g(arm.l1)}  # m, {r['alpha'].joint.name} axis to {r['beta'].joint.name} axis",
        f"l2 = {_g(arm.l2)}  # m, {r['beta'].joint.name} axis to "
        + (f"{r['pitch'].joint.name} axis" if "pitch" in r else "the tool point"),
        'elbow = "relative"',
        'elbow_preference = "up"',
        f"shoulder_radial_m = {_g(arm.shoulder_radial)}",
        f"shoulder_height_m = {_g(arm.shoulder_height)}",
    ]
    if arm.tool == "wrist":
        assert arm.tool_length is not None
        lines.append(f"tool_length_m = {_g(arm.tool_length)}  # the wrist axis to the tool point")
    else:
        lines += [
            f"tool_radial_m = {_g(arm.tool_radial)}",
            f"tool_height_m = {_g(arm.tool_height)}",
        ]
    lines.append(f"tool_lateral_m = {_g(arm.tool_lateral)}  # off the arm's plane, + to the left")
    lines += ["", "[arm.roles]"]
    lines += [f'{role} = "{role_.joint.name}"' for role, role_ in r.items()]
    origin = ", ".join(_g(v) for v in arm.origin)
    lines += [
        "",
        "[arm.urdf]",
        f'file = "{Path(source).name}"',
        f'base_link = "{arm.base_link}"',
        f'tip_link = "{arm.tip_link}"',
        f"origin_m = [{origin}]  # the model frame's origin in {arm.base_link}'s frame",
        f"heading_deg = {_g(math.degrees(arm.heading))}  # its x axis from {arm.base_link}'s x",
        "",
        "[arm.urdf.joints]",
    ]
    for role_ in r.values():
        lines.append(
            f'{role_.joint.name} = {{ joint = "{role_.joint.name}", sign = {int(role_.sign)}, '
            f"zero_deg = {_g(math.degrees(role_.zero))} }}"
        )
    start = []
    for role, role_ in r.items():
        lo, hi = role_.limits()
        j = role_.joint
        rate = JOG_RATE_DPS if j.velocity is None else min(JOG_RATE_DPS, math.degrees(j.velocity))
        urdf_limits = (
            "none (continuous)"
            if j.type == "continuous" or j.lower is None
            else f"[{_g(j.lower)}, {_g(j.upper or 0.0)}] rad"
        )
        lines += [
            "",
            f"[joints.{j.name}]  # {role}; the URDF's limits: {urdf_limits}",
            f"min_deg = {_g(round(math.degrees(lo), 4))}",
            f"max_deg = {_g(round(math.degrees(hi), 4))}",
            f"max_rate_dps = {_g(round(rate, 3))}"
            + (
                ""
                if j.velocity is None
                else f"  # the URDF allows {_g(round(math.degrees(j.velocity), 1))}"
            ),
        ]
        zero = role_.zero if lo <= role_.zero <= hi else 0.5 * (lo + hi)
        start.append(f"{j.name}_deg = {_g(round(math.degrees(zero), 4))}")
    lines += [
        "",
        "[workspace]",
        "# floor_m = 0.0          # the lowest tool z, m: set it for your table",
        "max_tip_speed_mps = 0.10",
        "",
        "[start]  # the URDF's zero pose (where its limits allow)",
        *start,
        "",
        "[backend]",
        'kind = "sim"',
        "",
    ]
    return "\n".join(lines)
