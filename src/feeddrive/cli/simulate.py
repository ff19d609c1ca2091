"""``feeddrive simulate circle`` and ``feeddrive simulate step``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import (
    Direction,
    bad_input,
    flag,
    load,
    out_folder,
    quantity,
    warnings_to_stderr,
)
from .evaluate import SetOption

__all__ = ["app", "circle", "step"]

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Time-domain simulation: circular test and step response.")


@app.command("circle")
def circle(
    file: Annotated[Path, typer.Argument(help="design file of the x axis (and y, by default)")],
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    y_design: Annotated[Path | None, typer.Option("--y-design", help="design file of the y axis")]
    = None,
    set_: SetOption = None,
    radius: Annotated[str | None, typer.Option(help="circle radius, e.g. 25mm")] = None,
    feed: Annotated[str | None, typer.Option(help="feed, e.g. 3000mm/min")] = None,
    revolutions: Annotated[float, typer.Option(help="revolutions")] = 1.0,
    direction: Annotated[Direction, typer.Option(help="ccw, cw or both (both gives hysteresis)")]
    = Direction.ccw,
    no_friction: Annotated[bool, flag("--no-friction", help="switch friction off")] = False,
    substeps: Annotated[int | None, typer.Option(help="plant sub-steps per sample")] = None,
    seed: Annotated[int, typer.Option(help="seed of the measurement noise")] = 0,
) -> None:
    """Simulate a two-axis circular test; write trace.csv, summary.json and polar.png."""
    from ..io.timedomain import write_circle
    from ..timedomain.circle import circular_tests

    sets = list(set_ or [])
    if radius is not None:
        sets.append(f"operation.circle_radius={radius}")
    if feed is not None:
        sets.append(f"operation.feed={feed}")
    dx = load(file, sets)
    dy = load(y_design, sets) if y_design is not None else dx
    out_folder(out)  # before the simulation: a path that cannot be written is said now
    with bad_input(), warnings_to_stderr():
        if substeps is not None and substeps < 1:
            raise DesignError("--substeps", "must be at least 1")
        run = circular_tests([(dx, dy)], revolutions=revolutions, direction=direction.value,
                             friction=not no_friction, substeps=substeps, seed=seed)
    summary = write_circle(out, run, title=dx.name)
    if not summary["stable"]:
        typer.echo("feeddrive: warning: the loop is unstable: " + str(summary.get(
            "message", "see summary.json")), err=True)
    typer.echo(f"wrote {out}/trace.csv, summary.json, polar.png")


@app.command("step")
def step(
    file: Annotated[Path, typer.Argument(help="design file")],
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    set_: SetOption = None,
    size: Annotated[str, typer.Option("--step", help="step size, e.g. 1mm")] = "1mm",
    duration: Annotated[str, typer.Option(help="duration, e.g. 0.3s")] = "0.3 s",
    no_friction: Annotated[bool, flag("--no-friction", help="switch friction off")] = False,
) -> None:
    """Step and ramp response of one axis; write step.csv, ramp.csv, summary.json, step.png."""
    from ..io.timedomain import write_step
    from ..timedomain.step import step_response

    design = load(file, set_)
    out_folder(out)
    with bad_input():
        result = step_response(design, step=quantity(size, "m", "--step",
                                                     like="operation.circle_radius"),
                               duration=quantity(duration, "s", "--duration"),
                               friction=not no_friction)
    write_step(out, result)
    if not bool(result.stable):
        typer.echo("feeddrive: warning: the loop is unstable: the step and ramp responses grow "
                   "without bound (summary.json has only stable: false)", err=True)
    typer.echo(f"wrote {out}/step.csv, ramp.csv, summary.json, step.png")
