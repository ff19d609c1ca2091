"""``feeddrive simulate circle`` and ``feeddrive simulate step``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import Direction, bad_input, flag, load, pyplot, quantity, save, warnings_to_stderr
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
    from ..io.jsonout import circle_summary, circle_trace
    from ..io.tables import write_csv
    from ..plot.polar import polar_error
    from ..timedomain.circle import circular_tests

    sets = list(set_ or [])
    if radius is not None:
        sets.append(f"operation.circle_radius={radius}")
    if feed is not None:
        sets.append(f"operation.feed={feed}")
    dx = load(file, sets)
    dy = load(y_design, sets) if y_design is not None else dx
    with bad_input(), warnings_to_stderr():
        if substeps is not None and substeps < 1:
            raise DesignError("--substeps", "must be at least 1")
        run = circular_tests([(dx, dy)], revolutions=revolutions, direction=direction.value,
                             friction=not no_friction, substeps=substeps, seed=seed)
    out.mkdir(parents=True, exist_ok=True)
    dirs = list(run.direction.values)
    write_csv(out / "trace.csv", circle_trace(run, 0, dirs[0]))
    if len(dirs) > 1:
        write_csv(out / "trace_cw.csv", circle_trace(run, 0, "cw"))
    summary = circle_summary(run, 0)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plt = pyplot()
    fig = plt.figure(figsize=(5.5, 5.8))
    polar_error(run, 0, ax=fig.add_subplot(projection="polar"), title=dx.name)
    save(fig, out / "polar.png")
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
    from ..io.jsonout import step_summary, step_traces
    from ..io.tables import write_csv
    from ..plot.timedomain import step as draw_step
    from ..timedomain.step import step_response

    design = load(file, set_)
    with bad_input():
        result = step_response(design, step=quantity(size, "m", "--step",
                                                     like="operation.circle_radius"),
                               duration=quantity(duration, "s", "--duration"),
                               friction=not no_friction)
    out.mkdir(parents=True, exist_ok=True)
    for name, columns in step_traces(result).items():
        write_csv(out / f"{name}.csv", columns)
    (out / "summary.json").write_text(json.dumps(step_summary(result), indent=2) + "\n")
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    draw_step(result, axes=axes)
    save(fig, out / "step.png")
    if not bool(result.stable):
        typer.echo("feeddrive: warning: the loop is unstable: the step and ramp responses grow "
                   "without bound (summary.json has only stable: false)", err=True)
    typer.echo(f"wrote {out}/step.csv, ramp.csv, summary.json, step.png")
