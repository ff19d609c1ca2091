"""``feeddrive export``: the design's systems for MATLAB, NumPy or any tool."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from ._common import bad_input, load, out_file
from .evaluate import CatalogOption, SetOption

__all__ = ["Format", "export"]


class Format(StrEnum):
    """The export formats."""

    mat = "mat"
    json = "json"
    npz = "npz"


def export(
    file: Annotated[Path, typer.Argument(help="design file (TOML)")],
    out: Annotated[Path, typer.Option("--out", help="output file")],
    fmt: Annotated[Format | None, typer.Option("--format", help="mat, json or npz (default: "
                                               "the --out suffix)")] = None,
    set_: SetOption = None,
    catalog: CatalogOption = None,
) -> None:
    """Write the state-space matrices (A, B, C, D, Ts) of G_m, P_table, P_motor, L, G_c, G_o
    and G_sat under those names, for MATLAB (.mat), NumPy (.npz) or any tool (.json)."""
    from ..interop.export import export_systems

    design = load(file, set_, catalog)
    out_file(out)
    with bad_input():
        path = export_systems(design, out, fmt.value if fmt is not None else None)
    typer.echo(f"wrote {path}")
