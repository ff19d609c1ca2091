"""Command-line interface: ``feeddrive evaluate`` and ``feeddrive demo``.

Bad input is reported on stderr as one line that names the key or file, with exit code 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from ._errors import DesignError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Integrated design of ball-screw feed drives with discrete controllers.")

BUNDLED = Path(__file__).parent / "examples" / "xy_table_lower_axis.toml"


def _fail(exc: DesignError) -> None:
    typer.echo(f"feeddrive: error: {exc}", err=True)
    raise typer.Exit(code=2)


def _load(file: Path, sets: list[str] | None):
    from .design import load_design, parse_assignment

    overrides = dict(parse_assignment(s) for s in sets or [])
    return load_design(file, overrides)


@app.command()
def evaluate(
    file: Annotated[Path, typer.Argument(help="design file (TOML)")],
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE, e.g. "
                                                   "controller.kp=150 or screw.lead='16 mm'")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object (SI units)")] = False,
) -> None:
    """Evaluate one design: every requirement of Eqs. 3-29."""
    try:
        design = _load(file, set_)
    except DesignError as exc:
        _fail(exc)
    from .evaluate import METRICS
    from .evaluate import evaluate as run
    from .report import metrics_json

    values = metrics_json(run(design))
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
        v = values[key]
        text = "n/a" if v is None else (f"{v:.6g}" if isinstance(v, float) else str(v))
        table.add_row(long_name, key, text, units)
    Console().print(table)


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("feeddrive-demo"),
    file: Annotated[Path, typer.Option(help="design file")] = BUNDLED,
) -> None:
    """Evaluate the bundled lower-axis example; write a report and Bode plots into OUT."""
    try:
        design = _load(file, None)
    except DesignError as exc:
        _fail(exc)
    from .report import write_report

    paths = write_report(design, out, source=str(file))
    for p in paths.values():
        typer.echo(f"wrote {p}")


def main() -> None:
    try:
        app()
    except DesignError as exc:  # a DesignError from deeper down still gets the short message
        typer.echo(f"feeddrive: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
