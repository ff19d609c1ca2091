"""A metric over two grid dimensions of a sweep: a 3-D surface or a heat map (Figs. 7-13)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..analysis.requirements import stored_requirement_bounds
from ..design.schema import key_info
from ..design.units import number_or_text, to_si
from ..errors import DesignError

__all__ = ["reads_in_log", "select", "surface"]

#: display scale for SI units that read badly on an axis
_DISPLAY = {"m": ("mm", 1e3)}


def _label(ds: xr.Dataset, name: str) -> tuple[str, float]:
    units = ds[name].attrs.get("units", "")
    shown, scale = _DISPLAY.get(units, (units, 1.0))
    return f"{name} [{shown}]", scale


def select(ds: xr.Dataset, x: str, y: str, z: str,
           at: dict[str, str] | None = None) -> tuple[xr.DataArray, str]:
    """The 2-D slice of ``z`` over (y, x), unstable (and not yet computed) designs masked.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep's result.
    x, y : str
        The two dimensions kept.
    z : str
        The metric.
    at : dict, optional
        Every other dimension fixed at its nearest value (dotted key -> value, a unit allowed).

    Returns
    -------
    tuple
        The slice (a DataArray over y, x) and a note of the fixed values, in the axes' units.
    """
    sl, notes = _slice(ds, x, y, z, at)
    return sl[z].where(sl["stable"] == 1).transpose(y, x), ", ".join(notes)


def _slice(ds: xr.Dataset, x: str, y: str, z: str,
           at: dict[str, str] | None) -> tuple[xr.Dataset, list[str]]:
    """``ds`` with every dimension but x and y fixed, and notes of the fixed values."""
    for key in (x, y):
        if key not in ds.dims:
            raise DesignError(key, f"not a dimension of the result; it has {', '.join(ds.dims)}"
                              + _nearest(key, list(ds.dims)))
    if z not in ds.data_vars:
        raise DesignError(z, "not a metric of the result" + _nearest(z, list(ds.data_vars)))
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
        if unit is not None:  # in the unit the axes show (mm for a length)
            shown, scale = _DISPLAY.get(unit, (unit or "", 1.0))
            notes.append(f"{key} = {coord[i] * scale:.6g} {shown}".rstrip())
        else:
            notes.append(f"{key} = {coord[i]}")
    for key in [d for d in ds.dims if d not in (x, y)]:
        if ds.sizes[key] > 1:
            raise DesignError(key, "has several values in the result: fix one", parameter="at")
        ds = ds.isel({key: 0})
    return ds, notes


def _nearest(name: str, names: list[str]) -> str:
    """"; did you mean ...?" with the nearest of ``names``, or nothing."""
    import difflib

    close = difflib.get_close_matches(name, [str(n) for n in names], n=3, cutoff=0.5)
    return f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""


def _axis_values(values: np.ndarray, scale: float):
    """Numeric axis positions, and tick labels for a choice axis (e.g. lag, pi)."""
    if values.dtype.kind in "fiu":
        return values * scale, None
    return np.arange(values.size, dtype=float), [str(v) for v in values]


def _power(values: np.ndarray) -> int:
    """The power of ten shown in the label when the values read badly (|z| < 0.01 or >= 1e4)."""
    finite = np.abs(values[np.isfinite(values)])
    top = float(finite.max()) if finite.size else 0.0
    if top == 0 or 1e-2 <= top < 1e4:
        return 0
    return int(np.floor(np.log10(top)))


def _scaled_label(label: str, power: int) -> str:
    """``name [unit]`` with the power of ten the values are shown in: ``name [unit x 1e-3]``."""
    name, unit = label[:-1].split(" [", 1)
    return f"{name} [x 1e{power}]" if unit in ("", "1") else f"{name} [{unit} x 1e{power}]"


def reads_in_log(values: np.ndarray, units: str | None) -> bool:
    """Whether a log colour scale reads ``values``: positive, their max over min above 100,
    and not in dB or degrees (read linearly whatever their span)."""
    finite = values[np.isfinite(values)]
    return bool(units not in ("dB", "deg") and finite.size and finite.min() > 0
                and finite.max() / finite.min() > 100)


def surface(ds: xr.Dataset, x: str, y: str, z: str, *, at: dict[str, str] | None = None,
            kind: str = "surface", title: str = "", ax=None, log: bool | None = None,
            bounds: list[float] | None = None):
    """Draw ``z`` over ``x`` and ``y`` as a 3-D surface or a heat map.

    Unstable designs are masked, except for ``z = "stable"``, which draws the stability map
    itself (stable / unstable / not computed, in colour). A power of ten that the values need
    goes into the label, not onto the axis, so no label collides with it.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep's result (:func:`feeddrive.sweep`, :func:`feeddrive.open_sweep`).
    x, y : str
        Its dimensions (dotted keys) on the horizontal axes.
    z : str
        The metric drawn.
    at : dict, optional
        The other dimensions fixed at their nearest values (dotted key -> value, a unit
        allowed).
    kind : {"surface", "heatmap"}
        A 3-D surface or a 2-D heat map.
    title : str
        The title; default: z's long name.
    ax : matplotlib Axes, optional
        A 3-D axes for ``kind="surface"``; without one, a new figure (2-D for the stability
        map).
    log : bool, optional
        A heat map's colours on a log scale (a surface: log10 of z); by default on when z is
        positive, spans more than two decades and is not in dB or degrees.
    bounds : list of float, optional
        Values [SI] drawn as contour lines; default: the requirement bounds on z of the design
        stored with the sweep.

    Returns
    -------
    Poly3DCollection or QuadMesh
        The artist drawn.
    """
    if kind not in ("surface", "heatmap"):
        raise DesignError("kind", f"expected surface or heatmap, got {kind!r}")
    sl, notes = _slice(ds, x, y, z, at)
    (xl, xs), (yl, ys) = _label(ds, x), _label(ds, y)
    xv, xticks = _axis_values(ds[x].values, xs)
    yv, yticks = _axis_values(ds[y].values, ys)
    if ax is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(7, 5.5))
        three_d = kind == "surface" and z != "stable"
        ax = fig.add_subplot(projection="3d" if three_d else None)
    if z == "stable":
        artist = _stability_map(ax, sl, x, y, xv, yv)
    else:
        artist = _draw_metric(ax, ds, sl, x, y, z, xv, yv, kind, log, bounds)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    if xticks is not None:
        ax.set_xticks(xv, xticks)
    if yticks is not None:
        ax.set_yticks(yv, yticks)
    ax.set_title(_heading(ds, sl, z, title, notes), fontsize=9)
    return artist


def _draw_metric(ax, ds, sl, x, y, z, xv, yv, kind, log, bounds):
    zl, zs = _label(ds, z)
    data = sl[z].where(sl["stable"] == 1).transpose(y, x).values * zs
    if log is None:
        log = reads_in_log(data, ds[z].attrs.get("units"))
    if log and not (np.isfinite(data).any() and np.nanmin(data) > 0):
        raise DesignError("log", f"a log scale needs positive values of {z}")
    power = 0 if log else _power(data)
    shown = data / 10.0**power
    label = zl if not power else _scaled_label(zl, power)
    levels = sorted(v * zs / 10.0**power for v in
                    (stored_requirement_bounds(ds, z) if bounds is None else bounds))
    if kind == "surface":
        gx, gy = np.meshgrid(xv, yv)
        values = np.log10(shown) if log else shown
        artist = ax.plot_surface(gx, gy, values, cmap="viridis", edgecolor="none",
                                 antialiased=True)
        ax.set_zlabel(f"log10 {label}" if log else label, labelpad=8)
        for level in levels:
            lv = np.log10(level) if log else level
            if np.nanmin(values) < lv < np.nanmax(values):
                ax.contour(gx, gy, values, levels=[lv], colors="red", linewidths=1.5)
        return artist
    import matplotlib.colors as mcolors

    norm = mcolors.LogNorm() if log else None
    artist = ax.pcolormesh(xv, yv, np.ma.masked_invalid(shown), cmap="viridis",
                           shading="nearest", norm=norm)
    long_name = ds[z].attrs.get("long_name", z)
    bar = ax.figure.colorbar(artist, ax=ax, label=f"{label}\n{long_name}" if long_name != z
                             else label)
    inside = [v for v in levels if np.nanmin(shown) < v < np.nanmax(shown)]
    if inside and len(xv) > 1 and len(yv) > 1:
        lines = ax.contour(xv, yv, np.ma.masked_invalid(shown), levels=inside, colors="red",
                           linewidths=1.5)
        ax.clabel(lines, fmt=lambda v: f"bound {v:.3g}", fontsize=7)
        for v in inside:
            bar.ax.axhline(v, color="red", lw=1.5)
    return artist


def _stability_map(ax, sl, x, y, xv, yv):
    """Stable (1), unstable (0) and not computed (NaN) as three colours, nothing masked."""
    import matplotlib.colors as mcolors
    from matplotlib.patches import Patch

    state = sl["stable"].transpose(y, x).values.astype(float)
    codes = np.where(np.isnan(state), 2.0, np.where(state == 1, 1.0, 0.0))
    cmap = mcolors.ListedColormap(["#d62728", "#2ca02c", "#c7c7c7"])
    artist = ax.pcolormesh(xv, yv, codes, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
    handles = [Patch(color="#2ca02c", label=f"stable ({int((codes == 1).sum())})"),
               Patch(color="#d62728", label=f"unstable ({int((codes == 0).sum())})")]
    if (codes == 2).any():
        handles.append(Patch(color="#c7c7c7", label=f"not computed ({int((codes == 2).sum())})"))
    ax.legend(handles=handles, fontsize=8, loc="upper right", framealpha=0.9)
    return artist


def _heading(ds, sl, z, title, notes) -> str:
    heading = title or ds[z].attrs.get("long_name", z)
    extra = [", ".join(notes)] if notes else []
    unstable, not_computed = int((sl["stable"] == 0).sum()), int(sl["stable"].isnull().sum())
    if unstable and z != "stable":
        extra.append(f"{unstable} unstable designs masked")
    if not_computed:
        extra.append(f"{not_computed} designs not computed (an unfinished sweep)")
    return heading + ("\n" + "; ".join(extra) if extra else "")
