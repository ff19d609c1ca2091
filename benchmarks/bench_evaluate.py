"""Throughput of fd.evaluate, compiled and numpy, against a python-control loop on the same
designs.

10^5 random designs of the bundled lower-axis example (screw diameter, lead, K_p, K_v and K_f
varied) go through fd.evaluate in one call with its default, the certified search, by the
compiled kernel (engine="numba", over both cores), and with the opt-in grid search; a sample
of ``--numpy`` of them by the numpy stages the kernel replaces (engine="numpy", certified too);
the largest difference between the kernel and numpy is printed. A sample of the same designs
goes through python-control one by one: ZOH (sample_system), loop algebra, stability_margins,
closed-loop poles and the contour error. The rates and their ratios are printed, and the
default's rate against the target of 10^5 designs/s: the median of ``--repeat`` runs, all
printed (on these shared machines one run of 2 s can be 30 % off the next).

Run: python benchmarks/bench_evaluate.py [--designs N] [--numpy K] [--sample M] [--repeat R]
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
    parser.add_argument("--numpy", type=int, default=10_000)
    parser.add_argument("--sample", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    design = fd.load_design(EXAMPLE)
    vary = random_variations(args.designs)
    few = {k: v[:100] for k, v in vary.items()}
    t0 = time.perf_counter()
    fd.evaluate(design, vary=few, engine="numba")
    first = time.perf_counter() - t0
    fd.evaluate(design, vary=few, engine="numba", search="grid")
    fd.evaluate(design, vary=few, engine="numpy")
    runs: dict[str, list[float]] = {"certified": [], "grid": []}
    ds = None
    for _ in range(args.repeat):  # these machines are noisy: the median of a few runs, the
        for search in runs:       # two searches interleaved
            t0 = time.perf_counter()
            out = fd.evaluate(design, vary=vary, engine="numba", search=search)
            runs[search].append(time.perf_counter() - t0)
            ds = out if search == "certified" else ds
    rate = {k: args.designs / float(np.median(v)) for k, v in runs.items()}
    sample = {k: v[:args.numpy] for k, v in vary.items()}
    t0 = time.perf_counter()
    ref = fd.evaluate(design, vary=sample, engine="numpy")
    numpy_rate = args.numpy / (time.perf_counter() - t0)
    worst, worst_name, tiny = _largest_difference(ds.isel(design=slice(0, args.numpy)), ref,
                                                  design.operation.circle_radius)

    designs = [with_values(design, {k: float(v[i]) for k, v in vary.items()})
               for i in range(args.sample)]
    t0 = time.perf_counter()
    for d in designs:
        python_control_design(d)
    theirs = time.perf_counter() - t0
    ref_rate = args.sample / theirs

    print(f"first compiled call (compile, or load numba's cache): {first:.2f} s")
    print(f"feeddrive.evaluate, default (certified, compiled): {args.designs} designs = "
          f"{rate['certified']:,.0f} designs/s ({float(ds.stable.mean()):.1%} stable, "
          f"{int((ds.stable & ~ds.certified).sum())} stable designs not certified); target "
          f"100,000 designs/s, ratio {rate['certified'] / 1e5:.2f} (median of "
          f"{len(runs['certified'])} runs: {', '.join(f'{t:.2f}' for t in runs['certified'])} s)")
    print(f"feeddrive.evaluate, grid (opt-in, compiled)      : {rate['grid']:,.0f} designs/s "
          f"(runs: {', '.join(f'{t:.2f}' for t in runs['grid'])} s); certified / grid time "
          f"{rate['grid'] / rate['certified']:.1f}x")
    print(f"feeddrive.evaluate, certified in numpy           : {numpy_rate:,.0f} designs/s "
          f"({args.numpy} designs); compiled / numpy {rate['certified'] / numpy_rate:.1f}x; "
          f"largest relative difference {worst:.1e} ({worst_name}), |G_c| at the circle's "
          f"frequency within {tiny:.1e}")
    print(f"python-control loop                              : {args.sample} designs in "
          f"{theirs:.2f} s = {ref_rate:,.1f} designs/s; default / python-control "
          f"{rate['certified'] / ref_rate:,.0f}x")


#: metrics that are 1 - |G_c| (times R): compared as |G_c|, absolutely
_NEAR_ONE = {"contour_error_ratio": None, "radius_error_m": "operation.circle_radius"}


def _largest_difference(a, b, radius: float) -> tuple[float, str, float]:
    """The largest relative difference between two evaluations over the metrics, and the
    largest absolute difference of |G_c| at the circle's frequency (the contour error ratio
    and radius error are 1 - |G_c|, a difference of numbers near 1, times R). A value finite
    in one and not in the other counts as inf."""
    worst, name, gain = 0.0, "none", 0.0
    for key in a.data_vars:
        x, y = np.asarray(a[key], dtype=float), np.asarray(b[key], dtype=float)
        if not np.array_equal(np.isfinite(x), np.isfinite(y)):
            return np.inf, key, np.inf
        ok = np.isfinite(x)
        if not ok.any():
            continue
        diff = np.abs(x[ok] - y[ok])
        if key in _NEAR_ONE:
            gain = max(gain, float(diff.max()) / (radius if _NEAR_ONE[key] else 1.0))
            continue
        rel = diff / np.maximum(np.abs(y[ok]), 1e-300)
        if rel.max() > worst:
            worst, name = float(rel.max()), key
    return worst, name, gain


if __name__ == "__main__":
    main()
