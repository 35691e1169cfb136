r"""The per-element equations of the velocity map, written once.

Everything here is plain Python on floats, with no import of numba: :func:`damped` also
runs unchanged on numpy arrays (it uses only arithmetic, ``abs`` and ``** 0.5``), and
:func:`armjog.core._batch.compiled_kernel` compiles :func:`kernel` and its helpers with
numba. Keeping the compiled code in this one file also keeps numba's on-disk cache
honest: the cache is invalidated when this file changes, and nothing it compiles is
defined anywhere else.

Status codes (an index into ``kinematics.STATUSES``): 0 "ok", 1 "near_singular",
2 "singular".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: |sin(β − α)| at or below which a pose counts as exactly singular.
SINGULAR_EPS = 1e-9

#: Marks, in the kernel's first pass, an element that its second pass recomputes.
REDO = 255

# π/2 in three parts for the argument reduction of :func:`sincos_poly` (Cody & Waite):
# P1 and P2 hold the first 33 and next 33 bits of π/2, so k·P1 and k·P2 are exact for
# |k| < 2**20, and P1 + P2 + P3 = π/2 to within 1.1e-37. The tests recompute them.
PIO2_1 = float.fromhex("0x1.921fb544p+0")
PIO2_2 = float.fromhex("0x1.0b4611a6p-34")
PIO2_3 = float.fromhex("0x1.3198a2e037073p-69")
TWO_OVER_PI = 2.0 / math.pi

#: |x| up to which :func:`sincos_poly` is used (so |k| < 2**18 in its reduction).
POLY_MAX_ARG = 2.0**18

# Taylor coefficients (−1)^j / (2j+1)! and (−1)^j / (2j)!. On |r| ≤ π/4 the first terms
# left out, r^17/17! and r^18/18!, are below 5e-17 and 2e-18: under half an ulp.
_S3, _S5, _S7, _S9, _S11, _S13, _S15 = ((-1) ** j / math.factorial(2 * j + 1) for j in range(1, 8))
_C4, _C6, _C8, _C10, _C12, _C14, _C16 = ((-1) ** j / math.factorial(2 * j) for j in range(2, 9))


def sincos_poly(x: float) -> tuple[float, float]:
    """(sin x, cos x) for |x| ≤ :data:`POLY_MAX_ARG`, within 2 ulp of the true values.

    x = kπ/2 + r with |r| ≤ π/4; sin r and cos r from their Taylor polynomials; the
    quadrant k mod 4 picks (sin x, cos x) = (s, c), (c, −s), (−s, −c) or (−c, s). There is
    no call and no branch that a compiler cannot turn into a select, so a loop over it
    vectorises (libm's sin and cos do not). Arguments beyond the range give garbage (but
    finite) values: callers check the range and use libm there.
    """
    xr = x if abs(x) <= POLY_MAX_ARG else 0.0
    k = math.floor(xr * TWO_OVER_PI + 0.5)
    r = ((xr - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + r * z * (_S3 + z * (_S5 + z * (_S7 + z * (_S9 + z * (_S11 + z * (_S13 + z * _S15))))))
    c = 1.0 - z * (
        0.5 - z * (_C4 + z * (_C6 + z * (_C8 + z * (_C10 + z * (_C12 + z * (_C14 + z * _C16))))))
    )
    q = int(k) & 3
    sin_x = c if q & 1 else s
    cos_x = s if q & 1 else c
    if q & 2:
        sin_x = -sin_x
    if (q + 1) & 2:
        cos_x = -cos_x
    return sin_x, cos_x


def damped(
    damp: tuple[bool, float, float, float, float, float, float, float],
    sa: Any,
    ca: Any,
    sb: Any,
    cb: Any,
    sd: Any,
    vx: Any,
    vy: Any,
) -> tuple[Any, Any]:
    """Selectively damped least squares, absolute angles (see ``kinematics``' docstring).

    ``damp`` holds the arm's constants (``TwoLinkArm._damp``): whether link 1 is the
    longer one, the longer and shorter lengths, their ratio ρ ≤ 1, (1 + ρ²)/2,
    (1 − ρ²)/2, the band, and σ1²/ℓ_long² at the band's edge. Then come sin/cos of α and
    of β_abs, sin(β − α) and the requested velocity (vx, vy).

    In the frame of the longer link, with s = sin and c = cos of the other link's angle
    from it and (v_n, v_t) the velocity along and across it:

        ω_long  = (m·a1 + c·a2) / ℓ_long
        ω_short = ρc·a1 / ℓ_long − m·a2 / ℓ_short

    where a1 = (m v_t + ρ²c (c v_t − s v_n)) / (|e|² σ1²/ℓ_long²) is the strong
    direction's coefficient and a2 = (m s v_n + c v_t σ2²/ℓ_long²) σ1b² / (band² |e|² D)
    the damped weak one's, D = 1 − k (1 − σ1b²/σ1²), k = (s/band)².

    Returns:
        (dα/dt, dβ_abs/dt) in rad/s.
    """
    big1, l_big, l_small, ratio, half_sum, half_diff, band, s1sq_band = damp
    c = ca * cb + sa * sb  # cos(β − α) = cos(α − β)
    if big1:  # frame of link 1; s = sin(angle of link 2 from link 1)
        vn = ca * vx + sa * vy
        vt = ca * vy - sa * vx
        s = sd
    else:  # frame of link 2
        vn = cb * vx + sb * vy
        vt = cb * vy - sb * vx
        s = -sd
    rc = ratio * c
    s1sq = half_sum + (half_diff * half_diff + rc * rc) ** 0.5  # σ1² / ℓ_long²
    rs = ratio * s
    s2sq = rs * rs / s1sq  # σ2² / ℓ_long²
    m = 1.0 - s2sq
    e_sq = m * m + rc * rc
    strong = (m * vt + ratio * rc * (c * vt - s * vn)) / (e_sq * s1sq)
    k = (s / band) * (s / band)
    weak = ((m * s * vn + c * vt * s2sq) * s1sq_band) / (
        band * band * e_sq * (1.0 - k * (1.0 - s1sq_band / s1sq))
    )
    rate_big = (m * strong + c * weak) / l_big
    rate_small = rc * strong / l_big - m * weak / l_small
    if big1:
        return rate_big, rate_small
    return rate_small, rate_big


def finish(
    l1: float,
    l2: float,
    relative: bool,
    mr0: float,
    mr1: float,
    sa: float,
    ca: float,
    sb: float,
    cb: float,
    ar: float,
    br: float,
) -> tuple[float, float, float, float, float]:
    """Speed limit and achieved velocity for one element, as in the scalar path.

    scale = min(1, mr0 / |dα/dt|, mr1 / |dβ/dt|) (dβ/dt in the arm's convention), both
    rates times scale, then (vx, vy) = J (dα/dt, dβ_abs/dt).

    Returns:
        (dα/dt, dβ/dt in the arm's convention, scale, achieved vx, achieved vy).
    """
    own = br - ar if relative else br
    scale = 1.0
    if abs(ar) > mr0:
        scale = mr0 / abs(ar)
    if abs(own) > mr1 and mr1 / abs(own) < scale:
        scale = mr1 / abs(own)
    ar = ar * scale
    br = br * scale
    avx = -l1 * sa * ar - l2 * sb * br
    avy = l1 * ca * ar + l2 * cb * br
    return ar, (br - ar if relative else br), scale, avx, avy


def element(
    damp: Any,
    l1: float,
    l2: float,
    relative: bool,
    band: float,
    mr0: float,
    mr1: float,
    al: float,
    be: float,
    x: float,
    y: float,
) -> tuple[float, float, int, float, float, float]:
    """One element by the scalar path's equations.

    sin and cos by :func:`sincos_poly` where it applies, else by libm.

    Returns:
        (dα/dt, dβ/dt, status code, scale, achieved vx, achieved vy).
    """
    if relative:
        be = be + al
    if abs(al) <= POLY_MAX_ARG:
        sa, ca = sincos_poly(al)
    else:
        sa, ca = math.sin(al), math.cos(al)
    if abs(be) <= POLY_MAX_ARG:
        sb, cb = sincos_poly(be)
    else:
        sb, cb = math.sin(be), math.cos(be)
    sd = sb * ca - cb * sa
    if sd >= band or sd <= -band:
        code = 0
        ar = (cb * x + sb * y) / (l1 * sd)
        br = -(ca * x + sa * y) / (l2 * sd)
    else:
        code = 2 if -SINGULAR_EPS <= sd <= SINGULAR_EPS else 1
        ar, br = damped(damp, sa, ca, sb, cb, sd, x, y)
    ar, br, scale, avx, avy = finish(l1, l2, relative, mr0, mr1, sa, ca, sb, cb, ar, br)
    return ar, br, code, scale, avx, avy


prange = range  # numba.prange in the compiled copy (see _batch.compiled_kernel)


#: Elements per block of :func:`kernel`: its ten arrays' share of a block (160 kB) stays
#: in a core's L2 cache between the block's two passes.
BLOCK = 2048


def kernel(
    damp: Any,
    l1: float,
    l2: float,
    relative: bool,
    band: float,
    mr0: float,
    mr1: float,
    a: Any,
    b: Any,
    vx: Any,
    vy: Any,
    ar_out: Any,
    br_out: Any,
    code_out: Any,
    scale_out: Any,
    avx_out: Any,
    avy_out: Any,
) -> None:
    """All elements of 1-d arrays, written into the ``*_out`` arrays, block by block.

    Blocks run in parallel when compiled. Each block takes two passes:

    1. every element as if it were outside the damping band, with :func:`sincos_poly`
       and no call or unpredictable branch, so the compiler vectorises it; elements
       inside the band or with angles beyond :data:`POLY_MAX_ARG` are marked
       :data:`REDO` in ``code_out``;
    2. the marked elements (about 3% of uniformly random poses for the default band)
       again, by :func:`element`, while the block is still in cache.

    The loop indices are unsigned: numba then indexes without the checks for negative
    indices that keep the first pass from vectorising.
    """
    n = a.shape[0]
    for block in prange((n + BLOCK - 1) // BLOCK):
        lo = np.uint64(block * BLOCK)
        hi = np.uint64(min(block * BLOCK + BLOCK, n))
        for i in range(lo, hi):
            al = a[i]
            be = b[i] + al if relative else b[i]
            sa, ca = sincos_poly(al)
            sb, cb = sincos_poly(be)
            x = vx[i]
            y = vy[i]
            sd = sb * ca - cb * sa
            ar = (cb * x + sb * y) / (l1 * sd)
            br = -(ca * x + sa * y) / (l2 * sd)
            ar, br, scale, avx, avy = finish(l1, l2, relative, mr0, mr1, sa, ca, sb, cb, ar, br)
            ar_out[i] = ar
            br_out[i] = br
            scale_out[i] = scale
            avx_out[i] = avx
            avy_out[i] = avy
            inside = abs(sd) < band or abs(al) > POLY_MAX_ARG or abs(be) > POLY_MAX_ARG
            code_out[i] = REDO if inside else 0
        for i in range(lo, hi):
            if code_out[i] == REDO:
                r = element(damp, l1, l2, relative, band, mr0, mr1, a[i], b[i], vx[i], vy[i])
                ar_out[i] = r[0]
                br_out[i] = r[1]
                code_out[i] = r[2]
                scale_out[i] = r[3]
                avx_out[i] = r[4]
                avy_out[i] = r[5]
