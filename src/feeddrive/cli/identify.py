"""``feeddrive identify excite``, ``experiment``, ``fit`` (Section 5.1) and ``rigid`` (IDIM-LS)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import (
    FrequencyOption,
    FrequencyUnit,
    Output,
    bad_input,
    band,
    flag,
    load,
    out_file,
    out_folder,
    quantity,
    warnings_to_stderr,
)
from .evaluate import SetOption

__all__ = ["app", "excite", "experiment", "fit", "rigid"]

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Identification of the mechanical subsystem (Section 5.1).")

#: --columns short names -> the data's column names
_COLUMNS = {"time": "time_s", "command": "command_v", "velocity": "velocity_m_s",
            "position": "position_m", "reference": "reference_m"}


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
    out_file(out)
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
    closed_loop: Annotated[bool, flag(help="log inside the servo loop instead")] = False,
    rigid: Annotated[bool, flag(help="a closed-loop log of reversing motion with "
                                        "friction, for identify rigid")] = False,
    snr: Annotated[float, typer.Option(help="signal-to-noise ratio of the velocity [dB]")] = 30.0,
    set_: SetOption = None,
    seed: Annotated[int, typer.Option(help="noise seed")] = 0,
) -> None:
    """A virtual experiment on the simulator; writes data in a machine log's format."""
    import numpy as np

    from ..identify.experiment import experiment as run
    from ..identify.experiment import experiment_closed_loop, experiment_rigid
    from ..io.tables import read_csv, write_csv

    design = load(file, set_)
    out_file(out)
    with bad_input():
        if rigid:
            data = experiment_rigid(design, seed=seed)
        elif closed_loop:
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


def _read_log(path: Path, columns: str | None, time_unit: str) -> dict:
    """The log with our column names, its time column converted from ``time_unit`` to s."""
    from ..io.tables import read_csv

    table = read_csv(path, _renames(columns))
    if time_unit != "s" and "time_s" in table:
        table["time_s"] = table["time_s"] * quantity(f"1 {time_unit}", "s", "--time-unit")
    return table


#: --columns and --time-unit, shared by fit and rigid
_COLUMNS_HELP = ("rename: ours=theirs, ours one of time, command, velocity, position, reference, "
                 "record")
_TimeUnitOption = Annotated[str, typer.Option("--time-unit", help="unit of the time column, "
                                             "e.g. ms")]


@app.command("fit")
def fit(
    data: Annotated[Path, typer.Argument(help="CSV with time_s, command_v, velocity_m_s "
                                         "[, record, reference]")],
    sampling_period: Annotated[str, typer.Option("--sampling-period", help="e.g. 0.5ms")],
    output: Annotated[Output, typer.Option(help="which velocity was logged: table or motor")]
    = Output.table,
    columns: Annotated[str | None, typer.Option(help=_COLUMNS_HELP)] = None,
    time_unit: _TimeUnitOption = "s",
    design_file: Annotated[Path | None, typer.Option("--design", help="design file: recover "
                                                     "K_eq, B and B_t")] = None,
    band_hz: Annotated[str | None, typer.Option("--band", help="band weight LO:HI in Hz")] = None,
    as_json: Annotated[bool, flag("--json", help="print one JSON object")] = False,
    out: Annotated[Path | None, typer.Option(help="folder for bode.png, residuals, coherence")]
    = None,
    write_design: Annotated[Path | None, typer.Option(
        "--write-design", help="write the design with the identified K_eq, B and B_t (needs "
        "--design)")] = None,
    frequency_unit: FrequencyOption = FrequencyUnit.hz,
) -> None:
    """Fit ARMAX (equation 31) by the weighted least squares of equation 30, and the
    structure of equation 7."""
    from ..identify.fit import fit as run
    from ..io.jsonout import json_clean

    design = load(design_file, None) if design_file is not None else None
    if out is not None:
        out_folder(out)
    if write_design is not None:
        out_file(write_design, "--write-design")
    with bad_input():
        if write_design is not None and design is None:
            raise DesignError("--write-design", "needs --design FILE: the identified values "
                              "go into that design")
        t = quantity(sampling_period, "s", "--sampling-period", like="controller.sampling_period")
        table = _read_log(data, columns, time_unit)
        with warnings_to_stderr():
            result = run(table, t, output=output.value, design=design, band_hz=band(band_hz),
                         where=str(data))
    summary = json_clean(result.summary())
    if out is not None:
        from ..io.identification import write_plant_fit

        write_plant_fit(out, result, summary, design, frequency_unit=frequency_unit.value)
    if write_design is not None:
        _write_identified(result, design, data, write_design, as_json)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    for k in ("natural_frequency_rad_s", "damping_ratio", "slow_pole_rad_s", "dc_gain_m_s_per_v",
              "rigid_body_gain_m_s2_per_v", "equivalent_stiffness_n_per_m",
              "motor_damping_nms_per_rad", "table_damping_n_s_per_m", "low_frequency_limit_hz",
              "simulation_fit_percent"):
        if k in summary:
            std = f" +- {summary[k + '_std']:.2g}" if k + "_std" in summary else ""
            typer.echo(f"{k:32s} {summary[k]:.6g}{std}")


def _write_identified(result, design, data: Path, path: Path, as_json: bool) -> None:
    """The design with the identified mechanics, as a design file that evaluate reads; the
    "wrote" line on stdout, as every command's (stderr under --json, whose stdout is the
    JSON)."""
    from ..identify.fit import identified_design
    from ..io.identification import plant_fit_header, write_design_file

    with bad_input():
        write_design_file(path, identified_design(design, result),
                          plant_fit_header(design, result, str(data)))
    typer.echo(f"wrote {path}", err=as_json)


@app.command("rigid")
def rigid(
    data: Annotated[Path, typer.Argument(help="CSV with time_s, command_v, position_m "
                                         "[, reference_m, record]")],
    sampling_period: Annotated[str, typer.Option("--sampling-period", help="e.g. 1ms")],
    force_per_volt: Annotated[str | None, typer.Option(
        "--force-per-volt", help="drive force per volt of command, e.g. 300N/V (default: "
        "from --design)")] = None,
    design_file: Annotated[Path | None, typer.Option("--design", help="design file: G, and "
                                                     "the table mass and damping implied")] = None,
    columns: Annotated[str | None, typer.Option(help=_COLUMNS_HELP)] = None,
    time_unit: _TimeUnitOption = "s",
    validate_file: Annotated[Path | None, typer.Option("--validate", help="a second log to "
                                                       "predict the force of")] = None,
    cutoff: Annotated[str | None, typer.Option(help="position filter cut-off, e.g. 25Hz")]
    = None,
    decimation: Annotated[int | None, typer.Option(help="decimation factor")] = None,
    min_speed: Annotated[str | None, typer.Option("--min-speed", help="samples slower than "
                                                  "this are left out, e.g. 5mm/s; 0 keeps every "
                                                  "sample (default: 5 % of the 99th percentile "
                                                  "of |v|)")] = None,
    command_delay: Annotated[float | None, typer.Option(
        "--command-delay", help="samples from the logged command to its force (default 0.5 "
        "+ the design's computation delay)")] = None,
    as_json: Annotated[bool, flag("--json", help="print one JSON object")] = False,
    out: Annotated[Path | None, typer.Option(help="folder for force.png and fit.json")] = None,
    write_design: Annotated[Path | None, typer.Option(
        "--write-design", help="write the design with the identified table mass, motor "
        "damping and Coulomb friction (needs --design)")] = None,
) -> None:
    """Rigid body and friction, F = M a + F_v v + F_c sign(v) + F_off, from a closed-loop
    position log (IDIM-LS: zero-phase filtering, central differences, decimation)."""
    from ..identify.rigid import rigid_fit, validate
    from ..io.jsonout import json_clean

    design = load(design_file, None) if design_file is not None else None
    if out is not None:
        out_folder(out)
    if write_design is not None:
        out_file(write_design, "--write-design")
    with bad_input():
        if write_design is not None and design is None:
            raise DesignError("--write-design", "needs --design FILE: the identified values "
                              "go into that design")
        if force_per_volt is None and design is None:
            raise DesignError("--force-per-volt", "give the force per volt of the command, or "
                              "--design FILE to take it from K_t, eta and the lead")
        t = quantity(sampling_period, "s", "--sampling-period", like="controller.sampling_period")
        options = {
            "force_per_volt": quantity(force_per_volt, "N/V", "--force-per-volt")
            if force_per_volt is not None else None,
            "cutoff_hz": quantity(cutoff, "Hz", "--cutoff") if cutoff is not None else None,
            "min_speed": quantity(min_speed, "m/s", "--min-speed", positive=False)
            if min_speed is not None else None,
        }
        table = _read_log(data, columns, time_unit)
        result = rigid_fit(table, t, design=design, decimation=decimation,
                           command_delay=command_delay, where=str(data), **options)
        summary = result.summary()
        if validate_file is not None:
            other = _read_log(validate_file, columns, time_unit)
            for key, samples in (("validation_relative_error_percent", "all"),
                                 ("validation_relative_error_moving_percent", "moving")):
                summary[key] = validate(result, other, where=str(validate_file),
                                        samples=samples)
    summary = json_clean(summary)
    if out is not None:
        from ..io.identification import write_rigid_fit

        write_rigid_fit(out, result, summary)
    if write_design is not None:
        _write_rigid_design(result, design, data, write_design, as_json)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    _print_rigid(summary)


def _print_rigid(summary: dict) -> None:
    for k in ("mass_kg", "viscous_n_s_per_m", "coulomb_n", "offset_n", "table_mass_kg",
              "motor_damping_nms_per_rad", "table_coulomb_n"):
        if k in summary:
            typer.echo(f"{k:32s} {summary[k]:.6g} +- {summary[k + '_std']:.2g}")
    for k in ("force_relative_error_percent", "force_relative_error_all_percent",
              "validation_relative_error_percent", "validation_relative_error_moving_percent",
              "condition_number"):
        if k in summary:
            typer.echo(f"{k:32s} {summary[k]:.4g}")


def _write_rigid_design(result, design, data: Path, path: Path, as_json: bool) -> None:
    """The design with the identified table mass, motor damping and Coulomb friction (its
    "wrote" line as :func:`_write_identified`'s)."""
    from ..identify.rigid import rigid_design
    from ..io.identification import rigid_fit_header, write_design_file

    with bad_input():
        write_design_file(path, rigid_design(design, result),
                          rigid_fit_header(design, result, str(data)))
    typer.echo(f"wrote {path}", err=as_json)
