"""The axis's shared quantities: the leaf that the mechanics and the sizing both read.

The moving mass, the inertias on either side of a transmission, the lead ratio, gravity and
the screw's inertia are each written once here (:func:`table_mass`, :func:`motor_side_inertia`,
:func:`screw_side_inertia`, :func:`lead_ratio`, :data:`GRAVITY`, :func:`screw_inertia`):
Part I's two-mass model (:mod:`.mechanics`) reflects them to the motor, the sizing's load chain
(:mod:`.loads`, :mod:`.sizing`) takes them as :class:`Axis`. The cycle's moves
(:func:`moves_of`) and the axis's acceleration (:func:`axis_acceleration`, Eq. 29's) are here
too. SI units; every function broadcasts over a batch (docs/model.md, "Sizing checks").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .cycle import Moves

__all__ = ["GRAVITY", "Axis", "axis_acceleration", "axis_of", "lead_ratio", "motor_side_inertia",
           "moves_of", "screw_inertia", "screw_side_inertia", "table_mass"]

GRAVITY = 9.80665  # m/s^2


def screw_inertia(diameter, length, density):
    """Screw rotational inertia pi rho L D^4 / 32 [kg*m^2]."""
    return np.pi * density * length * diameter**4 / 32.0


def table_mass(p):
    """M_t without payload [kg]: ``table.mass``, else rho B_tb L_tb H_tb."""
    return np.where(np.isnan(p["table.mass"]),
                    p["table.density"] * p["table.width"] * p["table.length"] * p["table.height"],
                    p["table.mass"])


def motor_side_inertia(p):
    """The rotor's, the coupling's and the stage's motor-side inertia [kg m^2]."""
    return p["motor.inertia"] + p["coupling.inertia"] + p["transmission.motor_side_inertia"]


def screw_side_inertia(p):
    """The screw's and the stage's screw-side inertia [kg m^2], at the screw."""
    return (screw_inertia(p["screw.diameter"], p["screw.length"], p["screw.density"])
            + p["transmission.screw_side_inertia"])


def lead_ratio(p):
    """R = l / 2 pi at the screw [m/rad] (a stage of ratio i makes it R / i at the motor)."""
    return p["screw.lead"] / (2.0 * np.pi)


def axis_acceleration(p):
    """The axis's acceleration a_max [m/s^2] (Eq. 29): ``operation.max_acceleration``, else
    the circle's v^2 / R_i."""
    return np.where(np.isnan(p["operation.max_acceleration"]),
                    p["operation.feed"] ** 2 / p["operation.circle_radius"],
                    p["operation.max_acceleration"])


@dataclass(frozen=True)
class Axis:
    """What the sizing needs of an axis, SI, arrays broadcast over the batch.

    table_mass [kg] (without payload), counterweight [kg], lead_ratio R = l/2pi [m/rad],
    efficiency eta, reverse_efficiency eta', ratio i (motor turns per screw turn),
    transmission_efficiency eta_t, motor_side_inertia (rotor, coupling, motor-side pulley)
    and screw_side_inertia (screw, screw-side pulley) [kg m^2], guide_friction mu,
    guide_resistance f [N], inclination theta [rad], holding_brake (bool), drag_torque [N m]
    at the screw (nut preload, support bearings, seals: against the motion in every moving
    phase, never an axial load), standstill_torque [N m] at the motor in the dwells (NaN:
    the holding torque).
    """

    table_mass: Any
    counterweight: Any
    lead_ratio: Any
    efficiency: Any
    reverse_efficiency: Any
    ratio: Any
    transmission_efficiency: Any
    motor_side_inertia: Any
    screw_side_inertia: Any
    guide_friction: Any
    guide_resistance: Any
    inclination: Any
    holding_brake: Any
    drag_torque: Any = 0.0
    standstill_torque: Any = np.nan

    def gravity_force(self, payload=0.0):
        """(M + payload - m_cw) g sin theta [N]: what the axis must be held against."""
        return ((self.table_mass + payload - self.counterweight) * GRAVITY
                * np.sin(self.inclination))


def axis_of(p) -> Axis:
    """The :class:`Axis` of a batch ``p`` (dotted key -> array)."""
    eta = p["screw.efficiency"]
    return Axis(
        table_mass=table_mass(p), counterweight=p["operation.counterweight"],
        lead_ratio=lead_ratio(p), efficiency=eta,
        reverse_efficiency=np.where(np.isnan(p["screw.reverse_efficiency"]), eta,
                                    p["screw.reverse_efficiency"]),
        ratio=p["transmission.ratio"], transmission_efficiency=p["transmission.efficiency"],
        motor_side_inertia=motor_side_inertia(p), screw_side_inertia=screw_side_inertia(p),
        guide_friction=p["operation.guide_friction"],
        guide_resistance=p["operation.guide_resistance"],
        inclination=p["operation.inclination"], holding_brake=p["operation.holding_brake"],
        drag_torque=p["screw.drag_torque"], standstill_torque=p["operation.standstill_torque"])


def moves_of(p, acceleration) -> Moves:
    """The cycle's moves: the file's ``[[operation.moves]]`` (a 0-d object array in ``p``),
    each value it leaves out taken from ``[operation]``; else one move out and one back.
    ``acceleration`` [m/s^2] is the axis's when neither ``max_acceleration`` nor
    ``acceleration_time`` is given (the circle's v^2/R_i, as in Eq. 29)."""
    held = p.get("operation.moves")  # a 0-d object array holding the tuple of moves
    listed = held.item() if held is not None else ()
    default_length = np.where(np.isnan(p["operation.move_length"]), p["guides.stroke"],
                              p["operation.move_length"])
    base = {"length": default_length, "speed": p["operation.rapid_speed"],
            "dwell": p["operation.dwell"], "axial_load": p["operation.axial_load"],
            "payload": p["operation.payload"],
            "max_acceleration": p["operation.max_acceleration"],
            "acceleration_time": p["operation.acceleration_time"]}
    if listed:
        rows = [{**base, **{k: v for k, v in {
            "length": m.move_length, "speed": m.rapid_speed, "dwell": m.dwell,
            "axial_load": m.axial_load, "payload": m.payload,
            "max_acceleration": m.max_acceleration,
            "acceleration_time": m.acceleration_time}.items() if v is not None}}
            for m in listed]
        if any(m.max_acceleration is not None or m.acceleration_time is not None
               for m in listed):  # a move's own ramp replaces the operation's
            for row, m in zip(rows, listed, strict=True):
                if m.max_acceleration is not None:
                    row["acceleration_time"] = np.nan
                elif m.acceleration_time is not None:
                    row["max_acceleration"] = np.nan
    else:
        rows = [base, {**base, "length": -np.asarray(default_length)}]

    def accel(row):
        a = np.where(np.isnan(row["max_acceleration"]),
                     row["speed"] / row["acceleration_time"], row["max_acceleration"])
        return np.where(np.isnan(a), acceleration, a)

    def column(name, rows=rows):
        return np.stack(np.broadcast_arrays(*(np.asarray(r[name], dtype=float)
                                              for r in rows)), axis=-1)

    jerk = np.where(np.isnan(p["operation.jerk"]), np.inf, p["operation.jerk"])
    return Moves(length=column("length"), speed=column("speed"),
                 acceleration=np.stack(np.broadcast_arrays(*(accel(r) for r in rows)), -1),
                 jerk=np.asarray(jerk)[..., None], dwell=column("dwell"),
                 # a normal force on the guides (a cutting moment's) adds mu N of friction to
                 # the constant-speed segment's axial load
                 axial_load=column("axial_load") + np.asarray(
                     p["operation.guide_friction"] * p["operation.normal_force"])[..., None],
                 payload=column("payload"))
