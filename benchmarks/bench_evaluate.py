"""Throughput of fd.evaluate against a python-control loop on the same designs.

10^5 random designs of the bundled lower-axis example (screw diameter, lead, K_p, K_v and K_f
varied) go through fd.evaluate in one call. A sample of the same designs goes through
python-control one by one: ZOH (sample_system), loop algebra, stability_margins, closed-loop
poles and the contour error. Both rates and their ratio are printed.

Run: python benchmarks/bench_evaluate.py [--designs N] [--sample M]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import control as ct
import numpy as np

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.model import two_mass_of
from feeddrive.model.plant import C_MOTOR, C_TABLE

EXAMPLE = Path(__file__).resolve().parents[1] / "src/feeddrive/examples/xy_table_lower_axis.toml"


def random_variations(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "screw.diameter": rng.uniform(0.016, 0.040, n),
        "screw.lead": rng.uniform(0.005, 0.020, n),
        "controller.kp": rng.uniform(30.0, 250.0, n),
        "controller.kv": rng.uniform(20.0, 200.0, n),
        "controller.kf": rng.uniform(0.0, 1.0, n),
    }


def python_control_design(design: fd.Design) -> tuple[float, float, float, float]:
    """One design the python-control way: returns (gm, pm, pole radius, contour error)."""
    a, bb = two_mass_of(design).state_space()
    c = design.controller
    t = c.sampling_period
    c_pos = C_MOTOR if c.position_feedback == "motor" else C_TABLE
    c_vel = C_MOTOR if c.velocity_feedback == "motor" else C_TABLE
    plant = ct.sample_system(ct.ss(a, bb[:, None], np.vstack([c_pos, c_vel, C_TABLE]),
                                   np.zeros((3, 1))), t, "zoh")
    sensors = plant[:2, :]
    table = plant[2, :]
    p = np.exp(-t / c.tau_vi) if c.integrator == "lag" else 1.0
    gvc = ct.tf([c.kv * (1 + t / c.tau_vi * c.ki), -c.kv * p], [1.0, -p], t)
    h = ct.ss([[0.0]], [[0.0, 1.0]], [[-1.0 / t]], [[c.kp, 1.0 / t]], t)
    loop = ct.series(sensors, h, ct.ss(gvc))
    gm, pm, _, _, _, _ = ct.stability_margins(loop)
    radius = np.abs(ct.poles(ct.feedback(loop, 1))).max()
    forward = ct.ss(gvc * ct.tf([c.kp * t + c.kf, -c.kf], [t, 0.0], t))
    gc = ct.series(ct.feedback(forward, ct.series(sensors, h)), table)
    w = design.operation.feed / design.operation.circle_radius
    e_r = 1.0 - abs(gc(np.exp(1j * w * t)))
    return gm, pm, radius, e_r


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=100_000)
    parser.add_argument("--sample", type=int, default=100)
    args = parser.parse_args()

    design = fd.load_design(EXAMPLE)
    vary = random_variations(args.designs)
    fd.evaluate(design, vary={k: v[:100] for k, v in vary.items()})  # warm up
    t0 = time.perf_counter()
    ds = fd.evaluate(design, vary=vary)
    ours = time.perf_counter() - t0
    rate = args.designs / ours

    sample = [with_values(design, {k: float(v[i]) for k, v in vary.items()})
              for i in range(args.sample)]
    t0 = time.perf_counter()
    for d in sample:
        python_control_design(d)
    theirs = time.perf_counter() - t0
    ref_rate = args.sample / theirs

    print(f"feeddrive.evaluate : {args.designs} designs in {ours:.2f} s = {rate:,.0f} designs/s "
          f"({float(ds.stable.mean()):.1%} stable)")
    print(f"python-control loop: {args.sample} designs in {theirs:.2f} s = {ref_rate:,.1f} designs/s")
    print(f"ratio              : {rate / ref_rate:,.0f}x python-control")


if __name__ == "__main__":
    main()
