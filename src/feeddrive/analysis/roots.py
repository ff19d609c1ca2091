"""Vectorised one-dimensional solvers: every bracket or interval of a batch at once.

* :func:`illinois`: roots in sign-change brackets, by the Illinois (modified regula falsi)
  method, to a relative width of 1e-15 (a few units in the last place);
* :func:`golden_section`: minima on intervals, by golden-section search.

``fn(index, x)`` evaluates the function of the brackets ``index`` at ``x`` (arrays of one size).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["RTOL", "golden_section", "illinois"]

RTOL = 1e-15
_GOLD = (np.sqrt(5.0) - 1.0) / 2.0


def illinois(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
              flo: np.ndarray, fhi: np.ndarray, max_iter: int = 80) -> np.ndarray:
    """Roots of fn(index, theta) in brackets [lo, hi] with sign(flo) != sign(fhi), all at once.

    Illinois method: regula falsi, halving the value kept at an end that survives twice in a row.
    Brackets leave the active set once their width is below RTOL relative.
    """
    lo, hi, flo, fhi = lo.copy(), hi.copy(), flo.copy(), fhi.copy()
    active = np.arange(lo.size)
    side = np.zeros(lo.size, dtype=np.int8)  # -1: lo was replaced last, +1: hi was
    for _ in range(max_iter):
        if active.size == 0:
            break
        a, b, fa, fb, s = lo[active], hi[active], flo[active], fhi[active], side[active]
        x = (a * fb - b * fa) / (fb - fa)
        x = np.where((x > a) & (x < b), x, 0.5 * (a + b))
        fx = fn(active, x)
        move_lo = np.sign(fx) == np.sign(fa)
        lo[active] = np.where(move_lo, x, a)
        hi[active] = np.where(move_lo, b, x)
        flo[active] = np.where(move_lo, fx, np.where(s == 1, 0.5 * fa, fa))
        fhi[active] = np.where(move_lo, np.where(s == -1, 0.5 * fb, fb), fx)
        side[active] = np.where(move_lo, -1, 1)
        hit = fx == 0
        lo[active[hit]] = hi[active[hit]] = x[hit]
        active = active[~(hit | (hi[active] - lo[active] <= RTOL * hi[active]))]
    return 0.5 * (lo + hi)


def golden_section(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
            iters: int = 26) -> tuple[np.ndarray, np.ndarray]:
    """Minimum of fn(index, theta) on [lo, hi] by golden-section search, every index at once."""
    idx = np.arange(lo.size)
    a, b = lo.copy(), hi.copy()
    c, d = b - _GOLD * (b - a), a + _GOLD * (b - a)
    fc, fd = fn(idx, c), fn(idx, d)
    for _ in range(iters):
        left = fc < fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        c, d = np.where(left, b - _GOLD * (b - a), d), np.where(left, c, a + _GOLD * (b - a))
        fp = fn(idx, np.where(left, c, d))
        fc, fd = np.where(left, fp, fd), np.where(left, fc, fp)
    x = np.where(fc < fd, c, d)
    return x, np.minimum(fc, fd)
