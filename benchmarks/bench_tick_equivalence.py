"""Controller ticks of two versions of the code compared: the same seeded streams give
the same ticks.

A change made for speed must not change what the controller does. This records, over
seeded random command streams, every tick (joint angles, rates, task point, reference,
command, status, limits, scale, relaxed) on every example arm, the fuzz test's two
test arms and the desk arm with a coupled motor range, and compares two recordings:
statuses, limits and the relaxed flag equal, numbers within a tolerance (the worst
differences are printed).

    python benchmarks/bench_tick_equivalence.py --record old.pickle   # with the old code
    python benchmarks/bench_tick_equivalence.py --compare old.pickle  # with the new

``--against SRC`` does both in one run: it records with the package under SRC (a source
directory holding ``armjog``) in a child process, then compares the code here with it.
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tests"))

#: One tick: q, rate, p, ref, v (tuples of floats), status, limits, scale, relaxed.
TickRecord = tuple[Any, ...]


def arms() -> dict[str, tuple[Any, tuple[Any, ...]]]:
    """Every arm to run: (config, extra limits) by name."""
    import numpy as np

    from armjog.config import load_config
    from armjog.control.limits import MotorRange
    from jog_support import BOXED, DESK, RELATIVE, config_from

    out: dict[str, tuple[Any, tuple[Any, ...]]] = {}
    for path in sorted((ROOT / "examples").glob("*.toml")):
        if not path.name.endswith(".program.toml"):
            out[path.stem] = (load_config(path), ())
    out["relative"] = (RELATIVE, ())
    out["boxed"] = (BOXED, ())
    desk = config_from(DESK)
    motor = MotorRange(
        "elbow motor",
        ("backend.beta.pulse_min_us", "backend.beta.pulse_max_us"),
        np.array((-1.0, 1.0)),
        math.radians(-150.0),
        math.radians(-20.0),
        math.radians(360.0),
    )
    out["desk_motor"] = (desk, (motor,))
    return out


def start_pose(cfg: Any, ctl: Any, rng: random.Random) -> list[float]:
    """A random allowed pose near the stretched or folded pose or a joint stop (the
    fuzz test's kinds of start), any joint count."""
    names = ctl.model.joint_names
    joints = [cfg.joints[n] for n in names]
    lo = [j.min_rad for j in joints]
    hi = [j.max_rad for j in joints]
    c = ctl.model.pair_angle.tolist()
    pair = 0 if len(names) == 2 else 1  # the in-plane pair's first joint
    for _ in range(100_000):
        q = [rng.uniform(a, b) for a, b in zip(lo, hi, strict=True)]
        kind = rng.randrange(4)
        if kind < 2:
            want = (0.0 if kind == 0 else math.pi) + rng.uniform(-0.1, 0.1)
            j = pair + 1
            q[j] += want - sum(a * b for a, b in zip(c, q, strict=True))
            mid = 0.5 * (lo[j] + hi[j])
            q[j] += 2.0 * math.pi * round((mid - q[j]) / (2 * math.pi))
        elif kind == 2:
            i = rng.randrange(len(q))
            q[i] = rng.choice((lo[i] + rng.uniform(0, 0.05), hi[i] - rng.uniform(0, 0.05)))
        inside = all(a <= x <= b for a, x, b in zip(lo, q, hi, strict=True))
        if inside and not ctl.broken(q):
            return q
    raise AssertionError("no allowed start pose")


def record_tick(t: Any) -> TickRecord:
    return (
        tuple(t.q.tolist()),
        tuple(t.rate.tolist()),
        tuple(t.p.tolist()),
        tuple(t.ref.tolist()),
        tuple(t.v.tolist()),
        t.status,
        tuple(t.limits),
        float(t.scale),
        bool(t.relaxed),
    )


def stream(name: str, cfg: Any, extra: tuple[Any, ...], n_ticks: int) -> list[TickRecord]:
    """``n_ticks`` ticks of seeded random histories on one arm: random start poses,
    jog commands in any direction up to twice the speed limit held 0.05 to 1.5 s, stops
    between, and now and then a planned stretch (``track``) toward a nearby point."""
    from armjog.control.controller import JogController

    rng = random.Random(f"equivalence-{name}")
    out: list[TickRecord] = []
    dt = cfg.dt
    while len(out) < n_ticks:
        ctl = JogController(cfg, [cfg.start[n] for n in _names(cfg)], extra_limits=extra)
        ctl.reset(start_pose(cfg, ctl, rng))
        task = len(ctl.model.task_names)
        for _ in range(rng.randint(5, 30)):
            ticks = max(1, round(rng.uniform(0.05, 1.5) / dt))
            kind = rng.random()
            if kind < 0.1:  # a planned stretch: the reference placed along a line
                p0 = ctl.p.tolist()
                u = [rng.gauss(0.0, 1.0) for _ in range(len(ctl.model.tip_axes))]
                norm = math.hypot(*u) or 1.0
                speed = rng.uniform(0.2, 1.0) * ctl.v_max
                for k in range(1, ticks + 1):
                    goal = list(p0)
                    for i, axis in enumerate(ctl.model.tip_axes):
                        goal[axis] += u[i] / norm * speed * k * dt
                    out.append(record_tick(ctl.track(*goal[: len(u)], dt=dt)))
                continue
            v = [0.0] * task
            if kind >= 0.28:
                u = [rng.gauss(0.0, 1.0) for _ in range(len(ctl.model.tip_axes))]
                norm = math.hypot(*u) or 1.0
                s = rng.uniform(0.0, 2.0) * ctl.v_max
                for i, axis in enumerate(ctl.model.tip_axes):
                    v[axis] = u[i] / norm * s
                if ctl._pitch is not None and rng.random() < 0.5:
                    v[ctl._pitch] = rng.uniform(-2.0, 2.0) * ctl.w_max
            for _ in range(ticks):
                out.append(record_tick(ctl.step(*v, dt=dt)))
    return out[:n_ticks]


def bench_stream(n_ticks: int) -> list[TickRecord]:
    """bench_loop's command stream on the desk arm."""
    sys.path.insert(0, str(HERE))
    from armjog.config import default_config
    from armjog.control.controller import JogController
    from bench_loop import command

    cfg = default_config()
    ctl = JogController(cfg, cfg.start["alpha"], cfg.start["beta"])
    return [record_tick(ctl.step(*command(i), cfg.dt)) for i in range(n_ticks)]


def _names(cfg: Any) -> tuple[str, ...]:
    model = cfg.spatial_model
    return model.joint_names if model is not None else ("alpha", "beta")


def record(planar_ticks: int, spatial_ticks: int) -> dict[str, list[TickRecord]]:
    out = {"bench_loop": bench_stream(planar_ticks)}
    for name, (cfg, extra) in arms().items():
        n = spatial_ticks if cfg.spatial_model is not None else planar_ticks
        out[name] = stream(name, cfg, extra, n)
    return out


def compare(old: dict[str, list[TickRecord]], new: dict[str, list[TickRecord]], tol: float) -> bool:
    """Print, per stream, the ticks compared, the first that differs in kind and the
    worst numeric differences; True when every stream agrees."""
    ok = True
    total = 0
    fields = ("q", "rate", "p", "ref", "v")
    for name, a in old.items():
        b = new.get(name)
        if b is None or len(a) != len(b):
            print(f"{name}: streams of different lengths")
            ok = False
            continue
        worst = dict.fromkeys(fields, 0.0)
        differ = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            for f, u, w in zip(fields, x[:5], y[:5], strict=True):
                d = max((abs(p - q) for p, q in zip(u, w, strict=True)), default=0.0)
                worst[f] = max(worst[f], d)
            if x[5:7] != y[5:7] or x[8] != y[8]:
                differ.append(i)
        total += len(a)
        agrees = not differ and worst["q"] <= tol
        ok = ok and agrees
        first = ""
        if differ:
            i = differ[0]
            first = f"; first at tick {i}: {a[i][5:9]} against {b[i][5:9]}"
        print(
            f"{name:24s} {len(a):6d} ticks, {len(differ)} differ in status/limits/relaxed, "
            f"worst |dq| {worst['q']:.1e} rad, |drate| {worst['rate']:.1e} rad/s, "
            f"|dp| {worst['p']:.1e} m{first}"
        )
    print(f"{total} ticks compared: {'equal' if ok else 'DIFFERENT'}")
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", type=Path, help="write this version's ticks here")
    parser.add_argument("--compare", type=Path, help="compare this version with a recording")
    parser.add_argument("--against", type=Path, help="record with the package under SRC first")
    parser.add_argument("--ticks", type=int, default=6000, help="per planar arm")
    parser.add_argument("--spatial-ticks", type=int, default=3000, help="per cylindrical arm")
    parser.add_argument("--tol", type=float, default=1e-12, help="on the joints, rad")
    args = parser.parse_args()
    if args.record is not None:
        t0 = time.process_time()
        with args.record.open("wb") as f:
            pickle.dump(record(args.ticks, args.spatial_ticks), f)
        print(f"recorded in {time.process_time() - t0:.1f} s of CPU")
        return
    path = args.compare
    if args.against is not None:
        path = Path(tempfile.mkdtemp()) / "old.pickle"
        env = {**os.environ, "PYTHONPATH": str(args.against.resolve())}
        cmd = [sys.executable, __file__, "--record", str(path)]
        cmd += ["--ticks", str(args.ticks), "--spatial-ticks", str(args.spatial_ticks)]
        subprocess.run(cmd, env=env, check=True)
    if path is None:
        parser.error("give --record, --compare or --against")
    with path.open("rb") as f:
        old = pickle.load(f)
    t0 = time.process_time()
    new = record(args.ticks, args.spatial_ticks)
    print(f"this version: {time.process_time() - t0:.1f} s of CPU")
    sys.exit(0 if compare(old, new, args.tol) else 1)


if __name__ == "__main__":
    main()
