"""Fig. 16: the physical model, the spectral estimate and the fitted Eq. 7 structure; and the
rigid-body fit's measured and predicted force with its residuals. They draw what
:mod:`feeddrive.identify.responses` computed."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..design.schema import Design
from ..identify.fit import PlantFit
from ..identify.responses import fit_responses, force_trace
from ..identify.rigid import RigidFit
from .bode import frequency_factor

__all__ = ["LOW_COHERENCE", "identification", "rigid_force"]


#: coherence below which a point of the spectral estimate is drawn faded: there the data say
#: little (the fit weights it by gamma^2/(1 - gamma^2) too)
LOW_COHERENCE = 0.5


def identification(result: PlantFit | xr.Dataset, design: Design | None = None, *,
                   axes=None, frequency_unit: str = "Hz") -> list:
    """Bode magnitude, phase and coherence of an identification (Fig. 16).

    The phase is wrapped to (-180, 180] deg (an unwrapped noisy estimate drifts by whole turns),
    and the spectral estimate's points of coherence below :data:`LOW_COHERENCE` are faded.

    Parameters
    ----------
    result : PlantFit or xarray.Dataset
        :func:`feeddrive.identify.fit_responses`' Dataset, or :func:`feeddrive.identify.fit`'s
        result, whose responses that function then computes.
    design : Design, optional
        With a PlantFit: its physical model is drawn too.
    axes : sequence of three matplotlib Axes, optional
        Sharing x; made on a new figure when None.
    frequency_unit : {"Hz", "rad/s"}
        The frequency axis's unit.

    Returns
    -------
    list
        The artists drawn.
    """
    ds = result if isinstance(result, xr.Dataset) else fit_responses(result, design)
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    x = ds.frequency.values * frequency_factor(frequency_unit) * 2 * np.pi
    coherence = ds.coherence.values
    low = coherence < LOW_COHERENCE
    drawn = []
    for faded, style in ((False, dict(color="0.45")), (True, dict(color="0.8", alpha=0.6))):
        sel = low if faded else ~low
        label = (f"spectral estimate, coherence < {LOW_COHERENCE:g}" if faded
                 else "spectral estimate (Welch H1)")
        h = ds.spectral_estimate.values[sel]
        drawn += axes[0].semilogx(x[sel], 20 * np.log10(np.abs(h)), ".", ms=2.5, label=label,
                                  **style)
        drawn += axes[1].semilogx(x[sel], np.degrees(np.angle(h)), ".", ms=2.5, **style)
    curves = [(k, style) for k, style in (("physical", dict(color="k", ls="--")),
                                          ("fitted", dict(color="tab:blue"))) if k in ds]
    for name, style in curves:
        h = ds[name].values
        drawn += axes[0].semilogx(x, 20 * np.log10(np.abs(h)), label=ds[name].long_name,
                                  **style)
        drawn += axes[1].semilogx(x, np.degrees(np.angle(h)), **style)
    drawn += axes[2].semilogx(x, coherence, color="tab:green")
    drawn.append(axes[2].axhline(LOW_COHERENCE, color="0.5", lw=0.8, ls="--"))
    axes[0].set_ylabel("|G_m| [dB re 1 m/(V s)]")
    axes[1].set_ylabel("phase [deg], wrapped")
    axes[1].set_ylim(-185, 185)
    axes[1].set_yticks([-180, -90, 0, 90, 180])
    axes[2].set_ylabel("coherence")
    axes[2].set_xlabel(f"frequency [{frequency_unit}]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_title(f"V_s -> {ds.attrs['output']} velocity: identification (Fig. 16)")
    return drawn


def rigid_force(result: RigidFit | xr.Dataset, *, axes=None) -> list:
    """Measured and predicted drive force over the processed samples, and the residuals.

    The samples near rest, which the fit leaves out, are drawn grey. Records are drawn one
    after another, each from its own time 0, separated by a vertical line.

    Parameters
    ----------
    result : RigidFit or xarray.Dataset
        :func:`feeddrive.identify.force_trace`' Dataset, or :func:`feeddrive.identify.rigid_fit`'s
        result, whose trace that function then computes.
    axes : sequence of two matplotlib Axes, optional
        Sharing x; made on a new figure when None.

    Returns
    -------
    list
        The artists drawn.
    """
    ds = result if isinstance(result, xr.Dataset) else force_trace(result)
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    t, used = ds.time_s.values, ds.kept.values
    kept, rest = np.where(used, 1.0, np.nan), np.where(used, np.nan, 1.0)
    drawn = axes[0].plot(t, ds.force_n.values, color="0.6", lw=0.8, label="measured G u")
    drawn += axes[0].plot(t, ds.predicted_n.values * kept, color="tab:blue", lw=1.0,
                          label="predicted (fitted samples)")
    drawn += axes[1].plot(t, ds.residual_n.values * kept, color="tab:red", lw=0.8)
    drawn += axes[1].plot(t, ds.residual_n.values * rest, color="0.7", lw=0.6,
                          label="near rest (not fitted)")
    for start in t[ds.record_start.values][1:]:
        for ax in axes:
            drawn.append(ax.axvline(start, color="k", lw=0.6, ls=":"))
    a = ds.attrs
    axes[0].set_title(f"rigid body and friction: M = {a['mass_kg']:.4g} kg, F_v = "
                      f"{a['viscous_n_s_per_m']:.4g} N s/m, F_c = {a['coulomb_n']:.4g} N, "
                      f"F_off = {a['offset_n']:.3g} N", fontsize=9)
    axes[0].set_ylabel("force [N]")
    axes[1].set_ylabel("residual [N]")
    axes[1].set_xlabel("time [s] (records one after another)")
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return drawn
