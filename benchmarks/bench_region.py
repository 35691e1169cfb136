"""The reachable region of each spatial example arm's plane, measured side by side in one
run: the page's vectorised grid (``reachable_grid``: ``allowed_many`` through
``CylindricalArm.inverse_many``) against the per-point check (``allowed`` on each cell's
centre, the scalar inverse), at the page's resolution (``PLANE_CELLS``).

    python benchmarks/bench_region.py [--rounds 3]

Rounds are interleaved (vectorised, per point, vectorised, …); the report gives the best
round of each, their ratio, and that both give the same cells. Then the planner's inverse
of a long path (``--samples`` samples of a line between two poses, each sample from the
side of the yaw axis the one before is on) on arrays against sample by sample.
"""

from __future__ import annotations

import argparse
import base64
import time
from pathlib import Path
from typing import Any

import numpy as np

from armjog.config import ArmConfig, load_config
from armjog.moves.planner import Planner
from armjog.moves.reach import allowed
from armjog.server.region import plane_point, plane_settings, reachable_grid
from machine_info import describe, load_average

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SPATIAL = ("so101_feetech.toml", "mearm_pca9685.toml", "pincherx100_dynamixel.toml")


def per_point(config: ArmConfig, grid: dict[str, Any]) -> list[bool]:
    settings = plane_settings(config)
    out = []
    for j in range(grid["rows"]):
        for i in range(grid["cols"]):
            u = grid["x_min"] + (i + 0.5) * grid["cell"]
            z = grid["y_min"] + (j + 0.5) * grid["cell"]
            out.append(allowed(settings, plane_point(grid, u, z), -1.0 if u < 0.0 else 1.0))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--samples", type=int, default=20000)
    args = parser.parse_args()
    print(f"{describe()}; load average {load_average()}")
    for name in SPATIAL:
        config = load_config(EXAMPLES / name)
        fast, slow = [], []
        grid = reachable_grid(config)
        cells = grid["cols"] * grid["rows"]
        for _ in range(args.rounds):
            t = time.perf_counter()
            grid = reachable_grid(config)
            fast.append(time.perf_counter() - t)
            t = time.perf_counter()
            mask = per_point(config, grid)
            slow.append(time.perf_counter() - t)
        bits = np.unpackbits(np.frombuffer(base64.b64decode(grid["bits"]), dtype=np.uint8))
        same = bits[:cells].astype(bool).tolist() == mask
        print(
            f"{name:28s} {grid['cols']}x{grid['rows']} cells: vectorised {min(fast) * 1e3:7.1f} ms"
            f"  per point {min(slow) * 1e3:8.1f} ms  ratio {min(slow) / min(fast):6.1f}x"
            f"  same cells: {same}"
        )
    for name in SPATIAL:
        planner = Planner(load_config(EXAMPLES / name))
        model = planner.model
        q0 = np.array([0.3, 0.9, -1.2, 0.2][: len(model.joint_names)])
        q1 = np.array([-0.6, 0.5, -0.4, -0.3][: len(model.joint_names)])
        s = np.linspace(0.0, 1.0, args.samples)[:, None]
        points = model.forward(q0) + s * (model.forward(q1) - model.forward(q0))
        fast, slow = [], []
        for _ in range(args.rounds):
            t = time.perf_counter()
            q, _out = planner._inverse(points, 1.0, q0)
            fast.append(time.perf_counter() - t)
            t = time.perf_counter()
            each, _out = planner._inverse_each(points, 1.0, q0)
            slow.append(time.perf_counter() - t)
        print(
            f"{name:28s} path of {args.samples} samples: arrays {min(fast) * 1e3:7.1f} ms"
            f"  per sample {min(slow) * 1e3:8.1f} ms  ratio {min(slow) / min(fast):6.1f}x"
            f"  largest difference {float(np.abs(q - each).max()):.1e} rad"
        )


if __name__ == "__main__":
    main()
