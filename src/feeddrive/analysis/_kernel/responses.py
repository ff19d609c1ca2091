"""The loop's responses at one frequency (:func:`feeddrive.model.controller.loop_responses`):
complex arithmetic on (real, imaginary) pairs, polynomial sines, the plant's modes, the
controller, the sensors; on a grid in loops that vectorise.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled
from ._layout import (
    GAIN_GO,
    GAIN_L,
    HALF_PI,
    IMAG_GO,
    IMAG_L,
    MODULUS,
    P_BX,
    P_GAP,
    P_GKI,
    P_KF,
    P_KP,
    P_KV,
    P_OMP,
    P_POS,
    P_RHO,
    P_SIGMA,
    P_T,
    P_VEL,
    PEAK,
    SIN,
    Y_GAIN_GO,
    Y_GAIN_L,
    Y_MODULUS,
    Y_PEAK,
)

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["abs2", "cinv", "cmul", "controller_point", "evaluated", "forward", "go_denominator",
           "grid_responses", "grid_trig", "loop", "loop_point", "paper_open_loop", "plant_point",
           "point", "reciprocals", "responses", "saturation", "searched", "sensors",
           "sin_quadrant", "trig", "value", "zm1"]


@compiled(inline=True)
def cmul(ar, ai, br, bi):
    """(ar + j ai)(br + j bi) in real arithmetic (so that loops over arrays vectorise)."""
    return ar * br - ai * bi, ar * bi + ai * br


@compiled(inline=True)
def cinv(ar, ai):
    """1 / (ar + j ai) for a modulus well inside the floating-point range (one division)."""
    q = 1.0 / (ar * ar + ai * ai)
    return ar * q, -ai * q


@compiled(inline=True)
def abs2(zr, zi):
    """|z|^2 without the square root of abs (numpy's np.abs(z) ** 2 to a few ulps)."""
    return zr * zr + zi * zi


@compiled(inline=True)
def sin_quadrant(x):
    """sin x for 0 <= x <= pi/2: its Taylor polynomial to x^25 (truncated below 1e-22; within
    2 ulp of mpmath's sine on 3000 sampled points), branch-free so that loops over arrays
    vectorise where libm's sine is a call per point."""
    x2 = x * x
    acc = SIN[-1]
    for k in range(len(SIN) - 2, -1, -1):
        acc = acc * x2 + SIN[k]
    return x + x * x2 * acc


@compiled(inline=True)
def zm1(th):
    """z - 1 = expm1(j th) for 0 < th <= pi, from the sine and cosine of th / 2:
    -2 sin^2(th/2) + 2j sin(th/2) cos(th/2), the cosine as the sine of pi/2 - th/2."""
    s = sin_quadrant(0.5 * th)
    c = sin_quadrant((HALF_PI[0] - 0.5 * th) + HALF_PI[1])
    return -2.0 * s * s, 2.0 * s * c


@compiled(inline=True)
def trig(th, delay):
    """z - 1 and the delay z^-n at th: (Re, Im, Re, Im); z^-n as the n-th power of conj(z).
    By libm's sine and cosine of th / 2, quicker than :func:`zm1`'s polynomial where one
    evaluation waits for the last (the refinements)."""
    s, c = math.sin(0.5 * th), math.cos(0.5 * th)
    xr, xi = -2.0 * s * s, 2.0 * s * c
    dr, di = 1.0, 0.0
    for _ in range(delay):
        dr, di = cmul(dr, di, 1.0 + xr, -xi)
    return xr, xi, dr, di


@compiled(inline=True)
def reciprocals(a, b, c, d):
    """1/a, 1/b, 1/c, 1/d of four positive reals by one division (the product trick): a
    division costs the time of many multiplications."""
    ab, cd = a * b, c * d
    r = 1.0 / (ab * cd)
    r_ab, r_cd = r * cd, r * ab
    return r_ab * b, r_ab * a, r_cd * d, r_cd * c


@compiled(inline=True)
def plant_point(p, xr, xi, dr, di):
    """The plant's table and motor outputs P_t, P_m (Eq. 9 in modal form) at z - 1 = xr + j xi,
    delayed by z^-n = dr + j di: (Re P_t, Im P_t, Re P_m, Im P_m)."""
    ur, ui = xr + p[P_GAP], xi + p[P_GAP + 1]
    vr, vi = xr + p[P_GAP + 2], xi + p[P_GAP + 3]
    wr, wi = xr + p[P_GAP + 4], xi + p[P_GAP + 5]
    q0, q1, q2, q3 = reciprocals(ur * ur + ui * ui, vr * vr + vi * vi, wr * wr + wi * wi,
                                  xr * xr + xi * xi)
    i0r, i0i = ur * q0, -ui * q0  # 1 / (z - lambda_k)
    i1r, i1i = vr * q1, -vi * q1
    i2r, i2i = wr * q2, -wi * q2
    ar, ai = cmul(p[P_RHO], p[P_RHO + 1], i0r, i0i)
    br, bi = cmul(p[P_RHO + 2], p[P_RHO + 3], i1r, i1i)
    er, ei = cmul(p[P_RHO + 4], p[P_RHO + 5], i2r, i2i)
    ptr, pti = cmul(p[P_BX] + (ar + br + er), p[P_BX + 1] + (ai + bi + ei), xr * q3, -xi * q3)
    ar, ai = cmul(p[P_SIGMA], p[P_SIGMA + 1], i0r, i0i)
    br, bi = cmul(p[P_SIGMA + 2], p[P_SIGMA + 3], i1r, i1i)
    er, ei = cmul(p[P_SIGMA + 4], p[P_SIGMA + 5], i2r, i2i)
    pmr, pmi = ptr + (ar + br + er), pti + (ai + bi + ei)
    ptr, pti = cmul(ptr, pti, dr, di)
    pmr, pmi = cmul(pmr, pmi, dr, di)
    return ptr, pti, pmr, pmi


@compiled(inline=True)
def controller_point(p, xr, xi):
    """G_vc = K_v (1 + g K_i z / (z - 1 + 1 - p)) and D = (z - 1) / (T z) (Eqs. 8, 10) at
    z - 1 = xr + j xi: (Re G_vc, Im G_vc, Re D, Im D). On the unit circle 1/z = conj(z)."""
    wr, wi = cinv(xr + p[P_OMP], xi)
    ar, ai = cmul(p[P_GKI] * (xr + 1.0), p[P_GKI] * xi, wr, wi)
    gr, gi = p[P_KV] * (1.0 + ar), p[P_KV] * ai
    dvr, dvi = cmul(xr, xi, 1.0 + xr, -xi)
    inv_t = 1.0 / p[P_T]
    return gr, gi, dvr * inv_t, dvi * inv_t


@compiled(inline=True)
def sensors(p, ptr, pti, pmr, pmi):
    """The position and velocity feedback P_p, P_v: the motor encoder's P_m (column 1.0) or
    the scale's P_t (0.0)."""
    pos, vel = p[P_POS], p[P_VEL]
    return (pos * pmr + (1.0 - pos) * ptr, pos * pmi + (1.0 - pos) * pti,
            vel * pmr + (1.0 - vel) * ptr, vel * pmi + (1.0 - vel) * pti)


@compiled(inline=True)
def loop(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi):
    """The loop L = G_vc (K_p P_p + D P_v) (Eq. 11)."""
    kp = p[P_KP]
    ar, ai = cmul(dvr, dvi, pvr, pvi)
    return cmul(gr, gi, kp * ppr + ar, kp * ppi + ai)


@compiled(inline=True)
def forward(p, gr, gi, dvr, dvi):
    """The command path G_vc (K_p + K_f D)."""
    kf = p[P_KF]
    return cmul(gr, gi, p[P_KP] + kf * dvr, kf * dvi)


@compiled(inline=True)
def saturation(fr, fi, lr, li):
    """G_sat = G_vc (K_p + K_f D) / (1 + L): command to voltage (Eq. 28)."""
    wr, wi = cinv(1.0 + lr, li)
    return cmul(fr, fi, wr, wi)


@compiled(inline=True)
def go_denominator(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi):
    """The denominator of the paper's G_o, 1 + G_vc D (P_v - K_f P_p)."""
    kf = p[P_KF]
    ar, ai = cmul(gr, gi, dvr, dvi)
    br, bi = cmul(ar, ai, pvr - kf * ppr, pvi - kf * ppi)
    return 1.0 + br, bi


@compiled(inline=True)
def paper_open_loop(p, fr, fi, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi):
    """The paper's G_o = G_vc (K_p + K_f D) P_p / (1 + G_vc D (P_v - K_f P_p))."""
    nr, ni = go_denominator(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    wr, wi = cinv(nr, ni)
    er, ei = cmul(fr, fi, ppr, ppi)
    return cmul(er, ei, wr, wi)


@compiled(inline=True)
def loop_point(p, xr, xi, dr, di):
    """The loop's factors at z - 1 = xr + j xi with the delay z^-n = dr + j di, and what the
    responses are made of: P_t, G_vc, D, P_p, P_v, L, G_vc (K_p + F) and G_sat (real and
    imaginary parts, in that order)."""
    ptr, pti, pmr, pmi = plant_point(p, xr, xi, dr, di)
    gr, gi, dvr, dvi = controller_point(p, xr, xi)
    ppr, ppi, pvr, pvi = sensors(p, ptr, pti, pmr, pmi)
    lr, li = loop(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    fr, fi = forward(p, gr, gi, dvr, dvi)
    sr, si = saturation(fr, fi, lr, li)
    return ptr, pti, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi, lr, li, fr, fi, sr, si


@compiled(inline=True)
def point(p, xr, xi, dr, di):
    """L, G_c, G_sat, G_o (real and imaginary parts, in that order) at z - 1 = xr + j xi with
    the delay z^-n = dr + j di: controller.loop_responses at one frequency, branch-free."""
    (ptr, pti, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi, lr, li, fr, fi, sr,
     si) = loop_point(p, xr, xi, dr, di)
    cr, ci = cmul(sr, si, ptr, pti)
    or_, oi = paper_open_loop(p, fr, fi, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    return lr, li, cr, ci, sr, si, or_, oi


@compiled
def responses(p, delay, th):
    """L, G_c, G_sat, G_o at z = exp(j th) (controller.loop_responses, one frequency)."""
    xr, xi, dr, di = trig(th, delay)
    lr, li, cr, ci, sr, si, or_, oi = point(p, xr, xi, dr, di)
    return complex(lr, li), complex(cr, ci), complex(sr, si), complex(or_, oi)


@compiled
def grid_trig(th, delay):
    """z - 1 and the delay z^-n on the grid th, rows of (4, F) (Re, Im, Re, Im), in branch-free
    loops that vectorise: the polynomial z - 1, the delay's powers of conj(z)."""
    f = th.size
    x = np.empty((4, f))
    for j in range(f):
        x[0, j], x[1, j] = zm1(th[j])
        x[2, j], x[3, j] = 1.0, 0.0
    for _ in range(delay):
        for j in range(f):
            x[2, j], x[3, j] = cmul(x[2, j], x[3, j], 1.0 + x[0, j], -x[1, j])
    return x


@compiled
def grid_responses(p, delay, th, y):
    """The four responses on the grid th into the rows of y (N_Y, F): Re, Im of L, G_c,
    G_sat, G_o, then the searched functions of the grid (rows Y_GAIN_L ...: |L|^2 - 1,
    |G_o|^2 - 1, |1 + L|^2, -|G_sat|^2), in one loop that vectorises (after
    :func:`grid_trig`)."""
    x = grid_trig(th, delay)
    for j in range(th.size):
        lr, li, cr, ci, sr, si, or_, oi = point(p, x[0, j], x[1, j], x[2, j], x[3, j])
        y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j], y[6, j], y[7, j] = (
            lr, li, cr, ci, sr, si, or_, oi)
        y[Y_GAIN_L, j], y[Y_GAIN_GO, j] = abs2(lr, li) - 1.0, abs2(or_, oi) - 1.0
        y[Y_MODULUS, j], y[Y_PEAK, j] = abs2(1.0 + lr, li), -abs2(sr, si)


@compiled(inline=True)
def searched(kind, p, delay, th):
    """The searched function ``kind`` at th, computing only the responses it needs, and the
    response it is a function of (L for the searches of L and the modulus, G_o for those of
    G_o, G_sat for the peak, G_c for the bandwidth): (value, Re, Im)."""
    xr, xi, dr, di = trig(th, delay)
    ptr, pti, pmr, pmi = plant_point(p, xr, xi, dr, di)
    gr, gi, dvr, dvi = controller_point(p, xr, xi)
    ppr, ppi, pvr, pvi = sensors(p, ptr, pti, pmr, pmi)
    if kind == GAIN_GO or kind == IMAG_GO:
        fr, fi = forward(p, gr, gi, dvr, dvi)
        or_, oi = paper_open_loop(p, fr, fi, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
        return (abs2(or_, oi) - 1.0 if kind == GAIN_GO else oi), or_, oi
    lr, li = loop(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    if kind == GAIN_L:
        return abs2(lr, li) - 1.0, lr, li
    if kind == IMAG_L:
        return li, lr, li
    if kind == MODULUS:
        return abs2(1.0 + lr, li), lr, li
    fr, fi = forward(p, gr, gi, dvr, dvi)
    sr, si = saturation(fr, fi, lr, li)
    if kind == PEAK:
        return -abs2(sr, si), sr, si
    cr, ci = cmul(sr, si, ptr, pti)
    return abs2(cr, ci) - 0.5, cr, ci  # BANDWIDTH: |G_c|^2 - 1/2


@compiled(inline=True)
def value(kind, p, delay, th):
    """The searched function ``kind`` at th (:func:`searched`'s value)."""
    return searched(kind, p, delay, th)[0]


@compiled
def evaluated(kind, p, delay, th):
    """:func:`value` as a call, not inlined: Brent's method evaluates some 20 times per
    design, and one compiled copy keeps the kernel's compilation shorter."""
    return value(kind, p, delay, th)
