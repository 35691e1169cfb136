"""Draw the docs' figures: ``python docs/make_figures.py`` writes docs/arm.png (the planar
arm), docs/spatial.png (the cylindrical model, on the SO-101's geometry) and
docs/plots/workspace_so101.png (its workspace, as ``armjog plot workspace`` draws it).

Needs matplotlib (``pip install "armjog[plot]"``). The pose is the README's worked example
(ℓ1 = 0.2, ℓ2 = 0.15, α = 30°, β = 75° from the horizontal), positioned by armjog itself.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.patches import Arc, FancyArrowPatch

from armjog import TwoLinkArm
from armjog.config import load_config

L1, L2 = 0.20, 0.15
ALPHA_DEG, BETA_DEG = 30.0, 75.0  # both from the horizontal (elbow="absolute")
LINK = "#1f4e79"
ANGLE_1, ANGLE_2 = "#c0392b", "#1e8449"
GUIDE = "#7f8c8d"


def angle_arc(
    ax: Axes, centre: tuple[float, float], radius: float, start: float, end: float,
    color: str, label: str, label_radius: float | None = None,
) -> None:  # fmt: skip
    """An arc with an arrow head from ``start`` to ``end`` (degrees), labelled mid-way."""
    lo, hi = sorted((start, end))
    ax.add_patch(Arc(centre, 2 * radius, 2 * radius, theta1=lo, theta2=hi, color=color, lw=1.8))
    tip_angle = math.radians(end)
    back = math.radians(end - math.copysign(6.0, end - start))
    head = (centre[0] + radius * math.cos(tip_angle), centre[1] + radius * math.sin(tip_angle))
    tail = (centre[0] + radius * math.cos(back), centre[1] + radius * math.sin(back))
    ax.add_patch(
        FancyArrowPatch(tail, head, arrowstyle="-|>", mutation_scale=14, color=color, lw=0)
    )
    mid = math.radians((start + end) / 2)
    r = label_radius or radius * 1.28
    ax.text(
        centre[0] + r * math.cos(mid), centre[1] + r * math.sin(mid), label,
        color=color, fontsize=14, ha="center", va="center",
    )  # fmt: skip


def draw_arm(ax: Axes, elbow: str) -> None:
    arm = TwoLinkArm(L1, L2, elbow)  # type: ignore[arg-type]
    alpha = math.radians(ALPHA_DEG)
    beta = arm.from_absolute(alpha, math.radians(BETA_DEG))
    base = (0.0, 0.0)
    ex, ey = arm.elbow_point(alpha)
    tx, ty = arm.tip(alpha, beta)

    # horizontal references at the base (for α) and, in the paper's convention, the elbow
    ax.plot([-0.03, 0.27], [0, 0], color=GUIDE, lw=1, ls="--", zorder=1)
    if elbow == "absolute":
        ax.plot([ex - 0.01, ex + 0.12], [ey, ey], color=GUIDE, lw=1, ls="--", zorder=1)
    else:  # link 1 continued past the elbow, from which β_rel is measured
        ux, uy = math.cos(alpha), math.sin(alpha)
        ax.plot([ex, ex + 0.12 * ux], [ey, ey + 0.12 * uy], color=GUIDE, lw=1, ls="--", zorder=1)

    links_x, links_y = [base[0], ex, tx], [base[1], ey, ty]
    ax.plot(links_x, links_y, color=LINK, lw=6, solid_capstyle="round", zorder=3)
    ax.plot(*base, "s", ms=14, color="#34495e", zorder=4)
    ax.plot(ex, ey, "o", ms=11, mfc="white", mec=LINK, mew=2.5, zorder=4)
    ax.plot(tx, ty, "o", ms=9, color="#e67e22", zorder=5)

    # link labels, offset to the left of each link's middle
    for (x0, y0), (x1, y1), text in (((0, 0), (ex, ey), "ℓ1"), ((ex, ey), (tx, ty), "ℓ2")):
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        nx, ny = -(y1 - y0), x1 - x0
        norm = math.hypot(nx, ny)
        ax.text(mx + 0.025 * nx / norm, my + 0.025 * ny / norm, text, fontsize=15,
                color=LINK, ha="center", va="center")  # fmt: skip

    angle_arc(ax, base, 0.075, 0.0, ALPHA_DEG, ANGLE_1, "α")
    if elbow == "absolute":
        angle_arc(ax, (ex, ey), 0.05, 0.0, BETA_DEG, ANGLE_2, "β", 0.068)
    else:
        angle_arc(ax, (ex, ey), 0.06, ALPHA_DEG, BETA_DEG, ANGLE_2, "β_rel", 0.088)

    ax.annotate("base", base, (0.0, -0.032), ha="center", fontsize=11, color="#34495e")
    ax.annotate("elbow", (ex, ey), (ex + 0.02, ey - 0.03), fontsize=11, color=LINK)
    ax.annotate("tip (x, y)", (tx, ty), (tx + 0.018, ty + 0.012), fontsize=11, color="#e67e22")
    ax.annotate(
        "", (tx + 0.07, ty), (tx, ty),
        arrowprops={"arrowstyle": "-|>", "color": "#e67e22", "lw": 2, "mutation_scale": 16},
    )  # fmt: skip
    ax.text(tx + 0.075, ty - 0.018, "v = (vx, vy)", fontsize=11, color="#e67e22")

    title = {
        "absolute": 'elbow="absolute" (the paper\'s): α and β both from the horizontal',
        "relative": 'elbow="relative": β_rel = β_abs − α, from link 1',
    }[elbow]
    ax.set_title(title, fontsize=12)
    formula = {
        "absolute": "x = ℓ1 cos α + ℓ2 cos β\ny = ℓ1 sin α + ℓ2 sin β",
        "relative": "x = ℓ1 cos α + ℓ2 cos(α + β_rel)\ny = ℓ1 sin α + ℓ2 sin(α + β_rel)",
    }[elbow]
    ax.text(0.15, 0.02, formula, fontsize=11, family="DejaVu Sans", va="bottom")
    ax.set_aspect("equal")
    ax.set_xlim(-0.05, 0.33)
    ax.set_ylim(-0.05, 0.3)
    ax.axis("off")


def main(out_dir: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2))
    for ax, elbow in zip(axes, ("absolute", "relative"), strict=True):
        draw_arm(ax, elbow)
    fig.text(
        0.5, 0.015,
        f"ℓ1 = {L1}, ℓ2 = {L2}, α = {ALPHA_DEG:g}°, β = {BETA_DEG:g}° from the horizontal "
        f"(β_rel = {BETA_DEG - ALPHA_DEG:g}°): the README's example. Singular when the links "
        "line up, β − α = 0 or 180°.",
        ha="center", fontsize=10, color="#555555",
    )  # fmt: skip
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    out = out_dir / "arm.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


SO101 = Path(__file__).resolve().parents[1] / "examples" / "so101_feetech.toml"
#: The pose drawn: yaw, alpha, beta (relative), wrist, in degrees.
SPATIAL_POSE_DEG = (35.0, 75.0, -60.0, -45.0)


def spatial(out_dir: Path) -> Path:
    """The cylindrical model from its own kinematics: in 3D, and in the arm's plane."""
    model = load_config(SO101).spatial_model
    assert model is not None
    q = [math.radians(d) for d in SPATIAL_POSE_DEG]
    pts = model.plane_points(q)
    psi = q[0]
    d = model.tool_lateral
    tool = model.forward(q)

    def world(u: float, z: float) -> tuple[float, float, float]:
        return (u * math.cos(psi) - d * math.sin(psi), u * math.sin(psi) + d * math.cos(psi), z)

    fig = plt.figure(figsize=(12, 5.4))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    chain = [(0.0, 0.0), pts["shoulder"], pts["elbow"], pts["wrist"], pts["tool"]]
    base = [(0.0, 0.0, 0.0), (0.0, 0.0, pts["shoulder"][1])]
    xs, ys, zs = zip(*(base + [world(u, z) for u, z in chain[1:]]), strict=True)
    ax3.plot([0, 0], [0, 0], [0, 0.42], color=GUIDE, ls="--", lw=1)
    ax3.text(0, 0, 0.44, "yaw axis", color=GUIDE, fontsize=10)
    ax3.plot(xs, ys, zs, color=LINK, lw=5, solid_capstyle="round")
    ax3.scatter(*tool[:3], color="#e67e22", s=50, zorder=5)
    r = max(1e-9, math.hypot(tool[0], tool[1]))
    ax3.plot([0, tool[0]], [0, tool[1]], [0, 0], color=ANGLE_1, lw=1.5)
    ax3.plot([0, r], [0, 0], [0, 0], color=GUIDE, lw=1, ls=":")
    ax3.text(0.12, 0.04, 0.0, "ψ", color=ANGLE_1, fontsize=14)
    ax3.text(tool[0], tool[1], tool[2] + 0.03, "tool (x, y, z), pitch φ", color="#e67e22",
             fontsize=10)  # fmt: skip
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.set_xlim(-0.05, 0.35)
    ax3.set_ylim(-0.05, 0.35)
    ax3.set_zlim(0.0, 0.45)
    ax3.set_box_aspect((1, 1, 1.1))
    ax3.view_init(elev=22, azim=-60)
    ax3.set_title("in space: yaw ψ turns the arm's plane", fontsize=12)

    ax = fig.add_subplot(1, 2, 2)
    (su, sz), (eu, ez), (wu, wz), (tu, tz) = chain[1:]
    ax.plot([0, 0], [0, 0.4], color=GUIDE, lw=1, ls="--")
    ax.plot([-0.02, 0.42], [0, 0], color=GUIDE, lw=1)
    ax.plot([0, su], [sz, sz], color="#34495e", lw=2, ls=":")
    ax.plot([0, 0], [0, sz], color="#34495e", lw=2)
    ax.plot([su, eu, wu, tu], [sz, ez, wz, tz], color=LINK, lw=6, solid_capstyle="round")
    for (u, z), label, (du, dz) in (
        ((su, sz), "shoulder", (0.012, 0.012)), ((eu, ez), "elbow", (-0.05, 0.012)),
        ((wu, wz), "wrist", (0.012, 0.012)),
    ):  # fmt: skip
        ax.plot(u, z, "o", ms=10, mfc="white", mec=LINK, mew=2.5, zorder=4)
        ax.annotate(label, (u, z), (u + du, z + dz), fontsize=10, color=LINK)
    ax.plot(tu, tz, "o", ms=9, color="#e67e22", zorder=5)
    ax.annotate("tool (u, z)", (tu, tz), (tu - 0.02, tz - 0.035), fontsize=10, color="#e67e22")
    for (x0, y0), (x1, y1), text, side in (
        ((su, sz), (eu, ez), "ℓ1", 1.0), ((eu, ez), (wu, wz), "ℓ2", 1.0),
        ((wu, wz), (tu, tz), "L", -1.0),
    ):  # fmt: skip
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        nx, ny = -(y1 - y0), x1 - x0
        norm = side * math.hypot(nx, ny)
        ax.text(mx + 0.022 * nx / norm, my + 0.022 * ny / norm, text, fontsize=14, color=LINK,
                ha="center", va="center")  # fmt: skip
    alpha = math.degrees(math.atan2(ez - sz, eu - su))
    beta = math.degrees(math.atan2(wz - ez, wu - eu))
    phi = math.degrees(math.atan2(tz - wz, tu - wu))
    ax.plot([su, su + 0.08], [sz, sz], color=GUIDE, lw=1, ls="--")
    angle_arc(ax, (su, sz), 0.04, 0.0, alpha, ANGLE_1, "α", 0.055)
    ax.plot([eu, eu + 0.06], [ez, ez], color=GUIDE, lw=1, ls="--")
    angle_arc(ax, (eu, ez), 0.045, 0.0, beta, ANGLE_2, "β_abs", 0.085)
    ax.plot([wu, wu + 0.07], [wz, wz], color=GUIDE, lw=1, ls="--")
    angle_arc(ax, (wu, wz), 0.045, 0.0, phi, "#8e44ad", "φ", 0.06)
    ax.text(su / 2, sz + 0.01, "a", fontsize=12, color="#34495e", ha="center")
    ax.text(-0.015, sz / 2, "h", fontsize=12, color="#34495e", ha="center")
    ax.annotate(
        "", (tu, -0.012), (0, -0.012),
        arrowprops={"arrowstyle": "<->", "color": "#e67e22", "lw": 1.2},
    )  # fmt: skip
    ax.text(tu / 2, -0.03, "u: the tool's distance from the yaw axis", fontsize=10,
            color="#e67e22", ha="center")  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlim(-0.04, 0.42)
    ax.set_ylim(-0.05, 0.4)
    ax.axis("off")
    ax.set_title("in the arm's plane: the paper's pair, then the tool", fontsize=12)
    fig.text(
        0.5, 0.015,
        f"SO-101 (examples/so101_feetech.toml): ψ, α, β_rel, θ = "
        f"{', '.join(f'{v:g}°' for v in SPATIAL_POSE_DEG)}; drawn from CylindricalArm's "
        "own plane_points and forward.",
        ha="center", fontsize=10, color="#555555",
    )  # fmt: skip
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    out = out_dir / "spatial.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def spatial_workspace(out_dir: Path) -> Path:
    """The SO-101's workspace, drawn by armjog's own ``plot workspace``."""
    from armjog.plot import plot_workspace

    (out_dir / "plots").mkdir(exist_ok=True)
    return plot_workspace(load_config(SO101), out_dir / "plots" / "workspace_so101.png")


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    print(main(target))
    print(spatial(target))
    print(spatial_workspace(target))
