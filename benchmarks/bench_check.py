"""A single design's certified search, as ``feeddrive check`` runs it: milliseconds a design,
against the target of 50 ms.

The designs: the bundled lower-axis example, the two regression designs (a true PI with
feed-forward, whose G_o the interval bounds could not close: 1-20 s a design before the
search on polynomial roots) and ``--random`` random designs of every integrator and K_f.
Each is checked (``fd.check``, the default certified search; a single design runs the numpy
engine) in a process where the kernel is compiled (the search on polynomial roots runs
compiled, serially), and then each in a fresh process of its own, as ``feeddrive check``
runs it (the numpy interval stages first, the kernel loaded from numba's cache only where
they leave a design unproved). In the same run, each design's interval-bound kernel alone (the certified
search before issue 37), single-design, as the anchor. Printed: the median and the worst
milliseconds of each, and whether every design was certified.

Run: python benchmarks/bench_check.py [--random 20] [--seed 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import feeddrive as fd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from conftest import random_design  # noqa: E402  (the suite's random designs)

EXAMPLE = ROOT / "src/feeddrive/examples/xy_table_lower_axis.toml"
REGRESSION = sorted((ROOT / "tests/data/regression").glob("*.toml"))


def designs(count: int, seed: int) -> list:
    """The example, the regression designs and ``count`` random ones (stable or not)."""
    base = fd.load_design(EXAMPLE)
    rng = np.random.default_rng(seed)
    out = [base, *(fd.load_design(p) for p in REGRESSION)]
    for i in range(count):
        out.append(random_design(base, rng, **{"controller.integrator": ("lag", "pi")[i % 2],
                                               "controller.kf": (0.0, 0.5, 1.0)[i % 3]}))
    return out


def timed(fn, repeat: int = 3) -> float:
    """The least of ``repeat`` calls' seconds."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def interval_bounds_alone(design) -> None:
    """The interval-bound kernel on one design (its plant as fd.evaluate builds it)."""
    from feeddrive.analysis import _kernel
    from feeddrive.design import make_batch
    from feeddrive.model.controller import controller_from_values
    from feeddrive.model.plant import build_plant

    batch = make_batch(design, vary={"controller.kp": [design.controller.kp]})
    _, plant = build_plant(batch.values, batch.reference_diameter)
    ctrl = controller_from_values(batch.values)
    plant, ctrl = plant.broadcast_to((1,)), ctrl.broadcast_to((1,))
    _kernel.closed_loop_compiled(plant, ctrl, np.ones(1), np.ones(1), parallel=False)


def compiled_run(count: int, seed: int) -> None:
    from feeddrive.analysis import _kernel

    _kernel._drivers()
    cases = designs(count, seed)
    for d in cases[:2]:  # compile (or load) every driver before timing
        fd.check(d)
        interval_bounds_alone(d)
    ours = [timed(lambda d=d: fd.check(d)) for d in cases]
    anchor = [timed(lambda d=d: interval_bounds_alone(d)) for d in cases]
    certified = all(bool(fd.evaluate(d).certified) for d in cases)
    print(f"{len(cases)} designs, one at a time, the kernel compiled in the process: check "
          f"median {1e3 * statistics.median(ours):.1f} ms, worst {1e3 * max(ours):.1f} ms "
          f"(target 50 ms); the interval-bound kernel alone: median "
          f"{1e3 * statistics.median(anchor):.1f} ms, worst {1e3 * max(anchor):.1f} ms; "
          f"every design certified: {certified}")


def fresh_process(index: int, count: int, seed: int) -> None:
    """Design ``index`` checked once in this fresh process, as ``feeddrive check`` does: its
    seconds and whether it was certified, printed."""
    d = designs(count, seed)[index]
    start = time.perf_counter()
    fd.check(d)
    seconds = time.perf_counter() - start
    print(seconds, bool(fd.evaluate(d).certified))


def fresh_runs(count: int, seed: int) -> None:
    """Every design in a fresh process of its own (numba's cache loaded where the check needs
    the kernel)."""
    got = []
    for i in range(len(designs(count, seed))):
        r = subprocess.run([sys.executable, __file__, "--one", str(i), "--random", str(count),
                            "--seed", str(seed)], check=True, capture_output=True, text=True)
        seconds, certified = r.stdout.split()
        got.append((float(seconds), certified == "True"))
    times = [t for t, _ in got]
    print(f"the same designs, each checked in a fresh process (as feeddrive check): median "
          f"{1e3 * statistics.median(times):.1f} ms, worst {1e3 * max(times):.1f} ms; every "
          f"design certified: {all(c for _, c in got)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=20)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--one", type=int, default=-1, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one >= 0:
        fresh_process(args.one, args.random, args.seed)
        return
    compiled_run(args.random, args.seed)
    fresh_runs(args.random, args.seed)


if __name__ == "__main__":
    main()
