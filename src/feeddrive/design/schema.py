"""The design file: TOML with units, validated by pydantic into SI floats.

A design is a handful of sections (``screw``, ``motor``, ``controller`` ...). Every value has a
dotted key, ``section.field``, used by ``--set``, ``vary``, sweep grids and Dataset coordinates.
Quantities may be SI numbers or strings with units ("25 mm", "400 N/um"); pint converts them at
this edge, so everything past :func:`load_design` is plain SI floats.
"""

from __future__ import annotations

import difflib
import math
from functools import cached_property
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..errors import DesignError
from .units import number_or_text, to_si

__all__ = [
    "BOUND_OPS",
    "SECTION_MODELS",
    "STRUCTURED",
    "Amplifier",
    "Controller",
    "Coupling",
    "Design",
    "Drive",
    "Envelope",
    "Friction",
    "Guides",
    "Measured",
    "Motor",
    "Mounting",
    "Move",
    "Operation",
    "Screw",
    "Sensors",
    "Structure",
    "Table",
    "Transmission",
    "bounds",
    "design_keys",
    "parse_points",
    "key_info",
    "split_key",
    "suggest",
]

Mounting = Literal["fixed-fixed", "fixed-supported", "supported-supported", "fixed-free"]


def _quantity(unit: str, default: Any = ..., *, gt: float | None = None,
              ge: float | None = None, lt: float | None = None, le: float | None = None,
              doc: str = "") -> Any:
    """A quantity field: stored in SI ``unit``, finite, with optional bounds."""
    return Field(default, gt=gt, ge=ge, lt=lt, le=le, allow_inf_nan=False, description=doc,
                 json_schema_extra={"unit": unit})



class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    section: ClassVar[str] = ""

    @model_validator(mode="before")
    @classmethod
    def _units(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            raise DesignError(cls.section, f"expected a table [{cls.section}], got {data!r}")
        out = dict(data)
        for name, value in data.items():
            field = cls.model_fields.get(name)
            if field is None or value is None:
                continue
            unit = (field.json_schema_extra or {}).get("unit")
            if unit is not None:
                out[name] = to_si(value, unit, f"{cls.section}.{name}")
        return out


def _given_or_derivable(model: _Section, key: str, parts: tuple[str, ...]) -> None:
    """``key`` must be given, or every one of ``parts`` it is computed from."""
    if getattr(model, key) is not None:
        return
    missing = [p for p in parts if getattr(model, p) is None]
    if missing:
        sec = model.section
        raise DesignError(f"{sec}.{key}", "missing required key (or give "
                          + ", ".join(f"{sec}.{p}" for p in parts) + "; missing: "
                          + ", ".join(f"{sec}.{p}" for p in missing) + ")")


class Screw(_Section):
    section: ClassVar[str] = "screw"
    model: str | None = Field(None, description="catalogue model that fills this section")
    diameter: float = _quantity("m", gt=0, doc="D_bs, nominal screw diameter")
    lead: float = _quantity("m", gt=0, doc="l, screw lead")
    length: float = _quantity("m", gt=0, doc="L_bs, screw length between supports")
    efficiency: float = _quantity("", 0.9, gt=0, le=1, doc="eta, screw efficiency")
    elastic_modulus: float = _quantity("Pa", 206e9, gt=0, doc="E_bs")
    shear_modulus: float = _quantity("Pa", 79.3e9, gt=0, doc="G_bs")
    density: float = _quantity("kg/m^3", 7850.0, gt=0, doc="rho_bs")
    nut_stiffness: float = _quantity("N/m", gt=0, doc="K_nt at the file's diameter")
    support_stiffness: float = _quantity("N/m", gt=0, doc="K_sb per bearing set")
    mounting: Mounting = "fixed-fixed"
    scale_stiffness_with_diameter: bool = True
    stiffness_diameter: float | None = _quantity(
        "m", None, gt=0, doc="diameter at which K_nt and K_sb are given (default: the diameter "
        "written in the file, kept when --set or vary changes screw.diameter)")
    dynamic_load_rating: float | None = _quantity("N", None, gt=0,
                                                  doc="C_a, basic dynamic load rating")
    static_load_rating: float | None = _quantity("N", None, gt=0,
                                                 doc="C_0a, basic static load rating")
    ball_diameter: float | None = _quantity("m", None, gt=0, doc="ball diameter")
    dn_limit: float | None = _quantity("m/s", None, gt=0, doc="DN limit, e.g. '70000 mm*rpm'")
    root_diameter: float | None = _quantity(
        "m", None, gt=0, doc="d_1, the thread's root (core) diameter: critical speed and "
        "buckling use it (default: the nominal diameter)")
    pitch_circle_diameter: float | None = _quantity(
        "m", None, gt=0, doc="ball pitch-circle diameter, for the DN limit (default: nominal)")
    reverse_efficiency: float | None = _quantity(
        "", None, gt=0, le=1, doc="eta', where the load drives the screw (default: efficiency)")
    nut_stiffness_rule: Literal["given", "hiwin-preloaded", "hiwin-single"] = Field(
        "given", description="how K_nt is read: 'given' as it is; the maker's rule for a "
        "table value at a preload of 10 % C_a ('hiwin-preloaded': 0.8 K (F_pr / 0.1 C_a)^(1/3)) "
        "or at a load of 30 % C_a without preload ('hiwin-single': 0.8 K (F_m / 0.28 C_a)^(1/3),"
        " F_m the cycle's mean axial load)")
    preload: float | None = _quantity(
        "N", None, ge=0, doc="nut preload; a preloaded nut's F_m takes both load directions "
        "together (absent or 0: a nut without preload, F_m per direction)")
    drag_torque: float = _quantity(
        "N*m", 0.0, ge=0, doc="the screw's drag torque (nut preload, support bearings, seals) "
        "at the screw: against the motion in every moving phase, never an axial load")
    buckling_length: float | None = _quantity(
        "m", None, gt=0, doc="the nut-to-thrust-bearing distance for buckling (Eq. 22; "
        "default: screw.length)")
    critical_length: float | None = _quantity(
        "m", None, gt=0, doc="the unsupported length for the critical speed (Eqs. 20-21; "
        "default: screw.length)")

    @model_validator(mode="after")
    def _root_inside(self) -> Screw:
        if self.root_diameter is not None and self.root_diameter > self.diameter:
            raise DesignError("screw.root_diameter", f"must not exceed screw.diameter "
                              f"({self.root_diameter} m > {self.diameter} m)")
        return self

    @property
    def reference_diameter(self) -> float:
        """The diameter K_nt and K_sb refer to; they scale by diameter / this (Eq. 5)."""
        return self.stiffness_diameter if self.stiffness_diameter is not None else self.diameter


class Coupling(_Section):
    section: ClassVar[str] = "coupling"
    torsional_stiffness: float | None = _quantity("N*m/rad", None, gt=0, doc="K_cp")
    diameter: float | None = _quantity("m", None, gt=0, doc="D_cp, when K_cp is not given")
    length: float | None = _quantity("m", None, gt=0, doc="L_cp, when K_cp is not given")
    shear_modulus: float | None = _quantity("Pa", None, gt=0, doc="G_cp, when K_cp is not given")
    inertia: float = _quantity("kg*m^2", 0.0, ge=0, doc="coupling inertia")

    @model_validator(mode="after")
    def _stiffness_given(self) -> Coupling:
        _given_or_derivable(self, "torsional_stiffness", ("diameter", "length", "shear_modulus"))
        return self


class Motor(_Section):
    section: ClassVar[str] = "motor"
    model: str | None = Field(None, description="catalogue model that fills this section")
    inertia: float = _quantity("kg*m^2", gt=0, doc="rotor inertia")
    torque_constant: float = _quantity("N*m/A", gt=0, doc="K_t of the motor")
    damping: float = _quantity("N*m*s/rad", 0.0, ge=0, doc="B_m")
    peak_torque: float | None = _quantity("N*m", None, gt=0, doc="peak torque")
    max_speed: float | None = _quantity("rad/s", None, gt=0, doc="maximum speed")
    rated_torque: float | None = _quantity("N*m", None, gt=0, doc="rated (continuous) torque")
    back_emf_constant: float = _quantity("V*s/rad", 0.0, ge=0, doc="K_emf")
    brake_torque: float | None = _quantity("N*m", None, gt=0, doc="holding brake's torque")
    resistance: float | None = _quantity(
        "ohm", None, gt=0, doc="winding resistance per phase (star; half the line-line value): "
        "3 I^2 R with I = T / K_t is the copper loss taken off the regenerated energy")
    peak_torque_curve: tuple[tuple[float, float], ...] | None = Field(
        None, description="peak torque against speed, [[speed, torque], ...] by rising speed; "
        "0 beyond its last speed")

    @field_validator("peak_torque_curve", mode="before")
    @classmethod
    def _curve(cls, value: Any) -> Any:
        key = "motor.peak_torque_curve"
        if value is None:
            return None
        if not isinstance(value, (list, tuple)) or len(value) < 2 or not all(
                isinstance(row, (list, tuple)) and len(row) == 2 for row in value):
            raise DesignError(key, "expected a list of at least two [speed, torque] pairs")
        rows = tuple((to_si(w, "rad/s", key), to_si(t, "N*m", key)) for w, t in value)
        speeds = [w for w, _ in rows]
        if any(b <= a for a, b in zip(speeds, speeds[1:], strict=False)) or speeds[0] < 0:
            raise DesignError(key, "speeds must be >= 0 and rise from pair to pair")
        if any(not (t >= 0) or not math.isfinite(t) for _, t in rows):
            raise DesignError(key, "torques must be finite and >= 0")
        return rows


class Amplifier(_Section):
    section: ClassVar[str] = "amplifier"
    mode: Literal["current", "voltage"] = "current"
    gain: float = _quantity("A/V", 1.0, gt=0, doc="current mode: torque = K_t * gain * V_s")
    resistance: float = _quantity("ohm", 1.0, gt=0, doc="voltage mode: torque = K_t / R_a * V_s")
    max_command: float = _quantity("V", 10.0, gt=0, doc="saturation limit of V_s")
    regen_energy: float | None = _quantity(
        "J", None, gt=0, doc="regenerated energy the drive absorbs per stop (its capacitors)")
    braking_power: float | None = _quantity("W", None, gt=0,
                                            doc="braking resistor's continuous power")
    saturate: bool = Field(False, description="clip V_s at max_command in time simulations")


class Table(_Section):
    section: ClassVar[str] = "table"
    mass: float | None = _quantity("kg", None, gt=0, doc="M_t, table plus workpiece")
    damping: float = _quantity("N*s/m", 0.0, ge=0, doc="B_t")
    width: float | None = _quantity("m", None, gt=0, doc="B_tb")
    length: float | None = _quantity("m", None, gt=0, doc="L_tb")
    height: float | None = _quantity("m", None, gt=0, doc="H_tb")
    density: float | None = _quantity("kg/m^3", None, gt=0, doc="rho_tb")
    elastic_modulus: float = _quantity("Pa", 206e9, gt=0, doc="E_tb")

    @model_validator(mode="after")
    def _mass_given(self) -> Table:
        _given_or_derivable(self, "mass", ("width", "length", "height", "density"))
        return self


class Guides(_Section):
    section: ClassVar[str] = "guides"
    elastic_modulus: float = _quantity("Pa", 206e9, gt=0, doc="E_lg")
    area_moment: float | None = _quantity("m^4", None, gt=0, doc="I_lg")
    stroke: float | None = _quantity("m", None, gt=0, doc="L_str")


class Structure(_Section):
    section: ClassVar[str] = "structure"
    damping: float = _quantity("N*s/m", 0.0, ge=0, doc="c, structural damper across K_eq")


class Friction(_Section):
    """Friction for time simulations (the frequency-domain analysis is linear)."""

    section: ClassVar[str] = "friction"
    table_coulomb: float = _quantity("N", 0.0, ge=0, doc="Coulomb friction at the table")
    table_static: float = _quantity("N", 0.0, ge=0, doc="static (breakaway) friction at the "
                                    "table; 0 means equal to the Coulomb level")
    stribeck_velocity: float = _quantity("m/s", 1e-3, gt=0, doc="Stribeck velocity of the table friction")
    motor_coulomb: float = _quantity("N*m", 0.0, ge=0, doc="Coulomb friction torque at the motor")


class Transmission(_Section):
    section: ClassVar[str] = "transmission"
    backlash: float = _quantity("m", 0.0, ge=0, doc="total backlash between nut and table (a dead zone)")
    ratio: float = _quantity("", 1.0, gt=0, doc="i, motor turns per screw turn (gear or belt)")
    efficiency: float = _quantity("", 1.0, gt=0, le=1, doc="eta_t of the gear or belt stage")
    motor_side_inertia: float = _quantity("kg*m^2", 0.0, ge=0,
                                          doc="pulley or gear on the motor shaft")
    screw_side_inertia: float = _quantity("kg*m^2", 0.0, ge=0,
                                          doc="pulley or gear on the screw")
    torsional_stiffness: float | None = _quantity(
        "N*m/rad", None, gt=0, doc="the stage's stiffness seen at the screw, in series with "
        "the coupling (absent: rigid)")


class Sensors(_Section):
    section: ClassVar[str] = "sensors"
    motor_counts_per_rev: float = _quantity("", 0.0, ge=0, doc="encoder counts per revolution (0: ideal)")
    scale_resolution: float = _quantity("m", 0.0, ge=0, doc="linear scale resolution (0: ideal)")
    noise_std: float = _quantity("m", 0.0, ge=0, doc="white measurement noise on each position sensor")


class Controller(_Section):
    section: ClassVar[str] = "controller"
    sampling_period: float = _quantity("s", gt=0, doc="T_s")
    kp: float = _quantity("1/s", gt=0, doc="K_p, position P gain")
    kv: float = _quantity("V*s/m", gt=0, doc="K_v, velocity P gain")
    ki: float = _quantity("", 0.0, ge=0, doc="K_i, integral gain")
    tau_vi: float = _quantity("s", gt=0, doc="tau_vi, integral time constant")
    kf: float = _quantity("", 0.0, ge=0, doc="K_f, velocity feed-forward gain")
    integrator: Literal["lag", "pi"] = "lag"
    position_feedback: Literal["table", "motor"] = "table"
    velocity_feedback: Literal["table", "motor"] = "table"
    computation_delay: int = Field(0, ge=0, le=16, strict=True)


class Measured(_Section):
    """Measured values that replace the computed mechanics (docs/design-file.md, [measured]):
    from an identification (``identify fit --write-design``) or a test of the axis."""

    section: ClassVar[str] = "measured"
    equivalent_stiffness: float | None = _quantity(
        "N/m", None, gt=0, doc="K_eq, replaces Eq. 6's chain")
    motor_side_inertia: float | None = _quantity(
        "kg*m^2", None, gt=0, doc="J_1, replaces motor + coupling + screw inertia")
    natural_frequency: float | None = _quantity(
        "rad/s", None, gt=0, doc="the two-mass mode; sets K_eq (not with equivalent_stiffness)")

    @model_validator(mode="after")
    def _one_stiffness(self) -> Measured:
        if self.equivalent_stiffness is not None and self.natural_frequency is not None:
            raise DesignError("measured.natural_frequency", "give it or "
                              "measured.equivalent_stiffness, not both: either sets K_eq")
        return self


class Move(_Section):
    """One move of a duty cycle (``[[operation.moves]]``); a value left out is the
    ``[operation]`` one."""

    section: ClassVar[str] = "operation.moves"
    move_length: float = _quantity("m", doc="signed length: its sign is the direction")
    rapid_speed: float | None = _quantity("m/s", None, gt=0, doc="v of this move")
    acceleration_time: float | None = _quantity("s", None, gt=0, doc="ramp time v / a")
    max_acceleration: float | None = _quantity("m/s^2", None, gt=0, doc="a of this move")
    dwell: float | None = _quantity("s", None, ge=0, doc="dwell after this move")
    axial_load: float | None = _quantity("N", None, ge=0,
                                         doc="F_a against the motion at constant speed")
    payload: float | None = _quantity("kg", None, ge=0, doc="mass moved with the table")

    @model_validator(mode="after")
    def _one_ramp(self) -> Move:
        if self.move_length == 0:
            raise DesignError("operation.moves.move_length", "a move must not be 0 long")
        if self.acceleration_time is not None and self.max_acceleration is not None:
            raise DesignError("operation.moves.acceleration_time",
                              "give it or max_acceleration, not both")
        return self


class Operation(_Section):
    section: ClassVar[str] = "operation"
    circle_radius: float = _quantity("m", 0.025, gt=0, doc="R_i")
    feed: float = _quantity("m/s", 0.05, gt=0, doc="v")
    max_acceleration: float | None = _quantity("m/s^2", None, gt=0,
                                       doc="a_max; default: the circle's v^2/R_i")
    vertical_load: float = _quantity("N", 0.0, ge=0, doc="F_zc")
    angular_error: float = _quantity("rad", 0.0, doc="alpha_a")
    rapid_speed: float | None = _quantity("m/s", None, gt=0,
                                          doc="v of the move profile (rapid traverse)")
    move_length: float | None = _quantity("m", None, gt=0,
                                          doc="s of the move profile; default: guides.stroke")
    dwell: float = _quantity("s", 0.0, ge=0, doc="t_d, the dwell after each move")
    axial_load: float = _quantity("N", 0.0, ge=0,
                                  doc="F_a, axial load at constant speed (cutting, weight)")
    load_factor: float = _quantity("", 1.2, ge=1, doc="f_w of the rated life (1.2: normal)")
    guide_friction: float = _quantity("", 0.005, ge=0, lt=1,
                                      doc="mu of the guides (0.005: rolling guides with seals)")
    acceleration_time: float | None = _quantity(
        "s", None, gt=0, doc="ramp time of a move, v / a (instead of max_acceleration)")
    jerk: float | None = _quantity("m/s^3", None, gt=0, doc="jerk limit: S-curve ramps")
    payload: float = _quantity("kg", 0.0, ge=0,
                               doc="mass moved with the table (sizing and dynamics)")
    inclination: float = _quantity(
        "rad", 0.0, ge=-math.pi / 2 - 1e-12, le=math.pi / 2 + 1e-12,
        doc="axis inclination, -90 to 90 deg; 90 deg: vertical, the forward move goes up")
    guide_resistance: float = _quantity("N", 0.0, ge=0,
                                        doc="f, the guides' constant drag (seals, preload)")
    counterweight: float = _quantity("kg", 0.0, ge=0, doc="m_cw, a counterweight's mass")
    standstill_torque: float | None = _quantity(
        "N*m", None, ge=0, doc="the motor's torque during dwells, as makers' sheets give it "
        "(default: the holding torque)")
    normal_force: float = _quantity(
        "N", 0.0, ge=0, doc="a cutting moment's force pressing the table onto the guides in "
        "the constant-speed phase: mu times it adds to the axial load there")
    holding_brake: bool = Field(False, description="a brake, not the motor, holds the axis "
                                "during dwells")
    sizing_source: Literal["profile", "closed_loop"] = Field(
        "profile", description="the motion the torques are sized on: the ideal profile, or "
        "the closed loop's (the controller and plant following it: the servo lag)")
    moves: tuple[Move, ...] = Field((), description="a cycle of moves ([[operation.moves]]) "
                                    "instead of one move out and back")
    load_spectrum: tuple[tuple[float, float, float], ...] | None = Field(
        None, description="the makers' load table [[F_i, n_i, q_i], ...]: axial load, screw "
        "speed and share of the time (summing to 100 %); F_m and the rated life from it "
        "instead of the cycle")

    @field_validator("load_spectrum", mode="before")
    @classmethod
    def _spectrum(cls, value: Any) -> Any:
        key = "operation.load_spectrum"
        if value is None:
            return None
        if not isinstance(value, (list, tuple)) or not value or not all(
                isinstance(row, (list, tuple)) and len(row) == 3 for row in value):
            raise DesignError(key, "expected a list of [load, speed, share] rows, e.g. "
                              '[["2000 N", "100 rpm", "40 %"]]')
        rows = tuple((to_si(f, "N", key), to_si(n, "rad/s", key), to_si(q, "", key))
                     for f, n, q in value)
        if any(not (f >= 0 and n >= 0 and q >= 0) for f, n, q in rows):
            raise DesignError(key, "loads, speeds and shares must be >= 0")
        total = sum(q for _, _, q in rows)
        if abs(total - 1.0) > 1e-3:
            raise DesignError(key, f"the shares must sum to 100 %, got {100 * total:g} %")
        if not any(n * q > 0 for _, n, q in rows):
            raise DesignError(key, "no row turns the screw (every speed or share is 0)")
        return rows

    @model_validator(mode="after")
    def _one_ramp(self) -> Operation:
        if self.acceleration_time is not None and self.max_acceleration is not None:
            raise DesignError("operation.acceleration_time",
                              "give it or operation.max_acceleration, not both")
        return self


class Drive(_Section):
    """``[drive]``: the servo drive's own dynamics between the controller's output and the
    motor torque (docs/robust.md, "The drive"). Absent, the torque follows the command at
    once, as in Part I."""

    section: ClassVar[str] = "drive"
    current_loop_bandwidth: float | None = _quantity(
        "Hz", None, gt=0, doc="f_c: the torque follows the command through 1/(1 + s/(2 pi f_c)),"
        " a state of the continuous plant")
    torque_filter: float | None = _quantity(
        "s", None, gt=0, doc="tau of a first-order torque-command low-pass 1/(1 + tau s)")
    torque_filter_frequency: float | None = _quantity(
        "Hz", None, gt=0, doc="f of a second-order torque-command low-pass (instead of "
        "torque_filter)")
    torque_filter_damping: float = _quantity("", 0.7, gt=0, doc="zeta of the second-order "
                                             "low-pass")
    notch_frequency: float | None = _quantity("Hz", None, gt=0, doc="f_n of the first notch")
    notch_quality: float = _quantity("", 0.7, gt=0, doc="Q of the first notch, zeta = 1/(2Q)")
    notch_depth: float = _quantity("", 0.0, ge=0, le=1, doc="the first notch's gain at f_n "
                                   "(0: a full notch, 1: none)")
    notch2_frequency: float | None = _quantity("Hz", None, gt=0, doc="f_n of the second notch")
    notch2_quality: float = _quantity("", 0.7, gt=0, doc="Q of the second notch")
    notch2_depth: float = _quantity("", 0.0, ge=0, le=1, doc="the second notch's gain at f_n")

    @model_validator(mode="after")
    def _one_low_pass(self) -> Drive:
        if self.torque_filter is not None and self.torque_filter_frequency is not None:
            raise DesignError("drive.torque_filter_frequency", "give it or drive.torque_filter, "
                              "not both: either is the torque-command low-pass")
        return self


def parse_points(value: Any, unit: str, key: str) -> tuple[float, ...]:
    """A list of values (``["50 mm", "400 mm"]``) or a range ``"LO:HI:N"`` (N values from LO
    to HI, both included) as SI floats; a single value is a list of one."""
    if isinstance(value, str) and value.count(":") == 2:
        lo, hi, count = (part.strip() for part in value.split(":"))
        try:
            n = int(count)
        except ValueError:
            raise DesignError(key, f"expected a range LO:HI:N with a whole number N, got "
                              f"{value!r}") from None
        if n < 1:
            raise DesignError(key, f"a range needs N >= 1 values, got {value!r}")
        start, stop = (to_si(number_or_text(end), unit, key) for end in (lo, hi))
        if n == 1:
            return (start,) if start == stop else _one_point(key, value)
        return tuple(start + (stop - start) * i / (n - 1) for i in range(n))
    items = value if isinstance(value, (list, tuple)) else [value]
    return tuple(to_si(v, unit, key) for v in items)


def _one_point(key: str, value: str) -> tuple[float, ...]:
    raise DesignError(key, f"a range of 1 value needs LO = HI, got {value!r}")


class Envelope(_Section):
    """``[envelope]``: the operating points every loop metric must hold at, the outer product
    of the nut positions and the payloads (docs/robust.md). Absent, the loop is Part I's, at
    one point."""

    section: ClassVar[str] = "envelope"
    nut_positions: tuple[float, ...] = Field(
        (), description="x [m], the motor-side (fixed) bearing to the nut, 0 < x < "
        "screw.length: a list or a range 'LO:HI:N' (default: Part I's screw term)",
        json_schema_extra={"points_unit": "m"})
    payloads: tuple[float, ...] = Field(
        (), description="m [kg] moved with the table at each point, in place of "
        "operation.payload: a list or a range 'LO:HI:N' (default: operation.payload)",
        json_schema_extra={"points_unit": "kg"})

    @model_validator(mode="before")
    @classmethod
    def _units(cls, data: Any) -> Any:  # replaces the sections' scalar conversion
        if not isinstance(data, dict):
            raise DesignError("envelope", f"expected a table [envelope], got {data!r}")
        out = dict(data)
        for name in ("nut_positions", "payloads"):
            if name in data and data[name] is not None:
                unit = cls.model_fields[name].json_schema_extra["points_unit"]
                out[name] = parse_points(data[name], unit, f"envelope.{name}")
        if not out.get("nut_positions") and not out.get("payloads"):
            raise DesignError("envelope", "an empty envelope: give nut_positions or payloads "
                              "(or leave the section out)")
        for value in out.get("payloads", ()):
            if value < 0:
                raise DesignError("envelope.payloads", f"must be >= 0 kg, got {value!r}")
        return out

    @property
    def size(self) -> int:
        """The number of operating points."""
        return max(1, len(self.nut_positions)) * max(1, len(self.payloads))


class Design(BaseModel):
    """A validated design, every quantity in SI units."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = ""
    #: the catalogue that motor.model / screw.model refer to (None: the shipped one)
    catalog: str | None = None
    screw: Screw
    coupling: Coupling
    motor: Motor
    amplifier: Amplifier = Field(default_factory=Amplifier)
    table: Table
    guides: Guides = Field(default_factory=Guides)
    structure: Structure = Field(default_factory=Structure)
    friction: Friction = Field(default_factory=Friction)
    transmission: Transmission = Field(default_factory=Transmission)
    sensors: Sensors = Field(default_factory=Sensors)
    controller: Controller
    operation: Operation = Field(default_factory=Operation)
    measured: Measured = Field(default_factory=Measured)
    envelope: Envelope | None = None
    drive: Drive | None = None
    #: metric name -> bound (">= 40", "<= 9 V") or a list of two; checked by
    #: :func:`feeddrive.analysis.requirements.parse_requirements`
    requirements: dict[str, str | list[str]] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _nut_inside(self) -> Design:
        for x in self.envelope.nut_positions if self.envelope else ():
            if not 0.0 < x < self.screw.length:
                raise DesignError("envelope.nut_positions", f"each must lie inside the screw, "
                                  f"0 < x < screw.length = {self.screw.length * 1e3:g} mm, "
                                  f"got {x * 1e3:g} mm")
        return self

    @model_validator(mode="after")
    def _drive_below_nyquist(self) -> Design:
        nyquist = 0.5 / self.controller.sampling_period
        for name in ("torque_filter_frequency", "notch_frequency", "notch2_frequency"):
            f = getattr(self.drive, name) if self.drive else None
            if f is not None and f >= nyquist:
                raise DesignError(f"drive.{name}", f"must be below the Nyquist frequency "
                                  f"1/(2 T_s) = {nyquist:g} Hz, got {f:g} Hz")
        tau = self.drive.torque_filter if self.drive else None
        if tau is not None and 1.0 / (2 * math.pi * tau) >= nyquist:
            raise DesignError("drive.torque_filter", f"its corner 1/(2 pi tau) = "
                              f"{1.0 / (2 * math.pi * tau):g} Hz must be below the Nyquist "
                              f"frequency {nyquist:g} Hz (tau = {tau:g} s)")
        return self

    def flat(self) -> dict[str, Any]:
        """Every value by its dotted key (``None`` for an optional value not given); a new
        dict each call, read once per design (the design is frozen)."""
        return dict(self._flat)

    @cached_property
    def _flat(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for sec in _SECTIONS:
            model = getattr(self, sec)
            for name in SECTION_MODELS[sec].model_fields:  # an absent section: None each
                out[f"{sec}.{name}"] = None if model is None else getattr(model, name)
        return out

    def get(self, key: str) -> Any:
        """The value of a dotted key (None for an optional value, or a section, not given)."""
        sec, name = split_key(key)
        section = getattr(self, sec)
        return None if section is None else getattr(section, name)


SECTION_MODELS: dict[str, type[_Section]] = {
    m.section: m
    for m in (Screw, Coupling, Motor, Amplifier, Table, Guides, Structure, Friction, Transmission,
              Sensors, Controller, Operation, Measured, Envelope, Drive)
}
_SECTIONS = tuple(SECTION_MODELS)
#: keys whose value is a structure (a curve, a list of moves), not a number: they travel in a
#: batch as one object, and cannot be varied
STRUCTURED = ("motor.peak_torque_curve", "operation.moves", "operation.load_spectrum",
              "envelope.nut_positions",
              "envelope.payloads")


def design_keys() -> list[str]:
    """All dotted keys a design file may hold.

    Returns
    -------
    list of str
        Every ``section.field`` key, in the order of the sections and their fields.
    """
    return [f"{s}.{f}" for s, m in SECTION_MODELS.items() for f in m.model_fields]


def key_info(key: str) -> tuple[str | None, Any]:
    """``(unit, field)`` of a dotted key; unit is ``None`` for a choice, flag or count.

    Parameters
    ----------
    key : str
        A dotted design key such as ``"screw.diameter"``.

    Returns
    -------
    tuple
        The SI unit string of the key (``None`` for a choice, flag or count) and its pydantic
        ``FieldInfo``.
    """
    sec, name = split_key(key)
    field = SECTION_MODELS[sec].model_fields[name]
    return (field.json_schema_extra or {}).get("unit"), field


#: the comparison of each pydantic bound, as written in messages
BOUND_OPS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def bounds(key: str) -> list[tuple[str, float]]:
    """The bounds of a dotted key as ``(operator, value)``, read from its pydantic field.

    The same table drives the validation of a design file (pydantic), of varied values
    (:mod:`feeddrive.design.batch`) and the schema-driven tests.
    """
    _, field = key_info(key)
    out = []
    for meta in field.metadata:
        for attr, op in BOUND_OPS.items():
            value = getattr(meta, attr, None)
            if value is not None:
                out.append((op, value))
    return out


def suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


def split_key(key: str) -> tuple[str, str]:
    parts = key.split(".")
    if len(parts) != 2 or parts[0] not in SECTION_MODELS:
        raise DesignError(key, "unknown key" + suggest(key, design_keys()))
    if parts[1] not in SECTION_MODELS[parts[0]].model_fields:
        raise DesignError(key, "unknown key" + suggest(key, design_keys()))
    return parts[0], parts[1]


