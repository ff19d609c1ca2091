"""The metric catalogue: every output variable of an evaluation, in one table.

Each :class:`Metric` has its JSON key, SI units, a long name citing its equation, and whether it
has meaning only for a stable closed loop (then it is NaN for an unstable design). The Dataset
attributes, the JSON output, the report, the sweep stores and the NaN-on-unstable rule all read
this table (docs/cli.md lists the keys).
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["CATALOG", "INPUTS", "METRICS", "NAN_ON_UNSTABLE", "SEARCHED", "Metric", "proved"]


class Metric(NamedTuple):
    """One output variable: its key, units, long name, and whether it needs a stable loop."""

    name: str
    units: str
    long_name: str
    needs_stable: bool


_CYCLE = ("operation.rapid_speed", "operation.move_length|guides.stroke")
_DEFORMATION = ("table.width", "table.length", "table.height", "guides.area_moment",
                "guides.stroke")

#: the optional design keys a metric needs ("a|b": either one); NaN names the absent ones
INPUTS: dict[str, tuple[str, ...]] = {
    "abbe_offset_m": ("table.height",),
    "abbe_error_m": ("table.height",),
    "deformation_m": _DEFORMATION,
    "peak_torque_nm": _CYCLE,
    "peak_torque_ratio": (*_CYCLE, "motor.peak_torque"),
    "max_axial_load_n": _CYCLE,
    "buckling_safety": _CYCLE,
    "rms_torque_nm": _CYCLE,
    "rms_torque_ratio": (*_CYCLE, "motor.rated_torque"),
    "motor_speed_ratio": ("operation.rapid_speed", "motor.max_speed"),
    "screw_speed_ratio": ("operation.rapid_speed",),
    "critical_speed_ratio": ("operation.rapid_speed",),
    "dn_ratio": ("operation.rapid_speed", "screw.dn_limit"),
    "static_safety": (*_CYCLE, "screw.static_load_rating"),
    "life_h": (*_CYCLE, "screw.dynamic_load_rating"),
    "life_rev": (*_CYCLE, "screw.dynamic_load_rating"),
    "mean_axial_load_n": _CYCLE,
    "regen_energy_j": _CYCLE,
    "regen_power_w": _CYCLE,
    "peak_regen_power_w": _CYCLE,
    "cycle_time_s": _CYCLE,
    "brake_safety": ("motor.brake_torque",),
    "regen_energy_ratio": (*_CYCLE, "amplifier.regen_energy"),
    "braking_power_ratio": (*_CYCLE, "amplifier.braking_power"),
}


CATALOG: tuple[Metric, ...] = (
    Metric("stable", "1", "closed loop stable (Eq. 12)", False),
    Metric("pole_radius", "1", "largest closed-loop pole modulus (Eq. 12)", False),
    Metric("certified", "1", "every crossing and extremum of the frequency-domain metrics proved "
           "found (search='certified'; an unstable design's verdict is exact)", False),
    Metric("loop_gain_margin_db", "dB", "gain margin of L at the plant input", True),
    Metric("loop_phase_margin_deg", "deg", "phase margin of L at the plant input", True),
    Metric("loop_gain_crossover_rad_s", "rad/s", "gain crossover of L (worst phase margin)", True),
    Metric("loop_phase_crossover_rad_s", "rad/s", "phase crossover of L (worst gain margin)", True),
    Metric("loop_main_crossover_rad_s", "rad/s",
           "lowest gain crossover of L (its main crossover)", True),
    Metric("loop_reduction_margin_db", "dB", "gain reduction margin of L (conditionally stable)", True),
    Metric("modulus_margin", "1", "modulus margin min |1 + L|", True),
    Metric("gain_margin_db", "dB", "gain margin A_m of G_o (Eq. 13a)", True),
    Metric("phase_margin_deg", "deg", "phase margin phi_m of G_o (Eq. 13b)", True),
    Metric("gain_crossover_rad_s", "rad/s", "gain crossover of G_o", True),
    Metric("phase_crossover_rad_s", "rad/s", "phase crossover of G_o", True),
    Metric("bandwidth_rad_s", "rad/s", "bandwidth omega_B (Eq. 16)", True),
    Metric("bandwidth_w_rad_s", "rad/s", "w-plane bandwidth omega_wB (Eq. 15)", True),
    Metric("contour_error_ratio", "1", "circular contour error ratio E_r (Eq. 17)", True),
    Metric("radius_error_m", "m", "radius error R_o - R_i (Eq. 18)", True),
    Metric("max_command_v", "V", "largest torque reference on the circle (Eq. 28a)", True),
    Metric("peak_command_gain_v_per_m", "V/m", "peak of |G_sat| over frequency (Eq. 28b)", True),
    Metric("required_torque_nm", "N*m", "torque for the maximum acceleration (Eq. 29)", False),
    Metric("critical_speed_m_s", "m/s", "critical speed of the screw (Eq. 21)", False),
    Metric("buckling_load_n", "N", "buckling load of the screw (Eq. 22: Euler's n pi^2 E I / "
           "L^2, n = 4 fixed-fixed, 2.046 fixed-supported, 1 supported-supported, 0.25 "
           "fixed-free, on the root diameter; no safety factor, where makers take n = 2 for "
           "fixed-supported and a factor 0.5)", False),
    Metric("abbe_offset_m", "m", "Abbe offset D_a (Eq. 19)", False),
    Metric("abbe_error_m", "m", "Abbe error D_a alpha_a (Eq. 19)", False),
    Metric("deformation_m", "m", "table deformation on the guides (Eq. 27)", False),
    Metric("torsional_stiffness_nm_per_rad", "N*m/rad", "torsional stiffness K_theta (Eq. 3)", False),
    Metric("axial_stiffness_n_per_m", "N/m", "axial stiffness K_l (Eq. 5)", False),
    Metric("equivalent_stiffness_n_per_m", "N/m", "equivalent stiffness K_eq (Eq. 6)", False),
    Metric("motor_side_inertia_kg_m2", "kg*m^2", "motor-side inertia J_1", False),
    Metric("plant_a1", "1/s", "G_m denominator a1 (Eq. 7, c = 0)", False),
    Metric("plant_a2", "1/s^2", "G_m denominator a2 (Eq. 7, c = 0)", False),
    Metric("plant_a3", "1/s^3", "G_m denominator a3 (Eq. 7, c = 0)", False),
    Metric("plant_b1", "m/(V*s^4)", "G_m numerator b1 (Eq. 7, c = 0)", False),
    Metric("peak_torque_nm", "N*m", "largest motor torque of the duty cycle", False),
    Metric("rms_torque_nm", "N*m", "RMS motor torque of the duty cycle, dwells included", False),
    Metric("peak_torque_ratio", "1", "largest motor torque over the peak torque available at "
           "its speed (motor.peak_torque_curve, else motor.peak_torque)", False),
    Metric("rms_torque_ratio", "1", "RMS torque over motor.rated_torque", False),
    Metric("inertia_ratio", "1", "load inertia at the motor shaft over rotor inertia", False),
    Metric("load_inertia_kgm2", "kg*m^2", "load inertia at the motor shaft, rotor excluded",
           False),
    Metric("motor_speed_ratio", "1", "motor speed at the rapid speed over motor.max_speed", False),
    Metric("screw_speed_ratio", "1", "screw speed over its permissible speed: the larger of "
           "critical_speed_ratio and dn_ratio (the first alone without a DN limit)", False),
    Metric("critical_speed_ratio", "1", "the cycle's top screw speed over 0.8 of the critical "
           "speed (Eq. 21)", False),
    Metric("dn_ratio", "1", "the cycle's top screw speed times the pitch-circle diameter "
           "over screw.dn_limit", False),
    Metric("buckling_safety", "1", "buckling load (Eq. 22, Euler's, no factor: see "
           "buckling_load_n) over the largest axial load", False),
    Metric("static_safety", "1", "static load rating C_0a over the largest axial load", False),
    Metric("max_axial_load_n", "N", "largest axial load on the nut over the cycle", False),
    Metric("mean_axial_load_n", "N", "cubic-mean axial load F_m over the distance (the larger "
           "direction for a nut without preload)", False),
    Metric("life_rev", "1", "rated life L10 of the screw in revolutions", False),
    Metric("life_h", "h", "rated life L10 of the screw", False),
    Metric("friction_torque_nm", "N*m", "motor torque at constant speed forward, no axial load",
           False),
    Metric("holding_torque_nm", "N*m", "motor torque that holds the axis at rest (gravity)",
           False),
    Metric("brake_safety", "1", "motor.brake_torque over the holding torque", False),
    Metric("regen_energy_j", "J", "energy the motor returns to the drive per cycle", False),
    Metric("regen_power_w", "W", "regenerated energy over the cycle time", False),
    Metric("peak_regen_power_w", "W", "largest regenerative power of the cycle", False),
    Metric("regen_energy_ratio", "1", "largest regenerated energy of one move over "
           "amplifier.regen_energy", False),
    Metric("braking_power_ratio", "1", "mean regenerative power over amplifier.braking_power",
           False),
    Metric("cycle_time_s", "s", "time of one duty cycle, dwells included", False),
    Metric("resonance_ratio", "1", "natural frequency over the bandwidth omega_B", True),
    Metric("natural_frequency_rad_s", "rad/s", "undamped two-mass natural frequency", False),
)

#: key -> (units, long_name), the public form (``fd.METRICS``)
METRICS: dict[str, tuple[str, str]] = {m.name: (m.units, m.long_name) for m in CATALOG}

#: the metrics that are NaN for an unstable closed loop (frequency-domain ones)
NAN_ON_UNSTABLE: tuple[str, ...] = tuple(m.name for m in CATALOG if m.needs_stable)

#: the metrics the frequency search finds (crossings and extrema over frequency, Eqs. 13-16,
#: 28b): proved right only where ``certified`` is True. The circle's predictions (Eqs. 17-18,
#: 28a) are evaluated at one frequency and need no search.
SEARCHED: tuple[str, ...] = (
    "loop_gain_margin_db", "loop_phase_margin_deg", "loop_gain_crossover_rad_s",
    "loop_phase_crossover_rad_s", "loop_main_crossover_rad_s", "loop_reduction_margin_db",
    "modulus_margin", "gain_margin_db", "phase_margin_deg", "gain_crossover_rad_s",
    "phase_crossover_rad_s", "bandwidth_rad_s", "bandwidth_w_rad_s",
    "peak_command_gain_v_per_m", "resonance_ratio")


def proved(metric: str, certified):
    """Where a value of ``metric`` counts, the one rule of ``check`` and the optimiser's
    constraints: everywhere for a metric the frequency search does not find; only where the
    design is ``certified`` for one it does (a margin the search could not prove is no
    margin, whatever it reads). ``certified`` None (a store written before designs carried
    the flag): everywhere. Returns True or ``certified`` itself (an array broadcasts)."""
    if metric not in SEARCHED or certified is None:
        return True
    return certified
