"""The optimisation front: objectives against each other, with every evaluated design behind,
the starting design, the compromise and (when given) the sequential design's front."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

__all__ = ["front"]


def front(axes, labels: list[str], front_values: np.ndarray, *, evaluated: np.ndarray | None = None,
          start: np.ndarray | None = None, compromise: int | None = None,
          sequential: np.ndarray | None = None) -> list[Any]:
    """Draw the front on ``axes``, one axes per pair of objectives (one for two objectives).

    The front's designs are drawn as points: no line joins them, since no design lies between
    two (a choice of catalogue screws or motors has nothing between its options).

    Parameters
    ----------
    axes : matplotlib Axes or array of them
        One per pair of objectives.
    labels : list of str
        The objectives' axis labels (:func:`feeddrive.io.optimization.objective_label`).
    front_values : ndarray
        (designs, objectives), in the objectives' own sense (a maximised one as its value).
    evaluated : ndarray, optional
        The feasible designs seen, drawn behind.
    start : ndarray, optional
        The starting design's objectives.
    compromise : int, optional
        The index of the chosen design in ``front_values``.
    sequential : ndarray, optional
        The sequential design's front.

    Returns
    -------
    list
        The artists drawn.
    """
    m = front_values.shape[1]
    pairs = list(itertools.combinations(range(m), 2))
    axes = np.atleast_1d(axes).ravel()
    if m == 1:  # one objective: no pair to draw, its values against the evaluations instead
        return _one_objective(axes[0], labels[0], front_values[:, 0], evaluated, start,
                              compromise, sequential)
    drawn: list[Any] = []
    for ax, (i, j) in zip(axes, pairs, strict=False):
        if evaluated is not None and len(evaluated):
            drawn.append(ax.scatter(evaluated[:, i], evaluated[:, j], s=4, c="0.8",
                                    label="feasible designs evaluated"))
        # the front's designs as points: no line joins them, since no design lies between two
        # (a choice of catalogue screws or motors has nothing between its options)
        drawn += ax.plot(front_values[:, i], front_values[:, j], "o", ms=4, color="C0",
                         label="integrated front")
        if sequential is not None and len(sequential):
            drawn += ax.plot(sequential[:, i], sequential[:, j], "s", ms=4, mfc="none",
                             color="C1", label="sequential design")
        if start is not None and np.all(np.isfinite(start[[i, j]])):
            drawn += ax.plot(start[i], start[j], "k^", ms=8, label="starting design")
        if compromise is not None:
            drawn += ax.plot(front_values[compromise, i], front_values[compromise, j], "r*",
                             ms=14, label="compromise (best.toml)")
        ax.set_xlabel(labels[i])
        ax.set_ylabel(labels[j])
        ax.grid(True, alpha=0.3)
    if len(axes):
        axes[0].legend(fontsize="small")
    return drawn


def _one_objective(ax, label: str, best: np.ndarray, evaluated, start, compromise,
                   sequential) -> list[Any]:
    """A single objective: the feasible designs' values in the order they were evaluated,
    the best found so far, the starting design's and the chosen one's values as lines."""
    drawn: list[Any] = []
    if evaluated is not None and len(evaluated):
        v = evaluated[:, 0]
        drawn.append(ax.scatter(np.arange(v.size), v, s=4, c="0.7",
                                label="feasible designs, in evaluation order"))
    chosen = best[compromise if compromise is not None else 0]  # one objective: one optimum
    drawn.append(ax.axhline(chosen, color="r", label="optimum (best.toml)"))
    if start is not None and np.isfinite(start[0]):
        drawn.append(ax.axhline(start[0], color="k", ls="--", label="starting design"))
    if sequential is not None and len(sequential):
        drawn.append(ax.axhline(sequential[0, 0], color="C1", ls=":",
                                label="sequential design"))
    ax.set_xlabel("feasible design, in evaluation order")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="lower right", framealpha=0.9)
    return drawn
