"""Every code example in the documentation (docs/ and the README) runs, and shows what it
prints.

A block's language says what it is: ``python`` is run and each ``# ...`` line right after
a print is its output; ``sh`` is a session, ``$ command`` lines run in a scratch folder
with the installed ``armjog`` first on PATH, the lines after each are its output
(``$ cat FILE`` shows a file the session uses: it writes it); ``toml`` is a program or an
arm file, planned with ``armjog run --check`` or checked with ``armjog check-config``;
``text`` is not an example (usage, formulas, output). An ``sh`` block without prompts is
run elsewhere and is marked: ``<!-- command: NAME -->`` (the README's two commands, run
as written by .ci/run) or ``<!-- example: NAME -->`` (checked here against where it
comes from).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import pytest

from armjog.cli.main import build_parser
from armjog.config import DEFAULT_CONFIG_TOML

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted(p for p in (ROOT / "docs").rglob("*.md") if "hooks" not in p.parts)
SCRIPTS = Path(sysconfig.get_path("scripts"))
DESK_ARM = DEFAULT_CONFIG_TOML.read_text(encoding="utf-8")
FENCE = re.compile(
    r"^(?:<!-- (command|example): ([a-z0-9-]+) -->\n)?```(\w*)\n(.*?)^```", re.M | re.S
)


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    language: str
    code: str
    mark: str | None  # "command: NAME" or "example: NAME"

    def __str__(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    text = page.read_text(encoding="utf-8")
    return [
        Block(
            page,
            text.count("\n", 0, m.start(3) if m.group(1) else m.start()) + 1,
            m.group(3),
            m.group(4),
            f"{m.group(1)}: {m.group(2)}" if m.group(1) else None,
        )
        for m in FENCE.finditer(text)
    ]


ALL = [b for page in [*PAGES, ROOT / "README.md"] for b in blocks(page)]
EXAMPLES = [b for b in ALL if b.language != "text"]


def test_the_pages_have_examples_and_every_block_says_what_it_is() -> None:
    assert len(EXAMPLES) >= 8
    for block in ALL:
        assert block.language in ("python", "sh", "toml", "text"), (
            f"{block}: a code block needs a language: python, sh or toml (run by the tests) "
            "or text (not an example)"
        )


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{SCRIPTS}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    return env


def run_python(block: Block, cwd: Path) -> None:
    out = io.StringIO()
    here = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(block.code, str(block), "exec"), {})
    finally:
        os.chdir(here)
    expected = [line[2:] for line in block.code.splitlines() if line.startswith("# ")]
    assert out.getvalue().splitlines() == expected, block


def run_session(block: Block, cwd: Path) -> None:
    steps: list[tuple[str, list[str]]] = []
    for line in block.code.splitlines():
        if line.startswith("$ "):
            steps.append((line[2:], []))
        else:
            assert steps, f"{block}: an sh example starts with a $ command"
            steps[-1][1].append(line)
    for command, shown in steps:
        cat = re.fullmatch(r"cat (\S+)", command)
        if cat:
            (cwd / cat.group(1)).write_text("".join(s + "\n" for s in shown), encoding="utf-8")
            continue
        done = subprocess.run(
            ["bash", "-c", command],
            cwd=cwd,
            env=_env(),
            capture_output=True,
            text=True,
            timeout=120,
        )
        if not shown:
            assert done.returncode == 0, f"{block}: {command}: {done.stderr}"
        assert (done.stdout + done.stderr).splitlines() == shown, f"{block}: {command}"


def run_toml(block: Block, cwd: Path) -> None:
    """A program is planned; an arm file checked, and a part of one (no ``[arm]``) checked
    added to the built-in desk arm."""
    path = cwd / "example.toml"
    is_program = re.search(r"^\[\[step\]\]|^\[program\]", block.code, re.M)
    whole = is_program or re.search(r"^\[arm\]", block.code, re.M)
    path.write_text(block.code if whole else DESK_ARM + "\n" + block.code, encoding="utf-8")
    args = ["run", str(path), "--check"] if is_program else ["check-config", str(path)]
    done = subprocess.run(
        [str(SCRIPTS / "armjog"), *args], cwd=cwd, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, f"{block}: {done.stdout}{done.stderr}"


def _readme_command(name: str) -> str:
    (block,) = [b for b in blocks(ROOT / "README.md") if b.mark == f"command: {name}"]
    return block.code


def _sim_help() -> str:
    parser = build_parser()
    (sim,) = [a for a in parser._actions if a.dest == "command"]
    return sim.choices["sim"].format_help()  # type: ignore[attr-defined]


def run_marked(block: Block) -> None:
    kind, name = (block.mark or "").split(": ") if block.mark else ("", "")
    if kind == "command":
        # Run as written by .ci/run from the README; a copy elsewhere must be the same.
        assert block.code == _readme_command(name), f"{block} differs from the README's"
    elif kind == "example" and name == "sim-help-tls":
        # `armjog sim --help` prints these commands; tests/test_server_cli.py runs them.
        help_text = " ".join(_sim_help().split())
        for command in block.code.replace("\\\n", " ").splitlines():
            assert " ".join(command.split()) in help_text, f"{block}: {command}"
    else:
        pytest.fail(
            f"{block}: an sh block without $ prompts must be marked (<!-- command: NAME --> "
            "or <!-- example: NAME -->), or be a text block"
        )


@pytest.mark.parametrize("block", EXAMPLES, ids=str)
def test_example_runs(block: Block, tmp_path: Path) -> None:
    if block.language == "python":
        run_python(block, tmp_path)
    elif block.language == "toml":
        run_toml(block, tmp_path)
    elif block.code.startswith("$ "):
        run_session(block, tmp_path)
    else:
        run_marked(block)


def test_the_readme_stays_one_screen_and_links_into_the_site() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) < 150
    links = re.findall(r"\]\((docs/[^)#]+)", text)
    assert links
    for link in links:
        assert (ROOT / link).exists(), link


def test_every_limit_file_is_named_in_the_readme_and_the_jog_loop_page() -> None:
    """A newcomer finds each limit by its file name: the README's controller section
    names every file in ``src/armjog/control/limits/`` (but the shared ``limit.py``), and
    the jog loop page's table gives each one's config key."""
    limits = ROOT / "src" / "armjog" / "control" / "limits"
    names = sorted(p.stem for p in limits.glob("*.py") if p.stem not in ("__init__", "limit"))
    assert len(names) >= 9
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    page = (ROOT / "docs" / "jog-loop.md").read_text(encoding="utf-8")
    assert [n for n in names if f"`{n}`" not in readme] == []
    assert [n for n in names if f"`{n}.py`" not in page] == []
