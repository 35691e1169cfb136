"""The exceptions armjog raises.

Every error armjog raises on purpose is an :class:`ArmjogError`. Errors caused by
bad input (an argument, a config value, a command) also subclass :class:`ValueError`,
so ``except ValueError`` keeps working for callers that do not know armjog.
Each message names what was wrong and what would be right.
"""

from __future__ import annotations


class ArmjogError(Exception):
    """Root of every exception armjog raises on purpose."""


class InputError(ArmjogError, ValueError):
    """An argument is of the wrong value, type or shape.

    Attributes:
        argument: Name of the offending argument (as the caller spelled it).
        index: For array arguments, the index of the first bad element, else None.
    """

    def __init__(self, message: str, argument: str, index: tuple[int, ...] | None = None):
        super().__init__(message)
        self.argument = argument
        self.index = index


class ConfigError(ArmjogError, ValueError):
    """An arm configuration is invalid.

    Attributes:
        problems: Every problem found, each a ``(key, message)`` pair, where key is the
            dotted TOML key such as ``"joints.alpha.max_deg"``.
    """

    def __init__(self, problems: list[tuple[str, str]], source: str = "config"):
        self.problems = list(problems)
        self.source = source
        lines = [f"{source}: {len(self.problems)} problem(s)"]
        lines += [f"  {key}: {message}" for key, message in self.problems]
        super().__init__("\n".join(lines))


class CommandError(ArmjogError, ValueError):
    """A jog command (from a file, a pipe or a socket) is malformed."""


class BackendError(ArmjogError):
    """A backend (simulated or real hardware) failed or is unusable."""


class MissingExtraError(BackendError, ImportError):
    """An optional dependency is not installed.

    Attributes:
        extra: The pip extra that installs it, as in ``pip install "armjog[extra]"``.
    """

    def __init__(self, what: str, extra: str, cause: BaseException | None = None):
        self.extra = extra
        detail = f" ({cause})" if cause is not None else ""
        super().__init__(
            f"{what} needs an optional dependency that is not installed{detail}; "
            f'install it with: pip install "armjog[{extra}]"'
        )


class BackendIOError(BackendError):
    """Talking to the hardware failed (timeout, bad checksum, disconnect).

    The jog loop stops commanding motion when it sees one, and tries to reconnect.
    """


class PathError(ArmjogError, ValueError):
    """A requested move cannot be carried out within the arm's limits.

    Attributes:
        where: Where along the move it fails, as a human-readable description.
    """

    def __init__(self, message: str, where: str = ""):
        super().__init__(message)
        self.where = where
