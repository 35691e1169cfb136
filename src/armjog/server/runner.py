"""Running the app on uvicorn: in the foreground for the CLI, or in a thread.

:func:`bind` opens the listening socket first, so port 0 gives a known free port
before anything starts; :func:`load_tls` checks a certificate and its key then too,
for serving https (:class:`TlsFiles`). :class:`ArmUvicorn` stops the arm the moment
Ctrl-C, SIGTERM or SIGHUP arrives (then uvicorn closes the sockets and the app's lifespan
shuts the loop down) and exits normally instead of re-raising the signal.
:class:`TelemetryLog` records every tick of the loop as a JSON line (``--log``).
:class:`BackgroundServer` runs a whole server in a thread, for tests and benchmarks.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import signal
import socket
import ssl
import stat
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType, TracebackType
from typing import IO, Any

import uvicorn

from armjog.backends.sim import make_sim_backend
from armjog.config import ArmConfig
from armjog.control.loop import JogLoop, Telemetry
from armjog.moves.telemetry import log_line
from armjog.server.app import ArmServer, create_app
from armjog.server.auth import TOKEN_PARAM, AccessPolicy, uvicorn_log_config
from armjog.server.connections import (
    MAX_CONNECTIONS,
    GuardedHttpProtocol,
    PacedWebSocketProtocol,
)

#: Largest WebSocket frame uvicorn reads at all; larger closes the socket (1009).
#: Frames up to this size but above the protocol's limit are refused politely.
WS_MAX_FRAME_BYTES = 64 * 1024

#: Seconds to wait for connections to close at shutdown.
GRACEFUL_SHUTDOWN_S = 3


@dataclass(frozen=True)
class TlsFiles:
    """A PEM certificate (chain) and its unencrypted private key, checked by
    :func:`load_tls`: the server then speaks https and wss only."""

    cert: str
    key: str


class TlsError(ValueError):
    """A certificate or key that cannot be used; the message names the flag and file."""


_PEM_CERT = b"-----BEGIN CERTIFICATE-----"
_PEM_KEY_END = b"PRIVATE KEY-----"


class _EncryptedKeyError(Exception):
    pass


def _ask_no_password() -> bytes:
    raise _EncryptedKeyError


def load_tls(
    cert: str | Path, key: str | Path, *, cert_flag: str = "--tls-cert", key_flag: str = "--tls-key"
) -> TlsFiles:
    """Check that ``cert`` is a PEM certificate and ``key`` its unencrypted private key
    (both may be one file), as uvicorn will load them; the files, for
    :func:`uvicorn_config`.

    Raises:
        TlsError: a file cannot be read, is not PEM, the key is encrypted or does not
            belong to the certificate; the message names the flag and the file.
    """
    texts = {}
    for flag, path in ((cert_flag, cert), (key_flag, key)):
        try:
            texts[flag] = Path(path).read_bytes()
        except OSError as exc:
            raise TlsError(f"{flag}: cannot read {path}: {exc.strerror or exc}") from None
    if _PEM_CERT not in texts[cert_flag]:
        raise TlsError(
            f"{cert_flag}: {cert} is not a PEM certificate (no '-----BEGIN CERTIFICATE-----' line)"
        )
    if _PEM_KEY_END not in texts[key_flag]:
        raise TlsError(
            f"{key_flag}: {key} is not a PEM private key "
            "(no '-----BEGIN ... PRIVATE KEY-----' line)"
        )
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        context.load_cert_chain(str(cert), str(key), password=_ask_no_password)
    except _EncryptedKeyError:
        raise TlsError(
            f"{key_flag}: {key} is encrypted; armjog needs an unencrypted key "
            f"(openssl pkey -in {key} -out plain-key.pem writes one)"
        ) from None
    except ssl.SSLError as exc:
        if exc.reason == "KEY_VALUES_MISMATCH":
            raise TlsError(
                f"{key_flag}: {key} is not the private key of the certificate in {cert}"
            ) from None
        raise TlsError(
            f"{cert_flag} {cert} / {key_flag} {key}: not a usable PEM certificate and key "
            f"({exc.reason or exc})"
        ) from None
    except OSError as exc:  # pragma: no cover - read above; changed since
        raise TlsError(f"{cert_flag}/{key_flag}: {exc.strerror or exc}") from None
    return TlsFiles(str(cert), str(key))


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


def page_url(host: str, port: int, token: str | None = None, *, https: bool = False) -> str:
    """The page's URL (``https://`` if ``https``), carrying ``token`` if given."""
    scheme = "https" if https else "http"
    url = f"{scheme}://{_url_host(host)}:{port}/"
    return f"{url}?{TOKEN_PARAM}={token}" if token else url


def uvicorn_config(
    app: Any, token: str | None, log_level: str = "warning", tls: TlsFiles | None = None
) -> uvicorn.Config:
    """uvicorn settings for the armjog app: bounded frames, request heads and connections
    (:mod:`armjog.server.connections`), no proxy headers (nothing sits in front of it),
    logs with the token redacted, and with ``tls`` https and wss only (plain http
    connections fail their handshake)."""
    return uvicorn.Config(
        app,
        http=GuardedHttpProtocol,
        ws=PacedWebSocketProtocol,
        log_config=uvicorn_log_config(token, log_level),
        log_level=log_level,
        access_log=True,
        proxy_headers=False,
        server_header=False,
        ws_max_size=WS_MAX_FRAME_BYTES,
        # GuardedHttpProtocol keeps the connections within MAX_CONNECTIONS; uvicorn's own
        # check (503 at a request) counts one more, so it never refuses first.
        limit_concurrency=MAX_CONNECTIONS + 1,
        timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S,
        lifespan="on",
        ssl_certfile=None if tls is None else tls.cert,
        ssl_keyfile=None if tls is None else tls.key,
    )


#: The log's writer thread appends the queued lines this often, s.
LOG_WRITE_INTERVAL_S = 0.5

#: The log file's buffer, bytes: a write to the disk every second or so at 200 Hz.
LOG_BUFFER_BYTES = 64 * 1024


class TelemetryLog:
    """Records a jog loop's every tick as one JSON line: the format ``armjog drive
    --log`` writes (``keys`` are :func:`armjog.moves.telemetry.log_keys`), which ``armjog
    teach``, ``armjog plot log`` and ``armjog animate`` read.

    It is the loop's listener (``loop.add_listener(log)``), called in the loop's thread
    at the control rate, so it only queues the tick's telemetry (a fresh dict each tick).
    A writer thread formats the queued ticks and appends them to the buffered file every
    :data:`LOG_WRITE_INTERVAL_S`,
    so the loop's thread never waits for the disk and nothing is flushed per tick.
    :meth:`close` writes the rest, flushes and closes the file. A failing write (a
    full disk) ends the recording, not the session: :attr:`error` says why.

    Opening checks that the file can be written without emptying it yet; :meth:`start`
    empties it, so a server that cannot start (a port taken) leaves an earlier
    recording alone (:meth:`discard`).

    Args:
        path: The file, created if missing.
        keys: The telemetry keys each line has, in order.

    Raises:
        OSError: the file cannot be opened for writing.
    """

    def __init__(self, path: str | Path, keys: Sequence[str]) -> None:
        self.path = str(path)
        self.keys = tuple(keys)
        self._created = not os.path.lexists(path)
        self._file: IO[str] = open(  # noqa: SIM115 - closed by close() or discard()
            path, "a", encoding="utf-8", buffering=LOG_BUFFER_BYTES
        )
        self._lock = threading.Lock()  # the queue and the flags (held for no I/O)
        self._write_lock = threading.Lock()  # the file: one writer at a time
        self._pending: list[Telemetry] = []
        self._closed = False
        self._started = False
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._run, name="armjog-log", daemon=True)
        #: Lines written to the file so far.
        self.lines = 0
        #: Why the recording stopped early, or None.
        self.error: str | None = None
        #: Called with :attr:`error` when a write first fails (from the writer thread,
        #: or from :meth:`close` if the last flush fails).
        self.on_error: Callable[[str], None] | None = None

    def start(self) -> TelemetryLog:
        """Empty the file (a regular one: not a pipe or a terminal) and start the
        writer thread.

        Raises:
            OSError: the file cannot be emptied.
        """
        if stat.S_ISREG(os.fstat(self._file.fileno()).st_mode):
            self._file.truncate(0)  # opened to append: the lines go from the start
        self._started = True
        self._thread.start()
        return self

    def discard(self) -> None:
        """Close the file unused, before :meth:`start`: removed if opening created it,
        else left as it was."""
        with self._lock:
            self._closed = True
        self._file.close()
        if self._created:
            with contextlib.suppress(OSError):
                os.unlink(self.path)

    def __call__(self, telemetry: Telemetry) -> None:
        with self._lock:
            if not self._closed and self.error is None:
                self._pending.append(telemetry)

    def _run(self) -> None:
        while not self._wake.wait(LOG_WRITE_INTERVAL_S):
            self._write_pending()

    def _write_pending(self) -> None:
        with self._write_lock:
            with self._lock:
                lines, self._pending = self._pending, []
            if not lines or self.error is not None or self._file.closed:
                return
            try:
                self._file.write("".join(log_line(t, self.keys) for t in lines))
            except OSError as exc:
                self._fail(exc)
                return
            self.lines += len(lines)

    def _fail(self, exc: OSError) -> None:
        reason = exc.strerror or str(exc)
        with self._lock:
            first = self.error is None
            self.error = f"writing {self.path} failed: {reason}"
            self._pending = []
        if first and self.on_error is not None:
            self.on_error(self.error)

    def close(self, timeout_s: float = 10.0) -> None:
        """Write what is queued, flush and close the file; later ticks are dropped.
        Safe to repeat. Call it after the loop has stopped, so the last ticks are in
        the file. Before :meth:`start` it is :meth:`discard`."""
        with self._lock:
            if self._closed:
                return
        if not self._started:
            self.discard()
            return
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        with self._lock:
            self._closed = True  # from now on ticks are dropped
        self._write_pending()  # what came after the thread's last round
        with self._write_lock:
            try:
                self._file.close()  # flushes
            except OSError as exc:
                if self.error is None:
                    self._fail(exc)


class ArmUvicorn(uvicorn.Server):
    """uvicorn that stops the arm as soon as a shutdown signal arrives.

    Args:
        config: uvicorn settings (see :func:`uvicorn_config`).
        loop: The jog loop to stop.
        on_ready: Called once the server accepts connections.
        stop_requested: Set by a signal that came before uvicorn handled them: the
            server then shuts down as soon as it has started.
    """

    def __init__(
        self,
        config: uvicorn.Config,
        loop: JogLoop,
        on_ready: Callable[[], None] | None = None,
        stop_requested: threading.Event | None = None,
    ) -> None:
        super().__init__(config)
        self.jog_loop = loop
        self.on_ready = on_ready
        self.stop_requested = stop_requested
        self.signalled = False

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        """Stop the arm and close every WebSocket with a close frame, then uvicorn's
        shutdown (connections, then the app's lifespan)."""
        arm_server = getattr(getattr(self.config.app, "state", None), "arm_server", None)
        if isinstance(arm_server, ArmServer):
            await arm_server.close_sockets()
        await super().shutdown(sockets)

    async def startup(self, sockets: list[socket.socket] | None = None) -> None:
        await super().startup(sockets)
        if self.stop_requested is not None and self.stop_requested.is_set():
            self.handle_exit(signal.SIGTERM, None)
        if not self.should_exit and self.on_ready is not None:
            self.on_ready()

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        """uvicorn's (SIGINT, SIGTERM) and SIGHUP too: a closed terminal or SSH session
        stops the arm and shuts down cleanly instead of killing the process."""
        with super().capture_signals():
            hup = getattr(signal, "SIGHUP", None)
            if hup is None or threading.current_thread() is not threading.main_thread():
                yield
                return
            previous = signal.signal(hup, self.handle_exit)
            try:
                yield
            finally:
                signal.signal(hup, previous)

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        # Stop first. From a thread: the signal may have interrupted the main thread
        # while it held the loop's lock.
        threading.Thread(
            target=self.jog_loop.stop, kwargs={"source": "signal"}, daemon=True
        ).start()
        if self.should_exit and sig == signal.SIGINT:
            self.force_exit = True  # a second Ctrl-C: stop waiting for connections
        # (A repeated SIGTERM does not: `timeout` sends it to the process and again to
        # its group, and forcing skipped the app's shutdown: a CancelledError traceback.)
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
        tls: Serve https and wss with this certificate (see :func:`load_tls`).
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
        tls: TlsFiles | None = None,
        log_level: str = "warning",
        **app_options: Any,
    ) -> None:
        self.loop = loop or JogLoop(config, make_sim_backend(config))
        self.token = token
        self.host = host
        self.tls = tls
        scheme = "https" if tls is not None else None
        self.app = create_app(self.loop, AccessPolicy(token, host, scheme=scheme), **app_options)
        self.sock = bind(host, 0)
        self.port: int = self.sock.getsockname()[1]
        self.server = ArmUvicorn(uvicorn_config(self.app, token, log_level, tls), self.loop)
        self._thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )

    @property
    def arm_server(self) -> ArmServer:
        server: ArmServer = self.app.state.arm_server
        return server

    @property
    def thread_id(self) -> int | None:
        """The native id of the thread that runs the event loop, once started."""
        return self._thread.native_id

    @property
    def url(self) -> str:
        return page_url(self.host, self.port, self.token, https=self.tls is not None)

    @property
    def base(self) -> str:
        """``http://host:port`` (``https://`` with TLS) without the token."""
        return page_url(self.host, self.port, https=self.tls is not None).rstrip("/")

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
