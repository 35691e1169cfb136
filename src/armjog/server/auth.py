"""Who may connect: loopback by default, a token for anything else, and the Origin check.

The policy, in the order :class:`AccessPolicy` applies it:

1. Bound to a loopback name (``127.0.0.1``, ``::1``, ``localhost``) without a token,
   the server only answers requests whose ``Host`` header is a loopback name too, so
   a web site that re-binds its DNS name to 127.0.0.1 cannot read or drive it.
2. Bound to any other address, a token is required (and may be set on loopback too).
   A request carries it as ``?token=…`` (the printed URL), as the cookie the page
   sets from it, or as ``Authorization: Bearer …``. Without it: HTTP 401, and
   WebSocket handshakes are refused (HTTP 403).
3. A WebSocket whose ``Origin`` header is not the page's own origin (the scheme and
   the ``Host`` it asked for) is refused, so another page open in the same browser
   cannot drive the arm; a server on TLS (``scheme="https"``) takes only https
   origins. Browsers always send ``Origin``; scripts need not. The same
   holds for HTTP requests that are not ``GET`` or ``HEAD`` (the ones that preview or
   start moves), which must also send JSON (``Content-Type: application/json``), a
   type no other site's form can send and a script of another site can only send
   after a CORS check this server never passes.

The token is compared in constant time, and :class:`RedactToken` keeps it out of
every log line uvicorn writes (:func:`uvicorn_log_config`).
"""

from __future__ import annotations

import copy
import hmac
import ipaddress
import logging
import re
import secrets
from collections.abc import Mapping
from dataclasses import dataclass
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs, urlsplit

#: Environment variable that gives the token (instead of ``--token``).
TOKEN_ENV = "ARMJOG_TOKEN"

#: The query parameter that carries the token.
TOKEN_PARAM = "token"

#: Shortest token accepted from a flag or the environment.
MIN_TOKEN_LENGTH = 16

_LOOPBACK_NAMES = ("localhost", "localhost.")


def generate_token() -> str:
    """A fresh random token: 32 URL-safe characters (192 bits)."""
    return secrets.token_urlsafe(24)


def check_token(token: str) -> str:
    """Return ``token`` if it is usable in a URL and long enough, else raise ValueError."""
    if len(token) < MIN_TOKEN_LENGTH:
        raise ValueError(
            f"the access token must be at least {MIN_TOKEN_LENGTH} characters, "
            f"got {len(token)}; leave it out to have one generated"
        )
    if not re.fullmatch(r"[A-Za-z0-9_\-.~]+", token):
        raise ValueError(
            "the access token may only contain letters, digits and - _ . ~ "
            "(so it can go in a URL unchanged)"
        )
    return token


def is_loopback_host(host: str) -> bool:
    """True for the names that mean this machine only: 127.0.0.1, ::1 and localhost.

    Other 127.x.y.z addresses are loopback too, but binding one is deliberate (a
    container's published port, a test), so they count as "any other address" and
    need a token.
    """
    name = host.strip().lower()
    if name.startswith("[") and name.endswith("]"):
        name = name[1:-1]
    if name in _LOOPBACK_NAMES:
        return True
    try:
        address = ipaddress.ip_address(name)
    except ValueError:
        return False
    return address in (ipaddress.ip_address("127.0.0.1"), ipaddress.ip_address("::1"))


def _host_name(host_header: str) -> str:
    """The name part of a ``Host`` header value: ``[::1]:80`` → ``::1``."""
    value = host_header.strip().lower()
    if value.startswith("["):
        return value[1 : value.find("]")] if "]" in value else value
    return value.rsplit(":", 1)[0] if value.count(":") == 1 else value


def _is_loopback_request_host(host_header: str) -> bool:
    """Whether a ``Host`` header names this machine (any 127.x, ::1 or localhost)."""
    name = _host_name(host_header)
    if name in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def origin_matches(origin: str | None, host_header: str | None, scheme: str | None = None) -> bool:
    """Whether a WebSocket's ``Origin`` is the page's own origin.

    ``origin`` None (no header: not a browser) is allowed; ``"null"`` (a sandboxed
    frame, a file:// page) and any other site are not. ``scheme`` (``"http"`` or
    ``"https"``), if given, is the only one the origin may have.
    """
    if origin is None:
        return True
    if not host_header:
        return False
    parts = urlsplit(origin.strip().lower())
    allowed = ("http", "https") if scheme is None else (scheme,)
    if parts.scheme not in allowed or not parts.netloc:
        return False
    own = host_header.strip().lower()
    default_port = ":80" if parts.scheme == "http" else ":443"
    netloc = parts.netloc
    return netloc == own or netloc + default_port == own or netloc == own + default_port


@dataclass(frozen=True)
class Decision:
    """Whether a request may go on; if not, the HTTP status and a message for people."""

    allowed: bool
    status: int = 200
    reason: str = ""


ALLOW = Decision(True)


def cookie_name(port: int) -> str:
    """The page's token cookie; per port, because cookies are shared across ports."""
    return f"armjog_token_{port}"


class AccessPolicy:
    """Decides whether an HTTP request or a WebSocket handshake may go on.

    Args:
        token: The access token, or None for loopback-only access without one.
        bind_host: The address the server is bound to; a non-loopback one needs a token.
        scheme: ``"https"`` for a server on TLS, ``"http"`` for one without, the only
            scheme a page's ``Origin`` may then have; None accepts either.

    Raises:
        ValueError: binding a non-loopback address without a token, or another scheme.
    """

    def __init__(
        self, token: str | None, bind_host: str = "127.0.0.1", *, scheme: str | None = None
    ) -> None:
        if scheme not in (None, "http", "https"):
            raise ValueError(f"scheme must be 'http', 'https' or None, got {scheme!r}")
        if token is None and not is_loopback_host(bind_host):
            raise ValueError(
                f"binding {bind_host} (not this machine only) needs an access token; "
                f"give --token or set {TOKEN_ENV}, or leave both out to have one generated"
            )
        self.token = None if token is None else check_token(token)
        self.bind_host = bind_host
        self.scheme = scheme

    @property
    def needs_token(self) -> bool:
        return self.token is not None

    def presented_token(
        self, query_string: bytes, headers: Mapping[str, str], port: int
    ) -> str | None:
        """The token a request carries: query, then cookie, then Authorization."""
        query = parse_qs(query_string.decode("latin-1"), keep_blank_values=True)
        if TOKEN_PARAM in query:
            return query[TOKEN_PARAM][0]
        cookie_header = headers.get("cookie")
        if cookie_header:
            jar: SimpleCookie = SimpleCookie()
            try:
                jar.load(cookie_header)
            except Exception:  # a malformed cookie header is just no cookie
                jar = SimpleCookie()
            morsel = jar.get(cookie_name(port))
            if morsel is not None:
                return morsel.value
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            return auth[7:].strip()
        return None

    def token_ok(self, presented: str | None) -> bool:
        if self.token is None:
            return True
        if presented is None:
            return False
        return hmac.compare_digest(presented.encode(), self.token.encode())

    def check_request(self, query_string: bytes, headers: Mapping[str, str], port: int) -> Decision:
        """Host and token checks, for every HTTP request and WebSocket handshake."""
        host = headers.get("host", "")
        if self.token is None and not _is_loopback_request_host(host):
            return Decision(
                False,
                421,
                f"this armjog server only answers to this machine's own name "
                f"({self.scheme or 'http'}://127.0.0.1:{port}/), not {host or 'a missing Host'!s}",
            )
        if not self.token_ok(self.presented_token(query_string, headers, port)):
            return Decision(
                False,
                401,
                "this armjog server needs its access token: open the URL it printed "
                "when it started (the one ending in ?token=...)",
            )
        return ALLOW

    def check_http(
        self, query_string: bytes, headers: Mapping[str, str], port: int, method: str
    ) -> Decision:
        """:meth:`check_request`, plus for methods other than GET and HEAD the Origin
        check and a JSON body."""
        decision = self.check_request(query_string, headers, port)
        if not decision.allowed or method in ("GET", "HEAD"):
            return decision
        if not origin_matches(headers.get("origin"), headers.get("host"), self.scheme):
            return Decision(
                False, 403, f"a request from another origin ({headers.get('origin')}) refused"
            )
        kind = headers.get("content-type", "").split(";", 1)[0].strip().lower()
        if kind != "application/json":
            return Decision(
                False, 415, f"send the body as JSON (Content-Type: application/json), not {kind!r}"
            )
        return ALLOW

    def check_websocket(
        self, query_string: bytes, headers: Mapping[str, str], port: int
    ) -> Decision:
        """:meth:`check_request` plus the Origin check."""
        decision = self.check_request(query_string, headers, port)
        if not decision.allowed:
            return Decision(False, 403, decision.reason)
        if not origin_matches(headers.get("origin"), headers.get("host"), self.scheme):
            return Decision(
                False, 403, f"WebSocket from another origin ({headers.get('origin')}) refused"
            )
        return ALLOW


# ---------------------------------------------------------------------- logs
_QUERY_TOKEN = re.compile(rf"([?&]{TOKEN_PARAM}=)[^&\s\"']*")


def redact(text: str, token: str | None = None) -> str:
    """``text`` with every ``token=…`` query value, and the token itself, replaced."""
    text = _QUERY_TOKEN.sub(r"\1<redacted>", text)
    if token:
        text = text.replace(token, "<redacted>")
    return text


class RedactToken(logging.Filter):
    """A logging filter that redacts the token from a record's message and arguments.

    It edits string arguments in place of formatting the message, so formatters that
    read ``record.args`` by position (uvicorn's access log) keep working.
    """

    def __init__(self, token: str | None = None) -> None:
        super().__init__()
        self.token = token

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = redact(record.msg, self.token)
        if isinstance(record.args, tuple):
            record.args = tuple(
                redact(a, self.token) if isinstance(a, str) else a for a in record.args
            )
        elif isinstance(record.args, dict):
            record.args = {
                k: redact(v, self.token) if isinstance(v, str) else v
                for k, v in record.args.items()
            }
        return True


def uvicorn_log_config(token: str | None, level: str = "warning") -> dict[str, Any]:
    """uvicorn's default logging configuration at ``level``, with :class:`RedactToken`
    on every handler (the access log shows paths with their query strings)."""
    from uvicorn.config import LOGGING_CONFIG

    config = copy.deepcopy(LOGGING_CONFIG)
    config["filters"] = {"redact": {"()": RedactToken, "token": token}}
    for handler in config["handlers"].values():
        handler["filters"] = ["redact"]
    upper = level.upper()
    config["loggers"]["uvicorn"]["level"] = upper
    config["loggers"]["uvicorn.error"]["level"] = upper
    config["loggers"]["uvicorn.access"]["level"] = upper
    return config
