"""Margins of any SISO discrete open loop, by the crossing search of the design metrics.

A user's loop ``(A, B, C, D, dt)`` gets the treatment a design's L gets (docs/model.md,
"Numerics"): a frequency grid in theta = omega dt with sinh-spaced clusters around its most
lightly damped open-loop poles, zeros and closed-loop poles; every grid interval certified
from the poles and residues (:mod:`.certify`), so no crossing is missed, each crossing refined
by the Illinois method; the modulus margin as a certified minimum. The response
is evaluated in modal form, ``D + sum r_k / (z - lambda_k)``, or by a linear solve when A is
not safely diagonalisable. Worst margins over all crossings, as for a design.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from ..errors import DesignError
from .frequency_grid import BASE_GRID, NYQUIST_GRID, THETA_MIN, sharpest_poles
from .interval_bounds import IntervalBound, arc_distance, modal_bound, tighten
from .metrics import crossing_margins, modulus_squared_bound, refined_extremum

__all__ = ["LoopMargins", "system_margins"]

_CLUSTERS = 4
_COND_LIMIT = 1e8


class LoopMargins(NamedTuple):
    """The margins of one open loop under unity negative feedback (SI; inf where no crossing)."""

    gain_margin_db: float
    phase_margin_deg: float
    reduction_margin_db: float
    modulus_margin: float
    phase_crossover_rad_s: float
    gain_crossover_rad_s: float
    modulus_margin_rad_s: float
    stable: bool
    #: every crossing and the modulus margin proved found (False where the loop has no
    #: well-conditioned modal form to bound it from, or the proof stopped short)
    certified: bool = True


class _Response:
    """L(e^{j theta}) of one system, with the evaluator interface the crossing search takes."""

    #: an unbounded interval is not split (the bounds are infinite only without a modal form)
    boundable = None

    def __init__(self, a, b, c, d):
        self.d = d
        lam, vec = np.linalg.eig(a)
        if a.shape[0] and np.linalg.cond(vec) < _COND_LIMIT:
            self.lam, self.res = lam, (c @ vec) * np.linalg.solve(vec, b)
            self.a = None
        else:
            self.a, self.b, self.c = a, b, c

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        z = np.exp(1j * theta)
        if self.a is None:
            return self.d + (self.res / (z[..., None] - self.lam)).sum(axis=-1)
        n = self.a.shape[0]
        m = z[..., None, None] * np.eye(n) - self.a
        x = np.linalg.solve(m, np.broadcast_to(self.b[:, None], m.shape[:-1] + (1,)))[..., 0]
        return self.d + x @ self.c

    # the interface of metrics._Evaluator: ``designs`` index the one system
    def at(self, designs, theta, name):
        return self(np.asarray(theta, dtype=float))

    def fn(self, designs, name, transform):
        return lambda sel, x: transform(self(np.asarray(x, dtype=float)))

    def bounds(self, designs, a, b, name) -> IntervalBound:
        """Bounds of L on each interval [a, b] from its poles and residues; infinite where the
        system is not in modal form (nothing is then certified)."""
        if self.a is not None or self.lam.size == 0:
            inf = np.full(a.shape, np.inf if self.a is not None else 0.0)
            return IntervalBound(inf + abs(self.d), inf, inf)
        m = a.size
        gap = np.broadcast_to(1.0 - self.lam, (m, self.lam.size))
        bound = modal_bound(np.full(m, self.d), np.broadcast_to(self.res, gap.shape),
                            arc_distance(gap, a, b))
        return tighten(bound, self(a), self(b), b - a)


def _matrices(a, b, c, d, dt):
    a = np.atleast_2d(np.asarray(a, dtype=float))
    n = a.shape[0] if a.size else 0
    a = a.reshape(n, n)
    b = np.asarray(b, dtype=float).reshape(-1)
    c = np.asarray(c, dtype=float).reshape(-1)
    d = np.asarray(d, dtype=float).reshape(-1)
    if a.shape != (n, n) or b.size != n or c.size != n or d.size != 1:
        raise DesignError("system", f"expected a SISO system (A n x n, B n x 1, C 1 x n, D 1 x 1), "
                          f"got A {a.shape}, B {b.size}, C {c.size}, D {d.size}")
    if not all(np.isfinite(m).all() for m in (a, b, c, d)):
        raise DesignError("system", "the matrices hold NaN or inf")
    if not (isinstance(dt, (int, float, np.floating)) and not isinstance(dt, bool)
            and np.isfinite(dt) and dt > 0):
        raise DesignError("system", f"needs a discrete sampling period dt > 0, got {dt!r} "
                          "(sample a continuous loop first, e.g. control.sample_system)")
    return a, b, c, float(d[0]), float(dt)


def _zeros(a, b, c, d) -> np.ndarray:
    """Finite transmission zeros of the SISO system (a generalised eigenproblem)."""
    n = a.shape[0]
    pencil = np.block([[a, b[:, None]], [c[None, :], np.array([[d]])]])
    mass = np.zeros((n + 1, n + 1))
    mass[:n, :n] = np.eye(n)
    z = scipy.linalg.eigvals(pencil, mass)
    return z[np.isfinite(z)]


def _grid(features: list[np.ndarray]) -> np.ndarray:
    parts = [BASE_GRID[None, :], NYQUIST_GRID[None, :]]
    for poles in features:
        upper = poles[np.abs(poles) > 0]
        if upper.size == 0:
            continue
        count = min(_CLUSTERS, int((upper.imag > 0).sum()))
        if count:
            parts += sharpest_poles(upper[None, :], count)
    theta = np.clip(np.concatenate(parts, axis=1), THETA_MIN, np.pi)
    return np.unique(theta)[None, :]


def system_margins(a, b, c, d, dt) -> LoopMargins:
    """Margins of the discrete open loop ``(A, B, C, D)`` with sampling period ``dt`` [s].

    The loop is closed by unity negative feedback; ``stable`` is that closed loop's verdict
    (every eigenvalue of A - B C / (1 + D) inside the unit circle). The margins are computed
    from the frequency response whether or not it is stable.
    """
    a, b, c, d, dt = _matrices(a, b, c, d, dt)
    if abs(1.0 + d) < 1e-14:
        raise DesignError("system", "1 + D = 0: the unity-feedback loop is not well posed")
    a_cl = a - np.outer(b, c) / (1.0 + d)
    cl = np.linalg.eigvals(a_cl) if a.size else np.empty(0)
    stable = bool(np.all(np.abs(cl) < 1.0))
    ol = np.linalg.eigvals(a) if a.size else np.empty(0)
    theta = _grid([ol, cl, _zeros(a, b, c, d) if a.size else np.empty(0)])
    response = _Response(a, b, c, d)
    h = response(theta)
    t = np.array([dt])
    d = np.zeros(theta.shape[1] - 1, dtype=int)
    first = response.bounds(d, theta[0, :-1], theta[0, 1:], "L")
    misses: list[np.ndarray] = []
    pm, wg, gm, wp, red, _ = crossing_margins(h, theta, t, response, "L", first, misses)
    mm2, at = refined_extremum(np.abs(1.0 + h) ** 2, theta, response, "L",
                        lambda x: np.abs(1.0 + x) ** 2, lambda x: modulus_squared_bound(x, 1.0), first,
                        misses)
    mm = np.sqrt(mm2)
    certified = not any(m.size for m in misses)
    return LoopMargins(float(gm[0]), float(pm[0]), float(red[0]), float(mm[0]), float(wp[0]),
                       float(wg[0]), float(at[0] / dt), stable, certified)
