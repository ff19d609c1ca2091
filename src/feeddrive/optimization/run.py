"""Integrated design optimisation (the paper's Part II): NSGA-II/III over screw, motor and gains
together, one generation per vectorised batch.

Flow (docs/optimize.md): :func:`~.space.make_space` encodes the varied keys; each generation
pymoo asks for a population, :func:`feeddrive.analysis.evaluation.evaluate_batch` evaluates it
as one batch, the objectives and the requirements (:mod:`.goals`) go back as F and G. Every
evaluation goes into an archive; the front is the archive's feasible non-dominated set, so no
design found is ever lost to survival. After each generation the state is pickled atomically,
and ``resume`` continues it to the same end as an uninterrupted run.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.moo.nsga3 import NSGA3
from pymoo.core.evaluator import Evaluator
from pymoo.core.problem import Problem
from pymoo.core.termination import NoTermination
from pymoo.problems.static import StaticProblem
from pymoo.util.ref_dirs import get_reference_directions
from scipy.stats import qmc

from .._version import __version__
from ..analysis.evaluation import checked_search, evaluate, evaluate_batch
from ..analysis.requirements import missing_inputs, parse_requirements
from ..design.batch import make_batch
from ..design.schema import Design
from ..errors import DesignError, StoreError
from .front import compromise_index, hypervolume, non_dominated
from .goals import Objective, constraint_names, constraint_values, objective_values, parse_objective
from .operators import MixedCrossover, MixedMutation
from .space import Space, make_space

__all__ = ["CHECKPOINT", "COMPROMISE_RULE", "Optimization", "ProblemSetup", "evaluate_population",
           "optimize", "problem_setup", "run_optimization"]

#: pymoo minimises a finite F; an infeasible design's NaN objective becomes this (never on a front)
_WORST = 1e30
CHECKPOINT = "checkpoint.pkl"


@dataclass
class _Archive:
    """Every evaluation so far, and one row of history per generation."""

    x: list[np.ndarray] = field(default_factory=list)
    f: list[np.ndarray] = field(default_factory=list)
    g: list[np.ndarray] = field(default_factory=list)
    generation: list[np.ndarray] = field(default_factory=list)
    rows: list[dict[str, float]] = field(default_factory=list)
    front: np.ndarray = field(default_factory=lambda: np.empty(0, int))
    normaliser: tuple[np.ndarray, np.ndarray] | None = None
    elapsed: float = 0.0
    #: stable designs evaluated whose frequency search could not be certified (their
    #: requirements on searched metrics counted as failed, goals.constraint_values)
    uncertified: int = 0

    def arrays(self):
        if not self.x:
            return np.empty((0, 0)), np.empty((0, 0)), np.empty((0, 0)), np.empty(0, int)
        return (np.concatenate(self.x), np.concatenate(self.f), np.concatenate(self.g),
                np.concatenate(self.generation))

    @property
    def size(self) -> int:
        return sum(len(x) for x in self.x)


@dataclass(frozen=True)
class Optimization:
    """What a run found: the ``front`` Dataset (along ``design``), the ``history`` Dataset, the
    compromise as a complete ``best`` design (None when nothing is feasible), the starting
    ``design`` and its evaluation ``start``, and, when nothing is feasible, the ``hardest``
    requirement."""

    front: xr.Dataset
    history: xr.Dataset
    best: Design | None
    design: Design
    start: xr.Dataset
    hardest: str | None


@dataclass(frozen=True)
class ProblemSetup:
    """An optimisation problem: its variables, objectives, requirement bounds and their
    scales, the constraints' names and the starting design's evaluation."""

    space: Space
    objectives: tuple[Objective, ...]
    bounds: list
    scales: np.ndarray
    names: list[str]
    start: xr.Dataset
    #: the frequency search every population is evaluated with ("certified" or "grid")
    search: str = "certified"


def problem_setup(design: Design, vary: dict[str, Any], objectives: list[str | Objective],
                  search: str = "certified") -> ProblemSetup:
    """The problem an optimisation solves: the scaled variables, the objectives, the
    requirements as constraints and the starting design's evaluation (docs/optimize.md),
    every evaluation by the frequency search ``search``."""
    search = checked_search(search)
    space = make_space(design, vary)
    if not objectives:
        raise DesignError("objective", "give at least one objective (--objective METRIC)")
    objs = tuple(o if isinstance(o, Objective) else parse_objective(o) for o in objectives)
    if len({o.label for o in objs}) < len(objs):
        raise DesignError("objective", "an objective is given twice")
    bounds = parse_requirements(design)
    _inputs_given(space, [o.metric for o in objs], [g[0].metric for g in bounds])
    start = evaluate(design, search=search)
    values = [float(start[b.metric]) for group in bounds for b in group]
    scales = np.array([max(abs(v), 1e-12) if np.isfinite(v) else 1.0 for v in values])
    return ProblemSetup(space, objs, bounds, scales, constraint_names(bounds), start, search)


def _inputs_given(space: Space, objectives: list[str], required: list[str]) -> None:
    """An objective or requirement whose inputs the design lacks would be NaN for every design:
    refuse it up front, naming the keys (unless a varied choice supplies them)."""
    supplied = {k for table in space.choices.values() for k in table}
    supplied |= {v.key for v in space.variables}
    for where, metrics in (("objective", objectives), ("requirements", required)):
        for metric in metrics:
            missing = [m for m in missing_inputs(space.design, metric)
                       if not any(k in supplied for k in m.split(" or "))]
            if missing:
                raise DesignError(f"{where} {metric}", f"needs {', '.join(missing)}, which the "
                                  "design does not give")


def evaluate_population(setup: ProblemSetup, x: np.ndarray):
    """One population (n, n_var) in one batch -> (metrics, F, G)."""
    results = evaluate_batch(make_batch(setup.space.design, vary=setup.space.decode(x)),
                             search=setup.search)
    f = objective_values(results, list(setup.objectives))
    g = constraint_values(results, setup.bounds, setup.scales)
    return results, f, g


def _algorithm(setup: ProblemSetup, pop: int, first: np.ndarray):
    space = setup.space
    choice = space.choice_columns
    ops = dict(sampling=first, crossover=MixedCrossover(choice),
               mutation=MixedMutation(choice, space.upper + 1), eliminate_duplicates=True)
    m = len(setup.objectives)
    if m <= 3:
        return NSGA2(pop_size=pop, **ops)
    partitions = 1
    while len(get_reference_directions("das-dennis", m, n_partitions=partitions + 1)) <= pop:
        partitions += 1
    refs = get_reference_directions("das-dennis", m, n_partitions=partitions)
    return NSGA3(ref_dirs=refs, pop_size=max(pop, len(refs)), **ops)


def _first_population(space: Space, pop: int, seed: int) -> np.ndarray:
    """The starting design, then a Latin hypercube (choices drawn evenly over their options)."""
    u = qmc.LatinHypercube(d=space.n_var, seed=seed).random(pop - 1)
    x = np.where(space.choice_columns, np.floor(u * (space.upper + 1)), u)
    return np.vstack([space.encode(space.design), x])


def _fingerprint(setup: ProblemSetup, pop: int, seed: int) -> str:
    text = json.dumps([setup.space.design.model_dump_json(),
                       [v.spec() for v in setup.space.variables],
                       [o.label for o in setup.objectives], pop, seed]
                      + ([setup.search] if setup.search != "certified" else []))
    return hashlib.sha256(text.encode()).hexdigest()


def _save(path: Path, state: dict[str, Any]) -> None:
    tmp = path.with_suffix(".tmp")
    with open(tmp, "wb") as fh:
        pickle.dump(state, fh, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)


def _load(path: Path, fingerprint: str) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except FileNotFoundError:
        raise StoreError(str(path), "no checkpoint to resume (run without --resume)") from None
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
        raise StoreError(str(path), f"not a readable checkpoint ({exc.__class__.__name__})") \
            from None
    if state.get("fingerprint") != fingerprint:
        raise StoreError(str(path), "the checkpoint is of another problem (design, --vary, "
                         "--objective, --pop or --seed differ)", parameter="resume")
    return state


def _normalised(archive: _Archive, f: np.ndarray) -> np.ndarray:
    lo, ref = archive.normaliser
    return (f - lo) / (ref - lo)


def _fix_normaliser(archive: _Archive, f: np.ndarray, feasible: np.ndarray) -> None:
    """The hypervolume's scale, fixed at the first feasible designs: 0 at their best, 1 a tenth
    of their spread beyond their worst, in each objective."""
    if archive.normaliser is not None or not feasible.any():
        return
    lo, hi = f[feasible].min(axis=0), f[feasible].max(axis=0)
    span = np.where(hi > lo, hi - lo, np.maximum(np.abs(hi), 1e-12))
    archive.normaliser = (lo, hi + 0.1 * span)


def _record(archive: _Archive, x, f, g, generation: int, seconds: float) -> dict:
    archive.x.append(x)
    archive.f.append(f)
    archive.g.append(g)
    archive.generation.append(np.full(len(x), generation))
    archive.elapsed += seconds
    feasible = (g <= 0).all(axis=1)
    _fix_normaliser(archive, f, feasible)
    _, af, ag, _ = archive.arrays()
    new = np.arange(archive.size - len(x), archive.size)
    front = archive.front = non_dominated(af, ag, among=np.concatenate([archive.front, new]))
    hv = (hypervolume(_normalised(archive, af[front])) if archive.normaliser is not None
          else 0.0)
    row = dict(generation=generation, evaluations=archive.size,
               feasible_share=float(feasible.mean()), front_size=len(front), hypervolume=hv,
               elapsed_s=archive.elapsed)
    archive.rows.append(row)
    return row


def run_optimization(design: Design, vary: dict[str, Any], objectives: list[str | Objective], *,
                     pop: int = 100, evaluations: int = 5000, seed: int = 1,
                     checkpoint: Path | None = None, resume: bool = False,
                     progress: Callable[[dict], None] | None = None,
                     search: str = "certified") -> Optimization:
    """:func:`optimize`, returning everything the run made: front, history, compromise, start.

    Parameters
    ----------
    design, vary, objectives, pop, evaluations, seed
        As for :func:`optimize`.
    checkpoint : Path, optional
        A file the run's state is saved to after every generation.
    resume : bool
        Continue from ``checkpoint`` (refused when it is of another problem).
    progress : callable, optional
        Called after every generation with a dict of its counts and hypervolume.
    search : {"certified", "grid"}
        The frequency search every design is evaluated with, as for :func:`evaluate`: the
        certified search (default), or the opt-in grid search, whose metrics are not proved.

    Returns
    -------
    Optimization
        ``front`` (as :func:`optimize`'s), ``history`` (evaluations and hypervolume per
        generation), ``best``, ``start`` and the run's counts.
    """
    if pop < 4:
        raise DesignError("pop", f"the population needs at least 4 designs, got {pop}")
    if evaluations < pop:
        raise DesignError("evaluations", f"must be at least the population ({pop}), got "
                          f"{evaluations}")
    setup = problem_setup(design, vary, objectives, search)
    fingerprint = _fingerprint(setup, pop, seed)
    path = Path(checkpoint) / CHECKPOINT if checkpoint is not None else None
    if resume:
        if path is None:
            raise DesignError("resume", "resuming needs the run's directory (--out)")
        state = _load(path, fingerprint)
        algorithm, archive = state["algorithm"], state["archive"]
    else:
        algorithm = _algorithm(setup, pop, _first_population(setup.space, pop, seed))
        problem = Problem(n_var=setup.space.n_var, n_obj=len(setup.objectives),
                          n_ieq_constr=len(setup.names), xl=np.zeros(setup.space.n_var),
                          xu=setup.space.upper)
        # no pymoo termination: the loop below stops on the evaluations, and pymoo's default
        # criterion (a front's movement, computed every generation) was a fifth of tell's time
        algorithm.setup(problem, seed=seed, termination=NoTermination())
        archive = _Archive()
    while archive.size < evaluations:
        t0 = time.perf_counter()
        infills = algorithm.ask()
        x = infills.get("X")
        results, f, g = evaluate_population(setup, x)
        archive.uncertified += int((results["stable"] & ~results["certified"]).sum())
        Evaluator().eval(StaticProblem(algorithm.problem, F=np.where(np.isnan(f), _WORST, f),
                                       G=g), infills)
        algorithm.tell(infills=infills)
        row = _record(archive, x, f, g, len(archive.rows) + 1, time.perf_counter() - t0)
        if path is not None:
            _save(path, {"fingerprint": fingerprint, "algorithm": algorithm, "archive": archive})
        if progress is not None:
            progress({**row, "total": evaluations})
    return _result(setup, archive, seed)


def _result(setup: ProblemSetup, archive: _Archive, seed: int) -> Optimization:
    space = setup.space
    ax, af, ag, agen = archive.arrays()
    front_idx = archive.front
    start = setup.start
    hardest = None if len(front_idx) else _hardest(setup, ag)
    if len(front_idx):
        pick = compromise_index(af[front_idx])
        front = _front_dataset(setup, ax[front_idx], pick)
        best = space.design_at(ax[front_idx][pick])
    else:
        front, best = _front_dataset(setup, ax[:0], None), None
    attrs = dict(feeddrive_version=__version__, design_name=space.design.name,
                 design_json=space.design.model_dump_json(),
                 vary=json.dumps([v.spec() for v in space.variables]),
                 objectives=json.dumps([o.label for o in setup.objectives]),
                 constraints=json.dumps(setup.names), seed=seed, evaluations=archive.size,
                 uncertified_evaluations=archive.uncertified,
                 generations=len(archive.rows),
                 hypervolume=archive.rows[-1]["hypervolume"] if archive.rows else 0.0,
                 compromise_rule=COMPROMISE_RULE)
    front.attrs.update(attrs)
    history = _history(setup, archive, ax, af, ag, agen)
    history.attrs.update(attrs)
    if archive.normaliser is not None:
        history.attrs.update(hypervolume_ideal=archive.normaliser[0].tolist(),
                             hypervolume_reference=archive.normaliser[1].tolist())
    return Optimization(front=front, history=history, best=best, design=space.design, start=start,
                        hardest=hardest)


COMPROMISE_RULE = ("pseudo-weights: the front design whose normalised distances to the worst "
                   "front value in each objective are the most nearly equal shares (pymoo "
                   "PseudoWeights, equal weights)")


def _front_dataset(setup: ProblemSetup, x: np.ndarray, pick: int | None) -> xr.Dataset:
    space = setup.space
    if len(x):
        ds = evaluate(space.design, vary=space.decode(x), search=setup.search)
    else:
        ds = evaluate(space.design, search=setup.search).expand_dims(design=0)
    for v in space.variables:
        if v.is_choice:
            values = space.values(x)[v.key] if len(x) else np.array([], dtype=object)
            ds = ds.assign_coords({v.key: ("design", np.asarray(values).astype(str))})
    for o in setup.objectives:
        sign = -1.0 if o.maximize else 1.0
        values = sign * objective_values({o.metric: ds[o.metric].values}, [o])[:, 0] \
            if len(x) else np.empty(0)
        ds[f"objective_{o.name}"] = ("design", values,
                                     {"units": ds[o.metric].attrs["units"],
                                      "long_name": f"objective {o.label}"})
    compromise = np.zeros(len(x), dtype=bool)
    if pick is not None:
        compromise[pick] = True
    ds["compromise"] = ("design", compromise, {"units": "1", "long_name": COMPROMISE_RULE})
    return ds


def _history(setup: ProblemSetup, archive: _Archive, ax, af, ag, agen) -> xr.Dataset:
    rows = archive.rows
    data = {k: ("generation", np.array([r[k] for r in rows]), {"units": u, "long_name": ln})
            for k, (u, ln) in _HISTORY.items()}
    sign = np.array([-1.0 if o.maximize else 1.0 for o in setup.objectives])
    values = af * sign if len(af) else af
    data["generation_of"] = ("evaluation", agen, {"units": "1",
                                                  "long_name": "generation of the evaluation"})
    for j, o in enumerate(setup.objectives):
        data[f"objective_{o.name}"] = ("evaluation", values[:, j] if len(af) else np.empty(0),
                                       {"units": "1", "long_name": f"objective {o.label}"})
    violation = np.maximum(ag, 0).sum(axis=1) if len(ag) else np.empty(0)
    data["violation"] = ("evaluation", violation,
                         {"units": "1", "long_name": "summed nondimensional constraint violation"})
    data["feasible"] = ("evaluation", violation <= 0, {"units": "1", "long_name": "feasible"})
    decoded = setup.space.values(ax) if len(ax) else {}
    for v in setup.space.variables:
        col = decoded.get(v.key, np.empty(0))
        data[v.key] = ("evaluation", np.asarray(col).astype(str) if v.is_choice else col,
                       {"long_name": f"varied {v.key}"})
    return xr.Dataset(data, coords={"generation": np.arange(1, len(rows) + 1)})


_HISTORY = {"evaluations": ("1", "evaluations so far"),
            "feasible_share": ("1", "share of the generation's designs that are feasible"),
            "front_size": ("1", "designs on the feasible front so far"),
            "hypervolume": ("1", "hypervolume of the front, normalised (docs/optimize.md)"),
            "elapsed_s": ("s", "computing time so far")}


def _hardest(setup: ProblemSetup, g: np.ndarray) -> str:
    """The requirement the fewest evaluated designs meet, and by how much the least-violating
    design misses it."""
    met = (g <= 0).mean(axis=0)
    j = int(np.argmin(met))
    closest = np.maximum(g, 0).sum(axis=1).argmin()
    return (f"{setup.names[j]}: met by {met[j]:.1%} of {len(g)} evaluated designs; the least "
            f"violating design misses it by {max(g[closest, j], 0):.3g} of the bound's scale")


def optimize(design: Design, vary: dict[str, Any], objectives: list[str], *, pop: int = 100,
             evaluations: int = 5000, seed: int = 1, search: str = "certified") -> xr.Dataset:
    """Search the screw, the motor and the gains together for the Pareto front (Part II).

    Parameters
    ----------
    design : Design
        The starting design; its ``[requirements]`` are the constraints, stability always.
    vary : dict
        Dotted key -> ``(lo, hi)`` or ``(lo, hi, "log")`` (SI numbers or unit strings), or a
        list of options for a choice (``["SGMSH-10A", "SGM7G-09A"]``), or the CLI's text
        ``"LO:HI:log"``.
    objectives : list of str
        Metric names, ``abs(METRIC)``, optionally with ``:max``.
    pop : int
        Designs per generation (one vectorised batch).
    evaluations : int
        Designs to evaluate in all.
    seed : int
        The random seed; the same seed and inputs give the same front.
    search : {"certified", "grid"}
        The frequency search, as for :func:`evaluate`.

    Returns
    -------
    xarray.Dataset
        The feasible non-dominated designs along ``design``: every metric, the varied keys as
        coordinates, ``objective_*`` columns and the boolean ``compromise``; attributes record
        the run (evaluations, hypervolume, the compromise rule).
    """
    return run_optimization(design, vary, objectives, pop=pop, evaluations=evaluations,
                            seed=seed, search=search).front
