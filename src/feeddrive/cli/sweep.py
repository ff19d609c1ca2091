"""``feeddrive sweep``, ``feeddrive plot surface`` and ``feeddrive figures``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError, FeeddriveError, StoreError
from ._common import (
    BUNDLED,
    SurfaceKind,
    bad_input,
    fail,
    flag,
    load,
    out_file,
    out_folder,
    pairs,
    progress,
    quantity,
    warnings_to_stderr,
)
from .evaluate import Search, SearchOption, SetOption

__all__ = ["figures", "plot_surface", "sweep"]


def sweep(
    file: Annotated[Path, typer.Argument(help="design file (TOML)")],
    vary: Annotated[list[str], typer.Option("--vary", help="KEY=START:STOP:NUM[:log] or "
                                            "KEY=v1,v2,...; one grid dimension each, in order")],
    out: Annotated[Path, typer.Option("--out", help="result store: PATH.zarr or PATH.nc")],
    set_: SetOption = None,
    chunk: Annotated[int, typer.Option(help="designs per block (memory is set by this)")] = 65536,
    scheduler: Annotated[str | None, typer.Option(help="dask.distributed scheduler address, "
                                                  "e.g. tcp://127.0.0.1:8786")] = None,
    resume: Annotated[bool, flag(help="finish an interrupted .zarr sweep")] = False,
    overwrite: Annotated[bool, flag(help="replace an existing store")] = False,
    search: SearchOption = Search.certified,
) -> None:
    """Evaluate the outer product of the --vary axes, block by block, into a zarr or netCDF store."""
    from ..design.schema import split_key
    from ..sweeps.axes import parse_spec
    from ..sweeps.run import run_sweep

    design = load(file, set_)
    out_folder(out.parent if str(out.parent) else Path("."), "--out")
    if out.exists() and out.suffix == ".nc" and out.is_dir():
        fail(f"--out: {out} is a folder; expected a .nc file")
    with bad_input():
        grid = {}
        for item in vary:
            if "=" not in item:
                raise DesignError(item, "expected KEY=SPEC")
            key, spec = (s.strip() for s in item.split("=", 1))
            split_key(key)  # names an unknown key with a suggestion
            if key in grid:
                raise DesignError(key, "varied twice")
            grid[key] = parse_spec(key, spec)
        if chunk < 1:
            raise DesignError("--chunk", "must be at least 1")
        attrs = {"design_file": str(file), "design_text": file.read_text(encoding="utf-8"),
                 "set_values": json.dumps(set_ or []), "vary": json.dumps(vary)}
        try:
            with progress(math.prod(len(v) for v in grid.values())) as advance:
                run_sweep(design, grid, out, chunk=chunk, scheduler=scheduler, resume=resume,
                          overwrite=overwrite, attrs=attrs, progress=advance,
                          search=search.value)
        except KeyboardInterrupt:
            typer.echo(f"feeddrive: interrupted; every finished block is in {out}: run the same "
                       "command with --resume to finish it", err=True)
            raise typer.Exit(code=130) from None
    typer.echo(f"wrote {out}")


def plot_surface(
    result: Annotated[Path, typer.Argument(help="sweep result (.zarr or .nc)")],
    x: Annotated[str, typer.Option("--x", help="grid dimension on the x axis")],
    y: Annotated[str, typer.Option("--y", help="grid dimension on the y axis")],
    z: Annotated[str, typer.Option("--z", help="metric to draw, e.g. contour_error_ratio")],
    at: Annotated[list[str] | None, typer.Option("--at", help="KEY=VALUE fixing another "
                                                 "dimension (nearest grid value)")] = None,
    kind: Annotated[SurfaceKind, typer.Option(help="surface or heatmap")] = SurfaceKind.surface,
    out: Annotated[Path | None, typer.Option(help="image file")] = None,
    log: Annotated[bool | None, flag("--log/--linear", help="colour (or z) scale; "
                                             "default: log when z spans decades")] = None,
    bound: Annotated[list[str] | None, typer.Option(
        "--bound", help="a level to draw as a contour, in z's unit (default: the stored "
        "design's requirement bounds on z)")] = None,
) -> None:
    """Draw one metric over two grid dimensions; unstable designs are masked, and --z stable
    draws the stability map itself."""
    from ..io.figures import write_surface
    from ..sweeps.stores import open_sweep

    if out is not None:
        out_file(out)
    with bad_input():
        fixed = pairs(at, "--at")
        with warnings_to_stderr():
            ds = open_sweep(result)
        target = out or result.with_name(f"{result.stem}_{z}.png")
        levels = None
        if bound:
            units = ds[z].attrs.get("units", "") if z in ds else ""
            if units == "dB":  # pint's dB is logarithmic: read the number
                bound = [b.strip().removesuffix("dB") for b in bound]
                units = ""
            levels = [quantity(b, "" if units == "1" else units, "--bound", positive=False)
                      for b in bound]
        try:
            with warnings_to_stderr():
                write_surface(target, ds, x, y, z, at=fixed, kind=kind.value, log=log,
                              bounds=levels)
        except FeeddriveError:
            raise
        except (RuntimeError, ValueError) as exc:  # a codec's: a chunk that is not its data
            raise StoreError(str(result), f"a chunk of the store cannot be read ({exc}): "
                             "run the sweep again with --overwrite") from None
    typer.echo(f"wrote {target}")


def figures(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("feeddrive-figures"),
    file: Annotated[Path, typer.Option(help="design file")] = BUNDLED,
) -> None:
    """Reproduce the paper's figures 7-13 (parametric study) and 17-18 (circular tests)."""
    from ..io.paper import write_paper_figures

    design = load(file, None)
    out_folder(out)
    for path in write_paper_figures(design, out, lambda name: load(BUNDLED.with_name(name),
                                                                   None)):
        typer.echo(f"wrote {path}")
