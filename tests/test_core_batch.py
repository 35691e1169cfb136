"""The batch path: numpy and numba give the scalar path's results, for any array layout."""

from __future__ import annotations

import math
import warnings
from fractions import Fraction

import mpmath
import numpy as np
import pytest

from armjog import TwoLinkArm
from armjog.core import DEFAULT_SINGULAR_BAND, _batch, _rates
from armjog.core._validate import as_float_arrays

pytest.importorskip("numba", reason='the compiled path needs numba: pip install "armjog[fast]"')

BAND = DEFAULT_SINGULAR_BAND
FIELDS = ("alpha_rate", "beta_rate", "scale", "achieved_vx", "achieved_vy")


def states(n: int, seed: int, elbow: str = "absolute") -> tuple[np.ndarray, ...]:
    """n random states; a quarter inside the damping band, some exactly singular."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-10, 10, n)
    d = rng.uniform(-math.pi, math.pi, n)
    inside = rng.random(n) < 0.25
    d[inside] = rng.choice([0.0, math.pi], inside.sum()) + rng.uniform(-0.06, 0.06, inside.sum())
    d[::97] = 0.0
    b = a + d if elbow == "absolute" else d
    vx, vy = rng.normal(size=(2, n))
    return a, b, vx, vy


def assert_same(r1, r2, vx, vy, l_min: float) -> None:
    """Equal statuses; values equal to ~1e-12 of their natural scale.

    The two paths' sin/cos differ by an ulp or two; in the band, rates move by about
    |v| / (ℓ_min band²) per unit of sin(β − α), so they agree to about eps times that.
    """
    np.testing.assert_array_equal(r1.status_code, r2.status_code)
    v = np.hypot(vx, vy)
    rate_scale = v / (l_min * BAND**2)
    for name, scale in zip(FIELDS, (rate_scale, rate_scale, 1.0, v / BAND, v / BAND), strict=True):
        x, y = getattr(r1, name), getattr(r2, name)
        assert x.shape == y.shape
        np.testing.assert_array_less(np.abs(x - y), 1e-12 * scale + 1e-300, err_msg=name)


@pytest.mark.parametrize("elbow", ["absolute", "relative"])
@pytest.mark.parametrize("max_rate", [None, 0.7, (2.0, 0.3)])
@pytest.mark.parametrize(("l1", "l2"), [(0.2, 0.15), (0.1, 0.3), (1e-3, 5.0), (1e50, 1e50)])
def test_numba_equals_numpy(elbow: str, max_rate, l1: float, l2: float) -> None:
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    a, b, vx, vy = states(5000, seed=11, elbow=elbow)
    vx, vy = vx * (l1 + l2), vy * (l1 + l2)
    checked = as_float_arrays(alpha=a, beta=b, vx=vx, vy=vy)
    mr = None if max_rate is None else (max_rate, max_rate) if np.isscalar(max_rate) else max_rate
    r_np = _batch.joint_rates_numpy(arm, *checked, mr)
    r_nb = _batch.joint_rates_numba(arm, *checked, mr)
    assert set(np.unique(r_np.status_code)) == {0, 1, 2}  # every branch exercised
    assert_same(r_nb, r_np, vx, vy, min(l1, l2))


def test_public_call_uses_numba_for_large_batches(monkeypatch: pytest.MonkeyPatch) -> None:
    """joint_rates dispatches to the compiled path from NUMBA_MIN_SIZE elements, and to
    numpy below it or with ARMJOG_NO_NUMBA set; all three agree."""
    arm = TwoLinkArm(0.2, 0.15)
    a, b, vx, vy = states(_batch.NUMBA_MIN_SIZE, seed=3)
    calls: list[str] = []
    for name in ("joint_rates_numpy", "joint_rates_numba"):
        real = getattr(_batch, name)
        monkeypatch.setattr(
            _batch, name, lambda *args, _real=real, _name=name: calls.append(_name) or _real(*args)
        )
    big = arm.joint_rates(a, b, vx, vy)
    small = arm.joint_rates(a[:-1], b[:-1], vx[:-1], vy[:-1])
    monkeypatch.setenv("ARMJOG_NO_NUMBA", "1")
    forced = arm.joint_rates(a, b, vx, vy)
    assert calls == ["joint_rates_numba", "joint_rates_numpy", "joint_rates_numpy"]
    assert_same(big, forced, vx, vy, 0.15)
    np.testing.assert_array_equal(small.alpha_rate, forced.alpha_rate[:-1])


def test_numba_handles_any_layout() -> None:
    """Broadcast scalars (stride 0), strided views, n-d and Fortran-ordered arrays."""
    arm = TwoLinkArm(0.3, 0.2, "relative")
    a, b, vx, vy = states(6000, seed=5, elbow="relative")
    grid = (a.reshape(60, 100), b.reshape(60, 100), vx.reshape(60, 100), vy.reshape(60, 100))
    cases = {
        "scalar velocity": (a, b, 0.4, -0.1),
        "strided": (a[::2], b[::2], vx[::2], vy[::2]),
        "2-d": grid,
        "fortran": tuple(np.asfortranarray(x) for x in grid),
        "transposed": tuple(x.T for x in grid),
    }
    for name, args in cases.items():
        r = arm.joint_rates(*args)
        shape = np.broadcast_shapes(*(np.shape(x) for x in args))
        assert r.alpha_rate.shape == shape, name
        flat = [np.broadcast_to(x, shape).reshape(-1) for x in args]
        ref = _batch.joint_rates_numpy(
            arm, *as_float_arrays(alpha=flat[0], beta=flat[1], vx=flat[2], vy=flat[3]), None
        )
        for field in (*FIELDS, "status_code"):
            got = getattr(r, field).reshape(-1)
            np.testing.assert_allclose(got, getattr(ref, field), rtol=1e-9, atol=1e-9, err_msg=name)
        assert r.status.shape == shape


def test_numba_beyond_the_polynomial_range() -> None:
    """Angles beyond POLY_MAX_ARG take libm's sin/cos in the second pass."""
    arm = TwoLinkArm(0.2, 0.15)
    n = 4096
    a = np.full(n, 0.3)
    b = np.full(n, 1.5)
    a[::4] = 1e7 + 0.3  # one angle beyond the range, the other not
    b[1::4] = -3e12
    a[2::4], b[2::4] = 5e5, 5e5 + 1.2  # both beyond it
    vx, vy = np.full(n, 0.1), np.zeros(n)
    r = arm.joint_rates(a, b, vx, vy)
    ref = _batch.joint_rates_numpy(arm, *as_float_arrays(alpha=a, beta=b, vx=vx, vy=vy), None)
    assert_same(r, ref, vx, vy, 0.15)


def test_outputs_are_fresh_arrays_and_inputs_are_untouched() -> None:
    arm = TwoLinkArm(0.2, 0.15)
    a, b, vx, vy = states(4096, seed=9)
    copies = [x.copy() for x in (a, b, vx, vy)]
    r1 = arm.joint_rates(a, b, vx, vy)
    r2 = arm.joint_rates(a, b, vx, vy)
    for x, c in zip((a, b, vx, vy), copies, strict=True):
        np.testing.assert_array_equal(x, c)
    assert not np.shares_memory(r1.alpha_rate, r2.alpha_rate)
    assert r1.alpha_rate.flags.writeable


# ---------------------------------------------------------------------------- sin/cos


def test_reduction_constants_are_pi_over_2_in_33_bit_pieces() -> None:
    """P1 and P2 have at most 33 significant bits (so k·P1, k·P2 are exact for
    |k| < 2**20) and P1 + P2 + P3 is π/2 to within 2e-37."""
    for p in (_rates.PIO2_1, _rates.PIO2_2):
        mantissa = Fraction(p) / Fraction(2) ** math.frexp(p)[1]
        assert (mantissa * 2**33).denominator == 1
    with mpmath.workdps(60):
        total = mpmath.mpf(_rates.PIO2_1) + mpmath.mpf(_rates.PIO2_2) + mpmath.mpf(_rates.PIO2_3)
        assert abs(total - mpmath.pi / 2) < 2e-37
    k = 2**20 - 1
    assert Fraction(k) * Fraction(_rates.PIO2_1) == Fraction(k * _rates.PIO2_1)


def test_sincos_poly_is_within_2_ulp_of_the_truth() -> None:
    """Against 30-digit sin/cos, at random arguments over the whole range and at the
    floats nearest to multiples of π/2 (where the reduction cancels most)."""
    rng = np.random.default_rng(0)
    xs = list(rng.uniform(-7, 7, 1500)) + list(rng.uniform(-1, 1, 1500) * _rates.POLY_MAX_ARG)
    for k in [*range(-200, 200), 2**17, 166886]:
        x = k * math.pi / 2
        xs += [x, math.nextafter(x, math.inf), math.nextafter(x, -math.inf)]
    worst = 0.0
    with mpmath.workdps(30):
        for x in map(float, xs):
            s, c = _rates.sincos_poly(x)
            for got, want in ((s, mpmath.sin(x)), (c, mpmath.cos(x))):
                worst = max(worst, float(abs(got - want)) / math.ulp(float(want)))
    assert worst <= 2.0


def test_sincos_poly_compiled_equals_python() -> None:
    """The compiled copy computes what the plain Python function does (no fast-math)."""
    import numba

    env = dict(vars(_rates))
    sincos = numba.njit(_batch._copy(_rates.sincos_poly, env))
    rng = np.random.default_rng(1)
    for x in rng.uniform(-1, 1, 2000) * 10.0 ** rng.integers(-3, 6, 2000):
        assert sincos(float(x)) == _rates.sincos_poly(float(x))


def test_uncompiled_kernel_is_the_same_program() -> None:
    """_rates.kernel run as plain Python (what numba compiles) gives the numpy results."""
    arm = TwoLinkArm(0.2, 0.15, "relative")
    a, b, vx, vy = states(300, seed=21, elbow="relative")
    checked = as_float_arrays(alpha=a, beta=b, vx=vx, vy=vy)
    out = [np.empty(300) for _ in range(5)]
    code = np.empty(300, dtype=np.uint8)
    l1, l2, band, relative, damp = arm._fast
    # Its first, branch-free pass divides by sin(β − α) everywhere (then redoes the
    # damping band), which compiled code does silently and numpy scalars warn about.
    with np.errstate(divide="ignore", invalid="ignore"):
        _rates.kernel(damp, l1, l2, relative, band, 0.5, 2.0, *checked, *out[:2], code, *out[2:])
    ref = _batch.joint_rates_numpy(arm, *checked, (0.5, 2.0))
    np.testing.assert_array_equal(code, ref.status_code)
    for got, name in zip(out, FIELDS, strict=True):
        np.testing.assert_allclose(got, getattr(ref, name), rtol=1e-9, atol=1e-9, err_msg=name)


def test_a_failing_compile_falls_back_to_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """If numba imports but cannot compile, large batches warn once and use numpy."""

    def broken(layout: str = "C") -> None:
        raise RuntimeError("no LLVM target here")

    monkeypatch.setattr(_batch, "compiled_kernel", broken)
    monkeypatch.setattr(_batch, "_compile_failed", False)
    arm = TwoLinkArm(0.2, 0.15)
    a, b, vx, vy = states(4096, seed=2)
    with pytest.warns(RuntimeWarning, match="numba could not compile.*using numpy") as record:
        r = arm.joint_rates(a, b, vx, vy)
    assert record[0].filename == __file__
    assert not _batch.numba_available()
    ref = _batch.joint_rates_numpy(arm, *as_float_arrays(alpha=a, beta=b, vx=vx, vy=vy), None)
    np.testing.assert_array_equal(r.alpha_rate, ref.alpha_rate)
    with warnings.catch_warnings():  # no second warning: numpy from now on
        warnings.simplefilter("error")
        arm.joint_rates(a, b, vx, vy)


@pytest.mark.parametrize(
    ("l1", "l2"), [(1e-100, 1e100), (1e100, 1e-100), (1e-100, 1e-100), (1e100, 1e100)]
)
@pytest.mark.parametrize("elbow", ["absolute", "relative"])
def test_batches_are_finite_for_extreme_arms(l1: float, l2: float, elbow: str) -> None:
    """Both batch paths stay finite (and agree) for lengths at 1e±100 and |v| up to 1e100,
    exact singularities included."""
    arm = TwoLinkArm(l1, l2, elbow)  # type: ignore[arg-type]
    a, b, vx, vy = states(4096, seed=13, elbow=elbow)
    rng = np.random.default_rng(13)
    vx = vx * 10.0 ** rng.uniform(-100, 100, vx.size)
    vy = vy * 10.0 ** rng.uniform(-100, 100, vy.size)
    checked = as_float_arrays(alpha=a, beta=b, vx=vx, vy=vy)
    for r in (
        _batch.joint_rates_numba(arm, *checked, (1.0, np.inf)),
        _batch.joint_rates_numpy(arm, *checked, (1.0, np.inf)),
    ):
        for name in FIELDS:
            assert np.isfinite(getattr(r, name)).all(), name
    assert_same(
        _batch.joint_rates_numba(arm, *checked, None),
        _batch.joint_rates_numpy(arm, *checked, None),
        vx,
        vy,
        min(l1, l2),
    )
