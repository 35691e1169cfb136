"""Every picture command writes a real, non-trivial image, without a display."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
ARMJOG = [sys.executable, "-m", "armjog.cli.main"]
SQUARE = ROOT / "examples" / "square.program.toml"


def _armjog(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND")}
    return subprocess.run(
        [*ARMJOG, *args], cwd=cwd, capture_output=True, text=True, timeout=120, env=env
    )


def _check_image(path: Path, min_size: tuple[int, int] = (300, 200)) -> None:
    assert path.stat().st_size > 5_000
    with Image.open(path) as im:
        assert im.size[0] >= min_size[0] and im.size[1] >= min_size[1]
        pixels = np.asarray(im.convert("RGB"), dtype=float)
    # Not blank: many distinct colours, and real variation.
    assert pixels.std() > 20.0
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50


@pytest.fixture(scope="module")
def telemetry(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("plot")
    commands = d / "jog.jsonl"
    lines = [
        {"t": 0.0, "vx": -0.05, "vy": -0.02},
        {"t": 1.5, "vx": 0.0, "vy": 0.05},
        {"t": 2.5, "stop": True},
    ]
    commands.write_text("".join(json.dumps(c) + "\n" for c in lines))
    run = _armjog(
        "drive", "--clock", "sim", "--commands", str(commands), "--log", "log.jsonl", cwd=d
    )
    assert run.returncode == 0, run.stderr
    return d / "log.jsonl"


def test_plot_workspace(tmp_path: Path) -> None:
    run = _armjog("plot", "workspace", "--resolution", "200", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    _check_image(tmp_path / "workspace.png")


def test_plot_log(telemetry: Path, tmp_path: Path) -> None:
    run = _armjog("plot", "log", str(telemetry), "-o", "log.png", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    _check_image(tmp_path / "log.png", (800, 400))


def test_plot_program_as_png_and_svg(tmp_path: Path) -> None:
    run = _armjog("plot", "program", str(SQUARE), "-o", "square.svg", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    svg = (tmp_path / "square.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg and len(svg) > 20_000
    from armjog.config import default_config
    from armjog.moves.program import load_program, plan_program
    from armjog.plot import plot_program

    config = default_config()
    plot_program(plan_program(load_program(SQUARE), config), config, tmp_path / "square.png")
    _check_image(tmp_path / "square.png")


def test_animate(telemetry: Path, tmp_path: Path) -> None:
    run = _armjog("animate", str(telemetry), "-o", "out.gif", "--fps", "10", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    with Image.open(tmp_path / "out.gif") as im:
        assert im.format == "GIF" and im.n_frames >= 20
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"), dtype=float)
    assert first.std() > 20.0
    assert np.abs(first - last).sum() > 1000.0  # the arm moved


def test_bad_output_names_and_inputs_are_explained(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from armjog.cli.main import main

    assert main(["plot", "workspace", "-o", str(tmp_path / "ws.jpg")]) == 2
    assert "must end in .png or .svg" in capsys.readouterr().err
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0}\n')
    assert main(["animate", str(bad)]) == 2
    assert "bad.jsonl:1: key 'alpha' must be a finite number" in capsys.readouterr().err


def test_missing_matplotlib_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    from armjog.errors import MissingExtraError
    from armjog.plot import _mpl

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(
        MissingExtraError, match=r"armjog\[plot\]\); install it with: .*pip install "
    ):
        _mpl.pyplot()


def test_matplotlib_is_imported_only_when_drawing() -> None:
    code = (
        "import sys, armjog.plot, armjog.moves, armjog.cli.main; print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
