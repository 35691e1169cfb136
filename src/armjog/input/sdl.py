"""A gamepad read through SDL, with pygame (``pip install "armjog[gamepad]"``): no window
(SDL's dummy video driver), and events seen without one (background events allowed).

All calls must come from one thread: the one that made the :class:`SdlGamepad`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from armjog.errors import MissingExtraError
from armjog.input.gamepad import Snapshot


def load_pygame() -> Any:
    """pygame with SDL's display (dummy: no window) and joystick parts started, or
    :class:`MissingExtraError` naming the ``gamepad`` extra."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:
        raise MissingExtraError("the gamepad", "gamepad", exc) from exc
    pygame.display.init()
    pygame.joystick.init()
    return pygame


@dataclass(frozen=True)
class PadInfo:
    """What SDL says about one joystick."""

    index: int
    name: str
    guid: str
    axes: int
    buttons: int
    hats: int

    def __str__(self) -> str:
        return (
            f"{self.index}: {self.name} ({self.axes} axes, {self.buttons} buttons, "
            f"{self.hats} hats; GUID {self.guid})"
        )


class SdlGamepad:
    """The ``index``-th joystick SDL finds (0: the first), opened when it is there.

    :meth:`read` returns a :class:`Snapshot`, or None while the pad is unplugged (or was
    never there); once it is plugged back in (at the same index), reading carries on.
    """

    def __init__(self, index: int = 0) -> None:
        self.pygame = load_pygame()
        self.index = index
        self._joystick: Any = None
        self.info: PadInfo | None = None
        self._open()

    def pads(self) -> list[PadInfo]:
        """Every joystick SDL sees now."""
        self._drain()
        return [self._info(i, self.pygame.joystick.Joystick(i)) for i in range(self._count())]

    def _count(self) -> int:
        return int(self.pygame.joystick.get_count())

    @staticmethod
    def _info(index: int, joystick: Any) -> PadInfo:
        return PadInfo(
            index,
            joystick.get_name(),
            joystick.get_guid(),
            joystick.get_numaxes(),
            joystick.get_numbuttons(),
            joystick.get_numhats(),
        )

    def _open(self) -> None:
        self._drain()
        if self._count() > self.index:
            self._joystick = self.pygame.joystick.Joystick(self.index)
            self.info = self._info(self.index, self._joystick)

    def _drain(self) -> None:
        """Handle SDL's queued events: a removal of our pad closes it."""
        for event in self.pygame.event.get():
            if (
                event.type == self.pygame.JOYDEVICEREMOVED
                and self._joystick is not None
                and event.instance_id == self._joystick.get_instance_id()
            ):
                self._joystick = None

    @property
    def connected(self) -> bool:
        return self._joystick is not None

    def read(self) -> Snapshot | None:
        """The pad's axes, buttons and hats now, or None if it is not plugged in."""
        self._drain()
        if self._joystick is None:
            self._open()
            if self._joystick is None:
                return None
        j = self._joystick
        return Snapshot(
            tuple(float(j.get_axis(i)) for i in range(j.get_numaxes())),
            tuple(bool(j.get_button(i)) for i in range(j.get_numbuttons())),
            tuple(tuple(j.get_hat(i)) for i in range(j.get_numhats())),
        )
