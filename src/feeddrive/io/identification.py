"""The files of ``feeddrive identify``: a plant fit's Bode figure, coherence, residuals and
``fit.json``; a rigid fit's force figure and ``fit.json``; and the identified design file with
a header that says where its values came from (docs/identification.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..design.schema import Design
from ..identify.fit import PlantFit
from ..identify.rigid import RigidFit
from .designfile import design_toml
from .figures import new_figure, save_figure
from .jsonout import write_json
from .tables import write_csv

__all__ = ["plant_fit_header", "rigid_fit_header", "write_design_file", "write_plant_fit",
           "write_rigid_fit"]


def write_plant_fit(out: Path, result: PlantFit, summary: dict, design: Design | None = None,
                    *, frequency_unit: str = "Hz") -> list[Path]:
    """Write ``bode.png`` (Fig. 16), ``coherence.csv``, ``residuals.csv`` and ``fit.json``
    (``summary``, already JSON-clean) into ``out`` (made if absent); returns the paths."""
    from ..identify.responses import fit_responses
    from ..plot.identification import identification

    out.mkdir(parents=True, exist_ok=True)
    fig = new_figure((8, 9))
    identification(fit_responses(result, design), axes=fig.subplots(3, 1, sharex=True),
                   frequency_unit=frequency_unit)
    paths = [save_figure(fig, out / "bode.png")]
    paths.append(write_csv(out / "coherence.csv", {"frequency_hz": result.freq_hz,
                                                   "coherence": result.coherence}))
    paths.append(write_csv(out / "residuals.csv", {"sample": np.arange(result.residuals.size),
                                                   "residual_m_s": result.residuals}))
    paths.append(write_json(out / "fit.json", summary))
    return paths


def write_rigid_fit(out: Path, result: RigidFit, summary: dict) -> list[Path]:
    """Write ``force.png`` (measured and predicted force, residuals) and ``fit.json``
    (``summary``, already JSON-clean) into ``out`` (made if absent); returns the paths."""
    from ..identify.responses import force_trace
    from ..plot.identification import rigid_force

    out.mkdir(parents=True, exist_ok=True)
    fig = new_figure((9, 6))
    rigid_force(force_trace(result), axes=fig.subplots(2, 1, sharex=True))
    return [save_figure(fig, out / "force.png"), write_json(out / "fit.json", summary)]


def _pm(summary: dict, key: str, unit: str) -> str:
    """``value +- std unit`` of one identified quantity."""
    return f"{summary[key]:.6g} +- {summary[key + '_std']:.2g} {unit}"


def plant_fit_header(design: Design, result: PlantFit, source: str) -> str:
    """The header of ``identify fit --write-design``'s file: its source and the fit's
    physical parameters."""
    s = result.physical
    return (f"{design.name or 'design'} with the mechanics identified from {source}\n"
            "(feeddrive identify fit --write-design): [measured] and the damping keys make\n"
            "its G_m the fitted one. The fit's physical parameters, J_1 held at the design's:\n"
            f"K_eq = {_pm(s, 'equivalent_stiffness_n_per_m', 'N/m')}, "
            f"B = {_pm(s, 'motor_damping_nms_per_rad', 'N m s/rad')}, "
            f"B_t = {_pm(s, 'table_damping_n_s_per_m', 'N s/m')}")


def rigid_fit_header(design: Design, result: RigidFit, source: str) -> str:
    """The header of ``identify rigid --write-design``'s file: its source and the fit."""
    s = result.summary()
    return (f"{design.name or 'design'} with the rigid body and friction identified from "
            f"{source}\n(feeddrive identify rigid --write-design): table.mass, motor.damping "
            "and friction.table_coulomb\nare the fit's, the rest is the design's. The fit: "
            f"M = {_pm(s, 'mass_kg', 'kg')}, F_v = {_pm(s, 'viscous_n_s_per_m', 'N s/m')},"
            f"\nF_c = {_pm(s, 'coulomb_n', 'N')}, F_off = {_pm(s, 'offset_n', 'N')} (no "
            "design key holds F_off)")


def write_design_file(path: Path, design: Design, header: str) -> Path:
    """Write ``design`` as a design file (:func:`feeddrive.io.designfile.design_toml`) with
    ``header`` as its opening comment; returns ``path``."""
    path.write_text(design_toml(design, header), encoding="utf-8")
    return path
