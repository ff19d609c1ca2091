"""Mechanical subsystem: stiffness chain, inertias and the static requirements (Section 2, 3).

Every function takes numpy arrays (or floats) in SI units and broadcasts, so one call serves a
single design or a whole batch. Equation numbers are the paper's (Kim & Chung, Part I); the
corrections marked *fix* are those of docs/model.md. :func:`derive` reduces a batch to its
:class:`~feeddrive.model.twomass.TwoMass` parameters and the static requirements.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..design.batch import NUT_POSITION, PAYLOAD, make_batch
from ..design.schema import Design
from .axis import (
    GRAVITY,
    axis_acceleration,
    axis_of,
    lead_ratio,
    motor_side_inertia,
    moves_of,
    screw_side_inertia,
    table_mass,
)
from .drive import current_loop_of
from .loads import CycleLoads, cycle_loads, mean_load
from .twomass import TwoMass

__all__ = [
    "BUCKLING_FACTOR",
    "MODE_FACTOR",
    "Mechanics",
    "abbe_offset",
    "axial_stiffness",
    "buckling_load",
    "coupling_stiffness",
    "critical_speed",
    "derive",
    "equivalent_stiffness",
    "nut_stiffness",
    "screw_axial_stiffness",
    "table_deformation",
    "torsional_stiffness",
    "two_mass_of",
]

#: lambda of Eq. 20 for each mounting (first bending mode of a beam)
MODE_FACTOR = {"fixed-fixed": 4.730, "fixed-supported": 3.927,
               "supported-supported": np.pi, "fixed-free": 1.875}
#: end-fixity factor n of Eq. 22 (Euler buckling)
BUCKLING_FACTOR = {"fixed-fixed": 4.0, "fixed-supported": 2.046,
                   "supported-supported": 1.0, "fixed-free": 0.25}


def torsional_stiffness(diameter, length, shear_modulus, coupling_stiffness):
    """Eq. 3: K_theta [N*m/rad] of screw torsion in series with the coupling; ``length`` is
    the twisted length, the motor end to the nut (the whole screw at Part I's point)."""
    k_screw = np.pi * shear_modulus * diameter**4 / (32.0 * length)
    return 1.0 / (1.0 / k_screw + 1.0 / coupling_stiffness)


def coupling_stiffness(diameter, length, shear_modulus):
    """Eq. 3's coupling term from its geometry: pi G_cp D_cp^4 / (32 L_cp) [N*m/rad]."""
    return np.pi * shear_modulus * diameter**4 / (32.0 * length)


def axial_stiffness(diameter, length, elastic_modulus, nut_stiffness, support_stiffness,
                    screw_stiffness=None):
    """Eq. 5: K_l [N/m], screw tension/compression, nut and two support-bearing sets in series;
    ``screw_stiffness`` replaces Part I's screw term pi E D^2 / (4 L) where given
    (:func:`screw_axial_stiffness` at a nut position)."""
    k_screw = (np.pi * elastic_modulus * diameter**2 / (4.0 * length) if screw_stiffness is None
               else screw_stiffness)
    return 1.0 / (1.0 / k_screw + 1.0 / nut_stiffness + 1.0 / (2.0 * support_stiffness))


def screw_axial_stiffness(area_diameter, length, elastic_modulus, mounting, nut_position):
    """The screw's axial stiffness K_bs [N/m] with the nut at x from the motor-side (fixed)
    bearing (docs/robust.md, MODEL "The axis as it runs"), A = pi d^2 / 4:

    * fixed-fixed (thrust at both ends): the two spans x and L - x in parallel,
      A E L / (x (L - x)), least at the middle, 4 A E / L;
    * the other mountings (thrust at the motor end only): A E / x.

    ``nut_position`` NaN gives Part I's term of Eq. 5, A E / L (the nut at the far end)."""
    x = np.where(np.isnan(nut_position), length, nut_position)
    area_e = np.pi * area_diameter**2 / 4.0 * elastic_modulus
    both = np.asarray(mounting) == "fixed-fixed"
    with np.errstate(divide="ignore"):  # x = L is Part I's point only where x is not given
        fixed_fixed = area_e * length / (x * (length - x))
    return np.where(both & ~np.isnan(nut_position), fixed_fixed, area_e / x)


def equivalent_stiffness(lead_ratio, efficiency, k_theta, k_axial):
    """Eq. 6 (*fix*): K_eq = (R^2/(eta K_theta) + 1/K_l)^-1 [N/m], the series spring at the table."""
    return 1.0 / (lead_ratio**2 / (efficiency * k_theta) + 1.0 / k_axial)


def critical_speed(diameter, lead, length, elastic_modulus, density, mode_factor):
    """Eqs. 20-21: V_c = (lambda^2/(8 pi)) (D l / L^2) sqrt(E/rho) [m/s]."""
    return mode_factor**2 / (8.0 * np.pi) * diameter * lead / length**2 * np.sqrt(
        elastic_modulus / density)


def buckling_load(diameter, length, elastic_modulus, fixity):
    """Eq. 22 (*fix*): P_b = n pi^2 E I / L^2 with I = pi D^4/64 [N]."""
    inertia = np.pi * diameter**4 / 64.0
    return fixity * np.pi**2 * elastic_modulus * inertia / length**2


def abbe_offset(table_height, screw_diameter):
    """Eq. 19: D_a = H_tb + D_bs/2 [m]."""
    return table_height + screw_diameter / 2.0


def table_deformation(width, length, height, table_modulus, guide_modulus, guide_moment,
                      stroke, load):
    """Eqs. 23-27: deflection delta_c [m] of the table on its guides under ``load`` [N].

    The guides are an elastic foundation of modulus k_e = 9 E_lg I_lg / (B_tb L_str^3) [N/m^2];
    the table is a beam of I_tb = L_tb H_tb^3 / 12 and width B_tb.
    """
    k_e = 9.0 * guide_modulus * guide_moment / (width * stroke**3)
    i_tb = length * height**3 / 12.0
    beta = (k_e / (4.0 * table_modulus * i_tb)) ** 0.25
    bb = beta * width
    shape = (2.0 + np.cos(bb) + np.cosh(bb)) / (np.sin(bb) + np.sinh(bb))
    return beta / (2.0 * k_e) * shape * load


@dataclass(frozen=True)
class Mechanics:
    """What the mechanics of a batch come to: the two-mass parameters and the static
    requirements, arrays broadcastable to the batch shape, SI units."""

    two_mass: TwoMass
    torsional_stiffness: np.ndarray  # K_theta, Eq. 3 [N m/rad]
    axial_stiffness: np.ndarray      # K_l, Eq. 5 [N/m]
    critical_speed: np.ndarray       # V_c, Eq. 21 [m/s]
    buckling_load: np.ndarray        # P_b, Eq. 22 [N]
    abbe_offset: np.ndarray          # D_a, Eq. 19 [m]
    abbe_error: np.ndarray           # D_a alpha_a, Eq. 19 [m]
    deformation: np.ndarray          # delta_c, Eq. 27 [m]
    required_torque: np.ndarray      # tau_max, Eq. 29 [N m]
    acceleration: np.ndarray         # a_max, the axis's acceleration [m/s^2]
    #: the profile's cycle loads where a nut's stiffness rule read them (the sizing reuses
    #: them), else None
    cycle_loads: CycleLoads | None = None


def derive(p: Mapping[str, np.ndarray], reference_diameter) -> Mechanics:
    """All mechanical quantities of a batch, in SI units (Section 2, Eqs. 3-6, 19-27, 29).

    Parameters
    ----------
    p : mapping of str to ndarray
        A batch's values (dotted key -> array, :func:`feeddrive.design.make_batch`).
    reference_diameter : float or ndarray
        The diameter [m] at which the file gives K_nt and K_sb; with
        ``screw.scale_stiffness_with_diameter`` they scale by D_bs / reference_diameter.

    Returns
    -------
    Mechanics
        The two-mass parameters (:class:`~feeddrive.model.twomass.TwoMass`) and the static
        requirements (critical speed, buckling load, Abbe error, deformation, Eq. 29's
        torque), each on the broadcast shape of the keys it depends on. See docs/model.md,
        "Mechanics".
    """
    d = p["screw.diameter"]
    lead = p["screw.lead"]
    length = p["screw.length"]
    scale = np.where(p["screw.scale_stiffness_with_diameter"], d / reference_diameter, 1.0)
    k_cp = np.where(np.isnan(p["coupling.torsional_stiffness"]),
                    coupling_stiffness(p["coupling.diameter"], p["coupling.length"],
                                       p["coupling.shear_modulus"]),
                    p["coupling.torsional_stiffness"])
    x = p.get(NUT_POSITION, np.nan)  # an envelope's point; NaN: Part I's
    k_theta = torsional_stiffness(d, np.where(np.isnan(x), length, x), p["screw.shear_modulus"],
                                  k_cp)
    k_theta = np.where(np.isnan(p["transmission.torsional_stiffness"]), k_theta,
                       1.0 / (1.0 / k_theta + 1.0 / p["transmission.torsional_stiffness"]))
    accel = axis_acceleration(p)
    # at a nut position, the makers' area: on the root diameter where it is given
    area_d = np.where(np.isnan(x) | np.isnan(p["screw.root_diameter"]), d,
                      p["screw.root_diameter"])
    k_screw = screw_axial_stiffness(area_d, length, p["screw.elastic_modulus"],
                                    p["screw.mounting"], x)
    k_nut, loads = nut_stiffness(p, accel)
    k_axial = axial_stiffness(d, length, p["screw.elastic_modulus"], k_nut * scale,
                              p["screw.support_stiffness"] * scale, k_screw)
    two_mass = _two_mass(p, k_theta, k_axial)
    mass, ratio, j1 = two_mass.table_mass, two_mass.lead_ratio, two_mass.motor_side_inertia
    mounting = p["screw.mounting"]
    # makers compute the critical speed and buckling on the thread's root diameter
    core = np.where(np.isnan(p["screw.root_diameter"]), d, p["screw.root_diameter"])
    offset = abbe_offset(p["table.height"], d)
    load = p["operation.vertical_load"] + mass * GRAVITY
    return Mechanics(
        two_mass=two_mass,
        torsional_stiffness=k_theta,
        axial_stiffness=k_axial,
        critical_speed=critical_speed(core, lead, _or_length(p, "screw.critical_length"),
                                      p["screw.elastic_modulus"], p["screw.density"],
                                      _lookup(mounting, MODE_FACTOR)),
        buckling_load=buckling_load(core, _or_length(p, "screw.buckling_length"),
                                    p["screw.elastic_modulus"],
                                    _lookup(mounting, BUCKLING_FACTOR)),
        abbe_offset=offset,
        abbe_error=offset * p["operation.angular_error"],
        deformation=table_deformation(p["table.width"], p["table.length"], p["table.height"],
                                      p["table.elastic_modulus"], p["guides.elastic_modulus"],
                                      p["guides.area_moment"], p["guides.stroke"], load),
        # Eq. 29: tau = J_eq a / R with J_eq = J_1 + M_t R^2 (R and J_1 at the motor)
        required_torque=(j1 + mass * ratio**2) * accel / ratio,
        acceleration=accel,
        cycle_loads=loads,
    )


def nut_stiffness(p: Mapping[str, np.ndarray], acceleration
                  ) -> tuple[np.ndarray, CycleLoads | None]:
    """K_nt [N/m] as ``screw.nut_stiffness_rule`` reads ``screw.nut_stiffness``: as given, or by
    HIWIN's rule for its table values (catalogue section 3.7.7): a preloaded nut
    0.8 K (F_pr / (0.1 C_a))^(1/3), a single nut 0.8 K (F / (0.28 C_a))^(1/3) under the axial
    load F, here the cycle's mean axial load F_m (the table value where the cycle is not
    given). F_pr defaults to the table's 0.1 C_a; without C_a the value is taken as given.
    Returns K_nt and the cycle's loads where the rule read them (None where no rule did)."""
    k = p["screw.nut_stiffness"]
    rule = np.asarray(p["screw.nut_stiffness_rule"])
    if not np.any(rule != "given"):
        return k, None
    rating = p["screw.dynamic_load_rating"]
    preload = np.where(np.isnan(p["screw.preload"]), 0.1 * rating, p["screw.preload"])
    preloaded = 0.8 * k * np.cbrt(preload / (0.1 * rating))
    with np.errstate(invalid="ignore", divide="ignore"):
        loads = cycle_loads(moves_of(p, acceleration), axis_of(p))
        f_m = mean_load(loads, False)
    single = np.where(np.isnan(f_m), k, 0.8 * k * np.cbrt(f_m / (0.28 * rating)))
    ruled = np.where(rule == "hiwin-preloaded", preloaded,
                     np.where(rule == "hiwin-single", single, k))
    return np.where(np.isnan(rating), k, ruled), loads  # no rating: the rule cannot apply


def two_mass_of(design: Design) -> TwoMass:
    """The two-mass parameters of one design (Eq. 7; docs/model.md, "Mechanics").

    Parameters
    ----------
    design : Design
        A validated design.

    Returns
    -------
    TwoMass
        J_1 [kg m^2], M_t [kg], R [m/rad], eta, K_eq [N/m], B [N m s/rad], B_t [N s/m], c
        [N s/m] and K_t per volt [N m/V], as 0-d float arrays.
    """
    batch = make_batch(design)
    two = derive(batch.values, batch.reference_diameter).two_mass
    return two.broadcast_to(())


def _two_mass(p: Mapping[str, np.ndarray], k_theta, k_axial) -> TwoMass:
    """The two-mass parameters: K_eq (Eq. 6), J_1, M_t and the amplifier's torque per volt.

    The moving mass is the table's plus the payload (an envelope point's where given) and a
    counterweight's. A gear or belt
    stage of ratio i reflects the screw side to the motor (docs/model.md, "Transmission"):
    R becomes R/i and the screw side's inertia J/i^2; K_theta (screw torsion, coupling and
    the stage's own stiffness, all taken at the screw) reflects as K_theta/i^2, so that its
    share of Eq. 6, R^2/K_theta, is the same at either shaft; eta becomes eta eta_t.
    """
    i = p["transmission.ratio"]
    eta = p["screw.efficiency"] * p["transmission.efficiency"]
    ratio = lead_ratio(p) / i
    point = p.get(PAYLOAD, np.nan)  # an envelope's payload, in place of operation.payload
    payload = np.where(np.isnan(point), p["operation.payload"], point)
    mass = table_mass(p) + payload + p["operation.counterweight"]
    voltage = p["amplifier.mode"] == "voltage"
    k_t = p["motor.torque_constant"]
    j1 = _measured(p["measured.motor_side_inertia"],
                   motor_side_inertia(p) + screw_side_inertia(p) / i**2)
    # a measured mode omega_n sets K_eq = omega_n^2 / (1/M_t + R^2/(eta J_1))
    from_mode = p["measured.natural_frequency"] ** 2 / (1.0 / mass + ratio**2 / (eta * j1))
    k_eq = _measured(p["measured.equivalent_stiffness"],
                     _measured(from_mode, equivalent_stiffness(ratio, eta, k_theta / i**2,
                                                               k_axial)))
    return TwoMass(
        motor_side_inertia=j1,
        table_mass=mass,
        lead_ratio=ratio,
        efficiency=eta,
        equivalent_stiffness=k_eq,
        motor_damping=p["motor.damping"] + np.where(
            voltage, k_t * p["motor.back_emf_constant"] / p["amplifier.resistance"], 0.0),
        table_damping=p["table.damping"],
        structural_damping=p["structure.damping"],
        torque_per_volt=np.where(voltage, k_t / p["amplifier.resistance"],
                                 k_t * p["amplifier.gain"]),
        current_loop=current_loop_of(p),
    )


def _or_length(p: Mapping[str, np.ndarray], key: str) -> np.ndarray:
    """A length of its own where the design gives one (``screw.critical_length``,
    ``screw.buckling_length``: the makers' spans), else ``screw.length``."""
    return np.where(np.isnan(p[key]), p["screw.length"], p[key])


def _measured(measured: np.ndarray, computed: np.ndarray) -> np.ndarray:
    """A measured value where the design gives one (not NaN), else the computed one."""
    return np.where(np.isnan(measured), computed, measured)


def _lookup(choice: np.ndarray, table: dict[str, float]) -> np.ndarray:
    choice = np.asarray(choice)
    out = np.full(choice.shape, np.nan)
    for name, value in table.items():
        out = np.where(choice == name, value, out)
    return out
