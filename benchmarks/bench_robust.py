"""The design optimised at Part I's point against the design optimised over the envelope,
each evaluated over the envelope (docs/robust.md).

The problem: the bundled lower axis, its nut over the full 400 mm stroke (150-550 mm on the
700 mm fixed-fixed screw, 5 positions) with a payload of 0-60 kg (4 values); the screw
(catalogue sizes), K_p, K_v and tau_vi varied; the bandwidth maximised under the file's
requirements (loop phase margin >= 40 deg, gain margin >= 10 dB, modulus margin >= 0.5, the
circle, the torques, resonance ratio >= 3 ...). Two runs of the same optimiser, seed and
budget:

- nominal: the file as it is, every requirement held at Part I's point;
- robust: the same file with the ``[envelope]``, every loop requirement held at its worst
  point.

- robust with a tuned drive: the same as robust, with a notch (its frequency 150-600 Hz, Q
  0.5-3, depth 0-0.5) and a first-order torque-command low-pass (tau 0.2-1 ms) varied too,
  tuned with the screw and the gains.

Each run's best design is then evaluated over the envelope. Printed: the worst loop phase
margin, modulus margin, gain margin and bandwidth of each, where the worst phase margin lies,
and whether each design passes its requirements over the envelope; then the worst-case
bandwidth the tuned drive buys at the same requirements.

Run: python benchmarks/bench_robust.py [--evaluations 3000] [--pop 60]
"""

from __future__ import annotations

import argparse
import time

import feeddrive as fd
from feeddrive.analysis.evaluation import evaluate_envelope
from feeddrive.analysis.requirements import hold
from feeddrive.design import with_values
from feeddrive.optimization import run_optimization

SCREWS = ["16x5", "16x10", "20x5", "20x20", "25x5", "25x10", "25x25", "32x5", "32x10",
          "32x20", "40x10"]
VARY = {"screw.model": SCREWS, "controller.kp": (30, 400, "log"),
        "controller.kv": (20, 600, "log"), "controller.tau_vi": (0.005, 0.05, "log")}
ENVELOPE = {"envelope.nut_positions": "150 mm:550 mm:5", "envelope.payloads": "0 kg:60 kg:4"}
DRIVE = {"drive.notch_frequency": (150.0, 600.0), "drive.notch_quality": (0.5, 3.0),
         "drive.notch_depth": (0.0, 0.5), "drive.torque_filter": (2e-4, 1e-3, "log")}
SHOWN = ("loop_phase_margin_deg", "loop_gain_margin_db", "modulus_margin", "bandwidth_rad_s")


def run(design: fd.Design, pop: int, evaluations: int, seed: int, vary: dict = VARY):
    start = time.perf_counter()
    result = run_optimization(design, vary, ["bandwidth_rad_s:max"], pop=pop,
                              evaluations=evaluations, seed=seed)
    return result.best, time.perf_counter() - start


def over_the_envelope(best: fd.Design) -> tuple[dict, dict, bool]:
    enveloped = with_values(best, ENVELOPE)
    worst, where = evaluate_envelope(enveloped)
    passed = bool(hold(enveloped, worst, where).all_passed)
    return {k: worst[k].item() for k in SHOWN}, where["loop_phase_margin_deg"], passed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=3000)
    parser.add_argument("--pop", type=int, default=60)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    base = fd.load_design(fd.example_path("xy_table_lower_axis"))
    rows = {}
    robust = with_values(base, ENVELOPE)
    for name, design, vary in (("nominal", base, VARY), ("robust", robust, VARY),
                               ("robust, tuned drive", robust, {**VARY, **DRIVE})):
        best, seconds = run(design, args.pop, args.evaluations, args.seed, vary)
        if best is None:
            print(f"{name}: no feasible design in {args.evaluations} evaluations")
            continue
        at_point = fd.evaluate(best)  # as optimised: at its point, or its worst case
        values, at, passed = over_the_envelope(best)
        rows[name] = values
        drive = "" if best.drive is None else (
            f", notch {best.drive.notch_frequency:.1f} Hz Q {best.drive.notch_quality:.2f} "
            f"depth {best.drive.notch_depth:.3f}, low-pass tau "
            f"{best.drive.torque_filter * 1e3:.3f} ms")
        print(f"{name} (optimised in {seconds:.1f} s): screw {best.screw.model}, K_p "
              f"{best.controller.kp:.1f} 1/s, K_v {best.controller.kv:.1f} V s/m, tau_vi "
              f"{best.controller.tau_vi * 1e3:.2f} ms{drive}; bandwidth as optimised "
              f"{at_point.bandwidth_rad_s.item():.1f} rad/s")
        print("  over the envelope: " + ", ".join(f"{k} {v:.4g}" for k, v in values.items())
              + f"; least phase margin at x = {at['nut_position_m'] * 1e3:.4g} mm, "
              f"{at['payload_kg']:.3g} kg; requirements over the envelope "
              f"{'pass' if passed else 'FAIL'}")
    if "robust" in rows and "nominal" in rows:
        ratio = rows["robust"]["bandwidth_rad_s"] / rows["nominal"]["bandwidth_rad_s"]
        print(f"worst-case bandwidth robust / nominal: {ratio:.3f}; worst phase margin "
              f"{rows['nominal']['loop_phase_margin_deg']:.1f} -> "
              f"{rows['robust']['loop_phase_margin_deg']:.1f} deg")
    if "robust" in rows and "robust, tuned drive" in rows:
        ratio = rows["robust, tuned drive"]["bandwidth_rad_s"] / rows["robust"]["bandwidth_rad_s"]
        print(f"worst-case bandwidth with the tuned notch and low-pass / without: {ratio:.3f}, "
              f"under the same requirements over the envelope")


if __name__ == "__main__":
    main()
