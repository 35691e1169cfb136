"""Speed of the core velocity map, measured side by side in one run (issue 2, item 7).

    python benchmarks/bench_core.py [--n 1000000] [--rounds 15]

Prints, with the ratios the issue sets as targets:

(a) one scalar ``joint_rates`` call (floats in, status and speed limit included) against
    the bare closed form in pure Python with ``math`` — target ≤ 3×;
(b) a batch of ``--n`` states through ``joint_rates`` against the plain numpy vectorised
    closed form — target ≥ 2.5× the throughput;
(c) the peak memory of that batch (tracemalloc) against the bytes of its inputs plus
    outputs — target ≤ 3×;

and peers for scale: numpy's ``linalg.solve`` per state and batched, the numpy fallback
path of armjog, and roboticstoolbox / pinocchio when they are installed.

The machine is shared, so every candidate is timed in interleaved rounds (a, b, a, b, …)
and the report gives the best and the median round of each; ratios use the best rounds,
the median ratio is printed next to it.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import platform
import statistics
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

import armjog
from armjog import TwoLinkArm
from armjog.core import _batch

L1, L2 = 0.2, 0.15


# ---------------------------------------------------------------------------- baselines


def closed_form(alpha: float, beta: float, vx: float, vy: float) -> tuple[float, float]:
    """The bare exact inverse in pure Python: four sin/cos, two divisions, no checks."""
    sa = math.sin(alpha)
    ca = math.cos(alpha)
    sb = math.sin(beta)
    cb = math.cos(beta)
    sd = sb * ca - cb * sa
    return (cb * vx + sb * vy) / (L1 * sd), -(ca * vx + sa * vy) / (L2 * sd)


def closed_form_numpy(a: np.ndarray, b: np.ndarray, vx: np.ndarray, vy: np.ndarray):
    """The plain numpy vectorised closed form: the same equations on whole arrays."""
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    sd = sb * ca - cb * sa
    return (cb * vx + sb * vy) / (L1 * sd), -(ca * vx + sa * vy) / (L2 * sd)


def numpy_solve(alpha: float, beta: float, vx: float, vy: float) -> np.ndarray:
    """One 2×2 Jacobian built with numpy and solved by ``np.linalg.solve``."""
    jac = np.array(
        [
            [-L1 * math.sin(alpha), -L2 * math.sin(beta)],
            [L1 * math.cos(alpha), L2 * math.cos(beta)],
        ]
    )
    return np.linalg.solve(jac, np.array([vx, vy]))


def numpy_solve_batch(a: np.ndarray, b: np.ndarray, vx: np.ndarray, vy: np.ndarray):
    """All 2×2 systems at once: build J (n, 2, 2) and call ``np.linalg.solve``."""
    jac = np.empty((a.size, 2, 2))
    jac[:, 0, 0] = -L1 * np.sin(a)
    jac[:, 0, 1] = -L2 * np.sin(b)
    jac[:, 1, 0] = L1 * np.cos(a)
    jac[:, 1, 1] = L2 * np.cos(b)
    return np.linalg.solve(jac, np.stack([vx, vy], axis=-1)[..., None])


def peer_roboticstoolbox() -> Callable[[float, float, float, float], Any] | str:
    """robotics-toolbox's planar 2-link (serial angles) as an ETS, whose ``jacob0`` is
    its compiled fast path; then a 2×2 solve."""
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return "not installed (pip install roboticstoolbox-python)"
    ets = rtb.ET.Rz() * rtb.ET.tx(L1) * rtb.ET.Rz() * rtb.ET.tx(L2)

    def call(alpha: float, beta: float, vx: float, vy: float) -> Any:
        jac = ets.jacob0(np.array([alpha, beta - alpha]))[:2, :]
        return np.linalg.solve(jac, np.array([vx, vy]))

    return call


def peer_pinocchio() -> Callable[[float, float, float, float], Any] | str:
    """pinocchio: a 2-joint planar model, frame Jacobian of the tip, then a 2×2 solve."""
    try:
        import pinocchio as pin
    except ImportError:
        return "not installed (pip install pin)"
    model = pin.Model()
    inertia = pin.Inertia.Random()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "alpha")
    model.appendBodyToJoint(j1, inertia, pin.SE3.Identity())
    place = pin.SE3(np.eye(3), np.array([L1, 0.0, 0.0]))
    j2 = model.addJoint(j1, pin.JointModelRZ(), place, "beta")
    model.appendBodyToJoint(j2, inertia, pin.SE3.Identity())
    tip = model.addFrame(
        pin.Frame(
            "tip", j2, 0, pin.SE3(np.eye(3), np.array([L2, 0.0, 0.0])), pin.FrameType.OP_FRAME
        )
    )
    data = model.createData()
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def call(alpha: float, beta: float, vx: float, vy: float) -> Any:
        q = np.array([alpha, beta - alpha])
        jac = pin.computeFrameJacobian(model, data, q, tip, frame)[:2, :]
        return np.linalg.solve(jac, np.array([vx, vy]))

    return call


def one_thread(fn: Callable[[], Any]) -> Any:
    """``fn()`` with numba's parallel loops on one thread (shows what the second adds)."""
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return fn()
    finally:
        numba.set_num_threads(threads)


# ---------------------------------------------------------------------------- timing


def interleaved(
    candidates: dict[str, Callable[[], Any]], rounds: int, per_round: int
) -> dict[str, list[float]]:
    """Seconds per call of each candidate, one sample per round, candidates interleaved."""
    samples: dict[str, list[float]] = {name: [] for name in candidates}
    for fn in candidates.values():  # warm up (and compile / load what needs it)
        fn()
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(rounds):
            for name, fn in candidates.items():
                t0 = time.perf_counter()
                for _ in range(per_round):
                    fn()
                samples[name].append((time.perf_counter() - t0) / per_round)
    finally:
        if gc_was_enabled:
            gc.enable()
    return samples


def summary(samples: list[float]) -> tuple[float, float]:
    return min(samples), statistics.median(samples)


def fmt_time(seconds: float) -> str:
    if seconds < 1e-6:
        return f"{seconds * 1e9:8.0f} ns"
    if seconds < 1e-3:
        return f"{seconds * 1e6:8.2f} µs"
    return f"{seconds * 1e3:8.2f} ms"


def report(title: str, samples: dict[str, list[float]], reference: str, per: int = 1) -> None:
    print(f"\n{title}")
    ref_best, ref_median = summary(samples[reference])
    for name, values in samples.items():
        best, median = summary(values)
        rate = f"  {per / best / 1e6:7.1f} M states/s" if per > 1 else ""
        print(
            f"  {name:44s} best {fmt_time(best)}  median {fmt_time(median)}{rate}"
            f"   ×{best / ref_best:5.2f} (median ×{median / ref_median:5.2f})"
        )


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} logical CPUs; Python {platform.python_version()}, "
        f"numpy {np.__version__}, armjog {armjog.__version__}"
    )


def load() -> str:
    """The 1-minute load average: other work on the machine slows every candidate."""
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except (AttributeError, OSError):
        return "unknown"


# ---------------------------------------------------------------------------- main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="batch size (states)")
    parser.add_argument("--rounds", type=int, default=15, help="interleaved rounds")
    args = parser.parse_args()

    print("armjog core benchmark")
    print(f"machine: {machine()}")
    print(f"load average at start: {load()}")
    compiled = _batch.numba_available()
    if compiled:
        import numba

        print(f"numba {numba.__version__}: {numba.get_num_threads()} threads")
    else:
        print("numba: not available, armjog uses its numpy path")

    arm = TwoLinkArm(L1, L2)
    jr = arm.joint_rates
    a0, b0, vx0, vy0 = math.radians(30), math.radians(75), 0.05, 0.0
    max_rate = math.radians(90)
    assert jr(a0, b0, vx0, vy0, max_rate)[:2] == closed_form(a0, b0, vx0, vy0)

    # (a) scalar ----------------------------------------------------------------------
    candidates: dict[str, Callable[[], Any]] = {
        "closed form, pure Python + math": lambda: closed_form(a0, b0, vx0, vy0),
        "armjog joint_rates(…, max_rate=float)": lambda: jr(a0, b0, vx0, vy0, max_rate),
        "armjog joint_rates(…) (no limit)": lambda: jr(a0, b0, vx0, vy0),
        "numpy linalg.solve on the 2×2": lambda: numpy_solve(a0, b0, vx0, vy0),
    }
    skipped = []
    for name, make in (("roboticstoolbox", peer_roboticstoolbox), ("pinocchio", peer_pinocchio)):
        peer = make()
        if isinstance(peer, str):
            skipped.append(f"{name}: {peer}")
        else:
            # A peer answers in serial angles: (dα/dt, dβ_rel/dt), dβ_rel = dβ − dα.
            got = peer(a0, b0, vx0, vy0)
            want = closed_form(a0, b0, vx0, vy0)
            assert np.allclose([got[0], got[0] + got[1]], want, rtol=1e-9), (name, got, want)
            candidates[f"{name}: Jacobian + solve"] = lambda peer=peer: peer(a0, b0, vx0, vy0)
    scalar = interleaved(candidates, args.rounds, per_round=20_000)
    report("(a) one scalar call, floats in", scalar, "closed form, pure Python + math")
    for line in skipped:
        print(f"  (skipped {line})")
    ratio_a = min(scalar["armjog joint_rates(…, max_rate=float)"]) / min(
        scalar["closed form, pure Python + math"]
    )

    # (b) batch -----------------------------------------------------------------------
    n = args.n
    rng = np.random.default_rng(2016)
    a = rng.uniform(-math.pi, math.pi, n)
    b = rng.uniform(-math.pi, math.pi, n)
    vx = rng.normal(0.0, 0.05, n)
    vy = rng.normal(0.0, 0.05, n)
    t0 = time.perf_counter()
    first = arm.joint_rates(a, b, vx, vy, max_rate)
    first_call = time.perf_counter() - t0
    near = np.count_nonzero(first.status_code)
    print(
        f"\n(b) batch of {n:,} uniformly random states ({near / n:.1%} in the damping band); "
        f"first call {first_call * 1e3:.0f} ms (includes compiling or loading the kernel)"
    )
    checked = armjog.core._validate.as_float_arrays(alpha=a, beta=b, vx=vx, vy=vy)

    def armjog_batch() -> Any:
        return arm.joint_rates(a, b, vx, vy, max_rate)

    batch: dict[str, Callable[[], Any]] = {
        "plain numpy closed form": lambda: closed_form_numpy(a, b, vx, vy),
        "armjog joint_rates(arrays, max_rate=float)": armjog_batch,
    }
    if compiled:
        batch["armjog joint_rates, numba on 1 thread"] = lambda: one_thread(armjog_batch)
    batch["armjog numpy path (no numba)"] = lambda: _batch.joint_rates_numpy(
        arm, *checked, (max_rate, max_rate)
    )
    batch["numpy linalg.solve, batched"] = lambda: numpy_solve_batch(a, b, vx, vy)
    times = interleaved(batch, args.rounds, per_round=1)
    report(f"    time per batch of {n:,}", times, "plain numpy closed form", per=n)
    ratio_b = min(times["plain numpy closed form"]) / min(
        times["armjog joint_rates(arrays, max_rate=float)"]
    )
    median_b = statistics.median(times["plain numpy closed form"]) / statistics.median(
        times["armjog joint_rates(arrays, max_rate=float)"]
    )

    # (c) memory ----------------------------------------------------------------------
    io_bytes = sum(x.nbytes for x in (a, b, vx, vy))
    out_bytes = sum(getattr(first, f).nbytes for f in ("alpha_rate", "beta_rate", "scale"))
    out_bytes += first.achieved_vx.nbytes + first.achieved_vy.nbytes + first.status_code.nbytes
    del first
    print(
        f"\n(c) peak memory of the batch (tracemalloc; inputs {io_bytes / 1e6:.0f} MB + "
        f"outputs {out_bytes / 1e6:.0f} MB = {(io_bytes + out_bytes) / 1e6:.0f} MB)"
    )
    peaks = {}
    for name, fn in (
        ("armjog joint_rates", armjog_batch),
        ("armjog numpy path (no numba)", batch["armjog numpy path (no numba)"]),
        ("plain numpy closed form", batch["plain numpy closed form"]),
    ):
        gc.collect()
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
        result = fn()
        peak = tracemalloc.get_traced_memory()[1] - base
        tracemalloc.stop()
        del result
        peaks[name] = (io_bytes + peak) / (io_bytes + out_bytes)
        print(
            f"  {name:44s} allocates at most {peak / 1e6:6.0f} MB; with the inputs "
            f"{(io_bytes + peak) / 1e6:4.0f} MB = ×{peaks[name]:.2f} of inputs + outputs"
        )

    print(f"\nload average at end: {load()}")
    print("summary (target in brackets)")
    print(f"  (a) scalar call / bare closed form:     ×{ratio_a:.2f}   [≤ 3]")
    print(
        f"  (b) batch throughput / plain numpy:     ×{ratio_b:.2f}   [≥ 2.5]"
        f" (median ×{median_b:.2f})"
    )
    print(f"  (c) batch peak / (inputs + outputs):    ×{peaks['armjog joint_rates']:.2f}   [≤ 3]")


if __name__ == "__main__":
    main()
