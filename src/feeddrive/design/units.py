"""Units at the edge: pint turns "25 mm" or "3000 mm/min" into SI floats.

The core never sees a pint quantity. Every value that enters a design passes through
:func:`to_si`, which checks the dimension against the unit the key expects.
"""

from __future__ import annotations

import math
import re
from functools import cache

import pint

from ..errors import DesignError

__all__ = ["number_or_text", "refuse_dash_range", "shown", "to_si", "ureg"]



def _registry() -> pint.UnitRegistry:
    """pint's registry, its parsed definitions cached on disk (a tenth of the start-up time of
    every command); without a writable cache folder, parsed afresh."""
    try:
        return pint.UnitRegistry(cache_folder=":auto:")
    except OSError:
        return pint.UnitRegistry()


ureg = _registry()
ureg.define("rev = revolution")  # "5000 rev/min", as datasheets write it


@cache
def _unit(unit: str) -> pint.Quantity:
    return ureg.Quantity(1.0, unit)


def to_si(value: object, unit: str, key: str) -> float:
    """Convert ``value`` (an SI number or a string with a unit) to a float in ``unit``.

    ``key`` is the dotted design key, used in every error message.
    """
    if isinstance(value, bool):
        raise DesignError(key, f"expected a number or a quantity in {unit or 'no unit'}, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise DesignError(key, f"expected a number or a quantity string, got {type(value).__name__}")
    text = value.strip()
    if not text:
        raise DesignError(key, "empty value")
    try:
        q = ureg.Quantity(text)
    except Exception as exc:  # pint raises many kinds of parse errors
        raise DesignError(key, f"cannot read {value!r} as a quantity ({exc})") from None
    if not isinstance(q, pint.Quantity):  # a bare number
        return float(q)
    target = _unit(unit)
    if q.dimensionality != target.dimensionality:
        want = f"{unit} ({target.dimensionality})" if unit else "a dimensionless number"
        raise DesignError(key, f"{value!r} has dimension {q.dimensionality}; expected {want}")
    if "hertz" in str(q.units) and "radian" in str(target.units):
        q = q * (2 * math.pi)  # pint takes 1 Hz as 1 rad/s; a cycle is 2 pi rad
    elif "radian" in str(q.units) and "hertz" in str(target.units):
        q = q / (2 * math.pi)  # and 1 rad/s as 1 Hz
    out = float(q.to(target.units).magnitude)
    if math.isnan(out):
        raise DesignError(key, f"{value!r} is not a number")
    return out


def number_or_text(text: str) -> float | str:
    """A bare number as a float; a quantity ("16mm") or a choice ("pi") as the text itself."""
    try:
        return float(text)
    except ValueError:
        return text


#: "16mm-40mm" or "16-40": a range typed with a dash, which pint reads as a subtraction
_DASH_RANGE = re.compile(r"^\s*\d[\d.]*(?:[eE][+-]?\d+)?(?![\d.]|[eE][+-]?\d)\s*[a-zA-Z\u00b5/*^]*\s*-\s*\d")


def refuse_dash_range(text: str, key: str) -> None:
    """Raise :class:`DesignError` naming ``key`` when ``text`` is a range typed with a dash
    (``16mm-40mm``): pint would read it as 16 mm minus 40 mm."""
    if _DASH_RANGE.match(text):
        lo, hi = (p.strip() for p in text.split("-", 1)) if text.count("-") == 1 else (text, "")
        hint = f" ({lo}:{hi})" if hi else ""
        raise DesignError(key, f"{text!r} reads as a subtraction: write a range as "
                          f"LO:HI{hint}")


def shown(value: float, unit: str | None) -> str:
    """An SI value as a message prints it: ``1.65806 rad (95 deg)``, ``0.016 m``; an angle
    also in degrees, as users type them."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return repr(value)
    text = f"{number:.6g}" + (f" {unit}" if unit else "")
    if unit == "rad":
        text += f" ({math.degrees(number):.6g} deg)"
    return text
