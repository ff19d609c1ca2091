"""Axis sizing beyond Part I: the duty cycle's forces, torques, powers and the makers' checks.

The formulas are those of ball-screw makers' selection guides and servo makers' sizing
procedures (docs/model.md, "Sizing checks"). Every
function broadcasts over a batch; an input that is NaN (a key the design file does not give)
makes the metrics that need it NaN.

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
power T omega and |F|^3 v exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .cycle import SEGMENTS_PER_MOVE, Moves, Segments, move_segments
from .mechanics import GRAVITY, screw_inertia

__all__ = ["Axis", "CycleLoads", "SizingMetrics", "axis_of", "cycle_loads", "followed_loads",
           "mean_load", "moves_of", "rated_life_hours", "sizing_loads", "sizing_metrics"]

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(3)


@dataclass(frozen=True)
class Axis:
    """What the sizing needs of an axis, SI, arrays broadcast over the batch.

    table_mass [kg] (without payload), counterweight [kg], lead_ratio R = l/2pi [m/rad],
    efficiency eta, reverse_efficiency eta', ratio i (motor turns per screw turn),
    transmission_efficiency eta_t, motor_side_inertia (rotor, coupling, motor-side pulley)
    and screw_side_inertia (screw, screw-side pulley) [kg m^2], guide_friction mu,
    guide_resistance f [N], inclination theta [rad], holding_brake (bool), drag_torque [N m]
    at the screw (nut preload, support bearings, seals: against the motion in every moving
    phase, never an axial load), standstill_torque [N m] at the motor in the dwells (NaN:
    the holding torque).
    """

    table_mass: Any
    counterweight: Any
    lead_ratio: Any
    efficiency: Any
    reverse_efficiency: Any
    ratio: Any
    transmission_efficiency: Any
    motor_side_inertia: Any
    screw_side_inertia: Any
    guide_friction: Any
    guide_resistance: Any
    inclination: Any
    holding_brake: Any
    drag_torque: Any = 0.0
    standstill_torque: Any = np.nan

    def gravity_force(self, payload=0.0):
        """(M + payload - m_cw) g sin theta [N]: what the axis must be held against."""
        return ((self.table_mass + payload - self.counterweight) * GRAVITY
                * np.sin(self.inclination))


def axis_of(p) -> Axis:
    """The :class:`Axis` of a batch ``p`` (dotted key -> array)."""
    mass = np.where(np.isnan(p["table.mass"]),
                    p["table.density"] * p["table.width"] * p["table.length"] * p["table.height"],
                    p["table.mass"])
    eta = p["screw.efficiency"]
    j_screw = screw_inertia(p["screw.diameter"], p["screw.length"], p["screw.density"])
    return Axis(
        table_mass=mass, counterweight=p["operation.counterweight"],
        lead_ratio=p["screw.lead"] / (2.0 * np.pi), efficiency=eta,
        reverse_efficiency=np.where(np.isnan(p["screw.reverse_efficiency"]), eta,
                                    p["screw.reverse_efficiency"]),
        ratio=p["transmission.ratio"], transmission_efficiency=p["transmission.efficiency"],
        motor_side_inertia=p["motor.inertia"] + p["coupling.inertia"]
        + p["transmission.motor_side_inertia"],
        screw_side_inertia=j_screw + p["transmission.screw_side_inertia"],
        guide_friction=p["operation.guide_friction"],
        guide_resistance=p["operation.guide_resistance"],
        inclination=p["operation.inclination"], holding_brake=p["operation.holding_brake"],
        drag_torque=p["screw.drag_torque"], standstill_torque=p["operation.standstill_torque"])


def moves_of(p, acceleration) -> Moves:
    """The cycle's moves: the file's ``[[operation.moves]]`` (a 0-d object array in ``p``),
    each value it leaves out taken from ``[operation]``; else one move out and one back.
    ``acceleration`` [m/s^2] is the axis's when neither ``max_acceleration`` nor
    ``acceleration_time`` is given (the circle's v^2/R_i, as in Eq. 29)."""
    held = p.get("operation.moves")  # a 0-d object array holding the tuple of moves
    listed = held.item() if held is not None else ()
    default_length = np.where(np.isnan(p["operation.move_length"]), p["guides.stroke"],
                              p["operation.move_length"])
    base = {"length": default_length, "speed": p["operation.rapid_speed"],
            "dwell": p["operation.dwell"], "axial_load": p["operation.axial_load"],
            "payload": p["operation.payload"],
            "max_acceleration": p["operation.max_acceleration"],
            "acceleration_time": p["operation.acceleration_time"]}
    if listed:
        rows = [{**base, **{k: v for k, v in {
            "length": m.move_length, "speed": m.rapid_speed, "dwell": m.dwell,
            "axial_load": m.axial_load, "payload": m.payload,
            "max_acceleration": m.max_acceleration,
            "acceleration_time": m.acceleration_time}.items() if v is not None}}
            for m in listed]
        if any(m.max_acceleration is not None or m.acceleration_time is not None
               for m in listed):  # a move's own ramp replaces the operation's
            for row, m in zip(rows, listed, strict=True):
                if m.max_acceleration is not None:
                    row["acceleration_time"] = np.nan
                elif m.acceleration_time is not None:
                    row["max_acceleration"] = np.nan
    else:
        rows = [base, {**base, "length": -np.asarray(default_length)}]

    def accel(row):
        a = np.where(np.isnan(row["max_acceleration"]),
                     row["speed"] / row["acceleration_time"], row["max_acceleration"])
        return np.where(np.isnan(a), acceleration, a)

    def column(name, rows=rows):
        return np.stack(np.broadcast_arrays(*(np.asarray(r[name], dtype=float)
                                              for r in rows)), axis=-1)

    jerk = np.where(np.isnan(p["operation.jerk"]), np.inf, p["operation.jerk"])
    return Moves(length=column("length"), speed=column("speed"),
                 acceleration=np.stack(np.broadcast_arrays(*(accel(r) for r in rows)), -1),
                 jerk=np.asarray(jerk)[..., None], dwell=column("dwell"),
                 # a normal force on the guides (a cutting moment's) adds mu N of friction to
                 # the constant-speed segment's axial load
                 axial_load=column("axial_load") + np.asarray(
                     p["operation.guide_friction"] * p["operation.normal_force"])[..., None],
                 payload=column("payload"))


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


def followed_loads(moves: Moves, ax: Axis, two_mass, ctrl) -> CycleLoads:
    """The cycle of ``moves`` as the closed loop of ``two_mass`` and ``ctrl`` follows it
    (:mod:`feeddrive.model.servo_lag`), through the same load chain as :func:`cycle_loads`:
    each sample a piece of constant acceleration at its ends and 3 Gauss nodes. The points'
    ``segment`` is the profile's segment each sample starts in, one row per design."""
    from .servo_lag import followed_segments

    seg = move_segments(moves)
    g = GRAVITY * np.sin(ax.inclination)
    pieces, start, batch = followed_segments(seg, two_mass, ctrl,
                                             ((ax.table_mass - ax.counterweight) * g, g))
    n = pieces.duration.shape[0]
    dt = np.asarray(seg.duration, dtype=float)
    flat_ax = Axis(**{f.name: np.broadcast_to(np.asarray(getattr(ax, f.name)),
                                              batch).reshape(n) for f in fields(ax)})
    values, (_, pieces_per, points) = _group(pieces, flat_ax, 0)
    tau, weight, f, ts, tm, speed, acc = values
    per_point = pieces_per * points
    seg_start = np.broadcast_to(np.cumsum(dt, axis=-1) - dt, batch + dt.shape[-1:]).reshape(n, -1)
    t_k = np.arange(start.shape[-1]) * float(np.max(ctrl.sampling_period))
    offset = t_k - np.take_along_axis(seg_start, start, axis=-1)
    segment = np.repeat(start, per_point, axis=-1)
    omega = speed / flat_ax.lead_ratio[:, None] * flat_ax.ratio[:, None]
    out = {"segment": segment, "time": np.repeat(offset, per_point, axis=-1) + tau,
           "weight": weight, "speed": speed, "acceleration": acc, "force": f,
           "screw_torque": ts, "motor_torque": tm, "motor_speed": omega}
    return CycleLoads(segments=seg, **{k: v.reshape(batch + v.shape[-1:])
                                       for k, v in out.items()})


def sizing_loads(p, ax: Axis, moves: Moves, two_mass=None, ctrl=None) -> list[tuple]:
    """The cycle's loads by ``operation.sizing_source``: [(loads, where)] with ``where`` the
    designs they are for (True: all), the profile's and, where asked and ``two_mass`` and
    ``ctrl`` are given, the closed loop's."""
    source = np.asarray(p.get("operation.sizing_source", "profile"))
    closed = source == "closed_loop"
    if not closed.any() or two_mass is None:
        return [(cycle_loads(moves, ax), True)]
    followed = (followed_loads(moves, ax, two_mass, ctrl), closed)
    return [followed] if closed.all() else [(cycle_loads(moves, ax), ~closed), followed]


@dataclass(frozen=True)
class SizingMetrics:
    """The sizing metrics of a batch, SI units (NaN where an input is not given); the keys of
    ``analysis.metric_table`` that end in a unit are these values in it."""

    peak_torque: np.ndarray
    rms_torque: np.ndarray
    peak_torque_ratio: np.ndarray
    rms_torque_ratio: np.ndarray
    inertia_ratio: np.ndarray
    load_inertia: np.ndarray
    motor_speed_ratio: np.ndarray
    screw_speed_ratio: np.ndarray
    critical_speed_ratio: np.ndarray
    dn_ratio: np.ndarray
    buckling_safety: np.ndarray
    static_safety: np.ndarray
    max_axial_load: np.ndarray
    mean_axial_load: np.ndarray
    life_rev: np.ndarray
    life_h: np.ndarray
    friction_torque: np.ndarray
    holding_torque: np.ndarray
    brake_safety: np.ndarray
    regen_energy: np.ndarray
    regen_power: np.ndarray
    peak_regen_power: np.ndarray
    regen_energy_ratio: np.ndarray
    braking_power_ratio: np.ndarray
    cycle_time: np.ndarray


def rated_life_hours(rating, load_factor, mean_load, mean_rpm):
    """L10 life in hours: L = (C_a / (f_w F_m))^3 10^6 revolutions at n_m rpm,
    L_h = L / (60 n_m). C_a and F_m in N."""
    return (rating / (load_factor * mean_load)) ** 3 * 1e6 / (60 * mean_rpm)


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


def _available_torque(p, omega) -> np.ndarray:
    """The motor's peak torque at speed ``omega`` [rad/s]: its curve where given (0 beyond
    the curve's last speed), else ``motor.peak_torque``."""
    curves = p.get("motor.peak_torque_curve")
    flat = np.zeros(np.shape(omega)) + np.asarray(p["motor.peak_torque"], dtype=float)[..., None]
    if curves is None:
        return flat
    curves = np.asarray(curves, dtype=object)
    out = flat
    if curves.ndim == 0:
        curve = curves.item()
        if curve is None:
            return flat
        speeds, torques = np.asarray(curve, dtype=float).T
        return np.interp(np.abs(omega), speeds, torques, right=0.0)
    for curve in set(curves.ravel()) - {None}:  # one pass per distinct motor
        rows = np.array([c == curve for c in curves.ravel()]).reshape(curves.shape)
        speeds, torques = np.asarray(curve, dtype=float).T
        at = np.broadcast_to(rows[..., None], np.shape(out))
        out = np.where(at, np.interp(np.abs(omega), speeds, torques, right=0.0), out)
    return out


def sizing_metrics(p, mech_critical_speed, buckling_load, acceleration, two_mass=None,
                   ctrl=None) -> SizingMetrics:
    """Every sizing check of a batch ``p`` (dotted key -> array).

    ``mech_critical_speed`` [m/s] and ``buckling_load`` [N] are Eqs. 21-22 of the mechanics
    (on the root diameter where given); ``acceleration`` [m/s^2] is the axis's when the
    operation gives no ramp of its own. ``two_mass`` and ``ctrl``, the batch's plant and
    controller, size the designs of ``operation.sizing_source = "closed_loop"`` on the
    motion of their closed loop (:func:`followed_loads`).
    """
    ax = axis_of(p)
    moves = moves_of(p, acceleration)
    parts = [(_sized(p, ax, moves, loads, mech_critical_speed, buckling_load), where)
             for loads, where in sizing_loads(p, ax, moves, two_mass, ctrl)]
    if len(parts) == 1:
        return parts[0][0]
    (profile, _), (followed, closed) = parts
    return SizingMetrics(**{f.name: np.where(closed, getattr(followed, f.name),
                                             getattr(profile, f.name)) for f in fields(profile)})


def _sized(p, ax: Axis, moves: Moves, loads: CycleLoads, mech_critical_speed,
           buckling_load) -> SizingMetrics:
    """The sizing checks of the cycle's ``loads``."""
    cycle_time = np.sum(loads.segments.duration, axis=-1)
    f_max = np.max(np.abs(loads.force), axis=-1)
    return SizingMetrics(
        **_torques(p, loads, cycle_time), **_life(p, loads, cycle_time),
        **_speeds(p, ax, moves, mech_critical_speed), **_regeneration(p, loads, cycle_time),
        **_holding(p, ax, moves),
        buckling_safety=buckling_load / f_max,
        static_safety=p["screw.static_load_rating"] / f_max,
        max_axial_load=f_max, friction_torque=_friction_torque(p, ax), cycle_time=cycle_time)


def _torques(p, loads: CycleLoads, cycle_time) -> dict[str, np.ndarray]:
    """Peak and RMS motor torque, and their ratios to the motor's limits."""
    tm = loads.motor_torque
    rms = np.sqrt(np.sum(tm**2 * loads.weight, axis=-1) / cycle_time)
    available = _available_torque(p, loads.motor_speed)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(tm == 0, 0.0, np.abs(tm) / available)
    return {"peak_torque": np.max(np.abs(tm), axis=-1), "rms_torque": rms,
            "peak_torque_ratio": np.max(ratio, axis=-1),
            "rms_torque_ratio": rms / p["motor.rated_torque"]}


def _life(p, loads: CycleLoads, cycle_time) -> dict[str, np.ndarray]:
    """F_m (per direction without preload) and the L10 life in revolutions and hours."""
    spectrum = _spectrum(p)
    if spectrum is not None:  # the makers' load table instead of the cycle
        f_m, rpm = spectrum
        life_rev = (p["screw.dynamic_load_rating"] / (p["operation.load_factor"] * f_m)) ** 3 \
            * 1e6
        return {"mean_axial_load": f_m, "life_rev": life_rev, "life_h": life_rev / (60.0 * rpm)}
    preloaded = ~np.isnan(p["screw.preload"]) & (np.nan_to_num(p["screw.preload"]) > 0)
    f_m = mean_load(loads, preloaded)
    life_rev = (p["screw.dynamic_load_rating"] / (p["operation.load_factor"] * f_m)) ** 3 * 1e6
    screw_rev = np.sum(loads.weight * np.abs(loads.speed), axis=-1) / p["screw.lead"]
    return {"mean_axial_load": f_m, "life_rev": life_rev,
            "life_h": life_rev / (60.0 * (60.0 * screw_rev / cycle_time))}


def _spectrum(p) -> tuple[float, float] | None:
    """F_m [N] and the mean speed n_m [rpm] of ``operation.load_spectrum`` (the makers' rule:
    F_m = (sum F_i^3 n_i q_i / sum n_i q_i)^(1/3), n_m = sum n_i q_i), None without one."""
    held = p.get("operation.load_spectrum")
    rows = held.item() if held is not None and np.ndim(held) == 0 else None
    if not rows:
        return None
    f, n, q = (np.array(col, dtype=float) for col in zip(*rows, strict=True))
    rpm = n * 60.0 / (2.0 * np.pi)
    return float(np.cbrt(np.sum(f**3 * rpm * q) / np.sum(rpm * q))), float(np.sum(rpm * q))


def _speeds(p, ax: Axis, moves: Moves, critical_speed) -> dict[str, np.ndarray]:
    """Motor and screw speed ratios at the cycle's top rapid speed, and the load inertia."""
    v_max = np.max(np.abs(moves.speed), axis=-1)
    screw_rps = v_max / p["screw.lead"]
    pcd = np.where(np.isnan(p["screw.pitch_circle_diameter"]), p["screw.diameter"],
                   p["screw.pitch_circle_diameter"])
    j_load = ((ax.screw_side_inertia + (ax.table_mass + p["operation.payload"]
                                        + ax.counterweight) * ax.lead_ratio**2) / ax.ratio**2
              + ax.motor_side_inertia - p["motor.inertia"])
    critical = v_max / (0.8 * critical_speed)
    dn = 2 * np.pi * screw_rps * pcd / p["screw.dn_limit"]
    return {"motor_speed_ratio": screw_rps * 2 * np.pi * ax.ratio / p["motor.max_speed"],
            # the larger of the two that exist: no DN limit leaves the critical speed's
            "screw_speed_ratio": np.fmax(critical, dn),
            "critical_speed_ratio": critical, "dn_ratio": dn,
            "inertia_ratio": j_load / p["motor.inertia"], "load_inertia": j_load}


def _regeneration(p, loads: CycleLoads, cycle_time) -> dict[str, np.ndarray]:
    """Energy back to the drive per cycle (less the winding's loss), its mean and peak power,
    and their ratios to what the drive absorbs."""
    tm = loads.motor_torque
    rate = np.maximum(-tm * loads.motor_speed - _winding_loss(p, tm), 0.0)
    energy = rate * loads.weight
    move = loads.segment // SEGMENTS_PER_MOVE  # (points,), or a row per design
    per_move = np.stack([np.sum(np.where(move == m, energy, 0.0), axis=-1)
                         for m in range(int(move.max()) + 1)], axis=-1)
    regen = np.sum(energy, axis=-1)
    return {"regen_energy": regen, "regen_power": regen / cycle_time,
            "peak_regen_power": np.max(rate, axis=-1),
            "regen_energy_ratio": np.max(per_move, axis=-1) / p["amplifier.regen_energy"],
            "braking_power_ratio": regen / cycle_time / p["amplifier.braking_power"]}


def _holding(p, ax: Axis, moves: Moves) -> dict[str, np.ndarray]:
    """The motor torque that holds the axis at rest against gravity, with the heaviest
    payload of the cycle (the load driving the screw back: eta', eta_t), and the brake's
    margin over it."""
    payload = np.maximum(np.max(moves.payload, axis=-1), p["operation.payload"])
    holding = (np.abs(ax.gravity_force(payload)) * ax.lead_ratio * ax.reverse_efficiency
               * ax.transmission_efficiency / ax.ratio)
    return {"holding_torque": holding, "brake_safety": p["motor.brake_torque"] / holding}


def _winding_loss(p, torque):
    """The copper loss 3 I^2 R of a three-phase winding at torque ``torque`` [W]: I = T / K_t
    the phase current (A rms, K_t per A rms), R the resistance per phase; 0 without
    motor.resistance."""
    resistance = np.nan_to_num(np.asarray(p["motor.resistance"], dtype=float), nan=0.0)
    return 3.0 * (torque / np.asarray(p["motor.torque_constant"], dtype=float)[..., None]) ** 2 \
        * resistance[..., None]


def _friction_torque(p, ax: Axis):
    """The motor torque at constant speed forward with no axial load [N m]."""
    mass = ax.table_mass + p["operation.payload"]
    f = (ax.guide_friction * mass * GRAVITY * np.cos(ax.inclination) + ax.guide_resistance
         + (mass - ax.counterweight) * GRAVITY * np.sin(ax.inclination))
    at_screw = np.where(f > 0, f * ax.lead_ratio / ax.efficiency,
                        f * ax.lead_ratio * ax.reverse_efficiency) + ax.drag_torque
    return np.where(at_screw > 0, at_screw / (ax.ratio * ax.transmission_efficiency),
                    at_screw * ax.transmission_efficiency / ax.ratio)

