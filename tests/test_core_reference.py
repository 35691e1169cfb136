"""Reference values and the derivation: pinned numbers, SymPy, and the paper's eq. (7).

The paper (Whitton, 2016) solves J·ω = v by row reduction and gets eq. (7):

    dα/dt = −1/(ℓ1 sin α) · [vx + sin β · (vy sin α + vx cos α) / (sin α cos β − cos α sin β)]
    dβ/dt =  1/ℓ2 · (vy sin α + vx cos α) / (sin α cos β − cos α sin β)

(its ``dx/dy`` is a typo for ``dx/dt``). Here SymPy derives the inverse from eq. (1)
independently; both are compared with the code.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import sympy as sp

from armjog import TwoLinkArm
from armjog.core import STATUSES

# ---------------------------------------------------------------------------- pinned


def test_readme_example_pinned() -> None:
    """α = 30°, β = 75°, ℓ = (0.2, 0.15), v = (0.05, 0): the README's numbers.

    By hand: sin(β − α) = sin 45° = √2/2, cos 75° = (√6 − √2)/4, cos 30° = √3/2, so
    dα/dt = 0.05 cos 75° / (0.2 · √2/2) = (√3 − 1)/8 rad/s and
    dβ/dt = −0.05 cos 30° / (0.15 · √2/2) = −1/√6 rad/s.
    """
    arm = TwoLinkArm(0.2, 0.15)
    r = arm.joint_rates(math.radians(30), math.radians(75), 0.05, 0.0)
    assert r.status == "ok"
    assert r.scale == 1.0
    assert math.degrees(r.alpha_rate) == pytest.approx(5.24292770785503, rel=1e-14)
    assert math.degrees(r.beta_rate) == pytest.approx(-23.390904037010287, rel=1e-14)
    assert r.alpha_rate == pytest.approx((math.sqrt(3) - 1) / 8, rel=1e-14)
    assert r.beta_rate == pytest.approx(-1 / math.sqrt(6), rel=1e-14)
    assert (r.achieved_vx, r.achieved_vy) == pytest.approx((0.05, 0.0), abs=1e-15)


def test_readme_example_with_max_rate_pinned() -> None:
    """The README's Python example: max_rate = 90°/s does not bind (|dβ/dt| ≈ 23.4°/s),
    10°/s does: scale = 10 / 23.3909…, the joint at its limit is exactly at it."""
    arm = TwoLinkArm(l1=0.20, l2=0.15)
    a, b = math.radians(30), math.radians(75)
    free = arm.joint_rates(a, b, vx=0.05, vy=0.0, max_rate=math.radians(90))
    assert free.scale == 1.0
    assert math.degrees(free.beta_rate) == pytest.approx(-23.390904037010287, rel=1e-14)
    limited = arm.joint_rates(a, b, 0.05, 0.0, max_rate=math.radians(10))
    assert limited.scale == pytest.approx(10 / 23.390904037010287, rel=1e-14)
    assert math.degrees(limited.beta_rate) == pytest.approx(-10.0, rel=1e-14)
    assert limited.alpha_rate == pytest.approx(free.alpha_rate * limited.scale, rel=1e-15)


def test_stretched_singularity_pinned() -> None:
    """α = β = 0 (stretched along x), v = (1, 1), ℓ = (0.2, 0.15).

    J = [[0, 0], [ℓ1, ℓ2]]: only vy can be made. The minimum-norm rates for it are
    Jᵀ(0, 1)/(ℓ1² + ℓ2²) = (0.2, 0.15)/0.0625 = (3.2, 2.4) rad/s; vx is dropped.
    """
    r = TwoLinkArm(0.2, 0.15).joint_rates(0.0, 0.0, 1.0, 1.0)
    assert r.status == "singular"
    assert (r.alpha_rate, r.beta_rate) == pytest.approx((3.2, 2.4), rel=1e-12)
    assert (r.achieved_vx, r.achieved_vy) == pytest.approx((0.0, 1.0), abs=1e-12)


@pytest.mark.parametrize(("l1", "l2"), [(1.0, 1.0), (0.2, 0.15), (0.1, 0.3)])
def test_paper_example_pushing_outward_at_full_reach(l1: float, l2: float) -> None:
    """The paper's section 4: α = β = π/4, v = (1, 1) points straight out of the workspace.

    Finite rates, a status that is not "ok", and an achieved velocity of (almost) zero:
    v is entirely along the links, which the arm cannot do.
    """
    r = TwoLinkArm(l1, l2).joint_rates(math.pi / 4, math.pi / 4, 1.0, 1.0)
    assert r.status == "singular"
    assert r.status != "ok"
    assert math.isfinite(r.alpha_rate) and math.isfinite(r.beta_rate)
    assert math.hypot(r.achieved_vx, r.achieved_vy) < 1e-12
    assert math.hypot(r.alpha_rate, r.beta_rate) < 1e-12 / min(l1, l2)


def test_statuses_are_documented_strings() -> None:
    assert STATUSES == ("ok", "near_singular", "singular")


# ---------------------------------------------------------------------------- SymPy


@pytest.fixture(scope="module")
def derivation() -> dict[str, object]:
    """The inverse derived from eq. (1) by SymPy, and the paper's eq. (7), as functions."""
    al, be, l1, l2, vx, vy = sp.symbols("alpha beta l1 l2 v_x v_y", real=True)
    tip = sp.Matrix([l1 * sp.cos(al) + l2 * sp.cos(be), l1 * sp.sin(al) + l2 * sp.sin(be)])
    jac = tip.jacobian([al, be])  # eq. (3), by differentiating eq. (1)
    omega = sp.simplify(jac.LUsolve(sp.Matrix([vx, vy])))
    motif = sp.sin(al) * sp.cos(be) - sp.cos(al) * sp.sin(be)
    k = vy * sp.sin(al) + vx * sp.cos(al)
    eq7 = sp.Matrix([-1 / (l1 * sp.sin(al)) * (vx + sp.sin(be) * k / motif), 1 / l2 * (k / motif)])
    args = (al, be, l1, l2, vx, vy)
    return {
        "jac": jac,
        "omega": omega,
        "eq7": eq7,
        "args": args,
        "omega_mp": sp.lambdify(args, list(omega), modules="mpmath"),
        "eq7_float": sp.lambdify(args, list(eq7), modules="math"),
    }


def test_sympy_jacobian_is_eq3(derivation: dict[str, object]) -> None:
    al, be, l1, l2, _, _ = derivation["args"]  # type: ignore[misc]
    expected = sp.Matrix([[-l1 * sp.sin(al), -l2 * sp.sin(be)], [l1 * sp.cos(al), l2 * sp.cos(be)]])
    assert sp.simplify(derivation["jac"] - expected) == sp.zeros(2, 2)  # type: ignore[operator]


def test_sympy_inverse_equals_eq7_symbolically(derivation: dict[str, object]) -> None:
    """Where eq. (7) is defined (sin α ≠ 0, sin(β − α) ≠ 0) it is the exact inverse."""
    diff = derivation["omega"] - derivation["eq7"]  # type: ignore[operator]
    assert [sp.simplify(sp.trigsimp(d)) for d in diff] == [0, 0]


def test_sympy_inverse_has_no_sin_alpha_in_the_denominator(
    derivation: dict[str, object],
) -> None:
    """The inverse's denominators are ℓ1 ℓ2 sin(β − α) only: sin α = 0 is an artifact."""
    al, be, _, _, _, _ = derivation["args"]  # type: ignore[misc]
    for component in derivation["omega"]:  # type: ignore[attr-defined]
        _, den = sp.fraction(sp.together(sp.trigsimp(component)))
        ratio = sp.simplify(den / sp.sin(al - be))
        assert not ratio.has(al, be), (den, ratio)


def _random_states(rng: np.random.Generator, n: int, min_sin_alpha: float = 0.0):
    """Non-singular states (|sin(β − α)| ≥ 0.1) with lengths in [0.05, 2]."""
    out = []
    while len(out) < n:
        a, b = rng.uniform(-2 * math.pi, 2 * math.pi, 2)
        if abs(math.sin(b - a)) < 0.1 or abs(math.sin(a)) < min_sin_alpha:
            continue
        l1, l2 = rng.uniform(0.05, 2.0, 2)
        vx, vy = rng.normal(size=2)
        out.append((float(a), float(b), float(l1), float(l2), float(vx), float(vy)))
    return out


def test_code_equals_sympy_inverse_at_random_states(derivation: dict[str, object]) -> None:
    """Code vs SymPy's inverse evaluated in 40-digit arithmetic at the same float inputs.

    Tolerance: each rate is (numerator of size ≤ |v|) / (ℓ_i sin(β − α)), computed with a
    few roundings, so its error is a few ulps of |v| / (ℓ_i |sin(β − α)|).
    """
    rng = np.random.default_rng(20160503)
    omega_mp = derivation["omega_mp"]
    with mpmath.workdps(40):
        for a, b, l1, l2, vx, vy in _random_states(rng, 300):
            r = TwoLinkArm(l1, l2).joint_rates(a, b, vx, vy)
            assert r.status == "ok"
            exact = [float(x) for x in omega_mp(*map(mpmath.mpf, (a, b, l1, l2, vx, vy)))]
            w = abs(math.sin(b - a))
            for got, want, length in zip((r.alpha_rate, r.beta_rate), exact, (l1, l2), strict=True):
                assert abs(got - want) <= 1e-14 * math.hypot(vx, vy) / (length * w)


def test_code_equals_eq7_at_random_states(derivation: dict[str, object]) -> None:
    """Code vs the paper's eq. (7) in floats, where eq. (7) is defined and well conditioned
    (|sin α| ≥ 0.1: eq. (7) divides by it and cancels terms of size 1/sin α)."""
    rng = np.random.default_rng(7)
    eq7 = derivation["eq7_float"]
    for a, b, l1, l2, vx, vy in _random_states(rng, 300, min_sin_alpha=0.1):
        r = TwoLinkArm(l1, l2).joint_rates(a, b, vx, vy)
        want = eq7(a, b, l1, l2, vx, vy)
        w = abs(math.sin(b - a))
        for got, x, length in zip((r.alpha_rate, r.beta_rate), want, (l1, l2), strict=True):
            scale = math.hypot(vx, vy) / (length * w * abs(math.sin(a)))
            assert abs(got - x) <= 1e-13 * scale


@pytest.mark.parametrize("alpha", [0.0, math.pi, -math.pi, 2 * math.pi])
@pytest.mark.parametrize("elbow", ["absolute", "relative"])
def test_sin_alpha_zero_is_exact_and_finite(
    derivation: dict[str, object], alpha: float, elbow: str
) -> None:
    """sin α = 0: eq. (7) divides by zero there, the arm does not care.

    The rates equal SymPy's inverse (evaluated exactly at the same inputs) and reproduce
    v: J·ω = v.
    """
    l1, l2, vx, vy = 0.2, 0.15, 0.03, -0.04
    beta_abs = alpha + 1.1
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    beta = beta_abs if elbow == "absolute" else beta_abs - alpha
    r = arm.joint_rates(alpha, beta, vx, vy)
    assert r.status == "ok"
    b_used = arm.to_absolute(alpha, beta)
    with mpmath.workdps(40):
        exact = derivation["omega_mp"](*map(mpmath.mpf, (alpha, b_used, l1, l2, vx, vy)))  # type: ignore[operator]
    exact_rates = [float(x) for x in exact]
    if elbow == "relative":
        exact_rates[1] -= exact_rates[0]
    assert (r.alpha_rate, r.beta_rate) == pytest.approx(exact_rates, rel=1e-13, abs=1e-15)
    assert (r.achieved_vx, r.achieved_vy) == pytest.approx((vx, vy), abs=1e-15)
    with pytest.raises(ZeroDivisionError):  # the paper's formula at sin α = 0 (exactly 0.0)
        derivation["eq7_float"](0.0, 1.1, l1, l2, vx, vy)  # type: ignore[operator]
