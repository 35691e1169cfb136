"""``armjog map``: one tip velocity to joint rates, in degrees for people."""

from __future__ import annotations

import argparse
import json
import math
import sys

from armjog.core import TwoLinkArm
from armjog.errors import InputError

_FLAGS = {
    "l1": "--l1",
    "l2": "--l2",
    "alpha": "--alpha",
    "beta": "--beta",
    "vx": "--vx",
    "vy": "--vy",
    "vx, vy": "--vx/--vy",
    "max_rate": "--max-rate",
    "elbow": "--elbow",
}


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "map",
        help="joint rates (deg/s) for one tip velocity",
        description="Map a tip velocity to joint rates for a planar two-link arm. "
        "Angles in degrees, lengths in any unit, velocities in that unit per second.",
    )
    p.add_argument("--l1", type=float, required=True, help="length of link 1")
    p.add_argument("--l2", type=float, required=True, help="length of link 2")
    p.add_argument("--alpha", type=float, required=True, help="link 1 angle from horizontal, deg")
    p.add_argument("--beta", type=float, required=True, help="second angle, deg (see --elbow)")
    p.add_argument("--vx", type=float, required=True, help="tip velocity along x, length/s")
    p.add_argument("--vy", type=float, required=True, help="tip velocity along y, length/s")
    p.add_argument(
        "--elbow",
        choices=("absolute", "relative"),
        default="absolute",
        help="absolute: beta from the horizontal (default); relative: beta from link 1",
    )
    p.add_argument("--max-rate", type=float, help="joint speed limit, deg/s (scales both rates)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the joint rates for the state and velocity in ``args``; 2 on bad input."""
    try:
        arm = TwoLinkArm(args.l1, args.l2, args.elbow)
        for name in ("alpha", "beta", "vx", "vy"):
            if not math.isfinite(getattr(args, name)):
                raise InputError(f"must be a finite number, got {getattr(args, name)!r}", name)
        max_rate = None
        if args.max_rate is not None:
            if not args.max_rate > 0.0:  # also rejects NaN
                raise InputError(
                    f"must be a positive number of deg/s (inf for no limit), got {args.max_rate!r}",
                    "max_rate",
                )
            max_rate = math.radians(args.max_rate)
        r = arm.joint_rates(
            math.radians(args.alpha), math.radians(args.beta), args.vx, args.vy, max_rate
        )
        if not all(map(math.isfinite, (r.alpha_rate, r.beta_rate, r.achieved_vx, r.achieved_vy))):
            raise InputError(
                "the joint rates for this velocity overflow a float: "
                "give a smaller velocity (or longer links)",
                "vx, vy",
            )
    except InputError as exc:
        flag = _FLAGS.get(exc.argument, exc.argument)
        print(f"armjog map: error: {flag}: {exc}", file=sys.stderr)
        return 2
    out = {
        "alpha_rate": math.degrees(r.alpha_rate),
        "beta_rate": math.degrees(r.beta_rate),
        "status": r.status,
        "scale": r.scale,
        "achieved_vx": r.achieved_vx,
        "achieved_vy": r.achieved_vy,
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"dalpha/dt = {out['alpha_rate']:+.6g} deg/s")
    print(f"dbeta/dt  = {out['beta_rate']:+.6g} deg/s")
    print(f"status    = {r.status}{_STATUS_NOTES[r.status]}")
    if r.scale < 1.0:
        print(f"scale     = {r.scale:.6g} (both rates scaled down to respect --max-rate)")
    print(f"achieved  = ({r.achieved_vx:+.6g}, {r.achieved_vy:+.6g}) per s")
    return 0


_STATUS_NOTES = {
    "ok": " (exact inverse)",
    "near_singular": " (near a singularity: the part along the links is damped)",
    "singular": " (at a singularity: the part along the links cannot be produced)",
}
