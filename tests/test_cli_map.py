"""``armjog map`` through the real console entry point and ``python -m``."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from armjog import TwoLinkArm

README_ARGS = ["--l1", "0.2", "--l2", "0.15", "--alpha", "30", "--beta", "75", "--vx", "0.05"]
README_ARGS += ["--vy", "0"]
KEYS = {"alpha_rate", "beta_rate", "status", "scale", "achieved_vx", "achieved_vy"}


def console_script() -> str:
    """The installed ``armjog`` executable next to this interpreter (pip puts it there)."""
    path = Path(sysconfig.get_path("scripts")) / "armjog"
    assert path.exists(), f"armjog is not installed for {sys.executable}: pip install -e ."
    return str(path)


def run(*args: str, module: bool = False) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "armjog.cli.main"] if module else [console_script()]
    return subprocess.run([*cmd, "map", *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("module", [False, True], ids=["console-script", "python-m"])
def test_json_is_exactly_one_object_with_the_keys(module: bool) -> None:
    p = run(*README_ARGS, "--json", module=module)
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""
    lines = p.stdout.splitlines()
    assert len(lines) == 1
    out = json.loads(lines[0])
    assert set(out) == KEYS
    assert out["alpha_rate"] == pytest.approx(5.24292770785503, rel=1e-14)
    assert out["beta_rate"] == pytest.approx(-23.390904037010287, rel=1e-14)
    assert out["status"] == "ok"
    assert out["scale"] == 1.0
    assert (out["achieved_vx"], out["achieved_vy"]) == pytest.approx((0.05, 0.0), abs=1e-15)


def test_json_equals_the_library_in_degrees() -> None:
    args = ["--l1", "0.3", "--l2", "0.25", "--alpha", "-20", "--beta", "100"]
    args += ["--vx", "-0.02", "--vy", "0.07", "--json"]
    out = json.loads(run(*args).stdout)
    r = TwoLinkArm(0.3, 0.25).joint_rates(math.radians(-20), math.radians(100), -0.02, 0.07)
    assert out["alpha_rate"] == math.degrees(r.alpha_rate)
    assert out["beta_rate"] == math.degrees(r.beta_rate)
    assert (out["achieved_vx"], out["achieved_vy"]) == (r.achieved_vx, r.achieved_vy)


def test_readable_output_by_default() -> None:
    p = run(*README_ARGS)
    assert p.returncode == 0
    assert p.stdout.splitlines() == [
        "dalpha/dt = +5.24293 deg/s",
        "dbeta/dt  = -23.3909 deg/s",
        "status    = ok (exact inverse)",
        "achieved  = (+0.05, -3.46945e-18) per s",
    ]


def test_elbow_relative_is_the_same_motion() -> None:
    """β_rel = 75° − 30° = 45° is the README pose: the same dα/dt, and
    dβ_rel/dt = dβ_abs/dt − dα/dt."""
    args = README_ARGS.copy()
    args[args.index("--beta") + 1] = "45"
    out = json.loads(run(*args, "--elbow", "relative", "--json").stdout)
    absolute = json.loads(run(*README_ARGS, "--json").stdout)
    assert out["alpha_rate"] == pytest.approx(absolute["alpha_rate"], rel=1e-13)
    assert out["beta_rate"] == pytest.approx(
        absolute["beta_rate"] - absolute["alpha_rate"], rel=1e-13
    )
    assert out["achieved_vx"] == pytest.approx(0.05, rel=1e-13)


def test_max_rate_in_degrees_per_second_scales_both() -> None:
    """|dβ/dt| = 23.39°/s > 10°/s: both rates times 10/23.39, dβ/dt lands on −10."""
    out = json.loads(run(*README_ARGS, "--max-rate", "10", "--json").stdout)
    assert out["beta_rate"] == pytest.approx(-10.0, rel=1e-13)
    assert out["scale"] == pytest.approx(10 / 23.390904037010287, rel=1e-13)
    assert out["alpha_rate"] == pytest.approx(5.24292770785503 * out["scale"], rel=1e-13)
    assert out["achieved_vx"] == pytest.approx(0.05 * out["scale"], rel=1e-13)
    loose = json.loads(run(*README_ARGS, "--max-rate", "90", "--json").stdout)
    assert loose["scale"] == 1.0
    readable = run(*README_ARGS, "--max-rate", "10").stdout
    assert "scale     = 0.427517 (both rates scaled down to respect --max-rate)" in readable


def test_singular_request_is_reported() -> None:
    """The paper's example: pushing straight out at full reach."""
    args = ["--l1", "1", "--l2", "1", "--alpha", "45", "--beta", "45", "--vx", "1", "--vy", "1"]
    out = json.loads(run(*args, "--json").stdout)
    assert out["status"] == "singular"
    assert math.hypot(out["achieved_vx"], out["achieved_vy"]) < 1e-12
    assert "cannot be produced" in run(*args).stdout


@pytest.mark.parametrize(
    ("flag", "value", "match"),
    [
        ("--l1", "0", "--l1: l1 must be a positive finite number"),
        ("--l2", "-0.15", "--l2: l2 must be a positive finite number"),
        ("--l1", "inf", "--l1: l1 must be a positive finite number"),
        ("--alpha", "nan", "--alpha: must be a finite number"),
        ("--beta", "inf", "--beta: must be a finite number"),
        ("--vx", "nan", "--vx: must be a finite number"),
        ("--vy", "-inf", "--vy: must be a finite number"),
        ("--max-rate", "0", "--max-rate: must be a positive number of deg/s"),
        ("--max-rate", "-5", "--max-rate: must be a positive number of deg/s"),
        ("--max-rate", "nan", "--max-rate: must be a positive number of deg/s"),
        ("--alpha", "thirty", "argument --alpha: invalid float value: 'thirty'"),
        ("--elbow", "sideways", "argument --elbow: invalid choice: 'sideways'"),
    ],
)
def test_bad_input_names_the_flag_and_exits_2(flag: str, value: str, match: str) -> None:
    p = run(*with_value(flag, value))
    assert p.returncode == 2
    assert p.stdout == ""
    assert match in p.stderr


def test_bad_input_with_json_prints_no_json() -> None:
    p = run(*with_value("--l2", "0"), "--json")
    assert (p.returncode, p.stdout) == (2, "")
    assert "--l2: l2 must be a positive finite number" in p.stderr


def with_value(flag: str, value: str) -> list[str]:
    """README_ARGS with ``flag`` set to ``value``, spelled ``--flag=value`` (so that a
    value such as ``-inf`` is not taken for an option)."""
    args = README_ARGS.copy()
    if flag in args:
        del args[args.index(flag) : args.index(flag) + 2]
    return [*args, f"{flag}={value}"]


def test_missing_flag_is_named() -> None:
    p = run(*README_ARGS[:-2])
    assert p.returncode == 2 and p.stdout == ""
    assert "--vy" in p.stderr


def test_overflowing_rates_are_refused_not_printed_as_infinity() -> None:
    p = run("--l1", "1e-300", "--l2", "1e-300", "--alpha", "30", "--beta", "75",
            "--vx", "1e300", "--vy", "0", "--json")  # fmt: skip
    assert p.returncode == 2 and p.stdout == ""
    assert "--vx/--vy: the joint rates for this velocity overflow" in p.stderr
