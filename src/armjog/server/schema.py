"""What clients may send on the WebSocket, and the shapes of what the server sends back.

Client → server (one JSON object per text frame, at most :data:`MAX_MESSAGE_BYTES`):

- ``{"type": "jog", "vx": 0.05, "vy": 0.0}``: tip velocity in m/s. A jog goes stale
  after the arm's ``command_timeout_s`` (0.1 s by default), so a client resends it at
  20 Hz or more while an input is held;
- ``{"type": "stop"}``: decelerate to rest. Never refused, not even when rate-limited;
- ``{"type": "take_over"}``: become the driver (the arm stops at the hand-over);
- ``{"type": "release"}``: stop driving (the arm stops).

Server → client: ``welcome`` (your id and role, once), ``state`` (telemetry and who
drives, :data:`STATE_HZ` times a second), ``role`` (your role changed, and why) and
``error`` (what was wrong with a message and whether the arm was stopped).

New message types (a target to go to, a program to run) are new members of
:data:`ClientMessage`; a client that sends a type this server does not know gets an
error listing the types it does know.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from armjog.errors import CommandError

#: Version of this protocol, sent in ``welcome``.
PROTOCOL_VERSION = 1

#: Largest client message, bytes of UTF-8. A jog message is about 50.
MAX_MESSAGE_BYTES = 1024

#: State messages per second, to every client.
STATE_HZ = 50.0


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class JogMessage(_Message):
    """Move the tip with velocity (vx, vy), m/s; the loop limits the speed."""

    type: Literal["jog"]
    vx: float = Field(allow_inf_nan=False, description="tip velocity along x, m/s")
    vy: float = Field(allow_inf_nan=False, description="tip velocity along y, m/s")


class StopMessage(_Message):
    """Decelerate to rest."""

    type: Literal["stop"]


class TakeOverMessage(_Message):
    """Become the driver; the previous driver becomes a viewer."""

    type: Literal["take_over"]


class ReleaseMessage(_Message):
    """Give up driving."""

    type: Literal["release"]


ClientMessage = Annotated[
    JogMessage | StopMessage | TakeOverMessage | ReleaseMessage,
    Field(discriminator="type"),
]

_ADAPTER: TypeAdapter[Any] = TypeAdapter(ClientMessage)

#: The ``type`` values clients may send.
MESSAGE_TYPES = ("jog", "stop", "take_over", "release")

_EXAMPLE = '{"type": "jog", "vx": 0.05, "vy": 0.0} or {"type": "stop"}'


def parse_client_message(text: str) -> JogMessage | StopMessage | TakeOverMessage | ReleaseMessage:
    """Validate one client message.

    Raises:
        CommandError: saying what is wrong and what a right message looks like.
    """
    try:
        return _ADAPTER.validate_json(text)
    except ValidationError as exc:
        raise CommandError(_explain(exc, text)) from None


def _explain(exc: ValidationError, text: str) -> str:
    """One line out of pydantic's errors: the first problem, in the protocol's words."""
    error = exc.errors(include_url=False)[0]
    kind = error["type"]
    if kind == "json_invalid":
        return f"not JSON ({error['ctx']['error']}); send e.g. {_EXAMPLE}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"a message must be a JSON object like {_EXAMPLE}"
    if kind == "union_tag_not_found":
        return f'a message needs a "type": one of {", ".join(MESSAGE_TYPES)}'
    if kind == "union_tag_invalid":
        tag = _type_of(text)
        return f"unknown message type {tag!r}; known types: {', '.join(MESSAGE_TYPES)}"
    loc = [str(part) for part in error["loc"]]
    where, field = loc[0], ".".join(loc[1:])
    if kind == "extra_forbidden":
        return f"{where}: unknown key {field!r}; {_keys_of(where)}"
    if kind == "missing":
        return f"{where}: missing {field!r}; {_keys_of(where)}"
    if kind in ("float_type", "finite_number", "float_parsing"):
        return f"{where}: {field} must be a finite number in m/s, got {error['input']!r}"
    return f"{where}: {field}: {error['msg']}"


def _type_of(text: str) -> Any:
    try:
        return json.loads(text).get("type")
    except (ValueError, AttributeError):  # pragma: no cover - pydantic parsed it already
        return None


def _keys_of(message_type: str) -> str:
    fields = {
        "jog": '{"type": "jog", "vx": <m/s>, "vy": <m/s>}',
        "stop": '{"type": "stop"}',
        "take_over": '{"type": "take_over"}',
        "release": '{"type": "release"}',
    }
    return f"expected {fields.get(message_type, _EXAMPLE)}"


# ---------------------------------------------------------------------- server → client
def welcome(client: dict[str, Any], role: str) -> dict[str, Any]:
    """The first message on a socket: who you are and whether you drive."""
    return {
        "type": "welcome",
        "protocol": PROTOCOL_VERSION,
        "client": client,
        "role": role,
        "max_message_bytes": MAX_MESSAGE_BYTES,
        "state_hz": STATE_HZ,
    }


def role_changed(role: str, reason: str) -> dict[str, Any]:
    """Your role changed (``driver`` or ``viewer``), and why."""
    return {"type": "role", "role": role, "reason": reason}


def error(code: str, message: str, *, stopped: bool) -> dict[str, Any]:
    """A message was refused. ``code`` is one of ``invalid``, ``too_large``,
    ``rate_limited``, ``not_driver``, ``too_many_clients``; ``stopped`` says whether the
    arm was stopped because of it."""
    return {"type": "error", "code": code, "message": message, "stopped": stopped}
