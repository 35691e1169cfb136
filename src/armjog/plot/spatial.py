r"""A cylindrical arm's workspace: the region in the arm's plane, swept by the yaw.

The yaw turns the arm's vertical plane; every limit but the yaw's own range and the
box's x and y sides is the same in every such plane. So the reachable set is computed
once in the plane, on a grid of (u, z) — u the tool point's signed distance out from the
yaw axis, z its height — and then swept round the yaw axis:

* **in the plane**, (u, z) is reachable on elbow branch σ if the closed-form inverse of
  the pair (the wrist point (u − a − t_u, z − h − t_z) from the shoulder, t the tool's
  offset at the held pitch), shifted by whole turns, puts every joint of the pair and
  the wrist within its range and the link angle within its limits, and z is above the
  floor and within the box's z bounds, and the tool point is outside the keep-out
  radius (√(u² + d²) ≥ R, d the tool's lateral offset);
* **seen from above**, (x, y) is reachable if, on either side of the yaw axis
  (u = ±√(r² − d²)), the yaw that points the plane there, ψ = atan2(y, x) − atan2(d, u),
  is within the yaw joint's range, some height at that u is reachable in the plane, and
  (x, y) is inside the box.

A wrist tool's pitch is held while jogging a translation, so the region is the one at
one pitch: the start pose's, unless another is given.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from armjog.config import ArmConfig
from armjog.core.spatial import CylindricalArm
from armjog.errors import InputError
from armjog.plot._mpl import branch_edges, check_output, finish_map, pyplot, save

if TYPE_CHECKING:
    from armjog.control.limits import Limit

TAU = 2.0 * math.pi

FLOOR = "#8c6d31"
BOX = "#d62728"
KEEP_OUT = "#7f7f7f"
YAW = "#1f77b4"


@dataclass(frozen=True)
class SpatialLimits:
    """The limits of a cylindrical arm that its workspace depends on (m, rad), read from
    the controller's limit objects (:func:`armjog.control.settings.jog_settings`).

    Attributes:
        joints: (lo, hi) of each model joint, by name.
        yaw: The yaw joint's name.
        link_angle: (c_α, c_β, lo, hi): lo ≤ c_α·α + c_β·β ≤ hi (either end None), or
            None without a link-angle limit.
        floor: The tool point's lowest z, or None.
        z_range: The box's (z_min, z_max), either None.
        box_xy: The box's (x_min, x_max, y_min, y_max), or None.
        keep_out: The keep-out radius about the yaw axis, or None.
    """

    joints: dict[str, tuple[float, float]]
    yaw: str
    link_angle: tuple[float, float, float | None, float | None] | None
    floor: float | None
    z_range: tuple[float | None, float | None]
    box_xy: tuple[float, float, float, float] | None
    keep_out: float | None

    @classmethod
    def from_settings(cls, model: CylindricalArm, limits: Sequence[Limit]) -> SpatialLimits:
        """Read the pose limits of ``limits`` (the motion limits do not bound the region;
        the reach is the inverse's own). A pose limit this picture does not know is an
        error rather than left out."""
        from armjog.control.limits import (
            Box,
            Floor,
            JointAccel,
            JointPosition,
            JointRate,
            KeepOut,
            LinkAngle,
            Reach,
        )

        joints: dict[str, tuple[float, float]] = {}
        link = None
        floor = keep_out = None
        z_range: tuple[float | None, float | None] = (None, None)
        box_xy = None
        for lim in limits:
            if isinstance(lim, JointPosition):
                for name, lo, hi in zip(lim.names, lim.lo, lim.hi, strict=True):
                    joints[name] = (float(lo), float(hi))
            elif isinstance(lim, LinkAngle):
                c = [float(v) for v in lim.c]
                if c[0] != 0.0 or any(v != 0.0 for v in c[3:]):
                    raise ValueError(f"a link angle on the yaw or the wrist: {c}")
                link = (c[1], c[2], lim.lo, lim.hi)
            elif isinstance(lim, Floor):
                floor = lim.floor_m
            elif isinstance(lim, Box):
                sides = {axis: (lo, hi) for axis, lo, hi in lim.bounds}
                if model.up_axis in sides:
                    z_range = sides[model.up_axis]
                if 0 in sides and 1 in sides:
                    box_xy = (*sides[0], *sides[1])
            elif isinstance(lim, KeepOut):
                keep_out = lim.radius
            elif not isinstance(lim, (Reach, JointRate, JointAccel)):
                raise ValueError(f"the workspace picture does not know the limit {lim.key}")
        return cls(joints, model.joint_names[0], link, floor, z_range, box_xy, keep_out)


def spatial_of(config: ArmConfig) -> tuple[CylindricalArm, SpatialLimits]:
    """The model and limits of a cylindrical arm file; :class:`InputError` if planar."""
    from armjog.control.settings import jog_settings

    if config.spatial is None:
        raise InputError(f"{config.source}: not a cylindrical arm", "config")
    settings = jog_settings(config)
    model = settings.model
    assert isinstance(model, CylindricalArm)
    return model, SpatialLimits.from_settings(model, settings.limits)


def start_q(config: ArmConfig, model: CylindricalArm) -> NDArray[np.float64]:
    """The start pose's model joints, rad."""
    return np.array([config.start[n] for n in model.joint_names])


def in_range(angle: NDArray[np.float64], lo: float, hi: float) -> NDArray[np.bool_]:
    """Whether ``angle`` + 2πk lies in [lo, hi] for some whole k (a joint turns freely
    by whole turns only if its range says so: hi − lo ≥ 2π)."""
    if hi - lo >= TAU:
        return np.ones(np.shape(angle), dtype=bool)
    return np.mod(angle - lo, TAU) <= (hi - lo) + 1e-12


@dataclass(frozen=True)
class PlaneRegion:
    """Reachability in the arm's plane on a grid.

    Attributes:
        u, z: Grid coordinates (1-d), m: u the signed distance out from the yaw axis.
        branch_pos, branch_neg: Reachable on the elbow branch sin(β_abs − α) > 0 / < 0,
            shape (len(z), len(u)).
        manipulability: |sin(β_abs − α)| (NaN outside the pair's annulus).
        pitch: The tool's pitch held, rad (0 for a level tool).
        centre: The pair's annulus centre for the tool point (a + t_u, h + t_z), m.
    """

    u: NDArray[np.float64]
    z: NDArray[np.float64]
    branch_pos: NDArray[np.bool_]
    branch_neg: NDArray[np.bool_]
    manipulability: NDArray[np.float64]
    pitch: float
    centre: tuple[float, float]

    @property
    def reachable(self) -> NDArray[np.bool_]:
        return self.branch_pos | self.branch_neg

    @property
    def extent(self) -> tuple[float, float, float, float]:
        return (float(self.u[0]), float(self.u[-1]), float(self.z[0]), float(self.z[-1]))

    def column_heights(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lowest and highest reachable z at each u (NaN where none)."""
        mask = self.reachable
        zz = np.broadcast_to(self.z[:, None], mask.shape)
        with np.errstate(invalid="ignore"):
            lo = np.where(mask, zz, np.inf).min(axis=0)
            hi = np.where(mask, zz, -np.inf).max(axis=0)
        none = ~mask.any(axis=0)
        return np.where(none, np.nan, lo), np.where(none, np.nan, hi)


def plane_view(model: CylindricalArm, lim: SpatialLimits, pitch: float) -> tuple[float, ...]:
    """u_min, u_max, z_min, z_max of a view of the whole reach in the plane (and the axis)."""
    tu, tz = model._tool_offset(pitch)
    cu, cz = model.shoulder_radial + float(tu), model.shoulder_height + float(tz)
    r = model.reach * 1.08
    z0 = cz - r
    if lim.floor is not None:
        z0 = max(z0, lim.floor - 0.15 * model.reach)
    return min(cu - r, -0.05 * r), max(cu + r, 0.05 * r), z0, cz + r


def plane_region(
    model: CylindricalArm,
    lim: SpatialLimits,
    pitch: float = 0.0,
    resolution: int = 400,
    view: tuple[float, ...] | None = None,
) -> PlaneRegion:
    """Which (u, z) each elbow branch reaches with the tool at ``pitch`` (rad; ignored
    for a level tool), on a grid ``resolution`` points wide over ``view``."""
    u0, u1, z0, z1 = view if view is not None else plane_view(model, lim, pitch)
    nu = int(resolution)
    nz = max(2, round(nu * (z1 - z0) / (u1 - u0)))
    us = np.linspace(u0, u1, nu)
    zs = np.linspace(z0, z1, nz)
    gu, gz = np.meshgrid(us, zs)
    phi = pitch if model.has_wrist else 0.0
    tu, tz = model._tool_offset(phi)
    cu, cz = model.shoulder_radial + float(tu), model.shoulder_height + float(tz)
    du, dz = gu - cu, gz - cz
    l1, l2 = model.l1, model.l2
    c = (du * du + dz * dz - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    inside = np.abs(c) <= 1.0
    manip = np.where(inside, np.sqrt(np.clip(1.0 - c * c, 0.0, 1.0)), np.nan)
    # Limits the same at every yaw: the floor, the box's z, the keep-out radius.
    task_ok = inside.copy()
    if lim.floor is not None:
        task_ok &= gz >= lim.floor
    zlo, zhi = lim.z_range
    if zlo is not None:
        task_ok &= gz >= zlo
    if zhi is not None:
        task_ok &= gz <= zhi
    if lim.keep_out is not None:
        task_ok &= np.hypot(gu, model.tool_lateral) >= lim.keep_out
    names = model.joint_names
    a_lo, a_hi = lim.joints[names[1]]
    b_lo, b_hi = lim.joints[names[2]]
    relative = model.elbow == "relative"
    masks = []
    for sign in (1.0, -1.0):
        d = sign * np.arccos(np.clip(c, -1.0, 1.0))
        alpha = np.arctan2(dz, du) - np.arctan2(l2 * np.sin(d), l1 + l2 * np.cos(d))
        beta = d if relative else alpha + d
        ok = np.zeros(gu.shape, dtype=bool)
        # Whole turns of α and β: the link angle β_abs − α changes with them.
        for ka in (-1, 0, 1):
            a = alpha + TAU * ka
            a_ok = (a >= a_lo) & (a <= a_hi)
            if not a_ok.any():
                continue
            for kb in (-1, 0, 1):
                b = beta + TAU * kb
                good = a_ok & (b >= b_lo) & (b <= b_hi)
                if lim.link_angle is not None:
                    ca, cb, d_lo, d_hi = lim.link_angle
                    link = ca * a + cb * b
                    if d_lo is not None:
                        good &= link >= d_lo
                    if d_hi is not None:
                        good &= link <= d_hi
                if model.has_wrist:
                    w_lo, w_hi = lim.joints[names[3]]
                    good &= in_range(model.wrist_from_pitch(a, b, phi), w_lo, w_hi)
                ok |= good
        masks.append(ok & task_ok)
    return PlaneRegion(us, zs, masks[0], masks[1], manip, float(phi), (cu, cz))


@dataclass(frozen=True)
class TopRegion:
    """Reachability seen from above on a grid of (x, y), m.

    Attributes:
        x, y: Grid coordinates (1-d), m.
        reachable: Some height at (x, y) is reachable, shape (len(y), len(x)).
        height_span: The reachable heights' span there (highest − lowest z), m; NaN
            where none.
        yaw_range: The yaw joint's (lo, hi), rad.
        u_range: The least and greatest |u| reachable in the plane on each side,
            ((front lo, front hi), (back lo, back hi)), None for a side with none.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    reachable: NDArray[np.bool_]
    height_span: NDArray[np.float64]
    yaw_range: tuple[float, float]
    u_range: tuple[tuple[float, float] | None, tuple[float, float] | None]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        return (float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1]))


def top_region(
    model: CylindricalArm, lim: SpatialLimits, plane: PlaneRegion, resolution: int = 400
) -> TopRegion:
    """The plane's region swept by the yaw range, inside the box's x and y sides."""
    lo_z, hi_z = plane.column_heights()
    has = np.isfinite(lo_z)
    us = plane.u
    ranges: list[tuple[float, float] | None] = []
    for side in (1.0, -1.0):
        sel = has & (side * us > 0)
        ranges.append(
            (float(np.min(side * us[sel])), float(np.max(side * us[sel]))) if sel.any() else None
        )
    reach = max([hi for r in ranges if r is not None for hi in (r[1],)] + [model.reach])
    half = 1.08 * math.hypot(reach, model.tool_lateral)
    n = int(resolution)
    xs = np.linspace(-half, half, n)
    ys = np.linspace(-half, half, n)
    gx, gy = np.meshgrid(xs, ys)
    d = model.tool_lateral
    r2 = gx * gx + gy * gy
    u_abs = np.sqrt(np.clip(r2 - d * d, 0.0, None))
    theta = np.arctan2(gy, gx)
    yaw_lo, yaw_hi = lim.joints[lim.yaw]
    du = float(us[1] - us[0])
    reachable = np.zeros(gx.shape, dtype=bool)
    span = np.full(gx.shape, np.nan)
    for side in (1.0, -1.0):
        u = side * u_abs
        k = np.clip(np.rint((u - us[0]) / du).astype(int), 0, len(us) - 1)
        col = has[k] & (u >= us[0] - du / 2) & (u <= us[-1] + du / 2)
        psi = theta - np.arctan2(d, u)
        ok = col & in_range(psi, yaw_lo, yaw_hi) & (r2 >= d * d)
        span = np.where(ok, np.fmax(span, hi_z[k] - lo_z[k]), span)
        reachable |= ok
    if lim.box_xy is not None:
        x0, x1, y0, y1 = lim.box_xy
        inside = (gx >= x0) & (gx <= x1) & (gy >= y0) & (gy <= y1)
        reachable &= inside
        span = np.where(inside, span, np.nan)
    return TopRegion(xs, ys, reachable, span, (yaw_lo, yaw_hi), (ranges[0], ranges[1]))


# ---------------------------------------------------------------------------- drawing
def _yaw_sectors(top: TopRegion) -> list[tuple[float, float, float, float]]:
    """(inner, outer, θ1, θ2) of each side's annulus sector (θ in degrees), the front
    one first: the yaw range, and the yaw range turned half a turn behind the axis."""
    lo, hi = (math.degrees(v) for v in top.yaw_range)
    out = []
    for side, rng in zip((0.0, 180.0), top.u_range, strict=True):
        if rng is None:
            continue
        if hi - lo >= 360.0:
            out.append((rng[0], rng[1], 0.0, 360.0))
        else:
            out.append((rng[0], rng[1], lo + side, hi + side))
    return out


def draw_side(
    ax: Any,
    model: CylindricalArm,
    lim: SpatialLimits,
    plane: PlaneRegion,
    *,
    q: NDArray[np.float64] | None = None,
    alpha: float = 1.0,
    legend: bool = True,
    colorbar: bool = True,
) -> Any:
    """The plane's region (coloured by manipulability), its limits and the arm at q."""
    plt = pyplot()
    shown = np.where(plane.reachable, plane.manipulability, np.nan)
    image = ax.imshow(
        shown,
        origin="lower",
        extent=plane.extent,
        cmap="viridis",
        vmin=0.0,
        vmax=1.0,
        alpha=alpha,
        interpolation="nearest",
        gid="plane-region",
    )
    if colorbar:
        cb = plt.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
        cb.set_label("manipulability |sin(β_abs − α)|")
    masks = (plane.branch_pos, plane.branch_neg)
    handles = branch_edges(ax, plane.u, plane.z, masks, "β_abs − α", 1.1)
    th = np.linspace(0.0, TAU, 361)
    cu, cz = plane.centre
    for r in (model.reach, model.inner_reach):
        if r > 0:
            ax.plot(cu + r * np.cos(th), cz + r * np.sin(th), color="0.6", lw=0.7, ls="--")
    u0, u1, z0, z1 = plane.extent
    ax.axvline(0.0, color="0.3", lw=0.8, ls="-.", zorder=2)
    if lim.keep_out is not None:
        k = math.sqrt(max(lim.keep_out**2 - model.tool_lateral**2, 0.0))
        ax.axvspan(-k, k, color=KEEP_OUT, alpha=0.25, lw=0, gid="keep-out")
        handles.append(
            plt.Rectangle((0, 0), 1, 1, color=KEEP_OUT, alpha=0.25, label="keep-out radius")
        )
    if lim.floor is not None:
        ax.axhspan(z0, lim.floor, color=FLOOR, alpha=0.25, lw=0)
        ax.axhline(lim.floor, color=FLOOR, lw=1.2, gid="floor")
        handles.append(plt.Line2D([], [], color=FLOOR, label="floor"))
    zlo, zhi = lim.z_range
    for zb in (zlo, zhi):
        if zb is not None and z0 <= zb <= z1:
            ax.axhline(zb, color=BOX, lw=1.1, ls="-.")
    if zlo is not None or zhi is not None:
        handles.append(plt.Line2D([], [], color=BOX, ls="-.", label="box: z bounds"))
    if q is not None:
        draw_arm_plane(ax, model, q)
        handles.append(plt.Line2D([], [], color="black", lw=3, label="arm at the start pose"))
    finish_map(ax, (u0, u1, z0, z1), ("u: out from the yaw axis (m)", "z (m)"), handles, legend)
    return image


def draw_arm_plane(ax: Any, model: CylindricalArm, q: Any, **style: Any) -> list[Any]:
    """The arm at q in its plane: the base column, shoulder, elbow, wrist and tool."""
    pts = model.plane_points(q)
    chain = [(0.0, 0.0), (0.0, float(pts["shoulder"][1]))] + [
        (float(pts[k][0]), float(pts[k][1])) for k in ("shoulder", "elbow", "wrist", "tool")
    ]
    us, zs = zip(*chain, strict=True)
    kw = {"color": "black", "lw": 3.0, "solid_capstyle": "round", "zorder": 6}
    kw.update(style)
    lines = ax.plot(us, zs, **kw)
    lines += ax.plot(us[2:5], zs[2:5], "o", color="white", mec="black", ms=5, zorder=7)
    return list(lines)


def draw_top(
    ax: Any,
    model: CylindricalArm,
    lim: SpatialLimits,
    top: TopRegion,
    *,
    q: NDArray[np.float64] | None = None,
    alpha: float = 1.0,
    legend: bool = True,
    colorbar: bool = True,
) -> Any:
    """The region seen from above (coloured by the reachable heights' span), the yaw
    range's sectors, the keep-out circle and the box."""
    plt = pyplot()
    from matplotlib.patches import Circle, Rectangle, Wedge

    image = ax.imshow(
        np.where(top.reachable, top.height_span, np.nan),
        origin="lower",
        extent=top.extent,
        cmap="cividis",
        vmin=0.0,
        alpha=alpha,
        interpolation="nearest",
        gid="top-region",
    )
    if colorbar:
        cb = plt.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
        cb.set_label("span of reachable heights there (m)")
    handles = []
    for i, (r0, r1, t1, t2) in enumerate(_yaw_sectors(top)):
        wedge = Wedge(
            (0.0, 0.0),
            r1,
            t1,
            t2,
            width=r1 - r0,
            fill=False,
            ec=YAW,
            lw=1.2,
            ls="-" if i == 0 else ":",
            gid=f"yaw-sector-{'front' if i == 0 else 'back'}",
        )
        ax.add_patch(wedge)
    handles.append(plt.Line2D([], [], color=YAW, lw=1.2, label="yaw range, swept"))
    if top.u_range[1] is not None:
        handles.append(
            plt.Line2D([], [], color=YAW, lw=1.2, ls=":", label="… reaching over the yaw axis")
        )
    if lim.keep_out is not None:
        ax.add_patch(
            Circle((0.0, 0.0), lim.keep_out, color=KEEP_OUT, alpha=0.3, lw=0, gid="keep-out")
        )
        handles.append(
            plt.Rectangle((0, 0), 1, 1, color=KEEP_OUT, alpha=0.3, label="keep-out radius")
        )
    if lim.box_xy is not None:
        x0, x1, y0, y1 = lim.box_xy
        ax.add_patch(
            Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec=BOX, lw=1.2, ls="-.", gid="box")
        )
        handles.append(plt.Line2D([], [], color=BOX, ls="-.", label="box: x, y sides"))
    if q is not None:
        draw_arm_top(ax, model, q)
        handles.append(plt.Line2D([], [], color="black", lw=3, label="arm at the start pose"))
    ax.plot([0], [0], "k+", ms=8, zorder=5)
    finish_map(ax, top.extent, ("x (m)", "y (m)"), handles, legend)
    return image


def arm_points(model: CylindricalArm, q: Any) -> NDArray[np.float64]:
    """The arm's points in space, shape (6, 3): base, shoulder column top, shoulder,
    elbow, wrist, tool (m)."""
    qa = np.asarray(q, dtype=np.float64)
    pts = model.plane_points(qa)
    psi = float(qa[0])
    d = model.tool_lateral
    c, s = math.cos(psi), math.sin(psi)
    out = [(0.0, 0.0, 0.0), (0.0, 0.0, float(pts["shoulder"][1]))]
    for k in ("shoulder", "elbow", "wrist"):
        u, z = (float(v) for v in pts[k])
        out.append((u * c, u * s, z))
    u, z = (float(v) for v in pts["tool"])
    out.append((u * c - d * s, u * s + d * c, z))
    return np.array(out)


def draw_arm_top(ax: Any, model: CylindricalArm, q: Any, **style: Any) -> list[Any]:
    """The arm at q seen from above."""
    p = arm_points(model, q)
    kw = {"color": "black", "lw": 3.0, "solid_capstyle": "round", "zorder": 6}
    kw.update(style)
    return list(ax.plot(p[1:, 0], p[1:, 1], **kw))


def workspace_figure(
    config: ArmConfig, *, resolution: int = 400, pitch: float | None = None
) -> Any:
    """The figure of :func:`plot_spatial_workspace` (side view, top view), not saved."""
    plt = pyplot()
    model, lim = spatial_of(config)
    q = start_q(config, model)
    if pitch is None:
        pitch = float(model.forward(q)[3]) if model.has_wrist else 0.0
    plane = plane_region(model, lim, pitch, resolution)
    top = top_region(model, lim, plane, resolution)
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(13.5, 6.4))
    fig.subplots_adjust(wspace=0.4)
    ax_s.set_label("side")
    ax_t.set_label("top")
    draw_side(ax_s, model, lim, plane, q=q)
    draw_top(ax_t, model, lim, top, q=q)
    held = (
        f"tool pitch held at {math.degrees(pitch):.0f}°" if model.has_wrist else "tool kept level"
    )
    ax_s.set_title(f"side: in the arm's plane (any yaw), {held}", fontsize=10)
    lo, hi = (math.degrees(v) for v in top.yaw_range)
    ax_t.set_title(f"top: swept by the yaw, {lo:.0f}° to {hi:.0f}°", fontsize=10)
    tool = f"wrist tool {model.tool_length:g} m" if model.has_wrist else "level tool"
    fig.suptitle(
        f"Reachable workspace — {Path(config.source).name}: ℓ1 = {model.l1:g} m, "
        f"ℓ2 = {model.l2:g} m, {model.elbow} elbow, {tool}",
        fontsize=11,
    )
    return fig


def plot_spatial_workspace(
    config: ArmConfig, output: str | Path, *, resolution: int = 400, pitch: float | None = None
) -> Path:
    """Draw a cylindrical arm's workspace to ``output`` (.png or .svg): the region in the
    arm's plane and the same swept by the yaw, seen from above."""
    path = check_output(output)
    return save(workspace_figure(config, resolution=resolution, pitch=pitch), path)
