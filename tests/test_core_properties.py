"""Laws the velocity map obeys, checked by hypothesis (derandomized: see conftest.py).

Residuals are computed in 40-digit arithmetic from the float inputs and outputs, so a
tolerance measures the code's error and not the test's own rounding.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from armjog import STATUSES, TwoLinkArm
from armjog.core import DEFAULT_SINGULAR_BAND

BAND = DEFAULT_SINGULAR_BAND
elbows = st.sampled_from(["absolute", "relative"])
angles = st.floats(-10.0, 10.0)


@st.composite
def moderate_arms(draw: st.DrawFn) -> tuple[float, float, float]:
    """(ℓ1, ℓ2, unit): a common unit from 1e-6 to 1e6 times factors in [0.1, 1].

    The length ratio stays within 10: with the relative convention, β_rel's rate is
    dβ_abs/dt − dα/dt, whose rounding adds an error ∝ (ℓ2/ℓ1) to J·ω.
    """
    unit = 10.0 ** draw(st.floats(-6.0, 6.0))
    return unit * draw(st.floats(0.1, 1.0)), unit * draw(st.floats(0.1, 1.0)), unit


#: A velocity component in units of the arm's size: 0, or 1e-3 … 10 of either sign
#: (no subnormal numbers, whose few digits would swamp every relative tolerance).
component = st.one_of(
    st.just(0.0),
    st.tuples(st.sampled_from([-1.0, 1.0]), st.floats(1e-3, 10.0)).map(lambda t: t[0] * t[1]),
)


def velocity(unit: float) -> st.SearchStrategy[tuple[float, float]]:
    return st.tuples(component, component).map(lambda v: (v[0] * unit, v[1] * unit))


def tip_velocity_exact(
    arm: TwoLinkArm, a: float, b: float, alpha_rate: float, beta_rate: float
) -> tuple[mpmath.mpf, mpmath.mpf]:
    """J(α, β)·ω in 40 digits, from the float angles and rates, in the arm's convention."""
    with mpmath.workdps(40):
        a_, b_ = mpmath.mpf(a), mpmath.mpf(b)
        ar, br = mpmath.mpf(alpha_rate), mpmath.mpf(beta_rate)
        if arm.elbow == "relative":
            b_, br = a_ + b_, ar + br
        l1, l2 = mpmath.mpf(arm.l1), mpmath.mpf(arm.l2)
        vx = -l1 * mpmath.sin(a_) * ar - l2 * mpmath.sin(b_) * br
        vy = l1 * mpmath.cos(a_) * ar + l2 * mpmath.cos(b_) * br
        return vx, vy


def rel_diff(got: tuple[mpmath.mpf, mpmath.mpf], want: tuple[float, float]) -> float:
    with mpmath.workdps(40):
        err = mpmath.hypot(got[0] - want[0], got[1] - want[1])
        size = mpmath.hypot(want[0], want[1])
        return float(err / size) if size else float(err)


# ---------------------------------------------------------------------------- exactness


@settings(max_examples=300)
@given(data=st.data(), arm_=moderate_arms(), a=angles, b=angles, elbow=elbows)
def test_ok_means_exact_inverse(data: st.DataObject, arm_, a: float, b: float, elbow: str) -> None:
    """status == "ok" ⇒ J·ω = v to 1e-12 relative (J·ω = scale·v with a speed limit)."""
    l1, l2, unit = arm_
    vx, vy = data.draw(velocity(unit))
    max_rate = data.draw(st.none() | st.floats(0.01, 100.0) | st.just(math.inf))
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    r = arm.joint_rates(a, b, vx, vy, max_rate)
    assume(r.status == "ok")
    if vx == vy == 0.0:
        assert (r.alpha_rate, r.beta_rate) == (0.0, 0.0)
        return
    produced = tip_velocity_exact(arm, a, b, r.alpha_rate, r.beta_rate)
    assert rel_diff(produced, (r.scale * vx, r.scale * vy)) <= 1e-12
    # achieved_v* report what the rates produce (to rounding of that product)
    assert rel_diff(produced, (r.achieved_vx, r.achieved_vy)) <= 1e-12


def test_ok_is_the_common_case() -> None:
    """Guard against the property above passing vacuously: most random poses are "ok"."""
    rng = np.random.default_rng(5)
    arm = TwoLinkArm(0.2, 0.15)
    statuses = [
        arm.joint_rates(*map(float, rng.uniform(-10, 10, 2)), 0.1, 0.0).status for _ in range(1000)
    ]
    assert statuses.count("ok") > 900


# ---------------------------------------------------------------------------- speed limit


@settings(max_examples=300)
@given(
    data=st.data(),
    arm_=moderate_arms(),
    a=angles,
    b=angles,
    elbow=elbows,
    mr=st.tuples(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3)),
    pair=st.booleans(),
)
def test_max_rate_is_respected_and_scaling_keeps_direction(
    data: st.DataObject, arm_, a: float, b: float, elbow: str, mr, pair: bool
) -> None:
    """|dα/dt| ≤ mr_α and |dβ/dt| ≤ mr_β; the result is the unlimited one times ``scale``
    (so the tip keeps its direction); scale is as large as the limits allow."""
    l1, l2, unit = arm_
    vx, vy = data.draw(velocity(unit))
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    limits = mr if pair else (mr[0], mr[0])
    free = arm.joint_rates(a, b, vx, vy)
    r = arm.joint_rates(a, b, vx, vy, limits if pair else mr[0])
    ulp = 1 + 4e-16
    assert abs(r.alpha_rate) <= limits[0] * ulp
    assert abs(r.beta_rate) <= limits[1] * ulp
    assert 0.0 < r.scale <= 1.0
    assert r.status == free.status
    rates = np.array([r.alpha_rate, r.beta_rate])
    scaled = r.scale * np.array([free.alpha_rate, free.beta_rate])
    assert np.hypot(*(rates - scaled)) <= 1e-14 * np.hypot(*scaled)
    # achieved = J·ω, rounded to a few ulps of the terms ℓ·|rate| it sums
    achieved = np.array([r.achieved_vx, r.achieved_vy])
    scaled = r.scale * np.array([free.achieved_vx, free.achieved_vy])
    terms = (l1 + l2) * np.abs(rates).sum()
    assert np.hypot(*(achieved - scaled)) <= 1e-14 * terms
    need = max(abs(free.alpha_rate) / limits[0], abs(free.beta_rate) / limits[1])
    if need <= 1.0:
        assert r.scale == 1.0
    else:  # the binding joint ends exactly at its limit
        assert r.scale == pytest.approx(1.0 / need, rel=1e-15)


@settings(max_examples=200)
@given(data=st.data(), arm_=moderate_arms(), a=angles, b=angles, elbow=elbows)
def test_ok_achieves_the_requested_direction(
    data: st.DataObject, arm_, a: float, b: float, elbow: str
) -> None:
    """When "ok", the achieved velocity is parallel to the request (and points the same
    way), even when a speed limit shrinks it."""
    l1, l2, unit = arm_
    vx, vy = data.draw(velocity(unit))
    assume(math.hypot(vx, vy) > 0.0)
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    r = arm.joint_rates(a, b, vx, vy, max_rate=data.draw(st.floats(0.01, 10.0)))
    assume(r.status == "ok")
    ax, ay = r.achieved_vx, r.achieved_vy
    norm = math.hypot(ax, ay) * math.hypot(vx, vy)
    assert abs(ax * vy - ay * vx) <= 1e-12 * norm
    assert ax * vx + ay * vy > 0.0


# ---------------------------------------------------------------------------- the band


def _edge_pose(a: float, which: int, inside: bool, delta: float) -> float:
    """β_abs just inside or just outside one of the band's four edges near d = 0 and π."""
    d_edge = math.asin(BAND)
    d = d_edge * (1 - delta if inside else 1 + delta)
    return a + (d, -d, math.pi - d, math.pi + d)[which]


@settings(max_examples=300)
@given(
    data=st.data(),
    arm_=moderate_arms(),
    a=angles,
    which=st.integers(0, 3),
    elbow=elbows,
)
def test_rates_are_continuous_across_the_band_edge(
    data: st.DataObject, arm_, a: float, which: int, elbow: str
) -> None:
    """Rates just inside (damped) and just outside (exact) the band's edge differ by O(δ).

    With the angles δ = 1e-9 (relative) apart, the exact inverse changes by about
    δ·|ω| (|dω/dd| ≈ |ω| / |tan d|, |d| ≈ band); a jump in the damping (as from a λ² that
    is not 0 at the edge) would change the weak part by a factor of order 1.
    """
    l1, l2, unit = arm_
    vx, vy = data.draw(velocity(unit))
    assume(math.hypot(vx, vy) > 0.0)
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    results = []
    for inside in (True, False):
        b_abs = _edge_pose(a, which, inside, 1e-9)
        results.append(arm.joint_rates(a, arm.from_absolute(a, b_abs), vx, vy))
    inner, outer = results
    assert inner.status == "near_singular" and outer.status == "ok"
    size = max(abs(outer.alpha_rate), abs(outer.beta_rate))
    assert abs(inner.alpha_rate - outer.alpha_rate) <= 1e-6 * size
    assert abs(inner.beta_rate - outer.beta_rate) <= 1e-6 * size
    gap = math.hypot(inner.achieved_vx - outer.achieved_vx, inner.achieved_vy - outer.achieved_vy)
    assert gap <= 1e-6 * math.hypot(vx, vy)


def sdls_reference(
    l1: float, l2: float, a: float, b_abs: float, vx: float, vy: float, band: float = BAND
) -> tuple[float, float]:
    """The module docstring's definition, by eigen-decomposition in 40 digits.

    ω = Σ_i e_i (e_i · Jᵀv) / (σ_i² + λ_i²) over the eigenpairs (σ_i², e_i) of JᵀJ, with
    λ1 = 0 for the strong pair and λ2² = σb² (1 − (w/band)²) for the weak one, w =
    |sin(β − α)| and σb² the weak eigenvalue at |sin(β − α)| = band. Returns
    (dα/dt, dβ_abs/dt).
    """
    with mpmath.workdps(40):
        a_, b_, l1_, l2_ = map(mpmath.mpf, (a, b_abs, l1, l2))
        jac = mpmath.matrix(
            [
                [-l1_ * mpmath.sin(a_), -l2_ * mpmath.sin(b_)],
                [l1_ * mpmath.cos(a_), l2_ * mpmath.cos(b_)],
            ]
        )
        g = jac.T * mpmath.matrix([mpmath.mpf(vx), mpmath.mpf(vy)])
        evals, evecs = mpmath.eigsy(jac.T * jac)
        weak = 0 if evals[0] <= evals[1] else 1
        cos_edge = mpmath.sqrt(1 - mpmath.mpf(band) ** 2)
        edge = mpmath.matrix([[l1_**2, l1_ * l2_ * cos_edge], [l1_ * l2_ * cos_edge, l2_**2]])
        sigma_b_sq = min(mpmath.eigsy(edge)[0])
        w = abs(mpmath.sin(b_ - a_))
        lam_sq = sigma_b_sq * (1 - (w / band) ** 2)
        omega = mpmath.matrix([0, 0])
        for i in range(2):
            e = evecs[:, i]
            coef = (e.T * g)[0] / (evals[i] + (lam_sq if i == weak else 0))
            omega += e * coef
        return float(omega[0]), float(omega[1])


@settings(max_examples=300)
@given(
    a=angles,
    near=st.sampled_from([0.0, math.pi]),
    frac=st.floats(-1.0, 1.0),
    l1=st.floats(-3.0, 3.0).map(lambda e: 10.0**e),
    l2=st.floats(-3.0, 3.0).map(lambda e: 10.0**e),
    v=st.tuples(component, component),
)
def test_band_rates_are_selectively_damped_least_squares(
    a: float, near: float, frac: float, l1: float, l2: float, v: tuple[float, float]
) -> None:
    """Inside the band the code computes the documented SDLS solution (reference by
    eigen-decomposition in 40 digits), for length ratios up to 1e6; and it stays bounded:
    |ω| ≤ 4 |v| / (min(ℓ1, ℓ2) · band), however close to the singularity."""
    d = near + frac * 0.999 * math.asin(BAND)
    b_abs = a + d
    vx, vy = v[0] * (l1 + l2), v[1] * (l1 + l2)
    arm = TwoLinkArm(l1, l2)
    r = arm.joint_rates(a, b_abs, vx, vy)
    assert r.status in ("near_singular", "singular")
    want = sdls_reference(l1, l2, a, b_abs, vx, vy)
    size = math.hypot(vx, vy) / (min(l1, l2) * BAND)
    assert abs(r.alpha_rate - want[0]) <= 1e-10 * size
    assert abs(r.beta_rate - want[1]) <= 1e-10 * size
    assert math.hypot(r.alpha_rate, r.beta_rate) <= 4 * size


# ---------------------------------------------------------------------------- singular


@settings(max_examples=300)
@given(
    a=st.floats(-10.0, 10.0),
    folded=st.booleans(),
    l1=st.floats(-4.0, 4.0).map(lambda e: 10.0**e),
    l2=st.floats(-4.0, 4.0).map(lambda e: 10.0**e),
    across=component,
    along=component,
    elbow=elbows,
)
def test_at_the_singularity_across_is_made_and_along_is_dropped(
    a: float, folded: bool, l1: float, l2: float, across: float, along: float, elbow: str
) -> None:
    """Links exactly in line (β_abs − α = 0, or π: folded back). v = across·t + along·n,
    with n along the links and t across them.

    The arm can make the part across the links (by turning both joints together) and
    the result does, to 1e-9 (the issue asks for 1%); it cannot make the part along them
    and drops it; the status says "singular".
    """
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    beta = (a + math.pi if folded else a) if elbow == "absolute" else (math.pi if folded else 0.0)
    speed = l1 + l2
    nx, ny = math.cos(a), math.sin(a)
    tx, ty = -ny, nx
    vx = speed * (across * tx + along * nx)
    vy = speed * (across * ty + along * ny)
    r = arm.joint_rates(a, beta, vx, vy)
    assert r.status == "singular"
    made_across = r.achieved_vx * tx + r.achieved_vy * ty
    made_along = r.achieved_vx * nx + r.achieved_vy * ny
    assert abs(made_across - speed * across) <= 1e-9 * speed
    assert abs(made_along) <= 1e-9 * speed
    assert math.isfinite(r.alpha_rate) and math.isfinite(r.beta_rate)


# ---------------------------------------------------------------------------- finiteness

extreme_lengths = st.floats(-100.0, 100.0).map(lambda e: 10.0**e)
extreme_velocity = st.one_of(
    st.just(0.0),
    st.tuples(st.sampled_from([-1.0, 1.0]), st.floats(-100.0, 100.0)).map(
        lambda t: t[0] * 10.0 ** t[1]
    ),
)


@st.composite
def any_pose(draw: st.DrawFn, elbow: str) -> tuple[float, float]:
    """Any angles, with exact singularities and sin α = 0 drawn often."""
    a = draw(
        st.one_of(
            st.floats(-1e6, 1e6),
            st.sampled_from([0.0, math.pi, -math.pi, math.pi / 4, 1e6]),
            st.floats(-1e300, 1e300),
        )
    )
    kind = draw(st.sampled_from(["any", "stretched", "folded", "near"]))
    if kind == "any":
        return a, draw(st.floats(-1e6, 1e6))
    d = {"stretched": 0.0, "folded": math.pi, "near": draw(st.floats(-0.06, 0.06))}[kind]
    return a, (a + d if elbow == "absolute" else d)


@settings(max_examples=500)
@given(
    data=st.data(),
    l1=extreme_lengths,
    l2=extreme_lengths,
    elbow=elbows,
    vx=extreme_velocity,
    vy=extreme_velocity,
    max_rate=st.one_of(
        st.none(),
        st.just(math.inf),
        st.floats(-100.0, 100.0).map(lambda e: 10.0**e),
        st.tuples(st.floats(1e-3, 1e3), st.just(math.inf)),
    ),
)
def test_finite_input_gives_finite_output(
    data: st.DataObject, l1: float, l2: float, elbow: str, vx: float, vy: float, max_rate
) -> None:
    """Lengths 1e-100…1e100 (any ratio), |v| ≤ 1e100, any angles incl. exact singularities
    and sin α = 0: every output is finite and within its documented range."""
    a, b = data.draw(any_pose(elbow))
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    r = arm.joint_rates(a, b, vx, vy, max_rate)
    values = (r.alpha_rate, r.beta_rate, r.scale, r.achieved_vx, r.achieved_vy)
    assert all(math.isfinite(x) for x in values), r
    assert r.status in STATUSES
    assert 0.0 < r.scale <= 1.0


def test_huge_relative_angles_do_not_overflow_into_nan() -> None:
    """α + β_rel overflows to inf for |α|, |β| near the float maximum; it is reduced."""
    arm = TwoLinkArm(1.0, 1.0, "relative")
    r = arm.joint_rates(1.7e308, 1.7e308, 1.0, 0.0)
    assert all(math.isfinite(x) for x in (r.alpha_rate, r.beta_rate, r.achieved_vx))
    arrays = arm.joint_rates(np.array([1.7e308, 0.1]), np.array([1.7e308, 1.0]), 1.0, 0.0)
    assert np.isfinite(arrays.alpha_rate).all() and np.isfinite(arrays.achieved_vx).all()


# ---------------------------------------------------------------------------- conventions


@settings(max_examples=300)
@given(data=st.data(), arm_=moderate_arms(), a=angles, b_abs=angles)
def test_both_conventions_move_the_tip_the_same_way(
    data: st.DataObject, arm_, a: float, b_abs: float
) -> None:
    """The same pose and request in both conventions: the same dα/dt and tip velocity,
    dβ_rel/dt = dβ_abs/dt − dα/dt, the same status."""
    l1, l2, unit = arm_
    vx, vy = data.draw(velocity(unit))
    absolute = TwoLinkArm(l1, l2, "absolute")
    relative = TwoLinkArm(l1, l2, "relative")
    b_rel = b_abs - a
    assume(abs(abs(math.sin(b_abs - a)) - BAND) > 1e-9)  # not on the band's edge itself
    ra = absolute.joint_rates(a, b_abs, vx, vy)
    rr = relative.joint_rates(a, b_rel, vx, vy)
    assert ra.status == rr.status
    # b_rel + a may differ from b_abs by an ulp; rates move by ≈ eps·|ω| / band per ulp
    size = math.hypot(vx, vy) / (min(l1, l2) * BAND**2)
    assert abs(rr.alpha_rate - ra.alpha_rate) <= 1e-12 * size
    assert abs(rr.beta_rate - (ra.beta_rate - ra.alpha_rate)) <= 1e-12 * size
    assert rr.achieved_vx == pytest.approx(ra.achieved_vx, abs=1e-12 * math.hypot(vx, vy))
    assert rr.achieved_vy == pytest.approx(ra.achieved_vy, abs=1e-12 * math.hypot(vx, vy))


# ---------------------------------------------------------------------------- types


def test_floats_in_floats_out() -> None:
    r = TwoLinkArm(1, 2).joint_rates(0, 1, 2, 3)  # ints are numbers too
    assert type(r.alpha_rate) is float and type(r.beta_rate) is float
    assert type(r.scale) is float and type(r.achieved_vx) is float
    assert type(r.status) is str
    r64 = TwoLinkArm(1, 2).joint_rates(np.float64(0), np.float32(1), 2.0, np.array(3.0))
    assert type(r64.alpha_rate) is float
    assert r64 == r


@settings(max_examples=100)
@given(
    states=st.lists(st.tuples(angles, angles, component, component), min_size=1, max_size=40),
    l1=st.floats(0.05, 2.0),
    l2=st.floats(0.05, 2.0),
    elbow=elbows,
    max_rate=st.none() | st.floats(0.1, 10.0),
    singular_every=st.integers(2, 5),
)
def test_arrays_give_the_scalar_results(
    states, l1: float, l2: float, elbow: str, max_rate, singular_every: int
) -> None:
    """Element i of the array result is the scalar result for state i (every status)."""
    states = [
        (a, a if (i % singular_every == 0 and elbow == "absolute") else b, vx, vy)
        for i, (a, b, vx, vy) in enumerate(states)
    ]
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    cols = [np.array(c) for c in zip(*states, strict=True)]
    batch = arm.joint_rates(*cols, max_rate)
    assert batch.alpha_rate.shape == (len(states),)
    for i, s in enumerate(states):
        one = arm.joint_rates(*s, max_rate)
        assert batch.status[i] == one.status
        got = (batch.alpha_rate[i], batch.beta_rate[i], batch.scale[i])
        got += (batch.achieved_vx[i], batch.achieved_vy[i])
        want = (one.alpha_rate, one.beta_rate, one.scale, one.achieved_vx, one.achieved_vy)
        size = 1.0 / (min(l1, l2) * BAND)
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14 * size)
