"""The optimiser's own time a generation, apart from evaluating the population.

``run_optimization`` on bench_optimize.py's problem (the lower axis, 12 screws, 6 motors, K_p
and K_v; pop 100), timed generation by generation: the whole loop, and inside it the
population's evaluation (``evaluate_population``), pymoo's ``ask`` and ``tell``, pymoo's
Evaluator (which hands F and G to the population) and the archive's record (its front and
hypervolume). The overhead is a generation's time less its evaluation. The anchor is the same
loop as it was before pymoo's termination criterion was switched off (pymoo's default, a
front's movement computed every generation, which the loop never reads): the two alternate,
run after run, on the same seed, and must find the same front.

Run: python benchmarks/bench_optimize_overhead.py [--evaluations 5000] [--rounds 3]
"""

from __future__ import annotations

import os

# the kernels timed here are compiled ones: no numpy while a first run's warm-up compiles them
os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import argparse
import time
from collections import defaultdict
from contextlib import contextmanager

import numpy as np
from bench_optimize import EXAMPLE, OBJECTIVES, POP, VARY
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.evaluator import Evaluator

import feeddrive as fd
from feeddrive.optimization import run as optimization_run

SPENT: dict[str, float] = defaultdict(float)


def _timed(name, fn):
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            SPENT[name] += time.perf_counter() - start
    return wrapper


@contextmanager
def timing():
    """Time the loop's parts (module and class attributes wrapped, restored after)."""
    saved = [(optimization_run, "evaluate_population"), (optimization_run, "_record"),
             (NSGA2, "ask"), (NSGA2, "tell"), (Evaluator, "eval")]
    originals = [getattr(owner, name) for owner, name in saved]
    for (owner, name), fn in zip(saved, originals, strict=True):
        setattr(owner, name, _timed(name, fn))
    try:
        yield
    finally:
        for (owner, name), fn in zip(saved, originals, strict=True):
            setattr(owner, name, fn)


@contextmanager
def default_termination():
    """The loop as before: pymoo's default termination criterion, updated every generation."""
    setup = NSGA2.setup

    def with_default(self, problem, **kwargs):
        kwargs.pop("termination", None)
        return setup(self, problem, **kwargs)

    NSGA2.setup = with_default
    try:
        yield
    finally:
        NSGA2.setup = setup


def one_run(design, evaluations: int) -> tuple[dict[str, float], float]:
    """ms a generation by part, and the front's checksum."""
    SPENT.clear()
    with timing():
        start = time.perf_counter()
        result = optimization_run.run_optimization(design, VARY, OBJECTIVES, pop=POP,
                                                   evaluations=evaluations, seed=1)
        total = time.perf_counter() - start
    generations = int(result.front.attrs["generations"])
    parts = {k: v / generations * 1e3 for k, v in SPENT.items()}
    parts["generation"] = total / generations * 1e3
    parts["overhead"] = parts["generation"] - parts["evaluate_population"]
    return parts, float(result.front.bandwidth_rad_s.sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=5000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    design = fd.load_design(EXAMPLE)
    optimization_run.run_optimization(design, VARY, OBJECTIVES, pop=POP, evaluations=2 * POP,
                                      seed=1)  # compile or load the kernels
    runs: dict[str, list[dict[str, float]]] = {"now": [], "before": []}
    fronts = set()
    for _ in range(args.rounds):
        for label in ("before", "now"):
            if label == "before":
                with default_termination():
                    parts, front = one_run(design, args.evaluations)
            else:
                parts, front = one_run(design, args.evaluations)
            runs[label].append(parts)
            fronts.add(front)
    names = ("generation", "evaluate_population", "overhead", "ask", "tell", "eval", "_record")
    print(f"ms a generation (pop {POP}, {args.evaluations} evaluations; median of "
          f"{args.rounds} runs each, alternating)")
    heads = ("generation", "evaluation", "overhead", "ask", "tell", "Evaluator", "archive")
    print(f"{'':8s}" + "".join(f"{h:>12s}" for h in heads))
    median = {label: {n: float(np.median([r[n] for r in rs])) for n in names}
              for label, rs in runs.items()}
    for label in ("before", "now"):
        print(f"{label:8s}" + "".join(f"{median[label][n]:>12.2f}" for n in names))
    print(f"overhead before / now: {median['before']['overhead'] / median['now']['overhead']:.2f}x"
          f"; the same front in every run: {len(fronts) == 1}")


if __name__ == "__main__":
    main()
