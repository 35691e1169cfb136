"""Every example program plans (``armjog run --check``, through the real command line) on
every example arm its header names after ``Runs on:``."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = sorted((ROOT / "examples").glob("*.program.toml"))


def arms_named(program: Path) -> list[str]:
    """The arm files after ``Runs on:`` in the program's leading comment, up to the end
    of that sentence or paragraph."""
    header = []
    for line in program.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        header.append(line.lstrip("#").strip())
    text = "\n".join(header)
    start = text.find("Runs on:")
    assert start >= 0, f"{program.name}: its header does not say which arms it runs on"
    sentence = re.split(r"\.(?:\s|$)|\n\n", text[start:], maxsplit=1)[0]
    return re.findall(r"examples/[\w.-]+\.toml", sentence)


CASES = [(p, arm) for p in PROGRAMS for arm in arms_named(p)]


def test_every_program_names_arms_that_exist() -> None:
    assert PROGRAMS
    for program in PROGRAMS:
        arms = arms_named(program)
        assert arms, f"{program.name} names no example arm"
        for arm in arms:
            assert (ROOT / arm).is_file(), f"{program.name} names {arm}, which does not exist"


@pytest.mark.parametrize(
    ("program", "arm"), CASES, ids=[f"{p.name.split('.')[0]}-{Path(a).stem}" for p, a in CASES]
)
def test_the_program_plans_on_the_arm(program: Path, arm: str) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "armjog.cli.main", "run", str(program), "--config", arm, "--check"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "nothing moved" in run.stdout
