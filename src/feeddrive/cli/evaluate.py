"""``feeddrive evaluate``, ``feeddrive check`` and ``feeddrive demo``."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import (
    BUNDLED,
    FrequencyOption,
    FrequencyUnit,
    bad_input,
    flag,
    literal,
    load,
    number_column,
    out_folder,
    print_table,
)

__all__ = ["CatalogOption", "Search", "SearchOption", "SetOption", "catalog_list", "check", "demo",
           "evaluate"]

SetOption = Annotated[list[str] | None, typer.Option(
    "--set", help="KEY=VALUE, e.g. controller.kp=150 or screw.lead='16 mm'")]
CatalogOption = Annotated[Path | None, typer.Option(
    "--catalog", help="catalogue for motor.model / screw.model (default: the file's, "
    "else the shipped one)")]


class Search(StrEnum):
    grid = "grid"
    certified = "certified"


SearchOption = Annotated[Search, typer.Option(
    help="certified (the default): prove every crossing and extremum found (roots of "
    "polynomials in tan^2(theta/2), isolated with rounding radii), and flag each design whose "
    "proof could not be completed ('certified'); grid: refine only the sign changes and local "
    "minima the grid shows, faster but it can miss a crossing pair between two grid points "
    "near a resonance, so a margin or the bandwidth can be wrong (docs/model.md)")]


def evaluate(
    file: Annotated[Path, typer.Argument(help="design file (TOML)")],
    set_: SetOption = None,
    catalog: CatalogOption = None,
    as_json: Annotated[bool, flag("--json", help="print one JSON object (SI units)")] = False,
    search: SearchOption = Search.certified,
) -> None:
    """Evaluate one design: every metric of the paper's equations 3-29 and the sizing checks."""
    design = load(file, set_, catalog)
    from ..analysis.evaluation import evaluate as run
    from ..analysis.metric_table import METRICS
    from ..io.jsonout import format_value, metrics_json

    values = metrics_json(run(design, search=search.value))
    if as_json:
        typer.echo(json.dumps(values))
        return
    from rich.table import Table

    table = Table(title=design.name or str(file))
    table.add_column("requirement")
    number_column(table, "key", justify="left")
    number_column(table, "value")
    number_column(table, "unit", justify="left")
    for key, (units, long_name) in METRICS.items():
        table.add_row(literal(long_name), key, format_value(values[key]), literal(units))
    print_table(table)


def demo(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("feeddrive-demo"),
    file: Annotated[Path, typer.Option(help="design file")] = BUNDLED,
    frequency_unit: FrequencyOption = FrequencyUnit.hz,
) -> None:
    """Evaluate the bundled lower-axis example; write a report, Bode and Nyquist plots into OUT."""
    design = load(file, None)
    out_folder(out)
    from ..io.report import write_report

    for p in write_report(design, out, source=str(file),
                          frequency_unit=frequency_unit.value).values():
        typer.echo(f"wrote {p}")


def check(
    file: Annotated[Path, typer.Argument(help="design file (TOML) with a [requirements] table")],
    set_: SetOption = None,
    catalog: CatalogOption = None,
    as_json: Annotated[bool, flag("--json", help="print one JSON object (SI units)")] = False,
    search: SearchOption = Search.certified,
    report: Annotated[Path | None, typer.Option(
        "--report", help="also write a self-contained HTML report to this file: the "
        "requirements, the duty cycle's motion profile and torque-speed diagram, the Bode "
        "plot")] = None,
) -> None:
    """Hold the design against its [requirements] (and stability): exit 0 if all pass, 1 if not."""
    from ..analysis.evaluation import evaluate_envelope
    from ..analysis.requirements import hold
    from ..io.jsonout import check_json

    design = load(file, set_, catalog)
    with bad_input():
        metrics, where = evaluate_envelope(design, search=search.value)
        out = check_json(hold(design, metrics, where), metrics)
        if design.operation.rapid_speed is not None or design.operation.moves:
            from ..analysis.duty_cycle import duty_cycle
            from ..io.jsonout import phases_json

            out["phases"] = phases_json(duty_cycle(design))
    if report is not None:
        from ..io.html_report import write_html_report

        with bad_input():
            if report.suffix.lower() not in (".html", ".htm"):
                raise DesignError("--report", f"expected an .html file, got {report.name!r}")
            try:
                write_html_report(design, metrics, out, report, source=str(file))
            except OSError as exc:
                raise DesignError("--report", f"cannot write {report} ({exc.strerror})") \
                    from None
        typer.echo(f"wrote {report}", err=as_json)  # stdout is the JSON under --json
    if as_json:
        typer.echo(json.dumps(out))
    else:
        _check_table(out, design.name or str(file))
    raise typer.Exit(code=0 if out["pass"] else 1)


def _check_table(out: dict, title: str) -> None:
    from rich.table import Table

    from ..io.jsonout import format_value, requirement_note, value_as_bound

    table = Table(title=f"{title}: {'PASS' if out['pass'] else 'FAIL'}")
    number_column(table, "requirement", justify="left")
    for name, justify in (("bound", "left"), ("value", "right"), ("slack", "right"),
                          ("unit", "left")):
        number_column(table, name, justify=justify)
    table.add_column("")
    envelope = "envelope_worst" in out
    if envelope:
        table.add_column("worst at", justify="left")
    for row in out["requirements"]:
        verdict = "[green]pass[/green]" if row["pass"] else "[red]fail[/red]"
        shown = value_as_bound(row)  # the value in the bound's unit too, as it was typed
        value = format_value(row["value"]) + (f" ({shown})" if shown else "")
        cells = [row["metric"], literal(row["bound"]), literal(value),
                 format_value(row["slack"]), literal(row["units"]),
                 verdict + literal(requirement_note(row))]
        if envelope:
            cells.append(literal(_point_text(row.get("worst_at"))))
        table.add_row(*cells)
    print_table(table)


def _point_text(point: dict | None) -> str:
    """An envelope point as the check's table shows it: "x = 50 mm, 45 kg"; "" for none."""
    if point is None:
        return ""
    x = point["nut_position_m"]
    where = "Part I's screw" if x is None else f"x = {x * 1e3:.4g} mm"
    return f"{where}, {point['payload_kg']:.4g} kg"


class _CatalogKind(StrEnum):
    motor = "motor"
    screw = "screw"


#: catalogue keys shown in a datasheet's unit rather than SI: key -> (unit, factor from SI)
_DATASHEET_UNITS = {"max_speed": ("rpm", 60.0 / (2.0 * 3.141592653589793))}


def _shown_unit(key: str) -> str:
    from ..design.schema import key_info

    name = key.split(".", 1)[1]
    if name in _DATASHEET_UNITS:
        return _DATASHEET_UNITS[name][0]
    unit = key_info(key)[0]
    return "1" if unit in (None, "") else unit


def _cell(kind: str, key: str, value) -> str:
    """A catalogue value as the table shows it: numbers to 6 digits (speeds in rpm), a
    choice or flag as it is written."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return f"{value * _DATASHEET_UNITS.get(key, ('', 1.0))[1]:.6g}"
    return literal(value)


def catalog_list(
    kind: Annotated[_CatalogKind | None, typer.Option(help="motor or screw (default: both)")] = None,
    maker: Annotated[str | None, typer.Option(
        help="only this maker's entries (any part of the name, any case: mitsubishi)")] = None,
    catalog: CatalogOption = None,
    as_json: Annotated[bool, flag("--json", help="print one JSON object (SI units)")] = False,
) -> None:
    """List what a catalogue holds: every model with its maker and values (SI units)."""
    from ..design.catalog import KINDS, load_catalog

    with bad_input():
        cat = load_catalog(str(catalog) if catalog is not None else None)
        kinds = [kind.value] if kind is not None else list(KINDS)
        if maker is None:
            shown = {k: cat.entries[k] for k in kinds}
        elif kind is None:  # a maker of motors only lists no screws, and the other way round
            shown = {k: _of_maker(cat, k, maker) for k in kinds}
            if not any(shown.values()):
                cat.of_maker(kinds[0], maker)  # names the makers
        else:
            shown = {kind.value: cat.of_maker(kind.value, maker)}
    if as_json:
        typer.echo(json.dumps({"catalog": cat.path, **{
            k: {m: {**({"maker": cat.makers[k][m]} if m in cat.makers[k] else {}), **e}
                for m, e in entries.items()} for k, entries in shown.items()}}))
        return
    from rich.table import Table

    for k, entries in shown.items():
        if not entries:
            continue
        keys = sorted({key for entry in entries.values() for key in entry})
        table = Table(title=f"{k}s in {cat.path}")
        number_column(table, "model", justify="left")
        number_column(table, "maker", justify="left")
        for key in keys:
            number_column(table, f"{key} [{_shown_unit(f'{k}.{key}')}]")
        for model, entry in entries.items():
            table.add_row(literal(model), cat.makers[k].get(model, ""),
                          *(_cell(k, c, entry[c]) if c in entry else "" for c in keys))
        print_table(table)


def _of_maker(cat, kind: str, maker: str) -> dict:
    from ..errors import DesignError

    try:
        return cat.of_maker(kind, maker)
    except DesignError:
        return {}
