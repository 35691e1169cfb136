r"""Calibration: model joint angles (rad) ↔ motor units (pulse µs or raw encoder ticks).

Pure functions and frozen data, no I/O. Every hardware backend converts through a
:class:`Calibration`; ``armjog calibrate`` writes its keys; ``armjog check-config``
reports their problems through :func:`read_calibration`.

The map, per motor ``i`` (a joint of the config), with the model angles ``q`` in rad::

    m_i = q_i + Σ_j c_ij q_j                      motor angle, rad (the joint it turns)
    u_i = zero_i + direction_i · k_i · m_i        motor units (µs or ticks)
    u_i ← clip(u_i, lower_i, upper_i)             never outside the calibrated range

The calibrated range is a limit the jog limits must respect, not one the jog finds out
about: ``armjog check-config`` checks that the jog limits keep every motor in its range
(:func:`limit_problems`, :func:`coupled_limit_problems`), and a backend is not built on
a calibration whose uncoupled joints' jog limits reach past it (:func:`read_calibration`,
:attr:`Calibration.jog_limit_problems`). A clamp is then only rounding at a limit; as the
last line of defence, a motor asked for more than :data:`MAX_CLAMP_RAD` (1°) beyond its
range is not sent at all (:func:`check_overshoot`), since the arm would leave the model.

``c_ij`` is the linkage coupling (zero for most joints). A parallel-linkage desk arm whose
beta motor sits at the base turns link 2's *absolute* angle; a serial arm's elbow motor
turns the angle *between* the links, β_abs − α. The inverse is
``q = (I + C)⁻¹ m`` with ``m_i = (u_i − zero_i) / (direction_i · k_i)``.

Keys in a ``[joints.NAME]`` table (besides the jog limits ``min_deg`` … ``max_accel_dps2``):

============== ========================= =====================================================
key            backends                  meaning
============== ========================= =====================================================
pin            firmata                   Arduino pin of the servo's signal wire
channel        pca9685                   PCA9685 output 0..15
id             feetech, dynamixel        servo id on the bus
pulse_min_us   firmata, pca9685          calibrated range: smallest pulse ever sent, µs
pulse_max_us   firmata, pca9685          calibrated range: largest pulse ever sent, µs
pulse_zero_us  firmata, pca9685          pulse at motor angle 0 (may lie outside the range)
us_per_deg     firmata, pca9685          pulse change per degree, µs/deg (default 2000/180)
raw_min        feetech, dynamixel        calibrated range: smallest goal ever sent, ticks
raw_max        feetech, dynamixel        calibrated range: largest goal ever sent, ticks
raw_zero       feetech, dynamixel        ticks at motor angle 0 (may lie outside the range)
ticks_per_rev  feetech, dynamixel        encoder ticks per turn (default 4096)
direction      all                       +1 if units grow with the angle, −1 if they fall
motor_angle    all (the pair's beta joint) ``"absolute"``: the motor turns link 2's angle
                                         from the horizontal; ``"relative"``: the angle
                                         between link 2 and link 1. Default: the config's
                                         ``elbow``.
coupling       all                       general linkage: ``{alpha = -1.0}`` means
                                         m = q + (−1)·α. Do not combine with motor_angle.
============== ========================= =====================================================

The pair's joints are ``alpha`` and ``beta`` on a planar arm, and the joints
``[arm.roles]`` names alpha and beta on a cylindrical one (:func:`pair_joints`).

Angles in the file are degrees; this module works in radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

import numpy as np

from armjog.errors import InputError

Units = Literal["us", "ticks"]

#: Default pulse change per degree of a hobby servo: 1000..2000 µs span 90°, or 500..2500
#: µs span 180°, both 11.11 µs/deg.
DEFAULT_US_PER_DEG = 2000.0 / 180.0
#: Encoder ticks per turn of the Feetech STS3215 and Dynamixel X series.
DEFAULT_TICKS_PER_REV = 4096

#: Calibration keys for each kind of motor unit, with their meaning (for hints).
PWM_KEYS = {
    "pulse_min_us": "smallest pulse ever sent, µs",
    "pulse_max_us": "largest pulse ever sent, µs",
    "pulse_zero_us": "pulse at motor angle 0 deg, µs",
    "us_per_deg": "pulse change per degree, µs/deg",
}
BUS_KEYS = {
    "raw_min": "smallest goal ever sent, ticks",
    "raw_max": "largest goal ever sent, ticks",
    "raw_zero": "ticks at motor angle 0 deg",
    "ticks_per_rev": "encoder ticks per turn",
}
#: What an optional joint key is when the joint does not give it.
JOINT_KEY_DEFAULTS: dict[str, Any] = {
    "us_per_deg": round(DEFAULT_US_PER_DEG, 4),
    "ticks_per_rev": DEFAULT_TICKS_PER_REV,
    "direction": 1,
}
#: What the other joint keys mean when not given.
JOINT_KEY_NOT_GIVEN = {
    **{
        k: "required (armjog calibrate finds it)"
        for k in ("pulse_min_us", "pulse_max_us", "pulse_zero_us", "raw_min", "raw_max", "raw_zero")
    },
    "motor_angle": "the arm's elbow convention (no coupling)",
    "coupling": "none",
}
COMMON_KEYS = {
    "direction": "1 or -1",
    "motor_angle": '"absolute" or "relative" (the pair\'s beta joint only)',
    "coupling": "inline table {joint = factor}",
}


@dataclass(frozen=True)
class JointCalibration:
    """One motor's map from its motor angle to motor units.

    Attributes:
        name: Joint name, as in the config.
        zero: Motor units at motor angle 0.
        units_per_rad: Motor units per rad of motor angle, > 0.
        direction: +1 if units grow with the angle, −1 if they fall.
        lower: Smallest units ever sent.
        upper: Largest units ever sent.
        coupling: ``{joint: c}``: motor angle = own angle + Σ c · that joint's angle.
    """

    name: str
    zero: float
    units_per_rad: float
    direction: int
    lower: float
    upper: float
    coupling: Mapping[str, float] = field(default_factory=dict)

    def units_from_motor_angle(self, motor_rad: float) -> float:
        """u = zero + direction · k · m (not clamped)."""
        return self.zero + self.direction * self.units_per_rad * motor_rad

    def motor_angle_from_units(self, units: float) -> float:
        """m = (u − zero) / (direction · k), rad."""
        return (units - self.zero) / (self.direction * self.units_per_rad)


#: A clamp larger than this (motor angle, rad) is no rounding at a limit: the motor would
#: stop while the model goes on, and the arm would no longer be where the model says.
#: The backends raise instead of sending it (:func:`check_overshoot`).
MAX_CLAMP_RAD = math.radians(1.0)


class Clamp(NamedTuple):
    """One motor's units clamped into its calibrated range.

    Attributes:
        name: The joint.
        wanted: The units it was asked for.
        overshoot_rad: How far beyond its range that is, rad of motor angle.
    """

    name: str
    wanted: float
    overshoot_rad: float


class MotorCommand(NamedTuple):
    """What :meth:`Calibration.units_from_model` gives.

    Attributes:
        units: Motor units per joint, inside the calibrated range.
        clamps: The joints whose units were clamped to the range, in joint order, each
            with what it was asked for (one record per joint, so nothing can pair a
            joint with another's numbers).
    """

    units: dict[str, float]
    clamps: tuple[Clamp, ...] = ()

    @property
    def clamped(self) -> tuple[str, ...]:
        """Names of the joints that were clamped, in order."""
        return tuple(c.name for c in self.clamps)


class Calibration:
    """The maps of a whole arm's motors (any number of joints).

    Args:
        joints: One :class:`JointCalibration` per motor.
        jog_limit_problems: The jog limits that reach past these ranges, as
            :func:`limit_problems` gives them (:func:`read_calibration` fills them in);
            a :class:`~armjog.backends.base.HardwareBackend` refuses to be built on a
            calibration with any.

    Raises:
        InputError: a coupling names an unknown joint, or the coupling matrix I + C is
            singular (no way back from motor angles to model angles).
    """

    def __init__(
        self,
        joints: Mapping[str, JointCalibration],
        *,
        jog_limit_problems: tuple[tuple[str, str], ...] = (),
    ) -> None:
        self.joints: dict[str, JointCalibration] = dict(joints)
        self.jog_limit_problems = tuple(jog_limit_problems)
        self.names: tuple[str, ...] = tuple(self.joints)
        index = {name: i for i, name in enumerate(self.names)}
        matrix = np.eye(len(self.names))
        for i, name in enumerate(self.names):
            for other, c in self.joints[name].coupling.items():
                if other not in index:
                    raise InputError(
                        f"joint {name!r} is coupled to unknown joint {other!r}; "
                        f"known: {', '.join(self.names)}",
                        "coupling",
                    )
                if other == name:
                    raise InputError(f"joint {name!r} cannot be coupled to itself", "coupling")
                matrix[i, index[other]] += float(c)
        if abs(np.linalg.det(matrix)) < 1e-9:
            raise InputError(
                "the couplings make motor angles depend on model angles in a way that cannot "
                "be undone (I + C is singular); check the coupling factors",
                "coupling",
            )
        self._motor_from_model = matrix
        self._model_from_motor = np.linalg.inv(matrix)

    def motor_angles_from_model(self, q_rad: Mapping[str, float]) -> dict[str, float]:
        """m = (I + C) q, rad. ``q_rad`` must hold every joint."""
        q = self._vector(q_rad, "q_rad")
        m = self._motor_from_model @ q
        return {name: float(v) for name, v in zip(self.names, m, strict=True)}

    def units_from_model(
        self,
        q_rad: Mapping[str, float],
        bounds: Mapping[str, tuple[float, float]] | None = None,
    ) -> MotorCommand:
        """Motor units for model angles, clamped to each motor's calibrated range.

        Args:
            q_rad: Model angle of every joint, rad.
            bounds: Ranges (units) that replace the calibrated range of some motors: a
                backend widens a motor's range to where it rests outside it
                (:class:`~armjog.backends.base.HardwareBackend`).

        Returns:
            The units and the joints that were clamped, with what they were asked for.
        """
        motor = self.motor_angles_from_model(q_rad)
        units: dict[str, float] = {}
        clamps: list[Clamp] = []
        for name in self.names:
            j = self.joints[name]
            lower, upper = (bounds or {}).get(name, (j.lower, j.upper))
            u = j.units_from_motor_angle(motor[name])
            if u < lower or u > upper:
                inside = min(max(u, lower), upper)
                clamps.append(Clamp(name, u, abs(u - inside) / j.units_per_rad))
                u = inside
            units[name] = u
        return MotorCommand(units, tuple(clamps))

    def model_from_units(self, units: Mapping[str, float]) -> dict[str, float]:
        """Model angles (rad) for motor units: q = (I + C)⁻¹ m. ``units`` must hold every
        joint."""
        m = np.array(
            [self.joints[n].motor_angle_from_units(float(units[n])) for n in self._require(units)]
        )
        q = self._model_from_motor @ m
        return {name: float(v) for name, v in zip(self.names, q, strict=True)}

    def _require(self, values: Mapping[str, float]) -> tuple[str, ...]:
        missing = [n for n in self.names if n not in values]
        if missing:
            raise InputError(
                f"missing joint(s) {', '.join(missing)}; the calibration covers "
                f"{', '.join(self.names)}",
                "joints",
            )
        return self.names

    def _vector(self, values: Mapping[str, float], argument: str) -> np.ndarray:
        self._require(values)
        out = np.array([float(values[n]) for n in self.names])
        bad = np.flatnonzero(~np.isfinite(out))
        if bad.size:
            name = self.names[int(bad[0])]
            raise InputError(f"joint {name!r}: angle must be finite, got {out[bad[0]]!r}", argument)
        return out


#: The pair's joints on a planar arm: (alpha, beta).
PLANAR_PAIR = ("alpha", "beta")


def pair_joints(config: Any) -> tuple[str, str]:
    """The names of the pair's joints (alpha's, beta's): ``[arm.roles]``'s on a
    cylindrical arm, ``alpha`` and ``beta`` on a planar one. ``config`` is an
    :class:`~armjog.config.ArmConfig` or anything with its ``spatial`` (or none)."""
    spatial = getattr(config, "spatial", None)
    if spatial is None:
        return PLANAR_PAIR
    roles = spatial.roles
    return (str(roles.get("alpha", "alpha")), str(roles.get("beta", "beta")))


def coupling_for_motor_angle(
    motor_angle: str, elbow: str, pair: tuple[str, str] = PLANAR_PAIR
) -> dict[str, float]:
    """The coupling of the pair's beta joint for what its motor turns (``pair``: the
    names of the alpha and beta joints).

    β_abs = β_rel + α, so a motor turning ``motor_angle`` in a model using ``elbow``:

    * same convention: no coupling;
    * ``motor_angle="relative"``, ``elbow="absolute"``: m = β_abs − α, coupling ``{alpha: -1}``;
    * ``motor_angle="absolute"``, ``elbow="relative"``: m = β_rel + α, coupling ``{alpha: 1}``.
    """
    if motor_angle == elbow:
        return {}
    return {pair[0]: -1.0 if motor_angle == "relative" else 1.0}


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def read_calibration(
    joints: Mapping[str, Any],
    units: Units,
    elbow: str,
    *,
    provisional: bool = False,
    bounds: tuple[float, float] | None = None,
    pair: tuple[str, str] = PLANAR_PAIR,
) -> tuple[Calibration | None, list[tuple[str, str]]]:
    """Build a :class:`Calibration` from the joints' hardware keys, collecting problems.

    Args:
        joints: ``{name: JointConfig}`` (anything with a ``hardware`` dict and the jog
            limits ``min_rad``/``max_rad``, None where unknown).
        units: ``"us"`` for PWM servos, ``"ticks"`` for bus servos.
        elbow: The config's elbow convention, for ``motor_angle``.
        provisional: For ``armjog calibrate``: fill missing keys with placeholders (the
            whole ``bounds`` as the range, zero at its middle) instead of reporting them.
        bounds: What the hardware accepts at all, in units; a calibrated range outside it
            is a problem.
        pair: The names of the pair's alpha and beta joints (:func:`pair_joints`), for
            ``motor_angle``.

    Jog limits of an uncoupled joint that reach past its calibrated range
    (:func:`limit_problems`) are kept in :attr:`Calibration.jog_limit_problems` (not when
    ``provisional``): a backend is not built on such a calibration, since it would fault
    as soon as a jog reached them. They are not among the problems returned, so that
    ``armjog calibrate``, which is how such a range is fixed, can still use the keys.

    Returns:
        The calibration (None if there were problems) and the problems as
        ``(dotted key, message)`` pairs.
    """
    out, problems = read_joint_calibrations(
        joints, units, elbow, provisional=provisional, bounds=bounds, pair=pair
    )
    if problems:
        return None, problems
    # not for calibrating, which is how a range too narrow for the limits is fixed
    past = () if provisional else tuple(limit_problems(out, joints, units))
    try:
        return Calibration(out, jog_limit_problems=past), problems
    except InputError as exc:
        return None, [("joints", str(exc))]


def read_joint_calibrations(
    joints: Mapping[str, Any],
    units: Units,
    elbow: str,
    *,
    provisional: bool = False,
    bounds: tuple[float, float] | None = None,
    pair: tuple[str, str] = PLANAR_PAIR,
) -> tuple[dict[str, JointCalibration], list[tuple[str, str]]]:
    """As :func:`read_calibration`, joint by joint: the maps of the joints whose keys have
    no problem (so ``armjog check-config`` can check their limits while other joints
    still have problems), and every problem. The couplings are not checked together
    (:class:`Calibration` does that)."""
    problems: list[tuple[str, str]] = []
    out: dict[str, JointCalibration] = {}
    if units == "us":
        lo_key, hi_key, zero_key, scale_key = (
            "pulse_min_us",
            "pulse_max_us",
            "pulse_zero_us",
            "us_per_deg",
        )
        unit_word = "µs"
    else:
        lo_key, hi_key, zero_key, scale_key = "raw_min", "raw_max", "raw_zero", "ticks_per_rev"
        unit_word = "ticks"
    lo_bound, hi_bound = bounds if bounds is not None else (-math.inf, math.inf)
    for name, jc in joints.items():
        hw: dict[str, Any] = dict(jc.hardware)
        prefix = f"joints.{name}"
        problems_before = len(problems)

        def number(
            key: str,
            *,
            required: bool,
            default: float | None = None,
            hw: dict[str, Any] = hw,
            prefix: str = prefix,
        ) -> float | None:
            if key not in hw:
                if required and not provisional:
                    problems.append(
                        (
                            f"{prefix}.{key}",
                            f"missing; give the {(PWM_KEYS | BUS_KEYS)[key]} "
                            "(armjog calibrate finds it)",
                        )
                    )
                return default
            value = hw[key]
            if not _is_number(value):
                problems.append((f"{prefix}.{key}", f"must be a finite number, got {value!r}"))
                return default
            return float(value)

        lo = number(lo_key, required=True, default=lo_bound if provisional else None)
        hi = number(hi_key, required=True, default=hi_bound if provisional else None)
        for key, value in ((lo_key, lo), (hi_key, hi)):
            if value is not None and not lo_bound <= value <= hi_bound:
                problems.append(
                    (
                        f"{prefix}.{key}",
                        f"{value:g} {unit_word} is outside what this hardware accepts "
                        f"[{lo_bound:g}, {hi_bound:g}] {unit_word}",
                    )
                )
        if lo is not None and hi is not None and lo >= hi:
            problems.append((f"{prefix}.{lo_key}", f"must be below {hi_key} ({lo:g} >= {hi:g})"))
        if units == "us":
            scale = number(scale_key, required=False, default=DEFAULT_US_PER_DEG)
            per_rad = None if scale is None else scale * 180.0 / math.pi
        else:
            scale = number(scale_key, required=False, default=DEFAULT_TICKS_PER_REV)
            per_rad = None if scale is None else scale / (2.0 * math.pi)
        if scale is not None and scale <= 0:
            problems.append((f"{prefix}.{scale_key}", f"must be positive, got {scale:g}"))
            per_rad = None
        mid = None if lo is None or hi is None else 0.5 * (lo + hi)
        zero = number(zero_key, required=True, default=mid if provisional else None)

        direction = hw.get("direction", 1)
        if direction not in (1, -1) or isinstance(direction, bool):
            problems.append((f"{prefix}.direction", f"must be 1 or -1, got {direction!r}"))
            direction = 1

        coupling: dict[str, float] = {}
        if "motor_angle" in hw:
            value = hw["motor_angle"]
            if name != pair[1]:
                problems.append(
                    (
                        f"{prefix}.motor_angle",
                        f"only the pair's second joint ({pair[1]}) has a motor that can turn "
                        "an absolute or relative angle; use coupling = {JOINT = factor} for "
                        "other linkages",
                    )
                )
            elif value not in ("absolute", "relative"):
                problems.append(
                    (f"{prefix}.motor_angle", f'must be "absolute" or "relative", got {value!r}')
                )
            elif "coupling" in hw:
                problems.append(
                    (f"{prefix}.coupling", "give either motor_angle or coupling, not both")
                )
            else:
                coupling = coupling_for_motor_angle(str(value), elbow, pair)
        if "coupling" in hw and "motor_angle" not in hw:
            table = hw["coupling"]
            if not isinstance(table, Mapping) or not all(_is_number(v) for v in table.values()):
                problems.append(
                    (
                        f"{prefix}.coupling",
                        f"must be an inline table {{JOINT = factor}}, got {table!r}",
                    )
                )
            else:
                others = ", ".join(n for n in joints if n != name)
                for other in table:
                    if other not in joints or other == name:
                        problems.append(
                            (
                                f"{prefix}.coupling.{other}",
                                f"must name another joint: {others}",
                            )
                        )
                coupling = {str(k): float(v) for k, v in table.items()}

        if None not in (lo, hi, zero, per_rad) and len(problems) == problems_before:
            out[name] = JointCalibration(
                name,
                float(zero),  # type: ignore[arg-type]
                float(per_rad),  # type: ignore[arg-type]
                int(direction),
                float(lo),  # type: ignore[arg-type]
                float(hi),  # type: ignore[arg-type]
                coupling,
            )
    return out, problems


def motor_label(name: str, hardware: Mapping[str, Any]) -> str:
    """How a message names joint ``name``'s motor: by its address where the file gives
    one (``servo id 1``, ``the servo on pin 9``, ``the servo on channel 3``)."""
    if "id" in hardware:
        return f"servo id {hardware['id']}"
    for key in ("pin", "channel"):
        if key in hardware:
            return f"the servo on {key} {hardware[key]}"
    return f"joint {name}'s motor"


def limit_problems(
    calibration: Calibration | Mapping[str, JointCalibration],
    joints: Mapping[str, Any],
    units: Units,
) -> list[tuple[str, str]]:
    """Jog limits (``min_deg``/``max_deg``) that reach past the calibrated range: one
    problem per offending end, keyed by that limit, naming the motor (its servo id, pin
    or channel), where its range ends and the value to set.

    The controller keeps each joint within its jog limits, so a limit past the motor's
    range is where a jog would drive the motor into a clamp and the arm off the model
    (the backend then refuses the command: a fault). Reported by ``armjog check-config``
    and, through :func:`read_calibration`, when a backend is built (which it then is
    not), so it is said before anything moves.

    Only checked for uncoupled joints: a coupled motor's range depends on the other
    joints (and on the link-angle limits; :func:`coupled_limit_problems`). A joint whose
    calibration is not given, or whose limits are not known (``min_rad``/``max_rad``
    None: the arm file has a problem there), is left out.
    """
    return [
        (
            past.key,
            f"{past.key} = {past.limit_deg:g} is past the calibrated range of {past.motor}, "
            f"which ends at {past.range_end_deg:.4g} deg ({past.covers}): "
            "a jog there would drive the motor into a clamp and the arm off the model. "
            f"Set {past.key} = {past.edge_deg:.1f} (or {past.better}), or recalibrate "
            "(armjog calibrate)",
        )
        for past in limits_past_range(calibration, joints, units)
    ]


@dataclass(frozen=True)
class LimitPastRange:
    """A jog limit end past its motor's calibrated range (see :func:`limit_problems`)."""

    joint: str
    end: str  # "min" or "max"
    limit_deg: float  # the jog limit as the file has it
    range_end_deg: float  # where the calibrated range ends, as the joint's angle
    edge_deg: float  # the value to set: to 0.1 deg, inward, as far as the check lets it go
    motor: str  # the motor, in words
    covers: str  # the range in the motor's units and in degrees, in words
    better: str  # "higher" or "lower": the way a value that passes lies from edge_deg

    @property
    def key(self) -> str:
        return f"joints.{self.joint}.{self.end}_deg"


def limits_past_range(
    calibration: Calibration | Mapping[str, JointCalibration],
    joints: Mapping[str, Any],
    units: Units,
) -> list[LimitPastRange]:
    """The uncoupled joints' jog limit ends past their calibrated range, each with the
    value that would fit (what :func:`limit_problems` reports)."""
    maps = calibration.joints if isinstance(calibration, Calibration) else calibration
    found: list[LimitPastRange] = []
    word = "µs" if units == "us" else "ticks"
    lo_key, hi_key = ("pulse_min_us", "pulse_max_us") if units == "us" else ("raw_min", "raw_max")
    for name, jc in joints.items():
        j = maps.get(name)
        if j is None or j.coupling or jc.min_rad is None or jc.max_rad is None:
            continue
        # uncoupled: the motor angle is the joint's model angle
        cal_lo, cal_hi = sorted(j.motor_angle_from_units(u) for u in (j.lower, j.upper))
        tol_rad = 1e-6 * max(1.0, abs(j.upper)) / j.units_per_rad
        lo_deg, hi_deg = math.degrees(cal_lo), math.degrees(cal_hi)
        slack_deg = math.degrees(tol_rad)
        covers = (
            f"joints.{name}.{lo_key}..{hi_key} = [{j.lower:g}, {j.upper:g}] {word} "
            f"is [{lo_deg:.4g}, {hi_deg:.4g}] deg"
        )
        if jc.min_rad < cal_lo - tol_rad:
            edge = math.ceil((lo_deg - slack_deg) * 10) / 10
            found.append(
                LimitPastRange(
                    name,
                    "min",
                    math.degrees(jc.min_rad),
                    lo_deg,
                    edge,
                    motor_label(name, jc.hardware),
                    covers,
                    "higher",
                )
            )
        if jc.max_rad > cal_hi + tol_rad:
            edge = math.floor((hi_deg + slack_deg) * 10) / 10
            found.append(
                LimitPastRange(
                    name,
                    "max",
                    math.degrees(jc.max_rad),
                    hi_deg,
                    edge,
                    motor_label(name, jc.hardware),
                    covers,
                    "lower",
                )
            )
    return found


def _clip(
    polygon: list[tuple[float, float]], ka: float, kb: float, k0: float
) -> list[tuple[float, float]]:
    """The part of a convex polygon where ka·a + kb·b + k0 ≥ 0 (Sutherland–Hodgman)."""
    out: list[tuple[float, float]] = []
    for i, p in enumerate(polygon):
        q = polygon[(i + 1) % len(polygon)]
        gp, gq = ka * p[0] + kb * p[1] + k0, ka * q[0] + kb * q[1] + k0
        if gp >= 0:
            out.append(p)
        if (gp >= 0) != (gq >= 0):
            t = gp / (gp - gq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _formula(coef: Mapping[str, float], name: str) -> str:
    text = name
    for other, c in coef.items():
        if other == name or c == 0:
            continue
        sign = "-" if c < 0 else "+"
        factor = "" if abs(c) == 1 else f"{abs(c):g}·"
        text += f" {sign} {factor}{other}"
    return text


def coupled_motor_range(
    joint: JointCalibration,
    joints: Mapping[str, Any],
    elbow: str,
    link_angle_min: float | None,
    link_angle_max: float | None,
    pair: tuple[str, str] = PLANAR_PAIR,
) -> tuple[float, float] | None:
    """The motor angles (rad) a coupled motor is asked for over every pose the jog limits
    allow: each joint within its ``min_rad``..``max_rad``, and the pair's joints (``pair``:
    alpha's and beta's names) within the link-angle limits (β_abs − α, that is β − α with
    ``elbow = "absolute"``, β with ``"relative"``). None if a limit it depends on is
    unknown or no pose is allowed.

    The motor angle m = q_own + Σ c q_other is linear in the joint angles, so its extremes
    over that convex set are at its corners: the alpha–beta rectangle cut by the
    link-angle band, and each other joint's ends.
    """
    coef = {joint.name: 1.0}
    for other, c in joint.coupling.items():
        coef[other] = coef.get(other, 0.0) + float(c)
    lo = hi = 0.0
    name_a, name_b = pair
    planar = [n for n in pair if n in joints]
    for name, c in coef.items():
        if name in planar:
            continue
        jc = joints.get(name)
        if jc is None or jc.min_rad is None or jc.max_rad is None:
            return None
        ends = (c * jc.min_rad, c * jc.max_rad)
        lo, hi = lo + min(ends), hi + max(ends)
    if any(coef.get(n, 0.0) for n in planar):
        if len(planar) < 2:
            return None
        ja, jb = joints[name_a], joints[name_b]
        if None in (ja.min_rad, ja.max_rad, jb.min_rad, jb.max_rad):
            return None
        poly = [
            (ja.min_rad, jb.min_rad),
            (ja.max_rad, jb.min_rad),
            (ja.max_rad, jb.max_rad),
            (ja.min_rad, jb.max_rad),
        ]
        s = 1.0 if elbow == "absolute" else 0.0  # link angle d = beta - s·alpha
        if link_angle_min is not None:
            poly = _clip(poly, -s, 1.0, -link_angle_min)
        if poly and link_angle_max is not None:
            poly = _clip(poly, s, -1.0, link_angle_max)
        if not poly:
            return None
        values = [coef.get(name_a, 0.0) * a + coef.get(name_b, 0.0) * b for a, b in poly]
        lo, hi = lo + min(values), hi + max(values)
    return lo, hi


def coupled_limit_problems(
    calibration: Calibration | Mapping[str, JointCalibration],
    joints: Mapping[str, Any],
    units: Units,
    elbow: str,
    link_angle_min: float | None,
    link_angle_max: float | None,
    pair: tuple[str, str] = PLANAR_PAIR,
) -> list[tuple[str, str]]:
    """Coupled motors whose calibrated range does not cover what the jog limits allow.

    The controller keeps the joints within ``min_deg``/``max_deg`` and the link angle
    within ``arm.link_angle_min_deg``/``link_angle_max_deg``; a coupled motor (an elbow
    motor turning β − α, or any ``coupling``) must reach every motor angle those allow,
    or the backend clamps it and the real arm leaves the model. The problem names the
    limits to set and the range that would be right: for an elbow motor turning the link
    angle (``motor_angle = "relative"`` with ``elbow = "absolute"``), the link-angle
    limits themselves.
    """
    maps = calibration.joints if isinstance(calibration, Calibration) else calibration
    word = "µs" if units == "us" else "ticks"
    problems: list[tuple[str, str]] = []
    for name, j in maps.items():
        if not j.coupling:
            continue
        span = coupled_motor_range(j, joints, elbow, link_angle_min, link_angle_max, pair)
        if span is None:
            continue
        cal_lo, cal_hi = sorted(j.motor_angle_from_units(u) for u in (j.lower, j.upper))
        tol = 1e-6 * max(1.0, abs(j.upper)) / j.units_per_rad
        low, high = span[0] < cal_lo - tol, span[1] > cal_hi + tol
        if not (low or high):
            continue
        lo_deg, hi_deg = math.degrees(cal_lo), math.degrees(cal_hi)
        right = (math.ceil(lo_deg * 10) / 10, math.floor(hi_deg * 10) / 10)  # inward
        hw = joints[name].hardware if name in joints else {}
        name_a, name_b = pair
        link_motor = name == name_b and elbow == "absolute" and dict(j.coupling) == {name_a: -1.0}
        lo_key, hi_key = (
            ("pulse_min_us", "pulse_max_us") if units == "us" else ("raw_min", "raw_max")
        )
        covers = (
            f"its calibrated range joints.{name}.{lo_key}..{hi_key} = [{j.lower:g}, {j.upper:g}] "
            f"{word} covers {'link' if link_motor else 'motor'} angles "
            f"[{lo_deg:.4g}, {hi_deg:.4g}] deg"
        )
        if link_motor:
            for end, bad, limit, value, word_end in (
                ("min", low, link_angle_min, right[0], "down to"),
                ("max", high, link_angle_max, right[1], "up to"),
            ):
                if not bad:
                    continue
                allowed = math.degrees(span[0] if end == "min" else span[1])
                now = (
                    f"arm.link_angle_{end}_deg = {math.degrees(limit):g}"
                    if limit is not None
                    else f"arm.link_angle_{end}_deg is not set, and the joint limits allow it"
                )
                better = "or higher" if end == "min" else "or lower"
                problems.append(
                    (
                        f"arm.link_angle_{end}_deg",
                        f"joint {name_b}'s motor turns the link angle {name_b} - {name_a} "
                        f'(motor_angle = "relative"), and {covers}; the jog limits allow link '
                        f"angles {word_end} {allowed:.4g} deg ({now}), where the motor would "
                        f"be clamped and the arm leave the model: set "
                        f"arm.link_angle_{end}_deg = {value:.1f} ({better}), or recalibrate",
                    )
                )
            continue
        coef = {name: 1.0, **{o: float(c) for o, c in j.coupling.items()}}
        keys = ", ".join(f"joints.{n}.min_deg/max_deg" for n in coef if coef[n])
        formula = _formula(coef, name)
        hint = ""
        if name == name_b and elbow == "relative" and dict(j.coupling) == {name_a: 1.0}:
            hint = (
                f'; or describe the arm with elbow = "absolute", where joints.{name_b}.min_deg/'
                "max_deg limit this motor's angle directly"
            )
        key = f"joints.{name}.{'motor_angle' if 'motor_angle' in hw else 'coupling'}"
        problems.append(
            (
                key,
                f"joint {name}'s motor turns {formula}, which the jog limits let reach "
                f"[{math.degrees(span[0]):.4g}, {math.degrees(span[1]):.4g}] deg, but {covers}: "
                f"the motor would be clamped and the arm leave the model. Narrow {keys} "
                f"(and arm.link_angle_min_deg/max_deg) so that {formula} stays within "
                f"[{right[0]:.1f}, {right[1]:.1f}] deg, or recalibrate{hint}",
            )
        )
    return problems


def check_overshoot(
    command: MotorCommand,
    calibration: Calibration,
    word: str,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> str | None:
    """Why ``command`` must not be sent: a motor clamped by more than
    :data:`MAX_CLAMP_RAD` of motor angle; None if every clamp is smaller. ``bounds``:
    as for :meth:`Calibration.units_from_model`."""
    for name, wanted, over in command.clamps:
        if over > MAX_CLAMP_RAD:
            j = calibration.joints[name]
            lower, upper = (bounds or {}).get(name, (j.lower, j.upper))
            widened = (
                "" if (lower, upper) == (j.lower, j.upper) else " (widened to where it rested)"
            )
            return (
                f"joint {name}'s motor was asked for {wanted:.6g} {word}, "
                f"{math.degrees(over):.3g} deg beyond its calibrated range{widened} "
                f"[{lower:g}, {upper:g}] {word}: clamped there, the arm would no longer be "
                "where the model puts it, so nothing was sent. The jog limits reach past the "
                "motor's range: armjog check-config names the limits to set"
                + (" (arm.link_angle_min_deg/max_deg for a coupled motor)" if j.coupling else "")
            )
    return None
