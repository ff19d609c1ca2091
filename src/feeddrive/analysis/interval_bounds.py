"""Bounds of a frequency response and its first two derivatives on an arc of the unit circle,
from the known poles and residues (docs/model.md, "The guarantee").

On the arc z = exp(j theta), a <= theta <= b, a response F(theta) = f(exp(j theta)) has
F' = j z f'(z) and F'' = -z f'(z) - z^2 f''(z). A partial-fraction sum c + sum r_k / (z - l_k)
therefore has

    sup |F|   <= |c| + sum |r_k| / d_k,
    sup |F'|  <= sum |r_k| / d_k^2,
    sup |F''| <= sum |r_k| (1 / d_k^2 + 2 / d_k^3),

with d_k the distance from l_k to the arc. A loop response is built from such sums (the modal
plant, the controller's lag, the differentiator, the delay) by products and quotients, and its
bounds by the product rule; a quotient needs a lower bound of the denominator's modulus, which
the values at the two ends and the second-derivative bound give. Every bound is a
:class:`IntervalBound` of arrays, one entry per interval. Rounding is not bounded: the bounds hold to
the precision of the residues.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..model.controller import DiscreteController, LoopPieces, loop_pieces, responses_of
from ..model.plant import DiscretePlant

__all__ = ["IntervalBound", "ModalForms", "arc_distance", "loop_bounds", "lower_modulus", "modal_bound",
           "modal_forms", "modal_loop_bounds", "response_bounds", "tighten"]


class IntervalBound(NamedTuple):
    """sup |F|, sup |F'| and sup |F''| (theta-derivatives) on each interval."""

    v0: np.ndarray
    v1: np.ndarray
    v2: np.ndarray

    def __add__(self, other: IntervalBound) -> IntervalBound:  # |F + G| (or |F - G|)
        return IntervalBound(self.v0 + other.v0, self.v1 + other.v1, self.v2 + other.v2)

    def __mul__(self, other: IntervalBound) -> IntervalBound:  # the product rule
        # inf * 0 (an unbounded factor on an interval of a bounded one) is NaN: no bound, which
        # the certificates read as such
        with np.errstate(invalid="ignore"):
            return IntervalBound(self.v0 * other.v0, self.v1 * other.v0 + self.v0 * other.v1,
                         self.v2 * other.v0 + 2 * self.v1 * other.v1 + self.v0 * other.v2)

    def scaled(self, c: np.ndarray) -> IntervalBound:
        c = np.abs(c)
        return IntervalBound(c * self.v0, c * self.v1, c * self.v2)


def _constant(c: np.ndarray) -> IntervalBound:
    zero = np.zeros(np.shape(c))
    return IntervalBound(np.abs(c), zero, zero)


def arc_distance(gap: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from the poles l = 1 - ``gap`` (m, K) to the arc exp(j theta), a <= theta <= b
    (each (m,), within [0, pi]). ``gap`` keeps the digits of poles near z = 1."""
    lam = 1.0 - gap
    phi = np.angle(lam)
    within = (phi >= a[:, None]) & (phi <= b[:, None])
    radial = np.abs(np.abs(lam) - 1.0)
    ends = np.minimum(np.abs(np.expm1(1j * a)[:, None] + gap),
                      np.abs(np.expm1(1j * b)[:, None] + gap))
    return np.where(within, radial, ends)


def modal_bound(c: np.ndarray, r: np.ndarray, dist: np.ndarray) -> IntervalBound:
    """Bounds of c + sum r_k / (z - l_k) from the distances of its poles to the arc."""
    ar = np.abs(r)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(ar > 0, 1.0 / dist, 0.0)
        return IntervalBound(np.abs(c) + (ar * inv).sum(-1), (ar * inv**2).sum(-1),
                     (ar * (inv**2 + 2 * inv**3)).sum(-1))


def _segment_distance(xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
    """Distance from 0 to the segment between complex xa and xb."""
    step = xb - xa
    length2 = np.abs(step) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(-(np.conj(xa) * step).real / length2, 0.0, 1.0)
    t = np.where(length2 > 0, t, 0.0)
    return np.abs(xa + t * step)


def lower_modulus(xa: np.ndarray, xb: np.ndarray, x: IntervalBound, h: np.ndarray) -> np.ndarray:
    """A lower bound of |X| on an interval of width h from its end values and its bounds
    (never negative): first order, or the linear interpolant less h^2/8 sup |X''|."""
    with np.errstate(invalid="ignore"):  # an infinite bound on an interval of no width
        first = 0.5 * (np.abs(xa) + np.abs(xb) - x.v1 * h)
        second = _segment_distance(xa, xb) - x.v2 * h**2 / 8
    return np.fmax(np.fmax(first, second), 0.0)


def tighten(x: IntervalBound, xa: np.ndarray, xb: np.ndarray, h: np.ndarray) -> IntervalBound:
    """sup |X| no more than its end values allow (the derivative bounds unchanged)."""
    ends = np.maximum(np.abs(xa), np.abs(xb))
    with np.errstate(invalid="ignore"):  # an infinite bound on an interval of no width
        v0 = np.fmin(x.v0, np.fmin(ends + x.v2 * h**2 / 8,
                                   0.5 * (np.abs(xa) + np.abs(xb) + x.v1 * h)))
    return IntervalBound(v0, x.v1, x.v2)


def _reciprocal(x: IntervalBound, low: np.ndarray) -> IntervalBound:
    """Bounds of 1/X where |X| >= low (infinite where low is 0)."""
    with np.errstate(divide="ignore"):
        inv = np.where(low > 0, 1.0 / low, np.inf)
    return IntervalBound(inv, x.v1 * inv**2, x.v2 * inv**2 + 2 * x.v1**2 * inv**3)


def _ends(pieces: LoopPieces) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The responses at the two ends, from the pieces evaluated at (a, b)."""
    values = responses_of(pieces, ("L", "Gsat", "Gc", "Go", "Go_den", "forward"))
    values.update(p_t=pieces.p_t, p_pos=pieces.p_pos, p_vel=pieces.p_vel)
    return {k: (v[:, 0], v[:, 1]) for k, v in values.items()}


def loop_bounds(plant: DiscretePlant, ctrl: DiscreteController, a: np.ndarray,
                b: np.ndarray, forms: ModalForms | None = None) -> dict[str, IntervalBound]:
    """Bounds of L, G_sat, G_c and G_o on [a_i, b_i] for design i of a 1-D batch (one interval
    per design; ``plant``, ``ctrl`` and ``forms`` taken at the intervals' designs).

    L's come from its factors; the closed-loop responses' from their factors and, with
    ``forms``, from their own poles and residues, whichever is smaller. Designs whose plant is
    not in modal form get infinite factor bounds."""
    h = b - a
    e = _ends(loop_pieces(plant, ctrl, np.stack([a, b], axis=-1)))
    dist = arc_distance(plant.gap, a, b)
    d_one = np.abs(np.expm1(1j * a))  # the plant's integrator, z = 1
    one = IntervalBound(1.0 / d_one, 1.0 / d_one**2, 1.0 / d_one**2 + 2.0 / d_one**3)
    n = float(ctrl.delay)
    delay = IntervalBound(np.ones_like(a), np.full_like(a, n), np.full_like(a, n * n))
    p_t = modal_bound(plant.bx, plant.rho, dist) * one * delay
    p_m = p_t + modal_bound(np.zeros_like(a), plant.sigma, dist) * delay
    pick = {"p_t": p_t}
    for name, flag in (("p_pos", ctrl.position_from_motor), ("p_vel", ctrl.velocity_from_motor)):
        pick[name] = IntervalBound(*(np.where(flag, m, t) for m, t in zip(p_m, p_t, strict=True)))
    pick = {k: tighten(v, *e[k], h) for k, v in pick.items()}
    t = ctrl.sampling_period
    g = t / ctrl.tau_vi
    gap = ctrl.one_minus_pole[:, None]
    gvc = modal_bound(ctrl.kv * (1 + g * ctrl.ki), (ctrl.kv * g * ctrl.ki * ctrl.pole)[:, None],
                      arc_distance(gap, a, b))
    deriv = IntervalBound(2 * np.sin(b / 2) / t, 1.0 / t, 1.0 / t)
    ff = deriv.scaled(ctrl.kf)
    loop = tighten(gvc * (pick["p_pos"].scaled(ctrl.kp) + deriv * pick["p_vel"]), *e["L"], h)
    forward = tighten(gvc * (_constant(ctrl.kp) + ff), *e["forward"], h)
    one_plus = lower_modulus(1.0 + e["L"][0], 1.0 + e["L"][1], loop, h)
    gsat = tighten(forward * _reciprocal(loop, one_plus), *e["Gsat"], h)
    gc = tighten(gsat * pick["p_t"], *e["Gc"], h)
    den = gvc * (deriv * pick["p_vel"] + ff * pick["p_pos"])
    den_low = lower_modulus(*e["Go_den"], den, h)
    go = tighten(forward * pick["p_pos"] * _reciprocal(den, den_low), *e["Go"], h)
    out = {"L": loop, "Gsat": gsat, "Gc": gc, "Go": go}
    if not plant.modal.all():
        bad = ~plant.modal
        out = {k: IntervalBound(*(np.where(bad, np.inf, x) for x in v)) for k, v in out.items()}
    if forms is not None:
        for k, v in modal_loop_bounds(forms, a, b, e).items():
            out[k] = _least(out[k], v)
    return out


#: an eigenvector basis worse conditioned than this gives residues too inexact to bound with
_COND_LIMIT = 1e8
#: the residues hold to about cond * eps: a margin on every bound drawn from them
_SAFETY = 1.0 + 1e-6


class ModalForms(NamedTuple):
    """G_sat, G_c and G_o of a 1-D batch as D + sum r_k / (z - l_k) from the closed-loop
    realisations (:func:`feeddrive.model.controller.closed_loop_matrix` with ``reference``);
    ``ok`` is False where the eigenvector basis is ill-conditioned."""

    gap_cl: np.ndarray
    gap_go: np.ndarray
    d_sat: np.ndarray
    r_sat: np.ndarray
    r_c: np.ndarray
    r_go: np.ndarray
    ok: np.ndarray

    def take(self, index) -> ModalForms:
        return ModalForms(*(v[index] for v in self))


def _modes(a: np.ndarray, b: np.ndarray):
    lam, vec = np.linalg.eig(a)
    inv = np.linalg.inv(vec)
    cond = np.linalg.norm(vec, axis=(-2, -1)) * np.linalg.norm(inv, axis=(-2, -1))
    return lam, vec, (inv @ b[..., None])[..., 0], cond


def modal_forms(plant: DiscretePlant, ctrl: DiscreteController) -> ModalForms:
    """The closed-loop responses' poles and residues (one eigendecomposition per loop)."""
    from ..model.controller import closed_loop_matrix
    from ..model.plant import C_MOTOR, C_TABLE

    a, b, c_u, d_u = closed_loop_matrix(plant, ctrl, reference=True)
    lam, vec, wb, cond = _modes(a, b)
    r_sat = np.einsum("...i,...ik->...k", c_u, vec) * wb
    r_c = vec[..., 0, :] * wb
    a_o, b_o, _, _ = closed_loop_matrix(plant, ctrl, paper_open_loop=True, reference=True)
    lam_o, vec_o, wb_o, cond_o = _modes(a_o, b_o)
    c_pos = np.where(ctrl.position_from_motor[..., None], C_MOTOR, C_TABLE)
    r_go = np.einsum("...i,...ik->...k", c_pos, vec_o[..., :4, :]) * wb_o
    ok = (cond < _COND_LIMIT) & (cond_o < _COND_LIMIT)
    return ModalForms(1.0 - lam, 1.0 - lam_o, d_u, r_sat, r_c, r_go, ok)


def modal_loop_bounds(forms: ModalForms, a: np.ndarray, b: np.ndarray,
                      ends: dict[str, tuple[np.ndarray, np.ndarray]],
                      only: str | None = None) -> dict[str, IntervalBound]:
    """Bounds of G_sat, G_c and G_o (or ``only`` one of them) on [a_i, b_i] from their own
    poles and residues (``forms`` taken at the intervals' designs); infinite where
    ``forms.ok`` is False."""
    h = b - a
    zero = np.zeros_like(a)
    if only in (None, "Gsat", "Gc"):
        dist = arc_distance(forms.gap_cl, a, b)
    make = {"Gsat": lambda: modal_bound(forms.d_sat, forms.r_sat, dist),
            "Gc": lambda: modal_bound(zero, forms.r_c, dist),
            "Go": lambda: modal_bound(zero, forms.r_go, arc_distance(forms.gap_go, a, b))}
    out = {k: f() for k, f in make.items() if only in (None, k)}
    for k, v in out.items():
        v = IntervalBound(*(np.where(forms.ok, x * _SAFETY, np.inf) for x in v))
        out[k] = tighten(v, *ends[k], h)
    return out


def _least(x: IntervalBound, y: IntervalBound) -> IntervalBound:
    """Both bound the same function: the smaller of each."""
    return IntervalBound(*(np.minimum(p, q) for p, q in zip(x, y, strict=True)))


def response_bounds(plant: DiscretePlant, ctrl: DiscreteController, a: np.ndarray,
                    b: np.ndarray, name: str, forms: ModalForms | None = None) -> IntervalBound:
    """The bounds of one response (``"L"``, ``"Gsat"``, ``"Gc"`` or ``"Go"``) as
    :func:`loop_bounds` gives them, computing only what that one needs: a closed-loop response
    with well-conditioned modal forms everywhere is bounded from those alone."""
    if name == "L" or forms is None or not forms.ok.all():
        return loop_bounds(plant, ctrl, a, b, forms)[name]
    from ..model.controller import loop_responses

    h = loop_responses(plant, ctrl, np.stack([a, b], axis=-1), which=(name,))[name]
    ends = {name: (h[:, 0], h[:, 1])}
    return modal_loop_bounds(forms, a, b, ends, only=name)[name]
