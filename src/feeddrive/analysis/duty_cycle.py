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
from ..model.axis import axis_of, moves_of
from ..model.controller import controller_from_values
from ..model.loads import cycle_loads
from ..model.mechanics import derive
from ..model.sizing import followed_loads

__all__ = ["PHASES", "duty_cycle"]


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
        ``peak_torque_curve`` ([[rad/s, N m], ...]) where given. Over ``phase``, the cycle
        as makers' sheets list it: ``phase_move``, ``phase_kind`` (accelerate, constant,
        decelerate, dwell), ``phase_start_s``, ``phase_duration_s``, ``phase_speed_m_s``,
        ``phase_axial_load_n``, ``phase_motor_torque_nm`` (the largest in modulus, signed)
        and ``phase_rms_torque_nm``. Every variable has ``units`` and ``long_name``. With
        ``operation.sizing_source = "closed_loop"`` the speeds, loads and torques are those
        of the motion the closed loop makes (each sample a piece; docs/model.md, "Sizing on
        the closed loop"), the phases the profile's.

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
    ax, moves = axis_of(p), moves_of(p, mech.acceleration)
    followed = design.operation.sizing_source == "closed_loop"
    if followed:  # the motion the closed loop makes of the profile
        loads = followed_loads(moves, ax, mech.two_mass, controller_from_values(p))
    else:  # the mechanics' nut rule may have computed them already
        loads = mech.cycle_loads if mech.cycle_loads is not None else cycle_loads(moves, ax)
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
    out = xr.Dataset(
        {"position_m": var(position, "m", "table position" if not followed
                           else "the profile's position command (the table follows it)"),
         "speed_m_s": var(loads.speed, "m/s", "table speed"),
         "acceleration_m_s2": var(loads.acceleration, "m/s^2", "table acceleration"),
         "axial_load_n": var(loads.force, "N", "axial load on the nut"),
         "motor_torque_nm": var(loads.motor_torque, "N*m", "motor torque"),
         "motor_speed_rad_s": var(loads.motor_speed, "rad/s", "motor speed")},
        coords={"time": ("time", time[order], {"units": "s", "long_name": "time"})},
        attrs=attrs)
    return out.merge(_phases(loads, start))


#: the phases of a move, by its 8 constant-jerk segments (model/cycle.py, move_segments)
PHASES = ("accelerate", "accelerate", "accelerate", "constant", "decelerate", "decelerate",
          "decelerate", "dwell")
_PHASE_NAMES = ("accelerate", "constant", "decelerate", "dwell")


def _largest(values: np.ndarray, groups: np.ndarray, n: int) -> np.ndarray:
    """Per group, the value of the largest modulus, its sign kept (0 for an empty group)."""
    out = np.zeros(n)
    best = np.full(n, -1.0)
    for g, v in zip(groups, values, strict=True):
        if abs(v) > best[g]:
            best[g], out[g] = abs(v), v
    return out


def _phases(loads, start: np.ndarray) -> xr.Dataset:
    """The cycle phase by phase, as makers' sizing sheets list it: each move's accelerating,
    constant-speed, decelerating and dwell phases (those of zero duration left out), with
    its start and duration [s], its top speed [m/s], and the axial load [N] and motor
    torque [N m] of the largest modulus in it, the torque's RMS over it too."""
    seg = loads.segments
    dt = np.asarray(seg.duration, dtype=float)
    k = np.asarray(loads.segment)
    kind = np.array([_PHASE_NAMES.index(PHASES[j % 8]) for j in range(dt.size)])
    key = (np.arange(dt.size) // 8) * 4 + kind  # move, phase
    keys, first = np.unique(key, return_index=True)
    duration = np.bincount(np.searchsorted(keys, key), weights=dt, minlength=keys.size)
    keep = duration > 0
    group = np.searchsorted(keys, key[k])
    n = keys.size
    w = np.asarray(loads.weight, dtype=float)
    t2 = np.bincount(group, weights=w * np.asarray(loads.motor_torque) ** 2, minlength=n)
    wt = np.bincount(group, weights=w, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(t2 / wt)
    rows = {
        "phase_move": (keys // 4 + 1, "1", "the move the phase belongs to (1 first)"),
        "phase_kind": (np.array(_PHASE_NAMES)[keys % 4], "1", "accelerate, constant, "
                       "decelerate or dwell"),
        "phase_start_s": (start[first], "s", "the phase's start"),
        "phase_duration_s": (duration, "s", "the phase's duration"),
        "phase_speed_m_s": (_largest(np.asarray(loads.speed), group, n), "m/s",
                            "the phase's top table speed (signed)"),
        "phase_axial_load_n": (_largest(np.asarray(loads.force), group, n), "N",
                               "the axial load of the largest modulus in the phase"),
        "phase_motor_torque_nm": (_largest(np.asarray(loads.motor_torque), group, n), "N*m",
                                  "the motor torque of the largest modulus in the phase"),
        "phase_rms_torque_nm": (np.where(wt > 0, rms, np.abs(_largest(
            np.asarray(loads.motor_torque), group, n))), "N*m",
            "the motor torque's RMS over the phase"),
    }
    return xr.Dataset({name: ("phase", np.asarray(v)[keep], {"units": u, "long_name": ln})
                       for name, (v, u, ln) in rows.items()})


def _number(value) -> float:
    return float("nan") if value is None else float(value)
