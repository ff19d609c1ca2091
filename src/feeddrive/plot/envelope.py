"""A loop metric over an envelope's operating points: a map over nut position and payload."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..errors import DesignError

__all__ = ["envelope_map"]


def envelope_map(points: xr.Dataset, metric: str = "loop_phase_margin_deg", ax=None):
    """``metric`` at every point of ``fd.evaluate(design, envelope="points")``, as a map over
    the nut position [mm] and the payload [kg], the worst point marked (docs/robust.md).

    Parameters
    ----------
    points : xarray.Dataset
        One design's evaluation with an ``envelope`` dimension.
    metric : str
        A metric of the Dataset.
    ax : matplotlib Axes, optional
        Where to draw (a new figure's axes if None).

    Returns
    -------
    tuple
        ``(mesh, marker)``: the QuadMesh and the Line2D of the worst point.
    """
    if "envelope" not in points.dims or points[metric].ndim != 1:
        raise DesignError("envelope", "expected one design's evaluation with "
                          "envelope='points'")
    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.figure().add_subplot()
    x = points.nut_position_m.values * 1e3
    m = points.payload_kg.values
    xs, ms = np.unique(x), np.unique(m)
    grid = np.full((ms.size, xs.size), np.nan)
    grid[np.searchsorted(ms, m), np.searchsorted(xs, x)] = points[metric].values
    mesh = ax.pcolormesh(xs, ms, grid, shading="nearest", cmap="viridis")
    units = points[metric].attrs.get("units", "")
    ax.figure.colorbar(mesh, ax=ax, label=f"{metric} [{units}]")
    worst = int(np.nanargmin(points[metric].values))
    (marker,) = ax.plot(x[worst], m[worst], "o", mfc="none", mec="red", ms=12,
                        label=f"least: {points[metric].values[worst]:.4g} {units}")
    ax.set_xlabel("nut position from the motor-side bearing [mm]")
    ax.set_ylabel("payload [kg]")
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.15), frameon=False)
    return mesh, marker
