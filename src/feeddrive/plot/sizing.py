"""The duty cycle of one design: its motion profile, and its torque-speed points against the
motor's limits (``feeddrive check --report``). Both take
:func:`feeddrive.analysis.duty_cycle.duty_cycle`'s Dataset."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

__all__ = ["motion_profile", "torque_speed"]

_RPM = 60.0 / (2.0 * math.pi)


def motion_profile(cycle: xr.Dataset, *, axes=None) -> list:
    """Position [mm], speed [m/s] and motor torque [N m] over one duty cycle.

    Parameters
    ----------
    cycle : xarray.Dataset
        :func:`feeddrive.duty_cycle`'s Dataset.
    axes : sequence of three matplotlib Axes, optional
        Made on a new figure when None.

    Returns
    -------
    list
        The lines drawn (the rated torque's too, where given).
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6))
    t = cycle.time.values
    lines = []
    for ax, (name, scale, label) in zip(axes, (("position_m", 1e3, "position [mm]"),
                                             ("speed_m_s", 1.0, "speed [m/s]"),
                                             ("motor_torque_nm", 1.0, "motor torque [N m]")),
                                        strict=True):
        lines += ax.plot(t, cycle[name].values * scale, lw=1.2)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    rated = cycle.attrs.get("rated_torque", math.nan)
    if math.isfinite(rated):
        for sign in (1, -1):
            lines.append(axes[2].axhline(sign * rated, color="tab:orange", ls="--", lw=0.9,
                                         label="rated torque" if sign > 0 else None))
        # beside the axes, never on the cycle's curve
        axes[2].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                       fontsize=8)
    axes[-1].set_xlabel("t [s]")
    return lines


def torque_speed(cycle: xr.Dataset, *, ax=None) -> list:
    """The cycle's operating points (``|motor speed|`` [rpm], motor torque [N m]) against the motor's
    limits: the continuous (rated) torque and the peak torque or its curve, up to the maximum
    speed.

    Parameters
    ----------
    cycle : xarray.Dataset
        :func:`feeddrive.duty_cycle`'s Dataset.
    ax : matplotlib Axes, optional
        Made on a new figure when None.

    Returns
    -------
    list
        What was drawn: the cycle's points first, then the limits.
    """
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 4.5))
    rpm = np.abs(cycle.motor_speed_rad_s.values) * _RPM
    torque = cycle.motor_torque_nm.values
    drawn = ax.plot(rpm, torque, "-o", ms=2.5, lw=0.8, color="tab:blue", label="cycle points",
                    zorder=3)
    top = cycle.attrs.get("max_speed", math.nan)
    top_rpm = top * _RPM if math.isfinite(top) else max(float(rpm.max()) * 1.2, 1.0)
    curve = cycle.attrs.get("peak_torque_curve")
    peak = cycle.attrs.get("peak_torque", math.nan)
    if curve is not None:
        speeds, values = (np.asarray(c, dtype=float) for c in zip(*curve, strict=True))
        for sign in (1, -1):
            drawn += ax.plot(speeds * _RPM, sign * values, color="tab:red",
                             label="peak torque" if sign > 0 else None)
    elif math.isfinite(peak):
        for sign in (1, -1):
            drawn += ax.plot([0, top_rpm], [sign * peak] * 2, color="tab:red",
                             label="peak torque" if sign > 0 else None)
    rated = cycle.attrs.get("rated_torque", math.nan)
    if math.isfinite(rated):
        for sign in (1, -1):
            drawn += ax.plot([0, top_rpm], [sign * rated] * 2, color="tab:orange", ls="--",
                             label="rated torque" if sign > 0 else None)
    if math.isfinite(top):
        drawn.append(ax.axvline(top_rpm, color="gray", ls=":", label="maximum speed"))
    ax.axhline(0.0, color="black", lw=0.5)
    ax.set_xlabel("motor speed [rpm]")
    ax.set_ylabel("motor torque [N m]")
    # beside the axes, never on the cycle's points or the limits
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)
    ax.grid(True, alpha=0.3)
    return drawn
