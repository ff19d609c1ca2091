"""The small eigenvalue problems: balancing, Hessenberg reduction and the double-shift QR
(EISPACK's hqr), LAPACK's ``dgeev`` where they fail their checks.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["balance", "eigvals", "hessenberg", "hqr", "lapack_eigvals", "small_subdiagonal",
           "sweep", "sweep_start", "two_roots"]

_dgeev = None  # LAPACK's dgeev once compiled (_compiled.build)


@compiled
def lapack_eigvals(m):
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


@compiled
def balance(a, n):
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


@compiled
def hessenberg(a, n):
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


@compiled
def small_subdiagonal(a, nn, anorm):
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


@compiled
def two_roots(a, nn, t, wr, wi):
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


@compiled
def sweep_start(a, nn, l, x, y, w):  # noqa: E741 - EISPACK's name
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


@compiled
def sweep(a, nn, l, m, p, q, r):  # noqa: E741 - EISPACK's name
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


@compiled
def hqr(a, n, wr, wi):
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
            l = small_subdiagonal(a, nn, anorm)  # noqa: E741 - EISPACK's name
            if l == nn:  # one root found
                wr[nn], wi[nn] = a[nn, nn] + t, 0.0
                nn -= 1
                break
            if l == nn - 1:  # two roots found
                two_roots(a, nn, t, wr, wi)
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
            m, p, q, r = sweep_start(a, nn, l, x, y, w)
            sweep(a, nn, l, m, p, q, r)
    return True


@compiled
def eigvals(m):
    """Eigenvalues of one small real square matrix: balancing, Hessenberg reduction and the
    double-shift QR iteration in compiled code (a LAPACK call costs some 9 us on a 6 x 6
    matrix, mostly overhead); LAPACK's dgeev where the iteration does not converge or the
    eigenvalues miss the trace (sum of eigenvalues) by more than 1e-10 of its scale."""
    n = m.shape[0]
    a = np.zeros((n + 1, n + 1))
    for i in range(n):
        for j in range(n):
            a[i + 1, j + 1] = m[i, j]
    balance(a, n)
    hessenberg(a, n)
    wr = np.zeros(n + 1)
    wi = np.zeros(n + 1)
    trace = scale = 0.0
    for i in range(n):
        trace += m[i, i]
        scale += abs(m[i, i])
    if hqr(a, n, wr, wi):
        total = size = 0.0
        for i in range(1, n + 1):
            total += wr[i]
            size += math.hypot(wr[i], wi[i])
        if abs(total - trace) <= 1e-10 * (size + scale):
            out = np.empty(n, np.complex128)
            for i in range(n):
                out[i] = complex(wr[i + 1], wi[i + 1])
            return out
    return lapack_eigvals(m)
