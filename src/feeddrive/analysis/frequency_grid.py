"""The per-design frequency grid of the crossing search (docs/model.md, "Numerics").

Every design gets its own grid in theta = omega T_s (rad/sample): a common logarithmic grid, a
cluster that closes on the Nyquist frequency, and sinh-spaced clusters around each lightly
damped feature -- the plant resonance, the motor-side anti-resonance, the sharpest closed-loop
poles and the sharpest poles of G_o. Each cluster's spacing at its centre is a fraction of the
feature's half-width -ln|lambda|, so a crossing pair on the flank of a resonance is not stepped
over.
"""

from __future__ import annotations

import numpy as np

from ..model.plant import DiscretePlant

__all__ = ["BASE_GRID", "NYQUIST_GRID", "THETA_MIN", "frequency_grid", "sharpest_poles"]

THETA_MIN = 1e-6
BASE_GRID = np.geomspace(THETA_MIN, np.pi, 128)[:-1]
NYQUIST_GRID = np.pi - np.pi * np.geomspace(1e-7, 0.3, 24)[::-1]
_CLUSTER_U = np.linspace(-1.0, 1.0, 25)
_N_CL_CLUSTERS = 3
_N_GO_CLUSTERS = 2


def _cluster(center: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """sinh-spaced points around ``center`` (n,) -> (n, 25), dense within the half-width."""
    hw = np.maximum(np.nan_to_num(half_width, nan=1.0), 1e-15)
    c = np.nan_to_num(center, nan=1.0)
    span = np.arcsinh(np.clip(c / hw, 1.0, 1e12))
    return c[:, None] + hw[:, None] * np.sinh(span[:, None] * _CLUSTER_U)


def _pole_feature(lam: np.ndarray):
    """Angle and half-width (-ln|lambda|) of discrete poles, for clustering."""
    return np.abs(np.angle(lam)), -np.log(np.maximum(np.abs(lam), 1e-300))


def sharpest_poles(poles: np.ndarray, count: int) -> list[np.ndarray]:
    """Clusters around the ``count`` most lightly damped upper-half-plane poles of each design.

    Ties (the ``inf`` keys of real and lower-half-plane poles, when a design has fewer than
    ``count`` upper-half poles) go to the smaller angle, then the smaller half-width: the
    pick depends on the poles alone, not on the order an eigensolver lists them in, so it is
    the same on every CPU and in the compiled kernel (:mod:`._kernel`)."""
    ang, hw = _pole_feature(poles)
    sharp = np.where(poles.imag > 0, hw / np.maximum(ang, 1e-300), np.inf)
    pick = np.lexsort((hw, ang, sharp), axis=-1)[:, :count]
    return [_cluster(np.take_along_axis(ang, pick[:, j:j + 1], -1)[:, 0],
                     np.take_along_axis(hw, pick[:, j:j + 1], -1)[:, 0]) for j in range(count)]


def frequency_grid(plant: DiscretePlant, cl_poles: np.ndarray,
                   go_poles: np.ndarray) -> np.ndarray:
    """Per-design sorted grid theta (n, F) in (0, pi] for a 1-D batch.

    ``cl_poles`` are the closed-loop poles (features of G_c, G_sat, 1 + L); ``go_poles`` the
    poles of the paper's G_o.
    """
    n = plant.shape[0]
    parts = [np.broadcast_to(BASE_GRID, (n, BASE_GRID.size)),
             np.broadcast_to(NYQUIST_GRID, (n, NYQUIST_GRID.size))]
    # plant resonance: the velocity-block pole with the largest |Im s|
    k = np.argmax(np.abs(plant.poles_s.imag), axis=-1)
    res = np.take_along_axis(plant.lam, k[:, None], axis=-1)[:, 0]
    parts.append(_cluster(*_pole_feature(res)))
    # motor-side anti-resonance (zeros of M s^2 + (B_t + c) s + K_eq)
    parts.append(_cluster(*_pole_feature(plant.antiresonance)))
    # the most lightly damped closed-loop poles and poles of G_o
    parts += sharpest_poles(cl_poles, _N_CL_CLUSTERS) + sharpest_poles(go_poles, _N_GO_CLUSTERS)
    theta = np.clip(np.concatenate(parts, axis=1), THETA_MIN, np.pi)
    theta.sort(axis=1)
    return theta
