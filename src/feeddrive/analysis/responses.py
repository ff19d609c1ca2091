"""Frequency responses of one design for Bode plots: G_m(j omega), L(z) and G_c(z)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..design.batch import make_batch
from ..design.schema import Design
from ..model.controller import controller_from_values, loop_responses
from ..model.plant import build_plant

__all__ = ["frequency_responses"]


def frequency_responses(design: Design, n: int = 2000) -> xr.Dataset:
    """Frequency responses of one design, omega up to the Nyquist frequency.

    Parameters
    ----------
    design : Design
        One design.
    n : int
        Number of log-spaced frequencies, from 1e-4 rad/sample to pi.

    Returns
    -------
    xarray.Dataset
        Complex variables ``Gm`` (the continuous V_s -> v_t plant of Eq. 7, by a dense solve
        of the state space, m/(V s)), ``L`` (the loop at the plant input) and ``Gc`` (table
        position per command, Eq. 11), both at z = exp(j omega T_s), over ``omega`` [rad/s].
    """
    b = make_batch(design)
    mech, plant = build_plant(b.values, b.reference_diameter)
    ctrl = controller_from_values(b.values)
    theta = np.geomspace(1e-4, np.pi, n)
    omega = theta / design.controller.sampling_period
    a, bb = mech.two_mass.state_space()  # 5 states with the drive's current loop
    k = a.shape[-1]
    m = 1j * omega[:, None, None] * np.eye(k) - a
    x = np.linalg.solve(m, np.broadcast_to(bb[:, None], (n, k, 1)))[..., 0]
    r = loop_responses(plant.broadcast_to((1,)), ctrl.broadcast_to((1,)), theta[None])
    return xr.Dataset(
        {"Gm": ("omega", x[:, 3], {"units": "m/(V*s)",  # v_t, the fourth state
                                   "long_name": "G_m(s): V_s -> v_t"}),
         "L": ("omega", r["L"][0], {"units": "1", "long_name": "L(z): loop at the plant input"}),
         "Gc": ("omega", r["Gc"][0], {"units": "1",
                                     "long_name": "G_c(z): table position / command"})},
        coords={"omega": ("omega", omega, {"units": "rad/s", "long_name": "angular frequency"})},
        attrs={"design_name": design.name})
