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
path of armjog, and roboticstoolbox / pinocchio when they are installed. Then the same for
the spatial model (:class:`armjog.core.spatial.CylindricalArm` on the SO-101's geometry,
wrist tool, x, y, z and pitch):

(d) one scalar ``joint_rates`` call against the bare closed form of the same maths in pure
    Python — target ≤ 3× — with pinocchio (frame Jacobian + solve) and placo (one IK
    solve) as peers where installed (``pip install pin placo``);
(e) a batch of ``--n`` spatial states against the plain numpy closed form — target ≥ 2.5×.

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
from armjog.core.spatial import CylindricalArm
from machine_info import cpu_name

L1, L2 = 0.2, 0.15

#: The SO-101 (examples/so101_feetech.toml): the pair, the shoulder's and the tool's offsets.
SO101 = dict(l1=0.116, l2=0.135, radial=0.0304, height=0.119, tool=0.1592, lateral=-0.0002)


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


def spatial_closed_form(
    psi: float, alpha: float, beta: float, theta: float, vx: float, vy: float, vz: float, pr: float
) -> tuple[float, float, float, float]:
    """The bare exact inverse of the SO-101's map in pure Python: the yaw from the
    tangential velocity, the pair's 2×2 on the radial and vertical velocity less the tool's
    share, the wrist from the pitch rate. Relative elbow; no bands, no checks."""
    g = SO101
    b = alpha + beta
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(b), math.cos(b)
    sp, cp = math.sin(psi), math.cos(psi)
    phi = b + theta
    sf, cf = g["tool"] * math.sin(phi), g["tool"] * math.cos(phi)
    u = g["radial"] + g["l1"] * ca + g["l2"] * cb + cf
    yr = (cp * vy - sp * vx) / u
    vr = cp * vx + sp * vy + sf * pr + g["lateral"] * yr
    vzw = vz - cf * pr
    sd = sb * ca - cb * sa
    ar = (cb * vr + sb * vzw) / (g["l1"] * sd)
    br = -(ca * vr + sa * vzw) / (g["l2"] * sd)
    return yr, ar, br - ar, pr - br


def spatial_closed_form_numpy(psi, a, b, th, vx, vy, vz, pr):  # type: ignore[no-untyped-def]
    """The same on whole arrays with numpy."""
    g = SO101
    b = a + b
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    sp, cp = np.sin(psi), np.cos(psi)
    phi = b + th
    sf, cf = g["tool"] * np.sin(phi), g["tool"] * np.cos(phi)
    u = g["radial"] + g["l1"] * ca + g["l2"] * cb + cf
    yr = (cp * vy - sp * vx) / u
    vr = cp * vx + sp * vy + sf * pr + g["lateral"] * yr
    vzw = vz - cf * pr
    sd = sb * ca - cb * sa
    ar = (cb * vr + sb * vzw) / (g["l1"] * sd)
    br = -(ca * vr + sa * vzw) / (g["l2"] * sd)
    return yr, ar, br - ar, pr - br


def spatial_peer_pinocchio() -> Callable[..., Any] | str:
    """pinocchio: the SO-101 as a yaw (RZ) and three RY joints with the shoulder's and the
    tool's offsets; the tool frame's Jacobian (LOCAL_WORLD_ALIGNED), its linear rows and
    the pitch row (−left · ω), then a 4×4 solve. Its RY angles are armjog's negated (a
    turn about +y lowers the arm)."""
    try:
        import pinocchio as pin
    except ImportError:
        return "not installed (pip install pin)"
    g = SO101
    model = pin.Model()
    inertia = pin.Inertia.Random()
    joint = 0
    placements = [(0.0, 0.0, 0.0), (g["radial"], 0.0, g["height"]), (g["l1"], 0.0, 0.0)]
    placements.append((g["l2"], 0.0, 0.0))
    for k, xyz in enumerate(placements):
        kind = pin.JointModelRZ() if k == 0 else pin.JointModelRY()
        joint = model.addJoint(joint, kind, pin.SE3(np.eye(3), np.array(xyz)), f"j{k}")
        model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
    place = pin.SE3(np.eye(3), np.array([g["tool"], g["lateral"], 0.0]))
    tool = model.addFrame(pin.Frame("tool", joint, 0, place, pin.FrameType.OP_FRAME))
    data = model.createData()
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def call(psi, alpha, beta, theta, vx, vy, vz, pr):  # type: ignore[no-untyped-def]
        q = np.array([psi, -alpha, -beta, -theta])
        jac = pin.computeFrameJacobian(model, data, q, tool, frame)
        left = np.array([-math.sin(psi), math.cos(psi), 0.0])
        a = np.vstack([jac[:3], -left @ jac[3:]])
        x = np.linalg.solve(a, np.array([vx, vy, vz, pr]))
        return x[0], -x[1], -x[2], -x[3]

    return call


SO101_URDF = """<?xml version="1.0"?>
<robot name="so101_model">
  <link name="base"/><link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <link name="tool"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l0"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="10"/></joint>
  <joint name="alpha" type="revolute"><parent link="l0"/><child link="l1"/>
    <origin xyz="{radial} 0 {height}"/><axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="10"/></joint>
  <joint name="beta" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="{l1} 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="10"/></joint>
  <joint name="wrist" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="{l2} 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="10"/></joint>
  <joint name="tool_frame" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="{tool} {lateral} 0"/></joint>
</robot>
"""


def spatial_peer_placo() -> Callable[..., Any] | str:
    """placo: the SO-101 from a URDF (armjog's angles: axes about −y), one IK solve of a
    position task on the tool frame plus a pitch (orientation) task, from the current pose."""
    try:
        import placo
    except ImportError:
        return "not installed (pip install placo)"
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
        f.write(SO101_URDF.format(**SO101))
    robot = placo.RobotWrapper(f.name, placo.Flags.ignore_collisions)
    os.unlink(f.name)
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(True)
    solver.dt = 0.01
    target = robot.get_T_world_frame("tool")
    task = solver.add_position_task("tool", target[:3, 3])
    orient = solver.add_orientation_task("tool", target[:3, :3])
    orient.configure("pitch", "soft", 1e-3)

    def call(psi, alpha, beta, theta, vx, vy, vz, pr):  # type: ignore[no-untyped-def]
        task.target_world = task.target_world + 0.01 * np.array([vx, vy, vz])
        solver.solve(True)
        robot.update_kinematics()

    for name, q in zip(("yaw", "alpha", "beta", "wrist"), (0.3, 0.9, -1.6, 0.7), strict=True):
        robot.set_joint(name, q)
    robot.update_kinematics()
    task.target_world = robot.get_T_world_frame("tool")[:3, 3]
    orient.R_world_frame = robot.get_T_world_frame("tool")[:3, :3]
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
    return (
        f"{cpu_name()}, {os.cpu_count()} logical CPUs; Python {platform.python_version()}, "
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

    ratio_d, ratio_e, median_e = spatial(args)

    print(f"\nload average at end: {load()}")
    print("summary (target in brackets)")
    print(f"  (a) scalar call / bare closed form:     ×{ratio_a:.2f}   [≤ 3]")
    print(
        f"  (b) batch throughput / plain numpy:     ×{ratio_b:.2f}   [≥ 2.5]"
        f" (median ×{median_b:.2f})"
    )
    print(f"  (c) batch peak / (inputs + outputs):    ×{peaks['armjog joint_rates']:.2f}   [≤ 3]")
    print(f"  (d) spatial call / bare closed form:    ×{ratio_d:.2f}   [≤ 3]")
    print(
        f"  (e) spatial batch / plain numpy:        ×{ratio_e:.2f}   [≥ 2.5]"
        f" (median ×{median_e:.2f})"
    )


def spatial(args: argparse.Namespace) -> tuple[float, float, float]:
    """(d) and (e): the spatial model on the SO-101's geometry."""
    g = SO101
    arm = CylindricalArm(
        g["l1"], g["l2"], "relative", shoulder_radial=g["radial"], shoulder_height=g["height"],
        tool="wrist", tool_length=g["tool"], tool_lateral=g["lateral"],
    )  # fmt: skip
    jr = arm.joint_rates
    q0 = (0.3, 0.9, -1.6, 0.7)
    v0 = (0.03, -0.02, 0.04, 0.1)
    max_rate = math.radians(90)
    r = jr(*q0[:3], *v0[:3], wrist=q0[3], pitch_rate=v0[3], max_rate=max_rate)
    want = spatial_closed_form(*q0, *v0)
    assert np.allclose(r[:4], want, rtol=1e-12, atol=0.0), (r, want)

    candidates: dict[str, Callable[[], Any]] = {
        "closed form, pure Python + math": lambda: spatial_closed_form(*q0, *v0),
        "armjog joint_rates(…, max_rate=float)": lambda: jr(
            q0[0], q0[1], q0[2], v0[0], v0[1], v0[2], wrist=q0[3], pitch_rate=v0[3],
            max_rate=max_rate,
        ),
        "armjog joint_rates(…) (no limit)": lambda: jr(
            q0[0], q0[1], q0[2], v0[0], v0[1], v0[2], wrist=q0[3], pitch_rate=v0[3]
        ),
        "numpy linalg.solve on armjog's 4×4 Jacobian": lambda: np.linalg.solve(
            arm.jacobian(q0), np.array(v0)
        ),
    }  # fmt: skip
    skipped = []
    for name, make, what in (
        ("pinocchio", spatial_peer_pinocchio, "frame Jacobian + solve"),
        ("placo", spatial_peer_placo, "one IK solve"),
    ):
        peer = make()
        if isinstance(peer, str):
            skipped.append(f"{name}: {peer}")
            continue
        got = peer(*q0, *v0)
        if got is not None:  # pinocchio answers the same rates
            assert np.allclose(got, want, rtol=1e-9), (name, got, want)
        candidates[f"{name}: {what}"] = lambda peer=peer: peer(*q0, *v0)
    scalar = interleaved(candidates, args.rounds, per_round=10_000)
    report(
        "(d) spatial (SO-101: yaw, pair, wrist pitch): one scalar call, floats in",
        scalar,
        "closed form, pure Python + math",
    )
    for line in skipped:
        print(f"  (skipped {line})")
    ratio_d = min(scalar["armjog joint_rates(…, max_rate=float)"]) / min(
        scalar["closed form, pure Python + math"]
    )

    n = args.n
    rng = np.random.default_rng(2026)
    qs = [rng.uniform(-math.pi, math.pi, n) for _ in range(4)]
    vs = [rng.normal(0.0, 0.05, n) for _ in range(4)]
    first = jr(*qs[:3], *vs[:3], wrist=qs[3], pitch_rate=vs[3], max_rate=max_rate)
    banded = np.count_nonzero(first.status_code) + np.count_nonzero(first.axis_code)
    print(f"\n(e) spatial batch of {n:,} uniformly random states ({banded / n:.1%} in a band)")
    del first
    batch: dict[str, Callable[[], Any]] = {
        "plain numpy closed form": lambda: spatial_closed_form_numpy(*qs, *vs),
        "armjog joint_rates(arrays, max_rate=float)": lambda: jr(
            *qs[:3], *vs[:3], wrist=qs[3], pitch_rate=vs[3], max_rate=max_rate
        ),
    }
    times = interleaved(batch, max(3, args.rounds // 3), per_round=1)
    report(f"    time per batch of {n:,}", times, "plain numpy closed form", per=n)
    a_, b_ = times["plain numpy closed form"], times["armjog joint_rates(arrays, max_rate=float)"]
    return ratio_d, min(a_) / min(b_), statistics.median(a_) / statistics.median(b_)


if __name__ == "__main__":
    main()
