"""Choosing and building a backend from an arm config.

:func:`make_backend` builds the one the ``[backend]`` table names (or ``kind`` overrides,
so ``--backend sim`` rehearses with the same file); :func:`validate_backend` lists every
problem of that table and of the joints' hardware keys, for ``armjog check-config``.

========= ========================= ====================== =====================
kind      hardware                  extra                  motor units
========= ========================= ====================== =====================
sim       none (a kinematic model)  —                      —
firmata   Arduino + StandardFirmata ``armjog[firmata]``    pulse width, µs
pca9685   PCA9685 board on I²C      ``armjog[pca9685]``    pulse width, µs
feetech   Feetech STS bus servos    ``armjog[feetech]``    ticks (4096/turn)
dynamixel Dynamixel, protocol 2.0   ``armjog[dynamixel]``  ticks (4096/turn)
========= ========================= ====================== =====================
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from armjog.backends.base import Backend, import_extra
from armjog.backends.calibration import (
    Calibration,
    JointCalibration,
    coupled_limit_problems,
    limit_problems,
    pair_joints,
    read_calibration,
    read_joint_calibrations,
)
from armjog.backends.pose_state import PoseStateFile
from armjog.backends.sim import SimBackend
from armjog.errors import ConfigError, MissingExtraError

KINDS = ("sim", "firmata", "pca9685", "feetech", "dynamixel")
#: The module that makes up each extra, checked before anything else is read.
EXTRA_MODULES = {
    "firmata": ("serial",),
    "pca9685": ("adafruit_pca9685",),
    "feetech": ("scservo_sdk", "serial"),
    "dynamixel": ("dynamixel_sdk", "serial"),
}
UNITS = {"firmata": "us", "pca9685": "us", "feetech": "ticks", "dynamixel": "ticks"}


def _module(kind: str) -> Any:
    return importlib.import_module(f"armjog.backends.{kind}")


def require_extra(kind: str) -> None:
    """Raise :class:`MissingExtraError` naming the extra if ``kind``'s libraries are missing."""
    for name in EXTRA_MODULES.get(kind, ()):
        import_extra(name, kind)


def _kind_problems(kind: object) -> list[tuple[str, str]]:
    if kind not in KINDS:
        return [("backend.kind", f"unknown backend {kind!r}; choose one of {', '.join(KINDS)}")]
    return []


def _bounds(kind: str) -> tuple[float, float]:
    mod = _module(kind)
    if kind == "firmata":
        return (mod.MIN_PULSE_US, mod.MAX_PULSE_US)
    if kind == "pca9685":
        return mod.PULSE_BOUNDS_US
    spec = mod.STS_SPEC if kind == "feetech" else mod.X_SPEC
    return spec.raw_bounds


def validate_backend(config: Any, kind: str | None = None) -> list[tuple[str, str]]:
    """Every problem of the backend table and the joints' hardware keys, all at once.

    Args:
        config: An :class:`armjog.config.ArmConfig`, or for ``armjog check-config`` of a
            file whose arm part has problems, anything with the same ``backend``,
            ``joints`` (each with ``hardware``, and ``min_rad``/``max_rad``, None where
            unknown) and ``elbow``: the checks that need an unknown value are left out
            (:func:`checks_waiting_for` names them).
        kind: Check for this backend instead of ``config.backend["kind"]``.

    Returns:
        ``(dotted key, message with a hint)`` pairs; empty if the backend can be built.
        A missing extra is reported as a problem of ``backend.kind``; the file is
        checked all the same. The jog limits are checked against the calibrated range of
        every joint whose calibration keys are fine, whatever the other problems.
    """
    kind = kind or config.backend.get("kind", "sim")
    found = _kind_problems(kind)
    if found or kind == "sim":
        return found
    try:
        require_extra(kind)
    except MissingExtraError as exc:
        found.append(("backend.kind", str(exc)))
    found += _module(kind).problems(config)
    maps, _ = read_joint_calibrations(
        config.joints,
        UNITS[kind],  # type: ignore[arg-type]
        config.elbow,
        pair=pair_joints(config),
    )
    found += limit_problems(maps, config.joints, UNITS[kind])  # type: ignore[arg-type]
    unknown = set(getattr(config, "unknown", ()))
    coupled = {n: j for n, j in maps.items() if not _coupled_needs(j, config) & unknown}
    found += _coupled_problems(coupled, config, kind)
    return found


def _coupled_problems(
    calibration: Calibration | Mapping[str, JointCalibration], config: Any, kind: str
) -> list[tuple[str, str]]:
    """Coupled motors whose range the config's jog and link-angle limits leave."""
    return coupled_limit_problems(
        calibration,
        config.joints,
        UNITS[kind],  # type: ignore[arg-type]
        config.elbow,
        config.link_angle_min,
        config.link_angle_max,
        pair_joints(config),
    )


def _coupled_needs(joint: JointCalibration, config: Any) -> set[str]:
    """The arm keys the range check of a coupled motor reads."""
    if not joint.coupling:
        return set()
    names = {joint.name, *joint.coupling, *pair_joints(config)}
    keys = {f"joints.{n}.{end}_deg" for n in names for end in ("min", "max")}
    keys |= {"arm.link_angle_min_deg", "arm.link_angle_max_deg"}
    if "motor_angle" in config.joints[joint.name].hardware:
        keys.add("arm.elbow")
    return keys


def notes(config: Any, kind: str | None = None) -> list[tuple[str, str]]:
    """What ``armjog check-config`` says of a file that works but may not do what its
    author meant, as ``(dotted key, message)`` pairs: a Firmata pulse range end off the
    Servo library's 4 µs grid."""
    kind = kind or config.backend.get("kind", "sim")
    if kind == "firmata":
        return list(_module("firmata").grid_notes(config.joints))
    return []


def checks_waiting_for(config: Any, kind: str | None = None) -> dict[str, str]:
    """The backend checks :func:`validate_backend` had to leave out, by the arm key whose
    value they need (a joint's limits with a problem: ``min_rad``/``max_rad`` None; for a
    coupled motor also the elbow and link-angle limits, keys listed in
    ``config.unknown``), each with a sentence to add to that key's problem."""
    kind = kind or config.backend.get("kind", "sim")
    if kind not in UNITS:
        return {}
    maps, _ = read_joint_calibrations(
        config.joints,
        UNITS[kind],  # type: ignore[arg-type]
        config.elbow,
        pair=pair_joints(config),
    )
    out: dict[str, str] = {}
    unknown = set(getattr(config, "unknown", ()))
    for name, j in maps.items():
        jc = config.joints[name]
        if j.coupling:
            note = (
                f"once it is fixed, check-config also checks that joint {name}'s coupled "
                "motor reaches every angle the jog and link-angle limits allow"
            )
            for key in _coupled_needs(j, config) & unknown:
                out.setdefault(key, note)
        elif jc.min_rad is None or jc.max_rad is None:
            note = (
                f"once it is fixed, check-config also checks joint {name}'s limits against "
                "its motor's calibrated range"
            )
            out[f"joints.{name}.min_deg"] = out[f"joints.{name}.max_deg"] = note
    return out


def state_file_path(config: Any) -> Path | None:
    """Where a PWM backend remembers its last pulses: ``[backend] state_file``, relative
    to the config file's folder; None if not configured."""
    name = config.backend.get("state_file")
    if not name:
        return None
    path = Path(str(name)).expanduser()
    if not path.is_absolute():
        source = Path(config.source)
        base = source.parent if source.suffix == ".toml" else Path.cwd()
        path = base / path
    return path


def make_backend(
    config: Any,
    clock: Callable[[], float],
    kind: str | None = None,
    *,
    provisional: bool = False,
    i2c_factory: Callable[[], Any] | None = None,
) -> Backend:
    """Build the configured backend (not yet connected).

    Args:
        config: An :class:`armjog.config.ArmConfig`.
        clock: Time in s (``time.perf_counter`` or a simulated clock).
        kind: Overrides ``config.backend["kind"]`` (e.g. ``"sim"`` to rehearse).
        provisional: For ``armjog calibrate``: missing calibration keys get placeholders
            (the whole range the hardware accepts) instead of being errors.
        i2c_factory: For the pca9685 backend, makes the I²C bus (tests); default Blinka.

    Raises:
        MissingExtraError: the backend's optional dependencies are not installed.
        ConfigError: listing every problem of the backend table and hardware keys.
    """
    kind = kind or config.backend.get("kind", "sim")
    problems = _kind_problems(kind)
    if problems:
        raise ConfigError(problems, config.source)
    if kind == "sim":
        return SimBackend(
            dict(config.start), {n: j.max_rate for n, j in config.joints.items()}, clock
        )
    require_extra(kind)
    mod = _module(kind)
    problems = mod.problems(config)
    if provisional:
        calib_keys = set(_calibration_keys(kind))
        problems = [
            p for p in problems if not (p[0].rsplit(".", 1)[-1] in calib_keys and "missing" in p[1])
        ]
    calibration, calib_problems = read_calibration(
        config.joints,
        UNITS[kind],  # type: ignore[arg-type]
        config.elbow,
        provisional=provisional,
        bounds=_bounds(kind),
        pair=pair_joints(config),
    )
    if calibration is not None and not provisional:
        # Jog limits that would take a motor past its calibrated range, a coupled one
        # (a parallel linkage's elbow motor) included: said before anything connects,
        # with the file's name. (``armjog calibrate`` is how such a range gets fixed.)
        problems += list(calibration.jog_limit_problems)
        problems += _coupled_problems(calibration, config, kind)
    if problems or calibration is None:
        raise ConfigError(problems or calib_problems, config.source)
    return _build(kind, mod, config, clock, calibration, i2c_factory)


def _calibration_keys(kind: str) -> tuple[str, ...]:
    from armjog.backends.calibration import BUS_KEYS, PWM_KEYS

    return tuple(PWM_KEYS if UNITS[kind] == "us" else BUS_KEYS)


def _build(
    kind: str,
    mod: Any,
    config: Any,
    clock: Callable[[], float],
    calibration: Calibration,
    i2c_factory: Callable[[], Any] | None,
) -> Backend:
    if kind in ("firmata", "pca9685"):
        path = state_file_path(config)
        addresses = {
            name: f"{'pin' if kind == 'firmata' else 'channel'} "
            f"{jc.hardware['pin' if kind == 'firmata' else 'channel']}"
            for name, jc in config.joints.items()
        }
        state = None if path is None else PoseStateFile(path, addresses)
        if kind == "pca9685":
            return mod.from_config(config, clock, calibration, state, i2c_factory)
        return mod.from_config(config, clock, calibration, state)
    return mod.from_config(config, clock, calibration)
