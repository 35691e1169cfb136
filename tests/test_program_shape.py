"""A program's shape is checked before any TOML parser sees it: deep nesting, long dotted
keys and huge numbers are refused with their line (the parsers recurse, grow quadratic
or raise without a line on them), in the library and in ``armjog run --check``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from armjog.moves.program import (
    MAX_KEY_PARTS,
    MAX_NESTING,
    MAX_NUMBER_DIGITS,
    ProgramError,
    parse_program,
    shape_problems,
)

ROOT = Path(__file__).resolve().parent.parent

DEEP = "[[step]]\nwait_s = 0.1\n\n[[step]]\nmove_to = " + "[" * 1000 + "]" * 1000 + "\n"
DEEP_TABLES = "[[step]]\nx = " + "{a = " * 1000 + "1" + "}" * 1000 + "\n"
HUGE_INT = "[program]\nname = 'x'\n[[step]]\nwait_s = " + "9" * 5000 + "\n"
DOTTED = "[[step]]\n" + "a" + ".a" * 32_700 + " = 1\n"
DOTTED_HEADER = "[" + ".".join(["t"] * 40) + "]\n[[step]]\nwait_s = 1\n"


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        (DEEP, 5, f"nested more than {MAX_NESTING} deep"),
        (DEEP_TABLES, 2, f"nested more than {MAX_NESTING} deep"),
        (HUGE_INT, 4, f"more than {MAX_NUMBER_DIGITS} digits"),
        (DOTTED, 2, f"more than {MAX_KEY_PARTS} parts"),
        (DOTTED_HEADER, 1, f"more than {MAX_KEY_PARTS} parts"),
    ],
    ids=["nested arrays", "nested tables", "huge integer", "dotted key", "dotted header"],
)
def test_costly_shapes_are_refused_with_their_line(text: str, line: int, words: str) -> None:
    with pytest.raises(ProgramError) as refused:
        parse_program(text, "p.toml")
    assert refused.value.line == line and words in str(refused.value)
    assert str(refused.value).startswith(f"p.toml:{line}: ")


@pytest.mark.parametrize(
    "text",
    [
        'name = "' + "[" * 100 + "9" * 500 + "." * 50 + '"\n',  # inside a string
        "name = '" + "{" * 100 + "'\n",  # a literal string
        'x = """\n' + "[" * 100 + "\n" + "a." * 50 + '\n"""\n',  # a multi-line string
        "# " + "[" * 100 + "9" * 500 + "\n",  # a comment
        "x = [[0.1, 0.2], [0.3, 0.4]]\ny = 0.000000000000000000012345\n",
        'arc = { via = [0.15, 0.05], to = [0.20, 0.10] }\n[a.b."c.d".e]\n',
    ],
)
def test_strings_comments_and_plain_programs_pass(text: str) -> None:
    assert shape_problems(text) == []


def test_every_example_passes() -> None:
    for path in sorted((ROOT / "examples").glob("*.toml")):
        assert shape_problems(path.read_text()) == [], path


def test_run_check_refuses_them_with_a_message_and_exit_2(tmp_path: Path) -> None:
    for name, text in (("deep", DEEP), ("huge", HUGE_INT)):
        program = tmp_path / f"{name}.program.toml"
        program.write_text(text)
        run = subprocess.run(
            [sys.executable, "-m", "armjog.cli.main", "run", str(program), "--check"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert run.returncode == 2, run.stderr
        assert "Traceback" not in run.stderr and len(run.stderr.splitlines()) == 1, run.stderr
        assert f"{program}:" in run.stderr
