"""The batch path: a design plus variations -> every requirement, as a labelled xarray.Dataset.

Flow (docs/model.md): batch -> mechanics (Eqs. 3-6, 19-27, 29) -> plant (Eq. 7, ZOH Eq. 9) ->
loop (Eqs. 8, 10, 11, 28) -> metrics (Eqs. 12-18, 28). The mechanical stage and the plant are
computed on the broadcast shape of the keys they depend on, so a sweep over controller gains
discretises the plant once; with the compiled kernel, so are the poles of the paper's G_o loop,
which holds no K_p (a grid over K_p computes them once for all its K_p), and a grid over the
circle (feed, radius) runs the loop once per loop and only the circle's predictions per design.
The closed-loop stage runs over the full batch in chunks of ``CHUNK`` designs (bounded memory,
cache-friendly arrays); no Python loop runs over designs.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import Any

import numpy as np
import xarray as xr

from .._compiling import MODE, compile_later, ready
from .._version import __version__
from ..design.batch import Batch, designs_batch, envelope_points, make_batch, with_envelope
from ..design.schema import Design, key_info
from ..errors import DesignError
from ..model.controller import DiscreteController, controller_from_values
from ..model.drive import has_drive
from ..model.mechanics import Mechanics, derive
from ..model.plant import DiscretePlant, build_plant
from ..model.sizing import sizing_metrics
from . import _kernel
from .envelope import worst_over
from .metric_table import METRICS
from .metrics import circle_metrics, closed_loop_metrics

__all__ = ["AUTO_COMPILED", "AUTO_COMPILED_CERTIFIED", "CHUNK", "COMPILED_CHUNK", "ENGINES",
           "ENVELOPES",
           "NUMPY_WHILE_COMPILING", "SEARCHES", "WORKERS", "checked_search", "checked_workers", "evaluate",
           "evaluate_batch",
           "evaluate_designs", "evaluate_envelope", "evaluate_grid", "mechanical_metrics", "to_dataset"]

CHUNK = 1024
#: designs per call of the compiled kernel (its matrices and outputs bound the memory)
COMPILED_CHUNK = 65536
#: the smallest batch that engine="auto" gives the compiled grid search: loading it from
#: numba's cache costs a process about 0.8 s, the time of some 2000 designs in numpy
AUTO_COMPILED = 2048
#: the same for the certified search, whose numpy stages run some 300-400 designs a second on
#: small batches (64 designs: 0.16 s, compiled 0.02 s once loaded): an optimiser's population
#: or the explorer's design map runs compiled, a single design in numpy
AUTO_COMPILED_CERTIFIED = 64
#: the largest batch that engine="auto" runs in numpy while the kernels are first compiled in
#: the background: about 25 s of the certified numpy stages on 2 cores (some 1200 designs a
#: second), less than the compile itself (one to two minutes); a larger batch compiles first
NUMPY_WHILE_COMPILING = 30_000
WORKERS = max(1, min(4, os.cpu_count() or 1))

#: metric key -> attribute of :class:`~feeddrive.model.mechanics.Mechanics` (or of its two_mass)
_MECHANICAL = {
    "required_torque_nm": "required_torque",
    "critical_speed_m_s": "critical_speed",
    "buckling_load_n": "buckling_load",
    "abbe_offset_m": "abbe_offset",
    "abbe_error_m": "abbe_error",
    "deformation_m": "deformation",
    "torsional_stiffness_nm_per_rad": "torsional_stiffness",
    "axial_stiffness_n_per_m": "axial_stiffness",
}
_TWO_MASS = {
    "equivalent_stiffness_n_per_m": "equivalent_stiffness",
    "motor_side_inertia_kg_m2": "motor_side_inertia",
    "natural_frequency_rad_s": "natural_frequency",
}


#: sizing metric key -> attribute of :class:`~feeddrive.model.sizing.SizingMetrics`
_SIZING = {"peak_torque_nm": "peak_torque", "rms_torque_nm": "rms_torque",
           "peak_torque_ratio": "peak_torque_ratio", "rms_torque_ratio": "rms_torque_ratio",
           "inertia_ratio": "inertia_ratio", "load_inertia_kgm2": "load_inertia",
           "motor_speed_ratio": "motor_speed_ratio", "screw_speed_ratio": "screw_speed_ratio",
           "critical_speed_ratio": "critical_speed_ratio", "dn_ratio": "dn_ratio",
           "buckling_safety": "buckling_safety", "static_safety": "static_safety",
           "max_axial_load_n": "max_axial_load", "mean_axial_load_n": "mean_axial_load",
           "life_rev": "life_rev", "life_h": "life_h", "friction_torque_nm": "friction_torque",
           "holding_torque_nm": "holding_torque", "brake_safety": "brake_safety",
           "regen_energy_j": "regen_energy", "regen_power_w": "regen_power",
           "peak_regen_power_w": "peak_regen_power", "regen_energy_ratio": "regen_energy_ratio",
           "braking_power_ratio": "braking_power_ratio", "cycle_time_s": "cycle_time"}


def mechanical_metrics(mech: Mechanics, p: dict[str, np.ndarray],
                       shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """The metrics that follow from the mechanics alone (Eqs. 3-7, 19-22, 27, 29) and the
    sizing checks of the move cycle (docs/model.md, "Sizing checks")."""
    two = mech.two_mass
    out = {k: getattr(mech, v) for k, v in _MECHANICAL.items()}
    out.update({k: getattr(two, v) for k, v in _TWO_MASS.items()})
    a1, a2, a3, b1 = two.eq7_coefficients(damper=False)
    out.update(plant_a1=a1, plant_a2=a2, plant_a3=a3, plant_b1=b1)
    with np.errstate(divide="ignore", invalid="ignore"):
        followed = (two, controller_from_values(p)) if np.any(
            np.asarray(p["operation.sizing_source"]) == "closed_loop") else ()
        sizing = sizing_metrics(p, mech.critical_speed, mech.buckling_load, mech.acceleration,
                                *followed, profile=mech.cycle_loads)
    out.update({k: getattr(sizing, v) for k, v in _SIZING.items()})
    return {k: np.broadcast_to(v, shape).copy() for k, v in out.items()}


#: what an evaluation gives of a design with an ``[envelope]``: "worst" each loop metric's
#: worst value over the operating points, "points" every metric at every point
ENVELOPES = ("worst", "points")


def evaluate_batch(batch: Batch, search: str = "certified", engine: str = "auto",
                   workers: int | None = None, envelope: str = "worst"
                   ) -> dict[str, np.ndarray]:
    """Every metric of a batch as arrays of the batch's shape (no Dataset).

    A batch whose design has an ``[envelope]`` is evaluated at each of its operating points
    (one more axis, :func:`feeddrive.design.batch.with_envelope`), in the same call: with
    ``envelope="worst"`` its loop metrics are then the worst over the points
    (:func:`feeddrive.analysis.envelope.worst_over`) and the others the nominal point's; with
    ``"points"`` every metric keeps the points' axis, last.

    Parameters
    ----------
    batch : Batch
        :func:`feeddrive.design.make_batch`'s batch.
    search : {"certified", "grid"}
        As for :func:`evaluate`.
    engine : {"auto", "numba", "numpy"}
        As for :func:`evaluate`.
    workers : int, optional
        As for :func:`evaluate`.
    envelope : {"worst", "points"}
        As for :func:`evaluate`.

    Returns
    -------
    dict of str to ndarray
        Metric key (:data:`feeddrive.METRICS`) -> values, SI.
    """
    certified = checked_search(search) == "certified"  # resolved here, once
    workers = checked_workers(workers)
    if envelope not in ENVELOPES:
        raise DesignError("envelope", f"expected one of {', '.join(ENVELOPES)}, got "
                          f"{envelope!r}")
    points = with_envelope(batch)
    if points is batch:
        return _evaluate_points(batch, certified, engine, workers)
    out = _evaluate_points(points, certified, engine, workers)
    return out if envelope == "points" else _worst_case(batch, out)[0]


def _worst_case(batch: Batch, points: dict[str, np.ndarray]
                ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The loop metrics of ``points`` (the envelope's points last) at their worst, the other
    metrics at the nominal point, and each loop metric's worst point (indices)."""
    worst, index = worst_over(points)
    nominal = mechanical_metrics(derive(batch.values, batch.reference_diameter), batch.values,
                                 batch.shape)
    return {**nominal, **worst}, index


def _evaluate_points(batch: Batch, certified: bool, engine: str, workers: int
                     ) -> dict[str, np.ndarray]:
    """:func:`evaluate_batch` of a batch without an envelope (or with its points' axis)."""
    p = batch.values
    shape = batch.shape
    compiled = _compiled(certified, engine, batch.size)
    # with the kernel, the plant is compiled too (the numpy discretisation is its reference)
    stage = partial(_kernel.discretize_flat, parallel=workers > 1) if compiled else None
    mech, plant = build_plant(p, batch.reference_diameter, threads=workers, stage=stage)
    out = mechanical_metrics(mech, p, shape)
    ctrl = controller_from_values(p)
    if has_drive(p):  # the drive's filters or current loop: their own path
        out.update(_drive_closed_loop(plant, ctrl, p, shape, batch.size, certified, workers))
        out["resonance_ratio"] = out["natural_frequency_rad_s"] / out["bandwidth_rad_s"]
        return out
    auto = engine == "auto"
    if certified and auto and not compiled and _kernel_cached():
        # a small batch: the search on polynomial roots compiled, loaded from numba's cache
        # (0.8 s, once a process), goes first: some 1 ms a design, where the numpy stages'
        # bounds take 3 ms to 20 s (metrics.closed_loop_metrics)
        _kernel.load()
    out.update(_closed_loop(plant, ctrl, p, shape, batch.size, certified, compiled=compiled,
                            exhaustive=not auto, workers=workers))
    if certified and auto and not compiled:
        _prove_by_the_kernel(out, plant, ctrl, p, shape, workers)
    out["resonance_ratio"] = out["natural_frequency_rad_s"] / out["bandwidth_rad_s"]
    return out


def _closed_loop(plant: DiscretePlant, ctrl: DiscreteController, p: dict[str, np.ndarray],
                 shape: tuple[int, ...], size: int, certified: bool = True,
                 compiled: bool = False, exhaustive: bool = True, workers: int = WORKERS
                 ) -> dict[str, np.ndarray]:
    """The closed-loop metrics of the whole batch (``certified``: by the certified search, else
    the grid search), over ``workers`` cores: by the numpy stages in chunks of ``CHUNK``
    designs on threads, or ``compiled``, by the kernel in chunks of ``COMPILED_CHUNK`` (it runs
    over every core itself; one thread in a sweep's worker processes). ``exhaustive``: the
    numpy stages try their interval bounds where the search on polynomial roots leaves a
    design unproved (metrics.closed_loop_metrics)."""
    work = shape or (1,)  # a single design is a batch of one
    shared = (_shared_over_the_circle(plant, ctrl, p, work, certified, workers) if compiled
              else None)
    if shared is not None:
        return shared
    radius = np.broadcast_to(p["operation.circle_radius"], work)
    feed = np.broadcast_to(p["operation.feed"], work)
    plant_full = plant.broadcast_to(work)
    ctrl_full = ctrl.broadcast_to(work)
    step = COMPILED_CHUNK if compiled else CHUNK
    # the G_o poles serve the grid search's frequency grid; the certified search needs none
    go = _shared_go_poles(plant, ctrl, work, workers) if compiled and not certified else None

    def run(start: int):
        flat = np.arange(start, min(start + step, size))
        # a 1-D batch's chunk is a slice (views, no copies); an N-D one's, index arrays
        index = (slice(start, start + flat.size),) if len(work) == 1 else np.unravel_index(
            flat, work)
        args = (plant_full.take(index), ctrl_full.take(index), radius[index], feed[index])
        if compiled:
            return flat, _compiled_chunk(*args, certified, None if go is None else go[index],
                                         workers)
        return flat, closed_loop_metrics(*args, certified=certified, exhaustive=exhaustive)

    closed: dict[str, np.ndarray] = {}

    def store(chunks) -> None:
        for flat, chunk in chunks:
            for k, v in chunk.items():
                closed.setdefault(k, np.empty(size, dtype=v.dtype))[flat] = v

    starts = range(0, size, step)
    if compiled:
        store(map(run, starts))
    else:  # numpy releases the GIL inside its kernels: chunks on two threads use both cores
        with ThreadPoolExecutor(max_workers=min(workers, len(starts))) as pool:
            store(pool.map(run, starts))
    return {k: v.reshape(shape) for k, v in closed.items()}


def _drive_closed_loop(plant: DiscretePlant, ctrl: DiscreteController,
                       p: dict[str, np.ndarray], shape: tuple[int, ...], size: int,
                       certified: bool, workers: int) -> dict[str, np.ndarray]:
    """The closed-loop metrics of a batch whose loop holds the drive (docs/robust.md, "The
    drive"): by the search on polynomial roots alone (:func:`_kernel.drive_metrics`), in
    chunks of ``COMPILED_CHUNK`` designs; under the grid search nothing is certified."""
    work = shape or (1,)
    plant_full, ctrl_full = plant.broadcast_to(work), ctrl.broadcast_to(work)
    radius = np.broadcast_to(p["operation.circle_radius"], work)
    feed = np.broadcast_to(p["operation.feed"], work)
    closed: dict[str, np.ndarray] = {}
    for start in range(0, size, COMPILED_CHUNK):
        flat = np.arange(start, min(start + COMPILED_CHUNK, size))
        index = np.unravel_index(flat, work)
        chunk = _kernel.drive_metrics(plant_full.take(index), ctrl_full.take(index),
                                      radius[index], feed[index], parallel=workers > 1)
        for k, v in chunk.items():
            closed.setdefault(k, np.empty(size, dtype=v.dtype))[flat] = v
    if not certified:
        closed["certified"][:] = False
    return {k: v.reshape(shape) for k, v in closed.items()}


def _prove_by_the_kernel(out: dict[str, np.ndarray], plant: DiscretePlant,
                         ctrl: DiscreteController, p: dict[str, np.ndarray],
                         shape: tuple[int, ...], workers: int = WORKERS) -> None:
    """Where the numpy engine could not complete its proof (a stable design not certified by
    the search on polynomial roots nor, where it ran, by the numpy stages' bounds), the
    interval-bound kernel's bounds, from the loop's factors, may: those designs are searched
    again compiled, where the kernel may run now (compiled already, or the foreground mode),
    and take the kernel's closed-loop metrics where it certifies them (the searches agree to
    1e-9 wherever both complete; tests/test_kernel.py, tests/test_polynomial_search.py). In
    ``out`` in place."""
    work = shape or (1,)
    if not (np.any(out["stable"] & ~out["certified"]) and _kernel_ready()):
        return
    flat = {k: np.array(v).reshape(-1) for k, v in out.items()}
    index = np.unravel_index(np.arange(flat["stable"].size), work)
    _by_the_bounds(flat, plant.broadcast_to(work).take(index),
                   ctrl.broadcast_to(work).take(index),
                   np.broadcast_to(p["operation.circle_radius"], work)[index],
                   np.broadcast_to(p["operation.feed"], work)[index], workers)
    for k, v in flat.items():
        out[k] = v.reshape(np.shape(out[k]))


def _kernel_cached() -> bool:
    """Whether the compiled kernel can be loaded rather than compiled: numba installed, and
    the kernels marked compiled into the cache from these sources (or the foreground mode,
    which compiles them now). Not where no cache can be written: each process would compile
    them again, a minute and more, for what the numpy stages do in milliseconds."""
    return _kernel.AVAILABLE and (ready("analysis") or os.environ.get(MODE) == "foreground")


def _kernel_ready() -> bool:
    """Whether the compiled kernel may run now: numba installed, and the kernels compiled in
    this environment already (or the foreground mode, which compiles them now)."""
    return _kernel.AVAILABLE and not compile_later("analysis")


def _loop_shape(plant: DiscretePlant, ctrl: DiscreteController, work: tuple[int, ...],
                without: str = "") -> tuple[int, ...] | None:
    """The shape (of len(work) dimensions) over which the plant and the controller vary, but
    for the controller's key ``without``: None unless the batch is N-D and that shape holds
    at most half its designs (nothing worth sharing)."""
    if len(work) < 2:
        return None
    shapes = [np.shape(getattr(ctrl, k)) for k in DiscreteController._ARRAYS if k != without]
    shape = np.broadcast_shapes(plant.shape, *shapes)
    shape = (1,) * (len(work) - len(shape)) + shape
    return shape if 2 * int(np.prod(shape)) <= int(np.prod(work)) else None


def _shared_over_the_circle(plant: DiscretePlant, ctrl: DiscreteController,
                            p: dict[str, np.ndarray], work: tuple[int, ...], certified: bool,
                            workers: int = WORKERS) -> dict[str, np.ndarray] | None:
    """The closed-loop metrics of an N-D batch that varies the circle (feed, radius) over
    axes its loop does not vary: every metric but the circle's computed once per loop (the
    plant and controller's shape) and broadcast, the circle's design by design
    (:func:`_kernel.circle_compiled`; numpy's for designs without a modal form). None where
    the loop's shape is more than half the batch's."""
    shape = _loop_shape(plant, ctrl, work)
    if shape is None:
        return None
    # a stand-in circle at a quarter of the sampling frequency, whose predictions are replaced
    t = np.asarray(p["controller.sampling_period"], dtype=float)
    no_circle = {**p, "operation.feed": 0.5 * np.pi / t, "operation.circle_radius": 1.0}
    loop = _closed_loop(plant, ctrl, no_circle, shape, int(np.prod(shape)), certified,
                        compiled=True, workers=workers)
    out = {k: np.broadcast_to(v, work).copy() for k, v in loop.items()}
    size = int(np.prod(work))
    radius = np.broadcast_to(p["operation.circle_radius"], work)
    feed = np.broadcast_to(p["operation.feed"], work)
    plant_full, ctrl_full = plant.broadcast_to(work), ctrl.broadcast_to(work)
    stable = out["stable"].reshape(-1)
    for start in range(0, size, COMPILED_CHUNK):
        flat = np.arange(start, min(start + COMPILED_CHUNK, size))
        index = np.unravel_index(flat, work)
        chunk_plant, chunk_ctrl = plant_full.take(index), ctrl_full.take(index)
        circle = _kernel.circle_compiled(chunk_plant, chunk_ctrl, radius[index], feed[index],
                                         stable[flat], parallel=workers > 1)
        left = np.nonzero(~np.asarray(chunk_plant.modal, dtype=bool) & stable[flat])[0]
        if left.size:
            rest = circle_metrics(chunk_plant.take(left), chunk_ctrl.take(left),
                                  radius[index][left], feed[index][left])
            for k, v in rest.items():
                circle[k][left] = v
        for k, v in circle.items():
            out[k].reshape(-1)[flat] = v
    return out


def _shared_go_poles(plant: DiscretePlant, ctrl: DiscreteController,
                     work: tuple[int, ...], workers: int = WORKERS) -> np.ndarray | None:
    """The G_o loop's poles of an N-D batch, broadcast to (work..., 6 + delay) from the shape
    they vary over: every key of the plant and controller but K_p, which the G_o loop does
    not hold (K_p = 0). A grid over K_p computes them once for all its K_p. None where that
    shape is more than half the batch's (nothing worth saving)."""
    shape = _loop_shape(plant, ctrl, work, without="kp")
    if shape is None:
        return None
    n = int(np.prod(shape))
    index = np.unravel_index(np.arange(n), shape)
    no_kp = dataclasses.replace(ctrl, kp=np.zeros(()))  # the G_o loop has K_p = 0
    poles = _kernel.go_poles(plant.broadcast_to(shape).take(index),
                             no_kp.broadcast_to(shape).take(index), parallel=workers > 1)
    return np.broadcast_to(poles.reshape(shape + poles.shape[1:]), work + poles.shape[1:])


def _compiled_chunk(plant: DiscretePlant, ctrl: DiscreteController, radius: np.ndarray,
                    feed: np.ndarray, certified: bool = True, go: np.ndarray | None = None,
                    workers: int = WORKERS) -> dict[str, np.ndarray]:
    """The kernel's metrics of a 1-D batch, by the certified search or (not ``certified``) the
    grid search (``go``: its G_o poles, where known); the designs it leaves (no modal form
    of the plant) by the numpy stages."""
    if certified:
        chunk, left = _kernel.closed_loop_polynomial(plant, ctrl, radius, feed,
                                                     parallel=workers > 1)
        _by_the_bounds(chunk, plant, ctrl, radius, feed, workers)
    else:
        chunk, left = _kernel.closed_loop_compiled(plant, ctrl, radius, feed,
                                                   parallel=workers > 1, certified=False, go=go)
    if left.size:
        rest = closed_loop_metrics(plant.take(left), ctrl.take(left), radius[left], feed[left],
                                   certified=certified)
        for k, v in rest.items():
            chunk[k][left] = v
    return chunk


def _by_the_bounds(chunk: dict[str, np.ndarray], plant: DiscretePlant, ctrl: DiscreteController,
                   radius: np.ndarray, feed: np.ndarray, workers: int = WORKERS) -> None:
    """The fallback of the certified search on polynomial roots: the stable designs of a 1-D
    batch it left unproved (a modal plant) searched again by the interval-bound kernel
    (:mod:`._kernel.certified_search`), whose metrics are taken where it certifies them. In
    ``chunk`` in place; a design is certified when either search proves it."""
    modal = np.broadcast_to(np.asarray(plant.modal, dtype=bool), chunk["stable"].shape)
    left = np.flatnonzero(chunk["stable"] & ~chunk["certified"] & modal)
    if left.size == 0:
        return
    again, _ = _kernel.closed_loop_compiled(plant.take(left), ctrl.take(left), radius[left],
                                            feed[left], parallel=workers > 1)
    proved = left[again["certified"]]
    for k, v in again.items():
        chunk[k][proved] = v[again["certified"]]


def _compiled(certified: bool, engine: str, size: int) -> bool:
    """Whether the compiled kernel runs (either search): asked of "numba", or of "auto" for
    ``AUTO_COMPILED`` designs or more (``AUTO_COMPILED_CERTIFIED`` for the certified search)
    where numba is installed, unless the kernels are not compiled yet in this environment and
    the batch is at most ``NUMPY_WHILE_COMPILING`` designs (:func:`feeddrive._compiling.
    compile_later`: numpy now, the kernels compiled in the background)."""
    if engine not in ENGINES:
        raise DesignError("engine", f"expected one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "numba" and not _kernel.AVAILABLE:
        raise DesignError("engine", "numba is not installed: use engine='numpy'")
    if engine == "auto":
        least = AUTO_COMPILED_CERTIFIED if certified else AUTO_COMPILED
        if not (_kernel.AVAILABLE and size >= least):
            return False
        # a first run: numpy while the kernels compile in the background (docs/performance.md)
        return not (size <= NUMPY_WHILE_COMPILING and compile_later("analysis"))
    return engine == "numba"


def to_dataset(batch: Batch, results: dict[str, np.ndarray], design: Design,
               points: bool = False) -> xr.Dataset:
    """The metrics of ``batch`` as a Dataset: grid keys as dimensions, paired keys as
    coordinates along ``design``; attributes carry the design and the version. With
    ``points`` (results of ``envelope="points"``) the last dimension is ``envelope``, with
    the coordinates ``nut_position_m`` and ``payload_kg``."""
    if batch.grid:
        dims = list(batch.varied)
        coords: dict[str, Any] = {k: np.ravel(batch.values[k]) for k in batch.varied}
    elif batch.shape:
        dims = ["design"] if len(batch.shape) == 1 else [f"design_{i}" for i in
                                                          range(len(batch.shape))]
        coords = {k: (dims, np.broadcast_to(batch.values[k], batch.shape)) for k in batch.varied}
    else:
        dims, coords = [], {}
    envelope = envelope_points(batch.values) if points else None
    if envelope is not None:
        dims = [*dims, "envelope"]
        x, m = envelope
        coords["nut_position_m"] = ("envelope", x, {
            "units": "m", "long_name": "nut position from the motor-side bearing (NaN: "
            "Part I's screw term)"})
        coords["payload_kg"] = ("envelope", np.where(np.isnan(m), design.operation.payload, m),
                                {"units": "kg", "long_name": "payload moved with the table"})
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


#: how crossings and extrema are found: "certified" (the default) proves that no grid interval
#: hides one; "grid" refines only what the per-design grid shows, and can miss a crossing pair
#: between two grid points (docs/model.md, "The guarantee")
SEARCHES = ("certified", "grid")
#: what runs the grid search: "numba" the compiled kernel, "numpy" the numpy stages (its
#: reference), "auto" the kernel where numba is installed
ENGINES = ("auto", "numba", "numpy")


def evaluate(design: Design, vary: dict[str, Any] | None = None, *,
             search: str = "certified", engine: str = "auto",
             workers: int | None = None, envelope: str = "worst") -> xr.Dataset:
    """Evaluate one design, or paired variations of it, in one vectorised pass.

    Parameters
    ----------
    design : Design
        The validated design (:func:`feeddrive.load_design`).
    vary : dict, optional
        Dotted keys mapped to arrays of one shape (SI numbers or unit strings); element i of
        every array together makes design i.
    search : {"certified", "grid"}
        "certified" (the default) proves every crossing and extremum found: each searched
        function is a polynomial in tan^2(theta/2), whose roots in the band are isolated by
        Descartes' rule on Bernstein coefficients with rounding radii and refined on the
        response, the extrema by branch and bound; where that proof cannot close, the
        interval bounds of the responses' factors on the frequency grid take over. A design
        whose proof could not be completed has ``certified = False``. "grid" only refines what
        the frequency grid shows: it is faster, but it can miss a pair of crossings between
        two grid points (on the flank of a resonance, say), so a margin, a crossover or the
        bandwidth can be wrong, and it certifies nothing (docs/model.md, "The guarantee").
    engine : {"auto", "numba", "numpy"}
        What runs the search: the compiled kernel ("numba") or the numpy stages, its tested
        reference; they agree to 1e-9. "auto" (the default) picks the kernel, where numba is
        installed, for batches of ``AUTO_COMPILED_CERTIFIED`` (64) designs or more with the
        certified search, ``AUTO_COMPILED`` (2048) with the grid search; until the kernels are
        compiled in this environment, a batch of at most ``NUMPY_WHILE_COMPILING`` designs
        runs numpy while they compile in the background (docs/performance.md).
    workers : int, optional
        The cores the evaluation may use (threads for numpy, the kernel's parallel drivers
        when more than 1); default :data:`WORKERS`, the machine's cores up to 4. A sweep's
        worker processes pass 1.
    envelope : {"worst", "points"}
        For a design with an ``[envelope]``: "worst" (the default) gives each loop metric's
        worst value over its operating points (least margins and bandwidth; largest pole
        radius, contour error and peak command gain), ``certified`` true only where every
        point is, the other metrics at the nominal point; "points" keeps a last dimension
        ``envelope`` with the coordinates ``nut_position_m`` and ``payload_kg``
        (docs/robust.md). Without an envelope it changes nothing.

    Returns
    -------
    xarray.Dataset
        Every metric of the catalogue (:data:`feeddrive.METRICS`, Eqs. 3-29), each with
        ``units`` and ``long_name``; varied keys are coordinates along ``design``. An unstable
        design has ``stable = False`` and NaN frequency-domain metrics; it never raises.
        ``certified`` says, per design, whether its frequency-domain metrics are proved.

    Examples
    --------
    >>> import numpy as np
    >>> import feeddrive as fd
    >>> design = fd.load_design(fd.example_path("xy_table_lower_axis"))
    >>> one = fd.evaluate(design)
    >>> bool(one.stable), bool(one.certified), round(one.loop_phase_margin_deg.item(), 1)
    (True, True, 45.1)
    >>> one.loop_phase_margin_deg.attrs["units"]
    'deg'
    >>> pairs = fd.evaluate(design, vary={"controller.kp": np.array([100.0, 170.0])})
    >>> pairs.loop_phase_margin_deg.dims
    ('design',)
    """
    batch = make_batch(design, vary=vary)
    return to_dataset(batch, evaluate_batch(batch, search, engine, workers, envelope), design,
                      points=envelope == "points")


def evaluate_envelope(design: Design, *, search: str = "certified", engine: str = "auto",
                      workers: int | None = None) -> tuple[xr.Dataset, dict[str, dict]]:
    """One design's :func:`evaluate` (the worst case over its ``[envelope]``) and where each
    loop metric's worst value lies, from one evaluation of the points.

    Returns
    -------
    tuple
        The Dataset, and metric -> ``{"nut_position_m": x, "payload_kg": m}`` for every loop
        metric (:data:`feeddrive.analysis.envelope.LOOP_METRICS`; x None at Part I's screw
        term); an empty dict for a design without an envelope.
    """
    batch = make_batch(design)
    points = with_envelope(batch)
    if points is batch:
        return evaluate(design, search=search, engine=engine, workers=workers), {}
    certified = checked_search(search) == "certified"
    results, index = _worst_case(batch, _evaluate_points(points, certified, engine,
                                                         checked_workers(workers)))
    x, m = envelope_points(batch.values)
    m = np.where(np.isnan(m), design.operation.payload, m)
    where = {key: {"nut_position_m": None if np.isnan(x[i]) else float(x[i]),
                   "payload_kg": float(m[i])} for key, i in
             ((key, int(index[key])) for key in index)}
    return to_dataset(batch, results, design), where


def checked_search(search: str) -> str:
    """``search`` if it is one of :data:`SEARCHES`, else a DesignError naming ``search``."""
    if search not in SEARCHES:
        raise DesignError("search", f"expected one of {', '.join(SEARCHES)}, got {search!r}")
    return search


def checked_workers(workers: int | None) -> int:
    """``workers`` (:data:`WORKERS` where None) if it is a whole number of at least 1, else a
    DesignError naming ``workers``."""
    if workers is None:
        return WORKERS
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise DesignError("workers", f"expected a whole number of at least 1, got {workers!r}")
    return int(workers)


def evaluate_designs(designs: list[Design], *, search: str = "certified",
                     engine: str = "auto") -> xr.Dataset:
    """Evaluate a list of designs in one batch, e.g. an optimiser's population.

    Parameters
    ----------
    designs : list of Design
        Designs that share the computation delay (the loop's order).
    search : {"certified", "grid"}
        As for :func:`evaluate`.
    engine : {"auto", "numba", "numpy"}
        As for :func:`evaluate`.

    Returns
    -------
    xarray.Dataset
        Every metric along the dimension ``design``; the keys that differ between the designs
        are coordinates.
    """
    batch = designs_batch(designs)
    return to_dataset(batch, evaluate_batch(batch, search, engine), designs[0])


def evaluate_grid(design: Design, grid: dict[str, Any], *, engine: str = "auto",
                  search: str = "certified", workers: int | None = None) -> xr.Dataset:
    """Evaluate the outer product of ``grid`` in memory (public as :func:`feeddrive.sweep`).

    Parameters
    ----------
    design : Design
        The design every grid point starts from.
    grid : dict
        Dotted keys mapped to 1-D value lists (SI numbers or unit strings); one dimension per
        key, in the order given.
    engine : {"auto", "numba", "numpy"}
        As for :func:`evaluate`.
    search : {"certified", "grid"}
        As for :func:`evaluate`.
    workers : int, optional
        As for :func:`evaluate`.

    Returns
    -------
    xarray.Dataset
        Every metric over the grid's dimensions. For grids too large for memory, stream them
        to a store with :func:`feeddrive.run_sweep`.

    Examples
    --------
    >>> import feeddrive as fd
    >>> design = fd.load_design(fd.example_path("xy_table_lower_axis"))
    >>> grid = fd.sweep(design, {"controller.kp": [100, 170], "screw.lead": ["5 mm", "10 mm"]})
    >>> grid.loop_gain_margin_db.dims, grid["screw.lead"].values.tolist()
    (('controller.kp', 'screw.lead'), [0.005, 0.01])
    """
    batch = make_batch(design, grid=grid)
    return to_dataset(batch, evaluate_batch(batch, search, engine, workers), design)
