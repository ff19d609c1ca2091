"""The cycle as the closed loop follows it: the servo lag makers size with, 1 - e^(-K_p t_a).

``operation.sizing_source = "closed_loop"`` sizes the torques on the motion that the controller
and the plant make of the cycle's profile, not on the profile itself (docs/model.md, "Sizing on
the closed loop"). The loop is Part I's sampled loop, linear: the control law of Eq. 8
(:func:`~feeddrive.model.controller.control_step`, its computation delay too), a drive's
filters (:func:`~feeddrive.model.drive.filter_step`) and current loop where the design has
them, the two-mass plant held over each sample (ZOH, exact), and gravity as a force on the
table. A hold at the cycle's start first settles the axis under gravity; then the cycle's
motor-side motion, sample by sample, is handed to the sizing's load chain (efficiencies, guide
friction, drag, the transmission) as pieces of constant acceleration
(:func:`followed_segments`). The simulator (``feeddrive.timedomain``) runs the same loop, with
friction and saturation where asked; the tests hold the two against each other.
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError
from .controller import DiscreteController, StepGains, control_step
from .cycle import Segments
from .drive import drive_z_batch, filter_step
from .twomass import TwoMass, zoh

__all__ = ["PRE_ROLL_S", "command_at", "flat_loop", "follow", "followed_segments"]

#: the shortest hold before the cycle that settles the axis under gravity [s] (the hold is
#: at least one cycle long)
PRE_ROLL_S = 0.5


def command_at(seg: Segments, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The profile at times ``t`` (..., N) [s]: (position [m], index of the segment each
    time is in), for segments (..., K). Past the cycle's end, its last segment's end."""
    dt = np.asarray(seg.duration, dtype=float)
    d, v0, a0, j = (np.broadcast_to(np.asarray(getattr(seg, k), dtype=float), dt.shape)
                    for k in ("direction", "v0", "a0", "jerk"))
    ends = np.cumsum(dt, axis=-1)
    index = np.minimum(np.sum(ends[..., None, :] <= t[..., :, None], axis=-1), dt.shape[-1] - 1)
    travel = d * (v0 * dt + a0 * dt**2 / 2 + j * dt**3 / 6)
    x0 = np.cumsum(travel, axis=-1) - travel

    def at(a):
        return np.take_along_axis(a, index, axis=-1)

    tau = np.clip(t - (at(ends) - at(dt)), 0.0, at(dt))
    position = at(x0) + at(d) * (at(v0) * tau + at(a0) * tau**2 / 2 + at(j) * tau**3 / 6)
    return position, index


def follow(two_mass: TwoMass, ctrl: DiscreteController, commands: np.ndarray,
           table_force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The linear closed loop over ``commands`` (n, N) [m] with ``table_force`` (n, N) [N] on
    the table: the motor-side position x_m [m] and velocity R dtheta_m/dt [m/s] at each
    sample (n, N), starting at rest at the first command. A drive's filters act on the
    delayed command and its current loop is a state of the plant, as in the simulator."""
    t_s = np.unique(np.asarray(ctrl.sampling_period, dtype=float))
    if t_s.size != 1:
        raise DesignError("operation.sizing_source", "closed_loop needs one "
                          "controller.sampling_period in a batch")
    n, steps = commands.shape
    a, b = two_mass.state_space(disturbances=True)
    a_t, b_t = zoh(np.broadcast_to(a, (n, *a.shape[-2:])), np.broadcast_to(b, (n, *b.shape[-2:])),
                   float(t_s[0]))
    gains = StepGains(*(np.broadcast_to(np.asarray(g, dtype=float), (n,)) for g in
                        StepGains.of(ctrl)))
    pos_motor = np.broadcast_to(np.asarray(ctrl.position_from_motor, dtype=bool), (n,))
    vel_motor = np.broadcast_to(np.asarray(ctrl.velocity_from_motor, dtype=bool), (n,))
    x = np.zeros((n, a.shape[-1]))  # a drive's current loop is the last state
    x[:, 0] = commands[:, 0]
    line = np.zeros((n, int(ctrl.delay)))
    if ctrl.drive_num is not None:  # the drive's filters, after the delay (the simulator's)
        f_b, f_a = drive_z_batch(np.broadcast_to(ctrl.drive_num, (n, ctrl.drive_num.shape[-1])),
                                 np.broadcast_to(ctrl.drive_den, (n, ctrl.drive_den.shape[-1])))
        f_state = np.zeros((n, f_b.shape[1] - 1))
    w, q, previous = np.zeros(n), commands[:, 0].copy(), commands[:, 0].copy()
    position, velocity = np.empty((n, steps)), np.empty((n, steps))
    inputs = np.zeros((n, 3))
    for k in range(steps):
        x_m = x[:, 0] + x[:, 1]
        position[:, k], velocity[:, k] = x_m, x[:, 2]
        u, w, q, previous = control_step(gains, w, q, previous, commands[:, k],
                                         np.where(pos_motor, x_m, x[:, 0]),
                                         np.where(vel_motor, x_m, x[:, 0]))
        if line.shape[1]:  # the computation delay
            u, line[:, 1:], line[:, 0] = line[:, -1].copy(), line[:, :-1], u
        if ctrl.drive_num is not None:
            u = filter_step(f_b, f_a, f_state, u)
        inputs[:, 0], inputs[:, 1] = u, table_force[:, k]
        x = np.einsum("nij,nj->ni", a_t, x) + np.einsum("nij,nj->ni", b_t, inputs)
    return position, velocity


def flat_loop(batch: tuple[int, ...], two_mass: TwoMass, ctrl: DiscreteController):
    """The plant and controller of a batch of shape ``batch`` as flat batches (n,)."""
    n = int(np.prod(batch, dtype=np.int64))
    index = np.unravel_index(np.arange(n), batch) if batch else (np.zeros(1, dtype=int),)
    shape = batch or (1,)
    return two_mass.broadcast_to(shape).take(index), ctrl.broadcast_to(shape).take(index)


def followed_segments(seg: Segments, two_mass: TwoMass, ctrl: DiscreteController,
                      gravity: tuple) -> tuple[Segments, np.ndarray, tuple[int, ...]]:
    """The cycle ``seg`` (..., K) as the closed loop follows it: one piece of constant
    acceleration per sample, (n, N) with n the flattened batch, and the profile's segment
    each piece starts in (n, N), which carries its axial load, payload and phase; and the
    batch's shape. ``gravity`` = (F_0, dF/dm) of the batch: the axis is held against
    F_0 + payload dF/dm [N]."""
    dt = np.asarray(seg.duration, dtype=float)
    batch = np.broadcast_shapes(dt.shape[:-1], two_mass.shape, np.shape(ctrl.kp),
                                *(np.shape(g) for g in gravity))
    n = int(np.prod(batch, dtype=np.int64))
    flat = Segments(**{k: np.broadcast_to(np.asarray(getattr(seg, k), dtype=float),
                                          batch + dt.shape[-1:]).reshape(n, -1)
                       for k in ("duration", "direction", "v0", "a0", "jerk", "axial_load",
                                 "payload")})
    base, slope = (np.broadcast_to(np.asarray(g, dtype=float), batch).reshape(n, 1)
                   for g in gravity)
    two_mass, ctrl = flat_loop(batch, two_mass, ctrl)
    t_s = float(np.max(ctrl.sampling_period))
    cycle = flat.duration.sum(axis=-1)
    steps = int(np.ceil(cycle.max() / t_s))
    hold = int(np.ceil(max(PRE_ROLL_S, cycle.max()) / t_s))
    t = np.arange(steps + 1) * t_s
    position, index = command_at(flat, np.broadcast_to(t, (n, steps + 1)))
    payload = np.take_along_axis(flat.payload, index, axis=-1)
    commands = np.concatenate([np.repeat(position[:, :1], hold, axis=1), position], axis=1)
    force = -(base + slope * np.concatenate([np.repeat(payload[:, :1], hold, axis=1), payload],
                                            axis=1))
    _, velocity = follow(two_mass, ctrl, commands, force)
    v = velocity[:, hold:]
    duration = np.clip(cycle[:, None] - t[:-1], 0.0, t_s)
    accel = np.diff(v, axis=-1) / t_s
    mid = v[:, :-1] + 0.5 * accel * duration
    scale = np.max(np.abs(v), axis=-1, keepdims=True)
    direction = np.where(np.abs(mid) > 1e-6 * scale, np.sign(mid), 0.0)
    start = index[:, :-1]
    pieces = Segments(duration=duration, direction=direction, v0=direction * v[:, :-1],
                      a0=direction * accel, jerk=np.zeros_like(duration),
                      axial_load=np.take_along_axis(flat.axial_load, start, axis=-1),
                      payload=np.take_along_axis(flat.payload, start, axis=-1))
    return pieces, start, batch
