"""Axis sizing beyond Part I: the makers' checks on the duty cycle's loads.

The formulas are those of ball-screw makers' selection guides and servo makers' sizing
procedures (docs/model.md, "Sizing checks"): peak and RMS torque against the motor's limits,
inertia ratio, speeds, life, static and buckling safety, regeneration, holding and brake. The
loads they read are :mod:`.loads`' (on the profile, or as the closed loop follows it: the
``operation.sizing_source``), the axis's quantities :mod:`.axis`'. Every function broadcasts
over a batch; an input that is NaN (a key the design file does not give) makes the metrics
that need it NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .axis import GRAVITY, Axis, axis_of, moves_of
from .cycle import SEGMENTS_PER_MOVE, Moves, move_segments
from .loads import CycleLoads, cycle_loads, mean_load, sampled_loads
from .servo_lag import flat_loop, followed_segments

__all__ = ["FOLLOWED_POINTS", "SizingMetrics", "followed_loads", "rated_life_hours",
           "sizing_metrics"]

def followed_loads(moves: Moves, ax: Axis, two_mass, ctrl) -> CycleLoads:
    """The cycle of ``moves`` as the closed loop of ``two_mass`` and ``ctrl`` follows it
    (:mod:`feeddrive.model.servo_lag`), through the load chain of the profile's
    (:func:`~feeddrive.model.loads.sampled_loads`)."""
    seg = move_segments(moves)
    g = GRAVITY * np.sin(ax.inclination)
    pieces, start, batch = followed_segments(seg, two_mass, ctrl,
                                             ((ax.table_mass - ax.counterweight) * g, g))
    return sampled_loads(seg, pieces, start, batch, ax, float(np.max(ctrl.sampling_period)))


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
                   ctrl=None, profile: CycleLoads | None = None) -> SizingMetrics:
    """Every sizing check of a batch ``p`` (dotted key -> array).

    ``mech_critical_speed`` [m/s] and ``buckling_load`` [N] are Eqs. 21-22 of the mechanics
    (on the root diameter where given); ``acceleration`` [m/s^2] is the axis's when the
    operation gives no ramp of its own. ``two_mass`` and ``ctrl``, the batch's plant and
    controller, size the designs of ``operation.sizing_source = "closed_loop"`` on the
    motion of their closed loop (:func:`~feeddrive.model.loads.followed_loads`).
    ``profile``: the profile's loads where the mechanics computed them already
    (``Mechanics.cycle_loads``), so the cycle is evaluated once.
    """
    ax = axis_of(p)
    moves = moves_of(p, acceleration)
    closed = np.asarray(p.get("operation.sizing_source", "profile")) == "closed_loop"
    if two_mass is None or not closed.any():
        loads = profile if profile is not None else cycle_loads(moves, ax)
        return _sized(p, ax, moves, loads, mech_critical_speed, buckling_load)
    followed = _followed_metrics(p, closed, mech_critical_speed, buckling_load, acceleration,
                                 two_mass, ctrl)
    if closed.all():
        return followed
    on_profile = _sized(p, ax, moves, profile if profile is not None else cycle_loads(moves, ax),
                        mech_critical_speed, buckling_load)
    return SizingMetrics(**{f.name: np.where(closed, getattr(followed, f.name),
                                             getattr(on_profile, f.name))
                            for f in fields(on_profile)})


#: the points of closed-loop loads held at once (a design's are 5 a sample of its cycle):
#: the designs are sized in chunks of about this many points, so that a large batch does not
#: hold them all
FOLLOWED_POINTS = 10_000_000


def _followed_metrics(p, closed, mech_critical_speed, buckling_load, acceleration, two_mass,
                      ctrl) -> SizingMetrics:
    """The sizing checks of the batch's designs of ``closed`` on their closed loop's motion
    (:func:`followed_loads`), chunk by chunk of the flattened batch (NaN elsewhere)."""
    extra = (mech_critical_speed, buckling_load, acceleration)
    batch = np.broadcast_shapes(two_mass.shape, np.shape(ctrl.kp), np.shape(closed),
                                *(np.shape(v) for v in extra),
                                *(np.shape(v) for v in p.values() if np.ndim(v) > 0))
    n = int(np.prod(batch, dtype=np.int64))

    def flat(v):
        v = np.asarray(v)
        return v if v.ndim == 0 and v.dtype == object else np.broadcast_to(v, batch).reshape(n)

    values = {k: flat(v) for k, v in p.items()}
    crit, buckling, accel = (flat(v) for v in extra)
    plant, loop = flat_loop(batch, two_mass, ctrl)
    chosen = np.flatnonzero(flat(closed))
    t_s = float(np.max(ctrl.sampling_period))
    cycle = np.sum(move_segments(moves_of(values, accel)).duration, axis=-1)
    per_design = 5 * (int(np.ceil(float(np.max(cycle)) / t_s)) + 1)
    size = max(1, FOLLOWED_POINTS // per_design)
    out: dict[str, np.ndarray] = {}
    for start in range(0, chosen.size, size):
        rows = chosen[start:start + size]
        part = {k: v if v.ndim == 0 and v.dtype == object else v[rows] for k, v in values.items()}
        ax, moves = axis_of(part), moves_of(part, accel[rows])
        loads = followed_loads(moves, ax, plant.take(rows), loop.take(rows))
        sized = _sized(part, ax, moves, loads, crit[rows], buckling[rows])
        for f in fields(sized):
            column = out.setdefault(f.name, np.full(n, np.nan))
            column[rows] = np.broadcast_to(getattr(sized, f.name), rows.shape)
    return SizingMetrics(**{k: v.reshape(batch) for k, v in out.items()})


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

