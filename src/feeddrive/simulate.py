"""Time-domain simulation of the sampled servo loop, with friction, saturation and backlash.

The controller is exactly the one of ``loop.py`` (Eq. 8, the same feedback options, integrator
forms, feed-forward and computation delay), run once per sampling period T_s. The plant is the
two-mass model of ``plant.py`` with two extra inputs, a force on the table and a torque on the
motor, through which the nonlinear effects act. Between samples the controller output is held
(ZOH), and the plant is advanced in ``substeps`` steps of h = T_s/substeps:

* the linear part exactly, by the matrix exponential over h (``scipy.linalg.expm``);
* the backlash as a force correction held over each sub-step: the spring K_eq acts on the
  dead-zone of the deflection instead of the deflection;
* Coulomb + Stribeck friction at the table and Coulomb friction at the motor as impulses after
  each sub-step: a friction force of at most F(v) removes at most h F / M of velocity, and
  holds the mass at rest when that is enough (stiction, no chatter);
* a sample in which no velocity reverses or sticks and no backlash gap opens or closes is
  taken in one exact step instead, with the (then constant) friction and contact forces as
  inputs; only the axes with such an event in that sample are sub-stepped;
* the amplifier clips V_s at ``amplifier.max_command`` when ``amplifier.saturate`` is on;
* the encoder or scale quantises the measured positions, and white noise is added to them.

With every nonlinearity off, one sub-step is used and the simulation is the linear closed loop
exactly. Designs (and axes) run together along a leading batch axis; the loop runs over time.
A design whose following error exceeds ``bound`` is frozen and reported as diverged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .batch import designs_batch
from .design import Design
from .evaluate import build_controller
from .mechanics import derive

__all__ = ["AxisResult", "simulate_axes"]


@dataclass(frozen=True)
class AxisResult:
    """Sampled traces of a batch of axes, shape (axes, samples)."""

    t: np.ndarray
    position: np.ndarray        # table position x_t [m]
    motor_position: np.ndarray  # motor-side position x_m [m]
    command: np.ndarray         # controller output V_s after saturation [V]
    raw_command: np.ndarray     # controller output before saturation [V]
    velocity: np.ndarray        # table velocity v_t [m/s]
    motor_velocity: np.ndarray  # motor-side linear velocity R dtheta_m/dt [m/s]
    diverged: np.ndarray        # (axes,) following error exceeded the bound
    stopped_at: np.ndarray      # (axes,) sample index where the axis was frozen (or samples)
    torque_per_volt: np.ndarray  # (axes,) [N m/V]


def _augmented_zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH over h of x' = A x + B w for a stack of designs: (A_h, B_h)."""
    n, m = a.shape[-1], b.shape[-1]
    big = np.zeros(a.shape[:-2] + (n + m, n + m))
    big[..., :n, :n] = a * h
    big[..., :n, n:] = b * h
    e = scipy.linalg.expm(big)
    return e[..., :n, :n], e[..., :n, n:]


_TABLE_MOTOR = [3, 2]  # state columns of v_t and v_m


def _picker(flag: np.ndarray):
    """A selector of the motor-side (a) or table (b) value per axis, decided once."""
    if flag.all():
        return lambda a, b: a
    if not flag.any():
        return lambda a, b: b
    return lambda a, b: np.where(flag, a, b)


def _dead_zone(d: np.ndarray, half_gap: np.ndarray) -> np.ndarray:
    """The deflection the spring sees through a backlash of total width 2 half_gap."""
    return np.sign(d) * np.maximum(np.abs(d) - half_gap, 0.0)


def _gap_side(d: np.ndarray, half_gap: np.ndarray) -> np.ndarray:
    """-1, 0 or +1: in contact on one flank, inside the gap, or on the other flank."""
    return np.where(d > half_gap, 1, np.where(d < -half_gap, -1, 0))


def _level(v: np.ndarray, f_c, f_s, v_s) -> np.ndarray:
    """Coulomb + Stribeck friction level at speed v [N]."""
    return f_c + (f_s - f_c) * np.exp(-((v / v_s) ** 2))


def _substeps(x, u, a_h, b_h, m, h, k_eq, half_gap, r_eta, f_c, f_s, v_s, mass, torque_lim,
              backlash: bool):
    """Advance a subset of axes over one sample in ``m`` sub-steps of h (event samples).

    The linear part is exact over h; the backlash force is held per sub-step; friction acts
    as an impulse that removes at most h F / M of velocity and holds a mass at rest when that
    is enough (so there is no chatter at zero speed).
    """
    inputs = np.zeros((x.shape[0], 3))
    inputs[:, 0] = u
    for _ in range(m):
        if backlash:
            d = x[:, 1]
            corr = -k_eq * (d - _dead_zone(d, half_gap))
            inputs[:, 1] = corr
            inputs[:, 2] = -r_eta * corr
        x = np.einsum("aij,aj->ai", a_h, x) + np.einsum("aij,aj->ai", b_h, inputs)
        v = x[:, 3]
        lim = h * _level(v, f_c, f_s, v_s) / mass
        x[:, 3] = v - np.clip(v, -lim, lim)
        vm = x[:, 2]
        x[:, 2] = vm - np.clip(vm, -h * torque_lim, h * torque_lim)
    return x


def simulate_axes(designs: list[Design], commands: np.ndarray, substeps: int | None = None,
                  seed: int = 0, friction: bool = True, bound: float = 1.0,
                  open_loop: bool = False) -> AxisResult:
    """Simulate axis i of ``designs`` following ``commands[i]`` (metres, one per sample).

    With ``open_loop`` the commands are torque references V_s [V] fed straight to the
    amplifier (an identification experiment); the controller and the bound are not used.

    Every design must share the sampling period and the computation delay. The axes start at
    rest at their first command. ``substeps`` defaults to 1 for a linear design and 16 when
    friction or backlash is on. ``bound`` [m] is the following error past which an axis stops.
    """
    commands = np.atleast_2d(np.asarray(commands, dtype=float))
    n_axes, n_samples = commands.shape
    if len(designs) != n_axes:
        raise ValueError("one design per command row")
    t_s = {d.controller.sampling_period for d in designs}
    delays = {d.controller.computation_delay for d in designs}
    if len(t_s) != 1 or len(delays) != 1:
        raise ValueError("all axes of one simulation share T_s and the computation delay")
    t = t_s.pop()
    delay = delays.pop()
    batch = designs_batch(designs)  # one batch: no Python loop over the axes
    mech = derive(batch.values, batch.reference_diameter)
    ctrl = build_controller(batch.values).broadcast_to((n_axes,))

    def col(source, key, dtype=float):
        return np.broadcast_to(np.asarray(source[key], dtype=dtype), (n_axes,)).copy()

    v = batch.values
    j1, mass, ratio = (col(mech, k) for k in ("motor_side_inertia", "table_mass", "lead_ratio"))
    eta, k_eq = col(mech, "efficiency"), col(mech, "equivalent_stiffness")
    b_m, b_t, c_s = (col(mech, k) for k in ("motor_damping", "table_damping",
                                            "structural_damping"))
    k_t = col(mech, "torque_per_volt")
    kp, kv, ki, kf = (np.array(getattr(ctrl, k), dtype=float) for k in ("kp", "kv", "ki", "kf"))
    p = np.array(ctrl.pole, dtype=float)
    g = np.array(ctrl.sampling_period / ctrl.tau_vi, dtype=float)
    pos_motor = np.array(ctrl.position_from_motor, dtype=bool)
    vel_motor = np.array(ctrl.velocity_from_motor, dtype=bool)
    umax = col(v, "amplifier.max_command")
    saturate = col(v, "amplifier.saturate", bool)
    on = 1.0 if friction else 0.0
    f_c = on * col(v, "friction.table_coulomb")
    f_s = on * col(v, "friction.table_static")
    f_s = np.where(f_s > 0, f_s, f_c)  # 0 means: the Coulomb level
    v_s = col(v, "friction.stribeck_velocity")
    t_c = on * col(v, "friction.motor_coulomb")
    backlash = col(v, "transmission.backlash")
    counts = col(v, "sensors.motor_counts_per_rev")
    scale_res = col(v, "sensors.scale_resolution")
    noise = col(v, "sensors.noise_std")

    nonlinear = bool((f_c > 0).any() or (f_s > 0).any() or (t_c > 0).any() or (backlash > 0).any())
    m_sub = substeps or (16 if nonlinear else 1)
    h = t / m_sub

    # continuous model, states [x_t, delta, v_m, v_t], inputs [V_s, F on table, torque on motor]
    gg = ratio**2 / (eta * j1)
    a = np.zeros((n_axes, 4, 4))
    a[:, 0, 3] = 1.0
    a[:, 1, 2], a[:, 1, 3] = 1.0, -1.0
    a[:, 2, 1], a[:, 2, 2], a[:, 2, 3] = -gg * k_eq, -b_m / j1 - gg * c_s, gg * c_s
    a[:, 3, 1], a[:, 3, 2], a[:, 3, 3] = k_eq / mass, c_s / mass, -(b_t + c_s) / mass
    bmat = np.zeros((n_axes, 4, 3))
    bmat[:, 2, 0] = ratio * k_t / j1
    bmat[:, 3, 1] = 1.0 / mass
    bmat[:, 2, 2] = ratio / j1
    a_h, b_h = _augmented_zoh(a, bmat, h)
    a_t, b_t_all = _augmented_zoh(a, bmat, t)
    b_t_u = b_t_all[:, :, 0]

    rng = np.random.default_rng(seed)
    motor_step = np.where(counts > 0, 2 * np.pi * ratio / np.where(counts > 0, counts, 1), 0.0)

    quantised = bool((counts > 0).any() or (scale_res > 0).any())
    noisy = bool((noise > 0).any())

    def measure(x_true: np.ndarray, step: np.ndarray) -> np.ndarray:
        if not (quantised or noisy):
            return x_true
        q = np.where(step > 0, np.round(x_true / np.where(step > 0, step, 1.0)) * step, x_true)
        if noisy:
            q = q + noise * rng.standard_normal(n_axes)
        return q

    x = np.zeros((n_axes, 4))
    x[:, 0] = 0.0 if open_loop else commands[:, 0]
    gain_e = kv * (1 + g * ki)
    gain_w = kv * g * ki * p
    w = np.zeros(n_axes)
    x_m0 = x[:, 0] + x[:, 1]
    q = np.where(vel_motor, x_m0, x[:, 0])
    xc_prev = x[:, 0].copy()
    line = np.zeros((n_axes, delay))
    alive = np.ones(n_axes, dtype=bool)
    stopped = np.full(n_axes, n_samples)
    pos = np.full((n_axes, n_samples), np.nan)
    mot = np.full((n_axes, n_samples), np.nan)
    cmd = np.zeros((n_axes, n_samples))
    raw = np.zeros((n_axes, n_samples))
    vel = np.full((n_axes, n_samples), np.nan)
    mvel = np.full((n_axes, n_samples), np.nan)
    # below these speeds friction may stop the mass within one sample: sub-step that sample
    guard_t = np.where(f_s > 0, 2 * t * np.maximum(f_s, f_c) / mass
                       + np.where(f_s > f_c, 5 * v_s, 0.0), -1.0)
    guard_m = np.where(t_c > 0, 2 * t * ratio * t_c / j1, -1.0)
    has_backlash = bool((backlash > 0).any())
    half_gap = backlash / 2.0
    f_s = np.maximum(f_s, f_c)

    inv_t, kf_t = 1.0 / t, kf / t
    any_saturation = bool(saturate.any())
    stribeck = bool((f_s > f_c).any())
    r_eta = ratio / eta
    all_alive = True
    pick_pos, pick_vel = _picker(pos_motor), _picker(vel_motor)
    ab_t = np.concatenate([a_t, b_t_all], axis=2)  # x(k+1) = [A_T | B_T] [x; u; F; tau]
    state = np.zeros((n_axes, 7))
    levels = np.column_stack([f_c, t_c])
    guards = np.column_stack([guard_t, guard_m])
    rubbing = np.column_stack([(f_c > 0) | (f_s > 0), t_c > 0])
    for k in range(n_samples):
        x_t = x[:, 0]
        x_mot = x_t + x[:, 1]
        pos[:, k] = x_t
        mot[:, k] = x_mot
        vel[:, k] = x[:, 3]
        mvel[:, k] = x[:, 2]
        if open_loop:  # an identification experiment: V_s is given
            u = commands[:, k]
            raw[:, k] = u
            u_plant = np.where(saturate, np.clip(u, -umax, umax), u) if any_saturation else u
            cmd[:, k] = u_plant
        else:
            meas_t = measure(x_t, scale_res)
            meas_m = measure(x_mot, motor_step)
            y_pos = pick_pos(meas_m, meas_t)
            y_vel = pick_vel(meas_m, meas_t)
            xc = commands[:, k]
            e = kp * (xc - y_pos) + kf_t * (xc - xc_prev) - (y_vel - q) * inv_t
            u = gain_e * e + gain_w * w
            w = p * w + e
            q, xc_prev = y_vel, xc
            raw[:, k] = u
            u_out = np.where(saturate, np.clip(u, -umax, umax), u) if any_saturation else u
            cmd[:, k] = u_out
            if delay:
                u_plant = line[:, -1].copy()
                line[:, 1:] = line[:, :-1]
                line[:, 0] = u_out
            else:
                u_plant = u_out
            if k % 8 == 0:  # the bound is checked every 8 samples
                bad = alive & ~(np.abs(xc - x_t) < bound)
                if bad.any():
                    alive &= ~bad
                    stopped[bad] = k
                    all_alive = False
                    if not alive.any():
                        break
        if not all_alive:
            u_plant = np.where(alive, u_plant, 0.0)
        if not nonlinear:
            x = np.einsum("aij,aj->ai", a_t, x) + b_t_u * u_plant[:, None]
            continue
        # one exact step with the friction and backlash forces of the sample's start held...
        vel0 = x[:, _TABLE_MOTOR]  # [v_t, v_m]
        sgn = np.sign(vel0)
        if stribeck:
            levels[:, 0] = _level(vel0[:, 0], f_c, f_s, v_s)
        state[:, :4] = x
        state[:, 4] = u_plant
        state[:, 5:] = -sgn * levels  # force on the table, torque on the motor
        if has_backlash:
            d0 = x[:, 1]
            corr = -k_eq * (d0 - _dead_zone(d0, half_gap))
            state[:, 5] += corr
            state[:, 6] -= r_eta * corr
        x1 = np.einsum("aij,aj->ai", ab_t, state)
        # ... valid unless a velocity reverses or sticks, or the backlash gap opens or closes
        event = (((np.abs(vel0) < guards) | (np.sign(x1[:, _TABLE_MOTOR]) != sgn)) & rubbing).any(1)
        if has_backlash:
            event |= _gap_side(d0, half_gap) != _gap_side(x1[:, 1], half_gap)
        if event.any():
            i = np.nonzero(event)[0]
            x1[i] = _substeps(x[i], u_plant[i], a_h[i], b_h[i], m_sub, h, k_eq[i], half_gap[i],
                              r_eta[i], f_c[i], f_s[i], v_s[i], mass[i],
                              ratio[i] * t_c[i] / j1[i], has_backlash)
        x = x1
    for a in np.nonzero(~alive)[0]:  # a stopped axis has no trace past its stop
        for trace in (pos, mot, vel, mvel):
            trace[a, stopped[a]:] = np.nan
    times = np.arange(n_samples) * t
    return AxisResult(t=times, position=pos, motor_position=mot, command=cmd, raw_command=raw,
                      velocity=vel, motor_velocity=mvel, diverged=~alive, stopped_at=stopped,
                      torque_per_volt=k_t)
