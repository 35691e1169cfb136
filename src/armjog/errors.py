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


def install_command(
    extra: str,
    *,
    executable: str,
    in_venv: bool,
    source_dir: str | None,
) -> str:
    """The command that installs armjog's ``extra`` into the Python running it.

    Args:
        extra: The pip extra.
        executable: That Python (``sys.executable``).
        in_venv: Whether it is a virtual environment's.
        source_dir: The folder armjog was installed from (``pip install .``, as the
            README does, or ``-e``), or None if it came from a package index.

    From a source folder with its ``.venv`` (the README's way): ``.venv/bin/pip install
    ".[extra]"``, to run in that folder; from another folder: that Python's pip on the
    folder; from an index: ``pip install "armjog[extra]"`` with that Python's pip.
    """
    from pathlib import Path

    python = Path(executable)
    if source_dir is not None:
        source = Path(source_dir)
        venv = python.parent.parent
        if in_venv and venv.parent == source:
            pip = python.parent / "pip"
            return f'{pip.relative_to(source)} install ".[{extra}]" (in {source})'
        return f'{python} -m pip install "{source}[{extra}]"'
    return f'{python} -m pip install "armjog[{extra}]"'


def _install_hint(extra: str) -> str:
    """:func:`install_command` for the Python running now (the folder from pip's record
    of how armjog was installed, its ``direct_url.json``)."""
    import json
    import sys
    from importlib import metadata
    from urllib.parse import unquote, urlparse

    source = None
    try:
        text = metadata.distribution("armjog").read_text("direct_url.json")
        url = json.loads(text or "{}").get("url", "")
        if url.startswith("file://"):
            source = unquote(urlparse(url).path)
    except (metadata.PackageNotFoundError, ValueError, AttributeError):
        pass
    return install_command(
        extra,
        executable=sys.executable,
        in_venv=sys.prefix != sys.base_prefix,
        source_dir=source,
    )


class MissingExtraError(BackendError, ImportError):
    """An optional dependency is not installed.

    Attributes:
        extra: The pip extra that installs it, as in ``pip install "armjog[extra]"``.
    """

    def __init__(self, what: str, extra: str, cause: BaseException | None = None):
        self.extra = extra
        detail = f" ({cause})" if cause is not None else ""
        super().__init__(
            f"{what} needs an optional dependency that is not installed{detail} (the "
            f'"{extra}" extra, armjog[{extra}]); install it with: {_install_hint(extra)}'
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
