"""The step and ramp response of one axis on the simulator (docs/simulation.md)."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from ..analysis.evaluation import evaluate
from ..design.schema import Design
from ..errors import DesignError
from .simulate import simulate_axes

__all__ = ["STEP_SUMMARY", "step_response"]

#: summary variables: name -> (units, long_name)
STEP_SUMMARY = {
    "overshoot_percent": ("%", "overshoot of the step"),
    "rise_time_s": ("s", "10-90 % rise time of the step"),
    "settling_time_s": ("s", "2 % settling time of the step (NaN: not settled in the run)"),
    "final_error_m": ("m", "step error at the end of the run"),
    "ramp_following_error_m": ("m", "following error of the ramp at the end of the run"),
}


def step_response(design: Design, *, step: float = 1e-3, duration: float = 0.3,
                  friction: bool = True, substeps: int | None = None,
                  seed: int = 0) -> xr.Dataset:
    """A position step and a ramp at ``operation.feed`` for one axis, in one batch.

    Parameters
    ----------
    design : Design
        The axis.
    step : float
        Step size [m].
    duration : float
        Length of both runs [s].
    friction : bool
        Whether the design's friction acts.
    substeps : int, optional
        Plant sub-steps per sample (see :func:`simulate_axes`).
    seed : int
        Seed of the measurement noise.

    Returns
    -------
    xarray.Dataset
        Over (test = step, ramp; time): ``reference_m``, ``position_m``, ``command_v``; the
        scalar ``stable`` and the :data:`STEP_SUMMARY` variables (NaN when unstable).
    """
    if step <= 0 or duration <= 0:
        raise DesignError("step" if step <= 0 else "duration", "must be > 0")
    t_s = design.controller.sampling_period
    n = int(math.ceil(duration / t_s)) + 1
    t = np.arange(n) * t_s
    reference = np.array([np.where(t > 0, step, 0.0), design.operation.feed * t])
    res = simulate_axes([design, design], reference, substeps=substeps, seed=seed,
                        friction=friction, bound=max(10 * step, 1.0))
    x = res.position_m.values
    stable = bool(evaluate(design).stable.item() and not res.diverged.values.any())
    summary = _step_summary(t, x[0], step, reference[1, -1] - x[1, -1]) if stable else {}
    data = {"reference_m": (("test", "time"), reference, {"units": "m", "long_name": "command"}),
            "position_m": (("test", "time"), x, {"units": "m", "long_name": "table position"}),
            "command_v": (("test", "time"), res.command_v.values,
                          {"units": "V", "long_name": "controller output V_s"}),
            "stable": ((), stable, {"units": "1", "long_name": "stable, and no run diverged"})}
    for k, (units, long_name) in STEP_SUMMARY.items():
        data[k] = ((), summary.get(k, np.nan), {"units": units, "long_name": long_name})
    return xr.Dataset(data, coords={"test": ["step", "ramp"],
                                    "time": ("time", t, {"units": "s", "long_name": "time"})})


def _step_summary(t: np.ndarray, x: np.ndarray, step: float, ramp_error: float) -> dict:
    """Overshoot, rise and settling times and the final errors of a stable step."""
    n = t.size
    rise = t[np.argmax(x >= 0.9 * step)] - t[np.argmax(x >= 0.1 * step)]
    outside = np.nonzero(np.abs(x - step) > 0.02 * step)[0]
    if not outside.size:
        settling = 0.0
    elif outside[-1] + 1 < n:
        settling = float(t[outside[-1] + 1])
    else:
        settling = np.nan
    return {"overshoot_percent": float(max(0.0, (np.nanmax(x) - step) / step * 100)),
            "rise_time_s": float(rise), "settling_time_s": settling,
            "final_error_m": float(x[-1] - step), "ramp_following_error_m": float(ramp_error)}
