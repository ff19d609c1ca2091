"""The explorer's circular test, run on demand (docs/explore.md): the explored design as the
x axis, and as the y axis too unless a y design is given, with the friction the page sets;
drawn as the polar error chart of ``feeddrive simulate circle``."""

from __future__ import annotations

from collections.abc import Callable

import panel as pn
import xarray as xr
from matplotlib.figure import Figure

from ..design.files import with_values
from ..design.schema import Design
from ..errors import FeeddriveError
from ..plot.polar import polar_error
from ..timedomain.circle import circular_tests
from .state import FRICTION

__all__ = ["CirclePanel", "circle_of"]


def circle_of(design: Design, y_design: Design | None, direction: str) -> xr.Dataset:
    """The circular test of ``design`` (x) against ``y_design`` (y; the design itself when
    None), both with ``design``'s friction, at the design's radius and feed."""
    friction = {key: design.get(key) for key, _ in FRICTION}
    y = design if y_design is None else with_values(y_design, friction)
    return circular_tests([(design, y)], direction=direction)


def _summary(ds: xr.Dataset) -> str:
    one = ds.isel(pair=0)
    if not bool(one.stable):
        return "**UNSTABLE**: no steady pass to measure"
    parts = [f"G {one.circular_deviation_m.item() * 1e6:.3g} um",
             f"mean radius error {one.mean_radius_error_m.item() * 1e6:.3g} um"]
    if ds.sizes["direction"] > 1:
        parts.append(f"H {one.hysteresis_m.item() * 1e6:.3g} um")
    return "**Circular test:** " + ", ".join(parts)


class CirclePanel:
    """The run button, its direction, the polar chart and its one-line summary.

    ``design`` returns the explored design; ``say`` shows a message in the page."""

    def __init__(self, design: Callable[[], Design], y_design: Design | None,
                 say: Callable[[str], None]):
        self._design, self._y, self._say = design, y_design, say
        self.direction = pn.widgets.Select(label="direction", options=["ccw", "cw", "both"],
                                           value="both")
        self.button = pn.widgets.Button(label="Run the circular test")
        self.button.on_click(lambda _: self.run())
        self.summary = pn.pane.Markdown("The circular test runs on demand (a fraction of a "
                                        "second); the friction is set on the left.")
        self.chart = pn.pane.Matplotlib(Figure(), dpi=80, width=480, height=500)
        self.result: xr.Dataset | None = None
        axis = "the y axis: " + (y_design.name or "the given design") if y_design else (
            "both axes: the explored design")
        self.layout = pn.Row(pn.Column(self.direction, self.button, pn.pane.Markdown(axis),
                                       self.summary, width=300), self.chart)

    def run(self) -> xr.Dataset | None:
        """Simulate the test of the current design and draw it; None when refused."""
        try:
            ds = circle_of(self._design(), self._y, self.direction.value)
        except FeeddriveError as exc:
            self._say(f"the circular test cannot run: {exc}")
            return None
        fig = Figure(figsize=(5.5, 5.8))
        fig.subplots_adjust(top=0.82)
        polar_error(ds, ax=fig.add_subplot(projection="polar"))
        self.chart.object = fig
        self.summary.object = _summary(ds)
        self.result = ds
        return ds

    def design_changed(self) -> None:
        """A shown test belongs to the design before the change: say so."""
        if self.result is not None:
            self.summary.object = ("The design has changed since the test shown: run it "
                                   "again.")
            self.result = None
