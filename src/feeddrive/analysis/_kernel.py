"""The closed-loop metrics' grid search, and the certified search, compiled with numba: one
fused pass per design, the designs over the cores (``prange``).

Per design it computes what :func:`feeddrive.analysis.metrics.closed_loop_metrics` computes
with ``search="grid"``, on the same grid: the closed-loop and G_o eigenvalues (balancing,
Hessenberg reduction and the double-shift QR, LAPACK's ``dgeev`` where they fail their
checks), the frequency grid (:mod:`.grid`), the four loop responses on it
(:func:`feeddrive.model.controller.loop_responses`) in loops that vectorise, every crossing
bracketed and then refined (by Chandrupatla's method, where numpy takes Illinois), the
modulus margin and peak command gain refined from the grid's smallest local
minima (by Brent's method, where numpy takes golden section), the bandwidth and the circle's
linear predictions. The numpy stages stay the reference: ``tests/test_kernel.py`` holds the
two to 1e-9 on random batches and on the hard designs. Designs whose plant has no
well-conditioned modal form are left to numpy (:func:`closed_loop_compiled` returns where
they are).

The certified search (:func:`_design_certified`) searches the same grid and certifies every
interval as analysis/certify.py does, from bounds of the loop's factors (analysis/bounds.py's
factor bounds, :func:`_bounds`), depth first, one design at a time; docs/model.md, "The
guarantee".

Importing this module compiles nothing; the first call compiles (cached on disk by numba's
``cache=True``). See docs/model.md, "Speed".
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np

from .._compiling import announce, in_cache
from ..model import plant as plant_mod
from ..model.controller import DiscreteController
from ..model.plant import DiscretePlant
from . import certify, grid
from .catalog import NAN_ON_UNSTABLE
from .metrics import DISTINCT
from .roots import RTOL

__all__ = ["AVAILABLE", "BUDGET", "CIRCLE_OUTPUTS", "COMPILE_SECONDS", "OUTPUTS", "circle_compiled",
           "closed_loop_compiled", "discretize_flat", "go_poles"]

#: numba is a dependency, but the package works without it (the numpy stages run)
AVAILABLE = importlib.util.find_spec("numba") is not None

#: the kernel's output columns, in order
OUTPUTS = (
    "loop_phase_margin_deg", "loop_gain_crossover_rad_s", "loop_gain_margin_db",
    "loop_phase_crossover_rad_s", "loop_reduction_margin_db", "loop_main_crossover_rad_s",
    "phase_margin_deg", "gain_crossover_rad_s", "gain_margin_db", "phase_crossover_rad_s",
    "_go_reduction", "_go_main_crossover",
    "modulus_margin", "peak_command_gain_v_per_m", "bandwidth_rad_s", "bandwidth_w_rad_s",
    "contour_error_ratio", "radius_error_m", "max_command_v", "certified", "pole_radius",
    "stable",
)
_N_OUT = len(OUTPUTS)
_O_CIRCLE = OUTPUTS.index("contour_error_ratio")  # the circle's three outputs start here
_O_CERTIFIED = OUTPUTS.index("certified")
_N_EXTREMA = 3
#: the certified search's bisections per grid interval and searched function, at most: past
#: them an interval is taken as its ends show it (as certify.MAX_LIVE caps a numpy batch)
BUDGET = 4096
_DEGREES = 180.0 / math.pi
#: about how long a first compilation of these kernels takes on 2 cores (docs/model.md)
COMPILE_SECONDS = 80

# the searched functions of the responses (L, Gc, Gsat, Go)
_GAIN_L, _IMAG_L, _GAIN_GO, _IMAG_GO, _BANDWIDTH, _MODULUS, _PEAK = range(7)

# columns of the per-design table: complex values as (real, imaginary) pairs. A design's row
# travels as a tuple of floats (_params), passed by value: no reference counting per call.
_P_GAP, _P_RHO, _P_SIGMA, _P_BX = 0, 6, 12, 18   # 1 - lambda_k, rho_k, sigma_k (3 each), b_x
_P_T, _P_KP, _P_KV, _P_GKI, _P_OMP, _P_KF, _P_POS, _P_VEL, _P_RADIUS, _P_FEED = range(20, 30)
_P_RES, _P_ANTI = 30, 32  # the plant's resonance pole and the anti-resonance zero (z-plane)
_N_P = 34
# rows of the grid's responses past Re, Im of L, G_c, G_sat, G_o (rows 0-7): the searched
# functions |L|^2 - 1, |G_o|^2 - 1, |1 + L|^2 and -|G_sat|^2
_Y_GAIN_L, _Y_GAIN_GO, _Y_MODULUS, _Y_PEAK = 8, 9, 10, 11
_N_Y = 12
# columns of the per-design ZOH rows the loop matrices are built from: A_d (4 x 4, row by row),
# B_d, and the integrator's pole p (Eq. 8a)
_Z_AD, _Z_BD, _Z_POLE = 0, 16, 20
_N_Z = 21

#: the Taylor coefficients of sin x in powers of x^2 after the first: -1/3!, 1/5!, ... 1/25!
_SIN = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(1, 13))
#: pi / 2 as the sum of two doubles
_HALF_PI = (1.5707963267948966, 6.123233995736766e-17)


def _lapack_eigvals(m):
    """Eigenvalues of one real square matrix by LAPACK's dgeev (no eigenvectors)."""
    s = m.shape[0]
    a = np.asfortranarray(m.copy())
    wr = np.empty(s)
    wi = np.empty(s)
    work = np.empty(8 * s)
    ints = np.array([s, 1, 8 * s, 0], np.int32)  # n = lda, ldv, lwork, info
    job = np.array([78], np.int8)  # "N"
    _dgeev(job.ctypes, job.ctypes, ints[0:].ctypes, a.ctypes, ints[0:].ctypes, wr.ctypes,
           wi.ctypes, work.ctypes, ints[1:].ctypes, work.ctypes, ints[1:].ctypes, work.ctypes,
           ints[2:].ctypes, ints[3:].ctypes)
    out = np.empty(s, np.complex128)
    for k in range(s):
        out[k] = complex(wr[k], wi[k]) if ints[3] == 0 else complex(np.nan, np.nan)
    return out


def _balance(a, n):
    """Scale rows and columns of a (1-based, n x n) by powers of 2 until their norms balance
    (the balancing of EISPACK's balanc, as in Numerical Recipes, 2nd ed., 11.5)."""
    done = False
    while not done:
        done = True
        for i in range(1, n + 1):
            c = r = 0.0
            for j in range(1, n + 1):
                if j != i:
                    c += abs(a[j, i])
                    r += abs(a[i, j])
            if c != 0.0 and r != 0.0:
                g, f, total = r / 2.0, 1.0, c + r
                while c < g:
                    f *= 2.0
                    c *= 4.0
                g = r * 2.0
                while c > g:
                    f /= 2.0
                    c /= 4.0
                if (c + r) / f < 0.95 * total:
                    done = False
                    for j in range(1, n + 1):
                        a[i, j] /= f
                        a[j, i] *= f


def _hessenberg(a, n):
    """Reduce a (1-based) to upper Hessenberg form by elimination with pivoting (EISPACK's
    elmhes), zeroing what lies below the subdiagonal."""
    for m in range(2, n):
        x, i = 0.0, m
        for j in range(m, n + 1):
            if abs(a[j, m - 1]) > abs(x):
                x, i = a[j, m - 1], j
        if i != m:
            for j in range(m - 1, n + 1):
                a[i, j], a[m, j] = a[m, j], a[i, j]
            for j in range(1, n + 1):
                a[j, i], a[j, m] = a[j, m], a[j, i]
        if x != 0.0:
            for i in range(m + 1, n + 1):
                y = a[i, m - 1]
                if y != 0.0:
                    y /= x
                    a[i, m - 1] = y
                    for j in range(m, n + 1):
                        a[i, j] -= y * a[m, j]
                    for j in range(1, n + 1):
                        a[j, m] += y * a[j, i]
    for i in range(3, n + 1):
        for j in range(1, i - 1):
            a[i, j] = 0.0


def _small_subdiagonal(a, nn, anorm):
    """The largest l <= nn with a negligible a[l, l - 1] (set to 0), or 1: the active block
    is rows l..nn."""
    for ll in range(nn, 1, -1):
        s = abs(a[ll - 1, ll - 1]) + abs(a[ll, ll])
        if s == 0.0:
            s = anorm
        if abs(a[ll, ll - 1]) + s == s:
            a[ll, ll - 1] = 0.0
            return ll
    return 1


def _two_roots(a, nn, t, wr, wi):
    """The eigenvalues of the trailing 2 x 2 block (rows nn - 1, nn), shifted back by t."""
    x, y = a[nn, nn], a[nn - 1, nn - 1]
    w = a[nn, nn - 1] * a[nn - 1, nn]
    p = 0.5 * (y - x)
    q = p * p + w
    z = math.sqrt(abs(q))
    x += t
    if q >= 0.0:  # two real roots
        z = p + (z if p >= 0.0 else -z)
        wr[nn - 1] = wr[nn] = x + z
        if z != 0.0:
            wr[nn] = x - w / z
        wi[nn - 1] = wi[nn] = 0.0
    else:  # a complex pair
        wr[nn - 1] = wr[nn] = x + p
        wi[nn] = z
        wi[nn - 1] = -z


def _sweep_start(a, nn, l, x, y, w):  # noqa: E741 - EISPACK's name
    """Where the double-shift sweep starts: the largest m >= l below which two consecutive
    subdiagonals are small enough, and the first column of the shifted product (p, q, r)."""
    m = nn - 2
    while True:
        z = a[m, m]
        r, s = x - z, y - z
        p = (r * s - w) / a[m + 1, m] + a[m, m + 1]
        q = a[m + 1, m + 1] - z - r - s
        r = a[m + 2, m + 1]
        s = abs(p) + abs(q) + abs(r)
        p, q, r = p / s, q / s, r / s
        if m == l:
            return m, p, q, r
        u = abs(a[m, m - 1]) * (abs(q) + abs(r))
        v = abs(p) * (abs(a[m - 1, m - 1]) + abs(z) + abs(a[m + 1, m + 1]))
        if u + v == v:
            return m, p, q, r
        m -= 1


def _sweep(a, nn, l, m, p, q, r):  # noqa: E741 - EISPACK's name
    """One Francis double-shift QR sweep of rows and columns m..nn by 3 x 3 Householder
    reflections, chasing the bulge down the Hessenberg form."""
    for i in range(m + 2, nn + 1):
        a[i, i - 2] = 0.0
        if i != m + 2:
            a[i, i - 3] = 0.0
    x = 0.0
    for k in range(m, nn):
        if k != m:
            p, q = a[k, k - 1], a[k + 1, k - 1]
            r = a[k + 2, k - 1] if k != nn - 1 else 0.0
            x = abs(p) + abs(q) + abs(r)
            if x != 0.0:
                p, q, r = p / x, q / x, r / x
        s = math.sqrt(p * p + q * q + r * r)
        if p < 0.0:
            s = -s
        if s == 0.0:
            continue
        if k == m:
            if l != m:
                a[k, k - 1] = -a[k, k - 1]
        else:
            a[k, k - 1] = -s * x
        p += s
        x, y, z = p / s, q / s, r / s
        q, r = q / p, r / p
        for j in range(k, nn + 1):  # the rows
            p = a[k, j] + q * a[k + 1, j]
            if k != nn - 1:
                p += r * a[k + 2, j]
                a[k + 2, j] -= p * z
            a[k + 1, j] -= p * y
            a[k, j] -= p * x
        for i in range(l, min(nn, k + 3) + 1):  # the columns
            p = x * a[i, k] + y * a[i, k + 1]
            if k != nn - 1:
                p += z * a[i, k + 2]
                a[i, k + 2] -= p * r
            a[i, k + 1] -= p * q
            a[i, k] -= p


def _hqr(a, n, wr, wi):
    """Eigenvalues of the upper Hessenberg a (1-based) by the Francis double-shift QR
    iteration (EISPACK's hqr, as in Numerical Recipes, 2nd ed., 11.6) into wr, wi; False if
    an eigenvalue takes more than 30 iterations."""
    anorm = 0.0
    for i in range(1, n + 1):
        for j in range(max(i - 1, 1), n + 1):
            anorm += abs(a[i, j])
    nn, t = n, 0.0
    while nn >= 1:
        its = 0
        while True:
            l = _small_subdiagonal(a, nn, anorm)  # noqa: E741 - EISPACK's name
            if l == nn:  # one root found
                wr[nn], wi[nn] = a[nn, nn] + t, 0.0
                nn -= 1
                break
            if l == nn - 1:  # two roots found
                _two_roots(a, nn, t, wr, wi)
                nn -= 2
                break
            if its == 30:
                return False
            x, y = a[nn, nn], a[nn - 1, nn - 1]
            w = a[nn, nn - 1] * a[nn - 1, nn]
            if its == 10 or its == 20:  # an exceptional shift
                t += x
                for i in range(1, nn + 1):
                    a[i, i] -= x
                s = abs(a[nn, nn - 1]) + abs(a[nn - 1, nn - 2])
                y = x = 0.75 * s
                w = -0.4375 * s * s
            its += 1
            m, p, q, r = _sweep_start(a, nn, l, x, y, w)
            _sweep(a, nn, l, m, p, q, r)
    return True


def _eigvals(m):
    """Eigenvalues of one small real square matrix: balancing, Hessenberg reduction and the
    double-shift QR iteration in compiled code (a LAPACK call costs some 9 us on a 6 x 6
    matrix, mostly overhead); LAPACK's dgeev where the iteration does not converge or the
    eigenvalues miss the trace (sum of eigenvalues) by more than 1e-10 of its scale."""
    n = m.shape[0]
    a = np.zeros((n + 1, n + 1))
    for i in range(n):
        for j in range(n):
            a[i + 1, j + 1] = m[i, j]
    _balance(a, n)
    _hessenberg(a, n)
    wr = np.zeros(n + 1)
    wi = np.zeros(n + 1)
    trace = scale = 0.0
    for i in range(n):
        trace += m[i, i]
        scale += abs(m[i, i])
    if _hqr(a, n, wr, wi):
        total = size = 0.0
        for i in range(1, n + 1):
            total += wr[i]
            size += math.hypot(wr[i], wi[i])
        if abs(total - trace) <= 1e-10 * (size + scale):
            out = np.empty(n, np.complex128)
            for i in range(n):
                out[i] = complex(wr[i + 1], wi[i + 1])
            return out
    return _lapack_eigvals(m)


def _cexpm1(z):
    """e^z - 1 of a complex z, keeping its digits near z = 0 (numpy's expm1 of a complex)."""
    half = math.sin(0.5 * z.imag)
    return complex(math.expm1(z.real) * math.cos(z.imag) - 2.0 * half * half,
                   math.exp(z.real) * math.sin(z.imag))


def _phi1(x, em1):
    """plant._phi1: (e^x - 1) / x, given em1 = e^x - 1 (:func:`_cexpm1`)."""
    return 1.0 + x / 2.0 if abs(x) < 1e-8 else em1 / x


def _phi2(x, em1):
    """plant._phi2: (e^x - 1 - x) / x^2, given em1 = e^x - 1."""
    if abs(x) < 1e-2:
        return 0.5 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x * (1 / 720 + x / 5040))))
    return (em1 - x) / (x * x)


def _eigenvector(a, lam, v, k):
    """Column k of v: a unit eigenvector of the real 3 x 3 ``a`` for its simple eigenvalue
    ``lam``, the largest cross product of two rows of a - lam I (each is orthogonal to both
    rows, so it spans the null space of a matrix of rank 2)."""
    best = -1.0
    for r, q in ((0, 1), (0, 2), (1, 2)):
        r0, r1, r2 = a[r, 0] - (lam if r == 0 else 0.0), a[r, 1] - (lam if r == 1 else 0.0), a[r, 2]
        q0, q1, q2 = a[q, 0], a[q, 1] - (lam if q == 1 else 0.0), a[q, 2] - (lam if q == 2 else 0.0)
        c0, c1, c2 = r1 * q2 - r2 * q1, r2 * q0 - r0 * q2, r0 * q1 - r1 * q0
        size = abs(c0) ** 2 + abs(c1) ** 2 + abs(c2) ** 2
        if size > best:
            best = size
            v[0, k], v[1, k], v[2, k] = c0, c1, c2
    norm = math.sqrt(best)
    for i in range(3):
        v[i, k] /= norm


def _inverse3(v, out):
    """out = the inverse of the complex 3 x 3 v by its adjugate (NaN where v is singular)."""
    for i in range(3):
        for j in range(3):
            i1, i2, j1, j2 = (j + 1) % 3, (j + 2) % 3, (i + 1) % 3, (i + 2) % 3
            out[i, j] = v[i1, j1] * v[i2, j2] - v[i1, j2] * v[i2, j1]  # cofactor (j, i)
    det = v[0, 0] * out[0, 0] + v[0, 1] * out[1, 0] + v[0, 2] * out[2, 0]
    for i in range(3):
        for j in range(3):
            out[i, j] /= det


def _plant_one(a3, b3, t, ill_conditioned, s, lam, gap, rho, sigma, bx, ad, bd, anti):
    """plant._discretize_flat of one design into the output rows; False where its eigenvector
    basis is ill-conditioned (then ad, bd are left for expm)."""
    w_t = math.sqrt(max(a3[2, 0], 1e-300))
    scale = (1.0 / w_t, 1.0, 1.0)  # balance the deflection state before the eigensolver
    a_bal = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            a_bal[i, j] = a3[i, j] / scale[i] * scale[j]
    poles = _eigvals(a_bal)
    vec = np.empty((3, 3), np.complex128)
    for k in range(3):
        s[k] = poles[k]
        _eigenvector(a_bal, poles[k], vec, k)
    for i in range(3):
        for k in range(3):
            vec[i, k] *= scale[i]  # eigenvectors in physical coordinates
    inv = np.empty((3, 3), np.complex128)
    _inverse3(vec, inv)
    big_inv = big_vec = 0.0
    finite = True
    for i in range(3):
        for j in range(3):
            finite = finite and math.isfinite(inv[i, j].real) and math.isfinite(inv[i, j].imag)
            big_inv, big_vec = max(big_inv, abs(inv[i, j])), max(big_vec, abs(vec[i, j]))
    modal = finite and big_inv * big_vec < ill_conditioned
    p1 = np.empty(3, np.complex128)
    wb = np.zeros(3, np.complex128)
    bx[0] = 0.0
    for k in range(3):
        if not modal:
            inv[k, 0] = inv[k, 1] = inv[k, 2] = 0.0
        st = s[k] * t
        em1 = _cexpm1(st)  # once for phi_1, phi_2 and the gap
        p1[k] = _phi1(st, em1) * t
        for j in range(3):
            wb[k] += inv[k, j] * b3[j]
        lam[k], gap[k] = np.exp(st), -em1
        bx[0] += vec[2, k] * _phi2(st, em1) * t * t * wb[k]
        rho[k] = vec[2, k] * wb[k] * p1[k] ** 2
        sigma[k] = vec[0, k] * wb[k] * p1[k]
    for i in range(4):  # plant._physical_zoh
        for j in range(4):
            ad[i, j] = 0.0
    ad[0, 0], bd[0] = 1.0, bx[0].real
    for j in range(3):
        h = b = 0j
        for k in range(3):
            h += vec[2, k] * p1[k] * inv[k, j]
            b += vec[j, k] * p1[k] * wb[k]
            for i in range(3):
                ad[i + 1, j + 1] += (vec[i, k] * lam[k] * inv[k, j]).real
        ad[0, j + 1], bd[j + 1] = h.real, b.real
    half = a3[2, 2] / 2.0  # the motor-side anti-resonance (plant._discretize_flat)
    anti[0] = np.exp((half + 1j * np.sqrt(complex(a3[2, 0] - half * half))) * t)
    return modal


def _plant_all(a3, b3, t, ill_conditioned, s, lam, gap, rho, sigma, bx, ad, bd, anti, modal):
    """Every design's plant, over the cores."""
    for i in _prange(t.size):
        modal[i] = _plant_one(a3[i], b3[i], t[i], ill_conditioned, s[i], lam[i], gap[i], rho[i],
                              sigma[i], bx[i:i + 1], ad[i], bd[i], anti[i:i + 1])


def _plant_each(a3, b3, t, ill_conditioned, s, lam, gap, rho, sigma, bx, ad, bd, anti, modal):
    """Every design's plant, on this thread."""
    for i in range(t.size):
        modal[i] = _plant_one(a3[i], b3[i], t[i], ill_conditioned, s[i], lam[i], gap[i], rho[i],
                              sigma[i], bx[i:i + 1], ad[i], bd[i], anti[i:i + 1])


def _cmul(ar, ai, br, bi):
    """(ar + j ai)(br + j bi) in real arithmetic (so that loops over arrays vectorise)."""
    return ar * br - ai * bi, ar * bi + ai * br


def _cinv(ar, ai):
    """1 / (ar + j ai) for a modulus well inside the floating-point range (one division)."""
    q = 1.0 / (ar * ar + ai * ai)
    return ar * q, -ai * q


def _abs2(zr, zi):
    """|z|^2 without the square root of abs (numpy's np.abs(z) ** 2 to a few ulps)."""
    return zr * zr + zi * zi


def _sin_quadrant(x):
    """sin x for 0 <= x <= pi/2: its Taylor polynomial to x^25 (truncated below 1e-22; within
    2 ulp of mpmath's sine on 3000 sampled points), branch-free so that loops over arrays
    vectorise where libm's sine is a call per point."""
    x2 = x * x
    acc = _SIN[-1]
    for k in range(len(_SIN) - 2, -1, -1):
        acc = acc * x2 + _SIN[k]
    return x + x * x2 * acc


def _zm1(th):
    """z - 1 = expm1(j th) for 0 < th <= pi, from the sine and cosine of th / 2:
    -2 sin^2(th/2) + 2j sin(th/2) cos(th/2), the cosine as the sine of pi/2 - th/2."""
    s = _sin_quadrant(0.5 * th)
    c = _sin_quadrant((_HALF_PI[0] - 0.5 * th) + _HALF_PI[1])
    return -2.0 * s * s, 2.0 * s * c


def _trig(th, delay):
    """z - 1 and the delay z^-n at th: (Re, Im, Re, Im); z^-n as the n-th power of conj(z).
    By libm's sine and cosine of th / 2, quicker than :func:`_zm1`'s polynomial where one
    evaluation waits for the last (the refinements)."""
    s, c = math.sin(0.5 * th), math.cos(0.5 * th)
    xr, xi = -2.0 * s * s, 2.0 * s * c
    dr, di = 1.0, 0.0
    for _ in range(delay):
        dr, di = _cmul(dr, di, 1.0 + xr, -xi)
    return xr, xi, dr, di


def _reciprocals(a, b, c, d):
    """1/a, 1/b, 1/c, 1/d of four positive reals by one division (the product trick): a
    division costs the time of many multiplications."""
    ab, cd = a * b, c * d
    r = 1.0 / (ab * cd)
    r_ab, r_cd = r * cd, r * ab
    return r_ab * b, r_ab * a, r_cd * d, r_cd * c


def _plant_point(p, xr, xi, dr, di):
    """The plant's table and motor outputs P_t, P_m (Eq. 9 in modal form) at z - 1 = xr + j xi,
    delayed by z^-n = dr + j di: (Re P_t, Im P_t, Re P_m, Im P_m)."""
    ur, ui = xr + p[_P_GAP], xi + p[_P_GAP + 1]
    vr, vi = xr + p[_P_GAP + 2], xi + p[_P_GAP + 3]
    wr, wi = xr + p[_P_GAP + 4], xi + p[_P_GAP + 5]
    q0, q1, q2, q3 = _reciprocals(ur * ur + ui * ui, vr * vr + vi * vi, wr * wr + wi * wi,
                                  xr * xr + xi * xi)
    i0r, i0i = ur * q0, -ui * q0  # 1 / (z - lambda_k)
    i1r, i1i = vr * q1, -vi * q1
    i2r, i2i = wr * q2, -wi * q2
    ar, ai = _cmul(p[_P_RHO], p[_P_RHO + 1], i0r, i0i)
    br, bi = _cmul(p[_P_RHO + 2], p[_P_RHO + 3], i1r, i1i)
    er, ei = _cmul(p[_P_RHO + 4], p[_P_RHO + 5], i2r, i2i)
    ptr, pti = _cmul(p[_P_BX] + (ar + br + er), p[_P_BX + 1] + (ai + bi + ei), xr * q3, -xi * q3)
    ar, ai = _cmul(p[_P_SIGMA], p[_P_SIGMA + 1], i0r, i0i)
    br, bi = _cmul(p[_P_SIGMA + 2], p[_P_SIGMA + 3], i1r, i1i)
    er, ei = _cmul(p[_P_SIGMA + 4], p[_P_SIGMA + 5], i2r, i2i)
    pmr, pmi = ptr + (ar + br + er), pti + (ai + bi + ei)
    ptr, pti = _cmul(ptr, pti, dr, di)
    pmr, pmi = _cmul(pmr, pmi, dr, di)
    return ptr, pti, pmr, pmi


def _controller_point(p, xr, xi):
    """G_vc = K_v (1 + g K_i z / (z - 1 + 1 - p)) and D = (z - 1) / (T z) (Eqs. 8, 10) at
    z - 1 = xr + j xi: (Re G_vc, Im G_vc, Re D, Im D). On the unit circle 1/z = conj(z)."""
    wr, wi = _cinv(xr + p[_P_OMP], xi)
    ar, ai = _cmul(p[_P_GKI] * (xr + 1.0), p[_P_GKI] * xi, wr, wi)
    gr, gi = p[_P_KV] * (1.0 + ar), p[_P_KV] * ai
    dvr, dvi = _cmul(xr, xi, 1.0 + xr, -xi)
    inv_t = 1.0 / p[_P_T]
    return gr, gi, dvr * inv_t, dvi * inv_t


def _sensors(p, ptr, pti, pmr, pmi):
    """The position and velocity feedback P_p, P_v: the motor encoder's P_m (column 1.0) or
    the scale's P_t (0.0)."""
    pos, vel = p[_P_POS], p[_P_VEL]
    return (pos * pmr + (1.0 - pos) * ptr, pos * pmi + (1.0 - pos) * pti,
            vel * pmr + (1.0 - vel) * ptr, vel * pmi + (1.0 - vel) * pti)


def _loop(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi):
    """The loop L = G_vc (K_p P_p + D P_v) (Eq. 11)."""
    kp = p[_P_KP]
    ar, ai = _cmul(dvr, dvi, pvr, pvi)
    return _cmul(gr, gi, kp * ppr + ar, kp * ppi + ai)


def _forward(p, gr, gi, dvr, dvi):
    """The command path G_vc (K_p + K_f D)."""
    kf = p[_P_KF]
    return _cmul(gr, gi, p[_P_KP] + kf * dvr, kf * dvi)


def _saturation(fr, fi, lr, li):
    """G_sat = G_vc (K_p + K_f D) / (1 + L): command to voltage (Eq. 28)."""
    wr, wi = _cinv(1.0 + lr, li)
    return _cmul(fr, fi, wr, wi)


def _go_denominator(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi):
    """The denominator of the paper's G_o, 1 + G_vc D (P_v - K_f P_p)."""
    kf = p[_P_KF]
    ar, ai = _cmul(gr, gi, dvr, dvi)
    br, bi = _cmul(ar, ai, pvr - kf * ppr, pvi - kf * ppi)
    return 1.0 + br, bi


def _paper_open_loop(p, fr, fi, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi):
    """The paper's G_o = G_vc (K_p + K_f D) P_p / (1 + G_vc D (P_v - K_f P_p))."""
    nr, ni = _go_denominator(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    wr, wi = _cinv(nr, ni)
    er, ei = _cmul(fr, fi, ppr, ppi)
    return _cmul(er, ei, wr, wi)


def _loop_point(p, xr, xi, dr, di):
    """The loop's factors at z - 1 = xr + j xi with the delay z^-n = dr + j di, and what the
    responses are made of: P_t, G_vc, D, P_p, P_v, L, G_vc (K_p + F) and G_sat (real and
    imaginary parts, in that order)."""
    ptr, pti, pmr, pmi = _plant_point(p, xr, xi, dr, di)
    gr, gi, dvr, dvi = _controller_point(p, xr, xi)
    ppr, ppi, pvr, pvi = _sensors(p, ptr, pti, pmr, pmi)
    lr, li = _loop(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    fr, fi = _forward(p, gr, gi, dvr, dvi)
    sr, si = _saturation(fr, fi, lr, li)
    return ptr, pti, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi, lr, li, fr, fi, sr, si


def _point(p, xr, xi, dr, di):
    """L, G_c, G_sat, G_o (real and imaginary parts, in that order) at z - 1 = xr + j xi with
    the delay z^-n = dr + j di: controller.loop_responses at one frequency, branch-free."""
    (ptr, pti, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi, lr, li, fr, fi, sr,
     si) = _loop_point(p, xr, xi, dr, di)
    cr, ci = _cmul(sr, si, ptr, pti)
    or_, oi = _paper_open_loop(p, fr, fi, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    return lr, li, cr, ci, sr, si, or_, oi


def _responses(p, delay, th):
    """L, G_c, G_sat, G_o at z = exp(j th) (controller.loop_responses, one frequency)."""
    xr, xi, dr, di = _trig(th, delay)
    lr, li, cr, ci, sr, si, or_, oi = _point(p, xr, xi, dr, di)
    return complex(lr, li), complex(cr, ci), complex(sr, si), complex(or_, oi)


def _grid_trig(th, delay):
    """z - 1 and the delay z^-n on the grid th, rows of (4, F) (Re, Im, Re, Im), in branch-free
    loops that vectorise: the polynomial z - 1, the delay's powers of conj(z)."""
    f = th.size
    x = np.empty((4, f))
    for j in range(f):
        x[0, j], x[1, j] = _zm1(th[j])
        x[2, j], x[3, j] = 1.0, 0.0
    for _ in range(delay):
        for j in range(f):
            x[2, j], x[3, j] = _cmul(x[2, j], x[3, j], 1.0 + x[0, j], -x[1, j])
    return x


def _grid_responses(p, delay, th, y):
    """The four responses on the grid th into the rows of y (_N_Y, F): Re, Im of L, G_c,
    G_sat, G_o, then the searched functions of the grid (rows _Y_GAIN_L ...: |L|^2 - 1,
    |G_o|^2 - 1, |1 + L|^2, -|G_sat|^2), in one loop that vectorises (after
    :func:`_grid_trig`)."""
    x = _grid_trig(th, delay)
    for j in range(th.size):
        lr, li, cr, ci, sr, si, or_, oi = _point(p, x[0, j], x[1, j], x[2, j], x[3, j])
        y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j], y[6, j], y[7, j] = (
            lr, li, cr, ci, sr, si, or_, oi)
        y[_Y_GAIN_L, j], y[_Y_GAIN_GO, j] = _abs2(lr, li) - 1.0, _abs2(or_, oi) - 1.0
        y[_Y_MODULUS, j], y[_Y_PEAK, j] = _abs2(1.0 + lr, li), -_abs2(sr, si)


def _searched(kind, p, delay, th):
    """The searched function ``kind`` at th, computing only the responses it needs, and the
    response it is a function of (L for the searches of L and the modulus, G_o for those of
    G_o, G_sat for the peak, G_c for the bandwidth): (value, Re, Im)."""
    xr, xi, dr, di = _trig(th, delay)
    ptr, pti, pmr, pmi = _plant_point(p, xr, xi, dr, di)
    gr, gi, dvr, dvi = _controller_point(p, xr, xi)
    ppr, ppi, pvr, pvi = _sensors(p, ptr, pti, pmr, pmi)
    if kind == _GAIN_GO or kind == _IMAG_GO:
        fr, fi = _forward(p, gr, gi, dvr, dvi)
        or_, oi = _paper_open_loop(p, fr, fi, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
        return (_abs2(or_, oi) - 1.0 if kind == _GAIN_GO else oi), or_, oi
    lr, li = _loop(p, gr, gi, dvr, dvi, ppr, ppi, pvr, pvi)
    if kind == _GAIN_L:
        return _abs2(lr, li) - 1.0, lr, li
    if kind == _IMAG_L:
        return li, lr, li
    if kind == _MODULUS:
        return _abs2(1.0 + lr, li), lr, li
    fr, fi = _forward(p, gr, gi, dvr, dvi)
    sr, si = _saturation(fr, fi, lr, li)
    if kind == _PEAK:
        return -_abs2(sr, si), sr, si
    cr, ci = _cmul(sr, si, ptr, pti)
    return _abs2(cr, ci) - 0.5, cr, ci  # _BANDWIDTH: |G_c|^2 - 1/2


def _value(kind, p, delay, th):
    """The searched function ``kind`` at th (:func:`_searched`'s value)."""
    return _searched(kind, p, delay, th)[0]


def _evaluated(kind, p, delay, th):
    """:func:`_value` as a call, not inlined: Brent's method evaluates some 20 times per
    design, and one compiled copy keeps the kernel's compilation shorter."""
    return _value(kind, p, delay, th)


def _runtime(k):
    """k as a value known only at run time (an int64, not a literal): numba compiles a
    function once per literal argument (a module constant) it is called with, and an
    identity would return the literal."""
    return k + 0


def _sign(x):
    """np.sign of a float (NaN for NaN)."""
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


def _brent(kind, p, delay, a, b, x, fx, fa, fb):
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
        fx = f_far = f_near = _evaluated(kind, p, delay, x)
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
        fu = _evaluated(kind, p, delay, u)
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


def _cluster(th, k0, center, half_width, u, theta_min):
    """grid._cluster of one feature into th[k0:k0 + len(u)], clipped to [theta_min, pi], for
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


def _feature(lam):
    """grid._pole_feature of one pole: (angle, half-width); a real pole's angle (0 or pi)
    without atan2."""
    if lam.imag == 0:
        ang = math.pi if math.copysign(1.0, lam.real) < 0 else 0.0
        return ang, -math.log(max(abs(lam.real), 1e-300))
    return abs(math.atan2(lam.imag, lam.real)), -math.log(max(abs(lam), 1e-300))


def _sharpest(th, k0, poles, count, u, theta_min):
    """grid._sharpest: clusters around the ``count`` most lightly damped poles, ties to the
    smaller angle, then the smaller half-width."""
    s = poles.size
    key = np.empty((s, 3))
    for k in range(s):
        ang, hw = _feature(poles[k])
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
        _cluster(th, k0 + j * u.size, key[best, 1], key[best, 2], u, theta_min)


def _merge(a, na, b, nb, out):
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


def _sorted_runs(cl, runs, nu):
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


def _grid(p, cl_poles, go_poles, fixed, u, n_cl, n_go, theta_min):
    """grid.frequency_grid of one design, sorted. The clusters and ``fixed`` (the sorted
    design-independent part) are each sorted already: the clusters are sorted among
    themselves (:func:`_sorted_runs`), then merged with ``fixed`` (:func:`_merge`), which
    timed quicker here than inserting each cluster into ``fixed``."""
    nu = u.size
    runs = 2 + n_cl + n_go
    cl = np.empty(runs * nu)
    ang, hw = _feature(complex(p[_P_RES], p[_P_RES + 1]))
    _cluster(cl, 0, ang, hw, u, theta_min)
    ang, hw = _feature(complex(p[_P_ANTI], p[_P_ANTI + 1]))
    _cluster(cl, nu, ang, hw, u, theta_min)
    _sharpest(cl, 2 * nu, cl_poles, n_cl, u, theta_min)
    _sharpest(cl, (2 + n_cl) * nu, go_poles, n_go, u, theta_min)
    th = np.empty(fixed.size + cl.size)
    _merge(fixed, fixed.size, _sorted_runs(cl, runs, nu), cl.size, th)
    return th


def _append(kind, lo, hi, flo, fhi, kinds, br, nb):
    """Bracket row nb: the searched function ``kind`` changes sign on [lo, hi]."""
    kinds[nb] = kind
    br[nb, 0], br[nb, 1], br[nb, 2], br[nb, 3] = lo, hi, flo, fhi
    return nb + 1


def _crossing_brackets(y, th, kinds, br):
    """The grid intervals of every crossing of L and G_o (metrics._margins' brackets), in
    grid order: where |response|^2 - 1 changes sign (the gain searches), and where the
    imaginary part changes sign with a negative real part (the imaginary searches; the value
    at the Nyquist end, where the response is real, counts as zero). ``y`` holds the grid
    responses (:func:`_grid_responses`); returns the number of brackets. A branch-free pass
    that vectorises marks the intervals that hold any crossing (some 9 of 325); only those
    are looked at again."""
    f = th.size
    hit = np.empty(f - 1, np.bool_)
    for j in range(f - 1):
        end = j + 1 == f - 1
        il, io = (0.0 if end else y[1, j + 1]), (0.0 if end else y[7, j + 1])
        hit[j] = ((y[_Y_GAIN_L, j] * y[_Y_GAIN_L, j + 1] < 0)
                  | (((y[0, j] < 0) | (y[0, j + 1] < 0)) & (y[1, j] * il < 0))
                  | (y[_Y_GAIN_GO, j] * y[_Y_GAIN_GO, j + 1] < 0)
                  | (((y[6, j] < 0) | (y[6, j + 1] < 0)) & (y[7, j] * io < 0)))
    nb = _runtime(0)
    for j in range(f - 1):
        if not hit[j]:
            continue
        end = j + 1 == f - 1
        gl, gl_next = y[_Y_GAIN_L, j], y[_Y_GAIN_L, j + 1]
        go, go_next = y[_Y_GAIN_GO, j], y[_Y_GAIN_GO, j + 1]
        if gl * gl_next < 0:
            nb = _append(_runtime(_GAIN_L), th[j], th[j + 1], gl, gl_next, kinds, br, nb)
        ia, ib = y[1, j], (0.0 if end else y[1, j + 1])
        if (y[0, j] < 0 or y[0, j + 1] < 0) and ia * ib < 0:
            nb = _append(_runtime(_IMAG_L), th[j], th[j + 1], ia, ib, kinds, br, nb)
        if go * go_next < 0:
            nb = _append(_runtime(_GAIN_GO), th[j], th[j + 1], go, go_next, kinds, br, nb)
        ia, ib = y[7, j], (0.0 if end else y[7, j + 1])
        if (y[6, j] < 0 or y[6, j + 1] < 0) and ia * ib < 0:
            nb = _append(_runtime(_IMAG_GO), th[j], th[j + 1], ia, ib, kinds, br, nb)
    return nb


def _bandwidth_bracket(re, im, th, kinds, br, nb):
    """metrics._bandwidth, the grid search: the interval of the first dip of |G_c| below
    1/sqrt(2) (``re``, ``im`` on the grid), appended if it holds a sign change."""
    if _abs2(re[0], im[0]) - 0.5 < 0:
        return nb
    for i in range(1, th.size):
        fb = _abs2(re[i], im[i]) - 0.5
        if fb < 0:
            fa = _abs2(re[i - 1], im[i - 1]) - 0.5
            if fa * fb < 0:
                nb = _append(_runtime(_BANDWIDTH), th[i - 1], th[i], fa, fb, kinds, br, nb)
            return nb
    return nb


def _trig_into(th, n, delay, x):
    """:func:`_trig` of th[:n] into the rows of x (4, >= n), a buffer kept by the caller: by
    libm's sine and cosine, as the refinements' points have always been (near the Nyquist
    frequency, where |L| is a cancellation of terms near 1e7 times its size, the grid's
    polynomial moves it by some 1e-12 relative)."""
    for j in range(n):
        x[0, j], x[1, j], x[2, j], x[3, j] = _trig(th[j], delay)


def _root_values(kinds, th, n, p, delay, x, v):
    """The crossing searches' functions kinds[m] at th[m] (m < n), every bracket's at once,
    into the rows of v (3, >= n): the value and the response it is a function of (Re, Im: L
    for the searches of L, G_o for those of G_o, G_c for the bandwidth), as
    :func:`_searched`, in one loop that vectorises (``x`` a (4, >= n) buffer for
    :func:`_trig_into`)."""
    _trig_into(th, n, delay, x)
    for m in range(n):
        lr, li, cr, ci, _, _, or_, oi = _point(p, x[0, m], x[1, m], x[2, m], x[3, m])
        k = kinds[m]
        of_go = (k == _GAIN_GO) | (k == _IMAG_GO)
        bandwidth = k == _BANDWIDTH
        rr = or_ if of_go else (cr if bandwidth else lr)
        ri = oi if of_go else (ci if bandwidth else li)
        gain = _abs2(rr, ri) - (0.5 if bandwidth else 1.0)
        v[0, m] = ri if (k == _IMAG_L) | (k == _IMAG_GO) else gain
        v[1, m], v[2, m] = rr, ri


def _roots(kinds, br, nb, p, delay, roots, at_root):
    """The root in each bracket (rows of br: lo, hi, f(lo), f(hi)), to the width roots.RTOL
    relative, by Chandrupatla's method: inverse quadratic interpolation through the newest
    point, the bracket's other end and the point last dropped where they show f close enough
    to linear, bisection where not, each step at least half the tolerance inside the bracket
    (so the last step closes it). The first step is the secant's. Some 5.5 evaluations a root
    where regula falsi with the Anderson-Bjorck scaling took 7.1 (1832 brackets of random
    designs, the roots within 5e-15), and 7.9 where the ends' values are of another function
    with the same signs (the certified search's brackets; regula falsi took 18).

    The brackets step together: each round evaluates every open bracket's next point in one
    loop that vectorises (:func:`_root_values`), then updates each bracket and packs the open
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
        s[4, k] = _next_point(hi, lo, fhi / (fhi - flo))  # the secant's step from hi to lo
    n = nb
    for _ in range(80):
        _root_values(kind, s[4], n, p, delay, x, v)
        left = 0
        for m in range(n):
            a, b, fa, fb, xm = s[0, m], s[1, m], s[2, m], s[3, m], s[4, m]
            fx, k = v[0, m], index[m]
            at_root[k] = complex(v[1, m], v[2, m])
            if _sign(fx) == _sign(fa):  # c: the point dropped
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
            s[4, left] = _next_point(a, b, t)
            kind[left], index[left] = kind[m], k
            left += 1
        n = left
        if n == 0:
            return
    for m in range(n):
        roots[index[m]] = 0.5 * (s[0, m] + s[1, m])


def _next_point(a, b, t):
    """Chandrupatla's next point a + t (b - a), kept half the tolerance inside the bracket."""
    limit = 0.5 * RTOL * max(abs(a), abs(b)) / abs(b - a)
    return a + min(1.0 - limit, max(limit, t)) * (b - a)


def _margins(kind, kinds, roots, at_root, nb, re, im, th, p, out, o):
    """metrics._margins of L or G_o (``kind`` its gain search; ``re``, ``im`` its response on
    the grid) from the refined crossings (``roots``, the response ``at_root``) into
    out[o:o + 6]."""
    t = p[_P_T]
    pm, gxo, main = np.inf, np.nan, np.inf
    gm, pxo, red = np.inf, np.nan, np.inf
    for k in range(nb + 1):
        if k < nb and kinds[k] == kind:
            margin = 180.0 - abs(math.atan2(at_root[k].imag, at_root[k].real)) * _DEGREES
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


def _minimum(kind, v, th, p, delay, distinct):
    """metrics._refined_grid_minimum: the grid's few smallest local minima of v, refined.
    One pass keeps the ``_N_EXTREMA`` smallest local minima in order (ties to the lower
    index, as argmin); those within a quarter of the grid's best are refined by Brent."""
    f = v.size
    picks = np.empty(_N_EXTREMA, np.int64)
    count = 0
    for j in range(f):
        if not ((j == 0 or v[j] <= v[j - 1]) and (j == f - 1 or v[j] <= v[j + 1])):
            continue
        k = min(count, _N_EXTREMA - 1)  # insert j after the kept ones it does not beat
        if count == _N_EXTREMA and not v[j] < v[picks[k]]:
            continue
        while k > 0 and v[j] < v[picks[k - 1]]:
            picks[k] = picks[k - 1]
            k -= 1
        picks[k] = j
        count = min(count + 1, _N_EXTREMA)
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
        _, val = _brent(kind, p, delay, th[lo], th[hi], th[j], v[j], v[lo], v[hi])
        best = min(best, val)
    return best


def _params(q):
    """A design's row of the table as a tuple (passed by value)."""
    return (q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8], q[9], q[10], q[11], q[12],
            q[13], q[14], q[15], q[16], q[17], q[18], q[19], q[20], q[21], q[22], q[23], q[24],
            q[25], q[26], q[27], q[28], q[29], q[30], q[31], q[32], q[33])


def _loop_matrix(zoh, p, delay, paper_open_loop):
    """controller.closed_loop_matrix of one design: the state matrix of 1 + L = 0 (Eq. 12), or
    with ``paper_open_loop`` of the loop whose poles are the paper's G_o (K_p = 0, the
    velocity sensor's row c_vel - K_f c_pos), (6 + delay) square. ``zoh`` is the design's row
    of the ZOH plant (_Z_ columns), ``p`` its parameters."""
    t, kv, gki, pos, vel = p[_P_T], p[_P_KV], p[_P_GKI], p[_P_POS], p[_P_VEL]
    kp = 0.0 if paper_open_loop else p[_P_KP]
    c_pos = (1.0, pos, 0.0, 0.0)  # C_MOTOR where the position is read at the motor, C_TABLE
    c_vel = (1.0, vel, 0.0, 0.0)
    if paper_open_loop:
        kf = p[_P_KF]
        c_vel = (c_vel[0] - kf * c_pos[0], c_vel[1] - kf * c_pos[1], 0.0, 0.0)
    e_x = (-kp * c_pos[0] - c_vel[0] / t, -kp * c_pos[1] - c_vel[1] / t, 0.0, 0.0)
    gain_e = kv * (1.0 + gki)  # the velocity error e = e_x . x + q / T
    size = 6 + delay
    iq, iw = 4 + delay, 5 + delay
    u_row = np.zeros(size)  # the controller's output u = u_row . state
    for j in range(4):
        u_row[j] = gain_e * e_x[j]
    u_row[iq], u_row[iw] = gain_e / t, kv * gki * zoh[_Z_POLE]
    m = np.zeros((size, size))
    for i in range(4):
        for j in range(4):
            m[i, j] = zoh[_Z_AD + 4 * i + j]
    if delay == 0:
        for i in range(4):
            for j in range(size):
                m[i, j] += zoh[_Z_BD + i] * u_row[j]
    else:
        for i in range(4):
            m[i, 3 + delay] += zoh[_Z_BD + i]
        for j in range(size):
            m[4, j] = u_row[j]
        for i in range(1, delay):
            m[4 + i, 3 + i] = 1.0
    for j in range(4):
        m[iq, j], m[iw, j] = c_vel[j], e_x[j]
    m[iw, iq] = 1.0 / t
    m[iw, iw] += zoh[_Z_POLE]
    return m


def _stable_grid(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, go, out):
    """A design's parameters (its table row ``q``), and its frequency grid where it is stable
    (else none): Eq. 12 into ``out``. ``go`` holds the poles of its G_o loop where they were
    computed for many designs at once (:func:`go_poles`), else it is empty."""
    p = _params(q)
    poles = _stability(_loop_matrix(zoh, p, delay, False), out)
    if not out[_N_OUT - 1] > 0.5:
        return p, np.empty(0)
    return p, _grid(p, poles, go if go.size else _go_poles(zoh, p, delay), fixed, u, n_cl,
                    n_go, theta_min)


def _go_poles(zoh, p, delay):
    """The poles of one design's G_o loop (the paper's G_o), its z = 1 deflated."""
    return _go_eigvals(_loop_matrix(zoh, p, delay, True), 4 + delay, 1.0 - p[_P_KF])


def _go_poles_all(zoh, q, delay, out):
    """Every design's G_o poles into the rows of out, over the cores."""
    for i in _prange(q.shape[0]):
        out[i] = _go_poles(zoh[i], _params(q[i]), delay)


def _go_poles_each(zoh, q, delay, out):
    """Every design's G_o poles into the rows of out, on this thread."""
    for i in range(q.shape[0]):
        out[i] = _go_poles(zoh[i], _params(q[i]), delay)


def _go_eigvals(m, iq, q):
    """The eigenvalues of the G_o loop's matrix ``m`` (:func:`_loop_matrix`): z = 1, exactly,
    and those of the rest. The loop with K_p = 0 does not close on position, so the table
    standing still anywhere is a mode: x = (1, 0, 0, 0) with the sensor's last reading q =
    c_vel . x = 1 - K_f in its state ``iq`` and nothing else (the velocity error and so the
    controller's output are 0). A rotation in the plane of states 0 and iq turns that
    eigenvector into the first axis; the rest's eigenvalues are those of the rotated matrix
    without its first row and column, one size smaller (the QR iteration's time goes as its
    cube). ``m`` is overwritten."""
    n = m.shape[0]
    r = math.hypot(1.0, q)
    c, s = 1.0 / r, q / r
    for i in range(n):  # m Q: Q's first column the eigenvector (c, .., s, ..)
        m0, mq = m[i, 0], m[i, iq]
        m[i, 0], m[i, iq] = c * m0 + s * mq, c * mq - s * m0
    rest = np.empty((n - 1, n - 1))  # rows and columns 1.. of Q^T m Q
    for j in range(1, n):
        for i in range(1, n):
            rest[i - 1, j - 1] = (c * m[iq, j] - s * m[0, j]) if i == iq else m[i, j]
    poles = np.empty(n, np.complex128)
    poles[0] = 1.0
    poles[1:] = _eigvals(rest)
    return poles


def _design(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, out):
    """Every closed-loop metric of one design (its table row ``q``) into ``out`` (OUTPUTS'
    order); ``go`` its G_o poles, or empty (:func:`_stable_grid`)."""
    p, th = _stable_grid(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, go, out)
    f = th.size
    if f == 0:  # unstable
        return
    y = np.empty((_N_Y, f))
    _grid_responses(p, delay, th, y)
    kinds = np.empty(4 * f + 1, np.int64)
    br = np.empty((4 * f + 1, 4))
    nb = _crossing_brackets(y, th, kinds, br)
    nb = _bandwidth_bracket(y[2], y[3], th, kinds, br, nb)
    roots = np.empty(nb)
    at_root = np.empty(nb, np.complex128)
    _roots(kinds, br, nb, p, delay, roots, at_root)
    _margins(_runtime(_GAIN_L), kinds, roots, at_root, nb, y[0], y[1], th, p, out,
             _runtime(0))
    _margins(_runtime(_GAIN_GO), kinds, roots, at_root, nb, y[6], y[7], th, p, out,
             _runtime(6))
    out[12] = math.sqrt(_minimum(_runtime(_MODULUS), y[_Y_MODULUS], th, p, delay, distinct))
    out[13] = math.sqrt(-_minimum(_runtime(_PEAK), y[_Y_PEAK], th, p, delay, distinct))
    _bandwidth_and_circle(p, delay, roots[nb - 1] if nb and kinds[nb - 1] == _BANDWIDTH
                          else np.nan, out)


def _stability(cl, out):
    """Eq. 12: the closed-loop poles; every output NaN but the pole radius and ``stable``."""
    for k in range(out.size):
        out[k] = np.nan
    poles = _eigvals(cl)
    rad = 0.0
    for k in range(poles.size):  # the largest modulus, NaN if one is NaN (as numpy's max)
        v = abs(poles[k])
        if math.isnan(v) or v > rad:
            rad = v
    out[_N_OUT - 2] = rad
    out[_N_OUT - 1] = 1.0 if rad < 1.0 else 0.0
    # an unstable design's verdict is exact (no search); a stable one's margins are certified
    # only by the certified search (:func:`_design_certified`)
    out[_O_CERTIFIED] = 1.0 - out[_N_OUT - 1]
    return poles


def _bandwidth_and_circle(p, delay, bw, out):
    """The bandwidth from its crossing ``bw`` (rad/sample; Eqs. 15-16) and the circle's
    linear predictions (Eqs. 17-18, 28a)."""
    t = p[_P_T]
    out[14], out[15] = bw / t, 2.0 / t * math.tan(bw / 2.0)
    _circle(p, delay, out, _O_CIRCLE)


def _circle(p, delay, out, o):
    """The circle's linear predictions (Eqs. 17-18, 28a) into out[o:o + 3]: the contour error
    ratio, the radius error and the command amplitude, from G_c and G_sat at the circle's
    frequency (left as they are past the Nyquist frequency)."""
    theta_i = p[_P_FEED] / p[_P_RADIUS] * p[_P_T]
    if theta_i <= math.pi:
        _, gc, gsat, _ = _responses(p, delay, theta_i)
        gain = abs(gc)
        out[o], out[o + 1] = 1.0 - gain, (gain - 1.0) * p[_P_RADIUS]
        out[o + 2] = abs(gsat) * p[_P_RADIUS]


def _circle_of(q, delay, stable, out):
    """One design's circle predictions (its table row ``q``) into out[:3], NaN where it is not
    ``stable``."""
    out[0] = out[1] = out[2] = np.nan
    if stable:
        _circle(_params(q), delay, out, 0)


def _circles_all(q, delay, stable, out):
    """The circle's predictions of every design into the rows of out, over the cores."""
    for i in _prange(q.shape[0]):
        _circle_of(q[i], delay, stable[i], out[i])


def _circles_each(q, delay, stable, out):
    """:func:`_circles_all` on this thread."""
    for i in range(q.shape[0]):
        _circle_of(q[i], delay, stable[i], out[i])


def _go_row(go, i):
    """Design i's precomputed G_o poles, or an empty row where there are none."""
    return go[i] if go.shape[0] else np.empty(0, np.complex128)


def _all(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, out):
    """Every design, over the cores (``go``: their G_o poles, or no rows)."""
    for i in _prange(q.shape[0]):
        _design(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min, distinct, _go_row(go, i),
                out[i])


def _each(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, out):
    """Every design, on this thread (a function of its own: numba's cache does not tell a
    parallel compilation of one function from a serial one)."""
    for i in range(q.shape[0]):
        _design(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min, distinct, _go_row(go, i),
                out[i])


# ---- the certified search, compiled (analysis/certify.py and bounds.py, one design at a time)
#
# A record holds, at one frequency, z - 1 and every factor and response the bounds need: the
# columns of an (_N_R, .) array, a complex number in each pair of rows (real, imaginary): pair
# k in rows 2 k, 2 k + 1, its modulus in row k of an (_N_M, .) array. Columns, so that the
# loops over the grid vectorise. G_o = N_o / D_o and G_c = N_c / (1 + L) with N_o = G_vc (K_p
# + F) P_p, D_o its denominator and N_c = G_vc (K_p + F) P_t: a crossing of |G_o| or |G_c| is
# certified as one of |N_o|^2 - |D_o|^2 or |N_c|^2 - |1 + L|^2 / 2, whose bounds need no
# quotient (a quotient's bound is loose where its denominator is small, near a resonance).
(_X, _PT, _PPOS, _PVEL, _L, _FWD, _SAT, _GC, _GO, _DEN, _NGO, _NGC, _OPL) = range(13)
_R_L, _R_SAT, _R_GC, _R_GO = 2 * _L, 2 * _SAT, 2 * _GC, 2 * _GO
_N_M = 13
_N_R = 2 * _N_M
# the bounds of an interval (rows): sup |F|, sup |F'|, sup |F''| of L, G_sat, N_o, D_o, N_c and
# 1 + L
_B_L, _B_SAT, _B_NGO, _B_DEN, _B_NGC, _B_OPL = range(0, 18, 3)
_N_B = 18
#: bisection depth: 2^-64 of a grid interval is far below the tolerance (certify.MAX_ROUNDS)
_MAX_DEPTH = 64
# what becomes of an interval: _UNRESOLVED is one that could not be certified (too small to
# split, without a finite bound, or past the budget), taken as its ends show it
_NONE, _BRACKET, _SPLIT, _UNRESOLVED = 0, 1, 2, 3
_SLACK = certify.SLACK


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


def _grid_records(p, delay, th, rr, mm):
    """The records of the grid th (:func:`_grid_trig`, then one vectorised loop)."""
    x = _grid_trig(th, delay)
    for j in range(th.size):
        _record(p, x[0, j], x[1, j], x[2, j], x[3, j], rr, mm, j)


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


def _end_value(kind, rr, j, certified, nyquist):
    """The certified function (:func:`_certified_value`) or the searched one at the record in
    column j; an imaginary part is 0 at the Nyquist end (``nyquist``: the response is real
    there, and metrics._margins counts that end apart)."""
    if (kind == _IMAG_L or kind == _IMAG_GO) and nyquist:
        return 0.0
    return _certified_value(kind, rr, j) if certified else _function(kind, rr, j)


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


def _real_value(kind, rr, j):
    """The real part that goes with an imaginary search: Re L, or Re N_o conj(D_o)."""
    if kind == _IMAG_L:
        return rr[_R_L, j]
    return rr[2 * _NGO, j] * rr[2 * _DEN, j] + rr[2 * _NGO + 1, j] * rr[2 * _DEN + 1, j]


def _squared(bd, k, j):
    """(M1, M2) of |X|^2 from X's bounds at row k (metrics._modulus_squared)."""
    v0, v1, v2 = bd[k, j], bd[k + 1, j], bd[k + 2, j]
    return 2.0 * v0 * v1, 2.0 * (v1 * v1 + v0 * v2)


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


def _modulus(x, y):
    """|x + j y| as sqrt(x^2 + y^2): libm's hypot guards against an overflow these moduli
    cannot reach, at several times the cost."""
    return math.sqrt(x * x + y * y)


def _fmin(a, b):
    """np.fmin: the smaller, ignoring a NaN."""
    return b if (b < a or a != a) else a


def _fmax(a, b):
    """np.fmax: the larger, ignoring a NaN."""
    return b if (b > a or a != a) else a


def _bmul(x0, x1, x2, y0, y1, y2):
    """bounds.Bound.__mul__, the product rule."""
    return x0 * y0, x1 * y0 + x0 * y1, x2 * y0 + 2.0 * x1 * y1 + x0 * y2


def _tighten(x0, x1, x2, rr, mm, r, ia, ib, h):
    """bounds.tighten: sup |X| no more than X's values at the ends allow (X the records' pair
    r, in columns ia and ib); and sup |X'| no more than |X(b) - X(a)| / h + sup |X''| h / 2,
    as X(b) - X(a) is the integral of X', which moves by at most sup |X''| |t - x|."""
    ma, mb = mm[r, ia], mm[r, ib]
    x1 = _fmin(x1, _modulus(rr[2 * r, ib] - rr[2 * r, ia], rr[2 * r + 1, ib] - rr[2 * r + 1, ia])
               / h + 0.5 * x2 * h)
    return _fmin(x0, _fmin(max(ma, mb) + x2 * h * h / 8.0, 0.5 * (ma + mb + x1 * h))), x1, x2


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


def _term(ar, inv):
    """bounds.modal_bound's terms of one pole: residue modulus ``ar``, 1 / distance ``inv``."""
    if not ar > 0.0:
        return 0.0, 0.0, 0.0
    return ar * inv, ar * inv * inv, ar * (inv * inv + 2.0 * inv * inv * inv)


def _arc(c, k, a, b, xar, xai, xbr, xbi):
    """1 / bounds.arc_distance of pole k of the design's constants ``c`` (its angle, radial
    distance and 1 - pole in c[4 k: 4 k + 4]) to the arc [a, b], z - 1 at its ends given."""
    phi, radial, gr, gi = c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]
    ends = min(_modulus(xar + gr, xai + gi), _modulus(xbr + gr, xbi + gi))
    return 1.0 / (radial if (phi >= a) & (phi <= b) else ends)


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


def _grid_bounds(p, delay, c, th, rr, mm, bnd):
    """The bounds of every grid interval (one loop, vectorised)."""
    n = float(delay)
    for j in range(th.size - 1):
        _bounds(p, n, c, th[j], th[j + 1], rr, mm, j, j + 1, bnd, j)


def _copy_column(src, i, dst, k):
    for r in range(src.shape[0]):
        dst[r, k] = src[r, i]


def _record_at(p, delay, th, rr, mm, j):
    """The record of th into column j (libm's trigonometry, as the refinements)."""
    xr, xi, dr, di = _trig(th, delay)
    _record(p, xr, xi, dr, di, rr, mm, j)


def _root_verdict(fa, fb, m1, m2, h, tiny):
    """certify.isolate_roots on one interval: no root (equal signs, and a bound that rules one
    out or f monotone), a bracket of one root (a sign change on which f is monotone, or an
    interval too small to split), or split it."""
    same = _sign(fa) * _sign(fb) > 0
    monotone = abs(fb - fa) > m2 * h * h  # f' has no zero: f' moves by at most m2 h
    if same and (monotone or abs(fa) + abs(fb) > m1 * h
                 or min(abs(fa), abs(fb)) > m2 * h * h / 8):
        return _NONE
    if not same and (tiny or monotone):
        return _BRACKET
    return _UNRESOLVED if tiny else _SPLIT


def _minimum_verdict(va, vb, m1, m2, h, best, rtol, tiny):
    """certify.certified_minimum on one interval: its lower bound is within ``rtol`` of
    ``best`` (it cannot hold a smaller value), or split it; one too small to split is
    unresolved unless its lower bound is within certify.SLACK of ``best``."""
    floor = best - (rtol * abs(best) + 1e-300)
    lower = max(0.5 * (va + vb - m1 * h), min(va, vb) - m2 * h * h / 8)
    if lower >= floor:
        return _NONE
    if not tiny:
        return _SPLIT
    return _NONE if lower >= best - (_SLACK * abs(best) + 1e-300) else _UNRESOLVED


def _too_small(a, b, m2, depth, used, rtol, budget):
    """An interval not to split: narrower than rtol (relative), past the depth limit, or past
    the budget of bisections. One without a finite bound is split: the kernel's designs all
    have a modal form, and a bound is infinite only where an interval is too wide for the
    lower bound of |1 + L| to stay above 0 (G_sat's quotient), which a narrower one cures."""
    return not (b - a > rtol * b) or depth >= _MAX_DEPTH or used >= budget


def _grown(kinds, br, nb):
    """The bracket arrays, twice as long when full."""
    if nb < kinds.size:
        return kinds, br
    k2 = np.empty(2 * kinds.size, np.int64)
    b2 = np.empty((2 * kinds.size, 4))
    k2[:nb] = kinds[:nb]
    b2[:nb] = br[:nb]
    return k2, b2


def _descend(kind, j, th, rr, mm, bnd, p, delay, c, work, rtol, budget, best, kinds, br, nb):
    """Grid interval j searched depth first: for the roots of ``kind`` (certify.isolate_roots,
    each certified root a bracket) or, for _MODULUS and _PEAK, its minimum below ``best``
    (certify.certified_minimum). ``work`` holds the stack of intervals (a, b, the certified
    function at both, depth, the columns of their ends' records), the records (a stack too:
    an interval's records were made before its midpoint's, so those made after an interval's
    newer end belong to finished intervals), a bounds column and the count of intervals left
    unresolved (:data:`_UNRESOLVED`). Returns (nb, kinds, br, best)."""
    st, sr, sm, scratch, misses = work
    minimum = kind == _MODULUS or kind == _PEAK
    n, end = float(delay), th[th.size - 1]
    for k, col in ((0, j), (1, j + 1)):
        _copy_column(rr, col, sr, k)
        _copy_column(mm, col, sm, k)
    st[0, 0], st[0, 1], st[0, 4], st[0, 5], st[0, 6] = th[j], th[j + 1], 0.0, 0.0, 1.0
    st[0, 2] = _certified_value(kind, sr, 0)
    st[0, 3] = _end_value(kind, sr, 1, True, th[j + 1] == end)
    top, used = 1, 0
    while top > 0:
        top -= 1
        a, b, fa, fb, depth = st[top, 0], st[top, 1], st[top, 2], st[top, 3], st[top, 4]
        ia, ib = int(st[top, 5]), int(st[top, 6])
        new = max(ia, ib) + 1  # the next free record
        if depth == 0.0:
            m1, m2 = _of_bound(kind, bnd, j)
        else:
            _bounds(p, n, c, a, b, sr, sm, ia, ib, scratch, _runtime(0))
            m1, m2 = _of_bound(kind, scratch, 0)
        tiny = _too_small(a, b, m2, depth, used, rtol, budget)
        if minimum:
            verdict = _minimum_verdict(fa, fb, m1, m2, b - a, best, rtol, tiny)
        else:
            verdict = _root_verdict(fa, fb, m1, m2, b - a, tiny)
        if verdict == _BRACKET:  # the searched function's values at its ends, for _roots
            kinds, br = _grown(kinds, br, nb)
            nb = _append(kind, a, b, _function(kind, sr, ia),
                         _end_value(kind, sr, ib, False, b == end), kinds, br, nb)
        elif verdict == _UNRESOLVED:
            misses[0] += 1.0
        elif verdict == _SPLIT:
            m = 0.5 * (a + b)
            _record_at(p, delay, m, sr, sm, new)
            fm = _certified_value(kind, sr, new)
            st[top, 0], st[top, 2], st[top, 4], st[top, 5] = m, fm, depth + 1.0, new  # right
            top += 1
            st[top, 0], st[top, 1], st[top, 2], st[top, 3] = a, m, fa, fm  # left, taken first
            st[top, 4], st[top, 5], st[top, 6] = depth + 1.0, ia, new
            top += 1
            used += 1
            best = min(best, fm)
    return nb, kinds, br, best


def _grid_values(kind, rr, certified, v):
    """The certified function of ``kind`` (:func:`_certified_value`) or the searched one at
    every grid point into v; an imaginary part is 0 at the Nyquist end (:func:`_end_value`)."""
    f = rr.shape[1]
    for j in range(f):
        v[j] = _end_value(kind, rr, j, certified, j == f - 1)


def _grid_slopes(kind, bnd, m1, m2):
    """(M1, M2) of the certified function of ``kind`` on every grid interval (:func:`_of_bound`)."""
    for j in range(bnd.shape[1]):
        m1[j], m2[j] = _of_bound(kind, bnd, j)


def _real_part_may_be_negative(kind, rr, th, m1, m2, keep):
    """metrics._margins, certified: the intervals on which the real part that goes with the
    imaginary search ``kind`` (:func:`_real_value`; m1, m2 the bounds of the imaginary part,
    which are the response's) is not proved positive into keep; the others hold no phase
    crossing that counts."""
    for j in range(th.size - 1):
        ra, rb, h = _real_value(kind, rr, j), _real_value(kind, rr, j + 1), th[j + 1] - th[j]
        keep[j] = not max(0.5 * (ra + rb - m1[j] * h), min(ra, rb) - m2[j] * h * h / 8) > 0


def _grid_minimum(kind, v, th, p, delay, distinct):
    """The grid's refined minimum of ``kind`` (v on the grid; :func:`_minimum`), or the grid's
    smallest value where it has no local minimum: where the certified minimum starts."""
    best = _minimum(kind, v, th, p, delay, distinct)
    for j in range(v.size):
        if v[j] < best or best != best:
            best = v[j]
    return best


def _bandwidth_keep(v, keep):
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


def _certified_crossings(th, rr, mm, bnd, p, delay, c, work, rtol, budget):
    """Every crossing of L and G_o and the bandwidth's, each certified alone in a bracket:
    (kinds, br, nb, the first dip's index)."""
    f = th.size
    kinds = np.empty(4 * f + 1, np.int64)
    br = np.empty((4 * f + 1, 4))
    keep = np.ones(f - 1, np.bool_)
    g, v, m1, m2 = np.empty(f), np.empty(f), np.empty(f - 1), np.empty(f - 1)
    nb, dip = _runtime(0), f - 1
    for kind in (_GAIN_L, _IMAG_L, _GAIN_GO, _IMAG_GO, _BANDWIDTH):
        _grid_values(kind, rr, True, g)
        _grid_values(kind, rr, False, v)
        _grid_slopes(kind, bnd, m1, m2)
        if kind == _IMAG_L or kind == _IMAG_GO:
            _real_part_may_be_negative(kind, rr, th, m1, m2, keep)
        elif kind == _BANDWIDTH:
            dip = _bandwidth_keep(g, keep)
        else:
            keep[:] = True
        for j in range(f - 1):  # the grid's intervals here, only the split ones descended
            if not keep[j]:
                continue
            verdict = _root_verdict(g[j], g[j + 1], m1[j], m2[j], th[j + 1] - th[j],
                                    _too_small(th[j], th[j + 1], m2[j], 0.0, 0, rtol, budget))
            if verdict == _BRACKET:
                kinds, br = _grown(kinds, br, nb)
                nb = _append(kind, th[j], th[j + 1], v[j], v[j + 1], kinds, br, nb)
            elif verdict == _UNRESOLVED:
                work[4][0] += 1.0
            elif verdict == _SPLIT:
                nb, kinds, br, _ = _descend(kind, j, th, rr, mm, bnd, p, delay, c, work,
                                            rtol, budget, np.nan, kinds, br, nb)
    return kinds, br, nb, dip


def _certified_minimum(kind, th, rr, mm, bnd, p, delay, c, work, rtol, budget, distinct):
    """The minimum of ``kind`` over the frequencies, certified to ``rtol``: from the grid's
    refined minimum, every grid interval whose bound allows a smaller value descended."""
    f = th.size
    v, m1, m2 = np.empty(f), np.empty(f - 1), np.empty(f - 1)
    _grid_values(kind, rr, False, v)
    _grid_slopes(kind, bnd, m1, m2)
    best = _grid_minimum(kind, v, th, p, delay, distinct)
    kinds, br = np.empty(0, np.int64), np.empty((0, 4))  # no brackets: a minimum
    for j in range(f - 1):
        verdict = _minimum_verdict(v[j], v[j + 1], m1[j], m2[j], th[j + 1] - th[j], best, rtol,
                                   _too_small(th[j], th[j + 1], m2[j], 0.0, 0, rtol, budget))
        if verdict == _UNRESOLVED:
            work[4][0] += 1.0
        elif verdict == _SPLIT:
            _, _, _, best = _descend(kind, j, th, rr, mm, bnd, p, delay, c, work, rtol,
                                     budget, best, kinds, br, _runtime(0))
    return best


def _design_certified(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, rtol,
                      budget, out):
    """:func:`_design` with every grid interval certified (metrics._frequency_metrics with
    search="certified"), bounded from the loop's factors."""
    p, th = _stable_grid(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, go, out)
    f = th.size
    if f == 0:  # unstable
        return
    rr, mm, bnd = np.empty((_N_R, f)), np.empty((_N_M, f)), np.empty((_N_B, f - 1))
    _grid_records(p, delay, th, rr, mm)
    c = _constants(p)
    _grid_bounds(p, delay, c, th, rr, mm, bnd)
    work = (np.empty((_MAX_DEPTH + 4, 7)), np.empty((_N_R, _MAX_DEPTH + 4)),
            np.empty((_N_M, _MAX_DEPTH + 4)), np.empty((_N_B, 1)), np.zeros(1))
    kinds, br, nb, dip = _certified_crossings(th, rr, mm, bnd, p, delay, c, work, rtol, budget)
    roots = np.empty(nb)
    at_root = np.empty(nb, np.complex128)
    _roots(kinds, br, nb, p, delay, roots, at_root)
    bw = np.inf
    for k in range(nb):
        if kinds[k] == _BANDWIDTH:
            bw = min(bw, roots[k])
    _margins(_runtime(_GAIN_L), kinds, roots, at_root, nb, rr[_R_L], rr[_R_L + 1], th, p, out,
             _runtime(0))
    _margins(_runtime(_GAIN_GO), kinds, roots, at_root, nb, rr[_R_GO], rr[_R_GO + 1], th, p,
             out, _runtime(6))
    mod = _certified_minimum(_runtime(_MODULUS), th, rr, mm, bnd, p, delay, c, work, rtol,
                             budget, distinct)
    peak = _certified_minimum(_runtime(_PEAK), th, rr, mm, bnd, p, delay, c, work, rtol, budget,
                              distinct)
    out[12], out[13] = math.sqrt(mod), math.sqrt(-peak)
    _bandwidth_and_circle(p, delay, bw if bw < np.inf and dip > 0 else np.nan, out)
    out[_O_CERTIFIED] = 1.0 if work[4][0] == 0.0 else 0.0


def _all_certified(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, rtol,
                   budget, out):
    """Every design, certified, over the cores."""
    for i in _prange(q.shape[0]):
        _design_certified(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min,
                          distinct, _go_row(go, i), rtol, budget, out[i])


def _each_certified(zoh, q, delay, fixed, u, n_cl, n_go, theta_min, distinct, go, rtol,
                    budget, out):
    """Every design, certified, on this thread."""
    for i in range(q.shape[0]):
        _design_certified(zoh[i], q[i], delay, fixed, u, n_cl, n_go, theta_min,
                          distinct, _go_row(go, i), rtol, budget, out[i])


_prange = range  # numba.prange once compiled
_dgeev = None  # LAPACK's dgeev once compiled
_DRIVERS: dict[bool, object] = {}
_PLANT: dict[bool, object] = {}
_CERTIFIED: dict[bool, object] = {}
_GO: dict[bool, object] = {}
_CIRCLES: dict[bool, object] = {}


def _drivers() -> dict[bool, object]:
    """parallel -> the compiled driver, compiled (or loaded from numba's cache) on first use:
    importing this module imports no numba. Without prange: for a sweep's forked workers, as
    GNU OpenMP is not fork-safe."""
    if not _DRIVERS:
        import llvmlite.binding as llvm
        import numba
        from numba import types
        from numba.extending import get_cython_function_address

        # dgeev by a named symbol, not a baked-in address, so that numba can cache the kernel
        llvm.add_symbol("feeddrive_dgeev",
                        get_cython_function_address("scipy.linalg.cython_lapack", "dgeev"))
        space = globals()
        space["_dgeev"] = types.ExternalFunction("feeddrive_dgeev",
                                                 types.void(*([types.voidptr] * 14)))
        space["_prange"] = numba.prange
        options = dict(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
        # the arithmetic of one frequency, inlined into its loops (numba compiles each other
        # function apart, and LLVM does not inline across them)
        for name in ("_abs2", "_cmul", "_cinv", "_reciprocals", "_sin_quadrant", "_zm1", "_trig",
                     "_plant_point",
                     "_controller_point", "_sensors", "_loop", "_forward", "_saturation",
                     "_go_denominator", "_paper_open_loop", "_loop_point", "_point", "_searched",
                     "_value", "_next_point"):
            space[name] = numba.njit(inline="always", **options)(space[name])
        for name in ("_cexpm1", "_phi1", "_phi2", "_eigenvector", "_inverse3", "_plant_one",
                     "_lapack_eigvals", "_balance", "_hessenberg", "_small_subdiagonal",
                     "_two_roots", "_sweep_start", "_sweep", "_hqr", "_eigvals",
                     "_grid_responses", "_responses", "_evaluated", "_runtime", "_sign", "_roots",
                     "_trig_into", "_root_values",
                     "_brent", "_cluster", "_feature", "_sharpest", "_merge", "_sorted_runs",
                     "_grid",
                     "_append", "_crossing_brackets", "_bandwidth_bracket", "_margins",
                     "_minimum", "_params", "_stability", "_loop_matrix", "_stable_grid", "_go_eigvals",
                     "_go_poles", "_go_row",
                     "_bandwidth_and_circle", "_circle", "_circle_of", "_design"):
            space[name] = numba.njit(**options)(space[name])
        for name in ("_function", "_end_value", "_certified_value", "_real_value", "_squared",
                     "_of_bound", "_modulus", "_fmin",
                     "_fmax", "_bmul", "_tighten", "_lower_modulus", "_term", "_arc",
                     "_plant_bounds", "_copy_column", "_root_verdict",
                     "_minimum_verdict", "_too_small", "_record_at"):
            space[name] = numba.njit(inline="always", **options)(space[name])
        for name in ("_record", "_bounds", "_grid_trig", "_grid_records", "_constants",
                     "_grid_bounds", "_grown", "_descend",
                     "_grid_values", "_grid_slopes", "_real_part_may_be_negative",
                     "_grid_minimum", "_bandwidth_keep",
                     "_certified_crossings", "_certified_minimum", "_design_certified"):
            space[name] = numba.njit(**options)(space[name])
        _DRIVERS[True] = numba.njit(parallel=True, **options)(_all)
        _DRIVERS[False] = numba.njit(**options)(_each)
        _CERTIFIED[True] = numba.njit(parallel=True, **options)(_all_certified)
        _CERTIFIED[False] = numba.njit(**options)(_each_certified)
        _PLANT[True] = numba.njit(parallel=True, **options)(_plant_all)
        _PLANT[False] = numba.njit(**options)(_plant_each)
        _GO[True] = numba.njit(parallel=True, **options)(_go_poles_all)
        _GO[False] = numba.njit(**options)(_go_poles_each)
        _CIRCLES[True] = numba.njit(parallel=True, **options)(_circles_all)
        _CIRCLES[False] = numba.njit(**options)(_circles_each)
    return _DRIVERS


def discretize_flat(a3: np.ndarray, b3: np.ndarray, t: np.ndarray, parallel: bool = True
                    ) -> DiscretePlant:
    """The ZOH plant (Eq. 9) of a 1-D batch compiled, over every core when ``parallel``: the
    stage :func:`feeddrive.model.plant.discretize` takes as ``stage``. The velocity blocks'
    eigenvalues by the kernel's QR iteration, their eigenvectors as cross products of two rows
    of A - s I, the basis' inverse by its adjugate; designs whose basis is ill-conditioned get
    (A_d, B_d) from expm, as in numpy. The numpy stage stays the reference
    (``tests/test_kernel.py``)."""
    n = t.size
    a3, b3, t = (np.ascontiguousarray(v, dtype=float) for v in (a3, b3, t))
    out = {k: np.empty((n, 3), complex) for k in ("poles_s", "lam", "gap", "rho", "sigma")}
    out.update(bx=np.empty(n, complex), ad=np.empty((n, 4, 4)), bd=np.empty((n, 4)),
               antiresonance=np.empty(n, complex), modal=np.empty(n, np.bool_))
    _drivers()
    with announce("the plant's discretisation", COMPILE_SECONDS, in_cache(_PLANT[parallel])):
        _PLANT[parallel](a3, b3, t, plant_mod._ILL_CONDITIONED, out["poles_s"], out["lam"],
                         out["gap"], out["rho"], out["sigma"], out["bx"], out["ad"], out["bd"],
                         out["antiresonance"], out["modal"])
    for (i,) in np.argwhere(~out["modal"]):  # only the ill-conditioned designs
        out["ad"][i], out["bd"][i] = plant_mod.zoh_expm(a3[i], b3[i], float(t[i]))
    return DiscretePlant(sampling_period=t, **out)


def _table(plant: DiscretePlant, ctrl: DiscreteController, radius, feed) -> np.ndarray:
    """The per-design table the kernel reads (the _P_ columns), (n, _N_P): each column written
    in place (complex values as real, imaginary pairs)."""
    n = plant.shape[0]
    table = np.empty((n, _N_P))
    for col, v in ((_P_GAP, plant.gap), (_P_RHO, plant.rho), (_P_SIGMA, plant.sigma)):
        v = np.broadcast_to(v, (n, 3))
        table[:, col:col + 6:2], table[:, col + 1:col + 6:2] = v.real, v.imag
    k = np.argmax(np.abs(plant.poles_s.imag), axis=-1)
    res = np.take_along_axis(plant.lam, k[:, None], axis=-1)[:, 0]
    t = np.broadcast_to(ctrl.sampling_period, n)
    for col, v in ((_P_BX, plant.bx), (_P_RES, res), (_P_ANTI, plant.antiresonance)):
        table[:, col], table[:, col + 1] = np.real(v), np.imag(v)
    for col, v in ((_P_T, t), (_P_KP, ctrl.kp), (_P_KV, ctrl.kv),
                   (_P_GKI, (t / ctrl.tau_vi) * ctrl.ki), (_P_OMP, ctrl.one_minus_pole),
                   (_P_KF, ctrl.kf), (_P_POS, ctrl.position_from_motor),
                   (_P_VEL, ctrl.velocity_from_motor), (_P_RADIUS, radius), (_P_FEED, feed)):
        table[:, col] = v
    return table


def _zoh_rows(plant: DiscretePlant, ctrl: DiscreteController) -> np.ndarray:
    """The rows the kernel builds each design's loop matrices from (the _Z_ columns): A_d,
    B_d and the integrator's pole, (n, _N_Z)."""
    n = plant.shape[0]
    rows = np.empty((n, _N_Z))
    rows[:, _Z_AD:_Z_BD] = np.broadcast_to(plant.ad, (n, 4, 4)).reshape(n, 16)
    rows[:, _Z_BD:_Z_POLE] = np.broadcast_to(plant.bd, (n, 4))
    rows[:, _Z_POLE] = np.broadcast_to(ctrl.pole, n)
    return rows


def _fixed_grid() -> np.ndarray:
    """The design-independent part of the grid, sorted and clipped."""
    return np.sort(np.clip(np.concatenate([grid._BASE, grid._NYQUIST]), grid.THETA_MIN, np.pi))


def go_poles(plant: DiscretePlant, ctrl: DiscreteController, parallel: bool = True
             ) -> np.ndarray:
    """The poles of the paper's G_o loop (K_p = 0, the velocity sensor's row c_vel - K_f
    c_pos; Eq. 12's structure) of a 1-D batch, (n, 6 + delay), z = 1 first; compiled. They do
    not depend on K_p: a grid that varies K_p computes them once for every K_p (evaluation's
    ``_closed_loop``) and hands them to :func:`closed_loop_compiled`."""
    _drivers()
    n = plant.shape[0]
    out = np.empty((n, 6 + int(ctrl.delay)), np.complex128)
    with announce("the G_o poles", COMPILE_SECONDS, in_cache(_GO[parallel])):
        _GO[parallel](_zoh_rows(plant, ctrl), _table(plant, ctrl, np.ones(n), np.ones(n)),
                      int(ctrl.delay), out)
    return out


#: the circle's outputs (:func:`_circle`), a run of OUTPUTS
CIRCLE_OUTPUTS = OUTPUTS[_O_CIRCLE:_O_CIRCLE + 3]


def circle_compiled(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                    feed: np.ndarray, stable: np.ndarray, parallel: bool = True
                    ) -> dict[str, np.ndarray]:
    """The circle's linear predictions (Eqs. 17-18, 28a) of a 1-D batch, compiled: the
    kernel's own (:func:`_circle`), NaN where ``stable`` is False or past the Nyquist
    frequency. For a grid over the circle (feed, radius) whose loop does not vary with it:
    the rest of the kernel runs once per loop (evaluation's ``_closed_loop``). Designs
    without a modal form of the plant are the caller's (their table is not valid)."""
    _drivers()
    out = np.empty((plant.shape[0], len(CIRCLE_OUTPUTS)))
    with announce("the circle's predictions", COMPILE_SECONDS, in_cache(_CIRCLES[parallel])):
        _CIRCLES[parallel](_table(plant, ctrl, radius, feed), int(ctrl.delay),
                           np.ascontiguousarray(stable, dtype=np.bool_), out)
    return {k: out[:, i] for i, k in enumerate(CIRCLE_OUTPUTS)}


def closed_loop_compiled(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                         feed: np.ndarray, parallel: bool = True, search: str = "certified",
                         go: np.ndarray | None = None
                         ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The closed-loop metrics of a 1-D batch by the compiled kernel, over every core when
    ``parallel`` (else on this thread: a sweep's forked workers); ``search`` "grid" or
    "certified" (then bounded from the loop's factors, :func:`_bounds`); ``go`` the designs'
    G_o poles where they are known (:func:`go_poles`), else the kernel computes them.

    Returns the metrics (the keys of the numpy stages' output) and the indices of the
    designs the kernel left to numpy (no modal form of the plant).
    """
    q = _table(plant, ctrl, radius, feed)
    fixed = _fixed_grid()
    out = np.empty((q.shape[0], _N_OUT))
    go = (np.empty((0, 6 + int(ctrl.delay)), np.complex128) if go is None
          else np.ascontiguousarray(go, dtype=np.complex128))
    args = (_zoh_rows(plant, ctrl), q, int(ctrl.delay), fixed, grid._CLUSTER_U,
            grid._N_CL_CLUSTERS, grid._N_GO_CLUSTERS, grid.THETA_MIN, DISTINCT, go)
    _drivers()
    driver = (_CERTIFIED if search == "certified" else _DRIVERS)[parallel]
    with announce(f"the {search} frequency search", COMPILE_SECONDS, in_cache(driver)):
        if search == "certified":
            driver(*args, certify.RTOL, BUDGET, out)
        else:
            driver(*args, out)
    metrics = {k: np.full(out.shape[0], np.nan) for k in NAN_ON_UNSTABLE}  # as the numpy stages
    metrics.update({k: out[:, i] for i, k in enumerate(OUTPUTS) if not k.startswith("_")})
    metrics["stable"] = metrics["stable"] > 0.5
    metrics["certified"] = metrics["certified"] > 0.5
    return metrics, np.nonzero(~np.asarray(plant.modal, dtype=bool))[0]
