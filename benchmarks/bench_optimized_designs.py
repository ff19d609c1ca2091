"""The default search against the dense reference on designs an optimiser found, not ours.

A search tested only on our own random designs can still be wrong where an optimiser goes: to
the edge of the requirements, where a margin constraint is active. Here NSGA-II
(``run_optimization``) runs on the bundled lower axis in six loop configurations (the
screw, the motor, K_p, K_v and K_f varied; the bandwidth, the loop gain margin and the modulus
margin maximised under the file's requirements, among them a loop phase margin of 40 degrees,
a loop gain margin of 10 dB and a modulus margin of 0.5). Designs of each front, spread along
it, are evaluated again one by one by the default search and by the opt-in grid search, and by
the test suite's independent dense reference (tests/reference.py: python-control's ZOH,
152 000 frequencies, brentq). Printed per configuration: the front's size, how many of its
designs were checked, the default search's differences from the reference beyond 1e-9 and the
grid search's, and how many of the checked designs the default search could not certify.
The last line adds them up.

Run: python benchmarks/bench_optimized_designs.py [--per-front 12] [--evaluations 2000]
"""

from __future__ import annotations

import os

# the kernels timed here are compiled ones: no numpy while a first run's warm-up compiles them
os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import argparse
import sys
from pathlib import Path

import numpy as np

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.optimization import run_optimization

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from reference import Reference  # noqa: E402  (the test suite's independent oracle)

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_certify import METRICS  # noqa: E402  (searched metric -> the dense reference's)
from bench_configurations import relative  # noqa: E402

EXAMPLE = ROOT / "src/feeddrive/examples/xy_table_lower_axis.toml"
VARY = {"screw.model": ["16x5", "16x10", "20x5", "20x20", "25x10", "32x10", "40x10"],
        "motor.model": ["SGM7J-08A", "SGMSH-10A", "SGMSH-15A", "SGM7G-09A"],
        "controller.kp": (20, 600, "log"), "controller.kv": (10, 900, "log"),
        "controller.kf": (0, 1)}
OBJECTIVES = ["bandwidth_rad_s:max", "loop_gain_margin_db:max", "modulus_margin:max"]
#: the configurations (integrator, position and velocity feedback, delay): the worst one for
#: the grid search first. Left out, since no design in these ranges met the requirements in
#: 1000 evaluations: a voltage drive, and (lag or PI, table, table, 0), (PI, motor, table, 0),
#: (PI, table, motor, 2)
KEYS = ("controller.integrator", "controller.position_feedback",
        "controller.velocity_feedback", "controller.computation_delay")
CONFIGURATIONS = [dict(zip(KEYS, c, strict=True)) for c in (
    ("lag", "table", "motor", 1), ("pi", "motor", "motor", 1), ("lag", "motor", "table", 2),
    ("lag", "motor", "motor", 0), ("pi", "table", "motor", 1), ("pi", "motor", "table", 2))]


def front_designs(front, base, count: int) -> list:
    """Up to ``count`` designs spread along ``front`` (sorted by its first objective)."""
    order = np.argsort(front[OBJECTIVES[0].split(":")[0]].values)
    picks = order[np.unique(np.linspace(0, order.size - 1, min(count, order.size)).round()
                            .astype(int))] if order.size else []
    return [with_values(base, {k: front[k].values[i].item() for k in VARY}) for i in picks]


def check(design) -> tuple[int, int, bool, list[str]]:
    """(default's differences, grid's, certified, lines) of one design against the reference."""
    default, grid = fd.evaluate(design), fd.evaluate(design, search="grid")
    ref = Reference(design)
    ours = theirs = 0
    lines = []
    for name, of_reference in METRICS.items():
        truth = of_reference(ref)
        c, g = float(default[name]), float(grid[name])
        bad_c, bad_g = relative(c, truth) > 1e-9, relative(g, truth) > 1e-9
        ours, theirs = ours + int(bad_c), theirs + int(bad_g)
        if bad_c or bad_g:
            lines.append(f"    {name:26s} default {c:.10g}  grid {g:.10g}  dense reference "
                         f"{truth:.10g}")
    return ours, theirs, bool(default.certified), lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-front", type=int, default=12)
    parser.add_argument("--evaluations", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args()
    design = fd.load_design(EXAMPLE)
    totals = np.zeros(4, int)  # checked, default's differences, grid's, uncertified
    for config in CONFIGURATIONS:
        base = with_values(design, config)
        run = run_optimization(base, VARY, OBJECTIVES, pop=100, evaluations=args.evaluations,
                               seed=args.seed)
        picked = front_designs(run.front, base, args.per_front)
        counts = np.zeros(4, int)
        lines: list[str] = []
        for one in picked:
            ours, theirs, certified, why = check(one)
            counts += (1, ours, theirs, int(not certified))
            lines += why
        totals += counts
        print(f"{config}: front of {run.front.sizes['design']}, {counts[0]} checked; "
              f"differences beyond 1e-9 from the dense reference: default {counts[1]}, grid "
              f"{counts[2]}; not certified: {counts[3]}")
        for line in lines:
            print(line)
    print(f"all: {totals[0]} front designs checked; differences beyond 1e-9 from the dense "
          f"reference: default search {totals[1]}, grid search {totals[2]}; not certified: "
          f"{totals[3]}")


if __name__ == "__main__":
    main()
