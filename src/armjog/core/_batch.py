"""The batch (array) path of :meth:`TwoLinkArm.joint_rates`.

Two implementations of the same equations as the scalar path:

* :func:`joint_rates_numpy`: plain numpy, always available.
* a numba kernel (``pip install "armjog[fast]"``), compiled on first use, that runs in
  one pass over the data on every core. Used automatically when numba imports and
  ``ARMJOG_NO_NUMBA`` is unset; both give the same results (the tests run both).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armjog.core.kinematics import SINGULAR_EPS, JointRatesArray

F64 = NDArray[np.float64]


def joint_rates_numpy(
    l1: float, l2: float, relative: bool, band: float, lam2_max: float,
    a: F64, b: F64, vx: F64, vy: F64, max_rate: tuple[float, float] | None,
) -> JointRatesArray:
    """Vectorised joint rates; the equations of the scalar path, element by element."""
    if relative:
        b = a + b
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    sd = sb * ca - cb * sa
    w = np.abs(sd)
    near = w < band
    with np.errstate(divide="ignore", invalid="ignore"):
        ar = (cb * vx + sb * vy) / (l1 * sd)
        br = -(ca * vx + sa * vy) / (l2 * sd)
    code = near.astype(np.uint8)
    if near.any():
        idx = np.nonzero(near)
        sa_, ca_, sb_, cb_, sd_ = sa[idx], ca[idx], sb[idx], cb[idx], sd[idx]
        vx_, vy_ = vx[idx], vy[idx]
        w_ = w[idx]
        cd = ca_ * cb_ + sa_ * sb_
        g1 = l1 * (ca_ * vy_ - sa_ * vx_)
        g2 = l2 * (cb_ * vy_ - sb_ * vx_)
        l1l2cd = l1 * l2 * cd
        s1sq = 0.5 * (l1 * l1 + l2 * l2) + np.hypot(0.5 * (l1 * l1 - l2 * l2), l1l2cd)
        s2sq = (l1 * l2 * sd_) ** 2 / s1sq
        lam2 = lam2_max * (1.0 - (w_ / band) ** 2)
        inv_gap = 1.0 / (s2sq - s1sq)
        h1 = ((l1 * l1 - s1sq) * g1 + l1l2cd * g2) * inv_gap
        h2 = (l1l2cd * g1 + (l2 * l2 - s1sq) * g2) * inv_gap
        weak = 1.0 / (s2sq + lam2)
        ar[idx] = (g1 - h1) / s1sq + h1 * weak
        br[idx] = (g2 - h2) / s1sq + h2 * weak
        code[idx] += (w_ <= SINGULAR_EPS).astype(np.uint8)
    if max_rate is not None:
        own_br = br - ar if relative else br
        with np.errstate(divide="ignore"):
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


def _make_numba_kernel() -> Any:
    import numba

    @numba.njit(parallel=True, cache=True, fastmath=False)
    def kernel(  # pragma: no cover - compiled
        l1, l2, relative, band, lam2_max, mr0, mr1, a, b, vx, vy,
        ar_out, br_out, code_out, scale_out, avx_out, avy_out,
    ):
        n = a.shape[0]
        for i in numba.prange(n):
            al = a[i]
            be = b[i] + al if relative else b[i]
            sa = math.sin(al)
            ca = math.cos(al)
            sb = math.sin(be)
            cb = math.cos(be)
            x = vx[i]
            y = vy[i]
            sd = sb * ca - cb * sa
            w = abs(sd)
            code = 0
            if w >= band:
                ar = (cb * x + sb * y) / (l1 * sd)
                br = -(ca * x + sa * y) / (l2 * sd)
            else:
                code = 2 if w <= SINGULAR_EPS else 1
                cd = ca * cb + sa * sb
                g1 = l1 * (ca * y - sa * x)
                g2 = l2 * (cb * y - sb * x)
                l1l2cd = l1 * l2 * cd
                s1sq = 0.5 * (l1 * l1 + l2 * l2) + math.hypot(0.5 * (l1 * l1 - l2 * l2), l1l2cd)
                s2sq = (l1 * l2 * sd) ** 2 / s1sq
                lam2 = lam2_max * (1.0 - (w / band) ** 2)
                inv_gap = 1.0 / (s2sq - s1sq)
                h1 = ((l1 * l1 - s1sq) * g1 + l1l2cd * g2) * inv_gap
                h2 = (l1l2cd * g1 + (l2 * l2 - s1sq) * g2) * inv_gap
                weak = 1.0 / (s2sq + lam2)
                ar = (g1 - h1) / s1sq + h1 * weak
                br = (g2 - h2) / s1sq + h2 * weak
            scale = 1.0
            own = br - ar if relative else br
            if abs(ar) > mr0:
                scale = mr0 / abs(ar)
            if abs(own) > mr1:
                scale = min(scale, mr1 / abs(own))
            ar *= scale
            br *= scale
            ar_out[i] = ar
            br_out[i] = br - ar if relative else br
            code_out[i] = code
            scale_out[i] = scale
            avx_out[i] = -l1 * sa * ar - l2 * sb * br
            avy_out[i] = l1 * ca * ar + l2 * cb * br

    return kernel


_kernel: Any = None


def numba_available() -> bool:
    """True if the compiled path can be used (numba imports, ARMJOG_NO_NUMBA unset)."""
    if os.environ.get("ARMJOG_NO_NUMBA"):
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def joint_rates_numba(
    l1: float, l2: float, relative: bool, band: float, lam2_max: float,
    a: F64, b: F64, vx: F64, vy: F64, max_rate: tuple[float, float] | None,
) -> JointRatesArray:
    """The compiled path: one parallel pass, outputs written in place."""
    global _kernel
    if _kernel is None:
        _kernel = _make_numba_kernel()
    shape = a.shape
    flat = [np.ascontiguousarray(x).reshape(-1) for x in (a, b, vx, vy)]
    n = flat[0].size
    outs = [np.empty(n) for _ in range(2)]
    code = np.empty(n, dtype=np.uint8)
    rest = [np.empty(n) for _ in range(3)]
    mr0, mr1 = max_rate if max_rate is not None else (math.inf, math.inf)
    _kernel(l1, l2, relative, band, lam2_max, mr0, mr1, *flat, *outs, code, *rest)
    ar, br = (x.reshape(shape) for x in outs)
    scale, avx, avy = (x.reshape(shape) for x in rest)
    return JointRatesArray(ar, br, code.reshape(shape), scale, avx, avy)


#: Below this many elements the numpy path is used even when numba is available.
NUMBA_MIN_SIZE = 2048


def joint_rates_batch(
    l1: float, l2: float, relative: bool, band: float, lam2_max: float,
    a: F64, b: F64, vx: F64, vy: F64, max_rate: tuple[float, float] | None,
) -> JointRatesArray:
    """Dispatch to the compiled path for large batches when it is available."""
    if a.size >= NUMBA_MIN_SIZE and numba_available():
        return joint_rates_numba(l1, l2, relative, band, lam2_max, a, b, vx, vy, max_rate)
    return joint_rates_numpy(l1, l2, relative, band, lam2_max, a, b, vx, vy, max_rate)
