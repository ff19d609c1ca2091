"""A validated design written back as a design file (TOML) that :func:`feeddrive.load_design`
reads to the same design: every value in SI as a bare number (docs/design-file.md: a bare number is SI),
its unit in a comment, the requirements as written."""

from __future__ import annotations

import json
import math
from typing import Any

from ..design.schema import Design, key_info

__all__ = ["design_toml"]


def _literal(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"a design value is not finite: {value!r}")
        # the shortest of 15 significant digits and the exact repr: 700 mm converted to m is
        # 0.7000000000000001, written 0.7 (1e-16 away; every design value is far coarser)
        short = float(f"{value:.15g}")
        return repr(short) if abs(short - value) <= 4e-16 * abs(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_literal(v) for v in value) + "]"
    if isinstance(value, dict):  # an inline table: a move of [[operation.moves]], SI values
        return "{" + ", ".join(f"{k} = {_literal(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} to TOML")


def design_toml(design: Design, header: str = "") -> str:
    """``design`` as the text of a design file, ``header`` as its opening comment lines."""
    data = design.model_dump(exclude_none=True)
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    for key in ("name", "catalog"):
        if key in data:
            lines.append(f"{key} = {_literal(data[key])}")
    for section, values in data.items():
        if not isinstance(values, dict) or not values:
            continue
        lines += ["", f"[{section}]"]
        for name, value in values.items():
            text = f"{name} = {_literal(value)}"
            if section != "requirements":
                unit, _ = key_info(f"{section}.{name}")
                if unit not in (None, ""):
                    text += f"  # {unit}"
            lines.append(text)
    return "\n".join(lines) + "\n"
