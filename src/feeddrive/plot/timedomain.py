"""The step and ramp responses of one axis (``feeddrive simulate step``)."""

from __future__ import annotations

import xarray as xr

__all__ = ["step"]


def step(ds: xr.Dataset, *, axes=None) -> list:
    """Command and table position of the step and the ramp, in mm over time.

    The step's title gives its overshoot, 10-90 % rise time and 2 % settling time; the ramp's
    panel adds the following error (command less position, in um, on the right-hand axis) and
    its steady value.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`feeddrive.timedomain.step_response`'s Dataset.
    axes : sequence of two matplotlib Axes, optional
        Made on a new figure when None.

    Returns
    -------
    list
        The lines drawn.
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    t = ds.time.values
    lines = []
    for ax, name in zip(axes, ("step", "ramp"), strict=True):
        lines += ax.plot(t, ds.reference_m.sel(test=name).values * 1e3, "k--", lw=0.8,
                         label="command")
        lines += ax.plot(t, ds.position_m.sel(test=name).values * 1e3, label="table")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("position [mm]")
        stable = bool(ds.stable)
        if name == "ramp" and stable:
            twin = ax.twinx()
            error = (ds.reference_m - ds.position_m).sel(test=name).values * 1e6
            lines += twin.plot(t, error, color="tab:red", lw=0.9, label="following error")
            twin.set_ylabel("following error [um]", color="tab:red")
            twin.tick_params(axis="y", colors="tab:red")
            handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
            ax.legend(handles=handles, loc="lower right")
        else:
            ax.legend(loc="lower right")
        ax.set_title(_heading(ds, name) if stable
                     else f"{name}: UNSTABLE loop (the response grows)",
                     color="black" if stable else "red", fontsize=10)
    return lines


def _heading(ds: xr.Dataset, name: str) -> str:
    if name == "step":
        return (f"step: overshoot {float(ds.overshoot_percent):.3g} %, rise "
                f"{float(ds.rise_time_s) * 1e3:.3g} ms, settling (2 %) "
                f"{float(ds.settling_time_s) * 1e3:.3g} ms")
    return f"ramp: following error {float(ds.ramp_following_error_m) * 1e6:.3g} um"
