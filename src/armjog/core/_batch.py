"""The batch (array) path of :meth:`TwoLinkArm.joint_rates`.

Two implementations of the same equations as the scalar path:

* :func:`joint_rates_numpy`: plain numpy, always available.
* :func:`joint_rates_numba`: ``armjog.core._rates.kernel`` compiled by numba
  (``pip install "armjog[fast]"``) on first use and cached on disk; one parallel pass
  over the data on every core, with a vectorised sin/cos. Used automatically for large
  batches when numba imports and ``ARMJOG_NO_NUMBA`` is unset.

Both give the same results to rounding (the tests run both).
"""

from __future__ import annotations

import math
import os
import threading
import types
import warnings
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from armjog.core import _rates
from armjog.core.kinematics import JointRatesArray

if TYPE_CHECKING:
    from armjog.core.kinematics import TwoLinkArm

F64 = NDArray[np.float64]

#: Below this many elements the numpy path is used even when numba is available (the
#: compiled call costs about 20 µs to start its threads).
NUMBA_MIN_SIZE = 2048


def joint_rates_numpy(
    arm: TwoLinkArm, a: F64, b: F64, vx: F64, vy: F64, max_rate: tuple[float, float] | None
) -> JointRatesArray:
    """Vectorised joint rates; the equations of the scalar path, element by element.

    Args:
        arm: The arm.
        a, b: Angles in the arm's convention, rad; finite, all of one shape.
        vx, vy: Requested tip velocity, length/s; finite, of the same shape.
        max_rate: None or a validated (dα/dt, dβ/dt) limit pair, rad/s.
    """
    l1, l2, band, relative, damp = arm._fast
    if relative:
        b = a + b
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    sd = sb * ca - cb * sa
    near = np.abs(sd) < band
    with np.errstate(divide="ignore", invalid="ignore"):
        ar = (cb * vx + sb * vy) / (l1 * sd)
        br = -(ca * vx + sa * vy) / (l2 * sd)
    code = near.astype(np.uint8)
    if near.any():
        idx = np.nonzero(near)
        sd_ = sd[idx]
        ar[idx], br[idx] = _rates.damped(
            damp, sa[idx], ca[idx], sb[idx], cb[idx], sd_, vx[idx], vy[idx]
        )
        code[idx] += np.abs(sd_) <= _rates.SINGULAR_EPS
    if max_rate is not None:
        own_br = br - ar if relative else br
        with np.errstate(divide="ignore", over="ignore"):  # |ω| → 0 (or ≪ 1): no limit
            scale = np.minimum(
                np.minimum(1.0, max_rate[0] / np.abs(ar)), max_rate[1] / np.abs(own_br)
            )
        ar *= scale
        br *= scale
    else:
        scale = np.ones_like(ar)
    achieved_vx = -l1 * sa * ar - l2 * sb * br
    achieved_vy = l1 * ca * ar + l2 * cb * br
    if relative:
        br -= ar
    return JointRatesArray(ar, br, code, scale, achieved_vx, achieved_vy)


def numba_available() -> bool:
    """True if the compiled path can be used: numba imports, ARMJOG_NO_NUMBA is unset, and
    compiling has not failed before in this process."""
    if os.environ.get("ARMJOG_NO_NUMBA") or _compile_failed:
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


_dispatcher: Any = None
_compile_failed = False
_compile_lock = threading.Lock()


def compiled_kernel(layout: Literal["C", "A"] = "C") -> Any:
    """``_rates.kernel`` compiled by numba (parallel, cached on disk).

    numba compiles a copy of each function of ``_rates`` whose globals see compiled
    helpers and ``numba.prange`` in place of the plain Python ones, so the module itself
    stays plain Python (used by the scalar and numpy paths) and is the single source.

    It is compiled for exactly two signatures, on first need: read-only 1-d inputs
    that are all contiguous (``layout="C"``, the fast one), or of any strides
    (``layout="A"``; numba converts the contiguous ones). Nothing else is ever compiled,
    so a new mix of layouts costs no compile time.
    """
    import numba

    with _compile_lock:
        return _compiled(numba, layout)


def _compiled(numba: Any, layout: str) -> Any:
    """The body of :func:`compiled_kernel`, under its lock."""
    global _dispatcher
    if _dispatcher is None:
        env: dict[str, Any] = dict(vars(_rates))
        env["prange"] = numba.prange
        for name in ("sincos_poly", "damped", "finish", "element"):
            env[name] = numba.njit(inline="always")(_copy(getattr(_rates, name), env))
        _dispatcher = numba.njit(parallel=True, cache=True)(_copy(_rates.kernel, env))
    f64, boolean = numba.types.float64, numba.types.boolean
    inp = numba.types.Array(f64, 1, layout, readonly=True)
    out = numba.types.Array(f64, 1, "C")
    damp = numba.types.Tuple((boolean,) + (f64,) * 7)
    sig: tuple[Any, ...] = (damp, f64, f64, boolean, f64, f64, f64, inp, inp, inp, inp, out, out)
    sig += (numba.types.Array(numba.types.uint8, 1, "C"), out, out, out)
    if not any(tuple(s) == sig for s in _dispatcher.signatures):
        _dispatcher.disable_compile(False)
        _dispatcher.compile(sig)
        _dispatcher.disable_compile(True)
    return _dispatcher


def _copy(func: Any, env: dict[str, Any]) -> Any:
    """``func`` with ``env`` as its globals (same code, file and name: numba caches it)."""
    new = types.FunctionType(func.__code__, env, func.__name__, func.__defaults__)
    new.__qualname__ = func.__qualname__
    new.__module__ = func.__module__
    return new


def joint_rates_numba(
    arm: TwoLinkArm, a: F64, b: F64, vx: F64, vy: F64, max_rate: tuple[float, float] | None
) -> JointRatesArray:
    """The compiled path; same arguments as :func:`joint_rates_numpy`.

    1-d inputs are read in place whatever their strides (a scalar broadcast to the batch
    is not copied); n-d inputs are flattened, which copies only non-contiguous ones.
    """
    l1, l2, band, relative, damp = arm._fast
    shape = a.shape
    flat = [_read_only(np.reshape(x, -1)) for x in (a, b, vx, vy)]
    contiguous = all(x.flags.c_contiguous for x in flat)
    try:
        kernel = compiled_kernel("C" if contiguous else "A")
    except Exception as exc:  # numba imports but cannot compile here: stay correct, go slow
        global _compile_failed
        _compile_failed = True
        warnings.warn(
            f"armjog: numba could not compile the batch kernel ({exc!r}); using numpy instead",
            RuntimeWarning,
            stacklevel=5,  # the caller of TwoLinkArm.joint_rates
        )
        return joint_rates_numpy(arm, a, b, vx, vy, max_rate)
    n = flat[0].shape[0]
    ar, br, scale, avx, avy = (np.empty(n) for _ in range(5))
    code = np.empty(n, dtype=np.uint8)
    mr0, mr1 = max_rate if max_rate is not None else (math.inf, math.inf)
    args = (damp, l1, l2, relative, band, mr0, mr1, *flat, ar, br, code, scale, avx, avy)
    kernel(*args)
    return JointRatesArray(
        ar.reshape(shape),
        br.reshape(shape),
        code.reshape(shape),
        scale.reshape(shape),
        avx.reshape(shape),
        avy.reshape(shape),
    )


def _read_only(x: F64) -> F64:
    """``x`` itself if it is read-only, else a read-only view of it (never a copy)."""
    if x.flags.writeable:
        x = x.view()
        x.flags.writeable = False
    return x


def joint_rates_batch(
    arm: TwoLinkArm, a: F64, b: F64, vx: F64, vy: F64, max_rate: tuple[float, float] | None
) -> JointRatesArray:
    """Dispatch to the compiled path for large batches when it is available."""
    if a.size >= NUMBA_MIN_SIZE and numba_available():
        return joint_rates_numba(arm, a, b, vx, vy, max_rate)
    return joint_rates_numpy(arm, a, b, vx, vy, max_rate)
