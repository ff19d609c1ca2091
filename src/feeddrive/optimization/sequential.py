"""The sequential design, the baseline the paper argues against: size the mechanics first, then
tune the gains for that mechanism.

Stage 1 evaluates every mechanical candidate (each option of a choice, 33 points over each
continuous range, the starting gains) in one batch and keeps those that meet the requirements
of the mechanics alone (the metrics that do not depend on the loop: torques, speeds, inertia
ratio, buckling, life). Of these it takes the smallest, as a sizing procedure does: the smallest
screw diameter, then the smallest lead, then the smallest motor (rated torque, peak torque,
rotor inertia), then the smallest value of any other varied key. Stage 2 optimises the
controller's keys for that mechanism with the same objectives, budget and seed
(docs/optimize.md).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metric_table import CATALOG
from ..design.files import with_values
from ..design.schema import Design
from ..errors import DesignError
from .run import Optimization, evaluate_population, problem_setup, run_optimization

__all__ = ["SIZE_ORDER", "Sequential", "is_control", "run_sequential"]

#: the keys that make a mechanism "smaller", in the order a sizing procedure compares them
SIZE_ORDER = ("screw.diameter", "screw.lead", "motor.rated_torque", "motor.peak_torque",
              "motor.inertia")
_POINTS = 33
_MECHANICAL_METRICS = {m.name for m in CATALOG if not m.needs_stable} - {"stable", "pole_radius"}


@dataclass(frozen=True)
class Sequential:
    """The sequential design: the ``mechanism`` chosen first (varied key -> value), how many
    ``candidates`` stage 1 held and how many met the mechanical requirements, and stage 2's
    ``optimization`` of the gains (None when no mechanism qualified: see ``hardest``)."""

    mechanism: dict[str, Any]
    candidates: int
    qualified: int
    optimization: Optimization | None
    hardest: str | None


def is_control(key: str) -> bool:
    return key.startswith("controller.")


def _candidates(setup) -> np.ndarray:
    """Encoded rows of every mechanical candidate (control columns at the starting design)."""
    space = setup.space
    start = space.encode(space.design)
    axes = []
    for i, v in enumerate(space.variables):
        if is_control(v.key):
            axes.append(np.array([start[i]]))
        elif v.is_choice:
            axes.append(np.arange(len(v.options), dtype=float))
        else:
            axes.append(np.linspace(0.0, 1.0, _POINTS))
    return np.array(list(itertools.product(*axes)), dtype=float)


def _size_order(setup, x: np.ndarray) -> np.ndarray:
    """Row indices of ``x`` from the smallest mechanism to the largest."""
    space = setup.space
    decoded = space.decode(x)
    keys = [k for k in SIZE_ORDER if k in decoded]
    keys += [v.key for v in space.variables if not is_control(v.key) and not v.is_choice
             and v.key not in keys]
    columns = [np.nan_to_num(np.asarray(decoded[k], dtype=float), nan=np.inf) for k in keys]
    return np.lexsort(columns[::-1]) if columns else np.arange(len(x))


def run_sequential(design: Design, vary: dict[str, Any], objectives: list, *, pop: int = 100,
                   evaluations: int = 5000, seed: int = 1, checkpoint: Path | None = None,
                   resume: bool = False, progress=None, search: str = "certified") -> Sequential:
    """Size the mechanics first, then optimise the gains (the paper's sequential design).

    Parameters are those of :func:`feeddrive.optimize.run_optimization`; the varied keys split
    into the mechanism (every key outside ``[controller]``) and the gains.
    """
    setup = problem_setup(design, vary, objectives, search)
    mechanical = [v for v in setup.space.variables if not is_control(v.key)]
    if not mechanical:
        raise DesignError("vary", "the sequential design needs a mechanical variable (a key "
                          "outside [controller])")
    x = _candidates(setup)
    _, _, g = evaluate_population(setup, x)
    flat = [b for group in setup.bounds for b in group]
    cols = [j + 1 for j, b in enumerate(flat) if b.metric in _MECHANICAL_METRICS]
    ok = (g[:, cols] <= 0).all(axis=1) if cols else np.ones(len(x), dtype=bool)
    if not ok.any():
        worst = cols[int(np.argmin((g[:, cols] <= 0).mean(axis=0)))]
        hardest = (f"{setup.names[worst]}: no mechanical candidate of {len(x)} meets it with "
                   "the others")
        return Sequential({}, len(x), 0, None, hardest)
    order = _size_order(setup, x)
    chosen = order[ok[order]][0]
    values = setup.space.row_values(x[chosen])
    mechanism = {v.key: values[v.key] for v in mechanical}
    fixed = with_values(design, mechanism)
    gains = {k: s for k, s in vary.items() if is_control(k)}
    if not gains:
        raise DesignError("vary", "the sequential design needs a controller variable to tune "
                          "(a [controller] key)")
    result = run_optimization(fixed, gains, objectives, pop=pop, evaluations=evaluations,
                              seed=seed, checkpoint=checkpoint, resume=resume,
                              progress=progress, search=search)
    return Sequential(mechanism, len(x), int(ok.sum()), result, result.hardest)
