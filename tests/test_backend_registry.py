"""Choosing a backend: the registry, its validation, missing extras, and
``armjog check-config`` through the real entry point."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from armjog.backends import registry
from armjog.backends.feetech import FeetechBackend
from armjog.backends.firmata import FirmataBackend
from armjog.backends.sim import SimBackend
from armjog.config import default_config, load_config
from armjog.errors import ConfigError, MissingExtraError, install_command
from peers.configs import BUS_JOINTS, COUPLED_JOINTS, PWM_JOINTS, config, write_config

EXAMPLES = sorted(
    p
    for p in (Path(__file__).parents[1] / "examples").glob("*.toml")
    if not p.name.endswith(".program.toml")  # programs, not arm files
)


def test_sim_is_the_default():
    backend = registry.make_backend(default_config(), lambda: 0.0)
    assert isinstance(backend, SimBackend)
    assert registry.validate_backend(default_config()) == []


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_is_valid_and_builds(path):
    cfg = load_config(path)
    assert registry.validate_backend(cfg) == []
    backend = registry.make_backend(cfg, lambda: 0.0)  # built, not connected: no I/O
    assert backend.kind == cfg.backend["kind"]
    assert set(backend.joint_names) == set(cfg.joints)
    assert isinstance(registry.make_backend(cfg, lambda: 0.0, "sim"), SimBackend)


def test_kind_override(tmp_path):
    cfg = config(tmp_path, BUS_JOINTS, 'kind = "feetech"\nport = "/dev/null"')
    assert isinstance(registry.make_backend(cfg, lambda: 0.0), FeetechBackend)
    assert isinstance(registry.make_backend(cfg, lambda: 0.0, kind="sim"), SimBackend)


def test_problems_of_the_backend_table_and_joints(tmp_path):
    joints = PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 9").replace(
        "us_per_deg = 11.1111\n", "us_per_dge = 11.1111\n", 1
    )
    cfg = config(tmp_path, joints, 'kind = "firmata"\nbaud = 57600\non_stop = "limp"')
    problems = dict(registry.validate_backend(cfg))
    assert "missing" in problems["backend.port"]
    assert "unknown key" in problems["backend.baud"] and "baud_rate" in problems["backend.baud"]
    assert "hold" in problems["backend.on_stop"]
    assert "already used by joint alpha" in problems["joints.beta.pin"]
    assert "unknown key for the firmata backend" in problems["joints.alpha.us_per_dge"]
    with pytest.raises(ConfigError, match=r"backend\.port"):
        registry.make_backend(cfg, lambda: 0.0)


def test_unknown_kind(tmp_path):
    cfg = config(tmp_path, BUS_JOINTS, 'kind = "arduino"')
    ((key, message),) = registry.validate_backend(cfg)
    assert key == "backend.kind" and "firmata" in message
    with pytest.raises(ConfigError, match="unknown backend 'arduino'"):
        registry.make_backend(cfg, lambda: 0.0)


def test_a_missing_extra_names_it(tmp_path, monkeypatch):
    """Mocked: ``sys.modules["scservo_sdk"] = None`` makes the import fail as if the
    package were not installed (it is installed in the test environment)."""
    monkeypatch.setitem(sys.modules, "scservo_sdk", None)
    cfg = config(tmp_path, BUS_JOINTS, 'kind = "feetech"\nport = "/dev/null"')
    with pytest.raises(MissingExtraError, match=r"install it with: .*pip install ") as info:
        registry.make_backend(cfg, lambda: 0.0)
    assert info.value.extra == "feetech"
    ((key, message),) = registry.validate_backend(cfg)
    assert key == "backend.kind" and "armjog[feetech]" in message
    # the rest of the file is checked all the same (the checks need no SDK)
    cfg = config(tmp_path, BUS_JOINTS, 'kind = "feetech"\nbaud = 1000000')
    problems = registry.validate_backend(cfg)
    assert problems[0][0] == "backend.kind" and "armjog[feetech]" in problems[0][1]
    assert {"backend.port", "backend.baud"} <= {k for k, _ in problems}


def test_state_file_is_next_to_the_config(tmp_path):
    cfg = config(
        tmp_path,
        PWM_JOINTS.format(alpha_addr="pin = 9", beta_addr="pin = 10"),
        'kind = "firmata"\nport = "/dev/null"\nstate_file = "arm.state.json"',
    )
    assert registry.state_file_path(cfg) == tmp_path / "arm.state.json"
    backend = registry.make_backend(cfg, lambda: 0.0)
    assert isinstance(backend, FirmataBackend)


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "armjog.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_check_config_reports_backend_problems(tmp_path):
    path = write_config(tmp_path, BUS_JOINTS.replace("id = 2", "id = 300"), 'kind = "dynamixel"')
    result = run_cli("check-config", str(path))
    assert result.returncode == 1, result.stdout + result.stderr
    assert "backend.port: missing" in result.stdout
    assert "joints.beta.id: must be a whole number in 0..252" in result.stdout


def test_limits_are_checked_whatever_the_other_backend_problems(tmp_path):
    """The jog limits of a joint whose calibration is fine are checked while other keys
    still have problems (they used to wait until every other problem was fixed)."""
    joints = BUS_JOINTS.replace("max_deg = 0.0", "max_deg = 30.0")  # gripper: too wide
    joints = joints.replace("raw_max = 3900", "raw_max = 5000")  # beta: beyond the servo
    cfg = config(tmp_path, joints, 'kind = "feetech"')
    problems = dict(registry.validate_backend(cfg))
    assert "missing" in problems["backend.port"]
    assert "outside what this hardware accepts" in problems["joints.beta.raw_max"]
    assert "past the calibrated range" in problems["joints.gripper.max_deg"]


MIXED = BUS_JOINTS.replace("max_deg = 0.0", "max_deg = 30.0").replace("id = 2", "id = 1")
MIXED = MIXED.replace("raw_max = 3900", "raw_max = 5000\nraw_sero = 3")


def problem_lines(result: subprocess.CompletedProcess[str]) -> list[str]:
    return [line.strip() for line in result.stdout.splitlines()[1:]]


def test_check_config_lists_arm_and_backend_problems_in_one_run(tmp_path):
    """One arm problem and several backend ones: all of them at once, and fixing the arm
    problem brings no new ones."""
    backend = 'kind = "feetech"\nbaud = 1000000\non_stop = "limp"'
    path = write_config(tmp_path, MIXED, backend)
    path.write_text(path.read_text().replace("l1 = 0.20", "l1 = -0.20"))
    first = run_cli("check-config", str(path))
    assert first.returncode == 1, first.stderr
    lines = problem_lines(first)
    keys = [line.split(":")[0] for line in lines]
    for key in (
        "arm.l1",
        "backend.baud",
        "backend.port",
        "backend.on_stop",
        "joints.beta.id",
        "joints.beta.raw_max",
        "joints.beta.raw_sero",
        "joints.gripper.max_deg",
    ):
        assert key in keys, (key, first.stdout)
    assert f"{len(lines)} problem(s)" in first.stdout.splitlines()[0]
    path.write_text(path.read_text().replace("l1 = -0.20", "l1 = 0.20"))
    second = run_cli("check-config", str(path))
    assert problem_lines(second) == [line for line in lines if not line.startswith("arm.l1")]


def test_a_backend_check_waiting_for_an_arm_value_says_so(tmp_path):
    joints = BUS_JOINTS.replace("max_deg = 0.0", 'max_deg = "zero"')
    path = write_config(tmp_path, joints, 'kind = "feetech"\nport = "/dev/null"')
    result = run_cli("check-config", str(path))
    assert result.returncode == 1
    (line,) = [line for line in problem_lines(result) if line.startswith("joints.gripper")]
    assert line.startswith("joints.gripper.max_deg: must be a number")
    assert "check-config also checks joint gripper's limits against its motor's" in line


def test_check_config_names_the_link_angle_limits_a_coupled_motor_needs(tmp_path):
    """The review's case: check-config said ok, and the jog drove the elbow motor past
    its range (clamped silently: the real tip drifted from the model's)."""
    path = write_config(tmp_path, COUPLED_JOINTS, 'kind = "feetech"\nport = "/dev/null"')
    result = run_cli("check-config", str(path))
    assert result.returncode == 1, result.stdout
    lines = problem_lines(result)
    assert [line.split(":")[0] for line in lines] == [
        "arm.link_angle_min_deg",
        "arm.link_angle_max_deg",
    ]
    text = path.read_text().replace(
        'elbow = "absolute"',
        'elbow = "absolute"\nlink_angle_min_deg = -92.1\nlink_angle_max_deg = 83.6',
    )
    path.write_text(text)
    result = run_cli("check-config", str(path))
    assert result.returncode == 0, result.stdout


def test_a_coupled_check_waiting_for_the_elbow_says_so(tmp_path):
    path = write_config(tmp_path, COUPLED_JOINTS, 'kind = "feetech"\nport = "/dev/null"')
    path.write_text(path.read_text().replace('elbow = "absolute"', 'elbow = "bent"'))
    result = run_cli("check-config", str(path))
    (line,) = problem_lines(result)
    assert line.startswith("arm.elbow: must be")
    assert "joint beta's coupled motor reaches every angle" in line


def test_check_config_passes_the_examples():
    for path in EXAMPLES:
        result = run_cli("check-config", str(path))
        assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.parametrize(
    ("executable", "in_venv", "source", "expected"),
    [
        # the README's way: a clone with its .venv, `.venv/bin/pip install ".[web]"`
        (
            "/home/pi/armjog/.venv/bin/python3",
            True,
            "/home/pi/armjog",
            '.venv/bin/pip install ".[feetech]" (in /home/pi/armjog)',
        ),
        # installed from a clone into some other Python
        (
            "/usr/local/bin/python3",
            False,
            "/home/pi/armjog",
            '/usr/local/bin/python3 -m pip install "/home/pi/armjog[feetech]"',
        ),
        # from a package index, into a venv elsewhere
        (
            "/opt/arm/bin/python",
            True,
            None,
            '/opt/arm/bin/python -m pip install "armjog[feetech]"',
        ),
    ],
)
def test_the_missing_extra_says_the_command_to_run(executable, in_venv, source, expected):
    assert (
        install_command("feetech", executable=executable, in_venv=in_venv, source_dir=source)
        == expected
    )


def test_the_missing_extra_names_this_pythons_pip():
    message = str(MissingExtraError("the feetech backend", "feetech"))
    assert "armjog[feetech]" in message
    command = message.split("install it with: ", 1)[1]
    # this Python's pip by its path, or its venv's pip from the source folder it sits in
    pip = Path(sys.executable).with_name("pip")
    assert command.startswith((sys.executable, f"{pip.relative_to(pip.parents[2])} install")), (
        command
    )


@pytest.mark.parametrize("kind", ["feetech", "dynamixel", "firmata", "pca9685"])
def test_backend_defaults_are_what_a_table_without_them_gets_and_what_the_docs_say(tmp_path, kind):
    """Each backend's BACKEND_DEFAULTS: a backend built from a table that leaves the keys
    out has those values, and the arm-file reference (docs/hooks/generated.py) shows
    them."""
    module = importlib.import_module(f"armjog.backends.{kind}")
    joints = (
        BUS_JOINTS
        if kind in ("feetech", "dynamixel")
        else PWM_JOINTS.format(
            alpha_addr="pin = 9" if kind == "firmata" else "channel = 0",
            beta_addr="pin = 10" if kind == "firmata" else "channel = 1",
        )
    )
    port = "" if kind == "pca9685" else '\nport = "/dev/null"'
    cfg = config(tmp_path, joints, f'kind = "{kind}"{port}')
    backend = registry.make_backend(cfg, lambda: 0.0, i2c_factory=lambda: None)
    checked = 0
    for key, value in module.BACKEND_DEFAULTS.items():
        if hasattr(backend, key) and key != "kind":  # the table's kind is given
            assert getattr(backend, key) == value, key
            checked += 1
    assert checked >= 2
    spec = importlib.util.spec_from_file_location(
        "generated", Path(__file__).resolve().parents[1] / "docs" / "hooks" / "generated.py"
    )
    assert spec is not None and spec.loader is not None
    generated = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generated)
    page = generated.backend_keys(kind)
    for key, value in module.BACKEND_DEFAULTS.items():
        (row,) = [line for line in page.splitlines() if line.startswith(f"| `{key}` |")]
        shown = f'`"{value}"`' if isinstance(value, str) else f"`{value}`"
        assert row.endswith(f"| {shown} |"), row
    (row,) = [line for line in page.splitlines() if line.startswith("| `direction` |")]
    assert row.endswith("| `1` |")
