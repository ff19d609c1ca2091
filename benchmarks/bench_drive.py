"""The certified search on loops with a drive (``[drive]``): how many it proves, how fast,
and how far from an independent model.

``--designs`` random designs (tests/conftest.py's random designs of both integrators and K_f
0, 0.5, 1), each with a random drive: a current loop (300-3000 Hz) in half of them, a first-
or second-order low-pass below the Nyquist frequency in half, one or two notches (50 Hz to
0.9 of the Nyquist frequency, Q 0.5-4, depth 0-1). Printed:

- the rate of ``fd.evaluate`` on them (certified, compiled), against the same designs without
  their drive, in the same run;
- the stable designs left uncertified;
- on ``--sample`` stable designs, the largest relative difference of the loop phase and gain
  margins, the modulus margin and the bandwidth from tests/test_drive.py's python-control
  model (a dense grid and brentq), and of the pole radius from python-control's poles.

Run: python benchmarks/bench_drive.py [--designs 4000] [--sample 12] [--seed 11]
"""

from __future__ import annotations

import os

os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import feeddrive as fd
from feeddrive.analysis.evaluation import evaluate_batch, to_dataset
from feeddrive.design import with_values
from feeddrive.design.batch import designs_batch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from test_drive import DriveReference  # noqa: E402

from conftest import random_design  # noqa: E402


def random_drive(rng: np.random.Generator, sampling_period: float) -> dict[str, float]:
    nyquist = 0.5 / sampling_period
    drive: dict[str, float] = {}
    if rng.random() < 0.5:
        drive["drive.current_loop_bandwidth"] = float(rng.uniform(300, 3000))
    if rng.random() < 0.5:
        if rng.random() < 0.5:
            corner = rng.uniform(0.2, 0.9) * nyquist
            drive["drive.torque_filter"] = float(1 / (2 * np.pi * corner))
        else:
            drive["drive.torque_filter_frequency"] = float(rng.uniform(0.2, 0.9) * nyquist)
            drive["drive.torque_filter_damping"] = float(rng.uniform(0.4, 1.0))
    for prefix in ("drive.notch", "drive.notch2")[: int(rng.integers(1, 3))]:
        drive[f"{prefix}_frequency"] = float(rng.uniform(50, 0.9 * nyquist))
        drive[f"{prefix}_quality"] = float(rng.uniform(0.5, 4))
        drive[f"{prefix}_depth"] = float(rng.uniform(0, 1))
    return drive


def groups(n: int, seed: int):
    """The random designs with their drives, grouped by the drive's structure (a batch shares
    it: which filters, whether a current loop), and the same designs without a drive."""
    base = fd.load_design(fd.example_path("xy_table_lower_axis"))
    rng = np.random.default_rng(seed)
    out: dict[tuple, list] = {}
    for i in range(n):
        bare = random_design(base, rng, **{"controller.integrator": ("lag", "pi")[i % 2],
                                          "controller.kf": (0.0, 0.5, 1.0)[i % 3]})
        drive = random_drive(rng, bare.controller.sampling_period)
        key = (bare.controller.computation_delay, *sorted(k for k in drive
                                                            if "quality" not in k
                                                            and "depth" not in k
                                                            and "damping" not in k))
        out.setdefault(key, []).append((bare, with_values(bare, drive), drive))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=4000)
    parser.add_argument("--sample", type=int, default=12)
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args()
    grouped = groups(args.designs, args.seed)
    first = next(iter(grouped.values()))
    evaluate_batch(designs_batch([d for _, d, _ in first[:8]]))  # compile or load, untimed
    evaluate_batch(designs_batch([b for b, _, _ in first[:8]]))
    seconds = {"drive": 0.0, "bare": 0.0}
    results = []
    for members in grouped.values():
        for name, pick in (("drive", 1), ("bare", 0)):
            batch = designs_batch([m[pick] for m in members])
            start = time.perf_counter()
            out = evaluate_batch(batch)
            seconds[name] += time.perf_counter() - start
            if pick:
                results.append((members, to_dataset(batch, out, members[0][1])))
    stable = sum(int(ds.stable.sum()) for _, ds in results)
    left = sum(int((ds.stable & ~ds.certified).sum()) for _, ds in results)
    n = args.designs
    print(f"{n} designs with a drive in {len(grouped)} batches: {n / seconds['drive']:,.0f} "
          f"designs/s certified; the same without their drive {n / seconds['bare']:,.0f}/s "
          f"(drive / bare time {seconds['drive'] / seconds['bare']:.2f}x)")
    print(f"{left} of {stable} stable designs with a drive uncertified")
    worst = {k: 0.0 for k in ("pm", "gm", "mm", "bw", "radius")}
    checked = 0
    for members, ds in results:
        for i, (_, design, drive) in enumerate(members):
            if checked >= args.sample or not bool(ds.stable[i]):
                continue
            ref = DriveReference(design, drive)
            margins = ref.margins("L")
            mod = ref.extremum(lambda th, r=ref: np.abs(1 + r.responses(th)["L"]))
            pairs = {"pm": (ds.loop_phase_margin_deg[i], margins["pm"]),
                     "gm": (ds.loop_gain_margin_db[i], margins["gm"]),
                     "mm": (ds.modulus_margin[i], mod), "bw": (ds.bandwidth_rad_s[i],
                                                               ref.bandwidth()),
                     "radius": (ds.pole_radius[i], np.abs(ref.poles()).max())}
            for k, (got, want) in pairs.items():
                got = float(got)
                if np.isfinite(want) or np.isfinite(got):
                    worst[k] = max(worst[k], abs(got - want) / max(abs(want), 1e-300))
            checked += 1
    print(f"python-control on {checked} stable designs, largest relative difference: "
          + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))


if __name__ == "__main__":
    main()
