"""Certificates for the https tests: a throwaway CA (``trustme``) and a server
certificate from it, written as the PEM files ``--tls-cert``/``--tls-key`` take."""

from __future__ import annotations

import ssl
from dataclasses import dataclass
from pathlib import Path

import trustme

#: The names the test certificate covers. ``armjog.test`` is mapped to 127.0.0.2 in
#: Chromium, a name that is not loopback to the browser (so http there is not secure).
CERT_NAMES = ("127.0.0.1", "127.0.0.2", "localhost", "armjog.test")


@dataclass(frozen=True)
class Certificate:
    """A server certificate and key in files, and the CA that signed it."""

    ca: trustme.CA
    cert: Path
    key: Path
    ca_cert: Path

    def client_context(self) -> ssl.SSLContext:
        """A client TLS context that trusts this CA (and only it)."""
        context = ssl.create_default_context(ssl.Purpose.SERVER_AUTH)
        context.load_verify_locations(cafile=str(self.ca_cert))
        return context


def make_certificate(directory: Path, *names: str) -> Certificate:
    """A fresh CA and a server certificate for ``names`` (default :data:`CERT_NAMES`)."""
    ca = trustme.CA()
    issued = ca.issue_cert(*(names or CERT_NAMES))
    cert, key, ca_cert = directory / "cert.pem", directory / "key.pem", directory / "ca.pem"
    issued.cert_chain_pems[0].write_to_path(str(cert))
    issued.private_key_pem.write_to_path(str(key))
    ca.cert_pem.write_to_path(str(ca_cert))
    return Certificate(ca, cert, key, ca_cert)
