"""Access policy: loopback, tokens, the Origin check, and the token kept out of logs."""

from __future__ import annotations

import io
import logging
import logging.config
import secrets
from pathlib import Path

import pytest

from armjog.server.auth import (
    FREE_ATTEMPTS,
    AccessPolicy,
    FailedAttempts,
    RedactToken,
    check_token,
    cookie_name,
    cookie_value,
    generate_token,
    is_loopback_host,
    origin_matches,
    read_token_file,
    redact,
    token_bits,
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
    [
        ("short", "too easy to guess"),
        ("aaaaaaaaaaaaaaaa", "too easy to guess"),  # 16 characters: accepted before
        ("a" * 64, "1 different"),
        ("abcdefghij012345", "about 83 bits"),
        ("has space in it 12345", "may only contain"),
    ],
)
def test_bad_tokens_are_refused(token: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_token(token)


@pytest.mark.parametrize(
    "token",
    [
        secrets.token_urlsafe(16),  # 22 characters, 128 bits
        secrets.token_hex(16),  # openssl rand -hex 16
        "3f2b8c1e-9a4d-4e7b-8c2a-5d6e7f8a9b0c",  # a UUID
    ],
)
def test_random_tokens_of_128_bits_are_accepted(token: str) -> None:
    assert token_bits(token) >= 128
    assert check_token(token) == token


def test_the_token_file_gives_its_first_line(tmp_path: Path) -> None:
    path = tmp_path / "token"
    path.write_text(f"  {TOKEN}  \nsecond line\n")
    assert read_token_file(str(path)) == TOKEN
    path.write_text("\n")
    with pytest.raises(ValueError, match="is empty"):
        read_token_file(str(path))
    with pytest.raises(ValueError, match="cannot read the token file"):
        read_token_file(str(tmp_path / "missing"))


@pytest.mark.parametrize(
    ("header", "value"),
    [
        ("armjog_token_1=abc", "abc"),
        ("x=1; armjog_token_1=abc; y=2", "abc"),
        ('armjog_token_1="abc"', "abc"),
        ("xarmjog_token_1=abc", None),  # another cookie whose name ends the same
        ("armjog_token_12=abc", None),  # another port's
        ("xarmjog_token_1=no; armjog_token_1=yes", "yes"),
        ("", None),
        ('x="' + "\\" * 45000 + '"', None),  # quadratic for http.cookies (CVE-2024-7592)
    ],
)
def test_cookie_value_reads_only_the_one_cookie(header: str, value: str | None) -> None:
    assert cookie_value(header, "armjog_token_1") == value


def test_wrong_tokens_from_an_address_make_it_wait() -> None:
    now = [0.0]
    attempts = FailedAttempts(clock=lambda: now[0])
    for _ in range(FREE_ATTEMPTS - 1):
        attempts.failed("10.0.0.9")
        assert attempts.wait_s("10.0.0.9") == 0.0
    attempts.failed("10.0.0.9")
    assert attempts.wait_s("10.0.0.9") == pytest.approx(1.0)
    attempts.failed("10.0.0.9")
    assert attempts.wait_s("10.0.0.9") == pytest.approx(2.0)
    assert attempts.wait_s("10.0.0.10") == 0.0  # another address is not slowed
    for _ in range(20):
        attempts.failed("10.0.0.9")
    assert attempts.wait_s("10.0.0.9") == pytest.approx(60.0)
    attempts.succeeded("10.0.0.9")
    assert attempts.wait_s("10.0.0.9") == 0.0


def test_an_address_that_guessed_wrong_is_refused_unchecked_for_a_while() -> None:
    policy = AccessPolicy(TOKEN, "0.0.0.0")
    host = {"host": "192.168.1.5:8765"}
    for _ in range(FREE_ATTEMPTS):
        decision = policy.check_request(b"token=guess-0123456789abcdefgh", host, 8765, "10.0.0.9")
        assert decision.status == 401
    right = f"token={TOKEN}".encode()
    decision = policy.check_request(right, host, 8765, "10.0.0.9")
    assert decision.status == 429 and "try again in 1 s" in decision.reason
    assert policy.check_websocket(right, host, 8765, "10.0.0.9").status == 429
    assert policy.check_request(right, host, 8765, "10.0.0.10").allowed
    assert policy.check_request(b"", host, 8765, "10.0.0.9").status == 401  # no try: no wait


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
    cookie = policy.cookie(8765)
    assert cookie is not None and TOKEN not in cookie
    assert policy.check_request(
        b"", {**host, "cookie": f"other=1; {cookie_name(8765)}={cookie}"}, 8765
    ).allowed
    # The cookie is the token's HMAC: the token itself, or another port's, is no cookie.
    assert not policy.check_request(
        b"", {**host, "cookie": f"{cookie_name(8765)}={TOKEN}"}, 8765
    ).allowed
    assert policy.cookie(8766) != cookie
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
    encoded = "".join(f"%{ord(c):02x}" for c in TOKEN)
    for text in (f"GET /?%74oken={encoded} HTTP/1.1", f"GET /x{encoded}y HTTP/1.1"):
        out = redact(text, TOKEN)
        assert TOKEN not in out and encoded not in out and "<redacted>" in out
    twice = f"/?%2574oken=%25{'%25'.join(f'{ord(c):02x}' for c in TOKEN)}"
    assert "<redacted>" in redact(twice, TOKEN) and TOKEN not in redact(twice, TOKEN)
    assert redact("GET /static/a%20b.js HTTP/1.1", TOKEN) == "GET /static/a%20b.js HTTP/1.1"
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
