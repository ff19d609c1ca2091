"""What an optimisation minimises and what it must hold: objectives and constraints as arrays.

An objective is a metric name, ``abs(METRIC)``, optionally suffixed ``:max`` (default: minimise).
The constraints are the design file's ``[requirements]`` plus stability. Each bound becomes one
nondimensional column g <= 0, its violation over the bound's scale, so requirements of different
units weigh alike; a NaN metric (an unstable loop) violates by 1 plus the pole radius' excess,
which still leads an infeasible population toward stability. A metric of the frequency search
(:data:`~feeddrive.analysis.metric_table.SEARCHED`) on a design whose search could not be certified
violates by 1 too, whatever it reads: an optimiser must not win on a margin nobody proved
(docs/optimize.md).
"""

from __future__ import annotations

import difflib
import re
from typing import NamedTuple

import numpy as np

from ..analysis.metric_table import METRICS, proved
from ..analysis.requirements import RequirementBound
from ..errors import DesignError

__all__ = ["Objective", "constraint_names", "constraint_values", "objective_matrix", "objective_values",
           "parse_objective"]

_OBJECTIVE = re.compile(r"^\s*(abs\(\s*(?P<inner>[\w]+)\s*\)|(?P<name>[\w]+))\s*(:(?P<sense>\w+))?\s*$")


class Objective(NamedTuple):
    """One objective: ``metric``, taken as ``abs`` or not, maximised or minimised."""

    metric: str
    absolute: bool = False
    maximize: bool = False

    @property
    def label(self) -> str:
        text = f"abs({self.metric})" if self.absolute else self.metric
        return text + (":max" if self.maximize else "")

    @property
    def name(self) -> str:
        """A variable name for the objective's column in a Dataset."""
        return ("abs_" if self.absolute else "") + self.metric


def parse_objective(text: str) -> Objective:
    """An objective from its text.

    Parameters
    ----------
    text : str
        ``METRIC`` or ``abs(METRIC)``, either with ``:max`` (or ``:min``, the default).

    Returns
    -------
    Objective
        The metric, whether taken as an absolute value, and whether maximised.

    Raises
    ------
    DesignError
        Naming the objective: malformed text or an unknown metric (with the nearest names).
    """
    m = _OBJECTIVE.match(text)
    if m is None:
        raise DesignError(f"objective {text!r}", "expected METRIC, abs(METRIC), or either with :max")
    metric = m.group("inner") or m.group("name")
    sense = m.group("sense")
    if sense not in (None, "max", "min"):
        raise DesignError(f"objective {text!r}", f"unknown sense {sense!r}: use :max or :min")
    if metric not in METRICS or metric == "stable":
        close = difflib.get_close_matches(metric, list(METRICS), n=3, cutoff=0.5)
        hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise DesignError(f"objective {text!r}", f"{metric!r} is not a metric" + hint)
    return Objective(metric, m.group("inner") is not None, sense == "max")


def objective_values(results: dict[str, np.ndarray], objectives: list[Objective]) -> np.ndarray:
    """The (n, m) matrix pymoo minimises: ``abs`` applied, maximised objectives negated; NaN
    where the metric is NaN (an unstable design; it is infeasible, so never on a front)."""
    cols = []
    for o in objectives:
        v = np.asarray(results[o.metric], dtype=float).ravel()
        v = np.abs(v) if o.absolute else v
        cols.append(-v if o.maximize else v)
    return np.stack(cols, axis=1)


def constraint_names(requirements: list[list[RequirementBound]]) -> list[str]:
    """One name per constraint column: ``stable``, then ``metric op value`` per bound."""
    return ["stable"] + [f"{b.metric} {b.text}" for bounds in requirements for b in bounds]


def constraint_values(results: dict[str, np.ndarray], requirements: list[list[RequirementBound]],
                      scales: np.ndarray | None = None) -> np.ndarray:
    """The (n, k) matrix of violations, feasible where every column is <= 0.

    Column 0 is stability, ``pole_radius - 1`` (nudged above 0 when unstable by rounding);
    column j is bound j's ``-slack / scale`` with ``scale`` the bound's magnitude (or
    ``scales[j]`` when it is 0). A NaN value violates by ``1 + excess pole radius``; so does a
    metric of the frequency search (:data:`SEARCHED`) where ``results["certified"]`` is False
    (when ``results`` has no ``certified``, every value counts as proved).
    """
    radius = np.asarray(results["pole_radius"], dtype=float).ravel()
    stable = np.asarray(results["stable"], dtype=bool).ravel()
    excess = np.where(np.isfinite(radius), np.maximum(radius - 1.0, 0.0), 1.0)
    cols = [np.where(stable, np.minimum(radius - 1.0, 0.0), np.maximum(excess, 1e-9))]
    bounds = [b for group in requirements for b in group]
    certified = (np.asarray(results["certified"], dtype=bool).ravel()
                 if "certified" in results else None)
    for j, b in enumerate(bounds):
        v = np.asarray(results[b.metric], dtype=float).ravel()
        scale = abs(b.value) if b.value != 0 else (scales[j] if scales is not None else 1.0)
        g = -b.slack(v) / scale
        if b.op in (">", "<"):
            g = np.where(g == 0, 1e-12, g)  # a strict bound is not met on the bound
        unproved = ~(np.ones(v.shape, dtype=bool) & proved(b.metric, certified))
        cols.append(np.where(np.isnan(v) | unproved, 1.0 + excess, g))
    return np.stack(cols, axis=1)


def objective_matrix(front) -> np.ndarray:
    """The (n, m) minimisation-form objectives of a front Dataset (its ``objectives`` attribute
    names them), as the optimiser saw them."""
    import json

    objectives = [parse_objective(t) for t in json.loads(front.attrs["objectives"])]
    return objective_values({o.metric: front[o.metric].values for o in objectives}, objectives)
