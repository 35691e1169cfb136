"""What clients may send on the WebSocket, and the shapes of what the server sends back.

Client → server (one JSON object per text frame, at most :data:`MAX_MESSAGE_BYTES`):

- ``{"type": "jog", "vx": 0.05, "vy": 0.0, "vz": 0.0, "pitch_dps": 0.0}``: tip velocity
  in m/s and the tool's pitch rate in deg/s (``vz`` and ``pitch_dps`` optional, default
  0; non-zero only on an arm that has the axis: the loop refuses them otherwise, naming
  the field, and the arm stops). A jog from a socket
  goes stale after ``jog_timeout_s`` (``GET /api/state``'s ``server`` block: the arm's
  ``command_timeout_s``, at least :data:`JOG_TIMEOUT_S`), so a client resends it at
  20 Hz or more while an input is held;
- ``{"type": "joint_jog", "joint": "alpha", "rate": 0.5}``: turn one joint at ``rate``
  rad/s (capped at its ``max_rate_dps``), through the same loop and limits as a tip jog
  (:mod:`armjog.server.joints`); it goes stale like a jog. Driver only;
- ``{"type": "gripper", "action": "open"}`` (or ``"close"``): move the arm's
  ``gripper`` joint to its maximum (open) or minimum (closed) angle. Driver only;
- ``{"type": "stop"}``: decelerate to rest. Never refused, not even when rate-limited;
- ``{"type": "take_over"}``: become the driver (the arm stops at the hand-over);
- ``{"type": "release"}``: stop driving (the arm stops);
- ``{"type": "program_pause"}``, ``{"type": "program_resume"}``,
  ``{"type": "program_stop"}``: pause the running move (a program or a go-to) on its
  path, resume it, or slow it to a stop on its path and end it. Driver only;
- ``{"type": "alive"}``: nothing but "this page is still here". While a move runs the
  driver must send something at least every :data:`MOVE_LINK_TIMEOUT_S` (the page
  sends this four times a second), or the move is stopped: a move holds no jog, so the
  jog watchdog cannot notice a page that went away.

Server → client: ``welcome`` (your id and role, once), ``client_key`` (the key that
proves an HTTP request comes from this socket, once, right after), ``state`` (telemetry,
who drives and the move in progress, :data:`STATE_HZ` times a second), ``role`` (your
role changed, and why), ``move`` (a move started: what and its path, to every client)
and ``error`` (what was wrong with a message and whether the arm was stopped).

Moves start over HTTP, because a program is larger than a socket message (bodies are
the models at the end of this module, at most :data:`MAX_BODY_BYTES`):

- ``POST /api/target/preview`` :class:`TargetRequest` → the path to (x, y), its
  duration, or why it cannot be reached; anyone may ask;
- ``POST /api/target/go`` :class:`TargetRequest` → the move starts. Driver only;
- ``POST /api/home/preview``, ``POST /api/home/go`` :class:`HomeRequest`: the same for
  the arm file's start pose (``[start]``), ending in that pose;
- ``POST /api/program/preview`` :class:`ProgramRequest` → the steps and the path, or
  the problems with their lines and keys; anyone may ask;
- ``POST /api/program/start`` :class:`ProgramRequest` → the program starts. Driver only;
- ``POST /api/program/from_keyframes`` :class:`KeyframesRequest` → a program's TOML.

"Driver only" requests carry the driver socket's key in the :data:`CLIENT_KEY_HEADER`
header. A client that sends a message type this server does not know gets an error
listing the types it does know.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from armjog.errors import CommandError
from armjog.moves import program

#: Version of this protocol, sent in ``welcome``. 2: moves (``client_key``, ``move``,
#: ``state.move``, the program and alive messages). 3: spatial arms (a jog's ``vz`` and
#: ``pitch_dps``, a target's ``z`` and ``pitch_deg``, the welcome's ``arm``).
PROTOCOL_VERSION = 3

#: Largest client message, bytes of UTF-8. A jog message is about 50.
MAX_MESSAGE_BYTES = 1024

#: State messages per second, to every client.
STATE_HZ = 50.0

#: The header that carries a socket's key on "driver only" HTTP requests.
CLIENT_KEY_HEADER = "x-armjog-client"

#: Largest program text, bytes of UTF-8.
MAX_PROGRAM_BYTES = 64 * 1024

#: Largest HTTP request body, bytes: a program of MAX_PROGRAM_BYTES, JSON-escaped.
MAX_BODY_BYTES = 4 * MAX_PROGRAM_BYTES

#: Most keyframes in one request.
MAX_KEYFRAMES = 500

#: Longest name of a program or file, characters.
MAX_NAME_CHARS = 120

#: Longest wait at a keyframe, s.
MAX_WAIT_S = program.MAX_WAIT_S

#: A move stops when its driver has sent nothing for this long, s.
MOVE_LINK_TIMEOUT_S = 2.0

#: A socket's jog holds for the arm's ``command_timeout_s``, but at least this long, s.
#: On a loaded two-core machine a browser's 40 Hz resend was seen to pause for up to
#: 160 ms; 0.25 s keeps a held key ten resends inside it. Closing the page stops the
#: arm at once (the socket closes); a page that hangs with its socket open stops it
#: within this.
JOG_TIMEOUT_S = 0.25

#: Largest jog velocity component a message may carry, m/s: far above any arm's
#: ``max_tip_speed_mps`` (the loop caps the speed there), so only nonsense is refused.
MAX_JOG_MPS = 10.0

#: Largest pitch rate a jog message may carry, deg/s: far above any wrist's rate limit
#: (the loop caps it there), so only nonsense is refused.
MAX_JOG_DPS = 3600.0


BodyT = TypeVar("BodyT", bound=BaseModel)


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class JogMessage(_Message):
    """Move the tip with velocity (vx, vy), m/s; the loop limits the speed."""

    type: Literal["jog"]
    vx: float = Field(
        allow_inf_nan=False,
        ge=-MAX_JOG_MPS,
        le=MAX_JOG_MPS,
        description="tip velocity along x, m/s",
    )
    vy: float = Field(
        allow_inf_nan=False,
        ge=-MAX_JOG_MPS,
        le=MAX_JOG_MPS,
        description="tip velocity along y, m/s",
    )
    vz: float = Field(
        default=0.0,
        allow_inf_nan=False,
        ge=-MAX_JOG_MPS,
        le=MAX_JOG_MPS,
        description="tip velocity along z, m/s (a spatial arm's)",
    )
    pitch_dps: float = Field(
        default=0.0,
        allow_inf_nan=False,
        ge=-MAX_JOG_DPS,
        le=MAX_JOG_DPS,
        description="the tool's pitch rate, deg/s (an arm with a wrist pitch joint)",
    )


class JointJogMessage(_Message):
    """Turn one joint at ``rate`` rad/s; the loop limits it as a tip jog."""

    type: Literal["joint_jog"]
    joint: str = Field(min_length=1, max_length=64, description="joint name")
    rate: float = Field(allow_inf_nan=False, description="joint rate, rad/s")


class GripperMessage(_Message):
    """Open or close the gripper joint."""

    type: Literal["gripper"]
    action: Literal["open", "close"]


class StopMessage(_Message):
    """Decelerate to rest."""

    type: Literal["stop"]


class TakeOverMessage(_Message):
    """Become the driver; the previous driver becomes a viewer."""

    type: Literal["take_over"]


class ReleaseMessage(_Message):
    """Give up driving."""

    type: Literal["release"]


class ProgramPauseMessage(_Message):
    """Pause the running move on its path (within the limits)."""

    type: Literal["program_pause"]


class ProgramResumeMessage(_Message):
    """Resume a paused move."""

    type: Literal["program_resume"]


class ProgramStopMessage(_Message):
    """Slow the running move to a stop on its path, and end it."""

    type: Literal["program_stop"]


class AliveMessage(_Message):
    """The page is still there (see :data:`MOVE_LINK_TIMEOUT_S`)."""

    type: Literal["alive"]


ParsedMessage = (
    JogMessage
    | JointJogMessage
    | GripperMessage
    | StopMessage
    | TakeOverMessage
    | ReleaseMessage
    | ProgramPauseMessage
    | ProgramResumeMessage
    | ProgramStopMessage
    | AliveMessage
)

ClientMessage = Annotated[ParsedMessage, Field(discriminator="type")]

_ADAPTER: TypeAdapter[Any] = TypeAdapter(ClientMessage)

#: The ``type`` values clients may send.
MESSAGE_TYPES = (
    "jog",
    "stop",
    "take_over",
    "release",
    "program_pause",
    "program_resume",
    "program_stop",
    "alive",
    "joint_jog",
    "gripper",
)

#: The move controls, by message class: the name of the call on the timeline.
MOVE_CONTROLS: dict[type[_Message], str] = {
    ProgramPauseMessage: "pause",
    ProgramResumeMessage: "resume",
    ProgramStopMessage: "stop",
}

_EXAMPLE = '{"type": "jog", "vx": 0.05, "vy": 0.0} or {"type": "stop"}'


def parse_client_message(text: str) -> ParsedMessage:
    """Validate one client message.

    Raises:
        CommandError: saying what is wrong and what a right message looks like.
    """
    twice = _key_given_twice(text)
    if twice is not None:
        raise CommandError(f"the key {twice!r} is given twice; give each key once")
    try:
        message: ParsedMessage = _ADAPTER.validate_json(text)
    except ValidationError as exc:
        raise CommandError(_explain(exc, text)) from None
    return message


class _TwiceError(Exception):
    pass


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [key for key, _value in pairs]
    if len(set(keys)) != len(keys):
        raise _TwiceError(next(k for i, k in enumerate(keys) if k in keys[:i]))
    return dict(pairs)


def _key_given_twice(text: str) -> str | None:
    """A key that an object in ``text`` (a small message) has twice, or None (also for
    text that is not JSON: the validation says what is wrong with it)."""
    try:
        json.loads(text, object_pairs_hook=_unique_keys)
    except _TwiceError as exc:
        return str(exc)
    except (ValueError, RecursionError):
        return None
    return None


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
        unit = "rad/s" if where == "joint_jog" else "deg/s" if field == "pitch_dps" else "m/s"
        return f"{where}: {field} must be a finite number in {unit}, got {_short(error['input'])}"
    if kind in ("greater_than_equal", "less_than_equal") and where == "jog":
        if field == "pitch_dps":
            return (
                f"{where}: pitch_dps must be within -{MAX_JOG_DPS:g} to {MAX_JOG_DPS:g} "
                f"deg/s (the wrist's rate limit caps it further), got {_short(error['input'])}"
            )
        return (
            f"{where}: {field} must be within -{MAX_JOG_MPS:g} to {MAX_JOG_MPS:g} m/s "
            f"(the arm's speed limit caps it further), got {_short(error['input'])}"
        )
    return f"{where}: {field}: {error['msg']}"


def _type_of(text: str) -> Any:
    try:
        return json.loads(text).get("type")
    except (ValueError, AttributeError):  # pragma: no cover - pydantic parsed it already
        return None


def _keys_of(message_type: str) -> str:
    fields = {
        "jog": '{"type": "jog", "vx": <m/s>, "vy": <m/s>, "vz": <m/s, optional>, '
        '"pitch_dps": <deg/s, optional>}',
        "stop": '{"type": "stop"}',
        "take_over": '{"type": "take_over"}',
        "release": '{"type": "release"}',
        **{t: f'{{"type": "{t}"}}' for t in MESSAGE_TYPES[4:8]},
        "joint_jog": '{"type": "joint_jog", "joint": <name>, "rate": <rad/s>}',
        "gripper": '{"type": "gripper", "action": "open" | "close"}',
    }
    return f"expected {fields.get(message_type, _EXAMPLE)}"


# ---------------------------------------------------------------------- server → client
def welcome(client: dict[str, Any], role: str, arm: dict[str, Any] | None = None) -> dict[str, Any]:
    """The first message on a socket: who you are, whether you drive, and (``arm``) the
    arm's kind, task coordinates and geometry, as ``GET /api/state``'s ``arm`` has them."""
    out = {
        "type": "welcome",
        "protocol": PROTOCOL_VERSION,
        "client": client,
        "role": role,
        "max_message_bytes": MAX_MESSAGE_BYTES,
        "state_hz": STATE_HZ,
    }
    if arm is not None:
        out["arm"] = arm
    return out


def role_changed(role: str, reason: str) -> dict[str, Any]:
    """Your role changed (``driver`` or ``viewer``), and why."""
    return {"type": "role", "role": role, "reason": reason}


def client_key(key: str) -> dict[str, Any]:
    """The key that proves an HTTP request comes from this socket (see
    :data:`CLIENT_KEY_HEADER`). Sent once, to this socket only."""
    return {"type": "client_key", "key": key, "header": CLIENT_KEY_HEADER}


def move_started(move: dict[str, Any], path: list[list[float]]) -> dict[str, Any]:
    """A move started: what it is (as in ``state``) and its planned path, m."""
    return {"type": "move", "move": move, "path": path}


def error(code: str, message: str, *, stopped: bool) -> dict[str, Any]:
    """A message was refused. ``code`` is one of ``invalid``, ``too_large``,
    ``rate_limited``, ``not_driver``, ``too_many_clients``, ``no_move`` (nothing to
    pause, resume or stop) and ``move_stopped`` (the driver went silent during a move);
    ``stopped`` says whether the arm was stopped because of it."""
    return {"type": "error", "code": code, "message": message, "stopped": stopped}


# ---------------------------------------------------------------------- HTTP bodies
class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class TargetRequest(_Body):
    """A tip position to preview or go to, m (``z`` for a spatial arm, and optionally
    the tool's pitch there), and the cruise speed (default and upper bound: the arm's
    ``workspace.max_tip_speed_mps``)."""

    x: float = Field(allow_inf_nan=False, description="target x, m")
    y: float = Field(allow_inf_nan=False, description="target y, m")
    z: float | None = Field(default=None, allow_inf_nan=False, description="target z, m")
    pitch_deg: float | None = Field(
        default=None, allow_inf_nan=False, description="the tool's pitch there, deg"
    )
    speed_mps: float | None = Field(
        default=None, gt=0.0, allow_inf_nan=False, description="cruise speed, m/s"
    )


class HomeRequest(_Body):
    """The move to the arm file's start pose; the cruise speed as for a target."""

    speed_mps: float | None = Field(
        default=None, gt=0.0, allow_inf_nan=False, description="cruise speed, m/s"
    )


class RegionRequest(_Body):
    """The reachable region of a wrist arm's plane at another pitch of its tool."""

    pitch_deg: float = Field(allow_inf_nan=False, description="the tool's pitch held, degrees")


class ProgramRequest(_Body):
    """A program's TOML text (at most :data:`MAX_PROGRAM_BYTES`) and the name its
    problems are reported under (a file name)."""

    text: str = Field(description="the program, TOML (its size is checked in bytes)")
    source: str = Field(
        default="program", min_length=1, max_length=MAX_NAME_CHARS, pattern=r"^[^\x00-\x1f]+$"
    )


class Keyframe(_Body):
    """A marked tip position, m (z on a spatial arm, and the tool's pitch on one with a
    wrist), with what to do there."""

    x: float = Field(allow_inf_nan=False, description="tip x, m")
    y: float = Field(allow_inf_nan=False, description="tip y, m")
    z: float | None = Field(default=None, allow_inf_nan=False, description="tip z, m (spatial)")
    pitch_deg: float | None = Field(
        default=None, allow_inf_nan=False, description="the tool's pitch there, deg (a wrist)"
    )
    gripper: Literal["open", "close"] | None = None
    wait_s: float | None = Field(default=None, ge=0.0, le=MAX_WAIT_S, allow_inf_nan=False)
    label: str | None = Field(default=None, max_length=MAX_NAME_CHARS)


class KeyframesRequest(_Body):
    """Keyframes (at most :data:`MAX_KEYFRAMES`) to write as a program."""

    keyframes: list[Keyframe] = Field(min_length=1, max_length=MAX_KEYFRAMES)
    name: str = Field(default="keyframes", min_length=1, max_length=MAX_NAME_CHARS)
    speed_mps: float | None = Field(default=None, gt=0.0, allow_inf_nan=False)


def parse_body(model: type[BodyT], data: bytes) -> BodyT:
    """Validate an HTTP request body.

    Raises:
        CommandError: saying which field is wrong and how (``keyframes.3.x: ...``).
    """
    try:
        return model.model_validate_json(data)
    except ValidationError as exc:
        raise CommandError(_explain_body(exc, model)) from None


def _explain_body(exc: ValidationError, model: type[BaseModel]) -> str:
    error = exc.errors(include_url=False)[0]
    kind = error["type"]
    fields = ", ".join(model.model_fields)
    if kind == "json_invalid":
        return f"the body is not JSON ({error['ctx']['error']}); send an object with {fields}"
    if kind in ("model_type", "model_attributes_type", "dict_type") and not error["loc"]:
        return f"the body must be a JSON object with {fields}"
    where = ".".join(str(part) for part in error["loc"])
    if kind == "extra_forbidden":
        return f"unknown key {where!r}; known: {fields}"
    if kind == "missing":
        return f"missing {where!r}"
    if kind in ("float_type", "finite_number", "float_parsing"):
        return f"{where} must be a finite number, got {_short(error.get('input'))}"
    if kind == "too_long":
        return f"{where}: too long: at most {error['ctx']['max_length']}"
    return f"{where}: {error['msg']}"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
