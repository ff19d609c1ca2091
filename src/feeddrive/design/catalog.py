"""Catalogues of motors and ball screws: ``motor.model`` / ``screw.model`` fill a section.

A catalogue is a TOML file of ``[[motor]]`` and ``[[screw]]`` tables, each with a ``model`` and
values with units, each citing its datasheet in a comment (``catalogs/standard.toml`` is the one
shipped). Keys the design file gives override the catalogue's. The catalogue is the shipped one
unless the design file names another (top-level ``catalog = "path"``, relative to the file) or
the caller passes one (``--catalog PATH``). See docs/design-file.md.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from ..errors import DesignError
from .schema import SECTION_MODELS
from .units import to_si

__all__ = ["KINDS", "METADATA", "SHIPPED", "Catalog", "apply_catalog", "load_catalog"]

SHIPPED = Path(__file__).resolve().parents[1] / "catalogs" / "standard.toml"
#: the sections a catalogue can fill
KINDS = ("motor", "screw")


#: keys of an entry that describe it and fill no design key
METADATA = ("maker",)


@dataclass(frozen=True)
class Catalog:
    """The entries of one catalogue file: kind -> model -> {key: SI value}, and each entry's
    maker (kind -> model -> maker, where the entry names one)."""

    path: str
    entries: dict[str, dict[str, dict[str, Any]]]
    makers: dict[str, dict[str, str]] = field(default_factory=dict)

    def of_maker(self, kind: str, maker: str) -> dict[str, dict[str, Any]]:
        """The entries of ``kind`` whose maker's name contains ``maker`` (any case); an
        unknown maker names the known ones."""
        known = self.makers.get(kind, {})
        chosen = {m: e for m, e in self.entries.get(kind, {}).items()
                  if maker.casefold() in known.get(m, "").casefold()}
        if not chosen:
            names = sorted(set(known.values()))
            listed = ", ".join(names) if names else "none named"
            raise DesignError("--maker", f"no {kind} of maker {maker!r} in the catalogue "
                              f"{self.path} (makers: {listed})")
        return chosen

    def entry(self, kind: str, model: str) -> dict[str, Any]:
        """The values of ``model``; an unknown model names the nearest ones."""
        known = self.entries.get(kind, {})
        if model not in known:
            close = difflib.get_close_matches(str(model), list(known), n=3, cutoff=0.3)
            hint = f"; nearest: {', '.join(close)}" if close else ""
            raise DesignError(f"{kind}.model", f"no model {model!r} in the catalogue "
                              f"{self.path}{hint}")
        return dict(known[model])


@cache
def load_catalog(path: str | None = None) -> Catalog:
    """Read and check a catalogue (the shipped one when ``path`` is None)."""
    file = Path(path) if path is not None else SHIPPED
    try:
        data = tomllib.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DesignError(str(file), "no such catalogue file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DesignError(str(file), f"cannot read the catalogue ({exc.__class__.__name__})") \
            from None
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(str(file), f"not a valid TOML file ({exc})") from None
    unknown = [k for k in data if k not in KINDS]
    if unknown:
        raise DesignError(f"{file}: {unknown[0]}", "a catalogue holds only [[motor]] and "
                          "[[screw]] tables")
    entries = {kind: _entries(file, kind, data.get(kind, [])) for kind in KINDS}
    makers = {kind: {t["model"]: t["maker"] for t in data.get(kind, []) if "maker" in t}
              for kind in KINDS}
    return Catalog(path=str(file), entries=entries, makers=makers)


def _entries(file: Path, kind: str, tables: Any) -> dict[str, dict[str, Any]]:
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise DesignError(f"{file}: {kind}", f"expected [[{kind}]] tables")
    fields = SECTION_MODELS[kind].model_fields
    out: dict[str, dict[str, Any]] = {}
    for i, table in enumerate(tables):
        model = table.get("model")
        where = f"{file}: {kind} {model!r}" if model else f"{file}: {kind} #{i + 1}"
        if not isinstance(model, str) or not model:
            raise DesignError(where, "every entry needs a model name")
        if model in out:
            raise DesignError(where, "listed twice")
        if not isinstance(table.get("maker", ""), str):
            raise DesignError(f"{where}: maker", "expected the maker's name as a string")
        values = {}
        for key, value in table.items():
            if key == "model" or key in METADATA:
                continue
            if key not in fields:
                close = difflib.get_close_matches(key, list(fields), n=1, cutoff=0.5)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise DesignError(f"{where}: {key}", f"not a key of [{kind}]" + hint)
            unit = (fields[key].json_schema_extra or {}).get("unit")
            values[key] = to_si(value, unit, f"{where}: {key}") if unit is not None else value
        out[model] = values
    return out


def apply_catalog(data: dict[str, Any], catalog: Catalog, keep: set[str] | None = None,
                  previous: dict[str, str | None] | None = None) -> dict[str, Any]:
    """``data`` (TOML-shaped) with each section that names a ``model`` filled from the
    catalogue. Keys already in the section win, unless ``keep`` is given: then only the keys
    of ``keep`` (dotted) win over the catalogue's (a model just switched by ``with_values``).
    ``previous`` names the models a section held before the switch: the values their entries
    filled in go, so that a key the new entry lacks (a resistance) is not the old motor's."""
    out = dict(data)
    for kind in KINDS:
        section = out.get(kind)
        if not isinstance(section, dict) or section.get("model") is None:
            continue
        entry = catalog.entry(kind, section["model"])
        if keep is None:
            out[kind] = {**entry, **section}
            continue
        old = (previous or {}).get(kind)
        filled = catalog.entries.get(kind, {}).get(old, {}) if old != section["model"] else {}
        given = {k: v for k, v in section.items() if f"{kind}.{k}" in keep
                 or (k not in entry and not (k in filled and v == filled[k]))}
        out[kind] = {**section, **entry, **given}
        for k in filled:
            if k not in entry and k not in given:
                out[kind].pop(k, None)
    return out
