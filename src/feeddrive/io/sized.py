"""What a report says was sized: the design's main keys in a reader's units, and each
requirement in words beside its key (``check --report`` and the demo's report.md)."""

from __future__ import annotations

import datetime
from typing import Any

from .._version import __version__
from ..analysis.metric_table import METRICS
from ..design.schema import Design

__all__ = ["SIZED", "requirement_words", "sized_rows", "stamp"]

#: (key, label, unit shown, SI -> shown factor): the keys a reader checks first
SIZED = (
    ("motor.model", "motor", "", 1.0),
    ("motor.rated_torque", "rated torque", "N m", 1.0),
    ("motor.peak_torque", "peak torque", "N m", 1.0),
    ("screw.model", "screw", "", 1.0),
    ("screw.diameter", "screw diameter", "mm", 1e3),
    ("screw.lead", "lead", "mm", 1e3),
    ("screw.length", "length between supports", "mm", 1e3),
    ("screw.mounting", "mounting", "", 1.0),
    ("transmission.ratio", "transmission ratio (motor turns per screw turn)", "", 1.0),
    ("table.mass", "table mass", "kg", 1.0),
    ("operation.payload", "payload", "kg", 1.0),
    ("operation.rapid_speed", "rapid speed", "m/min", 60.0),
    ("operation.max_acceleration", "acceleration", "m/s^2", 1.0),
    ("operation.move_length", "move length", "mm", 1e3),
    ("operation.dwell", "dwell", "s", 1.0),
    ("operation.axial_load", "axial load at constant speed", "N", 1.0),
    ("operation.sizing_source", "torques sized on (profile or closed_loop)", "", 1.0),
    ("controller.sampling_period", "sampling period T_s", "ms", 1e3),
    ("controller.kp", "position gain K_p", "1/s", 1.0),
    ("controller.kv", "velocity gain K_v", "V s/m", 1.0),
    ("controller.ki", "integral gain K_i", "", 1.0),
    ("controller.tau_vi", "integral time tau_vi", "ms", 1e3),
    ("controller.kf", "feed-forward K_f", "", 1.0),
    ("controller.integrator", "integrator", "", 1.0),
    ("controller.position_feedback", "position feedback", "", 1.0),
    ("controller.velocity_feedback", "velocity feedback", "", 1.0),
    ("drive.current_loop_bandwidth", "current loop bandwidth", "Hz", 1.0),
    ("drive.torque_filter", "torque low-pass tau", "ms", 1e3),
    ("drive.torque_filter_frequency", "torque low-pass", "Hz", 1.0),
    ("drive.notch_frequency", "notch", "Hz", 1.0),
    ("drive.notch_depth", "notch depth", "", 1.0),
    ("drive.notch2_frequency", "second notch", "Hz", 1.0),
    ("drive.notch2_depth", "second notch depth", "", 1.0),
)


def _text(value: Any, unit: str, factor: float) -> str:
    if isinstance(value, (list, tuple)):
        return ", ".join(_text(v, "", factor) for v in value) + (f" {unit}" if unit else "")
    if isinstance(value, float):
        return f"{value * factor:.6g}" + (f" {unit}" if unit else "")
    return str(value)


def sized_rows(design: Design) -> list[tuple[str, str, str]]:
    """(label, key, value with its unit) of every key of :data:`SIZED` the design gives,
    then its envelope's nut positions and payloads."""
    rows = []
    for key, label, unit, factor in SIZED:
        value = design.get(key)
        if value is None or (key.startswith("drive.notch") and key.endswith("depth")
                             and design.get(key.replace("depth", "frequency")) is None):
            continue
        rows.append((label, key, _text(value, unit, factor)))
    if design.envelope is not None:
        if design.envelope.nut_positions:
            rows.append(("nut positions (envelope)", "envelope.nut_positions",
                         _text(design.envelope.nut_positions, "mm", 1e3)))
        if design.envelope.payloads:
            rows.append(("payloads (envelope)", "envelope.payloads",
                         _text(design.envelope.payloads, "kg", 1.0)))
    return rows


def requirement_words(metric: str) -> str:
    """A requirement's metric in words (its long name), the key beside it in the table."""
    return METRICS[metric][1] if metric in METRICS else metric


def stamp() -> str:
    """The report's date and feeddrive's version, as the page's footer says them."""
    return f"{datetime.date.today().isoformat()}, feeddrive {__version__}"


