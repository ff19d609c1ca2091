"""Figures of sweep results: a metric over two grid dimensions, and the paper's Figs. 7-13."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from ._errors import DesignError
from ._units import number_or_text, to_si
from .design import Design, key_info

__all__ = ["FIGURES", "open_result", "paper_figures", "surface"]

#: display scale for SI units that read badly on an axis
_DISPLAY = {"m": ("mm", 1e3)}


def open_result(path: Path) -> xr.Dataset:
    """Open a sweep store (.zarr or .nc); a bad path is a DesignError naming it."""
    path = Path(path)
    if not path.exists():
        raise DesignError(str(path), "no such file or store")
    try:
        if path.suffix == ".zarr":
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # zarr v3's notes on consolidated metadata
                return xr.open_zarr(path)
        return xr.open_dataset(path)
    except Exception as exc:  # any reader failure is bad input here
        raise DesignError(str(path), f"cannot read it as a sweep result ({exc})") from None


def _label(ds: xr.Dataset, name: str) -> tuple[str, float]:
    units = ds[name].attrs.get("units", "")
    shown, scale = _DISPLAY.get(units, (units, 1.0))
    long_name = ds[name].attrs.get("long_name", name)
    return f"{name} [{shown}]\n{long_name}" if long_name != name else f"{name} [{shown}]", scale


def select(ds: xr.Dataset, x: str, y: str, z: str, at: dict[str, str]) -> tuple[xr.DataArray, str]:
    """The 2-D slice of ``z`` over (y, x), other dimensions fixed at the nearest ``at`` values,
    unstable designs masked. Returns it with a note of the fixed values."""
    for key in (x, y):
        if key not in ds.dims:
            raise DesignError(key, f"not a dimension of the result; it has {', '.join(ds.dims)}")
    if z not in ds.data_vars:
        raise DesignError(z, "not a metric of the result")
    notes = []
    for key, text in at.items():
        if key not in ds.dims:
            raise DesignError(key, "--at names a dimension that is not in the result")
        unit, _ = key_info(key)
        value = to_si(number_or_text(text), unit, key) if unit is not None else text
        coord = ds[key].values
        i = int(np.argmin(np.abs(coord - value))) if unit is not None else list(coord).index(value)
        ds = ds.isel({key: i})
        notes.append(f"{key} = {coord[i]:.6g}" if unit is not None else f"{key} = {coord[i]}")
    rest = [d for d in ds.dims if d not in (x, y)]
    for key in rest:
        if ds.sizes[key] > 1:
            raise DesignError(key, "fix this dimension with --at KEY=VALUE")
        ds = ds.isel({key: 0})
    data = ds[z].where(ds["stable"].astype(bool)).transpose(y, x)
    return data, ", ".join(notes)


def _axis_values(values: np.ndarray, scale: float):
    """Numeric axis positions, and tick labels for a choice axis (e.g. lag, pi)."""
    if values.dtype.kind in "fiu":
        return values * scale, None
    return np.arange(values.size, dtype=float), [str(v) for v in values]


def surface(ds: xr.Dataset, x: str, y: str, z: str, at: dict[str, str] | None = None,
            kind: str = "surface", out: Path | None = None, title: str = "", ax=None):
    """Draw ``z`` over ``x`` and ``y`` as a 3-D surface or a heat map; unstable is masked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data, note = select(ds, x, y, z, at or {})
    (xl, xs), (yl, ys), (zl, zs) = _label(ds, x), _label(ds, y), _label(ds, z)
    xv, xticks = _axis_values(ds[x].values, xs)
    yv, yticks = _axis_values(ds[y].values, ys)
    values = np.ma.masked_invalid(data.values * zs)
    own = ax is None
    if own:
        fig = plt.figure(figsize=(7, 5.5))
        ax = fig.add_subplot(projection="3d" if kind == "surface" else None)
    fig = ax.figure
    if kind == "surface":
        gx, gy = np.meshgrid(xv, yv)
        ax.plot_surface(gx, gy, np.where(values.mask, np.nan, values.filled(0)), cmap="viridis",
                        edgecolor="none", antialiased=True)
        ax.set_zlabel(zl.split("\n")[0])
        ax.ticklabel_format(axis="z", style="sci", scilimits=(-2, 4), useMathText=True)
    elif kind == "heatmap":
        mesh = ax.pcolormesh(xv, yv, values, cmap="viridis", shading="nearest")
        fig.colorbar(mesh, ax=ax, label=zl)
    else:
        raise DesignError("--kind", f"expected surface or heatmap, got {kind!r}")
    ax.set_xlabel(xl.split("\n")[0])
    ax.set_ylabel(yl.split("\n")[0])
    if xticks is not None:
        ax.set_xticks(xv, xticks)
    if yticks is not None:
        ax.set_yticks(yv, yticks)
    heading = title or ds[z].attrs.get("long_name", z)
    masked = int(values.mask.sum())
    extra = [note] if note else []
    if masked:
        extra.append(f"{masked} unstable designs masked")
    ax.set_title(heading + ("\n" + "; ".join(extra) if extra else ""), fontsize=9)
    if own and out is not None:
        fig.tight_layout()
        fig.savefig(out, dpi=110)
        plt.close(fig)
    return ax


#: the paper's Figs. 7-13 for the lower-axis example: (name, metric, x, y, fixed keys, title)
_D = ("screw.diameter", np.linspace(0.012, 0.05, 31))
_L = ("screw.lead", np.linspace(0.004, 0.03, 27))
_KP = ("controller.kp", np.linspace(10, 300, 30))
_KV = ("controller.kv", np.linspace(10, 300, 30))
FIGURES = [
    ("fig07", "contour_error_ratio", _D, _L, {}, "Fig. 7: E_r over D_bs and l"),
    ("fig08", "contour_error_ratio", _KP, _KV, {}, "Fig. 8: E_r over K_p and K_v"),
    ("fig09", "contour_error_ratio", _D, _KP, {}, "Fig. 9: E_r over D_bs and K_p"),
    ("fig10", "gain_margin_db", _KP, _KV, {}, "Fig. 10: A_m over K_p and K_v"),
    ("fig11a", "gain_margin_db", _L, _D, {"controller.ki": 0.1}, "Fig. 11a: A_m, low K_i = 0.1"),
    ("fig11b", "gain_margin_db", _L, _D, {"controller.ki": 3.0}, "Fig. 11b: A_m, high K_i = 3"),
    ("fig12", "bandwidth_rad_s", _D, _KP, {}, "Fig. 12: omega_B over D_bs and K_p"),
    ("fig13a", "bandwidth_rad_s", _L, _D, {"controller.kv": 40.0},
     "Fig. 13a: omega_B, low K_v = 40 V s/m"),
    ("fig13b", "bandwidth_rad_s", _L, _D, {"controller.kv": 200.0},
     "Fig. 13b: omega_B, high K_v = 200 V s/m"),
]


def paper_figures(design: Design, out_dir: Path) -> list[Path]:
    """Reproduce Figs. 7-13 for ``design``; each is an in-memory sweep drawn as a surface."""
    from .design import with_values
    from .evaluate import sweep

    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, metric, (xk, xv), (yk, yv), fixed, title in FIGURES:
        base = with_values(design, fixed) if fixed else design
        ds = sweep(base, {yk: yv, xk: xv})
        path = out_dir / f"{name}.png"
        surface(ds, xk, yk, metric, out=path, title=title)
        ds.to_netcdf(out_dir / f"{name}.nc")
        written.append(path)
    return written


def polar_error(ax, run, title: str = "", scale: float | None = None) -> float:
    """Radial error of a circular test on a polar chart, magnified about the nominal circle.

    The nominal circle is drawn at radius 1; one ring step is ``scale`` metres of radial error
    (chosen from the data when None). Returns the scale used.
    """
    errors = []
    for name, tr in run.traces.items():
        sel = run.steady[name] & np.isfinite(tr["radial_error_m"])
        errors.append(tr["radial_error_m"][sel])
    span = max((float(np.max(np.abs(e))) for e in errors if e.size), default=0.0)
    if scale is None:
        scale = _nice(span / 2 if span > 0 else 1e-6)
    theta = np.linspace(0, 2 * np.pi, 361)
    ax.plot(theta, np.ones_like(theta), color="0.4", lw=0.8, ls="--")
    colours = {"ccw": "tab:blue", "cw": "tab:red"}
    for name, tr in run.traces.items():
        sel = run.steady[name] & np.isfinite(tr["radial_error_m"])
        ang = np.arctan2(tr["y_m"][sel], tr["x_m"][sel])
        ax.plot(ang, 1 + tr["radial_error_m"][sel] / scale * 0.25, lw=1.0,
                color=colours[name], label=name)
    ax.set_rticks([0.5, 0.75, 1.0, 1.25, 1.5])
    ax.set_yticklabels([])
    ax.set_rlim(0.4, 1.6)
    ax.set_title((title + "\n" if title else "") + f"ring step = {scale * 1e6:g} um radial error",
                 fontsize=9)
    return scale


def _nice(x: float) -> float:
    exp = math.floor(math.log10(x))
    for m in (1, 2, 5, 10):
        if m * 10**exp >= x:
            return m * 10**exp
    return 10 ** (exp + 1)


def write_polar(run, path: Path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(5.5, 5.8))
    ax = fig.add_subplot(projection="polar")
    polar_error(ax, run, title)
    if len(run.traces) > 1:
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: K_p of the paper's circular tests (Section 5.2)
CIRCLE_GAINS = (100.0, 170.0, 200.0, 250.0)
#: friction used for the Figs. 17-18 analogue (the paper gives none): a few percent of the
#: axis's rated force, enough to show the quadrant glitches
CIRCLE_FRICTION = {"friction.table_coulomb": 30.0, "friction.table_static": 40.0,
                   "friction.motor_coulomb": 0.02}


def circular_figures(designs: dict[str, Design], out_dir: Path) -> tuple[list[Path], dict]:
    """Figs. 17-18 analogue: for each axis design a 2x2 polar panel over K_p = 100..250,
    R = 25 mm at 3000 mm/min, all four gains and both axes in one batched simulation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .circle import circular_tests
    from .design import with_values

    out_dir.mkdir(parents=True, exist_ok=True)
    written, summaries = [], {}
    for fig_name, (label, design) in zip(("fig17", "fig18"), designs.items(), strict=False):
        variants = [with_values(design, {**CIRCLE_FRICTION, "controller.kp": kp,
                                         "operation.circle_radius": 0.025,
                                         "operation.feed": 0.05}) for kp in CIRCLE_GAINS]
        runs = circular_tests([(v, v) for v in variants], revolutions=1.0)
        spans = [np.nanmax(np.abs(tr["radial_error_m"][r.steady[n]]))
                 for r in runs if r.summary["stable"] for n, tr in r.traces.items()]
        shared = _nice(max(spans) / 2) if spans else None  # one scale for the four panels
        fig = plt.figure(figsize=(10, 10))
        summaries[label] = {}
        for i, (kp, run) in enumerate(zip(CIRCLE_GAINS, runs, strict=True)):
            ax = fig.add_subplot(2, 2, i + 1, projection="polar")
            sm = run.summary
            summaries[label][kp] = sm
            if sm["stable"]:
                polar_error(ax, run, f"K_p = {kp:g} 1/s: mean radius error "
                            f"{sm['mean_radius_error_m'] * 1e6:.2f} um, G "
                            f"{sm['circular_deviation_m'] * 1e6:.2f} um", scale=shared)
            else:
                ax.set_title(f"K_p = {kp:g} 1/s: unstable", fontsize=9)
        fig.suptitle(f"{label}: circular test R = 25 mm, 3000 mm/min, with friction")
        fig.tight_layout()
        path = out_dir / f"{fig_name}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written, summaries
