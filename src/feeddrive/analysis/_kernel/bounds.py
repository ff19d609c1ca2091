"""The certified search's records and bounds (:mod:`feeddrive.analysis.interval_bounds`, from the
loop's factors alone): a record holds z - 1 and every factor and response at one frequency,
the bounds sup |F|, |F'|, |F''| of L, G_sat, N_o, D_o, N_c and 1 + L on an interval.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled
from ._layout import (
    _DEN,
    _FWD,
    _L,
    _NGC,
    _NGO,
    _OPL,
    _SAT,
    _X,
    B_DEN,
    B_L,
    B_NGC,
    B_NGO,
    B_OPL,
    B_SAT,
    BANDWIDTH,
    GAIN_GO,
    GAIN_L,
    IMAG_GO,
    IMAG_L,
    MODULUS,
    N_M,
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
    R_GC,
    R_GO,
    R_L,
    R_SAT,
)
from .responses import abs2, cinv, cmul, go_denominator, grid_trig, loop_point, trig

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["arc", "bmul", "bounds", "certified_value", "constants", "copy_column", "end_value",
           "fmax", "fmin", "function", "grid_bounds", "grid_records", "lower_modulus", "modulus",
           "of_bound", "plant_bounds", "real_value", "record", "record_at", "squared", "term",
           "tighten"]


@compiled
def record(p, xr, xi, dr, di, rr, mm, j):
    """The record of one frequency (z - 1 = xr + j xi, the delay dr + j di) into column j."""
    (ptr, pti, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi, lr, li, fr, fi, sr,
     si) = loop_point(p, xr, xi, dr, di)
    cr, ci = cmul(sr, si, ptr, pti)
    nr, ni = go_denominator(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    wr, wi = cinv(nr, ni)
    er, ei = cmul(fr, fi, ppr, ppi)
    or_, oi = cmul(er, ei, wr, wi)
    ncr, nci = cmul(fr, fi, ptr, pti)
    rr[0, j], rr[1, j], rr[2, j], rr[3, j], rr[4, j], rr[5, j] = xr, xi, ptr, pti, ppr, ppi
    rr[6, j], rr[7, j], rr[8, j], rr[9, j], rr[10, j], rr[11, j] = pvr, pvi, lr, li, fr, fi
    rr[12, j], rr[13, j], rr[14, j], rr[15, j], rr[16, j], rr[17, j] = sr, si, cr, ci, or_, oi
    rr[18, j], rr[19, j], rr[20, j], rr[21, j], rr[22, j], rr[23, j] = nr, ni, er, ei, ncr, nci
    rr[24, j], rr[25, j] = 1.0 + lr, li
    for k in range(N_M):
        mm[k, j] = modulus(rr[2 * k, j], rr[2 * k + 1, j])


@compiled
def grid_records(p, delay, th, rr, mm):
    """The records of the grid th (:func:`grid_trig`, then one vectorised loop)."""
    x = grid_trig(th, delay)
    for j in range(th.size):
        record(p, x[0, j], x[1, j], x[2, j], x[3, j], rr, mm, j)


@compiled(inline=True)
def function(kind, rr, j):
    """The searched function ``kind`` from the record in column j."""
    if kind == GAIN_L:
        return abs2(rr[R_L, j], rr[R_L + 1, j]) - 1.0
    if kind == IMAG_L:
        return rr[R_L + 1, j]
    if kind == GAIN_GO:
        return abs2(rr[R_GO, j], rr[R_GO + 1, j]) - 1.0
    if kind == IMAG_GO:
        return rr[R_GO + 1, j]
    if kind == BANDWIDTH:
        return abs2(rr[R_GC, j], rr[R_GC + 1, j]) - 0.5
    if kind == MODULUS:
        return abs2(1.0 + rr[R_L, j], rr[R_L + 1, j])
    return -abs2(rr[R_SAT, j], rr[R_SAT + 1, j])  # PEAK


@compiled(inline=True)
def end_value(kind, rr, j, certified, nyquist):
    """The certified function (:func:`certified_value`) or the searched one at the record in
    column j; an imaginary part is 0 at the Nyquist end (``nyquist``: the response is real
    there, and metrics.margins counts that end apart)."""
    if (kind == IMAG_L or kind == IMAG_GO) and nyquist:
        return 0.0
    return certified_value(kind, rr, j) if certified else function(kind, rr, j)


@compiled(inline=True)
def certified_value(kind, rr, j):
    """The function the certificates of ``kind`` take at the record in column j: the searched
    function (:func:`function`), or for G_o and G_c one of the same sign without a quotient
    (Im G_o as Im N_o conj(D_o))."""
    if kind == GAIN_GO:
        return abs2(rr[2 * _NGO, j], rr[2 * _NGO + 1, j]) - abs2(rr[2 * _DEN, j],
                                                                  rr[2 * _DEN + 1, j])
    if kind == IMAG_GO:
        return rr[2 * _NGO + 1, j] * rr[2 * _DEN, j] - rr[2 * _NGO, j] * rr[2 * _DEN + 1, j]
    if kind == BANDWIDTH:
        return abs2(rr[2 * _NGC, j], rr[2 * _NGC + 1, j]) - 0.5 * abs2(rr[2 * _OPL, j],
                                                                        rr[2 * _OPL + 1, j])
    return function(kind, rr, j)


@compiled(inline=True)
def real_value(kind, rr, j):
    """The real part that goes with an imaginary search: Re L, or Re N_o conj(D_o)."""
    if kind == IMAG_L:
        return rr[R_L, j]
    return rr[2 * _NGO, j] * rr[2 * _DEN, j] + rr[2 * _NGO + 1, j] * rr[2 * _DEN + 1, j]


@compiled(inline=True)
def squared(bd, k, j):
    """(M1, M2) of |X|^2 from X's bounds at row k (metrics._modulus_squared)."""
    v0, v1, v2 = bd[k, j], bd[k + 1, j], bd[k + 2, j]
    return 2.0 * v0 * v1, 2.0 * (v1 * v1 + v0 * v2)


@compiled(inline=True)
def of_bound(kind, bd, j):
    """(M1, M2) of the certified function ``kind`` (:func:`certified_value`) from the bounds
    in column j: of |X|^2 - 1 by the product rule, of Im X by X's own; of a difference, the
    sum."""
    if kind == GAIN_L:
        return squared(bd, B_L, j)
    if kind == IMAG_L:
        return bd[B_L + 1, j], bd[B_L + 2, j]
    if kind == GAIN_GO:
        n1, n2 = squared(bd, B_NGO, j)
        d1, d2 = squared(bd, B_DEN, j)
        return n1 + d1, n2 + d2
    if kind == IMAG_GO:
        _, v1, v2 = bmul(bd[B_NGO, j], bd[B_NGO + 1, j], bd[B_NGO + 2, j], bd[B_DEN, j],
                          bd[B_DEN + 1, j], bd[B_DEN + 2, j])
        return v1, v2
    if kind == BANDWIDTH:
        n1, n2 = squared(bd, B_NGC, j)
        d1, d2 = squared(bd, B_OPL, j)
        return n1 + 0.5 * d1, n2 + 0.5 * d2
    if kind == MODULUS:
        return squared(bd, B_OPL, j)
    return squared(bd, B_SAT, j)  # PEAK


@compiled(inline=True)
def modulus(x, y):
    """|x + j y| as sqrt(x^2 + y^2): libm's hypot guards against an overflow these moduli
    cannot reach, at several times the cost."""
    return math.sqrt(x * x + y * y)


@compiled(inline=True)
def fmin(a, b):
    """np.fmin: the smaller, ignoring a NaN."""
    return b if (b < a or a != a) else a


@compiled(inline=True)
def fmax(a, b):
    """np.fmax: the larger, ignoring a NaN."""
    return b if (b > a or a != a) else a


@compiled(inline=True)
def bmul(x0, x1, x2, y0, y1, y2):
    """interval_bounds.IntervalBound.__mul__, the product rule."""
    return x0 * y0, x1 * y0 + x0 * y1, x2 * y0 + 2.0 * x1 * y1 + x0 * y2


@compiled(inline=True)
def tighten(x0, x1, x2, rr, mm, r, ia, ib, h):
    """bounds.tighten: sup |X| no more than X's values at the ends allow (X the records' pair
    r, in columns ia and ib); and sup |X'| no more than |X(b) - X(a)| / h + sup |X''| h / 2,
    as X(b) - X(a) is the integral of X', which moves by at most sup |X''| |t - x|."""
    ma, mb = mm[r, ia], mm[r, ib]
    x1 = fmin(x1, modulus(rr[2 * r, ib] - rr[2 * r, ia], rr[2 * r + 1, ib] - rr[2 * r + 1, ia])
               / h + 0.5 * x2 * h)
    return fmin(x0, fmin(max(ma, mb) + x2 * h * h / 8.0, 0.5 * (ma + mb + x1 * h))), x1, x2


@compiled(inline=True)
def lower_modulus(rr, mm, r, ia, ib, x1, x2, h):
    """bounds.lower_modulus: a lower bound of |X| on the interval from X's values at the ends
    (the records' pair r, in columns ia and ib), never negative."""
    ar, ai, br, bi = rr[2 * r, ia], rr[2 * r + 1, ia], rr[2 * r, ib], rr[2 * r + 1, ib]
    first = 0.5 * (mm[r, ia] + mm[r, ib] - x1 * h)
    sr, si = br - ar, bi - ai
    t = -(ar * sr + ai * si) / (sr * sr + si * si)
    t = 0.0 if not t > 0.0 else (1.0 if t > 1.0 else t)  # 0 where the ends coincide (NaN)
    second = modulus(ar + t * sr, ai + t * si) - x2 * h * h / 8.0
    return fmax(fmax(first, second), 0.0)


@compiled(inline=True)
def term(ar, inv):
    """bounds.modal_bound's terms of one pole: residue modulus ``ar``, 1 / distance ``inv``."""
    if not ar > 0.0:
        return 0.0, 0.0, 0.0
    return ar * inv, ar * inv * inv, ar * (inv * inv + 2.0 * inv * inv * inv)


@compiled(inline=True)
def arc(c, k, a, b, xar, xai, xbr, xbi):
    """1 / bounds.arc_distance of pole k of the design's constants ``c`` (its angle, radial
    distance and 1 - pole in c[4 k: 4 k + 4]) to the arc [a, b], z - 1 at its ends given."""
    phi, radial, gr, gi = c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]
    ends = min(modulus(xar + gr, xai + gi), modulus(xbr + gr, xbi + gi))
    return 1.0 / (radial if (phi >= a) & (phi <= b) else ends)


@compiled
def constants(p):
    """Per design, what the bounds take from its poles and residues: per pole (the plant's
    three, the controller's lag) its angle, radial distance to the circle and 1 - pole; then
    |rho_k|, |sigma_k|, |b_x|, |G_vc's constant| and |its residue|."""
    c = np.empty(25)
    for k in range(4):
        gr, gi = (p[P_GAP + 2 * k], p[P_GAP + 2 * k + 1]) if k < 3 else (p[P_OMP], 0.0)
        c[4 * k] = math.atan2(-gi, 1.0 - gr)
        c[4 * k + 1] = abs(math.hypot(1.0 - gr, gi) - 1.0)
        c[4 * k + 2], c[4 * k + 3] = gr, gi
    for k in range(3):
        c[16 + k] = math.hypot(p[P_RHO + 2 * k], p[P_RHO + 2 * k + 1])
        c[19 + k] = math.hypot(p[P_SIGMA + 2 * k], p[P_SIGMA + 2 * k + 1])
    c[22] = math.hypot(p[P_BX], p[P_BX + 1])
    c[23] = abs(p[P_KV] * (1.0 + p[P_GKI]))
    c[24] = abs(p[P_KV] * p[P_GKI] * (1.0 - p[P_OMP]))
    return c


@compiled(inline=True)
def plant_bounds(p, n, c, a, b, rr, mm, ia, ib):
    """Bounds of P_t, P_p and P_v on [a, b] (bounds.loop_bounds' first half): the modal
    plant, its integrator z = 1 (nearest at a) and the delay z^-n, tightened by the ends."""
    h = b - a
    xar, xai, xbr, xbi = rr[0, ia], rr[1, ia], rr[0, ib], rr[1, ib]
    i0, i1, i2 = (arc(c, 0, a, b, xar, xai, xbr, xbi), arc(c, 1, a, b, xar, xai, xbr, xbi),
                  arc(c, 2, a, b, xar, xai, xbr, xbi))
    t0, t1, t2 = c[22], 0.0, 0.0
    s0, s1, s2 = 0.0, 0.0, 0.0
    for k in range(3):
        inv = i0 if k == 0 else (i1 if k == 1 else i2)
        u0, u1, u2 = term(c[16 + k], inv)
        t0, t1, t2 = t0 + u0, t1 + u1, t2 + u2
        u0, u1, u2 = term(c[19 + k], inv)
        s0, s1, s2 = s0 + u0, s1 + u1, s2 + u2
    d = 1.0 / mm[0, ia]
    t0, t1, t2 = bmul(t0, t1, t2, d, d * d, d * d + 2.0 * d * d * d)
    t0, t1, t2 = bmul(t0, t1, t2, 1.0, n, n * n)
    s0, s1, s2 = bmul(s0, s1, s2, 1.0, n, n * n)
    m0, m1, m2 = t0 + s0, t1 + s1, t2 + s2
    pos, vel = p[P_POS] > 0.5, p[P_VEL] > 0.5
    q0, q1, q2 = tighten(m0 if pos else t0, m1 if pos else t1, m2 if pos else t2,
                          rr, mm, 2, ia, ib, h)
    w0, w1, w2 = tighten(m0 if vel else t0, m1 if vel else t1, m2 if vel else t2,
                          rr, mm, 3, ia, ib, h)
    t0, t1, t2 = tighten(t0, t1, t2, rr, mm, 1, ia, ib, h)
    return t0, t1, t2, q0, q1, q2, w0, w1, w2


@compiled
def bounds(p, n, c, a, b, rr, mm, ia, ib, out, jo):
    """bounds.loop_bounds of one interval [a, b] from the factors alone (its ends' records in
    columns ia and ib) into column jo of out (N_B, .): L, G_sat, N_o, D_o, N_c, 1 + L."""
    h = b - a
    t0, t1, t2, q0, q1, q2, w0, w1, w2 = plant_bounds(p, n, c, a, b, rr, mm, ia, ib)
    u0, u1, u2 = term(c[24], arc(c, 3, a, b, rr[0, ia], rr[1, ia], rr[0, ib], rr[1, ib]))
    g0, g1, g2 = c[23] + u0, u1, u2  # G_vc's lag
    it = 1.0 / p[P_T]
    e0, e1, e2 = mm[_X, ib] * it, it, it  # D = (z - 1) / (T z): |z - 1| = 2 sin(theta / 2)
    kp, kf = abs(p[P_KP]), abs(p[P_KF])
    x0, x1, x2 = bmul(e0, e1, e2, w0, w1, w2)
    x0, x1, x2 = bmul(g0, g1, g2, kp * q0 + x0, kp * q1 + x1, kp * q2 + x2)
    l0, l1, l2 = tighten(x0, x1, x2, rr, mm, _L, ia, ib, h)
    out[0, jo], out[1, jo], out[2, jo] = l0, l1, l2
    x0, x1, x2 = bmul(g0, g1, g2, kp + kf * e0, kf * e1, kf * e2)
    f0, f1, f2 = tighten(x0, x1, x2, rr, mm, _FWD, ia, ib, h)
    o0, o1, o2 = tighten(1.0 + l0, l1, l2, rr, mm, _OPL, ia, ib, h)
    x0 = 1.0 / lower_modulus(rr, mm, _OPL, ia, ib, o1, o2, h)  # inf where it is 0
    x0, x1, x2 = bmul(f0, f1, f2, x0, o1 * x0 * x0, o2 * x0 * x0 + 2.0 * o1 * o1 * x0 ** 3)
    out[3, jo], out[4, jo], out[5, jo] = tighten(x0, x1, x2, rr, mm, _SAT, ia, ib, h)
    x0, x1, x2 = bmul(f0, f1, f2, q0, q1, q2)
    out[6, jo], out[7, jo], out[8, jo] = tighten(x0, x1, x2, rr, mm, _NGO, ia, ib, h)
    y0, y1, y2 = bmul(e0, e1, e2, w0, w1, w2)
    x0, x1, x2 = bmul(kf * e0, kf * e1, kf * e2, q0, q1, q2)
    y0, y1, y2 = bmul(g0, g1, g2, y0 + x0, y1 + x1, y2 + x2)
    out[9, jo], out[10, jo], out[11, jo] = tighten(1.0 + y0, y1, y2, rr, mm, _DEN, ia, ib, h)
    x0, x1, x2 = bmul(f0, f1, f2, t0, t1, t2)
    out[12, jo], out[13, jo], out[14, jo] = tighten(x0, x1, x2, rr, mm, _NGC, ia, ib, h)
    out[15, jo], out[16, jo], out[17, jo] = o0, o1, o2


@compiled
def grid_bounds(p, delay, c, th, rr, mm, bnd):
    """The bounds of every grid interval (one loop, vectorised)."""
    n = float(delay)
    for j in range(th.size - 1):
        bounds(p, n, c, th[j], th[j + 1], rr, mm, j, j + 1, bnd, j)


@compiled(inline=True)
def copy_column(src, i, dst, k):
    for r in range(src.shape[0]):
        dst[r, k] = src[r, i]


@compiled(inline=True)
def record_at(p, delay, th, rr, mm, j):
    """The record of th into column j (libm's trigonometry, as the refinements)."""
    xr, xi, dr, di = trig(th, delay)
    record(p, xr, xi, dr, di, rr, mm, j)
