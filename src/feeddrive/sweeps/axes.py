"""The grid of a sweep: ``--vary`` specifications and the blocks the grid is cut into."""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..design.batch import coerce_values
from ..design.schema import key_info
from ..design.units import number_or_text, refuse_dash_range, to_si
from ..errors import DesignError

__all__ = ["block_shape", "blocks", "parse_spec", "region_size"]


def parse_spec(key: str, spec: str) -> np.ndarray:
    """The values of one ``--vary`` axis.

    Parameters
    ----------
    key : str
        The dotted key varied (its unit reads the values).
    spec : str
        ``START:STOP:NUM[:log]`` or a comma list ``v1,v2,v3`` (units allowed).

    Returns
    -------
    ndarray
        The values, SI (or the choices, for a choice key).

    Raises
    ------
    DesignError
        Naming the key: a malformed spec, values out of the key's bounds.
    """
    unit, _ = key_info(key)
    text = spec.strip()
    if not text:
        raise DesignError(key, "empty value list")
    for item in text.replace(":", ",").split(","):
        refuse_dash_range(item, key)
    if ":" in text:
        parts = [p.strip() for p in text.split(":")]
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "log"):
            raise DesignError(key, f"expected START:STOP:NUM or START:STOP:NUM:log, got {spec!r}")
        if unit is None:
            raise DesignError(key, "a range needs a numeric key; give a comma list")
        start, stop = to_si(number_or_text(parts[0]), unit, key), to_si(number_or_text(parts[1]), unit, key)
        try:
            num = int(parts[2])
        except ValueError:
            raise DesignError(key, f"NUM must be a whole number, got {parts[2]!r}") from None
        if num < 1:
            raise DesignError(key, f"NUM must be at least 1, got {num}")
        if len(parts) == 4:
            if start <= 0 or stop <= 0:
                raise DesignError(key, "a log range needs START and STOP > 0")
            values = np.geomspace(start, stop, num)
        else:
            values = np.linspace(start, stop, num)
        return coerce_values(key, values)
    items = [s.strip() for s in text.split(",")]
    if any(not s for s in items):
        raise DesignError(key, f"empty item in the list {spec!r}")
    return coerce_values(key, np.array([number_or_text(s) for s in items], dtype=object))


def block_shape(shape: tuple[int, ...], chunk: int) -> tuple[int, ...]:
    """The largest C-order block of at most ``chunk`` designs of a grid: trailing dims whole.

    Parameters
    ----------
    shape : tuple of int
        The grid's shape.
    chunk : int
        The most designs a block may hold.

    Returns
    -------
    tuple of int
        The block's shape.
    """
    out = [1] * len(shape)
    room = max(1, chunk)
    for axis in range(len(shape) - 1, -1, -1):
        take = min(shape[axis], room)
        out[axis] = take
        room //= take
        if take < shape[axis] or room <= 1:
            break
    return tuple(out)


def blocks(shape: tuple[int, ...], bshape: tuple[int, ...]) -> list[tuple[slice, ...]]:
    """The regions (tuples of slices) of a grid of ``shape`` cut into blocks of ``bshape``."""
    ranges = [range(0, n, b) for n, b in zip(shape, bshape, strict=True)]
    return [tuple(slice(s, min(s + b, n)) for s, b, n in zip(starts, bshape, shape, strict=True))
            for starts in itertools.product(*ranges)]


def region_size(region: tuple[slice, ...]) -> int:
    """The number of designs in a region."""
    return math.prod(s.stop - s.start for s in region)
