"""Identification accuracy around the resonance: feeddrive's fit against sippy-unipi's ARMAX.

Synthetic data: the virtual experiment on the bundled lower-axis example (biased PRBS pair,
Coulomb friction at the table and the motor, 30 dB SNR on the velocity). Both methods get the
same data: feeddrive its two records, SIPPY the two bias-free records joined (Fig. 15) with
ARMAX orders na = nb = nc = 3 and one sample of delay. Printed: each method's magnitude error
against the true plant within +-10 % of the resonance (max and mean |dB|, and the error of the
identified natural frequency) and its wall time.

sippy-unipi is installed only for this benchmark: pip install sippy-unipi
Run: python benchmarks/bench_identify.py [--axis lower|upper]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.identify import excitation, experiment, fit, physical_model, zoh_response

ROOT = Path(__file__).resolve().parents[1] / "src/feeddrive/examples"


def errors(model: np.ndarray, true: np.ndarray) -> tuple[float, float]:
    db = np.abs(20 * np.log10(np.abs(model / true)))
    return float(db.max()), float(db.mean())


def peak(freq: np.ndarray, h: np.ndarray) -> float:
    return float(freq[np.argmax(np.abs(h))])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--axis", choices=["lower", "upper"], default="lower")
    args = parser.parse_args()
    import sippy_unipi

    design = with_values(fd.load_design(ROOT / f"xy_table_{args.axis}_axis.toml"),
                         {"friction.table_coulomb": 30.0, "friction.motor_coulomb": 0.02})
    t = design.controller.sampling_period
    ex = excitation(design)
    data = experiment(design, ex.command_v, ex.record, snr_db=30.0, seed=1)
    num, den = physical_model(design)
    poles = np.roots(den)
    wn = abs(poles[np.argmax(np.abs(poles.imag))])
    omega = np.linspace(0.9 * wn, 1.1 * wn, 4001)
    theta = omega * t
    true = zoh_response(num, den, t, theta)

    t0 = time.perf_counter()
    ours = fit(data, t)
    ours_time = time.perf_counter() - t0
    ours_h = ours.response(theta)

    joined_u, joined_y = [], []
    for r in (1, 2):
        sel = data["record"] == r
        joined_u.append(data["command_v"][sel] - data["command_v"][sel].mean())
        joined_y.append(data["velocity_m_s"][sel] - data["velocity_m_s"][sel].mean())
    t0 = time.perf_counter()
    model = sippy_unipi.system_identification(np.concatenate(joined_y), np.concatenate(joined_u),
                                              "ARMAX", ARMAX_orders=[3, 3, 3, 1], tsample=t)
    sippy_time = time.perf_counter() - t0
    z = np.exp(1j * theta)
    sippy_h = (np.polyval(np.ravel(model.NUMERATOR), z)
               / np.polyval(np.ravel(model.DENOMINATOR), z))

    print(f"axis {args.axis}: resonance {wn:.1f} rad/s, records of {ex.info['record_s']:.1f} s, "
          f"T_s = {t * 1e3:g} ms, 30 dB SNR, Coulomb friction on")
    for name, h, wall in (("feeddrive", ours_h, ours_time), ("sippy ARMAX", sippy_h, sippy_time)):
        worst, mean = errors(h, true)
        w_err = (peak(omega, h) - peak(omega, true)) / peak(omega, true)
        print(f"{name:12s}: |dB error| within +-10 % of the resonance max {worst:7.2f} dB, "
              f"mean {mean:6.2f} dB; peak frequency error {w_err:+.3%}; wall {wall:.2f} s")


if __name__ == "__main__":
    main()
