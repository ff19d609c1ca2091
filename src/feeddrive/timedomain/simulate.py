"""Time-domain simulation of the sampled servo loop, with friction, saturation and backlash.

The controller is exactly the one of :mod:`feeddrive.model.controller` (Eq. 8, the same feedback
options, integrator forms, feed-forward and computation delay; :func:`control_step`), run once
per sampling period T_s. The plant is the two-mass model of :class:`TwoMass` with two extra
inputs, a force on the table and a torque on the motor, through which the nonlinear effects act.
Between samples the controller output is held (ZOH), and the plant is advanced in ``substeps``
steps of h = T_s/substeps:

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
See docs/simulation.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..design.batch import designs_batch
from ..design.schema import Design
from ..errors import DesignError
from ..model.axis import axis_of
from ..model.controller import StepGains, control_step, controller_from_values
from ..model.drive import drive_z_batch, filter_step
from ..model.mechanics import derive
from ..model.twomass import TwoMass, zoh
from . import _kernel as compiled

__all__ = ["ENGINES", "TRACES", "AxisParameters", "DiscreteModels", "Run", "axis_parameters",
           "discrete_models", "simulate_axes", "simulated"]

_TABLE_MOTOR = [3, 2]  # state columns of v_t and v_m
#: the traces of a simulation: name -> (units, long_name)
TRACES = {
    "position_m": ("m", "table position x_t"),
    "motor_position_m": ("m", "motor-side position x_m = R theta_m"),
    "command_v": ("V", "controller output V_s after saturation"),
    "raw_command_v": ("V", "controller output V_s before saturation"),
    "velocity_m_s": ("m/s", "table velocity v_t"),
    "motor_velocity_m_s": ("m/s", "motor-side linear velocity R dtheta_m/dt"),
}


@dataclass(frozen=True)
class AxisParameters:
    """Everything the time loop needs of a batch of axes, arrays of shape (axes,)."""

    two_mass: TwoMass
    gains: StepGains
    position_from_motor: np.ndarray
    velocity_from_motor: np.ndarray
    sampling_period: float
    delay: int
    max_command: np.ndarray       # [V]
    saturate: np.ndarray          # clip V_s at max_command
    table_coulomb: np.ndarray     # F_c [N]
    table_static: np.ndarray      # F_s >= F_c [N]
    stribeck_velocity: np.ndarray  # [m/s]
    motor_coulomb: np.ndarray     # [N m]
    half_gap: np.ndarray          # half the backlash [m]
    motor_step: np.ndarray        # encoder quantum at the table [m], 0: ideal
    scale_resolution: np.ndarray  # [m], 0: ideal
    noise_std: np.ndarray         # [m]
    #: constant force on the table [N], positive forward: gravity on an inclined axis,
    #: -(M + payload - m_cw) g sin theta (docs/model.md, "Vertical axes")
    table_force: np.ndarray | None = None
    #: the drive's torque-command filters as difference equations (axes, k + 1), highest
    #: power of z first, a[:, 0] = 1; None: no filter (the current loop is a plant state)
    filter_b: np.ndarray | None = None
    filter_a: np.ndarray | None = None

    @property
    def has_drive(self) -> bool:
        """Whether the axes have a drive's filters or current loop (the numpy loop's)."""
        return self.filter_b is not None or self.two_mass.with_current_loop

    @property
    def size(self) -> int:
        return self.max_command.shape[0]

    @property
    def nonlinear(self) -> bool:
        return bool((self.table_coulomb > 0).any() or (self.table_static > 0).any()
                    or (self.motor_coulomb > 0).any() or self.backlash)

    @property
    def stribeck(self) -> bool:
        """Whether any axis has a Stribeck hump (static above Coulomb friction)."""
        return bool((self.table_static > self.table_coulomb).any())

    @property
    def backlash(self) -> bool:
        return bool((self.half_gap > 0).any())

    def friction_guards(self) -> tuple[np.ndarray, np.ndarray]:
        """(table, motor) speeds [m/s] below which friction may stop the mass within one
        sample, so that sample is sub-stepped; -1 where that friction is absent."""
        t, mass, j1 = (self.sampling_period, self.two_mass.table_mass,
                       self.two_mass.motor_side_inertia)
        guard_t = np.where(self.table_static > 0, 2 * t * self.table_static / mass
                           + np.where(self.table_static > self.table_coulomb,
                                      5 * self.stribeck_velocity, 0.0), -1.0)
        guard_m = np.where(self.motor_coulomb > 0,
                           2 * t * self.two_mass.lead_ratio * self.motor_coulomb / j1, -1.0)
        return guard_t, guard_m

    @property
    def torque_limit(self) -> np.ndarray:
        """Motor Coulomb friction as a rate of motor-side velocity, R T_c / J_1 [m/s^2]."""
        return self.two_mass.lead_ratio * self.motor_coulomb / self.two_mass.motor_side_inertia


def axis_parameters(designs: list[Design], friction: bool = True) -> AxisParameters:
    """The axes of ``designs`` as one batch (no Python loop over the axes)."""
    t_s = {d.controller.sampling_period for d in designs}
    delays = {d.controller.computation_delay for d in designs}
    if len(t_s) != 1 or len(delays) != 1:
        raise DesignError("controller.sampling_period", "all axes of one simulation share T_s "
                          "and the computation delay")
    n = len(designs)
    batch = designs_batch(designs)
    v = batch.values
    two_mass = derive(v, batch.reference_diameter).two_mass.broadcast_to((n,))
    ctrl = controller_from_values(v).broadcast_to((n,))

    def col(key, dtype=float):
        return np.broadcast_to(np.asarray(v[key], dtype=dtype), (n,)).copy()

    on = 1.0 if friction else 0.0
    f_c = on * col("friction.table_coulomb")
    f_s = on * col("friction.table_static")
    counts = col("sensors.motor_counts_per_rev")
    ratio = two_mass.lead_ratio
    filters = {}
    if ctrl.drive_num is not None:
        filters = dict(zip(("filter_b", "filter_a"),
                           drive_z_batch(ctrl.drive_num, ctrl.drive_den), strict=True))
    return AxisParameters(
        two_mass=two_mass, gains=StepGains.of(ctrl),
        position_from_motor=np.array(ctrl.position_from_motor, dtype=bool),
        velocity_from_motor=np.array(ctrl.velocity_from_motor, dtype=bool),
        sampling_period=t_s.pop(), delay=delays.pop(),
        max_command=col("amplifier.max_command"), saturate=col("amplifier.saturate", bool),
        table_coulomb=f_c,
        table_static=np.maximum(np.where(f_s > 0, f_s, f_c), f_c),  # 0 means: the Coulomb level
        stribeck_velocity=col("friction.stribeck_velocity"),
        motor_coulomb=on * col("friction.motor_coulomb"),
        half_gap=col("transmission.backlash") / 2.0,
        motor_step=np.where(counts > 0, 2 * np.pi * ratio / np.where(counts > 0, counts, 1), 0.0),
        scale_resolution=col("sensors.scale_resolution"), noise_std=col("sensors.noise_std"),
        table_force=np.broadcast_to(-axis_of(v).gravity_force(v["operation.payload"]),
                                    (n,)).astype(float), **filters)


@dataclass(frozen=True)
class DiscreteModels:
    """Exact discretisations of the plant with its three inputs [V_s, F_table, T_motor]:
    over one sample (``ab_t`` = [A_T | B_T]) and over one sub-step h (``a_h``, ``b_h``)."""

    a_t: np.ndarray
    b_t: np.ndarray
    ab_t: np.ndarray
    a_h: np.ndarray
    b_h: np.ndarray
    h: float
    substeps: int


def discrete_models(params: AxisParameters, substeps: int | None = None) -> DiscreteModels:
    """The sample and sub-step models; ``substeps`` defaults to 1 for a linear batch and 16
    when friction or backlash is on."""
    m = substeps or (16 if params.nonlinear else 1)
    t = params.sampling_period
    a, b = params.two_mass.state_space(disturbances=True)
    a_h, b_h = zoh(a, b, t / m)
    a_t, b_t = zoh(a, b, t)
    return DiscreteModels(a_t=a_t, b_t=b_t, ab_t=np.concatenate([a_t, b_t], axis=2),
                          a_h=a_h, b_h=b_h, h=t / m, substeps=m)


# --- the nonlinear elements -------------------------------------------------------------------

def _dead_zone(d: np.ndarray, half_gap: np.ndarray) -> np.ndarray:
    """The deflection the spring sees through a backlash of total width 2 half_gap."""
    return np.sign(d) * np.maximum(np.abs(d) - half_gap, 0.0)


def _gap_side(d: np.ndarray, half_gap: np.ndarray) -> np.ndarray:
    """-1, 0 or +1: in contact on one flank, inside the gap, or on the other flank."""
    return np.where(d > half_gap, 1, np.where(d < -half_gap, -1, 0))


def _level(v: np.ndarray, f_c, f_s, v_s) -> np.ndarray:
    """Coulomb + Stribeck friction level at speed v [N]."""
    return f_c + (f_s - f_c) * np.exp(-((v / v_s) ** 2))


def _table_force(params: AxisParameters) -> np.ndarray:
    """The constant force on each axis's table [N] (0 where none is given)."""
    if params.table_force is None:
        return np.zeros(params.size)
    return params.table_force


def _backlash_force(x: np.ndarray, params: AxisParameters, index=slice(None)):
    """The contact correction of a backlash: (force on the table, torque-side force)."""
    two = params.two_mass
    d = x[:, 1]
    corr = -two.equivalent_stiffness[index] * (d - _dead_zone(d, params.half_gap[index]))
    return corr, -(two.lead_ratio[index] / two.efficiency[index]) * corr


def _substeps(x: np.ndarray, u: np.ndarray, params: AxisParameters, models: DiscreteModels,
              i: np.ndarray) -> np.ndarray:
    """Advance the axes ``i`` over one sample in sub-steps of h (samples with an event).

    The linear part is exact over h; the backlash force is held per sub-step; friction acts
    as an impulse that removes at most h F / M of velocity and holds a mass at rest when that
    is enough (so there is no chatter at zero speed).
    """
    h = models.h
    mass = params.two_mass.table_mass[i]
    f_c, f_s = params.table_coulomb[i], params.table_static[i]
    v_s, torque_lim = params.stribeck_velocity[i], params.torque_limit[i]
    backlash = params.backlash
    a_h, b_h = models.a_h[i], models.b_h[i]
    inputs = np.zeros((x.shape[0], 3))
    inputs[:, 0] = u
    load = _table_force(params)[i]
    inputs[:, 1] = load
    for _ in range(models.substeps):
        if backlash:
            inputs[:, 1], inputs[:, 2] = _backlash_force(x, params, i)
            inputs[:, 1] += load
        x = np.einsum("aij,aj->ai", a_h, x) + np.einsum("aij,aj->ai", b_h, inputs)
        v = x[:, 3]
        lim = h * _level(v, f_c, f_s, v_s) / mass
        x[:, 3] = v - np.clip(v, -lim, lim)
        vm = x[:, 2]
        x[:, 2] = vm - np.clip(vm, -h * torque_lim, h * torque_lim)
    return x


class _Advance:
    """One sample of the plant: exact, or sub-stepped for the axes with an event in it."""

    def __init__(self, params: AxisParameters, models: DiscreteModels):
        self.params, self.models = params, models
        p = params
        self.stribeck, self.backlash = p.stribeck, p.backlash
        self.levels = np.column_stack([p.table_coulomb, p.motor_coulomb])
        self.guards = np.column_stack(p.friction_guards())
        self.rubbing = np.column_stack([p.table_static > 0, p.motor_coulomb > 0])
        self.n = models.a_t.shape[1]  # 4 plant states, 5 with the drive's current loop
        self.state = np.zeros((p.size, self.n + 3))

    def linear(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return (np.einsum("aij,aj->ai", self.models.a_t, x) + self.models.b_t[:, :, 0] * u[:, None]
                + self.models.b_t[:, :, 1] * _table_force(self.params)[:, None])

    def __call__(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        p = self.params
        # one exact step with the friction and backlash forces of the sample's start held...
        vel0 = x[:, _TABLE_MOTOR]  # [v_t, v_m]
        sgn = np.sign(vel0)
        if self.stribeck:
            self.levels[:, 0] = _level(vel0[:, 0], p.table_coulomb, p.table_static,
                                       p.stribeck_velocity)
        state = self.state
        n = self.n
        state[:, :n] = x
        state[:, n] = u
        state[:, n + 1:] = -sgn * self.levels  # force on the table, torque on the motor
        state[:, n + 1] += _table_force(p)
        if self.backlash:
            force, torque = _backlash_force(x, p)
            state[:, n + 1] += force
            state[:, n + 2] += torque
        x1 = np.einsum("aij,aj->ai", self.models.ab_t, state)
        # ... valid unless a velocity reverses or sticks, or the backlash gap opens or closes
        event = (((np.abs(vel0) < self.guards) | (np.sign(x1[:, _TABLE_MOTOR]) != sgn))
                 & self.rubbing).any(1)
        if self.backlash:
            event |= _gap_side(x[:, 1], p.half_gap) != _gap_side(x1[:, 1], p.half_gap)
        if event.any():
            i = np.nonzero(event)[0]
            x1[i] = _substeps(x[i], u[i], p, self.models, i)
        return x1


class _Sensors:
    """The measured positions: quantised by the encoder or scale, plus white noise."""

    def __init__(self, params: AxisParameters, seed: int):
        self.params = params
        self.rng = np.random.default_rng(seed)
        self.quantised = bool((params.motor_step > 0).any() or (params.scale_resolution > 0).any())
        self.noisy = bool((params.noise_std > 0).any())
        self.pick_pos = _picker(params.position_from_motor)
        self.pick_vel = _picker(params.velocity_from_motor)

    def _measure(self, x_true: np.ndarray, step: np.ndarray) -> np.ndarray:
        if not (self.quantised or self.noisy):
            return x_true
        q = np.where(step > 0, np.round(x_true / np.where(step > 0, step, 1.0)) * step, x_true)
        if self.noisy:
            q = q + self.params.noise_std * self.rng.standard_normal(q.shape[0])
        return q

    def __call__(self, x_table: np.ndarray, x_motor: np.ndarray):
        """(y_pos, y_vel): the positions fed back for the position and velocity loops."""
        meas_t = self._measure(x_table, self.params.scale_resolution)
        meas_m = self._measure(x_motor, self.params.motor_step)
        return self.pick_pos(meas_m, meas_t), self.pick_vel(meas_m, meas_t)


def _picker(flag: np.ndarray):
    """A selector of the motor-side (a) or table (b) value per axis, decided once."""
    if flag.all():
        return lambda a, b: a
    if not flag.any():
        return lambda a, b: b
    return lambda a, b: np.where(flag, a, b)


def _clipper(params: AxisParameters):
    """The amplifier's saturation of V_s, decided once: the identity when no axis saturates."""
    if not params.saturate.any():
        return lambda u: u
    lo, hi, on = -params.max_command, params.max_command, params.saturate
    return lambda u: np.where(on, np.clip(u, lo, hi), u)


# --- the time loop ----------------------------------------------------------------------------

#: the time loops of simulate_axes: "numba" (compiled, the default where numba is installed)
#: and "numpy" (the reference it is tested against)
ENGINES = ("auto", "numba", "numpy")


def simulate_axes(designs: list[Design], commands: np.ndarray, *, substeps: int | None = None,
                  seed: int = 0, friction: bool = True, bound: float = 1.0,
                  open_loop: bool = False, engine: str = "auto",
                  traces: Sequence[str] | None = None) -> xr.Dataset:
    """Simulate axis i of ``designs`` following ``commands[i]``, all axes in one batch.

    Parameters
    ----------
    designs : list of Design
        One design per axis; all share the sampling period and the computation delay.
    commands : array (axes, samples)
        Position commands [m], one per sample; with ``open_loop`` torque references V_s [V]
        fed straight to the amplifier (an identification experiment; the controller and the
        bound are then not used).
    substeps : int, optional
        Plant sub-steps per sample: 1 for a linear design, 16 when friction or backlash is on.
    seed : int
        Seed of the measurement noise.
    friction : bool
        Whether the designs' friction acts.
    bound : float
        Following error [m] past which an axis is frozen and reported as diverged.
    open_loop : bool
        Feed ``commands`` as V_s instead of closing the loop.
    engine : {"auto", "numba", "numpy"}
        The time loop: compiled by numba (``"auto"`` where numba is installed) or the numpy
        loop it is tested against (equal to 1e-9).
    traces : sequence of str, optional
        The traces to return, of :data:`TRACES` (default all). The compiled loop stores no
        other: a batch of 1000 circular tests needs its positions alone, a sixth of the memory.

    Returns
    -------
    xarray.Dataset
        Traces over (axis, time): ``position_m``, ``motor_position_m``, ``command_v``,
        ``raw_command_v``, ``velocity_m_s``, ``motor_velocity_m_s`` (NaN past a diverged axis's
        stop), or those asked for; per axis ``diverged``, ``stopped_at`` (sample index),
        ``torque_per_volt_nm_per_v``, and ``peak_command_v`` and ``peak_raw_command_v``, the
        largest ``|command_v|`` and ``|raw_command_v|`` over the whole trace (kept or not). The
        axes start at rest at their first command.
    """
    run = simulated(designs, commands, substeps=substeps, seed=seed, friction=friction,
                    bound=bound, open_loop=open_loop, engine=engine, traces=traces)
    return _dataset(run)


@dataclass(frozen=True)
class Run:
    """What :func:`simulated` returns: the batch's axes (``params``), the traces kept (name ->
    (axes, samples) array), the stop indices (the sample count where an axis never stopped)
    and the peaks of ``|command_v|`` and ``|raw_command_v|`` (name -> (axes,) array)."""

    params: AxisParameters
    traces: dict[str, np.ndarray]
    stopped: np.ndarray
    n_samples: int
    peaks: dict[str, np.ndarray]

    @property
    def diverged(self) -> np.ndarray:
        """Per axis: the following error exceeded the bound."""
        return self.stopped < self.n_samples


def simulated(designs: list[Design], commands: np.ndarray, *, substeps: int | None = None,
              seed: int = 0, friction: bool = True, bound: float = 1.0,
              open_loop: bool = False, engine: str = "auto",
              traces: Sequence[str] | None = None) -> Run:
    """:func:`simulate_axes`' run as arrays (a :class:`Run`), for callers that read them
    and need no Dataset of them (the circular tests); the same arguments."""
    commands = np.atleast_2d(np.asarray(commands, dtype=float))
    if len(designs) != commands.shape[0]:
        raise DesignError("commands", f"one row per design: {commands.shape[0]} rows for "
                          f"{len(designs)} designs")
    if engine not in ENGINES:
        raise DesignError("engine", f"expected one of {', '.join(ENGINES)}, got {engine!r}")
    keep = _checked_traces(traces)
    params = axis_parameters(designs, friction)
    models = discrete_models(params, substeps)
    if params.has_drive and engine == "numba":
        raise DesignError("engine", "the compiled time loop does not hold the drive yet: use "
                          "engine='numpy' (or 'auto')")
    if not params.has_drive and (engine == "numba" or (
            engine == "auto" and compiled.use_compiled(commands.shape[0] * commands.shape[1]))):
        if not compiled.AVAILABLE:
            raise DesignError("engine", "numba is not installed: use engine='numpy'")
        kept, stopped, peaks = compiled.run_compiled(params, models, commands, seed, bound,
                                                     open_loop, keep)
    else:
        every, stopped = _run(params, models, commands, seed, bound, open_loop)
        peaks = {k: _peak(every[k]) for k in ("command_v", "raw_command_v")}
        kept = {k: v for k, v in every.items() if k in keep}
    return Run(params, kept, stopped, commands.shape[1], peaks)


def _checked_traces(traces: Sequence[str] | None) -> tuple[str, ...]:
    """The names of ``traces`` (all of :data:`TRACES` for None), else a DesignError naming
    ``traces``."""
    if traces is None:
        return tuple(TRACES)
    names = (traces,) if isinstance(traces, str) else tuple(traces)
    unknown = [k for k in names if k not in TRACES]
    if unknown:
        raise DesignError("traces", f"unknown {', '.join(map(repr, unknown))}; expected some "
                          f"of {', '.join(TRACES)}")
    return names


def _peak(trace: np.ndarray) -> np.ndarray:
    """max |trace| of each row, NaN samples skipped (np.nanmax of np.abs, without the
    temporary of |trace| or nanmax's copies)."""
    return np.maximum(np.fmax.reduce(trace, axis=1), -np.fmin.reduce(trace, axis=1))


def _run(params: AxisParameters, models: DiscreteModels, commands: np.ndarray, seed: int,
         bound: float, open_loop: bool):
    """The time loop: measure, control (Eq. 8), delay, advance; every 8 samples the bound."""
    n_axes, n_samples = commands.shape
    advance = _Advance(params, models)
    step = advance if params.nonlinear else advance.linear
    sensors, clip = _Sensors(params, seed), _clipper(params)
    traces = {k: np.full((n_axes, n_samples), np.nan) for k in TRACES}
    pos, mot, vel, mvel = (traces[k] for k in ("position_m", "motor_position_m", "velocity_m_s",
                                               "motor_velocity_m_s"))
    cmd, raw = traces["command_v"], traces["raw_command_v"]
    cmd[:], raw[:] = 0.0, 0.0
    x = np.zeros((n_axes, models.a_t.shape[1]))  # with the current loop's state last
    drive = _Filters(params)
    x[:, 0] = 0.0 if open_loop else commands[:, 0]
    w, q = np.zeros(n_axes), np.where(params.velocity_from_motor, x[:, 0] + x[:, 1], x[:, 0])
    xc_prev = x[:, 0].copy()
    line = np.zeros((n_axes, params.delay))
    alive, stopped, all_alive = np.ones(n_axes, dtype=bool), np.full(n_axes, n_samples), True
    for k in range(n_samples):
        x_t, x_mot = x[:, 0], x[:, 0] + x[:, 1]
        pos[:, k], mot[:, k], vel[:, k], mvel[:, k] = x_t, x_mot, x[:, 3], x[:, 2]
        if open_loop:  # an identification experiment: V_s is given
            u = commands[:, k]
        else:
            y_pos, y_vel = sensors(x_t, x_mot)
            u, w, q, xc_prev = control_step(params.gains, w, q, xc_prev, commands[:, k],
                                            y_pos, y_vel)
        raw[:, k] = u
        cmd[:, k] = u_plant = clip(u)
        if not open_loop:
            u_plant = _delayed(line, u_plant)
            if k % 8 == 0:  # the bound is checked every 8 samples
                bad = alive & ~(np.abs(commands[:, k] - x_t) < bound)
                if bad.any():
                    alive &= ~bad
                    stopped[bad], all_alive = k, False
                    if not alive.any():
                        break
        if not all_alive:
            u_plant = np.where(alive, u_plant, 0.0)
        x = step(x, drive(u_plant))
    for a in np.nonzero(~alive)[0]:  # a stopped axis has no trace past its stop
        for name in ("position_m", "motor_position_m", "velocity_m_s", "motor_velocity_m_s"):
            traces[name][a, stopped[a]:] = np.nan
    return traces, stopped


class _Filters:
    """The drive's torque-command filters between the (delayed) command and the amplifier:
    per axis the difference equation y = b u + ... - a y ..., in the transposed direct form
    (one state per order); the identity without filters."""

    def __init__(self, params: AxisParameters):
        self.b, self.a = params.filter_b, params.filter_a
        if self.b is not None:
            self.s = np.zeros((self.b.shape[0], self.b.shape[1] - 1))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return u if self.b is None else filter_step(self.b, self.a, self.s, u)


def _delayed(line: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The computation delay: push ``u`` into the delay line and return what leaves it."""
    if line.shape[1] == 0:
        return u
    out = line[:, -1].copy()
    line[:, 1:] = line[:, :-1]
    line[:, 0] = u
    return out


def _dataset(run: Run) -> xr.Dataset:
    """:func:`simulate_axes`' Dataset of a run."""
    data = {k: (("axis", "time"), v, {"units": TRACES[k][0], "long_name": TRACES[k][1]})
            for k, v in run.traces.items()}
    for k, v in run.peaks.items():
        data[f"peak_{k}"] = ("axis", v, {"units": TRACES[k][0],
                                         "long_name": f"largest |{k}| over the run"})
    data["diverged"] = ("axis", run.diverged,
                        {"units": "1", "long_name": "following error exceeded the bound"})
    data["stopped_at"] = ("axis", run.stopped, {"units": "1", "long_name": "sample index where "
                                                "the axis was frozen (the sample count if never)"})
    data["torque_per_volt_nm_per_v"] = ("axis", run.params.two_mass.torque_per_volt,
                               {"units": "N*m/V", "long_name": "torque per volt K_t"})
    time = np.arange(run.n_samples) * run.params.sampling_period
    return xr.Dataset(data, coords={"time": ("time", time, {"units": "s", "long_name": "time"})})
