"""The closed-loop metrics' searches compiled with numba: one fused pass per design, the designs
over the cores (``prange``). docs/performance.md and docs/model.md, "The guarantee".

Per design the kernel computes what :func:`feeddrive.analysis.metrics.closed_loop_metrics`
computes: the closed-loop eigenvalues, every crossing of L and G_o, the margins, the extrema,
the bandwidth and the circle's linear predictions. The certified search (the default) runs
on polynomial roots in w (:func:`closed_loop_polynomial`), with the interval-bound certified
search on the frequency grid (:func:`closed_loop_compiled`) its fallback for a design it leaves
unproved; each design says whether the proof was completed (``certified``). The opt-in grid
search refines what the grid shows. The numpy stages stay the reference:
``tests/test_kernel.py`` and ``tests/test_polynomial_search.py`` hold them to 1e-9. Designs
whose plant has no well-conditioned modal form are left to numpy (the drivers return where
they are).

The package, one module per stage (its functions marked by :mod:`feeddrive._compiled`'s
``@compiled``, which this module's ``build`` compiles); the layouts are a leaf that imports
nothing else of it:

=====================  ===================================================================
``_layout``            the output columns, the table's and ZOH rows' columns, the records'
                       and bounds' rows (constants only)
``eigen``              balancing, Hessenberg, the double-shift QR, LAPACK's ``dgeev``
``zoh``                the ZOH plant (Eq. 9) in modal form
``responses``          the loop's responses at one frequency and on a grid
``closed_loop``        the closed-loop and G_o matrices and their poles, the bandwidth's
                       conversion, the circle; the G_o poles' and the circle's drivers
``grid_search``        the grid search, the margins, the extrema; its drivers
``bounds``             the certified search's records and interval bounds
``certified_search``   the interval-bound certified search (descents, verdicts): the fallback
``polynomials``        the loop's responses as polynomials in w with rounding radii
``bernstein``          real roots in u isolated by Descartes' rule on Bernstein coefficients
``polynomial_search``  the certified search on polynomial roots (the default); its drivers
this module            the Python face: the drivers compiled on first use, the tables
=====================  ===================================================================

Importing it compiles nothing; the first call compiles (cached on disk by numba's
``cache=True``) and says so on stderr (:mod:`feeddrive._compiling`).
"""

from __future__ import annotations

import importlib.util
import sys

import numpy as np

from ..._compiled import build
from ..._compiling import announce
from ...model import plant as plant_mod
from ...model.controller import DiscreteController
from ...model.plant import DiscretePlant
from .. import certify, frequency_grid
from ..metric_table import NAN_ON_UNSTABLE
from ..metrics import DISTINCT
from . import (
    bernstein,
    bounds,
    certified_search,
    closed_loop,
    eigen,
    grid_search,
    polynomial_search,
    polynomials,
    responses,
    zoh,
)
from ._layout import (
    BUDGET,
    N_OUT,
    N_P,
    N_Z,
    O_CIRCLE,
    OUTPUTS,
    P_ANTI,
    P_BX,
    P_FEED,
    P_GAP,
    P_GKI,
    P_KF,
    P_KP,
    P_KV,
    P_NPOLES,
    P_OMP,
    P_POS,
    P_RADIUS,
    P_RES,
    P_RHO,
    P_SIGMA,
    P_T,
    P_VEL,
    Z_AD,
    Z_BD,
    Z_POLE,
)

__all__ = ["AVAILABLE", "BUDGET", "CIRCLE_OUTPUTS", "COMPILE_SECONDS", "OUTPUTS", "built",
           "circle_compiled", "closed_loop_compiled", "closed_loop_polynomial",
           "discretize_flat", "drive_metrics", "go_poles", "load", "one_minus_radius_squared",
           "polynomial_metrics"]

#: numba is a dependency, but the package works without it (the numpy stages run)
AVAILABLE = importlib.util.find_spec("numba") is not None
#: about how long a first compilation of these kernels takes on 2 cores (docs/model.md)
COMPILE_SECONDS = 90
#: the modules whose names :func:`_compiled.build` rebinds
_MODULES = (eigen, zoh, responses, closed_loop, grid_search, bounds, certified_search, polynomials,
            bernstein, polynomial_search)
#: parallel -> the compiled drivers: the grid search, the certified search, the plant, the G_o
#: poles and the circle's predictions
_DRIVERS: dict[bool, object] = {}
_CERTIFIED: dict[bool, object] = {}
_PLANT: dict[bool, object] = {}
_GO: dict[bool, object] = {}
_CIRCLES: dict[bool, object] = {}
_POLYNOMIAL: dict[bool, object] = {}
_DRIVE: dict[bool, object] = {}
_PAIRS = ((_DRIVERS, grid_search.all_designs, grid_search.each_design),
          (_CERTIFIED, certified_search.all_certified, certified_search.each_certified),
          (_PLANT, zoh.plant_all, zoh.plant_each),
          (_GO, closed_loop.go_poles_all, closed_loop.go_poles_each),
          (_CIRCLES, closed_loop.circles_all, closed_loop.circles_each),
          (_POLYNOMIAL, polynomial_search.all_polynomial, polynomial_search.each_polynomial),
          (_DRIVE, polynomial_search.all_drive, polynomial_search.each_drive))
#: no drive between the controller and the plant: H = 1 / 1 (polynomials.loop_polynomials)
_NO_DRIVE = (np.ones(1), np.zeros(1), np.ones(1), np.zeros(1))


def _drivers() -> dict[bool, object]:
    """parallel -> the compiled grid-search driver; every driver compiled (or loaded from
    numba's cache) on first use: importing this module imports no numba. Without prange: for
    a sweep's forked workers, as GNU OpenMP is not fork-safe."""
    if not _DRIVERS:
        jitted = build((*_MODULES, sys.modules[__name__]))
        for table, parallel, serial in _PAIRS:
            table[True], table[False] = jitted[parallel], jitted[serial]
    return _DRIVERS


def load() -> None:
    """Make the kernel's functions numba's in this process (compiled, or loaded from its
    cache at their first call): :func:`built` is then True."""
    _drivers()


def built() -> bool:
    """Whether the kernel's functions are numba's in this process (compiled, or loaded from
    its cache): then calling one of them runs compiled code."""
    return bool(_DRIVERS)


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
    with announce("the plant's discretisation", COMPILE_SECONDS, _PLANT[parallel]):
        _PLANT[parallel](a3, b3, t, plant_mod._ILL_CONDITIONED, out["poles_s"], out["lam"],
                         out["gap"], out["rho"], out["sigma"], out["bx"], out["ad"], out["bd"],
                         out["antiresonance"], out["modal"])
    for (i,) in np.argwhere(~out["modal"]):  # only the ill-conditioned designs
        out["ad"][i], out["bd"][i] = plant_mod.zoh_expm(a3[i], b3[i], float(t[i]))
    return DiscretePlant(sampling_period=t, **out)


def _table(plant: DiscretePlant, ctrl: DiscreteController, radius, feed) -> np.ndarray:
    """The per-design table the kernel reads (the _P_ columns), (n, N_P): each column written
    in place (complex values as real, imaginary pairs)."""
    n = plant.shape[0]
    poles = plant.gap.shape[-1]  # 3, or 4 with a current loop
    table = np.zeros((n, N_P))
    for col, v in ((P_GAP, plant.gap), (P_RHO, plant.rho), (P_SIGMA, plant.sigma)):
        v = np.broadcast_to(v, (n, poles))
        end = col + 2 * poles
        table[:, col:end:2], table[:, col + 1:end:2] = v.real, v.imag
    table[:, P_NPOLES] = poles
    k = np.argmax(np.abs(plant.poles_s.imag), axis=-1)
    res = np.take_along_axis(plant.lam, k[:, None], axis=-1)[:, 0]
    t = np.broadcast_to(ctrl.sampling_period, n)
    for col, v in ((P_BX, plant.bx), (P_RES, res), (P_ANTI, plant.antiresonance)):
        table[:, col], table[:, col + 1] = np.real(v), np.imag(v)
    for col, v in ((P_T, t), (P_KP, ctrl.kp), (P_KV, ctrl.kv),
                   (P_GKI, (t / ctrl.tau_vi) * ctrl.ki), (P_OMP, ctrl.one_minus_pole),
                   (P_KF, ctrl.kf), (P_POS, ctrl.position_from_motor),
                   (P_VEL, ctrl.velocity_from_motor), (P_RADIUS, radius), (P_FEED, feed)):
        table[:, col] = v
    return table


def _zoh_rows(plant: DiscretePlant, ctrl: DiscreteController) -> np.ndarray:
    """The rows the kernel builds each design's loop matrices from (the _Z_ columns): A_d,
    B_d and the integrator's pole, (n, N_Z)."""
    n = plant.shape[0]
    rows = np.empty((n, N_Z))
    rows[:, Z_AD:Z_BD] = np.broadcast_to(plant.ad, (n, 4, 4)).reshape(n, 16)
    rows[:, Z_BD:Z_POLE] = np.broadcast_to(plant.bd, (n, 4))
    rows[:, Z_POLE] = np.broadcast_to(ctrl.pole, n)
    return rows


def _fixed_grid() -> np.ndarray:
    """The design-independent part of the grid, sorted and clipped."""
    fg = frequency_grid
    return np.sort(np.clip(np.concatenate([fg.BASE_GRID, fg.NYQUIST_GRID]), fg.THETA_MIN, np.pi))


def go_poles(plant: DiscretePlant, ctrl: DiscreteController, parallel: bool = True
             ) -> np.ndarray:
    """The poles of the paper's G_o loop (K_p = 0, the velocity sensor's row c_vel - K_f
    c_pos; Eq. 12's structure) of a 1-D batch, (n, 6 + delay), z = 1 first; compiled. They do
    not depend on K_p: a grid that varies K_p computes them once for every K_p (evaluation's
    ``_closed_loop``) and hands them to :func:`closed_loop_compiled`."""
    _drivers()
    n = plant.shape[0]
    out = np.empty((n, 6 + int(ctrl.delay)), np.complex128)
    with announce("the G_o poles", COMPILE_SECONDS, _GO[parallel]):
        _GO[parallel](_zoh_rows(plant, ctrl), _table(plant, ctrl, np.ones(n), np.ones(n)),
                      int(ctrl.delay), out)
    return out


#: the circle's outputs (:func:`circle`), a run of OUTPUTS
CIRCLE_OUTPUTS = OUTPUTS[O_CIRCLE:O_CIRCLE + 3]


def circle_compiled(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                    feed: np.ndarray, stable: np.ndarray, parallel: bool = True
                    ) -> dict[str, np.ndarray]:
    """The circle's linear predictions (Eqs. 17-18, 28a) of a 1-D batch, compiled: the
    kernel's own (:func:`circle`), NaN where ``stable`` is False or past the Nyquist
    frequency. For a grid over the circle (feed, radius) whose loop does not vary with it:
    the rest of the kernel runs once per loop (evaluation's ``_closed_loop``). Designs
    without a modal form of the plant are the caller's (their table is not valid)."""
    _drivers()
    out = np.empty((plant.shape[0], len(CIRCLE_OUTPUTS)))
    with announce("the circle's predictions", COMPILE_SECONDS, _CIRCLES[parallel]):
        _CIRCLES[parallel](_table(plant, ctrl, radius, feed), int(ctrl.delay),
                           np.ascontiguousarray(stable, dtype=np.bool_), out)
    return {k: out[:, i] for i, k in enumerate(CIRCLE_OUTPUTS)}


def closed_loop_compiled(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                         feed: np.ndarray, parallel: bool = True, certified: bool = True,
                         go: np.ndarray | None = None
                         ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The closed-loop metrics of a 1-D batch by the compiled kernel, over every core when
    ``parallel`` (else on this thread: a sweep's forked workers); ``certified``: every grid
    interval bounded from the loop's factors (the interval-bound certified search, the
    fallback of the search on polynomial roots), else the grid search; ``go`` the designs'
    G_o poles where they are known (:func:`go_poles`), else the kernel computes them.

    Returns the metrics (the keys of the numpy stages' output) and the indices of the
    designs the kernel left to numpy (no modal form of the plant).
    """
    q = _table(plant, ctrl, radius, feed)
    fixed = _fixed_grid()
    out = np.empty((q.shape[0], N_OUT))
    go = (np.empty((0, 6 + int(ctrl.delay)), np.complex128) if go is None
          else np.ascontiguousarray(go, dtype=np.complex128))
    fg = frequency_grid
    args = (_zoh_rows(plant, ctrl), q, int(ctrl.delay), fixed, fg._CLUSTER_U,
            fg._N_CL_CLUSTERS, fg._N_GO_CLUSTERS, fg.THETA_MIN, DISTINCT, go)
    _drivers()
    driver = (_CERTIFIED if certified else _DRIVERS)[parallel]
    name = "certified" if certified else "grid"
    with announce(f"the {name} frequency search", COMPILE_SECONDS, driver):
        if certified:
            driver(*args, certify.RTOL, BUDGET, out)
        else:
            driver(*args, out)
    return _as_metrics(out), np.nonzero(~np.asarray(plant.modal, dtype=bool))[0]


def one_minus_radius_squared(plant: DiscretePlant, ctrl: DiscreteController) -> np.ndarray:
    """1 - |lambda_k|^2 of each plant pole, (n, 3 or 4), as -expm1(2 Re(s_k) T): the digits that
    2 Re(1 - lambda) - |1 - lambda|^2 would cancel near z = 1 (polynomials.pole_factor)."""
    t = np.broadcast_to(ctrl.sampling_period, plant.shape)
    poles = np.broadcast_to(plant.poles_s, plant.shape + plant.poles_s.shape[-1:])
    return np.ascontiguousarray(-np.expm1(2.0 * poles.real * t[:, None]))


def _as_metrics(out: np.ndarray) -> dict[str, np.ndarray]:
    """The kernel's output columns as the numpy stages' metrics."""
    metrics = {k: np.full(out.shape[0], np.nan) for k in NAN_ON_UNSTABLE}
    metrics.update({k: out[:, i] for i, k in enumerate(OUTPUTS) if not k.startswith("_")})
    metrics["stable"] = metrics["stable"] > 0.5
    metrics["certified"] = metrics["certified"] > 0.5
    return metrics


def closed_loop_polynomial(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                           feed: np.ndarray, parallel: bool = True
                           ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The closed-loop metrics of a 1-D batch by the certified search on polynomial roots
    (:mod:`.polynomial_search`), compiled, over every core when ``parallel``. Returns the
    metrics and the indices of the designs left to numpy (no modal form of the plant)."""
    out = _polynomial_columns(plant, ctrl, radius, feed, parallel)
    return _as_metrics(out), np.nonzero(~np.asarray(plant.modal, dtype=bool))[0]


def _polynomial_columns(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                        feed: np.ndarray, parallel: bool) -> np.ndarray:
    """:func:`closed_loop_polynomial`'s driver run: the OUTPUTS columns, (n, N_OUT)."""
    q = _table(plant, ctrl, radius, feed)
    out = np.empty((q.shape[0], N_OUT))
    _drivers()
    driver = _POLYNOMIAL[parallel]
    with announce("the certified frequency search", COMPILE_SECONDS, driver):
        driver(_zoh_rows(plant, ctrl), q, one_minus_radius_squared(plant, ctrl),
               int(ctrl.delay), *_NO_DRIVE, out)
    return out


def polynomial_metrics(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                       feed: np.ndarray, stable: np.ndarray) -> dict[str, np.ndarray]:
    """The frequency-domain metrics of the ``stable`` designs of a small 1-D batch with a
    modal plant, by the search on polynomial roots: the kernel's serial driver where it is
    compiled in this process, else the same functions run as plain Python, design by design
    (no compiler; some 0.3 s a design). The OUTPUTS columns, (n, N_OUT), NaN elsewhere."""
    if built():
        return _polynomial_columns(plant, ctrl, radius, feed, parallel=False)
    q = _table(plant, ctrl, radius, feed)
    omr = one_minus_radius_squared(plant, ctrl)
    out = np.full((q.shape[0], N_OUT), np.nan)
    for i in np.flatnonzero(stable):  # a small batch: at most AUTO_COMPILED_CERTIFIED designs
        polynomial_search.frequency_metrics(tuple(q[i]), omr[i], int(ctrl.delay), *_NO_DRIVE,
                                            out[i])
    return out


def drive_metrics(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                  feed: np.ndarray, parallel: bool = True) -> dict[str, np.ndarray]:
    """Every closed-loop metric of a 1-D batch whose loop holds the drive (its filters
    ``ctrl.drive_num / drive_den`` and, in the plant, a current loop's fourth pole): the
    stability from the characteristic polynomial's roots, the rest by the search on
    polynomial roots. Compiled where the kernel is built (over every core when
    ``parallel``), else its functions run as plain Python, design by design (some 0.3 s a
    design). ``certified`` where that search proves a design (no interval-bound fallback:
    the bounds know no filter). Designs without a modal plant are not searched (NaN, not
    certified)."""
    n = plant.shape[0]
    q = _table(plant, ctrl, radius, feed)
    omr = one_minus_radius_squared(plant, ctrl)
    if ctrl.drive_num is None:
        hn, hd = np.ones((n, 1)), np.ones((n, 1))
    else:
        hn = np.ascontiguousarray(np.broadcast_to(ctrl.drive_num, (n,) + ctrl.drive_num.shape[-1:]))
        hd = np.ascontiguousarray(np.broadcast_to(ctrl.drive_den, (n,) + ctrl.drive_den.shape[-1:]))
    out = np.full((n, N_OUT), np.nan)
    modal = np.broadcast_to(np.asarray(plant.modal, dtype=bool), (n,))
    if AVAILABLE:  # compiled, or loaded from numba's cache, on first use
        _drivers()
        driver = _DRIVE[parallel]
        with announce("the certified frequency search", COMPILE_SECONDS, driver):
            driver(q, omr, int(ctrl.delay), hn, hd, out)
    else:
        for i in range(n):  # no compiler: the same functions as Python
            polynomial_search.design_drive(q[i], omr[i], int(ctrl.delay), hn[i], hd[i], out[i])
    out[~modal] = np.nan
    metrics = _as_metrics(out)
    metrics["certified"] &= modal
    return metrics
