"""What the duty-cycle sizing costs a batch, against the whole evaluation it is part of.

10^5 random designs of the bundled vertical-axis example (screw diameter, lead, slide mass and
K_p varied, so the cycle depends on every design) are sized alone (model.sizing.sizing_metrics,
numpy, one core) with the example's S-curve ramps and with trapezoids (its jerk limit
removed), and evaluated whole by fd.evaluate (the certified search, compiled, both cores; the
kernel warmed first). Each is printed in microseconds a design and as a share of the whole.

Run: python benchmarks/bench_sizing.py [--designs N]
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
from feeddrive.design import make_batch, with_values
from feeddrive.model.mechanics import derive
from feeddrive.model.sizing import sizing_metrics

EXAMPLE = Path(__file__).resolve().parents[1] / "src/feeddrive/examples/vertical_axis_belt.toml"


def variations(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"screw.diameter": rng.uniform(0.02, 0.032, n), "screw.lead": rng.uniform(0.005, 0.02, n),
            "table.mass": rng.uniform(20.0, 80.0, n), "controller.kp": rng.uniform(40.0, 150.0, n)}


def sizing_time(design, vary) -> float:
    batch = make_batch(design, vary=vary)
    mech = derive(batch.values, batch.reference_diameter)
    start = time.perf_counter()
    with np.errstate(all="ignore"):
        sizing_metrics(batch.values, mech.critical_speed, mech.buckling_load, mech.acceleration)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=100_000)
    n = parser.parse_args().designs
    s_curve = fd.load_design(EXAMPLE)
    trapezoid = with_values(s_curve, {"operation.jerk": None})
    vary = variations(n)
    fd.evaluate(s_curve, vary=variations(256, seed=1))  # compile / load the kernel
    start = time.perf_counter()
    fd.evaluate(s_curve, vary=vary)
    whole = time.perf_counter() - start
    rows = [("fd.evaluate, everything (S-curve cycle)", whole),
            ("sizing alone, S-curve ramps", sizing_time(s_curve, vary)),
            ("sizing alone, trapezoidal ramps", sizing_time(trapezoid, vary))]
    print(f"{n} designs of {EXAMPLE.name}")
    for label, seconds in rows:
        print(f"  {label:42s} {seconds / n * 1e6:8.1f} us/design  {seconds / whole:6.1%} "
              "of the whole evaluation")


if __name__ == "__main__":
    main()
