"""The command line (docs/cli.md): a typer app with one module per command group.

Bad input is reported on stderr as one line that names the key, file or flag, with exit
code 2. It parses, calls and prints: the files are written by :mod:`feeddrive.io`, on figures
of their own (no pyplot, so no backend is chosen).
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from ..errors import FeeddriveError
from . import _common, identify, simulate
from ._common import BUNDLED, flag, message, os_message
from .evaluate import catalog_list, check, demo, evaluate
from .explore import explore
from .interop import export
from .optimize import optimize
from .sweep import figures, plot_surface, sweep

__all__ = ["BUNDLED", "app", "catalog_app", "main", "plot_app"]

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Integrated design of ball-screw feed drives with discrete controllers.")


def _version(value: bool) -> None:
    if value:
        from .._version import __version__

        typer.echo(f"feeddrive {__version__}")
        raise typer.Exit()


@app.callback()
def _root(ctx: typer.Context,
          version: Annotated[bool, flag("--version", callback=_version, is_eager=True,
                                        help="print the version and exit")] = False,
          strict: Annotated[bool, flag(
              "--strict", help="make a value no feed drive has (a 25 m screw: a bare number "
              "is SI) an error, not a warning")] = False):
    """Integrated design of ball-screw feed drives with discrete controllers."""
    ctx.obj = _common.Invocation(strict=strict)


app.command()(evaluate)
app.command()(check)
app.command()(demo)
app.command()(sweep)
app.command()(figures)
app.command()(optimize)
app.command()(export)
app.command()(explore)
plot_app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                       help="Figures of sweep results.")
plot_app.command("surface")(plot_surface)
app.add_typer(plot_app, name="plot")
catalog_app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                          help="Catalogues of motors and ball screws.")
catalog_app.command("list")(catalog_list)
app.add_typer(catalog_app, name="catalog")
app.add_typer(simulate.app, name="simulate")
app.add_typer(identify.app, name="identify")


def main() -> None:
    """The ``feeddrive`` console script: bad options and values end in one line, exit code 2."""
    import warnings

    with warnings.catch_warnings():  # the filter for this command only
        # numpy's floating-point notices (a value no feed drive has overflows a power) are
        # not the user's: the implausible value is warned about by name, the numbers inf/NaN
        warnings.filterwarnings("ignore", category=RuntimeWarning,
                                message=r"(overflow|invalid value|divide by zero|underflow) "
                                        r"encountered")
        code = _run_app()
    sys.exit(code)


def _run_app() -> int:
    """The app's exit code: bad input in one line (2), a usage error click's."""
    try:
        code = app(standalone_mode=False)
    except FeeddriveError as exc:  # an error from deeper down still gets the short message
        typer.echo(f"feeddrive: error: {message(exc)}", err=True)
        return 2
    except OSError as exc:  # a file that cannot be read or written, wherever it shows
        typer.echo(f"feeddrive: error: {os_message(exc)}", err=True)
        return 2
    except Exception as exc:
        return _usage_error(exc)
    return code if isinstance(code, int) else 0


def _usage_error(exc: Exception) -> int:
    """Report a command-line usage error (a bad choice, an unknown option, a missing
    argument) in one line and return its exit code; anything else is re-raised.

    The errors are click's, whichever copy of click typer uses, so they are recognised by what
    they offer (``format_message`` and ``exit_code``) rather than by class.
    """
    name = type(exc).__name__
    if name == "Abort":
        return 1
    if not (hasattr(exc, "format_message") and hasattr(exc, "exit_code")):
        raise exc
    if name == "NoArgsIsHelpError":  # a group called without a command: its help
        exc.show()
        return exc.exit_code
    ctx = getattr(exc, "ctx", None)
    hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    typer.echo(f"feeddrive: error: {exc.format_message()}{hint}", err=True)
    return exc.exit_code
