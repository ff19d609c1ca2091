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
    """The design of ``file`` with ``--set`` applied; bad input ends the command (exit 2)."""
    from .design import load_design, parse_assignment

    try:
        overrides = dict(parse_assignment(s) for s in sets or [])
        return load_design(file, overrides)
    except DesignError as exc:
        _fail(exc)


@app.command()
def evaluate(
    file: Annotated[Path, typer.Argument(help="design file (TOML)")],
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE, e.g. "
                                                   "controller.kp=150 or screw.lead='16 mm'")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object (SI units)")] = False,
) -> None:
    """Evaluate one design: every requirement of Eqs. 3-29."""
    design = _load(file, set_)
    from .evaluate import METRICS
    from .evaluate import evaluate as run
    from .report import format_value, metrics_json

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
        table.add_row(long_name, key, format_value(values[key]), units)
    Console().print(table)


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("feeddrive-demo"),
    file: Annotated[Path, typer.Option(help="design file")] = BUNDLED,
) -> None:
    """Evaluate the bundled lower-axis example; write a report and Bode plots into OUT."""
    design = _load(file, None)
    from .report import write_report

    paths = write_report(design, out, source=str(file))
    for p in paths.values():
        typer.echo(f"wrote {p}")


@app.command()
def sweep(
    file: Annotated[Path, typer.Argument(help="design file (TOML)")],
    vary: Annotated[list[str], typer.Option("--vary", help="KEY=START:STOP:NUM[:log] or "
                                            "KEY=v1,v2,...; one grid dimension each, in order")],
    out: Annotated[Path, typer.Option("--out", help="result store: PATH.zarr or PATH.nc")],
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE")] = None,
    chunk: Annotated[int, typer.Option(help="designs per block (memory is set by this)")] = 65536,
    scheduler: Annotated[str | None, typer.Option(help="dask.distributed scheduler address, "
                                                  "e.g. tcp://127.0.0.1:8786")] = None,
    resume: Annotated[bool, typer.Option(help="finish an interrupted .zarr sweep")] = False,
    overwrite: Annotated[bool, typer.Option(help="replace an existing store")] = False,
) -> None:
    """Evaluate the outer product of the --vary axes, block by block, into a zarr or netCDF store."""
    from .design import parse_assignment
    from .sweeps import parse_spec, run_sweep

    try:
        design = _load(file, set_)
        grid = {}
        for item in vary:
            if "=" not in item:
                raise DesignError(item, "expected KEY=SPEC")
            key, spec = (s.strip() for s in item.split("=", 1))
            parse_assignment(f"{key}=0")  # names an unknown key with a suggestion
            if key in grid:
                raise DesignError(key, "varied twice")
            grid[key] = parse_spec(key, spec)
        if chunk < 1:
            raise DesignError("--chunk", "must be at least 1")
        total = 1
        for v in grid.values():
            total *= len(v)
        attrs = {"design_file": str(file), "design_text": file.read_text(encoding="utf-8"),
                 "set_values": json.dumps(set_ or []), "vary": json.dumps(vary)}
        with _progress(total) as advance:
            run_sweep(design, grid, out, chunk=chunk, scheduler=scheduler, resume=resume,
                      overwrite=overwrite, attrs=attrs, progress=advance)
    except DesignError as exc:
        _fail(exc)
    except OSError as exc:
        typer.echo(f"feeddrive: error: {exc}", err=True)
        raise typer.Exit(code=2) from None
    typer.echo(f"wrote {out}")


plot_app = typer.Typer(add_completion=False, no_args_is_help=True, help="Figures of sweep results.")
app.add_typer(plot_app, name="plot")


@plot_app.command("surface")
def plot_surface(
    result: Annotated[Path, typer.Argument(help="sweep result (.zarr or .nc)")],
    x: Annotated[str, typer.Option("--x", help="grid dimension on the x axis")],
    y: Annotated[str, typer.Option("--y", help="grid dimension on the y axis")],
    z: Annotated[str, typer.Option("--z", help="metric to draw, e.g. contour_error_ratio")],
    at: Annotated[list[str] | None, typer.Option("--at", help="KEY=VALUE fixing another "
                                                 "dimension (nearest grid value)")] = None,
    kind: Annotated[str, typer.Option(help="surface or heatmap")] = "surface",
    out: Annotated[Path | None, typer.Option(help="image file")] = None,
) -> None:
    """Draw one metric over two grid dimensions; unstable designs are masked."""
    from .plots import open_result, surface

    try:
        fixed = {}
        for item in at or []:
            if "=" not in item:
                raise DesignError(item, "expected KEY=VALUE")
            k, v = (t.strip() for t in item.split("=", 1))
            fixed[k] = v
        ds = open_result(result)
        target = out or result.with_name(f"{result.stem}_{z}.png")
        surface(ds, x, y, z, at=fixed, kind=kind, out=target)
    except DesignError as exc:
        _fail(exc)
    typer.echo(f"wrote {target}")


@app.command()
def figures(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("feeddrive-figures"),
    file: Annotated[Path, typer.Option(help="design file")] = BUNDLED,
) -> None:
    """Reproduce the paper's Figs. 7-13 (parametric study) for the bundled lower-axis example."""
    design = _load(file, None)
    from .design import load_design
    from .plots import circular_figures, paper_figures

    for path in paper_figures(design, out):
        typer.echo(f"wrote {path}")
    axes = {"80 kg axis": design,
            "25 kg axis": load_design(BUNDLED.with_name("xy_table_upper_axis.toml"))}
    paths, summaries = circular_figures(axes, out)
    for path in paths:
        typer.echo(f"wrote {path}")
    (out / "circular_tests.json").write_text(json.dumps(
        {axis: {str(kp): s for kp, s in runs.items()} for axis, runs in summaries.items()},
        indent=2, default=float) + "\n")


sim_app = typer.Typer(add_completion=False, no_args_is_help=True,
                      help="Time-domain simulation: circular test and step response.")
app.add_typer(sim_app, name="simulate")


@sim_app.command("circle")
def simulate_circle(
    file: Annotated[Path, typer.Argument(help="design file of the x axis (and y, by default)")],
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    y_design: Annotated[Path | None, typer.Option("--y-design", help="design file of the y axis")]
    = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE (both axes)")] = None,
    radius: Annotated[str | None, typer.Option(help="circle radius, e.g. 25mm")] = None,
    feed: Annotated[str | None, typer.Option(help="feed, e.g. 3000mm/min")] = None,
    revolutions: Annotated[float, typer.Option(help="revolutions")] = 1.0,
    direction: Annotated[str, typer.Option(help="ccw, cw or both (both gives hysteresis)")] = "ccw",
    no_friction: Annotated[bool, typer.Option("--no-friction", help="switch friction off")] = False,
    substeps: Annotated[int | None, typer.Option(help="plant sub-steps per sample")] = None,
    seed: Annotated[int, typer.Option(help="seed of the measurement noise")] = 0,
) -> None:
    """Simulate a two-axis circular test; write trace.csv, summary.json and polar.png."""
    from ._tables import write_csv
    from .circle import circular_tests
    from .plots import write_polar

    try:
        sets = list(set_ or [])
        if radius is not None:
            sets.append(f"operation.circle_radius={radius}")
        if feed is not None:
            sets.append(f"operation.feed={feed}")
        dx = _load(file, sets)
        dy = _load(y_design, sets) if y_design is not None else dx
        if substeps is not None and substeps < 1:
            raise DesignError("--substeps", "must be at least 1")
        run = circular_tests([(dx, dy)], revolutions=revolutions, direction=direction,
                             friction=not no_friction, substeps=substeps, seed=seed)[0]
    except DesignError as exc:
        _fail(exc)
    out.mkdir(parents=True, exist_ok=True)
    first = next(iter(run.traces))
    write_csv(out / "trace.csv", run.traces[first])
    if len(run.traces) > 1:
        write_csv(out / "trace_cw.csv", run.traces["cw"])
    from .report import json_value

    summary = {k: (json_value(v) if isinstance(v, float) else v) for k, v in run.summary.items()}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_polar(run, out / "polar.png", dx.name)
    if not run.summary["stable"]:
        typer.echo("the loop is unstable: " + str(run.summary.get("message", "see summary.json")),
                   err=True)
    typer.echo(f"wrote {out}/trace.csv, summary.json, polar.png")


@sim_app.command("step")
def simulate_step(
    file: Annotated[Path, typer.Argument(help="design file")],
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE")] = None,
    step: Annotated[str, typer.Option(help="step size, e.g. 1mm")] = "1mm",
    duration: Annotated[str, typer.Option(help="duration, e.g. 0.3s")] = "0.3 s",
    no_friction: Annotated[bool, typer.Option("--no-friction", help="switch friction off")] = False,
) -> None:
    """Step and ramp response of one axis; write step.csv, ramp.csv, summary.json, step.png."""
    from ._tables import write_csv
    from ._units import to_si
    from .circle import step_test
    from .report import json_value

    try:
        design = _load(file, set_)
        size = to_si(step, "m", "--step")
        length = to_si(duration, "s", "--duration")
        if size <= 0 or length <= 0:
            raise DesignError("--step/--duration", "must be > 0")
        traces, summary = step_test(design, size, length, friction=not no_friction)
    except DesignError as exc:
        _fail(exc)
    out.mkdir(parents=True, exist_ok=True)
    for name, tr in traces.items():
        write_csv(out / f"{name}.csv", tr)
    clean = {k: (json_value(v) if isinstance(v, float) else v) for k, v in summary.items()}
    (out / "summary.json").write_text(json.dumps(clean, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, (name, tr) in zip(axes, traces.items(), strict=True):
        ax.plot(tr["t_s"], tr["ref_m"] * 1e3, "k--", lw=0.8, label="command")
        ax.plot(tr["t_s"], tr["x_m"] * 1e3, label="table")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("position [mm]")
        ax.set_title(name)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "step.png", dpi=110)
    plt.close(fig)
    typer.echo(f"wrote {out}/step.csv, ramp.csv, summary.json, step.png")


id_app = typer.Typer(add_completion=False, no_args_is_help=True,
                     help="Identification of the mechanical subsystem (Section 5.1).")
app.add_typer(id_app, name="identify")


@id_app.command("excite")
def identify_excite(
    file: Annotated[Path, typer.Argument(help="design file")],
    out: Annotated[Path, typer.Option("--out", help="signal CSV")] = Path("signal.csv"),
    duration: Annotated[str | None, typer.Option(help="length of each record, e.g. 8s")] = None,
    clock: Annotated[int | None, typer.Option(help="PRBS clock period in samples")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE")] = None,
    seed: Annotated[int, typer.Option(help="PRBS seed")] = 0,
) -> None:
    """The paper's pair of biased PRBS torque commands, sized from the design."""
    from ._tables import write_csv
    from ._units import to_si
    from .identify import excitation

    try:
        design = _load(file, set_)
        length = to_si(duration, "s", "--duration") if duration is not None else None
        if length is not None and length <= 0:
            raise DesignError("--duration", "must be > 0")
        ex = excitation(design, duration=length, clock=clock, seed=seed)
    except DesignError as exc:
        _fail(exc)
    write_csv(out, {"time_s": ex.time_s, "command_v": ex.command_v, "record": ex.record})
    typer.echo(json.dumps({k: float(v) for k, v in ex.info.items()}))


@id_app.command("experiment")
def identify_experiment(
    file: Annotated[Path, typer.Argument(help="design file")],
    out: Annotated[Path, typer.Option("--out", help="data CSV")],
    signal: Annotated[Path | None, typer.Option(help="signal CSV from identify excite")] = None,
    output: Annotated[str, typer.Option(help="velocity logged: table or motor")] = "table",
    closed_loop: Annotated[bool, typer.Option(help="log inside the servo loop instead")] = False,
    snr: Annotated[float, typer.Option(help="signal-to-noise ratio of the velocity [dB]")] = 30.0,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE")] = None,
    seed: Annotated[int, typer.Option(help="noise seed")] = 0,
) -> None:
    """A virtual experiment on the simulator; writes data in a machine log's format."""
    import numpy as np

    from ._tables import read_csv, write_csv
    from .identify import experiment, experiment_closed_loop

    try:
        design = _load(file, set_)
        if output not in ("table", "motor"):
            raise DesignError("--output", f"expected table or motor, got {output!r}")
        if closed_loop:
            data = experiment_closed_loop(design, output, snr, seed)
        else:
            if signal is None:
                raise DesignError("--signal", "give the signal CSV (or --closed-loop)")
            sig = read_csv(signal)
            for col in ("time_s", "command_v"):
                if col not in sig:
                    raise DesignError(str(signal), f"missing column '{col}'")
            record = sig.get("record", np.ones(sig["command_v"].size))
            data = experiment(design, sig["command_v"], record, output, snr, seed)
    except DesignError as exc:
        _fail(exc)
    write_csv(out, data)
    typer.echo(f"wrote {out}")


@id_app.command("fit")
def identify_fit(
    data: Annotated[Path, typer.Argument(help="CSV with time_s, command_v, velocity_m_s "
                                         "[, record, reference]")],
    sampling_period: Annotated[str, typer.Option("--sampling-period", help="e.g. 0.5ms")],
    output: Annotated[str, typer.Option(help="which velocity was logged: table or motor")]
    = "table",
    columns: Annotated[str | None, typer.Option(help="rename: time=t,command=u,velocity=v")]
    = None,
    design_file: Annotated[Path | None, typer.Option("--design", help="design file: recover "
                                                     "K_eq, B and B_t")] = None,
    band: Annotated[str | None, typer.Option(help="band weight LO:HI in Hz")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
    out: Annotated[Path | None, typer.Option(help="folder for bode.png, residuals, coherence")]
    = None,
) -> None:
    """Fit ARMAX (Eq. 31) by the weighted least squares of Eq. 30, and the Eq. 7 structure."""
    import numpy as np

    from ._tables import read_csv, write_csv
    from ._units import to_si
    from .identify import bode_figure, fit
    from .report import json_value

    try:
        t = to_si(sampling_period, "s", "--sampling-period")
        if t <= 0:
            raise DesignError("--sampling-period", "must be > 0")
        rename = {}
        for item in (columns.split(",") if columns else []):
            if "=" not in item:
                raise DesignError("--columns", f"expected name=column, got {item!r}")
            ours, theirs = (x.strip() for x in item.split("=", 1))
            full = {"time": "time_s", "command": "command_v", "velocity": "velocity_m_s"}
            rename[full.get(ours, ours)] = theirs
        band_hz = None
        if band:
            lo, hi = (float(x) for x in band.split(":"))
            band_hz = (lo, hi)
        design = _load(design_file, None) if design_file is not None else None
        table = read_csv(data, rename)
        result = fit(table, t, output=output, design=design, band_hz=band_hz, where=str(data))
    except DesignError as exc:
        _fail(exc)
    summary = result.summary()

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        return json_value(v) if isinstance(v, (float, np.floating)) else v

    summary = clean(summary)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        bode_figure(result, out / "bode.png", design)
        write_csv(out / "coherence.csv", {"frequency_hz": result.freq_hz_,
                                          "coherence": result.coherence_})
        write_csv(out / "residuals.csv", {"sample": np.arange(result.residuals_.size),
                                          "residual_m_s": result.residuals_})
        (out / "fit.json").write_text(json.dumps(summary, indent=2) + "\n")
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        for k in ("natural_frequency_rad_s", "damping_ratio", "dc_gain", "rigid_body_gain",
                  "simulation_fit_percent", "equivalent_stiffness_n_per_m"):
            if k in summary:
                typer.echo(f"{k:32s} {summary[k]:.6g}")


class _progress:
    """A rich progress bar on stderr (designs, rate, time left); silent when not a terminal."""

    def __init__(self, total: int):
        self.total = total
        self.bar = None

    def __enter__(self):
        if not sys.stderr.isatty():
            return lambda n: None
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
                            console=Console(stderr=True))
        self.bar.start()
        task = self.bar.add_task("sweep", total=self.total, rate="")

        def advance(n: int) -> None:
            self.bar.advance(task, n)
            speed = self.bar.tasks[0].speed
            self.bar.update(task, rate=f"{speed:,.0f} designs/s" if speed else "")

        return advance

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()
        return False


def main() -> None:
    try:
        app()
    except DesignError as exc:  # a DesignError from deeper down still gets the short message
        typer.echo(f"feeddrive: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
