"""The last pulse widths sent to hobby servos, kept in a small JSON file between runs.

Hobby servos cannot report where they are, so the first pulse after a start moves them
at their own full speed from wherever they are. If armjog knows what it sent last, and
nobody moved the arm since, it can start from there and ramp slowly instead. The file is
written atomically (write, then rename) on stop, close, and at most once a second while
moving; each entry names the pin or channel so a rewired arm is not trusted. Pulses are
kept in whole µs, as they are sent.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping
from pathlib import Path

#: How often the file is rewritten while the arm moves, s.
SAVE_INTERVAL_S = 1.0


class PoseStateFile:
    """Last sent motor units per joint.

    Args:
        path: The JSON file.
        addresses: ``{joint: "pin 9"}`` or ``{joint: "channel 0"}``; an entry is only
            trusted if its address still matches.
    """

    def __init__(self, path: Path, addresses: Mapping[str, str]) -> None:
        self.path = Path(path)
        self.addresses = dict(addresses)
        self._last_save = -math.inf
        self._last_saved: dict[str, float] | None = None

    def load(self) -> dict[str, float]:
        """Units per joint from the file; joints missing, rewired or unreadable are left out."""
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            joints = data["joints"]
        except (OSError, ValueError, KeyError, TypeError):
            return {}
        out: dict[str, float] = {}
        for name, address in self.addresses.items():
            entry = joints.get(name) if isinstance(joints, dict) else None
            if not isinstance(entry, dict) or entry.get("address") != address:
                continue
            value = entry.get("units")
            if isinstance(value, (int, float)) and math.isfinite(value):
                out[name] = float(value)
        return out

    def save(self, units: Mapping[str, float], *, force: bool = False) -> None:
        """Write the units (at most once per :data:`SAVE_INTERVAL_S` unless ``force``).

        Failing to write is not an error of the arm: it is ignored, and the next start
        simply does not know the pose.
        """
        now = time.monotonic()
        snapshot = {k: float(v) for k, v in units.items()}
        if snapshot == self._last_saved or (not force and now - self._last_save < SAVE_INTERVAL_S):
            return
        data = {
            "about": "armjog: last pulses sent to hobby servos; delete to forget",
            "joints": {
                name: {"address": self.addresses.get(name, ""), "units": round(value)}
                for name, value in snapshot.items()
            },
        }
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            tmp.write_text(json.dumps(data, indent=1), encoding="utf-8")
            os.replace(tmp, self.path)
        except OSError:
            return
        self._last_save = now
        self._last_saved = snapshot
