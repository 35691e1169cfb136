"""``armjog check-config FILE``: every problem in an arm file at once.

The arm part (geometry, limits, workspace, control) and the backend part (the
``[backend]`` table and the joints' hardware keys) are checked in the same run: a
problem in one does not hide the other's. Where the arm part has a problem, the backend
is checked on what could be read of the parsed file (:class:`ArmView`), and a backend
check that needs the broken value says so in that value's problem.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
from dataclasses import dataclass, field
from typing import Any

from armjog.cli.common import UsageError
from armjog.config import JOINT_KEYS, parse_config, read_arm_file
from armjog.errors import ConfigError
from armjog.input.gamepad import check_table


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "check-config",
        help="check an arm file and list every problem",
        description="Check an arm TOML file; print every problem with its key and a hint.",
    )
    p.add_argument("file", metavar="FILE", nargs="?", help="arm TOML file")
    p.add_argument(
        "--config",
        dest="config_file",
        metavar="FILE",
        help="the arm file, as other commands take it",
    )
    p.set_defaults(func=run)


@dataclass(frozen=True)
class JointView:
    """What the backend checks read of a joint: its hardware keys, and its limits in rad
    (None where the file's value has a problem)."""

    name: str
    hardware: dict[str, Any]
    min_rad: float | None
    max_rad: float | None


@dataclass(frozen=True)
class ArmView:
    """What the backend checks read of an arm file whose arm part has problems: the
    ``[backend]`` table, the joints, and the arm values they need, each None (or the
    default, with its key in :attr:`unknown`) where it has a problem."""

    backend: dict[str, Any]
    joints: dict[str, JointView]
    elbow: str
    link_angle_min: float | None
    link_angle_max: float | None
    source: str
    #: Arm keys whose values have problems.
    unknown: frozenset[str] = field(default_factory=frozenset)


def _number(table: dict[str, Any], key: str) -> float | None:
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def arm_view(data: dict[str, Any], path: str, problems: list[tuple[str, str]]) -> ArmView:
    """What the backend checks need of the parsed arm file ``data``, whose arm part has
    ``problems``: read leniently, each value with a problem left unknown."""
    bad = {key for key, _ in problems}
    table = data.get("arm")
    arm: dict[str, Any] = table if isinstance(table, dict) else {}
    elbow = arm.get("elbow", "absolute")
    if "arm.elbow" in bad or elbow not in ("absolute", "relative"):
        elbow = "absolute"
    links = []
    for key in ("link_angle_min_deg", "link_angle_max_deg"):
        value = None if f"arm.{key}" in bad else _number(arm, key)
        links.append(None if value is None else math.radians(value))
    joints: dict[str, JointView] = {}
    table = data.get("joints")
    for name, jt in table.items() if isinstance(table, dict) else ():
        if not isinstance(jt, dict):
            continue
        limits = []
        for key in ("min_deg", "max_deg"):
            value = None if f"joints.{name}.{key}" in bad else _number(jt, key)
            limits.append(None if value is None else math.radians(value))
        hardware = {k: v for k, v in jt.items() if k not in JOINT_KEYS}
        joints[name] = JointView(name, hardware, limits[0], limits[1])
    backend = data.get("backend")
    backend = dict(backend) if isinstance(backend, dict) and backend else {"kind": "sim"}
    backend.setdefault("kind", "sim")
    return ArmView(backend, joints, elbow, links[0], links[1], path, frozenset(bad))


def run(args: argparse.Namespace) -> int:
    given = getattr(args, "config_file", None)  # (a caller's namespace may lack it)
    if (args.file is None) == (given is None):
        raise UsageError("check-config takes one arm file: FILE, or --config FILE")
    if args.file is None:
        args.file = given
    config: Any = None
    problems: list[tuple[str, str]] = []
    notes: list[tuple[str, str]] = []
    try:
        data = read_arm_file(args.file)
    except ConfigError as exc:  # not readable, or not TOML: nothing to check further
        problems = list(exc.problems)
    else:
        try:
            config = parse_config(data, args.file)
        except ConfigError as exc:
            problems = list(exc.problems)
            config = arm_view(data, args.file, problems)
    if config is not None and importlib.util.find_spec("armjog.backends.registry") is not None:
        from armjog.backends import registry

        waiting = registry.checks_waiting_for(config)
        problems = [(k, f"{m}; {waiting[k]}" if k in waiting else m) for k, m in problems]
        problems += registry.validate_backend(config)
        notes = registry.notes(config)
    if config is not None:
        problems += check_table(data.get("gamepad"), config.joints)
    if not problems:
        print(f"{args.file}: ok")
    else:
        print(f"{args.file}: {len(problems)} problem(s)")
    for key, message in problems:
        print(f"  {key}: {message}")
    for key, message in notes:  # the file works; these say what it may not do as meant
        print(f"  note: {key}: {message}")
    return 1 if problems else 0
