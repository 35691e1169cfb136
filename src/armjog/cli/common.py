"""Pieces several subcommands share: loading the config and opening the backend."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import IO

from armjog.backends.base import Backend
from armjog.backends.sim import make_sim_backend
from armjog.config import ArmConfig, load_config
from armjog.control.clock import Clock, SimClock
from armjog.errors import ArmjogError


class UsageError(ArmjogError, ValueError):
    """Bad command-line input (the main entry point exits with status 2)."""


def cannot_write_log(path: str, exc: OSError) -> UsageError:
    """The error for a ``--log FILE`` the system refused to open (exit status 2)."""
    return UsageError(f"--log: cannot write {path}: {exc.strerror or exc}")


def open_log(path: str) -> IO[str]:
    """Open ``--log FILE`` for writing, or say why it cannot be (exit status 2)."""
    try:
        return open(path, "w", encoding="utf-8")
    except OSError as exc:
        raise cannot_write_log(path, exc) from None


def check_log_writable(path: str) -> None:
    """Refuse a ``--log FILE`` that cannot be written, before anything connects, without
    creating or emptying it (so a run refused later leaves an earlier log as it was)."""
    file = Path(path)
    folder = file.parent
    if file.is_dir():
        raise UsageError(f"--log: {path} is a folder; give a file name")
    if not folder.is_dir():
        raise UsageError(f"--log: cannot write {path}: the folder {folder} does not exist")
    if not os.access(file if file.exists() else folder, os.W_OK):
        raise UsageError(f"--log: cannot write {path}: permission denied")


def add_config_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", metavar="FILE", help="arm TOML file (default: the built-in desk arm)"
    )
    p.add_argument(
        "--backend",
        metavar="KIND",
        help="override the config's [backend] kind, e.g. 'sim' to rehearse without hardware",
    )


def load(args: argparse.Namespace) -> ArmConfig:
    """The ``--config`` arm file, for a command that drives planar arms only so far."""
    return planar_only(load_config(args.config))


def load_any(args: argparse.Namespace) -> ArmConfig:
    """The ``--config`` arm file, of either kind (the built-in desk arm without one)."""
    return load_config(args.config)


def planar_only(config: ArmConfig) -> ArmConfig:
    """``config``, if the command can drive it: a planar arm (``armjog drive`` takes
    either kind; the others planar arms only so far).

    Raises:
        UsageError: for a cylindrical arm, naming the file.
    """
    if config.kind != "planar":
        raise UsageError(
            f"{config.source} is a {config.kind} arm (arm.kind = {config.kind!r}): its model "
            "is in armjog.core.spatial and `armjog drive` jogs it, but this command drives "
            "planar arms only so far; use a planar arm file (e.g. "
            "examples/so101_planar_feetech.toml)"
        )
    return config


def open_backend(config: ArmConfig, clock: Clock, kind: str | None) -> Backend:
    """The backend the config (or ``kind``) names; the simulated arm for "sim".

    Raises:
        UsageError: a real backend with the simulated clock, which runs as fast as the
            CPU allows: the servos would be sent a whole script in a fraction of its time.
    """
    chosen = kind or str(config.backend.get("kind", "sim"))
    if isinstance(clock, SimClock) and chosen != "sim":
        raise UsageError(
            f"--clock sim runs only the simulated arm, and {config.source} drives a real "
            f"one ({chosen!r}); add --backend sim to rehearse with it, or use --clock real"
        )
    if chosen == "sim":
        return make_sim_backend(config, clock.now)
    if importlib.util.find_spec("armjog.backends.registry") is None:  # pragma: no cover
        from armjog.errors import BackendError

        raise BackendError(f"backend {chosen!r} is not available in this version")
    from armjog.backends import registry

    return registry.make_backend(config, clock.now, chosen)


@contextlib.contextmanager
def signals_as_interrupt() -> Iterator[None]:
    """Within it, SIGTERM (``kill``, systemd) and SIGHUP (a closed terminal or SSH
    session) are handled like Ctrl-C: KeyboardInterrupt in the main thread, so the
    command stops the arm before it exits instead of dying with it commanded to move."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    names = [n for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n)]
    previous = {n: signal.signal(getattr(signal, n), interrupt) for n in names}
    try:
        yield
    finally:
        for n, handler in previous.items():
            signal.signal(getattr(signal, n), handler)
