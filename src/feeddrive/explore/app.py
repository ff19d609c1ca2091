"""The explorer page (Panel): sliders and selectors for the design, and the views that follow
every change -- the margins, the Bode plots of G_m, L and G_c with the margins marked, the
Nyquist plot of L with the modulus-margin circle, and the check table (docs/explore.md).

A slider acts when it is released (``value_throttled``), so a drag stays smooth; each change
is evaluated once (:func:`feeddrive.explore.state.snapshot`) and every view drawn from that.
The design lives in the page's URL query, so a link opens the explorer at a design.
"""

from __future__ import annotations

import html
import tempfile
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

import numpy as np
import panel as pn
import param
import xarray as xr

from ..analysis.metric_table import METRICS
from ..design.files import load_design
from ..design.schema import Design
from ..errors import FeeddriveError
from .circle import CirclePanel
from .state import (
    CHOICES,
    FRICTION,
    SLIDERS,
    WORST_POINT,
    Session,
    Slider,
    Snapshot,
    choices_of,
    design_map,
    drive_sliders,
    envelope_points,
    from_query,
    front_objectives,
    front_values,
    load_front,
    slider_of,
    snapshot,
)
from .views import bode_view, front_view, map_view, nyquist_view

#: the design map's first view: the paper's point, the screw against the loop gain
MAP_DEFAULT = ("screw.diameter", "controller.kp", "loop_phase_margin_deg")

__all__ = ["MAP_DEFAULT", "Explorer", "serve"]


def _options(slider: Slider, current: float) -> dict[str, float]:
    """The slider's stops as ``{label: SI value}``, the current value among them."""
    shown = np.unique(np.r_[slider.values(), current / slider.factor])
    unit = f" {slider.unit}" if slider.unit else ""
    return {f"{v:.4g}{unit}": float(v * slider.factor) for v in shown}


def _check_html(check: dict) -> str:
    """The check table: requirement, bound, value, slack, verdict in colour."""
    if "error" in check:
        return f"<p style='color:#b00'>{html.escape(check['error'])}</p>"
    rows = []
    for row in check["requirements"]:
        colour = "#1a7f37" if row["pass"] else "#cf222e"
        verdict = "pass" if row["pass"] else "fail"
        value = "n/a" if row["value"] is None else f"{row['value']:.4g}"
        slack = "n/a" if row["slack"] is None else f"{row['slack']:.3g}"
        rows.append(f"<tr><td>{html.escape(row['metric'])}</td><td>{html.escape(row['bound'])}"
                    f"</td><td>{value}</td><td>{slack}</td><td>{html.escape(row['units'])}</td>"
                    f"<td style='color:{colour};font-weight:bold'>{verdict}</td></tr>")
    head = ("<tr><th>requirement</th><th>bound</th><th>value</th><th>slack</th><th>unit</th>"
            "<th></th></tr>")
    verdict = "all pass" if check["pass"] else "FAIL"
    return (f"<b>Requirements: {verdict}</b><table class='check'>{head}{''.join(rows)}"
            "</table>")


class Explorer:
    """One page: its session, widgets (by design key) and views.

    ``design`` is the starting design and ``query`` the URL's (``{"controller.kp": "170"}``);
    ``y_design`` the y axis of the circular test (the explored design itself when None);
    ``front`` an optimisation front (:func:`~feeddrive.explore.state.load_front`) to pick
    designs from. ``layout`` is the Panel object to show or serve.
    """

    def __init__(self, design: Design, query: dict[str, str] | None = None, *,
                 y_design: Design | None = None, front: xr.Dataset | None = None):
        self.alert = pn.pane.Alert("", alert_type="danger", visible=False)
        try:
            self.session = from_query(design, query or {})
        except FeeddriveError as exc:
            self.session = Session(design)
            self._say(f"the link's design was refused: {exc}")
        self.widgets: dict[str, Any] = {}
        self._quiet = False
        self.snapshot: Snapshot | None = None
        self.front: xr.Dataset | None = None
        self.point = None  # the envelope's point shown (None: the worst case)
        self._build_widgets()
        self._build_map()
        self.circle = CirclePanel(lambda: self.session.design(), y_design, self._say)
        self.layout = pn.Row(self._controls(), self._views(), sizing_mode="stretch_width")
        if front is not None:
            self.show_front(front)
        self.refresh()

    def _controls(self) -> pn.Column:
        """The left column: the design's widgets, any key, undo, save and open."""
        self.any_key = pn.widgets.TextInput(label="set any key", placeholder="key = value, "
                                            "e.g. guides.stroke = 600 mm")
        self.any_key.param.watch(lambda event: self._set_any(event.new), "value")
        self.undo_button = pn.widgets.Button(label="Undo")
        self.undo_button.on_click(lambda _: self.undo())
        self.download = pn.widgets.FileDownload(callback=self._toml_file, filename="design.toml",
                                                label="Save design.toml")
        self.upload = pn.widgets.FileInput(accept=".toml,.nc", multiple=False)
        self.upload.param.watch(lambda _: self.open_file(self.upload.filename,
                                                         self.upload.value), "value")
        return pn.Column(*self.widgets.values(), self.any_key, self.undo_button, self.download,
                         pn.pane.Markdown("Open a design file (.toml) or a front (.nc):"),
                         self.upload, width=320)

    def _views(self) -> pn.Column:
        """The right column: margins, Bode, Nyquist, check table, and the tabs."""
        self.margins = pn.pane.Markdown("", styles={"font-size": "1.1em"})
        self.check = pn.pane.HTML("")
        self.bode, self.nyquist = bode_view(), nyquist_view()
        self.tabs = pn.Tabs(
            ("Design map", pn.Row(pn.Column(*self.map_choice.values(), pn.pane.Markdown(
                "Hatched: a requirement of the file fails there. A click on a cell moves the "
                "design to it (Undo steps back)."), width=260), self.map_pane)),
            ("Circular test", self.circle.layout), dynamic=False)
        return pn.Column(self.alert, self.margins,
                         pn.pane.Bokeh(self.bode.layout, sizing_mode="stretch_width"),
                         pn.Row(pn.pane.Bokeh(self.nyquist.figure), self.check), self.tabs,
                         sizing_mode="stretch_width")

    def show_front(self, front: xr.Dataset) -> None:
        """Show an optimisation front in its tab (replacing one shown before)."""
        self.front = front
        self.front_view = front_view(front, front_objectives(front), self.pick_front)
        pane = pn.pane.Bokeh(self.front_view.figure)
        if len(self.tabs) > 2:  # the map, the circle, and a front shown before
            self.tabs[2] = ("Front", pane)
        else:
            self.tabs.append(("Front", pane))

    def _build_widgets(self) -> None:
        design = self.session.design()
        for s in SLIDERS:
            current = float(design.get(s.key))
            options = _options(s, current)
            label = next(k for k, v in options.items() if v == current)
            w = pn.widgets.DiscreteSlider(label=f"{s.label} ({s.key})", options=options,
                                          value=options[label])
            w.param.watch(self._watcher(s.key), "value_throttled")
            self.widgets[s.key] = w
        for key in ("motor.model", *CHOICES):
            current = design.get(key)
            options = choices_of(key, design)
            if current is not None and current not in options:
                options = [current, *options]
            w = pn.widgets.Select(label=key, options=options, value=current)
            w.param.watch(self._watcher(key), "value")
            self.widgets[key] = w
        for key, label in FRICTION:
            w = pn.widgets.FloatInput(label=f"{label} ({key})", value=float(design.get(key)),
                                      start=0.0)
            w.param.watch(self._watcher(key), "value")
            self.widgets[key] = w
        for s in drive_sliders(design):  # the filters and current loop the file gives
            options = _options(s, float(design.get(s.key)))
            current = float(design.get(s.key))
            w = pn.widgets.DiscreteSlider(label=f"{s.label} ({s.key})", options=options,
                                          value=current)
            w.param.watch(self._watcher(s.key), "value_throttled")
            self.widgets[s.key] = w
        points = envelope_points(design)
        if points:  # the envelope's point the views show: its worst case, or one point
            w = pn.widgets.Select(label="envelope point", options=list(points))
            w.param.watch(lambda event: self.show_point(event.new), "value")
            self.widgets["envelope point"] = w

    def show_point(self, label: str) -> None:
        """Show one point of the envelope (by its label), or its worst case, and redraw."""
        self.point = envelope_points(self.session.design()).get(label)
        if not self._quiet:
            self.refresh()

    def _build_map(self) -> None:
        x, y, metric = MAP_DEFAULT
        keys = [s.key for s in SLIDERS]
        self.map_choice = {
            "x": pn.widgets.Select(label="map: across", options=keys, value=x),
            "y": pn.widgets.Select(label="map: up", options=keys, value=y),
            "metric": pn.widgets.Select(label="map: colour", options=sorted(METRICS),
                                        value=metric)}
        for w in self.map_choice.values():
            w.param.watch(lambda _: self._rebuild_map(), "value")
        self.map_pane = pn.pane.Bokeh(None)
        self.map = None
        self._rebuild_map(draw=False)

    def _rebuild_map(self, draw: bool = True) -> None:
        """A new map figure for the chosen pair (a log axis is fixed when a figure is
        built), drawn at the current design."""
        x, y = self.map_choice["x"].value, self.map_choice["y"].value
        self.map = map_view(slider_of(x), slider_of(y), self.move_many)
        self.map_pane.object = self.map.figure
        if draw:
            self.refresh_map()

    def refresh_map(self) -> None:
        """The map around the current design (a vectorised sweep of 21 x 21 designs)."""
        c = self.map_choice
        try:
            self.map.update(design_map(self.session.design(), c["x"].value, c["y"].value,
                                       c["metric"].value))
        except FeeddriveError as exc:
            self._say(f"the map cannot be drawn: {exc}")

    def _watcher(self, key: str):
        def moved(event) -> None:
            if not self._quiet:
                self.move(key, event.new)
        return moved

    def _say(self, text: str) -> None:
        self.alert.object = text
        self.alert.visible = bool(text)

    def _set_any(self, text: str) -> None:
        if not text.strip():
            return
        key, sep, value = text.partition("=")
        if not sep or not key.strip() or not value.strip():
            self._say(f"set any key: expected key = value, got {text!r}")
            return
        self.move_many({key.strip(): value.strip()})

    def open_file(self, filename: str | None, content: bytes | None) -> None:
        """Open an uploaded file: a design file (explored from here on, the history starting
        again) or, by its ``.nc`` name, an optimisation front (shown in its tab). A file that
        cannot be read is said in the page, naming it."""
        if not content:
            return
        name = Path(filename or "design.toml").name
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / name
            path.write_bytes(content)
            try:
                opened = load_front(path) if path.suffix == ".nc" else load_design(path)
            except FeeddriveError as exc:
                self._say(str(exc).replace(str(path), name))
                return
        if path.suffix == ".nc":
            self.show_front(opened)
            self._say("")
            return
        self.session = Session(opened)
        self._show_design()
        self.refresh()

    def pick_front(self, i: int) -> None:
        """Move the design onto the front's design ``i`` (its varied keys, one undo step)."""
        self.move_many(front_values(self.front, i))
        name = self.front.attrs.get("design_name")
        if name and name != self.session.base.name:
            self._say(f"the front was optimised from {name!r}, not from this file's design")

    def move(self, key: str, value: Any) -> None:
        """Set ``key`` to ``value`` (SI, or text with a unit) and redraw; a refused value is
        said in the page and changes nothing."""
        try:
            self.session.set(key, value)
        except FeeddriveError as exc:
            self._say(str(exc))
            return
        self.refresh()

    def move_many(self, values: dict[str, Any]) -> None:
        """Set several keys at once (one undo step), widgets included, and redraw."""
        try:
            self.session.set_many(values)
        except FeeddriveError as exc:
            self._say(str(exc))
            return
        self._show_design()
        self.refresh()

    def undo(self) -> None:
        """Step back one change, widgets included."""
        if not self.session.undo():
            self._say("nothing to undo")
            return
        self._show_design()
        self.refresh()

    def _show_design(self) -> None:
        """Every widget at the session's design, without evaluating (a slider gets the
        value as one of its stops)."""
        design = self.session.design()
        self._quiet = True
        try:
            for s in SLIDERS:
                w, current = self.widgets[s.key], float(design.get(s.key))
                options = _options(s, current)
                with param.edit_constant(w):
                    w.param.update(options=options, value=current, value_throttled=current)
            for key in ("motor.model", *CHOICES, *(k for k, _ in FRICTION)):
                w, value = self.widgets[key], design.get(key)
                if isinstance(w, pn.widgets.Select) and value not in w.options:
                    w.options = [value, *w.options]  # an opened file's motor, say
                w.value = value
            for s in drive_sliders(design):
                if s.key in self.widgets:
                    w, current = self.widgets[s.key], float(design.get(s.key))
                    with param.edit_constant(w):
                        w.param.update(options=_options(s, current), value=current,
                                       value_throttled=current)
            if "envelope point" in self.widgets:
                w = self.widgets["envelope point"]
                w.options = list(envelope_points(design)) or [WORST_POINT]
                if w.value not in w.options:
                    w.value = w.options[0]
                self.point = envelope_points(design).get(w.value)
        finally:
            self._quiet = False

    def refresh(self) -> None:
        """Evaluate the current design once and redraw every view from it."""
        try:
            snap = snapshot(self.session.design(), point=self.point)
        except FeeddriveError as exc:
            self._say(f"the design cannot be evaluated: {exc}")
            return
        self.snapshot = snap
        self._say("")
        self.margins.object = f"**{snap.margins_text()}**"
        self.check.object = _check_html(snap.check)
        self.bode.update(snap.responses, snap.metrics)
        self.nyquist.update(snap.responses, snap.metrics)
        self._sync_url()
        self.circle.design_changed()
        _after_this_change(self.refresh_map)

    def _sync_url(self) -> None:
        """The URL's query is the session's moved values, and nothing else (an undone value
        leaves it)."""
        location = pn.state.location
        if location is not None:
            query = urlencode(self.session.query())
            location.search = f"?{query}" if query else ""

    def _toml_file(self):
        import io

        return io.StringIO(self.session.toml())


def _after_this_change(work) -> None:
    """Run ``work`` once the page has sent this change (a served page's next tick), so the
    slower views never hold up the Bode plots and margins; at once outside a server."""
    doc = pn.state.curdoc
    if doc is not None and doc.session_context is not None:
        doc.add_next_tick_callback(work)
    else:
        work()


def serve(design: Design, *, port: int = 5006, host: str = "127.0.0.1", show: bool = True,
          threaded: bool = False, y_design: Design | None = None,
          front: xr.Dataset | None = None):
    """Serve the explorer of ``design`` on ``host:port`` (127.0.0.1 unless told otherwise);
    each page opens at the design of its URL query. ``y_design`` and ``front`` as for
    :class:`Explorer`."""

    def page():
        query = dict(pn.state.location.query_params) if pn.state.location else {}
        return Explorer(design, {k: str(v) for k, v in query.items()}, y_design=y_design,
                        front=front).layout

    return pn.serve({"/": page}, port=port, address=host, show=show, threaded=threaded,
                    title="feeddrive explore", websocket_origin=[f"{host}:{port}",
                                                                 f"localhost:{port}"])
