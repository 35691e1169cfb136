"""The corner rule: where the only joint motion left would move the tip back against a
constant jog command (a joint on its stop, the elbow branch kept), the tip stops there
instead of sliding back.

The cases are the worst ones that benchmarks/bench_reversal.py found on the desk arm
(constant command from rest at a folded pose next to a stop of alpha).
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from armjog.config import ArmConfig
from armjog.control.controller import JogController
from jog_support import DESK, config_from

#: Largest allowed move back against the command, m (the benchmark's threshold).
BACK_M = 1e-4


def worst_back(
    cfg: ArmConfig, alpha_deg: float, beta_deg: float, phi_deg: float, speed: float, ticks: int
) -> float:
    """From rest at the pose, hold the command; the largest drop of the tip's progress
    along the command below its best so far, m."""
    ctl = JogController(cfg, math.radians(alpha_deg), math.radians(beta_deg))
    ux, uy = math.cos(math.radians(phi_deg)), math.sin(math.radians(phi_deg))
    x0, y0 = ctl.tip()
    best = back = 0.0
    for _ in range(ticks):
        t = ctl.step(speed * ux, speed * uy, cfg.dt)
        s = (t.x - x0) * ux + (t.y - y0) * uy
        best = max(best, s)
        back = max(back, best - s)
        assert ctl.broken() == []
    return back


@pytest.mark.parametrize(
    ("alpha_deg", "beta_deg"),
    [
        # The pose where bench stream 26 segment 7 starts (old code): the tip climbs to
        # y = 26 mm against a mostly downward command.
        (0.011741049097763861, 174.12852736616833),
        # Where the same segment starts with the rule in place.
        (13.810369400905413, 194.67214643683533),
    ],
)
def test_tip_stops_in_the_floor_corner_at_the_folded_pose(
    alpha_deg: float, beta_deg: float
) -> None:
    """Mostly down (279°) near the folded pose, alpha next to its 0° stop, the floor
    below: the tip stops on the floor (was 5.2 and 17.0 mm back)."""
    cfg = config_from(DESK)
    assert worst_back(cfg, alpha_deg, beta_deg, 278.5641030014946, 0.2143, 215) <= BACK_M


def slow_mirror_back() -> float:
    """Slow (0.05 m/s), no floor: the mirror image at alpha's 180° stop, from rest
    (bench stream 38 segment 0; 17.1 mm back before the rule)."""
    cfg = dataclasses.replace(config_from(DESK), floor=None)
    return worst_back(cfg, 159.1714068905664, -23.791226806905716, 278.5641030014946, 0.05, 215)


def test_slow_mirror_case_does_not_go_back() -> None:
    # The joints are fast when the step turns back and alpha reaches its stop: the one
    # solve brakes both within the no-going-back row.
    assert slow_mirror_back() <= BACK_M
