"""A TOML syntax error names its line; for an array missing its ']', which tomllib
finds only at the next key, lines later, the message also says where it opened."""

from __future__ import annotations

from pathlib import Path

import pytest

from armjog.config import load_config
from armjog.errors import ConfigError

EXAMPLES = Path(__file__).parents[1] / "examples"


def toml_problem(tmp_path: Path, text: str) -> str:
    path = tmp_path / "arm.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    ((key, message),) = info.value.problems
    assert key == "toml"
    return message


def test_an_unclosed_array_says_where_it_opened(tmp_path):
    text = "[arm]\nl1 = 0.2\nsizes = [1, 2,\n  3\n\n[joints.alpha]\nmin_deg = 0.0\n"
    message = toml_problem(tmp_path, text)
    assert "Unclosed array (at line 6, column 1)" in message  # tomllib's place
    assert "the array opened at line 3, column 9 has no closing ']'" in message


def test_after_a_trailing_comma_and_comments_too(tmp_path):
    """tomllib says "Invalid value" here; strings and comments holding brackets and a
    nested array's own brackets do not count."""
    text = 'xs = [\n  ["a]", \'b[\'],  # ] [\n  """c\n]""",\n# the end ]\n\n[t]\nk = 1\n'
    message = toml_problem(tmp_path, text)
    assert "Invalid value (at line 7, column 2)" in message
    assert "the array opened at line 1, column 6 has no closing ']'" in message


@pytest.mark.parametrize(
    "text",
    [
        "xs = [\n  1,\n  nope,\n]\n",  # a bad value in a closed array
        "[arm\nl1 = 0.2\n",  # a broken table header
        "a = [1, 2 b = 3]\n",  # on one line: tomllib's place is the place
    ],
)
def test_other_errors_name_no_array(tmp_path, text):
    message = toml_problem(tmp_path, text)
    assert "not valid TOML" in message and "line" in message
    assert "array opened" not in message
