"""``armjog import-urdf``: through the real command line, on URDFs written in
``urdf_support`` to the SO-101's and PincherX 100's published geometry and on arms that
are not cylindrical; the written file's kinematics against the URDF's own chain."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armjog.config import load_config
from armjog.urdf import UrdfError, parse_urdf, recognise
from urdf_support import PX100_JOINTS, SCARA_JOINTS, SO101_JOINTS, chain_frames, urdf_text

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def armjog(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "armjog", *args], capture_output=True, text=True, timeout=60
    )


def imported(tmp_path: Path, name: str, joints: list, *extra: str) -> tuple[str, Path]:
    text = urdf_text(name, joints)
    urdf = tmp_path / f"{name}.urdf"
    urdf.write_text(text)
    out = tmp_path / f"{name}.toml"
    r = armjog("import-urdf", str(urdf), "-o", str(out), *extra)
    assert r.returncode == 0, r.stdout + r.stderr
    check = armjog("check-config", str(out))
    assert check.returncode == 0 and check.stdout.strip().endswith("ok"), check.stdout
    return text, out


def tool_point_in_model_frame(text: str, cfg, q_urdf: dict[str, float]) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The URDF's tool point (the tip, or its foot on the roll axis) in the arm file's
    frame (``[arm.urdf]``'s origin and heading), from the URDF's transforms."""
    u = cfg.spatial.urdf
    frames = chain_frames(text, u.tip_link, q_urdf)
    tip = frames[u.tip_link][:3, 3]
    roll = cfg.spatial.roles.get("roll")
    if roll is not None:
        name = next(n for n, j in u.joints.items() if j.joint == roll)
        f = frames[name]  # the roll joint's frame: its axis is the joint's <axis>, here z
        axis, origin = f[:3, 2], f[:3, 3]
        tip = origin + np.dot(tip - origin, axis) * axis
    c, s = math.cos(u.heading), math.sin(u.heading)
    d = tip - np.array(u.origin)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


@pytest.mark.parametrize(
    ("name", "joints", "tip"),
    [("so101", SO101_JOINTS, "gripperframe"), ("px100", PX100_JOINTS, "ee_gripper_link")],
)
def test_imported_arm_matches_the_urdf_chain(
    tmp_path: Path, name: str, joints: list, tip: str
) -> None:
    """Over 1,000 random poses within the URDF's limits, the file's model puts the tool
    point where the URDF's chain does, within 0.1 mm (rounding of the written numbers
    is the only difference)."""
    text, out = imported(tmp_path, name, joints)
    cfg = load_config(out)
    model = cfg.spatial_model
    u = cfg.spatial.urdf
    assert u.tip_link == tip
    by_joint = {j.joint: (n, j) for n, j in u.joints.items()}
    limits = {j[0]: j[7] for j in joints if j[7]}
    rng = np.random.default_rng(21)
    worst = 0.0
    for _ in range(1000):
        q_urdf = {n: float(rng.uniform(*lim)) for n, lim in limits.items()}
        q = [
            by_joint[n][1].sign * q_urdf[by_joint[n][0]] + by_joint[n][1].zero
            for n in model.joint_names
        ]
        got = model.forward(q)[:3]
        want = tool_point_in_model_frame(text, cfg, q_urdf)
        worst = max(worst, float(np.abs(got - want).max()))
    assert worst < 1e-4
    # In fact within 0.01 mm: the SO-101's axes are parallel only to 4e-6 rad (its URDF
    # writes π/2 as 1.5708), which over 0.4 m is under 2 µm.
    assert worst < 1e-5


def test_so101_roles_geometry_and_the_example(tmp_path: Path) -> None:
    """The roles found; the geometry the issue quotes; and examples/so101_feetech.toml
    agrees with the import (its frame's origin is the base's underside, 30.08 mm above the
    URDF's base origin)."""
    _, out = imported(tmp_path, "so101", SO101_JOINTS)
    cfg = load_config(out)
    g = cfg.spatial
    assert g.roles == {
        "yaw": "shoulder_pan",
        "alpha": "shoulder_lift",
        "beta": "elbow_flex",
        "pitch": "wrist_flex",
        "roll": "wrist_roll",
        "gripper": "gripper",
    }
    assert (cfg.l1, cfg.l2) == pytest.approx((0.116, 0.135), abs=1e-6)
    assert g.shoulder_radial == pytest.approx(0.0304, abs=1e-4)
    zero = {n: j.zero for n, j in g.urdf.joints.items()}
    assert math.degrees(zero["shoulder_lift"]) == pytest.approx(90 - 13.97, abs=0.01)
    example = load_config(EXAMPLES / "so101_feetech.toml")
    e = example.spatial
    assert (example.l1, example.l2) == pytest.approx((cfg.l1, cfg.l2), abs=1e-5)
    assert e.shoulder_radial == pytest.approx(g.shoulder_radial, abs=1e-4)
    assert e.shoulder_height == pytest.approx(g.shoulder_height - 0.03008, abs=1e-4)
    assert e.tool_length == pytest.approx(g.tool_length, abs=1e-4)
    assert e.tool_lateral == pytest.approx(g.tool_lateral, abs=1e-4)
    # The example's raw_zero holds the kink: 2048 ticks (the URDF's zero) is alpha = 76.03°.
    j = example.joints["shoulder_lift"].hardware
    at_urdf_zero = (2048 - j["raw_zero"]) * j["direction"] * 360 / 4096
    assert at_urdf_zero == pytest.approx(math.degrees(zero["shoulder_lift"]), abs=0.05)


def test_px100_matches_the_example(tmp_path: Path) -> None:
    _, out = imported(tmp_path, "px100", PX100_JOINTS)
    cfg = load_config(out)
    g = cfg.spatial
    assert "roll" not in g.roles and g.roles["gripper"] == "gripper"
    example = load_config(EXAMPLES / "pincherx100_dynamixel.toml")
    e = example.spatial
    assert (example.l1, example.l2) == pytest.approx((cfg.l1, cfg.l2), abs=1e-5)
    assert (e.shoulder_height, e.tool_length) == pytest.approx(
        (g.shoulder_height, g.tool_length), abs=1e-6
    )
    for name in ("shoulder", "elbow", "wrist_angle"):
        hw = example.joints[name].hardware
        at_urdf_zero = (2048 - hw["raw_zero"]) * hw["direction"] * 360 / 4096
        assert at_urdf_zero == pytest.approx(math.degrees(g.urdf.joints[name].zero), abs=0.05)


def test_a_scara_is_refused_naming_its_joint(tmp_path: Path) -> None:
    urdf = tmp_path / "scara.urdf"
    urdf.write_text(urdf_text("scara", SCARA_JOINTS))
    out = tmp_path / "scara.toml"
    r = armjog("import-urdf", str(urdf), "-o", str(out))
    assert r.returncode == 2
    assert "'j2'" in r.stderr and "horizontal" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def _joint(name, kind, parent, child, xyz="0 0 0.1", axis="0 1 0", extra=""):  # type: ignore[no-untyped-def]
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>{extra}</joint>'
    )


def _robot(*joints: str) -> str:
    import re

    links = sorted({m for j in joints for m in re.findall(r'link="([^"]+)"', j)})
    return (
        "<robot name='r'>"
        + "".join(f'<link name="{n}"/>' for n in links)
        + "".join(joints)
        + "</robot>"
    )


@pytest.mark.parametrize(
    ("joints", "words"),
    [
        ((_joint("yaw", "revolute", "a", "b", axis="1 0 0"),
          _joint("s", "revolute", "b", "c"), _joint("e", "revolute", "c", "d", xyz="0.1 0 0"),
          _joint("t", "fixed", "d", "e")), "'yaw', the first moving joint"),
        ((_joint("yaw", "revolute", "a", "b", axis="0 0 1"),
          _joint("s", "revolute", "b", "c"), _joint("e", "revolute", "c", "d", axis="1 0 0"),
          _joint("t", "fixed", "d", "e")), "'e' (the elbow)"),
        ((_joint("yaw", "revolute", "a", "b", axis="0 0 1"),
          _joint("s", "prismatic", "b", "c"), _joint("e", "revolute", "c", "d"),
          _joint("t", "fixed", "d", "e")), "'s' is prismatic"),
        ((_joint("yaw", "revolute", "a", "b", axis="0 0 1"),
          _joint("s", "revolute", "b", "c"),
          _joint("e", "revolute", "c", "d", extra='<mimic joint="s"/>'),
          _joint("t", "fixed", "d", "e")), "'e' mimics 's'"),
        ((_joint("yaw", "revolute", "a", "b", axis="0 0 1"),
          _joint("s", "revolute", "b", "c"), _joint("e", "revolute", "c", "d", xyz="0.1 0 0"),
          _joint("w", "revolute", "d", "f", xyz="0.1 0 0", axis="0 1 1"),
          _joint("t", "fixed", "f", "g")), "'w' after the pair turns about"),
        ((_joint("yaw", "revolute", "a", "b", axis="0 0 1"),
          _joint("s", "revolute", "b", "c"), _joint("t", "fixed", "c", "e")),
         "has 2 moving joint(s)"),
    ],
)  # fmt: skip
def test_what_breaks_the_pattern_is_named(joints: tuple[str, ...], words: str) -> None:
    import xml.etree.ElementTree as ET

    with pytest.raises(UrdfError) as e:
        recognise(parse_urdf(ET.fromstring(_robot(*joints))))
    assert words in str(e.value)


def test_bad_files_and_outputs_are_clear_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><joint")
    r = armjog("import-urdf", str(bad), "-o", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and "not valid XML" in r.stderr
    r = armjog("import-urdf", str(tmp_path / "absent.urdf"), "-o", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and "cannot read" in r.stderr
    urdf = tmp_path / "so101.urdf"
    urdf.write_text(urdf_text("so101", SO101_JOINTS))
    r = armjog("import-urdf", str(urdf), "--tip", "nowhere", "-o", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and "no link 'nowhere'" in r.stderr
    out = tmp_path / "arm.toml"
    out.write_text("keep me")
    r = armjog("import-urdf", str(urdf), "-o", str(out))
    assert r.returncode == 2 and "--force" in r.stderr and out.read_text() == "keep me"
    assert armjog("import-urdf", str(urdf), "-o", str(out), "--force").returncode == 0


def test_tip_on_link_two_makes_a_level_tool(tmp_path: Path) -> None:
    """--tip at the end of the forearm (no wrist pitch on the way): the tool rides on link 2,
    and the file still matches the chain."""
    end = ("tool", "fixed", "lower_arm", "forearm_end", "-0.1349 0.0052 0", "0 0 0", "0 0 0", None)
    text, out = imported(tmp_path, "so101", [*SO101_JOINTS[:3], end], "--tip", "forearm_end")
    cfg = load_config(out)
    assert cfg.spatial.tool == "level"
    model = cfg.spatial_model
    u = cfg.spatial.urdf
    rng = np.random.default_rng(3)
    for _ in range(100):
        q_urdf = {j[0]: float(rng.uniform(*j[7])) for j in SO101_JOINTS[:3]}
        q = [u.joints[n].sign * q_urdf[n] + u.joints[n].zero for n in model.joint_names]
        assert model.forward(q) == pytest.approx(
            tool_point_in_model_frame(text, cfg, q_urdf), abs=1e-5
        )
