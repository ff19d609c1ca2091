"""The plant: the two-mass model (Eq. 7), its zero-order-hold equivalent (Eq. 9) and its response.

States, physical SI units: ``[x_t, delta, v_m, v_t]`` with x_t the table position [m],
delta = R theta_m - x_t the spring deflection seen at the table [m], v_m = R dtheta_m/dt the motor
side linear velocity [m/s] and v_t the table velocity [m/s]. The input is the torque reference
V_s [V]. Outputs: table position x_t, motor-side position x_m = x_t + delta, table velocity v_t.

The position integrator is exact and separate: x_t' = v_t, and [delta, v_m, v_t] is the velocity
block whose transfer function V_s -> v_t is the paper's G_m(s). The ZOH equivalent is the matrix
exponential of the augmented system [[A, B], [0, 0]] T. It is evaluated through the batched
eigendecomposition of the 3x3 velocity block (the integrator in closed form, with the phi-functions
(e^x - 1)/x and (e^x - 1 - x)/x^2), and by ``scipy.linalg.expm`` for any design whose eigenvector
basis is ill-conditioned (repeated poles). The same modal factors give the frequency response
P(z) = C (zI - A_d)^-1 B_d as a short partial-fraction sum: nothing goes through expanded
transfer-function polynomials (docs/model.md, "Numerics").
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .mechanics import Mechanics, derive
from .twomass import TwoMass

__all__ = [
    "CHUNK",
    "C_MOTOR",
    "C_TABLE",
    "C_VELOCITY",
    "DiscretePlant",
    "build_plant",
    "direct_response",
    "discretize",
    "plant_response",
    "zoh_expm",
]

#: output rows of the continuous and discrete state space
C_TABLE = np.array([1.0, 0.0, 0.0, 0.0])
C_MOTOR = np.array([1.0, 1.0, 0.0, 0.0])
C_VELOCITY = np.array([0.0, 0.0, 0.0, 1.0])

_ILL_CONDITIONED = 1e7
#: designs per thread in a large discretisation
CHUNK = 8192
_EMPTY = np.empty(0)


def _phi1(x):
    small = np.abs(x) < 1e-8
    xs = np.where(small, 1.0, x)
    return np.where(small, 1.0 + x / 2.0, np.expm1(xs) / xs)


def _phi2(x):
    small = np.abs(x) < 1e-2
    xs = np.where(small, 1.0, x)
    series = 0.5 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x * (1 / 720 + x / 5040))))
    return np.where(small, series, (np.expm1(xs) - xs) / xs**2)


@dataclass(frozen=True)
class DiscretePlant:
    """ZOH plant (Eq. 9) in modal form, batch shape ``shape``.

    P_t(z) = (b_x + sum_k rho_k / (z - lam_k)) / (z - 1)
    P_m(z) = P_t(z) + sum_k sigma_k / (z - lam_k)
    with lam_k = exp(s_k T) the discrete poles of the velocity block (3 per design), and
    ``gap = 1 - lam`` computed as -expm1(s T) so that z - lam keeps its digits near z = 1.
    ``ad``, ``bd`` are the ZOH matrices in the physical states. ``modal`` is False where the
    eigenvector basis is ill-conditioned; those designs are evaluated from ``ad``, ``bd``.
    """

    sampling_period: np.ndarray
    poles_s: np.ndarray
    lam: np.ndarray
    gap: np.ndarray
    bx: np.ndarray
    rho: np.ndarray
    sigma: np.ndarray
    ad: np.ndarray
    bd: np.ndarray
    modal: np.ndarray
    antiresonance: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        return self.modal.shape

    def take(self, index, response_only: bool = False) -> DiscretePlant:
        """The designs at ``index`` (a tuple of index arrays or a flat index of a 1-D batch).

        ``response_only`` gathers just what :func:`plant_response` reads (the hot path of the
        root finders); the other fields are left empty.
        """
        if not response_only:
            return DiscretePlant(**{k: getattr(self, k)[index] for k in self.__dataclass_fields__})
        fields = dict.fromkeys(self.__dataclass_fields__, _EMPTY)
        needed = ("gap", "bx", "rho", "sigma", "modal")
        if not self.modal.all():
            needed += ("ad", "bd")
        fields.update({k: getattr(self, k)[index] for k in needed})
        return DiscretePlant(**fields)

    def broadcast_to(self, shape: tuple[int, ...]) -> DiscretePlant:
        out = {}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            extra = v.shape[len(self.shape):]
            out[k] = np.broadcast_to(v, shape + extra)
        return DiscretePlant(**out)


def build_plant(values, reference_diameter, threads: int = 1, stage=None
                ) -> tuple[Mechanics, DiscretePlant]:
    """The mechanics and the ZOH plant of a batch (Eqs. 3-9), each on the broadcast shape of its
    own inputs: a sweep over the controller gains discretises one plant.

    Parameters
    ----------
    values : mapping of str to ndarray
        A batch's values (dotted key -> array).
    reference_diameter : float or ndarray
        The diameter [m] K_nt and K_sb are given at (as for :func:`derive`).
    threads : int
        Threads for a large numpy discretisation (as for :func:`discretize`).
    stage : callable, optional
        A replacement for the numpy discretisation of a 1-D batch (as for :func:`discretize`).

    Returns
    -------
    tuple
        ``(Mechanics, DiscretePlant)``.
    """
    mech = derive(values, reference_diameter)
    return mech, discretize(mech.two_mass, values["controller.sampling_period"], threads, stage)


def _modes(a3: np.ndarray, shape: tuple[int, ...]):
    """Eigenvalues, eigenvectors (physical coordinates) and their inverse of the velocity
    blocks, and whether each basis is well conditioned (the inverse is 0 where it is not)."""
    # balance the deflection state (delta ~ um, velocities ~ m/s) before the eigensolver
    w_t = np.sqrt(np.maximum(a3[..., 2, 0], 1e-300))
    scale = np.stack([1.0 / w_t] + [np.ones(shape)] * (a3.shape[-1] - 1), axis=-1)
    a_bal = a3 / scale[..., :, None] * scale[..., None, :]
    s, vec_bal = np.linalg.eig(a_bal)
    vec = vec_bal * scale[..., :, None]  # eigenvectors in physical coordinates
    with np.errstate(all="ignore"):
        inv = np.linalg.inv(vec)
    modal = np.isfinite(inv).all(axis=(-1, -2)) & (
        np.abs(inv).max(axis=(-1, -2)) * np.abs(vec).max(axis=(-1, -2)) < _ILL_CONDITIONED)
    inv = np.where(modal[..., None, None], inv, 0.0)
    return s, vec, inv, modal


def discretize(two_mass: TwoMass, sampling_period, threads: int = 1, stage=None
               ) -> DiscretePlant:
    """ZOH-discretise the two-mass model (Eq. 9): the velocity block plus the position integrator.

    A batch of 2 ``CHUNK`` designs or more runs in chunks on ``threads`` threads (numpy's
    LAPACK calls release the GIL). See docs/model.md, "Plant".

    Parameters
    ----------
    two_mass : TwoMass
        The continuous model of a batch.
    sampling_period : float or ndarray
        T_s [s].
    threads : int
        Threads for a large batch.
    stage : callable, optional
        Replaces the numpy stage of a 1-D batch, ``(a3, b3, t) -> DiscretePlant`` (the
        compiled one, ``feeddrive.analysis._kernel.discretize_flat``, runs over the cores
        itself).

    Returns
    -------
    DiscretePlant
        The discrete plant in modal form (poles, residues, ZOH matrices) of the batch's shape.
    """
    a3, b3 = two_mass.velocity_block()
    t = np.asarray(sampling_period, dtype=float)
    shape = np.broadcast_shapes(a3.shape[:-2], t.shape)
    n = int(np.prod(shape))
    m = a3.shape[-1]  # 3 velocity states, 4 with a current loop
    flat = (np.broadcast_to(a3, shape + (m, m)).reshape(n, m, m),
            np.broadcast_to(b3, shape + (m,)).reshape(n, m), np.broadcast_to(t, shape).reshape(n))
    if m != 3:  # the compiled stage is the 3-state plant's
        stage = None
    if stage is None and threads > 1 and n >= 2 * CHUNK:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            parts = list(pool.map(lambda i: _discretize_flat(*(v[i:i + CHUNK] for v in flat)),
                                  range(0, n, CHUNK)))
        fields = {k: np.concatenate([getattr(part, k) for part in parts])
                  for k in DiscretePlant.__dataclass_fields__}
    else:
        fields = vars((stage or _discretize_flat)(*flat))
    return DiscretePlant(**{k: v.reshape(shape + v.shape[1:]) for k, v in fields.items()})


def _discretize_flat(a3: np.ndarray, b3: np.ndarray, t: np.ndarray) -> DiscretePlant:
    """:func:`discretize` of a 1-D batch: velocity blocks (n, m, m), inputs (n, m), T_s (n,)."""
    shape = t.shape
    s, vec, inv, modal = _modes(a3, shape)

    st = s * t[..., None]
    p1 = _phi1(st) * t[..., None]
    p2 = _phi2(st) * t[..., None] ** 2
    wb = np.einsum("...kj,...j->...k", inv, b3)  # modal input gains
    out_v = vec[..., 2, :]  # table-velocity row of V
    out_d = vec[..., 0, :]  # deflection row of V
    lam = np.exp(st)
    gap = -np.expm1(st)
    bx = np.einsum("...k,...k->...", out_v * p2, wb)
    rho = out_v * wb * p1**2
    sigma = out_d * wb * p1

    ad, bd = _physical_zoh(vec, inv, lam, p1, wb, bx, shape)
    for (index,) in np.argwhere(~modal):  # only the ill-conditioned designs
        ad[index], bd[index] = zoh_expm(a3[index], b3[index], float(t[index]))
    # motor-side anti-resonance: the zero of M s^2 + (B_t + c) s + K_eq in the upper half plane
    half = a3[..., 2, 2] / 2.0
    zero_s = half + 1j * np.sqrt((a3[..., 2, 0] - half**2).astype(complex))
    return DiscretePlant(sampling_period=t, poles_s=s, lam=lam, gap=gap, bx=bx, rho=rho,
                         sigma=sigma, ad=ad, bd=bd, modal=modal,
                         antiresonance=np.exp(zero_s * t))


def _physical_zoh(vec, inv, lam, p1, wb, bx, shape):
    """The ZOH matrices (A_d, B_d) in the physical states from the modal factors."""
    out_v = vec[..., 2, :]
    a3d = np.einsum("...ik,...k,...kj->...ij", vec, lam, inv).real
    b3d = np.einsum("...ik,...k->...i", vec, p1 * wb).real
    h = np.einsum("...k,...k,...kj->...j", out_v, p1, inv).real
    m = vec.shape[-1] + 1
    ad = np.zeros(shape + (m, m))
    ad[..., 0, 0] = 1.0
    ad[..., 0, 1:] = h
    ad[..., 1:, 1:] = a3d
    bd = np.zeros(shape + (m,))
    bd[..., 0] = bx.real
    bd[..., 1:] = b3d
    return ad, bd


def zoh_expm(a3: np.ndarray, b3: np.ndarray, sampling_period: float):
    """Reference ZOH of one design by ``scipy.linalg.expm`` of the augmented matrix (5 x 5,
    6 x 6 with a current loop)."""
    n = a3.shape[-1] + 1
    m = np.zeros((n + 1, n + 1))
    m[0, 3] = 1.0
    m[1:n, 1:n] = a3
    m[1:n, n] = b3
    e = scipy.linalg.expm(m * sampling_period)
    return e[:n, :n], e[:n, n]


def plant_response(plant: DiscretePlant, theta: np.ndarray, zm1: np.ndarray | None = None):
    """The plant's responses P_t (table) and P_m (motor side) at z = exp(j theta).

    Parameters
    ----------
    plant : DiscretePlant
        The ZOH plant of a batch.
    theta : ndarray
        theta = omega T_s [rad/sample], the plant's batch shape plus one frequency axis.
    zm1 : ndarray, optional
        z - 1 = expm1(j theta), when the caller has it already.

    Returns
    -------
    tuple of ndarray
        ``(P_t, P_m)``, complex, of ``theta``'s shape [m/V].
    """
    if zm1 is None:
        zm1 = np.expm1(1j * theta)
    # at theta = 0 (a bound's end) the integrator, and an undamped rigid-body pole at z = 1,
    # give inf: a value, not a fault
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (zm1[..., None] + plant.gap[..., None, :])
        p_t = (plant.bx[..., None] + np.einsum("...k,...fk->...f", plant.rho, inv)) / zm1
        p_m = p_t + np.einsum("...k,...fk->...f", plant.sigma, inv)
    if not plant.modal.all():
        bad = ~np.broadcast_to(plant.modal, theta.shape[:-1])
        n = plant.ad.shape[-1]
        ad = np.broadcast_to(plant.ad, bad.shape + (n, n))[bad]
        bd = np.broadcast_to(plant.bd, bad.shape + (n,))[bad]
        pt, pm = direct_response(ad, bd, theta[bad])
        p_t[bad], p_m[bad] = pt, pm
    return p_t, p_m


def direct_response(ad: np.ndarray, bd: np.ndarray, theta: np.ndarray):
    """P_t, P_m by solving (zI - A_d) x = B_d at every frequency; for ill-conditioned designs."""
    z = np.exp(1j * theta)
    m = z[..., None, None] * np.eye(ad.shape[-1]) - ad[..., None, :, :]
    x = np.linalg.solve(m, np.broadcast_to(bd[..., None, :, None], m.shape[:-1] + (1,)))[..., 0]
    return x[..., 0], x[..., 0] + x[..., 1]  # x_t and x_m = x_t + delta
