"""The design file: TOML with units, validated by pydantic into SI floats.

A design is a handful of sections (``screw``, ``motor``, ``controller`` ...). Every value has a
dotted key, ``section.field``, used by ``--set``, ``vary``, sweep grids and Dataset coordinates.
Quantities may be SI numbers or strings with units ("25 mm", "400 N/um"); pint converts them at
this edge, so everything past :func:`load_design` is plain SI floats.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ._errors import DesignError
from ._units import to_si

__all__ = [
    "Design",
    "DesignError",
    "design_keys",
    "key_info",
    "load_design",
    "parse_design",
    "with_values",
]

Mounting = Literal["fixed-fixed", "fixed-supported", "supported-supported", "fixed-free"]


def Q(unit: str, default: Any = ..., *, gt: float | None = None, ge: float | None = None,
      le: float | None = None, doc: str = "") -> Any:
    """A quantity field: stored in SI ``unit``, finite, with optional bounds."""
    return Field(default, gt=gt, ge=ge, le=le, allow_inf_nan=False, description=doc,
                 json_schema_extra={"unit": unit})


Float = Annotated[float, "quantity"]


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
    diameter: Float = Q("m", gt=0, doc="D_bs, nominal screw diameter")
    lead: Float = Q("m", gt=0, doc="l, screw lead")
    length: Float = Q("m", gt=0, doc="L_bs, screw length between supports")
    efficiency: Float = Q("", 0.9, gt=0, le=1, doc="eta, screw efficiency")
    elastic_modulus: Float = Q("Pa", 206e9, gt=0, doc="E_bs")
    shear_modulus: Float = Q("Pa", 79.3e9, gt=0, doc="G_bs")
    density: Float = Q("kg/m^3", 7850.0, gt=0, doc="rho_bs")
    nut_stiffness: Float = Q("N/m", gt=0, doc="K_nt at the file's diameter")
    support_stiffness: Float = Q("N/m", gt=0, doc="K_sb per bearing set")
    mounting: Mounting = "fixed-fixed"
    scale_stiffness_with_diameter: bool = True
    stiffness_diameter: Float | None = Q(
        "m", None, gt=0, doc="diameter at which K_nt and K_sb are given (default: the diameter "
        "written in the file, kept when --set or vary changes screw.diameter)")

    @property
    def reference_diameter(self) -> float:
        """The diameter K_nt and K_sb refer to; they scale by diameter / this (Eq. 5)."""
        return self.stiffness_diameter if self.stiffness_diameter is not None else self.diameter


class Coupling(_Section):
    section: ClassVar[str] = "coupling"
    torsional_stiffness: Float | None = Q("N*m/rad", None, gt=0, doc="K_cp")
    diameter: Float | None = Q("m", None, gt=0, doc="D_cp, when K_cp is not given")
    length: Float | None = Q("m", None, gt=0, doc="L_cp, when K_cp is not given")
    shear_modulus: Float | None = Q("Pa", None, gt=0, doc="G_cp, when K_cp is not given")
    inertia: Float = Q("kg*m^2", 0.0, ge=0, doc="coupling inertia")

    @model_validator(mode="after")
    def _stiffness_given(self) -> Coupling:
        _given_or_derivable(self, "torsional_stiffness", ("diameter", "length", "shear_modulus"))
        return self


class Motor(_Section):
    section: ClassVar[str] = "motor"
    inertia: Float = Q("kg*m^2", gt=0, doc="rotor inertia")
    torque_constant: Float = Q("N*m/A", gt=0, doc="K_t of the motor")
    damping: Float = Q("N*m*s/rad", 0.0, ge=0, doc="B_m")
    peak_torque: Float | None = Q("N*m", None, gt=0, doc="peak torque")
    max_speed: Float | None = Q("rad/s", None, gt=0, doc="maximum speed")
    back_emf_constant: Float = Q("V*s/rad", 0.0, ge=0, doc="K_emf")


class Amplifier(_Section):
    section: ClassVar[str] = "amplifier"
    mode: Literal["current", "voltage"] = "current"
    gain: Float = Q("A/V", 1.0, gt=0, doc="current mode: torque = K_t * gain * V_s")
    resistance: Float = Q("ohm", 1.0, gt=0, doc="voltage mode: torque = K_t / R_a * V_s")
    max_command: Float = Q("V", 10.0, gt=0, doc="saturation limit of V_s")
    saturate: bool = Field(False, description="clip V_s at max_command in time simulations")


class Table(_Section):
    section: ClassVar[str] = "table"
    mass: Float | None = Q("kg", None, gt=0, doc="M_t, table plus workpiece")
    damping: Float = Q("N*s/m", 0.0, ge=0, doc="B_t")
    width: Float | None = Q("m", None, gt=0, doc="B_tb")
    length: Float | None = Q("m", None, gt=0, doc="L_tb")
    height: Float | None = Q("m", None, gt=0, doc="H_tb")
    density: Float | None = Q("kg/m^3", None, gt=0, doc="rho_tb")
    elastic_modulus: Float = Q("Pa", 206e9, gt=0, doc="E_tb")

    @model_validator(mode="after")
    def _mass_given(self) -> Table:
        _given_or_derivable(self, "mass", ("width", "length", "height", "density"))
        return self


class Guides(_Section):
    section: ClassVar[str] = "guides"
    elastic_modulus: Float = Q("Pa", 206e9, gt=0, doc="E_lg")
    area_moment: Float | None = Q("m^4", None, gt=0, doc="I_lg")
    stroke: Float | None = Q("m", None, gt=0, doc="L_str")


class Structure(_Section):
    section: ClassVar[str] = "structure"
    damping: Float = Q("N*s/m", 0.0, ge=0, doc="c, structural damper across K_eq")


class Friction(_Section):
    """Friction for time simulations (the frequency-domain analysis is linear)."""

    section: ClassVar[str] = "friction"
    table_coulomb: Float = Q("N", 0.0, ge=0, doc="Coulomb friction at the table")
    table_static: Float = Q("N", 0.0, ge=0, doc="static (breakaway) friction at the table; "
                            "0 means equal to the Coulomb level")
    stribeck_velocity: Float = Q("m/s", 1e-3, gt=0, doc="Stribeck velocity of the table friction")
    motor_coulomb: Float = Q("N*m", 0.0, ge=0, doc="Coulomb friction torque at the motor")


class Transmission(_Section):
    section: ClassVar[str] = "transmission"
    backlash: Float = Q("m", 0.0, ge=0, doc="total backlash between nut and table (a dead zone)")


class Sensors(_Section):
    section: ClassVar[str] = "sensors"
    motor_counts_per_rev: Float = Q("", 0.0, ge=0, doc="encoder counts per revolution (0: ideal)")
    scale_resolution: Float = Q("m", 0.0, ge=0, doc="linear scale resolution (0: ideal)")
    noise_std: Float = Q("m", 0.0, ge=0, doc="white measurement noise on each position sensor")


class Controller(_Section):
    section: ClassVar[str] = "controller"
    sampling_period: Float = Q("s", gt=0, doc="T_s")
    kp: Float = Q("1/s", gt=0, doc="K_p, position P gain")
    kv: Float = Q("V*s/m", gt=0, doc="K_v, velocity P gain")
    ki: Float = Q("", 0.0, ge=0, doc="K_i, integral gain")
    tau_vi: Float = Q("s", gt=0, doc="tau_vi, integral time constant")
    kf: Float = Q("", 0.0, ge=0, doc="K_f, velocity feed-forward gain")
    integrator: Literal["lag", "pi"] = "lag"
    position_feedback: Literal["table", "motor"] = "table"
    velocity_feedback: Literal["table", "motor"] = "table"
    computation_delay: int = Field(0, ge=0, le=16, strict=True)


class Operation(_Section):
    section: ClassVar[str] = "operation"
    circle_radius: Float = Q("m", 0.025, gt=0, doc="R_i")
    feed: Float = Q("m/s", 0.05, gt=0, doc="v")
    max_acceleration: Float | None = Q("m/s^2", None, gt=0,
                                       doc="a_max; default: the circle's v^2/R_i")
    vertical_load: Float = Q("N", 0.0, ge=0, doc="F_zc")
    angular_error: Float = Q("rad", 0.0, doc="alpha_a")


class Design(BaseModel):
    """A validated design, every quantity in SI units."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = ""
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

    def flat(self) -> dict[str, Any]:
        """Every value by its dotted key (``None`` for an optional value not given)."""
        out: dict[str, Any] = {}
        for sec in _SECTIONS:
            model = getattr(self, sec)
            for name in type(model).model_fields:
                out[f"{sec}.{name}"] = getattr(model, name)
        return out

    def get(self, key: str) -> Any:
        sec, name = _split(key)
        return getattr(getattr(self, sec), name)


_SECTION_MODELS: dict[str, type[_Section]] = {
    m.section: m
    for m in (Screw, Coupling, Motor, Amplifier, Table, Guides, Structure, Friction, Transmission,
              Sensors, Controller, Operation)
}
_SECTIONS = tuple(_SECTION_MODELS)


def design_keys() -> list[str]:
    """All dotted keys a design file may hold."""
    return [f"{s}.{f}" for s, m in _SECTION_MODELS.items() for f in m.model_fields]


def key_info(key: str) -> tuple[str | None, Any]:
    """``(unit, field)`` of a dotted key; unit is ``None`` for a choice, flag or count."""
    sec, name = _split(key)
    field = _SECTION_MODELS[sec].model_fields[name]
    return (field.json_schema_extra or {}).get("unit"), field


def _suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


def _split(key: str) -> tuple[str, str]:
    parts = key.split(".")
    if len(parts) != 2 or parts[0] not in _SECTION_MODELS:
        raise DesignError(key, "unknown key" + _suggest(key, design_keys()))
    if parts[1] not in _SECTION_MODELS[parts[0]].model_fields:
        raise DesignError(key, "unknown key" + _suggest(key, design_keys()))
    return parts[0], parts[1]


def _describe(err: dict[str, Any]) -> DesignError:
    loc = [str(p) for p in err.get("loc", ())]
    key = ".".join(loc[:2])
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, DesignError):
        return cause
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        options = list(_SECTION_MODELS) + ["name"] if len(loc) == 1 else design_keys()
        return DesignError(key, "unknown key" + _suggest(key, options))
    if kind == "missing":
        return DesignError(key, "missing required key")
    if kind in ("greater_than", "greater_than_equal", "less_than_equal", "less_than"):
        op = {"greater_than": "> ", "greater_than_equal": ">= ", "less_than": "< ",
              "less_than_equal": "<= "}[kind]
        bound = next(iter((err.get("ctx") or {}).values()), "")
        return DesignError(key, f"must be {op}{bound}, got {err.get('input')!r}")
    if kind == "finite_number":
        return DesignError(key, f"must be a finite number, got {err.get('input')!r}")
    return DesignError(key, f"{err.get('msg', 'invalid value')} (got {err.get('input')!r})")


def parse_design(data: dict[str, Any]) -> Design:
    """Validate a raw (TOML-shaped) mapping into a :class:`Design`, or raise DesignError."""
    try:
        return Design.model_validate(data)
    except ValidationError as exc:
        # a typo shows as an unknown key and a missing one: name the typo first
        errors = sorted(exc.errors(), key=lambda e: e.get("type") != "extra_forbidden")
        raise _describe(errors[0]) from None


def load_design(path: str | Path, overrides: dict[str, Any] | None = None) -> Design:
    """Read and validate a TOML design file; ``overrides`` maps dotted keys to new values."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DesignError(str(path), "no such file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise DesignError(str(path), f"cannot read the file ({exc.__class__.__name__})") from None
    if not text.strip():
        raise DesignError(str(path), "the file is empty")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(str(path), f"not a valid TOML file ({exc})") from None
    overrides = dict(overrides or {})
    if "screw.diameter" in overrides and isinstance(data.get("screw"), dict):
        # K_nt and K_sb stay "at the file's diameter", so --set scales them as a sweep would
        data["screw"].setdefault("stiffness_diameter", data["screw"].get("diameter"))
    for key, value in overrides.items():
        _set_raw(data, key, value)
    try:
        return parse_design(data)
    except DesignError as exc:
        raise DesignError(f"{path}: {exc.where}", exc.problem) from None


def _set_raw(data: dict[str, Any], key: str, value: Any) -> None:
    sec, name = _split(key)
    data.setdefault(sec, {})[name] = value


def with_values(design: Design, values: dict[str, Any]) -> Design:
    """A copy of ``design`` with the dotted keys set to new (SI or unit-string) values."""
    data = design.model_dump(exclude_none=True)
    if "screw.diameter" in values:
        data["screw"].setdefault("stiffness_diameter", design.screw.diameter)
    for key, value in values.items():
        _set_raw(data, key, value)
    return parse_design(data)


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse ``KEY=VALUE`` from the CLI; VALUE is read as a TOML literal, else as a string."""
    if "=" not in text:
        raise DesignError(text, "expected KEY=VALUE")
    key, raw = (s.strip() for s in text.split("=", 1))
    _split(key)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    if isinstance(value, float) and not math.isfinite(value):
        raise DesignError(key, f"must be a finite number, got {raw!r}")
    return key, value
