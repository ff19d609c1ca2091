"""The grid search of one design (metrics._frequency_metrics, not certified): the
frequency grid (:mod:`feeddrive.analysis.frequency_grid`), the crossing brackets refined by
Chandrupatla's method, the extrema by Brent's, the margins, the bandwidth and the circle; the
closed-loop and G_o eigenvalues; the drivers over the designs.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled
from ..roots import RTOL
from ._layout import (
    BANDWIDTH,
    DEGREES,
    GAIN_GO,
    GAIN_L,
    IMAG_GO,
    IMAG_L,
    MODULUS,
    N_EXTREMA,
    N_OUT,
    N_Y,
    P_ANTI,
    P_RES,
    P_T,
    PEAK,
    Y_GAIN_GO,
    Y_GAIN_L,
    Y_MODULUS,
    Y_PEAK,
)
from .closed_loop import bandwidth_and_circle, go_poles, loop_matrix, params, stability
from .responses import abs2, evaluated, grid_responses, point, trig

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["all_designs", "append", "bandwidth_bracket", "brent", "cluster", "crossing_brackets",
           "design", "each_design", "feature", "go_row", "grid", "margins", "merge", "minimum",
           "next_point", "refined_roots", "root_values", "runtime", "sharpest", "sign",
           "sorted_runs", "stable_grid", "trig_into"]


_prange = range  # numba.prange once compiled (_compiled.build)


@compiled
def runtime(k):
    """k as a value known only at run time (an int64, not a literal): numba compiles a
    function once per literal argument (a module constant) it is called with, and an
    identity would return the literal."""
    return k + 0


@compiled
def sign(x):
    """np.sign of a float (NaN for NaN)."""
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@compiled
def brent(kind, p, delay, a, b, x, fx, fa, fb):
    """The minimum on [a, b] by Brent's method (parabolic steps, golden-section steps where
    they fail; the bounded form of scipy.optimize.fminbound), x to 1e-6 of the interval's
    width, which puts the value within some 1e-14 of the minimum's: (x, value). It also
    stops once its three best values agree to 1e-14 relative: where the function is flat to
    rounding (the peak command gain at the Nyquist end) no step can improve the value, and
    golden section would take some 30 more.

    It starts from three points the caller knows: ``x`` inside (a, b) with the value ``fx``
    no larger than the ends' ``fa``, ``fb`` (a grid minimum and its neighbours), so that its
    first step is the parabola through them, not a golden section of [a, b]. Where x is not
    strictly inside, it starts as fminbound does."""
    xtol = 1e-6 * (b - a) / 3.0
    step = 0.5 * (3.0 - math.sqrt(5.0))
    if a < x < b and fx <= fa and fx <= fb:
        near, f_near, far, f_far = (a, fa, b, fb) if fa <= fb else (b, fb, a, fa)
        e = b - a  # a step "before last" as wide as the interval: the parabola may be taken
    else:
        x = far = near = a + step * (b - a)
        fx = f_far = f_near = evaluated(kind, p, delay, x)
        e = 0.0
    rat = 0.0
    for it in range(100):
        if it >= 3 and f_far - fx <= 1e-14 * abs(fx):
            break
        xm = 0.5 * (a + b)
        tol1 = 4e-16 * abs(x) + xtol
        tol2 = 2.0 * tol1
        if abs(x - xm) <= tol2 - 0.5 * (b - a):
            break
        parabolic = False
        if abs(e) > tol1:
            q1 = (x - near) * (fx - f_far)
            q = (x - far) * (fx - f_near)
            num = (x - far) * q - (x - near) * q1
            q = 2.0 * (q - q1)
            if q > 0.0:
                num = -num
            q = abs(q)
            e_old, e = e, rat
            if abs(num) < abs(0.5 * q * e_old) and q * (a - x) < num < q * (b - x):
                parabolic = True
                rat = num / q
                if (x + rat - a) < tol2 or (b - x - rat) < tol2:
                    rat = tol1 if xm >= x else -tol1
        if not parabolic:
            e = (a - x) if x >= xm else (b - x)
            rat = step * e
        u = x + (max(abs(rat), tol1) if rat >= 0 else -max(abs(rat), tol1))
        fu = evaluated(kind, p, delay, u)
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            far, f_far, near, f_near, x, fx = near, f_near, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= f_near or near == x:
                far, f_far, near, f_near = near, f_near, u, fu
            elif fu <= f_far or far == x or far == near:
                far, f_far = u, fu
    return x, fx


@compiled
def cluster(th, k0, center, half_width, u, theta_min):
    """grid.cluster of one feature into th[k0:k0 + len(u)], clipped to [theta_min, pi], for
    ``u`` an odd linspace(-1, 1): the sinh of its steps from the powers of one exponential
    (sinh(k a) = (e^(k a) - e^(-k a)) / 2), each within some 1e-15 of sinh's."""
    hw = max(1.0 if math.isnan(half_width) else half_width, 1e-15)
    c = 1.0 if math.isnan(center) else center
    half = u.size // 2
    step = math.exp(math.asinh(min(max(c / hw, 1.0), 1e12)) / half)
    inverse = 1.0 / step
    up = down = 1.0
    th[k0 + half] = min(max(c, theta_min), math.pi)
    for k in range(1, half + 1):  # products, not a chain of divisions
        up *= step
        down *= inverse
        offset = hw * 0.5 * (up - down)
        th[k0 + half + k] = min(max(c + offset, theta_min), math.pi)
        th[k0 + half - k] = min(max(c - offset, theta_min), math.pi)


@compiled
def feature(lam):
    """grid._pole_feature of one pole: (angle, half-width); a real pole's angle (0 or pi)
    without atan2."""
    if lam.imag == 0:
        ang = math.pi if math.copysign(1.0, lam.real) < 0 else 0.0
        return ang, -math.log(max(abs(lam.real), 1e-300))
    return abs(math.atan2(lam.imag, lam.real)), -math.log(max(abs(lam), 1e-300))


@compiled
def sharpest(th, k0, poles, count, u, theta_min):
    """grid.sharpest: clusters around the ``count`` most lightly damped poles, ties to the
    smaller angle, then the smaller half-width."""
    s = poles.size
    key = np.empty((s, 3))
    for k in range(s):
        ang, hw = feature(poles[k])
        key[k, 0] = hw / max(ang, 1e-300) if poles[k].imag > 0 else np.inf
        key[k, 1], key[k, 2] = ang, hw
    used = np.zeros(s, np.bool_)
    for j in range(count):
        best = -1
        for k in range(s):
            if used[k]:
                continue
            if best < 0 or (key[k, 0], key[k, 1], key[k, 2]) < (key[best, 0], key[best, 1],
                                                               key[best, 2]):
                best = k
        used[best] = True
        cluster(th, k0 + j * u.size, key[best, 1], key[best, 2], u, theta_min)


@compiled
def merge(a, na, b, nb, out):
    """out[:na + nb]: the sorted a[:na] and b[:nb] merged in one pass, the smaller head
    taken at each step."""
    i = j = 0
    for k in range(na + nb):
        x = a[min(i, na - 1)]
        y = b[min(j, nb - 1)]
        take = j >= nb or (i < na and x <= y)
        out[k] = x if take else y
        i += 1 if take else 0
        j += 0 if take else 1


@compiled
def sorted_runs(cl, runs, nu):
    """The ``runs`` sorted runs of ``nu`` points in ``cl``, sorted: the runs in the order of
    their first points, each inserted from the top of those before it (only a run's overlap
    with the ones before it moves)."""
    order = np.empty(runs, np.int64)
    for r in range(runs):  # insertion sort of the runs by their first point
        k = r
        while k > 0 and cl[order[k - 1] * nu] > cl[r * nu]:
            order[k] = order[k - 1]
            k -= 1
        order[k] = r
    out = np.empty(runs * nu)
    n = 0
    for r in range(runs):
        start = order[r] * nu
        i, k = n - 1, n + nu - 1
        for j in range(start + nu - 1, start - 1, -1):
            while i >= 0 and out[i] > cl[j]:
                out[k] = out[i]
                i -= 1
                k -= 1
            out[k] = cl[j]
            k -= 1
        n += nu
    return out


@compiled
def grid(p, cl_poles, go_poles, fixed, u, n_cl, n_go, theta_min):
    """grid.frequency_grid of one design, sorted. The clusters and ``fixed`` (the sorted
    design-independent part) are each sorted already: the clusters are sorted among
    themselves (:func:`sorted_runs`), then merged with ``fixed`` (:func:`merge`), which
    timed quicker here than inserting each cluster into ``fixed``."""
    nu = u.size
    runs = 2 + n_cl + n_go
    cl = np.empty(runs * nu)
    ang, hw = feature(complex(p[P_RES], p[P_RES + 1]))
    cluster(cl, 0, ang, hw, u, theta_min)
    ang, hw = feature(complex(p[P_ANTI], p[P_ANTI + 1]))
    cluster(cl, nu, ang, hw, u, theta_min)
    sharpest(cl, 2 * nu, cl_poles, n_cl, u, theta_min)
    sharpest(cl, (2 + n_cl) * nu, go_poles, n_go, u, theta_min)
    th = np.empty(fixed.size + cl.size)
    merge(fixed, fixed.size, sorted_runs(cl, runs, nu), cl.size, th)
    return th


@compiled
def append(kind, lo, hi, flo, fhi, kinds, br, nb):
    """Bracket row nb: the searched function ``kind`` changes sign on [lo, hi]."""
    kinds[nb] = kind
    br[nb, 0], br[nb, 1], br[nb, 2], br[nb, 3] = lo, hi, flo, fhi
    return nb + 1


@compiled
def crossing_brackets(y, th, kinds, br):
    """The grid intervals of every crossing of L and G_o (metrics.margins' brackets), in
    grid order: where |response|^2 - 1 changes sign (the gain searches), and where the
    imaginary part changes sign with a negative real part (the imaginary searches; the value
    at the Nyquist end, where the response is real, counts as zero). ``y`` holds the grid
    responses (:func:`grid_responses`); returns the number of brackets. A branch-free pass
    that vectorises marks the intervals that hold any crossing (some 9 of 325); only those
    are looked at again."""
    f = th.size
    hit = np.empty(f - 1, np.bool_)
    for j in range(f - 1):
        end = j + 1 == f - 1
        il, io = (0.0 if end else y[1, j + 1]), (0.0 if end else y[7, j + 1])
        hit[j] = ((y[Y_GAIN_L, j] * y[Y_GAIN_L, j + 1] < 0)
                  | (((y[0, j] < 0) | (y[0, j + 1] < 0)) & (y[1, j] * il < 0))
                  | (y[Y_GAIN_GO, j] * y[Y_GAIN_GO, j + 1] < 0)
                  | (((y[6, j] < 0) | (y[6, j + 1] < 0)) & (y[7, j] * io < 0)))
    nb = runtime(0)
    for j in range(f - 1):
        if not hit[j]:
            continue
        end = j + 1 == f - 1
        gl, gl_next = y[Y_GAIN_L, j], y[Y_GAIN_L, j + 1]
        go, go_next = y[Y_GAIN_GO, j], y[Y_GAIN_GO, j + 1]
        if gl * gl_next < 0:
            nb = append(runtime(GAIN_L), th[j], th[j + 1], gl, gl_next, kinds, br, nb)
        ia, ib = y[1, j], (0.0 if end else y[1, j + 1])
        if (y[0, j] < 0 or y[0, j + 1] < 0) and ia * ib < 0:
            nb = append(runtime(IMAG_L), th[j], th[j + 1], ia, ib, kinds, br, nb)
        if go * go_next < 0:
            nb = append(runtime(GAIN_GO), th[j], th[j + 1], go, go_next, kinds, br, nb)
        ia, ib = y[7, j], (0.0 if end else y[7, j + 1])
        if (y[6, j] < 0 or y[6, j + 1] < 0) and ia * ib < 0:
            nb = append(runtime(IMAG_GO), th[j], th[j + 1], ia, ib, kinds, br, nb)
    return nb


@compiled
def bandwidth_bracket(re, im, th, kinds, br, nb):
    """metrics._bandwidth, the grid search: the interval of the first dip of |G_c| below
    1/sqrt(2) (``re``, ``im`` on the grid), appended if it holds a sign change."""
    if abs2(re[0], im[0]) - 0.5 < 0:
        return nb
    for i in range(1, th.size):
        fb = abs2(re[i], im[i]) - 0.5
        if fb < 0:
            fa = abs2(re[i - 1], im[i - 1]) - 0.5
            if fa * fb < 0:
                nb = append(runtime(BANDWIDTH), th[i - 1], th[i], fa, fb, kinds, br, nb)
            return nb
    return nb


@compiled
def trig_into(th, n, delay, x):
    """:func:`trig` of th[:n] into the rows of x (4, >= n), a buffer kept by the caller: by
    libm's sine and cosine, as the refinements' points have always been (near the Nyquist
    frequency, where |L| is a cancellation of terms near 1e7 times its size, the grid's
    polynomial moves it by some 1e-12 relative)."""
    for j in range(n):
        x[0, j], x[1, j], x[2, j], x[3, j] = trig(th[j], delay)


@compiled
def root_values(kinds, th, n, p, delay, x, v):
    """The crossing searches' functions kinds[m] at th[m] (m < n), every bracket's at once,
    into the rows of v (3, >= n): the value and the response it is a function of (Re, Im: L
    for the searches of L, G_o for those of G_o, G_c for the bandwidth), as
    :func:`searched`, in one loop that vectorises (``x`` a (4, >= n) buffer for
    :func:`trig_into`)."""
    trig_into(th, n, delay, x)
    for m in range(n):
        lr, li, cr, ci, _, _, or_, oi = point(p, x[0, m], x[1, m], x[2, m], x[3, m])
        k = kinds[m]
        of_go = (k == GAIN_GO) | (k == IMAG_GO)
        bandwidth = k == BANDWIDTH
        rr = or_ if of_go else (cr if bandwidth else lr)
        ri = oi if of_go else (ci if bandwidth else li)
        gain = abs2(rr, ri) - (0.5 if bandwidth else 1.0)
        v[0, m] = ri if (k == IMAG_L) | (k == IMAG_GO) else gain
        v[1, m], v[2, m] = rr, ri


@compiled
def refined_roots(kinds, br, nb, p, delay, roots, at_root):
    """The root in each bracket (rows of br: lo, hi, f(lo), f(hi)), to the width roots.RTOL
    relative, by Chandrupatla's method: inverse quadratic interpolation through the newest
    point, the bracket's other end and the point last dropped where they show f close enough
    to linear, bisection where not, each step at least half the tolerance inside the bracket
    (so the last step closes it). The first step is the secant's. Some 5.5 evaluations a root
    where regula falsi with the Anderson-Bjorck scaling took 7.1 (1832 brackets of random
    designs, the roots within 5e-15), and 7.9 where the ends' values are of another function
    with the same signs (the certified search's brackets; regula falsi took 18).

    The brackets step together: each round evaluates every open bracket's next point in one
    loop that vectorises (:func:`root_values`), then updates each bracket and packs the open
    ones to the front (slot m holds bracket ``index[m]``).

    Into ``at_root`` goes the response at the root (L, G_o or G_c), from the last point
    evaluated: an end of the last bracket, within the width 1e-15 relative of the root (the
    middle of that bracket), so no evaluation more."""
    s = np.empty((5, nb))  # per slot: a (the newest point), b (the other end), f(a), f(b), x
    kind, index = np.empty(nb, np.int64), np.empty(nb, np.int64)
    x, v = np.empty((4, nb)), np.empty((3, nb))
    for k in range(nb):
        lo, hi, flo, fhi = br[k, 0], br[k, 1], br[k, 2], br[k, 3]
        kind[k], index[k] = kinds[k], k
        s[0, k], s[1, k], s[2, k], s[3, k] = hi, lo, fhi, flo
        s[4, k] = next_point(hi, lo, fhi / (fhi - flo))  # the secant's step from hi to lo
    n = nb
    for _ in range(80):
        root_values(kind, s[4], n, p, delay, x, v)
        left = 0
        for m in range(n):
            a, b, fa, fb, xm = s[0, m], s[1, m], s[2, m], s[3, m], s[4, m]
            fx, k = v[0, m], index[m]
            at_root[k] = complex(v[1, m], v[2, m])
            if sign(fx) == sign(fa):  # c: the point dropped
                c, fc = a, fa
            else:
                c, fc = b, fb
                b, fb = a, fa
            a, fa = xm, fx
            lo, hi = min(a, b), max(a, b)
            if fx == 0 or hi - lo <= RTOL * hi:
                roots[k] = xm if fx == 0 else 0.5 * (lo + hi)
                continue
            xi, phi = (a - b) / (c - b), (fa - fb) / (fc - fb)
            if phi * phi < xi and (1.0 - phi) * (1.0 - phi) < 1.0 - xi:
                t = (fa / (fb - fa) * fc / (fb - fc)
                     + (c - a) / (b - a) * fa / (fc - fa) * fb / (fc - fb))
            else:
                t = 0.5
            s[0, left], s[1, left], s[2, left], s[3, left] = a, b, fa, fb
            s[4, left] = next_point(a, b, t)
            kind[left], index[left] = kind[m], k
            left += 1
        n = left
        if n == 0:
            return
    for m in range(n):
        roots[index[m]] = 0.5 * (s[0, m] + s[1, m])


@compiled(inline=True)
def next_point(a, b, t):
    """Chandrupatla's next point a + t (b - a), kept half the tolerance inside the bracket."""
    limit = 0.5 * RTOL * max(abs(a), abs(b)) / abs(b - a)
    return a + min(1.0 - limit, max(limit, t)) * (b - a)


@compiled
def margins(kind, kinds, roots, at_root, nb, re, im, th, p, out, o):
    """metrics.margins of L or G_o (``kind`` its gain search; ``re``, ``im`` its response on
    the grid) from the refined crossings (``roots``, the response ``at_root``) into
    out[o:o + 6]."""
    t = p[P_T]
    pm, gxo, main = np.inf, np.nan, np.inf
    gm, pxo, red = np.inf, np.nan, np.inf
    for k in range(nb + 1):
        if k < nb and kinds[k] == kind:
            margin = 180.0 - abs(math.atan2(at_root[k].imag, at_root[k].real)) * DEGREES
            if margin < pm:
                pm, gxo = margin, roots[k] / t
            main = min(main, roots[k] / t)
            continue
        if k < nb and kinds[k] == kind + 1:
            if roots[k] >= math.pi * (1 - 1e-12):
                continue
            root, hr = roots[k], at_root[k]
        elif k == nb and re[-1] < 0:  # the Nyquist end, where the response is real
            root, hr = th[-1], complex(re[-1], im[-1])
        else:
            continue
        if not hr.real < 0:
            continue
        mag = abs(hr)
        if mag < 1.0:
            if -20.0 * math.log10(mag) < gm:
                gm, pxo = -20.0 * math.log10(mag), root / t
        elif 20.0 * math.log10(mag) < red:
            red = 20.0 * math.log10(mag)
    out[o], out[o + 1], out[o + 2], out[o + 3], out[o + 4] = pm, gxo, gm, pxo, red
    out[o + 5] = main if main < np.inf else np.nan


@compiled
def minimum(kind, v, th, p, delay, distinct):
    """metrics._refined_grid_minimum: the grid's few smallest local minima of v, refined.
    One pass keeps the ``N_EXTREMA`` smallest local minima in order (ties to the lower
    index, as argmin); those within a quarter of the grid's best are refined by Brent."""
    f = v.size
    picks = np.empty(N_EXTREMA, np.int64)
    count = 0
    for j in range(f):
        if not ((j == 0 or v[j] <= v[j - 1]) and (j == f - 1 or v[j] <= v[j + 1])):
            continue
        k = min(count, N_EXTREMA - 1)  # insert j after the kept ones it does not beat
        if count == N_EXTREMA and not v[j] < v[picks[k]]:
            continue
        while k > 0 and v[j] < v[picks[k - 1]]:
            picks[k] = picks[k - 1]
            k -= 1
        picks[k] = j
        count = min(count + 1, N_EXTREMA)
    if count == 0:  # no finite local minimum: nothing to report
        return np.nan
    grid_best = v[picks[0]]
    best = grid_best
    for m in range(count):
        j = picks[m]
        if not v[j] <= grid_best + 0.25 * abs(grid_best):
            break
        lo, hi = max(j - 1, 0), min(j + 1, f - 1)
        for _ in range(8):  # out to the distinct neighbours (metrics._distinct_neighbours)
            if lo > 0 and th[lo] >= th[j] * (1 - distinct):
                lo -= 1
            if hi < f - 1 and th[hi] <= th[j] * (1 + distinct):
                hi += 1
        _, val = brent(kind, p, delay, th[lo], th[hi], th[j], v[j], v[lo], v[hi])
        best = min(best, val)
    return best


@compiled
def stable_grid(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, go, out):
    """A design's parameters (its table row ``q``), and its frequency grid where it is stable
    (else none): Eq. 12 into ``out``. ``go`` holds the poles of its G_o loop where they were
    computed for many designs at once (:func:`go_poles`), else it is empty."""
    p = params(q)
    poles = stability(loop_matrix(zoh, p, delay, False), out)
    if not out[N_OUT - 1] > 0.5:
        return p, np.empty(0)
    return p, grid(p, poles, go if go.size else go_poles(zoh, p, delay), fixed, u, n_cl,
                    n_go, theta_min)


@compiled
def design(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, out):
    """Every closed-loop metric of one design (its table row ``q``) into ``out`` (OUTPUTS'
    order); ``go`` its G_o poles, or empty (:func:`stable_grid`)."""
    p, th = stable_grid(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, go, out)
    f = th.size
    if f == 0:  # unstable
        return
    y = np.empty((N_Y, f))
    grid_responses(p, delay, th, y)
    kinds = np.empty(4 * f + 1, np.int64)
    br = np.empty((4 * f + 1, 4))
    nb = crossing_brackets(y, th, kinds, br)
    nb = bandwidth_bracket(y[2], y[3], th, kinds, br, nb)
    roots = np.empty(nb)
    at_root = np.empty(nb, np.complex128)
    refined_roots(kinds, br, nb, p, delay, roots, at_root)
    margins(runtime(GAIN_L), kinds, roots, at_root, nb, y[0], y[1], th, p, out,
             runtime(0))
    margins(runtime(GAIN_GO), kinds, roots, at_root, nb, y[6], y[7], th, p, out,
             runtime(6))
    out[12] = math.sqrt(minimum(runtime(MODULUS), y[Y_MODULUS], th, p, delay, distinct))
    out[13] = math.sqrt(-minimum(runtime(PEAK), y[Y_PEAK], th, p, delay, distinct))
    bandwidth_and_circle(p, delay, roots[nb - 1] if nb and kinds[nb - 1] == BANDWIDTH
                          else np.nan, out)


@compiled
def go_row(go, i):
    """Design i's precomputed G_o poles, or an empty row where there are none."""
    return go[i] if go.shape[0] else np.empty(0, np.complex128)


@compiled(parallel=True)
def all_designs(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, out):
    """Every design, over the cores (``go``: their G_o poles, or no rows)."""
    for i in _prange(q.shape[0]):
        design(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min, distinct, go_row(go, i),
                out[i])


@compiled
def each_design(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, out):
    """Every design, on this thread (a function of its own: numba's cache does not tell a
    parallel compilation of one function from a serial one)."""
    for i in range(q.shape[0]):
        design(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min, distinct, go_row(go, i),
                out[i])
