"""What sizing on the closed loop costs (operation.sizing_source = "closed_loop"), against
sizing on the profile (the anchor), measured in the same run.

For one design (as ``check`` runs it) and for a batch of ``--designs`` designs (K_p varied, so
each has its own loop), both bundled examples with a cycle: ``fd.evaluate`` with each source
(the kernel warmed first), the median of ``--repeat`` runs. Printed: the seconds, the ratio
closed loop / profile, and the peak torque each source gives for the single design.

Run: python benchmarks/bench_closed_loop_sizing.py [--designs 100] [--repeat 5]
"""

from __future__ import annotations

import os

os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import argparse
import statistics
import time

import numpy as np

import feeddrive as fd
from feeddrive.design import with_values

EXAMPLES = ("xy_table_lower_axis", "vertical_axis_belt")


def timed(design, vary, repeat: int) -> tuple[float, object]:
    runs, ds = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        ds = fd.evaluate(design, vary=vary)
        runs.append(time.perf_counter() - start)
    return statistics.median(runs), ds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    for name in EXAMPLES:
        profile = fd.load_design(fd.example_path(name))
        closed = with_values(profile, {"operation.sizing_source": "closed_loop"})
        cycle = float(fd.evaluate(profile).cycle_time_s.item())
        vary = {"controller.kp": np.linspace(40.0, 120.0, args.designs)}
        fd.evaluate(profile, vary=vary)  # compile / load the kernel
        for label, batch in (("1 design", None), (f"{args.designs} designs", vary)):
            t_p, ds_p = timed(profile, batch, args.repeat)
            t_c, ds_c = timed(closed, batch, args.repeat)
            line = (f"{name}, {label} ({cycle:.2f} s cycle at T_s "
                    f"{profile.controller.sampling_period * 1e3:g} ms): profile {t_p:.3f} s, "
                    f"closed loop {t_c:.3f} s, closed loop / profile {t_c / t_p:.1f}x")
            if batch is None:
                line += (f"; peak torque {ds_p.peak_torque_nm.item():.4g} N m on the profile, "
                         f"{ds_c.peak_torque_nm.item():.4g} N m on the closed loop")
            print(line)


if __name__ == "__main__":
    main()
