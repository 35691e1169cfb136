"""The web server: drive the jog loop from a page in the browser.

Layers, outermost first:

- :mod:`armjog.server.runner` binds the socket, runs uvicorn (in the main thread for
  the CLI, or in a background thread for tests and benchmarks) and prints the URL;
- :mod:`armjog.server.connections` bounds connections before a request reaches the
  app: the request head's size and deadline, connections per address;
- :mod:`armjog.server.app` is the ASGI app: the page, ``GET /api/state`` and the
  WebSocket ``/ws``;
- :mod:`armjog.server.auth` decides who may connect (loopback, token, Origin) and
  keeps the token out of the logs;
- :mod:`armjog.server.session` knows the connected clients and which one drives;
- :mod:`armjog.server.moves` previews and starts planned moves (a go-to, a program)
  through :mod:`armjog.moves.service`, within bounds, and follows the one in progress;
- :mod:`armjog.server.worker` is the process that parses and checks program text;
- :mod:`armjog.server.schema` validates what clients send;
- :mod:`armjog.server.region` computes the reachable region the page draws.

**The rule: nothing an input can make slow runs on the event loop**, so the state
stream keeps its rate and a STOP always gets through. What a client sends is read with
work bounded by the input's capped size and linear in it (the request head, at most
32 KiB; one cookie looked up by name, never the whole header parsed; socket messages of
1 KiB); a stop on a socket is acted on before anything else is done with the message;
program text is parsed and planned only in the worker process, within a time and a
memory limit, after a linear check of its shape (nesting, dotted keys, long numbers);
the workspace picture and the plans the server carries out run in threads, and only
programs the worker has planned within its limits. The loop itself stops a move when
the server's heartbeat (one per state period) stops coming.

The server talks to a :class:`~armjog.control.loop.JogLoop` only through ``jog``,
``stop``, ``reject``, ``telemetry``, ``heartbeat`` and, for moves, ``follow``,
``set_joint``, ``at_rest``, ``moving_on_path``, ``controller`` and ``targets``; it never
knows which backend is behind it.
Needs the ``web`` extra: ``pip install "armjog[web]"``.
"""

from __future__ import annotations

__all__: list[str] = []
