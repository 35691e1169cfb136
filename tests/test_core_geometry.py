"""Positions and the Jacobian: eq. (1), eq. (3) against finite differences, conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armjog import TwoLinkArm

angles = st.floats(-2 * math.pi, 2 * math.pi)
lengths = st.floats(0.01, 10.0)
elbows = st.sampled_from(["absolute", "relative"])


def test_tip_is_eq1_at_known_poses() -> None:
    """Straight along x: (ℓ1 + ℓ2, 0); folded back: (ℓ1 − ℓ2, 0); an L: (ℓ1, ℓ2)."""
    arm = TwoLinkArm(0.2, 0.15)
    assert arm.tip(0.0, 0.0) == pytest.approx((0.35, 0.0))
    assert arm.tip(0.0, math.pi) == pytest.approx((0.05, 0.0))
    assert arm.tip(0.0, math.pi / 2) == pytest.approx((0.2, 0.15))
    rel = TwoLinkArm(0.2, 0.15, "relative")
    assert rel.tip(math.pi / 2, -math.pi / 2) == pytest.approx((0.15, 0.2))
    assert arm.elbow_point(math.pi / 2) == pytest.approx((0.0, 0.2))


@settings(max_examples=150)
@given(a=angles, b=angles, l1=lengths, l2=lengths, elbow=elbows)
def test_jacobian_matches_central_differences_of_tip(
    a: float, b: float, l1: float, l2: float, elbow: str
) -> None:
    """∂(x, y)/∂(α, β) vs (tip(q + h e_i) − tip(q − h e_i)) / 2h, in the arm's convention.

    Central differences err by h²/6 · |third derivative| ≤ h² (ℓ1 + ℓ2) (the third
    derivative of a sum of ℓ·cos and ℓ·sin terms) plus rounding ≈ eps (ℓ1 + ℓ2) / h.
    """
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    jac = arm.jacobian(a, b)
    h = 1e-5
    numeric = np.empty((2, 2))
    for j, (da, db) in enumerate(((h, 0.0), (0.0, h))):
        plus = arm.tip(a + da, b + db)
        minus = arm.tip(a - da, b - db)
        numeric[:, j] = (np.subtract(plus, minus)) / (2 * h)
    tol = (l1 + l2) * (h * h + 1e-16 / h) * 4
    np.testing.assert_allclose(jac, numeric, rtol=0, atol=tol)


def test_jacobian_is_eq3_and_det_is_l1_l2_sin() -> None:
    """Absolute: [[-ℓ1 sin α, -ℓ2 sin β], [ℓ1 cos α, ℓ2 cos β]], det = ℓ1 ℓ2 sin(β − α)."""
    arm = TwoLinkArm(0.7, 0.3)
    a, b = 0.4, 1.9
    jac = arm.jacobian(a, b)
    expected = [[-0.7 * math.sin(a), -0.3 * math.sin(b)], [0.7 * math.cos(a), 0.3 * math.cos(b)]]
    np.testing.assert_allclose(jac, expected, rtol=1e-15)
    assert np.linalg.det(jac) == pytest.approx(0.7 * 0.3 * math.sin(b - a), rel=1e-14)
    assert arm.manipulability(a, b) == pytest.approx(abs(math.sin(b - a)), rel=1e-15)


def test_jacobian_arrays_have_shape_dots_2_2() -> None:
    arm = TwoLinkArm(1.0, 0.5, "relative")
    a = np.linspace(-1, 1, 12).reshape(3, 4)
    b = np.linspace(0.3, 2, 12).reshape(3, 4)
    jac = arm.jacobian(a, b)
    assert jac.shape == (3, 4, 2, 2)
    np.testing.assert_array_equal(jac[1, 2], arm.jacobian(a[1, 2], b[1, 2]))
    x, y = arm.tip(a, b)
    assert x.shape == y.shape == (3, 4)
    assert (x[2, 3], y[2, 3]) == pytest.approx(arm.tip(float(a[2, 3]), float(b[2, 3])))


@settings(max_examples=150)
@given(a=angles, b_abs=angles, l1=lengths, l2=lengths)
def test_conventions_describe_the_same_arm(a: float, b_abs: float, l1: float, l2: float) -> None:
    """β_rel = β_abs − α: the same pose has the same tip and J_rel = J_abs · [[1, 0], [1, 1]]."""
    absolute = TwoLinkArm(l1, l2, "absolute")
    relative = TwoLinkArm(l1, l2, "relative")
    b_rel = b_abs - a
    assert relative.tip(a, b_rel) == pytest.approx(absolute.tip(a, b_abs), abs=1e-12 * (l1 + l2))
    np.testing.assert_allclose(
        relative.jacobian(a, b_rel),
        absolute.jacobian(a, b_abs) @ np.array([[1.0, 0.0], [1.0, 1.0]]),
        atol=1e-12 * (l1 + l2),
    )
    assert relative.to_absolute(a, b_rel) == pytest.approx(b_abs, abs=1e-14)
    assert relative.from_absolute(a, b_abs) == b_rel


@settings(max_examples=150)
@given(
    a=angles,
    d=st.floats(0.05, math.pi - 0.05),
    sign=st.sampled_from([-1.0, 1.0]),
    l1=lengths,
    l2=lengths,
    elbow=elbows,
)
def test_inverse_position_round_trip(
    a: float, d: float, sign: float, l1: float, l2: float, elbow: str
) -> None:
    """inverse(tip(q)) puts the tip back at the same point, with the requested elbow."""
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    b_abs = a + sign * d
    x, y = arm.tip(a, arm.from_absolute(a, b_abs))
    a2, b2 = arm.inverse(x, y, elbow_sign=sign)
    assert arm.tip(a2, b2) == pytest.approx((x, y), abs=1e-9 * (l1 + l2))
    assert math.copysign(1.0, math.sin(arm.to_absolute(a2, b2) - a2)) == sign


def test_inverse_out_of_reach_raises_naming_the_point() -> None:
    arm = TwoLinkArm(0.2, 0.15)
    with pytest.raises(ValueError, match=r"out of reach.*\[0\.05, 0\.35\]"):
        arm.inverse(0.5, 0.0)
    with pytest.raises(ValueError, match="out of reach"):
        arm.inverse(0.01, 0.0)


def test_huge_and_tiny_arms_have_positions() -> None:
    """Lengths near the ends of the float range do not overflow anywhere."""
    for l1, l2 in ((1e300, 1e300), (1e-300, 1e-300), (1e200, 3e199), (1e-200, 1e-203)):
        arm = TwoLinkArm(l1, l2)
        x, y = arm.tip(0.3, 1.2)
        assert math.isfinite(x) and math.isfinite(y)
        a, b = arm.inverse(x, y)
        assert math.isfinite(a) and math.isfinite(b)
        assert np.isfinite(arm.jacobian(0.3, 1.2)).all()


def test_inverse_of_a_degenerate_arm_raises() -> None:
    """ℓ2/ℓ1 below the float range: there is no position inverse to compute."""
    with pytest.raises(ValueError, match="differ by too much"):
        TwoLinkArm(1e200, 1e-200).inverse(1e200, 0.0)
