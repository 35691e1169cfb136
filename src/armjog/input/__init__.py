"""Input devices that drive the jog loop: :mod:`armjog.input.gamepad` turns a gamepad's
axes and buttons into jog commands (no I/O), :mod:`armjog.input.sdl` reads a gamepad
through SDL (pygame)."""
