"""``feeddrive check --report PATH.html``: one self-contained page a customer can be sent.

The page holds the requirements table (``feeddrive check``'s, flags and notes included), the
motion profile of the duty cycle (position, speed and motor torque against time), the
torque-speed diagram with the motor's limits and the cycle's points, the Bode plot with the
margins, and the sizing metrics. Figures are inline SVG, so the file needs nothing beside it.
"""

from __future__ import annotations

import html
import io
import math
from pathlib import Path

import xarray as xr

from ..analysis.duty_cycle import duty_cycle
from ..analysis.metric_table import METRICS
from ..analysis.responses import frequency_responses
from ..design.schema import Design
from ..plot.bode import bode
from ..plot.sizing import motion_profile, torque_speed
from .jsonout import format_value, phases_json, requirement_note
from .sized import requirement_words, sized_rows, stamp

__all__ = ["SIZING_KEYS", "write_html_report"]

#: the sizing metrics the report lists under the figures, in this order
SIZING_KEYS = ("cycle_time_s", "peak_torque_nm", "rms_torque_nm", "peak_torque_ratio",
               "rms_torque_ratio", "inertia_ratio", "load_inertia_kgm2", "motor_speed_ratio",
               "screw_speed_ratio", "max_axial_load_n", "mean_axial_load_n", "life_h",
               "static_safety", "buckling_safety", "holding_torque_nm", "brake_safety",
               "regen_energy_j", "regen_power_w", "peak_regen_power_w", "natural_frequency_rad_s",
               "bandwidth_rad_s", "gain_margin_db", "phase_margin_deg")

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222;
       padding: 0 1em; box-sizing: border-box; }
table { border-collapse: collapse; margin: 1em 0; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.7em; text-align: left;
         overflow-wrap: anywhere; }
figure svg { max-width: 100%; height: auto; display: block; }
footer { color: #555; font-size: 0.85em; margin-top: 2em; }
@media print { body { max-width: none; margin: 0; } }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.fail td { background: #fde8e8; } tr.pass td.verdict { color: #17692a; }
figure { margin: 1.5em 0; } figcaption { color: #555; font-size: 0.9em; }
.verdict-all { font-size: 1.3em; font-weight: bold; }
"""


def _svg(fig) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    text = buf.getvalue()
    return text[text.index("<svg"):]


def _has_cycle(cycle: xr.Dataset) -> bool:
    return bool(cycle.time.size) and all(math.isfinite(float(v))
                                         for v in cycle.motor_torque_nm.values)


def _figures(design: Design, metrics: xr.Dataset, cycle: xr.Dataset) -> dict[str, str]:
    """The three figures as inline SVG, by id (a figure the design cannot draw is left out:
    no duty cycle without a rapid speed)."""
    from matplotlib.figure import Figure

    out = {}
    if _has_cycle(cycle):
        fig = Figure(figsize=(9, 6.5))
        motion_profile(cycle, axes=fig.subplots(3, 1, sharex=True))
        out["motion-profile"] = _svg(fig)
        fig = Figure(figsize=(7, 5))
        torque_speed(cycle, ax=fig.add_subplot())
        out["torque-speed"] = _svg(fig)
    fig = Figure(figsize=(13, 6.5))
    bode(frequency_responses(design), axes=fig.subplots(2, 3, sharex="col"),
         title=design.name or "design", metrics=metrics)
    fig.tight_layout()
    out["bode"] = _svg(fig)
    return out


def _sized_table(design: Design) -> list[str]:
    """What was sized: the design's main keys in a reader's units, each with its key."""
    rows = ["<table id='sized'>", "<tr><th>what</th><th>value</th><th>key</th></tr>"]
    for label, key, text in sized_rows(design):
        rows.append(f"<tr><td>{html.escape(label)}</td><td class='num'>{html.escape(text)}"
                    f"</td><td><code>{html.escape(key)}</code></td></tr>")
    return rows + ["</table>"]


def _phases_table(cycle: xr.Dataset) -> list[str]:
    """The duty cycle phase by phase (:func:`feeddrive.duty_cycle`'s ``phase`` variables)."""
    rows = ["<table id='phases'>", "<tr><th>move</th><th>phase</th><th>start [s]</th>"
            "<th>duration [s]</th><th>speed [m/s]</th><th>axial load [N]</th>"
            "<th>motor torque [N m]</th><th>RMS torque [N m]</th></tr>"]
    for row in phases_json(cycle):
        cells = "".join(f"<td class='num'>{format_value(row[k])}</td>" for k in (
            "start_s", "duration_s", "speed_m_s", "axial_load_n", "motor_torque_nm",
            "rms_torque_nm"))
        rows.append(f"<tr><td>{row['move']}</td><td>{row['phase']}</td>{cells}</tr>")
    return rows + ["</table>"]


def _requirements_table(check: dict) -> list[str]:
    rows = ["<table id='requirements'>", "<tr><th>requirement</th><th>bound</th><th>value</th>"
            "<th>slack</th><th>unit</th><th>verdict</th></tr>"]
    for row in check["requirements"]:
        verdict = ("pass" if row["pass"] else "fail") + requirement_note(row)
        words = ("closed loop stable (Eq. 12)" if row["metric"] == "stable"
                 else requirement_words(row["metric"]))
        cells = [f"{html.escape(words)} (<code>{html.escape(str(row['metric']))}</code>)",
                 html.escape(str(row["bound"]))]
        rows.append(f"<tr class='{'pass' if row['pass'] else 'fail'}'><td>{cells[0]}</td>"
                    f"<td>{cells[1]}</td><td class='num'>{format_value(row['value'])}</td>"
                    f"<td class='num'>{format_value(row['slack'])}</td>"
                    f"<td>{html.escape(str(row['units']))}</td>"
                    f"<td class='verdict'>{html.escape(verdict)}</td></tr>")
    return rows + ["</table>"]


def _metrics_table(metrics: xr.Dataset) -> list[str]:
    rows = ["<table id='sizing'>", "<tr><th>metric</th><th>value</th><th>unit</th></tr>"]
    for key in SIZING_KEYS:
        units, long_name = METRICS[key]
        value = metrics[key].item()
        rows.append(f"<tr><td>{html.escape(long_name)} (<code>{key}</code>)</td>"
                    f"<td class='num'>{format_value(value)}</td><td>{html.escape(units)}</td>"
                    "</tr>")
    return rows + ["</table>"]


def write_html_report(design: Design, metrics: xr.Dataset, check: dict, path: Path,
                      source: str = "") -> Path:
    """Write the report of ``design`` to ``path`` (an .html file).

    Parameters
    ----------
    design : Design
        The design checked.
    metrics : xarray.Dataset
        Its :func:`feeddrive.evaluate` Dataset.
    check : dict
        :func:`feeddrive.io.jsonout.check_json` of its requirements.
    path : Path
        The file to write.
    source : str
        The design file's name, shown on the page.

    Returns
    -------
    Path
        ``path``.
    """
    title = html.escape(design.name or "design")
    cycle = duty_cycle(design)
    figures = _figures(design, metrics, cycle)
    captions = {"motion-profile": "Motion profile of one duty cycle: position, speed and "
                "motor torque against time.",
                "torque-speed": "Torque-speed diagram: the cycle's points inside the motor's "
                "rated (continuous) and peak limits.",
                "bode": "Bode plots of G_m, L and G_c, with the gain and phase margins."}
    verdict = "all requirements pass" if check["pass"] else "FAIL: a requirement is not met"
    parts = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
             f"<title>feeddrive report: {title}</title><style>{_STYLE}</style></head><body>",
             f"<h1>feeddrive report: {title}</h1>"]
    if source:
        parts.append(f"<p>Design file: <code>{html.escape(source)}</code></p>")
    parts += [f"<p id='stamp'>Checked on {html.escape(stamp())}.</p>",
              f"<p class='verdict-all' id='verdict'>{verdict}</p>", "<h2>What was sized</h2>",
              *_sized_table(design), "<h2>Requirements</h2>", *_requirements_table(check)]
    if _has_cycle(cycle):
        parts += ["<h2>The duty cycle, phase by phase</h2>", *_phases_table(cycle)]
    for key, svg in figures.items():
        parts += [f"<figure id='{key}'>", svg, f"<figcaption>{captions[key]}</figcaption>",
                  "</figure>"]
    if "motion-profile" not in figures:
        parts.append("<p id='no-cycle'>No duty cycle: the design gives no "
                     "operation.rapid_speed.</p>")
    parts += ["<h2>Sizing</h2>", *_metrics_table(metrics),
              f"<footer>feeddrive report of {title}, {html.escape(stamp())}. Buckling is "
              "Euler's load without a safety factor (see buckling_load_n); every value SI "
              "unless its unit says otherwise.</footer>", "</body></html>"]
    path = Path(path)
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path
