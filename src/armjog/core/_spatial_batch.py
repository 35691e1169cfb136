"""The compiled batch path of :meth:`armjog.core.spatial.CylindricalArm.joint_rates`.

:func:`armjog.core._spatial_rates.kernel` compiled by numba (``armjog[fast]``) on first
use, cached on disk, one parallel pass over the data. Used for large batches when numba
imports and ``ARMJOG_NO_NUMBA`` is unset (as the planar path, :mod:`armjog.core._batch`);
the numpy path in :mod:`armjog.core.spatial` gives the same results to rounding.
"""

from __future__ import annotations

import math
import threading
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from armjog.core import _batch, _rates, _spatial_rates

if TYPE_CHECKING:
    from armjog.core.spatial import CylindricalArm, SpatialRatesArray

F64 = NDArray[np.float64]

_dispatcher: Any = None
_lock = threading.Lock()
_failed = False


def available() -> bool:
    """True if the compiled path can be used (numba, no ARMJOG_NO_NUMBA, no failure)."""
    return not _failed and _batch.numba_available()


def compiled_kernel() -> Any:
    """``_spatial_rates.kernel`` compiled (parallel, cached), its helpers inlined."""
    import numba

    global _dispatcher
    with _lock:
        if _dispatcher is None:
            env: dict[str, Any] = dict(vars(_spatial_rates))
            env["prange"] = numba.prange
            rates_env: dict[str, Any] = dict(vars(_rates))
            for name in ("sincos_poly", "damped"):
                env[name] = numba.njit(inline="always")(
                    _batch._copy(getattr(_rates, name), rates_env)
                )
            for name in ("_sincos", "element"):
                env[name] = numba.njit(inline="always")(
                    _batch._copy(getattr(_spatial_rates, name), env)
                )
            _dispatcher = numba.njit(parallel=True, cache=True, error_model="numpy")(
                _batch._copy(_spatial_rates.kernel, env)
            )
        return _dispatcher


def joint_rates_numba(
    arm: CylindricalArm, arrays: list[F64], mr: tuple[float, float, float, float] | None
) -> SpatialRatesArray | None:
    """The compiled path on checked, broadcast arrays (ψ, α, β, vx, vy, vz[, θ, dφ/dt]);
    None if numba cannot compile here (the caller then uses numpy)."""
    from armjog.core.spatial import SpatialRatesArray

    global _failed
    pair, su, _sz, wrist, length, tr, _th, band, band_sq, on_axis, lat = arm._fast
    l1, l2, pband, relative, damp = pair
    shape = arrays[0].shape
    n = arrays[0].size
    # ψ, α, β, θ, vx, vy, vz, dφ/dt: 1-d and contiguous (a broadcast scalar is copied,
    # the rest are read in place); angles whose sums could overflow reduced first.
    order = (0, 1, 2, 6, 3, 4, 5, 7) if wrist else (0, 1, 2, -1, 3, 4, 5, -1)
    zeros = np.zeros(n)
    inputs = []
    for row, k in enumerate(order):
        x = zeros if k < 0 else np.ascontiguousarray(np.reshape(arrays[k], -1))
        if row < 4 and np.abs(x).max(initial=0.0) >= 1e300:
            x = np.fmod(x, 2 * math.pi)
        inputs.append(_batch._read_only(x))  # one type for every input: one compile
    geo = (l1, l2, relative, pband, su, wrist, length, tr, band, band_sq, on_axis, lat)
    limits = mr if mr is not None else (math.inf,) * 4
    floats = [np.empty(n) for _ in range(9)]
    codes = [np.empty(n, dtype=np.uint8), np.zeros(n, dtype=np.uint8)]  # the axis codes: 0
    try:
        kernel = compiled_kernel()
        kernel(geo, damp, limits, *inputs, *floats, *codes)
    except Exception as exc:  # numba imports but cannot compile here: stay correct, go slow
        _failed = True
        warnings.warn(
            f"armjog: numba could not compile the spatial kernel ({exc!r}); using numpy",
            RuntimeWarning,
            stacklevel=4,
        )
        return None
    f = [x.reshape(shape) for x in floats]
    c = [x.reshape(shape) for x in codes]
    return SpatialRatesArray(f[0], f[1], f[2], f[3], c[0], c[1], *f[4:])
