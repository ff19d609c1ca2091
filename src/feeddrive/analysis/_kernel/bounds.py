"""The certified search's records and bounds (:mod:`feeddrive.analysis.interval_bounds`, from the
loop's factors alone): a record holds z - 1 and every factor and response at one frequency,
the bounds sup |F|, |F'|, |F''| of L, G_sat, N_o, D_o, N_c and 1 + L on an interval.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

from ._compiled import compiled
from ._layout import (
    _B_DEN,
    _B_L,
    _B_NGC,
    _B_NGO,
    _B_OPL,
    _B_SAT,
    _BANDWIDTH,
    _DEN,
    _FWD,
    _GAIN_GO,
    _GAIN_L,
    _IMAG_GO,
    _IMAG_L,
    _L,
    _MODULUS,
    _N_M,
    _NGC,
    _NGO,
    _OPL,
    _P_BX,
    _P_GAP,
    _P_GKI,
    _P_KF,
    _P_KP,
    _P_KV,
    _P_OMP,
    _P_POS,
    _P_RHO,
    _P_SIGMA,
    _P_T,
    _P_VEL,
    _R_GC,
    _R_GO,
    _R_L,
    _R_SAT,
    _SAT,
    _X,
)
from .responses import _abs2, _cinv, _cmul, _go_denominator, _grid_trig, _loop_point, _trig

#: what the kernel's other modules take from this one
__all__ = ["_bounds", "_certified_value", "_constants", "_copy_column", "_end_value", "_function",
           "_grid_bounds", "_grid_records", "_of_bound", "_real_value", "_record_at"]


@compiled
def _record(p, xr, xi, dr, di, rr, mm, j):
    """The record of one frequency (z - 1 = xr + j xi, the delay dr + j di) into column j."""
    (ptr, pti, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi, lr, li, fr, fi, sr,
     si) = _loop_point(p, xr, xi, dr, di)
    cr, ci = _cmul(sr, si, ptr, pti)
    nr, ni = _go_denominator(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    wr, wi = _cinv(nr, ni)
    er, ei = _cmul(fr, fi, ppr, ppi)
    or_, oi = _cmul(er, ei, wr, wi)
    ncr, nci = _cmul(fr, fi, ptr, pti)
    rr[0, j], rr[1, j], rr[2, j], rr[3, j], rr[4, j], rr[5, j] = xr, xi, ptr, pti, ppr, ppi
    rr[6, j], rr[7, j], rr[8, j], rr[9, j], rr[10, j], rr[11, j] = pvr, pvi, lr, li, fr, fi
    rr[12, j], rr[13, j], rr[14, j], rr[15, j], rr[16, j], rr[17, j] = sr, si, cr, ci, or_, oi
    rr[18, j], rr[19, j], rr[20, j], rr[21, j], rr[22, j], rr[23, j] = nr, ni, er, ei, ncr, nci
    rr[24, j], rr[25, j] = 1.0 + lr, li
    for k in range(_N_M):
        mm[k, j] = _modulus(rr[2 * k, j], rr[2 * k + 1, j])


@compiled
def _grid_records(p, delay, th, rr, mm):
    """The records of the grid th (:func:`_grid_trig`, then one vectorised loop)."""
    x = _grid_trig(th, delay)
    for j in range(th.size):
        _record(p, x[0, j], x[1, j], x[2, j], x[3, j], rr, mm, j)


@compiled(inline=True)
def _function(kind, rr, j):
    """The searched function ``kind`` from the record in column j."""
    if kind == _GAIN_L:
        return _abs2(rr[_R_L, j], rr[_R_L + 1, j]) - 1.0
    if kind == _IMAG_L:
        return rr[_R_L + 1, j]
    if kind == _GAIN_GO:
        return _abs2(rr[_R_GO, j], rr[_R_GO + 1, j]) - 1.0
    if kind == _IMAG_GO:
        return rr[_R_GO + 1, j]
    if kind == _BANDWIDTH:
        return _abs2(rr[_R_GC, j], rr[_R_GC + 1, j]) - 0.5
    if kind == _MODULUS:
        return _abs2(1.0 + rr[_R_L, j], rr[_R_L + 1, j])
    return -_abs2(rr[_R_SAT, j], rr[_R_SAT + 1, j])  # _PEAK


@compiled(inline=True)
def _end_value(kind, rr, j, certified, nyquist):
    """The certified function (:func:`_certified_value`) or the searched one at the record in
    column j; an imaginary part is 0 at the Nyquist end (``nyquist``: the response is real
    there, and metrics._margins counts that end apart)."""
    if (kind == _IMAG_L or kind == _IMAG_GO) and nyquist:
        return 0.0
    return _certified_value(kind, rr, j) if certified else _function(kind, rr, j)


@compiled(inline=True)
def _certified_value(kind, rr, j):
    """The function the certificates of ``kind`` take at the record in column j: the searched
    function (:func:`_function`), or for G_o and G_c one of the same sign without a quotient
    (Im G_o as Im N_o conj(D_o))."""
    if kind == _GAIN_GO:
        return _abs2(rr[2 * _NGO, j], rr[2 * _NGO + 1, j]) - _abs2(rr[2 * _DEN, j],
                                                                  rr[2 * _DEN + 1, j])
    if kind == _IMAG_GO:
        return rr[2 * _NGO + 1, j] * rr[2 * _DEN, j] - rr[2 * _NGO, j] * rr[2 * _DEN + 1, j]
    if kind == _BANDWIDTH:
        return _abs2(rr[2 * _NGC, j], rr[2 * _NGC + 1, j]) - 0.5 * _abs2(rr[2 * _OPL, j],
                                                                        rr[2 * _OPL + 1, j])
    return _function(kind, rr, j)


@compiled(inline=True)
def _real_value(kind, rr, j):
    """The real part that goes with an imaginary search: Re L, or Re N_o conj(D_o)."""
    if kind == _IMAG_L:
        return rr[_R_L, j]
    return rr[2 * _NGO, j] * rr[2 * _DEN, j] + rr[2 * _NGO + 1, j] * rr[2 * _DEN + 1, j]


@compiled(inline=True)
def _squared(bd, k, j):
    """(M1, M2) of |X|^2 from X's bounds at row k (metrics._modulus_squared)."""
    v0, v1, v2 = bd[k, j], bd[k + 1, j], bd[k + 2, j]
    return 2.0 * v0 * v1, 2.0 * (v1 * v1 + v0 * v2)


@compiled(inline=True)
def _of_bound(kind, bd, j):
    """(M1, M2) of the certified function ``kind`` (:func:`_certified_value`) from the bounds
    in column j: of |X|^2 - 1 by the product rule, of Im X by X's own; of a difference, the
    sum."""
    if kind == _GAIN_L:
        return _squared(bd, _B_L, j)
    if kind == _IMAG_L:
        return bd[_B_L + 1, j], bd[_B_L + 2, j]
    if kind == _GAIN_GO:
        n1, n2 = _squared(bd, _B_NGO, j)
        d1, d2 = _squared(bd, _B_DEN, j)
        return n1 + d1, n2 + d2
    if kind == _IMAG_GO:
        _, v1, v2 = _bmul(bd[_B_NGO, j], bd[_B_NGO + 1, j], bd[_B_NGO + 2, j], bd[_B_DEN, j],
                          bd[_B_DEN + 1, j], bd[_B_DEN + 2, j])
        return v1, v2
    if kind == _BANDWIDTH:
        n1, n2 = _squared(bd, _B_NGC, j)
        d1, d2 = _squared(bd, _B_OPL, j)
        return n1 + 0.5 * d1, n2 + 0.5 * d2
    if kind == _MODULUS:
        return _squared(bd, _B_OPL, j)
    return _squared(bd, _B_SAT, j)  # _PEAK


@compiled(inline=True)
def _modulus(x, y):
    """|x + j y| as sqrt(x^2 + y^2): libm's hypot guards against an overflow these moduli
    cannot reach, at several times the cost."""
    return math.sqrt(x * x + y * y)


@compiled(inline=True)
def _fmin(a, b):
    """np.fmin: the smaller, ignoring a NaN."""
    return b if (b < a or a != a) else a


@compiled(inline=True)
def _fmax(a, b):
    """np.fmax: the larger, ignoring a NaN."""
    return b if (b > a or a != a) else a


@compiled(inline=True)
def _bmul(x0, x1, x2, y0, y1, y2):
    """interval_bounds.IntervalBound.__mul__, the product rule."""
    return x0 * y0, x1 * y0 + x0 * y1, x2 * y0 + 2.0 * x1 * y1 + x0 * y2


@compiled(inline=True)
def _tighten(x0, x1, x2, rr, mm, r, ia, ib, h):
    """bounds.tighten: sup |X| no more than X's values at the ends allow (X the records' pair
    r, in columns ia and ib); and sup |X'| no more than |X(b) - X(a)| / h + sup |X''| h / 2,
    as X(b) - X(a) is the integral of X', which moves by at most sup |X''| |t - x|."""
    ma, mb = mm[r, ia], mm[r, ib]
    x1 = _fmin(x1, _modulus(rr[2 * r, ib] - rr[2 * r, ia], rr[2 * r + 1, ib] - rr[2 * r + 1, ia])
               / h + 0.5 * x2 * h)
    return _fmin(x0, _fmin(max(ma, mb) + x2 * h * h / 8.0, 0.5 * (ma + mb + x1 * h))), x1, x2


@compiled(inline=True)
def _lower_modulus(rr, mm, r, ia, ib, x1, x2, h):
    """bounds.lower_modulus: a lower bound of |X| on the interval from X's values at the ends
    (the records' pair r, in columns ia and ib), never negative."""
    ar, ai, br, bi = rr[2 * r, ia], rr[2 * r + 1, ia], rr[2 * r, ib], rr[2 * r + 1, ib]
    first = 0.5 * (mm[r, ia] + mm[r, ib] - x1 * h)
    sr, si = br - ar, bi - ai
    t = -(ar * sr + ai * si) / (sr * sr + si * si)
    t = 0.0 if not t > 0.0 else (1.0 if t > 1.0 else t)  # 0 where the ends coincide (NaN)
    second = _modulus(ar + t * sr, ai + t * si) - x2 * h * h / 8.0
    return _fmax(_fmax(first, second), 0.0)


@compiled(inline=True)
def _term(ar, inv):
    """bounds.modal_bound's terms of one pole: residue modulus ``ar``, 1 / distance ``inv``."""
    if not ar > 0.0:
        return 0.0, 0.0, 0.0
    return ar * inv, ar * inv * inv, ar * (inv * inv + 2.0 * inv * inv * inv)


@compiled(inline=True)
def _arc(c, k, a, b, xar, xai, xbr, xbi):
    """1 / bounds.arc_distance of pole k of the design's constants ``c`` (its angle, radial
    distance and 1 - pole in c[4 k: 4 k + 4]) to the arc [a, b], z - 1 at its ends given."""
    phi, radial, gr, gi = c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]
    ends = min(_modulus(xar + gr, xai + gi), _modulus(xbr + gr, xbi + gi))
    return 1.0 / (radial if (phi >= a) & (phi <= b) else ends)


@compiled
def _constants(p):
    """Per design, what the bounds take from its poles and residues: per pole (the plant's
    three, the controller's lag) its angle, radial distance to the circle and 1 - pole; then
    |rho_k|, |sigma_k|, |b_x|, |G_vc's constant| and |its residue|."""
    c = np.empty(25)
    for k in range(4):
        gr, gi = (p[_P_GAP + 2 * k], p[_P_GAP + 2 * k + 1]) if k < 3 else (p[_P_OMP], 0.0)
        c[4 * k] = math.atan2(-gi, 1.0 - gr)
        c[4 * k + 1] = abs(math.hypot(1.0 - gr, gi) - 1.0)
        c[4 * k + 2], c[4 * k + 3] = gr, gi
    for k in range(3):
        c[16 + k] = math.hypot(p[_P_RHO + 2 * k], p[_P_RHO + 2 * k + 1])
        c[19 + k] = math.hypot(p[_P_SIGMA + 2 * k], p[_P_SIGMA + 2 * k + 1])
    c[22] = math.hypot(p[_P_BX], p[_P_BX + 1])
    c[23] = abs(p[_P_KV] * (1.0 + p[_P_GKI]))
    c[24] = abs(p[_P_KV] * p[_P_GKI] * (1.0 - p[_P_OMP]))
    return c


@compiled(inline=True)
def _plant_bounds(p, n, c, a, b, rr, mm, ia, ib):
    """Bounds of P_t, P_p and P_v on [a, b] (bounds.loop_bounds' first half): the modal
    plant, its integrator z = 1 (nearest at a) and the delay z^-n, tightened by the ends."""
    h = b - a
    xar, xai, xbr, xbi = rr[0, ia], rr[1, ia], rr[0, ib], rr[1, ib]
    i0, i1, i2 = (_arc(c, 0, a, b, xar, xai, xbr, xbi), _arc(c, 1, a, b, xar, xai, xbr, xbi),
                  _arc(c, 2, a, b, xar, xai, xbr, xbi))
    t0, t1, t2 = c[22], 0.0, 0.0
    s0, s1, s2 = 0.0, 0.0, 0.0
    for k in range(3):
        inv = i0 if k == 0 else (i1 if k == 1 else i2)
        u0, u1, u2 = _term(c[16 + k], inv)
        t0, t1, t2 = t0 + u0, t1 + u1, t2 + u2
        u0, u1, u2 = _term(c[19 + k], inv)
        s0, s1, s2 = s0 + u0, s1 + u1, s2 + u2
    d = 1.0 / mm[0, ia]
    t0, t1, t2 = _bmul(t0, t1, t2, d, d * d, d * d + 2.0 * d * d * d)
    t0, t1, t2 = _bmul(t0, t1, t2, 1.0, n, n * n)
    s0, s1, s2 = _bmul(s0, s1, s2, 1.0, n, n * n)
    m0, m1, m2 = t0 + s0, t1 + s1, t2 + s2
    pos, vel = p[_P_POS] > 0.5, p[_P_VEL] > 0.5
    q0, q1, q2 = _tighten(m0 if pos else t0, m1 if pos else t1, m2 if pos else t2,
                          rr, mm, 2, ia, ib, h)
    w0, w1, w2 = _tighten(m0 if vel else t0, m1 if vel else t1, m2 if vel else t2,
                          rr, mm, 3, ia, ib, h)
    t0, t1, t2 = _tighten(t0, t1, t2, rr, mm, 1, ia, ib, h)
    return t0, t1, t2, q0, q1, q2, w0, w1, w2


@compiled
def _bounds(p, n, c, a, b, rr, mm, ia, ib, out, jo):
    """bounds.loop_bounds of one interval [a, b] from the factors alone (its ends' records in
    columns ia and ib) into column jo of out (_N_B, .): L, G_sat, N_o, D_o, N_c, 1 + L."""
    h = b - a
    t0, t1, t2, q0, q1, q2, w0, w1, w2 = _plant_bounds(p, n, c, a, b, rr, mm, ia, ib)
    u0, u1, u2 = _term(c[24], _arc(c, 3, a, b, rr[0, ia], rr[1, ia], rr[0, ib], rr[1, ib]))
    g0, g1, g2 = c[23] + u0, u1, u2  # G_vc's lag
    it = 1.0 / p[_P_T]
    e0, e1, e2 = mm[_X, ib] * it, it, it  # D = (z - 1) / (T z): |z - 1| = 2 sin(theta / 2)
    kp, kf = abs(p[_P_KP]), abs(p[_P_KF])
    x0, x1, x2 = _bmul(e0, e1, e2, w0, w1, w2)
    x0, x1, x2 = _bmul(g0, g1, g2, kp * q0 + x0, kp * q1 + x1, kp * q2 + x2)
    l0, l1, l2 = _tighten(x0, x1, x2, rr, mm, _L, ia, ib, h)
    out[0, jo], out[1, jo], out[2, jo] = l0, l1, l2
    x0, x1, x2 = _bmul(g0, g1, g2, kp + kf * e0, kf * e1, kf * e2)
    f0, f1, f2 = _tighten(x0, x1, x2, rr, mm, _FWD, ia, ib, h)
    o0, o1, o2 = _tighten(1.0 + l0, l1, l2, rr, mm, _OPL, ia, ib, h)
    x0 = 1.0 / _lower_modulus(rr, mm, _OPL, ia, ib, o1, o2, h)  # inf where it is 0
    x0, x1, x2 = _bmul(f0, f1, f2, x0, o1 * x0 * x0, o2 * x0 * x0 + 2.0 * o1 * o1 * x0 ** 3)
    out[3, jo], out[4, jo], out[5, jo] = _tighten(x0, x1, x2, rr, mm, _SAT, ia, ib, h)
    x0, x1, x2 = _bmul(f0, f1, f2, q0, q1, q2)
    out[6, jo], out[7, jo], out[8, jo] = _tighten(x0, x1, x2, rr, mm, _NGO, ia, ib, h)
    y0, y1, y2 = _bmul(e0, e1, e2, w0, w1, w2)
    x0, x1, x2 = _bmul(kf * e0, kf * e1, kf * e2, q0, q1, q2)
    y0, y1, y2 = _bmul(g0, g1, g2, y0 + x0, y1 + x1, y2 + x2)
    out[9, jo], out[10, jo], out[11, jo] = _tighten(1.0 + y0, y1, y2, rr, mm, _DEN, ia, ib, h)
    x0, x1, x2 = _bmul(f0, f1, f2, t0, t1, t2)
    out[12, jo], out[13, jo], out[14, jo] = _tighten(x0, x1, x2, rr, mm, _NGC, ia, ib, h)
    out[15, jo], out[16, jo], out[17, jo] = o0, o1, o2


@compiled
def _grid_bounds(p, delay, c, th, rr, mm, bnd):
    """The bounds of every grid interval (one loop, vectorised)."""
    n = float(delay)
    for j in range(th.size - 1):
        _bounds(p, n, c, th[j], th[j + 1], rr, mm, j, j + 1, bnd, j)


@compiled(inline=True)
def _copy_column(src, i, dst, k):
    for r in range(src.shape[0]):
        dst[r, k] = src[r, i]


@compiled(inline=True)
def _record_at(p, delay, th, rr, mm, j):
    """The record of th into column j (libm's trigonometry, as the refinements)."""
    xr, xi, dr, di = _trig(th, delay)
    _record(p, xr, xi, dr, di, rr, mm, j)
