"""The web server: drive the jog loop from a page in the browser.

Layers, outermost first:

- :mod:`armjog.server.runner` binds the socket, runs uvicorn (in the main thread for
  the CLI, or in a background thread for tests and benchmarks) and prints the URL;
- :mod:`armjog.server.app` is the ASGI app: the page, ``GET /api/state`` and the
  WebSocket ``/ws``;
- :mod:`armjog.server.auth` decides who may connect (loopback, token, Origin) and
  keeps the token out of the logs;
- :mod:`armjog.server.session` knows the connected clients and which one drives;
- :mod:`armjog.server.moves` previews and starts planned moves (a go-to, a program)
  through :mod:`armjog.moves.service`, within bounds, and follows the one in progress;
- :mod:`armjog.server.schema` validates what clients send;
- :mod:`armjog.server.region` computes the reachable region the page draws.

The server talks to a :class:`~armjog.control.loop.JogLoop` only through ``jog``,
``stop``, ``reject``, ``telemetry`` and, for moves, ``follow`` (in the service
functions), ``at_rest``, ``moving_on_path`` and ``targets``; it never knows which
backend is behind it.
Needs the ``web`` extra: ``pip install "armjog[web]"``.
"""

from __future__ import annotations

__all__: list[str] = []
