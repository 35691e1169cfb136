"""``armjog plot workspace|log|program`` and ``armjog animate``: pictures (PNG, SVG, GIF).

Needs the ``plot`` extra: ``pip install "armjog[plot]"``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from armjog.cli.common import UsageError
from armjog.config import ArmConfig, load_config


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plot",
        help="draw the workspace, a telemetry log or a program's planned path (PNG/SVG)",
        description="Draw a picture; the format comes from the output name (.png or .svg). "
        'Needs the plot extra: pip install "armjog[plot]".',
    )
    kinds = p.add_subparsers(dest="what", metavar="WHAT")
    kinds.required = True

    w = kinds.add_parser(
        "workspace",
        help="the reachable region under every limit, coloured by manipulability (a "
        "cylindrical arm's in its plane and from above, swept by the yaw)",
    )
    _common(w, "workspace.png")
    w.add_argument("--resolution", type=int, default=400, help="grid points across (default 400)")
    w.set_defaults(func=_workspace)

    lg = kinds.add_parser(
        "log",
        help="joint angles, rates, tip path (in 3D for a cylindrical arm) and status over time",
    )
    lg.add_argument("telemetry", metavar="TELEMETRY", help="JSON lines from armjog drive/run --log")
    _common(lg, None)
    lg.set_defaults(func=_log)

    pr = kinds.add_parser(
        "program", help="a program's planned path on the workspace (in 3D for a cylindrical arm)"
    )
    pr.add_argument("program", metavar="PROGRAM", help="program file (TOML)")
    _common(pr, None)
    pr.set_defaults(func=_program)

    a = subparsers.add_parser(
        "animate",
        help="an animated GIF of a telemetry log",
        description='Animate a telemetry log as a GIF. Needs: pip install "armjog[plot]".',
    )
    a.add_argument("telemetry", metavar="TELEMETRY", help="JSON lines from armjog drive/run --log")
    a.add_argument(
        "--config", metavar="FILE", help="arm TOML file (default: the built-in desk arm)"
    )
    a.add_argument("-o", "--output", metavar="FILE", help="GIF file (default: TELEMETRY.gif)")
    a.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    a.set_defaults(func=_animate)


def _common(p: argparse.ArgumentParser, default: str | None) -> None:
    p.add_argument(
        "--config", metavar="FILE", help="arm TOML file (default: the built-in desk arm)"
    )
    hint = f"default: {default}" if default else "default: the input's name with .png"
    p.add_argument("-o", "--output", metavar="FILE", help=f"PNG or SVG file ({hint})")
    p.set_defaults(default_output=default)


def _output(args: argparse.Namespace, source: str | None, suffix: str = ".png") -> str:
    if args.output:
        return str(args.output)
    if source is None:
        return str(args.default_output)
    return str(Path(source).with_suffix("").with_suffix(suffix).name)


def _config(args: argparse.Namespace) -> ArmConfig:
    """The arm file (planar or cylindrical: the pictures draw both)."""
    return load_config(args.config)


def _done(path: Path) -> int:
    print(f"armjog: wrote {path}", file=sys.stderr)
    return 0


#: The grid points across a workspace picture: fewer draws nothing, more takes long.
RESOLUTION_RANGE = (20, 4000)


def _workspace(args: argparse.Namespace) -> int:
    from armjog.plot.workspace import plot_workspace

    lo, hi = RESOLUTION_RANGE
    if not lo <= args.resolution <= hi:
        raise UsageError(
            f"--resolution must be {lo} to {hi} grid points across, got {args.resolution}"
        )

    return _done(plot_workspace(_config(args), _output(args, None), resolution=args.resolution))


def _log(args: argparse.Namespace) -> int:
    from armjog.moves.telemetry import load_telemetry
    from armjog.plot.log import plot_log

    log = load_telemetry(args.telemetry)
    return _done(plot_log(log, _config(args), _output(args, args.telemetry)))


def _program(args: argparse.Namespace) -> int:
    from armjog.moves.program import load_program, plan_program
    from armjog.plot.program import plot_program

    config = _config(args)
    plan = plan_program(load_program(args.program), config)
    name = Path(args.program).name.removesuffix(".toml").removesuffix(".program")
    return _done(plot_program(plan, config, _output(args, name)))


def _animate(args: argparse.Namespace) -> int:
    from armjog.moves.telemetry import load_telemetry
    from armjog.plot.animate import animate_log

    log = load_telemetry(args.telemetry)
    out = args.output or Path(args.telemetry).with_suffix(".gif").name
    return _done(animate_log(log, _config(args), out, fps=args.fps))
