"""The closed-loop metrics' grid search compiled with numba: one fused pass per design, the
designs over the cores (``prange``).

Per design it runs the stages of :func:`feeddrive.analysis.metrics.closed_loop_metrics` with
``search="grid"`` step for step: the closed-loop and G_o eigenvalues (LAPACK's ``dgeev``,
the routine numpy calls), the frequency grid (:mod:`.grid`), the four loop responses on it
(:func:`feeddrive.model.controller.loop_responses`), the crossings refined by the Illinois
method, the modulus margin and peak command gain refined from the grid's smallest local
minima, the bandwidth and the circle's linear predictions. The numpy stages stay the
reference: ``tests/test_kernel.py`` holds the two to 1e-9 on random batches and on the hard
designs. Designs whose plant has no well-conditioned modal form are left to numpy
(:func:`closed_loop_compiled` returns where they are).

Importing this module compiles nothing; the first call compiles (cached on disk by numba's
``cache=True``). See docs/model.md, "Speed".
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np

from ..model.controller import DiscreteController, closed_loop_matrix
from ..model.plant import DiscretePlant
from . import grid
from .catalog import NAN_ON_UNSTABLE
from .roots import RTOL

__all__ = ["AVAILABLE", "OUTPUTS", "closed_loop_compiled"]

#: numba is a dependency, but the package works without it (the numpy stages run)
AVAILABLE = importlib.util.find_spec("numba") is not None

#: the kernel's output columns, in order
OUTPUTS = (
    "loop_phase_margin_deg", "loop_gain_crossover_rad_s", "loop_gain_margin_db",
    "loop_phase_crossover_rad_s", "loop_reduction_margin_db", "loop_main_crossover_rad_s",
    "phase_margin_deg", "gain_crossover_rad_s", "gain_margin_db", "phase_crossover_rad_s",
    "_go_reduction", "_go_main_crossover",
    "modulus_margin", "peak_command_gain_v_per_m", "bandwidth_rad_s", "bandwidth_w_rad_s",
    "contour_error_ratio", "radius_error_m", "max_command_v", "pole_radius", "stable",
)
_N_OUT = len(OUTPUTS)
_N_EXTREMA = 3
_DEGREES = 180.0 / math.pi

# the searched functions of the responses (L, Gc, Gsat, Go)
_GAIN_L, _IMAG_L, _GAIN_GO, _IMAG_GO, _BANDWIDTH, _MODULUS, _PEAK = range(7)

# which responses _responses computes
_L, _GO, _GC, _ALL = 0, 1, 2, 3

# columns of the per-design tables
_C_GAP, _C_RHO, _C_SIGMA, _C_BX, _C_RES, _C_ANTI = 0, 3, 6, 9, 10, 11
_R_T, _R_KP, _R_KV, _R_GKI, _R_OMP, _R_KF, _R_RADIUS, _R_FEED, _R_POS, _R_VEL = range(10)


def _eigvals(m):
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


def _inv(z):
    """1 / z for |z| well inside the floating-point range (one real division)."""
    q = 1.0 / (z.real * z.real + z.imag * z.imag)
    return complex(z.real * q, -z.imag * q)


def _responses(c, r, delay, th, need):
    """L, G_c, G_sat, G_o at z = exp(j th) (controller.loop_responses, one frequency); ``need``
    is _L (L alone), _GO (G_o alone), _GC (L, G_c, G_sat) or _ALL; the others are 0."""
    half = math.sin(0.5 * th)
    zm1 = complex(-2.0 * half * half, math.sin(th))  # expm1(j th)
    i0 = _inv(zm1 + c[_C_GAP])
    i1 = _inv(zm1 + c[_C_GAP + 1])
    i2 = _inv(zm1 + c[_C_GAP + 2])
    p_t = (c[_C_BX] + (c[_C_RHO] * i0 + c[_C_RHO + 1] * i1 + c[_C_RHO + 2] * i2)) * _inv(zm1)
    p_m = p_t + (c[_C_SIGMA] * i0 + c[_C_SIGMA + 1] * i1 + c[_C_SIGMA + 2] * i2)
    z = zm1 + 1.0
    gvc = r[_R_KV] * (1.0 + r[_R_GKI] * z * _inv(zm1 + r[_R_OMP]))
    deriv = zm1 * _inv(r[_R_T] * z)
    if delay:
        d = complex(math.cos(delay * th), -math.sin(delay * th))
        p_t, p_m = p_t * d, p_m * d
    p_pos = p_m if r[_R_POS] else p_t
    p_vel = p_m if r[_R_VEL] else p_t
    kp = r[_R_KP]
    loop = gc = gsat = go = 0j
    if need != _GO:
        loop = gvc * (kp * p_pos + deriv * p_vel)
    if need >= _GO:
        forward = gvc * (kp + r[_R_KF] * deriv)
        if need != _GO:
            gsat = forward * _inv(1.0 + loop)
            gc = gsat * p_t
        if need != _GC:
            go = forward * p_pos * _inv(1.0 + gvc * deriv * (p_vel - r[_R_KF] * p_pos))
    return loop, gc, gsat, go


def _value(kind, c, r, delay, th):
    """The searched function ``kind`` at th."""
    need = _L if kind <= _IMAG_L or kind == _MODULUS else (_GO if kind <= _IMAG_GO else _GC)
    loop, gc, gsat, go = _responses(c, r, delay, th, need)
    if kind == _GAIN_L:
        return abs(loop) ** 2 - 1.0
    if kind == _IMAG_L:
        return loop.imag
    if kind == _GAIN_GO:
        return abs(go) ** 2 - 1.0
    if kind == _IMAG_GO:
        return go.imag
    if kind == _BANDWIDTH:
        return abs(gc) ** 2 - 0.5
    if kind == _MODULUS:
        return abs(1.0 + loop) ** 2
    return -abs(gsat) ** 2


def _response(kind, c, r, delay, th):
    """L (kinds of L) or G_o (kinds of G_o) at th."""
    if kind <= _IMAG_L:
        return _responses(c, r, delay, th, _L)[0]
    return _responses(c, r, delay, th, _GO)[3]


def _illinois(kind, c, r, delay, lo, hi, flo, fhi):
    """The root in [lo, hi] (roots.illinois, one bracket)."""
    side = 0
    for _ in range(80):
        x = (lo * fhi - hi * flo) / (fhi - flo)
        if not (x > lo and x < hi):
            x = 0.5 * (lo + hi)
        fx = _value(kind, c, r, delay, x)
        if np.sign(fx) == np.sign(flo):
            fhi = 0.5 * fhi if side == -1 else fhi
            lo, flo, side = x, fx, -1
        else:
            flo = 0.5 * flo if side == 1 else flo
            hi, fhi, side = x, fx, 1
        if fx == 0:
            return x
        if hi - lo <= RTOL * hi:
            break
    return 0.5 * (lo + hi)


def _brent(kind, c, r, delay, a, b):
    """The minimum on [a, b] by Brent's method (parabolic steps, golden-section steps where
    they fail; the bounded form of scipy.optimize.fminbound), x to 1e-8 of the interval's
    width: (x, value)."""
    xtol = 1e-8 * (b - a) / 3.0
    step = 0.5 * (3.0 - math.sqrt(5.0))
    x = far = near = a + step * (b - a)
    fx = f_far = f_near = _value(kind, c, r, delay, x)
    e = rat = 0.0
    for _ in range(100):
        xm = 0.5 * (a + b)
        tol1 = 4e-16 * abs(x) + xtol
        tol2 = 2.0 * tol1
        if abs(x - xm) <= tol2 - 0.5 * (b - a):
            break
        parabolic = False
        if abs(e) > tol1:
            q1 = (x - near) * (fx - f_far)
            q = (x - far) * (fx - f_near)
            p = (x - far) * q - (x - near) * q1
            q = 2.0 * (q - q1)
            if q > 0.0:
                p = -p
            q = abs(q)
            e_old, e = e, rat
            if abs(p) < abs(0.5 * q * e_old) and q * (a - x) < p < q * (b - x):
                parabolic = True
                rat = p / q
                if (x + rat - a) < tol2 or (b - x - rat) < tol2:
                    rat = tol1 if xm >= x else -tol1
        if not parabolic:
            e = (a - x) if x >= xm else (b - x)
            rat = step * e
        u = x + (max(abs(rat), tol1) if rat >= 0 else -max(abs(rat), tol1))
        fu = _value(kind, c, r, delay, u)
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


def _cluster(th, k0, center, half_width, u):
    """grid._cluster of one feature into th[k0:k0 + len(u)]."""
    hw = max(1.0 if math.isnan(half_width) else half_width, 1e-15)
    c = 1.0 if math.isnan(center) else center
    span = math.asinh(min(max(c / hw, 1.0), 1e12))
    for m in range(u.size):
        th[k0 + m] = c + hw * math.sinh(span * u[m])


def _feature(lam):
    """grid._pole_feature of one pole: (angle, half-width)."""
    return abs(math.atan2(lam.imag, lam.real)), -math.log(max(abs(lam), 1e-300))


def _sharpest(th, k0, poles, count, u):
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
        _cluster(th, k0 + j * u.size, key[best, 1], key[best, 2], u)


def _grid(c, cl_poles, go_poles, fixed, u, n_cl, n_go, theta_min):
    """grid.frequency_grid of one design."""
    nu = u.size
    th = np.empty(fixed.size + nu * (2 + n_cl + n_go))
    th[:fixed.size] = fixed
    k0 = fixed.size
    ang, hw = _feature(c[_C_RES])
    _cluster(th, k0, ang, hw, u)
    ang, hw = _feature(c[_C_ANTI])
    _cluster(th, k0 + nu, ang, hw, u)
    _sharpest(th, k0 + 2 * nu, cl_poles, n_cl, u)
    _sharpest(th, k0 + (2 + n_cl) * nu, go_poles, n_go, u)
    for m in range(th.size):
        th[m] = min(max(th[m], theta_min), math.pi)
    th.sort()
    return th


def _margins(kind, h, th, c, r, delay, out, o):
    """metrics._margins of L or G_o (``kind`` its gain search) into out[o:o + 6]."""
    t = r[_R_T]
    f = th.size
    pm, gxo, main = np.inf, np.nan, np.inf
    for j in range(f - 1):
        ga, gb = abs(h[j]) ** 2 - 1.0, abs(h[j + 1]) ** 2 - 1.0
        if ga * gb < 0:
            root = _illinois(kind, c, r, delay, th[j], th[j + 1], ga, gb)
            hr = _response(kind, c, r, delay, root)
            margin = 180.0 - abs(math.atan2(hr.imag, hr.real)) * _DEGREES
            if margin < pm:
                pm, gxo = margin, root / t
            main = min(main, root / t)
    gm, pxo, red = np.inf, np.nan, np.inf
    for j in range(f):
        if j < f - 1:
            ia, ib = h[j].imag, (h[j + 1].imag if j + 1 < f - 1 else 0.0)
            if not (h[j].real < 0 or h[j + 1].real < 0) or not ia * ib < 0:
                continue
            root = _illinois(kind + 1, c, r, delay, th[j], th[j + 1], ia, ib)
            if root >= math.pi * (1 - 1e-12):
                continue
            hr = _response(kind, c, r, delay, root)
        elif h[j].real < 0:  # the Nyquist end, where h is real
            root, hr = th[j], h[j]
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


def _minimum(kind, v, th, c, r, delay):
    """metrics._refined_grid_minimum: the grid's few smallest local minima of v, refined."""
    f = v.size
    masked = np.full(f, np.inf)
    for j in range(f):
        if (j == 0 or v[j] <= v[j - 1]) and (j == f - 1 or v[j] <= v[j + 1]):
            masked[j] = v[j]
    grid_best = masked.min()
    best = grid_best
    for _ in range(min(_N_EXTREMA, f)):
        j = np.argmin(masked)
        if not masked[j] <= grid_best + 0.25 * abs(grid_best):
            break
        masked[j] = np.inf
        _, val = _brent(kind, c, r, delay, th[max(j - 1, 0)], th[min(j + 1, f - 1)])
        best = min(best, val)
    return best


def _bandwidth(gc, th, c, r, delay):
    """metrics._bandwidth, the grid search: the root in the interval of the first dip."""
    f = th.size
    for i in range(f):
        fb = abs(gc[i]) ** 2 - 0.5
        if fb < 0:
            if i == 0:
                return np.nan
            fa = abs(gc[i - 1]) ** 2 - 0.5
            if fa * fb < 0:
                return _illinois(_BANDWIDTH, c, r, delay, th[i - 1], th[i], fa, fb)
            return np.nan
    return np.nan


def _design(cl, go_m, c, r, delay, fixed, u, n_cl, n_go, theta_min, out):
    """Every closed-loop metric of one design into ``out`` (OUTPUTS' order)."""
    out[:] = np.nan
    poles = _eigvals(cl)
    rad = np.abs(poles).max()
    out[_N_OUT - 2] = rad
    out[_N_OUT - 1] = 1.0 if rad < 1.0 else 0.0
    if not rad < 1.0:
        return
    th = _grid(c, poles, _eigvals(go_m), fixed, u, n_cl, n_go, theta_min)
    f = th.size
    hl = np.empty(f, np.complex128)
    hgo = np.empty(f, np.complex128)
    hgc = np.empty(f, np.complex128)
    hsat = np.empty(f, np.complex128)
    for j in range(f):
        hl[j], hgc[j], hsat[j], hgo[j] = _responses(c, r, delay, th[j], _ALL)
    _margins(_GAIN_L, hl, th, c, r, delay, out, 0)
    _margins(_GAIN_GO, hgo, th, c, r, delay, out, 6)
    mod = np.empty(f)
    peak = np.empty(f)
    for j in range(f):
        mod[j] = abs(1.0 + hl[j]) ** 2
        peak[j] = -abs(hsat[j]) ** 2
    out[12] = math.sqrt(_minimum(_MODULUS, mod, th, c, r, delay))
    out[13] = math.sqrt(-_minimum(_PEAK, peak, th, c, r, delay))
    t = r[_R_T]
    bw = _bandwidth(hgc, th, c, r, delay)
    out[14], out[15] = bw / t, 2.0 / t * math.tan(bw / 2.0)
    theta_i = r[_R_FEED] / r[_R_RADIUS] * t
    if theta_i <= math.pi:
        _, gc, gsat, _ = _responses(c, r, delay, theta_i, _GC)
        gain = abs(gc)
        out[16], out[17] = 1.0 - gain, (gain - 1.0) * r[_R_RADIUS]
        out[18] = abs(gsat) * r[_R_RADIUS]


def _all(cl, go_m, c, r, delay, fixed, u, n_cl, n_go, theta_min, out):
    for i in _prange(cl.shape[0]):
        _design(cl[i], go_m[i], c[i], r[i], delay, fixed, u, n_cl, n_go, theta_min, out[i])


_prange = range  # numba.prange once compiled
_dgeev = None  # LAPACK's dgeev once compiled
_DRIVERS: dict[bool, object] = {}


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
        options = dict(cache=True, nogil=True)
        for name in ("_eigvals", "_inv", "_responses", "_value", "_response", "_illinois",
                     "_brent", "_cluster", "_feature", "_sharpest", "_grid", "_margins",
                     "_minimum", "_bandwidth", "_design"):
            space[name] = numba.njit(**options)(space[name])
        _DRIVERS[True] = numba.njit(parallel=True, **options)(_all)
        _DRIVERS[False] = numba.njit(**options)(_all)
    return _DRIVERS


def _tables(plant: DiscretePlant, ctrl: DiscreteController, radius, feed):
    """The per-design complex and real tables the kernel reads (the columns above)."""
    n = plant.shape[0]
    k = np.argmax(np.abs(plant.poles_s.imag), axis=-1)
    res = np.take_along_axis(plant.lam, k[:, None], axis=-1)[:, 0]
    c = np.column_stack([plant.gap, plant.rho, plant.sigma, plant.bx, res,
                         plant.antiresonance]).astype(complex)
    t = np.broadcast_to(ctrl.sampling_period, n)
    r = np.column_stack([t, ctrl.kp, ctrl.kv, (t / ctrl.tau_vi) * ctrl.ki,
                         ctrl.one_minus_pole, ctrl.kf, radius, feed,
                         ctrl.position_from_motor, ctrl.velocity_from_motor]).astype(float)
    return np.ascontiguousarray(c), np.ascontiguousarray(r)


def closed_loop_compiled(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                         feed: np.ndarray, parallel: bool = True
                         ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The grid search's closed-loop metrics of a 1-D batch by the compiled kernel, over
    every core when ``parallel`` (else on this thread: a sweep's forked workers).

    Returns the metrics (the keys of the numpy stages' output) and the indices of the
    designs the kernel left to numpy (no modal form of the plant).
    """
    cl = np.ascontiguousarray(closed_loop_matrix(plant, ctrl))
    go_m = np.ascontiguousarray(closed_loop_matrix(plant, ctrl, paper_open_loop=True))
    c, r = _tables(plant, ctrl, radius, feed)
    fixed = np.concatenate([grid._BASE, grid._NYQUIST])
    out = np.empty((cl.shape[0], _N_OUT))
    _drivers()[parallel](cl, go_m, c, r, int(ctrl.delay), fixed, grid._CLUSTER_U, grid._N_CL_CLUSTERS,
         grid._N_GO_CLUSTERS, grid.THETA_MIN, out)
    metrics = {k: np.full(out.shape[0], np.nan) for k in NAN_ON_UNSTABLE}  # as the numpy stages
    metrics.update({k: out[:, i] for i, k in enumerate(OUTPUTS) if not k.startswith("_")})
    metrics["stable"] = metrics["stable"] > 0.5
    return metrics, np.nonzero(~np.asarray(plant.modal, dtype=bool))[0]
