"""The certified search of one design (:mod:`feeddrive.analysis.certify`): every grid
interval decided in place, the ones to split searched depth first; the intervals left
unresolved counted (the design's ``certified``); the drivers over the designs.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled
from ._layout import (
    BANDWIDTH,
    BRACKET,
    GAIN_GO,
    GAIN_L,
    IMAG_GO,
    IMAG_L,
    MAX_DEPTH,
    MODULUS,
    N_B,
    N_M,
    N_R,
    NONE,
    O_CERTIFIED,
    PEAK,
    R_GO,
    R_L,
    SLACK,
    SPLIT,
    UNRESOLVED,
)
from .bounds import (
    bounds,
    certified_value,
    constants,
    copy_column,
    end_value,
    function,
    grid_bounds,
    grid_records,
    of_bound,
    real_value,
    record_at,
)
from .closed_loop import bandwidth_and_circle
from .grid_search import (
    append,
    go_row,
    margins,
    minimum,
    refined_roots,
    runtime,
    sign,
    stable_grid,
)

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["all_certified", "bandwidth_keep", "certified_search", "descend_shared",
           "design_certified", "each_certified", "grid_minimum", "grid_slopes", "grid_values",
           "grown", "minimum_verdict", "node_verdict", "real_part_may_be_negative", "root_verdict",
           "too_small"]


_prange = range  # numba.prange once compiled (_compiled.build)


@compiled(inline=True)
def root_verdict(fa, fb, m1, m2, h, tiny):
    """certify.isolate_roots on one interval: no root (equal signs, and a bound that rules one
    out or f monotone), a bracket of one root (a sign change on which f is monotone, or an
    interval too small to split), or split it."""
    same = sign(fa) * sign(fb) > 0
    monotone = abs(fb - fa) > m2 * h * h  # f' has no zero: f' moves by at most m2 h
    if same and (monotone or abs(fa) + abs(fb) > m1 * h
                 or min(abs(fa), abs(fb)) > m2 * h * h / 8):
        return NONE
    if not same and (tiny or monotone):
        return BRACKET
    return UNRESOLVED if tiny else SPLIT


@compiled(inline=True)
def minimum_verdict(va, vb, m1, m2, h, best, rtol, tiny):
    """certify.certified_minimum on one interval: its lower bound is within ``rtol`` of
    ``best`` (it cannot hold a smaller value), or split it; one too small to split is
    unresolved unless its lower bound is within certify.SLACK of ``best``."""
    floor = best - (rtol * abs(best) + 1e-300)
    lower = max(0.5 * (va + vb - m1 * h), min(va, vb) - m2 * h * h / 8)
    if lower >= floor:
        return NONE
    if not tiny:
        return SPLIT
    return NONE if lower >= best - (SLACK * abs(best) + 1e-300) else UNRESOLVED


@compiled(inline=True)
def too_small(a, b, depth, used, rtol, budget):
    """An interval not to split: narrower than rtol (relative), past the depth limit, or past
    the budget of bisections. One without a finite bound is split: the kernel's designs all
    have a modal form, and a bound is infinite only where an interval is too wide for the
    lower bound of |1 + L| to stay above 0 (G_sat's quotient), which a narrower one cures."""
    return not (b - a > rtol * b) or depth >= MAX_DEPTH or used >= budget


@compiled
def grown(kinds, br, nb):
    """The bracket arrays, twice as long when full."""
    if nb < kinds.size:
        return kinds, br
    k2 = np.empty(2 * kinds.size, np.int64)
    b2 = np.empty((2 * kinds.size, 4))
    k2[:nb] = kinds[:nb]
    b2[:nb] = br[:nb]
    return k2, b2


@compiled
def grid_values(kind, rr, certified, v):
    """The certified function of ``kind`` (:func:`certified_value`) or the searched one at
    every grid point into v; an imaginary part is 0 at the Nyquist end (:func:`end_value`)."""
    f = rr.shape[1]
    for j in range(f):
        v[j] = end_value(kind, rr, j, certified, j == f - 1)


@compiled
def grid_slopes(kind, bnd, m1, m2):
    """(M1, M2) of the certified function of ``kind`` on every grid interval (:func:`of_bound`)."""
    for j in range(bnd.shape[1]):
        m1[j], m2[j] = of_bound(kind, bnd, j)


@compiled
def real_part_may_be_negative(kind, rr, th, m1, m2, keep):
    """metrics.margins, certified: the intervals on which the real part that goes with the
    imaginary search ``kind`` (:func:`real_value`; m1, m2 the bounds of the imaginary part,
    which are the response's) is not proved positive into keep; the others hold no phase
    crossing that counts."""
    for j in range(th.size - 1):
        ra, rb, h = real_value(kind, rr, j), real_value(kind, rr, j + 1), th[j + 1] - th[j]
        keep[j] = not max(0.5 * (ra + rb - m1[j] * h), min(ra, rb) - m2[j] * h * h / 8) > 0


@compiled
def grid_minimum(kind, v, th, p, delay, distinct):
    """The grid's refined minimum of ``kind`` (v on the grid; :func:`minimum`), or the grid's
    smallest value where it has no local minimum: where the certified minimum starts."""
    best = minimum(kind, v, th, p, delay, distinct)
    for j in range(v.size):
        if v[j] < best or best != best:
            best = v[j]
    return best


@compiled
def bandwidth_keep(v, keep):
    """metrics._bandwidth, certified: every interval up to the grid's first dip of |G_c|
    below 1/sqrt(2) (v of the same sign as |G_c|^2 - 1/2 on the grid); returns that dip's index
    (the last point's where there is none)."""
    f = v.size
    dip = f - 1
    for j in range(f):
        if v[j] < 0:
            dip = j
            break
    for j in range(f - 1):
        keep[j] = j < dip
    return dip


@compiled(inline=True)
def node_verdict(kind, sr, ia, ib, a, b, end, m1, m2, best, rtol, tiny):
    """The verdict on one interval of one searched function (:func:`root_verdict`, or
    :func:`minimum_verdict` for MODULUS and PEAK against ``best``), its ends' records in
    columns ia and ib of ``sr``."""
    h = b - a
    if kind == MODULUS or kind == PEAK:
        return minimum_verdict(certified_value(kind, sr, ia), certified_value(kind, sr, ib),
                                m1, m2, h, best[kind - MODULUS], rtol, tiny)
    return root_verdict(end_value(kind, sr, ia, True, a == end),
                         end_value(kind, sr, ib, True, b == end), m1, m2, h, tiny)


@compiled
def descend_shared(j, mask, th, rr, mm, bnd, p, delay, c, work, rtol, budget, best, kinds, br,
                    nb):
    """Grid interval j searched depth first for every searched function whose bit is set in
    ``mask`` at once (certify.isolate_roots for the crossings, each certified root a bracket;
    certify.certified_minimum for MODULUS and PEAK below ``best``, which every new sample
    lowers): one record and one set of bounds per interval serve them all, and an interval
    is split while one of them needs it. ``work`` holds the stack of intervals (a, b, depth,
    the columns of their ends' records, the mask of functions still open), the records (a
    stack too: those made after an interval's newer end belong to finished intervals), a
    bounds column and the count of intervals left unresolved. Returns (nb, kinds, br)."""
    st, sr, sm, scratch, misses = work
    n, end = float(delay), th[th.size - 1]
    for k, col in ((0, j), (1, j + 1)):
        copy_column(rr, col, sr, k)
        copy_column(mm, col, sm, k)
    st[0, 0], st[0, 1], st[0, 2], st[0, 3], st[0, 4], st[0, 5] = th[j], th[j + 1], 0.0, 0.0, 1.0, mask
    top, used = 1, 0
    while top > 0:
        top -= 1
        a, b, depth, ia, ib = st[top, 0], st[top, 1], st[top, 2], int(st[top, 3]), int(st[top, 4])
        open_ = int(st[top, 5])
        new = max(ia, ib) + 1  # the next free record
        if depth == 0.0:
            src, at = bnd, j
        else:
            bounds(p, n, c, a, b, sr, sm, ia, ib, scratch, runtime(0))
            src, at = scratch, 0
        tiny = too_small(a, b, depth, used, rtol, budget)
        split = 0
        for kind in range(7):
            if not (open_ >> kind) & 1:
                continue
            m1, m2 = of_bound(kind, src, at)
            verdict = node_verdict(kind, sr, ia, ib, a, b, end, m1, m2, best, rtol, tiny)
            if verdict == BRACKET:  # the searched function's values at its ends, for refined_roots
                kinds, br = grown(kinds, br, nb)
                nb = append(kind, a, b, function(kind, sr, ia),
                             end_value(kind, sr, ib, False, b == end), kinds, br, nb)
            elif verdict == UNRESOLVED:
                misses[0] += 1.0
            elif verdict == SPLIT:
                split |= 1 << kind
        if split:
            m = 0.5 * (a + b)
            record_at(p, delay, m, sr, sm, new)
            best[0] = min(best[0], function(MODULUS, sr, new))  # a value each one takes
            best[1] = min(best[1], function(PEAK, sr, new))
            st[top, 0], st[top, 2], st[top, 3], st[top, 5] = m, depth + 1.0, new, split  # right
            top += 1
            st[top, 0], st[top, 1], st[top, 2] = a, m, depth + 1.0  # left, taken first
            st[top, 3], st[top, 4], st[top, 5] = ia, new, split
            top += 1
            used += 1
    return nb, kinds, br


@compiled
def certified_search(th, rr, mm, bnd, p, delay, c, work, rtol, budget, distinct):
    """Every crossing of L and G_o and the bandwidth's, each certified alone in a bracket, and
    the certified minima of |1 + L|^2 and -|G_sat|^2: every grid interval decided for each
    searched function from the grid's bounds, the ones to split descended once for all that
    need it (:func:`descend_shared`). Returns (kinds, br, nb, the bandwidth's first dip's
    index, the two minima)."""
    f = th.size
    kinds = np.empty(4 * f + 1, np.int64)
    br = np.empty((4 * f + 1, 4))
    g, v = np.empty((7, f)), np.empty((7, f))
    m1, m2 = np.empty((7, f - 1)), np.empty((7, f - 1))
    keep = np.ones((7, f - 1), np.bool_)
    dip = f - 1
    best = np.empty(2)
    for kind in range(7):
        grid_values(kind, rr, True, g[kind])
        grid_values(kind, rr, False, v[kind])
        grid_slopes(kind, bnd, m1[kind], m2[kind])
        if kind == IMAG_L or kind == IMAG_GO:
            real_part_may_be_negative(kind, rr, th, m1[kind], m2[kind], keep[kind])
        elif kind == BANDWIDTH:
            dip = bandwidth_keep(g[kind], keep[kind])
        elif kind == MODULUS or kind == PEAK:
            best[kind - MODULUS] = grid_minimum(kind, v[kind], th, p, delay, distinct)
    nb = runtime(0)
    for j in range(f - 1):
        a, b = th[j], th[j + 1]
        tiny = too_small(a, b, 0.0, 0, rtol, budget)
        mask = 0
        for kind in range(7):
            if not keep[kind, j]:
                continue
            if kind == MODULUS or kind == PEAK:
                verdict = minimum_verdict(g[kind, j], g[kind, j + 1], m1[kind, j],
                                           m2[kind, j], b - a, best[kind - MODULUS], rtol, tiny)
            else:
                verdict = root_verdict(g[kind, j], g[kind, j + 1], m1[kind, j], m2[kind, j],
                                        b - a, tiny)
            if verdict == BRACKET:
                kinds, br = grown(kinds, br, nb)
                nb = append(kind, a, b, v[kind, j], v[kind, j + 1], kinds, br, nb)
            elif verdict == UNRESOLVED:
                work[4][0] += 1.0
            elif verdict == SPLIT:
                mask |= 1 << kind
        if mask:
            nb, kinds, br = descend_shared(j, mask, th, rr, mm, bnd, p, delay, c, work, rtol,
                                            budget, best, kinds, br, nb)
    return kinds, br, nb, dip, best[0], best[1]


@compiled
def design_certified(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, rtol,
                      budget, out):
    """:func:`design` with every grid interval certified (metrics._frequency_metrics,
    certified), bounded from the loop's factors."""
    p, th = stable_grid(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, go, out)
    f = th.size
    if f == 0:  # unstable
        return
    rr, mm, bnd = np.empty((N_R, f)), np.empty((N_M, f)), np.empty((N_B, f - 1))
    grid_records(p, delay, th, rr, mm)
    c = constants(p)
    grid_bounds(p, delay, c, th, rr, mm, bnd)
    work = (np.empty((MAX_DEPTH + 4, 7)), np.empty((N_R, MAX_DEPTH + 4)),
            np.empty((N_M, MAX_DEPTH + 4)), np.empty((N_B, 1)), np.zeros(1))
    kinds, br, nb, dip, mod, peak = certified_search(th, rr, mm, bnd, p, delay, c, work, rtol,
                                                      budget, distinct)
    roots = np.empty(nb)
    at_root = np.empty(nb, np.complex128)
    refined_roots(kinds, br, nb, p, delay, roots, at_root)
    bw = np.inf
    for k in range(nb):
        if kinds[k] == BANDWIDTH:
            bw = min(bw, roots[k])
    margins(runtime(GAIN_L), kinds, roots, at_root, nb, rr[R_L], rr[R_L + 1], th, p, out,
             runtime(0))
    margins(runtime(GAIN_GO), kinds, roots, at_root, nb, rr[R_GO], rr[R_GO + 1], th, p,
             out, runtime(6))
    out[12], out[13] = math.sqrt(mod), math.sqrt(-peak)
    bandwidth_and_circle(p, delay, bw if bw < np.inf and dip > 0 else np.nan, out)
    out[O_CERTIFIED] = 1.0 if work[4][0] == 0.0 else 0.0


@compiled(parallel=True)
def all_certified(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, rtol,
                   budget, out):
    """Every design, certified, over the cores."""
    for i in _prange(q.shape[0]):
        design_certified(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min,
                          distinct, go_row(go, i), rtol, budget, out[i])


@compiled
def each_certified(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, rtol,
                    budget, out):
    """Every design, certified, on this thread."""
    for i in range(q.shape[0]):
        design_certified(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min,
                          distinct, go_row(go, i), rtol, budget, out[i])
