"""What the figures of an identification show, computed here so that the plot layer only draws
(docs/identification.md): the frequency responses of a plant fit (Fig. 16) and the force trace
of a rigid fit."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..design.schema import Design
from .fit import PlantFit
from .rigid import RigidFit
from .structure import physical_model, zoh_response

__all__ = ["fit_responses", "force_trace"]

_GAIN = "m/(V*s)"  # G_m from V_s to a velocity


def fit_responses(result: PlantFit, design: Design | None = None) -> xr.Dataset:
    """The spectral estimate, its coherence, the fitted Eq. 7 structure and (with ``design``)
    the design's physical model over the estimate's frequencies.

    Parameters
    ----------
    result : PlantFit
        :func:`feeddrive.identify.fit`'s result.
    design : Design, optional
        Adds ``physical``, its ZOH response (Eq. 7 with the design's values).

    Returns
    -------
    xarray.Dataset
        Over ``frequency`` [Hz]: ``spectral_estimate``, ``fitted`` and ``physical`` (complex,
        m/(V s)) and ``coherence`` [-]; attributes ``output`` and ``sampling_period_s``.
    """
    t = result.sampling_period
    theta = 2 * np.pi * result.freq_hz * t
    data = {
        "spectral_estimate": (result.spectral, "spectral estimate (Welch H1)"),
        "fitted": (result.response(theta), "fitted Eq. 7 structure"),
        "coherence": (result.coherence, "coherence of the spectral estimate"),
    }
    if design is not None:
        num, den = physical_model(design, result.output)
        data["physical"] = (zoh_response(num, den, t, theta), "physical model (design)")
    variables = {k: ("frequency", v, {"units": "1" if k == "coherence" else _GAIN,
                                      "long_name": name})
                 for k, (v, name) in data.items()}
    return xr.Dataset(variables, coords={"frequency": ("frequency", result.freq_hz,
                                                       {"units": "Hz", "long_name": "frequency"})},
                      attrs={"output": result.output, "sampling_period_s": t})


def force_trace(result: RigidFit) -> xr.Dataset:
    """The rigid fit's processed samples laid end to end in time: the measured and predicted
    force and the residuals, which samples the fit used, and where each record starts.

    Parameters
    ----------
    result : RigidFit
        :func:`feeddrive.identify.rigid_fit`'s result.

    Returns
    -------
    xarray.Dataset
        Over ``sample``: ``time_s`` (each record from where the previous one ended, one
        decimated period apart), ``force_n`` (G u, filtered), ``predicted_n``, ``residual_n``,
        ``kept`` and ``record_start``; attribute ``summary`` (the fit's parameters).
    """
    d = result.data
    starts = np.r_[0, np.nonzero(np.diff(d.record) != 0)[0] + 1]
    offset = np.zeros(d.time_s.size)
    shift = 0.0
    for a, b in zip(starts, np.r_[starts[1:], d.time_s.size], strict=True):
        offset[a:b] = shift - d.time_s[a]
        shift += d.time_s[b - 1] - d.time_s[a] + result.sampling_period * result.decimation
    first = np.zeros(d.time_s.size, dtype=bool)
    first[starts] = True
    columns = {
        "time_s": (d.time_s + offset, "s", "time, records one after another"),
        "force_n": (d.force, "N", "measured drive force G u, filtered"),
        "predicted_n": (result.predicted, "N", "force of the fitted rigid model"),
        "residual_n": (result.residuals, "N", "measured less predicted force"),
        "kept": (d.kept, "1", "used by the fit (away from rest)"),
        "record_start": (first, "1", "the first sample of a record"),
    }
    s = result.summary()
    return xr.Dataset({k: ("sample", v, {"units": u, "long_name": n})
                       for k, (v, u, n) in columns.items()},
                      attrs={k: s[k] for k in ("mass_kg", "viscous_n_s_per_m", "coulomb_n",
                                                "offset_n")})
