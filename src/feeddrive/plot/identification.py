"""Fig. 16: the physical model, the spectral estimate and the fitted Eq. 7 structure."""

from __future__ import annotations

import numpy as np

from ..design.schema import Design
from ..identify.fit import PlantFit
from ..identify.structure import physical_model, zoh_response

__all__ = ["identification"]


def identification(result: PlantFit, design: Design | None = None, *, axes=None) -> list:
    """Bode magnitude, phase and coherence of an identification (Fig. 16).

    With ``design`` its physical model is drawn too. ``axes`` are three axes sharing x, made on
    a new figure when None. Returns the lines drawn.
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    t = result.sampling_period
    f = result.freq_hz
    theta = 2 * np.pi * f * t
    curves = [("spectral estimate (Welch H1)", result.spectral, dict(color="0.6", lw=0.8)),
              ("fitted Eq. 7 structure", result.response(theta), dict(color="tab:blue"))]
    if design is not None:
        num, den = physical_model(design, result.output)
        curves.insert(0, ("physical model (design)", zoh_response(num, den, t, theta),
                          dict(color="k", ls="--")))
    lines = []
    for label, h, style in curves:
        lines += axes[0].semilogx(f, 20 * np.log10(np.abs(h)), label=label, **style)
        lines += axes[1].semilogx(f, np.degrees(np.unwrap(np.angle(h))), **style)
    lines += axes[2].semilogx(f, result.coherence, color="tab:green")
    axes[0].set_ylabel("|G_m| [dB re 1 m/(V s)]")
    axes[1].set_ylabel("phase [deg]")
    axes[2].set_ylabel("coherence")
    axes[2].set_xlabel("frequency [Hz]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_title(f"V_s -> {result.output} velocity: identification (Fig. 16)")
    return lines
