"""``armjog sim`` and ``armjog serve``: drive an arm from a web page.

``sim`` runs the built-in desk arm (or ``--config FILE``) on the simulated backend;
``serve`` runs a configured arm on its backend. Both bind 127.0.0.1 unless ``--host``
says otherwise; any other address needs an access token, generated and printed in
the URL unless ``--token`` or ``ARMJOG_TOKEN`` gives one. Ctrl-C or SIGTERM stops the
arm first, then closes the sockets and the backend.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import threading
import webbrowser
from typing import Any

from armjog.cli.common import add_config_arguments, load, open_backend
from armjog.config import ArmConfig, default_config, load_config
from armjog.errors import ArmjogError

DEFAULT_PORT = 8765


class _UsageError(ArmjogError, ValueError):
    """Bad arguments (exit status 2)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser(
        "sim",
        help="drive a simulated arm from a web page (opens the browser)",
        description="Start the jog loop on a simulated arm and serve the page that drives "
        "it: arrow keys or WASD, a touch joystick, a gamepad, or press and hold on the "
        "workspace. Without --config, the built-in desk arm.",
    )
    sim.add_argument(
        "--config", metavar="FILE", help="simulate this arm (default: the built-in desk arm)"
    )
    _add_server_arguments(sim)
    sim.set_defaults(func=run_sim)

    serve = subparsers.add_parser(
        "serve",
        help="drive a configured arm from a web page",
        description="Start the jog loop on the arm a config file describes, on its backend "
        "(or --backend), and serve the page that drives it.",
    )
    add_config_arguments(serve)
    _add_server_arguments(serve)
    serve.set_defaults(func=run_serve)


def _add_server_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1: this machine only; any other, "
        "such as 0.0.0.0 for a phone on your network, needs an access token)",
    )
    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"port (default {DEFAULT_PORT}; 0 picks a free one)",
    )
    p.add_argument(
        "--token",
        metavar="TOKEN",
        help="access token (default: $ARMJOG_TOKEN, else one is generated when needed)",
    )
    p.add_argument("--no-browser", action="store_true", help="do not open the browser")
    p.add_argument(
        "-v", "--verbose", action="store_true", help="log connections and requests (token redacted)"
    )


def run_sim(args: argparse.Namespace) -> int:
    config = default_config() if args.config is None else load_config(args.config)
    return _serve(args, config, "sim")


def run_serve(args: argparse.Namespace) -> int:
    if args.config is None:
        raise _UsageError("serve needs --config FILE (armjog sim runs the built-in desk arm)")
    return _serve(args, load(args), args.backend)


def _token(args: argparse.Namespace) -> tuple[str | None, bool]:
    """The token to use and whether it was generated here (then the URL shows it)."""
    from armjog.server.auth import TOKEN_ENV, check_token, generate_token, is_loopback_host

    given = args.token or os.environ.get(TOKEN_ENV) or None
    if given is not None:
        try:
            return check_token(given), False
        except ValueError as exc:
            raise _UsageError(str(exc)) from None
    if is_loopback_host(args.host):
        return None, False
    return generate_token(), True


def _serve(args: argparse.Namespace, config: ArmConfig, backend_kind: str | None) -> int:
    try:
        from armjog.server.runner import ArmUvicorn, bind, page_url, uvicorn_config
    except ImportError as exc:  # pragma: no cover - the web extra is missing
        from armjog.errors import MissingExtraError

        raise MissingExtraError(f"armjog {args.command}", "web", exc) from None
    from armjog.control.clock import RateLimiter
    from armjog.control.loop import JogLoop
    from armjog.server.app import arm_name, create_app
    from armjog.server.auth import AccessPolicy

    name = f"armjog {args.command}"
    if not 0 <= args.port <= 65535:
        raise _UsageError(f"--port must be within 0..65535, got {args.port}")
    token, generated = _token(args)
    try:
        sock = bind(args.host, args.port)
    except OSError as exc:
        hint = "; pass --port 0 to pick a free port" if args.port else ""
        print(
            f"{name}: error: cannot listen on {args.host}:{args.port}: {exc.strerror or exc}{hint}",
            file=sys.stderr,
        )
        return 1
    port = sock.getsockname()[1]

    clock = RateLimiter(config.rate_hz)
    loop = JogLoop(config, open_backend(config, clock, backend_kind), clock)
    try:
        loop.connect()
    except BaseException:
        sock.close()
        raise
    app = create_app(loop, AccessPolicy(token, args.host))
    shown_url = page_url(args.host, port, token if generated else None)
    open_url = page_url(args.host, port, token)

    def ready() -> None:
        print(
            f"{name}: {arm_name(config.source)}, {loop.backend.kind} backend, "
            f"{config.rate_hz:g} Hz",
            flush=True,
        )
        print(f"{name}: open {shown_url}", flush=True)
        if token is not None and not generated:
            print(f"{name}: (add ?token=<your token> to the URL)", flush=True)
        print(f"{name}: Ctrl-C stops the arm and quits", flush=True)
        if not args.no_browser:
            threading.Thread(target=webbrowser.open, args=(open_url,), daemon=True).start()

    level = "info" if args.verbose else "warning"
    server = ArmUvicorn(uvicorn_config(app, token, level), loop, on_ready=ready)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    # The app's lifespan shut the loop down, unless startup failed or a second Ctrl-C
    # cut the shutdown short: then do it here (it is safe to repeat).
    loop.shutdown()
    print(f"{name}: {_final_report(loop.telemetry)}", flush=True)
    return 0


def _final_report(telemetry: dict[str, Any]) -> str:
    if not telemetry:
        return "stopped before the arm moved; backend closed"
    rates = (telemetry.get("alpha_rate", 0.0), telemetry.get("beta_rate", 0.0))
    moving = any(abs(r) > 1e-9 for r in rates)
    what = "arm still moving (it did not come to rest in time)" if moving else "arm stopped"
    return (
        f"{what} at alpha = {math.degrees(telemetry['alpha']):.2f} deg, "
        f"beta = {math.degrees(telemetry['beta']):.2f} deg "
        f"(tip at x = {telemetry['x'] * 1e3:.1f} mm, y = {telemetry['y'] * 1e3:.1f} mm); "
        "backend closed"
    )
