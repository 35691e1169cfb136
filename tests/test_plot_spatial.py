"""Pictures of cylindrical arms: the drawn geometry is checked against the model.

The workspace's region is computed on a grid by the closed-form inverse; here it is
checked against the model's forward kinematics sampled over the joint ranges, and the
figure's artists against the limits they draw.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
from PIL import Image

from armjog.config import load_config
from armjog.plot.spatial import plane_region, spatial_of, start_q, top_region, workspace_figure

ROOT = Path(__file__).resolve().parent.parent
ARMJOG = [sys.executable, "-m", "armjog.cli.main"]
SPATIAL = ("so101_feetech", "mearm_pca9685", "pincherx100_dynamixel")
RESOLUTION = 240


def _armjog(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND")}
    return subprocess.run(
        [*ARMJOG, *args], cwd=cwd, capture_output=True, text=True, timeout=120, env=env
    )


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.mod(a + math.pi, 2 * math.pi) - math.pi


def _forward_samples(name: str, pitch: float, n: int = 500) -> np.ndarray:
    """Tool points (u, z) of the model's forward kinematics over a grid of the pair's
    joint ranges, the wrist set for ``pitch``, kept where every limit holds."""
    config = load_config(ROOT / "examples" / f"{name}.toml")
    model = config.spatial_model
    assert model is not None
    names = model.joint_names
    ja, jb = config.joints[names[1]], config.joints[names[2]]
    a, b = np.meshgrid(
        np.linspace(ja.min_rad, ja.max_rad, n), np.linspace(jb.min_rad, jb.max_rad, n)
    )
    a, b = a.ravel(), b.ravel()
    q = [np.zeros_like(a), a, b]
    ok = np.ones(a.shape, dtype=bool)
    if model.has_wrist:
        w = _wrap(np.asarray(model.wrist_from_pitch(a, b, pitch)))
        jw = config.joints[names[3]]
        ok &= (w >= jw.min_rad) & (w <= jw.max_rad)
        q.append(w)
    u, z = model.plane_points(np.stack(q, axis=-1))["tool"]
    link = np.asarray(model.pair.to_absolute(a, b)) - a
    if config.link_angle_min is not None:
        ok &= link >= config.link_angle_min
    if config.link_angle_max is not None:
        ok &= link <= config.link_angle_max
    if config.floor is not None:
        ok &= z >= config.floor
    if config.box is not None and config.box.z_min is not None:
        ok &= (z >= config.box.z_min) & (z <= config.box.z_max)
    if config.keep_out_radius is not None:
        ok &= np.hypot(u, model.tool_lateral) >= config.keep_out_radius
    return np.stack([u[ok], z[ok]], axis=-1)


@pytest.mark.parametrize("name", SPATIAL)
def test_plane_region_is_what_the_forward_kinematics_reach(name: str) -> None:
    config = load_config(ROOT / "examples" / f"{name}.toml")
    model, lim = spatial_of(config)
    pitch = float(model.forward(start_q(config, model))[3]) if model.has_wrist else 0.0
    plane = plane_region(model, lim, pitch, RESOLUTION)
    step = max(plane.u[1] - plane.u[0], plane.z[1] - plane.z[0])
    gu, gz = np.meshgrid(plane.u, plane.z)
    region = np.stack([gu[plane.reachable], gz[plane.reachable]], axis=-1)
    samples = _forward_samples(name, pitch)
    assert len(samples) > 1000 and len(region) > 1000
    # The extreme points agree within a grid step and a half.
    for k in (0, 1):
        assert abs(region[:, k].max() - samples[:, k].max()) < 1.5 * step
        assert abs(region[:, k].min() - samples[:, k].min()) < 1.5 * step
    # Every sampled pose lands on (or next to) a reachable cell.
    iu = np.rint((samples[:, 0] - plane.u[0]) / (plane.u[1] - plane.u[0])).astype(int)
    iz = np.rint((samples[:, 1] - plane.z[0]) / (plane.z[1] - plane.z[0])).astype(int)
    mask = plane.reachable
    near = np.zeros(len(samples), dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            near |= mask[
                np.clip(iz + di, 0, mask.shape[0] - 1), np.clip(iu + dj, 0, mask.shape[1] - 1)
            ]
    assert near.mean() > 0.999
    # And every reachable cell is near a sampled pose (the region is no larger).
    from_samples = np.zeros_like(mask)
    from_samples[np.clip(iz, 0, mask.shape[0] - 1), np.clip(iu, 0, mask.shape[1] - 1)] = True
    grown = from_samples.copy()
    for di in (-2, -1, 0, 1, 2):
        for dj in (-2, -1, 0, 1, 2):
            grown |= np.roll(np.roll(from_samples, di, axis=0), dj, axis=1)
    assert (mask & ~grown).sum() <= 0.002 * mask.sum()
    # The floor and the keep-out bound it where the arm file has them.
    if config.floor is not None:
        assert region[:, 1].min() >= config.floor
        assert region[:, 1].min() < config.floor + step
    if config.keep_out_radius is not None:
        assert np.abs(region[:, 0]).min() >= config.keep_out_radius - abs(model.tool_lateral)


@pytest.mark.parametrize("name", SPATIAL)
def test_top_view_is_the_plane_swept_by_the_yaw_range(name: str) -> None:
    config = load_config(ROOT / "examples" / f"{name}.toml")
    model, lim = spatial_of(config)
    yaw = config.joints[model.joint_names[0]]
    fig = workspace_figure(config, resolution=RESOLUTION)
    try:
        axes = {ax.get_label(): ax for ax in fig.axes}
        ax_side, ax_top = axes["side"], axes["top"]
        wedge = next(p for p in ax_top.patches if p.get_gid() == "yaw-sector-front")
        assert wedge.theta1 == pytest.approx(math.degrees(yaw.min_rad))
        assert wedge.theta2 == pytest.approx(math.degrees(yaw.max_rad))
        image = next(i for i in ax_top.images if i.get_gid() == "top-region")
        drawn = ~np.ma.getmaskarray(image.get_array()) & np.isfinite(
            image.get_array().filled(np.nan)
        )
        side = next(i for i in ax_side.images if i.get_gid() == "plane-region")
        side_drawn = np.isfinite(np.ma.filled(side.get_array(), np.nan))
        if lim.keep_out is not None:
            circle = next(p for p in ax_top.patches if p.get_gid() == "keep-out")
            assert circle.radius == pytest.approx(lim.keep_out)
        if lim.floor is not None:
            floor = next(ln for ln in ax_side.lines if ln.get_gid() == "floor")
            assert floor.get_ydata()[0] == pytest.approx(lim.floor)
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    q = start_q(config, model)
    pitch = float(model.forward(q)[3]) if model.has_wrist else 0.0
    plane = plane_region(model, lim, pitch, RESOLUTION)
    assert (side_drawn == plane.reachable).all()
    top = top_region(model, lim, plane, RESOLUTION)
    assert (drawn == top.reachable).all()
    gx, gy = np.meshgrid(top.x, top.y)
    r = np.hypot(gx, gy)[top.reachable]
    ang = np.arctan2(gy, gx)[top.reachable]
    pixel = top.x[1] - top.x[0]
    # Seen from above, the front reaches out as far as the plane's region does, over
    # exactly the yaw range (within a pixel at the outer edge).
    front_u = plane.u[plane.reachable.any(axis=0) & (plane.u > 0)]
    assert abs(r.max() - front_u.max()) < 1.5 * pixel
    tol = 1.5 * pixel / front_u.max()
    if top.u_range[1] is None:  # nothing reached over the axis: one sector
        assert ang.min() >= yaw.min_rad - tol and ang.max() <= yaw.max_rad + tol
        outer = r > 0.9 * front_u.max()
        assert ang[outer].min() < yaw.min_rad + 3 * tol
        assert ang[outer].max() > yaw.max_rad - 3 * tol
    # The box's x and y sides bound it.
    if lim.box_xy is not None:
        x0, x1, y0, y1 = lim.box_xy
        assert (gx[top.reachable] >= x0).all() and (gx[top.reachable] <= x1).all()
        assert (gy[top.reachable] >= y0).all() and (gy[top.reachable] <= y1).all()
    # The start pose's tool point is in the top view's region.
    x, y = (float(v) for v in model.forward(q)[:2])
    i, j = np.argmin(np.abs(top.y - y)), np.argmin(np.abs(top.x - x))
    assert top.reachable[max(i - 1, 0) : i + 2, max(j - 1, 0) : j + 2].any()


@pytest.mark.parametrize("name", SPATIAL)
def test_plot_workspace_cli_on_each_spatial_example(name: str, tmp_path: Path) -> None:
    config = ROOT / "examples" / f"{name}.toml"
    run = _armjog("plot", "workspace", "--config", str(config), "--resolution", "150", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    with Image.open(tmp_path / "workspace.png") as im:
        assert im.size[0] > 1000 and im.size[1] > 500
        pixels = np.asarray(im.convert("RGB"), dtype=float)
    assert pixels.std() > 20.0 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50


#: A jog in x, y and z, then back up and across, then stop (`armjog drive --commands`).
COMMANDS = (
    {"t": 0.0, "vx": -0.03, "vy": 0.04, "vz": -0.02},
    {"t": 1.0, "vx": 0.0, "vy": -0.05, "vz": 0.03},
    {"t": 2.0, "stop": True},
)


@pytest.fixture(scope="module")
def spatial_logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A log of each example, written by the real `armjog drive` on the simulated arm."""
    d = tmp_path_factory.mktemp("logs3d")
    commands = d / "jog.jsonl"
    commands.write_text("".join(json.dumps(c) + "\n" for c in COMMANDS))
    out = {}
    for name in SPATIAL:
        config = ROOT / "examples" / f"{name}.toml"
        run = _armjog(
            "drive",
            "--config",
            str(config),
            "--backend",
            "sim",
            "--clock",
            "sim",
            "--commands",
            str(commands),
            "--log",
            f"{name}.jsonl",
            cwd=d,
        )
        assert run.returncode == 0, run.stderr
        out[name] = d / f"{name}.jsonl"
    return out


@pytest.mark.parametrize("name", SPATIAL)
def test_plot_log_draws_the_logs_path(name: str, spatial_logs: dict[str, Path]) -> None:
    import matplotlib.pyplot as plt

    from armjog.moves.telemetry import load_telemetry
    from armjog.plot.spatial_log import log_figure, log_q

    config = load_config(ROOT / "examples" / f"{name}.toml")
    model = config.spatial_model
    assert model is not None
    log = load_telemetry(spatial_logs[name])
    xyz = np.stack([log["x"], log["y"], log["z"]], axis=-1)
    fig = log_figure(log, config, resolution=120)
    try:
        axes = {ax.get_label(): ax for ax in fig.axes}
        path3d = next(ln for ln in axes["3d"].lines if ln.get_gid() == "path")
        np.testing.assert_array_equal(np.stack(path3d.get_data_3d(), axis=-1), xyz)
        top = next(ln for ln in axes["top"].lines if ln.get_gid() == "path-top")
        np.testing.assert_array_equal(np.stack(top.get_data(), axis=-1), xyz[:, :2])
        side = next(ln for ln in axes["side"].lines if ln.get_gid() == "path-side")
        u, z = side.get_data()
        # The model's own radial distance of the logged joints.
        q = log_q(log, model, config)
        np.testing.assert_allclose(u, model.radial(q), atol=1e-12)
        np.testing.assert_array_equal(z, log["z"])
        # Every joint of the arm file the log has is drawn, with its limits.
        drawn = {ln.get_label() for ln in axes["angles"].lines}
        assert set(config.joints) <= drawn
    finally:
        plt.close(fig)


@pytest.mark.parametrize("name", SPATIAL)
def test_animation_draws_the_arm_at_the_logged_tool_point(
    name: str, spatial_logs: dict[str, Path]
) -> None:
    from armjog.moves.telemetry import load_telemetry
    from armjog.plot.spatial import arm_points
    from armjog.plot.spatial_log import log_q

    config = load_config(ROOT / "examples" / f"{name}.toml")
    model = config.spatial_model
    assert model is not None
    log = load_telemetry(spatial_logs[name])
    q = log_q(log, model, config)
    tips = np.stack([arm_points(model, qk)[-1] for qk in q])
    np.testing.assert_allclose(tips, np.stack([log["x"], log["y"], log["z"]], axis=-1), atol=1e-12)


@pytest.mark.parametrize("name", SPATIAL)
def test_plot_log_cli_on_each_spatial_example(
    name: str, spatial_logs: dict[str, Path], tmp_path: Path
) -> None:
    config = ROOT / "examples" / f"{name}.toml"
    run = _armjog("plot", "log", str(spatial_logs[name]), "--config", str(config), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    with Image.open(tmp_path / f"{name}.png") as im:
        assert im.size[0] > 1200 and im.size[1] > 700
        pixels = np.asarray(im.convert("RGB"), dtype=float)
    assert pixels.std() > 20.0 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50


def _duration(log: Path) -> float:
    lines = log.read_text().splitlines()
    return float(json.loads(lines[-1])["t"]) - float(json.loads(lines[0])["t"])


def test_animate_cli_in_3d(spatial_logs: dict[str, Path], tmp_path: Path) -> None:
    config = ROOT / "examples" / "so101_feetech.toml"
    log = spatial_logs["so101_feetech"]
    run = _armjog(
        "animate", str(log), "--config", str(config), "-o", "a.gif", "--fps", "5", cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    with Image.open(tmp_path / "a.gif") as im:
        # A frame every 0.2 s of the log, both ends included.
        assert im.format == "GIF" and im.n_frames == round(_duration(log) * 5) + 1
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"), dtype=float)
    assert first.std() > 20.0
    assert np.abs(first - last).sum() > 1000.0  # the arm moved


def test_a_log_of_the_other_kind_of_arm_is_refused(
    spatial_logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from armjog.cli.main import main

    planar = tmp_path / "planar.jsonl"
    planar.write_text('{"t": 0, "alpha": 1.0, "beta": 0.5, "x": 0.1, "y": 0.2}\n')
    so101 = str(ROOT / "examples" / "so101_feetech.toml")
    assert main(["plot", "log", str(planar), "--config", so101, "-o", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err
    assert (
        "planar.jsonl: its records have no z" in err
        and "so101_feetech.toml is a cylindrical" in err
    )
    log = str(spatial_logs["mearm_pca9685"])
    assert main(["animate", log, "-o", str(tmp_path / "a.gif")]) == 2
    assert "its records have z, so a cylindrical arm wrote it" in capsys.readouterr().err
    assert not (tmp_path / "a.png").exists() and not (tmp_path / "a.gif").exists()


@pytest.mark.parametrize("config", [None, "mearm_pca9685"])
def test_a_resolution_that_draws_nothing_is_refused(
    config: str | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from armjog.cli.main import main

    args = ["plot", "workspace", "--resolution", "1", "-o", str(tmp_path / "w.png")]
    if config:
        args += ["--config", str(ROOT / "examples" / f"{config}.toml")]
    assert main(args) == 2
    assert "--resolution must be 20 to 4000 grid points across, got 1" in capsys.readouterr().err
    assert not (tmp_path / "w.png").exists()


def _program_for(name: str) -> str:
    """A 3D program from the arm's start: down, round the base by 30° along an arc in a
    horizontal plane, up, with the gripper, for any of the examples."""
    config = load_config(ROOT / "examples" / f"{name}.toml")
    model = config.spatial_model
    assert model is not None
    p = model.forward(start_q(config, model))[:3]

    def turned(deg: float, dz: float) -> str:
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        x, y, z = c * p[0] - s * p[1], s * p[0] + c * p[1], p[2] + dz
        return f"[{x:.5f}, {y:.5f}, {z:.5f}]"

    gripper = config.spatial.roles.get("gripper") if config.spatial else None
    head = (
        f'[gripper]\njoint = "{gripper}"\nopen_deg = 40.0\nclosed_deg = 10.0\n\n' if gripper else ""
    )
    grip = '[[step]]\ngripper = "close"\n\n' if gripper else "[[step]]\nwait_s = 0.3\n\n"
    return (
        f'[program]\nname = "round the base"\nspeed_mps = 0.05\n\n{head}'
        f"[[step]]\nline_to = {turned(0, -0.03)}\n\n{grip}"
        f"[[step]]\narc = {{ via = {turned(15, -0.03)}, to = {turned(30, -0.03)} }}\n\n"
        f"[[step]]\nline_to = {turned(30, 0.0)}\n\n[[step]]\nwait_s = 0.3\n"
    )


@pytest.mark.parametrize("name", SPATIAL)
def test_plot_program_draws_the_planned_path(name: str, tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    from armjog.moves.program import parse_program, plan_program
    from armjog.plot.spatial_program import program_figure

    config = load_config(ROOT / "examples" / f"{name}.toml")
    model = config.spatial_model
    assert model is not None
    plan = plan_program(parse_program(_program_for(name), "p.toml"), config)
    runs = [r for p in plan.plans() for r in p.runs if r.kind != "dwell"]
    assert len(runs) >= 3
    fig = program_figure(plan, config, resolution=120)
    try:
        axes = {ax.get_label(): ax for ax in fig.axes}
        for k, run in enumerate(runs):
            line = next(ln for ln in axes["3d"].lines if ln.get_gid() == f"run-{k}")
            np.testing.assert_array_equal(np.stack(line.get_data_3d(), axis=-1), run.xy)
            top = next(ln for ln in axes["top"].lines if ln.get_gid() == f"run-top-{k}")
            np.testing.assert_array_equal(np.stack(top.get_data(), axis=-1), run.xy[:, :2])
            side = next(ln for ln in axes["side"].lines if ln.get_gid() == f"run-side-{k}")
            u, z = side.get_data()
            # In the arm's plane: the distance from the yaw axis, the height as planned.
            np.testing.assert_allclose(
                np.hypot(u, model.tool_lateral), np.hypot(run.xy[:, 0], run.xy[:, 1]), atol=1e-9
            )
            np.testing.assert_array_equal(z, run.xy[:, 2])
        # The arc turns the path by 30° round the yaw axis, as the program says.
        xy = np.concatenate([r.xy for r in runs])
        turn = np.degrees(np.arctan2(xy[-1, 1], xy[-1, 0]) - np.arctan2(xy[0, 1], xy[0, 0]))
        assert turn == pytest.approx(30.0, abs=0.01)
    finally:
        plt.close(fig)


@pytest.mark.parametrize("name", SPATIAL)
def test_plot_program_cli_on_each_spatial_example(name: str, tmp_path: Path) -> None:
    program = tmp_path / "round.program.toml"
    program.write_text(_program_for(name))
    config = ROOT / "examples" / f"{name}.toml"
    run = _armjog("plot", "program", str(program), "--config", str(config), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    with Image.open(tmp_path / "round.png") as im:
        assert im.size[0] > 1200 and im.size[1] > 500
        pixels = np.asarray(im.convert("RGB"), dtype=float)
    assert pixels.std() > 20.0 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50
