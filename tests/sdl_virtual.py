"""A virtual gamepad in this process's SDL (the library pygame ships, through ctypes):
SDL_JoystickAttachVirtual makes a joystick that SDL reports like a plugged-in pad, whose
axes, buttons and hats the test sets; detaching it is unplugging it. No /dev/uinput.

The pad is the Xbox layout as Linux reports it, with which armjog's defaults are set:
axes 0/1 left stick, 2 LT, 3/4 right stick, 5 RT; buttons 0 A, 1 B, 2 X, 3 Y, 4 LB,
5 RB, 6 Back, 7 Start; one hat (the D-pad).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from armjog.input.sdl import load_pygame

#: SDL_JoystickType: SDL_JOYSTICK_TYPE_GAMECONTROLLER.
GAMECONTROLLER = 1
AXES, BUTTONS, HATS = 6, 11, 1
AXIS_MAX, AXIS_MIN = 32767, -32768
HAT_CENTERED, HAT_UP, HAT_DOWN = 0x00, 0x01, 0x04


def sdl_library() -> ctypes.CDLL:
    """The libSDL2 pygame loaded (the same copy, so the same joystick list)."""
    pygame = load_pygame()
    maps = Path("/proc/self/maps").read_text()
    paths = {line.split()[-1] for line in maps.splitlines() if "libSDL2-2" in line}
    assert pygame.joystick.get_init() and len(paths) <= 1, paths
    lib = ctypes.CDLL(paths.pop() if paths else None)  # else linked by its usual name
    lib.SDL_JoystickAttachVirtual.argtypes = [ctypes.c_int] * 4
    lib.SDL_JoystickAttachVirtual.restype = ctypes.c_int
    lib.SDL_JoystickDetachVirtual.argtypes = [ctypes.c_int]
    lib.SDL_JoystickOpen.argtypes = [ctypes.c_int]
    lib.SDL_JoystickOpen.restype = ctypes.c_void_p
    lib.SDL_JoystickClose.argtypes = [ctypes.c_void_p]
    lib.SDL_JoystickSetVirtualAxis.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int16]
    lib.SDL_JoystickSetVirtualButton.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint8]
    lib.SDL_JoystickSetVirtualHat.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint8]
    lib.SDL_GetError.restype = ctypes.c_char_p
    return lib


class VirtualPad:
    """One virtual pad, plugged in on creation, its sticks centred and triggers at rest."""

    def __init__(self) -> None:
        self.sdl = sdl_library()
        self.index = self.sdl.SDL_JoystickAttachVirtual(GAMECONTROLLER, AXES, BUTTONS, HATS)
        if self.index < 0:
            raise RuntimeError(f"SDL_JoystickAttachVirtual: {self.sdl.SDL_GetError()!r}")
        self.handle = self.sdl.SDL_JoystickOpen(self.index)
        if not self.handle:
            raise RuntimeError(f"SDL_JoystickOpen: {self.sdl.SDL_GetError()!r}")
        # SDL starts a virtual game controller's axes 4 and 5 at -1 (its trigger slots);
        # this pad's triggers are 2 and 5 (Linux's order), its right stick 3 and 4.
        self.set_axis(2, AXIS_MIN)
        self.set_axis(4, 0)
        self.set_axis(5, AXIS_MIN)

    def set_axis(self, axis: int, value: int) -> None:
        assert self.sdl.SDL_JoystickSetVirtualAxis(self.handle, axis, value) == 0

    def stick(self, x: float = 0.0, y: float = 0.0) -> None:
        """The left stick at (x, y) in SDL's sense: y = +1 is pushed down."""
        self.set_axis(0, round(x * AXIS_MAX))
        self.set_axis(1, round(y * AXIS_MAX))

    def button(self, button: int, pressed: bool) -> None:
        assert self.sdl.SDL_JoystickSetVirtualButton(self.handle, button, int(pressed)) == 0

    def hat(self, value: int) -> None:
        assert self.sdl.SDL_JoystickSetVirtualHat(self.handle, 0, value) == 0

    def unplug(self) -> None:
        self.sdl.SDL_JoystickClose(self.handle)
        assert self.sdl.SDL_JoystickDetachVirtual(self.index) == 0
