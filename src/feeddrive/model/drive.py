"""The servo drive between the controller's output and the motor torque (``[drive]``).

* The current loop of bandwidth f_c: the torque follows the command through 1/(1 + s/(2 pi
  f_c)), a state of the continuous plant (:meth:`feeddrive.model.twomass.TwoMass.velocity_block`),
  so the ZOH (Eq. 9) discretises it with the rest.
* The torque-command filters, in the controller's discrete time on its output, each by the
  bilinear transform prewarped at its own frequency omega: s = c w with w = (z - 1)/(z + 1)
  and c = omega / tan(omega T / 2), so that each is a ratio of polynomials in w. With
  r = c / omega = 1 / tan(omega T / 2):

  - first-order low-pass 1/(1 + tau s) (omega = 1/tau): 1 / (1 + r w);
  - second-order low-pass omega^2/(s^2 + 2 zeta omega s + omega^2):
    1 / (1 + 2 zeta r w + r^2 w^2);
  - notch (s^2 + 2 d zeta omega s + omega^2)/(s^2 + 2 zeta omega s + omega^2), zeta = 1/(2Q),
    d the depth (the gain at f_n): (1 + 2 d zeta r w + r^2 w^2) / (1 + 2 zeta r w + r^2 w^2).

  Their product H_d(w) multiplies the controller (docs/robust.md, "The drive").
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError

__all__ = ["current_loop_of", "drive_polynomials", "drive_response", "drive_z", "drive_z_batch",
           "filter_step", "has_drive"]

_NOTCHES = (("drive.notch_frequency", "drive.notch_quality", "drive.notch_depth"),
            ("drive.notch2_frequency", "drive.notch2_quality", "drive.notch2_depth"))
_KEYS = ("drive.current_loop_bandwidth", "drive.torque_filter", "drive.torque_filter_frequency",
         "drive.notch_frequency", "drive.notch2_frequency")


def _given(p, key: str) -> bool:
    """Whether a batch gives ``key`` (not NaN) to all of its designs; a mix is an error."""
    v = np.asarray(p.get(key, np.nan), dtype=float)
    given = ~np.isnan(v)
    if given.any() and not given.all():
        raise DesignError(key, "designs of one batch must all give it or all leave it out")
    return bool(given.all())


def has_drive(p) -> bool:
    """Whether a batch's designs have a ``[drive]`` element (each all or none)."""
    return any(_given(p, k) for k in _KEYS)


def current_loop_of(p) -> np.ndarray:
    """The current loop's bandwidth omega_c = 2 pi f_c [rad/s] of a batch (NaN: none)."""
    return 2.0 * np.pi * np.asarray(p.get("drive.current_loop_bandwidth", np.nan), dtype=float)


def _ratio(p, key: str, omega: np.ndarray) -> np.ndarray:
    """r = 1 / tan(omega T / 2) of a filter's frequency, which must lie below the Nyquist
    frequency (a varied value too)."""
    half = 0.5 * omega * np.asarray(p["controller.sampling_period"], dtype=float)
    if np.any(half >= 0.5 * np.pi):
        raise DesignError(key, "must lie below the Nyquist frequency 1/(2 T_s) for every "
                          "design")
    return 1.0 / np.tan(half)


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Products of polynomials (ascending coefficients along the last axis), batched."""
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    out = np.zeros(shape + (a.shape[-1] + b.shape[-1] - 1,))
    for i in range(a.shape[-1]):
        out[..., i:i + b.shape[-1]] += a[..., i:i + 1] * b
    return out


def drive_polynomials(p) -> tuple[np.ndarray, np.ndarray] | None:
    """The torque-command filters' H_d(w) = num / den of a batch, ascending in w, (..., k + 1)
    each (the module's forms); None where the design has none."""
    factors = []
    if _given(p, "drive.torque_filter"):
        tau = np.asarray(p["drive.torque_filter"], dtype=float)
        r = _ratio(p, "drive.torque_filter", 1.0 / tau)
        factors.append((np.stack([np.ones_like(r), np.zeros_like(r)], -1),
                        np.stack([np.ones_like(r), r], -1)))
    if _given(p, "drive.torque_filter_frequency"):
        omega = 2 * np.pi * np.asarray(p["drive.torque_filter_frequency"], dtype=float)
        r = _ratio(p, "drive.torque_filter_frequency", omega)
        zeta = np.asarray(p["drive.torque_filter_damping"], dtype=float)
        one, zero = np.ones_like(r * zeta), np.zeros_like(r * zeta)
        factors.append((np.stack([one, zero, zero], -1),
                        np.stack([one, 2 * zeta * r * one, r * r * one], -1)))
    for freq, quality, depth in _NOTCHES:
        if not _given(p, freq):
            continue
        r = _ratio(p, freq, 2 * np.pi * np.asarray(p[freq], dtype=float))
        zeta = 0.5 / np.asarray(p[quality], dtype=float)
        d = np.asarray(p[depth], dtype=float)
        one = np.ones(np.broadcast_shapes(r.shape, zeta.shape, d.shape))
        factors.append((np.stack([one, 2 * d * zeta * r * one, r * r * one], -1),
                        np.stack([one, 2 * zeta * r * one, r * r * one], -1)))
    if not factors:
        return None
    num, den = factors[0]
    for n, d in factors[1:]:
        num, den = _mul(num, n), _mul(den, d)
    return num, den


def drive_response(num: np.ndarray, den: np.ndarray, zm1: np.ndarray) -> np.ndarray:
    """H_d at z = 1 + zm1 (num, den of one batch shape, zm1 that shape plus a frequency
    axis): sum a_i (z - 1)^i (z + 1)^(k - i) over the same of den, finite on the whole
    circle (z = -1, w = inf, included)."""
    k = num.shape[-1] - 1
    zp1 = zm1 + 2.0
    top = np.zeros(zm1.shape, complex)
    bottom = np.zeros(zm1.shape, complex)
    for i in range(k + 1):
        term = zm1**i * zp1 ** (k - i)
        top += num[..., i, None] * term
        bottom += den[..., i, None] * term
    return top / bottom


def drive_z(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H_d(w) of one design as a ratio of polynomials in z, highest power first: each
    a_i w^i times (z + 1)^k becomes a_i (z - 1)^i (z + 1)^(k - i)."""
    k = num.shape[-1] - 1
    top, bottom = np.zeros(k + 1), np.zeros(k + 1)
    for i in range(k + 1):
        term = np.polymul(np.poly1d([1.0, -1.0]) ** i, np.poly1d([1.0, 1.0]) ** (k - i))
        term = np.atleast_1d(np.asarray(term, dtype=float))
        top[k + 1 - term.size:] += num[i] * term
        bottom[k + 1 - term.size:] += den[i] * term
    return top, bottom


def drive_z_batch(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`drive_z` of a batch, (..., k + 1) each, the denominator's leading coefficient
    made 1: the difference equation's coefficients (``b``, ``a``, highest power of z first)."""
    k = num.shape[-1] - 1
    basis = np.array([drive_z(np.eye(k + 1)[i], np.eye(k + 1)[i])[0] for i in range(k + 1)])
    top, bottom = num @ basis, den @ basis
    return top / bottom[..., :1], bottom / bottom[..., :1]


def filter_step(b: np.ndarray, a: np.ndarray, state: np.ndarray, u: np.ndarray) -> np.ndarray:
    """One sample of the drive's filters as difference equations (:func:`drive_z_batch`'s
    ``b``, ``a`` of shape (n, k + 1)), in the transposed direct form: the output for the input
    ``u`` (n,), with ``state`` (n, k) advanced in place. The simulator and the closed-loop
    sizing both run the filters so."""
    y = b[:, 0] * u + state[:, 0]
    k = state.shape[1]
    for j in range(k - 1):
        state[:, j] = b[:, j + 1] * u - a[:, j + 1] * y + state[:, j + 1]
    state[:, k - 1] = b[:, k] * u - a[:, k] * y
    return y

