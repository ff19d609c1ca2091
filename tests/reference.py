"""Independent reference computations for one design, built on python-control.

The plant is discretised by ``control.sample_system`` and evaluated by a dense linear solve at
every frequency; crossings are found on a dense grid and refined by ``scipy.optimize.brentq``;
closed-loop poles come from python-control's own interconnection. None of this shares code with
feeddrive's modal plant, cluster grid or vectorised root finder.
"""

from __future__ import annotations

import control as ct
import numpy as np
from scipy.optimize import brentq, minimize_scalar

from feeddrive.model.mechanics import two_mass_of
from feeddrive.model.plant import C_MOTOR, C_TABLE

DENSE = np.unique(np.concatenate([np.geomspace(1e-6, np.pi, 150_000),
                                  np.pi - np.geomspace(1e-9, 1.0, 2000)]))


def _roots(fun, theta):
    v = fun(theta)
    idx = np.nonzero(v[:-1] * v[1:] < 0)[0]
    return np.array([brentq(lambda x: fun(np.array([x]))[0], theta[i], theta[i + 1],
                            xtol=1e-15, rtol=1e-15) for i in idx])


def dense_margins(get, t):
    """Worst margins of the response ``get(theta)`` by sign changes on the dense grid, each
    refined by brentq: phase margin and its crossover, gain margin and its phase crossover,
    the reduction margin, and the lowest gain crossover."""
    th = DENSE
    g_roots = _roots(lambda x: np.log(np.abs(get(x))), th)
    pm, wg = np.inf, np.nan
    for r in g_roots:
        m = 180 - np.degrees(abs(np.angle(get(np.array([r]))[0])))
        if m < pm:
            pm, wg = m, r / t
    h = get(th)
    cand = list(_roots(lambda x: get(x).imag / np.abs(get(x)), th[:-1]))
    if h.real[-1] < 0:
        cand.append(np.pi)
    gm, wp, red = np.inf, np.nan, np.inf
    for r in cand:
        v = get(np.array([r]))[0]
        if v.real >= 0:
            continue
        mag = abs(v)
        if mag < 1 and -20 * np.log10(mag) < gm:
            gm, wp = -20 * np.log10(mag), r / t
        if mag > 1:
            red = min(red, 20 * np.log10(mag))
    w0 = g_roots.min() / t if g_roots.size else np.nan  # the lowest gain crossover
    return {"pm": pm, "wg": wg, "gm": gm, "wp": wp, "red": red, "w0": w0}


#: how many of the dense grid's local minima are refined, the least first
LOCAL_MINIMA = 64


def _refined(fun, lo, hi):
    """fun's least value in [lo, hi] by bounded Brent: (value, theta). Bounded Brent stops
    within sqrt(eps) |x| of the minimum whatever xatol says (scipy's tol1), some 1e-8 of
    theta: too coarse for a sharp minimum (a modulus margin of 3.5e-4 read 8e-9 high). It
    searches the offset u in the bracket instead, x = lo + u (hi - lo), where that stop is
    sqrt(eps) of the bracket's width."""
    res = minimize_scalar(lambda u: fun(np.array([lo + u * (hi - lo)]))[0], bounds=(0.0, 1.0),
                          method="bounded", options={"xatol": 1e-14})
    return res.fun, lo + res.x * (hi - lo)


def dense_minimum(fun):
    """min over the dense grid of fun(theta), each of its LOCAL_MINIMA least local minima
    refined by bounded Brent in its bracket: (value, theta). Every local minimum, not only
    the grid's least: a resonance's sharp dip can fall between two points of the grid and
    read higher there than a broad minimum elsewhere (a modulus margin of 0.01165 read
    0.03076 from the grid's least point alone)."""
    th = DENSE
    v = fun(th)
    inner = np.nonzero((v[1:-1] <= v[:-2]) & (v[1:-1] <= v[2:]))[0] + 1
    picks = np.unique(np.concatenate([[int(np.argmin(v))],
                                      inner[np.argsort(v[inner])[:LOCAL_MINIMA]]]))
    best, at = float(v.min()), float(th[int(np.argmin(v))])
    for i in picks:
        value, x = _refined(fun, th[max(i - 1, 0)], th[min(i + 1, th.size - 1)])
        if value < best:
            best, at = value, x
    return best, at


class Reference:
    """One design's loop, assembled independently from the design's physical parameters."""

    def __init__(self, design):
        a, bb = two_mass_of(design).state_space()
        c = design.controller
        self.c = c
        self.t = c.sampling_period
        self.continuous = ct.ss(a, bb[:, None], np.vstack([C_TABLE, C_MOTOR]), np.zeros((2, 1)))
        self.discrete = ct.sample_system(self.continuous, self.t, "zoh")
        self.c_pos = C_MOTOR if c.position_feedback == "motor" else C_TABLE
        self.c_vel = C_MOTOR if c.velocity_feedback == "motor" else C_TABLE
        self.p = 1.0 if c.integrator == "pi" else np.exp(-self.t / c.tau_vi)

    # --- frequency responses by dense solve -------------------------------------------------
    def plant(self, theta):
        z = np.exp(1j * np.atleast_1d(theta))
        ad, bd = self.discrete.A, self.discrete.B[:, 0]
        m = z[:, None, None] * np.eye(4) - ad
        x = np.linalg.solve(m, np.broadcast_to(bd[:, None], m.shape[:-1] + (1,)))[..., 0]
        delay = z ** (-self.c.computation_delay)
        return (x @ C_TABLE) * delay, (x @ self.c_pos) * delay, (x @ self.c_vel) * delay

    def filter_at(self, z):
        """What multiplies the velocity controller's output at ``z``: 1 here (no drive;
        tests/test_drive.py's reference puts its filters here)."""
        return np.ones_like(z)

    def responses(self, theta):
        c, t = self.c, self.t
        z = np.exp(1j * np.atleast_1d(theta))
        p_t, p_pos, p_vel = self.plant(theta)
        gvc = c.kv * (1 + t / c.tau_vi * c.ki * z / (z - self.p)) * self.filter_at(z)
        d = (z - 1) / (t * z)
        f = c.kf * d
        loop = gvc * (c.kp * p_pos + d * p_vel)
        gc = gvc * p_t * (c.kp + f) / (1 + loop)
        gsat = gvc * (c.kp + f) / (1 + loop)
        go = gvc * p_pos * (c.kp + f) / (1 + gvc * (d * p_vel - f * p_pos))
        return {"L": loop, "Gc": gc, "Gsat": gsat, "Go": go}

    # --- closed-loop poles by python-control interconnection --------------------------------
    def poles(self):
        c, t = self.c, self.t
        sensors = ct.ss(self.discrete.A, self.discrete.B, np.vstack([self.c_pos, self.c_vel]),
                        np.zeros((2, 1)), t)
        # [K_p, (z - 1)/(T z)] acting on [y_pos, y_vel]; its state is y_vel(k - 1)
        h = ct.ss([[0.0]], [[0.0, 1.0]], [[-1.0 / t]], [[c.kp, 1.0 / t]], t)
        gvc = ct.tf([c.kv * (1 + t / c.tau_vi * c.ki), -c.kv * self.p], [1.0, -self.p], t)
        chain = ct.series(sensors, h, ct.ss(gvc))
        if c.computation_delay:
            delay = ct.tf([1.0], [1.0] + [0.0] * c.computation_delay, t)
            chain = ct.series(ct.ss(delay), chain)
        return ct.poles(ct.feedback(chain, 1))

    # --- crossings ----------------------------------------------------------------------------
    def margins(self, name="L"):
        return dense_margins(lambda x: self.responses(x)[name], self.t)

    def extremum(self, fun):
        return dense_minimum(fun)[0]

    def bandwidth(self):
        th = DENSE
        f = lambda x: np.abs(self.responses(x)["Gc"]) ** 2 - 0.5  # noqa: E731
        v = f(th)
        below = np.nonzero(v < 0)[0]
        if below.size == 0 or below[0] == 0:
            return np.nan
        i = below[0]
        return brentq(lambda x: f(np.array([x]))[0], th[i - 1], th[i], xtol=1e-15) / self.t

    # --- the closed loop G_c as a python-control system, for time responses ------------------
    def closed_loop_system(self):
        """Command -> table position, assembled from python-control blocks."""
        c, t = self.c, self.t
        sensors = ct.ss(self.discrete.A, self.discrete.B, np.vstack([self.c_pos, self.c_vel]),
                        np.zeros((2, 1)), t)
        table = ct.ss(self.discrete.A, self.discrete.B, C_TABLE[None], np.zeros((1, 1)), t)
        gvc = ct.tf([c.kv * (1 + t / c.tau_vi * c.ki), -c.kv * self.p], [1.0, -self.p], t)
        h = ct.ss([[0.0]], [[0.0, 1.0]], [[-1.0 / t]], [[c.kp, 1.0 / t]], t)
        if c.computation_delay:
            delay = ct.ss(ct.tf([1.0], [1.0] + [0.0] * c.computation_delay, t))
            sensors, table = ct.series(delay, sensors), ct.series(delay, table)
        pre = ct.ss(ct.tf([c.kp * t + c.kf, -c.kf], [t, 0.0], t))  # K_p + F(z)
        inner = ct.feedback(ct.ss(gvc), ct.series(sensors, h))
        return ct.series(pre, inner, table)
