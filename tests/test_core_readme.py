"""The worked example (docs/getting-started.md) and the docstring examples run, and print
what they say; the core's pages are there."""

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

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = {
    "core-example": "getting-started.md",
    "core-maths": "maths.md",
    "core-speed": "performance.md",
}


def section(name: str) -> str:
    text = (DOCS / PAGES[name]).read_text(encoding="utf-8")
    start = text.index(f"<!-- section: {name} -->")
    return text[start : text.index(f"<!-- end section: {name} -->", start)]


def core_example() -> str:
    return section("core-example")


def test_worked_python_example_prints_its_comments() -> None:
    """Each ``# ...`` line right after a print in the Python block is its output."""
    block = re.search(r"```python\n(.*?)```", core_example(), re.S)
    assert block is not None
    code = block.group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "getting-started.md", "exec"), {})
    expected = [line[2:] for line in code.splitlines() if line.startswith("# ")]
    assert out.getvalue().splitlines() == expected


def test_worked_command_example_prints_what_it_shows() -> None:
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
    """The core's pages: the maths with the figure, the speed figures."""
    sections = [section(name) for name in PAGES]
    assert "](arm.png)" in sections[1]
    assert (DOCS / "arm.png").is_file()
    checkout_parent = str(DOCS.resolve().parent.parent)  # where this clone lives
    for text in sections:
        assert checkout_parent not in text and sys.prefix not in text
