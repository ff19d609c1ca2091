"""The command line (docs/cli.md): a typer app with one module per command group.

Bad input is reported on stderr as one line that names the key, file or flag, with exit
code 2. Only this layer picks a matplotlib backend (Agg) and writes figures.
"""

from __future__ import annotations

import sys

import typer

from ..errors import FeeddriveError
from . import identify, simulate
from ._common import BUNDLED, message
from .evaluate import demo, evaluate
from .sweep import figures, plot_surface, sweep

__all__ = ["BUNDLED", "app", "main"]

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Integrated design of ball-screw feed drives with discrete controllers.")
app.command()(evaluate)
app.command()(demo)
app.command()(sweep)
app.command()(figures)
plot_app = typer.Typer(add_completion=False, no_args_is_help=True, help="Figures of sweep results.")
plot_app.command("surface")(plot_surface)
app.add_typer(plot_app, name="plot")
app.add_typer(simulate.app, name="simulate")
app.add_typer(identify.app, name="identify")


def main() -> None:
    """The ``feeddrive`` console script."""
    try:
        app()
    except FeeddriveError as exc:  # an error from deeper down still gets the short message
        typer.echo(f"feeddrive: error: {message(exc)}", err=True)
        sys.exit(2)
