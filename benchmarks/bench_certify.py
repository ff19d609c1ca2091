"""Missed crossings: the grid search against the certified search, and both against a dense
reference where they differ.

Random designs of the lower axis (screw diameter and lead, K_p, K_v, K_f, table mass and
damping varied) are evaluated by ``fd.evaluate`` with ``search="grid"`` (by the compiled
kernel, engine="numba") and with ``search="certified"`` (compiled, and in numpy), in the same
run. Every design whose margins, modulus margin, peak
command gain or bandwidth differ by more than 1e-9 (relative) is then computed by the
independent dense reference of the test suite (tests/reference.py: python-control's ZOH, a
dense linear solve on 152 000 frequencies, brentq): the line says which search it agrees with.
Printed: designs per second of each search, their ratios, the differences between the two
certified engines, and the counts.

Run: python benchmarks/bench_certify.py [--designs 20000] [--seed 11]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import feeddrive as fd
from feeddrive.design import with_values

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from reference import Reference  # noqa: E402  (the test suite's independent oracle)

EXAMPLE = ROOT / "src/feeddrive/examples/xy_table_lower_axis.toml"
#: metric -> how the dense reference gives it
METRICS = {
    "loop_gain_margin_db": lambda r: r.margins("L")["gm"],
    "loop_phase_margin_deg": lambda r: r.margins("L")["pm"],
    "loop_reduction_margin_db": lambda r: r.margins("L")["red"],
    "gain_margin_db": lambda r: r.margins("Go")["gm"],
    "phase_margin_deg": lambda r: r.margins("Go")["pm"],
    "modulus_margin": lambda r: r.extremum(lambda th: np.abs(1 + r.responses(th)["L"])),
    "peak_command_gain_v_per_m": lambda r: -r.extremum(lambda th: -np.abs(
        r.responses(th)["Gsat"])),
    "bandwidth_rad_s": lambda r: r.bandwidth(),
}


def variations(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"screw.diameter": rng.uniform(0.012, 0.05, n),
            "screw.lead": rng.uniform(0.004, 0.03, n),
            "controller.kp": rng.uniform(10, 400, n),
            "controller.kv": np.exp(rng.uniform(np.log(5), np.log(600), n)),
            "controller.kf": rng.uniform(0, 1, n),
            "table.mass": rng.uniform(10, 300, n),
            "table.damping": np.exp(rng.uniform(np.log(5), np.log(2000), n))}


def _relative(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(x - y) / np.maximum(np.abs(y), 1e-300)
    return np.where((x == y) | (np.isnan(x) & np.isnan(y)), 0.0, rel)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args()
    design = fd.load_design(EXAMPLE)
    vary = variations(args.designs, args.seed)
    few = {k: v[:50] for k, v in vary.items()}
    for engine in ("numba", "numpy"):  # compile, or load numba's cache
        fd.evaluate(design, vary=few, engine=engine, search="certified")
    fd.evaluate(design, vary=few, engine="numba", search="grid")
    runs, seconds = {}, {}
    for label, search, engine in (("grid", "grid", "numba"), ("certified", "certified", "numba"),
                                  ("certified numpy", "certified", "numpy")):
        start = time.perf_counter()
        runs[label] = fd.evaluate(design, vary=vary, search=search, engine=engine)
        seconds[label] = time.perf_counter() - start
    n = args.designs
    rate = {k: n / v for k, v in seconds.items()}
    print(f"{n} designs: grid search (compiled) {rate['grid']:,.0f} designs/s, certified "
          f"(compiled) {rate['certified']:,.0f} designs/s (certified / grid time "
          f"{seconds['certified'] / seconds['grid']:.1f}x), certified (numpy) "
          f"{rate['certified numpy']:,.0f} designs/s (compiled / numpy "
          f"{seconds['certified numpy'] / seconds['certified']:.1f}x); "
          f"{float(runs['grid'].stable.mean()):.1%} stable")
    apart = sum(int((_relative(runs["certified"][k].values, runs["certified numpy"][k].values)
                     > 1e-9).sum()) for k in METRICS)
    print(f"certified, compiled against numpy: {apart} differences beyond 1e-9")
    grid, cert = runs["grid"], runs["certified"]
    tally = {"grid": 0, "certified": 0, "both": 0, "neither": 0}
    for name, of_reference in METRICS.items():
        differ = np.nonzero(_relative(grid[name].values, cert[name].values) > 1e-9)[0]
        for i in differ:
            ref = of_reference(Reference(with_values(design, {k: float(v[i]) for k, v in
                                                               vary.items()})))
            g, c = float(grid[name].values[i]), float(cert[name].values[i])
            errs = {"grid": _relative(np.array(g), np.array(ref)),
                    "certified": _relative(np.array(c), np.array(ref))}
            right = [k for k, e in errs.items() if e <= 1e-8]  # the reference's own precision
            who = right[0] if len(right) == 1 else ("neither" if not right else "both")
            tally[who] += 1
            print(f"  design {i:6d} {name:26s} grid {g:.10g}  certified {c:.10g}  dense "
                  f"reference {ref:.10g}: {who} agrees")
    total = sum(tally.values())
    print(f"differences beyond 1e-9: {total}; within 1e-8 the dense reference agrees with the "
          f"certified search alone in {tally['certified']}, with the grid search alone in "
          f"{tally['grid']}, with both in {tally['both']}, with neither in {tally['neither']}")


if __name__ == "__main__":
    main()
