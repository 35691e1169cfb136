"""Bad input: an InputError (also a ValueError) whose message names the argument."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armjog import ArmjogError, InputError, TwoLinkArm


@pytest.mark.parametrize("name", ["l1", "l2"])
@pytest.mark.parametrize("bad", [0.0, -0.2, -0.0, math.nan, math.inf, -math.inf, "long", None])
def test_bad_lengths(name: str, bad: object) -> None:
    kwargs = {"l1": 0.2, "l2": 0.15, name: bad}
    with pytest.raises(InputError, match=rf"^{name} must be a positive finite number") as info:
        TwoLinkArm(**kwargs)  # type: ignore[arg-type]
    assert info.value.argument == name
    assert isinstance(info.value, ValueError) and isinstance(info.value, ArmjogError)


@pytest.mark.parametrize("bad", ["serial", "", None, "Absolute"])
def test_unknown_elbow(bad: object) -> None:
    with pytest.raises(InputError, match=r"elbow must be 'absolute' or 'relative'") as info:
        TwoLinkArm(0.2, 0.15, bad)  # type: ignore[arg-type]
    assert info.value.argument == "elbow"


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, 1.5, math.nan, "wide", None])
def test_bad_singular_band(bad: object) -> None:
    with pytest.raises(InputError, match=r"singular_band must be a number in \(0, 1\)") as info:
        TwoLinkArm(0.2, 0.15, singular_band=bad)  # type: ignore[arg-type]
    assert info.value.argument == "singular_band"


ARGS = ("alpha", "beta", "vx", "vy")


@pytest.mark.parametrize("name", ARGS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_scalars(name: str, bad: float) -> None:
    values = dict(zip(ARGS, (0.3, 1.2, 0.05, 0.0), strict=True))
    values[name] = bad
    with pytest.raises(InputError, match=rf"^{name} must be finite") as info:
        TwoLinkArm(0.2, 0.15).joint_rates(**values)
    assert info.value.argument == name
    assert info.value.index == ()


@pytest.mark.parametrize("name", ARGS)
@pytest.mark.parametrize("size", [10, 5000])  # the numpy and the numba path
def test_non_finite_arrays_report_the_first_bad_index(name: str, size: int) -> None:
    values = {
        n: np.full((2, size // 2), v) for n, v in zip(ARGS, (0.3, 1.2, 0.05, 0.0), strict=True)
    }
    values[name][1, 3] = math.nan
    values[name][1, 4] = math.inf
    with pytest.raises(InputError, match=rf"^{name} must be finite, but element \(1, 3\) is nan"):
        TwoLinkArm(0.2, 0.15).joint_rates(**values)
    values[name][1, 3] = 0.0
    with pytest.raises(InputError, match=rf"{name} .*element \(1, 4\) is inf") as info:
        TwoLinkArm(0.2, 0.15).joint_rates(**values)
    assert info.value.index == (1, 4)


def test_non_numbers() -> None:
    arm = TwoLinkArm(0.2, 0.15)
    with pytest.raises(InputError, match=r"^vy must be a number or an array of numbers, got 'up'"):
        arm.joint_rates(0.1, 0.2, 0.3, "up")
    with pytest.raises(InputError, match=r"^alpha must be a number or an array"):
        arm.joint_rates([0.1, "x"], 0.2, 0.3, 0.0)


def test_shapes_that_do_not_broadcast() -> None:
    arm = TwoLinkArm(0.2, 0.15)
    with pytest.raises(InputError, match=r"do not broadcast.*alpha\(3,\).*vx\(4,\)") as info:
        arm.joint_rates(np.zeros(3), 1.0, np.zeros(4), 0.0)
    assert isinstance(info.value, ValueError)
    with pytest.raises(InputError, match=r"do not broadcast.*beta\(3, 2\)"):
        arm.tip(np.zeros(3), np.zeros((2, 3)).T)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (0.0, r"must be positive \(rad/s; inf for no limit\)"),
        (-1.0, "must be positive"),
        (math.nan, "must be positive"),
        ((1.0, -2.0), "must be positive"),
        ((1.0, math.nan), "must be positive"),
        ((1.0, 2.0, 3.0), "must be None, one number, or two numbers"),
        ("fast", "must be None, one number, or two numbers"),
        ([], "must be None, one number, or two numbers"),
    ],
)
@pytest.mark.parametrize("array", [False, True])
def test_bad_max_rate(bad: object, match: str, array: bool) -> None:
    a = np.array([0.3, 0.4]) if array else 0.3
    with pytest.raises(InputError, match=rf"^max_rate {match}") as info:
        TwoLinkArm(0.2, 0.15).joint_rates(a, 1.2, 0.05, 0.0, max_rate=bad)
    assert info.value.argument == "max_rate"


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_scalar_positions_check_their_angles(bad: float) -> None:
    arm = TwoLinkArm(0.2, 0.15)
    with pytest.raises(InputError, match=r"^alpha must be finite"):
        arm.tip(bad, 0.0)
    with pytest.raises(InputError, match=r"^beta must be finite"):
        arm.manipulability(0.0, bad)
    with pytest.raises(InputError, match=r"^alpha must be finite"):
        arm.elbow_point(bad)


def test_tip_and_jacobian_check_their_angles() -> None:
    arm = TwoLinkArm(0.2, 0.15)
    with pytest.raises(InputError, match=r"^beta must be finite, but element \(1,\) is nan"):
        arm.jacobian([0.0, 1.0], [0.0, math.nan])
    with pytest.raises(InputError, match=r"^alpha must be finite"):
        arm.tip(np.array([math.inf]), 0.0)


def test_a_huge_but_finite_sum_is_not_mistaken_for_inf() -> None:
    """Validation sums each array first; a sum that overflows is checked element-wise."""
    arm = TwoLinkArm(1.0, 1.0)
    r = arm.joint_rates(np.array([1.5e308, 1.5e308, 0.2]), 1.0, 0.0, 0.0)
    assert np.isfinite(r.alpha_rate).all()
