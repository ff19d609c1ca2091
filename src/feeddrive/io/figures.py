"""Figures written to files: a matplotlib ``Figure`` of its own (no pyplot state, no backend
chosen), laid out and saved. The plot layer draws on its axes; this module only writes."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import DesignError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["new_figure", "save_figure", "write_surface"]


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A matplotlib Figure not attached to pyplot, of ``figsize`` [inch]."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def save_figure(fig: Any, path: Path, dpi: int = 110) -> Path:
    """Lay ``fig`` out (``tight_layout``) and write it to ``path`` (format from the suffix);
    returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path


def _say_blanks(ds: Any, x: str, y: str, z: str, at: dict | None, drawn: int) -> None:
    """A partial figure says so: the stable designs of the slice where ``z`` has no value
    (a chunk of it missing from the store, or a metric undefined there) are drawn blank."""
    import warnings

    from ..plot.surface import select

    stable, _ = select(ds, x, y, "stable", at)
    held = int(np.isfinite(np.asarray(stable, dtype=float)).sum())
    if drawn < held:
        warnings.warn(f"{z} has no value at {held - drawn} of the slice's {held} stable "
                      "designs: they are drawn blank (a metric undefined there, or its store "
                      "chunks missing: run the sweep again with --overwrite)", UserWarning,
                      stacklevel=3)


def write_surface(path: Path, ds: Any, x: str, y: str, z: str, *, at: dict | None = None,
                  kind: str = "surface", log: bool | None = None,
                  bounds: list[float] | None = None) -> Path:
    """Draw ``z`` of a sweep over ``x`` and ``y`` (:func:`feeddrive.plot.surface`, the same
    arguments) on a figure of its own and write it to ``path``; returns ``path``."""
    from ..plot.surface import select, surface

    if z != "stable":  # an empty figure is no answer: say why there is nothing to draw
        values, _ = select(ds, x, y, z, at)
        finite = np.isfinite(np.asarray(values, dtype=float))
        if not finite.any():
            raise DesignError(z, "has no value at any stable design of this slice: an input "
                              "it needs is not given, or the store's chunks of it are "
                              "missing (run the sweep again)")
        _say_blanks(ds, x, y, z, at, int(finite.sum()))
    fig = new_figure((7, 5.5))
    three_d = kind == "surface" and z != "stable"
    surface(ds, x, y, z, at=at, kind=kind, ax=fig.add_subplot(projection="3d" if three_d
                                                              else None),
            log=log, bounds=bounds)
    return save_figure(fig, path)
