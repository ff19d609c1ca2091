"""``feeddrive explore``: the design in the browser (docs/explore.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import bad_input, flag, load
from .evaluate import CatalogOption, SetOption

__all__ = ["explore"]


def explore(
    file: Annotated[Path, typer.Argument(help="design file (TOML)")],
    port: Annotated[int, typer.Option(help="port to serve on")] = 5006,
    host: Annotated[str, typer.Option(help="address to bind (127.0.0.1: this machine only)")]
    = "127.0.0.1",
    no_browser: Annotated[bool, flag("--no-browser", help="do not open a browser")] = False,
    y_design: Annotated[Path | None, typer.Option(
        "--y-design", help="design file of the circular test's y axis (default: the design)")]
    = None,
    front: Annotated[Path | None, typer.Option(
        help="an optimisation front (feeddrive optimize's front.nc) to pick designs from")]
    = None,
    set_: SetOption = None,
    catalog: CatalogOption = None,
) -> None:
    """Explore the design in the browser: sliders for the screw, the table and the gains, and
    the margins, Bode and Nyquist plots, check table and design map following every change;
    the circular test on demand, and a front to pick designs from."""
    design = load(file, set_, catalog)
    other = load(y_design, None, catalog) if y_design is not None else None
    with bad_input():
        if not 0 < port < 65536:
            raise DesignError("--port", f"must be 1 to 65535, got {port}")
        try:
            from ..explore.app import serve
        except ImportError as exc:
            raise DesignError("explore", f"needs Panel: pip install 'feeddrive[explore]' "
                              f"({exc.name} is missing)") from None
        from ..explore.state import load_front

        loaded = load_front(front) if front is not None else None
    typer.echo(f"feeddrive explore: http://{host}:{port}/ (Ctrl-C to stop)", err=True)
    try:
        serve(design, port=port, host=host, show=not no_browser, y_design=other, front=loaded)
    except KeyboardInterrupt:
        raise typer.Exit(code=0) from None
