"""Fronts: the feasible non-dominated set, its hypervolume, the compromise on it, and how one
front stands against another (the integrated design against the sequential one).

All objectives here are in minimisation form (a maximised one negated), as pymoo takes them.
"""

from __future__ import annotations

import numpy as np
from pymoo.indicators.hv import HV
from pymoo.mcdm.pseudo_weights import PseudoWeights
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

__all__ = ["compare_fronts", "compromise_index", "hypervolume", "non_dominated"]


def non_dominated(f: np.ndarray, g: np.ndarray, among: np.ndarray | None = None) -> np.ndarray:
    """The feasible rows that no other feasible row dominates.

    Parameters
    ----------
    f : ndarray
        (n, m) objectives in minimisation form.
    g : ndarray
        (n, k) constraint values, <= 0 where met.
    among : ndarray, optional
        The rows to consider (default all).

    Returns
    -------
    ndarray
        Their indices, ascending, one per distinct objective vector (the first evaluated).
    """
    rows = np.arange(len(f)) if among is None else np.asarray(among, dtype=int)
    rows = rows[(g[rows] <= 0).all(axis=1) & np.isfinite(f[rows]).all(axis=1)]
    if len(rows) == 0:
        return rows
    _, first = np.unique(f[rows], axis=0, return_index=True)
    rows = rows[np.sort(first)]
    best = NonDominatedSorting().do(f[rows], only_non_dominated_front=True)
    return np.sort(rows[best])


def hypervolume(f: np.ndarray) -> float:
    """The hypervolume of normalised objectives against the reference point 1 in each.

    Parameters
    ----------
    f : ndarray
        (n, m) objectives normalised to [0, 1] (rows not better than the reference in every
        objective add nothing).

    Returns
    -------
    float
        The hypervolume.
    """
    f = np.atleast_2d(f)
    inside = f[(f < 1.0).all(axis=1)] if f.size else f
    if len(inside) == 0:
        return 0.0
    return float(HV(ref_point=np.ones(f.shape[1]))(inside))


def compromise_index(f: np.ndarray) -> int:
    """The compromise on a front: pymoo's pseudo-weights with equal weights, over the objectives
    that vary along the front.

    Parameters
    ----------
    f : ndarray
        The front, (n, m), in minimisation form.

    Returns
    -------
    int
        The compromise's row; the first row when the front is one point.
    """
    spread = f.max(axis=0) > f.min(axis=0)
    if len(f) == 1 or not spread.any():
        return 0
    live = f[:, spread]
    weights = np.full(live.shape[1], 1.0 / live.shape[1])
    return int(PseudoWeights(weights).do(live))


def compare_fronts(integrated: np.ndarray, sequential: np.ndarray) -> dict:
    """How the ``integrated`` front stands against the ``sequential`` one.

    Parameters
    ----------
    integrated, sequential : ndarray
        The two fronts, (n, m), in minimisation form.

    Returns
    -------
    dict
        ``dominated_share``: share of sequential designs some integrated design dominates;
        ``hypervolume_integrated`` / ``hypervolume_sequential``: both fronts normalised together
        (0 at the joint best, 1 a tenth of the joint spread beyond the joint worst);
        ``improvement``: per objective j, the largest gain in j at no loss in the others (no
        worse than by 0.1 % of their joint spread), over the sequential designs (0 where none
        improves), in the objective's unit.
    """
    both = np.vstack([integrated, sequential])
    lo, hi = both.min(axis=0), both.max(axis=0)
    span = np.where(hi > lo, hi - lo, np.maximum(np.abs(hi), 1e-12))
    ref = hi + 0.1 * span

    def norm(f):
        return (f - lo) / (ref - lo)

    le = (integrated[:, None, :] <= sequential[None, :, :])
    lt = (integrated[:, None, :] < sequential[None, :, :])
    dominated = (le.all(axis=2) & lt.any(axis=2)).any(axis=0)
    near = integrated[:, None, :] <= sequential[None, :, :] + 1e-3 * np.where(hi > lo, hi - lo, 0)
    m = integrated.shape[1]
    improvement = []
    for j in range(m):
        others = np.delete(near, j, axis=2).all(axis=2)  # (n_int, n_seq): no worse elsewhere
        gain = np.where(others, sequential[None, :, j] - integrated[:, None, j], 0.0)
        improvement.append(float(max(gain.max(), 0.0)))
    return {"dominated_share": float(dominated.mean()),
            "hypervolume_integrated": hypervolume(norm(integrated)),
            "hypervolume_sequential": hypervolume(norm(sequential)),
            "improvement": improvement}
