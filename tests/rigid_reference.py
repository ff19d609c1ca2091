"""An independent closed-loop log of a rigid body with friction, for the rigid fit's tests.

Nothing here shares code with feeddrive's simulator: the body M dv/dt = F - F_v v - F_c sign(v)
- F_off is advanced exactly over each sampling period (with F held by the zero-order hold), in
closed form between velocity reversals, with the reversal instant solved for and the body held
at rest while the force stays inside the friction band. A plain PD loop (not feeddrive's
controller) follows a reversing trapezoid-velocity profile with dwells, a random force
disturbance acts on the body, and the encoder quantises the logged position.
"""

from __future__ import annotations

import math

import numpy as np


def _advance(v: float, force: float, h: float, m: float, fv: float, fc: float,
             off: float) -> tuple[float, float]:
    """Velocity and travel after h [s] from velocity v under the constant drive ``force``."""
    x = 0.0
    while h > 0:
        net = force - off
        if v == 0.0:
            if abs(net) <= fc:
                return 0.0, x
            s = math.copysign(1.0, net)
        else:
            s = math.copysign(1.0, v)
        tau = m / fv
        v_inf = (net - fc * s) / fv
        # time to reach v = 0 (only when v_inf has the opposite sign)
        t_stop = math.inf
        if v != 0.0 and v_inf * s < 0:
            t_stop = tau * math.log((v - v_inf) / (0.0 - v_inf))
        step = min(h, t_stop)
        decay = math.exp(-step / tau)
        x += v_inf * step + (v - v_inf) * tau * (1 - decay)
        v = 0.0 if step == t_stop else v_inf + (v - v_inf) * decay
        h -= step
    return v, x


def _profile(t: np.ndarray, speeds: list[float], accel: float, dwell: float) -> np.ndarray:
    """Back-and-forth moves at each speed (trapezoidal velocity), with dwells between."""
    vel = np.zeros_like(t)
    start, sign = 0.3, 1.0
    for v in speeds:
        ramp = v / accel
        for _ in range(2):
            travel = 3 * ramp + 0.25
            seg = (t >= start) & (t < start + travel)
            tau = t[seg] - start
            vel[seg] = sign * v * np.clip(np.minimum(tau, travel - tau) / ramp, 0, 1)
            start += travel + dwell
            sign = -sign
    return np.cumsum(vel) * (t[1] - t[0])


def rigid_log(mass: float, viscous: float, coulomb: float, offset: float, *,
              period: float = 1e-3, duration: float = 8.0, resolution: float = 1e-6,
              disturbance: float = 2.0, force_per_volt: float = 300.0, seed: int = 0):
    """Columns time_s, command_v, position_m, reference_m of the PD loop following the
    profile; ``disturbance`` is the std [N] of a white force held per sample."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration / period)) * period
    ref = _profile(t, [0.03, 0.08, 0.15, 0.05], 1.5, 0.2)
    kp, kd = (2 * math.pi * 8) ** 2 * mass, 2 * 0.7 * 2 * math.pi * 8 * mass
    x = v = 0.0
    y_prev = 0.0
    pos, cmd = np.empty(t.size), np.empty(t.size)
    for k in range(t.size):
        y = round(x / resolution) * resolution
        r_dot = (ref[k] - ref[k - 1]) / period if k else 0.0
        force = kp * (ref[k] - y) + kd * (r_dot - (y - y_prev) / period) + offset
        u = force / force_per_volt
        pos[k], cmd[k], y_prev = y, u, y
        v, dx = _advance(v, u * force_per_volt + disturbance * rng.standard_normal(), period,
                         mass, viscous, coulomb, offset)
        x += dx
    return {"time_s": t, "command_v": cmd, "position_m": pos, "reference_m": ref}


def pid_log(mass: float, viscous: float, coulomb: float, offset: float, *,
            period: float = 5e-4, duration: float = 12.0, noise: float = 0.3e-6,
            seed: int = 0):
    """A second rig, unlike the first in every choice the fit's defaults could have been tuned
    to: a PID loop (its integral makes the axis stick and slip while it holds a position)
    follows a sum of sines that reverses without a dwell, interrupted by holds; the encoder
    adds Gaussian noise of std ``noise`` [m] instead of quantising; T = 0.5 ms and no force
    disturbance. Columns as :func:`rigid_log`'s, the command in newtons (G = 1)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration / period)) * period
    hold = (t % 3.0) > 2.2               # the last 0.8 s of every 3 s: a feed hold
    tau = np.cumsum(~hold) * period      # the reference's own time stands still in a hold
    ref = (0.02 * np.sin(2 * math.pi * 0.7 * tau) + 0.008 * np.sin(2 * math.pi * 2.3 * tau + 1)
           + 0.003 * np.sin(2 * math.pi * 5.1 * tau + 2))
    w = 2 * math.pi * 12
    kp, kd, ki = 3 * w**2 * mass, 3 * w * mass, w**3 * mass
    x = v = integral = 0.0
    y_prev = 0.0
    pos, cmd = np.empty(t.size), np.empty(t.size)
    for k in range(t.size):
        y = x + noise * rng.standard_normal()
        error = ref[k] - y
        integral += error * period
        r_dot = (ref[k] - ref[k - 1]) / period if k else 0.0
        force = kp * error + ki * integral + kd * (r_dot - (y - y_prev) / period)
        pos[k], cmd[k], y_prev = y, force, y
        v, dx = _advance(v, force, period, mass, viscous, coulomb, offset)
        x += dx
    return {"time_s": t, "command_v": cmd, "position_m": pos, "reference_m": ref}
