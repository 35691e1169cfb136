"""``armjog calibrate --import-lerobot`` through the real command line: the angles it
gives an SO-101 checked against the arm's published URDF (its chain computed here from
the joint origins and axes), on the planar file and on the whole arm (every joint, the
tool point through the model), every bad input refused before anything is written, and
LeRobot's calibration folders.

LeRobot's format, as its source has it (``lerobot/motors/motors_bus.py``,
``robots/so_follower/so_follower.py``): ``{motor: {id, drive_mode, homing_offset,
range_min, range_max}}``; a motor in degrees mode reads ``(ticks - mid) · 360 / 4095``
with ``mid`` the middle of the recorded range, whatever its ``drive_mode`` (only the
percent modes turn round with it); those degrees are the URDF's angles."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armjog.backends import registry
from armjog.backends.calibration import read_calibration
from armjog.config import load_config
from urdf_support import SO101_JOINTS, chain_frames, urdf_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # the package's own fallback (pyproject: tomli before 3.11)
    import tomli as tomllib

#: The SO-101 follower's joints as TheRobotStudio's SO-ARM100 repository publishes them
#: (Simulation/SO101/so101_new_calib.urdf, the model LeRobot's kinematics use with its
#: degrees): each joint's origin in its parent link (xyz in m, rpy in rad) and its axis.
#: The chain base → shoulder_pan → shoulder_lift → elbow_flex → wrist_flex.
SO101_URDF_JOINTS = [
    ("shoulder_pan", (0.0207909, -0.0230745, 0.0948817), (-3.14159, 6.03684e-16, 1.5708)),
    ("shoulder_lift", (-0.0303992, -0.0182778, -0.0542), (-1.5708, -1.5708, 0.0)),
    ("elbow_flex", (-0.11257, -0.028, 2.46331e-16), (-1.22818e-15, 5.75928e-16, 1.5708)),
    ("wrist_flex", (-0.1349, 0.0052, 1.65232e-16), (3.2474e-15, 2.86219e-15, -1.5708)),
]
AXIS = np.array([0.0, 0.0, 1.0])  # every one of them turns about its own z


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def urdf_chain(q_rad: dict[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each joint's position and axis in the base frame (z up) for joint angles ``q``."""
    rotation, position = np.eye(3), np.zeros(3)
    out = {}
    for name, xyz, rpy in SO101_URDF_JOINTS:
        position = position + rotation @ np.array(xyz)
        rotation = rotation @ _rpy(*rpy)
        out[name] = (position.copy(), rotation @ AXIS)
        rotation = rotation @ _about(AXIS, q_rad.get(name, 0.0))
    return out


def armjog_angles(lift_deg: float, elbow_deg: float) -> tuple[float, float, float, float]:
    """armjog's alpha (the shoulder_lift → elbow_flex line from the forward horizontal,
    up positive) and relative beta (the elbow_flex → wrist_flex line from that one), deg,
    and the two lengths, m, for LeRobot's degrees of the two motors (URDF angles)."""
    chain = urdf_chain(
        {"shoulder_lift": math.radians(lift_deg), "elbow_flex": math.radians(elbow_deg)}
    )
    shoulder, axis = chain["shoulder_lift"]
    elbow, wrist = chain["elbow_flex"][0], chain["wrist_flex"][0]
    up = np.array([0.0, 0.0, 1.0])
    forward = np.cross(up, axis)  # horizontal, in the arm's plane
    zero = urdf_chain({})
    if forward @ (zero["wrist_flex"][0] - zero["shoulder_lift"][0]) < 0:
        forward = -forward  # towards where the arm reaches
    upper, fore = elbow - shoulder, wrist - elbow
    alpha = math.degrees(math.atan2(upper @ up, upper @ forward))
    beta_abs = math.degrees(math.atan2(fore @ up, fore @ forward))
    beta = (beta_abs - alpha + 180) % 360 - 180
    return alpha, beta, float(np.linalg.norm(upper)), float(np.linalg.norm(fore))


ARM_FILE = """\
# my SO-101
[arm]
l1 = 0.116
l2 = 0.135
elbow = "relative"

[joints.alpha]           # shoulder_lift
min_deg = 0.0
max_deg = 180.0
id = 2

[joints.beta]            # elbow_flex
min_deg = -150.0
max_deg = -10.0
id = 3

[joints.gripper]         # the jaw
min_deg = 0.0
max_deg = 90.0
id = 6

[start]
alpha_deg = 60.0
beta_deg = -90.0

[backend]
kind = "feetech"
port = "/dev/ttyACM0"
"""


def lerobot_json(**changes: dict[str, int] | None) -> dict[str, dict[str, int]]:
    """An SO-101 follower's calibration as lerobot-calibrate writes it; ``motor=None``
    leaves a motor out, ``motor={...}`` changes its entries."""
    calib = {
        "shoulder_pan": dict(id=1, drive_mode=0, homing_offset=-120, range_min=884, range_max=3320),
        "shoulder_lift": dict(
            id=2, drive_mode=0, homing_offset=1003, range_min=756, range_max=3353
        ),
        "elbow_flex": dict(id=3, drive_mode=0, homing_offset=-998, range_min=868, range_max=3061),
        "wrist_flex": dict(id=4, drive_mode=0, homing_offset=47, range_min=805, range_max=3153),
        "wrist_roll": dict(id=5, drive_mode=0, homing_offset=12, range_min=0, range_max=4095),
        "gripper": dict(id=6, drive_mode=0, homing_offset=1400, range_min=1899, range_max=3363),
    }
    for motor, change in changes.items():
        if change is None:
            del calib[motor]
        else:
            calib[motor] = {**calib[motor], **change}
    return calib


ARMJOG = [sys.executable, "-m", "armjog.cli.main", "calibrate"]
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def lerobot_ticks(entry: dict[str, int], deg: float) -> float:
    """The ticks at LeRobot's ``deg`` of a motor in degrees mode (its unnormalize: the
    middle of the recorded range plus deg · 4095 / 360; drive_mode does not enter)."""
    return 0.5 * (entry["range_min"] + entry["range_max"]) + deg * 4095 / 360


def run_import(tmp_path: Path, calib: object, *extra: str, env: dict[str, str] | None = None):
    json_path = tmp_path / "follower.json"
    json_path.write_text(json.dumps(calib, indent=4))
    path = tmp_path / "arm.toml"
    if not path.exists():
        path.write_text(ARM_FILE, encoding="utf-8")
    source = extra[0] if extra and not extra[0].startswith("-") else str(json_path)
    args = [a for a in extra if a != source]
    result = subprocess.run(
        [*ARMJOG, "--config", str(path), "--import-lerobot", source, "--yes", *args],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, **(env or {})},
    )
    return result, path


def test_the_urdf_chain_gives_the_example_arm_lengths():
    """The URDF as written here is the arm armjog's SO-101 example describes."""
    alpha, beta, l1, l2 = armjog_angles(0.0, 0.0)
    assert l1 == pytest.approx(0.116, abs=5e-4) and l2 == pytest.approx(0.135, abs=5e-4)
    # rising degrees tilt the upper arm forward and down: armjog's alpha falls
    assert armjog_angles(10.0, 0.0)[0] < alpha
    assert armjog_angles(0.0, 10.0)[1] < beta


@pytest.mark.parametrize("drive_mode", [0, 1])
def test_imported_angles_match_the_so101_urdf(tmp_path, drive_mode):
    """For LeRobot degrees over the recorded ranges, the ticks they are (0 at the middle
    of the range, rising with the ticks, whatever the drive_mode) give, through the
    imported calibration, the alpha and beta of the URDF's chain."""
    calib = lerobot_json(
        shoulder_lift={"drive_mode": drive_mode}, elbow_flex={"drive_mode": drive_mode}
    )
    result, path = run_import(tmp_path, calib)
    assert result.returncode == 0, result.stdout + result.stderr
    assert ("drive_mode 1 changes nothing here" in result.stdout) == bool(drive_mode)
    config = load_config(path)
    assert registry.validate_backend(config) == []
    calibration, problems = read_calibration(config.joints, "ticks", config.elbow)
    assert calibration is not None, problems
    for lift_deg in (-60.0, -20.0, 0.0, 35.0, 80.0):
        for elbow_deg in (-70.0, 0.0, 40.0, 90.0):
            ticks = {
                "alpha": lerobot_ticks(calib["shoulder_lift"], lift_deg),
                "beta": lerobot_ticks(calib["elbow_flex"], elbow_deg),
                "gripper": 2500.0,
            }
            q = calibration.model_from_units(ticks)
            alpha, beta, _, _ = armjog_angles(lift_deg, elbow_deg)
            assert math.degrees(q["alpha"]) == pytest.approx(alpha, abs=0.1), (lift_deg, elbow_deg)
            assert math.degrees(q["beta"]) == pytest.approx(beta, abs=0.1), (lift_deg, elbow_deg)


def test_the_import_writes_ids_ranges_and_offsets_and_says_what_it_left(tmp_path):
    result, path = run_import(tmp_path, lerobot_json())
    assert result.returncode == 0, result.stdout + result.stderr
    text = path.read_text()
    data = tomllib.loads(text)["joints"]
    assert (data["alpha"]["id"], data["alpha"]["raw_min"], data["alpha"]["raw_max"]) == (
        2,
        756,
        3353,
    )
    assert data["alpha"]["homing_offset_raw"] == 1003 and data["alpha"]["direction"] == -1
    assert data["beta"]["motor_angle"] == "relative" and data["beta"]["direction"] == -1
    assert data["gripper"]["id"] == 6 and data["gripper"]["raw_max"] == 3363
    assert "# the jaw" in text and "# my SO-101" in text
    out = result.stdout
    assert "CHECK gripper" in out and "CHECK alpha" not in out
    assert "not imported" in out and "wrist_roll (id 5)" in out and "shoulder_pan (id 1)" in out
    assert "then 'check' at each joint" in out


def test_the_angle_at_homing_sets_the_zero(tmp_path):
    result, path = run_import(tmp_path, lerobot_json(), "--angle-at-homing", "alpha=76")
    assert result.returncode == 0, result.stdout + result.stderr
    alpha = tomllib.loads(path.read_text())["joints"]["alpha"]
    assert alpha["raw_zero"] == pytest.approx(2047 + 4096 / 360 * 76, abs=0.05)


BAD_INPUTS = [
    pytest.param(lerobot_json(shoulder_lift=None), "motor 'shoulder_lift'", id="missing-motor"),
    pytest.param({}, "no motors in it", id="empty"),
    pytest.param(
        lerobot_json(shoulder_lift={"id": 7}), "joints.alpha.id", id="id-not-the-arm-files"
    ),
    pytest.param(
        lerobot_json(elbow_flex={"drive_mode": 2}),
        "elbow_flex.drive_mode: must be 0 or 1, got 2",
        id="drive-mode",
    ),
    pytest.param(
        lerobot_json(elbow_flex={"range_min": 3100}),
        "elbow_flex.range_min: range_min = 3100 is not below range_max = 3061",
        id="range-min-above-max",
    ),
    pytest.param(
        lerobot_json(gripper={"range_max": 5000}),
        "gripper.range_max: 5000 is outside the servo's 0..4095",
        id="range-outside",
    ),
    pytest.param(
        lerobot_json(shoulder_lift={"homing_offset": 3000}),
        "shoulder_lift.homing_offset: 3000 is outside what the servo holds",
        id="homing-offset-outside",
    ),
    pytest.param(
        lerobot_json(wrist_flex={"id": 2}), "id 2 is also shoulder_lift's", id="duplicate-id"
    ),
    pytest.param(
        lerobot_json(gripper={"id": None}), "gripper.id: missing or not a whole", id="not-a-number"
    ),
]


@pytest.mark.parametrize(("calib", "expected"), BAD_INPUTS)
def test_bad_input_is_refused_before_anything_is_written(tmp_path, calib, expected):
    result, path = run_import(tmp_path, calib)
    assert result.returncode == 2, result.stdout + result.stderr
    assert expected in result.stderr, result.stderr
    assert "Traceback" not in result.stderr
    assert path.read_text() == ARM_FILE and not (tmp_path / "arm.toml.bak").exists()


@pytest.mark.parametrize("folder", ["so_follower", "so101_follower"])
def test_a_robot_id_is_found_in_lerobots_folders(tmp_path, folder):
    """LeRobot 0.4.3 and later keep it in calibration/robots/so_follower/ID.json, earlier
    ones in so101_follower/."""
    where = tmp_path / "calibration" / "robots" / folder
    where.mkdir(parents=True)
    (where / "my_arm.json").write_text(json.dumps(lerobot_json()))
    env = {"HF_LEROBOT_CALIBRATION": str(tmp_path / "calibration")}
    result, path = run_import(tmp_path, lerobot_json(), "my_arm", env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    assert tomllib.loads(path.read_text())["joints"]["alpha"]["raw_min"] == 756
    missing, _ = run_import(tmp_path, lerobot_json(), "other_arm", env=env)
    assert (
        missing.returncode == 2
        and "no calibration of a robot with id 'other_arm'" in missing.stderr
    )
    assert str(where.parent / "so_follower" / "other_arm.json") in missing.stderr


def _import_urdf(tmp_path: Path) -> Path:
    """``armjog import-urdf`` of the SO-101's URDF: an arm file with ``[arm.urdf]``."""
    urdf = tmp_path / "so101.urdf"
    urdf.write_text(urdf_text("so101", SO101_JOINTS))
    out = tmp_path / "so101_urdf.toml"
    r = subprocess.run(
        [sys.executable, "-m", "armjog", "import-urdf", str(urdf), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def _urdf_tool_point(cfg, q_urdf: dict[str, float]) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The URDF's tool point (the gripper frame's foot on the wrist_roll axis) in the
    model frame of an arm file made by import-urdf (its ``[arm.urdf]`` origin and
    heading)."""
    u = cfg.spatial.urdf
    frames = chain_frames(urdf_text("so101", SO101_JOINTS), u.tip_link, q_urdf)
    tip = frames[u.tip_link][:3, 3]
    axis, origin = frames["wrist_roll"][:3, 2], frames["wrist_roll"][:3, 3]
    tip = origin + np.dot(tip - origin, axis) * axis
    c, s = math.cos(u.heading), math.sin(u.heading)
    d = tip - np.array(u.origin)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


def test_the_whole_so101_example_puts_the_tool_where_the_urdf_does(tmp_path):
    """examples/so101_feetech.toml (every joint: pan, lift, elbow, wrist_flex, roll,
    gripper, by their roles) imported from a LeRobot calibration passes check-config,
    and over 300 random poses in LeRobot's degrees the ticks they are give, through the
    imported calibration and the file's model, the tool point of the URDF's chain within
    0.5 mm (LeRobot's 4095 ticks per turn against the servo's 4096 and the 0.01° of the
    published angles are all that differ)."""
    path = tmp_path / "arm.toml"
    path.write_text((EXAMPLES / "so101_feetech.toml").read_text(encoding="utf-8"))
    calib = lerobot_json(wrist_flex={"drive_mode": 1})
    result, _ = run_import(tmp_path, calib)
    assert result.returncode == 0, result.stdout + result.stderr
    out = result.stdout
    for joint in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"):
        assert f"{joint} ({joint}): from the SO-101's published geometry" in out, out
    assert "CHECK gripper" in out and "not imported" not in out
    check = subprocess.run(
        [sys.executable, "-m", "armjog", "check-config", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert check.returncode == 0 and check.stdout.strip().endswith("ok"), check.stdout
    config = load_config(path)
    written = tomllib.loads(path.read_text())["joints"]
    assert {n: written[n]["id"] for n in written} == {m: calib[m]["id"] for m in calib}
    assert all(written[n]["direction"] == -1 for n in list(written)[:4])
    calibration, problems = read_calibration(
        config.joints, "ticks", config.elbow, pair=("shoulder_lift", "elbow_flex")
    )
    assert calibration is not None, problems

    urdf_cfg = load_config(_import_urdf(tmp_path))
    lift_z = config.spatial.shoulder_height - urdf_cfg.spatial.shoulder_height
    model = config.spatial_model
    rng = np.random.default_rng(11)
    limits = {j[0]: j[7] for j in SO101_JOINTS if j[7]}
    worst = 0.0
    for _ in range(300):
        deg = {}
        for motor in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex"):
            e = calib[motor]
            lo = max((e["range_min"] - lerobot_ticks(e, 0)) * 360 / 4095, -70.0)
            hi = min((e["range_max"] - lerobot_ticks(e, 0)) * 360 / 4095, 70.0)
            lo = max(lo, math.degrees(limits[motor][0]))
            hi = min(hi, math.degrees(limits[motor][1]))
            deg[motor] = float(rng.uniform(lo, hi))
        ticks = {m: lerobot_ticks(calib[m], deg.get(m, 0.0)) for m in calib}
        q = calibration.model_from_units(ticks)
        got = model.forward(np.array([q[n] for n in model.joint_names]))[:3]
        want = _urdf_tool_point(urdf_cfg, {m: math.radians(d) for m, d in deg.items()})
        want[2] += lift_z
        worst = max(worst, float(np.abs(got - want).max()))
    assert worst < 5e-4, worst


def test_an_arm_file_from_import_urdf_takes_its_angles_from_arm_urdf(tmp_path):
    """A file made by import-urdf says how each joint's angle relates to the URDF's
    ([arm.urdf.joints]); the import uses that: each imported joint's angle is sign ·
    LeRobot's degrees + zero, exactly (to the written tenth of a tick)."""
    path = _import_urdf(tmp_path)
    (tmp_path / "arm.toml").write_text(path.read_text())
    calib = lerobot_json()
    result, path = run_import(tmp_path, calib)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "from the arm file's [arm.urdf.joints] shoulder_lift" in result.stdout
    config = load_config(path)
    calibration, problems = read_calibration(
        config.joints, "ticks", config.elbow, pair=("shoulder_lift", "elbow_flex")
    )
    assert calibration is not None, problems
    deg = {"shoulder_pan": 20.0, "shoulder_lift": -35.0, "elbow_flex": 50.0, "wrist_flex": 10.0}
    ticks = {m: lerobot_ticks(calib[m], deg.get(m, 0.0)) for m in calib}
    q = calibration.model_from_units(ticks)
    for motor, d in deg.items():
        u = config.spatial.urdf.joints[motor]
        want = u.sign * math.radians(d) + u.zero
        # 4096 ticks a turn against LeRobot's 4095, and raw_zero to 0.1 tick
        assert q[motor] == pytest.approx(want, abs=math.radians(0.02) + abs(d) * 4e-6), motor
