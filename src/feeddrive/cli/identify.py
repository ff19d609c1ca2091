"""``feeddrive identify excite``, ``experiment`` and ``fit`` (Section 5.1)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import Output, bad_input, band, load, pyplot, quantity, save, warnings_to_stderr
from .evaluate import SetOption

__all__ = ["app", "excite", "experiment", "fit"]

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Identification of the mechanical subsystem (Section 5.1).")

#: --columns short names -> the data's column names
_COLUMNS = {"time": "time_s", "command": "command_v", "velocity": "velocity_m_s"}


@app.command("excite")
def excite(
    file: Annotated[Path, typer.Argument(help="design file")],
    out: Annotated[Path, typer.Option("--out", help="signal CSV")] = Path("signal.csv"),
    duration: Annotated[str | None, typer.Option(help="length of each record, e.g. 8s")] = None,
    clock: Annotated[int | None, typer.Option(help="PRBS clock period in samples")] = None,
    set_: SetOption = None,
    seed: Annotated[int, typer.Option(help="PRBS seed")] = 0,
) -> None:
    """The paper's pair of biased PRBS torque commands, sized from the design."""
    from ..identify.excitation import excitation
    from ..io.tables import write_csv

    design = load(file, set_)
    with bad_input():
        length = quantity(duration, "s", "--duration") if duration is not None else None
        ex = excitation(design, duration=length, clock=clock, seed=seed)
    write_csv(out, {"time_s": ex.time_s, "command_v": ex.command_v, "record": ex.record})
    typer.echo(json.dumps({k: float(v) for k, v in ex.info.items()}))


@app.command("experiment")
def experiment(
    file: Annotated[Path, typer.Argument(help="design file")],
    out: Annotated[Path, typer.Option("--out", help="data CSV")],
    signal: Annotated[Path | None, typer.Option(help="signal CSV from identify excite")] = None,
    output: Annotated[Output, typer.Option(help="velocity logged: table or motor")]
    = Output.table,
    closed_loop: Annotated[bool, typer.Option(help="log inside the servo loop instead")] = False,
    snr: Annotated[float, typer.Option(help="signal-to-noise ratio of the velocity [dB]")] = 30.0,
    set_: SetOption = None,
    seed: Annotated[int, typer.Option(help="noise seed")] = 0,
) -> None:
    """A virtual experiment on the simulator; writes data in a machine log's format."""
    import numpy as np

    from ..identify.experiment import experiment as run
    from ..identify.experiment import experiment_closed_loop
    from ..io.tables import read_csv, write_csv

    design = load(file, set_)
    with bad_input():
        if closed_loop:
            data = experiment_closed_loop(design, output=output.value, snr_db=snr, seed=seed)
        else:
            if signal is None:
                raise DesignError("--signal", "give the signal CSV (or --closed-loop)")
            sig = read_csv(signal)
            for col in ("time_s", "command_v"):
                if col not in sig:
                    raise DesignError(str(signal), f"missing column '{col}'")
            record = sig.get("record", np.ones(sig["command_v"].size))
            data = run(design, sig["command_v"], record, output=output.value, snr_db=snr,
                       seed=seed)
    write_csv(out, data)
    typer.echo(f"wrote {out}")


def _renames(columns: str | None) -> dict[str, str]:
    rename = {}
    for item in (columns.split(",") if columns else []):
        if "=" not in item:
            raise DesignError("--columns", f"expected name=column, got {item!r}")
        ours, theirs = (x.strip() for x in item.split("=", 1))
        rename[_COLUMNS.get(ours, ours)] = theirs
    return rename


@app.command("fit")
def fit(
    data: Annotated[Path, typer.Argument(help="CSV with time_s, command_v, velocity_m_s "
                                         "[, record, reference]")],
    sampling_period: Annotated[str, typer.Option("--sampling-period", help="e.g. 0.5ms")],
    output: Annotated[Output, typer.Option(help="which velocity was logged: table or motor")]
    = Output.table,
    columns: Annotated[str | None, typer.Option(help="rename: time=t,command=u,velocity=v")]
    = None,
    design_file: Annotated[Path | None, typer.Option("--design", help="design file: recover "
                                                     "K_eq, B and B_t")] = None,
    band_hz: Annotated[str | None, typer.Option("--band", help="band weight LO:HI in Hz")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
    out: Annotated[Path | None, typer.Option(help="folder for bode.png, residuals, coherence")]
    = None,
    write_design: Annotated[Path | None, typer.Option(
        "--write-design", help="write the design with the identified K_eq, B and B_t (needs "
        "--design)")] = None,
) -> None:
    """Fit ARMAX (Eq. 31) by the weighted least squares of Eq. 30, and the Eq. 7 structure."""
    from ..identify.fit import fit as run
    from ..io.jsonout import json_clean
    from ..io.tables import read_csv

    design = load(design_file, None) if design_file is not None else None
    with bad_input():
        if write_design is not None and design is None:
            raise DesignError("--write-design", "needs --design FILE: the identified values "
                              "go into that design")
        t = quantity(sampling_period, "s", "--sampling-period", like="controller.sampling_period")
        table = read_csv(data, _renames(columns))
        with warnings_to_stderr():
            result = run(table, t, output=output.value, design=design, band_hz=band(band_hz),
                         where=str(data))
    summary = json_clean(result.summary())
    if out is not None:
        _write_fit(result, summary, design, out)
    if write_design is not None:
        _write_identified(result, design, data, write_design)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    for k in ("natural_frequency_rad_s", "damping_ratio", "dc_gain", "rigid_body_gain",
              "simulation_fit_percent", "equivalent_stiffness_n_per_m"):
        if k in summary:
            typer.echo(f"{k:32s} {summary[k]:.6g}")


def _write_identified(result, design, data: Path, path: Path) -> None:
    """The design with the identified mechanics, as a design file that evaluate reads."""
    from ..identify.fit import identified_design
    from ..io.designfile import design_toml

    with bad_input():
        identified = identified_design(design, result)
        s = result.physical
        header = (f"{design.name or 'design'} with the mechanics identified from {data}\n"
                  "(feeddrive identify fit --write-design): [measured] and the damping keys make\n"
                  "its G_m the fitted one. The fit's physical parameters, J_1 held at the design's:\n"
                  f"K_eq = {s['equivalent_stiffness_n_per_m']:.6g} +- "
                  f"{s['equivalent_stiffness_n_per_m_std']:.2g} N/m, B = {s['motor_damping']:.6g} "
                  f"+- {s['motor_damping_std']:.2g} N m s/rad, B_t = {s['table_damping']:.6g} +- "
                  f"{s['table_damping_std']:.2g} N s/m")
        path.write_text(design_toml(identified, header), encoding="utf-8")
    typer.echo(f"wrote {path}", err=True)


def _write_fit(result, summary: dict, design, out: Path) -> None:
    """bode.png (Fig. 16), coherence.csv, residuals.csv and fit.json into ``out``."""
    import numpy as np

    from ..io.tables import write_csv
    from ..plot.identification import identification

    out.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    identification(result, design, axes=axes)
    save(fig, out / "bode.png")
    write_csv(out / "coherence.csv", {"frequency_hz": result.freq_hz,
                                      "coherence": result.coherence})
    write_csv(out / "residuals.csv", {"sample": np.arange(result.residuals.size),
                                      "residual_m_s": result.residuals})
    (out / "fit.json").write_text(json.dumps(summary, indent=2) + "\n")
