"""The discrete controller of Eq. 8 and the loop transfer functions of Eqs. 10, 11 and 28b.

Controller (Fig. 4), at the sampling period T_s:

* position P: G_pc = K_p [1/s];
* velocity: G_vc(z) = K_v (1 + (T_s/tau_vi) K_i z / (z - p)) [V s/m], with p = exp(-T_s/tau_vi)
  as printed (``lag``) or p = 1 (``pi``, a true PI);
* velocity feed-forward F(z) = K_f (z - 1)/(T_s z); velocity estimate D(z) = (z - 1)/(T_s z);
* a computation delay of n samples multiplies the plant by z^-n.

With P_pos, P_vel the ZOH plants of the position- and velocity-feedback sensors:

* L = G_vc (K_p P_pos + D P_vel), the loop broken at the plant input;
* G_c = G_vc P_t (K_p + F) / (1 + L) (Eq. 11), table position per command;
* G_sat = G_c / P_t (Eq. 28b), the controller output V_s per metre of command;
* G_o = G_vc P_pos (K_p + F) / (1 + G_vc (D P_vel - F P_pos)) (Eq. 10), the unity-feedback
  equivalent G_c' / (1 - G_c') of the closed loop on the fed-back position.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import DesignError
from .drive import drive_polynomials, drive_response
from .plant import C_MOTOR, C_TABLE, DiscretePlant, plant_response

__all__ = [
    "DiscreteController",
    "LoopPieces",
    "StepGains",
    "closed_loop_matrix",
    "control_step",
    "controller_from_values",
    "loop_pieces",
    "loop_responses",
    "responses_of",
]


@dataclass(frozen=True)
class DiscreteController:
    """The controller of Eq. 8 as arrays of one batch shape (``delay`` is one whole number).

    Gains in SI: K_p [1/s], K_v [V s/m], K_i [-], tau_vi [s], K_f [-], T_s [s]; ``pi`` selects
    the true PI (p = 1) over the printed lag; the two flags pick the motor encoder over the
    linear scale for position and velocity feedback.
    """

    sampling_period: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    ki: np.ndarray
    tau_vi: np.ndarray
    kf: np.ndarray
    pi: np.ndarray
    position_from_motor: np.ndarray
    velocity_from_motor: np.ndarray
    delay: int = 0
    #: the drive's torque-command filters H_d(w) = num / den, ascending in w = (z - 1)/(z + 1),
    #: the batch shape plus one axis (:func:`feeddrive.model.drive.drive_polynomials`); None:
    #: no filter
    drive_num: np.ndarray | None = None
    drive_den: np.ndarray | None = None

    _ARRAYS = ("sampling_period", "kp", "kv", "ki", "tau_vi", "kf", "pi",
               "position_from_motor", "velocity_from_motor")

    def _filters(self, how) -> dict:
        if self.drive_num is None:
            return {}
        return {"drive_num": how(self.drive_num), "drive_den": how(self.drive_den)}

    @property
    def pole(self) -> np.ndarray:
        """p of Eq. 8a: exp(-T/tau) (lag) or 1 (pi)."""
        return np.where(self.pi, 1.0, np.exp(-self.sampling_period / self.tau_vi))

    @property
    def one_minus_pole(self) -> np.ndarray:
        return np.where(self.pi, 0.0, -np.expm1(-self.sampling_period / self.tau_vi))

    def broadcast_to(self, shape: tuple[int, ...]) -> DiscreteController:
        arrays = {k: np.broadcast_to(getattr(self, k), shape) for k in self._ARRAYS}
        filters = self._filters(lambda v: np.broadcast_to(v, shape + v.shape[-1:]))
        return DiscreteController(**arrays, delay=self.delay, **filters)

    def take(self, index) -> DiscreteController:
        return DiscreteController(**{k: getattr(self, k)[index] for k in self._ARRAYS},
                                  delay=self.delay, **self._filters(lambda v: v[index]))


def controller_from_values(p) -> DiscreteController:
    """The discrete controller of Eq. 8 of a batch.

    Parameters
    ----------
    p : mapping of str to ndarray
        A batch's values (dotted key -> array); reads the ``controller.*`` keys.

    Returns
    -------
    DiscreteController
        K_p [1/s], K_v [V s/m], K_i, tau_vi [s], K_f, T_s [s], the integrator form, the
        feedback sensors and the computation delay, on the batch's shape.
    """
    return DiscreteController(
        sampling_period=np.asarray(p["controller.sampling_period"], dtype=float),
        kp=np.asarray(p["controller.kp"], dtype=float),
        kv=np.asarray(p["controller.kv"], dtype=float),
        ki=np.asarray(p["controller.ki"], dtype=float),
        tau_vi=np.asarray(p["controller.tau_vi"], dtype=float),
        kf=np.asarray(p["controller.kf"], dtype=float),
        pi=np.asarray(p["controller.integrator"] == "pi"),
        position_from_motor=np.asarray(p["controller.position_feedback"] == "motor"),
        velocity_from_motor=np.asarray(p["controller.velocity_feedback"] == "motor"),
        delay=int(p["controller.computation_delay"]),
        **dict(zip(("drive_num", "drive_den"), drive_polynomials(p) or (None, None),
                   strict=True)),
    )


class StepGains(NamedTuple):
    """The per-sample gains of the control law, float arrays of the batch shape."""

    kp: np.ndarray      # K_p [1/s]
    kf_t: np.ndarray    # K_f / T_s [1/s]
    inv_t: np.ndarray   # 1 / T_s [1/s]
    gain_e: np.ndarray  # K_v (1 + g K_i), g = T_s / tau_vi [V s/m]
    gain_w: np.ndarray  # K_v g K_i p [V s/m]
    pole: np.ndarray    # p of Eq. 8a

    @classmethod
    def of(cls, ctrl: DiscreteController) -> StepGains:
        t = np.asarray(ctrl.sampling_period, dtype=float)
        g = t / ctrl.tau_vi
        p = np.asarray(ctrl.pole, dtype=float)
        return cls(kp=np.asarray(ctrl.kp, dtype=float), kf_t=ctrl.kf / t, inv_t=1.0 / t,
                   gain_e=ctrl.kv * (1 + g * ctrl.ki), gain_w=ctrl.kv * g * ctrl.ki * p, pole=p)


def control_step(gains: StepGains, w, q, previous_command, command, y_pos, y_vel):
    """One sample of Eq. 8: the controller output V_s and the next controller state.

    The velocity error is e = K_p (x_c - y_pos) + K_f (x_c - x_c,prev)/T - (y_vel - q)/T with
    q the previous velocity-sensor position; u = K_v (1 + g K_i) e + K_v g K_i p w, and the lag
    (or PI) state advances as w <- p w + e. :func:`closed_loop_matrix` is the same law in
    matrix form.

    Parameters
    ----------
    gains : StepGains
        The per-sample gains (``StepGains.of(controller)``).
    w : ndarray
        The lag (or PI) state.
    q : ndarray
        The previous velocity-sensor position [m].
    previous_command, command : ndarray
        The position command of the last and of this sample [m].
    y_pos, y_vel : ndarray
        The positions the position and velocity sensors read [m].

    Returns
    -------
    tuple of ndarray
        ``(u, w, q, command)``: V_s [V], and the state for the next sample.
    """
    e = (gains.kp * (command - y_pos) + gains.kf_t * (command - previous_command)
         - (y_vel - q) * gains.inv_t)
    u = gains.gain_e * e + gains.gain_w * w
    return u, gains.pole * w + e, y_vel, command


class LoopPieces(NamedTuple):
    """The factors every loop response is made of, at z = exp(j theta): the plants seen by
    the position and velocity sensors (delay included), the velocity controller G_vc, the
    differentiator (z - 1)/(T z) and the feed-forward K_f (z - 1)/(T z), and P_t."""

    p_t: np.ndarray
    p_pos: np.ndarray
    p_vel: np.ndarray
    gvc: np.ndarray
    deriv: np.ndarray
    ff: np.ndarray
    kp: np.ndarray


def loop_pieces(plant: DiscretePlant, ctrl: DiscreteController, theta: np.ndarray) -> LoopPieces:
    """The factors of :func:`loop_responses` (``theta`` as there)."""
    zm1 = np.expm1(1j * theta)
    p_t, p_m = plant_response(plant, theta, zm1)
    z = zm1 + 1.0
    t = ctrl.sampling_period[..., None]
    g = t / ctrl.tau_vi[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):  # a true PI's pole at theta = 0
        gvc = ctrl.kv[..., None] * (1.0 + g * ctrl.ki[..., None] * z
                                    / (zm1 + ctrl.one_minus_pole[..., None]))
    if ctrl.drive_num is not None:  # the drive's filters act on the controller's output
        gvc = gvc * drive_response(ctrl.drive_num, ctrl.drive_den, zm1)
    deriv = zm1 / (t * z)
    ff = ctrl.kf[..., None] * deriv
    if ctrl.delay:
        delay = np.exp(-1j * ctrl.delay * theta)
        p_t, p_m = p_t * delay, p_m * delay
    p_pos = _select(ctrl.position_from_motor, p_m, p_t)
    p_vel = _select(ctrl.velocity_from_motor, p_m, p_t)
    return LoopPieces(p_t, p_pos, p_vel, gvc, deriv, ff, ctrl.kp[..., None])


def loop_responses(plant: DiscretePlant, ctrl: DiscreteController, theta: np.ndarray,
                   which: tuple[str, ...] = ("L", "Gc", "Gsat", "Go")) -> dict[str, np.ndarray]:
    """The loop's frequency responses at z = exp(j theta) (Eqs. 10, 11, 28b).

    Parameters
    ----------
    plant : DiscretePlant
        The ZOH plant of a batch.
    ctrl : DiscreteController
        Its controller, of one batch shape with ``plant``.
    theta : ndarray
        theta = omega T_s [rad/sample]: that shape plus a frequency axis.
    which : tuple of str
        The responses to compute, of ``"L"`` (the loop at the plant input), ``"Gc"`` (x_t per
        reference), ``"Gsat"`` (V_s per reference [V/m]), ``"Go"`` (the paper's open loop) and
        ``"Go_den"`` (its denominator).

    Returns
    -------
    dict of str to ndarray
        Each asked-for response, complex, of ``theta``'s shape.
    """
    return responses_of(loop_pieces(plant, ctrl, theta), which)


def responses_of(p: LoopPieces, which: tuple[str, ...] = ("L", "Gc", "Gsat", "Go")
                 ) -> dict[str, np.ndarray]:
    """The loop responses made of the pieces: L, G_sat, G_c, G_o and, asked for, G_o's
    denominator ``Go_den`` and the forward path ``forward`` = G_vc (K_p + F). At theta = 0
    (a bound's end), where the pieces are infinite, a response is what the arithmetic of
    infinities gives (inf or NaN), without a warning: the searches read no value there."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _responses(p, which)


def _responses(p: LoopPieces, which: tuple[str, ...]) -> dict[str, np.ndarray]:
    loop = p.gvc * (p.kp * p.p_pos + p.deriv * p.p_vel)
    forward = p.gvc * (p.kp + p.ff)
    out: dict[str, np.ndarray] = {"forward": forward} if "forward" in which else {}
    if "L" in which:
        out["L"] = loop
    if "Gsat" in which or "Gc" in which:
        gsat = forward / (1.0 + loop)
        out["Gsat"] = gsat
        out["Gc"] = gsat * p.p_t
    if "Go" in which or "Go_den" in which:
        den = 1.0 + p.gvc * (p.deriv * p.p_vel - p.ff * p.p_pos)
        out["Go"] = forward * p.p_pos / den
        out["Go_den"] = den
    return out


def _select(from_motor: np.ndarray, p_m: np.ndarray, p_t: np.ndarray) -> np.ndarray:
    """The sensor's plant: P_m where ``from_motor``, else P_t (no copy when the batch agrees)."""
    if from_motor.all():
        return p_m
    if not from_motor.any():
        return p_t
    return np.where(from_motor[..., None], p_m, p_t)


def closed_loop_matrix(plant: DiscretePlant, ctrl: DiscreteController,
                       paper_open_loop: bool = False, reference: bool = False):
    """State matrix of the closed loop 1 + L = 0 (Eq. 12), shape (..., 6 + delay, 6 + delay).

    States: plant [x_t, delta, v_m, v_t], the delayed outputs u(k-1) ... u(k-n), the previous
    fed-back velocity-sensor position q = y_vel(k-1), and the integrator/lag state w with
    w(k+1) = p w(k) + e(k). The velocity error is e = -K_p y_pos - (y_vel - q)/T and the
    controller output u = K_v (1 + g K_i) e + K_v g K_i p w, g = T/tau_vi.

    Parameters
    ----------
    plant : DiscretePlant
        The ZOH plant of a batch.
    ctrl : DiscreteController
        Its controller (one batch shape with ``plant``).
    paper_open_loop : bool
        Instead the loop whose poles are those of the paper's G_o,
        1 + G_vc D (P_vel - K_f P_pos) = 0: the same structure with K_p = 0 and the velocity
        sensor row c_vel - K_f c_pos.
    reference : bool
        Return the loop driven by a reference: the state r(k-1) appended, the reference
        entering the velocity error as K_p r + K_f (r(k) - r(k-1))/T.

    Returns
    -------
    ndarray or tuple
        A; with ``reference``, ``(A, B, C_u, D_u)`` with the controller output
        u = C_u x + D_u r. Then G_sat = u/r, G_c = x_t/r and, with ``paper_open_loop``,
        G_o = y_pos/r (the input gain keeps the true K_p).
    """
    if ctrl.drive_num is not None or plant.ad.shape[-1] != 4:
        raise DesignError("drive", "the loop's matrix form does not hold the drive's filters "
                          "or current loop; its stability is found from the characteristic "
                          "polynomial (docs/robust.md)")
    shape = np.broadcast_shapes(plant.shape, ctrl.kp.shape)
    ad = np.broadcast_to(plant.ad, shape + (4, 4))
    bd = np.broadcast_to(plant.bd, shape + (4,))
    c = {k: np.broadcast_to(getattr(ctrl, k), shape) for k in DiscreteController._ARRAYS}
    t = c["sampling_period"]
    g = t / c["tau_vi"]
    p = np.broadcast_to(ctrl.pole, shape)
    gain_e = c["kv"] * (1.0 + g * c["ki"])
    gain_w = c["kv"] * g * c["ki"] * p
    c_pos = np.where(c["position_from_motor"][..., None], C_MOTOR, C_TABLE)
    c_vel = np.where(c["velocity_from_motor"][..., None], C_MOTOR, C_TABLE)
    kp = c["kp"]
    if paper_open_loop:
        c_vel = c_vel - c["kf"][..., None] * c_pos
        kp = np.zeros(shape)
    e_x = -kp[..., None] * c_pos - c_vel / t[..., None]  # e = e_x . x + q / T
    n = ctrl.delay
    size = 6 + n
    iq, iw = 4 + n, 5 + n
    m = np.zeros(shape + (size, size))
    m[..., :4, :4] = ad
    u_row = np.zeros(shape + (size,))
    u_row[..., :4] = gain_e[..., None] * e_x
    u_row[..., iq] = gain_e / t
    u_row[..., iw] = gain_w
    if n == 0:
        m[..., :4, :] += bd[..., :, None] * u_row[..., None, :]
    else:
        m[..., :4, 4 + n - 1] += bd
        m[..., 4, :] = u_row
        for i in range(1, n):
            m[..., 4 + i, 4 + i - 1] = 1.0
    m[..., iq, :4] = c_vel
    m[..., iw, :4] = e_x
    m[..., iw, iq] = 1.0 / t
    m[..., iw, iw] += p
    if reference:
        return _with_reference(m, u_row, bd, gain_e, c, n, iw)
    return m


def _with_reference(m, u_row, bd, gain_e, c, n: int, iw: int):
    """The loop driven by a reference r that enters the velocity error as K_p r + K_f (r -
    r_prev)/T (the state r_prev appended): (A, B, C_u, D_u), u the controller's output."""
    t = c["sampling_period"]
    e_r = c["kp"] + c["kf"] / t       # r(k) into e
    e_rp = -c["kf"] / t               # r(k-1) into e
    size = m.shape[-1]
    a = np.zeros(m.shape[:-2] + (size + 1, size + 1))
    a[..., :size, :size] = m
    b = np.zeros(m.shape[:-2] + (size + 1,))
    if n == 0:  # u enters the plant at once
        a[..., :4, size] += bd * (gain_e * e_rp)[..., None]
        b[..., :4] += bd * (gain_e * e_r)[..., None]
    else:  # u enters the first delayed output
        a[..., 4, size] += gain_e * e_rp
        b[..., 4] += gain_e * e_r
    a[..., iw, size] += e_rp
    b[..., iw] += e_r
    b[..., size] = 1.0
    c_u = np.concatenate([u_row, (gain_e * e_rp)[..., None]], axis=-1)
    return a, b, c_u, gain_e * e_r
