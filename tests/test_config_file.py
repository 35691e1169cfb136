"""Reading an arm file: check-config reads it once (the backend checks of a file whose
arm part has problems use the same parsed TOML), and a file that is not UTF-8 is named
as such."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from armjog.cli import config_cmd
from armjog.config import load_config
from armjog.errors import ConfigError
from peers.configs import BUS_JOINTS, write_config


def test_check_config_reads_the_file_once(tmp_path, monkeypatch, capsys):
    """An arm problem (l1) and a backend problem (no port) in one run, from one read."""
    path = write_config(tmp_path, BUS_JOINTS, 'kind = "feetech"')
    path.write_text(path.read_text().replace("l1 = 0.20", "l1 = -0.20"))
    reads: list[Path] = []
    real = Path.read_text

    def counted(self: Path, *args, **kwargs) -> str:
        if self == path:
            reads.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "read_text", counted)
    assert config_cmd.run(argparse.Namespace(file=str(path))) == 1
    out = capsys.readouterr().out
    assert "arm.l1: must be positive" in out and "backend.port: missing" in out
    assert len(reads) == 1


def test_a_file_that_is_not_utf8_is_named(tmp_path, capsys):
    path = tmp_path / "arm.toml"
    path.write_bytes(b"[arm]\nl1 = 0.2 # \xe9paule\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    ((key, message),) = info.value.problems
    assert key == "file" and "is not UTF-8 text (byte 17); save it as UTF-8" in message
    assert config_cmd.run(argparse.Namespace(file=str(path))) == 1
    assert "file: " in capsys.readouterr().out
