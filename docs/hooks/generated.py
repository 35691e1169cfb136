"""MkDocs hook: the reference pages' generated parts, made from the code at every build.

A page holds ``<!-- generated: NAME -->`` where a generated part goes; :data:`GENERATORS`
maps each NAME to a function returning Markdown. ``armjog.cli.main.build_parser`` gives
the command line; ``armjog.config`` and the backends' key tables give the arm file's
keys. Nothing here is written by hand, so the pages cannot fall behind the code.
"""

from __future__ import annotations

import argparse
import os
import re
from collections.abc import Callable, Iterator
from typing import Any

MARKER = re.compile(r"<!-- generated: ([a-z0-9-]+) -->")


def _cell(text: object) -> str:
    """One table cell: code-quoted where it is a literal, pipes escaped."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _subcommands(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str, Any]]:
    """``(name, one-line help, parser)`` of each subcommand, in the order they were added."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield name, helps.get(name, ""), sub


def _argument_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = []
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if action.option_strings:
            name = ", ".join(f"`{o}`" for o in action.option_strings)
            if action.nargs != 0:
                metavar = action.metavar or action.dest.upper()
                name += f" `{' '.join(metavar) if isinstance(metavar, tuple) else metavar}`"
        else:
            name = f"`{action.metavar or action.dest}`"
        default = ""
        if action.default not in (None, False, [], argparse.SUPPRESS) and action.nargs != 0:
            default = f"`{action.default}`"
        help_text = (action.help or "") % {"default": action.default, "prog": parser.prog}
        if action.choices is not None and not isinstance(action.choices, dict):
            help_text += " (one of " + ", ".join(f"`{c}`" for c in action.choices) + ")"
        rows.append(f"| {name} | {_cell(default)} | {_cell(help_text)} |")
    return rows


def _command_section(name: str, summary: str, parser: argparse.ArgumentParser, depth: int) -> str:
    os.environ["COLUMNS"] = "100"  # the usage line wraps the same on every machine
    usage = parser.format_usage().removeprefix("usage: ").strip()
    out = [f"{'#' * depth} {parser.prog}", ""]
    if summary:
        out += [summary[0].upper() + summary[1:] + ".", ""]
    if parser.description and parser.description != summary:
        out += [parser.description, ""]
    out += ["```text", usage, "```", ""]
    rows = _argument_rows(parser)
    if rows:
        out += ["| argument | default | meaning |", "| --- | --- | --- |", *rows, ""]
    if parser.epilog:
        out += ["```text", parser.epilog.strip(), "```", ""]
    for sub_name, sub_help, sub in _subcommands(parser):
        out.append(_command_section(sub_name, sub_help, sub, depth + 1))
    return "\n".join(out)


def command_line() -> str:
    """Every ``armjog`` subcommand: its usage and a table of its arguments."""
    from armjog.cli.main import build_parser

    return "\n".join(
        _command_section(name, summary, sub, 2)
        for name, summary, sub in _subcommands(build_parser())
    )


def _key_rows(prefix: str, keys: dict[str, str], absent: str) -> list[str]:
    from armjog.config import DEFAULTS, DERIVED_DEFAULTS, REQUIRED_KEYS

    rows = []
    for key, meaning in keys.items():
        full = f"{prefix}.{key}"
        derived = DERIVED_DEFAULTS.get(full, DERIVED_DEFAULTS.get(f"{prefix}.*"))
        if derived is not None:
            default = derived
        elif full in REQUIRED_KEYS:
            default = "required"
        elif full in DEFAULTS:
            value = DEFAULTS[full]
            default = f'`"{value}"`' if isinstance(value, str) else f"`{value:g}`"
        else:
            default = absent
        rows.append(f"| `{key}` | {_cell(meaning)} | {default} |")
    return rows


def _table(
    title: str, prefix: str, keys: dict[str, str], note: str = "", absent: str = "off"
) -> str:
    out = [f"### `[{title}]`", ""]
    if note:
        out += [note, ""]
    out += ["| key | meaning, unit | default |", "| --- | --- | --- |"]
    out += _key_rows(prefix, keys, absent)
    return "\n".join([*out, ""])


def arm_file_keys() -> str:
    """The arm file's tables and keys, from ``armjog.config``'s key tables and defaults."""
    from armjog import config

    box = {
        k: f"{k[0]} {'lower' if 'min' in k else 'upper'} side of the box, m"
        for k in config.BOX_KEYS
    }
    start = {**config.START_KEYS, "NAME_deg": "start angle of any other joint NAME, deg"}
    return "\n".join(
        [
            _table("arm", "arm", config.ARM_KEYS),
            _table(
                "joints.NAME",
                "joints.*",
                config.JOINT_KEYS,
                f"One table per joint; {' and '.join(config.ARM_JOINTS)} are required. "
                "The backend's own keys for the joint (its address and calibration) are "
                "listed below under each backend.",
            ),
            _table("workspace", "workspace", config.WORKSPACE_KEYS),
            _table("workspace.box", "workspace.box", box, "All four, or no box.", "required"),
            *spatial_keys(config),
            _table("control", "control", config.CONTROL_KEYS),
            _table(
                "start",
                "start",
                start,
                "The start pose must satisfy the workspace limits too.",
            ),
            _table("backend", "backend", {"kind": _backend_keys_source("sim")["kind"]}),
            "Each backend's keys are on its page, and below.",
            "",
            *(backend_keys(kind, depth=3) for kind in _hardware_kinds()),
        ]
    )


def spatial_keys(config: Any) -> list[str]:
    """The keys a cylindrical arm's file adds (``kind = "cylindrical"``)."""
    arm = {k: v for k, v in config.SPATIAL_ARM_KEYS.items() if k not in ("roles", "urdf")}
    z = {k: f"z {'lower' if 'min' in k else 'upper'} side of the box, m" for k in config.BOX_Z_KEYS}
    note = 'With `kind = "cylindrical"` (see [the spatial arm](spatial.md)).'
    return [
        _table("arm", "arm", arm, note).replace(
            "### `[arm]`", "### `[arm]` of a cylindrical arm", 1
        ),
        _table("arm.roles", "arm.roles", config.ROLE_KEYS, "Each names a `[joints.NAME]` table."),
        _table("arm.urdf", "arm.urdf", config.URDF_KEYS, "Written by `armjog import-urdf`."),
        _table("workspace", "workspace", {**config.SPATIAL_WORKSPACE_KEYS, **z}, note).replace(
            "### `[workspace]`", "### `[workspace]` of a cylindrical arm", 1
        ),
    ]


def _hardware_kinds() -> tuple[str, ...]:
    from armjog.backends.registry import KINDS

    return tuple(k for k in KINDS if k != "sim")


def _backend_keys_source(kind: str) -> dict[str, str]:
    import importlib

    if kind == "sim":
        from armjog.backends._keys import COMMON_BACKEND_KEYS

        return dict(COMMON_BACKEND_KEYS)
    return dict(importlib.import_module(f"armjog.backends.{kind}").BACKEND_KEYS)


def backend_keys(kind: str, depth: int = 2) -> str:
    """``kind``'s ``[backend]`` keys and its joints' hardware keys, from its module."""
    import importlib

    from armjog.backends import calibration
    from armjog.backends._keys import NOT_GIVEN

    module = importlib.import_module(f"armjog.backends.{kind}")
    address, lo, hi, meaning = module.JOINT_ADDRESS
    units = calibration.PWM_KEYS if kind in ("firmata", "pca9685") else calibration.BUS_KEYS
    joint_keys = {
        address: f"{meaning} ({lo}..{hi})",
        **units,
        **calibration.COMMON_KEYS,
        **getattr(module, "EXTRA_JOINT_KEYS", {}),
    }
    h = "#" * depth
    backend_defaults = getattr(module, "BACKEND_DEFAULTS", {})
    joint_not_given = {
        address: "required",
        **calibration.JOINT_KEY_NOT_GIVEN,
        **{k: "none (not checked)" for k in getattr(module, "EXTRA_JOINT_KEYS", {})},
    }

    def default(key: str, values: dict[str, object], not_given: dict[str, str]) -> str:
        if key in values:
            value = values[key]
            return f'`"{value}"`' if isinstance(value, str) else f"`{value}`"
        return _cell(not_given.get(key, "none"))

    def rows(
        keys: dict[str, str], values: dict[str, object], not_given: dict[str, str]
    ) -> list[str]:
        return [
            f"| `{k}` | {_cell(v)} | {default(k, values, not_given)} |" for k, v in keys.items()
        ]

    return "\n".join(
        [
            f'{h} `kind = "{kind}"`',
            "",
            "In `[backend]`:",
            "",
            "| key | meaning, unit | default |",
            "| --- | --- | --- |",
            *rows(_backend_keys_source(kind), backend_defaults, NOT_GIVEN),
            "",
            "In each `[joints.NAME]` the backend drives:",
            "",
            "| key | meaning, unit | default |",
            "| --- | --- | --- |",
            *rows(joint_keys, calibration.JOINT_KEY_DEFAULTS, joint_not_given),
            "",
        ]
    )


def gamepad_keys() -> str:
    """The ``[gamepad]`` table's keys, from ``armjog.input.gamepad.KEYS``."""
    from armjog.input.gamepad import KEYS

    def default(value: object) -> str:
        if value is None:
            return "see the meaning"
        if isinstance(value, bool):
            return f"`{str(value).lower()}`"
        return f'`"{value}"`' if isinstance(value, str) else f"`{value}`"

    rows = [f"| `{k}` | {_cell(meaning)} | {default(d)} |" for k, (meaning, d) in KEYS.items()]
    return "\n".join(["| key | meaning, unit | default |", "| --- | --- | --- |", *rows, ""])


GENERATORS: dict[str, Callable[[], str]] = {
    "command-line": command_line,
    "gamepad-keys": gamepad_keys,
    "arm-file-keys": arm_file_keys,
    **{
        f"backend-keys-{kind}": (lambda kind=kind: backend_keys(kind)) for kind in _hardware_kinds()
    },
}


def expand(markdown: str) -> str:
    """``markdown`` with each generated part put in; an unknown NAME is an error."""

    def put(match: re.Match[str]) -> str:
        name = match.group(1)
        if name not in GENERATORS:
            raise KeyError(
                f"no generator for <!-- generated: {name} -->; known: {sorted(GENERATORS)}"
            )
        return GENERATORS[name]()

    return MARKER.sub(put, markdown)


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    """MkDocs' hook: called with each page's Markdown before it is rendered."""
    return expand(markdown)
