"""Polar charts of circular tests (Figs. 17-18): radial error magnified about the circle."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

__all__ = ["circle_panels", "polar_error", "radial_scale"]

_COLOURS = {"ccw": "tab:blue", "cw": "tab:red"}


def _steady_errors(ds: xr.Dataset, pair: int):
    """(direction, angle, radial error) on the pair's steady pass, per direction."""
    one = ds.isel(pair=pair)
    out = []
    for name in ds.direction.values:
        tr = one.sel(direction=name)
        err = tr.radial_error_m.values
        sel = one.steady.values & np.isfinite(err)
        out.append((str(name), np.arctan2(tr.y_m.values[sel], tr.x_m.values[sel]), err[sel]))
    return out


def radial_scale(ds: xr.Dataset, pairs=None) -> float:
    """A round ring step [m] for the radial errors of ``pairs`` (all by default), stable ones."""
    spans = [float(np.max(np.abs(e))) for i in (range(ds.sizes["pair"]) if pairs is None else pairs)
             if bool(ds.stable.values[i]) for _, _, e in _steady_errors(ds, i) if e.size]
    span = max(spans, default=0.0)
    return _nice(span / 2 if span > 0 else 1e-6)


#: ring radii of the chart: the nominal circle at 1, one ring step (0.25) per ``scale``
_RINGS = (0.5, 0.75, 1.0, 1.25, 1.5)


def _ring_labels(scale: float) -> list[str]:
    """The rings' radial errors in um: -2 s, -s, nominal, +s, +2 s."""
    steps = [(r - 1.0) / 0.25 * scale * 1e6 for r in _RINGS]
    return [f"{v:+g} um" if v else "0 (nominal)" for v in steps]


def _summary(ds: xr.Dataset, pair: int) -> str:
    """G, H (both directions), the radius and the feed of one test, for a title."""
    one = ds.isel(pair=pair)
    parts = [f"G = {one.circular_deviation_m.item() * 1e6:.3g} um"]
    if ds.sizes["direction"] > 1:
        parts.append(f"H = {one.hysteresis_m.item() * 1e6:.3g} um")
    radius, feed = ds.attrs.get("radius_m"), ds.attrs.get("feed_m_s")
    if radius is not None:
        parts.append(f"R = {radius * 1e3:g} mm")
    if feed is not None:
        parts.append(f"F = {feed * 6e4:g} mm/min")
    return ", ".join(parts)


def polar_error(ds: xr.Dataset, pair: int = 0, *, ax=None, title: str = "",
                scale: float | None = None) -> list:
    """Radial error of one circular test on a polar chart, magnified about the nominal circle.

    The nominal circle is drawn at radius 1 and labelled; the rings are labelled in um. The
    title gives the circular deviation G, the hysteresis H (both directions), the radius and
    the feed.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`feeddrive.timedomain.circular_tests`'s Dataset.
    pair : int
        The pair of axes whose test is drawn.
    ax : matplotlib Axes, optional
        A polar axes; without one a new figure is made.
    title : str
        Prefixed to the title.
    scale : float, optional
        Metres of radial error per ring step; chosen from the data when None.

    Returns
    -------
    list
        The lines drawn.
    """
    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.figure(figsize=(5.5, 5.8)).add_subplot(projection="polar")
    scale = radial_scale(ds, [pair]) if scale is None else scale
    theta = np.linspace(0, 2 * np.pi, 361)
    lines = ax.plot(theta, np.ones_like(theta), color="0.4", lw=0.8, ls="--",
                    label="nominal circle")
    for name, angle, err in _steady_errors(ds, pair):
        lines += ax.plot(angle, 1 + err / scale * 0.25, lw=1.0, color=_COLOURS[name], label=name)
    ax.set_rticks(list(_RINGS))
    ax.set_yticklabels(_ring_labels(scale), fontsize=7, color="0.35")
    ax.set_rlabel_position(67.5)
    ax.set_rlim(0.4, 1.6)
    one = ds.isel(pair=pair)
    verdict = ("" if bool(one.stable) else "UNSTABLE: " + ("the run diverged and was stopped"
                                                           if bool(one.diverged) else
                                                           "no steady pass to show") + "\n")
    detail = _summary(ds, pair) if bool(one.stable) else ""
    ax.set_title(verdict + (title + "\n" if title else "") + (detail + "\n" if detail else "")
                 + f"radial error, ring step {scale * 1e6:g} um", fontsize=9,
                 color="red" if verdict else "black")
    ax.legend(loc="lower right", fontsize=8, bbox_to_anchor=(1.12, -0.08))
    return lines


def circle_panels(ds: xr.Dataset, labels: list[str], *, fig=None, title: str = "") -> list:
    """One polar panel per pair (2 x 2 for four), on one shared ring step (Figs. 17-18).

    Each panel adds the mean radius error and the circular deviation G, or says the loop is
    unstable.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`feeddrive.timedomain.circular_tests`'s Dataset.
    labels : list of str
        The pairs' names (e.g. "K_p = 100 1/s").
    fig : matplotlib Figure, optional
        Made when None.
    title : str
        The figure's title.

    Returns
    -------
    list
        The lines drawn.
    """
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(10, 10))
    scale = radial_scale(ds)
    cols = math.ceil(math.sqrt(len(labels)))
    rows = math.ceil(len(labels) / cols)
    lines = []
    for i, label in enumerate(labels):
        ax = fig.add_subplot(rows, cols, i + 1, projection="polar")
        one = ds.isel(pair=i)
        if bool(one.stable):
            lines += polar_error(ds, i, ax=ax, scale=scale, title=(
                f"{label}: mean radius error {one.mean_radius_error_m.item() * 1e6:.2f} um"))
        else:
            ax.set_title(f"{label}: unstable", fontsize=9)
    if title:
        fig.suptitle(title)
    return lines


def _nice(x: float) -> float:
    exp = math.floor(math.log10(x))
    for m in (1, 2, 5, 10):
        if m * 10**exp >= x:
            return m * 10**exp
    return 10 ** (exp + 1)
