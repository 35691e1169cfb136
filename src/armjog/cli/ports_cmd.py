"""``armjog ports``: the serial devices plugged in, what each probably is, and the line
to paste into an arm file's ``[backend]`` so that it finds the device again after its
path changes."""

from __future__ import annotations

import argparse

from armjog.backends.ports import describe, list_ports


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "ports",
        help="list the serial devices plugged in (Arduinos, bus servo adapters)",
        description="List the serial devices pyserial finds, each with its USB id, what it "
        "probably is (an Arduino, a CH340/CH343 or FTDI adapter, a U2D2) and a line for the "
        'arm file\'s [backend]: serial_number = "..." finds the device on every connect, '
        "whatever its path (/dev/ttyACM0 may come back as /dev/ttyACM1 after a replug).",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for line in describe(list_ports()):
        print(line)
    return 0
