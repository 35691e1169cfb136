"""The ASGI app: one page, ``GET /api/state``, the move requests (``POST /api/target/…``,
``/api/program/…``), a wrist arm's region at a pitch (``POST /api/region``) and the
WebSocket ``/ws``.

The app owns the jog loop it is given: its lifespan starts the loop and, at shutdown,
stops the arm and closes the backend (:meth:`~armjog.control.loop.JogLoop.shutdown`).
It uses only the loop's thread-safe calls (``jog``, ``stop``, ``reject``, and
``follow`` through :mod:`armjog.server.moves`) and reads ``loop.telemetry``, the
latest tick's dict, which the loop replaces and never mutates. Nothing here blocks the
event loop, nor parses untrusted input beyond a bounded, linear read (the rule in
:mod:`armjog.server`): the loop runs in its own thread, program text goes to the worker
process, the workspace picture and the plans are computed in threads, the Cookie header
is read for one name only and never reaches the app, a stop is acted on before a
message is parsed, and each socket has one sender task that sends only the newest
state, so a slow client costs one pending message.

Moves start over HTTP (a program is larger than a socket message); the requests that
move the arm carry the driver socket's key (:data:`schema.CLIENT_KEY_HEADER`), so only
the driver can start them. Pause, resume and stop come on the socket, like jogs.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import hashlib
import json
import logging
import math
import mimetypes
import re
import threading
from collections.abc import AsyncIterator, Awaitable, Callable, MutableMapping
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, PlainTextResponse, Response
from fastapi.staticfiles import StaticFiles

from armjog.config import ArmConfig
from armjog.control.loop import JogLoop
from armjog.errors import CommandError
from armjog.server import schema
from armjog.server.auth import AccessPolicy, cookie_name
from armjog.server.joints import JointJogs, gripper_angle
from armjog.server.moves import MAX_PROGRAM_STEPS, MoveRequestError, Moves
from armjog.server.region import reachable_grid, workspace_picture
from armjog.server.session import (
    MAX_CLIENTS,
    RATE_NOTICE_INTERVAL_S,
    Client,
    Session,
    client_label,
)
from armjog.server.worker import WorkerError

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).with_name("static")

# Module scripts must be served as JavaScript whatever the system's MIME table says.
mimetypes.add_type("text/javascript", ".js")

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

_SAFE_HOST = re.compile(r"[A-Za-z0-9.\-:\[\]]{1,255}")

#: A page's name for its tab (``/ws?tab=…``), added to its label: two tabs on one
#: machine are otherwise both "127.0.0.1 · Chrome on Linux".
_TAB_NAME = re.compile(r"[A-Za-z0-9]{1,8}")

#: A stop message as pages send it, recognised before any parsing.
_STOP = re.compile(r'\s*\{\s*"type"\s*:\s*"stop"\s*\}\s*')
_STOP_MAX_CHARS = 64

#: A socket's reader lets the other tasks run at least this often while frames keep
#: coming (queued frames are read without waiting), s.
YIELD_EVERY_S = 0.005

#: The close code and reason every WebSocket gets when the server shuts down.
SHUTDOWN_CLOSE = (1001, "the armjog server is shutting down")


class ArmServer:
    """The state behind the app: the loop, the session and the workspace picture.

    Args:
        loop: The jog loop; the app starts it and shuts it down.
        state_hz: State messages per second to each client.
        max_clients: Most WebSocket clients at once.
    """

    def __init__(
        self, loop: JogLoop, *, state_hz: float = schema.STATE_HZ, max_clients: int = MAX_CLIENTS
    ) -> None:
        self.loop = loop
        self.state_hz = state_hz
        self.session = Session(max_clients, arm=describe_arm(loop.config))
        self.picture: dict[str, Any] | None = None
        self.refused_sockets = 0
        self.moves = Moves(loop)
        #: How long a socket's jog holds, s (see schema.JOG_TIMEOUT_S).
        self.jog_timeout_s = max(loop.config.command_timeout, schema.JOG_TIMEOUT_S)
        self.joint_jogs = JointJogs(loop, self.jog_timeout_s)
        self._broadcaster: asyncio.Task[None] | None = None
        self._sockets: dict[Client, WebSocket] = {}

    # ------------------------------------------------------------------ lifecycle
    async def start(self) -> None:
        # The worker process starts beside the server; a program request waits for it.
        threading.Thread(target=self._start_worker, name="armjog-worker-start", daemon=True).start()
        # The picture of the workspace: the flat drawing's region of a planar arm, the
        # region in a spatial arm's plane (the 3D view draws its floor, box and
        # keep-out from the arm itself).
        self.picture = await asyncio.to_thread(workspace_picture, self.loop.config)
        self.loop.start()
        self._broadcaster = asyncio.create_task(self._broadcast(), name="armjog-broadcast")

    def _start_worker(self) -> None:
        try:
            self.moves.worker.start()
        except WorkerError as exc:  # the first program request tries again and says why
            if not self.moves.worker.closed:
                log.warning("the program worker did not start: %s", exc)

    async def close_sockets(self, timeout_s: float = 1.0) -> None:
        """Stop the arm and send every WebSocket a close frame (:data:`SHUTDOWN_CLOSE`);
        called when the server starts to shut down, before uvicorn drops connections."""
        self.loop.stop(source="server shutdown")
        code, reason = SHUTDOWN_CLOSE

        async def close(websocket: WebSocket) -> None:
            with contextlib.suppress(Exception):  # already closed, or closing: fine
                await websocket.close(code, reason)

        sockets = list(self._sockets.values())
        if sockets:
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(asyncio.gather(*(close(ws) for ws in sockets)), timeout_s)

    async def stop(self) -> None:
        self.loop.stop(source="server shutdown")
        if self._broadcaster is not None:
            self._broadcaster.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._broadcaster
        await asyncio.to_thread(self.moves.worker.close)
        await asyncio.to_thread(self.loop.shutdown)

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, Any]:
        """What ``GET /api/state`` returns."""
        arm = {**self.loop.config.to_dict(), **describe_arm(self.loop.config)}
        return {
            "telemetry": self.loop.telemetry,
            "arm": arm,
            "workspace": self.picture,
            "session": self.session.describe(),
            "move": self.moves.with_path(),
            "server": {
                "protocol": schema.PROTOCOL_VERSION,
                "state_hz": self.state_hz,
                "max_message_bytes": schema.MAX_MESSAGE_BYTES,
                "max_program_bytes": schema.MAX_PROGRAM_BYTES,
                "max_program_steps": MAX_PROGRAM_STEPS,
                "max_keyframes": schema.MAX_KEYFRAMES,
                "max_wait_s": schema.MAX_WAIT_S,
                "max_name_chars": schema.MAX_NAME_CHARS,
                "move_link_timeout_s": schema.MOVE_LINK_TIMEOUT_S,
                "jog_timeout_s": self.jog_timeout_s,
                "client_key_header": schema.CLIENT_KEY_HEADER,
                "backend": self.loop.backend.kind,
                "loop_scheduling": self.loop.realtime,
                "arm_name": arm_name(self.loop.config.source),
            },
        }

    async def _broadcast(self) -> None:
        """Send the newest telemetry, the session and the move to every client, on a
        fixed timeline of ``state_hz`` (a period's work does not delay the next one; a
        late wake-up restarts the timeline instead of sending a burst)."""
        period = 1.0 / self.state_hz
        clock = asyncio.get_running_loop()
        next_s = clock.time()
        last: tuple[Any, int] | None = None
        while True:
            self.loop.heartbeat()  # a move stops by itself if these stop coming
            self._check_move_link()
            telemetry = self.loop.telemetry
            key = (telemetry.get("tick"), self.session.version)
            if telemetry and key != last and self.session.clients:
                last = key
                text = _dumps(
                    {
                        "type": "state",
                        "telemetry": telemetry,
                        "session": self.session.describe(),
                        "move": self.moves.describe(),
                    }
                )
                for client in self.session.clients:
                    client.outbox.put_state(text)
            next_s += period
            now = clock.time()
            if next_s < now:
                next_s = now
            await asyncio.sleep(next_s - now)

    def _check_move_link(self) -> None:
        """Stop the move in progress if its driver has gone silent: a move holds no jog,
        so the loop's watchdog cannot tell that the page went away."""
        move = self.moves.busy()
        if move is None or move.reason is not None:
            return
        silent = asyncio.get_running_loop().time() - move.owner.last_seen
        if silent > schema.MOVE_LINK_TIMEOUT_S:
            self._command("the driver's page went silent")
            self.loop.stop(source=f"{move.owner.source} went silent during a move")
            move.owner.outbox.put_notice(
                schema.error(
                    "move_stopped",
                    f"nothing came from this page for {silent:.1f} s during a move, so it was "
                    f"stopped (send alive at least every {schema.MOVE_LINK_TIMEOUT_S:g} s)",
                    stopped=True,
                )
            )

    def _command(self, reason: str) -> None:
        """Called before every command the server gives the loop."""
        self.moves.note_command(reason)

    # ------------------------------------------------------------------ sockets
    async def serve_socket(self, websocket: WebSocket) -> None:
        address = websocket.client.host if websocket.client else "?"
        label = client_label(address, websocket.headers.get("user-agent", ""))
        tab = websocket.query_params.get("tab", "")
        if _TAB_NAME.fullmatch(tab):
            label = f"{label} · tab {tab}"
        await websocket.accept()
        client = self.session.join(label)  # nothing awaits between here and the try
        if client is None:
            await websocket.send_text(
                json.dumps(
                    schema.error(
                        "too_many_clients",
                        f"{self.session.max_clients} clients are connected already; "
                        "close another page and reload",
                        stopped=False,
                    )
                )
            )
            await websocket.close(code=1013)
            return
        client.outbox.put_notice(schema.client_key(client.key))
        client.last_seen = asyncio.get_running_loop().time()
        log.info("client %d connected (%s) as %s", client.id, label, self.session.role_of(client))
        sender = asyncio.create_task(self._send_loop(websocket, client))
        self._sockets[client] = websocket
        clock = asyncio.get_running_loop()
        try:
            yielded = clock.time()
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                now = client.last_seen = clock.time()
                self.handle(client, message.get("text"), message.get("bytes"))
                if now - yielded > YIELD_EVERY_S:  # a flood must not starve the state stream
                    await asyncio.sleep(0)
                    yielded = clock.time()
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass
        finally:
            self._sockets.pop(client, None)
            sender.cancel()
            if self.session.leave(client):
                self._command("the driver disconnected")
                self.loop.stop(source=f"{client.source} disconnected")
            log.info("client %d disconnected", client.id)

    async def _send_loop(self, websocket: WebSocket, client: Client) -> None:
        """Send what the outbox holds, one message at a time, until the socket closes."""
        with contextlib.suppress(WebSocketDisconnect, RuntimeError, OSError):
            while True:
                batch = await client.outbox.get()
                if not batch:
                    return
                for text in batch:
                    await websocket.send_text(text)

    def handle(self, client: Client, text: str | None, data: bytes | None = None) -> None:
        """Act on one frame from ``client``. Never raises; never blocks. A stop is acted
        on before anything else is done with the frame."""
        if text is not None and len(text) <= _STOP_MAX_CHARS and _STOP.fullmatch(text):
            self._stop(client)
            return
        if text is None:
            size = len(data or b"")
            if size > schema.MAX_MESSAGE_BYTES:
                self._too_large(client, size)
            else:
                self._invalid(client, "binary frames are not accepted; send JSON text")
            return
        size = len(text) if len(text) * 4 <= schema.MAX_MESSAGE_BYTES else len(text.encode())
        if size > schema.MAX_MESSAGE_BYTES:
            self._too_large(client, size)
            return
        try:
            message = schema.parse_client_message(text)
        except CommandError as exc:
            if self._allow(client):
                self._invalid(client, str(exc))
            return
        if isinstance(message, schema.StopMessage):  # never rate-limited
            self._stop(client)
            return
        if not self._allow(client):
            return
        if isinstance(message, schema.JogMessage):
            self._jog(client, message)
        elif isinstance(message, schema.JointJogMessage):
            self._joint_jog(client, message)
        elif isinstance(message, schema.GripperMessage):
            self._gripper(client, message)
        elif isinstance(message, schema.TakeOverMessage):
            self.session.take_over(client)
            self._command(f"{client.label} took over")
            self.loop.stop(source=f"{client.source} took over")
        elif isinstance(message, schema.ReleaseMessage):
            if self.session.release(client, "you released the arm"):
                self._command("the driver released the arm")
                self.loop.stop(source=f"{client.source} released")
        elif type(message) in schema.MOVE_CONTROLS:
            self._move_control(client, schema.MOVE_CONTROLS[type(message)])
        # AliveMessage: arriving was all it had to do.

    def _allow(self, client: Client) -> bool:
        if client.bucket.take():
            return True
        self._notice_now_and_then(
            client,
            schema.error(
                "rate_limited",
                "too many messages: some were dropped (send jog at 20-50 per second)",
                stopped=False,
            ),
        )
        return False

    def _notice_now_and_then(self, client: Client, notice: dict[str, Any]) -> None:
        """Queue ``notice`` unless one with its code went out in the last
        RATE_NOTICE_INTERVAL_S: a repeated mistake gets one reply a second, not one per
        message."""
        now = asyncio.get_running_loop().time()
        code = notice["code"]
        if now >= client.next_notice.get(code, 0.0):
            client.next_notice[code] = now + RATE_NOTICE_INTERVAL_S
            client.outbox.put_notice(notice)

    def _not_driver(self, client: Client) -> bool:
        """True (and the client told so, now and then) if ``client`` does not drive."""
        if self.session.is_driver(client):
            return False
        driver = self.session.driver
        who = f"{driver.label} drives" if driver else "nobody drives"
        self._notice_now_and_then(
            client,
            schema.error(
                "not_driver", f"you are viewing ({who}); send take_over to drive", stopped=False
            ),
        )
        return True

    def _move_control(self, client: Client, action: str) -> None:
        if self._not_driver(client):
            return
        if not self.moves.control(action):
            client.outbox.put_notice(
                schema.error("no_move", f"there is no move in progress to {action}", stopped=False)
            )

    def _jog(self, client: Client, message: schema.JogMessage) -> None:
        if self._not_driver(client):
            return
        try:
            self._command("a jog")
            self.joint_jogs.end()
            self.loop.jog(
                message.vx,
                message.vy,
                message.vz,
                message.pitch_dps,
                source=client.source,
                at=self._jog_at(),
            )
        except CommandError as exc:  # an axis this arm lacks: the loop rejected it (stop)
            client.outbox.put_notice(schema.error("invalid", str(exc), stopped=True))

    def _jog_at(self) -> float:
        """The received time to give the loop for a socket's jog: later than now by
        what makes it hold for ``jog_timeout_s`` under the arm's ``command_timeout_s``."""
        extra = self.jog_timeout_s - self.loop.config.command_timeout
        return self.loop.clock.now() + max(0.0, extra)

    def _joint_jog(self, client: Client, message: schema.JointJogMessage) -> None:
        if self._not_driver(client):
            return
        self._command("a joint jog")
        try:
            self.joint_jogs.jog(message.joint, message.rate, client.source, self._jog_at())
        except CommandError as exc:
            self._invalid(client, str(exc))

    def _gripper(self, client: Client, message: schema.GripperMessage) -> None:
        if self._not_driver(client):
            return
        try:
            joint, angle = gripper_angle(self.loop.config, message.action)
            self.loop.set_joint(joint, angle)
        except CommandError as exc:
            self._invalid(client, str(exc))

    def _stop(self, client: Client) -> None:
        """Anyone may stop the arm; a viewer's stop also takes the seat from the driver,
        so the driver has to take over again on purpose. Except the stop a page sends
        when it has just lost the seat and lets go of what it held: that one stops the
        arm (which the take-over did already) but must not unseat the new driver."""
        self._command(f"STOP from {client.label}")
        self.joint_jogs.end()
        self.loop.stop(source=client.source)
        driver = self.session.driver
        if driver is not None and driver is not client and not client.just_lost_the_seat():
            self.session.release(driver, f"{client.label} pressed STOP")

    def _invalid(self, client: Client, problem: str) -> None:
        driving = self.session.is_driver(client)
        if driving:
            self._command("a malformed message")
            self.loop.reject(problem, source=client.source)
        client.outbox.put_notice(schema.error("invalid", problem, stopped=driving))

    def _too_large(self, client: Client, size: int) -> None:
        client.outbox.put_notice(
            schema.error(
                "too_large",
                f"a message of {size} bytes was refused; the limit is "
                f"{schema.MAX_MESSAGE_BYTES} bytes",
                stopped=False,
            )
        )

    # ------------------------------------------------------------------ move requests
    def driver_of(self, request: Request) -> Client:
        """The driving client whose key ``request`` carries.

        Raises:
            MoveRequestError: no key of a connected socket (403), or its client does not drive.
        """
        client = self.session.by_key(request.headers.get(schema.CLIENT_KEY_HEADER))
        if client is None:
            raise MoveRequestError(
                403,
                "no_client",
                f"this request moves the arm: send the key of your WebSocket (its client_key "
                f"message) in the {schema.CLIENT_KEY_HEADER} header",
            )
        if not self.session.is_driver(client):
            driver = self.session.driver
            who = f"{driver.label} drives" if driver else "nobody drives"
            raise MoveRequestError(
                403, "not_driver", f"you are viewing ({who}); take over to drive"
            )
        return client

    def started(self, client: Client, move: Any) -> dict[str, Any]:
        """Tell every client about a move that started; the answer to the request."""
        client.last_seen = asyncio.get_running_loop().time()
        described = self.moves.describe(move)
        notice = schema.move_started(described or {}, move.path)
        for other in self.session.clients:
            other.outbox.put_notice(notice)
        log.info("client %d started %s: %s", client.id, move.kind, move.name)
        return {
            "ok": True,
            "move": described,
            "path": move.path,
            "duration_s": move.timeline.duration_s,
        }


async def read_body(request: Request, limit: int = schema.MAX_BODY_BYTES) -> bytes:
    """The request's body, refused (413) beyond ``limit`` bytes before more is read."""
    length = request.headers.get("content-length")
    too_large = MoveRequestError(
        413, "too_large", f"the request body is larger than the limit of {limit} bytes"
    )
    if length is not None and (not length.isdigit() or int(length) > limit):
        raise too_large
    chunks: list[bytes] = []
    size = 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise too_large
        chunks.append(chunk)
    return b"".join(chunks)


async def parsed(request: Request, model: type[schema.BodyT]) -> schema.BodyT:
    """The request's body, read and validated; :class:`MoveRequestError` (413, 422) if not."""
    data = await read_body(request)
    try:
        return schema.parse_body(model, data)
    except CommandError as exc:
        raise MoveRequestError(422, "invalid", str(exc)) from None


def _json(body: dict[str, Any], status: int = 200) -> Response:
    return Response(_dumps(body), status_code=status, media_type="application/json")


def describe_arm(config: ArmConfig) -> dict[str, Any]:
    """What a client needs to draw the arm and know its axes: ``kind`` ("planar" or
    "cylindrical"), ``task`` (the task coordinates a jog moves: x, y[, z[, pitch]]),
    ``model_joints`` (the model's joints, in its order) and, for a cylindrical arm,
    ``spatial`` (its geometry and roles, as ``config.to_dict()``)."""
    model = config.spatial_model
    if model is None:
        return {"kind": config.kind, "task": ["x", "y"], "model_joints": ["alpha", "beta"]}
    assert config.spatial is not None
    return {
        "kind": config.kind,
        "task": list(model.task_names),
        "model_joints": list(config.spatial.model_joints),
        "spatial": config.to_dict()["spatial"],
    }


def check_target_axes(config: ArmConfig, body: schema.TargetRequest) -> None:
    """Refuse a target's z or pitch on an arm that lacks the axis (422, naming it)."""
    if config.kind == "planar" and (body.z is not None or body.pitch_deg is not None):
        field = "z" if body.z is not None else "pitch_deg"
        raise MoveRequestError(
            422, "invalid", f"{field}: this arm is planar: a target is x and y only; send x, y"
        )
    model = config.spatial_model
    if model is not None and body.z is None:
        raise MoveRequestError(422, "invalid", "missing 'z': this arm's targets are x, y, z (m)")
    if model is not None and body.pitch_deg is not None and not model.has_wrist:
        raise MoveRequestError(
            422,
            "invalid",
            "pitch_deg: this arm's tool is kept level by its linkage: it has no pitch to set",
        )


def arm_name(source: str) -> str:
    """A config's name for people: "built-in desk arm" for ``<built-in desk arm>``, the
    file name for a file."""
    if source.startswith("<") and source.endswith(">"):
        return source[1:-1]
    return Path(source).name


def _dumps(message: dict[str, Any]) -> str:
    try:
        return json.dumps(message, allow_nan=False)
    except ValueError:  # a non-finite number: send null, as JSON has no NaN
        return json.dumps(_finite(message))


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


# ---------------------------------------------------------------------- access
class AccessMiddleware:
    """Applies the :class:`AccessPolicy` to every request and handshake, sets the token
    cookie when the token came in the URL, and adds the security headers."""

    def __init__(self, app: ASGIApp, policy: AccessPolicy, server: ArmServer) -> None:
        self.app = app
        self.policy = policy
        self.server = server

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        # Headers are read once, linearly (the head's size is capped before this); the
        # app never sees the Cookie header: only the token's cookie is looked for, here.
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in scope["headers"]}
        scope = {**scope, "headers": [(k, v) for k, v in scope["headers"] if k != b"cookie"]}
        port = int((scope.get("server") or ("", 0))[1] or 0)
        query = scope.get("query_string", b"")
        address = (scope.get("client") or ("?", 0))[0]
        if kind == "websocket":
            decision = self.policy.check_websocket(query, headers, port, address)
            if not decision.allowed:
                self.server.refused_sockets += 1
                log.warning("WebSocket refused: %s", decision.reason)
                await receive()  # websocket.connect
                await send({"type": "websocket.close", "code": 1008, "reason": "refused"})
                return
            await self.app(scope, receive, send)
            return

        decision = self.policy.check_http(query, headers, port, scope.get("method", "GET"), address)
        if not decision.allowed:
            response = PlainTextResponse(
                decision.reason + "\n", status_code=decision.status, headers=_SECURITY_HEADERS
            )
            await response(scope, receive, send)
            return
        set_cookie = None
        if self.policy.token is not None and self.policy.token_in_query(query):
            set_cookie = (
                f"{cookie_name(port)}={self.policy.cookie(port)}; Path=/; HttpOnly; SameSite=Strict"
            )
            if scope.get("scheme") == "https":  # never sent back over plain http
                set_cookie += "; Secure"
        host = headers.get("host", "")
        csp = _csp(host if _SAFE_HOST.fullmatch(host) else "")

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                extra = [(k.encode(), v.encode()) for k, v in _SECURITY_HEADERS.items()]
                extra.append((b"content-security-policy", csp.encode()))
                if set_cookie is not None:
                    extra.append((b"set-cookie", set_cookie.encode()))
                message["headers"] = [*message.get("headers", []), *extra]
            await send(message)

        await self.app(scope, receive, send_with_headers)


_SECURITY_HEADERS = {
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "x-frame-options": "DENY",
    "cache-control": "no-store",
}


def _inline_script_hashes(page: Path) -> str:
    """The CSP sources that allow the page's inline scripts (its import map) by hash."""
    scripts = re.findall(r"<script[^>]*>(.*?)</script>", page.read_text("utf-8"), re.DOTALL)
    digests = (hashlib.sha256(text.encode("utf-8")).digest() for text in scripts if text)
    return "".join(f" 'sha256-{base64.b64encode(d).decode('ascii')}'" for d in digests)


#: The page's import map (which tells the 3D view where three.js is), allowed by hash.
_SCRIPT_HASHES = _inline_script_hashes(STATIC_DIR / "index.html")


def _csp(host: str) -> str:
    sockets = f" ws://{host} wss://{host}" if host else ""
    return (
        f"default-src 'self'; script-src 'self'{_SCRIPT_HASHES}; style-src 'self'; "
        "img-src 'self' data:; "
        f"connect-src 'self'{sockets}; frame-ancestors 'none'; base-uri 'none'; "
        "form-action 'none'"
    )


# ---------------------------------------------------------------------- the app
def create_app(
    loop: JogLoop,
    policy: AccessPolicy | None = None,
    *,
    state_hz: float = schema.STATE_HZ,
    max_clients: int = MAX_CLIENTS,
) -> FastAPI:
    """The ASGI app driving ``loop``; it starts the loop and shuts it down.

    Args:
        loop: A jog loop that has not been started (it may be connected already).
        policy: Who may connect; loopback only, without a token, if None.
        state_hz: State messages per second to each client (at least 30).
        max_clients: Most WebSocket clients at once.
    """
    if state_hz < 30:
        raise ValueError(
            f"state_hz must be at least 30 (the page animates from it), got {state_hz}"
        )
    server = ArmServer(loop, state_hz=state_hz, max_clients=max_clients)

    @contextlib.asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        await server.start()
        try:
            yield
        finally:
            await server.stop()

    app = FastAPI(
        title="armjog", lifespan=lifespan, docs_url=None, redoc_url=None, openapi_url=None
    )
    app.state.arm_server = server

    @app.get("/", include_in_schema=False)
    async def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    @app.get("/api/state")
    async def api_state() -> Response:
        return Response(_dumps(server.state()), media_type="application/json")

    @app.websocket("/ws")
    async def ws(websocket: WebSocket) -> None:
        await server.serve_socket(websocket)

    def answers(
        handler: Callable[[Request], Awaitable[dict[str, Any]]],
    ) -> Callable[[Request], Awaitable[Response]]:
        async def endpoint(request: Request) -> Response:
            try:
                return _json(await handler(request))
            except MoveRequestError as exc:
                return _json(exc.body(), exc.status)

        return endpoint

    async def target_preview(request: Request) -> dict[str, Any]:
        body = await parsed(request, schema.TargetRequest)
        check_target_axes(loop.config, body)
        return await server.moves.preview_target(body)

    async def target_go(request: Request) -> dict[str, Any]:
        client = server.driver_of(request)
        body = await parsed(request, schema.TargetRequest)
        check_target_axes(loop.config, body)
        return server.started(client, await server.moves.go_to(client, body))

    async def home_preview(request: Request) -> dict[str, Any]:
        return await server.moves.preview_home(await parsed(request, schema.HomeRequest))

    async def home_go(request: Request) -> dict[str, Any]:
        client = server.driver_of(request)
        body = await parsed(request, schema.HomeRequest)
        return server.started(client, await server.moves.go_home(client, body))

    async def region(request: Request) -> dict[str, Any]:
        body = await parsed(request, schema.RegionRequest)
        model = loop.config.spatial_model
        if model is None or not model.has_wrist:
            raise MoveRequestError(
                422,
                "invalid",
                "this arm's tool has no pitch to set: its region is /api/state's workspace.grid",
            )
        pitch = math.radians(body.pitch_deg)
        return {
            "ok": True,
            "grid": await asyncio.to_thread(reachable_grid, loop.config, None, pitch),
        }

    async def program_preview(request: Request) -> dict[str, Any]:
        return await server.moves.preview_program(await parsed(request, schema.ProgramRequest))

    async def program_start(request: Request) -> dict[str, Any]:
        client = server.driver_of(request)
        body = await parsed(request, schema.ProgramRequest)
        return server.started(client, await server.moves.start_program(client, body))

    async def from_keyframes(request: Request) -> dict[str, Any]:
        return server.moves.from_keyframes(await parsed(request, schema.KeyframesRequest))

    for path, handler in (
        ("/api/target/preview", target_preview),
        ("/api/target/go", target_go),
        ("/api/home/preview", home_preview),
        ("/api/home/go", home_go),
        ("/api/program/preview", program_preview),
        ("/api/program/start", program_start),
        ("/api/program/from_keyframes", from_keyframes),
        ("/api/region", region),
    ):
        app.add_api_route(path, answers(handler), methods=["POST"], include_in_schema=False)

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    app.add_middleware(AccessMiddleware, policy=policy or AccessPolicy(None), server=server)
    return app
