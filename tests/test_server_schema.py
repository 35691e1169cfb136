"""The WebSocket message schema: what is accepted, and what the errors say."""

from __future__ import annotations

import json

import pytest

from armjog.errors import CommandError
from armjog.server import schema
from armjog.server.schema import (
    JogMessage,
    ReleaseMessage,
    StopMessage,
    TakeOverMessage,
    parse_client_message,
)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('{"type": "jog", "vx": 0.05, "vy": -0.01}', JogMessage(type="jog", vx=0.05, vy=-0.01)),
        ('{"type": "jog", "vx": 0, "vy": 1}', JogMessage(type="jog", vx=0.0, vy=1.0)),
        ('{"type": "stop"}', StopMessage(type="stop")),
        ('{"type": "take_over"}', TakeOverMessage(type="take_over")),
        ('{"type": "release"}', ReleaseMessage(type="release")),
    ],
)
def test_valid_messages_parse(text: str, expected: object) -> None:
    assert parse_client_message(text) == expected


def test_jog_numbers_are_floats() -> None:
    message = parse_client_message('{"type": "jog", "vx": 1, "vy": 2}')
    assert isinstance(message, JogMessage)
    assert type(message.vx) is float and type(message.vy) is float


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("nope", r"not JSON .*send e\.g\."),
        ("[1, 2]", r"must be a JSON object"),
        ('"jog"', r"must be a JSON object"),
        ('{"vx": 0.1}', r'needs a "type": one of jog, stop, take_over, release'),
        ('{"type": "fly"}', r"unknown message type 'fly'; known types: jog, stop"),
        (
            '{"type": "stop", "now": true}',
            r"stop: unknown key 'now'; expected \{\"type\": \"stop\"\}",
        ),
        ('{"type": "jog", "vx": 0.1}', r"jog: missing 'vy'; expected .*vx.*vy"),
        (
            '{"type": "jog", "vx": true, "vy": 0}',
            r"jog: vx must be a finite number in m/s, got True",
        ),
        (
            '{"type": "jog", "vx": "0.1", "vy": 0}',
            r"jog: vx must be a finite number in m/s, got '0.1'",
        ),
        ('{"type": "jog", "vx": null, "vy": 0}', r"jog: vx must be a finite number"),
        ('{"type": "jog", "vx": 0, "vy": NaN}', r"jog: vy must be a finite number"),
        ('{"type": "jog", "vx": 1e999, "vy": 0}', r"jog: vx must be a finite number"),
        ('{"type": "jog", "vx": [1], "vy": 0}', r"jog: vx must be a finite number"),
    ],
)
def test_invalid_messages_say_what_is_wrong(text: str, match: str) -> None:
    with pytest.raises(CommandError, match=match):
        parse_client_message(text)


def test_command_error_is_a_value_error() -> None:
    with pytest.raises(ValueError):
        parse_client_message("{}")


def test_server_messages_are_json() -> None:
    for message in (
        schema.welcome({"id": 1, "label": "x"}, "driver"),
        schema.role_changed("viewer", "someone took over"),
        schema.error("invalid", "bad", stopped=True),
    ):
        assert json.loads(json.dumps(message))["type"] in ("welcome", "role", "error")
    assert schema.welcome({"id": 1}, "viewer")["max_message_bytes"] == schema.MAX_MESSAGE_BYTES


def test_a_jog_message_fits_the_size_limit_many_times_over() -> None:
    text = json.dumps({"type": "jog", "vx": -0.123456789012345678, "vy": 1.0e-300})
    assert len(text.encode()) * 10 < schema.MAX_MESSAGE_BYTES


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('{"type": "jog", "vx": 0.1, "vy": 0, "vx": 5}', "the key 'vx' is given twice"),
        ('{"type": "stop", "type": "stop"}', "the key 'type' is given twice"),
        ('{"type": "jog", "type": "stop", "vx": 0, "vy": 0}', "given twice"),
    ],
)
def test_a_key_given_twice_is_refused(text: str, match: str) -> None:
    with pytest.raises(CommandError, match=match):
        parse_client_message(text)


@pytest.mark.parametrize("value", ["1.4e308", "-11", "10.000001", "1" + "0" * 300])
def test_a_jog_beyond_any_arm_is_refused(value: str) -> None:
    text = f'{{"type": "jog", "vx": 0.0, "vy": {value}}}'
    with pytest.raises(CommandError, match=r"jog: vy must be within -10 to 10 m/s") as refused:
        parse_client_message(text)
    assert len(str(refused.value)) < 160  # the value is shortened, not echoed whole
    assert parse_client_message('{"type": "jog", "vx": -10, "vy": 10}') == JogMessage(
        type="jog", vx=-10.0, vy=10.0
    )
