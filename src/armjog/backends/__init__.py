"""Backends: the simulated arm and real hardware behind one interface."""

from armjog.backends.base import Backend

__all__ = ["Backend"]
