"""The continuous structure that identification fits (Eq. 7) and its exact ZOH response.

The velocity plant V_s -> v_t is b1 / ((s + sigma)(s^2 + 2 zeta omega_n s + omega_n^2)); on the
motor side the numerator is second order. Responses are evaluated exactly as the ZOH equivalent
of the continuous transfer function, from its poles and residues (docs/identification.md).
"""

from __future__ import annotations

import numpy as np

from ..design.schema import Design
from ..model.mechanics import two_mass_of

__all__ = ["params_to_poly", "physical_model", "zoh_polynomials", "zoh_response"]


def physical_model(design: Design, output: str = "table"):
    """Continuous (numerator, denominator) of V_s -> v_t (Eq. 7) or V_s -> v_m, high power first,
    from the design's two-mass parameters.

    Parameters
    ----------
    design : Design
        The design.
    output : {"table", "motor"}
        The velocity the model is of.

    Returns
    -------
    tuple of ndarray
        ``(num, den)`` in s, high power first [m/(V s^k)].
    """
    return two_mass_of(design).velocity_polynomials(output)


def zoh_response(num, den, t, theta):
    """The exact ZOH equivalent of num/den (distinct poles) at z = exp(j theta).

    Parameters
    ----------
    num, den : ndarray
        The continuous transfer function, high power first.
    t : float
        The sampling period [s].
    theta : ndarray
        theta = omega T [rad/sample].

    Returns
    -------
    ndarray
        The discrete response, complex, of ``theta``'s shape.
    """
    poles = np.roots(den)
    dden = np.polyval(np.polyder(den), poles)
    res = np.polyval(num, poles) / dden
    zm1 = np.expm1(1j * np.asarray(theta))[..., None]
    st = poles * t
    gain = np.where(np.abs(st) < 1e-12, t, np.expm1(st) / np.where(st == 0, 1, poles))
    return np.sum(res * gain / (zm1 + (-np.expm1(st))), axis=-1)


def zoh_polynomials(num, den, t) -> tuple[np.ndarray, np.ndarray]:
    """The exact ZOH equivalent of num/den (distinct poles) as ``scipy.signal.lfilter``'s
    (b, a) in powers of z^-1, from the same poles and residues as :func:`zoh_response`:
    sum_k g_k/(z - z_k) with z_k = exp(p_k T) and g_k = r_k (z_k - 1)/p_k."""
    poles = np.roots(den)
    res = np.polyval(num, poles) / np.polyval(np.polyder(den), poles)
    st = poles * t
    gains = res * np.where(np.abs(st) < 1e-12, t, np.expm1(st) / np.where(st == 0, 1, poles))
    z = np.exp(st)
    numerator = sum(g * np.poly(np.delete(z, k)) for k, g in enumerate(gains))
    return np.r_[0.0, np.real(numerator)], np.real(np.poly(z))


def params_to_poly(p, output):
    """(numerator, denominator) of the fitted parameters: log sigma, log omega_n, log zeta, and
    the numerator coefficients."""
    sigma, wn, zeta = np.exp(p[0]), np.exp(p[1]), np.exp(p[2])
    den = np.polymul([1.0, sigma], [1.0, 2 * zeta * wn, wn**2])
    num = p[3:] if output == "motor" else np.array([p[3]])
    return num, den
