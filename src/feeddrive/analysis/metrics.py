"""Design requirements of the closed loop (Eqs. 12-18, 28), one vectorised pass over a batch.

Crossings are found, not sampled. Every design gets its own frequency grid in theta = omega T_s
(rad/sample, :mod:`feeddrive.analysis.frequency_grid`). With ``search="grid"`` every sign change on that
grid is a bracket, and extrema (modulus margin, peak command gain) are refined by
golden-section search; with ``search="certified"`` every grid interval is certified from the
responses' poles and residues to hide no crossing and no smaller extremum, or bisected until it
is (:mod:`.interval_bounds`, :mod:`.certify`). The brackets of the batch are refined together by the
Illinois (modified regula falsi) method. Reductions over the crossings of one design (worst
margin, first bandwidth crossing) are sorts, not loops. See docs/model.md, "The guarantee".
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..model.controller import DiscreteController, closed_loop_matrix, loop_responses
from ..model.plant import DiscretePlant
from .certify import certified_minimum, isolate_roots
from .frequency_grid import frequency_grid
from .interval_bounds import IntervalBound, loop_bounds, modal_forms, response_bounds
from .metric_table import NAN_ON_UNSTABLE
from .roots import golden_section, illinois

__all__ = ["DISTINCT", "circle_metrics", "closed_loop_metrics", "crossing_margins",
           "modulus_squared_bound", "pole_radius", "refined_extremum"]

_N_EXTREMA = 3
#: grid points closer than this (relative) are one frequency: an extremum is refined out to the
#: nearest distinct neighbours, so that a near-duplicate point (two clusters meeting) does not
#: shut the refinement out of the side where the extremum lies
DISTINCT = 1e-13


def pole_radius(plant: DiscretePlant, ctrl: DiscreteController) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 12: the closed-loop poles (eigenvalues of the closed-loop state matrix) and their
    largest modulus."""
    poles = np.linalg.eigvals(closed_loop_matrix(plant, ctrl))
    return poles, np.abs(poles).max(axis=-1)


def _worst(design: np.ndarray, value: np.ndarray, freq: np.ndarray, n: int):
    """Per design, the smallest ``value`` and its ``freq``; (inf, nan) where there is none."""
    best = np.full(n, np.inf)
    at = np.full(n, np.nan)
    if design.size:
        order = np.lexsort((value, design))
        d = design[order]
        first = np.r_[True, d[1:] != d[:-1]]
        best[d[first]] = value[order][first]
        at[d[first]] = freq[order][first]
    return best, at


class _Evaluator:
    """Evaluates one transformed response of a 1-D batch at one theta per selected design, and
    bounds it on intervals (:func:`feeddrive.analysis.interval_bounds.loop_bounds`)."""

    def __init__(self, plant: DiscretePlant, ctrl: DiscreteController, certified: bool = False):
        self.plant, self.ctrl = plant, ctrl
        self.forms = modal_forms(plant, ctrl) if certified else None
        #: designs whose factor bounds are finite on narrow intervals (a modal plant)
        self.boundable = np.broadcast_to(np.asarray(plant.modal, dtype=bool), plant.shape)

    def at(self, designs: np.ndarray, theta: np.ndarray, name: str) -> np.ndarray:
        r = loop_responses(self.plant.take(designs, response_only=True),
                           self.ctrl.take(designs), theta[:, None], which=(name,))
        return r[name][:, 0]

    def fn(self, designs: np.ndarray, name: str, transform: Callable[[np.ndarray], np.ndarray]):
        return lambda sel, x: transform(self.at(designs[sel], x, name))

    def all_bounds(self, designs: np.ndarray, a: np.ndarray, b: np.ndarray) -> dict[str, IntervalBound]:
        forms = None if self.forms is None else self.forms.take(designs)
        return loop_bounds(self.plant.take(designs, response_only=True), self.ctrl.take(designs),
                           a, b, forms)

    def bounds(self, designs: np.ndarray, a: np.ndarray, b: np.ndarray, name: str) -> IntervalBound:
        forms = None if self.forms is None else self.forms.take(designs)
        return response_bounds(self.plant.take(designs, response_only=True),
                               self.ctrl.take(designs), a, b, name, forms)


# What each searched function needs of its response H's bounds: (M1, M2) of the function.
def modulus_squared_bound(x: IntervalBound, shift: float = 0.0):
    """|H + shift|^2: 2 |H| |H'| and 2 (|H'|^2 + |H| |H''|)."""
    v0 = x.v0 + abs(shift)
    return 2 * v0 * x.v1, 2 * (x.v1**2 + v0 * x.v2)


def _imaginary(x: IntervalBound):
    return x.v1, x.v2


def _grid_intervals(theta: np.ndarray):
    n, f = theta.shape
    return np.repeat(np.arange(n), f - 1), theta[:, :-1].ravel(), theta[:, 1:].ravel()


def _search(ev, name: str, transform, of_bound, d, a, b, fa, fb, first=None, keep=None,
            misses: list | None = None):
    """The roots of transform(H) on the intervals (design ``d``, ends ``a``, ``b``, values
    ``fa``, ``fb``), refined: (design, root). With ``first`` (H's bounds on these intervals)
    every root is certified alone in its bracket (:mod:`.certify`); without, the brackets are
    the intervals whose ends differ in sign (the grid search). ``keep`` masks the intervals
    that may count; ``misses`` collects the designs of intervals left uncertified."""
    if keep is not None:
        d, a, b, fa, fb = d[keep], a[keep], b[keep], fa[keep], fb[keep]
        first = None if first is None else IntervalBound(*(v[keep] for v in first))
    if first is None:
        change = fa * fb < 0
        lo, hi, flo, fhi, sel = a[change], b[change], fa[change], fb[change], d[change]
    else:
        br = isolate_roots(lambda i, x: transform(ev.at(i, x, name)),
                           lambda i, x0, x1: of_bound(ev.bounds(i, x0, x1, name)), d, a, b,
                           fa, fb, first=of_bound(first), boundable=ev.boundable)
        lo, hi, flo, fhi, sel = br.lo, br.hi, br.flo, br.fhi, br.design
        if misses is not None:
            misses.append(br.unresolved_designs)
    if sel.size == 0:
        return sel, np.empty(0)
    root = illinois(lambda i, x: transform(ev.at(sel[i], x, name)), lo, hi, flo, fhi)
    return sel, root


def crossing_margins(h: np.ndarray, theta: np.ndarray, t: np.ndarray, ev, name: str, first=None,
             misses: list | None = None):
    """Eq. 13 over every crossing of ``h`` (n, F): the worst phase, gain and reduction margins.

    With ``first`` (the response's bounds on the grid's intervals) every crossing is found,
    none left between grid points (:mod:`.certify`); without, those the grid shows."""
    n = h.shape[0]
    d, a, b = _grid_intervals(theta)
    g = np.abs(h) ** 2 - 1.0
    d_g, root = _search(ev, name, lambda x: np.abs(x) ** 2 - 1.0, modulus_squared_bound, d, a, b,
                        g[:, :-1].ravel(), g[:, 1:].ravel(), first, misses=misses)
    hr = ev.at(d_g, root, name)
    pm = 180.0 - np.degrees(np.abs(np.angle(hr)))
    phase_margin, gain_xover = _worst(d_g, pm, root / t[d_g], n)
    main_xover, _ = _worst(d_g, root / t[d_g], root, n)  # the lowest gain crossover
    main_xover[np.isinf(main_xover)] = np.nan

    im = h.imag.copy()
    im[:, -1] = 0.0  # h is real at the Nyquist frequency: handled as an end point below
    re_a, re_b = h.real[:, :-1].ravel(), h.real[:, 1:].ravel()
    if first is None:  # the grid search: a crossing counts where Re H < 0 at an end
        keep = (re_a < 0) | (re_b < 0)
    else:  # intervals on which Re H > 0 for certain hold no crossing that counts
        with np.errstate(invalid="ignore"):  # an infinite bound on an interval of no width
            lower = np.maximum(0.5 * (re_a + re_b - first.v1 * (b - a)),
                               np.minimum(re_a, re_b) - first.v2 * (b - a) ** 2 / 8)
        keep = ~(lower > 0)
    d_p, root = _search(ev, name, lambda x: x.imag, _imaginary, d, a, b,
                        im[:, :-1].ravel(), im[:, 1:].ravel(), first, keep, misses)
    at_nyquist = root >= np.pi * (1 - 1e-12)  # the end point, counted below
    d_p, root = d_p[~at_nyquist], root[~at_nyquist]
    hr = ev.at(d_p, root, name)
    end = np.nonzero(h.real[:, -1] < 0)[0]
    d_p = np.concatenate([d_p, end])
    root = np.concatenate([root, theta[end, -1]])
    hr = np.concatenate([hr, h[end, -1]])
    keep = hr.real < 0
    d_p, root, mag = d_p[keep], root[keep], np.abs(hr[keep])
    below = mag < 1.0
    gain_margin, phase_xover = _worst(d_p[below], -20 * np.log10(mag[below]),
                                      root[below] / t[d_p[below]], n)
    reduction, _ = _worst(d_p[~below], 20 * np.log10(mag[~below]), root[~below], n)
    return phase_margin, gain_xover, gain_margin, phase_xover, reduction, main_xover


def refined_extremum(values: np.ndarray, theta: np.ndarray, ev, name: str, transform, of_bound,
              first=None, misses: list | None = None):
    """The minimum over theta of transform(response), and the theta where it is.

    The few smallest local minima of the grid are each refined by golden section, and the
    best kept. With ``first`` (the response's bounds on the grid's intervals) the minimum is
    also certified (:func:`.certify.certified_minimum`; ``of_bound`` maps the response's
    bounds to the function's (M1, M2)), and the smaller of the two kept: both are values the
    function takes, and where no bound is finite only the refined grid has looked."""
    best, at = _refined_grid_minimum(values, theta, ev, name, transform)
    if first is not None:
        c_best, c_at, missed = certified_minimum(
            lambda i, x: transform(ev.at(i, x, name)),
            lambda i, lo, hi: of_bound(ev.bounds(i, lo, hi, name)), theta, values,
            first=of_bound(first), boundable=ev.boundable)
        if misses is not None:
            misses.append(missed)
        win = c_best < best
        best, at = np.where(win, c_best, best), np.where(win, c_at, at)
    return best, at


def _refined_grid_minimum(values, theta, ev, name: str, transform):
    n, f = values.shape
    padded = np.pad(values, ((0, 0), (1, 1)), constant_values=np.inf)
    local = (values <= padded[:, :-2]) & (values <= padded[:, 2:])
    masked = np.where(local, values, np.inf)
    k = min(_N_EXTREMA, f)
    cand = np.argpartition(masked, k - 1, axis=1)[:, :k]
    grid_best = masked.min(axis=1)
    at = np.take_along_axis(theta, masked.argmin(axis=1)[:, None], axis=1)[:, 0]
    cand_values = np.take_along_axis(masked, cand, axis=1)
    # a local minimum well above the best one cannot overtake it on refinement
    near = cand_values <= grid_best[:, None] + 0.25 * np.abs(grid_best[:, None])
    rows, j = np.nonzero(near)
    i = cand[rows, j]
    lo, hi = _distinct_neighbours(theta, rows, i)
    x, v = golden_section(ev.fn(rows, name, transform), lo, hi)
    best = grid_best.copy()
    if rows.size:  # per design, its best refined candidate, if it beats the grid
        order = np.lexsort((v, rows))
        r = rows[order]
        head = np.r_[True, r[1:] != r[:-1]]
        r, xr, vr = r[head], x[order][head], v[order][head]
        win = vr < best[r]
        best[r[win]], at[r[win]] = vr[win], xr[win]
    return best, at


def _distinct_neighbours(theta: np.ndarray, rows: np.ndarray, i: np.ndarray):
    """The grid points either side of theta[rows, i] that differ from it by more than
    ``DISTINCT`` (relative), or the grid's ends. Near-duplicates come a few at a time (where
    clusters meet), so a few steps reach past them."""
    f = theta.shape[1]
    at = theta[rows, i]
    lo, hi = np.maximum(i - 1, 0), np.minimum(i + 1, f - 1)
    for _ in range(8):
        lo = np.where((lo > 0) & (theta[rows, lo] >= at * (1 - DISTINCT)), lo - 1, lo)
        hi = np.where((hi < f - 1) & (theta[rows, hi] <= at * (1 + DISTINCT)), hi + 1, hi)
    return theta[rows, lo], theta[rows, hi]


def _bandwidth(r: dict, theta: np.ndarray, ev, first=None, misses: list | None = None
               ) -> np.ndarray:
    """Eqs. 15-16: the first theta where |G_c| falls to |G_c(1)|/sqrt(2); with ``first`` (G_c's
    bounds on the grid's intervals) certified, no earlier crossing hiding between grid points.
    |G_c(1)| = 1, since the plant integrates and F(1) = 0, for every feedback configuration
    and integrator form."""
    n, f_len = theta.shape
    f = np.abs(r["Gc"]) ** 2 - 0.5
    below = f < 0
    i = np.where(below.any(axis=1), np.argmax(below, axis=1), f_len - 1)
    d, a, b = _grid_intervals(theta)
    j = np.tile(np.arange(f_len - 1), n)
    # certified: every interval up to the first grid dip; the grid search: that dip's own
    upto = (j < i[d]) if first is not None else (j == i[d] - 1) & below.any(axis=1)[d]
    bw = np.full(n, np.nan)
    d_b, root = _search(ev, "Gc", lambda x: np.abs(x) ** 2 - 0.5, modulus_squared_bound, d, a, b,
                        f[:, :-1].ravel(), f[:, 1:].ravel(), first, upto, misses)
    if d_b.size:
        first_root, _ = _worst(d_b, root, root, n)
        ok = np.isfinite(first_root) & (i > 0)
        bw[ok] = first_root[ok]
    return bw


def _frequency_metrics(plant: DiscretePlant, ctrl: DiscreteController, cl_poles: np.ndarray,
                       radius: np.ndarray, feed: np.ndarray,
                       certified: bool = True) -> dict[str, np.ndarray]:
    t = ctrl.sampling_period
    go_poles = np.linalg.eigvals(closed_loop_matrix(plant, ctrl, paper_open_loop=True))
    theta = frequency_grid(plant, cl_poles, go_poles)
    r = loop_responses(plant, ctrl, theta)
    ev = _Evaluator(plant, ctrl, certified=certified)
    first = dict.fromkeys(("L", "Go", "Gsat", "Gc"))
    if certified:  # the grid's intervals, bounded once for every search
        first = ev.all_bounds(*_grid_intervals(theta))
    out: dict[str, np.ndarray] = {}
    misses: list[np.ndarray] = []  # the designs of intervals the certified search left open
    (out["loop_phase_margin_deg"], out["loop_gain_crossover_rad_s"], out["loop_gain_margin_db"],
     out["loop_phase_crossover_rad_s"], out["loop_reduction_margin_db"],
     out["loop_main_crossover_rad_s"]) = crossing_margins(r["L"], theta, t, ev, "L", first["L"], misses)
    (out["phase_margin_deg"], out["gain_crossover_rad_s"], out["gain_margin_db"],
     out["phase_crossover_rad_s"], _, _) = crossing_margins(r["Go"], theta, t, ev, "Go", first["Go"],
                                                           misses)

    mm2, _ = refined_extremum(np.abs(1.0 + r["L"]) ** 2, theta, ev, "L",
                       lambda h: np.abs(1.0 + h) ** 2, lambda x: modulus_squared_bound(x, 1.0),
                       first["L"], misses)
    out["modulus_margin"] = np.sqrt(mm2)
    peak2, _ = refined_extremum(-np.abs(r["Gsat"]) ** 2, theta, ev, "Gsat", lambda h: -np.abs(h) ** 2,
                         modulus_squared_bound, first["Gsat"], misses)
    out["peak_command_gain_v_per_m"] = np.sqrt(-peak2)

    bw = _bandwidth(r, theta, ev, first["Gc"], misses)
    out["bandwidth_rad_s"] = bw / t
    out["bandwidth_w_rad_s"] = 2.0 / t * np.tan(bw / 2.0)

    n = theta.shape[0]
    if certified:
        out["certified"] = np.ones(n, dtype=bool)
        out["certified"][np.concatenate([np.empty(0, int), *misses]).astype(int)] = False
    else:  # the grid search proves nothing
        out["certified"] = np.zeros(n, dtype=bool)
    out.update(circle_metrics(plant, ctrl, radius, feed))
    return out


def circle_metrics(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                   feed: np.ndarray) -> dict[str, np.ndarray]:
    """Eqs. 17-18 and 28a at the circle's angular frequency v/R_i of a 1-D batch: the contour
    error ratio, the radius error [m] and the command amplitude [V] (NaN past the Nyquist
    frequency; the caller masks unstable designs)."""
    theta_i = feed / radius * ctrl.sampling_period
    inside = theta_i <= np.pi
    at = loop_responses(plant, ctrl, np.where(inside, theta_i, np.pi)[:, None], which=("Gc",))
    gain = np.where(inside, np.abs(at["Gc"][:, 0]), np.nan)
    return {"contour_error_ratio": 1.0 - gain, "radius_error_m": (gain - 1.0) * radius,
            "max_command_v": np.where(inside, np.abs(at["Gsat"][:, 0]), np.nan) * radius}


def closed_loop_metrics(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                        feed: np.ndarray, *, certified: bool = True, exhaustive: bool = True
                        ) -> dict[str, np.ndarray]:
    """Eqs. 12-18 and 28 for a 1-D batch without the compiled drivers (their reference).
    Unstable designs get NaN frequency-domain metrics. ``certified``: the certified search,
    else the grid search (:func:`feeddrive.evaluate`'s ``search``). Certified, the search on polynomial roots
    (:mod:`._kernel.polynomial_search`) and the interval bounds of the numpy stages
    (:mod:`.interval_bounds`) take each design in turn, the quicker first: where the kernel
    is compiled in this process, the search on polynomial roots (compiled, some 0.2 ms a
    design), then the numpy stages for what it leaves unproved if ``exhaustive``; else the
    numpy stages (vectorised, some 3 ms a design), then the search on polynomial roots, run
    as Python (some 0.3 s a design), for what they leave unproved. Designs without a modal
    plant are the numpy stages' (docs/model.md, "The guarantee")."""
    from . import _kernel  # the kernel package imports this module

    n = plant.shape[0]
    poles, rad = pole_radius(plant, ctrl)
    out = {k: np.full(n, np.nan) for k in NAN_ON_UNSTABLE}
    out["pole_radius"] = rad
    out["stable"] = rad < 1.0
    out["certified"] = ~out["stable"]  # an unstable verdict is exact: nothing is searched
    s = np.nonzero(out["stable"])[0]
    compiled = certified and _kernel.built()
    if compiled and s.size:
        s = _by_polynomials(plant, ctrl, radius, feed, s, out, exhaustive)
    if s.size:
        sub = _frequency_metrics(plant.take(s), ctrl.take(s), poles[s], radius[s], feed[s],
                                 certified)
        for k, v in sub.items():
            out[k][s] = v
        if certified and not compiled:
            _by_polynomials(plant, ctrl, radius, feed, s[~out["certified"][s]], out, False)
    return out


def _by_polynomials(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                    feed: np.ndarray, s: np.ndarray, out: dict[str, np.ndarray],
                    exhaustive: bool) -> np.ndarray:
    """The stable designs ``s`` with a modal plant searched on polynomial roots, into ``out``
    where it certifies them (or where nothing was there before); returns those left to the
    numpy stages: the designs without a modal form, and, ``exhaustive``, those the search
    could not prove."""
    from . import _kernel

    modal = np.broadcast_to(np.asarray(plant.modal, dtype=bool), plant.shape)[s]
    m = s[modal]
    if m.size:
        got = _kernel.polynomial_metrics(plant.take(m), ctrl.take(m), radius[m], feed[m],
                                         np.ones(m.size, dtype=bool))
        proved = got[:, _kernel.OUTPUTS.index("certified")] > 0.5
        take = proved | np.isnan(out["modulus_margin"][m])  # nothing better is there
        for i, k in enumerate(_kernel.OUTPUTS):
            if k in out and k not in ("stable", "pole_radius"):
                out[k][m[take]] = (got[take, i] > 0.5) if k == "certified" else got[take, i]
    left = ~modal
    if exhaustive:
        left[modal] = ~out["certified"][m]
    return s[left]
