"""The cycle's loads: forces, torques and speeds over the duty cycle, piece by piece.

Per segment of the cycle (:mod:`.cycle`), positive pushing the table forward (up on an axis
inclined by theta), the axial force on the nut is

    F = (M + m_cw) a + s_v (mu M g cos theta + f) + (M - m_cw) g sin theta + s_v F_a,

F_a in constant-speed segments only. At the screw the torque is F R / eta where the motor drives
(F v > 0) and F R eta' where the load drives it back, plus the screw side's inertia; at the motor
it is that over i eta_t (i eta_t^-1 ... eta_t / i where the load drives), plus the motor side's
inertia. In a dwell the axis is held: (M - m_cw) g sin theta R eta' (0 with a holding brake).

Within a constant-jerk segment the force is linear in time, so each branch (motor or load
driving, at the screw and at the transmission) holds over pieces of a segment that split at
the roots of F, of the screw's torque and of the motor's: 8 pieces a segment. On a piece every
torque is linear in time and the speed quadratic, so a 3-point Gauss rule integrates T^2, the
power T omega and |F|^3 v exactly. :func:`sampled_loads` takes sampled pieces instead (the
motion the closed loop makes of the profile, :mod:`.servo_lag`), a piece per sample. The mechanics read the
mean axial load of :func:`cycle_loads` for a nut's stiffness rule, and the sizing the same
loads (computed once: ``Mechanics.cycle_loads``). See docs/model.md, "Sizing checks".
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .axis import GRAVITY, Axis
from .cycle import Moves, Segments, move_segments

__all__ = ["CycleLoads", "cycle_loads", "mean_load", "sampled_loads"]

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(3)


@dataclass(frozen=True)
class CycleLoads:
    """The cycle evaluated on its pieces, arrays (..., points): each piece of each segment at
    its start, its 3 Gauss nodes and its end.

    segment (points,) the segment of each point; time [s] from that segment's start; weight
    [s] (the Gauss weights times the piece's length; 0 at the ends); speed [m/s] and
    acceleration [m/s^2] of the table (signed); force [N] on the nut; screw_torque and
    motor_torque [N m]; motor_speed [rad/s]. ``segments`` is the cycle's
    :class:`~feeddrive.model.cycle.Segments`.
    """

    segments: Segments
    segment: np.ndarray
    time: np.ndarray
    weight: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    force: np.ndarray
    screw_torque: np.ndarray
    motor_torque: np.ndarray
    motor_speed: np.ndarray


def _expand(x):
    """A per-segment array (..., K) against (..., K, pieces, points)."""
    return np.asarray(x, dtype=float)[..., None, None]


def _batch(x):
    """A per-design array (...) against (..., K, pieces, points)."""
    return np.asarray(x, dtype=float)[..., None, None, None]


def _chain(seg: Segments, ax: Axis, tau, mid):
    """(force, screw torque, motor torque, speed, acceleration) at local times ``tau``
    (..., K, P, n), each branch chosen at ``mid`` (..., K, P, 1), the pieces' midpoints."""
    d, v0, a0, jerk, f_a, payload = (_expand(getattr(seg, k)) for k in (
        "direction", "v0", "a0", "jerk", "axial_load", "payload"))
    mass = _batch(ax.table_mass) + payload
    cw, theta = _batch(ax.counterweight), _batch(ax.inclination)
    moving = d != 0
    inertia = (mass + cw) * d
    steady = (d * (_batch(ax.guide_friction) * mass * GRAVITY * np.cos(theta)
                   + _batch(ax.guide_resistance) + f_a)
              + (mass - cw) * GRAVITY * np.sin(theta))  # the force at zero acceleration
    r, i = _batch(ax.lead_ratio), _batch(ax.ratio)
    eta, back = _batch(ax.efficiency), _batch(ax.reverse_efficiency)
    brake = np.asarray(ax.holding_brake, dtype=bool)[..., None, None, None]
    # at the screw: F R / eta where the motor drives, F R eta' where the load does, and the
    # screw side's inertia; in a dwell the hold (0 with a brake)
    hold = np.where(brake, 0.0, r * back)
    j_s = _batch(ax.screw_side_inertia) / r * d
    drag = _batch(ax.drag_torque) * d  # a torque at the screw, against the motion

    def screw(t):
        acc = a0 + jerk * t
        f = inertia * acc + steady
        return f, acc, j_s * acc

    f_mid, _, rot_mid = screw(mid)
    k_screw = np.where(moving, np.where(f_mid * d > 0, r / eta, r * back), hold)
    ts_mid = k_screw * f_mid + np.where(moving, rot_mid + drag, 0.0)
    eta_t = _batch(ax.transmission_efficiency)
    k_motor = np.where(moving & (ts_mid * d > 0), 1.0 / (i * eta_t), eta_t / i)
    f, acc, rot = screw(tau)
    ts = k_screw * f + np.where(moving, rot + drag, 0.0)
    tm = k_motor * ts + _batch(ax.motor_side_inertia) * i / r * d * acc
    standstill = _batch(ax.standstill_torque)  # the makers' standstill torque in a dwell
    tm = np.where(~moving & ~np.isnan(standstill), standstill, tm)
    speed = d * (v0 + a0 * tau + 0.5 * jerk * tau**2)
    return f, ts, tm, speed, d * acc


def _split(bounds, quantity):
    """``bounds`` (..., K, P + 1) with each piece also split where ``quantity(a, b, mid)``,
    linear over a piece, changes sign: (..., K, 2P + 1)."""
    a, b = bounds[..., :-1], bounds[..., 1:]
    mid = 0.5 * (a + b)
    qa, qb = quantity(a, mid), quantity(b, mid)
    a, b, qa, qb = np.broadcast_arrays(a, b, qa, qb)
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.where(qa * qb < 0, a + qa / (qa - qb) * (b - a), b)
    root = np.clip(np.nan_to_num(root, nan=0.0), a, b)
    out = np.stack([a, root], axis=-1).reshape(a.shape[:-1] + (-1,))
    return np.concatenate([out, b[..., -1:]], axis=-1)


_UNIT = np.concatenate([[-1.0], _NODES, [1.0]])
_UNIT_WEIGHTS = np.concatenate([[0.0], _WEIGHTS, [0.0]])


def _group(seg: Segments, ax: Axis, levels: int):
    """The points of ``seg`` (all of one kind), each segment split ``levels`` times at the
    roots of F, of the screw's torque and of the motor's: arrays (..., K, P, 5) flattened
    to (..., K P 5)."""
    dt = np.asarray(seg.duration, dtype=float)
    bounds = np.stack([np.zeros_like(dt), dt], axis=-1)

    def level(k):
        def q(t, mid):
            return _chain(seg, ax, t[..., None], mid[..., None])[k][..., 0]
        return q

    for k in range(levels):
        bounds = _split(bounds, level(k))
    a, b = bounds[..., :-1, None], bounds[..., 1:, None]
    half = 0.5 * (b - a)
    tau = 0.5 * (a + b) + half * _UNIT
    out = (tau, half * _UNIT_WEIGHTS, *_chain(seg, ax, tau, 0.5 * (a + b)))
    out = np.broadcast_arrays(*out)
    return [x.reshape(x.shape[:-3] + (-1,)) for x in out], tau.shape[-3:]


def _joined(arrays) -> np.ndarray:
    """Arrays (..., n_i) of broadcastable batch shapes joined along their last axis."""
    batch = np.broadcast_shapes(*(a.shape[:-1] for a in arrays))
    return np.concatenate([np.broadcast_to(a, batch + a.shape[-1:]) for a in arrays], axis=-1)


def cycle_loads(moves: Moves, ax: Axis) -> CycleLoads:
    """The cycle of ``moves`` on axis ``ax`` evaluated piece by piece (see the module
    docstring): the jerk segments split at their roots, the others (constant forces) whole."""
    seg = move_segments(moves)
    jerky, steady = seg.kinds()
    groups = [(steady, 0)] + ([(jerky, 3)] if seg.has_jerk else [])
    parts, index = [], []
    for idx, levels in groups:
        values, (k, pieces, points) = _group(seg.take(idx), ax, levels)
        parts.append(values)
        index.append(np.repeat(idx, pieces * points))
    fields = [_joined(column) for column in zip(*parts, strict=True)]
    tau, weight, f, ts, tm, speed, acc = fields
    omega = speed / np.asarray(ax.lead_ratio)[..., None] * np.asarray(ax.ratio)[..., None]
    return CycleLoads(segments=seg, segment=np.concatenate(index), time=tau, weight=weight,
                      speed=speed, acceleration=acc, force=f, screw_torque=ts,
                      motor_torque=tm, motor_speed=omega)


def sampled_loads(seg: Segments, pieces: Segments, start: np.ndarray,
                  batch: tuple[int, ...], ax: Axis, sampling_period: float) -> CycleLoads:
    """The profile ``seg``'s cycle as sampled ``pieces`` (n, N) of constant acceleration,
    the flattened ``batch``, each starting in the profile's segment ``start`` (n, N) every
    ``sampling_period`` [s] (:func:`feeddrive.model.servo_lag.followed_segments`), through the
    same load chain as :func:`cycle_loads`: each piece at its ends and 3 Gauss nodes. The
    points' ``segment`` is the profile's segment each piece starts in, a row per design."""
    n = pieces.duration.shape[0]
    dt = np.asarray(seg.duration, dtype=float)
    flat_ax = Axis(**{f.name: np.broadcast_to(np.asarray(getattr(ax, f.name)),
                                              batch).reshape(n) for f in fields(ax)})
    values, (_, pieces_per, points) = _group(pieces, flat_ax, 0)
    tau, weight, f, ts, tm, speed, acc = values
    per_point = pieces_per * points
    seg_start = np.broadcast_to(np.cumsum(dt, axis=-1) - dt, batch + dt.shape[-1:]).reshape(n, -1)
    t_k = np.arange(start.shape[-1]) * sampling_period
    offset = t_k - np.take_along_axis(seg_start, start, axis=-1)
    omega = speed / flat_ax.lead_ratio[:, None] * flat_ax.ratio[:, None]
    out = {"segment": np.repeat(start, per_point, axis=-1),
           "time": np.repeat(offset, per_point, axis=-1) + tau,
           "weight": weight, "speed": speed, "acceleration": acc, "force": f,
           "screw_torque": ts, "motor_torque": tm, "motor_speed": omega}
    return CycleLoads(segments=seg, **{k: v.reshape(batch + v.shape[-1:])
                                       for k, v in out.items()})


def mean_load(loads: CycleLoads, preloaded) -> np.ndarray:
    """F_m, the cubic mean of |F| over the distance travelled [N]. For a nut without preload
    each direction loads its own flanks: F_m per direction (the other direction's distance
    counting at zero load), the larger of the two."""
    dist = loads.weight * np.abs(loads.speed)
    total = np.sum(dist, axis=-1)
    f = loads.force
    ahead = np.einsum("...i,...i->...", np.maximum(f, 0.0) ** 3, dist)
    back = -np.einsum("...i,...i->...", np.minimum(f, 0.0) ** 3, dist)
    return np.cbrt(np.where(preloaded, ahead + back, np.maximum(ahead, back)) / total)
