"""The optimiser against Optuna and against a one-design-at-a-time pymoo loop, on one problem.

The problem: the bundled lower axis, with the screw (catalogue sizes), the motor (six
catalogue models), K_p and K_v varied; the bandwidth and the modulus margin maximised under
the file's requirements. Three searches run on it:

- feeddrive: ``run_optimization`` (NSGA-II, one batch per generation);
- pymoo loop: the same algorithm and operators, but each generation evaluated one design at a
  time (``fd.evaluate`` per design), as an elementwise problem would;
- Optuna: ``NSGAIISampler`` with the same constraints (``constraints_func``), one trial a
  design.

Hypervolumes share one normalisation: 0 at the best, 1 a tenth of the spread beyond the worst of
a long feeddrive run's front (the "long-run" front). For each search the script prints the
hypervolume against evaluations and wall time, and the time each takes to reach 99 % of the
long-run hypervolume, as ratios to feeddrive's.

Run: python benchmarks/bench_optimize.py [--evaluations N] [--long N] [--slow N]
"""

from __future__ import annotations

import os

# the kernels timed here are compiled ones: no numpy while a first run's warm-up compiles them
# (feeddrive._compiling); this machine's cache is compiled by the benchmark's own first call
os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import argparse
import time
from pathlib import Path

import numpy as np

import feeddrive as fd
from feeddrive.analysis.evaluation import evaluate_batch
from feeddrive.analysis.requirements import parse_requirements
from feeddrive.design.batch import make_batch
from feeddrive.optimization import hypervolume, non_dominated, run_optimization
from feeddrive.optimization.goals import (
    constraint_values,
    objective_matrix,
    objective_values,
    parse_objective,
)
from feeddrive.optimization.space import make_space

EXAMPLE = Path(__file__).resolve().parents[1] / "src/feeddrive/examples/xy_table_lower_axis.toml"
SCREWS = ["16x5", "16x10", "20x5", "20x20", "25x5", "25x10", "25x25", "32x5", "32x10", "32x20",
          "40x5", "40x10"]
MOTORS = ["SGM7J-08A", "SGMSH-10A", "SGMSH-15A", "SGMSH-20A", "SGM7A-15A", "SGM7G-09A"]
VARY = {"screw.model": SCREWS, "motor.model": MOTORS, "controller.kp": (30, 400, "log"),
        "controller.kv": (20, 600, "log")}
OBJECTIVES = ["bandwidth_rad_s:max", "modulus_margin:max"]
POP = 100


class Curve:
    """Hypervolume after each evaluation batch, against evaluations and seconds."""

    def __init__(self, lo, ref):
        self.lo, self.ref = lo, ref
        self.f: list[np.ndarray] = []
        self.g: list[np.ndarray] = []
        self.points: list[tuple[int, float, float]] = []
        self.t0 = time.perf_counter()

    def add(self, f, g):
        self.f.append(np.atleast_2d(f))
        self.g.append(np.atleast_2d(g))
        af, ag = np.vstack(self.f), np.vstack(self.g)
        front = non_dominated(af, ag)
        hv = hypervolume((af[front] - self.lo) / (self.ref - self.lo)) if len(front) else 0.0
        self.points.append((len(af), time.perf_counter() - self.t0, hv))

    def reach(self, target):
        for n, t, hv in self.points:
            if hv >= target:
                return n, t
        return None


def ours(lo, ref, evaluations, design, pop):
    curve = Curve(lo, ref)
    start = time.perf_counter()
    result = run_optimization(design, VARY, OBJECTIVES, pop=pop, evaluations=evaluations, seed=1)
    seconds = time.perf_counter() - start
    # replay the archive generation by generation against the shared normalisation
    h = result.history
    objectives = [parse_objective(o) for o in OBJECTIVES]
    f = np.stack([(-1.0 if o.maximize else 1.0) * h[f"objective_{o.name}"].values
                  for o in objectives], axis=1)
    g = np.where(h.feasible.values, -1.0, 1.0)[:, None]
    gen = h.generation_of.values
    elapsed = h.elapsed_s.values
    for k in range(1, gen.max() + 1):
        curve.add(f[gen == k], g[gen == k])
        n, _, hv = curve.points[-1]
        curve.points[-1] = (n, elapsed[k - 1], hv)
    return curve, seconds


def pymoo_loop(lo, ref, evaluations, design):
    """The same NSGA-II, each design evaluated on its own."""
    from feeddrive.optimization import run as optimization_run

    real = optimization_run.evaluate_population
    curve = Curve(lo, ref)

    def one_at_a_time(setup, x):
        rows = [real(setup, x[i:i + 1]) for i in range(len(x))]
        f = np.vstack([r[1] for r in rows])
        g = np.vstack([r[2] for r in rows])
        curve.add(f, np.where((g <= 0).all(axis=1), -1.0, 1.0)[:, None])
        return None, f, g

    optimization_run.evaluate_population = one_at_a_time
    try:
        start = time.perf_counter()
        run_optimization(design, VARY, OBJECTIVES, pop=POP, evaluations=evaluations, seed=1)
        seconds = time.perf_counter() - start
    finally:
        optimization_run.evaluate_population = real
    return curve, seconds


def optuna_run(lo, ref, trials, design):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = make_space(design, VARY)
    bounds = parse_requirements(design)
    objectives = [parse_objective(o) for o in OBJECTIVES]
    curve = Curve(lo, ref)

    def objective(trial):
        x = np.zeros(space.n_var)
        for i, v in enumerate(space.variables):
            if v.is_choice:
                x[i] = v.options.index(trial.suggest_categorical(v.key, list(v.options)))
            else:
                x[i] = trial.suggest_float(v.key, 0.0, 1.0)  # the encoded, log-scaled column
        results = evaluate_batch(make_batch(design, vary=space.decode(x[None, :])))
        f = objective_values(results, objectives)
        g = constraint_values(results, bounds)
        curve.add(f, np.where((g <= 0).all(axis=1), -1.0, 1.0)[:, None])
        trial.set_user_attr("constraints", np.maximum(g[0], -1.0).tolist())
        return tuple(np.where(np.isnan(f[0]), 1e30, f[0]))

    import warnings

    warnings.filterwarnings("ignore", category=FutureWarning)  # constraints_func's deprecation
    sampler = optuna.samplers.NSGAIISampler(
        population_size=POP, seed=1, constraints_func=lambda t: t.user_attrs["constraints"])
    study = optuna.create_study(directions=["minimize"] * len(OBJECTIVES), sampler=sampler)
    start = time.perf_counter()
    study.optimize(objective, n_trials=trials)
    return curve, time.perf_counter() - start


def _reach_text(curve, target):
    hit = curve.reach(target)
    return f"{hit[0]:>7d} {hit[1]:>7.2f}" if hit else f"{'-':>7} {'-':>7}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=12000, help="feeddrive's budget")
    parser.add_argument("--long", type=int, default=30000, help="evaluations of the long run")
    parser.add_argument("--slow", type=int, default=3000,
                        help="budget of the pymoo loop and of Optuna (trials)")
    args = parser.parse_args()
    design = fd.load_design(EXAMPLE)

    t0 = time.perf_counter()
    long = run_optimization(design, VARY, OBJECTIVES, pop=POP, evaluations=args.long, seed=7)
    long_s = time.perf_counter() - t0
    f = objective_matrix(long.front)
    lo, hi = f.min(axis=0), f.max(axis=0)
    ref = hi + 0.1 * (hi - lo)
    full = hypervolume((f - lo) / (ref - lo))
    print(f"long run: {args.long} evaluations (pop {POP}, seed 7) in {long_s:.1f} s, "
          f"{long.front.sizes['design']} designs on the front, hypervolume {full:.4f}")

    runs = {f"feeddrive pop {POP}": ours(lo, ref, args.evaluations, design, POP),
            "feeddrive pop 40": ours(lo, ref, args.evaluations, design, 40),
            f"pymoo loop pop {POP}": pymoo_loop(lo, ref, args.slow, design),
            f"optuna pop {POP}": optuna_run(lo, ref, args.slow, design)}
    print(f"\n{'search':<20} {'evals':>6} {'seconds':>8} {'evals/s':>8} {'final':>6}   "
          f"{'95 %: evals':>11} {'s':>7}   {'99 %: evals':>11} {'s':>7}")
    for name, (curve, seconds) in runs.items():
        n, _, hv = curve.points[-1]
        print(f"{name:<20} {n:>6d} {seconds:>8.2f} {n / seconds:>8.0f} {hv / full:>6.3f}   "
              f"    {_reach_text(curve, 0.95 * full)}       {_reach_text(curve, 0.99 * full)}")
    print("(final: hypervolume as a share of the long run's; 95 % / 99 %: evaluations and "
          "seconds to reach that share)")
    base_name = f"feeddrive pop {POP}"
    for share in (0.95, 0.99):
        base = runs[base_name][0].reach(share * full)
        print(f"\ntime to {share:.0%} of the long-run hypervolume, against {base_name}:")
        if base is None:
            print(f"  {base_name} did not reach it in {args.evaluations} evaluations")
            continue
        for name, (curve, seconds) in runs.items():
            if name == base_name:
                continue
            hit = curve.reach(share * full)
            if hit is None:
                print(f"  {name}: not reached in {curve.points[-1][0]} evaluations "
                      f"({seconds:.1f} s): more than {seconds / base[1]:.1f}x")
            else:
                print(f"  {name}: {hit[1] / base[1]:.2f}x ({hit[1]:.2f} s against "
                      f"{base[1]:.2f} s)")


if __name__ == "__main__":
    main()
