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

from ..._compiled import compiled
from ..frequency_grid import THETA_MIN
from ._layout import GAIN_L, N_OUT, O_CERTIFIED, O_CIRCLE, P_FEED, P_RADIUS, P_T
from .bernstein import (
    DEPTH,
    X_END,
    X_END_PHASE,
    X_MIN,
    binomial,
    changes,
    halves,
    root_in,
    split,
    split_point,
    split_with,
    strip,
    theta_of,
    tiny,
    v_of,
    x_of,
)
from .closed_loop import bandwidth_and_circle, loop_matrix, params, stability
from .eigen import eigvals
from .grid_search import margins
from .polynomials import (
    UNIT,
    UP,
    cross,
    degree_of,
    difference,
    even_odd,
    loop_polynomials,
    modulus_squared,
    ratio_at,
)

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["BUDGET", "FLAT", "GAIN", "GOLDEN", "GOLDEN_STEP", "HALF", "PHASE", "SEEDS", "above",
           "abs2_ratio", "adjacent", "all_drive", "all_polynomial", "basin_at_split",
           "characteristic_stability", "children", "crossing_roots", "design_drive",
           "design_polynomial", "each_drive", "each_polynomial", "end_sign", "frequency_metrics",
           "golden", "interval_squares", "isolated_roots", "linear_power", "local_square",
           "lower_bound", "margins_of", "minimum_of", "outside", "polish", "polished_roots",
           "polynomial_circle", "product", "push", "reduced", "residual", "roots_of", "seeded",
           "settled", "split_fraction", "split_interval", "start_half"]

_prange = range  # numba.prange once compiled (_compiled.build)

#: the extrema are certified to this (relative, of the squared modulus; half of it on the
#: modulus itself): no value below
#: best (1 - FLAT) anywhere in the band
FLAT = 1e-9
#: the splits one search may make, at most: past them it stops, unresolved (a polynomial whose
#: signs its radii leave open over a wide band would otherwise split without end)
BUDGET = 2000
#: golden-section steps for a basin's least value (the bracket 0.618^40 = 4e-9 of its width:
#: the value to rounding, its error second order in the point's)
GOLDEN = 40
#: the same for a basin found while the search goes on (its point chooses where to split;
#: the bracket 0.618^30 = 5e-7 of the interval's width, the value's error second order)
GOLDEN_STEP = 30
#: the seeds of the extrema: theta at these fractions of pi, besides the crossings and pi
SEEDS = (1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9)


@compiled
def push(sb, sr, sx, top, b, rb, xa, xb, depth):
    """An interval onto the search's stack: its coefficients, radii and (xa, xb, depth)."""
    sb[top, :b.size] = b
    sr[top, :b.size] = rb
    sx[top, 0], sx[top, 1], sx[top, 2] = xa, xb, depth
    return top + 1


@compiled
def children(sb, sr, sx, top, xa, xb, depth, s, half):
    """The interval in slot ``top`` (its coefficients sb[top], radii sr[top]) replaced by its
    two parts at s, in slots top and top + 1, the one of lower theta in top + 1 (taken
    first): theta grows with x on the lower half and falls on the upper. :func:`split` reads
    its input before it writes, so that a part may take its parent's slot."""
    xm = xa + s * (xb - xa)
    lower, upper = (top + 1, top) if half == 0 else (top, top + 1)
    split(sb[top], sr[top], s, sb[lower], sr[lower], sb[upper], sr[upper])
    sx[lower, 0], sx[lower, 1], sx[lower, 2] = xa, xm, depth + 1
    sx[upper, 0], sx[upper, 1], sx[upper, 2] = xm, xb, depth + 1
    return top + 2


@compiled(inline=True)
def outside(half, xb, x_end=X_END):
    """An interval wholly below the band (theta < THETA_MIN) or at the Nyquist end (the
    upper half's x below ``x_end``)."""
    return (half == 0 and xb <= X_MIN) or (half == 1 and xb <= x_end)


@compiled
def isolated_roots(c, rc, first_only, x_end=X_END, estimate=True):
    """Every root of the polynomial c in u (radii rc) in the band, ascending in theta, each
    isolated alone in an interval: (thetas, the isolating intervals' lower and upper theta,
    count, unresolved intervals). ``first_only`` stops at the first root (an unresolved
    interval before it counts, none after); ``x_end`` where the Nyquist end starts (X_END, or
    X_END_PHASE for a phase function); ``estimate``: each root refined on c
    (:func:`root_in`), else NaN (a caller that refines on the response, :func:`polish`)."""
    c, rc = strip(c, rc)
    size = max(c.size, 1)
    out, lo, hi = np.empty(size), np.empty(size), np.empty(size)
    if c.size <= 1:  # a constant: no root where its sign is decided
        return out, lo, hi, 0, (0 if c.size == 1 and abs(c[0]) > rc[0] else 1)
    hb, hr = halves(c, rc)
    n = c.size
    sb, sr, sx = np.empty((DEPTH + 3, n)), np.empty((DEPTH + 3, n)), np.empty((DEPTH + 3, 3))
    count, misses, used = 0, 0, 0
    # intervals too narrow to split whose signs stay open (a root within its rounding radius
    # of where two intervals meet, as a notch centred at a quarter of the sampling frequency
    # puts one at pi/2, where the halves meet) come in a run, ascending in theta: the run is
    # kept whole and settled by the signs of c beyond its ends (:func:`settled`)
    run = np.full(3, np.nan)
    before = 0.0  # the sign of c where the last interval taken ends (0: open)
    for half in range(2):
        top = push(sb, sr, sx, 0, hb[half], hr[half], 0.0, 0.5, 0.0)
        while top > 0:
            top -= 1
            b, rb = sb[top], sr[top]
            xa, xb, depth = sx[top, 0], sx[top, 1], sx[top, 2]
            ta, tb = theta_of(half, xa), theta_of(half, xb)
            ta, tb = min(ta, tb), max(ta, tb)
            if outside(half, xb, x_end):
                continue
            v = changes(b, rb)
            near, far = (0, b.size - 1) if half == 0 else (b.size - 1, 0)
            decided = v == 0 or v == 1  # changes() is -1 where a sign is open
            if run[0] == run[0] and (decided or not adjacent(run[1], ta)):
                after = end_sign(b, rb, near) if decided and adjacent(run[1], ta) else 0.0
                count, misses = settled(run, out, lo, hi, count, misses, after)
                if first_only and (count or misses):
                    return out, lo, hi, min(count, 1), misses
            if v == 0:
                before = end_sign(b, rb, far)
                continue
            if v == 1:
                before = end_sign(b, rb, far)
                start = max(xa, X_MIN if half == 0 else x_end)
                if estimate:
                    x = xa + root_in(b, rb) * (xb - xa)
                    if x < start:
                        continue
                    out[count] = theta_of(half, x)
                else:
                    out[count] = np.nan
                t0, t1 = theta_of(half, start), theta_of(half, xb)
                lo[count], hi[count] = min(t0, t1), max(t0, t1)
                count += 1
                if first_only:
                    return out, lo, hi, count, misses
                continue
            if tiny(xa, xb, depth):
                if run[0] == run[0]:
                    run[1] = tb
                else:
                    run[0], run[1], run[2] = ta, tb, before
                continue
            if used >= BUDGET:
                return out, lo, hi, count, misses + 1
            used += 1
            top = children(sb, sr, sx, top, xa, xb, depth, split_point(b, rb), half)
    if run[0] == run[0]:
        count, misses = settled(run, out, lo, hi, count, misses, 0.0)
    if first_only:
        count = min(count, 1)
    return out, lo, hi, count, misses


@compiled(inline=True)
def end_sign(b, rb, k):
    """The sign of an interval's polynomial at the end of Bernstein coefficient k (its
    value there), 0 where its radius leaves it open."""
    return (1.0 if b[k] > 0.0 else -1.0) if abs(b[k]) > rb[k] else 0.0


@compiled(inline=True)
def adjacent(end, theta):
    """Whether an interval starting at ``theta`` continues a run that ends at ``end`` (to a
    few ulps: the halves' x map to theta through different sums)."""
    return abs(theta - end) <= 8.0 * UNIT * max(theta, 1.0)


@compiled
def settled(run, out, lo, hi, count, misses, after):
    """A run of intervals too narrow to split (theta from run[0] to run[1], run[2] the sign
    of c just before it; emptied): one root where the signs of c either side of it (the
    neighbouring intervals' decided ends; ``after`` the one beyond it) are decided and
    differ, an odd number of roots within some 1e-13 of each other, whose crossings are one
    to that (estimate: its middle); else an unresolved interval (an even number: a
    tangency). (count, misses)."""
    ta, tb, before = run[0], run[1], run[2]
    run[0] = run[1] = run[2] = np.nan
    if not before * after < 0.0:
        return count, misses + 1
    out[count], lo[count], hi[count] = 0.5 * (ta + tb), ta, tb
    return count + 1, misses


@compiled
def roots_of(c, rc, first_only, x_end=X_END):
    """Every root of c in the band, as :func:`isolated_roots` finds them: (thetas, count,
    unresolved intervals)."""
    out, _, _, count, misses = isolated_roots(c, rc, first_only, x_end)
    return out, count, misses


#: what :func:`residual` measures of num / den at a crossing: its squared modulus less 1
#: (a gain crossing), its imaginary part (a phase crossing), its squared modulus less 1/2
#: (the bandwidth's, Eq. 16)
GAIN, PHASE, HALF = 0, 1, 2


@compiled
def residual(kind, num, den, theta):
    """The searched function of a crossing, from the response num / den at theta itself
    (:data:`GAIN`, :data:`PHASE`, :data:`HALF`): the same roots as the polynomial whose
    roots were isolated, evaluated without expanding |num|^2 - |den|^2, whose cancellation
    caps a root's digits at the polynomial's rounding radius."""
    h = ratio_at(num, den, math.tan(0.5 * theta))
    if kind == PHASE:
        return h.imag
    return h.real * h.real + h.imag * h.imag - (1.0 if kind == GAIN else 0.5)


@compiled
def polish(kind, num, den, theta, lo, hi):
    """A root isolated in [lo, hi] (theta its estimate, or NaN) refined on the response
    itself (:func:`residual`): the Illinois method inside the isolating interval, from a
    bracket of 1e-7 relative about the estimate where the residual's signs make one (else
    from the interval, halved in log theta while it spans decades). The
    root stays the interval's one root. Where the residual's signs at the interval's ends do
    not differ (rounding at a band's end), the estimate is returned as it is (NaN if none)."""
    fa, fb = residual(kind, num, den, lo), residual(kind, num, den, hi)
    if not fa * fb < 0.0:
        return theta
    a, b = lo, hi
    if theta == theta:  # a narrow bracket about the estimate, where one holds
        for step in (1e-7, 1e-5):
            ta, tb = max(lo, theta * (1.0 - step)), min(hi, theta * (1.0 + step))
            ga, gb = residual(kind, num, den, ta), residual(kind, num, den, tb)
            if ga * fa > 0.0 and gb * fb > 0.0:
                a, fa, b, fb = ta, ga, tb, gb
                break
    # a bracket over decades (theta, or pi - theta on the upper half) is first halved in
    # its logarithm, where a secant through its ends would creep
    upper = a >= 0.5 * math.pi
    for _ in range(64):
        ga, gb = (math.pi - b, math.pi - a) if upper else (a, b)
        if not (ga > 0.0 and gb > 4.0 * ga):
            break
        t = math.sqrt(ga * gb)
        t = math.pi - t if upper else t
        f = residual(kind, num, den, t)
        if f == 0.0:
            return t
        if (f > 0.0) == (fa > 0.0):
            a, fa = t, f
        else:
            b, fb = t, f
    side = 0
    for _ in range(100):
        if b - a <= 4.0 * UNIT * b:
            break
        t = (a * fb - b * fa) / (fb - fa)
        if not a < t < b:
            t = 0.5 * (a + b)
        f = residual(kind, num, den, t)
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
def polished_roots(kind, c, rc, first_only, x_end, num, den):
    """The roots of c (:func:`isolated_roots`), each refined on the response num / den
    (:func:`polish`, the searched function ``kind``) from its isolating interval alone; where
    one interval's ends do not bracket the response's residual, the roots are isolated again
    with their estimates on c, and those are polished or kept. (thetas, count, unresolved)."""
    roots, lo, hi, count, misses = isolated_roots(c, rc, first_only, x_end, False)
    for k in range(count):
        roots[k] = polish(kind, num, den, np.nan, lo[k], hi[k])
        if roots[k] != roots[k]:
            roots, lo, hi, count, misses = isolated_roots(c, rc, first_only, x_end, True)
            for j in range(count):
                roots[j] = polish(kind, num, den, roots[j], lo[j], hi[j])
            break
    return roots, count, misses


@compiled
def abs2_ratio(num, den, v):
    """|num(jv) / den(jv)|^2."""
    h = ratio_at(num, den, v)
    return h.real * h.real + h.imag * h.imag


@compiled
def lower_bound(b, rb, e, re_):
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
def above(b, rb, e, re_, level):
    """Whether P - level Q > 0 on the interval for certain: every Bernstein coefficient of the
    difference decided positive. Unlike :func:`lower_bound`, whose bound closes on the
    ratio's least value as the width, this one closes as its square."""
    for k in range(b.size):
        x, y = b[k], level * e[k]
        if not x - y > (rb[k] + level * re_[k] + 3.0 * UNIT * (abs(x) + abs(y))) * UP:
            return False
    return True


@compiled
def product(f, rf, g, rg, out, rout):
    """The Bernstein coefficients of f g on their interval (degrees m, n -> m + n) into out
    (rout their radii): sum_(i+j=k) C(m, i) C(n, j) / C(m + n, k) f_i g_j, the weights
    rounded too (a reciprocal and two products: within (m + n + 6) u with the rest)."""
    m, n = f.size - 1, g.size - 1
    for k in range(m + n + 1):
        x, mag, r = 0.0, 0.0, 0.0
        scale = 1.0 / binomial(m + n, k)
        for i in range(max(0, k - n), min(m, k) + 1):
            j = k - i
            w = binomial(m, i) * binomial(n, j) * scale
            y = w * f[i] * g[j]
            x += y
            mag += abs(y)
            r += w * (abs(f[i]) * rg[j] + rf[i] * abs(g[j]) + rf[i] * rg[j])
        out[k] = x
        rout[k] = (r + (m + n + 6) * UNIT * mag) * UP


@compiled
def linear_power(c0, c1, j, t0, t1, g, rg):
    """The Bernstein coefficients (degree j, or j + 1 with a factor t) of l^j, or of
    t l^j, on the interval, into g and rg: l the linear polynomial of end values c0, c1 and
    t that of t0, t1 (t or 1 - t at the interval's ends as stored: a midpoint rounded, 1 - x
    rounded, 2 u of each). l^j's coefficients are c0^(j - i) c1^i; t l^j's the degree
    elevation of their product with t. Pass t0 = t1 = NaN for l^j alone. Returns the
    degree."""
    for i in range(j + 1):
        g[i] = c0 ** (j - i) * c1 ** i
        rg[i] = (3 * j + 1) * UNIT * abs(g[i]) * UP
    if t0 != t0:
        return j
    # t l^j: coefficient i of degree j + 1 is (i t1 l_(i-1) + (j + 1 - i) t0 l_i) / (j + 1)
    for i in range(j + 1, -1, -1):
        left = g[i - 1] * t1 * i if i > 0 else 0.0
        right = g[i] * t0 * (j + 1 - i) if i <= j else 0.0
        rl = (rg[i - 1] * abs(t1) * i if i > 0 else 0.0)
        rr = (rg[i] * abs(t0) * (j + 1 - i) if i <= j else 0.0)
        g[i] = (left + right) / (j + 1)
        rg[i] = ((rl + rr) / (j + 1) + 8.0 * UNIT * (abs(left) + abs(right)) / (j + 1)) * UP
    return j + 1


@compiled
def local_square(e, re_, o, ro, d, half, xa, xb, work, out, rout):
    """The Bernstein coefficients, of degree d, of (1 - t)^d |P(jv)|^2 = (1 - t)^d (E^2 + u
    O^2) on the interval [xa, xb] of a half into out (rout their radii), from those of E and O
    there (e, o: (1 - t)^m E and (1 - t)^m' O): E_B^2 (1 - t)^(d - 2m) + t (1 - t)^(d - 1 -
    2m') O_B^2. Formed on the interval itself, a square's rounding is relative to E and O
    there, not to the whole band's coefficients: near a lightly damped pole, where |P| is
    small, the expanded square would lose twice the digits (docs/model.md, "The
    guarantee"). ``work``: (6, d + 2) scratch."""
    one_a, one_b = 1.0 - xa, 1.0 - xb
    # t and 1 - t on the interval: t = x below pi/2, 1 - x above
    t0, t1, s0, s1 = (xa, xb, one_a, one_b) if half == 0 else (one_a, one_b, xa, xb)
    sq, rsq, g, rg, tmp, rtmp = work[0], work[1], work[2], work[3], work[4], work[5]
    m2 = 2 * e.size - 2
    product(e, re_, e, re_, sq[:m2 + 1], rsq[:m2 + 1])
    j = linear_power(s0, s1, d - m2, np.nan, np.nan, g, rg)
    product(sq[:m2 + 1], rsq[:m2 + 1], g[:j + 1], rg[:j + 1], out, rout)
    o2 = 2 * o.size - 2
    product(o, ro, o, ro, sq[:o2 + 1], rsq[:o2 + 1])
    j = linear_power(s0, s1, d - 1 - o2, t0, t1, g, rg)
    product(sq[:o2 + 1], rsq[:o2 + 1], g[:j + 1], rg[:j + 1], tmp[:d + 1], rtmp[:d + 1])
    for k in range(d + 1):
        x = out[k] + tmp[k]
        rout[k] = (rout[k] + rtmp[k] + UNIT * abs(x)) * UP
        out[k] = x


@compiled
def reduced(num, rnum, den, rden):
    """num / den without the exact zeros atop each and a factor w^k common to both: the
    squares' Bernstein coefficients at the band's ends are then not both 0 (0 / 0, which no
    bound can prune: an interval at the Nyquist end would be split down to X_END)."""
    hn, hd = num.size, den.size
    while hn > 1 and num[hn - 1] == 0.0 and rnum[hn - 1] == 0.0:
        hn -= 1
    while hd > 1 and den[hd - 1] == 0.0 and rden[hd - 1] == 0.0:
        hd -= 1
    k = 0
    while (k < hn - 1 and k < hd - 1 and num[k] == 0.0 and rnum[k] == 0.0 and den[k] == 0.0
           and rden[k] == 0.0):
        k += 1
    return num[k:hn].copy(), rnum[k:hn].copy(), den[k:hd].copy(), rden[k:hd].copy()


@compiled
def minimum_of(num, rnum, den, rden, best, at=np.nan):
    """The least value of |num / den|^2 over the band, certified to FLAT: (value, unresolved
    intervals). ``best`` a value it takes (a seed), at theta ``at``. A branch and bound on
    the Bernstein coefficients of P = |num|^2 and Q = |den|^2, formed on each interval from
    those of the even and odd parts of num and den there (:func:`local_square`): an interval
    whose lower bound (:func:`lower_bound`, or P - level Q > 0, :func:`above`) is within
    FLAT of the best value found holds nothing smaller; the others are split, the ratio
    taken at each split point (a value it takes). The second bound closes as the square of
    the width, so that a minimum is closed in a few dozen splits; an interval too narrow to
    split, or past the budget, is unresolved. Each lower basin found (the seed's, and each
    split point's that improves on the best) has its least value taken by golden section
    (:func:`golden`), so that the best value is the minimum's to rounding, not only to
    FLAT; an interval holding that point is split there, which leaves it at the parts'
    ends, where P - best Q has zero slope, and lets the bound close on wide parts."""
    num, rnum, den, rden = reduced(num, rnum, den, rden)
    ne, rne, no_, rno = even_odd(num, rnum)
    de, rde, do_, rdo = even_odd(den, rden)
    d = max(2 * ne.size - 2, 2 * no_.size - 1, 2 * de.size - 2, 2 * do_.size - 1)
    parts = (halves(ne, rne), halves(no_, rno), halves(de, rde), halves(do_, rdo))
    sizes = (ne.size, no_.size, de.size, do_.size)
    width = max(sizes)
    misses, used = 0, 0
    best, at_half, at_x = seeded(num, den, best, at)
    stack = np.empty((DEPTH + 3, 4, 2, width))  # per interval: 4 parts, coefficients, radii
    sx = np.empty((DEPTH + 3, 3))
    work = np.empty((6, d + 2))
    b, rb, e, re_ = np.empty(d + 1), np.empty(d + 1), np.empty(d + 1), np.empty(d + 1)
    w, rw = np.empty(width), np.empty(width)  # the splits' scratch
    for half in range(2):
        top = start_half(stack, sx, parts, sizes, half)
        while top > 0:
            top -= 1
            xa, xb, depth = sx[top, 0], sx[top, 1], sx[top, 2]
            if outside(half, xb):
                continue
            cur = stack[top]
            interval_squares(cur, sizes, d, half, xa, xb, work, b, rb, e, re_)
            level = best * (1.0 - FLAT)
            if lower_bound(b, rb, e, re_) >= level or above(b, rb, e, re_, level):
                continue
            if used >= BUDGET or tiny(xa, xb, depth):
                misses += 1
                if used >= BUDGET:
                    return best, misses
                continue
            used += 1
            best, at_half, at_x = basin_at_split(num, den, half, xa, xb, best, at_half, at_x)
            s = split_fraction(half, xa, xb, at_half, at_x)
            top = split_interval(stack, sx, top, cur, sizes, s, xa, xb, depth, w, rw)
    return best, misses


@compiled
def seeded(num, den, best, at):
    """The seed's basin by golden section about ``at`` (where one is given): the best value
    so far and where it lies, (value, its half, its x); half -1 for none."""
    if at != at:
        return best, -1, 0.0
    value, th = golden(num, den, max(0.5 * at, THETA_MIN), min(1.5 * at, math.pi), GOLDEN)
    if value < best:
        best, at = value, th
    at_half, at_x = x_of(at)
    return best, at_half, at_x


@compiled
def start_half(stack, sx, parts, sizes, half):
    """The stack of :func:`minimum_of` holding one half of the band (its four parts' Bernstein
    coefficients and radii, x from 0 to 1/2): its new top."""
    for j in range(4):
        stack[0, j, 0, :sizes[j]] = parts[j][0][half]
        stack[0, j, 1, :sizes[j]] = parts[j][1][half]
    sx[0, 0], sx[0, 1], sx[0, 2] = 0.0, 0.5, 0.0
    return 1


@compiled
def interval_squares(cur, sizes, d, half, xa, xb, work, b, rb, e, re_):
    """The Bernstein coefficients (and radii) on [xa, xb] of P = |num|^2 into b, rb and of
    Q = |den|^2 into e, re_, from the interval's even and odd parts ``cur``."""
    local_square(cur[0, 0, :sizes[0]], cur[0, 1, :sizes[0]], cur[1, 0, :sizes[1]],
                 cur[1, 1, :sizes[1]], d, half, xa, xb, work, b, rb)
    local_square(cur[2, 0, :sizes[2]], cur[2, 1, :sizes[2]], cur[3, 0, :sizes[3]],
                 cur[3, 1, :sizes[3]], d, half, xa, xb, work, e, re_)


@compiled
def basin_at_split(num, den, half, xa, xb, best, at_half, at_x):
    """The ratio at the interval's middle (a value it takes); where it is below the best, a
    lower basin: its least value by golden section. (best, its half, its x)."""
    xm = 0.5 * (xa + xb)
    if (half == 0 and xm < X_MIN) or (half == 1 and xm < X_END):
        return best, at_half, at_x
    value = abs2_ratio(num, den, v_of(half, xm))
    if value < best:
        ta = theta_of(half, max(xa, X_MIN if half == 0 else X_END))
        tb = theta_of(half, xb)
        value, th = golden(num, den, min(ta, tb), max(ta, tb), GOLDEN_STEP)
        if value < best:
            best = value
            at_half, at_x = x_of(th)
    return best, at_half, at_x


@compiled(inline=True)
def split_fraction(half, xa, xb, at_half, at_x):
    """Where to split [xa, xb]: at the least value's point where it lies inside (the parts
    then hold it at an end, where P - best Q has its minimum, 0 slope, and close wide),
    else in the middle."""
    if at_half == half and xa < at_x < xb:
        return min(max((at_x - xa) / (xb - xa), 1.0 / 64.0), 63.0 / 64.0)
    return 0.5


@compiled
def split_interval(stack, sx, top, cur, sizes, s, xa, xb, depth, w, rw):
    """The interval in slot ``top`` (``cur``) replaced by its parts at s: the lower into slot
    top, the upper into top + 1 (taken first). Returns the new top."""
    xs = xa + s * (xb - xa)
    for j in range(4):
        k = sizes[j]
        split_with(cur[j, 0, :k], cur[j, 1, :k], s, stack[top, j, 0, :k],
                   stack[top, j, 1, :k], stack[top + 1, j, 0, :k],
                   stack[top + 1, j, 1, :k], w[:k], rw[:k])
    sx[top, 0], sx[top, 1], sx[top, 2] = xa, xs, depth + 1
    sx[top + 1, 0], sx[top + 1, 1], sx[top + 1, 2] = xs, xb, depth + 1
    return top + 2


@compiled
def golden(num, den, a, b, steps):
    """The least value of |num / den|^2 found by golden-section search in [a, b] (theta, in
    the band), and its theta: a value the ratio takes."""
    r = 0.5 * (math.sqrt(5.0) - 1.0)
    c, d = b - r * (b - a), a + r * (b - a)
    fc = abs2_ratio(num, den, math.tan(0.5 * c))
    fd = abs2_ratio(num, den, math.tan(0.5 * d))
    best, at = (fc, c) if fc < fd else (fd, d)
    for _ in range(steps):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = abs2_ratio(num, den, math.tan(0.5 * c))
            if fc < best:
                best, at = fc, c
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = abs2_ratio(num, den, math.tan(0.5 * d))
            if fd < best:
                best, at = fd, d
    return best, at


@compiled
def crossing_roots(num, rnum, den, rden, nl, rnl, dl, rdl):
    """The gain crossings (|num|^2 - |den|^2: num / den the response without its all-pass
    delay) and the phase crossings (Im(nl conj dl) / v: the full response) of one response,
    each polished on the response (:func:`polish`): (gain thetas, count, phase thetas, count,
    unresolved)."""
    a, ra = modulus_squared(num, rnum)
    b, rb = modulus_squared(den, rden)
    gain, rgain = difference(a, ra, 1.0, b, rb)
    groots, ng, mg = polished_roots(GAIN, gain, rgain, False, X_END, num, den)
    im, rim, _, _ = cross(nl, rnl, dl, rdl)
    proots, np_, mp = polished_roots(PHASE, im, rim, False, X_END_PHASE, nl, dl)
    return groots, ng, proots, np_, mg + mp


@compiled
def margins_of(kind, num, den, groots, ng, proots, np_, t_row, out, o):
    """Eq. 13's margins of the response num / den from its crossings into out[o:o + 6]
    (grid_search.margins, the responses taken from the polynomials, the Nyquist end's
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
    margins(kind, kinds, roots, at_root, nb, np.array([end.real]), np.array([end.imag]),
             np.array([math.pi]), t_row, out, o)


@compiled
def frequency_metrics(p, omr, delay, hn, rhn, hd, rhd, out, drive=False):
    """Every frequency-domain metric of one stable design (its parameters ``p``, the
    per-pole 1 - |lambda|^2 ``omr``, the drive hn / hd) into ``out`` (OUTPUTS' order) with
    ``certified``; the closed-loop poles are the caller's. With ``drive`` the circle's
    predictions come from the polynomials too (the table's responses are the 3-pole plant's
    without filters)."""
    ((n0, rn0), (d0, rd0), (nl, rnl), (dl, rdl), (m, rm), (nc, rnc), (ns, rns), (no, rno),
     (do, rdo)) = loop_polynomials(p, omr, delay, hn, rhn, hd, rhd)
    gl, ngl, pl, npl, misses = crossing_roots(n0, rn0, d0, rd0, nl, rnl, dl, rdl)
    go, ngo, po, npo, more = crossing_roots(no, rno, do, rdo, no, rno, do, rdo)
    misses += more
    margins_of(GAIN_L, nl, dl, gl, ngl, pl, npl, p, out, 0)
    margins_of(GAIN_L, no, do, go, ngo, po, npo, p, out, 6)
    a, ra = modulus_squared(nc, rnc)
    b, rb = modulus_squared(m, rm)
    bw_c, rbw_c = difference(a, ra, 0.5, b, rb)
    bws, nbw, more = polished_roots(HALF, bw_c, rbw_c, True, X_END, nc, m)
    misses += more
    bw = bws[0] if nbw else np.nan
    # the extrema, seeded at pi, the crossings and a few fractions of pi
    mod, mod_at = abs2_ratio(m, dl, np.inf), math.pi
    peak, peak_at = abs2_ratio(m, ns, np.inf), math.pi
    for k in range(len(SEEDS) + ngl + 1):
        th = (SEEDS[k] * math.pi if k < len(SEEDS) else
              (gl[k - len(SEEDS)] if k < len(SEEDS) + ngl else bw))
        if th == th:
            v = math.tan(0.5 * th)
            x, y = abs2_ratio(m, dl, v), abs2_ratio(m, ns, v)
            if x < mod:
                mod, mod_at = x, th
            if y < peak:
                peak, peak_at = y, th
    mod, more = minimum_of(m, rm, dl, rdl, mod, mod_at)
    misses += more
    peak, more = minimum_of(m, rm, ns, rns, peak, peak_at)
    misses += more
    out[12], out[13] = math.sqrt(mod), 1.0 / math.sqrt(peak)
    if drive:
        polynomial_circle(p, bw, nc, m, ns, out)
    else:
        bandwidth_and_circle(p, delay, bw, out)
    out[O_CERTIFIED] = 1.0 if misses == 0 else 0.0


@compiled
def polynomial_circle(p, bw, nc, m, ns, out):
    """The bandwidths (Eqs. 15-16) and the circle's linear predictions (Eqs. 17-18, 28a) from
    G_c = N_c / M and G_sat = N_sat / M at the circle's frequency (left as they are past
    the Nyquist frequency)."""
    t = p[P_T]
    out[14], out[15] = bw / t, 2.0 / t * math.tan(bw / 2.0)
    theta_i = p[P_FEED] / p[P_RADIUS] * t
    if theta_i <= math.pi:
        v = math.tan(0.5 * theta_i)
        gain = abs(ratio_at(nc, m, v))
        out[O_CIRCLE], out[O_CIRCLE + 1] = 1.0 - gain, (gain - 1.0) * p[P_RADIUS]
        out[O_CIRCLE + 2] = abs(ratio_at(ns, m, v)) * p[P_RADIUS]


@compiled
def characteristic_stability(m, out):
    """Eq. 12 from the characteristic polynomial M(w) (1 + L = M / DL): its roots w map to
    the closed-loop poles z = (1 + w)/(1 - w); every output NaN but the pole radius and
    ``stable`` (as closed_loop.stability). For a loop whose matrix form the table does not
    hold (the drive's filters and current loop)."""
    for k in range(out.size):
        out[k] = np.nan
    d = degree_of(m)
    rad = 0.0
    if d > 0:
        top = m[d]
        comp = np.zeros((d, d))  # the companion matrix of M / top
        for i in range(1, d):
            comp[i, i - 1] = 1.0
        for i in range(d):
            comp[i, d - 1] = -m[i] / top
        w = eigvals(comp)
        for k in range(w.size):
            gap = 1.0 - w[k]
            z = abs((1.0 + w[k]) / gap) if gap != 0.0 else np.inf
            if math.isnan(z) or z > rad:
                rad = z
    out[N_OUT - 2] = rad
    out[N_OUT - 1] = 1.0 if rad < 1.0 else 0.0
    out[O_CERTIFIED] = 1.0 - out[N_OUT - 1]


@compiled
def design_drive(q, omr, delay, hn, hd, out):
    """Every closed-loop metric of one design with a drive (its table row ``q``, the filters
    hn / hd, exact inputs): Eq. 12 from M's roots, the rest by :func:`frequency_metrics`
    where it is stable."""
    p = params(q)
    rhn, rhd = np.zeros(hn.size), np.zeros(hd.size)
    polys = loop_polynomials(p, omr, delay, hn, rhn, hd, rhd)
    characteristic_stability(polys[4][0], out)
    if out[N_OUT - 1] > 0.5:
        frequency_metrics(p, omr, delay, hn, rhn, hd, rhd, out, True)


@compiled(parallel=True)
def all_drive(q, omr, delay, hn, hd, out):
    """Every design with a drive, over the cores."""
    for i in _prange(q.shape[0]):
        design_drive(q[i], omr[i], delay, hn[i], hd[i], out[i])


@compiled
def each_drive(q, omr, delay, hn, hd, out):
    """Every design with a drive, on this thread."""
    for i in range(q.shape[0]):
        design_drive(q[i], omr[i], delay, hn[i], hd[i], out[i])


@compiled
def design_polynomial(zoh, q, omr, delay, hn, rhn, hd, rhd, out):
    """Every closed-loop metric of one design (its table row ``q``) into ``out``: Eq. 12 from
    the closed-loop matrix, the rest by :func:`frequency_metrics` where it is stable."""
    p = params(q)
    stability(loop_matrix(zoh, p, delay, False), out)
    if out[N_OUT - 1] > 0.5:
        frequency_metrics(p, omr, delay, hn, rhn, hd, rhd, out)


@compiled(parallel=True)
def all_polynomial(zoh, q, omr, delay, hn, rhn, hd, rhd, out):
    """Every design, over the cores."""
    for i in _prange(q.shape[0]):
        design_polynomial(zoh[i], q[i], omr[i], delay, hn, rhn, hd, rhd, out[i])


@compiled
def each_polynomial(zoh, q, omr, delay, hn, rhn, hd, rhd, out):
    """Every design, on this thread."""
    for i in range(q.shape[0]):
        design_polynomial(zoh[i], q[i], omr[i], delay, hn, rhn, hd, rhd, out[i])
