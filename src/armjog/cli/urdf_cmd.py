"""``armjog import-urdf ROBOT.urdf [--tip LINK] -o ARM.toml``: an arm file from a URDF."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from armjog.config import check_config
from armjog.urdf import arm_file_text, read_urdf, recognise


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "import-urdf",
        help="write an arm file from a URDF of a cylindrical arm",
        description=(
            "Read a URDF's joints (origins, axes, limits), recognise a cylindrical arm "
            "(a vertical yaw axis, the pair's parallel horizontal axes, a wrist pitch, "
            "roll, gripper) and write an arm file with its geometry, joint roles and "
            "limits. A URDF that is not such an arm is refused, naming the joint that "
            "breaks the pattern."
        ),
    )
    p.add_argument("urdf", metavar="ROBOT.urdf", help="the URDF file (xacro: expand it first)")
    p.add_argument("--tip", metavar="LINK", help="the link whose origin is the tool point")
    p.add_argument(
        "-o", "--output", metavar="ARM.toml", required=True, help="the arm file to write"
    )
    p.add_argument("--force", action="store_true", help="overwrite ARM.toml if it exists")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    arm = recognise(read_urdf(args.urdf), args.tip)
    out = Path(args.output)
    if out.exists() and not args.force:
        print(f"armjog import-urdf: {out} exists; give --force to overwrite it", file=sys.stderr)
        return 2
    text = arm_file_text(arm, args.urdf)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        print(f"armjog import-urdf: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    roles = ", ".join(f"{k} = {v.joint.name}" for k, v in arm.roles.items())
    print(f"{out}: a cylindrical arm ({arm.tool} tool), tool point at {arm.tip_link}; {roles}")
    for note in arm.notes:
        print(f"  note: {note}")
    problems = check_config(out)
    for key, message in problems:
        print(f"  {key}: {message}")
    return 1 if problems else 0
