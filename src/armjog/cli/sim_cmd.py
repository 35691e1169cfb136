"""``armjog sim`` and ``armjog serve``: drive an arm from a web page.

``sim`` runs the built-in desk arm (or ``--config FILE``) on the simulated backend;
``serve`` runs a configured arm on its backend. Both bind 127.0.0.1 unless ``--host``
says otherwise; any other address needs an access token, generated and printed in
the URL unless ``--token``, ``--token-file`` or ``ARMJOG_TOKEN`` gives one (at least
128 bits). ``--tls-cert`` and ``--tls-key`` serve https (and wss), which browsers need
off localhost for the Gamepad API. ``--log FILE`` records every control tick as a JSON
line, as ``armjog drive --log`` does, for ``armjog teach``, ``armjog plot log`` and
``armjog animate``. Ctrl-C, SIGTERM
or SIGHUP stops the arm first, then closes the sockets and the backend, then the log.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import threading
import webbrowser
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from armjog.cli.common import (
    UsageError,
    add_config_arguments,
    cannot_write_log,
    open_backend,
)
from armjog.config import ArmConfig, default_config, load_config

if TYPE_CHECKING:  # the web extra's: imported when serving
    from armjog.server.runner import TelemetryLog, TlsFiles

DEFAULT_PORT = 8765

#: A self-signed certificate and its key for --tls-cert and --tls-key, one command.
OPENSSL_COMMAND = (
    'openssl req -x509 -newkey rsa:2048 -nodes -days 365 -subj "/CN=armjog" '
    '-addext "subjectAltName=IP:192.168.1.20,IP:127.0.0.1,DNS:localhost" '
    "-keyout armjog-key.pem -out armjog-cert.pem"
)

#: Shown in --help (``{command}`` and ``{openssl}`` filled in): how to serve https.
TLS_EPILOG = """\
https: browsers keep some features, the Gamepad API among them, to secure contexts:
https pages, or http://localhost on the machine itself. To drive from a phone or
another computer, serve https with a certificate and its unencrypted key (PEM files).
A self-signed one for this machine's address on your network (here 192.168.1.20; list
every name and address you will type in the browser), valid for a year:

  {openssl}

then: {command} --host 0.0.0.0 --tls-cert armjog-cert.pem --tls-key armjog-key.pem
The browser warns once about a self-signed certificate (accept it, or install the
certificate on the phone as trusted); the page and its WebSocket then use https and wss.
"""


class _HelpFormatter(argparse.HelpFormatter):
    """Wraps the description; keeps text with line breaks (the epilog) as it is, so the
    openssl command stays on one line for copying."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser(
        "sim",
        help="drive a simulated arm from a web page (opens the browser)",
        description="Start the jog loop on a simulated arm and serve the page that drives "
        "it: arrow keys or WASD, a touch joystick, a gamepad, or press and hold on the "
        "workspace. Without --config, the built-in desk arm.",
        epilog=TLS_EPILOG.format(command="armjog sim", openssl=OPENSSL_COMMAND),
        formatter_class=_HelpFormatter,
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
        epilog=TLS_EPILOG.format(command="armjog serve --config arm.toml", openssl=OPENSSL_COMMAND),
        formatter_class=_HelpFormatter,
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
    token = p.add_mutually_exclusive_group()
    token.add_argument(
        "--token",
        metavar="TOKEN",
        help="access token, at least 128 bits (22 random letters and digits); other users "
        "of this machine can see it in ps, so prefer --token-file or $ARMJOG_TOKEN "
        "(default: $ARMJOG_TOKEN, else one is generated when needed)",
    )
    token.add_argument(
        "--token-file",
        metavar="FILE",
        help="read the access token from the first line of FILE",
    )
    p.add_argument(
        "--tls-cert",
        metavar="FILE",
        help="serve https with this certificate (PEM); needs --tls-key too (see below)",
    )
    p.add_argument(
        "--tls-key",
        metavar="FILE",
        help="the certificate's private key, PEM, unencrypted; needs --tls-cert",
    )
    p.add_argument(
        "--log",
        metavar="FILE",
        help="record the session: one telemetry JSON line per control tick, as armjog "
        "drive --log writes, for armjog teach, armjog plot log and armjog animate "
        "(about 250 bytes a tick: some 180 MB an hour at 200 Hz); overwrites FILE",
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
        raise UsageError("serve needs --config FILE (armjog sim runs the built-in desk arm)")
    return _serve(args, load_config(args.config), args.backend)


def _token(args: argparse.Namespace) -> tuple[str | None, bool]:
    """The token to use and whether it was generated here (then the URL shows it)."""
    from armjog.server.auth import (
        TOKEN_ENV,
        check_token,
        generate_token,
        is_loopback_host,
        read_token_file,
    )

    try:
        given = args.token or None
        if given is None and args.token_file is not None:
            given = read_token_file(args.token_file)
        given = given or os.environ.get(TOKEN_ENV) or None
        if given is not None:
            return check_token(given), False
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if is_loopback_host(args.host):
        return None, False
    return generate_token(), True


def _tls(args: argparse.Namespace) -> TlsFiles | None:
    """The checked certificate and key, or None without either flag."""
    from armjog.server.runner import TlsError, load_tls

    cert, key = args.tls_cert, args.tls_key
    if cert is None and key is None:
        return None
    if key is None:
        raise UsageError("--tls-cert needs --tls-key FILE too (the certificate's private key)")
    if cert is None:
        raise UsageError("--tls-key needs --tls-cert FILE too (the certificate)")
    try:
        return load_tls(cert, key)
    except TlsError as exc:
        raise UsageError(str(exc)) from None


def _open_log(args: argparse.Namespace, config: ArmConfig) -> TelemetryLog | None:
    """The --log file, opened to check it can be written (None without the flag)."""
    from armjog.moves.telemetry import log_keys
    from armjog.server.runner import TelemetryLog

    if args.log is None:
        return None
    try:
        return TelemetryLog(args.log, log_keys(config))
    except OSError as exc:
        raise cannot_write_log(args.log, exc) from None


@contextlib.contextmanager
def _signals_noted(requested: threading.Event) -> Iterator[None]:
    """Within it, SIGTERM and SIGHUP only set ``requested``: one that arrives while the
    server is being set up (before uvicorn handles them) ends it cleanly once it has
    started, instead of killing the process."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = [n for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n)]
    previous = {n: signal.signal(getattr(signal, n), lambda *_: requested.set()) for n in names}
    try:
        yield
    finally:
        for n, handler in previous.items():
            signal.signal(getattr(signal, n), handler)


def _serve(args: argparse.Namespace, config: ArmConfig, backend_kind: str | None) -> int:
    requested = threading.Event()
    with _signals_noted(requested):
        return _serve_noted(args, config, backend_kind, requested)


def _serve_noted(
    args: argparse.Namespace,
    config: ArmConfig,
    backend_kind: str | None,
    stop_requested: threading.Event,
) -> int:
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
        raise UsageError(f"--port must be within 0..65535, got {args.port}")
    token, generated = _token(args)
    tls = _tls(args)
    https = tls is not None
    log = _open_log(args, config)  # checked, not yet emptied
    try:
        sock = bind(args.host, args.port)
    except OSError as exc:
        if log is not None:
            log.discard()
        hint = "; pass --port 0 to pick a free port" if args.port else ""
        print(
            f"{name}: error: cannot listen on {args.host}:{args.port}: {exc.strerror or exc}{hint}",
            file=sys.stderr,
        )
        return 1
    except BaseException:
        if log is not None:
            log.discard()
        raise
    port = sock.getsockname()[1]

    # Undone in reverse order, also on an error: the loop shut down, then the log
    # closed (so it has the last ticks), then the socket.
    with contextlib.ExitStack() as cleanup:
        cleanup.callback(sock.close)
        if log is not None:
            log.on_error = lambda error: print(
                f"{name}: error: {error}; the recording stops here (the arm is still served)",
                file=sys.stderr,
                flush=True,
            )
            cleanup.callback(log.close)
        clock = RateLimiter(config.rate_hz)
        loop = JogLoop(config, open_backend(config, clock, backend_kind), clock)
        if log is not None:
            try:
                log.start()
            except OSError as exc:
                raise cannot_write_log(args.log, exc) from None
            loop.add_listener(log)
        loop.connect()
        cleanup.callback(loop.shutdown)
        app = create_app(loop, AccessPolicy(token, args.host, scheme="https" if https else None))
        shown_url = page_url(args.host, port, token if generated else None, https=https)
        open_url = page_url(args.host, port, token, https=https)

        def ready() -> None:
            print(
                f"{name}: {arm_name(config.source)}, {loop.backend.kind} backend, "
                f"{config.rate_hz:g} Hz",
                flush=True,
            )
            print(f"{name}: open {shown_url}", flush=True)
            if token is not None and not generated:
                print(f"{name}: (add ?token=<your token> to the URL)", flush=True)
            if log is not None:
                print(f"{name}: recording every tick in {args.log}", flush=True)
            print(f"{name}: Ctrl-C stops the arm and quits", flush=True)
            if not args.no_browser:
                threading.Thread(target=webbrowser.open, args=(open_url,), daemon=True).start()

        level = "info" if args.verbose else "warning"
        server = ArmUvicorn(
            uvicorn_config(app, token, level, tls),
            loop,
            on_ready=ready,
            stop_requested=stop_requested,
        )
        server.run(sockets=[sock])
        # The app's lifespan shut the loop down, unless startup failed or a second
        # Ctrl-C cut the shutdown short: then do it here (it is safe to repeat).
        loop.shutdown()
        print(f"{name}: {_final_report(loop.telemetry)}", flush=True)
    if log is None:
        return 0
    if log.error is not None:
        print(f"{name}: error: {log.error}; {args.log} is incomplete", file=sys.stderr)
        return 1
    print(f"{name}: recorded {log.lines} ticks in {args.log}", flush=True)
    return 0


def _final_report(telemetry: dict[str, Any]) -> str:
    if not telemetry:
        return "stopped before the arm moved; backend closed"
    rates = (telemetry.get("alpha_rate", 0.0), telemetry.get("beta_rate", 0.0))
    moving = any(abs(r) > 1e-9 for r in rates)
    what = "arm still moving (it did not come to rest in time)" if moving else "arm stopped"
    spatial = "z" in telemetry  # a cylindrical arm: the yaw and the tool point in space
    angles = f"yaw = {math.degrees(telemetry['yaw']):.2f} deg, " if spatial else ""
    angles += (
        f"alpha = {math.degrees(telemetry['alpha']):.2f} deg, "
        f"beta = {math.degrees(telemetry['beta']):.2f} deg"
    )
    tip = f"x = {telemetry['x'] * 1e3:.1f} mm, y = {telemetry['y'] * 1e3:.1f} mm"
    if "z" in telemetry:
        tip += f", z = {telemetry['z'] * 1e3:.1f} mm"
    if "pitch" in telemetry:
        tip += f", pitch = {math.degrees(telemetry['pitch']):.2f} deg"
    return f"{what} at {angles} (tip at {tip}); backend closed"
