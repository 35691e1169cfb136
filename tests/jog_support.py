"""Helpers for the jog-loop tests: configs written inline, and invariant checks."""

from __future__ import annotations

import copy
import math
import sys
from typing import Any

from armjog.backends.sim import make_sim_backend
from armjog.config import ArmConfig, parse_config
from armjog.control.clock import Clock
from armjog.control.controller import JogController, Tick
from armjog.control.loop import JogLoop

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def sim_loop(config: ArmConfig, clock: Clock | None = None) -> JogLoop:
    """A jog loop on the simulated arm, timed by ``clock`` (a real-time
    :class:`~armjog.control.clock.RateLimiter` if None)."""
    if clock is None:
        return JogLoop(config, make_sim_backend(config))
    return JogLoop(config, make_sim_backend(config, clock.now), clock)


DESK = """
[arm]
l1 = 0.20
l2 = 0.15
elbow = "absolute"
elbow_preference = "up"
[joints.alpha]
min_deg = 0.0
max_deg = 180.0
max_rate_dps = 90.0
max_accel_dps2 = 360.0
[joints.beta]
min_deg = -30.0
max_deg = 210.0
max_rate_dps = 90.0
max_accel_dps2 = 360.0
[workspace]
floor_m = 0.0
max_tip_speed_mps = 0.25
[control]
rate_hz = 200
command_timeout_s = 0.1
[start]
alpha_deg = 60.0
beta_deg = 120.0
"""


def config_from(toml_text: str = DESK, **overrides: dict[str, Any]) -> ArmConfig:
    """A config from TOML text, with whole tables merged over it: ``workspace={...}``."""
    data = tomllib.loads(toml_text)
    for table, values in overrides.items():
        merged = copy.deepcopy(data.get(table, {}))
        merged.update(values)
        data[table] = merged
    return parse_config(data, "test")


#: A relative-elbow arm with a box and link-angle limits, like an SO-101's shoulder/elbow.
BOXED = config_from(
    arm={"elbow": "relative", "link_angle_min_deg": -170.0, "link_angle_max_deg": -5.0},
    joints={
        "alpha": {
            "min_deg": -10.0,
            "max_deg": 190.0,
            "max_rate_dps": 120.0,
            "max_accel_dps2": 600.0,
        },
        "beta": {
            "min_deg": -170.0,
            "max_deg": -5.0,
            "max_rate_dps": 120.0,
            "max_accel_dps2": 600.0,
        },
    },
    workspace={
        "floor_m": 0.02,
        "box": {"x_min_m": -0.25, "x_max_m": 0.3, "y_min_m": 0.0, "y_max_m": 0.3},
    },
    start={"alpha_deg": 80.0, "beta_deg": -90.0},
)

#: The desk arm with an elbow motor: β is the elbow joint's own angle (β_rel).
RELATIVE = config_from(
    arm={"elbow": "relative"},
    joints={
        "alpha": {"min_deg": 0.0, "max_deg": 180.0},
        "beta": {"min_deg": -150.0, "max_deg": 150.0},
    },
    start={"alpha_deg": 60.0, "beta_deg": 60.0},
)

TOL = 1e-9


class InvariantChecker:
    """Feeds ticks and asserts every limit the jog-loop issue promises."""

    def __init__(self, ctl: JogController, cfg: ArmConfig | None = None) -> None:
        self.ctl = ctl
        given = cfg or ctl.config
        assert given is not None, "a controller made from JogSettings: pass its ArmConfig"
        self.cfg = given
        self.prev_rate = (0.0, 0.0)
        self.prev_tip = ctl.tip()
        self.accel_yields = 0

    def check(self, t: Tick, dt: float) -> None:
        cfg = self.cfg
        ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
        values = (t.alpha, t.beta, t.alpha_rate, t.beta_rate, t.x, t.y, t.ref_x, t.ref_y)
        assert all(math.isfinite(v) for v in values), t
        assert ja.min_rad - 1e-12 <= t.alpha <= ja.max_rad + 1e-12, t
        assert jb.min_rad - 1e-12 <= t.beta <= jb.max_rad + 1e-12, t
        d = t.beta if cfg.elbow == "relative" else t.beta - t.alpha
        if cfg.link_angle_min is not None:
            assert d >= cfg.link_angle_min - 1e-12, t
        if cfg.link_angle_max is not None:
            assert d <= cfg.link_angle_max + 1e-12, t
        assert abs(t.alpha_rate) <= ja.max_rate * (1 + TOL), t
        assert abs(t.beta_rate) <= jb.max_rate * (1 + TOL), t
        if cfg.floor is not None:
            assert t.y >= cfg.floor - 1e-12, t
        if cfg.box is not None:
            b = cfg.box
            assert b.x_min - 1e-12 <= t.x <= b.x_max + 1e-12, t
            assert b.y_min - 1e-12 <= t.y <= b.y_max + 1e-12, t
        speed = math.hypot(t.x - self.prev_tip[0], t.y - self.prev_tip[1]) / dt
        assert speed <= cfg.max_tip_speed * (1 + 1e-6), (speed, t)
        acc = max(
            abs(t.alpha_rate - self.prev_rate[0]) / dt / ja.max_accel,
            abs(t.beta_rate - self.prev_rate[1]) / dt / jb.max_accel,
        )
        if acc > 1 + 1e-6:
            # Documented: position limits and the tip speed take priority over the
            # acceleration limit where the joints cannot brake in time (a wall met at
            # speed near a singular pose); the controller says so on that tick
            # (Tick.relaxed), and the callers bound how often.
            assert t.relaxed, (acc, t)
            self.accel_yields += 1
        self.prev_rate = (t.alpha_rate, t.beta_rate)
        self.prev_tip = (t.x, t.y)


#: The limits of a pose in the order the controller names the first broken one; the
#: box's sides are separate here (each alone must not get worse) but named as one.
LIMIT_ORDER = (
    "joints.alpha.min_deg",
    "joints.alpha.max_deg",
    "joints.beta.min_deg",
    "joints.beta.max_deg",
    "arm.link_angle_min_deg",
    "arm.link_angle_max_deg",
    "workspace.floor_m",
    "workspace.box.x_min_m",
    "workspace.box.x_max_m",
    "workspace.box.y_min_m",
    "workspace.box.y_max_m",
)


def excesses(cfg: ArmConfig, alpha: float, beta: float) -> dict[str, float]:
    """How far the pose is past each configured limit, rad or m: > 0 is broken. Written
    from the config alone, independently of the controller's workspace."""
    ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
    x, y = cfg.arm.tip(alpha, beta)
    d = beta if cfg.elbow == "relative" else beta - alpha
    out = {
        "joints.alpha.min_deg": ja.min_rad - alpha,
        "joints.alpha.max_deg": alpha - ja.max_rad,
        "joints.beta.min_deg": jb.min_rad - beta,
        "joints.beta.max_deg": beta - jb.max_rad,
    }
    if cfg.link_angle_min is not None:
        out["arm.link_angle_min_deg"] = cfg.link_angle_min - d
    if cfg.link_angle_max is not None:
        out["arm.link_angle_max_deg"] = d - cfg.link_angle_max
    if cfg.floor is not None:
        out["workspace.floor_m"] = cfg.floor - y
    if cfg.box is not None:
        b = cfg.box
        out["workspace.box.x_min_m"] = b.x_min - x
        out["workspace.box.x_max_m"] = x - b.x_max
        out["workspace.box.y_min_m"] = b.y_min - y
        out["workspace.box.y_max_m"] = y - b.y_max
    return out


def broken(cfg: ArmConfig, alpha: float, beta: float) -> list[str]:
    """The limits the pose breaks (box sides by name), in :data:`LIMIT_ORDER`."""
    e = excesses(cfg, alpha, beta)
    return [k for k in LIMIT_ORDER if e.get(k, 0.0) > 1e-12]


def reported_name(key: str) -> str:
    """The name the telemetry gives a limit: the box's sides are ``workspace.box``."""
    return "workspace.box" if key.startswith("workspace.box.") else key


class OutsideChecker:
    """Feeds ticks from a pose that may be outside the limits and asserts the rule for
    it: no limit's excess ever grows past the best it has reached (a broken limit never
    gets worse, a satisfied one is never broken); joint rates and the tip speed within
    their limits; status ``at_limit`` naming the first broken limit while outside; and
    once inside, every promise of :class:`InvariantChecker`."""

    def __init__(self, ctl: JogController) -> None:
        self.ctl = ctl
        self.cfg = ctl.config
        self.best = excesses(self.cfg, ctl.alpha, ctl.beta)
        self.inner = InvariantChecker(ctl)
        self.outside_ticks = 0
        #: Ticks outside where a joint's acceleration went over its limit.
        self.accel_over = 0

    def check(self, t: Tick, dt: float) -> bool:
        """Check one tick; returns whether the pose is still outside."""
        cfg = self.cfg
        e = excesses(cfg, t.alpha, t.beta)
        for key, value in e.items():
            wall = max(self.best[key], 0.0)  # the limit as widened to admit the pose
            assert value <= wall + 2e-12, (key, value, self.best[key], t)
            self.best[key] = min(self.best[key], value)
        now = [k for k in LIMIT_ORDER if e.get(k, 0.0) > 1e-12]
        if not now:
            self.inner.check(t, dt)
            return False
        self.outside_ticks += 1
        assert t.status == "at_limit" and t.limit == reported_name(now[0]), (now, t)
        ja, jb = cfg.joints["alpha"], cfg.joints["beta"]
        values = (t.alpha, t.beta, t.alpha_rate, t.beta_rate, t.x, t.y, t.ref_x, t.ref_y)
        assert all(math.isfinite(v) for v in values), t
        assert abs(t.alpha_rate) <= ja.max_rate * (1 + TOL), t
        assert abs(t.beta_rate) <= jb.max_rate * (1 + TOL), t
        prev_tip, prev_rate = self.inner.prev_tip, self.inner.prev_rate
        speed = math.hypot(t.x - prev_tip[0], t.y - prev_tip[1]) / dt
        assert speed <= cfg.max_tip_speed * (1 + 1e-6), (speed, t)
        acc = max(
            abs(t.alpha_rate - prev_rate[0]) / dt / ja.max_accel,
            abs(t.beta_rate - prev_rate[1]) / dt / jb.max_accel,
        )
        if acc > 1 + 1e-6:
            # As inside: only where a position limit must win over the acceleration
            # limit, on a tick the controller reports so (Tick.relaxed).
            assert t.relaxed, (acc, e, self.best, t)
            self.accel_over += 1
        self.inner.prev_rate = (t.alpha_rate, t.beta_rate)
        self.inner.prev_tip = (t.x, t.y)
        return True


def run_ticks(loop: Any, clock: Any, n: int) -> list[dict]:
    """``n`` ticks of a jog loop on a simulated clock; their telemetry."""
    out = []
    for _ in range(n):
        clock.sleep()
        out.append(loop.tick())
    return out
