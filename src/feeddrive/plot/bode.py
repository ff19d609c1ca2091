"""Bode plots of one design: G_m, L and G_c side by side (the demo's figure)."""

from __future__ import annotations

import numpy as np
import xarray as xr

__all__ = ["bode"]

_LABELS = {"Gm": "G_m(s): V_s -> v_t [m/(V s)]", "L": "L(z): loop at the plant input",
           "Gc": "G_c(z): table position / command"}


def bode(responses: xr.Dataset, *, axes=None, title: str = "") -> list:
    """Magnitude and phase of ``Gm``, ``L`` and ``Gc`` over ``omega``.

    ``responses`` is :func:`feeddrive.analysis.frequency_responses`'s Dataset; ``axes`` a 2 x 3
    array of axes (magnitudes on top), made on a new figure when None. The 0 dB line of L and
    the -3 dB line of G_c are marked. Returns the lines drawn.
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex="col")
    w = responses.omega.values
    lines = []
    for col, key in enumerate(("Gm", "L", "Gc")):
        h = responses[key].values
        lines += axes[0, col].semilogx(w, 20 * np.log10(np.abs(h)))
        axes[0, col].set_title(_LABELS[key], fontsize=10)
        axes[0, col].set_ylabel("magnitude [dB]")
        lines += axes[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(h))))
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel("omega [rad/s]")
        for ax in axes[:, col]:
            ax.grid(True, which="both", alpha=0.3)
    lines.append(axes[0, 1].axhline(0.0, color="k", lw=0.8))
    lines.append(axes[0, 2].axhline(-3.01, color="k", lw=0.8, ls="--"))
    if title:
        axes[0, 0].figure.suptitle(title)
    return lines
