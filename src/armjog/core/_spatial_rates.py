r"""The per-element equations of the spatial velocity map, for the compiled batch path.

Plain Python on floats, as :mod:`armjog.core._rates` (whose :func:`~armjog.core._rates.
sincos_poly` and :func:`~armjog.core._rates.damped` it calls): :mod:`armjog.core.
_spatial_batch` compiles :func:`kernel` and :func:`element` with numba, with compiled
copies of those helpers in their globals. The equations are those of
:meth:`armjog.core.spatial.CylindricalArm._scalar`, which the tests compare element by
element.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from armjog.core._rates import POLY_MAX_ARG, SINGULAR_EPS, damped, sincos_poly

prange = range  # numba.prange in the compiled copy


def _sincos(x: float) -> tuple[float, float]:
    if abs(x) <= POLY_MAX_ARG:
        return sincos_poly(x)
    return math.sin(x), math.cos(x)


def element(
    geo: Any,
    damp: Any,
    mr: Any,
    psi: float,
    al: float,
    be: float,
    th: float,
    vx: float,
    vy: float,
    vz: float,
    pr: float,
) -> tuple[float, float, float, float, int, int, float, float, float, float, float]:
    """One state: (dψ/dt, dα/dt, dβ/dt, dθ/dt, status code, axis code, scale, achieved
    vx, vy, vz, dφ/dt). ``geo`` = (ℓ1, ℓ2, relative, pair band, shoulder radial, wrist,
    tool length, tool radial, axis band, axis band², on-axis threshold, lateral);
    ``mr`` the four rate limits (inf: none)."""
    l1, l2, relative, pband, su, wrist, length, tr, band, band_sq, on_axis, lat = geo
    b = be + al if relative else be
    sa, ca = _sincos(al)
    sb, cb = _sincos(b)
    sp, cp = _sincos(psi)
    if wrist:
        sf, cf = _sincos(b + th if relative else th)
        sf *= length
        cf *= length
    else:
        sf = 0.0
        cf = tr
        pr = 0.0
    u = su + l1 * ca + l2 * cb + cf
    vr = cp * vx + sp * vy
    vt = cp * vy - sp * vx
    if u >= band or u <= -band:
        axis = 0
        yr = vt / u
    else:
        yr = vt * u / band_sq
        axis = 2 if -on_axis <= u <= on_axis else 1
    vrw = vr + sf * pr + lat * yr
    vzw = vz - cf * pr if wrist else vz
    sd = sb * ca - cb * sa
    if sd >= pband or sd <= -pband:
        code = 0
        ar = (cb * vrw + sb * vzw) / (l1 * sd)
        br = -(ca * vrw + sa * vzw) / (l2 * sd)
    else:
        code = 2 if -SINGULAR_EPS <= sd <= SINGULAR_EPS else 1
        ar, br = damped(damp, sa, ca, sb, cb, sd, vrw, vzw)
    own_b = br - ar if relative else br
    wr = (pr - br if relative else pr) if wrist else 0.0
    scale = 1.0
    for rate, limit in ((yr, mr[0]), (ar, mr[1]), (own_b, mr[2]), (wr, mr[3])):
        if abs(rate) > limit and limit / abs(rate) < scale:
            scale = limit / abs(rate)
    yr *= scale
    ar *= scale
    br *= scale
    pr *= scale
    avr = -l1 * sa * ar - l2 * sb * br - sf * pr - lat * yr
    avz = l1 * ca * ar + l2 * cb * br + (cf * pr if wrist else 0.0)
    wr = (pr - br if relative else pr) if wrist else 0.0
    avt = u * yr
    return (
        yr,
        ar,
        br - ar if relative else br,
        wr,
        code,
        axis,
        scale,
        cp * avr - sp * avt,
        sp * avr + cp * avt,
        avz,
        pr,
    )


#: Elements per parallel block: its arrays' share stays in a core's L2 cache between the
#: block's two passes.
BLOCK = 2048

#: Marks, in the first pass, an element that the second pass recomputes.
REDO = 255


def kernel(
    geo: Any,
    damp: Any,
    mr: Any,
    psi_in: Any,
    al_in: Any,
    be_in: Any,
    th_in: Any,
    vx_in: Any,
    vy_in: Any,
    vz_in: Any,
    pr_in: Any,
    yr_out: Any,
    ar_out: Any,
    br_out: Any,
    wr_out: Any,
    scale_out: Any,
    avx_out: Any,
    avy_out: Any,
    avz_out: Any,
    apr_out: Any,
    code_out: Any,
    axis_out: Any,
) -> None:
    """All elements of 1-d arrays: the inputs ψ, α, β, θ, vx, vy, vz, dφ/dt, written into
    the ``*_out`` arrays (the four rates, scale, achieved vx, vy, vz, dφ/dt, the status
    and axis codes), block by block.

    Two passes per block, as the planar kernel: every element as if outside both bands,
    with :func:`sincos_poly` and no call, marking those in a band or with angles beyond
    :data:`POLY_MAX_ARG`; then :func:`element` on the marked ones while the block is in
    cache. ``axis_out`` must come filled with zeros.
    """
    l1, l2, relative, pband, su, wrist, length, tr, band, _, _, lat = geo
    m0, m1, m2, m3 = mr
    n = psi_in.shape[0]
    for block in prange((n + BLOCK - 1) // BLOCK):
        # Unsigned indices: numba then indexes without the checks for negative indices
        # that keep the first pass from vectorising.
        lo = np.uint64(block * BLOCK)
        hi = np.uint64(min(block * BLOCK + BLOCK, n))
        for i in range(lo, hi):
            psi = psi_in[i]
            al = al_in[i]
            be = be_in[i] + al if relative else be_in[i]
            vx = vx_in[i]
            vy = vy_in[i]
            vz = vz_in[i]
            sa, ca = sincos_poly(al)
            sb, cb = sincos_poly(be)
            sp, cp = sincos_poly(psi)
            ph = be + th_in[i] if relative else th_in[i]
            sf, cf = sincos_poly(ph)
            if wrist:
                sf = sf * length
                cf = cf * length
                pr = pr_in[i]
            else:
                sf = 0.0
                cf = tr
                pr = 0.0
            u = su + l1 * ca + l2 * cb + cf
            vr = cp * vx + sp * vy
            vt = cp * vy - sp * vx
            yr = vt / u
            vrw = vr + sf * pr + lat * yr
            vzw = vz - cf * pr if wrist else vz
            sd = sb * ca - cb * sa
            ar = (cb * vrw + sb * vzw) / (l1 * sd)
            br = -(ca * vrw + sa * vzw) / (l2 * sd)
            own_b = br - ar if relative else br
            wr = (pr - br if relative else pr) if wrist else 0.0
            scale = 1.0
            if abs(yr) * scale > m0:
                scale = m0 / abs(yr)
            if abs(ar) * scale > m1:
                scale = m1 / abs(ar)
            if abs(own_b) * scale > m2:
                scale = m2 / abs(own_b)
            if abs(wr) * scale > m3:
                scale = m3 / abs(wr)
            yr *= scale
            ar *= scale
            br *= scale
            pr *= scale
            avr = -l1 * sa * ar - l2 * sb * br - sf * pr - lat * yr
            avz = l1 * ca * ar + l2 * cb * br + cf * pr
            avt = u * yr
            yr_out[i] = yr
            ar_out[i] = ar
            br_out[i] = br - ar if relative else br
            wr_out[i] = (pr - br if relative else pr) if wrist else 0.0
            scale_out[i] = scale
            avx_out[i] = cp * avr - sp * avt
            avy_out[i] = sp * avr + cp * avt
            avz_out[i] = avz
            apr_out[i] = pr
            inside = (
                (abs(sd) < pband)
                | (abs(u) < band)
                | (abs(al) > POLY_MAX_ARG)
                | (abs(be) > POLY_MAX_ARG)
                | (abs(psi) > POLY_MAX_ARG)
                | (abs(ph) > POLY_MAX_ARG)
            )
            code_out[i] = REDO if inside else 0
            # axis_out comes zeroed and only the second pass writes it: one more store
            # here is one array too many for LLVM's alias checks, and the loop would not
            # vectorise.
        for i in range(lo, hi):
            if code_out[i] == REDO:
                r = element(
                    geo,
                    damp,
                    mr,
                    psi_in[i],
                    al_in[i],
                    be_in[i],
                    th_in[i],
                    vx_in[i],
                    vy_in[i],
                    vz_in[i],
                    pr_in[i],
                )
                yr_out[i] = r[0]
                ar_out[i] = r[1]
                br_out[i] = r[2]
                wr_out[i] = r[3]
                code_out[i] = r[4]
                axis_out[i] = r[5]
                scale_out[i] = r[6]
                avx_out[i] = r[7]
                avy_out[i] = r[8]
                avz_out[i] = r[9]
                apr_out[i] = r[10]
