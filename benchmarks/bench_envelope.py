"""The worst case over an ``[envelope]``: what it costs, and how far a finer grid moves it.

1. Cost. ``--designs`` designs (K_p, K_v, tau_vi and the lead varied, so that no plant is
   shared between them) with an envelope of k points (nut positions x payloads), evaluated
   certified in one batch, against the anchor: the same designs at the same k points as
   k x designs without an envelope (each point a design of its own, ``operation.payload``
   and the K_eq of that point given), in the same run. Target: at most 1.2 x.
2. The grid. On the shipped examples, with the nut over the stroke (centred on the screw)
   and a payload of 0-60 kg, the worst loop phase margin, modulus margin and bandwidth over
   a 5 x 3 grid and over one 4 x finer in each direction (17 x 9 points): how far the worst
   case moves. The values hold at the grid's points only (docs/robust.md).

Run: python benchmarks/bench_envelope.py [--designs 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import feeddrive as fd
from feeddrive.analysis.evaluation import evaluate_envelope
from feeddrive.design import with_values
from feeddrive.design.batch import envelope_points, make_batch, with_envelope
from feeddrive.model.mechanics import derive

EXAMPLES = ("xy_table_lower_axis", "xy_table_upper_axis", "machine")
LOOP = ("loop_phase_margin_deg", "modulus_margin", "bandwidth_rad_s")


def envelope_of(design: fd.Design, positions: int, payloads: int) -> fd.Design:
    """The design with its nut over the stroke, centred on the screw, and 0-60 kg."""
    length = design.screw.length
    stroke = min(design.guides.stroke or 0.8 * length, 0.9 * length)
    lo, hi = (length - stroke) / 2, (length + stroke) / 2
    return with_values(design, {"envelope.nut_positions": f"{lo}:{hi}:{positions}",
                                "envelope.payloads": f"0 kg:60 kg:{payloads}"})


def varied(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"controller.kp": rng.uniform(60, 160, n), "controller.kv": rng.uniform(60, 160, n),
            "controller.tau_vi": rng.uniform(0.01, 0.04, n),
            "screw.lead": rng.choice([0.005, 0.01, 0.016, 0.02], n)}


def as_single_points(design: fd.Design, vary: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The anchor's batch: every (design, point) pair a design of its own, the point's K_eq
    and payload given as values."""
    batch = with_envelope(make_batch(design, vary=vary))
    k_eq = derive(batch.values, batch.reference_diameter).two_mass.equivalent_stiffness
    k_eq = np.broadcast_to(k_eq, batch.shape).ravel()
    _, payload = envelope_points(batch.values)
    out = {k: np.repeat(v, payload.size) for k, v in vary.items()}
    out["measured.equivalent_stiffness"] = k_eq
    out["operation.payload"] = np.tile(payload, len(next(iter(vary.values()))))
    return out


def cost(n: int, seed: int) -> None:
    base = envelope_of(fd.load_design(fd.example_path("xy_table_lower_axis")), 3, 3)
    vary = varied(n, seed)
    single = as_single_points(base, vary)
    bare = fd.load_design(fd.example_path("xy_table_lower_axis"))  # no envelope
    # both compiled (compiled or loaded from numba's cache first, untimed)
    fd.evaluate(base, vary={k: v[:64] for k, v in vary.items()}, engine="numba")
    times = {}
    for name, run in (("envelope", lambda: fd.evaluate(base, vary=vary, engine="numba")),
                      ("single points", lambda: fd.evaluate(bare, vary=single,
                                                            engine="numba"))):
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            ds = run()
            best = min(best, time.perf_counter() - start)
        times[name] = best
        print(f"{name:>14}: {ds.sizes.get('design', 0):,} results from "
              f"{n * 9:,} point evaluations in {best:.3f} s")
    print(f"an envelope of 9 points costs {times['envelope'] / times['single points']:.2f} x "
          f"its 9 single-point evaluations in a batch (target <= 1.2 x)")


def refinement() -> None:
    print("\nworst case over 5 x 3 points, and over 17 x 9 (4 x finer), nut over the stroke, "
          "0-60 kg")
    for name in EXAMPLES:
        design = fd.load_design(fd.example_path(name))
        coarse = fd.evaluate(envelope_of(design, 5, 3))
        fine = fd.evaluate(envelope_of(design, 17, 9))
        nominal = fd.evaluate(design)
        cells = []
        for key in LOOP:
            c, f = coarse[key].item(), fine[key].item()
            cells.append(f"{key} {nominal[key].item():.5g} nominal, {c:.5g} -> {f:.5g} "
                         f"(moved {f - c:+.2g})")
        certified = bool(coarse.certified) and bool(fine.certified)
        _, where = evaluate_envelope(envelope_of(design, 17, 9))
        at = where["loop_phase_margin_deg"]
        print(f"{name}: " + "; ".join(cells) + f"; certified {certified}; the least phase "
              f"margin at x = {at['nut_position_m'] * 1e3:.4g} mm, {at['payload_kg']:.3g} kg "
              f"(screw {design.screw.length * 1e3:.4g} mm, {design.screw.mounting})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    cost(args.designs, args.seed)
    refinement()


if __name__ == "__main__":
    main()
