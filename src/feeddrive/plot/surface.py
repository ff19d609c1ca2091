"""A metric over two grid dimensions of a sweep: a 3-D surface or a heat map (Figs. 7-13)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..design.schema import key_info
from ..design.units import number_or_text, to_si
from ..errors import DesignError

__all__ = ["select", "surface"]

#: display scale for SI units that read badly on an axis
_DISPLAY = {"m": ("mm", 1e3)}


def _label(ds: xr.Dataset, name: str) -> tuple[str, float]:
    units = ds[name].attrs.get("units", "")
    shown, scale = _DISPLAY.get(units, (units, 1.0))
    return f"{name} [{shown}]", scale


def select(ds: xr.Dataset, x: str, y: str, z: str,
           at: dict[str, str] | None = None) -> tuple[xr.DataArray, str]:
    """The 2-D slice of ``z`` over (y, x), unstable (and not yet computed) designs masked.

    Other dimensions are fixed at the nearest ``at`` values (dotted key -> value, a unit
    allowed). Returns the slice and a note of the fixed values.
    """
    sl, notes = _slice(ds, x, y, z, at)
    return sl[z].where(sl["stable"] == 1).transpose(y, x), ", ".join(notes)


def _slice(ds: xr.Dataset, x: str, y: str, z: str,
           at: dict[str, str] | None) -> tuple[xr.Dataset, list[str]]:
    """``ds`` with every dimension but x and y fixed, and notes of the fixed values."""
    for key in (x, y):
        if key not in ds.dims:
            raise DesignError(key, f"not a dimension of the result; it has {', '.join(ds.dims)}")
    if z not in ds.data_vars:
        raise DesignError(z, "not a metric of the result")
    notes = []
    for key, text in (at or {}).items():
        if key not in ds.dims:
            raise DesignError(key, "not a dimension of the result", parameter="at")
        unit, _ = key_info(key)
        coord = ds[key].values
        if unit is not None:
            i = int(np.argmin(np.abs(coord - to_si(number_or_text(text), unit, key))))
        elif text in list(coord):
            i = list(coord).index(text)
        else:
            raise DesignError(key, f"{text!r} is not on the grid ({', '.join(map(str, coord))})",
                              parameter="at")
        ds = ds.isel({key: i})
        notes.append(f"{key} = {coord[i]:.6g}" if unit is not None else f"{key} = {coord[i]}")
    for key in [d for d in ds.dims if d not in (x, y)]:
        if ds.sizes[key] > 1:
            raise DesignError(key, "has several values in the result: fix one", parameter="at")
        ds = ds.isel({key: 0})
    return ds, notes


def _axis_values(values: np.ndarray, scale: float):
    """Numeric axis positions, and tick labels for a choice axis (e.g. lag, pi)."""
    if values.dtype.kind in "fiu":
        return values * scale, None
    return np.arange(values.size, dtype=float), [str(v) for v in values]


def surface(ds: xr.Dataset, x: str, y: str, z: str, *, at: dict[str, str] | None = None,
            kind: str = "surface", title: str = "", ax=None):
    """Draw ``z`` over ``x`` and ``y`` as a 3-D surface or a heat map; unstable is masked.

    ``ax`` must be a 3-D axes for ``kind="surface"``; without one, a new figure is made.
    Returns the artist drawn (a ``Poly3DCollection`` or a ``QuadMesh``).
    """
    if kind not in ("surface", "heatmap"):
        raise DesignError("kind", f"expected surface or heatmap, got {kind!r}")
    sl, notes = _slice(ds, x, y, z, at)
    data = sl[z].where(sl["stable"] == 1).transpose(y, x)
    (xl, xs), (yl, ys), (zl, zs) = _label(ds, x), _label(ds, y), _label(ds, z)
    xv, xticks = _axis_values(ds[x].values, xs)
    yv, yticks = _axis_values(ds[y].values, ys)
    values = np.ma.masked_invalid(data.values * zs)
    if ax is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(7, 5.5))
        ax = fig.add_subplot(projection="3d" if kind == "surface" else None)
    if kind == "surface":
        gx, gy = np.meshgrid(xv, yv)
        artist = ax.plot_surface(gx, gy, np.where(values.mask, np.nan, values.filled(0)),
                                 cmap="viridis", edgecolor="none", antialiased=True)
        ax.set_zlabel(zl)
        ax.ticklabel_format(axis="z", style="sci", scilimits=(-2, 4), useMathText=True)
    else:
        artist = ax.pcolormesh(xv, yv, values, cmap="viridis", shading="nearest")
        long_name = ds[z].attrs.get("long_name", z)
        ax.figure.colorbar(artist, ax=ax, label=f"{zl}\n{long_name}" if long_name != z else zl)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    if xticks is not None:
        ax.set_xticks(xv, xticks)
    if yticks is not None:
        ax.set_yticks(yv, yticks)
    heading = title or ds[z].attrs.get("long_name", z)
    extra = [", ".join(notes)] if notes else []
    unstable, not_computed = int((sl["stable"] == 0).sum()), int(sl["stable"].isnull().sum())
    if unstable:
        extra.append(f"{unstable} unstable designs masked")
    if not_computed:
        extra.append(f"{not_computed} designs not computed (an unfinished sweep)")
    ax.set_title(heading + ("\n" + "; ".join(extra) if extra else ""), fontsize=9)
    return artist
