"""A batch of designs: one array per dotted key, all broadcastable to one batch shape.

A key that is not varied stays a 0-d array, so everything computed from it alone is computed once;
a varied key is an array of the batch shape (``vary``, paired values) or lies along its own axis
(``grid``, an outer product). numpy broadcasting then carries the batch through the whole flow.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DesignError
from .schema import STRUCTURED, Design, bounds, key_info
from .units import shown, to_si

__all__ = ["NUT_POSITION", "PAYLOAD", "Batch", "coerce_values", "designs_batch",
           "envelope_points", "make_batch", "with_envelope"]

#: the values a batch carries at each operating point of an ``[envelope]``, along its last
#: axis (:func:`with_envelope`): the nut position x [m] (NaN: Part I's screw term) and the
#: payload [kg] (NaN: ``operation.payload``)
NUT_POSITION = "envelope.nut_position"
PAYLOAD = "envelope.payload"


@dataclass(frozen=True)
class Batch:
    """Designs as a struct of arrays.

    ``values`` maps every dotted key to an array broadcastable to ``shape``; ``varied`` names the
    keys that change across the batch, in the order of ``dims`` for a grid.
    """

    values: dict[str, np.ndarray]
    shape: tuple[int, ...]
    varied: tuple[str, ...]
    grid: bool
    reference_diameter: float | np.ndarray

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))


def coerce_values(key: str, values: Any) -> np.ndarray:
    """Validate and convert the values of one varied key to an SI array (or a choice array)."""
    unit, field = key_info(key)
    arr = np.asarray(values, dtype=object) if not isinstance(values, np.ndarray) else values
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.size == 0:
        raise DesignError(key, "no values to vary over")
    if unit is not None:
        if arr.dtype.kind in "fiu":
            out = arr.astype(float)
        else:
            out = np.array([to_si(v, unit, key) for v in arr.ravel()]).reshape(arr.shape)
        # NaN is an optional key left out (a catalogue motor without a resistance)
        absent = np.isnan(out) & (field.default is None)
        bad = ~np.isfinite(out) & ~absent
        if bad.any():
            raise DesignError(key, f"values must be finite, got {float(out[bad][0])!r}")
        ops = {">": np.greater, ">=": np.greater_equal, "<": np.less, "<=": np.less_equal}
        for op, bound in bounds(key):
            fails = ~ops[op](out, bound) & ~absent
            if fails.any():
                raise DesignError(key, f"must be {op} {shown(bound, unit)}, got "
                                  f"{shown(out[fails][0], unit)}")
        return out
    annotation = field.annotation
    if annotation is bool:
        words = {"true": True, "false": False}
        flat = [words.get(v.strip().lower(), v) if isinstance(v, str) else v for v in arr.ravel()]
        if not all(isinstance(v, (bool, np.bool_)) for v in flat):
            raise DesignError(key, "expected true or false")
        return np.array(flat, dtype=bool).reshape(arr.shape)
    if typing.get_origin(annotation) is typing.Literal:
        allowed = typing.get_args(annotation)
        for v in arr.ravel():
            if v not in allowed:
                raise DesignError(key, f"expected one of {', '.join(allowed)}, got {v!r}")
        return arr.astype(str)
    raise DesignError(key, "this key cannot be varied (it changes the model's order)")


def _held(value: Any) -> np.ndarray:
    """A structured value (a curve, a list of moves) as a 0-d object array: it broadcasts
    over the batch as one value."""
    out = np.empty((), dtype=object)
    out[()] = value
    return out


def _base_values(design: Design) -> dict[str, np.ndarray]:
    out = {}
    for key, value in design.flat().items():
        unit, _ = key_info(key)
        if key in STRUCTURED:
            out[key] = _held(value)
        elif unit is not None:
            out[key] = np.asarray(np.nan if value is None else float(value))
        else:
            out[key] = np.asarray(value)
    return out


def make_batch(design: Design, vary: dict[str, Any] | None = None,
               grid: dict[str, Any] | None = None) -> Batch:
    """The batch of ``design``: its values with some keys varied, as a struct of arrays.

    Parameters
    ----------
    design : Design
        The validated design every batch member starts from.
    vary : dict, optional
        Dotted keys mapped to arrays of one shape (SI numbers or unit strings): element i of
        every array together makes design i (paired values).
    grid : dict, optional
        Dotted keys mapped to 1-D values: the outer product, one axis per key in the order
        given. Give ``vary`` or ``grid``, not both.

    Returns
    -------
    Batch
        ``values`` (dotted key -> array broadcastable to ``shape``; a key not varied stays a
        0-d array, so what depends on it alone is computed once), ``shape``, ``varied``.

    Raises
    ------
    DesignError
        Naming the key: a value out of its bounds or of the wrong dimension, arrays of
        different shapes, a key that cannot be varied, or both ``vary`` and ``grid``.

    Examples
    --------
    >>> import feeddrive as fd
    >>> from feeddrive.design import make_batch
    >>> design = fd.load_design(fd.example_path("xy_table_lower_axis"))
    >>> make_batch(design, grid={"controller.kp": [100, 150, 200], "screw.lead": ["5 mm", "10 mm"]}).shape
    (3, 2)
    """
    if vary and grid:
        raise DesignError("vary", "give either paired values (vary) or a grid, not both")
    values = _base_values(design)
    shape: tuple[int, ...] = ()
    keys: tuple[str, ...] = ()
    if vary:
        arrays = {k: coerce_values(k, v) for k, v in vary.items()}
        shapes = {a.shape for a in arrays.values()}
        if len(shapes) != 1:
            detail = ", ".join(f"{k}: {a.shape}" for k, a in arrays.items())
            raise DesignError("vary", f"paired values need one shape, got {detail}")
        shape = shapes.pop()
        values.update(arrays)
        keys = tuple(arrays)
    elif grid:
        arrays = {k: coerce_values(k, v).ravel() for k, v in grid.items()}
        n = len(arrays)
        for axis, (k, a) in enumerate(arrays.items()):
            values[k] = a.reshape([-1 if i == axis else 1 for i in range(n)])
        shape = tuple(a.size for a in arrays.values())
        keys = tuple(arrays)
    return Batch(values=values, shape=shape, varied=keys, grid=bool(grid),
                 reference_diameter=float(design.screw.reference_diameter))


def designs_batch(designs: list[Design]) -> Batch:
    """A 1-D batch (dimension ``design``) of already validated designs, e.g. a population.

    Parameters
    ----------
    designs : list of Design
        The designs; they must share the computation delay and the list of moves.

    Returns
    -------
    Batch
        One array per key that differs between the designs (NaN where an optional value is
        not given); the keys they share stay 0-d.

    Raises
    ------
    DesignError
        Naming ``controller.computation_delay`` or ``operation.moves`` where the designs
        differ in them (the loop's order, the cycle's structure).
    """
    flats = [d.flat() for d in designs]
    values = _base_values(designs[0])
    varied = []
    for key, first in flats[0].items():
        column = [f[key] for f in flats]
        if all(v == first for v in column):
            continue
        if key in ("controller.computation_delay", "operation.moves", "envelope.nut_positions",
                   "envelope.payloads", "operation.load_spectrum"):
            raise DesignError(key, "designs of one batch must share it")
        unit, _ = key_info(key)
        if key in STRUCTURED:
            values[key] = np.empty(len(column), dtype=object)
            for i, v in enumerate(column):
                values[key][i] = v
        elif unit is not None:
            values[key] = np.array([np.nan if v is None else float(v) for v in column])
        else:
            values[key] = np.array(column)
        varied.append(key)
    reference = np.array([d.screw.reference_diameter for d in designs])
    return Batch(values=values, shape=(len(designs),), varied=tuple(varied), grid=False,
                 reference_diameter=reference)


def envelope_points(values: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """The operating points of a batch's ``[envelope]``, the outer product of its nut
    positions and payloads, as two flat arrays (x [m], payload [kg]; NaN where the envelope
    gives no list of that kind); None without an envelope."""
    held = [values.get(k, np.asarray(None)).item() for k in ("envelope.nut_positions",
                                                              "envelope.payloads")]
    if not any(held):
        return None
    x, m = (np.asarray(v, dtype=float) if v else np.array([np.nan]) for v in held)
    return np.repeat(x, m.size), np.tile(m, x.size)


def with_envelope(batch: Batch) -> Batch:
    """``batch`` with a last axis over its envelope's operating points (:data:`NUT_POSITION`
    and :data:`PAYLOAD` along it); every other array gains that axis of length 1, so what
    does not depend on the point is still computed once.

    Raises
    ------
    DesignError
        Naming ``envelope.nut_positions`` where a nut position is not inside a design's screw
        (a varied ``screw.length`` shorter than it).
    """
    points = envelope_points(batch.values)
    if points is None:
        return batch
    x, m = points
    ndim = len(batch.shape)
    values = {k: v[..., None] if v.ndim else v for k, v in batch.values.items()}
    lead = (1,) * ndim + (x.size,)
    values[NUT_POSITION], values[PAYLOAD] = x.reshape(lead), m.reshape(lead)
    inside = np.isnan(x) | ((x > 0) & (x < values["screw.length"]))
    if not np.all(inside):
        length = float(np.min(np.broadcast_to(values["screw.length"], inside.shape)[~inside]))
        raise DesignError("envelope.nut_positions", f"each must lie inside the screw, "
                          f"0 < x < screw.length, got {np.nanmax(x) * 1e3:g} mm on a "
                          f"{length * 1e3:g} mm screw")
    reference = batch.reference_diameter
    if np.ndim(reference):
        reference = np.asarray(reference)[..., None]
    return Batch(values=values, shape=batch.shape + (x.size,), varied=batch.varied,
                 grid=batch.grid, reference_diameter=reference)
