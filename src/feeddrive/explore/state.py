"""The explorer's state, without a browser: the design being explored as its base design plus
the values moved, an undo history, the URL query that names it, and what one change computes.

Everything here is a pure function or a small dataclass, so the page's logic is tested without
Panel (docs/explore.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..analysis.evaluation import evaluate, evaluate_grid
from ..analysis.metric_table import METRICS
from ..analysis.requirements import hold
from ..analysis.responses import frequency_responses
from ..design.catalog import load_catalog
from ..design.files import with_values
from ..design.schema import Design, key_info
from ..design.units import number_or_text
from ..errors import DesignError
from ..io.designfile import design_toml
from ..io.jsonout import check_json

__all__ = ["CHOICES", "DRIVE_SLIDERS", "FRICTION", "MAP_POINTS", "SLIDERS", "WORST_POINT",
           "Session", "Slider", "Snapshot", "at_point", "choices_of", "design_map",
           "drive_sliders", "envelope_points", "from_query", "front_objectives",
           "front_values", "load_front", "map_axis", "slider_of", "snapshot"]


@dataclass(frozen=True)
class Slider:
    """A design key on a slider: its range in the shown unit, log-spaced or not."""

    key: str
    label: str
    unit: str      # the unit shown (and written in the URL)
    factor: float  # SI value = shown value * factor
    low: float
    high: float
    log: bool
    steps: int = 97

    def values(self) -> np.ndarray:
        """The slider's stops, in the shown unit."""
        space = np.geomspace if self.log else np.linspace
        return space(self.low, self.high, self.steps)


#: the design variables a user moves, in the order of the page
SLIDERS = (
    Slider("screw.diameter", "screw diameter D_bs", "mm", 1e-3, 10.0, 63.0, False, 107),
    Slider("screw.lead", "lead l", "mm", 1e-3, 2.0, 50.0, False, 97),
    Slider("table.mass", "table mass M_t", "kg", 1.0, 5.0, 500.0, True),
    Slider("controller.kp", "K_p", "1/s", 1.0, 5.0, 600.0, True),
    Slider("controller.kv", "K_v", "V*s/m", 1.0, 1.0, 2000.0, True),
    Slider("controller.ki", "K_i", "", 1.0, 0.0, 5.0, False, 101),
    Slider("controller.tau_vi", "tau_vi", "ms", 1e-3, 1.0, 500.0, True),
    Slider("controller.kf", "K_f", "", 1.0, 0.0, 1.0, False, 101),
    Slider("controller.sampling_period", "T_s", "ms", 1e-3, 0.05, 5.0, True),
)
#: the drive's keys on sliders, shown for the keys the design gives (a filter is there when
#: its frequency is): the current loop, the low-pass, the notches
DRIVE_SLIDERS = (
    Slider("drive.current_loop_bandwidth", "current loop f_c", "Hz", 1.0, 50.0, 5000.0, True),
    Slider("drive.torque_filter", "low-pass tau", "ms", 1e-3, 0.05, 5.0, True),
    Slider("drive.torque_filter_frequency", "low-pass f", "Hz", 1.0, 20.0, 5000.0, True),
    Slider("drive.notch_frequency", "notch f_n", "Hz", 1.0, 20.0, 5000.0, True),
    Slider("drive.notch_quality", "notch Q", "", 1.0, 0.2, 10.0, True),
    Slider("drive.notch_depth", "notch depth", "", 1.0, 0.0, 1.0, False, 101),
    Slider("drive.notch2_frequency", "notch 2 f_n", "Hz", 1.0, 20.0, 5000.0, True),
    Slider("drive.notch2_quality", "notch 2 Q", "", 1.0, 0.2, 10.0, True),
    Slider("drive.notch2_depth", "notch 2 depth", "", 1.0, 0.0, 1.0, False, 101),
)
#: a drive slider's key -> the key whose presence shows it
_DRIVE_SHOWN_BY = {"drive.notch_quality": "drive.notch_frequency",
                   "drive.notch_depth": "drive.notch_frequency",
                   "drive.notch2_quality": "drive.notch2_frequency",
                   "drive.notch2_depth": "drive.notch2_frequency"}
#: the envelope's choice of point: its label for the worst case over every point
WORST_POINT = "worst over the envelope"
#: the friction of the circular test (time domain only), on number inputs: key -> label
FRICTION = (("friction.table_coulomb", "table Coulomb friction [N]"),
            ("friction.table_static", "table static friction [N] (0: Coulomb)"),
            ("friction.motor_coulomb", "motor Coulomb friction [N m]"))
#: the choices on selectors (the motor's come from the catalogue)
CHOICES = ("controller.position_feedback", "controller.velocity_feedback",
           "controller.integrator")


def choices_of(key: str, design: Design) -> list[str]:
    """The options of a selector: the catalogue's motors, or the key's literal values."""
    if key == "motor.model":
        return list(load_catalog(design.catalog).entries["motor"])
    _, info = key_info(key)
    return [str(v) for v in info.annotation.__args__]


def drive_sliders(design: Design) -> list[Slider]:
    """The drive sliders the design's ``[drive]`` shows (its filters, its current loop)."""
    return [s for s in DRIVE_SLIDERS
            if design.get(_DRIVE_SHOWN_BY.get(s.key, s.key)) is not None]


def envelope_points(design: Design) -> dict[str, tuple[float | None, float | None] | None]:
    """The envelope's choice of point: :data:`WORST_POINT` -> None, then each point's label
    (``x = 150 mm, 45 kg``) -> (nut position [m] or None, payload [kg] or None); empty
    without an envelope."""
    env = design.envelope
    if env is None:
        return {}
    xs = env.nut_positions or (None,)
    ms = env.payloads or (None,)
    out: dict[str, tuple[float | None, float | None] | None] = {WORST_POINT: None}
    for x in xs:
        for m in ms:
            parts = ([] if x is None else [f"x = {x * 1e3:.4g} mm"]) + (
                [] if m is None else [f"{m:.4g} kg"])
            out[", ".join(parts)] = (x, m)
    return out


def at_point(design: Design, point: tuple[float | None, float | None] | None) -> Design:
    """The design at one point of its envelope (an envelope of that one point); the design
    itself for None."""
    if point is None:
        return design
    x, m = point
    return with_values(design, {"envelope.nut_positions": None if x is None else [x],
                                "envelope.payloads": None if m is None else [m]})


def _shown(key: str, value: Any) -> str:
    """A value as the URL writes it: in the slider's unit (``16 mm``), or as it is."""
    for s in (*SLIDERS, *DRIVE_SLIDERS):
        if s.key == key and isinstance(value, (int, float)):
            text = f"{value / s.factor:.6g}"
            return f"{text} {s.unit}".strip() if s.unit else text
    return str(value)


@dataclass
class Session:
    """The base design, the values moved away from it (SI, or a choice), and the history."""

    base: Design
    values: dict[str, Any] = field(default_factory=dict)
    history: list[dict[str, Any]] = field(default_factory=list)

    def design(self) -> Design:
        return with_values(self.base, self.values) if self.values else self.base

    def set(self, key: str, value: Any) -> Design:
        """Move ``key`` to ``value`` (SI, or a string with a unit); the design it gives.

        Raises :class:`DesignError` naming the key when the value is refused; the session is
        then unchanged."""
        return self.set_many({key: value})

    def set_many(self, moved: dict[str, Any]) -> Design:
        """Move several keys at once (a click on the map, a front design): one undo step."""
        # a bare number is SI, as everywhere
        moved = {k: number_or_text(v) if isinstance(v, str) else v for k, v in moved.items()}
        values = {**self.values, **moved}
        design = with_values(self.base, values)  # refuses a bad value before anything moves
        self.history.append(dict(self.values))
        self.values = values
        return design

    def undo(self) -> bool:
        """Step back one change; False when there is none."""
        if not self.history:
            return False
        self.values = self.history.pop()
        return True

    def query(self) -> dict[str, str]:
        """The URL query of the moved values, e.g. ``{"controller.kp": "170 1/s"}``."""
        return {k: _shown(k, v) for k, v in self.values.items()}

    def toml(self) -> str:
        """The current design as a design file that ``feeddrive check`` reads."""
        moved = ", ".join(f"{k} = {v}" for k, v in self.query().items()) or "nothing moved"
        return design_toml(self.design(), f"{self.base.name or 'design'} from feeddrive "
                                          f"explore ({moved})")


def from_query(base: Design, query: dict[str, str]) -> Session:
    """A session at the design a URL names: each ``key=value`` (units allowed) applied in
    turn. Raises :class:`DesignError` naming the first key the design refuses."""
    session = Session(base)
    for key, text in query.items():
        session.set(key, text)
    session.history.clear()
    return session


@dataclass(frozen=True)
class Snapshot:
    """What one change computes: the metrics, the check against the requirements, and the
    frequency responses of the figures."""

    design: Design
    metrics: xr.Dataset
    check: dict
    responses: xr.Dataset

    def margins_text(self) -> str:
        """One line of the loop's margins, as the page prints it."""
        m = {k: float(self.metrics[k].item()) for k in (
            "loop_gain_margin_db", "loop_phase_margin_deg", "modulus_margin",
            "loop_main_crossover_rad_s", "bandwidth_rad_s")}
        if not bool(self.metrics.stable.item()):
            return "UNSTABLE closed loop"
        return (f"GM {_num(m['loop_gain_margin_db'])} dB, PM {_num(m['loop_phase_margin_deg'])}"
                f" deg, modulus margin {_num(m['modulus_margin'])}, crossover "
                f"{_num(m['loop_main_crossover_rad_s'] / (2 * math.pi))} Hz, bandwidth "
                f"{_num(m['bandwidth_rad_s'] / (2 * math.pi))} Hz")


def _num(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else "n/a"


def snapshot(design: Design, n: int = 600,
             point: tuple[float | None, float | None] | None = None) -> Snapshot:
    """Evaluate ``design`` once for every view: metrics, check table and responses; at one
    point of its envelope where ``point`` is given (:func:`envelope_points`), else its worst
    case over the envelope, the responses then at the nominal point."""
    design = at_point(design, point)
    metrics = evaluate(design)
    try:
        check = check_json(hold(design, metrics), metrics)
    except DesignError as exc:  # a requirements table the design cannot hold against
        check = {"pass": False, "requirements": [], "error": str(exc)}
    return Snapshot(design, metrics, check, frequency_responses(design, n=n))


#: points along each axis of the design map (21 x 21 designs, one vectorised evaluation)
MAP_POINTS = 21


def slider_of(key: str) -> Slider:
    """The slider of a design key; a key without one is refused, naming the keys that have."""
    for s in SLIDERS:
        if s.key == key:
            return s
    raise DesignError("map", f"{key!r} has no slider; expected one of "
                      f"{', '.join(s.key for s in SLIDERS)}")


def map_axis(key: str, current: float, n: int = MAP_POINTS) -> np.ndarray:
    """The map's values of ``key`` [SI] around ``current``: a factor of 3 either way on a log
    slider, a quarter of the slider's range either way on a linear one, within the slider."""
    s = slider_of(key)
    lo, hi = s.low * s.factor, s.high * s.factor
    c = min(max(current, lo), hi)
    if s.log:
        return np.geomspace(max(lo, c / 3), min(hi, c * 3), n)
    half = (hi - lo) / 4
    return np.linspace(max(lo, c - half), min(hi, c + half), n)


def design_map(design: Design, x: str, y: str, metric: str, n: int = MAP_POINTS) -> xr.Dataset:
    """``metric`` over ``x`` and ``y`` (slider keys) around ``design``: one vectorised sweep
    of n x n designs (:func:`feeddrive.sweep`).

    Returns a Dataset over (y, x) [SI coordinates] with ``value`` (the metric, NaN where it
    has no meaning), ``stable`` and ``feasible`` (every requirement of the design file holds,
    stability included; only stability without a requirements table). Attributes: ``metric``,
    ``units``, ``long_name``, ``x``, ``y`` and the design's ``x_value``, ``y_value``.
    """
    if metric not in METRICS:
        raise DesignError("map", f"unknown metric {metric!r}")
    if x == y:
        raise DesignError("map", f"the two variables must differ (both {x})")
    grid = {y: map_axis(y, float(design.get(y)), n), x: map_axis(x, float(design.get(x)), n)}
    ds = evaluate_grid(design, grid)
    try:
        feasible = hold(design, ds).all_passed
    except DesignError:  # a requirements table the design cannot hold against
        feasible = ds.stable.astype(bool)
    out = xr.Dataset({"value": ds[metric].astype(float), "stable": ds.stable.astype(bool),
                      "feasible": feasible.astype(bool)}).transpose(y, x)
    units, long_name = METRICS[metric]
    out.attrs.update(metric=metric, units=units, long_name=long_name, x=x, y=y,
                     x_value=float(design.get(x)), y_value=float(design.get(y)))
    return out


def load_front(path: str | Path) -> xr.Dataset:
    """An optimisation front (``feeddrive optimize``'s ``front.nc``), loaded into memory.

    Raises :class:`DesignError` naming the file when it cannot be read or is not a front."""
    path = Path(path)
    try:
        with xr.open_dataset(path) as ds:
            front = ds.load()
    except (OSError, ValueError) as exc:
        raise DesignError(str(path), f"cannot be read as a front.nc: {exc}") from None
    for attr in ("objectives", "vary"):
        if attr not in front.attrs:
            raise DesignError(str(path), f"is not an optimisation front (no {attr!r} "
                              "attribute; feeddrive optimize writes front.nc)")
    front.attrs["path"] = str(path)
    return front


def front_objectives(front: xr.Dataset) -> list[str]:
    """The metrics of the front's objectives, in the run's order."""
    from ..optimization.goals import parse_objective

    return [parse_objective(t).metric for t in json.loads(front.attrs["objectives"])]


def front_values(front: xr.Dataset, i: int) -> dict[str, Any]:
    """The varied keys of the front's design ``i`` [SI, or the choice]: what moves the
    explored design onto it."""
    from ..optimization.space import parse_vary

    keys = [parse_vary(t)[0] for t in json.loads(front.attrs["vary"])]
    out = {}
    for key in keys:
        value = front[key].values[i]
        out[key] = str(value) if isinstance(value, str | np.str_) else float(value)
    return out
