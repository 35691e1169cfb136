"""The README's worked example and the docstring examples run, and print what they say."""

from __future__ import annotations

import contextlib
import doctest
import io
import re
import shlex
import subprocess
import sys
import sysconfig
from pathlib import Path

import armjog.core.kinematics

README = Path(__file__).resolve().parents[1] / "README.md"


def core_example() -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index("<!-- section: core-example -->")
    return text[start : text.index("<!-- end section: core-example -->", start)]


def test_readme_python_example_prints_its_comments() -> None:
    """Each ``# ...`` line right after a print in the Python block is its output."""
    block = re.search(r"```python\n(.*?)```", core_example(), re.S)
    assert block is not None
    code = block.group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    expected = [line[2:] for line in code.splitlines() if line.startswith("# ")]
    assert out.getvalue().splitlines() == expected


def test_readme_command_example_prints_what_it_shows() -> None:
    block = re.search(r"```sh\n\$ (.*?)\n(.*?)```", core_example(), re.S)
    assert block is not None
    command, shown = block.group(1), block.group(2)
    args = shlex.split(command)
    assert args[0] == "armjog"
    exe = str(Path(sysconfig.get_path("scripts")) / "armjog")
    p = subprocess.run([exe, *args[1:]], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout == shown


def test_docstring_examples() -> None:
    result = doctest.testmod(armjog.core.kinematics, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0


def test_core_sections_exist_and_name_no_local_paths() -> None:
    """The core's README sections: the maths with the figure, the speed figures."""
    text = README.read_text(encoding="utf-8")
    sections = []
    for name in ("core-example", "core-maths", "core-speed"):
        start = text.index(f"<!-- section: {name} -->")
        sections.append(text[start : text.index(f"<!-- end section: {name} -->", start)])
    assert "](docs/arm.png)" in sections[1]
    assert (README.parent / "docs" / "arm.png").is_file()
    checkout_parent = str(README.resolve().parent.parent)  # where this clone lives
    for section in sections:
        assert checkout_parent not in section and sys.prefix not in section
