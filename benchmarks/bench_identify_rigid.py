"""Rigid-body and friction identification: feeddrive's IDIM-LS against plain least squares on
raw finite differences.

Synthetic logs, made two ways:
- "two-mass": feeddrive's simulator, the bundled lower axis with table and motor Coulomb
  friction at T_s = 1 ms, its loop following a reversing multi-tone (experiment_rigid), the
  motor encoder quantised to 1 um;
- "rigid": the independent exact rigid-body log of tests/rigid_reference.py (PD loop,
  trapezoidal reversals with dwells, a random force disturbance, an offset force).

The anchor is ``numpy.linalg.lstsq`` on [a, v, sign v, 1] from raw central differences of the
logged position (no filter, no decimation, no shift of the command, every sample), the
force G u as logged. Printed for each over the seeds: every parameter's mean error and its
spread (std over seeds), in % of the truth (F_off in N), and the wall time per fit; then the
ratio of the rms errors (bias and spread together) and of the times, measured in this run.

Run: python benchmarks/bench_identify_rigid.py [--seeds 8]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.identify import experiment_rigid, rigid_fit
from feeddrive.identify.rigid import PARAMETERS, force_per_volt
from feeddrive.model import two_mass_of

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from rigid_reference import rigid_log  # noqa: E402

NAMES = ("M", "F_v", "F_c", "F_off")


def plain_lstsq(data: dict[str, np.ndarray], t: float, gain: float) -> np.ndarray:
    """The anchor: raw central differences, every sample, the command as logged."""
    x = data["position_m"]
    v = np.gradient(x, t)
    a = np.gradient(v, t)
    w = np.column_stack([a, v, np.sign(v), np.ones_like(v)])
    theta, *_ = np.linalg.lstsq(w, gain * data["command_v"], rcond=None)
    return theta


def timed(fun, *args, **kwargs):
    start = time.perf_counter()
    out = fun(*args, **kwargs)
    return out, time.perf_counter() - start


def cases(seeds: int):
    """(label, truth, gain, logs, fit keywords) of the two log sources."""
    design = with_values(fd.load_design(ROOT / "src/feeddrive/examples/xy_table_lower_axis.toml"),
                         {"friction.table_coulomb": 40.0, "friction.motor_coulomb": 0.05,
                          "controller.sampling_period": 1e-3})
    two = two_mass_of(design)
    r, eta = float(two.lead_ratio), float(two.efficiency)
    truth = np.array([float(two.table_mass) + eta * float(two.motor_side_inertia) / r**2,
                      float(two.table_damping) + eta * float(two.motor_damping) / r**2,
                      40.0 + eta * 0.05 / r, 0.0])
    yield ("two-mass", truth, force_per_volt(design),
           [experiment_rigid(design, seed=s) for s in range(seeds)], {"design": design})
    truth = np.array([150.0, 300.0, 40.0, 25.0])
    yield ("rigid", truth, 300.0, [rigid_log(*truth, seed=s) for s in range(seeds)],
           {"force_per_volt": 300.0})


def report(label: str, truth: np.ndarray, results: np.ndarray, seconds: float) -> np.ndarray:
    err = (results - truth) * np.r_[100 / np.abs(truth[:3]), 1.0]
    cells = "  ".join(f"{n} {m:+8.3f}+-{s:7.3f}" for n, m, s in
                      zip(NAMES, err.mean(axis=0), err.std(axis=0), strict=True))
    print(f"  {label:9s} {cells}   {1e3 * seconds:7.1f} ms/fit")
    return np.sqrt(np.mean(err**2, axis=0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    args = parser.parse_args()
    print(f"error in % of the truth (F_off: in N), mean +- std over {args.seeds} seeds; "
          f"parameters {', '.join(PARAMETERS)}")
    for label, truth, gain, logs, keywords in cases(args.seeds):
        t = float(logs[0]["time_s"][1] - logs[0]["time_s"][0])
        ours, ours_s = zip(*(timed(rigid_fit, d, t, **keywords) for d in logs), strict=True)
        plain, plain_s = zip(*(timed(plain_lstsq, d, t, gain) for d in logs), strict=True)
        print(f"{label} log: {logs[0]['time_s'].size} samples at {1 / t:g} Hz, truth "
              + ", ".join(f"{n} = {v:g}" for n, v in zip(NAMES, truth, strict=True)))
        s_ours = report("IDIM-LS", truth, np.array([r.parameters for r in ours]),
                        float(np.mean(ours_s)))
        s_plain = report("lstsq", truth, np.array(plain), float(np.mean(plain_s)))
        ratio = "  ".join(f"{n} {p / max(o, 1e-12):8.1f}x" for n, o, p in
                          zip(NAMES, s_ours, s_plain, strict=True))
        print(f"  rms error of lstsq over IDIM-LS: {ratio};  time IDIM-LS/lstsq "
              f"{np.mean(ours_s) / np.mean(plain_s):.1f}x")


if __name__ == "__main__":
    main()
