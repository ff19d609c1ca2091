"""The explorer's live figures as Bokeh plots that are built once per page and then only sent
new data: the Bode plots of G_m, L and G_c with the margins marked, the Nyquist plot of L with
the modulus-margin circle, the design map and an optimisation front (docs/explore.md).

What is drawn comes from the same pure functions as the matplotlib figures of ``feeddrive
demo`` (:func:`feeddrive.plot.bode.bode_lines`, :func:`~feeddrive.plot.bode.margin_marks`), so
the page and the report never disagree. Frequencies are shown in Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr
from bokeh.events import Tap
from bokeh.layouts import gridplot
from bokeh.models import ColorBar, ColumnDataSource, LinearColorMapper, Span
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

from ..plot.bode import bode_lines, margin_marks, odd_180
from ..plot.surface import reads_in_log
from .state import Slider

__all__ = ["BodeView", "FrontView", "MapView", "NyquistView", "bode_view", "front_view", "map_view",
           "nyquist_view"]

_HZ = 1 / (2 * math.pi)
_TITLES = {"Gm": "G_m(s): V_s -> v_t [m/(V s)]", "L": "L(z): loop at the plant input",
           "Gc": "G_c(z): table position / command"}
_RED, _GREEN, _UNSTABLE = "#d62728", "#2ca02c", "#fff0f0"
_SPAN = 2.5  # Nyquist view: the square of this half-width around -1/2


def _lines(xs: list, ys: list) -> dict[str, list]:
    return {"xs": xs, "ys": ys}


@dataclass
class BodeView:
    """The 2 x 3 Bode grid (magnitudes on top) and the sources and marks it is redrawn by."""

    layout: object
    curves: dict[str, ColumnDataSource]   # "Gm", "L", "Gc": f_hz, mag_db, phase_deg
    guides: ColumnDataSource               # the odd multiples of -180 deg on L's phase
    gain_mark: ColumnDataSource            # GM and PM segments
    phase_mark: ColumnDataSource
    spans: dict[str, Span]                 # "nyquist*", "main_crossover", "bandwidth"
    l_panels: tuple                        # the two panels of L (turned red when unstable)

    def update(self, responses: xr.Dataset, metrics: xr.Dataset) -> None:
        """Send the new design's curves and marks (no figure is rebuilt)."""
        f = responses.omega.values * _HZ
        lines = bode_lines(responses)
        for key, (mag, phase) in lines.items():
            self.curves[key].data = {"f_hz": f, "mag_db": mag, "phase_deg": phase}
        ends = [f[0], f[-1]]
        self.guides.data = _lines([ends] * len(odd := odd_180(lines["L"][1])),
                                  [[p, p] for p in odd])
        marks = margin_marks(responses, metrics)
        self.gain_mark.data = _segment(marks.gain, lambda m: [m[2], 0.0])
        self.phase_mark.data = _segment(marks.phase, lambda m: [m[2], m[2] - m[0]])
        for name in ("nyquist_gm", "nyquist_l", "nyquist_gc"):
            self.spans[name].location = f[-1]
        for name, w in (("main_crossover", marks.main_crossover),
                        ("bandwidth", marks.bandwidth)):
            self.spans[name].visible = bool(np.isfinite(w))
            self.spans[name].location = float(w * _HZ) if np.isfinite(w) else f[-1]
        unstable = marks.stable is False
        for panel in self.l_panels:
            panel.background_fill_color = _UNSTABLE if unstable else "white"
        self.l_panels[0].title.text = ("L(z): UNSTABLE closed loop" if unstable
                                       else _TITLES["L"])


def _segment(mark, ends) -> dict[str, list]:
    """A vertical margin segment at the mark's frequency, or none."""
    if mark is None:
        return {"f_hz": [], "y": []}
    return {"f_hz": [mark[1] * _HZ] * 2, "y": ends(mark)}


def _panel(title: str, y_label: str, x_range=None, x_label: str = ""):
    kwargs = {"x_range": x_range} if x_range is not None else {}
    p = figure(x_axis_type="log", height=230, sizing_mode="stretch_width", title=title,
               tools="pan,wheel_zoom,box_zoom,reset,save", toolbar_location="right",
               **kwargs)
    p.yaxis.axis_label = y_label
    p.xaxis.axis_label = x_label
    p.title.text_font_size = "10pt"
    return p


def bode_view() -> BodeView:
    """An empty Bode grid; :meth:`BodeView.update` draws a design into it."""
    curves, spans, top, bottom = {}, {}, [], []
    guides = ColumnDataSource(_lines([], []))
    gain_mark = ColumnDataSource({"f_hz": [], "y": []}, name="gain_margin_mark")
    phase_mark = ColumnDataSource({"f_hz": [], "y": []}, name="phase_margin_mark")
    for key, short in (("Gm", "gm"), ("L", "l"), ("Gc", "gc")):
        curves[key] = source = ColumnDataSource({"f_hz": [], "mag_db": [], "phase_deg": []})
        mag = _panel(_TITLES[key], "magnitude [dB]")
        phase = _panel("", "phase [deg]", mag.x_range, "frequency [Hz]")
        mag.line("f_hz", "mag_db", source=source, line_width=1.5)
        phase.line("f_hz", "phase_deg", source=source, line_width=1.5)
        spans[f"nyquist_{short}"] = Span(location=1.0, dimension="height", line_color="gray",
                                         line_dash="dashdot", line_width=1)
        for p in (mag, phase):
            p.add_layout(spans[f"nyquist_{short}"])
        top.append(mag)
        bottom.append(phase)
    top[1].add_layout(Span(location=0.0, dimension="width", line_color="black", line_width=1))
    top[2].add_layout(Span(location=-3.01, dimension="width", line_color="black",
                           line_dash="dashed", line_width=1))
    bottom[1].multi_line("xs", "ys", source=guides, line_color="black", line_width=1)
    top[1].line("f_hz", "y", source=gain_mark, line_color=_RED, line_width=2.5,
                legend_label="gain margin")
    bottom[1].line("f_hz", "y", source=phase_mark, line_color=_RED, line_width=2.5,
                   legend_label="phase margin")
    for col, name in ((1, "main_crossover"), (2, "bandwidth")):
        spans[name] = Span(location=1.0, dimension="height", line_color=_GREEN,
                           line_dash="dotted", line_width=1.5)
        top[col].add_layout(spans[name])
    for p in (top[1], bottom[1]):
        p.legend.location = "bottom_left"
        p.legend.label_text_font_size = "8pt"
    layout = gridplot([top, bottom], sizing_mode="stretch_width", merge_tools=True)
    return BodeView(layout, curves, guides, gain_mark, phase_mark, spans, (top[1], bottom[1]))


@dataclass
class NyquistView:
    """The Nyquist plot of L and the sources it is redrawn by."""

    figure: object
    curve: ColumnDataSource   # re, im (and the mirror's -im)
    ring: ColumnDataSource    # the modulus-margin circle about -1

    def update(self, responses: xr.Dataset, metrics: xr.Dataset) -> None:
        h = responses["L"].values
        self.curve.data = {"re": h.real, "im": h.imag, "mirror": -h.imag}
        mm = float(np.asarray(metrics["modulus_margin"]).reshape(-1)[0])
        ring = -1.0 + (mm if np.isfinite(mm) else 0.0) * _CIRCLE
        self.ring.data = {"re": ring.real, "im": ring.imag}
        stable = bool(np.asarray(metrics["stable"]).reshape(-1)[0])
        self.figure.title.text = ("Nyquist plot of L" if stable else
                                  "Nyquist plot of L: UNSTABLE closed loop")
        self.figure.background_fill_color = "white" if stable else _UNSTABLE


_CIRCLE = np.exp(1j * np.linspace(0, 2 * np.pi, 181))


def nyquist_view() -> NyquistView:
    """An empty Nyquist plot (the unit circle and -1 drawn); :meth:`NyquistView.update` draws
    a design's L and modulus-margin circle."""
    p = figure(width=420, height=420, match_aspect=True, title="Nyquist plot of L",
               x_range=(-0.5 - _SPAN, -0.5 + _SPAN), y_range=(-_SPAN, _SPAN),
               tools="pan,wheel_zoom,box_zoom,reset,save")
    curve = ColumnDataSource({"re": [], "im": [], "mirror": []})
    ring = ColumnDataSource({"re": [], "im": []})
    p.line("re", "im", source=curve, line_width=1.5, legend_label="L, 0 < omega <= pi/T")
    p.line("re", "mirror", source=curve, line_dash="dashed", line_width=1)
    p.line(_CIRCLE.real, _CIRCLE.imag, line_color="gray", legend_label="unit circle")
    p.line("re", "im", source=ring, line_color=_RED, line_width=1.5,
           legend_label="modulus margin")
    p.scatter([-1.0], [0.0], marker="x", size=12, line_width=2, color="black")
    p.add_layout(Span(location=0.0, dimension="width", line_color="black", line_width=0.5))
    p.add_layout(Span(location=0.0, dimension="height", line_color="black", line_width=0.5))
    p.xaxis.axis_label, p.yaxis.axis_label = "Re L", "Im L"
    p.legend.location = "top_right"
    p.legend.label_text_font_size = "8pt"
    return NyquistView(p, curve, ring)


def _edges(values: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges about grid values: midpoints (geometric on a log axis), the ends half a
    step out."""
    v = np.log(values) if log else np.asarray(values, dtype=float)
    step = np.diff(v)
    edges = np.r_[v[0] - step[0] / 2, v[:-1] + step / 2, v[-1] + step[-1] / 2]
    return np.exp(edges) if log else edges


@dataclass
class MapView:
    """The design map of one pair of variables: cells coloured by the metric, the infeasible
    ones hatched, the current design starred. Built per pair (a log axis is fixed at build);
    :meth:`update` sends a new map."""

    figure: object
    x: Slider
    y: Slider
    cells: ColumnDataSource
    infeasible: ColumnDataSource
    current: ColumnDataSource
    mapper: LinearColorMapper
    bar: ColorBar
    grid: tuple[np.ndarray, np.ndarray] = (np.empty(0), np.empty(0))  # SI values of x, y

    def update(self, m: xr.Dataset) -> None:
        xs, ys = m[self.x.key].values, m[self.y.key].values
        self.grid = (xs, ys)
        xe = _edges(xs / self.x.factor, self.x.log)
        ye = _edges(ys / self.y.factor, self.y.log)
        j, i = np.meshgrid(np.arange(ys.size), np.arange(xs.size), indexing="ij")
        value = m["value"].values
        log = reads_in_log(value, m.attrs["units"])
        shade = np.where(np.isfinite(value), value, np.nan)
        shade = np.log10(shade) if log else shade
        cells = {"left": xe[i].ravel(), "right": xe[i + 1].ravel(), "bottom": ye[j].ravel(),
                 "top": ye[j + 1].ravel(), "shade": shade.ravel(), "value": value.ravel()}
        self.cells.data = cells
        bad = ~m["feasible"].values.ravel()
        self.infeasible.data = {k: np.asarray(v)[bad] for k, v in cells.items()}
        finite = shade[np.isfinite(shade)]
        lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
        self.mapper.low, self.mapper.high = float(lo), float(hi if hi > lo else lo + 1)
        unit = f" [{m.attrs['units']}]" if m.attrs["units"] not in ("", "1") else ""
        self.bar.title = f"{'log10 ' if log else ''}{m.attrs['metric']}{unit}"
        self.current.data = {"x": [m.attrs["x_value"] / self.x.factor],
                             "y": [m.attrs["y_value"] / self.y.factor]}
        self.figure.title.text = f"{m.attrs['long_name']} around the design (star)"

    def pick(self, x_shown: float, y_shown: float) -> dict[str, float]:
        """The grid point [SI] nearest a click at (x, y) in the shown units."""
        return {s.key: float(values[np.argmin(np.abs(_scale(values / s.factor, s.log)
                                                       - _scale(shown, s.log)))])
                for s, values, shown in ((self.x, self.grid[0], x_shown),
                                         (self.y, self.grid[1], y_shown))}


def _scale(v, log: bool):
    return np.log(np.maximum(v, 1e-300)) if log else v


def map_view(x: Slider, y: Slider, on_pick) -> MapView:
    """An empty map of ``y`` over ``x``; a click calls ``on_pick({key: SI value})`` with the
    nearest grid point."""
    p = figure(width=560, height=420, x_axis_type="log" if x.log else "linear",
               y_axis_type="log" if y.log else "linear", tools="tap,hover,reset,save",
               tooltips=[("value", "@value{0.0000g}")], title="design map")
    p.title.text_font_size = "9pt"
    p.xaxis.axis_label = f"{x.label} [{x.unit}]" if x.unit else x.label
    p.yaxis.axis_label = f"{y.label} [{y.unit}]" if y.unit else y.label
    columns = {k: [] for k in ("left", "right", "bottom", "top", "shade", "value")}
    cells, infeasible = ColumnDataSource(dict(columns)), ColumnDataSource(dict(columns))
    current = ColumnDataSource({"x": [], "y": []})
    mapper = LinearColorMapper(palette=Viridis256, nan_color="#dddddd")
    p.quad(left="left", right="right", bottom="bottom", top="top", source=cells,
           fill_color={"field": "shade", "transform": mapper}, line_color=None,
           nonselection_fill_alpha=1.0)  # a click moves the design; it selects nothing
    p.quad(left="left", right="right", bottom="bottom", top="top", source=infeasible,
           fill_color="white", fill_alpha=0.35, line_color=None, hatch_pattern="/",
           hatch_color="black", hatch_alpha=0.45, hatch_scale=8,
           nonselection_fill_alpha=0.35, nonselection_hatch_alpha=0.45)
    p.scatter("x", "y", source=current, marker="star", size=18, fill_color="#ff7f0e",
              line_color="black")
    bar = ColorBar(color_mapper=mapper, title="", label_standoff=6)
    p.add_layout(bar, "right")
    view = MapView(p, x, y, cells, infeasible, current, mapper, bar)
    p.on_event(Tap, lambda event: on_pick(view.pick(event.x, event.y)))
    return view


@dataclass
class FrontView:
    """An optimisation front's designs over its first two objectives (one objective: over
    the design index), the compromise starred; a click picks a design."""

    figure: object
    source: ColumnDataSource  # x, y, design


def front_view(front: xr.Dataset, objectives: list[str], on_pick) -> FrontView:
    """The front's scatter; selecting a point calls ``on_pick(design index)``."""
    n = front.sizes["design"]
    first = front[objectives[0]].values
    xs, x_name = (first, objectives[0]) if len(objectives) > 1 else (np.arange(n), "design")
    ys, y_name = (front[objectives[1]].values, objectives[1]) if len(objectives) > 1 else (
        first, objectives[0])
    source = ColumnDataSource({"x": xs, "y": ys, "design": np.arange(n)})
    p = figure(width=480, height=380, tools="tap,hover,reset,save",
               tooltips=[("design", "@design"), (x_name, "@x{0.0000g}"),
                         (y_name, "@y{0.0000g}")],
               title=f"front ({n} designs): click one to explore it")
    p.title.text_font_size = "9pt"
    p.scatter("x", "y", source=source, size=9, fill_color="#1f77b4", line_color="black",
              selection_fill_color="#ff7f0e", nonselection_fill_alpha=0.5)
    if "compromise" in front and front.compromise.values.any():
        i = int(np.argmax(front.compromise.values))
        p.scatter([xs[i]], [ys[i]], marker="star", size=20, fill_alpha=0, line_color="#d62728",
                  line_width=2, legend_label="compromise")
        p.legend.location = "top_right"
        p.legend.label_text_font_size = "8pt"
    p.xaxis.axis_label = _metric_label(front, x_name)
    p.yaxis.axis_label = _metric_label(front, y_name)
    source.selected.on_change("indices", lambda _attr, _old, new: new and on_pick(int(new[0])))
    return FrontView(p, source)


def _metric_label(ds: xr.Dataset, name: str) -> str:
    units = ds[name].attrs.get("units", "") if name in ds else ""
    return f"{name} [{units}]" if units not in ("", "1") else name
