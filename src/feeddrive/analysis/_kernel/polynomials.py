"""The loop as polynomials in w = (z - 1)/(z + 1), each coefficient with a rounding radius.

On the unit circle w = j v, v = tan(theta/2). Every response of the loop is a ratio of real
polynomials in w built here from the plant's modal data (1 - lambda_k, residues, 1 - |lambda_k|^2
as -expm1(2 Re(s_k) T)) and the controller's gains, never from lambda or z themselves: near
z = 1, where the poles and the crossovers of a servo loop lie, a polynomial in z keeps none of
its digits (docs/model.md, "The guarantee"). A searched function of theta is then a real
polynomial in u = v^2 = tan^2(theta/2) made of the even and odd parts of those in w
(:func:`even_odd`): |P(jv)|^2 = E(u)^2 + u O(u)^2.

Every coefficient carries a radius that bounds its rounding error, propagated through each
operation by the standard bounds of floating-point arithmetic (unit roundoff ``UNIT`` = 2^-53;
a sum of m rounded products is within gamma_m of the sum of their moduli, gamma_m = m u / (1 - m
u)), the radii themselves rounded up (``UP``). The inputs (the modal data and the gains) are
taken as exact: the proof is of the loop they define. ``tests/test_polynomial_search.py`` holds
the radii against 50-digit arithmetic (mpmath) on adversarial designs.

Degrees follow from the design: the plant's modal poles (3, or 4 with the drive's current loop;
``P_NPOLES``), the computation delay n and
an optional drive between the controller's output and the plant (a ratio of polynomials in w,
its degree free), so that a loop with more states is the same code.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`); every function is plain
Python until :func:`._compiled.build` compiles it.
"""

from __future__ import annotations

import numpy as np

from ..._compiled import compiled
from ._layout import (
    P_BX,
    P_GAP,
    P_GKI,
    P_KF,
    P_KP,
    P_KV,
    P_NPOLES,
    P_OMP,
    P_POS,
    P_RHO,
    P_SIGMA,
    P_T,
    P_VEL,
)

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["UNIT", "UP", "at_w", "binomial_power", "cross", "degree_of", "difference", "even_odd",
           "gamma", "lin", "linear", "loop_polynomials", "modulus_squared", "mul",
           "plant_polynomials", "pole_factor", "ratio_at", "residue_factor", "scalar", "sensor",
           "shift"]

#: the unit roundoff of binary64
UNIT = 2.0 ** -53
#: every computed radius is multiplied by this: it covers the rounding of the radius' own
#: arithmetic (a few dozen operations of relative error UNIT each) many times over
UP = 1.0 + 1e-12


@compiled(inline=True)
def gamma(m):
    """gamma_m = m u / (1 - m u): the relative bound of m rounded operations in a row."""
    return m * UNIT / (1.0 - m * UNIT)


@compiled
def mul(a, ra, b, rb):
    """The product of two polynomials (ascending coefficients, radii): each coefficient a
    sum of at most min(len) rounded products, so within gamma_(m+1) of the sum of their
    moduli, besides the inputs' radii carried through."""
    na, nb = a.size, b.size
    c, rc, mag = np.zeros(na + nb - 1), np.zeros(na + nb - 1), np.zeros(na + nb - 1)
    for i in range(na):
        for j in range(nb):
            c[i + j] += a[i] * b[j]
            mag[i + j] += abs(a[i] * b[j])
            rc[i + j] += abs(a[i]) * rb[j] + ra[i] * abs(b[j]) + ra[i] * rb[j]
    g = gamma(min(na, nb) + 1)
    for k in range(c.size):
        rc[k] = (rc[k] + g * mag[k]) * UP
    return c, rc


@compiled
def lin(alpha, a, ra, beta, b, rb):
    """alpha a + beta b of two polynomials, alpha and beta exact: two products and a sum,
    rounded (3 u of the moduli)."""
    n = max(a.size, b.size)
    c, rc = np.zeros(n), np.zeros(n)
    for k in range(n):
        x = alpha * a[k] if k < a.size else 0.0
        y = beta * b[k] if k < b.size else 0.0
        r = (abs(alpha) * ra[k] if k < a.size else 0.0) + (abs(beta) * rb[k] if k < b.size
                                                           else 0.0)
        c[k] = x + y
        rc[k] = (r + gamma(2) * (abs(x) + abs(y))) * UP
    return c, rc


@compiled
def shift(a, ra):
    """w a(w): exact."""
    c, rc = np.zeros(a.size + 1), np.zeros(a.size + 1)
    c[1:], rc[1:] = a, ra
    return c, rc


@compiled
def scalar(x, rx):
    """A constant polynomial."""
    return np.array([x]), np.array([rx])


@compiled
def linear(c0, r0, c1, r1):
    """c0 + c1 w."""
    return np.array([c0, c1]), np.array([r0, r1])


@compiled
def binomial_power(sign, n):
    """(1 + sign w)^n, exact (binomial coefficients, small integers)."""
    c = np.zeros(n + 1)
    c[0] = 1.0
    for m in range(n):
        for k in range(m + 1, 0, -1):
            c[k] += sign * c[k - 1]
    return c, np.zeros(n + 1)


@compiled
def pole_factor(p, omr, k):
    """Pole k's factor of the common denominator, (z - lambda_k)(1 - w) = g + (2 - g) w with
    g = 1 - lambda_k, real for a real pole; for a complex pole (Im g > 0) the real quadratic of
    the pair, |g|^2 + 2 (1 - |lambda|^2) w + |2 - g|^2 w^2 (1 - |lambda|^2 from ``omr``, where
    2 Re g - |g|^2 would cancel). None (an empty array) for the pair's other member."""
    gr, gi = p[P_GAP + 2 * k], p[P_GAP + 2 * k + 1]
    if gi < 0:
        return np.empty(0), np.empty(0)
    if gi == 0:
        return linear(gr, 0.0, 2.0 - gr, UNIT * abs(2.0 - gr))
    hr = 2.0 - gr
    g2, h2 = gr * gr + gi * gi, hr * hr + gi * gi
    c = np.array([g2, 2.0 * omr[k], h2])
    rc = np.array([gamma(2) * g2, 0.0, (gamma(3) * h2 + 2.0 * UNIT * abs(hr) * abs(hr))])
    return c, rc * UP


@compiled
def residue_factor(p, col, k):
    """Pole k's residue (``col`` the table's residues: rho or sigma) over its factor, times
    that factor: rho (real pole), or the pair's rho (conj(g) + (2 - conj(g)) w) + conj(.),
    2 Re(rho conj g) + 2 Re(rho (2 - conj g)) w."""
    gr, gi = p[P_GAP + 2 * k], p[P_GAP + 2 * k + 1]
    cr, ci = p[col + 2 * k], p[col + 2 * k + 1]
    if gi == 0:
        return scalar(cr, 0.0)
    hr = 2.0 - gr
    a0, a1 = cr * gr + ci * gi, cr * hr - ci * gi
    r0 = gamma(2) * (abs(cr * gr) + abs(ci * gi))
    r1 = gamma(3) * (abs(cr * hr) + abs(ci * gi))
    return linear(2.0 * a0, 2.0 * r0 * UP, 2.0 * a1, 2.0 * r1 * UP)


@compiled
def plant_polynomials(p, omr):
    """The plant in w: (Q, N_t, N_m) with radii, P_t = (1 - w) N_t / (2 w Q) and P_m = (1 - w)
    N_m / (2 w Q) (Eq. 9's modal form, P_t = (b_x + sum rho_k / (z - lambda_k)) / (z - 1), P_m
    = P_t + sum sigma_k / (z - lambda_k)): Q the product of the poles' factors, N_t = b_x Q + (1
    - w) R, N_m = N_t + 2 w S, R and S the residues' sums over the common denominator."""
    q, rq = np.ones(1), np.zeros(1)
    r, rr = np.zeros(1), np.zeros(1)
    s, rs = np.zeros(1), np.zeros(1)
    for k in range(int(p[P_NPOLES])):
        f, rf = pole_factor(p, omr, k)
        if f.size == 0:
            continue
        a, ra = residue_factor(p, P_RHO, k)
        b, rb = residue_factor(p, P_SIGMA, k)
        # R <- R f + a Q (the new pole's share over the old denominator), then Q <- Q f
        r1, rr1 = mul(r, rr, f, rf)
        r2, rr2 = mul(a, ra, q, rq)
        r, rr = lin(1.0, r1, rr1, 1.0, r2, rr2)
        s1, rs1 = mul(s, rs, f, rf)
        s2, rs2 = mul(b, rb, q, rq)
        s, rs = lin(1.0, s1, rs1, 1.0, s2, rs2)
        q, rq = mul(q, rq, f, rf)
    one_minus_w, zero = binomial_power(-1.0, 1)
    t1, rt1 = mul(one_minus_w, zero, r, rr)
    nt, rnt = lin(p[P_BX], q, rq, 1.0, t1, rt1)
    ws, rws = shift(s, rs)
    nm, rnm = lin(1.0, nt, rnt, 2.0, ws, rws)
    return q, rq, nt, rnt, nm, rnm


@compiled
def sensor(pick, nt, rnt, nm, rnm):
    """The sensor's numerator: N_m where ``pick`` (the motor encoder), else N_t."""
    return (nm, rnm) if pick > 0.5 else (nt, rnt)


@compiled
def loop_polynomials(p, omr, delay, hn, rhn, hd, rhd):
    """Every response of the loop as polynomials in w (coefficients, radii), the drive H =
    hn / hd between the controller's output and the plant ([1] / [1] for none):

    * L = NL / DL, NL = K_v C_n A H_n (1 - w)^(n+1), DL = 2 T w Q C_d H_d (1 + w)^(n+1), with
      G_vc = K_v C_n / C_d and A = K_p T (1 + w) N_pos + 2 w N_vel; N0 = K_v C_n A H_n and D0 =
      2 T w Q C_d H_d are L without the delay's all-pass (|L| = |N0 / D0|);
    * M = NL + DL, the characteristic polynomial: 1 + L = M / DL;
    * G_c = N_c / M, N_c = K_v C_n B H_n (1 - w)^(n+1) N_t, B = K_p T + (K_p T + 2 K_f) w
      (T (1 + w) (K_p + F));
    * G_sat = N_sat / M, N_sat = K_v C_n B 2 w Q H_n (1 + w)^n (G_c / P_t);
    * G_o = N_o / D_o, N_o = K_v C_n B H_n (1 - w)^(n+1) N_pos and D_o = 2 w (T Q C_d H_d (1 +
      w)^(n+1) + K_v C_n H_n (1 - w)^(n+1) (N_vel - K_f N_pos)) (Eq. 10).

    Returns the tuple (N0, D0, NL, DL, M, N_c, N_sat, N_o, D_o), each as (coefficients, radii).
    """
    q, rq, nt, rnt, nm, rnm = plant_polynomials(p, omr)
    npos, rnpos = sensor(p[P_POS], nt, rnt, nm, rnm)
    nvel, rnvel = sensor(p[P_VEL], nt, rnt, nm, rnm)
    t, kv, kf, omp, gki = p[P_T], p[P_KV], p[P_KF], p[P_OMP], p[P_GKI]
    kpt = p[P_KP] * t
    rkpt = UNIT * abs(kpt)
    hi = 2.0 - omp
    cn, rcn = linear(omp + gki, UNIT * abs(omp + gki), hi + gki,
                      UNIT * (abs(hi) + abs(hi + gki)))
    cn, rcn = lin(kv, cn, rcn, 0.0, cn, rcn)  # K_v C_n
    cd, rcd = linear(omp, 0.0, hi, UNIT * abs(hi))
    kb = kpt + 2.0 * kf
    b, rb = linear(kpt, rkpt, kb, rkpt + UNIT * (abs(kb) + 2.0 * abs(kf)))
    # A = K_p T (1 + w) N_pos + 2 w N_vel
    a1, ra1 = mul(np.array([kpt, kpt]), np.array([rkpt, rkpt]), npos, rnpos)
    wv, rwv = shift(nvel, rnvel)
    a, ra = lin(1.0, a1, ra1, 2.0, wv, rwv)
    cnh, rcnh = mul(cn, rcn, hn, rhn)
    n0, rn0 = mul(cnh, rcnh, a, ra)
    wq, rwq = shift(q, rq)
    qcd, rqcd = mul(wq, rwq, cd, rcd)
    qcd, rqcd = mul(qcd, rqcd, hd, rhd)
    d0, rd0 = lin(2.0 * t, qcd, rqcd, 0.0, qcd, rqcd)
    minus, zero_m = binomial_power(-1.0, delay + 1)
    plus, zero_p = binomial_power(1.0, delay + 1)
    nl, rnl = mul(n0, rn0, minus, zero_m)
    dl, rdl = mul(d0, rd0, plus, zero_p)
    m, rm = lin(1.0, nl, rnl, 1.0, dl, rdl)
    fwd, rfwd = mul(cnh, rcnh, b, rb)  # K_v C_n B H_n
    fwd, rfwd = mul(fwd, rfwd, minus, zero_m)
    nc, rnc = mul(fwd, rfwd, nt, rnt)
    no, rno = mul(fwd, rfwd, npos, rnpos)
    plus_n, zero_n = binomial_power(1.0, delay)
    cb, rcb = mul(cn, rcn, b, rb)
    ns, rns = mul(cb, rcb, wq, rwq)
    ns, rns = mul(ns, rns, hn, rhn)
    ns, rns = mul(ns, rns, plus_n, zero_n)
    ns, rns = lin(2.0, ns, rns, 0.0, ns, rns)
    dv, rdv = lin(1.0, nvel, rnvel, -kf, npos, rnpos)
    e1, re1 = mul(cnh, rcnh, minus, zero_m)
    e1, re1 = mul(e1, re1, dv, rdv)
    e1, re1 = shift(e1, re1)
    e2, re2 = mul(qcd, rqcd, plus, zero_p)  # qcd holds the factor w already
    do, rdo = lin(2.0 * t, e2, re2, 2.0, e1, re1)
    return ((n0, rn0), (d0, rd0), (nl, rnl), (dl, rdl), (m, rm), (nc, rnc), (ns, rns),
            (no, rno), (do, rdo))


@compiled
def even_odd(a, ra):
    """P(jv) = E(u) + j v O(u), u = v^2: the even and odd coefficients with their signs
    (-1)^k, exact."""
    ne, no = (a.size + 1) // 2, a.size // 2
    e, re_, o, ro = np.zeros(max(ne, 1)), np.zeros(max(ne, 1)), np.zeros(max(no, 1)), np.zeros(
        max(no, 1))
    for k in range(a.size):
        s = 1.0 if (k // 2) % 2 == 0 else -1.0
        if k % 2 == 0:
            e[k // 2], re_[k // 2] = s * a[k], ra[k]
        else:
            o[k // 2], ro[k // 2] = s * a[k], ra[k]
    return e, re_, o, ro


@compiled
def modulus_squared(a, ra):
    """|P(jv)|^2 = E^2 + u O^2 as a polynomial in u."""
    e, re_, o, ro = even_odd(a, ra)
    e2, re2 = mul(e, re_, e, re_)
    o2, ro2 = mul(o, ro, o, ro)
    uo2, ruo2 = shift(o2, ro2)
    return lin(1.0, e2, re2, 1.0, uo2, ruo2)


@compiled
def cross(a, ra, b, rb):
    """Im(A(jv) conj(B(jv))) / v = O_A E_B - E_A O_B, a polynomial in u; and Re(A conj B) =
    E_A E_B + u O_A O_B beside it."""
    ea, rea, oa, roa = even_odd(a, ra)
    eb, reb, ob, rob = even_odd(b, rb)
    x, rx = mul(oa, roa, eb, reb)
    y, ry = mul(ea, rea, ob, rob)
    im, rim = lin(1.0, x, rx, -1.0, y, ry)
    x, rx = mul(ea, rea, eb, reb)
    y, ry = mul(oa, roa, ob, rob)
    uy, ruy = shift(y, ry)
    re, rre = lin(1.0, x, rx, 1.0, uy, ruy)
    return im, rim, re, rre


@compiled
def difference(a, ra, scale, b, rb):
    """a - scale b (scale exact or not: its product rounded with the rest)."""
    return lin(1.0, a, ra, -scale, b, rb)


@compiled
def at_w(a, v, degree):
    """A(jv) (v >= 0) as (Re, Im), scaled by v^-degree where v > 1 (Horner in 1/v, so that no
    power of a large v overflows); ``degree`` the same for the numerator and denominator of a
    ratio, whose value the scaling then leaves alone. v = inf gives the top coefficients'."""
    n = a.size
    if v <= 1.0:
        xr, xi = 0.0, 0.0
        for k in range(n - 1, -1, -1):  # (xr + j xi) (j v) + a_k
            xr, xi = -xi * v + a[k], xr * v
        return xr, xi
    y = 0.0 if v == np.inf else 1.0 / v
    # sum_k a_k j^k y^(degree - k): Horner over k ascending in y
    xr, xi = 0.0, 0.0
    for k in range(0, degree + 1):
        c = a[k] if k < n else 0.0
        m = k % 4
        cr = c if m == 0 else (-c if m == 2 else 0.0)
        ci = c if m == 1 else (-c if m == 3 else 0.0)
        xr, xi = xr * y + cr, xi * y + ci
    return xr, xi


@compiled
def degree_of(a):
    """The degree of a: its last nonzero coefficient's index (0 for the zero polynomial)."""
    k = a.size - 1
    while k > 0 and a[k] == 0.0:
        k -= 1
    return k


@compiled
def ratio_at(num, den, v):
    """num(jv) / den(jv) as a complex number (at v = inf, the ratio of the top coefficients
    of equal degree, 0 where the numerator's degree is lower, inf where the denominator's
    is: a torque filter's zero at z = -1)."""
    degree = max(degree_of(num), degree_of(den))
    nr, ni = at_w(num, v, degree)
    dr, di = at_w(den, v, degree)
    if dr == 0.0 and di == 0.0:  # a zero of den (at v = inf: den of lower degree)
        return complex(np.inf, 0.0) if (nr != 0.0 or ni != 0.0) else complex(np.nan, 0.0)
    return complex(nr, ni) / complex(dr, di)
