"""https and wss: a real server on loopback with a test CA's certificate, real clients
that trust only that CA, plain http refused, the Origin check on https, the token flow
over TLS, the CLI's --tls-cert/--tls-key, and the checks on the files."""

from __future__ import annotations

import json
import re
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from websockets.sync.client import connect

from armjog.server.auth import AccessPolicy, origin_matches
from armjog.server.runner import BackgroundServer, TlsError, TlsFiles, load_tls, page_url
from browser_support import TIMEOUT_S, recv_until, running_server, tip, wait_at_rest, wait_until
from test_server_cli import armjog
from tls_support import Certificate, make_certificate

TOKEN = "tls-test-token-0123456789abcdef"


@pytest.fixture(scope="module")
def certificate(tmp_path_factory: pytest.TempPathFactory) -> Certificate:
    return make_certificate(tmp_path_factory.mktemp("tls"))


@pytest.fixture
def tls(certificate: Certificate) -> TlsFiles:
    return load_tls(certificate.cert, certificate.key)


@pytest.fixture
def server(tls: TlsFiles) -> Iterator[BackgroundServer]:
    with running_server(tls=tls) as s:
        yield s


def wss(base: str, token: str | None = None) -> str:
    assert base.startswith("https://"), base
    url = "wss://" + base.removeprefix("https://") + "/ws"
    return f"{url}?token={token}" if token else url


def jog_until_moved(ws: object, server: BackgroundServer, at_least_m: float = 0.01) -> None:
    start = tip(server)
    deadline = time.monotonic() + TIMEOUT_S
    while abs(tip(server)[0] - start[0]) < at_least_m:
        assert time.monotonic() < deadline, "the arm did not move over wss"
        ws.send(json.dumps({"type": "jog", "vx": 0.05, "vy": 0.0}))  # type: ignore[attr-defined]
        time.sleep(0.025)
    ws.send(json.dumps({"type": "stop"}))  # type: ignore[attr-defined]


# ---------------------------------------------------------------------- the server
def test_state_over_https_and_jogging_over_wss(
    server: BackgroundServer, certificate: Certificate
) -> None:
    assert server.url == f"https://127.0.0.1:{server.port}/"
    context = certificate.client_context()
    response = httpx.get(server.base + "/api/state", verify=context, timeout=TIMEOUT_S)
    assert response.status_code == 200
    assert response.json()["server"]["backend"] == "sim"
    page = httpx.get(server.url, verify=context, timeout=TIMEOUT_S)
    assert page.status_code == 200 and "<html" in page.text.lower()
    assert "wss://127.0.0.1" in page.headers["content-security-policy"]

    origin = f"https://127.0.0.1:{server.port}"  # the page's own origin, as a browser sends
    with connect(
        wss(server.base), ssl=context, origin=origin, open_timeout=TIMEOUT_S, max_queue=None
    ) as ws:
        welcome = recv_until(ws, lambda m: m["type"] == "welcome")
        assert welcome["role"] == "driver"
        recv_until(ws, lambda m: m["type"] == "state")
        jog_until_moved(ws, server)
    assert wait_at_rest(server)["status"] == "stopped"


def test_plain_http_and_ws_are_refused(server: BackgroundServer) -> None:
    plain = server.base.replace("https://", "http://", 1)
    with pytest.raises(httpx.TransportError):
        httpx.get(plain + "/api/state", timeout=TIMEOUT_S)
    with pytest.raises(Exception):  # noqa: B017 - the handshake fails, however it is told
        connect(plain.replace("http://", "ws://", 1) + "/ws", open_timeout=TIMEOUT_S)
    assert server.arm_server.session.clients == []


def test_a_client_that_does_not_trust_the_certificate_is_refused(server: BackgroundServer) -> None:
    with pytest.raises(httpx.ConnectError, match="CERTIFICATE_VERIFY_FAILED"):
        httpx.get(server.base + "/api/state", timeout=TIMEOUT_S)  # the system's CAs


def test_on_https_the_origin_must_be_the_https_page(
    server: BackgroundServer, certificate: Certificate
) -> None:
    context = certificate.client_context()
    for origin in (
        f"http://127.0.0.1:{server.port}",  # the same host and port, but not this server
        f"https://localhost:{server.port}",
        "https://example.com",
        "null",
    ):
        with pytest.raises(Exception, match="403"):
            connect(wss(server.base), ssl=context, origin=origin, open_timeout=TIMEOUT_S)
    assert server.arm_server.refused_sockets == 4

    body = {"x": -0.1, "y": 0.25}
    own = httpx.post(
        server.base + "/api/target/preview",
        json=body,
        headers={"Origin": f"https://127.0.0.1:{server.port}"},
        verify=context,
        timeout=TIMEOUT_S,
    )
    assert own.status_code == 200 and own.json()["ok"], own.text
    other = httpx.post(
        server.base + "/api/target/preview",
        json=body,
        headers={"Origin": f"http://127.0.0.1:{server.port}"},
        verify=context,
        timeout=TIMEOUT_S,
    )
    assert other.status_code == 403


def test_the_token_flow_over_tls(tls: TlsFiles, certificate: Certificate) -> None:
    context = certificate.client_context()
    with running_server(host="127.0.0.2", token=TOKEN, tls=tls) as server:
        assert server.url == f"https://127.0.0.2:{server.port}/?token={TOKEN}"
        with httpx.Client(verify=context, timeout=TIMEOUT_S) as client:
            assert client.get(server.base + "/api/state").status_code == 401
            page = client.get(server.url)
            assert page.status_code == 200
            assert f"armjog_token_{server.port}=" in page.headers["set-cookie"]
            assert "; Secure" in page.headers["set-cookie"]  # never sent over plain http
            # The cookie from the page now carries the token.
            assert client.get(server.base + "/api/state").status_code == 200
        with pytest.raises(Exception, match="403"):
            connect(wss(server.base), ssl=context, open_timeout=TIMEOUT_S)
        origin = f"https://127.0.0.2:{server.port}"
        with connect(
            wss(server.base, TOKEN),
            ssl=context,
            origin=origin,
            open_timeout=TIMEOUT_S,
            max_queue=None,
        ) as ws:
            recv_until(ws, lambda m: m["type"] == "welcome")
            jog_until_moved(ws, server)
        wait_at_rest(server)


def test_page_urls_and_the_origin_check_by_scheme() -> None:
    assert page_url("127.0.0.1", 8443, https=True) == "https://127.0.0.1:8443/"
    assert page_url("::1", 1, "t", https=True) == "https://[::1]:1/?token=t"
    host = "192.168.1.20:8765"
    assert origin_matches("https://192.168.1.20:8765", host, "https")
    assert not origin_matches("http://192.168.1.20:8765", host, "https")
    assert origin_matches("http://192.168.1.20:8765", host)  # no scheme given: either
    assert origin_matches("https://192.168.1.20", "192.168.1.20:443", "https")
    assert origin_matches(None, host, "https")  # not a browser
    policy = AccessPolicy(TOKEN, "0.0.0.0", scheme="https")
    query = f"token={TOKEN}".encode()
    ok = policy.check_websocket(query, {"host": host, "origin": "https://" + host}, 8765)
    assert ok.allowed
    refused = policy.check_websocket(query, {"host": host, "origin": "http://" + host}, 8765)
    assert not refused.allowed and refused.status == 403
    with pytest.raises(ValueError, match="scheme"):
        AccessPolicy(None, scheme="wss")


# ---------------------------------------------------------------------- the files
def test_load_tls_accepts_a_certificate_and_its_key_also_in_one_file(
    certificate: Certificate, tmp_path: Path
) -> None:
    files = load_tls(certificate.cert, certificate.key)
    assert files == TlsFiles(str(certificate.cert), str(certificate.key))
    both = tmp_path / "both.pem"
    both.write_bytes(certificate.key.read_bytes() + certificate.cert.read_bytes())
    assert load_tls(both, both).cert == str(both)


def test_load_tls_explains_what_is_wrong(certificate: Certificate, tmp_path: Path) -> None:
    other = make_certificate(tmp_path)  # tmp_path: another CA, another key
    garbage = tmp_path / "garbage.pem"
    garbage.write_text("this is not a certificate\n")
    broken = tmp_path / "broken.pem"
    broken.write_text("-----BEGIN CERTIFICATE-----\nAAAA\n-----END CERTIFICATE-----\n")
    encrypted = tmp_path / "encrypted.pem"
    encrypted.write_bytes(_encrypted_key())
    missing = tmp_path / "missing.pem"
    cert, key = certificate.cert, certificate.key
    cases = [
        (missing, key, rf"--tls-cert: cannot read {re.escape(str(missing))}: No such file"),
        (cert, missing, r"--tls-key: cannot read .*missing\.pem"),
        (tmp_path, key, r"--tls-cert: cannot read"),  # a directory
        (garbage, key, r"--tls-cert: .*garbage\.pem is not a PEM certificate"),
        (cert, garbage, r"--tls-key: .*garbage\.pem is not a PEM private key"),
        (cert, cert, r"--tls-key: .*cert\.pem is not a PEM private key"),
        (cert, other.key, r"--tls-key: .* is not the private key of the certificate in"),
        (cert, encrypted, r"--tls-key: .*encrypted\.pem is encrypted; .*unencrypted key"),
        (broken, key, r"--tls-cert .*broken\.pem / --tls-key .*: not a usable PEM"),
    ]
    for cert_path, key_path, message in cases:
        with pytest.raises(TlsError, match=message):
            load_tls(cert_path, key_path)


def _encrypted_key() -> bytes:
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric import ec

    key = ec.generate_private_key(ec.SECP256R1())
    return key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.BestAvailableEncryption(b"secret"),
    )


# ---------------------------------------------------------------------- the CLI
def test_sim_with_tls_prints_an_https_url_and_serves_https_and_wss(
    certificate: Certificate,
) -> None:
    context = certificate.client_context()
    args = ["--tls-cert", str(certificate.cert), "--tls-key", str(certificate.key)]
    with armjog("sim", "--no-browser", "--port", "0", *args) as running:
        url = running.wait_for(r"open (\S+)").group(1)
        assert re.fullmatch(r"https://127\.0\.0\.1:\d+/", url), url
        state = httpx.get(url + "api/state", verify=context, timeout=TIMEOUT_S)
        assert state.json()["server"]["backend"] == "sim"
        with pytest.raises(httpx.TransportError):
            httpx.get(url.replace("https://", "http://") + "api/state", timeout=TIMEOUT_S)
        with connect(
            "wss://" + url.removeprefix("https://") + "ws",
            ssl=context,
            origin=url.rstrip("/"),
            open_timeout=TIMEOUT_S,
            max_queue=None,
        ) as ws:
            welcome = recv_until(ws, lambda m: m["type"] == "welcome")
            assert welcome["role"] == "driver"
            for _ in range(8):
                ws.send(json.dumps({"type": "jog", "vx": 0.05, "vy": 0.0}))
                time.sleep(0.025)
            moved = recv_until(ws, lambda m: m["type"] == "state" and m["telemetry"]["x"] > 0.026)
            assert moved["telemetry"]["x"] > 0.026
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0, running.output
    assert "arm stopped at alpha" in running.output
    assert "Traceback" not in running.output


def test_serve_off_loopback_with_tls_prints_the_token_url(certificate: Certificate) -> None:
    root = Path(__file__).resolve().parents[1]
    args = ["--tls-cert", str(certificate.cert), "--tls-key", str(certificate.key)]
    config = str(root / "examples" / "desk_arm.toml")
    with armjog(
        "serve", "--config", config, "--host", "127.0.0.2", "--port", "0", "--no-browser", *args
    ) as running:
        url = running.wait_for(r"open (\S+)").group(1)
        m = re.fullmatch(r"(https://127\.0\.0\.2:\d+)/\?token=([A-Za-z0-9_\-]+)", url)
        assert m, url
        base, token = m.groups()
        context = certificate.client_context()
        assert httpx.get(base + "/api/state", verify=context, timeout=TIMEOUT_S).status_code == 401
        wait_until(
            lambda: httpx.get(url, verify=context, timeout=TIMEOUT_S).status_code == 200,
            what="the page with the token",
        )
        running.process.send_signal(signal.SIGTERM)
        assert running.finish() == 0, running.output
    assert running.output.count(token) == 1
