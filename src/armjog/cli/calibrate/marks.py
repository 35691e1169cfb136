"""What the marks of one joint make of its calibration keys (no I/O, no hardware)."""

from __future__ import annotations

from typing import Any

from armjog.backends.calibration import DEFAULT_TICKS_PER_REV, DEFAULT_US_PER_DEG

#: Two marks closer than this (motor units) are the same position.
SAME_POSITION_UNITS = 1.0
#: A bus servo's marks giving ticks per degree this far off its encoder's are refused.
TICKS_PER_DEG_REFUSED = (0.5, 2.0)
#: ... and this far off are written with a note to check them.
TICKS_PER_DEG_NOTED = (0.9, 1.1)


def unit_keys(units: str) -> tuple[str, str, str]:
    """The range and zero keys for ``"us"`` or ``"ticks"``."""
    if units == "us":
        return "pulse_min_us", "pulse_max_us", "pulse_zero_us"
    return "raw_min", "raw_max", "raw_zero"


class JointMarks:
    """The marks made on one joint, and the calibration keys they give.

    Args:
        name: The joint.
        units: ``"us"`` (hobby servo) or ``"ticks"`` (bus servo).
        hardware: The joint's keys in the arm file now.
    """

    def __init__(self, name: str, units: str, hardware: dict[str, Any]) -> None:
        self.name = name
        self.units = units
        self.hardware = hardware
        self.low: float | None = None
        self.high: float | None = None
        self.angles: list[tuple[float, float]] = []  # (units, motor angle in deg)
        #: Set by the direction check: the file's direction was wrong.
        self.direction: int | None = None

    @property
    def units_per_deg(self) -> float:
        if self.units == "us":
            return float(self.hardware.get("us_per_deg", DEFAULT_US_PER_DEG))
        return float(self.hardware.get("ticks_per_rev", DEFAULT_TICKS_PER_REV)) / 360.0

    @property
    def any(self) -> bool:
        """Whether anything was marked or found."""
        return bool(self.low is not None or self.high is not None or self.angles or self.direction)

    def mark_angle(self, position: float, deg: float) -> str:
        """Add an ``at DEG`` mark; ValueError if it cannot be right (the same position
        as another mark with another angle). Returns what to tell the user."""
        word = "µs" if self.units == "us" else "ticks"
        for u, d in self.angles:
            if abs(u - position) < SAME_POSITION_UNITS and d != deg:
                raise ValueError(
                    f"{position:g} {word} is where you marked {d:g} deg: two angles at the "
                    "same position say nothing of the scale or direction. Move the joint to "
                    "the other angle first ('g', '+'/'-' or 'free'), then mark it"
                )
        self.angles = [(u, d) for u, d in self.angles if d != deg]  # a new mark replaces
        self.angles.append((position, deg))
        return f"marked {deg:g} deg at {position:g} {word}"

    def keys(self) -> tuple[dict[str, Any], list[str]]:
        """The new keys and notes; raises ValueError if the marks do not make sense."""
        pwm = self.units == "us"
        lo_key, hi_key, zero_key = unit_keys(self.units)
        out: dict[str, Any] = {}
        notes: list[str] = []

        def fmt(v: float) -> float | int:
            return round(v, 1) if pwm else round(v)

        if (self.low is None) != (self.high is None):
            raise ValueError("mark both limits ('low' and 'high'), or neither")
        if self.low is not None and self.high is not None:
            lo, hi = sorted((self.low, self.high))
            if hi - lo < 1:
                raise ValueError(f"the limits are the same ({lo:g}); move between marks")
            out[lo_key], out[hi_key] = fmt(lo), fmt(hi)
        direction = self.direction or int(self.hardware.get("direction", 1))
        k = self.units_per_deg
        if self.direction is not None:
            out["direction"] = self.direction
        if len(self.angles) >= 2:
            us = [u for u, _ in self.angles]
            ds = [d for _, d in self.angles]
            mu, md = sum(us) / len(us), sum(ds) / len(ds)
            var_d = sum((d - md) ** 2 for d in ds)
            if var_d < 1e-6:
                raise ValueError("mark two different angles")
            if max(us) - min(us) < SAME_POSITION_UNITS:
                raise ValueError("the angle marks are all at the same position; move between them")
            slope = sum((u - mu) * (d - md) for u, d in self.angles) / var_d
            marked = 1 if slope > 0 else -1
            if self.direction is not None and marked != self.direction:
                raise ValueError(
                    f"the 'at' marks give direction {marked:+d}, the check gave "
                    f"{self.direction:+d}: mark the angles again"
                )
            direction = marked
            ratio = abs(slope) / k
            if pwm:
                k = abs(slope)
                out["us_per_deg"] = round(k, 4)
            elif not TICKS_PER_DEG_REFUSED[0] < ratio < TICKS_PER_DEG_REFUSED[1]:
                raise ValueError(
                    f"the 'at' marks give {abs(slope):.3f} ticks/deg, but the servo has "
                    f"{k:.3f}: an angle was measured or typed wrong; mark them again"
                )
            elif not TICKS_PER_DEG_NOTED[0] < ratio < TICKS_PER_DEG_NOTED[1]:
                notes.append(
                    f"CHECK {self.name}: the marks give {abs(slope):.3f} ticks/deg, the servo has "
                    f"{k:.3f}; were the angles measured right?"
                )
            out["direction"] = direction
        elif self.direction is not None and not self.angles:
            raise ValueError(
                "the direction was turned round, so the zero must be marked again: "
                "'at DEG' at an angle you know"
            )
        if self.angles:
            zero = sum(u - direction * k * d for u, d in self.angles) / len(self.angles)
            out[zero_key] = fmt(zero)
        return out, notes
