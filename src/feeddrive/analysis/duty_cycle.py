"""One design's duty cycle against time: the motion profile and the motor's operating points.

The sizing metrics (:mod:`feeddrive.model.sizing`) integrate the cycle piece by piece; this is
the same evaluation laid out in time for a person to look at (``feeddrive check --report``,
:func:`feeddrive.plot.motion_profile`, :func:`feeddrive.plot.torque_speed`). See docs/model.md,
"Sizing checks".
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..design.batch import make_batch
from ..design.schema import Design
from ..model.mechanics import derive
from ..model.sizing import axis_of, cycle_loads, moves_of

__all__ = ["duty_cycle"]


def duty_cycle(design: Design) -> xr.Dataset:
    """The duty cycle of ``design`` against time.

    Parameters
    ----------
    design : Design
        A design whose ``[operation]`` gives a cycle (a rapid speed, and a move length, a
        stroke or a list of moves).

    Returns
    -------
    xarray.Dataset
        Over ``time`` [s] (each piece of each segment at its ends and Gauss nodes, in order):
        ``position_m``, ``speed_m_s``, ``acceleration_m_s2``, ``axial_load_n``,
        ``motor_torque_nm``, ``motor_speed_rad_s``; the motor's ``rated_torque``,
        ``peak_torque`` and ``max_speed`` as attributes (NaN where not given), and its
        ``peak_torque_curve`` ([[rad/s, N m], ...]) where given. Every variable has ``units``
        and ``long_name``.

    Examples
    --------
    >>> import feeddrive as fd
    >>> cycle = fd.duty_cycle(fd.load_design(fd.example_path("xy_table_lower_axis")))
    >>> round(float(cycle.time[-1]), 3), cycle.motor_torque_nm.attrs["units"]
    (3.733, 'N*m')
    """
    batch = make_batch(design)
    p = batch.values
    mech = derive(p, batch.reference_diameter)
    loads = cycle_loads(moves_of(p, mech.acceleration), axis_of(p))
    seg = loads.segments
    dt = np.asarray(seg.duration, dtype=float)
    start = np.concatenate([[0.0], np.cumsum(dt)[:-1]])
    d, v0, a0, jerk = (np.asarray(x, dtype=float) for x in
                       (seg.direction, seg.v0, seg.a0, seg.jerk))
    ends = d * (v0 * dt + a0 * dt**2 / 2 + jerk * dt**3 / 6)
    x0 = np.concatenate([[0.0], np.cumsum(ends)[:-1]])
    k, tau = loads.segment, loads.time
    position = x0[k] + d[k] * (v0[k] * tau + a0[k] * tau**2 / 2 + jerk[k] * tau**3 / 6)
    time = start[k] + tau
    order = np.argsort(time, kind="stable")

    def var(values, units, long_name):
        return ("time", np.asarray(values)[order], {"units": units, "long_name": long_name})

    curve = design.motor.peak_torque_curve
    attrs = {"rated_torque": _number(design.motor.rated_torque),
             "peak_torque": _number(design.motor.peak_torque),
             "max_speed": _number(design.motor.max_speed), "name": design.name}
    if curve is not None:
        attrs["peak_torque_curve"] = [list(row) for row in curve]
    return xr.Dataset(
        {"position_m": var(position, "m", "table position"),
         "speed_m_s": var(loads.speed, "m/s", "table speed"),
         "acceleration_m_s2": var(loads.acceleration, "m/s^2", "table acceleration"),
         "axial_load_n": var(loads.force, "N", "axial load on the nut"),
         "motor_torque_nm": var(loads.motor_torque, "N*m", "motor torque"),
         "motor_speed_rad_s": var(loads.motor_speed, "rad/s", "motor speed")},
        coords={"time": ("time", time[order], {"units": "s", "long_name": "time"})},
        attrs=attrs)


def _number(value) -> float:
    return float("nan") if value is None else float(value)
