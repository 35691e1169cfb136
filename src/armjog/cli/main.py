"""Entry point of the ``armjog`` command: builds the parser from the subcommand modules."""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from armjog import __version__
from armjog.errors import ArmjogError

#: Subcommand modules, each with ``register(subparsers)`` that adds its parser and sets
#: ``func(args) -> int`` as the parser's default.
SUBCOMMANDS = (
    "armjog.cli.calibrate_cmd",
    "armjog.cli.map_cmd",
    "armjog.cli.config_cmd",
    "armjog.cli.ports_cmd",
    "armjog.cli.drive_cmd",
    "armjog.cli.gamepad_cmd",
    "armjog.cli.sim_cmd",
    "armjog.cli.run_cmd",
    "armjog.cli.plot_cmd",
    "armjog.cli.urdf_cmd",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="armjog",
        description="Drive a robot arm's tip in Cartesian space.",
    )
    parser.add_argument("--version", action="version", version=f"armjog {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="armjog: %(levelname)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except ArmjogError as exc:
        print(f"armjog {args.command}: error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ValueError) else 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `armjog ... | head`: the reader has all it wanted
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the flush at exit fails silently
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
