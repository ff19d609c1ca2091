"""The default search against two other searches and the dense reference, over every loop
configuration.

Random designs of the lower axis in every configuration: lag and PI integrators, K_f of 0, 0.5
or 1, position and
velocity fed back from the motor or the table, a computation delay of 0-2 samples, current and
voltage drive, sampling periods of 0.1-1 ms, and the mechanics, damping and gains varied. Each
configuration is one batch (a batch shares its loop's order). Every design is evaluated

* by the default search (``fd.evaluate``, certified, compiled: on polynomial roots, the
  interval-bound kernel where it leaves a design unproved), timed;
* by the interval-bound certified kernel alone (the default before the search on polynomial
  roots), timed in the same run: the speed ratio is printed against it;
* by the certified search in numpy, a second proof of the same numbers with other bounds
  (analysis/interval_bounds.py's modal bounds of each response, where the kernel bounds the loop's
  factors);
* by the opt-in grid search (compiled), timed.

Where any two disagree beyond 1e-9 (relative) on a searched metric, and on a random sample of
``--sample`` designs besides, the design goes to the test suite's independent dense reference
(tests/reference.py: python-control's ZOH, a dense linear solve on 152 000 frequencies,
brentq), and the lines say who agrees with it. Printed: the designs per second of both
compiled searches, the counts of designs the default search could not certify, of
disagreements, and of differences of the default search from the dense reference beyond 1e-9.

Run: python benchmarks/bench_configurations.py [--designs 100000] [--sample 100] [--seed 29]
[--wide]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

import feeddrive as fd
from feeddrive.design import with_values

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from reference import Reference  # noqa: E402  (the test suite's independent oracle)

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_certify import METRICS  # noqa: E402  (searched metric -> the dense reference's)

EXAMPLE = ROOT / "src/feeddrive/examples/xy_table_lower_axis.toml"
CONFIGURATIONS = [dict(zip(("controller.integrator", "controller.position_feedback",
                            "controller.velocity_feedback", "controller.computation_delay",
                            "amplifier.mode"), c, strict=True))
                  for c in itertools.product(("lag", "pi"), ("motor", "table"), ("motor", "table"),
                                             (0, 1, 2), ("current", "voltage"))]


def variations(n: int, rng: np.random.Generator, wide: bool = False) -> dict[str, np.ndarray]:
    """Random mechanics, damping, drive and gains: n designs. ``wide``: lighter damping
    (the table's down to 1e-3 N s/m, the motor's to 1e-8 N m s), masses of 5-600 kg, leads of
    2-40 mm and sampling periods of 0.05-2 ms, beyond the ranges the search was tuned on."""
    log = lambda lo, hi: np.exp(rng.uniform(np.log(lo), np.log(hi), n))  # noqa: E731
    return {"screw.diameter": rng.uniform(0.012, 0.05, n),
            "screw.lead": rng.uniform(*((0.002, 0.04) if wide else (0.004, 0.03)), n),
            "table.mass": rng.uniform(*((5, 600) if wide else (10, 300)), n),
            "table.damping": log(*((1e-3, 2000) if wide else (5, 2000))),
            "motor.damping": log(*((1e-8, 1e-2) if wide else (1e-5, 1e-2))),
            "structure.damping": np.where(rng.uniform(size=n) < 0.5, 0.0,
                                          rng.uniform(0, 3000, n)),
            "amplifier.resistance": rng.uniform(0.5, 5.0, n),
            "motor.back_emf_constant": rng.uniform(0.2, 1.0, n),
            "controller.sampling_period": log(*((5e-5, 2e-3) if wide else (1e-4, 1e-3))),
            "controller.kp": rng.uniform(10, 400, n),
            "controller.kv": log(5, 600),
            "controller.ki": rng.uniform(0, 3, n),
            "controller.tau_vi": rng.uniform(2e-3, 0.1, n),
            "controller.kf": np.array([0.0, 0.5, 1.0])[rng.integers(0, 3, n)]}


def interval_bounds(base, vary: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The interval-bound certified kernel alone on the batch (its plant built as fd.evaluate
    builds it): its metrics, ``certified`` True for the designs it proves (and the unstable:
    nothing to prove), every design's own circle."""
    from feeddrive.analysis import _kernel
    from feeddrive.design import make_batch
    from feeddrive.model.controller import controller_from_values
    from feeddrive.model.plant import build_plant

    batch = make_batch(base, vary=vary)
    _, plant = build_plant(batch.values, batch.reference_diameter, threads=2,
                           stage=_kernel.discretize_flat)
    ctrl = controller_from_values(batch.values)
    n = batch.size
    plant, ctrl = plant.broadcast_to((n,)), ctrl.broadcast_to((n,))
    radius = np.broadcast_to(batch.values["operation.circle_radius"], (n,))
    feed = np.broadcast_to(batch.values["operation.feed"], (n,))
    out, _ = _kernel.closed_loop_compiled(plant, ctrl, radius, feed)
    out["certified"] = out["certified"] & np.asarray(plant.modal, dtype=bool) | ~out["stable"]
    return out


def relative(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """|x - y| / |y|, 0 where both are equal (infinities and NaN included)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(x - y) / np.maximum(np.abs(y), 1e-300)
    return np.where((x == y) | (np.isnan(x) & np.isnan(y)), 0.0, np.nan_to_num(rel, nan=np.inf))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=100_000)
    parser.add_argument("--sample", type=int, default=100)
    parser.add_argument("--seed", type=int, default=29)
    parser.add_argument("--wide", action="store_true",
                        help="lighter damping, wider masses, leads and sampling periods")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    design = fd.load_design(EXAMPLE)
    per = max(1, args.designs // len(CONFIGURATIONS))
    seconds = {"certified": 0.0, "grid": 0.0, "bounds": 0.0}
    uncertified_bounds = 0
    uncertified, stable, total = 0, 0, 0
    suspects: list[tuple[dict, dict, str]] = []  # (configuration, values, why)
    for config in CONFIGURATIONS:
        base = with_values(design, config)
        vary = variations(per, rng, args.wide)
        few = {k: v[:8] for k, v in vary.items()}  # every search compiled before it is timed
        fd.evaluate(base, vary=few, engine="numba")
        fd.evaluate(base, vary=few, search="grid", engine="numba")
        interval_bounds(base, few)
        runs = {}
        for label, search, engine in (("certified", "certified", "numba"),
                                      ("grid", "grid", "numba")):
            start = time.perf_counter()
            runs[label] = fd.evaluate(base, vary=vary, search=search, engine=engine)
            if label in seconds:
                seconds[label] += time.perf_counter() - start
        start = time.perf_counter()
        runs["numpy"] = interval_bounds(base, vary)  # the second proof, by other bounds
        seconds["bounds"] += time.perf_counter() - start
        cert = runs["certified"]
        uncertified_bounds += int((cert.stable.values & ~runs["numpy"]["certified"]).sum())
        total += per
        stable += int(cert.stable.sum())
        uncertified += int((cert.stable & ~cert.certified).sum())
        odd = np.zeros(per, dtype=bool)
        both = cert.certified.values & runs["numpy"]["certified"]
        for name in METRICS:
            odd |= (relative(cert[name].values, runs["numpy"][name]) > 1e-9) & both
            odd |= relative(cert[name].values, runs["grid"][name].values) > 1e-9
        for i in np.nonzero(odd)[0]:
            suspects.append((config, {k: float(v[i]) for k, v in vary.items()},
                             {m: (float(cert[m].values[i]), float(runs["grid"][m].values[i]),
                                  float(runs["numpy"][m][i])) for m in METRICS}))
    print(f"{total} designs in {len(CONFIGURATIONS)} configurations ({stable} stable): default "
          f"(certified, compiled) {total / seconds['certified']:,.0f} designs/s, grid (opt-in, "
          f"compiled) {total / seconds['grid']:,.0f} designs/s, certified / grid time "
          f"{seconds['certified'] / seconds['grid']:.1f}x; target 100,000 designs/s, ratio "
          f"{total / seconds['certified'] / 1e5:.2f}")
    print(f"the same designs by the interval-bound kernel alone: {total / seconds['bounds']:,.0f} "
          f"designs/s; default / interval-bound speed {seconds['bounds'] / seconds['certified']:.1f}x")
    print(f"stable designs the default search could not certify: {uncertified} of {stable} "
          f"(target at most 1 in 10,000: {stable / 1e4:.1f}); the interval-bound kernel alone: "
          f"{uncertified_bounds}")
    print(f"designs on which the default, the interval-bound kernel (both certified) and the grid "
          f"search disagree "
          f"beyond 1e-9: {len(suspects)}")
    sample = rng.choice(len(CONFIGURATIONS) * per, size=min(args.sample, total), replace=False)
    checked = _against_reference(design, suspects, sample, per, rng, args.wide)
    print(f"default search against the dense reference on {checked[0]} designs (the "
          f"disagreements and a sample of {len(sample)}): {checked[1]} differences beyond 1e-9; "
          f"the grid search's: {checked[2]}")


def _against_reference(design, suspects, sample, per, rng, wide) -> tuple[int, int, int]:
    """Every suspect, and ``sample`` (flat indices into the configurations' batches, drawn
    anew), against the dense reference: (designs checked, default search's differences, grid
    search's differences)."""
    cases = list(suspects)
    for flat in sample:  # a new random design of that configuration (the batches are gone)
        config = CONFIGURATIONS[int(flat) // per]
        values = {k: float(v[0]) for k, v in variations(1, rng, wide).items()}
        one = fd.evaluate(with_values(design, config), vary={k: [v] for k, v in values.items()})
        grid = fd.evaluate(with_values(design, config), vary={k: [v] for k, v in values.items()},
                           search="grid")
        cases.append((config, values, {m: (float(one[m].values[0]), float(grid[m].values[0]),
                                           np.nan) for m in METRICS}))
    ours = theirs = 0
    for config, values, got in cases:
        one = with_values(design, {**config, **values})
        if not bool(fd.evaluate(one).stable):
            continue
        ref = Reference(one)
        for name, of_reference in METRICS.items():
            truth = of_reference(ref)
            c, g, _ = got[name]
            bad_c, bad_g = relative(c, truth) > 1e-9, relative(g, truth) > 1e-9
            ours += int(bad_c)
            theirs += int(bad_g)
            if bad_c or bad_g:
                print(f"  {config} {name:26s} default {c:.10g}  grid {g:.10g}  dense reference "
                      f"{truth:.10g}")
            if bad_c:  # the design itself, to be looked at again
                print(f"    the design: {values}")
    return len(cases), ours, theirs


if __name__ == "__main__":
    main()
