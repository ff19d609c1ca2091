"""The certified search on polynomial roots in w: every crossing of L and G_o, the bandwidth's
and the two extrema of one design, each proved from the loop's polynomials
(:mod:`.polynomials`) by Descartes' rule on Bernstein coefficients (:mod:`.bernstein`); the
drivers over the designs.

* Crossings: the roots of |N|^2 - |D|^2 (gain) and Im(N conj D) / v (phase) of L = N / D and
  G_o, each isolated alone in an interval and refined there; the margins from the responses
  at them (Eq. 13), evaluated from the same polynomials.
* The bandwidth (Eqs. 15-16): the first root of |N_c|^2 - |M|^2 / 2, every interval before it
  proved free of one.
* The modulus margin min |1 + L| = min |M| / |DL| and the peak command gain max |G_sat| = max
  |N_sat| / |M| (Eq. 28b) as the least value of a ratio P / Q of polynomials in u, by branch
  and bound on their Bernstein coefficients (:func:`minimum_of`), from a seed (the ratio at
  a few frequencies, the crossings and pi): to 1e-9 relative of the least value (5e-10 on the modulus), every
  interval proved to hold nothing smaller.

A design is certified when no interval was left unresolved. Its closed-loop poles (stability,
the pole radius, Eq. 12) stay the eigenvalues of the closed-loop matrix.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/model.md, "The guarantee").
"""

from __future__ import annotations

import math

import numpy as np

from ._compiled import compiled
from ._layout import _GAIN_L, _N_OUT, _O_CERTIFIED
from .bernstein import (
    _DEPTH,
    X_END,
    X_END_PHASE,
    X_MIN,
    _tiny,
    binomial,
    changes,
    halves,
    root_in,
    split,
    split_point,
    strip,
    theta_of,
    v_of,
)
from .grid_search import _bandwidth_and_circle, _loop_matrix, _margins, _params, _stability
from .polynomials import (
    _UP,
    UNIT,
    cross,
    difference,
    even_odd,
    loop_polynomials,
    modulus_squared,
    ratio_at,
)

__all__ = ["frequency_metrics", "isolated_roots", "minimum_of", "polish", "roots_of"]

_prange = range  # numba.prange once compiled (_compiled.build)

#: the extrema are certified to this (relative, of the squared modulus; half of it on the
#: modulus itself): no value below
#: best (1 - _FLAT) anywhere in the band
_FLAT = 1e-9
#: the splits one search may make, at most: past them it stops, unresolved (a polynomial whose
#: signs its radii leave open over a wide band would otherwise split without end)
_BUDGET = 2000
#: the seeds of the extrema: theta at these fractions of pi, besides the crossings and pi
_SEEDS = (1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9)


@compiled
def _push(sb, sr, sx, top, b, rb, xa, xb, depth):
    """An interval onto the search's stack: its coefficients, radii and (xa, xb, depth)."""
    sb[top, :b.size] = b
    sr[top, :b.size] = rb
    sx[top, 0], sx[top, 1], sx[top, 2] = xa, xb, depth
    return top + 1


@compiled
def _children(sb, sr, sx, top, b, rb, xa, xb, depth, s, half):
    """The interval's two parts at s onto the stack, the one of lower theta last (taken
    first): theta grows with x on the lower half and falls on the upper."""
    d = b.size
    left, rl, right, rr = np.empty(d), np.empty(d), np.empty(d), np.empty(d)
    split(b, rb, s, left, rl, right, rr)
    xm = xa + s * (xb - xa)
    if half == 0:
        top = _push(sb, sr, sx, top, right, rr, xm, xb, depth + 1)
        return _push(sb, sr, sx, top, left, rl, xa, xm, depth + 1)
    top = _push(sb, sr, sx, top, left, rl, xa, xm, depth + 1)
    return _push(sb, sr, sx, top, right, rr, xm, xb, depth + 1)


@compiled(inline=True)
def _outside(half, xb, x_end=X_END):
    """An interval wholly below the band (theta < THETA_MIN) or at the Nyquist end (the
    upper half's x below ``x_end``)."""
    return (half == 0 and xb <= X_MIN) or (half == 1 and xb <= x_end)


@compiled
def isolated_roots(c, rc, first_only, x_end=X_END):
    """Every root of the polynomial c in u (radii rc) in the band, ascending in theta, each
    isolated alone in an interval and refined there on c: (thetas, the isolating intervals'
    lower and upper theta, count, unresolved intervals). ``first_only`` stops at the first
    root (an unresolved interval before it counts, none after); ``x_end`` where the Nyquist
    end starts (X_END, or X_END_PHASE for a phase function)."""
    c, rc = strip(c, rc)
    size = max(c.size, 1)
    out, lo, hi = np.empty(size), np.empty(size), np.empty(size)
    if c.size <= 1:  # a constant: no root where its sign is decided
        return out, lo, hi, 0, (0 if c.size == 1 and abs(c[0]) > rc[0] else 1)
    hb, hr = halves(c, rc)
    n = c.size
    sb, sr, sx = np.empty((_DEPTH + 3, n)), np.empty((_DEPTH + 3, n)), np.empty((_DEPTH + 3, 3))
    count, misses, used = 0, 0, 0
    for half in range(2):
        top = _push(sb, sr, sx, 0, hb[half], hr[half], 0.0, 0.5, 0.0)
        while top > 0:
            top -= 1
            b, rb = sb[top].copy(), sr[top].copy()
            xa, xb, depth = sx[top, 0], sx[top, 1], sx[top, 2]
            if _outside(half, xb, x_end):
                continue
            v = changes(b, rb)
            if v == 0:
                continue
            if v == 1:
                x = xa + root_in(b, rb) * (xb - xa)
                if (half == 0 and x < X_MIN) or (half == 1 and x < x_end):
                    continue
                out[count] = theta_of(half, x)
                ta, tb = theta_of(half, max(xa, X_MIN if half == 0 else x_end)), theta_of(half, xb)
                lo[count], hi[count] = min(ta, tb), max(ta, tb)
                count += 1
                if first_only:
                    return out, lo, hi, count, misses
                continue
            if _tiny(xa, xb, depth) or used >= _BUDGET:
                misses += 1
                if first_only or used >= _BUDGET:
                    return out, lo, hi, count, misses
                continue
            used += 1
            top = _children(sb, sr, sx, top, b, rb, xa, xb, depth, split_point(b, rb), half)
    return out, lo, hi, count, misses


@compiled
def roots_of(c, rc, first_only, x_end=X_END):
    """Every root of c in the band, as :func:`isolated_roots` finds them: (thetas, count,
    unresolved intervals)."""
    out, _, _, count, misses = isolated_roots(c, rc, first_only, x_end)
    return out, count, misses


#: what :func:`_residual` measures of num / den at a crossing: its squared modulus less 1
#: (a gain crossing), its imaginary part (a phase crossing), its squared modulus less 1/2
#: (the bandwidth's, Eq. 16)
_GAIN, _PHASE, _HALF = 0, 1, 2


@compiled
def _residual(kind, num, den, theta):
    """The searched function of a crossing, from the response num / den at theta itself
    (:data:`_GAIN`, :data:`_PHASE`, :data:`_HALF`): the same roots as the polynomial whose
    roots were isolated, evaluated without expanding |num|^2 - |den|^2, whose cancellation
    caps a root's digits at the polynomial's rounding radius."""
    h = ratio_at(num, den, math.tan(0.5 * theta))
    if kind == _PHASE:
        return h.imag
    return h.real * h.real + h.imag * h.imag - (1.0 if kind == _GAIN else 0.5)


@compiled
def polish(kind, num, den, theta, lo, hi):
    """A root isolated in [lo, hi] (theta its estimate) refined on the response itself
    (:func:`_residual`): the Illinois method inside the isolating interval, from a bracket
    of 1e-7 relative about the estimate where the residual's signs make one. The root stays
    the interval's one root; where the residual's signs at the interval's ends do not differ
    (rounding at a band's end), the estimate is kept."""
    fa, fb = _residual(kind, num, den, lo), _residual(kind, num, den, hi)
    if not fa * fb < 0.0:
        return theta
    a, b = lo, hi
    for step in (1e-7, 1e-5):  # a narrow bracket about the estimate, where one holds
        ta, tb = max(lo, theta * (1.0 - step)), min(hi, theta * (1.0 + step))
        ga, gb = _residual(kind, num, den, ta), _residual(kind, num, den, tb)
        if ga * fa > 0.0 and gb * fb > 0.0:
            a, fa, b, fb = ta, ga, tb, gb
            break
    side = 0
    for _ in range(80):
        if b - a <= 4.0 * UNIT * b:
            break
        t = (a * fb - b * fa) / (fb - fa)
        if not a < t < b:
            t = 0.5 * (a + b)
        f = _residual(kind, num, den, t)
        if f == 0.0:
            return t
        if (f > 0.0) == (fa > 0.0):
            a, fa = t, f
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = t, f
            if side == 1:
                fa *= 0.5
            side = 1
    return 0.5 * (a + b)


@compiled
def _abs2_ratio(num, den, v):
    """|num(jv) / den(jv)|^2."""
    h = ratio_at(num, den, v)
    return h.real * h.real + h.imag * h.imag


@compiled
def _lower_bound(b, rb, e, re_):
    """A lower bound of P / Q on an interval from their Bernstein coefficients (the convex
    hull: P >= min_k P_k, Q <= max_k Q_k there), each widened by its radius; inf where Q is
    certainly 0 and 0 where P's bound is not positive (none then)."""
    lo, hi = np.inf, 0.0
    for k in range(b.size):
        lo = min(lo, b[k] - rb[k])
        hi = max(hi, e[k] + re_[k])
    if not lo > 0.0:
        return 0.0
    return np.inf if hi <= 0.0 else lo / hi * (1.0 - 4.0 * UNIT)


@compiled
def _above(b, rb, e, re_, level):
    """Whether P - level Q > 0 on the interval for certain: every Bernstein coefficient of the
    difference decided positive. Unlike :func:`_lower_bound`, whose bound closes on the
    ratio's least value as the width, this one closes as its square."""
    for k in range(b.size):
        x, y = b[k], level * e[k]
        if not x - y > (rb[k] + level * re_[k] + 3.0 * UNIT * (abs(x) + abs(y))) * _UP:
            return False
    return True


@compiled
def _product(f, rf, g, rg, out, rout):
    """The Bernstein coefficients of f g on their interval (degrees m, n -> m + n):
    sum_(i+j=k) C(m, i) C(n, j) / C(m + n, k) f_i g_j, with radii (the weights rounded too)."""
    m, n = f.size - 1, g.size - 1
    for k in range(m + n + 1):
        out[k], rout[k] = 0.0, 0.0
    mag = np.zeros(m + n + 1)
    for i in range(m + 1):
        for j in range(n + 1):
            w = binomial(m, i) * binomial(n, j) / binomial(m + n, i + j)
            x = w * f[i] * g[j]
            out[i + j] += x
            mag[i + j] += abs(x)
            rout[i + j] += w * (abs(f[i]) * rg[j] + rf[i] * abs(g[j]) + rf[i] * rg[j])
    for k in range(m + n + 1):
        rout[k] = (rout[k] + (m + n + 4) * UNIT * mag[k]) * _UP


@compiled
def _times_linear(f, rf, c0, c1):
    """f times the linear polynomial of end values c0, c1 on the interval: t or 1 - t at the
    interval's ends as stored (a midpoint rounded, 1 - x rounded: 2 u of each)."""
    r = 2.0 * UNIT * max(abs(c0), abs(c1))
    g, rg = np.array([c0, c1]), np.array([r, r])
    out, rout = np.empty(f.size + 1), np.empty(f.size + 1)
    _product(f, rf, g, rg, out, rout)
    return out, rout


@compiled
def _local_square(e, re_, o, ro, d, half, xa, xb):
    """The Bernstein coefficients, of degree d, of (1 - t)^d |P(jv)|^2 = (1 - t)^d (E^2 + u
    O^2) on the interval [xa, xb] of a half, from those of E and O there (e, o: (1 - t)^m E
    and (1 - t)^m' O): E_B^2 (1 - t)^(d - 2m) + t (1 - t)^(d - 1 - 2m') O_B^2. Formed on the
    interval itself, a square's rounding is relative to E and O there, not to the whole
    band's coefficients: near a lightly damped pole, where |P| is small, the expanded square
    would lose twice the digits (docs/model.md, "The guarantee")."""
    one_a, one_b = 1.0 - xa, 1.0 - xb
    # t and 1 - t on the interval: t = x below pi/2, 1 - x above
    t0, t1, s0, s1 = (xa, xb, one_a, one_b) if half == 0 else (one_a, one_b, xa, xb)
    sq, rsq = np.empty(2 * e.size - 1), np.empty(2 * e.size - 1)
    _product(e, re_, e, re_, sq, rsq)
    for _ in range(d - (2 * e.size - 2)):
        sq, rsq = _times_linear(sq, rsq, s0, s1)
    so, rso = np.empty(2 * o.size - 1), np.empty(2 * o.size - 1)
    _product(o, ro, o, ro, so, rso)
    so, rso = _times_linear(so, rso, t0, t1)
    for _ in range(d - (2 * o.size - 1)):
        so, rso = _times_linear(so, rso, s0, s1)
    out, rout = np.empty(d + 1), np.empty(d + 1)
    for k in range(d + 1):
        out[k] = sq[k] + so[k]
        rout[k] = (rsq[k] + rso[k] + UNIT * abs(out[k])) * _UP
    return out, rout


@compiled
def minimum_of(num, rnum, den, rden, best):
    """The least value of |num / den|^2 over the band, certified to _FLAT: (value, unresolved
    intervals). ``best`` a value it takes (a seed). A branch and bound on the Bernstein
    coefficients of P = |num|^2 and Q = |den|^2, formed on each interval from those of the
    even and odd parts of num and den there (:func:`_local_square`): an interval whose lower
    bound (:func:`_lower_bound`, or P - level Q > 0, :func:`_above`) is within _FLAT of the
    best value found holds nothing smaller; the others are split, the ratio taken at each
    split point (a value it takes). The second bound closes as the square of the width, so
    that a minimum is closed in a few dozen splits; an interval too narrow to split, or past
    the budget, is unresolved."""
    ne, rne, no_, rno = even_odd(num, rnum)
    de, rde, do_, rdo = even_odd(den, rden)
    d = max(2 * ne.size - 2, 2 * no_.size - 1, 2 * de.size - 2, 2 * do_.size - 1)
    parts = (halves(ne, rne), halves(no_, rno), halves(de, rde), halves(do_, rdo))
    sizes = (ne.size, no_.size, de.size, do_.size)
    width = max(sizes)
    misses, used = 0, 0
    stack = np.zeros((_DEPTH + 3, 4, 2, width))  # per interval: 4 parts, coefficients, radii
    sx = np.empty((_DEPTH + 3, 3))
    lo, rlo, hi, rhi = np.empty(width), np.empty(width), np.empty(width), np.empty(width)
    for half in range(2):
        for j in range(4):
            stack[0, j, 0, :sizes[j]] = parts[j][0][half]
            stack[0, j, 1, :sizes[j]] = parts[j][1][half]
        sx[0, 0], sx[0, 1], sx[0, 2] = 0.0, 0.5, 0.0
        top = 1
        while top > 0:
            top -= 1
            xa, xb, depth = sx[top, 0], sx[top, 1], sx[top, 2]
            if _outside(half, xb):
                continue
            cur = stack[top].copy()
            b, rb = _local_square(cur[0, 0, :sizes[0]], cur[0, 1, :sizes[0]],
                                  cur[1, 0, :sizes[1]], cur[1, 1, :sizes[1]], d, half, xa, xb)
            e, re_ = _local_square(cur[2, 0, :sizes[2]], cur[2, 1, :sizes[2]],
                                   cur[3, 0, :sizes[3]], cur[3, 1, :sizes[3]], d, half, xa, xb)
            level = best * (1.0 - _FLAT)
            if _lower_bound(b, rb, e, re_) >= level or _above(b, rb, e, re_, level):
                continue
            if used >= _BUDGET or _tiny(xa, xb, depth):
                misses += 1
                if used >= _BUDGET:
                    return best, misses
                continue
            used += 1
            xm = 0.5 * (xa + xb)
            if not ((half == 0 and xm < X_MIN) or (half == 1 and xm < X_END)):
                best = min(best, _abs2_ratio(num, den, v_of(half, xm)))
            for j in range(4):  # the right part into slot top + 1, the left into top
                k = sizes[j]
                split(cur[j, 0, :k], cur[j, 1, :k], 0.5, lo[:k], rlo[:k], hi[:k], rhi[:k])
                stack[top, j, 0, :k], stack[top, j, 1, :k] = lo[:k], rlo[:k]
                stack[top + 1, j, 0, :k], stack[top + 1, j, 1, :k] = hi[:k], rhi[:k]
            sx[top, 0], sx[top, 1], sx[top, 2] = xa, xm, depth + 1
            sx[top + 1, 0], sx[top + 1, 1], sx[top + 1, 2] = xm, xb, depth + 1
            top += 2
    return best, misses


@compiled
def _crossing_roots(num, rnum, den, rden, nl, rnl, dl, rdl):
    """The gain crossings (|num|^2 - |den|^2: num / den the response without its all-pass
    delay) and the phase crossings (Im(nl conj dl) / v: the full response) of one response,
    each polished on the response (:func:`polish`): (gain thetas, count, phase thetas, count,
    unresolved)."""
    a, ra = modulus_squared(num, rnum)
    b, rb = modulus_squared(den, rden)
    gain, rgain = difference(a, ra, 1.0, b, rb)
    groots, glo, ghi, ng, mg = isolated_roots(gain, rgain, False)
    for k in range(ng):
        groots[k] = polish(_GAIN, num, den, groots[k], glo[k], ghi[k])
    im, rim, _, _ = cross(nl, rnl, dl, rdl)
    proots, plo, phi, np_, mp = isolated_roots(im, rim, False, X_END_PHASE)
    for k in range(np_):
        proots[k] = polish(_PHASE, nl, dl, proots[k], plo[k], phi[k])
    return groots, ng, proots, np_, mg + mp


@compiled
def _margins_of(kind, num, den, groots, ng, proots, np_, t_row, out, o):
    """Eq. 13's margins of the response num / den from its crossings into out[o:o + 6]
    (grid_search._margins, the responses taken from the polynomials, the Nyquist end's
    among them)."""
    nb = ng + np_
    kinds, roots = np.empty(nb, np.int64), np.empty(nb)
    at_root = np.empty(nb, np.complex128)
    for k in range(nb):
        th = groots[k] if k < ng else proots[k - ng]
        kinds[k] = kind if k < ng else kind + 1
        roots[k] = th
        at_root[k] = ratio_at(num, den, math.tan(0.5 * th))
    end = ratio_at(num, den, np.inf)
    _margins(kind, kinds, roots, at_root, nb, np.array([end.real]), np.array([end.imag]),
             np.array([math.pi]), t_row, out, o)


@compiled
def frequency_metrics(p, omr, delay, hn, rhn, hd, rhd, out):
    """Every frequency-domain metric of one stable design (its parameters ``p``, the
    per-pole 1 - |lambda|^2 ``omr``, the drive hn / hd) into ``out`` (OUTPUTS' order) with
    ``certified``; the closed-loop poles are the caller's."""
    ((n0, rn0), (d0, rd0), (nl, rnl), (dl, rdl), (m, rm), (nc, rnc), (ns, rns), (no, rno),
     (do, rdo)) = loop_polynomials(p, omr, delay, hn, rhn, hd, rhd)
    gl, ngl, pl, npl, misses = _crossing_roots(n0, rn0, d0, rd0, nl, rnl, dl, rdl)
    go, ngo, po, npo, more = _crossing_roots(no, rno, do, rdo, no, rno, do, rdo)
    misses += more
    _margins_of(_GAIN_L, nl, dl, gl, ngl, pl, npl, p, out, 0)
    _margins_of(_GAIN_L, no, do, go, ngo, po, npo, p, out, 6)
    a, ra = modulus_squared(nc, rnc)
    b, rb = modulus_squared(m, rm)
    bw_c, rbw_c = difference(a, ra, 0.5, b, rb)
    bws, blo, bhi, nbw, more = isolated_roots(bw_c, rbw_c, True)
    misses += more
    bw = polish(_HALF, nc, m, bws[0], blo[0], bhi[0]) if nbw else np.nan
    # the extrema, seeded at pi, the crossings and a few fractions of pi
    mod = _abs2_ratio(m, dl, np.inf)
    peak = _abs2_ratio(m, ns, np.inf)
    for k in range(len(_SEEDS) + ngl + 1):
        th = (_SEEDS[k] * math.pi if k < len(_SEEDS) else
              (gl[k - len(_SEEDS)] if k < len(_SEEDS) + ngl else bw))
        if th == th:
            v = math.tan(0.5 * th)
            mod, peak = min(mod, _abs2_ratio(m, dl, v)), min(peak, _abs2_ratio(m, ns, v))
    mod, more = minimum_of(m, rm, dl, rdl, mod)
    misses += more
    peak, more = minimum_of(m, rm, ns, rns, peak)
    misses += more
    out[12], out[13] = math.sqrt(mod), 1.0 / math.sqrt(peak)
    _bandwidth_and_circle(p, delay, bw, out)
    out[_O_CERTIFIED] = 1.0 if misses == 0 else 0.0


@compiled
def _design_polynomial(zoh, q, omr, delay, hn, rhn, hd, rhd, out):
    """Every closed-loop metric of one design (its table row ``q``) into ``out``: Eq. 12 from
    the closed-loop matrix, the rest by :func:`frequency_metrics` where it is stable."""
    p = _params(q)
    _stability(_loop_matrix(zoh, p, delay, False), out)
    if out[_N_OUT - 1] > 0.5:
        frequency_metrics(p, omr, delay, hn, rhn, hd, rhd, out)


@compiled(parallel=True)
def _all_polynomial(zoh, q, omr, delay, hn, rhn, hd, rhd, out):
    """Every design, over the cores."""
    for i in _prange(q.shape[0]):
        _design_polynomial(zoh[i], q[i], omr[i], delay, hn, rhn, hd, rhd, out[i])


@compiled
def _each_polynomial(zoh, q, omr, delay, hn, rhn, hd, rhd, out):
    """Every design, on this thread."""
    for i in range(q.shape[0]):
        _design_polynomial(zoh[i], q[i], omr[i], delay, hn, rhn, hd, rhd, out[i])
