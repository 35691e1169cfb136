"""Test peers that speak the real wire protocols over a pty pair or an in-memory I²C bus.

Each peer computes its own checksums and CRCs, independently of the vendor SDKs, so a
test passing means the SDK's bytes and ours agree with the protocol as specified.
"""
