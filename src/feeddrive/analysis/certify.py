"""Certified searches on a frequency grid: no crossing and no extremum is missed
(docs/model.md, "The guarantee").

Each grid interval [a, b] of each design is either certified or bisected, all intervals of a
batch at once, until every one is certified:

* **roots** of a real f with |f'| <= M1 and |f''| <= M2 on the interval (from
  :mod:`feeddrive.analysis.interval_bounds`): same signs at both ends and |f(a)| + |f(b)| > M1 h, or
  min |f(a)|, |f(b)| > M2 h^2 / 8 (the linear interpolant's error), rule out any root; a sign
  change with |f(b) - f(a)| > M2 h^2 makes f strictly monotone, so the bracket holds exactly
  one root. An interval narrower than ``rtol`` b is not split further: a pair of roots that
  close moves no margin by more than M1 rtol b. Nor is one without a finite bound (a response
  not in modal form), nor any once a round would hold more than :data:`MAX_LIVE` intervals:
  those are taken as the grid shows them, and counted as ``unresolved``.
* **the minimum** of a real v: an interval whose lower bound max((v(a) + v(b) - M1 h) / 2,
  min v(a), v(b) - M2 h^2 / 8) is within the tolerance of the best value sampled so far cannot
  hold a smaller one; the others are bisected and their midpoints sampled. The best sample is
  then the minimum to that tolerance. An interval too narrow to split whose lower bound is
  still below it is unresolved only if it is below by more than :data:`SLACK` (relative).

``f(index, x)`` evaluates the function of the intervals ``index`` at ``x``; ``bounds(index, a,
b)`` returns (M1, M2) of that function on each interval. ``rtol`` defaults to the module's
:data:`RTOL` at the time of the call.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

__all__ = ["MAX_LIVE", "MAX_ROUNDS", "RTOL", "SLACK", "Brackets", "Minimum", "certified_minimum",
           "isolate_roots"]

RTOL = 1e-12
#: an interval of a minimum's search too narrow to split (``rtol``) still counts as certified
#: where its lower bound is within this (relative) of the minimum: the guarantee every metric
#: is held to, far above the roundoff of the bounds that stops the bisection there
SLACK = 1e-9
MAX_ROUNDS = 64
#: at most this many intervals in one round of a batch: past it, no more are split
MAX_LIVE = 1_000_000

_Fn = Callable[[np.ndarray, np.ndarray], np.ndarray]
_BoundsFn = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class Brackets(NamedTuple):
    """Brackets of one root each: the design of each, its ends and f there; ``unresolved``
    counts the intervals that could not be certified (too small to split, without a finite
    bound, or past the limits), ``unresolved_designs`` names their designs (one entry per
    interval)."""

    design: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    flo: np.ndarray
    fhi: np.ndarray
    unresolved: int
    unresolved_designs: np.ndarray


class Minimum(NamedTuple):
    """A certified minimum per design: its value, where it is, and the designs (one entry per
    interval) whose minimum could not be certified (an interval too small to split, without a
    finite bound, or past the limits)."""

    best: np.ndarray
    at: np.ndarray
    unresolved_designs: np.ndarray


def _split(d, a, b, fa, fb, f: _Fn):
    m = 0.5 * (a + b)
    fm = f(d, m)
    return (np.concatenate([d, d]), np.concatenate([a, m]), np.concatenate([m, b]),
            np.concatenate([fa, fm]), np.concatenate([fm, fb]))


def isolate_roots(f: _Fn, bounds: _BoundsFn, d: np.ndarray, a: np.ndarray, b: np.ndarray,
                  fa: np.ndarray, fb: np.ndarray, *, first: tuple | None = None,
                  rtol: float | None = None, boundable: np.ndarray | None = None) -> Brackets:
    """Every root of f on the intervals, each in a bracket of its own.

    ``first`` may give (M1, M2) of the starting intervals (computed once for several
    functions). ``boundable`` (per design) marks the designs whose bounds are finite on a
    narrow enough interval (an infinite one comes of a quotient whose denominator's lower
    bound reached 0 on a wide interval): their unbounded intervals are split, the others'
    taken as the grid shows them."""
    rtol = RTOL if rtol is None else rtol
    found: list[tuple] = []
    missed: list[np.ndarray] = []
    for round_ in range(MAX_ROUNDS):
        if d.size == 0:
            break
        h = b - a
        m1, m2 = first if round_ == 0 and first is not None else bounds(d, a, b)
        same = np.sign(fa) * np.sign(fb) > 0
        small = np.minimum(np.abs(fa), np.abs(fb))
        with np.errstate(invalid="ignore"):
            empty = same & ((np.abs(fa) + np.abs(fb) > m1 * h) | (small > m2 * h**2 / 8))
            single = ~same & (np.abs(fb - fa) > m2 * h**2)
        # an interval without a finite bound (no modal form) is taken as the grid shows it, as
        # is every interval once a round would hold too many
        unbounded = ~np.isfinite(m2) & (True if boundable is None else ~boundable[d])
        tiny = (h <= rtol * b) | unbounded | (2 * d.size > MAX_LIVE)
        drop = empty.copy()
        done = ~drop & ~same & (single | tiny)
        missed.append(d[~drop & same & tiny])
        drop |= same & tiny
        found.append((d[done], a[done], b[done], fa[done], fb[done]))
        rest = ~(drop | done)
        d, a, b, fa, fb = _split(d[rest], a[rest], b[rest], fa[rest], fb[rest], f)
    else:
        missed.append(d)
    parts = [np.concatenate(x) for x in zip(*found, strict=True)] if found else [
        np.empty(0, dtype=int)] + [np.empty(0)] * 4
    misses = np.concatenate(missed) if missed else np.empty(0, dtype=int)
    return Brackets(*parts, misses.size, misses)


def certified_minimum(v: _Fn, bounds: _BoundsFn, theta: np.ndarray, values: np.ndarray, *,
                      first: tuple | None = None, rtol: float | None = None,
                      boundable: np.ndarray | None = None) -> Minimum:
    """The minimum over theta of each design's v, to ``rtol`` of its value, and where it is
    (:class:`Minimum`, with the designs it could not certify).

    ``theta`` and ``values`` (n, F) are the grid and v on it; ``first`` and ``boundable`` as
    for :func:`isolate_roots`, ``first`` for the grid's intervals in row-major order."""
    rtol = RTOL if rtol is None else rtol
    n, f = values.shape
    arg = np.argmin(values, axis=1)
    best = values[np.arange(n), arg].copy()
    at = theta[np.arange(n), arg].copy()
    d = np.repeat(np.arange(n), f - 1)
    a, b = theta[:, :-1].ravel(), theta[:, 1:].ravel()
    va, vb = values[:, :-1].ravel(), values[:, 1:].ravel()
    missed: list[np.ndarray] = []
    for round_ in range(MAX_ROUNDS):
        if d.size == 0:
            break
        h = b - a
        m1, m2 = first if round_ == 0 and first is not None else bounds(d, a, b)
        with np.errstate(invalid="ignore"):
            lower = np.maximum(0.5 * (va + vb - m1 * h), np.minimum(va, vb) - m2 * h**2 / 8)
        tol = rtol * np.abs(best[d]) + 1e-300
        open_ = ~(lower >= best[d] - tol)
        bounded = np.isfinite(m2) | (False if boundable is None else boundable[d])
        rest = open_ & (h > rtol * b) & bounded
        close = lower >= best[d] - (SLACK * np.abs(best[d]) + 1e-300)
        missed.append(d[open_ & ~rest & ~close])
        if 2 * rest.sum() > MAX_LIVE:
            missed.append(d[rest])
            break
        d, a, b, va, vb = _split(d[rest], a[rest], b[rest], va[rest], vb[rest], v)
        k = d.size // 2
        mids, vm = b[:k], vb[:k]  # the new midpoints and their values
        order = np.lexsort((vm, d[:k]))
        dd = d[:k][order]
        head = np.r_[True, dd[1:] != dd[:-1]] if dd.size else np.empty(0, dtype=bool)
        win = vm[order][head] < best[dd[head]]
        best[dd[head][win]] = vm[order][head][win]
        at[dd[head][win]] = mids[order][head][win]
    else:
        missed.append(d)
    return Minimum(best, at, np.concatenate(missed) if missed else np.empty(0, dtype=int))
