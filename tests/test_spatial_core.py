"""The cylindrical arm model: its velocity map against SymPy and finite differences, its
bands, its position inverse, its array path and its errors.

SymPy derives the forward kinematics from the model's definition (yaw, shoulder offset,
the pair, the tool) independently of the code; its Jacobian, inverted numerically, is
what ``joint_rates`` must equal outside the bands.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import sympy as sp

from armjog.core.model import ArmModel
from armjog.core.spatial import AXIS_STATUSES, CylindricalArm, qdot
from armjog.errors import InputError

GEOMETRIES: list[dict[str, Any]] = [
    # SO-101-like: relative elbow, wrist tool.
    dict(
        l1=0.116,
        l2=0.135,
        shoulder_radial=0.030,
        shoulder_height=0.119,
        tool="wrist",
        tool_length=0.159,
    ),
    # MeArm-like: absolute angles, level tool with a radial offset.
    dict(
        l1=0.08,
        l2=0.08,
        shoulder_radial=0.02,
        shoulder_height=0.05,
        tool="level",
        tool_radial=0.048,
        tool_height=-0.01,
    ),
    # Unequal links, shoulder behind the axis, a tool hanging down, off the arm's plane.
    dict(
        l1=0.3,
        l2=0.1,
        shoulder_radial=-0.02,
        shoulder_height=0.2,
        tool="level",
        tool_radial=0.0,
        tool_height=-0.05,
        tool_lateral=0.01,
    ),
    dict(
        l1=0.1,
        l2=0.25,
        shoulder_radial=0.0,
        shoulder_height=0.0,
        tool="wrist",
        tool_length=0.05,
        tool_lateral=-0.0004,
    ),
]
CASES = [(g, elbow) for g in GEOMETRIES for elbow in ("absolute", "relative")]
IDS = [f"{g['tool']}-{g['l1']}-{g['l2']}-{e}" for g, e in CASES]


def make(geometry: dict[str, Any], elbow: str, **extra: Any) -> CylindricalArm:
    g = dict(geometry)
    return CylindricalArm(g.pop("l1"), g.pop("l2"), elbow, **g, **extra)  # type: ignore[arg-type]


def sympy_model(geometry: dict[str, Any], elbow: str) -> tuple[Any, Any]:
    """p(q) and ∂p/∂q from the definitions, lambdified: (forward, jacobian)."""
    g = geometry
    d = g.get("tool_lateral", 0.0)
    psi, a, b, th = sp.symbols("psi alpha beta theta", real=True)
    b_abs = a + b if elbow == "relative" else b
    u = g["shoulder_radial"] + g["l1"] * sp.cos(a) + g["l2"] * sp.cos(b_abs)
    z = g["shoulder_height"] + g["l1"] * sp.sin(a) + g["l2"] * sp.sin(b_abs)
    if g["tool"] == "wrist":
        phi = b_abs + th if elbow == "relative" else th
        u += g["tool_length"] * sp.cos(phi)
        z += g["tool_length"] * sp.sin(phi)
        q = [psi, a, b, th]
        p = [u * sp.cos(psi) - d * sp.sin(psi), u * sp.sin(psi) + d * sp.cos(psi), z, phi]
    else:
        u += g["tool_radial"]
        z += g["tool_height"]
        q = [psi, a, b]
        p = [u * sp.cos(psi) - d * sp.sin(psi), u * sp.sin(psi) + d * sp.cos(psi), z]
    jac = sp.Matrix(p).jacobian(sp.Matrix(q))
    return sp.lambdify([q], p, "numpy"), sp.lambdify([q], jac, "numpy")


def rates(arm: CylindricalArm, q: np.ndarray, v: np.ndarray, **kw: Any) -> Any:
    """``joint_rates`` for one state given as vectors, as the floats the loop passes."""
    qf = [float(x) for x in q]
    vf = [float(x) for x in v]
    if arm.has_wrist:
        return arm.joint_rates(*qf[:3], *vf[:3], wrist=qf[3], pitch_rate=vf[3], **kw)
    return arm.joint_rates(*qf, *vf, **kw)


def random_states(arm: CylindricalArm, rng: np.random.Generator, n: int) -> tuple[Any, Any]:
    m = len(arm.joint_names)
    return rng.uniform(-4.0, 4.0, (n, m)), rng.normal(0.0, 0.1, (n, m))


@pytest.mark.parametrize(("geometry", "elbow"), CASES, ids=IDS)
def test_map_is_the_inverse_of_the_sympy_jacobian(geometry: dict[str, Any], elbow: str) -> None:
    """Outside both bands, the rates are J⁻¹v for SymPy's J (to rounding), the code's own
    forward and Jacobian equal SymPy's, and the achieved velocity is the request."""
    arm = make(geometry, elbow)
    fwd, jac = sympy_model(geometry, elbow)
    rng = np.random.default_rng(11)
    qs, vs = random_states(arm, rng, 400)
    checked = 0
    for q, v in zip(qs, vs, strict=True):
        assert arm.forward(q) == pytest.approx(np.array(fwd(q), dtype=float), abs=1e-14)
        j = np.array(jac(q), dtype=float)
        assert arm.jacobian(q) == pytest.approx(j, abs=1e-14)
        r = rates(arm, q, v)
        if r.status != "ok" or r.axis_status != "ok":
            continue
        checked += 1
        exact = np.linalg.solve(j, v)
        got = qdot(arm, r)
        assert got == pytest.approx(exact, rel=1e-9, abs=1e-12 * np.abs(exact).max())
        achieved = [r.achieved_vx, r.achieved_vy, r.achieved_vz]
        if arm.has_wrist:
            achieved.append(r.achieved_pitch_rate)
        assert achieved == pytest.approx(v, abs=1e-12)
        assert r.scale == 1.0
    assert checked > 300


@pytest.mark.parametrize(("geometry", "elbow"), CASES, ids=IDS)
def test_jacobian_matches_finite_differences(geometry: dict[str, Any], elbow: str) -> None:
    arm = make(geometry, elbow)
    rng = np.random.default_rng(12)
    h = 1e-6
    for q in random_states(arm, rng, 100)[0]:
        eye = np.eye(len(q))
        fd = np.stack(
            [(arm.forward(q + h * e) - arm.forward(q - h * e)) / (2 * h) for e in eye], axis=1
        )
        assert arm.jacobian(q) == pytest.approx(fd, abs=1e-8)


def test_yaw_rate_is_the_tangential_closed_form() -> None:
    """dψ/dt = (x·vy − y·vx) / r², r the tool point's distance from the yaw axis (a
    tool point in the arm's plane through the axis)."""
    arm = make(GEOMETRIES[0], "relative")
    assert arm.tool_lateral == 0.0
    rng = np.random.default_rng(13)
    for q, v in zip(*random_states(arm, rng, 200), strict=True):
        r = rates(arm, q, v)
        if r.axis_status != "ok":
            continue
        x, y, _, _ = arm.forward(q)
        assert r.yaw_rate == pytest.approx((x * v[1] - y * v[0]) / (x * x + y * y), rel=1e-12)


def on_axis_pose(arm: CylindricalArm, u: float, psi: float, branch: float) -> np.ndarray:
    """A pose whose tool point is at signed radial distance u in the plane at yaw ψ."""
    phi = -1.2  # a wrist tool pointing down and out
    tu = arm.tool_length * math.cos(phi) if arm.has_wrist else arm.tool_radial
    du = u - arm.shoulder_radial - tu  # the wrist point from the shoulder, well in reach
    radius = 0.5 * (max(arm.inner_reach, abs(du)) + arm.reach)
    dz = math.sqrt(radius**2 - du * du)
    a, b = arm.pair.inverse(du, dz, branch)
    q = np.array([psi, a, b] + ([arm.wrist_from_pitch(a, b, phi)] if arm.has_wrist else []))
    assert float(arm.radial(q)) == pytest.approx(u, abs=1e-12)
    return q


@pytest.mark.parametrize(("geometry", "elbow"), CASES, ids=IDS)
def test_axis_band_is_continuous_bounded_and_exact_elsewhere(
    geometry: dict[str, Any], elbow: str
) -> None:
    """Across the tool point's distance u from the yaw axis: exactly v_t/u outside the
    band, v_t·u/u_b² inside it (so no jump at its edge and |dψ/dt| ≤ |v_t|/u_b), 0 with
    "on_axis" on it; the radial, vertical and pitch parts exact throughout."""
    arm = make(geometry, elbow)
    ub = arm.axis_band
    psi = 0.7
    vt = 0.2
    v = np.array([-vt * math.sin(psi), vt * math.cos(psi), 0.03, 0.1][: len(arm.joint_names)])
    prev = None
    for u in np.linspace(-2 * ub, 2 * ub, 81):
        q = on_axis_pose(arm, float(u), psi, -1.0)
        r = rates(arm, q, v)
        assert math.isfinite(r.yaw_rate)
        assert abs(r.yaw_rate) <= vt / ub * (1 + 1e-12)
        if abs(u) >= ub * (1 + 1e-12):
            assert r.axis_status == "ok"
            assert r.yaw_rate == pytest.approx(vt / u, rel=1e-9)
        elif abs(u) < ub * (1 - 1e-12):
            assert r.axis_status in ("near_axis", "on_axis")
            uq = float(arm.radial(q))  # u as the pose gives it (u = 0 to rounding)
            assert r.yaw_rate == pytest.approx(vt * uq / ub**2, rel=1e-9, abs=1e-15)
        if r.status == "ok":  # the in-plane and pitch requests are met, band or not
            assert r.achieved_vz == pytest.approx(0.03, abs=1e-12)
        if prev is not None:
            assert abs(r.yaw_rate - prev) <= vt / ub * (4 * ub / 80) / ub * 1.01
        prev = r.yaw_rate
    exactly_on = rates(arm, on_axis_pose(arm, 0.0, psi, -1.0), v)
    assert exactly_on.axis_status == "on_axis"
    assert abs(exactly_on.yaw_rate) <= 1e-9 * vt / ub
    assert AXIS_STATUSES == ("ok", "near_axis", "on_axis")


@pytest.mark.parametrize(("geometry", "elbow"), CASES, ids=IDS)
def test_rates_finite_and_bounded_everywhere(geometry: dict[str, Any], elbow: str) -> None:
    """On and near the straight and folded poses and the yaw axis, together: every rate
    finite and below a bound set by the bands (unit requests)."""
    arm = make(geometry, elbow)
    rng = np.random.default_rng(14)
    bound = 0.0
    for u in (0.0, 1e-12, 0.3 * arm.axis_band, arm.axis_band):
        for q0 in (on_axis_pose(arm, u, 0.2, s) for s in (1.0, -1.0)):
            for d in (0.0, 1e-12, 1e-6, 0.01):
                q = q0.copy()
                q[2] = q[1] + d if elbow == "absolute" else d  # straight arm
                for v in rng.normal(size=(20, len(q))):
                    v /= np.linalg.norm(v)
                    r = rates(arm, q, v)
                    vals = qdot(arm, r)
                    assert np.isfinite(vals).all()
                    bound = max(bound, float(np.abs(vals).max()))
    # The pair's rates are bounded by |v| / (min link · band) times a small factor; the
    # yaw by |v| / axis_band.
    limit = 10.0 / (min(arm.l1, arm.l2) * arm.pair.singular_band) + 1.0 / arm.axis_band
    assert bound < limit


@pytest.mark.parametrize(("geometry", "elbow"), CASES, ids=IDS)
def test_inverse_round_trips_on_both_branches_and_sides(
    geometry: dict[str, Any], elbow: str
) -> None:
    arm = make(geometry, elbow)
    rng = np.random.default_rng(15)
    for q in random_states(arm, rng, 300)[0]:
        p = arm.forward(q)
        for branch in (1.0, -1.0):
            q2 = arm.inverse(p, branch, q)
            assert arm.forward(q2) == pytest.approx(p, abs=1e-12)
            assert arm.branch(q2) in (branch, 0.0)
            assert abs(q2[0] - q[0]) <= math.pi + 1e-12
        # The branch of q itself, and the same side of the yaw axis: q back.
        b = arm.branch(q)
        if b != 0.0 and abs(float(arm.radial(q))) > 1e-9:
            q3 = arm.inverse(p, b, q)
            assert arm.forward(q3) == pytest.approx(p, abs=1e-12)
            assert np.sign(arm.radial(q3)) == np.sign(arm.radial(q))
            assert q3[:3] == pytest.approx(q[:3], abs=1e-6)


def test_inverse_refuses_an_unreachable_point() -> None:
    arm = make(GEOMETRIES[0], "relative")
    with pytest.raises(InputError, match="out of reach") as e:
        arm.inverse(np.array([1.0, 0.0, 0.1, 0.0]), -1.0, np.zeros(4))
    assert e.value.argument == "p"
    offset = make(GEOMETRIES[2], "absolute")  # 10 mm off the arm's plane
    with pytest.raises(InputError, match="lateral offset"):
        offset.inverse(np.array([0.005, 0.0, 0.3]), -1.0, np.zeros(3))


@pytest.mark.parametrize(("geometry", "elbow"), CASES, ids=IDS)
def test_project_reach_lands_in_reach_and_keeps_reachable_points(
    geometry: dict[str, Any], elbow: str
) -> None:
    arm = make(geometry, elbow)
    rng = np.random.default_rng(16)
    near = np.zeros(len(arm.joint_names))
    for q in random_states(arm, rng, 100)[0]:
        p = arm.forward(q)
        assert arm.project_reach(p) == pytest.approx(p, abs=1e-12)
    for _ in range(200):
        p = rng.uniform(-1.5, 1.5, len(arm.task_names)) * arm.reach
        pr = arm.project_reach(p)
        arm.inverse(pr, -1.0, near)  # does not raise
        if arm.has_wrist:
            assert pr[3] == p[3]


def test_array_path_equals_scalar_path() -> None:
    rng = np.random.default_rng(17)
    for geometry, elbow in CASES:
        arm = make(geometry, elbow)
        qs, vs = random_states(arm, rng, 300)
        qs[:50, 2] = qs[:50, 1] if elbow == "absolute" else 0.0  # in the pair's band
        for i in range(50, 100):  # in the axis band
            qs[i] = on_axis_pose(arm, float(rng.uniform(-1, 1)) * arm.axis_band, 0.3, 1.0)
        n = len(arm.joint_names)
        limit = [2.0, 1.5, 1.0, 3.0][:n]
        kw: dict[str, Any] = {"max_rate": limit}
        if arm.has_wrist:
            kw.update(wrist=qs[:, 3], pitch_rate=vs[:, 3])
        batch = arm.joint_rates(*qs[:, :3].T, *vs[:, :3].T, **kw)
        for i in range(len(qs)):
            one = rates(arm, qs[i], vs[i], max_rate=limit)
            for field in one._fields:
                got = getattr(batch, field)[i]
                if isinstance(getattr(one, field), str):
                    assert got == getattr(one, field), field
                else:
                    assert got == pytest.approx(getattr(one, field), rel=1e-12, abs=1e-15)
        assert {"near_singular", "singular"} & set(batch.status)
        assert "near_axis" in set(batch.axis_status)


def test_max_rate_scales_every_rate_alike() -> None:
    arm = make(GEOMETRIES[0], "relative")
    q = np.array([0.3, 0.9, -1.6, 0.7])
    v = np.array([0.2, 0.1, -0.05, 0.5])
    free = rates(arm, q, v)
    lim = rates(arm, q, v, max_rate=[0.5, 0.5, 0.5, 0.5])
    assert lim.scale < 1.0
    assert qdot(arm, lim) == pytest.approx(qdot(arm, free) * lim.scale, rel=1e-12)
    assert np.abs(qdot(arm, lim)).max() == pytest.approx(0.5, rel=1e-12)
    ach = [lim.achieved_vx, lim.achieved_vy, lim.achieved_vz, lim.achieved_pitch_rate]
    assert ach == pytest.approx(v * lim.scale, abs=1e-12)


def test_holding_pitch_moves_the_wrist_against_the_pair() -> None:
    """A pure translation on a wrist arm leaves the pitch where it is: dφ/dt = 0 means
    the wrist turns back exactly what the pair turns (relative elbow)."""
    arm = make(GEOMETRIES[0], "relative")
    r = arm.joint_rates(0.3, 0.9, -1.6, 0.05, -0.02, 0.03, wrist=0.7)
    assert r.wrist_rate == pytest.approx(-(r.alpha_rate + r.beta_rate), rel=1e-14)
    assert r.achieved_pitch_rate == 0.0


def test_huge_angles_give_finite_rates() -> None:
    arm = make(GEOMETRIES[0], "relative")
    r = arm.joint_rates(1e308, 1e308, 1e308, 0.1, 0.0, 0.0, wrist=1e308)
    assert all(math.isfinite(x) for x in qdot(arm, r))
    a = arm.joint_rates(np.full(3, 1e308), 1e308, 1e308, 0.1, 0.0, 0.0, wrist=1e308)
    assert np.isfinite(a.yaw_rate).all() and np.isfinite(a.wrist_rate).all()


def test_the_model_has_the_interface() -> None:
    for geometry, elbow in CASES:
        arm = make(geometry, elbow, joint_names=None)
        model: ArmModel = arm
        n = len(model.joint_names)
        assert model.jacobian(np.zeros(n)).shape == (len(model.task_names), n)
        assert model.tip_axes == (0, 1, 2) and model.up_axis == 2
        assert model.reach == arm.l1 + arm.l2
        assert model.inner_reach == abs(arm.l1 - arm.l2)
        assert model.singularity(np.zeros(n)) == 0.0  # α = β = 0: straight either way
        assert model.branch(np.zeros(n)) == 0.0
        pref_up = model.preferred_branch(model.forward(np.zeros(n) + 0.3), "up")
        pref_down = model.preferred_branch(model.forward(np.zeros(n) + 0.3), "down")
        assert pref_up == -pref_down


def test_preferred_branch_bends_the_elbow_up() -> None:
    """ "up" puts the elbow above the shoulder-to-wrist line, reaching forward."""
    arm = make(GEOMETRIES[0], "relative")
    p = np.array([0.2, 0.05, 0.15, 0.0])
    q = arm.inverse(p, arm.preferred_branch(p, "up"), np.zeros(4))
    pts = arm.plane_points(q)
    (su, sz), (eu, ez), (wu, wz) = pts["shoulder"], pts["elbow"], pts["wrist"]
    # The elbow is above the line from the shoulder to the wrist point.
    assert (wu - su) * (ez - sz) - (wz - sz) * (eu - su) > 0


# ------------------------------------------------------------------ bad input


def test_bad_arguments_are_named() -> None:
    arm = make(GEOMETRIES[0], "relative")
    level = make(GEOMETRIES[1], "absolute")
    with pytest.raises(InputError, match="vz must be finite") as e:
        arm.joint_rates(0.0, 0.5, -1.0, 0.0, 0.0, math.nan, wrist=0.0)
    assert e.value.argument == "vz"
    with pytest.raises(InputError, match=r"element \(2,\)") as e:
        arm.joint_rates(np.array([0.0, 0.1, math.inf]), 0.5, -1.0, 0.0, 0.0, 0.0, wrist=0.0)
    assert e.value.argument == "psi" and e.value.index == (2,)
    with pytest.raises(InputError, match="wrist=") as e:
        arm.joint_rates(0.0, 0.5, -1.0, 0.0, 0.0, 0.0)
    assert e.value.argument == "wrist"
    with pytest.raises(InputError, match="cannot take a pitch rate") as e:
        level.joint_rates(0.0, 0.5, 1.0, 0.0, 0.0, 0.0, pitch_rate=0.1)
    assert e.value.argument == "pitch_rate"
    with pytest.raises(InputError, match="no wrist pitch joint") as e:
        level.joint_rates(0.0, 0.5, 1.0, 0.0, 0.0, 0.0, wrist=0.1)
    with pytest.raises(InputError, match="do not broadcast"):
        arm.joint_rates(np.zeros(3), np.zeros(4), 0.0, 0.0, 0.0, 0.0, wrist=0.0)
    with pytest.raises(InputError, match="4 numbers") as e:
        arm.joint_rates(0.0, 0.5, -1.0, 0.0, 0.0, 0.0, wrist=0.0, max_rate=[1.0, 2.0])
    assert e.value.argument == "max_rate"
    with pytest.raises(InputError, match="positive"):
        arm.joint_rates(0.0, 0.5, -1.0, 0.0, 0.0, 0.0, wrist=0.0, max_rate=-1.0)
    with pytest.raises(InputError, match="must be a number"):
        arm.joint_rates("a", 0.5, -1.0, 0.0, 0.0, 0.0, wrist=0.0)
    with pytest.raises(InputError, match="q must hold 4"):
        arm.forward([0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="p must be 4"):
        arm.project_reach([0.1, 0.0, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        (dict(l1=-0.1, l2=0.1), "l1"),
        (dict(l1=0.1, l2=math.inf), "l2"),
        (dict(l1=0.1, l2=0.1, elbow="bent"), "elbow"),
        (dict(l1=0.1, l2=0.1, shoulder_radial=math.nan), "shoulder_radial"),
        (dict(l1=0.1, l2=0.1, shoulder_height="high"), "shoulder_height"),
        (dict(l1=0.1, l2=0.1, tool="claw"), "tool"),
        (dict(l1=0.1, l2=0.1, tool="wrist"), "tool_length"),
        (dict(l1=0.1, l2=0.1, tool="wrist", tool_length=0.0), "tool_length"),
        (dict(l1=0.1, l2=0.1, tool="wrist", tool_length=0.1, tool_radial=0.1), "tool_radial"),
        (dict(l1=0.1, l2=0.1, tool_length=0.1), "tool_length"),
        (dict(l1=0.1, l2=0.1, tool_height=math.inf), "tool_height"),
        (dict(l1=0.1, l2=0.1, tool_lateral=math.nan), "tool_lateral"),
        (dict(l1=0.1, l2=0.1, axis_band=0.0), "axis_band"),
        (dict(l1=0.1, l2=0.1, joint_names=("a", "a", "b")), "joint_names"),
        (dict(l1=0.1, l2=0.1, joint_names=("a", "b")), "joint_names"),
    ],
)
def test_bad_geometry_is_named(kwargs: dict[str, Any], argument: str) -> None:
    with pytest.raises(InputError) as e:
        CylindricalArm(**kwargs)
    assert e.value.argument == argument
    assert argument in str(e.value)


def test_docstring_example() -> None:
    import doctest

    import armjog.core.spatial

    result = doctest.testmod(armjog.core.spatial)
    assert result.attempted >= 3 and result.failed == 0


def test_compiled_batch_equals_the_numpy_path() -> None:
    """Large batches go through the numba kernel; it gives the numpy path's results (to
    rounding: its sin/cos is a polynomial, within 2 ulp), status codes included."""
    from armjog.core import _spatial_batch

    rng = np.random.default_rng(18)
    for geometry, elbow in CASES:
        arm = make(geometry, elbow)
        n = 4096
        qs, vs = random_states(arm, rng, n)
        qs[:300, 2] = qs[:300, 1] if elbow == "absolute" else 0.0  # the pair's band
        for i in range(300, 600):  # the axis band
            qs[i] = on_axis_pose(arm, float(rng.uniform(-1, 1)) * arm.axis_band, 0.3, 1.0)
        m = len(arm.joint_names)
        limit = [2.0, 1.5, 1.0, 3.0][:m]
        arrays = [*qs[:, :3].T, *vs[:, :3].T] + ([qs[:, 3], vs[:, 3]] if arm.has_wrist else [])
        kw: dict[str, Any] = {"wrist": qs[:, 3], "pitch_rate": vs[:, 3]} if arm.has_wrist else {}
        compiled = arm.joint_rates(*qs[:, :3].T, *vs[:, :3].T, **kw, max_rate=limit)
        assert _spatial_batch._dispatcher is not None and not _spatial_batch._failed
        plain = arm._batch_numpy([np.ascontiguousarray(a) for a in arrays], arm._max_rate(limit))
        for field in FIELDS:
            got, want = getattr(compiled, field), getattr(plain, field)
            assert got == pytest.approx(want, rel=1e-11, abs=1e-13), field
        assert (compiled.status_code == plain.status_code).all()
        assert (compiled.axis_code == plain.axis_code).all()
        assert compiled.status_code.max() >= 1 and compiled.axis_code.max() >= 1


FIELDS = (
    "yaw_rate",
    "alpha_rate",
    "beta_rate",
    "wrist_rate",
    "scale",
    "achieved_vx",
    "achieved_vy",
    "achieved_vz",
    "achieved_pitch_rate",
)
