"""Regenerates docs/figures/envelope_lower_axis.png (docs/robust.md): the lower axis' loop
phase margin over its nut travel (150-550 mm of the 700 mm fixed-fixed screw) and 0-60 kg."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import feeddrive as fd  # noqa: E402
from feeddrive.design import with_values  # noqa: E402
from feeddrive.plot import envelope_map  # noqa: E402

nominal = fd.load_design(fd.example_path("xy_table_lower_axis"))
design = with_values(nominal, {"envelope.nut_positions": "150 mm:550 mm:17",
                      "envelope.payloads": "0 kg:60 kg:7"})
points = fd.evaluate(design, envelope="points")
fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
envelope_map(points, "loop_phase_margin_deg", axes[0])
envelope_map(points, "modulus_margin", axes[1])
at_point = fd.evaluate(nominal)
fig.suptitle(f"{design.name} over its travel and payload: Part I's point gives "
             f"{at_point.loop_phase_margin_deg.item():.1f} deg, "
             f"{at_point.modulus_margin.item():.3f}")
fig.savefig(Path(__file__).with_name("envelope_lower_axis.png"), dpi=110)
