"""Running the app on uvicorn: in the foreground for the CLI, or in a thread.

:func:`bind` opens the listening socket first, so port 0 gives a known free port
before anything starts. :class:`ArmUvicorn` stops the arm the moment Ctrl-C or
SIGTERM arrives (then uvicorn closes the sockets and the app's lifespan shuts the
loop down) and exits normally instead of re-raising the signal.
:class:`BackgroundServer` runs a whole server in a thread, for tests and benchmarks.
"""

from __future__ import annotations

import contextlib
import ipaddress
import socket
import threading
import time
from collections.abc import Callable
from types import FrameType, TracebackType
from typing import Any

import uvicorn

from armjog.config import ArmConfig
from armjog.control.loop import JogLoop
from armjog.server.app import ArmServer, create_app
from armjog.server.auth import TOKEN_PARAM, AccessPolicy, uvicorn_log_config

#: Largest WebSocket frame uvicorn reads at all; larger closes the socket (1009).
#: Frames up to this size but above the protocol's limit are refused politely.
WS_MAX_FRAME_BYTES = 64 * 1024

#: Most open connections (HTTP and WebSocket); more get HTTP 503.
MAX_CONNECTIONS = 64

#: Seconds to wait for connections to close at shutdown.
GRACEFUL_SHUTDOWN_S = 3


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on (host, port); port 0 picks a free one.

    Raises:
        OSError: the address is not local, or the port is taken.
    """
    family = socket.AF_INET6 if ":" in host.strip("[]") else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if family == socket.AF_INET6:
            with contextlib.suppress(OSError, AttributeError):
                sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 0)
        sock.bind((host.strip("[]"), port))
        sock.listen(128)
        sock.set_inheritable(True)
    except OSError:
        sock.close()
        raise
    return sock


def _url_host(host: str) -> str:
    name = host.strip("[]")
    with contextlib.suppress(ValueError):
        address = ipaddress.ip_address(name)
        if address.is_unspecified:  # bound to every interface: name one people can use
            name = _lan_address(address.version)
            address = ipaddress.ip_address(name)
        if address.version == 6:
            return f"[{name}]"
    return name


def _lan_address(version: int) -> str:
    """This machine's address on its default route, or loopback if it has none. A UDP
    'connect' sends nothing; it only asks the kernel which source address it would use."""
    family, probe, fallback = (
        (socket.AF_INET, "192.0.2.1", "127.0.0.1")
        if version == 4
        else (socket.AF_INET6, "2001:db8::1", "::1")
    )
    try:
        with socket.socket(family, socket.SOCK_DGRAM) as s:
            s.connect((probe, 9))
            return str(s.getsockname()[0])
    except OSError:
        return fallback


def page_url(host: str, port: int, token: str | None = None) -> str:
    """The page's URL, carrying ``token`` if given."""
    url = f"http://{_url_host(host)}:{port}/"
    return f"{url}?{TOKEN_PARAM}={token}" if token else url


def uvicorn_config(app: Any, token: str | None, log_level: str = "warning") -> uvicorn.Config:
    """uvicorn settings for the armjog app: bounded frames and connections, no proxy
    headers (nothing sits in front of it), and logs with the token redacted."""
    return uvicorn.Config(
        app,
        log_config=uvicorn_log_config(token, log_level),
        log_level=log_level,
        access_log=True,
        proxy_headers=False,
        server_header=False,
        ws_max_size=WS_MAX_FRAME_BYTES,
        limit_concurrency=MAX_CONNECTIONS,
        timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S,
        lifespan="on",
    )


class ArmUvicorn(uvicorn.Server):
    """uvicorn that stops the arm as soon as a shutdown signal arrives.

    Args:
        config: uvicorn settings (see :func:`uvicorn_config`).
        loop: The jog loop to stop.
        on_ready: Called once the server accepts connections.
    """

    def __init__(
        self,
        config: uvicorn.Config,
        loop: JogLoop,
        on_ready: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(config)
        self.jog_loop = loop
        self.on_ready = on_ready
        self.signalled = False

    async def startup(self, sockets: list[socket.socket] | None = None) -> None:
        await super().startup(sockets)
        if not self.should_exit and self.on_ready is not None:
            self.on_ready()

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        # Stop first. From a thread: the signal may have interrupted the main thread
        # while it held the loop's lock.
        threading.Thread(
            target=self.jog_loop.stop, kwargs={"source": "signal"}, daemon=True
        ).start()
        if self.should_exit:
            self.force_exit = True  # a second Ctrl-C: stop waiting for connections
        self.should_exit = True
        self.signalled = True


class BackgroundServer:
    """A whole armjog server in a thread, on loopback: for tests and benchmarks.

    Use as a context manager; :attr:`url` is the page's URL (with the token, if any).

    Args:
        config: The arm; the simulated backend is used if ``loop`` is None.
        loop: A jog loop to serve instead of a new one.
        host: A loopback address; anything but 127.0.0.1 needs ``token``.
        token: The access token, or None.
        log_level: uvicorn's log level.
        **app_options: Passed to :func:`~armjog.server.app.create_app`.
    """

    def __init__(
        self,
        config: ArmConfig,
        loop: JogLoop | None = None,
        *,
        host: str = "127.0.0.1",
        token: str | None = None,
        log_level: str = "warning",
        **app_options: Any,
    ) -> None:
        self.loop = loop or JogLoop(config)
        self.token = token
        self.host = host
        self.app = create_app(self.loop, AccessPolicy(token, host), **app_options)
        self.sock = bind(host, 0)
        self.port: int = self.sock.getsockname()[1]
        self.server = ArmUvicorn(uvicorn_config(self.app, token, log_level), self.loop)
        self._thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )

    @property
    def arm_server(self) -> ArmServer:
        server: ArmServer = self.app.state.arm_server
        return server

    @property
    def url(self) -> str:
        return page_url(self.host, self.port, self.token)

    @property
    def base(self) -> str:
        """``http://host:port`` without the token."""
        return page_url(self.host, self.port).rstrip("/")

    def start(self, timeout_s: float = 20.0) -> BackgroundServer:
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self.server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the armjog server did not start")
            time.sleep(0.01)
        return self

    def stop(self, timeout_s: float = 20.0) -> None:
        self.server.should_exit = True
        self._thread.join(timeout_s)
        self.sock.close()

    def __enter__(self) -> BackgroundServer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
