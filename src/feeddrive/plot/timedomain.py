"""The step and ramp responses of one axis (``feeddrive simulate step``)."""

from __future__ import annotations

import xarray as xr

__all__ = ["step"]


def step(ds: xr.Dataset, *, axes=None) -> list:
    """Command and table position of the step and the ramp, in mm over time.

    ``ds`` is :func:`feeddrive.timedomain.step_response`'s Dataset; ``axes`` two axes, made on
    a new figure when None. Returns the lines drawn.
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
        ax.set_title(name if stable else f"{name}: UNSTABLE loop (the response grows)",
                     color="black" if stable else "red")
        ax.legend()
    return lines
