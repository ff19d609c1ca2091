"""The certified search on polynomial roots in w (analysis/_kernel/polynomials.py, bernstein.py,
polynomial_search.py) against independent computations: the loop's responses evaluated from
its modal form, the same algebra in 50-digit arithmetic (mpmath) for every rounding radius,
exact subdivisions, polynomials of known roots, dense scans, and the regression designs' dense
reference values."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mpmath
import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import feeddrive as fd
from feeddrive.analysis import _kernel
from feeddrive.analysis._kernel import bernstein, polynomial_search, polynomials
from feeddrive.analysis._kernel._layout import OUTPUTS
from feeddrive.design import make_batch, with_values
from feeddrive.model.controller import controller_from_values, loop_responses
from feeddrive.model.plant import build_plant

from reference import Reference

DATA = Path(__file__).parent / "data"
LIGHT = json.loads((DATA / "lightly_damped.json").read_text())
REGRESSION = {p.stem: fd.load_design(p) for p in sorted((DATA / "regression").glob("*.toml"))}
NONE = (np.ones(1), np.zeros(1), np.ones(1), np.zeros(1))  # no drive: H = 1 / 1


def _loop(design):
    """One design's plant, controller, table row (as the kernel reads it) and 1 - |lambda|^2."""
    b = make_batch(design)
    _, plant = build_plant(b.values, b.reference_diameter)
    ctrl = controller_from_values(b.values)
    plant, ctrl = plant.broadcast_to((1,)), ctrl.broadcast_to((1,))
    q = _kernel._table(plant, ctrl, np.ones(1), np.ones(1))
    return plant, ctrl, tuple(q[0]), _kernel.one_minus_radius_squared(plant, ctrl)[0]


def _designs(lower_axis):
    """Designs of every kind the search must take: the example, a delay of two samples, the
    true PI with full feed-forward (the regression set), the lightly damped loops."""
    out = {"example": lower_axis,
           "delay-2": with_values(lower_axis, {"controller.computation_delay": 2}),
           **REGRESSION}
    out.update({f"light-{i}": with_values(lower_axis, v) for i, v in enumerate(LIGHT)})
    return out


@pytest.fixture(scope="module")
def designs(lower_axis):
    return _designs(lower_axis)


def test_the_polynomials_are_the_loop_s_responses(designs):
    """L, 1 + L, G_c, G_sat and G_o from the polynomials in w against the modal form's
    responses (controller.loop_responses) from 1e-5 rad/sample to the Nyquist end."""
    theta = np.concatenate([np.geomspace(1e-5, 1.0, 60), np.linspace(1.0, np.pi * (1 - 1e-4), 40)])
    for name, design in designs.items():
        plant, ctrl, p, omr = _loop(design)
        (n0, d0, nl, dl, m, nc, ns, no, do) = polynomials.loop_polynomials(
            p, omr, ctrl.delay, *NONE)
        want = loop_responses(plant, ctrl, theta[None, :])
        got = {k: [] for k in ("L", "1+L", "Gc", "Gsat", "Go")}
        for th in theta:
            v = math.tan(0.5 * th)
            got["L"].append(polynomials.ratio_at(nl[0], dl[0], v))
            got["1+L"].append(polynomials.ratio_at(m[0], dl[0], v))
            got["Gc"].append(polynomials.ratio_at(nc[0], m[0], v))
            got["Gsat"].append(polynomials.ratio_at(ns[0], m[0], v))
            got["Go"].append(polynomials.ratio_at(no[0], do[0], v))
        want["1+L"] = 1 + want["L"]
        for k, v in got.items():
            rel = np.abs(np.array(v) - want[k][0]) / np.abs(want[k][0])
            assert rel.max() < 1e-8, (name, k, rel.max())


# ---- the rounding radii against 50 digits ----------------------------------------------------

mpmath.mp.dps = 50


def _mp(c):
    return [mpmath.mpf(float(x)) for x in c]


def _mul(a, b):
    out = [mpmath.mpf(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def _add(a, b, alpha=1, beta=1):
    n = max(len(a), len(b))
    a, b = a + [mpmath.mpf(0)] * (n - len(a)), b + [mpmath.mpf(0)] * (n - len(b))
    return [alpha * x + beta * y for x, y in zip(a, b, strict=True)]


def _shift(a):
    return [mpmath.mpf(0)] + a


def _power(sign, n):
    out = [mpmath.mpf(1)]
    for _ in range(n):
        out = _mul(out, [mpmath.mpf(1), mpmath.mpf(sign)])
    return out


def _mp_loop(p, omr, delay):
    """loop_polynomials' algebra in 50 digits, from the same float inputs, written apart."""
    from feeddrive.analysis._kernel import _layout as lay

    f = lambda k: mpmath.mpf(float(p[k]))  # noqa: E731
    q, r, s = [mpmath.mpf(1)], [mpmath.mpf(0)], [mpmath.mpf(0)]
    for k in range(3):
        gr, gi = f(lay.P_GAP + 2 * k), f(lay.P_GAP + 2 * k + 1)
        rho = (f(lay.P_RHO + 2 * k), f(lay.P_RHO + 2 * k + 1))
        sig = (f(lay.P_SIGMA + 2 * k), f(lay.P_SIGMA + 2 * k + 1))
        if gi < 0:
            continue
        if gi == 0:
            fac, a, b = [gr, 2 - gr], [rho[0]], [sig[0]]
        else:
            fac = [gr**2 + gi**2, 2 * mpmath.mpf(float(omr[k])), (2 - gr) ** 2 + gi**2]
            a = [2 * (rho[0] * gr + rho[1] * gi), 2 * (rho[0] * (2 - gr) - rho[1] * gi)]
            b = [2 * (sig[0] * gr + sig[1] * gi), 2 * (sig[0] * (2 - gr) - sig[1] * gi)]
        r, s = _add(_mul(r, fac), _mul(a, q)), _add(_mul(s, fac), _mul(b, q))
        q = _mul(q, fac)
    nt = _add([f(lay.P_BX) * x for x in q], _mul([mpmath.mpf(1), mpmath.mpf(-1)], r))
    nm = _add(nt, _shift(s), 1, 2)
    npos = nm if p[lay.P_POS] > 0.5 else nt
    nvel = nm if p[lay.P_VEL] > 0.5 else nt
    t, kv, kf, omp, gki = (f(lay.P_T), f(lay.P_KV), f(lay.P_KF), f(lay.P_OMP),
                           f(lay.P_GKI))
    kpt = mpmath.mpf(float(p[lay.P_KP] * p[lay.P_T]))  # the product as the float code rounds it
    cn = [kv * (omp + gki), kv * (2 - omp + gki)]
    cd = [omp, 2 - omp]
    bb = [kpt, kpt + 2 * kf]
    a = _add(_mul([kpt, kpt], npos), _shift(nvel), 1, 2)
    n0 = _mul(cn, a)
    d0 = [2 * t * x for x in _mul(_shift(q), cd)]
    nl, dl = _mul(n0, _power(-1, delay + 1)), _mul(d0, _power(1, delay + 1))
    m = _add(nl, dl)
    fwd = _mul(_mul(cn, bb), _power(-1, delay + 1))
    nc, no = _mul(fwd, nt), _mul(fwd, npos)
    ns = [2 * x for x in _mul(_mul(_mul(cn, bb), _shift(q)), _power(1, delay))]
    e1 = _shift(_mul(_mul(cn, _power(-1, delay + 1)), _add(nvel, npos, 1, -kf)))
    do = _add(_mul(_mul(_shift(q), cd), _power(1, delay + 1)), e1, 2 * t, 2)
    return n0, d0, nl, dl, m, nc, ns, no, do


def _within(c, rc, exact, name):
    """Every float coefficient within its radius of the exact one, the radii no looser than
    1e-9 of the largest coefficient (a bound that says something)."""
    exact = exact + [mpmath.mpf(0)] * (len(c) - len(exact))
    for k, (x, r, e) in enumerate(zip(c, rc, exact, strict=False)):
        assert abs(mpmath.mpf(float(x)) - e) <= mpmath.mpf(float(r)), (name, k, x, r, e)
    assert np.max(rc) <= 1e-9 * np.max(np.abs(c)), name


def test_the_rounding_radii_bound_the_error_of_every_coefficient(designs):
    names = ("N0", "D0", "NL", "DL", "M", "Nc", "Nsat", "No", "Do")
    for label, design in designs.items():
        _, ctrl, p, omr = _loop(design)
        got = polynomials.loop_polynomials(p, omr, ctrl.delay, *NONE)
        exact = _mp_loop(p, omr, ctrl.delay)
        for name, (c, rc), e in zip(names, got, exact, strict=True):
            _within(c, rc, e, f"{label} {name}")
        # and the searched functions in u made of them: |N0|^2 and Im(NL conj DL) / v
        (n0, rn0), (nl, rnl), (dl, rdl) = got[0], got[2], got[3]
        sq, rsq = polynomials.modulus_squared(n0, rn0)
        ev = [x * (-1) ** (k // 2) for k, x in enumerate(exact[0])]
        e_, o_ = ev[0::2], ev[1::2]
        _within(sq, rsq, _add(_mul(e_, e_), _shift(_mul(o_, o_))), f"{label} |N0|^2")
        im, rim, _, _ = polynomials.cross(nl, rnl, dl, rdl)
        sa = [x * (-1) ** (k // 2) for k, x in enumerate(exact[2])]
        sb = [x * (-1) ** (k // 2) for k, x in enumerate(exact[3])]
        want = _add(_mul(sa[1::2], sb[0::2]), _mul(sa[0::2], sb[1::2]), 1, -1)
        _within(im, rim, want, f"{label} Im L")


def _mp_bernstein_product(f, g):
    m, n = len(f) - 1, len(g) - 1
    return [sum(mpmath.binomial(m, i) * mpmath.binomial(n, k - i) / mpmath.binomial(m + n, k)
                * f[i] * g[k - i] for i in range(max(0, k - n), min(m, k) + 1))
            for k in range(m + n + 1)]


def _mp_bernstein_at(b, tau):
    d = len(b) - 1
    return sum(mpmath.binomial(d, k) * tau ** k * (1 - tau) ** (d - k) * b[k]
               for k in range(d + 1))


def test_a_local_square_s_radii_bound_its_rounding():
    """The squares formed on an interval (minimum_of's bound): every Bernstein coefficient
    within its radius of the same algebra in 50 digits, and the polynomial they make equal,
    at random points, to E^2 (1 - t)^(d - 2m) + t (1 - t)^(d - 1 - 2m') O^2 evaluated apart;
    random intervals of both halves, coefficients of mixed signs and magnitudes."""
    rng = np.random.default_rng(5)
    for _ in range(40):
        me, mo = int(rng.integers(1, 6)), int(rng.integers(1, 6))
        e = rng.normal(size=me) * 10.0 ** rng.uniform(-6, 6, me)
        o = rng.normal(size=mo) * 10.0 ** rng.uniform(-6, 6, mo)
        d = max(2 * me - 2, 2 * mo - 1) + int(rng.integers(0, 3))
        half = int(rng.integers(0, 2))
        xa = float(rng.uniform(0, 0.5)) * float(rng.choice([1.0, 1e-6, 1e-12]))
        xb = xa + (0.5 - xa) * float(rng.uniform(1e-9, 1.0))
        work, out, rout = np.empty((6, d + 2)), np.empty(d + 1), np.empty(d + 1)
        polynomial_search.local_square(e, np.zeros(me), o, np.zeros(mo), d, half, xa, xb,
                                        work, out, rout)
        a, b = mpmath.mpf(xa), mpmath.mpf(xb)
        t0, t1, s0, s1 = (a, b, 1 - a, 1 - b) if half == 0 else (1 - a, 1 - b, a, b)
        ee, oo = _mp(e), _mp(o)
        line = lambda c0, c1, j: [c0 ** (j - i) * c1 ** i for i in range(j + 1)]  # noqa: E731
        sq = _mp_bernstein_product(_mp_bernstein_product(ee, ee), line(s0, s1, d - 2 * me + 2))
        so = _mp_bernstein_product(_mp_bernstein_product(oo, oo), line(s0, s1, d - 2 * mo + 1))
        so = _mp_bernstein_product(so, [t0, t1])
        exact = [x + y for x, y in zip(sq, so, strict=True)]
        for k in range(d + 1):
            assert abs(mpmath.mpf(float(out[k])) - exact[k]) <= mpmath.mpf(float(rout[k])), k
        for tau in (mpmath.mpf(0.3), mpmath.mpf(0.8)):
            t, s_ = t0 + (t1 - t0) * tau, s0 + (s1 - s0) * tau
            direct = (_mp_bernstein_at(ee, tau) ** 2 * s_ ** (d - 2 * me + 2)
                      + t * s_ ** (d - 2 * mo + 1) * _mp_bernstein_at(oo, tau) ** 2)
            assert _mp_bernstein_at(exact, tau) == pytest.approx(direct, rel=1e-40)


def test_de_casteljau_s_radii_bound_its_rounding():
    """Subdivisions along random paths (at 1/2 and at the other split points) against the
    same subdivisions done exactly, from coefficients of mixed signs and magnitudes."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        d = int(rng.integers(3, 14))
        b = rng.normal(size=d + 1) * 10.0 ** rng.uniform(-8, 8, d + 1)
        rb = np.zeros(d + 1)
        exact = _mp(b)
        for _ in range(30):
            s = float(rng.choice(bernstein.SPLITS))
            left, rl, right, rr = (np.empty(d + 1) for _ in range(4))
            bernstein.split(b, rb, s, left, rl, right, rr)
            w, lo, hi = list(exact), [], []
            lo.append(w[0])
            hi.append(w[d])
            for m in range(1, d + 1):
                w = [(1 - mpmath.mpf(s)) * w[k] + mpmath.mpf(s) * w[k + 1] for k in range(d - m + 1)]
                lo.append(w[0])
                hi.append(w[-1])
            hi = hi[::-1]
            if rng.uniform() < 0.5:
                b, rb, exact = left, rl, lo
            else:
                b, rb, exact = right, rr, hi
            for x, r, e in zip(b, rb, exact, strict=True):
                assert abs(mpmath.mpf(float(x)) - e) <= mpmath.mpf(float(r))


# ---- roots of known polynomials ---------------------------------------------------------------

def _from_roots(thetas, lead=1.0, extra=()):
    """The polynomial in u with roots tan^2(theta/2) (times ``extra``'s factors, ascending), its
    coefficients rounded from 50 digits with radii of that rounding."""
    c = [mpmath.mpf(lead)]
    for th in thetas:
        c = _mul(c, [-mpmath.tan(mpmath.mpf(th) / 2) ** 2, mpmath.mpf(1)])
    for f in extra:
        c = _mul(c, _mp(f))
    x = np.array([float(v) for v in c])
    return x, polynomials.UNIT * np.abs(x)


@pytest.mark.parametrize("thetas", [[2e-4, 0.3, math.radians(30.965), 2.0, math.pi - 1e-6],
                                    [1e-5, 1e-5 * (1 + 1e-3)], [0.5], [3.14159]])
def test_isolated_roots_are_the_known_ones(thetas):
    c, rc = _from_roots(thetas)
    found, n, misses = polynomial_search.roots_of(c, rc, False)
    assert misses == 0 and n == len(thetas)
    np.testing.assert_allclose(found[:n], thetas, rtol=1e-9)


def test_a_root_under_a_dominant_top_term_is_not_misplaced():
    """(u - u0)(1e12 u^4 + 1): a Newton step from a wide bracket once returned 30.998 deg
    for the root at 30.965 deg, flagged certified; the bracket is narrowed first and closed
    by bisection."""
    at = math.radians(30.965)
    c, rc = _from_roots([at], extra=([1.0, 0.0, 0.0, 0.0, 1e12],))
    found, n, misses = polynomial_search.roots_of(c, rc, False)
    assert (n, misses) == (1, 0)
    assert found[0] == pytest.approx(at, rel=1e-12)


def test_an_exact_root_at_theta_zero_is_stripped():
    """A factor u^2 (a true PI with feed-forward puts one in G_o's functions): the roots in
    the band are found, none at theta = 0, and nothing is left unresolved."""
    c, rc = _from_roots([0.7], extra=([0.0, 0.0, 1.0],))
    assert c[0] == 0.0 and c[1] == 0.0
    found, n, misses = polynomial_search.roots_of(c, rc, False)
    assert (n, misses) == (1, 0) and found[0] == pytest.approx(0.7, rel=1e-12)


def test_a_tangency_is_never_certified():
    """|L| touching 1: a double root, which no sign count can prove; the search says so."""
    c, rc = _from_roots([0.9, 0.9])
    _, _, misses = polynomial_search.roots_of(c, rc, False)
    assert misses > 0


def test_a_top_coefficient_of_rounding_noise_is_the_nyquist_end():
    """Near the Nyquist end the phase function's top coefficient (its value at theta = pi)
    can be rounding noise: its sign open, the crossing it may make within 1e-12 pi of pi is
    the end itself (counted there by the real part's sign), and the roots below are found."""
    c, rc = _from_roots([1.2], extra=([1.0, 2.0],))
    c = np.append(c, 1e-30)
    rc = np.append(rc, 1e-20)
    found, n, misses = polynomial_search.roots_of(c, rc, False, bernstein.X_END_PHASE)
    assert (n, misses) == (1, 0) and found[0] == pytest.approx(1.2, rel=1e-12)
    # where the end starts at 1e-12 pi instead, the open sign leaves a root possible there
    assert polynomial_search.roots_of(c, rc, False)[2] > 0


def test_the_first_root_only():
    c, rc = _from_roots([0.2, 1.1, 2.5])
    found, n, misses = polynomial_search.roots_of(c, rc, True)
    assert (n, misses) == (1, 0) and found[0] == pytest.approx(0.2, rel=1e-12)


def test_a_crossing_is_polished_on_the_response_to_its_last_digits():
    """L = K / ((w + a)(w + b)(w + c)): its gain crossing (a root of a cubic in v^2, solved
    in 50 digits) and its phase crossing (v^2 = ab + bc + ca) from an estimate 1e-6 off in
    their isolating intervals, refined on L itself to 1e-14; an estimate whose interval's
    ends the residual does not bracket is kept."""
    a, b, c, k = 0.02, 0.3, 4.0, 0.05
    den = np.array([a * b * c, a * b + b * c + c * a, a + b + c, 1.0])
    num = np.array([k, 0.0, 0.0, 0.0])
    mp = [mpmath.mpf(x) for x in (a, b, c, k)]
    x2 = mpmath.findroot(lambda y: (mp[0] ** 2 + y) * (mp[1] ** 2 + y) * (mp[2] ** 2 + y)
                         - mp[3] ** 2, 0.001)
    gain_at = float(2 * mpmath.atan(mpmath.sqrt(x2)))
    phase_at = float(2 * mpmath.atan(mpmath.sqrt(mp[0] * mp[1] + mp[1] * mp[2] + mp[2] * mp[0])))
    for kind, at in ((polynomial_search.GAIN, gain_at), (polynomial_search.PHASE, phase_at)):
        got = polynomial_search.polish(kind, num, den, at * (1 + 1e-6), 0.5 * at,
                                         min(2.0 * at, 3.0))
        assert got == pytest.approx(at, rel=1e-14)
    # not bracketed: [2 at, 3 at] holds no crossing, the estimate stays as given
    assert polynomial_search.polish(polynomial_search.GAIN, num, den, 2.5 * gain_at,
                                    2.0 * gain_at, 3.0 * gain_at) == 2.5 * gain_at


# ---- the searched metrics against dense references ------------------------------------------

#: the regression designs' dense-reference values (their headers; tests/reference.py)
REGRESSION_VALUES = {
    "pi_feedforward_table_motor": {"loop_phase_margin_deg": 34.2274729288,
                                   "loop_gain_margin_db": 11.6649721138,
                                   "modulus_margin": 0.519438760704,
                                   "phase_margin_deg": 39.6576493788,
                                   "gain_margin_db": 3.99155653345,
                                   "bandwidth_rad_s": 1129.2201987},
    "pi_feedforward_table_table": {"loop_phase_margin_deg": 45.1317285520,
                                   "loop_gain_margin_db": 5.45593998694,
                                   "modulus_margin": 0.412596654456,
                                   "bandwidth_rad_s": 524.183207280},
}


@pytest.mark.parametrize("engine", ["numpy", "numba"])
@pytest.mark.parametrize("name", sorted(REGRESSION_VALUES))
def test_the_regression_designs_are_certified(name, engine):
    """Two true PI loops with full feed-forward that the interval bounds left unproved:
    certified by the default search, in numpy and compiled, at the dense reference's values."""
    ds = fd.evaluate(REGRESSION[name], engine=engine)
    assert bool(ds.stable) and bool(ds.certified)
    for k, want in REGRESSION_VALUES[name].items():
        assert ds[k].item() == pytest.approx(want, rel=1e-9), k


@pytest.mark.parametrize("which", [1, 2])
def test_lightly_damped_loops_the_interval_bounds_cannot_prove(lower_axis, which):
    """Two of the three loops whose closed-loop pole lies some 1e-7 from the unit circle
    (tests/test_certify.py holds their values): proved by this search alone, as Python."""
    _, ctrl, p, omr = _loop(with_values(lower_axis, LIGHT[which]))
    out = np.full(len(OUTPUTS), np.nan)
    polynomial_search.frequency_metrics(p, omr, ctrl.delay, *NONE, out)
    assert out[OUTPUTS.index("certified")] == 1.0


def test_the_lightly_damped_loop_it_cannot_prove_is_proved_by_the_fallback(lower_axis):
    """The first of them it leaves unproved (its minima), and says so; the interval-bound
    kernel, its fallback, proves it (tests/test_certify.py)."""
    design = with_values(lower_axis, LIGHT[0])
    _, ctrl, p, omr = _loop(design)
    out = np.full(len(OUTPUTS), np.nan)
    polynomial_search.frequency_metrics(p, omr, ctrl.delay, *NONE, out)
    assert out[OUTPUTS.index("certified")] == 0.0
    assert bool(fd.evaluate(design, engine="numba").certified)


def _low_pass_and_notch(t):
    """A torque filter (first order, 1.5 kHz) and a notch (400 Hz, depth 0.1, Q 2), each the
    prewarped bilinear map of its continuous filter: H(w) as polynomials in w (s = k w with
    k = wc / tan(wc T / 2)), and H at z evaluated in z itself for the reference."""
    wl, wn = 2 * math.pi * 1500.0, 2 * math.pi * 400.0
    tl, kn = math.tan(wl * t / 2), wn / math.tan(wn * t / 2)
    zeta_p = 1 / (2 * 2.0)
    zeta_z = 0.1 * zeta_p
    low_n, low_d = np.array([tl]), np.array([tl, 1.0])
    notch_n = np.array([wn**2, 2 * zeta_z * wn * kn, kn**2])
    notch_d = np.array([wn**2, 2 * zeta_p * wn * kn, kn**2])
    hn, hd = np.convolve(low_n, notch_n), np.convolve(low_d, notch_d)

    def at_z(z):
        s_l = wl / tl * (z - 1) / (z + 1)
        s_n = kn * (z - 1) / (z + 1)
        return (wl / (s_l + wl)) * ((s_n**2 + 2 * zeta_z * wn * s_n + wn**2)
                                    / (s_n**2 + 2 * zeta_p * wn * s_n + wn**2))

    return hn, hd, at_z


def test_a_loop_with_more_states_against_a_dense_reference(lower_axis):
    """The drive between the controller and the plant adds three states (a low-pass and a
    notch): the polynomials' degrees follow, and the searched margins agree with a dense scan
    of the modal form's L times the filters evaluated in z (4e5 frequencies, brentq and a
    bounded minimum about the scan's best)."""
    plant, ctrl, p, omr = _loop(lower_axis)
    t = float(ctrl.sampling_period[0])
    hn, hd, at_z = _low_pass_and_notch(t)
    out, bare = np.full(len(OUTPUTS), np.nan), np.full(len(OUTPUTS), np.nan)
    polynomial_search.frequency_metrics(p, omr, ctrl.delay, hn, polynomials.UNIT * np.abs(hn),
                                        hd, polynomials.UNIT * np.abs(hd), out)
    polynomial_search.frequency_metrics(p, omr, ctrl.delay, *NONE, bare)
    assert out[OUTPUTS.index("certified")] == 1.0

    def loop(th):
        th = np.atleast_1d(th)
        return loop_responses(plant, ctrl, th[None, :], which=("L",))["L"][0] * at_z(np.exp(1j * th))

    th = np.concatenate([np.geomspace(1e-6, 0.1, 100_000), np.linspace(0.1, np.pi, 300_000)])
    h = loop(th)
    g = np.abs(h) - 1
    pm = [180 - abs(np.degrees(np.angle(loop(brentq(lambda x: abs(loop(x)[0]) - 1, th[i], th[i + 1],
                                                     xtol=1e-15))[0])))
          for i in np.flatnonzero(g[:-1] * g[1:] < 0)]
    im = h.imag
    gm = [-20 * np.log10(abs(loop(x)[0])) for x in
          (brentq(lambda x: loop(x)[0].imag, th[i], th[i + 1], xtol=1e-15)
           for i in np.flatnonzero(im[:-1] * im[1:] < 0))
          if loop(x)[0].real < 0 and abs(loop(x)[0]) < 1]
    j = int(np.argmin(np.abs(1 + h)))
    mod = minimize_scalar(lambda x: abs(1 + loop(x)[0]), bounds=(th[j - 1], th[j + 1]),
                          method="bounded", options={"xatol": 1e-14}).fun
    assert out[OUTPUTS.index("loop_phase_margin_deg")] == pytest.approx(min(pm), rel=1e-9)
    assert out[OUTPUTS.index("loop_gain_margin_db")] == pytest.approx(min(gm), rel=1e-9)
    assert out[OUTPUTS.index("modulus_margin")] == pytest.approx(mod, rel=1e-9)
    # the filters matter: the margins are not the bare loop's
    assert abs(out[OUTPUTS.index("loop_phase_margin_deg")]
               - bare[OUTPUTS.index("loop_phase_margin_deg")]) > 1.0


def test_the_two_proofs_agree_compiled(lower_axis):
    """The search on polynomial roots and the interval-bound kernel, two proofs by other
    means, compiled on one batch: floats within 1e-9 wherever both certify, on random designs
    of both integrators and K_f of 0, 0.5 and 1."""
    from feeddrive.design.batch import designs_batch

    from conftest import kernels_compiled, random_design

    kernels_compiled()
    rng = np.random.default_rng(11)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": 0,
                                                 "controller.integrator": ("lag", "pi")[i % 2],
                                                 "controller.kf": (0.0, 0.5, 1.0)[i % 3]})
               for i in range(60)]
    batch = designs_batch(designs)
    _, plant = build_plant(batch.values, batch.reference_diameter)
    ctrl = controller_from_values(batch.values)
    n = batch.size
    plant, ctrl = plant.broadcast_to((n,)), ctrl.broadcast_to((n,))
    radius = np.broadcast_to(batch.values["operation.circle_radius"], (n,))
    feed = np.broadcast_to(batch.values["operation.feed"], (n,))
    poly, _ = _kernel.closed_loop_polynomial(plant, ctrl, radius, feed)
    bounds, _ = _kernel.closed_loop_compiled(plant, ctrl, radius, feed)
    both = poly["certified"] & bounds["certified"] & poly["stable"]
    assert both.sum() >= 15
    for k in ("loop_phase_margin_deg", "loop_gain_margin_db", "modulus_margin",
              "phase_margin_deg", "gain_margin_db", "peak_command_gain_v_per_m",
              "bandwidth_rad_s", "contour_error_ratio"):
        np.testing.assert_allclose(poly[k][both], bounds[k][both], rtol=1e-9, err_msg=k)


def test_the_dense_reference_agrees_on_random_designs(lower_axis):
    """Random designs, both integrators and K_f of 0, 0.5 and 1, against the suite's dense
    reference (python-control's ZOH, 152 000 frequencies): every searched metric to 1e-9,
    the crossings polished on the responses."""
    from conftest import random_design

    rng = np.random.default_rng(17)
    checked = 0
    for i in range(6):
        design = random_design(lower_axis, rng, **{"controller.integrator": ("lag", "pi")[i % 2],
                                                   "controller.kf": (0.0, 0.5, 1.0)[i % 3]})
        ds = fd.evaluate(design)
        if not bool(ds.stable):
            continue
        assert bool(ds.certified)
        ref = Reference(design)
        m, o = ref.margins("L"), ref.margins("Go")
        want = {"loop_phase_margin_deg": m["pm"], "loop_gain_margin_db": m["gm"],
                "phase_margin_deg": o["pm"], "gain_margin_db": o["gm"],
                "modulus_margin": ref.extremum(lambda th, ref=ref: np.abs(1 + ref.responses(th)["L"])),
                "bandwidth_rad_s": ref.bandwidth()}
        for name, value in want.items():
            assert ds[name].item() == pytest.approx(value, rel=1e-9), name
        checked += 1
    assert checked >= 3


def test_a_single_design_takes_the_compiled_search_first(monkeypatch):
    """With the kernels compiled in the environment, a single design (engine "auto", numpy's
    size) is searched on polynomial roots by the compiled kernel first: the numpy stages'
    interval bounds, which took 17 s on this design, are not run at all, and the values are
    the regression design's dense reference's."""
    from feeddrive.analysis import metrics

    from conftest import kernels_compiled

    kernels_compiled()
    calls = []
    real = metrics._frequency_metrics
    monkeypatch.setattr(metrics, "_frequency_metrics",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    ds = fd.evaluate(REGRESSION["pi_feedforward_table_motor"])
    assert bool(ds.certified) and calls == []
    for k, want in REGRESSION_VALUES["pi_feedforward_table_motor"].items():
        assert ds[k].item() == pytest.approx(want, rel=1e-9), k
