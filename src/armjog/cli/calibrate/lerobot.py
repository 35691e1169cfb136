"""``armjog calibrate --import-lerobot``: calibration keys from a LeRobot SO-100/SO-101
calibration JSON (``{motor: {id, drive_mode, homing_offset, range_min, range_max}}``).

What the JSON says, and what armjog needs:

* LeRobot's half-turn homing writes ``homing_offset`` into each servo so that the pose
  held during ``lerobot-calibrate`` reads 2047 ticks; ``range_min``/``range_max`` are
  the travel then recorded, in those ticks (LeRobot writes them into the servo's
  Min/Max Position Limit too). LeRobot's degrees are 0 at the *middle of the recorded
  range* and grow with the ticks: ``(ticks - middle) · 360 / 4095``. ``drive_mode`` does
  not enter them (LeRobot turns only its percent scales round with it, and writes it to
  no Feetech register), so it changes nothing of what armjog reads: ticks.
* armjog's angles are not LeRobot's degrees: the yaw turns counter-clockwise seen from
  above; alpha is the line from the shoulder_lift axis to the elbow_flex axis, from the
  forward horizontal, up positive; beta (the elbow servo turns it) the forearm's angle
  from that line; the wrist's pitch joint the tool's angle from the forearm's line.

The SO-101's published URDF (TheRobotStudio's ``so101_new_calib.urdf``, the model
LeRobot's kinematics drive with its degrees: its zero pose is LeRobot's 0° on every
motor) gives the link between the two, :data:`SO101_ANGLES`, by each motor's role: in
that pose the shoulder-to-elbow line is 76.0° above the horizontal (not 90°: the upper
arm is kinked by 14°), the forearm 73.8° below that line, the tool 2.2° below the
forearm's; rising degrees turn the lift, elbow and wrist forward and down, and the pan
clockwise seen from above: against armjog's angles (direction −1). An arm file made by
``armjog import-urdf`` from that URDF says the same in ``[arm.urdf.joints]``, which is
used first where it names the motor.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from armjog.backends.calibration import DEFAULT_TICKS_PER_REV
from armjog.config import ArmConfig, load_config
from armjog.errors import ConfigError

#: LeRobot's half-turn homing puts the pose held during calibration at this raw position.
LEROBOT_HOMING_TICKS = 2047
LEROBOT_KEYS = ("id", "drive_mode", "homing_offset", "range_min", "range_max")
#: What an STS3215 position register holds, ticks.
TICKS_RANGE = (0, 4095)
#: What its Homing_Offset register holds (sign-magnitude, 11 bits), ticks.
HOMING_OFFSET_RANGE = (-2047, 2047)
#: The motors of an SO-100/SO-101 arm, as LeRobot names them.
SO10X_MOTORS = (
    "shoulder_pan",
    "shoulder_lift",
    "elbow_flex",
    "wrist_flex",
    "wrist_roll",
    "gripper",
)
#: LeRobot records no range for this motor: it turns all the way round (0..4095).
FULL_TURN_MOTOR = "wrist_roll"
#: Which motor plays each of armjog's joint roles on an SO-10x arm: the joint of a role
#: (``[arm.roles]``; alpha and beta on a planar arm) takes that motor's calibration.
SO10X_ROLES = {
    "yaw": "shoulder_pan",
    "alpha": "shoulder_lift",
    "beta": "elbow_flex",
    "pitch": "wrist_flex",
    "roll": "wrist_roll",
    "gripper": "gripper",
}
#: Where LeRobot keeps its calibrations, under its calibration folder: ``so_follower``
#: since LeRobot 0.4.3, ``so101_follower``/``so100_follower`` before.
LEROBOT_ROBOT_FOLDERS = ("so_follower", "so101_follower", "so100_follower")


@dataclass(frozen=True)
class MotorAngle:
    """How one SO-101 motor's LeRobot degrees relate to armjog's angle of the joint of
    ``role``: angle = ``angle_at_zero_deg`` + ``sign`` · LeRobot's degrees.

    Attributes:
        role: The joint role whose angle this is (yaw, alpha, beta, pitch, roll).
        angle_at_zero_deg: armjog's motor angle at LeRobot's 0° (the URDF's zero pose).
        sign: +1 if armjog's angle grows with LeRobot's degrees, −1 if it falls.
    """

    role: str
    angle_at_zero_deg: float
    sign: int


#: The SO-101's motors, from its URDF's chain (``tests/test_calibrate_lerobot.py``
#: computes them from the URDF's joint origins and axes): the shoulder_lift axis to the
#: elbow_flex axis is (0.0280, 0.1126) m forward/up in the zero pose, 76.03° up; the
#: elbow_flex axis to the wrist_flex axis (0.1349, 0.0052) m, 2.21° up, so 73.82° below
#: the upper arm's line; the tool (along the wrist_roll axis) level, 2.21° below the
#: forearm's line. The lift, elbow and wrist turn about the URDF's +x: rising degrees turn
#: the links clockwise seen with the arm reaching to the right (forward and down); the pan
#: turns clockwise seen from above. The roll's angle is the URDF's.
SO101_ANGLES = {
    "shoulder_pan": MotorAngle("yaw", 0.0, -1),
    "shoulder_lift": MotorAngle("alpha", 76.03, -1),
    "elbow_flex": MotorAngle("beta", -73.82, -1),
    "wrist_flex": MotorAngle("pitch", -2.21, -1),
    "wrist_roll": MotorAngle("roll", 0.0, 1),
}


def lerobot_calibration_dirs() -> list[Path]:
    """LeRobot's calibration folders for SO followers, as LeRobot finds its own:
    ``$HF_LEROBOT_CALIBRATION``, else ``$HF_LEROBOT_HOME/calibration``, else
    ``$HF_HOME/lerobot/calibration`` (``~/.cache/huggingface`` by default)."""
    base = os.environ.get("HF_LEROBOT_CALIBRATION")
    if base:
        root = Path(base).expanduser()
    else:
        home = os.environ.get("HF_LEROBOT_HOME")
        if home:
            root = Path(home).expanduser() / "calibration"
        else:
            hf = Path(os.environ.get("HF_HOME", "~/.cache/huggingface")).expanduser()
            root = hf / "lerobot" / "calibration"
    return [root / "robots" / folder for folder in LEROBOT_ROBOT_FOLDERS]


def find_calibration(given: str) -> Path:
    """The calibration file: ``given`` itself if it is a file, else, if it looks like a
    robot id (no folder, no ``.json``), ``ID.json`` in LeRobot's SO follower folders
    (the first found, newest LeRobot's first)."""
    path = Path(given).expanduser()
    if path.is_file() or os.sep in given or given.endswith(".json"):
        return path
    tried = [d / f"{given}.json" for d in lerobot_calibration_dirs()]
    for candidate in tried:
        if candidate.is_file():
            return candidate
    raise ConfigError(
        [
            (
                "--import-lerobot",
                f"no file {given!r}, and no calibration of a robot with id {given!r} in "
                f"LeRobot's folders ({', '.join(str(p) for p in tried)}); give the JSON's "
                "path (lerobot-calibrate prints it)",
            )
        ],
        "command line",
    )


def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ConfigError([(what, f"expected NAME=VALUE, got {item!r}")], "command line")
        out[key.strip()] = value.strip()
    return out


def _whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def read_lerobot_json(path: Path) -> dict[str, dict[str, int]]:
    """The motors of a LeRobot calibration file, each checked: whole numbers, drive_mode
    0 or 1, ``range_min < range_max`` within 0..4095, ``homing_offset`` within what the
    servo holds, no id twice. Raises ConfigError naming each motor and value."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError([("file", f"cannot read {path}: {exc}")], str(path)) from None
    if not isinstance(data, dict):
        raise ConfigError(
            [("file", "expected an object {motor: {id, drive_mode, ...}}")], str(path)
        )
    if not data:
        raise ConfigError(
            [("file", "no motors in it (an empty object): is it what lerobot-calibrate wrote?")],
            str(path),
        )
    problems: list[tuple[str, str]] = []
    motors: dict[str, dict[str, int]] = {}
    for motor, entry in data.items():
        if not isinstance(entry, dict):
            problems.append((motor, "expected an object with " + ", ".join(LEROBOT_KEYS)))
            continue
        bad = [k for k in LEROBOT_KEYS if not _whole(entry.get(k))]
        for key in bad:
            problems.append(
                (f"{motor}.{key}", f"missing or not a whole number: {entry.get(key)!r}")
            )
        if bad:
            continue
        e = {k: int(entry[k]) for k in LEROBOT_KEYS}
        if e["drive_mode"] not in (0, 1):
            problems.append((f"{motor}.drive_mode", f"must be 0 or 1, got {e['drive_mode']}"))
        lo, hi = TICKS_RANGE
        for key in ("range_min", "range_max"):
            if not lo <= e[key] <= hi:
                problems.append((f"{motor}.{key}", f"{e[key]} is outside the servo's {lo}..{hi}"))
        if e["range_min"] >= e["range_max"]:
            problems.append(
                (
                    f"{motor}.range_min",
                    f"range_min = {e['range_min']} is not below range_max = {e['range_max']}",
                )
            )
        olo, ohi = HOMING_OFFSET_RANGE
        if not olo <= e["homing_offset"] <= ohi:
            problems.append(
                (
                    f"{motor}.homing_offset",
                    f"{e['homing_offset']} is outside what the servo holds, {olo}..{ohi}",
                )
            )
        motors[motor] = e
    by_id: dict[int, list[str]] = {}
    for motor, e in motors.items():
        by_id.setdefault(e["id"], []).append(motor)
    for sid, names in by_id.items():
        if len(names) > 1:
            problems.append(
                (f"{names[1]}.id", f"id {sid} is also {names[0]}'s: each motor has its own")
            )
    if problems:
        raise ConfigError(problems, str(path))
    return motors


def joint_roles(config: ArmConfig) -> dict[str, str]:
    """``{joint: role}``: ``[arm.roles]`` of a cylindrical arm; alpha and beta of a planar
    one."""
    if config.spatial is None:
        return {"alpha": "alpha", "beta": "beta"}
    return {joint: role for role, joint in config.spatial.roles.items()}


def _mapping(
    config: ArmConfig, motors: dict[str, dict[str, int]], maps: list[str], source: str
) -> dict[str, str]:
    """``{joint: motor}``: --map, then the SO-10x motor of each joint's role, then joints
    named like a motor. A joint mapped to a motor the file lacks is a problem."""
    given = _pairs(maps, "--map")
    roles = joint_roles(config)
    mapping: dict[str, str] = {}
    for joint in config.joints:
        if joint in given:
            mapping[joint] = given[joint]
        elif joint in roles:
            mapping[joint] = SO10X_ROLES[roles[joint]]
        elif joint in motors or joint in SO10X_MOTORS:
            mapping[joint] = joint
    problems = [
        (f"--map {j}", f"no joint {j!r} in the arm file; it has {', '.join(config.joints)}")
        for j in given
        if j not in config.joints
    ]
    for joint, motor in mapping.items():
        if motor not in motors:
            how = "--map" if joint in given else "the default"
            problems.append(
                (
                    f"joints.{joint}",
                    f"{how} takes joint {joint}'s calibration from motor {motor!r}, which "
                    f"{source} does not have (it has {', '.join(motors)}); give "
                    f"--map {joint}=MOTOR",
                )
            )
    used: dict[str, str] = {}
    for joint, motor in mapping.items():
        if motor in used:
            problems.append((f"--map {joint}", f"motor {motor!r} is already joint {used[motor]}'s"))
        used.setdefault(motor, joint)
    if problems:
        raise ConfigError(problems, "command line")
    return mapping


def _known_angle(
    config: ArmConfig, joint: str, motor: str, role: str | None
) -> tuple[float, int, str] | None:
    """``(angle at LeRobot's 0°, direction, where from)`` of ``joint`` taking ``motor``'s
    calibration, where it is known: from the arm file's ``[arm.urdf.joints]`` when it
    relates the URDF joint named like the motor to this joint (LeRobot's 0° is the zero
    of ``so101_new_calib.urdf``), else from :data:`SO101_ANGLES` when the joint plays the
    motor's role there; None otherwise."""
    urdf = config.spatial.urdf if config.spatial is not None else None
    if urdf is not None and motor in urdf.joints and urdf.joints[motor].joint == joint:
        u = urdf.joints[motor]
        sign = 1 if u.sign > 0 else -1
        return math.degrees(u.zero), sign, f"the arm file's [arm.urdf.joints] {motor}"
    angle = SO101_ANGLES.get(motor)
    if angle is not None and angle.role == role:
        return angle.angle_at_zero_deg, angle.sign, "the SO-101's published geometry"
    return None


def import_lerobot(
    path: Path, calib: str, maps: list[str], angles: list[str]
) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Calibration keys for the arm file at ``path`` from a LeRobot calibration.

    Args:
        path: The arm file.
        calib: The calibration JSON, or a LeRobot robot id (:func:`find_calibration`).
        maps: ``JOINT=MOTOR`` pairs (``--map``).
        angles: ``JOINT=DEG`` pairs (``--angle-at-homing``): armjog's motor angle of the
            joint in the pose held when lerobot-calibrate asked for the middle (2047 ticks).

    Returns:
        ``{joint: keys}`` and notes for the user (what to check, what was not imported).

    Raises:
        ConfigError: a bad calibration file, a joint whose motor it lacks, an id that is
            not the arm file's, a bad --map or --angle-at-homing.
    """
    config = load_config(path)
    calib_path = find_calibration(calib)
    motors = read_lerobot_json(calib_path)
    mapping = _mapping(config, motors, maps, calib_path.name)
    given: dict[str, float] = {}
    problems: list[tuple[str, str]] = []
    for joint, text in _pairs(angles, "--angle-at-homing").items():
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if joint not in mapping:
            problems.append((f"--angle-at-homing {joint}", "not a joint taken from the file"))
        elif not math.isfinite(value):
            problems.append((f"--angle-at-homing {joint}", f"expected degrees, got {text!r}"))
        else:
            given[joint] = value
    for joint, motor in mapping.items():
        file_id = config.joints[joint].hardware.get("id")
        if file_id is not None and file_id != motors[motor]["id"]:
            problems.append(
                (
                    f"joints.{joint}.id",
                    f"the arm file has id = {file_id!r}, but {calib_path.name} gives motor "
                    f"{motor} id {motors[motor]['id']}: is it this arm's calibration? "
                    "(fix the arm file's id if the servo's is right)",
                )
            )
    if problems:
        raise ConfigError(problems, "command line")

    k_deg = DEFAULT_TICKS_PER_REV / 360.0
    roles = joint_roles(config)
    updates: dict[str, dict[str, Any]] = {}
    notes: list[str] = []
    checks: list[str] = []
    for joint, motor in mapping.items():
        entry = motors[motor]
        middle = 0.5 * (entry["range_min"] + entry["range_max"])
        known = _known_angle(config, joint, motor, roles.get(joint))
        direction = known[1] if known else 1
        if joint in given:
            zero = LEROBOT_HOMING_TICKS - direction * k_deg * given[joint]
            if known is None:
                notes.append(
                    f"CHECK {joint} ({motor}): its direction {direction:+d} is a guess; "
                    f"'check' it in armjog calibrate --config {path} --joint {joint}"
                )
        elif known is not None:
            at_zero, _, where = known
            zero = middle - direction * k_deg * at_zero
            way = "against armjog's angle" if direction < 0 else "armjog's way"
            notes.append(
                f"{joint} ({motor}): from {where}: at LeRobot's 0° (the middle of the "
                f"recorded range, {middle:g} ticks) its angle is {at_zero:g}°, and rising "
                f"ticks turn it {way} (direction {direction:+d})"
            )
        else:
            jc = config.joints[joint]
            angle = 0.5 * (math.degrees(jc.min_rad) + math.degrees(jc.max_rad))
            zero = middle - direction * k_deg * angle
            notes.append(
                f"CHECK {joint} ({motor}): its zero is a guess (the middle of its jog limits, "
                f"{angle:g}°, at the middle of the recorded range, {middle:g} ticks) and so is "
                f"its direction {direction:+d}; give --angle-at-homing {joint}=DEG, or mark "
                f"two angles with 'at DEG' in armjog calibrate --config {path} --joint {joint}"
            )
        keys: dict[str, Any] = {
            "id": entry["id"],
            "raw_min": entry["range_min"],
            "raw_max": entry["range_max"],
            "raw_zero": round(zero, 1),
            "direction": direction,
            "homing_offset_raw": entry["homing_offset"],
        }
        if roles.get(joint) == "beta" and motor == "elbow_flex":
            keys["motor_angle"] = "relative"  # the SO-10x elbow servo sits at the elbow
        if entry["drive_mode"]:
            notes.append(
                f"{joint} ({motor}): drive_mode {entry['drive_mode']} changes nothing here: "
                "LeRobot turns only its percent scales round with it, not its degrees or "
                "the servo's ticks, which are what armjog reads"
            )
        if motor == FULL_TURN_MOTOR:
            notes.append(
                f"CHECK {joint} ({motor}): LeRobot records no range for it (it turns all the way "
                f"round: {entry['range_min']}..{entry['range_max']}); find its range with "
                f"armjog calibrate --config {path} --joint {joint} (sweep)"
            )
        updates[joint] = keys
        checks.append(joint)
    left = [m for m in motors if m not in mapping.values()]
    if left:
        notes.append(
            "not imported (the arm file has no joint for them): "
            + ", ".join(f"{m} (id {motors[m]['id']})" for m in left)
            + "; add a [joints.NAME] table or --map JOINT=MOTOR to take them"
        )
    unmapped = [j for j in config.joints if j not in mapping]
    if unmapped:
        notes.append(f"left as they are (no motor for them in the file): {', '.join(unmapped)}")
    if config.backend.get("kind") != "feetech":
        notes.append('note: set [backend] kind = "feetech" and port = "..." to drive this arm')
    if checks:
        notes.append(
            "before jogging, check each direction on the arm: armjog calibrate --config "
            f"{path} " + " ".join(f"--joint {j}" for j in checks) + ", then 'check' at each "
            "joint (it moves the joint a little and asks which way it went)"
        )
    return updates, notes
