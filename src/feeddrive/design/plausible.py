"""Values a feed drive never has: a 25 m screw, a 0.5 s sampling period, a 25 m circle.

A bare number is SI (docs/design-file.md), so ``screw.diameter = 25`` is 25 m and valid. Each
key below has the range its quantity spans in ball-screw feed drives, from table-top stages to
large machine tools. A value outside it is a warning that names the key, the value with its
unit, and the unit that would put it in range ("did you mean 25 mm?"); ``strict`` makes it an
error. The ranges are wide on purpose: a warning means "almost surely a unit slip", never
"unusual".
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

__all__ = ["PLAUSIBLE", "Implausible", "check_plausible", "implausible", "suggest_unit"]

#: dotted key -> (lowest, highest) value in SI that a feed drive plausibly has
PLAUSIBLE: dict[str, tuple[float, float]] = {
    "screw.diameter": (3e-3, 0.25),
    "screw.lead": (5e-4, 0.1),
    "screw.length": (0.03, 15.0),
    "screw.nut_stiffness": (1e6, 1e11),
    "screw.support_stiffness": (1e6, 1e11),
    "screw.ball_diameter": (5e-4, 0.03),
    "coupling.torsional_stiffness": (1.0, 1e7),
    "coupling.inertia": (0.0, 1.0),
    "motor.inertia": (1e-8, 1.0),
    "motor.torque_constant": (1e-3, 100.0),
    "motor.peak_torque": (1e-3, 1e4),
    "motor.rated_torque": (1e-3, 1e4),
    "motor.max_speed": (10.0, 2500.0),
    "table.mass": (0.05, 5e4),
    "table.width": (5e-3, 10.0),
    "table.length": (5e-3, 10.0),
    "table.height": (1e-3, 3.0),
    "guides.stroke": (1e-3, 50.0),
    "controller.sampling_period": (1e-6, 0.02),
    "controller.tau_vi": (1e-5, 100.0),
    "operation.circle_radius": (1e-5, 2.0),
    "operation.feed": (1e-6, 5.0),
    "operation.max_acceleration": (1e-3, 300.0),
    "operation.rapid_speed": (1e-4, 10.0),
    "operation.move_length": (1e-4, 50.0),
    "measured.equivalent_stiffness": (1e5, 1e11),
    "measured.motor_side_inertia": (1e-8, 1.0),
    "measured.natural_frequency": (1.0, 1e6),
}

#: SI unit -> the units a value may have been meant in, with their size in SI
_SLIPS: dict[str, tuple[tuple[str, float], ...]] = {
    "m": (("mm", 1e-3), ("um", 1e-6), ("cm", 1e-2)),
    "s": (("ms", 1e-3), ("us", 1e-6)),
    "N/m": (("N/um", 1e6), ("N/mm", 1e3)),
    "N*m/rad": (("N*m/mrad", 1e3),),
    "kg*m^2": (("kg*cm^2", 1e-4), ("g*cm^2", 1e-7)),
    "kg": (("g", 1e-3), ("t", 1e3)),
    "m/s": (("mm/s", 1e-3), ("m/min", 1 / 60), ("mm/min", 1e-3 / 60)),
    "m/s^2": (("mm/s^2", 1e-3),),
    "rad/s": (("rpm", 2 * math.pi / 60), ("Hz", 2 * math.pi)),
    "N*m": (("mN*m", 1e-3),),
    "N*m/A": (("mN*m/A", 1e-3),),
}


class Implausible(NamedTuple):
    """One value outside its plausible range, with the unit it was likely meant in."""

    key: str
    value: float
    unit: str
    low: float
    high: float
    suggestion: str | None

    @property
    def message(self) -> str:
        hint = f": did you mean {self.suggestion}?" if self.suggestion else ""
        return (f"{self.value:g} {self.unit} is far outside what it is in a feed drive "
                f"({self.low:g} to {self.high:g} {self.unit}){hint}")


def suggest_unit(value: float, unit: str, low: float, high: float) -> str | None:
    """The same number in a unit that puts it in [low, high], e.g. ``"25 mm"``."""
    for name, size in _SLIPS.get(unit, ()):
        if low <= value * size <= high:
            return f"{value:g} {name}"
    return None


def implausible(values: dict[str, Any], units: dict[str, str]) -> list[Implausible]:
    """The values of ``values`` (dotted key -> SI float or None) outside their ranges."""
    out = []
    for key, (low, high) in PLAUSIBLE.items():
        value = values.get(key)
        if value is None or not isinstance(value, (int, float)) or low <= value <= high:
            continue
        if value == 0 and low == 0:
            continue
        unit = units[key]
        out.append(Implausible(key, float(value), unit, low, high,
                               suggest_unit(float(value), unit, low, high)))
    return out


def check_plausible(design, where: str = "", strict: bool = False) -> list[Implausible]:
    """Warn (``UserWarning``) about every implausible value of ``design``, or with ``strict``
    raise :class:`~feeddrive.DesignError` at the first; ``where`` prefixes the key (a file)."""
    import warnings

    from ..errors import DesignError
    from .schema import key_info

    flat = design.flat()
    found = implausible(flat, {k: key_info(k)[0] for k in PLAUSIBLE})
    prefix = f"{where}: " if where else ""
    for item in found:
        if strict:
            raise DesignError(f"{prefix}{item.key}", item.message + " (strict)")
        warnings.warn(f"{prefix}{item.key}: {item.message}", UserWarning, stacklevel=3)
    return found
