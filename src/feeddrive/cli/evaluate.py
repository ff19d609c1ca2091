"""``feeddrive evaluate``, ``feeddrive check`` and ``feeddrive demo``."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import BUNDLED, FrequencyOption, FrequencyUnit, bad_input, flag, load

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
    help="certified (the default): prove from the responses' poles and residues that no "
    "crossing or extremum hides between frequency-grid points, and flag each design whose "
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
    """Evaluate one design: every requirement of Eqs. 3-29 and the sizing checks."""
    design = load(file, set_, catalog)
    from ..analysis.catalog import METRICS
    from ..analysis.evaluation import evaluate as run
    from ..io.jsonout import format_value, metrics_json

    values = metrics_json(run(design, search=search.value))
    if as_json:
        typer.echo(json.dumps(values))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=design.name or str(file))
    table.add_column("requirement")
    table.add_column("key", style="dim")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for key, (units, long_name) in METRICS.items():
        table.add_row(long_name, key, format_value(values[key]), units)
    Console().print(table)


def demo(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("feeddrive-demo"),
    file: Annotated[Path, typer.Option(help="design file")] = BUNDLED,
    frequency_unit: FrequencyOption = FrequencyUnit.hz,
) -> None:
    """Evaluate the bundled lower-axis example; write a report, Bode and Nyquist plots into OUT."""
    design = load(file, None)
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
    from ..analysis.evaluation import evaluate as run
    from ..analysis.requirements import hold
    from ..io.jsonout import check_json

    design = load(file, set_, catalog)
    with bad_input():
        metrics = run(design, search=search.value)
        out = check_json(hold(design, metrics), metrics)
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
    if as_json:
        typer.echo(json.dumps(out))
    else:
        _check_table(out, design.name or str(file))
    raise typer.Exit(code=0 if out["pass"] else 1)


def _check_table(out: dict, title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    from ..io.jsonout import format_value

    table = Table(title=f"{title}: {'PASS' if out['pass'] else 'FAIL'}")
    table.add_column("requirement", overflow="fold")
    for name, justify in (("bound", "left"), ("value", "right"), ("slack", "right"),
                          ("unit", "left"), ("", "left")):
        table.add_column(name, justify=justify)
    for row in out["requirements"]:
        verdict = "[green]pass[/green]" if row["pass"] else "[red]fail[/red]"
        note = f" (missing {', '.join(row['missing'])})" if "missing" in row else ""
        if row.get("certified") is False:
            note += " (not certified)"
        table.add_row(row["metric"], row["bound"], format_value(row["value"]),
                      format_value(row["slack"]), row["units"], verdict + note)
    Console().print(table)


class _Kind(StrEnum):
    motor = "motor"
    screw = "screw"


def _cell(value) -> str:
    """A catalogue value as the table shows it: numbers to 6 digits, a choice or flag as is."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{value:.6g}"
    return str(value).lower() if isinstance(value, bool) else str(value)


def catalog_list(
    kind: Annotated[_Kind | None, typer.Option(help="motor or screw (default: both)")] = None,
    catalog: CatalogOption = None,
    as_json: Annotated[bool, flag("--json", help="print one JSON object (SI units)")] = False,
) -> None:
    """List what a catalogue holds: every model with its values (SI units)."""
    from ..design.catalog import KINDS, load_catalog
    from ..design.schema import key_info

    with bad_input():
        cat = load_catalog(str(catalog) if catalog is not None else None)
    kinds = [kind.value] if kind is not None else list(KINDS)
    if as_json:
        typer.echo(json.dumps({"catalog": cat.path, **{k: cat.entries[k] for k in kinds}}))
        return
    from rich.console import Console
    from rich.table import Table

    for k in kinds:
        keys = sorted({key for entry in cat.entries[k].values() for key in entry})
        table = Table(title=f"{k}s in {cat.path}")
        table.add_column("model")
        for key in keys:
            table.add_column(f"{key} [{key_info(f'{k}.{key}')[0] or '1'}]", justify="right")
        for model, entry in cat.entries[k].items():
            table.add_row(model, *(_cell(entry[c]) if c in entry else "" for c in keys))
        Console().print(table)
