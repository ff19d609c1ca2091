"""Real roots of a polynomial in u = tan^2(theta/2) on theta in (0, pi], isolated by Descartes'
rule of signs on Bernstein coefficients, every sign taken only where its rounding radius
decides it.

With t = u / (1 + u) = sin^2(theta/2) in [0, 1], (1 - t)^d p(u) = sum_k (c_k / C(d, k)) C(d, k)
t^k (1 - t)^(d - k): the coefficients of p in u, divided by the binomials, are the Bernstein
coefficients of a polynomial with p's roots on [0, 1], t = 1 the Nyquist end (its value there
the top coefficient). The interval is cut at t = 1/2 (theta = pi/2) into two halves, each in its
own coordinate x = t (the lower) or x = 1 - t (the upper, its coefficients reversed), so that x
keeps its digits at both ends: theta = 2 asin(sqrt(x)) or pi - 2 asin(sqrt(x)).

On an interval of a half, de Casteljau's subdivision gives the Bernstein coefficients of its
two parts; a coefficient's radius grows by the rounding of each convex combination. Descartes'
rule: no sign change among the coefficients, no root; exactly one, exactly one root. A
coefficient whose radius leaves its sign open counts as neither: the interval is split again,
at a point where the new end's sign is decided if one of a few is. An interval too narrow to
split (``tiny``) is left unresolved, and the design is then not certified by this method.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/model.md, "The guarantee").
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled
from ..frequency_grid import THETA_MIN
from .polynomials import UNIT, UP

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["BINOMIALS", "DEPTH", "SPLITS", "X_END", "X_END_PHASE", "X_MIN", "binomial", "changes",
           "halves", "root_in", "sign", "split", "split_point", "split_with", "strip", "theta_of",
           "tiny", "v_of", "value_at", "value_at_split", "x_of"]

#: the deepest subdivision: an interval of a half is at least 2^-DEPTH wide relative to its
#: end, far below the resolution the searches need (:func:`tiny`)
DEPTH = 200
#: where a split point's sign is open, these others are tried (dyadic: 1 - s is exact)
SPLITS = (0.5, 0.4375, 0.5625, 0.375, 0.625, 0.25, 0.75)
#: the searched band's lower end and its last part below the Nyquist end, in each half's x:
#: a crossing within 1e-12 pi of pi is the Nyquist end itself, as the grid searches take it
X_MIN = math.sin(0.5 * THETA_MIN) ** 2
X_END = math.sin(0.5 * math.pi * 1e-12) ** 2
#: the same for a phase crossing, within 1e-7 pi of pi: there the response is real to
#: rounding, and the phase function's top coefficient (its value at pi) can be rounding noise,
#: whose open sign would put a crossing at some pi (1 - 1e-8) that no count can rule out. The
#: end is counted by its own real part instead; |L| is even about pi, so a crossing that
#: near it would change a gain margin by some 1e-14 relative (docs/model.md, "The guarantee")
X_END_PHASE = math.sin(0.5 * math.pi * 1e-7) ** 2


#: C(n, k) for n < 64 as floats (exact while below 2^53: every degree of a loop and of its
#: squares' products), so that no search recomputes one in its inner loops
BINOMIALS = np.array([[float(math.comb(n, k)) for k in range(64)] for n in range(64)])


@compiled
def binomial(n, k):
    """C(n, k) as a float: from :data:`BINOMIALS` below n = 64, else by the product (every
    partial product an integer, exact below 2^53)."""
    if n < 64:
        return BINOMIALS[n, k]
    c = 1.0
    for i in range(min(k, n - k)):
        c = c * (n - i) / (i + 1)
    return c


@compiled
def strip(c, rc):
    """c without its exact zero coefficients at either end (a factor u^k, whose roots are at
    theta = 0, outside the band; or a top that is exactly zero): (c, rc) of the remaining
    span, or empty arrays where nothing is left."""
    lo, hi = 0, c.size - 1
    while lo <= hi and c[lo] == 0.0 and rc[lo] == 0.0:
        lo += 1
    while hi >= lo and c[hi] == 0.0 and rc[hi] == 0.0:
        hi -= 1
    if lo > hi:
        return np.empty(0), np.empty(0)
    return c[lo:hi + 1].copy(), rc[lo:hi + 1].copy()


@compiled
def halves(c, rc):
    """The Bernstein coefficients of the polynomial c in u (radii rc) on each half of [0, 1]
    in t, both in their x (lower: x = t on [0, 1/2]; upper: x = 1 - t on [0, 1/2]): a (2, d +
    1) array of coefficients and one of radii."""
    d = c.size - 1
    b, rb = np.empty(d + 1), np.empty(d + 1)
    binom = 1.0
    for k in range(d + 1):
        b[k] = c[k] / binom
        rb[k] = (rc[k] / binom + UNIT * abs(b[k])) * UP
        binom = binom * (d - k) / (k + 1)  # exact for the degrees of a loop (< 2^53)
    out, rout = np.empty((2, d + 1)), np.empty((2, d + 1))
    left, rleft, right, rright = np.empty(d + 1), np.empty(d + 1), np.empty(d + 1), np.empty(
        d + 1)
    split(b, rb, 0.5, left, rleft, right, rright)
    out[0], rout[0] = left, rleft
    for k in range(d + 1):  # the upper half reversed: x = 1 - t
        out[1, k], rout[1, k] = right[d - k], rright[d - k]
    return out, rout


@compiled
def split(b, rb, s, left, rleft, right, rright):
    """de Casteljau at s (0 < s < 1): the Bernstein coefficients of [0, s] and [s, 1] of the
    interval's, with radii (:func:`split_with`, its scratch allocated here)."""
    split_with(b, rb, s, left, rleft, right, rright, np.empty(b.size), np.empty(b.size))


@compiled
def split_with(b, rb, s, left, rleft, right, rright, w, rw):
    """de Casteljau at s (0 < s < 1, dyadic where it can be): the Bernstein coefficients of
    [0, s] and [s, 1] of the interval's, with radii: each step (1 - s) x + s y, two products
    and a sum (3 u of the moduli), where s = 1/2 only the sum (exact halving). ``w`` and
    ``rw`` are scratch of b's size; b is read into them first, so that a part may be written
    over it."""
    d = b.size - 1
    for k in range(d + 1):
        w[k], rw[k] = b[k], rb[k]
    half = s == 0.5
    g = UNIT if half else 3.0 * UNIT
    left[0], rleft[0] = w[0], rw[0]
    right[d], rright[d] = w[d], rw[d]
    for m in range(1, d + 1):
        for k in range(d - m + 1):
            x, y = (1.0 - s) * w[k], s * w[k + 1]
            w[k] = x + y
            rw[k] = ((1.0 - s) * rw[k] + s * rw[k + 1] + g * (abs(x) + abs(y))) * UP
        left[m], rleft[m] = w[0], rw[0]
        right[d - m], rright[d - m] = w[d - m], rw[d - m]


@compiled(inline=True)
def sign(x, r):
    """+1 or -1 where the radius r decides the sign of x, else 0."""
    return 1 if x > r else (-1 if x < -r else 0)


@compiled
def changes(b, rb):
    """Descartes' count on one interval: the sign changes of its coefficients, or -1 where a
    sign is open."""
    count, last = 0, 0
    for k in range(b.size):
        s = sign(b[k], rb[k])
        if s == 0:
            return -1
        if last != 0 and s != last:
            count += 1
        last = s
    return count


@compiled
def value_at(b, rb, s):
    """The polynomial at s of its interval, and its radius: the last point of de Casteljau's
    subdivision there (:func:`split`)."""
    d = b.size
    left, rleft, right, rright = np.empty(d), np.empty(d), np.empty(d), np.empty(d)
    split(b, rb, s, left, rleft, right, rright)
    return left[d - 1], rleft[d - 1]


@compiled
def theta_of(half, x):
    """theta of a half's x: 2 asin(sqrt(x)), or pi less that on the upper half."""
    a = 2.0 * math.asin(math.sqrt(x))
    return a if half == 0 else math.pi - a


@compiled
def x_of(theta):
    """The half and the x of a theta in (0, pi] (the inverse of :func:`theta_of`): (0,
    sin^2(theta/2)) up to pi/2, else (1, cos^2(theta/2)). Where only a split point is
    chosen from it, not a bound."""
    if theta <= 0.5 * math.pi:
        s = math.sin(0.5 * theta)
        return 0, s * s
    c = math.cos(0.5 * theta)
    return 1, c * c


@compiled
def v_of(half, x):
    """v = tan(theta/2) of a half's x: sqrt(x / (1 - x)), or its reciprocal on the upper."""
    return math.sqrt(x / (1.0 - x)) if half == 0 else math.sqrt((1.0 - x) / x)


@compiled(inline=True)
def tiny(xa, xb, depth):
    """An interval too narrow to split again: a few ulps of its end, or past DEPTH."""
    return xb - xa <= 8.0 * UNIT * xb or depth >= DEPTH


@compiled
def root_in(b, rb):
    """The one root of an interval's polynomial whose ends' signs differ (decided), as the
    fraction s of the interval: the Illinois method on de Casteljau's values, ending where
    the bracket is a few ulps wide or the value's sign is open."""
    a, c = 0.0, 1.0
    fa, fc = b[0], b[b.size - 1]
    side = 0
    for _ in range(100):
        s = (a * fc - c * fa) / (fc - fa)
        if not (a < s < c):
            s = 0.5 * (a + c)
        if c - a <= 4.0 * UNIT * max(c, 1e-300):
            break
        f, r = value_at(b, rb, s)
        if abs(f) <= r:
            return s
        if (f > 0) == (fa > 0):
            a, fa = s, f
            if side == -1:
                fc *= 0.5
            side = -1
        else:
            c, fc = s, f
            if side == 1:
                fa *= 0.5
            side = 1
    return 0.5 * (a + c)


@compiled
def value_at_split(b, rb, s):
    """The polynomial at a split point s (one of SPLITS, s >= 1/4) of its interval, and its
    radius, without de Casteljau's triangle: sum_k b_k C(d, k) s^k (1 - s)^(d - k), each
    basis value rounded by at most d + 1 products (1 - s is exact) and the sum by d more; the
    coefficients' radii pass through the basis, which is positive and sums to 1."""
    d = b.size - 1
    value, spread, radius = 0.0, 0.0, 0.0
    sk, one = 1.0, 1.0 - s
    for k in range(d + 1):
        basis = binomial(d, k) * sk * one ** (d - k)
        x = b[k] * basis
        value += x
        spread += abs(x)
        radius += rb[k] * basis
        sk *= s
    return value, (radius + (2 * d + 4) * UNIT * spread) * UP


@compiled
def split_point(b, rb):
    """The first of SPLITS at which the polynomial's sign is decided, else 1/2."""
    for s in SPLITS:
        f, r = value_at_split(b, rb, s)
        if abs(f) > r:
            return s
    return 0.5
