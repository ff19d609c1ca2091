"""The batch path: a design plus variations -> every requirement, as a labelled xarray.Dataset.

Flow (DESIGN.md): batch -> mechanics (Eqs. 3-6, 19-27, 29) -> plant (Eq. 7, ZOH Eq. 9) ->
loop (Eqs. 8, 10, 11, 28) -> metrics (Eqs. 12-18, 28). The mechanical stage and the plant are
computed on the broadcast shape of the keys they depend on, so a sweep over controller gains
discretises the plant once. The closed-loop stage runs over the full batch in chunks of
``CHUNK`` designs (bounded memory, cache-friendly arrays); no Python loop runs over designs.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import xarray as xr

from . import __version__
from .batch import Batch, designs_batch, make_batch
from .design import Design, key_info
from .loop import Controller
from .mechanics import derive
from .metrics import closed_loop_metrics
from .plant import _velocity_block, discretize, eq7_coefficients, natural_frequency

__all__ = ["METRICS", "evaluate", "evaluate_batch", "evaluate_designs", "sweep"]

CHUNK = 1024
WORKERS = max(1, min(4, os.cpu_count() or 1))

#: every output variable: key -> (units, long_name)
METRICS: dict[str, tuple[str, str]] = {
    "stable": ("1", "closed loop stable (Eq. 12)"),
    "pole_radius": ("1", "largest closed-loop pole modulus (Eq. 12)"),
    "loop_gain_margin_db": ("dB", "gain margin of L at the plant input"),
    "loop_phase_margin_deg": ("deg", "phase margin of L at the plant input"),
    "loop_gain_crossover_rad_s": ("rad/s", "gain crossover of L (worst phase margin)"),
    "loop_phase_crossover_rad_s": ("rad/s", "phase crossover of L (worst gain margin)"),
    "loop_reduction_margin_db": ("dB", "gain reduction margin of L (conditionally stable)"),
    "modulus_margin": ("1", "modulus margin min |1 + L|"),
    "gain_margin_db": ("dB", "gain margin A_m of G_o (Eq. 13a)"),
    "phase_margin_deg": ("deg", "phase margin phi_m of G_o (Eq. 13b)"),
    "gain_crossover_rad_s": ("rad/s", "gain crossover of G_o"),
    "phase_crossover_rad_s": ("rad/s", "phase crossover of G_o"),
    "bandwidth_rad_s": ("rad/s", "bandwidth omega_B (Eq. 16)"),
    "bandwidth_w_rad_s": ("rad/s", "w-plane bandwidth omega_wB (Eq. 15)"),
    "contour_error_ratio": ("1", "circular contour error ratio E_r (Eq. 17)"),
    "radius_error_m": ("m", "radius error R_o - R_i (Eq. 18)"),
    "max_command_v": ("V", "largest torque reference on the circle (Eq. 28a)"),
    "peak_command_gain_v_per_m": ("V/m", "peak of |G_sat| over frequency (Eq. 28b)"),
    "required_torque_nm": ("N*m", "torque for the maximum acceleration (Eq. 29)"),
    "critical_speed_m_s": ("m/s", "critical speed of the screw (Eq. 21)"),
    "buckling_load_n": ("N", "buckling load of the screw (Eq. 22)"),
    "abbe_offset_m": ("m", "Abbe offset D_a (Eq. 19)"),
    "abbe_error_m": ("m", "Abbe error D_a alpha_a (Eq. 19)"),
    "deformation_m": ("m", "table deformation on the guides (Eq. 27)"),
    "torsional_stiffness_nm_per_rad": ("N*m/rad", "torsional stiffness K_theta (Eq. 3)"),
    "axial_stiffness_n_per_m": ("N/m", "axial stiffness K_l (Eq. 5)"),
    "equivalent_stiffness_n_per_m": ("N/m", "equivalent stiffness K_eq (Eq. 6)"),
    "motor_side_inertia_kg_m2": ("kg*m^2", "motor-side inertia J_1"),
    "plant_a1": ("1/s", "G_m denominator a1 (Eq. 7, c = 0)"),
    "plant_a2": ("1/s^2", "G_m denominator a2 (Eq. 7, c = 0)"),
    "plant_a3": ("1/s^3", "G_m denominator a3 (Eq. 7, c = 0)"),
    "plant_b1": ("m/(V*s^4)", "G_m numerator b1 (Eq. 7, c = 0)"),
    "natural_frequency_rad_s": ("rad/s", "undamped two-mass natural frequency"),
}

_MECHANICAL_KEYS = {
    "required_torque_nm": "required_torque",
    "critical_speed_m_s": "critical_speed",
    "buckling_load_n": "buckling_load",
    "abbe_offset_m": "abbe_offset",
    "abbe_error_m": "abbe_error",
    "deformation_m": "deformation",
    "torsional_stiffness_nm_per_rad": "torsional_stiffness",
    "axial_stiffness_n_per_m": "axial_stiffness",
    "equivalent_stiffness_n_per_m": "equivalent_stiffness",
    "motor_side_inertia_kg_m2": "motor_side_inertia",
}


def build_plant(p: dict[str, np.ndarray], reference_diameter: float):
    """Mechanics and the ZOH plant of a batch, on the broadcast shape of their own inputs."""
    mech = derive(p, reference_diameter)
    a3, b3 = _velocity_block(mech["motor_side_inertia"], mech["table_mass"], mech["lead_ratio"],
                             mech["efficiency"], mech["equivalent_stiffness"],
                             mech["motor_damping"], mech["table_damping"],
                             mech["structural_damping"], mech["torque_per_volt"])
    plant = discretize(a3, b3, p["controller.sampling_period"])
    return mech, plant


def build_controller(p: dict[str, np.ndarray]) -> Controller:
    return Controller(
        sampling_period=np.asarray(p["controller.sampling_period"], dtype=float),
        kp=np.asarray(p["controller.kp"], dtype=float),
        kv=np.asarray(p["controller.kv"], dtype=float),
        ki=np.asarray(p["controller.ki"], dtype=float),
        tau_vi=np.asarray(p["controller.tau_vi"], dtype=float),
        kf=np.asarray(p["controller.kf"], dtype=float),
        pi=np.asarray(p["controller.integrator"] == "pi"),
        position_from_motor=np.asarray(p["controller.position_feedback"] == "motor"),
        velocity_from_motor=np.asarray(p["controller.velocity_feedback"] == "motor"),
        delay=int(p["controller.computation_delay"]),
    )


def evaluate_batch(batch: Batch) -> dict[str, np.ndarray]:
    """Every metric of ``batch`` as arrays of the batch shape."""
    p = batch.values
    shape = batch.shape
    mech, plant = build_plant(p, batch.reference_diameter)
    ctrl = build_controller(p)
    out: dict[str, np.ndarray] = {k: np.broadcast_to(mech[v], shape).copy()
                                  for k, v in _MECHANICAL_KEYS.items()}
    args = (mech["motor_side_inertia"], mech["table_mass"], mech["lead_ratio"],
            mech["efficiency"], mech["equivalent_stiffness"], mech["motor_damping"],
            mech["table_damping"])
    a1, a2, a3, b1 = eq7_coefficients(*args, c=0.0, k_t=mech["torque_per_volt"])
    for k, v in (("plant_a1", a1), ("plant_a2", a2), ("plant_a3", a3), ("plant_b1", b1)):
        out[k] = np.broadcast_to(v, shape).copy()
    out["natural_frequency_rad_s"] = np.broadcast_to(natural_frequency(*args[:5]), shape).copy()

    size = batch.size
    work = shape or (1,)  # a single design is a batch of one
    radius = np.broadcast_to(p["operation.circle_radius"], work)
    feed = np.broadcast_to(p["operation.feed"], work)
    plant_full = plant.broadcast_to(work)
    ctrl_full = ctrl.broadcast_to(work)
    def run(start: int):
        flat = np.arange(start, min(start + CHUNK, size))
        index = np.unravel_index(flat, work)
        return flat, closed_loop_metrics(plant_full.take(index), ctrl_full.take(index),
                                         radius[index], feed[index])

    closed: dict[str, np.ndarray] = {}
    starts = range(0, size, CHUNK)
    # numpy releases the GIL inside its kernels: chunks on two threads use both cores
    with ThreadPoolExecutor(max_workers=min(WORKERS, len(starts))) as pool:
        for flat, chunk in pool.map(run, starts):
            for k, v in chunk.items():
                closed.setdefault(k, np.empty(size, dtype=v.dtype))[flat] = v
    for k, v in closed.items():
        out[k] = v.reshape(shape)
    return out


def _to_dataset(batch: Batch, results: dict[str, np.ndarray], design: Design) -> xr.Dataset:
    if batch.grid:
        dims = list(batch.varied)
        coords: dict[str, Any] = {k: np.ravel(batch.values[k]) for k in batch.varied}
    elif batch.shape:
        dims = ["design"] if len(batch.shape) == 1 else [f"design_{i}" for i in
                                                          range(len(batch.shape))]
        coords = {k: (dims, np.broadcast_to(batch.values[k], batch.shape)) for k in batch.varied}
    else:
        dims, coords = [], {}
    data = {}
    for key, (units, long_name) in METRICS.items():
        data[key] = xr.Variable(dims, results[key], attrs={"units": units, "long_name": long_name})
    ds = xr.Dataset(data, coords=coords)
    for k in batch.varied:
        unit, field = key_info(k)
        ds[k].attrs.update(units=unit if unit else "1", long_name=field.description or k)
    ds.attrs.update(design_name=design.name, feeddrive_version=__version__,
                    design_json=design.model_dump_json())
    return ds


def evaluate(design: Design, vary: dict[str, Any] | None = None) -> xr.Dataset:
    """Evaluate one design, or paired variations of it (arrays of one shape per dotted key).

    Returns an ``xarray.Dataset`` with every metric of DESIGN.md; varied keys are coordinates.
    Unstable designs give ``stable = False`` and NaN for closed-loop frequency metrics.
    """
    batch = make_batch(design, vary=vary)
    return _to_dataset(batch, evaluate_batch(batch), design)


def evaluate_designs(designs: list[Design]) -> xr.Dataset:
    """Evaluate a list of designs in one batch (dimension ``design``), e.g. an optimiser's
    population or the axes of a batched simulation."""
    batch = designs_batch(designs)
    return _to_dataset(batch, evaluate_batch(batch), designs[0])


def sweep(design: Design, grid: dict[str, Any]) -> xr.Dataset:
    """Evaluate the outer product of ``grid`` (dotted key -> values), one dimension per key."""
    batch = make_batch(design, grid=grid)
    return _to_dataset(batch, evaluate_batch(batch), design)
