"""Design requirements of the closed loop (Eqs. 12-18, 28), one vectorised pass over a batch.

Crossings are found, not sampled. Every design gets its own frequency grid in theta = omega T_s
(rad/sample, :mod:`feeddrive.analysis.grid`). Every sign change on that grid is a bracket;
all brackets of the batch are then refined together by the Illinois (modified regula falsi)
method to a relative width of 1e-12, and extrema (modulus margin, peak command gain) by
golden-section search. Reductions over the crossings of one design (worst margin, first
bandwidth crossing) are sorts, not loops.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..model.controller import DiscreteController, closed_loop_matrix, loop_responses
from ..model.plant import DiscretePlant
from .catalog import NAN_ON_UNSTABLE
from .grid import frequency_grid
from .roots import golden_section, illinois

__all__ = ["closed_loop_metrics", "pole_radius"]

_N_EXTREMA = 3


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
    """Evaluates one transformed response of a 1-D batch at one theta per selected design."""

    def __init__(self, plant: DiscretePlant, ctrl: DiscreteController):
        self.plant, self.ctrl = plant, ctrl

    def at(self, designs: np.ndarray, theta: np.ndarray, name: str) -> np.ndarray:
        r = loop_responses(self.plant.take(designs, response_only=True),
                           self.ctrl.take(designs), theta[:, None], which=(name,))
        return r[name][:, 0]

    def fn(self, designs: np.ndarray, name: str, transform: Callable[[np.ndarray], np.ndarray]):
        return lambda sel, x: transform(self.at(designs[sel], x, name))


def _log_abs(h):
    return np.log(np.abs(h))


def _sin_angle(h):
    return h.imag / np.abs(h)


def _roots(f: np.ndarray, theta: np.ndarray, ev: _Evaluator, name: str, transform, mask=None):
    """All sign changes of ``f`` (n, F) on the grid, refined: (design index, theta root)."""
    change = f[:, :-1] * f[:, 1:] < 0
    if mask is not None:
        change &= mask
    d, i = np.nonzero(change)
    if d.size == 0:
        return d, np.empty(0)
    return d, illinois(ev.fn(d, name, transform), theta[d, i], theta[d, i + 1],
                        f[d, i], f[d, i + 1])


def _margins(h: np.ndarray, theta: np.ndarray, t: np.ndarray, ev: _Evaluator, name: str):
    """Eq. 13 over every crossing of ``h`` (n, F): the worst phase, gain and reduction margins."""
    n = h.shape[0]
    d, root = _roots(_log_abs(h), theta, ev, name, _log_abs)
    hr = ev.at(d, root, name)
    pm = 180.0 - np.degrees(np.abs(np.angle(hr)))
    phase_margin, gain_xover = _worst(d, pm, root / t[d], n)
    main_xover, _ = _worst(d, root / t[d], root, n)  # the lowest gain crossover
    main_xover[np.isinf(main_xover)] = np.nan

    s = _sin_angle(h)
    s[:, -1] = 0.0  # h is real at the Nyquist frequency: handled as an end point below
    neg = (h.real[:, :-1] < 0) | (h.real[:, 1:] < 0)
    d, root = _roots(s, theta, ev, name, _sin_angle, mask=neg)
    hr = ev.at(d, root, name)
    end = np.nonzero(h.real[:, -1] < 0)[0]
    d = np.concatenate([d, end])
    root = np.concatenate([root, theta[end, -1]])
    hr = np.concatenate([hr, h[end, -1]])
    keep = hr.real < 0
    d, root, mag = d[keep], root[keep], np.abs(hr[keep])
    below = mag < 1.0
    gain_margin, phase_xover = _worst(d[below], -20 * np.log10(mag[below]),
                                      root[below] / t[d[below]], n)
    reduction, _ = _worst(d[~below], 20 * np.log10(mag[~below]), root[~below], n)
    return phase_margin, gain_xover, gain_margin, phase_xover, reduction, main_xover


def _extremum(values: np.ndarray, theta: np.ndarray, ev: _Evaluator, name: str, transform):
    """Refined minimum over theta of transform(response), and the theta where it is: the few
    smallest local minima of the grid are each refined by golden section, and the best kept."""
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
    lo = theta[rows, np.maximum(i - 1, 0)]
    hi = theta[rows, np.minimum(i + 1, f - 1)]
    x, v = golden_section(ev.fn(rows, name, transform), lo, hi)
    best = grid_best.copy()
    if rows.size:  # per design, its best refined candidate, if it beats the grid
        order = np.lexsort((v, rows))
        r = rows[order]
        first = np.r_[True, r[1:] != r[:-1]]
        r, xr, vr = r[first], x[order][first], v[order][first]
        win = vr < best[r]
        best[r[win]], at[r[win]] = vr[win], xr[win]
    return best, at


def _frequency_metrics(plant: DiscretePlant, ctrl: DiscreteController, cl_poles: np.ndarray,
                       radius: np.ndarray, feed: np.ndarray) -> dict[str, np.ndarray]:
    t = ctrl.sampling_period
    go_poles = np.linalg.eigvals(closed_loop_matrix(plant, ctrl, paper_open_loop=True))
    theta = frequency_grid(plant, cl_poles, go_poles)
    r = loop_responses(plant, ctrl, theta)
    ev = _Evaluator(plant, ctrl)
    out: dict[str, np.ndarray] = {}
    (out["loop_phase_margin_deg"], out["loop_gain_crossover_rad_s"], out["loop_gain_margin_db"],
     out["loop_phase_crossover_rad_s"], out["loop_reduction_margin_db"],
     out["loop_main_crossover_rad_s"]) = _margins(r["L"], theta, t, ev, "L")
    (out["phase_margin_deg"], out["gain_crossover_rad_s"], out["gain_margin_db"],
     out["phase_crossover_rad_s"], _, _) = _margins(r["Go"], theta, t, ev, "Go")

    out["modulus_margin"], _ = _extremum(np.abs(1.0 + r["L"]), theta, ev, "L",
                                         lambda h: np.abs(1.0 + h))
    peak, _ = _extremum(-np.abs(r["Gsat"]), theta, ev, "Gsat", lambda h: -np.abs(h))
    out["peak_command_gain_v_per_m"] = -peak

    # Eqs. 15-16: the first frequency where |G_c| falls to |G_c(1)|/sqrt(2); |G_c(1)| = 1, since
    # the plant integrates and F(1) = 0, for every feedback configuration and integrator form
    f = np.abs(r["Gc"]) ** 2 - 0.5
    below = f < 0
    i = np.argmax(below, axis=1)
    ok = below.any(axis=1) & (i > 0)
    d = np.nonzero(ok)[0]
    bw = np.full(theta.shape[0], np.nan)
    if d.size:
        bw[d] = illinois(ev.fn(d, "Gc", lambda h: np.abs(h) ** 2 - 0.5),
                          theta[d, i[d] - 1], theta[d, i[d]], f[d, i[d] - 1], f[d, i[d]])
    out["bandwidth_rad_s"] = bw / t
    out["bandwidth_w_rad_s"] = 2.0 / t * np.tan(bw / 2.0)

    # Eqs. 17-18 and 28a at the circle's angular frequency
    theta_i = feed / radius * t
    inside = theta_i <= np.pi
    at = loop_responses(plant, ctrl, np.where(inside, theta_i, np.pi)[:, None], which=("Gc",))
    gain = np.where(inside, np.abs(at["Gc"][:, 0]), np.nan)
    out["contour_error_ratio"] = 1.0 - gain
    out["radius_error_m"] = (gain - 1.0) * radius
    out["max_command_v"] = np.where(inside, np.abs(at["Gsat"][:, 0]), np.nan) * radius
    return out


def closed_loop_metrics(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                        feed: np.ndarray) -> dict[str, np.ndarray]:
    """Eqs. 12-18 and 28 for a 1-D batch. Unstable designs get NaN frequency-domain metrics."""
    n = plant.shape[0]
    poles, rad = pole_radius(plant, ctrl)
    out = {k: np.full(n, np.nan) for k in NAN_ON_UNSTABLE}
    out["pole_radius"] = rad
    out["stable"] = rad < 1.0
    s = np.nonzero(out["stable"])[0]
    if s.size:
        sub = _frequency_metrics(plant.take(s), ctrl.take(s), poles[s], radius[s], feed[s])
        for k, v in sub.items():
            out[k][s] = v
    return out
