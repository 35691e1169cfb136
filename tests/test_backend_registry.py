"""Choosing a backend: the registry, its validation, missing extras, and
``armjog check-config`` through the real entry point."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from armjog.backends import registry
from armjog.backends.feetech import FeetechBackend
from armjog.backends.firmata import FirmataBackend
from armjog.backends.sim import SimBackend
from armjog.config import default_config, load_config
from armjog.errors import ConfigError, MissingExtraError
from peers.configs import BUS_JOINTS, PWM_JOINTS, config, write_config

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
    with pytest.raises(MissingExtraError, match=r'pip install "armjog\[feetech\]"') as info:
        registry.make_backend(cfg, lambda: 0.0)
    assert info.value.extra == "feetech"
    ((key, message),) = registry.validate_backend(cfg)
    assert key == "backend.kind" and "armjog[feetech]" in message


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


def test_check_config_passes_the_examples():
    for path in EXAMPLES:
        result = run_cli("check-config", str(path))
        assert result.returncode == 0, result.stdout + result.stderr
