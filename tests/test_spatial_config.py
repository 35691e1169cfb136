"""Cylindrical arm files: the examples load into the spatial model, every problem is named
by its key, and planar files read as before."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armjog.config import load_config, parse_config, tomllib
from armjog.errors import ConfigError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SPATIAL = ["so101_feetech.toml", "mearm_pca9685.toml", "pincherx100_dynamixel.toml"]


def read(name: str) -> dict:
    return tomllib.loads((EXAMPLES / name).read_text(encoding="utf-8"))


def problems(data: dict) -> dict[str, str]:
    with pytest.raises(ConfigError) as e:
        parse_config(data, "test")
    return dict(e.value.problems)


@pytest.mark.parametrize("name", SPATIAL)
def test_the_examples_are_cylindrical_arms(name: str) -> None:
    cfg = load_config(EXAMPLES / name)
    assert cfg.kind == "cylindrical" and cfg.spatial is not None
    model = cfg.spatial_model
    assert model is not None
    assert model.joint_names == cfg.spatial.model_joints
    assert set(model.joint_names) <= set(cfg.joints)
    assert set(cfg.spatial.roles.values()) <= set(cfg.joints)
    q = np.array([cfg.start[n] for n in model.joint_names])
    p = model.forward(q)
    assert cfg.floor is None or p[2] >= cfg.floor
    assert model.inverse(p, model.branch(q), q) == pytest.approx(q, abs=1e-9)
    d = cfg.to_dict()
    assert d["kind"] == "cylindrical" and d["spatial"]["roles"] == cfg.spatial.roles


def test_so101_geometry_and_start() -> None:
    """The SO-101's numbers (so101_new_calib.urdf) and its start pose: upper arm up,
    forearm and tool level: the tool point 0.0304 + 0.135 + 0.1592 m out, 0.119 + 0.116
    m up."""
    cfg = load_config(EXAMPLES / "so101_feetech.toml")
    g = cfg.spatial
    assert g is not None
    assert (cfg.l1, cfg.l2, cfg.elbow) == (0.116, 0.135, "relative")
    assert (g.tool, g.shoulder_radial, g.shoulder_height, g.tool_length) == (
        "wrist",
        0.0304,
        0.119,
        0.1592,
    )
    assert g.roles == {
        "yaw": "shoulder_pan",
        "alpha": "shoulder_lift",
        "beta": "elbow_flex",
        "pitch": "wrist_flex",
        "roll": "wrist_roll",
        "gripper": "gripper",
    }
    model = cfg.spatial_model
    assert model is not None
    p = model.forward([cfg.start[n] for n in model.joint_names])
    assert p == pytest.approx([0.0304 + 0.135 + 0.1592, -0.0002, 0.119 + 0.116, 0.0], abs=1e-12)
    assert cfg.keep_out_radius == 0.06
    assert cfg.box is not None and (cfg.box.z_min, cfg.box.z_max) == (0.0, 0.45)


def test_planar_files_read_as_before() -> None:
    for path in sorted(EXAMPLES.glob("*.toml")):
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        if path.name.endswith(".program.toml") or data["arm"].get("kind") == "cylindrical":
            continue
        cfg = load_config(path)
        assert cfg.kind == "planar" and cfg.spatial is None and cfg.spatial_model is None
        assert "kind" not in cfg.to_dict() and "spatial" not in cfg.to_dict()
        data["arm"]["kind"] = "planar"  # saying so changes nothing
        assert parse_config(data, str(path)).to_dict() == cfg.to_dict()


def test_spatial_keys_on_a_planar_file_are_named() -> None:
    data = read("desk_arm.toml")
    data["arm"]["tool_length_m"] = 0.1
    data["arm"]["roles"] = {"yaw": "alpha"}
    data["workspace"]["keep_out_radius_m"] = 0.05
    data["workspace"]["box"] = {
        "x_min_m": -1.0, "x_max_m": 1.0, "y_min_m": -1.0, "y_max_m": 1.0, "z_min_m": 0.0,
    }  # fmt: skip
    got = problems(data)
    assert 'kind = "cylindrical"' in got["arm.tool_length_m"]
    assert 'kind = "cylindrical"' in got["arm.roles"]
    assert "cylindrical" in got["workspace.keep_out_radius_m"]
    assert "unknown key" in got["workspace.box.z_min_m"]


def test_bad_kind_is_named() -> None:
    data = read("desk_arm.toml")
    data["arm"]["kind"] = "scara"
    assert "'planar' or 'cylindrical'" in problems(data)["arm.kind"]


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (lambda d: d["arm"].pop("tool"), "arm.tool", "missing"),
        (lambda d: d["arm"].update(tool="claw"), "arm.tool", "'wrist' or 'level'"),
        (lambda d: d["arm"].pop("tool_length_m"), "arm.tool_length_m", "missing"),
        (lambda d: d["arm"].update(tool_length_m=0.0), "arm.tool_length_m", "positive"),
        (lambda d: d["arm"].update(tool_radial_m=0.1), "arm.tool_radial_m", '"level"'),
        (lambda d: d["arm"].update(shoulder_height_m="high"), "arm.shoulder_height_m", "number"),
        (lambda d: d["arm"].update(shoulder_radial_m=math.inf), "arm.shoulder_radial_m", "finite"),
        (lambda d: d["arm"].update(axis_band_m=-1.0), "arm.axis_band_m", "positive"),
        (lambda d: d["arm"]["roles"].pop("yaw"), "arm.roles.yaw", "missing"),
        (lambda d: d["arm"]["roles"].pop("pitch"), "arm.roles.pitch", "missing"),
        (lambda d: d["arm"]["roles"].update(roll="wristroll"), "arm.roles.roll", "no [joints"),
        (lambda d: d["arm"]["roles"].update(roll="elbow_flex"), "arm.roles.roll", "already"),
        (lambda d: d["arm"]["roles"].update(elbow="x"), "arm.roles.elbow", "unknown key"),
        (lambda d: d["arm"]["roles"].update(yaw=3), "arm.roles.yaw", "a joint's name"),
        (lambda d: d["workspace"]["box"].pop("z_max_m"), "workspace.box.z_max_m", "missing"),
        (lambda d: d["workspace"]["box"].update(z_min_m=1.0), "workspace.box.z_min_m", "below"),
        (lambda d: d["workspace"].update(keep_out_radius_m=0.0), "workspace.keep_out_radius_m",
         "positive"),
        (lambda d: d["workspace"].update(floor_m=0.3), "start", "z = 0.235"),
        (lambda d: d["workspace"].update(keep_out_radius_m=0.4), "start", "keep_out_radius_m"),
        (lambda d: d["workspace"]["box"].update(z_max_m=0.2), "start", "outside workspace.box"),
    ],
)  # fmt: skip
def test_problems_are_named_by_key(edit, key: str, words: str) -> None:  # type: ignore[no-untyped-def]
    data = read("so101_feetech.toml")
    edit(data)
    got = problems(data)
    assert key in got, got
    assert words in got[key], got[key]


def test_a_level_tool_has_no_pitch_role() -> None:
    data = read("mearm_pca9685.toml")
    data["arm"]["roles"]["pitch"] = "gripper"
    data["arm"]["tool_length_m"] = 0.1
    got = problems(data)
    assert "no pitch joint" in got["arm.roles.pitch"]
    assert '"wrist"' in got["arm.tool_length_m"]


def test_the_urdf_table_is_checked() -> None:
    data = read("so101_feetech.toml")
    data["arm"]["urdf"] = {
        "base_link": "base",
        "tip_link": "",
        "origin_m": [0.0, 0.0],
        "joints": {
            "shoulder_lift": {"joint": "nope", "sign": -1},
            "x": {"joint": "gripper", "sign": 2},
        },
    }
    got = problems(data)
    assert "must be a string" in got["arm.urdf.tip_link"]
    assert "three finite numbers" in got["arm.urdf.origin_m"]
    assert "must name a joint" in got["arm.urdf.joints.shoulder_lift.joint"]
    assert "1 or -1" in got["arm.urdf.joints.x.sign"]


def test_a_planar_program_on_a_cylindrical_arm_is_refused_naming_each_point() -> None:
    """armjog run takes a cylindrical arm; a program of [x, y] points is refused on it,
    each point named with the form the arm wants (exit 2, no traceback)."""
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "armjog",
            "run",
            str(EXAMPLES / "square.program.toml"),
            "--check",
            "--config",
            str(EXAMPLES / "so101_feetech.toml"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "is a point [x, y] but" in r.stderr and "give its points as [x, y, z]" in r.stderr
    assert "Traceback" not in r.stderr
