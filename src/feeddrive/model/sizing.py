"""Axis sizing beyond Part I: the move cycle, its torques and loads, and the makers' checks.

The formulas are those of ball-screw makers' selection guides and servo makers' sizing
procedures (docs/model.md, "Sizing checks"). Every function broadcasts over a batch; an input
that is NaN (a key the design file does not give) makes the metrics that need it NaN.

The move cycle (``operation``): a trapezoidal move of length s at the rapid speed v with
acceleration a, a dwell t_d, then the same move back. If s < v^2/a the move is triangular with
peak speed sqrt(a s). Per phase, the axial force on the nut (table side) is

* acceleration: F = M_t a + F_f + F_a;
* constant speed: F = F_f + F_a;
* deceleration: F = -M_t a + F_f;
* dwell: F = 0 (a horizontal axis),

with F_f = mu M_t g the guide friction and F_a the axial load, and the motor torque is
T = J_1 alpha + F R / eta, so that T_acc = (J_1 + M_t R^2/eta) a/R + T_fric + F_a R/eta.
The way back mirrors the way out, so one half of the cycle gives every peak, RMS and mean.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mechanics import GRAVITY
from .twomass import TwoMass

__all__ = ["MoveCycle", "SizingMetrics", "move_cycle", "rated_life_hours", "sizing_metrics"]


@dataclass(frozen=True)
class MoveCycle:
    """Half a move cycle as four phases (acceleration, constant speed, deceleration, dwell),
    arrays with a trailing phase axis of 4: durations [s], mean table speeds [m/s], axial
    forces on the nut [N] and motor torques [N m]."""

    duration: np.ndarray
    speed: np.ndarray
    force: np.ndarray
    torque: np.ndarray


def move_cycle(two: TwoMass, rapid_speed, acceleration, move_length, dwell, axial_load,
               guide_friction) -> MoveCycle:
    """The phases of half a move cycle (see the module docstring); SI inputs, broadcast."""
    v, a, s = (np.asarray(x, dtype=float) for x in (rapid_speed, acceleration, move_length))
    peak = np.minimum(v, np.sqrt(a * s))  # triangular when s < v^2/a
    t_a = peak / a
    t_c = np.maximum(s - peak**2 / a, 0.0) / np.where(peak > 0, peak, 1.0)
    mass, ratio, eta = two.table_mass, two.lead_ratio, two.efficiency
    f_f = guide_friction * mass * GRAVITY
    zero = np.zeros(np.broadcast_shapes(np.shape(peak), np.shape(mass), np.shape(f_f),
                                        np.shape(axial_load), np.shape(dwell)))
    duration = np.stack(np.broadcast_arrays(t_a + zero, t_c + zero, t_a + zero, dwell + zero),
                        axis=-1)
    speed = np.stack(np.broadcast_arrays(peak / 2 + zero, peak + zero, peak / 2 + zero, zero),
                     axis=-1)
    accel = np.stack(np.broadcast_arrays(a + zero, zero, -a + zero, zero), axis=-1)
    force = np.stack(np.broadcast_arrays(mass * a + f_f + axial_load + zero,
                                         f_f + axial_load + zero, -mass * a + f_f + zero, zero),
                     axis=-1)
    j1 = np.asarray(two.motor_side_inertia)[..., None]
    torque = j1 * accel / np.asarray(ratio)[..., None] + force * (np.asarray(ratio)
                                                                  / np.asarray(eta))[..., None]
    return MoveCycle(duration=duration, speed=speed, force=force, torque=torque)


@dataclass(frozen=True)
class SizingMetrics:
    """The sizing metrics of a batch, SI units (NaN where an input is not given)."""

    peak_torque: np.ndarray        # max |T| over the cycle [N m]
    rms_torque: np.ndarray         # sqrt(sum T^2 t / sum t) over the whole cycle [N m]
    peak_torque_ratio: np.ndarray  # over motor.peak_torque
    rms_torque_ratio: np.ndarray   # over motor.rated_torque
    inertia_ratio: np.ndarray      # (J_screw + J_coupling + M_t R^2) / J_rotor
    motor_speed_ratio: np.ndarray  # motor speed at the rapid speed over motor.max_speed
    screw_speed_ratio: np.ndarray  # screw speed over min(0.8 critical, DN limit)
    buckling_safety: np.ndarray    # P_b over the largest axial force
    static_safety: np.ndarray      # C_0a over the largest axial force
    life_h: np.ndarray             # L10 rated life in hours


def sizing_metrics(p, two: TwoMass, critical_speed, buckling_load,
                   acceleration) -> SizingMetrics:
    """Every sizing check of a batch ``p`` (dotted key -> array).

    ``critical_speed`` [m/s] and ``buckling_load`` [N] are Eqs. 21-22 of the mechanics;
    ``acceleration`` [m/s^2] is the axis's (``operation.max_acceleration``).
    """
    length = np.where(np.isnan(p["operation.move_length"]), p["guides.stroke"],
                      p["operation.move_length"])
    v = p["operation.rapid_speed"]
    cycle = move_cycle(two, v, acceleration, length, p["operation.dwell"],
                       p["operation.axial_load"], p["operation.guide_friction"])
    peak = np.max(np.abs(cycle.torque), axis=-1)
    total = np.sum(cycle.duration, axis=-1)
    rms = np.sqrt(np.sum(cycle.torque**2 * cycle.duration, axis=-1) / total)
    f_max = np.max(np.abs(cycle.force), axis=-1)
    ratio = two.lead_ratio
    omega = v / ratio  # screw (and motor) speed at the rapid speed [rad/s]
    ball = np.where(np.isnan(p["screw.ball_diameter"]), p["screw.diameter"],
                    p["screw.diameter"] + p["screw.ball_diameter"])
    j_rotor = p["motor.inertia"]
    return SizingMetrics(
        peak_torque=peak, rms_torque=rms,
        peak_torque_ratio=peak / p["motor.peak_torque"],
        rms_torque_ratio=rms / p["motor.rated_torque"],
        inertia_ratio=(two.motor_side_inertia - j_rotor + two.table_mass * ratio**2) / j_rotor,
        motor_speed_ratio=omega / p["motor.max_speed"],
        screw_speed_ratio=np.maximum(v / (0.8 * critical_speed), omega * ball / p["screw.dn_limit"]),
        buckling_safety=buckling_load / f_max,
        static_safety=p["screw.static_load_rating"] / f_max,
        life_h=_life_hours(cycle, p["screw.dynamic_load_rating"], p["operation.load_factor"],
                           ratio),
    )


def rated_life_hours(rating, load_factor, mean_load, mean_rpm):
    """L10 life in hours: L = (C_a / (f_w F_m))^3 10^6 revolutions at n_m rpm,
    L_h = L / (60 n_m). C_a and F_m in N."""
    return (rating / (load_factor * mean_load)) ** 3 * 1e6 / (60 * mean_rpm)


def _life_hours(cycle: MoveCycle, rating, load_factor, ratio) -> np.ndarray:
    """L10 life of a cycle: F_m the cubic mean of |F| weighted by revolutions (n_i t_i), at the
    cycle's mean speed (dwell included)."""
    turns = cycle.speed * cycle.duration / (2 * np.pi * np.asarray(ratio)[..., None])  # rev
    mean_load = np.cbrt(np.sum(np.abs(cycle.force) ** 3 * turns, axis=-1) / np.sum(turns, -1))
    mean_rpm = 60 * np.sum(turns, axis=-1) / np.sum(cycle.duration, axis=-1)
    return rated_life_hours(rating, load_factor, mean_load, mean_rpm)
