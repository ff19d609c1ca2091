"""The specifications of the paper's figures for the bundled examples (docs/paper.md).

Figs. 7-13 are parametric studies: one metric over two varied keys, other keys fixed.
Figs. 17-18 are circular tests at R = 25 mm and 3000 mm/min over K_p = 100, 170, 200, 250, with
friction. This module only says what each figure is; the CLI (``feeddrive figures``) runs the
sweeps and simulations and writes the files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..design.files import with_values
from ..design.schema import Design

__all__ = ["CIRCLE_FIGURES", "CIRCLE_FRICTION", "CIRCLE_GAINS", "FIGURES", "CircleFigure",
           "SurfaceFigure"]


@dataclass(frozen=True)
class SurfaceFigure:
    """One of Figs. 7-13: ``metric`` over ``x`` and ``y`` (dotted key, values), ``fixed`` keys
    set first."""

    name: str
    metric: str
    x: tuple[str, np.ndarray]
    y: tuple[str, np.ndarray]
    title: str
    fixed: dict[str, float] = field(default_factory=dict)

    def base(self, design: Design) -> Design:
        """The design the sweep starts from."""
        return with_values(design, self.fixed) if self.fixed else design

    @property
    def grid(self) -> dict[str, np.ndarray]:
        """The sweep grid, y first (the rows of the surface)."""
        return {self.y[0]: self.y[1], self.x[0]: self.x[1]}


_D = ("screw.diameter", np.linspace(0.012, 0.05, 31))
_L = ("screw.lead", np.linspace(0.004, 0.03, 27))
_KP = ("controller.kp", np.linspace(10, 300, 30))
_KV = ("controller.kv", np.linspace(10, 300, 30))

#: the paper's Figs. 7-13 for the lower-axis example
FIGURES: tuple[SurfaceFigure, ...] = (
    SurfaceFigure("fig07", "contour_error_ratio", _D, _L, "Fig. 7: E_r over D_bs and l"),
    SurfaceFigure("fig08", "contour_error_ratio", _KP, _KV, "Fig. 8: E_r over K_p and K_v"),
    SurfaceFigure("fig09", "contour_error_ratio", _D, _KP, "Fig. 9: E_r over D_bs and K_p"),
    SurfaceFigure("fig10", "gain_margin_db", _KP, _KV, "Fig. 10: A_m over K_p and K_v"),
    SurfaceFigure("fig11a", "gain_margin_db", _L, _D, "Fig. 11a: A_m, low K_i = 0.1",
                  {"controller.ki": 0.1}),
    SurfaceFigure("fig11b", "gain_margin_db", _L, _D, "Fig. 11b: A_m, high K_i = 3",
                  {"controller.ki": 3.0}),
    SurfaceFigure("fig12", "bandwidth_rad_s", _D, _KP, "Fig. 12: omega_B over D_bs and K_p"),
    SurfaceFigure("fig13a", "bandwidth_rad_s", _L, _D, "Fig. 13a: omega_B, low K_v = 40 V s/m",
                  {"controller.kv": 40.0}),
    SurfaceFigure("fig13b", "bandwidth_rad_s", _L, _D,
                  "Fig. 13b: omega_B, high K_v = 200 V s/m", {"controller.kv": 200.0}),
)

#: K_p of the paper's circular tests (Section 5.2)
CIRCLE_GAINS = (100.0, 170.0, 200.0, 250.0)
#: friction used for the Figs. 17-18 analogue (the paper gives none): a few percent of the
#: axis's rated force, enough to show the quadrant glitches
CIRCLE_FRICTION = {"friction.table_coulomb": 30.0, "friction.table_static": 40.0,
                   "friction.motor_coulomb": 0.02}


@dataclass(frozen=True)
class CircleFigure:
    """One of Figs. 17-18: circular tests of one axis design (as both axes) over K_p."""

    name: str
    label: str
    example: str  # the bundled design file it is drawn for

    def variants(self, design: Design) -> list[Design]:
        """One design per K_p of :data:`CIRCLE_GAINS`, R = 25 mm at 3000 mm/min, friction on."""
        return [with_values(design, {**CIRCLE_FRICTION, "controller.kp": kp,
                                     "operation.circle_radius": 0.025, "operation.feed": 0.05})
                for kp in CIRCLE_GAINS]

    @property
    def panel_labels(self) -> list[str]:
        return [f"K_p = {kp:g} 1/s" for kp in CIRCLE_GAINS]

    @property
    def title(self) -> str:
        return f"{self.label}: circular test R = 25 mm, 3000 mm/min, with friction"


CIRCLE_FIGURES: tuple[CircleFigure, ...] = (
    CircleFigure("fig17", "80 kg axis", "xy_table_lower_axis.toml"),
    CircleFigure("fig18", "25 kg axis", "xy_table_upper_axis.toml"),
)
