"""Design files: TOML read and validated into a :class:`~feeddrive.design.schema.Design`.

Also the ``KEY=VALUE`` assignments of ``--set`` and copies of a design with new values. Every
error is a :class:`~feeddrive.errors.DesignError` naming the file and the dotted key
(docs/design-file.md).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..errors import DesignError
from .catalog import KINDS, apply_catalog, load_catalog
from .plausible import check_plausible
from .schema import SECTION_MODELS, Design, design_keys, key_info, split_key, suggest
from .units import shown

__all__ = ["example_path", "load_design", "parse_assignment", "parse_design", "with_values"]


def _describe(err: dict[str, Any]) -> DesignError:
    loc = [str(p) for p in err.get("loc", ())]
    key = ".".join(loc[:2])
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, DesignError):
        return cause
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        options = (list(SECTION_MODELS) + ["name", "catalog", "requirements"] if len(loc) == 1
                   else design_keys())
        return DesignError(key, "unknown key" + suggest(key, options))
    if kind == "missing":
        return DesignError(key, "missing required key")
    if kind in ("greater_than", "greater_than_equal", "less_than_equal", "less_than"):
        op = {"greater_than": "> ", "greater_than_equal": ">= ", "less_than": "< ",
              "less_than_equal": "<= "}[kind]
        bound = next(iter((err.get("ctx") or {}).values()), "")
        unit = _unit_of(key)
        return DesignError(key, f"must be {op}{shown(bound, unit)}, got "
                           f"{shown(err.get('input'), unit)}")
    if kind == "finite_number":
        return DesignError(key, f"must be a finite number, got {err.get('input')!r}")
    return DesignError(key, f"{err.get('msg', 'invalid value')} (got {err.get('input')!r})")


def _unit_of(key: str) -> str | None:
    """The SI unit of a dotted key, None where it has none or is not a key."""
    try:
        return key_info(key)[0]
    except DesignError:
        return None


def parse_design(data: dict[str, Any]) -> Design:
    """Validate a raw (TOML-shaped) mapping into a :class:`Design`.

    Parameters
    ----------
    data : dict
        Sections of keys as a design file holds them (values SI numbers or unit strings).

    Returns
    -------
    Design
        The validated design, every quantity in SI units.

    Raises
    ------
    DesignError
        Naming the key: unknown (with the nearest valid key), missing, of the wrong dimension
        or out of range.
    """
    try:
        return Design.model_validate(data)
    except ValidationError as exc:
        # a typo shows as an unknown key and a missing one: name the typo first
        errors = sorted(exc.errors(), key=lambda e: e.get("type") != "extra_forbidden")
        missing = [".".join(str(p) for p in e.get("loc", ())[:2]) for e in errors
                   if e.get("type") == "missing"]
        if errors[0].get("type") == "missing" and len(missing) > 1:
            raise DesignError(missing[0], f"missing required keys: {', '.join(missing)}") \
                from None
        raise _describe(errors[0]) from None


def load_design(path: str | Path, overrides: dict[str, Any] | None = None,
                catalog: str | Path | None = None, strict: bool = False) -> Design:
    """Read and validate a TOML design file (docs/design-file.md).

    Parameters
    ----------
    path : str or Path
        The design file. Values are SI numbers or strings with units ("25 mm").
    overrides : dict, optional
        Dotted keys mapped to new values (SI numbers or unit strings), applied before
        validation, as ``--set`` does.
    catalog : str or Path, optional
        The catalogue that ``motor.model`` and ``screw.model`` refer to; default: the file's
        top-level ``catalog`` (relative to the file), else the shipped catalogue.
    strict : bool
        Make a value no feed drive has (a 25 m screw: a bare number is SI) an error; by
        default it is a ``UserWarning`` naming the key and the likely unit.

    Returns
    -------
    Design
        The validated design, every quantity in SI units.

    Raises
    ------
    DesignError
        Naming the file and the key: unknown or missing keys, wrong dimensions, values out of
        range, an unknown catalogue model, a file that is missing, empty or not TOML; with
        ``strict``, an implausible value.

    Examples
    --------
    >>> import feeddrive as fd
    >>> design = fd.load_design(fd.example_path("xy_table_lower_axis"))
    >>> design.table.mass, design.screw.lead        # SI: kg, m
    (80.0, 0.01)
    >>> fd.load_design(fd.example_path("xy_table_lower_axis"),
    ...                {"controller.kp": "150 1/s"}).controller.kp
    150.0
    """
    path = Path(path)
    data = _read_toml(path)
    overrides = dict(overrides or {})
    try:
        chosen = _catalog_path(data, path, catalog)
        if chosen is not None:
            data["catalog"] = chosen
        cat = load_catalog(chosen)
        data = apply_catalog(data, cat)  # the file's own keys win
        before = {kind: data[kind].get("model") for kind in KINDS
                  if isinstance(data.get(kind), dict)}
        if ("screw.diameter" in overrides or "screw.model" in overrides) and isinstance(
                data.get("screw"), dict):
            # K_nt and K_sb stay "at the file's diameter", so --set scales them as a sweep would
            data["screw"].setdefault("stiffness_diameter", data["screw"].get("diameter"))
        for key, value in overrides.items():
            _set_raw(data, key, value)
        if any(f"{kind}.model" in overrides for kind in KINDS):
            data = apply_catalog(data, cat, keep=set(overrides), previous=before)
        design = parse_design(data)
    except DesignError as exc:
        raise DesignError(f"{path}: {exc.where}", exc.problem) from None
    check_plausible(design, str(path), strict)
    return design


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DesignError(str(path), "no such file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise DesignError(str(path), f"cannot read the file ({exc.__class__.__name__})") from None
    if not text.strip():
        raise DesignError(str(path), "the file is empty")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(str(path), f"not a valid TOML file ({exc})") from None


def _catalog_path(data: dict[str, Any], path: Path, given) -> str | None:
    """The catalogue to use: the caller's, else the file's (relative to it), else None."""
    if given is not None:
        return str(given)
    named = data.get("catalog")
    if named is None:
        return None
    if not isinstance(named, str):
        raise DesignError("catalog", f"expected a file path, got {named!r}")
    return str((path.parent / named) if not Path(named).is_absolute() else Path(named))


def _set_raw(data: dict[str, Any], key: str, value: Any) -> None:
    sec, name = split_key(key)
    data.setdefault(sec, {})[name] = value


def with_values(design: Design, values: dict[str, Any]) -> Design:
    """A copy of ``design`` with some dotted keys set to new values, validated again.

    Setting ``motor.model`` or ``screw.model`` fills that section from the design's catalogue;
    the other keys of ``values`` still win.

    Parameters
    ----------
    design : Design
        The design to start from.
    values : dict
        Dotted keys (``"controller.kp"``) mapped to SI numbers, unit strings (``"150 1/s"``),
        ``None`` (an optional key removed), or the structure a key takes (a list of moves).

    Returns
    -------
    Design
        The new design.

    Raises
    ------
    DesignError
        Naming the key: unknown, out of range, of the wrong dimension.

    Examples
    --------
    >>> import feeddrive as fd
    >>> from feeddrive.design import with_values
    >>> design = fd.load_design(fd.example_path("xy_table_lower_axis"))
    >>> with_values(design, {"table.mass": "95 kg"}).table.mass
    95.0
    """
    data = design.model_dump(exclude_none=True)
    if "screw.diameter" in values or "screw.model" in values:
        data["screw"].setdefault("stiffness_diameter", design.screw.diameter)
    for key, value in values.items():
        _set_raw(data, key, value)
    if any(f"{kind}.model" in values for kind in KINDS):
        before = {kind: getattr(design, kind).model for kind in KINDS}
        data = apply_catalog(data, load_catalog(design.catalog), keep=set(values),
                             previous=before)
    return parse_design(data)


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse one ``--set KEY=VALUE`` of the command line.

    Parameters
    ----------
    text : str
        ``KEY=VALUE``; VALUE is read as a TOML literal (a number, a list, a table), else
        taken as a string (``"25 mm"``).

    Returns
    -------
    tuple
        The dotted key and its value.

    Raises
    ------
    DesignError
        For text without ``=`` or an unknown key.
    """
    if "=" not in text:
        raise DesignError(text, "expected KEY=VALUE")
    key, raw = (s.strip() for s in text.split("=", 1))
    split_key(key)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    if isinstance(value, float) and not math.isfinite(value):
        raise DesignError(key, f"must be a finite number, got {raw!r}")
    return key, value


def example_path(name: str) -> Path:
    """The path of a design file shipped with feeddrive (``examples/`` of the repository).

    Parameters
    ----------
    name : str
        The file's name, with or without ``.toml``: ``"xy_table_lower_axis"``,
        ``"xy_table_upper_axis"``, ``"vertical_axis_belt"``, ``"machine"``.

    Returns
    -------
    Path
        The file, inside the installed package.

    Raises
    ------
    DesignError
        For a name that is not shipped, naming the ones that are.

    Examples
    --------
    >>> import feeddrive as fd
    >>> fd.example_path("vertical_axis_belt").name
    'vertical_axis_belt.toml'
    """
    folder = Path(__file__).resolve().parents[1] / "examples"
    file = folder / (name if name.endswith(".toml") else f"{name}.toml")
    if not file.is_file():
        shipped = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise DesignError(name, f"no such example; shipped: {shipped}")
    return file
