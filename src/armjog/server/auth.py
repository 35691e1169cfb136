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

The token must have at least :data:`MIN_TOKEN_BITS` (an estimate from its length and
characters); it is compared in constant time; an address that sent
:data:`FREE_ATTEMPTS` wrong tokens waits, longer with each further one, before its
next try is even checked (:class:`FailedAttempts`, 429 meanwhile; nothing sleeps). The
page's cookie is named per port and holds an HMAC of the token, not the token (a
browser sends a host's cookies to every port on it). :class:`RedactToken` keeps the
token, percent-encoded too, out of every log line uvicorn writes
(:func:`uvicorn_log_config`).
"""

from __future__ import annotations

import collections
import copy
import hashlib
import hmac
import ipaddress
import logging
import math
import re
import secrets
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qs, unquote_plus, urlsplit

#: Environment variable that gives the token (instead of ``--token``).
TOKEN_ENV = "ARMJOG_TOKEN"

#: The query parameter that carries the token.
TOKEN_PARAM = "token"

#: Least strength of a token from a flag, a file or the environment, bits (estimated
#: from its length and the kinds of characters in it: 22 random URL-safe ones).
MIN_TOKEN_BITS = 128

#: Fewest different characters in a token ("aaaa…" is long but no secret).
MIN_TOKEN_DISTINCT = 8

#: Wrong tokens an address may send before it has to wait between tries.
FREE_ATTEMPTS = 5

#: The first wait after FREE_ATTEMPTS wrong tokens, s; it doubles with each further one.
FIRST_WAIT_S = 1.0

#: The longest wait between tries, s.
MAX_WAIT_S = 60.0

#: Addresses whose wrong tries are remembered (the oldest are forgotten first).
MAX_REMEMBERED = 4096

_CHAR_CLASSES = (
    (frozenset("abcdefghijklmnopqrstuvwxyz"), 26),
    (frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZ"), 26),
    (frozenset("0123456789"), 10),
    (frozenset("-_.~"), 4),
)

#: How to make a good token, for the messages.
TOKEN_HINT = (
    "leave it out to have one generated, or make one with "
    "python3 -c 'import secrets; print(secrets.token_urlsafe(24))'"
)

_LOOPBACK_NAMES = ("localhost", "localhost.")

log = logging.getLogger(__name__)


def generate_token() -> str:
    """A fresh random token: 32 URL-safe characters (192 bits)."""
    return secrets.token_urlsafe(24)


def token_bits(token: str) -> float:
    """An estimate of a token's strength, bits: its length times log2 of the size of the
    character classes it uses (lower case, upper case, digits, ``-_.~``), as if random."""
    alphabet = sum(size for chars, size in _CHAR_CLASSES if chars.intersection(token))
    return len(token) * math.log2(alphabet) if alphabet > 1 else 0.0


def check_token(token: str) -> str:
    """Return ``token`` if it is usable in a URL and strong enough, else raise ValueError."""
    if not re.fullmatch(r"[A-Za-z0-9_\-.~]+", token):
        raise ValueError(
            "the access token may only contain letters, digits and - _ . ~ "
            "(so it can go in a URL unchanged)"
        )
    bits = token_bits(token)
    if bits < MIN_TOKEN_BITS or len(set(token)) < MIN_TOKEN_DISTINCT:
        raise ValueError(
            f"the access token is too easy to guess: {len(token)} characters, "
            f"{len(set(token))} different, about {bits:.0f} bits if random; it needs at "
            f"least {MIN_TOKEN_BITS} bits (22 random letters, digits, - or _) and "
            f"{MIN_TOKEN_DISTINCT} different characters; {TOKEN_HINT}"
        )
    return token


def read_token_file(path: str) -> str:
    """The token in a file (its first line, without surrounding white space).

    Raises:
        ValueError: the file cannot be read or is empty.
    """
    try:
        with open(path, encoding="utf-8") as f:
            text = f.readline(4096).strip()
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise ValueError(f"cannot read the token file {path}: {reason}") from None
    if not text:
        raise ValueError(f"the token file {path} is empty; put the token on its first line")
    return text


class FailedAttempts:
    """Wrong tokens per client address: after :data:`FREE_ATTEMPTS`, an address waits
    :data:`FIRST_WAIT_S`, doubling with each further wrong token up to
    :data:`MAX_WAIT_S`, before its next try is even checked. A right token clears it.
    Nothing sleeps: a try during the wait is answered at once (429)."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._by_address: collections.OrderedDict[str, tuple[int, float]] = (
            collections.OrderedDict()
        )

    def wait_s(self, address: str) -> float:
        """How long ``address`` must still wait before its next try, s (0: try now)."""
        _failures, until = self._by_address.get(address, (0, 0.0))
        return max(0.0, until - self._clock())

    def failed(self, address: str) -> None:
        failures, _until = self._by_address.pop(address, (0, 0.0))
        failures += 1
        wait = 0.0
        if failures >= FREE_ATTEMPTS:
            wait = min(MAX_WAIT_S, FIRST_WAIT_S * 2.0 ** (failures - FREE_ATTEMPTS))
        self._by_address[address] = (failures, self._clock() + wait)
        while len(self._by_address) > MAX_REMEMBERED:
            self._by_address.popitem(last=False)

    def succeeded(self, address: str) -> None:
        self._by_address.pop(address, None)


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


def cookie_value(header: str, name: str) -> str | None:
    """The value of the cookie ``name`` in a ``Cookie`` header, or None; the rest of the
    header is not parsed (time linear in its length, whatever it holds)."""
    wanted = name + "="
    at = header.find(wanted)
    while at >= 0:
        if at == 0 or header[at - 1] in "; \t":
            start = at + len(wanted)
            end = header.find(";", start)
            value = header[start : len(header) if end < 0 else end].strip()
            if len(value) >= 2 and value[0] == value[-1] == '"':
                value = value[1:-1]
            return value
        at = header.find(wanted, at + 1)
    return None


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
        self.attempts = FailedAttempts()

    @property
    def needs_token(self) -> bool:
        return self.token is not None

    @staticmethod
    def token_in_query(query_string: bytes) -> bool:
        """Whether the query string carries a token (in any encoding of its name)."""
        return TOKEN_PARAM in parse_qs(query_string.decode("latin-1"), keep_blank_values=True)

    def presented_token(
        self, query_string: bytes, headers: Mapping[str, str], port: int
    ) -> tuple[str | None, bool]:
        """The token a request carries (query, then cookie, then Authorization), and
        whether it is the cookie's value (see :meth:`cookie`)."""
        query = parse_qs(query_string.decode("latin-1"), keep_blank_values=True)
        if TOKEN_PARAM in query:
            return query[TOKEN_PARAM][0], False
        cookie = cookie_value(headers.get("cookie", ""), cookie_name(port))
        if cookie is not None:
            return cookie, True
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            return auth[7:].strip(), False
        return None, False

    def cookie(self, port: int) -> str | None:
        """The value of the page's cookie: derived from the token (an HMAC), so that the
        cookie, which the browser also sends to other services on this host, never
        carries the token itself; None without a token."""
        if self.token is None:
            return None
        message = f"armjog cookie for port {port}".encode()
        return hmac.new(self.token.encode(), message, hashlib.sha256).hexdigest()

    def token_ok(self, presented: str | None, port: int = 0, *, from_cookie: bool = False) -> bool:
        if self.token is None:
            return True
        if presented is None:
            return False
        expected = self.cookie(port) if from_cookie else self.token
        assert expected is not None  # a token is set
        return hmac.compare_digest(presented.encode(), expected.encode())

    def check_request(
        self,
        query_string: bytes,
        headers: Mapping[str, str],
        port: int,
        address: str | None = None,
    ) -> Decision:
        """Host and token checks, for every HTTP request and WebSocket handshake.
        ``address`` (the client's) counts wrong tokens (:class:`FailedAttempts`)."""
        host = headers.get("host", "")
        if self.token is None and not _is_loopback_request_host(host):
            return Decision(
                False,
                421,
                f"this armjog server only answers to this machine's own name "
                f"({self.scheme or 'http'}://127.0.0.1:{port}/), not {host or 'a missing Host'!s}",
            )
        if self.token is None:
            return ALLOW
        presented, from_cookie = self.presented_token(query_string, headers, port)
        needs = Decision(
            False,
            401,
            "this armjog server needs its access token: open the URL it printed "
            "when it started (the one ending in ?token=...)",
        )
        if presented is None:
            return needs
        who = address or "?"
        wait = self.attempts.wait_s(who)
        if wait > 0.0:
            return Decision(
                False,
                429,
                f"too many wrong access tokens from {who}: try again in {math.ceil(wait)} s",
            )
        if not self.token_ok(presented, port, from_cookie=from_cookie):
            self.attempts.failed(who)
            log.warning("a wrong access token from %s", who)
            return needs
        self.attempts.succeeded(who)
        return ALLOW

    def check_http(
        self,
        query_string: bytes,
        headers: Mapping[str, str],
        port: int,
        method: str,
        address: str | None = None,
    ) -> Decision:
        """:meth:`check_request`, plus for methods other than GET and HEAD the Origin
        check and a JSON body."""
        decision = self.check_request(query_string, headers, port, address)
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
        self, query_string: bytes, headers: Mapping[str, str], port: int, address: str | None = None
    ) -> Decision:
        """:meth:`check_request` plus the Origin check."""
        decision = self.check_request(query_string, headers, port, address)
        if not decision.allowed:
            return Decision(False, 429 if decision.status == 429 else 403, decision.reason)
        if not origin_matches(headers.get("origin"), headers.get("host"), self.scheme):
            return Decision(
                False, 403, f"WebSocket from another origin ({headers.get('origin')}) refused"
            )
        return ALLOW


# ---------------------------------------------------------------------- logs
_QUERY_TOKEN = re.compile(rf"([?&]{TOKEN_PARAM}=)[^&\s\"']*")
_RUN = re.compile(r"[^\s\"']+")


def redact(text: str, token: str | None = None) -> str:
    """``text`` with every ``token=…`` query value, and the token itself, replaced, also
    where they are percent-encoded (``?%74oken=%36…``): a run of text that decodes to
    either is written decoded, then redacted."""

    def clean(run: str) -> str:
        decoded = run
        for _ in range(3):  # as often as it may have been encoded
            if "%" not in decoded and "+" not in decoded:
                break
            decoded = unquote_plus(decoded)
        if decoded != run and (
            (token and token in decoded) or _QUERY_TOKEN.search(decoded) is not None
        ):
            run = decoded
        run = _QUERY_TOKEN.sub(r"\1<redacted>", run)
        return run.replace(token, "<redacted>") if token else run

    return _RUN.sub(lambda m: clean(m.group(0)), text)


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
