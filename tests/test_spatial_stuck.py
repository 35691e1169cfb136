"""Never stuck at the stretched or folded pose on a cylindrical arm, whatever the history,
through the real ``armjog drive --clock sim`` on every cylindrical example arm file.

A history pushes the wrist point out from the shoulder (or in toward it) in a random
direction of the arm's plane and round the base, maybe slides along what stopped it (the
reach, a joint stop, the floor, the box, the keep-out: round the base or up and down),
maybe stops; then the decisive command points within 40° of the way back in (out, from
the folded side), never into a wall the tip rests on. From there the tool point must
move at least 20 mm in 2 s — at least 5 mm where a joint stop binds as well. Where the
decisive command points is planned from an in-process run of the same loop on the same
simulated clock, so it aims from the arm's real pose.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from armjog.backends.sim import make_sim_backend
from armjog.config import load_config
from armjog.control.clock import SimClock
from armjog.control.loop import JogLoop
from armjog.core.spatial import CylindricalArm
from family_support import Segment, drive, spatial_examples, window

#: The long families run once, on the main Python (.ci/run).
pytestmark = pytest.mark.families

ARMS = spatial_examples()
IDS = [p.stem for p in ARMS]

#: Histories per arm and kind of pose.
HISTORIES = 6

#: The decisive command points within this angle of the way back (rad).
CONE = math.radians(40.0)

#: A wall within this distance of the tool point counts as one it rests on (m).
NEAR_WALL_M = 0.002

JUDGE_S = 2.0


class Planner:
    """Runs a script in-process, segment by segment, to see where the arm is."""

    def __init__(self, arm_file: Path) -> None:
        self.cfg = load_config(arm_file)
        self.clock = SimClock(self.cfg.rate_hz)
        self.loop = JogLoop(self.cfg, make_sim_backend(self.cfg, self.clock.now), self.clock)
        self.loop.connect()
        model = self.loop.settings.model
        assert isinstance(model, CylindricalArm)
        self.model = model
        self.t = 0.0
        self.segments: list[Segment] = []

    def add(self, seg: Segment) -> None:
        if seg.stop:
            self.loop.stop(at=self.t)
        else:
            self.loop.jog(seg.vx, seg.vy, seg.vz, hold=True, at=self.t)
        self.t = round(self.t + seg.seconds, 6)
        while self.clock.now() < self.t - 1e-12:
            self.clock.sleep()
            self.loop.tick()
        self.segments.append(seg)

    @property
    def q(self) -> np.ndarray:
        return np.array(self.loop.controller.q)  # type: ignore[union-attr]

    def tool(self) -> np.ndarray:
        return np.asarray(self.model.forward(self.q), dtype=float)[:3]

    def outward(self) -> np.ndarray:
        """The unit vector from the shoulder to the wrist point, in space (m/m)."""
        points = self.model.plane_points(self.q)
        su, sz = points["shoulder"]
        wu, wz = points["wrist"]
        du, dz = float(wu - su), float(wz - sz)
        yaw = float(self.q[0])
        v = np.array((du * math.cos(yaw), du * math.sin(yaw), dz))
        return v / float(np.linalg.norm(v))

    def stretched(self) -> bool:
        """Whether the pair is nearer its stretched pose than its folded one (by the
        shoulder-to-wrist distance against l1 + l2 and |l1 − l2|)."""
        points = self.model.plane_points(self.q)
        d = math.dist(points["shoulder"], points["wrist"])
        l1, l2 = self.model.pair.l1, self.model.pair.l2
        return (l1 + l2) - d < d - abs(l1 - l2)

    def walls(self) -> list[np.ndarray]:
        """The inward normals of the walls the tool point rests on."""
        p = self.tool()
        cfg = self.cfg
        out = []
        if cfg.floor is not None and p[2] - cfg.floor < NEAR_WALL_M:
            out.append(np.array((0.0, 0.0, 1.0)))
        r = math.hypot(p[0], p[1])
        if cfg.keep_out_radius is not None and r - cfg.keep_out_radius < NEAR_WALL_M and r > 0:
            out.append(np.array((p[0] / r, p[1] / r, 0.0)))
        b = cfg.box
        if b is not None:
            faces = [(0, b.x_min, b.x_max), (1, b.y_min, b.y_max), (2, b.z_min, b.z_max)]
            for axis, lo, hi in faces:
                if lo is not None and p[axis] - lo < NEAR_WALL_M:
                    out.append(np.eye(3)[axis])
                if hi is not None and hi - p[axis] < NEAR_WALL_M:
                    out.append(-np.eye(3)[axis])
        return out


def in_cone(rng: random.Random, axis: np.ndarray, walls: list[np.ndarray]) -> np.ndarray:
    """A random unit vector within :data:`CONE` of ``axis`` that points into no wall
    (``axis`` itself, or its part along the walls, if no draw does)."""
    helper = np.array((1.0, 0.0, 0.0)) if abs(axis[0]) < 0.9 else np.array((0.0, 1.0, 0.0))
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    for _ in range(200):
        # uniform over the cap: cos(theta) uniform in [cos CONE, 1]
        c = rng.uniform(math.cos(CONE), 1.0)
        s = math.sqrt(max(0.0, 1.0 - c * c))
        phi = rng.uniform(0.0, 2.0 * math.pi)
        u = c * axis + s * (math.cos(phi) * e1 + math.sin(phi) * e2)
        if all(float(u @ n) >= 0.0 for n in walls):
            return u
    u = axis.copy()
    for n in walls:
        u = u - min(0.0, float(u @ n)) * n
    return u / float(np.linalg.norm(u))


def segment(p: Planner, u: np.ndarray, seconds: float, tag: str = "") -> Segment:
    v = p.cfg.max_tip_speed * u
    return Segment(float(v[0]), float(v[1]), seconds, tag=tag, vz=float(v[2]))


def history(p: Planner, rng: random.Random, kind: str) -> None:
    """Push to the stretched (or folded) side along a random direction, maybe slide along
    what stopped it, maybe stop; then the decisive command, tagged ``judge``."""
    reach = p.model.reach
    out = p.outward()
    # the push: out from the shoulder (in toward it), tilted in the plane and round the base
    yaw = float(p.q[0])
    tangent = np.array((-math.sin(yaw), math.cos(yaw), 0.0))
    push = (1.0 if kind == "stretched" else -1.0) * out
    push = push + rng.uniform(-0.6, 0.6) * np.cross(out, tangent) + rng.uniform(-0.5, 0.5) * tangent
    push /= np.linalg.norm(push)
    p.add(segment(p, push, 1.5 * reach / p.cfg.max_tip_speed))
    if rng.random() < 0.75:  # slide: round the base, or up or down in the arm's plane
        yaw = float(p.q[0])
        tangent = np.array((-math.sin(yaw), math.cos(yaw), 0.0))
        sideways = tangent if rng.random() < 0.5 else np.cross(p.outward(), tangent)
        sideways = rng.choice((-1.0, 1.0)) * sideways / np.linalg.norm(sideways)
        p.add(segment(p, sideways, rng.uniform(0.3, 2.0)))
    if rng.random() < 0.5:
        p.add(Segment(0.0, 0.0, rng.uniform(0.1, 0.8), stop=True))
    # Inward from the stretched pose, outward from the folded one: whichever the pose is
    # nearer now (a push toward the shoulder may end stretched, held by a joint stop).
    pose = "stretched" if p.stretched() else "folded"
    back = -p.outward() if pose == "stretched" else p.outward()
    p.add(segment(p, in_cone(rng, back, p.walls()), JUDGE_S, f"judge-{pose}"))
    p.add(Segment(0.0, 0.0, 0.6, stop=True))


@pytest.mark.parametrize("kind", ["stretched", "folded"])
@pytest.mark.parametrize("arm_file", ARMS, ids=IDS)
def test_from_the_stretched_or_folded_side_a_command_back_moves_the_tip(
    arm_file: Path, kind: str, tmp_path: Path
) -> None:
    rng = random.Random(f"spatial-stuck-{arm_file.stem}-{kind}")
    p = Planner(arm_file)
    p.add(Segment(0.0, 0.0, 0.1, stop=True))
    for _ in range(HISTORIES):
        history(p, rng, kind)
    ticks, spans = drive(arm_file, p.segments, tmp_path)
    judged = 0
    for t0, t1, seg in spans:
        if not seg.tag.startswith("judge"):
            continue
        judged += 1
        start = [k for k in ticks if k["t"] <= t0 + 1e-9][-1]
        seen = window(ticks, t0, t1)
        end = seen[-1]
        moved = math.dist((start["x"], start["y"], start["z"]), (end["x"], end["y"], end["z"]))
        joint_stop = any(key.startswith("joints.") for k in seen for key in k["limits"])
        need = 0.005 if joint_stop else 0.020
        assert moved >= need, (
            f"{seg.tag} at t = {t0:.2f} s: the tool point moved {moved * 1000:.1f} mm in "
            f"{JUDGE_S} s (needs {need * 1000:.0f} mm); from {start}; ended {end}"
        )
    assert judged == HISTORIES
