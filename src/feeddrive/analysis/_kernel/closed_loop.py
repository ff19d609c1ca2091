"""The closed loop of one design as a matrix, and what follows from it alone: the design's
parameters as a tuple, the closed-loop matrix of 1 + L = 0 and of the paper's G_o loop (Eq.
12), their eigenvalues (stability, the pole radius), the bandwidth's conversion and the circle's
linear predictions (Eqs. 15-18, 28a); the G_o poles' and the circle's drivers. Every search
(:mod:`.grid_search`, :mod:`.certified_search`, :mod:`.polynomial_search`) starts from these.

Part of the compiled kernel (:mod:`feeddrive.analysis._kernel`; docs/model.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import compiled
from ._layout import (
    N_OUT,
    O_CERTIFIED,
    O_CIRCLE,
    P_FEED,
    P_GKI,
    P_KF,
    P_KP,
    P_KV,
    P_POS,
    P_RADIUS,
    P_T,
    P_VEL,
    Z_AD,
    Z_BD,
    Z_POLE,
)
from .eigen import eigvals
from .responses import responses

#: every name of the module: the kernel package is private, its modules import each other's
__all__ = ["bandwidth_and_circle", "circle", "circle_of", "circles_all", "circles_each",
           "go_eigvals", "go_poles", "go_poles_all", "go_poles_each", "loop_matrix", "params",
           "stability"]

_prange = range  # numba.prange once compiled (_compiled.build)


@compiled
def params(q):
    """A design's row of the table as a tuple (passed by value)."""
    return (q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8], q[9], q[10], q[11], q[12],
            q[13], q[14], q[15], q[16], q[17], q[18], q[19], q[20], q[21], q[22], q[23], q[24],
            q[25], q[26], q[27], q[28], q[29], q[30], q[31], q[32], q[33], q[34], q[35], q[36],
            q[37], q[38], q[39], q[40])


@compiled
def loop_matrix(zoh, p, delay, paper_open_loop):
    """controller.closed_loop_matrix of one design: the state matrix of 1 + L = 0 (Eq. 12), or
    with ``paper_open_loop`` of the loop whose poles are the paper's G_o (K_p = 0, the
    velocity sensor's row c_vel - K_f c_pos), (6 + delay) square. ``zoh`` is the design's row
    of the ZOH plant (_Z_ columns), ``p`` its parameters."""
    t, kv, gki, pos, vel = p[P_T], p[P_KV], p[P_GKI], p[P_POS], p[P_VEL]
    kp = 0.0 if paper_open_loop else p[P_KP]
    c_pos = (1.0, pos, 0.0, 0.0)  # C_MOTOR where the position is read at the motor, C_TABLE
    c_vel = (1.0, vel, 0.0, 0.0)
    if paper_open_loop:
        kf = p[P_KF]
        c_vel = (c_vel[0] - kf * c_pos[0], c_vel[1] - kf * c_pos[1], 0.0, 0.0)
    e_x = (-kp * c_pos[0] - c_vel[0] / t, -kp * c_pos[1] - c_vel[1] / t, 0.0, 0.0)
    gain_e = kv * (1.0 + gki)  # the velocity error e = e_x . x + q / T
    size = 6 + delay
    iq, iw = 4 + delay, 5 + delay
    u_row = np.zeros(size)  # the controller's output u = u_row . state
    for j in range(4):
        u_row[j] = gain_e * e_x[j]
    u_row[iq], u_row[iw] = gain_e / t, kv * gki * zoh[Z_POLE]
    m = np.zeros((size, size))
    for i in range(4):
        for j in range(4):
            m[i, j] = zoh[Z_AD + 4 * i + j]
    if delay == 0:
        for i in range(4):
            for j in range(size):
                m[i, j] += zoh[Z_BD + i] * u_row[j]
    else:
        for i in range(4):
            m[i, 3 + delay] += zoh[Z_BD + i]
        for j in range(size):
            m[4, j] = u_row[j]
        for i in range(1, delay):
            m[4 + i, 3 + i] = 1.0
    for j in range(4):
        m[iq, j], m[iw, j] = c_vel[j], e_x[j]
    m[iw, iq] = 1.0 / t
    m[iw, iw] += zoh[Z_POLE]
    return m


@compiled
def go_poles(zoh, p, delay):
    """The poles of one design's G_o loop (the paper's G_o), its z = 1 deflated."""
    return go_eigvals(loop_matrix(zoh, p, delay, True), 4 + delay, 1.0 - p[P_KF])


@compiled(parallel=True)
def go_poles_all(zoh, q, delay, out):
    """Every design's G_o poles into the rows of out, over the cores."""
    for i in _prange(q.shape[0]):
        out[i] = go_poles(zoh[i], params(q[i]), delay)


@compiled
def go_poles_each(zoh, q, delay, out):
    """Every design's G_o poles into the rows of out, on this thread."""
    for i in range(q.shape[0]):
        out[i] = go_poles(zoh[i], params(q[i]), delay)


@compiled
def go_eigvals(m, iq, q):
    """The eigenvalues of the G_o loop's matrix ``m`` (:func:`loop_matrix`): z = 1, exactly,
    and those of the rest. The loop with K_p = 0 does not close on position, so the table
    standing still anywhere is a mode: x = (1, 0, 0, 0) with the sensor's last reading q =
    c_vel . x = 1 - K_f in its state ``iq`` and nothing else (the velocity error and so the
    controller's output are 0). A rotation in the plane of states 0 and iq turns that
    eigenvector into the first axis; the rest's eigenvalues are those of the rotated matrix
    without its first row and column, one size smaller (the QR iteration's time goes as its
    cube). ``m`` is overwritten."""
    n = m.shape[0]
    r = math.hypot(1.0, q)
    c, s = 1.0 / r, q / r
    for i in range(n):  # m Q: Q's first column the eigenvector (c, .., s, ..)
        m0, mq = m[i, 0], m[i, iq]
        m[i, 0], m[i, iq] = c * m0 + s * mq, c * mq - s * m0
    rest = np.empty((n - 1, n - 1))  # rows and columns 1.. of Q^T m Q
    for j in range(1, n):
        for i in range(1, n):
            rest[i - 1, j - 1] = (c * m[iq, j] - s * m[0, j]) if i == iq else m[i, j]
    poles = np.empty(n, np.complex128)
    poles[0] = 1.0
    poles[1:] = eigvals(rest)
    return poles


@compiled
def stability(cl, out):
    """Eq. 12: the closed-loop poles; every output NaN but the pole radius and ``stable``."""
    for k in range(out.size):
        out[k] = np.nan
    poles = eigvals(cl)
    rad = 0.0
    for k in range(poles.size):  # the largest modulus, NaN if one is NaN (as numpy's max)
        v = abs(poles[k])
        if math.isnan(v) or v > rad:
            rad = v
    out[N_OUT - 2] = rad
    out[N_OUT - 1] = 1.0 if rad < 1.0 else 0.0
    # an unstable design's verdict is exact (no search); a stable one's margins are certified
    # only by the certified search (:func:`design_certified`)
    out[O_CERTIFIED] = 1.0 - out[N_OUT - 1]
    return poles


@compiled
def bandwidth_and_circle(p, delay, bw, out):
    """The bandwidth from its crossing ``bw`` (rad/sample; Eqs. 15-16) and the circle's
    linear predictions (Eqs. 17-18, 28a)."""
    t = p[P_T]
    out[14], out[15] = bw / t, 2.0 / t * math.tan(bw / 2.0)
    circle(p, delay, out, O_CIRCLE)


@compiled
def circle(p, delay, out, o):
    """The circle's linear predictions (Eqs. 17-18, 28a) into out[o:o + 3]: the contour error
    ratio, the radius error and the command amplitude, from G_c and G_sat at the circle's
    frequency (left as they are past the Nyquist frequency)."""
    theta_i = p[P_FEED] / p[P_RADIUS] * p[P_T]
    if theta_i <= math.pi:
        _, gc, gsat, _ = responses(p, delay, theta_i)
        gain = abs(gc)
        out[o], out[o + 1] = 1.0 - gain, (gain - 1.0) * p[P_RADIUS]
        out[o + 2] = abs(gsat) * p[P_RADIUS]


@compiled
def circle_of(q, delay, stable, out):
    """One design's circle predictions (its table row ``q``) into out[:3], NaN where it is not
    ``stable``."""
    out[0] = out[1] = out[2] = np.nan
    if stable:
        circle(params(q), delay, out, 0)


@compiled(parallel=True)
def circles_all(q, delay, stable, out):
    """The circle's predictions of every design into the rows of out, over the cores."""
    for i in _prange(q.shape[0]):
        circle_of(q[i], delay, stable[i], out[i])


@compiled
def circles_each(q, delay, stable, out):
    """:func:`circles_all` on this thread."""
    for i in range(q.shape[0]):
        circle_of(q[i], delay, stable[i], out[i])
