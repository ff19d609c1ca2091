"""JSON output: SI values, NaN as ``null`` and infinities as ``"inf"`` / ``"-inf"``.

Only this layer turns NaN into null; the core's results are Datasets with NaN. The summaries of
the time-domain tests keep the keys of ``summary.json`` (docs/cli.md).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import xarray as xr

from ..analysis.metric_table import METRICS

__all__ = ["check_json", "circle_summary", "circle_trace", "format_value", "json_clean", "json_value",
           "metrics_json", "phases_json", "requirement_note", "step_summary", "step_traces",
           "value_as_bound", "write_json"]

#: the order of the circle's summary.json
_CIRCLE_KEYS = ("circular_deviation_m", "radial_deviation_max_m", "radial_deviation_min_m",
                "mean_radius_error_m", "hysteresis_m", "predicted_radius_error_m",
                "peak_command_v", "predicted_max_command_v", "max_command_v", "saturated",
                "stable")
_DIVERGED = "the following error exceeded the bound; the run was stopped there"


def json_value(v):
    """A value as feeddrive writes it to JSON (docs/cli.md).

    Parameters
    ----------
    v : object
        A number (numpy's too), bool or other value.

    Returns
    -------
    object
        NaN -> None, +-inf -> "inf"/"-inf", numpy scalars -> Python's; others unchanged.
    """
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    v = float(v)
    if np.isnan(v):
        return None
    if np.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def json_clean(v):
    """A nested structure with every float made JSON-safe.

    Parameters
    ----------
    v : object
        A value, list, tuple or dict (nested).

    Returns
    -------
    object
        The same structure, each float through :func:`json_value`.
    """
    if isinstance(v, dict):
        return {k: json_clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_clean(x) for x in v]
    if isinstance(v, (bool, np.bool_, float, np.floating)):
        return json_value(v)
    return v


def write_json(path: Path, obj: object) -> Path:
    """Write ``obj`` (already :func:`json_clean`: no NaN) to ``path`` as indented JSON with a
    final newline; returns ``path``."""
    path.write_text(json.dumps(obj, indent=2) + "\n", encoding="utf-8")
    return path


def format_value(v) -> str:
    """A JSON value for a table: 'n/a' for null or NaN, 6 significant digits for a number."""
    if v is None or (isinstance(v, float) and v != v):
        return "n/a"
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def metrics_json(ds: xr.Dataset) -> dict:
    """The JSON object of ``feeddrive evaluate --json``.

    Parameters
    ----------
    ds : xarray.Dataset
        A single design's :func:`feeddrive.evaluate` Dataset.

    Returns
    -------
    dict
        Every metric of :data:`feeddrive.METRICS` by its key, SI, JSON-safe.
    """
    return {k: json_value(ds[k].item()) for k in METRICS}


def check_json(result: xr.Dataset, metrics: xr.Dataset) -> dict:
    """The JSON object of ``feeddrive check --json`` for one design: the verdict, a row per
    requirement (``stable`` first), and every metric."""
    rows = []
    for name in result.requirement.values:
        row = result.sel(requirement=name)
        value = row.value.item()
        item = {"metric": str(name), "bound": str(row.bound.item()),
                "value": json_value(bool(value)) if name == "stable" else json_value(value),
                "slack": json_value(row.slack.item()), "pass": bool(row.passed.item()),
                "units": str(row.units.item())}
        if row.missing.item():
            item["missing"] = str(row.missing.item()).split(", ")
        if "certified" in row and not bool(row.certified.item()):
            item["certified"] = False
            item["note"] = ("the frequency search could not prove this value (no crossing or "
                            "extremum hidden): it fails")
        if "worst_payload_kg" in row and not np.isnan(row.worst_payload_kg.item()):
            item["worst_at"] = _worst_at(row)
        rows.append(item)
    out = {"pass": bool(result.all_passed.item()), "requirements": rows,
           "metrics": metrics_json(metrics)}
    if "worst_payload_kg" in result:
        out["envelope_worst"] = {r["metric"]: r["worst_at"] for r in rows if "worst_at" in r}
    return out


def _worst_at(row: xr.Dataset) -> dict:
    """A check row's worst point over the envelope (the nut position None at Part I's
    screw term)."""
    return {"nut_position_m": json_value(row.worst_nut_position_m.item()),
            "payload_kg": json_value(row.worst_payload_kg.item())}


def requirement_note(row: dict) -> str:
    """What a check row's verdict adds, as every table of it prints it (the CLI's, the
    reports'): the absent inputs of a NaN metric, and a value the search could not prove.

    Parameters
    ----------
    row : dict
        One requirement of :func:`check_json`.

    Returns
    -------
    str
        ``" (missing KEY, ...)"`` and/or ``" (not certified)"``, or ``""``.
    """
    note = f" (missing {', '.join(row['missing'])})" if "missing" in row else ""
    return note + (" (not certified)" if row.get("certified") is False else "")


def circle_summary(ds: xr.Dataset, pair: int = 0) -> dict[str, object]:
    """The ``summary.json`` of one pair of a circular test.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`feeddrive.timedomain.circular_tests`'s result.
    pair : int
        The pair of axes.

    Returns
    -------
    dict
        The circle's statistics (radius error, circular deviation, hysteresis, peaks; SI),
        null where there was no steady pass to evaluate.
    """
    one = ds.isel(pair=pair)
    out: dict[str, object] = {k: json_value(one[k].item()) for k in _CIRCLE_KEYS if k in one}
    if bool(one["diverged"]):
        out["message"] = _DIVERGED
    out.update({k: json_value(one[k].item()) for k in ("peak_torque_x_nm", "peak_torque_y_nm")})
    out.update(radius_m=ds.attrs["radius_m"], feed_m_s=ds.attrs["feed_m_s"],
               revolutions=ds.attrs["revolutions"], direction=ds.attrs["direction"],
               friction=bool(ds.attrs["friction"]))
    return out


def circle_trace(ds: xr.Dataset, pair: int = 0, direction: str = "ccw") -> dict[str, np.ndarray]:
    """The columns of ``trace.csv`` for one pair and direction of a circular test.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`feeddrive.timedomain.circular_tests`'s result.
    pair : int
        The pair of axes.
    direction : {"ccw", "cw"}
        The direction of the test.

    Returns
    -------
    dict of str to ndarray
        Column name (with its unit suffix) -> values.
    """
    one = ds.isel(pair=pair).sel(direction=direction)
    return {"time_s": ds.time.values, "x_ref_m": one.x_ref_m.values, "y_ref_m": one.y_ref_m.values,
            "x_m": one.x_m.values, "y_m": one.y_m.values, "angle_rad": one.angle_rad.values,
            "radial_error_m": one.radial_error_m.values}


def step_summary(ds: xr.Dataset) -> dict[str, object]:
    """The ``summary.json`` of a step and ramp response.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`feeddrive.timedomain.step_response`'s result.

    Returns
    -------
    dict
        Overshoot, rise and settling time, the ramp's following error (SI); only ``stable``
        for an unstable loop.
    """
    if not bool(ds.stable):
        return {"stable": False}
    keys = ("overshoot_percent", "rise_time_s", "settling_time_s", "final_error_m",
            "ramp_following_error_m")
    return {"stable": True, **{k: json_value(ds[k].item()) for k in keys}}


def step_traces(ds: xr.Dataset) -> dict[str, dict[str, np.ndarray]]:
    """The columns of ``step.csv`` and ``ramp.csv``."""
    return {name: {"time_s": ds.time.values, "reference_m": ds.reference_m.sel(test=name).values,
                   "x_m": ds.position_m.sel(test=name).values,
                   "command_v": ds.command_v.sel(test=name).values}
            for name in ("step", "ramp")}


def phases_json(cycle: xr.Dataset) -> list[dict]:
    """The duty cycle's phases (:func:`feeddrive.duty_cycle`'s ``phase`` variables) as the
    rows ``check --json`` carries under ``phases``: move, phase, start_s, duration_s,
    speed_m_s, axial_load_n, motor_torque_nm, rms_torque_nm (SI)."""
    names = {"phase_move": "move", "phase_kind": "phase", "phase_start_s": "start_s",
             "phase_duration_s": "duration_s", "phase_speed_m_s": "speed_m_s",
             "phase_axial_load_n": "axial_load_n", "phase_motor_torque_nm": "motor_torque_nm",
             "phase_rms_torque_nm": "rms_torque_nm"}
    rows = []
    for i in range(cycle.sizes.get("phase", 0)):
        row = {}
        for var, key in names.items():
            value = cycle[var].values[i]
            row[key] = str(value) if key == "phase" else (
                int(value) if key == "move" else json_value(float(value)))
        rows.append(row)
    return rows


def value_as_bound(row: dict) -> str:
    """A check row's value in the unit its bound was written in, where that is not the
    metric's SI unit (``-2.58202 um`` beside ``> -5 um``); "" where it is, or cannot be
    told (a number without a unit, dB)."""
    import re

    from ..design.units import ureg

    value, units = row.get("value"), row.get("units")
    if not isinstance(value, float) or value != value or not units or units == "1":
        return ""
    first = str(row.get("bound", "")).split(",")[0]
    m = re.match(r"^\s*(>=|<=|>|<)\s*(\S.*?)\s*$", first)
    if m is None:
        return ""
    try:
        written = ureg.Quantity(m.group(2))
        if not hasattr(written, "units") or written.dimensionless or str(written.units) in (
                "decibel",):
            return ""
        shown = ureg.Quantity(value, units).to(written.units).magnitude
        unit = ureg.Quantity(1.0, units).to(written.units).magnitude
    except Exception:  # pint's many parse and dimension errors: nothing to add
        return ""
    if "radian" in units.replace("rad", "radian") and "hertz" in str(written.units):
        shown, unit = shown / (2 * math.pi), unit / (2 * math.pi)  # a cycle is 2 pi rad
    if unit == 1.0:
        return ""  # the bound is in the SI unit itself
    return f"{shown:.6g} {written.units:~}"
