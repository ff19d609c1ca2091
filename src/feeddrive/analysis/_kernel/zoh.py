"""The zero-order-hold plant (Eq. 9) of one design: the velocity blocks' modes, the
basis' inverse by its adjugate, (A_d, B_d) in modal form.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled
from .eigen import eigvals

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["cexpm1", "eigenvector", "inverse3", "phi1", "phi2", "plant_all", "plant_each",
           "plant_one"]


_prange = range  # numba.prange once compiled (_compiled.build)


@compiled
def cexpm1(z):
    """e^z - 1 of a complex z, keeping its digits near z = 0 (numpy's expm1 of a complex)."""
    half = math.sin(0.5 * z.imag)
    return complex(math.expm1(z.real) * math.cos(z.imag) - 2.0 * half * half,
                   math.exp(z.real) * math.sin(z.imag))


@compiled
def phi1(x, em1):
    """plant.phi1: (e^x - 1) / x, given em1 = e^x - 1 (:func:`cexpm1`)."""
    return 1.0 + x / 2.0 if abs(x) < 1e-8 else em1 / x


@compiled
def phi2(x, em1):
    """plant.phi2: (e^x - 1 - x) / x^2, given em1 = e^x - 1."""
    if abs(x) < 1e-2:
        return 0.5 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x * (1 / 720 + x / 5040))))
    return (em1 - x) / (x * x)


@compiled
def eigenvector(a, lam, v, k):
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


@compiled
def inverse3(v, out):
    """out = the inverse of the complex 3 x 3 v by its adjugate (NaN where v is singular)."""
    for i in range(3):
        for j in range(3):
            i1, i2, j1, j2 = (j + 1) % 3, (j + 2) % 3, (i + 1) % 3, (i + 2) % 3
            out[i, j] = v[i1, j1] * v[i2, j2] - v[i1, j2] * v[i2, j1]  # cofactor (j, i)
    det = v[0, 0] * out[0, 0] + v[0, 1] * out[1, 0] + v[0, 2] * out[2, 0]
    for i in range(3):
        for j in range(3):
            out[i, j] /= det


@compiled
def plant_one(a3, b3, t, ill_conditioned, s, lam, gap, rho, sigma, bx, ad, bd, anti):
    """plant._discretize_flat of one design into the output rows; False where its eigenvector
    basis is ill-conditioned (then ad, bd are left for expm)."""
    w_t = math.sqrt(max(a3[2, 0], 1e-300))
    scale = (1.0 / w_t, 1.0, 1.0)  # balance the deflection state before the eigensolver
    a_bal = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            a_bal[i, j] = a3[i, j] / scale[i] * scale[j]
    poles = eigvals(a_bal)
    vec = np.empty((3, 3), np.complex128)
    for k in range(3):
        s[k] = poles[k]
        eigenvector(a_bal, poles[k], vec, k)
    for i in range(3):
        for k in range(3):
            vec[i, k] *= scale[i]  # eigenvectors in physical coordinates
    inv = np.empty((3, 3), np.complex128)
    inverse3(vec, inv)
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
        em1 = cexpm1(st)  # once for phi_1, phi_2 and the gap
        p1[k] = phi1(st, em1) * t
        for j in range(3):
            wb[k] += inv[k, j] * b3[j]
        lam[k], gap[k] = np.exp(st), -em1
        bx[0] += vec[2, k] * phi2(st, em1) * t * t * wb[k]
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


@compiled(parallel=True)
def plant_all(a3, b3, t, ill_conditioned, s, lam, gap, rho, sigma, bx, ad, bd, anti, modal):
    """Every design's plant, over the cores."""
    for i in _prange(t.size):
        modal[i] = plant_one(a3[i], b3[i], t[i], ill_conditioned, s[i], lam[i], gap[i], rho[i],
                              sigma[i], bx[i:i + 1], ad[i], bd[i], anti[i:i + 1])


@compiled
def plant_each(a3, b3, t, ill_conditioned, s, lam, gap, rho, sigma, bx, ad, bd, anti, modal):
    """Every design's plant, on this thread."""
    for i in range(t.size):
        modal[i] = plant_one(a3[i], b3[i], t[i], ill_conditioned, s[i], lam[i], gap[i], rho[i],
                              sigma[i], bx[i:i + 1], ad[i], bd[i], anti[i:i + 1])
