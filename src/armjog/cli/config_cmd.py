"""``armjog check-config FILE``: every problem in an arm file at once."""

from __future__ import annotations

import argparse
import importlib.util

from armjog.config import load_config
from armjog.errors import ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "check-config",
        help="check an arm file and list every problem",
        description="Check an arm TOML file; print every problem with its key and a hint.",
    )
    p.add_argument("file", metavar="FILE", help="arm TOML file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        config = load_config(args.file)
        problems: list[tuple[str, str]] = []
    except ConfigError as exc:
        problems = exc.problems
        config = None
    if config is not None and importlib.util.find_spec("armjog.backends.registry") is not None:
        from armjog.backends import registry

        problems = registry.validate_backend(config)
    if not problems:
        print(f"{args.file}: ok")
        return 0
    print(f"{args.file}: {len(problems)} problem(s)")
    for key, message in problems:
        print(f"  {key}: {message}")
    return 1
