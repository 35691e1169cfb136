"""Access policy: loopback, tokens, the Origin check, and the token kept out of logs."""

from __future__ import annotations

import io
import logging
import logging.config

import pytest

from armjog.server.auth import (
    AccessPolicy,
    RedactToken,
    check_token,
    cookie_name,
    generate_token,
    is_loopback_host,
    origin_matches,
    redact,
    uvicorn_log_config,
)

TOKEN = "s3cret-token_0123456789abcdef"


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("::1", True),
        ("[::1]", True),
        ("localhost", True),
        ("LocalHost", True),
        ("127.0.0.2", False),  # loopback, but binding it is deliberate: token required
        ("0.0.0.0", False),
        ("::", False),
        ("192.168.1.20", False),
        ("example.com", False),
    ],
)
def test_loopback_hosts(host: str, loopback: bool) -> None:
    assert is_loopback_host(host) is loopback


@pytest.mark.parametrize(
    ("origin", "host", "ok"),
    [
        (None, "127.0.0.1:8765", True),  # not a browser
        ("http://127.0.0.1:8765", "127.0.0.1:8765", True),
        ("HTTP://LOCALHOST:8765", "localhost:8765", True),
        ("https://arm.example:443", "arm.example", True),
        ("http://arm.example", "arm.example:80", True),
        ("http://localhost:8765", "127.0.0.1:8765", False),
        ("http://evil.example", "127.0.0.1:8765", False),
        ("http://127.0.0.1:9999", "127.0.0.1:8765", False),
        ("null", "127.0.0.1:8765", False),
        ("file://", "127.0.0.1:8765", False),
        ("http://127.0.0.1:8765", None, False),
    ],
)
def test_origin_must_be_the_pages_own(origin: str | None, host: str | None, ok: bool) -> None:
    assert origin_matches(origin, host) is ok


def test_generated_tokens_are_long_and_distinct() -> None:
    tokens = {generate_token() for _ in range(50)}
    assert len(tokens) == 50
    assert all(check_token(t) == t for t in tokens)


@pytest.mark.parametrize(
    ("token", "match"),
    [("short", "at least 16 characters"), ("has space in it 12345", "may only contain")],
)
def test_bad_tokens_are_refused(token: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_token(token)


def test_binding_off_loopback_needs_a_token() -> None:
    with pytest.raises(ValueError, match="needs an access token"):
        AccessPolicy(None, "0.0.0.0")
    with pytest.raises(ValueError, match="needs an access token"):
        AccessPolicy(None, "127.0.0.2")
    assert AccessPolicy(TOKEN, "0.0.0.0").needs_token


def _headers(**values: str) -> dict[str, str]:
    return {k.replace("_", "-"): v for k, v in values.items()}


def test_loopback_policy_checks_the_host_header() -> None:
    policy = AccessPolicy(None)
    for host in ("127.0.0.1:8765", "localhost:8765", "[::1]:8765", "localhost"):
        assert policy.check_request(b"", _headers(host=host), 8765).allowed, host
    for host in ("evil.example:8765", "192.168.1.2:8765", ""):
        decision = policy.check_request(b"", _headers(host=host), 8765)
        assert not decision.allowed and decision.status == 421, host
        assert "this machine's own name" in decision.reason


def test_token_policy_accepts_query_cookie_and_bearer() -> None:
    policy = AccessPolicy(TOKEN, "0.0.0.0")
    host = {"host": "192.168.1.5:8765"}
    assert policy.check_request(f"token={TOKEN}".encode(), host, 8765).allowed
    assert policy.check_request(
        b"", {**host, "cookie": f"other=1; {cookie_name(8765)}={TOKEN}"}, 8765
    ).allowed
    assert policy.check_request(b"", {**host, "authorization": f"Bearer {TOKEN}"}, 8765).allowed


@pytest.mark.parametrize(
    ("query", "headers"),
    [
        (b"", {}),
        (b"token=", {}),
        (b"token=wrong-token-0123456789", {}),
        (f"token={TOKEN}x".encode(), {}),
        (b"", {"cookie": f"{cookie_name(9999)}={TOKEN}"}),  # another port's cookie
        (b"", {"cookie": "garbage;;;=="}),
        (b"", {"authorization": f"Basic {TOKEN}"}),
    ],
)
def test_token_policy_refuses_without_the_token(query: bytes, headers: dict[str, str]) -> None:
    policy = AccessPolicy(TOKEN, "0.0.0.0")
    decision = policy.check_request(query, {"host": "192.168.1.5:8765", **headers}, 8765)
    assert not decision.allowed
    assert decision.status == 401
    assert "?token=" in decision.reason and TOKEN not in decision.reason
    ws = policy.check_websocket(query, {"host": "192.168.1.5:8765", **headers}, 8765)
    assert not ws.allowed and ws.status == 403


def test_websocket_origin_is_checked_even_with_the_token() -> None:
    policy = AccessPolicy(TOKEN, "0.0.0.0")
    query = f"token={TOKEN}".encode()
    good = {"host": "192.168.1.5:8765", "origin": "http://192.168.1.5:8765"}
    assert policy.check_websocket(query, good, 8765).allowed
    bad = {**good, "origin": "http://evil.example"}
    decision = policy.check_websocket(query, bad, 8765)
    assert not decision.allowed and "another origin" in decision.reason


def test_redact_removes_query_tokens_and_the_token() -> None:
    assert redact("GET /?token=abc&x=1 HTTP/1.1") == "GET /?token=<redacted>&x=1 HTTP/1.1"
    assert redact('"WebSocket /ws?token=abc"') == '"WebSocket /ws?token=<redacted>"'
    assert redact(f"Bearer {TOKEN}", TOKEN) == "Bearer <redacted>"
    assert redact("GET /static/app.js") == "GET /static/app.js"


def _run_logging(config: dict, records: list[tuple[str, str, tuple]]) -> str:  # type: ignore[type-arg]
    """Log through ``config`` into a string and return what was written."""
    stream = io.StringIO()
    for handler in config["handlers"].values():
        handler["stream"] = stream
    logging.config.dictConfig(config)
    try:
        for logger, message, args in records:
            logging.getLogger(logger).warning(message, *args)
    finally:
        for name in ("uvicorn", "uvicorn.error", "uvicorn.access"):
            logger = logging.getLogger(name)
            for handler in list(logger.handlers):
                logger.removeHandler(handler)
    return stream.getvalue()


def test_uvicorn_logs_never_show_the_token() -> None:
    out = _run_logging(
        uvicorn_log_config(TOKEN, "info"),
        [
            # uvicorn's access log: (client, method, full path with query, version, status)
            (
                "uvicorn.access",
                '%s - "%s %s HTTP/%s" %d',
                ("127.0.0.1:5000", "GET", f"/?token={TOKEN}", "1.1", 200),
            ),
            (
                "uvicorn.access",
                '%s - "%s %s HTTP/%s" %d',
                ("127.0.0.1:5000", "GET", "/?token=guessed-wrong", "1.1", 401),
            ),
            (
                "uvicorn.error",
                '%s - "WebSocket %s" [accepted]',
                ("127.0.0.1:5000", f"/ws?token={TOKEN}"),
            ),
            ("uvicorn.error", "token in the message itself: " + TOKEN, ()),
        ],
    )
    assert TOKEN not in out
    assert "guessed-wrong" not in out
    assert out.count("token=<redacted>") == 3
    assert '"GET /?token=<redacted> HTTP/1.1" 200' in out


def test_redact_filter_keeps_access_log_arguments_positional() -> None:
    record = logging.LogRecord(
        "uvicorn.access",
        logging.INFO,
        __file__,
        1,
        '%s - "%s %s HTTP/%s" %d',
        ("127.0.0.1:5000", "GET", f"/api/state?token={TOKEN}", "1.1", 200),
        None,
    )
    assert RedactToken(TOKEN).filter(record)
    assert isinstance(record.args, tuple) and len(record.args) == 5
    assert record.args[2] == "/api/state?token=<redacted>"
    assert record.args[4] == 200
