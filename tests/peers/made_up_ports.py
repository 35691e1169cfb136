"""Made-up USB serial devices in pyserial's port listing (``serial.tools.list_ports``):
a mock, since no USB device can be plugged in here. The entries are pyserial's own
``ListPortInfo`` records, read from a JSON file on every listing, so a test can "replug"
a device at another path while a subprocess runs: ``[{"device": "/dev/pts/3",
"vid": 9025, "pid": 67, "serial_number": "...", "description": "...",
"manufacturer": "..."}]``. :func:`install` makes ``comports()`` return them;
:mod:`peers.patient_cli` installs them when ``ARMJOG_TEST_PORTS`` names the file."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

ENV = "ARMJOG_TEST_PORTS"


def write(path: Path, devices: list[dict[str, Any]]) -> None:
    """Replace the listing (atomically: a reader sees the old one or the new one)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(devices), encoding="utf-8")
    os.replace(tmp, path)


def install(path: Path) -> None:
    from serial.tools import list_ports, list_ports_common, list_ports_linux

    def comports(include_links: bool = False) -> list[Any]:
        out = []
        for entry in json.loads(path.read_text(encoding="utf-8")):
            info = list_ports_common.ListPortInfo(entry["device"], skip_link_detection=True)
            for key in ("vid", "pid", "serial_number", "description", "manufacturer"):
                if key in entry:
                    setattr(info, key, entry[key])
            info.hwid = info.usb_info() if info.vid is not None else "n/a"
            out.append(info)
        return out

    list_ports.comports = comports
    list_ports_linux.comports = comports
