"""The simulator's time loop compiled with numba: one loop per axis, the axes over the cores;
and the ISO 230-4 statistics of many circle traces, one pass per trace.

It is the loop of :func:`feeddrive.timedomain.simulate._run` step for step (measure, control
(Eq. 8), saturate, delay, advance exactly or in sub-steps with friction and backlash, check the
bound every 8 samples), written per axis so that numba compiles it without the per-sample
numpy calls on arrays of two that dominate the numpy loop. The numpy loop stays the reference:
``tests/test_simulate.py`` holds the two to 1e-9 on random batches. Measurement noise is drawn
by numpy beforehand in the numpy loop's order, so both paths see the same noise.

Its functions are marked ``@compiled`` where they are defined (the per-sample helpers inlined
into the time loop: numba compiles each function apart, LLVM does not inline across them, and
a call with array arguments costs reference counting on every sample), as the analysis
kernel's are (:mod:`feeddrive._compiled`). Importing this module compiles nothing and imports
no numba; the first call builds them and compiles (cached on disk by numba's ``cache=True``),
see docs/simulation.md, "Speed".
"""

from __future__ import annotations

import importlib.util
import sys
from contextlib import contextmanager

import numpy as np

from .._compiled import build, compiled
from .._compiling import announce, compile_later

__all__ = ["AVAILABLE", "COMPILE_SECONDS", "NUMPY_WHILE_COMPILING", "PARALLEL_WORK", "TRACE_NAMES",
           "circle_statistics", "run_compiled", "use_compiled"]

#: numba is a dependency, but the package works without it (the numpy loop)
AVAILABLE = importlib.util.find_spec("numba") is not None

_prange = range  # numba.prange once compiled (feeddrive._compiled.build)
_BUILT: list[bool] = []  # not empty once build has made this module's functions numba's


def _build() -> None:
    """Make this module's compiled functions numba's (compiled, or loaded from numba's cache
    at their first call), once."""
    if not _BUILT:
        build((sys.modules[__name__],), "timedomain", options=dict(cache=True, nogil=True))
        _BUILT.append(True)
#: the loop's traces, in the order of simulate.TRACES
TRACE_NAMES = ("position_m", "motor_position_m", "command_v", "raw_command_v", "velocity_m_s",
               "motor_velocity_m_s")


#: work (axis-samples) below which a compiled loop runs on the calling thread alone: on
#: these virtual machines a core whose thread has been idle can take milliseconds to start,
#: more than a short loop gains from it (docs/simulation.md, "Speed")
PARALLEL_WORK = 2**20
#: about how long a first compilation of the loop and the ISO pass takes (docs/simulation.md)
COMPILE_SECONDS = 35
#: the most work (axis-samples) that engine="auto" runs in the numpy loop while the kernels
#: are first compiled in the background: some 30 circular tests (a circle of two axes, both
#: ways, takes about 0.3 s in numpy, against half a minute to compile the loop)
NUMPY_WHILE_COMPILING = 2**20


def use_compiled(work: int) -> bool:
    """Whether engine="auto" runs the compiled loop for ``work`` axis-samples: where numba is
    installed, unless the loop is not compiled yet in this environment and the work is at most
    :data:`NUMPY_WHILE_COMPILING` (:func:`feeddrive._compiling.compile_later`)."""
    return AVAILABLE and not (work <= NUMPY_WHILE_COMPILING and compile_later("timedomain"))


@contextmanager
def _threads_for(work: int):
    """The loops inside run over every core for ``work`` axis-samples or more, else on the
    calling thread (numba's thread count is the calling thread's own setting)."""
    import numba

    if work >= PARALLEL_WORK:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


@compiled(inline=True)
def _level(v, f_c, f_s, v_s):
    return f_c + (f_s - f_c) * np.exp(-((v / v_s) ** 2))


@compiled(inline=True)
def _gap_side(d, half_gap):
    return 1 if d > half_gap else (-1 if d < -half_gap else 0)


@compiled(inline=True)
def _sign(v):
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


@compiled(inline=True)
def _measure(x, step, noise_std, noise):
    q = np.rint(x / step) * step if step > 0 else x
    return q + noise_std * noise


@compiled
def _substeps(x, u, a_h, b_h, m, h, mass, f_c, f_s, v_s, torque_lim, k_eq, half_gap, ratio,
              f_g):
    """Advance one axis over one sample in ``m`` sub-steps of h (simulate._substeps); f_g
    the constant force on the table."""
    out = x.copy()
    w = np.zeros(3)
    w[0], w[1] = u, f_g
    nxt = np.zeros(4)
    for _ in range(m):
        if half_gap > 0:
            d = out[1]
            dead = _sign(d) * max(abs(d) - half_gap, 0.0)
            corr = -k_eq * (d - dead)
            w[1], w[2] = corr + f_g, -ratio * corr
        for i in range(4):
            acc = 0.0
            for j in range(4):
                acc += a_h[i, j] * out[j]
            for j in range(3):
                acc += b_h[i, j] * w[j]
            nxt[i] = acc
        out[:] = nxt
        v = out[3]
        lim = h * _level(v, f_c, f_s, v_s) / mass
        out[3] = v - min(max(v, -lim), lim)
        vm = out[2]
        lim_m = h * torque_lim
        out[2] = vm - min(max(vm, -lim_m), lim_m)
    return out


@compiled(inline=True)
def _feedback(x_t, x_mot, nt, nm, scale_res, motor_step, noise_std, pos_motor, vel_motor):
    """(y_pos, y_vel): the measured positions fed back to the position and velocity loops."""
    meas_t = _measure(x_t, scale_res, noise_std, nt)
    meas_m = _measure(x_mot, motor_step, noise_std, nm)
    return (meas_m if pos_motor else meas_t), (meas_m if vel_motor else meas_t)


@compiled(inline=True)
def _delayed(line, delay, u):
    """Push ``u`` into the computation-delay line of length ``delay``; return what leaves."""
    if delay == 0:
        return u
    out = line[delay - 1]
    for i in range(delay - 1, 0, -1):
        line[i] = line[i - 1]
    line[0] = u
    return out


@compiled(inline=True)
def _matvec(m, v, out):
    """out = m @ v for a 4 x len(v) matrix."""
    for i in range(4):
        acc = 0.0
        for j in range(v.shape[0]):
            acc += m[i, j] * v[j]
        out[i] = acc


@compiled(inline=True)
def _held_inputs(x, u, state, lev_t, lev_m, backlash, k_eq, half_gap, ratio, f_g):
    """[x, V_s, F_table, T_motor] with the friction and contact forces of the sample's start
    and the constant force f_g on the table."""
    state[:4] = x
    state[4] = u
    state[5], state[6] = -_sign(x[3]) * lev_t + f_g, -_sign(x[2]) * lev_m
    if backlash:
        d = x[1]
        corr = -k_eq * (d - _sign(d) * max(abs(d) - half_gap, 0.0))
        state[5] += corr
        state[6] += -ratio * corr


@compiled(inline=True)
def _has_event(x, x1, guard_t, guard_m, rub_t, rub_m, backlash, half_gap):
    """A velocity near zero or reversing (where friction acts), or a backlash flank changing."""
    table = (abs(x[3]) < guard_t or _sign(x1[3]) != _sign(x[3])) and rub_t
    motor = (abs(x[2]) < guard_m or _sign(x1[2]) != _sign(x[2])) and rub_m
    return table or motor or (backlash and _gap_side(x[1], half_gap) != _gap_side(x1[1], half_gap))


@compiled(inline=True)
def _kept(traces, slot, a, k, value):
    """traces[slot, a, k] = value where the trace is kept (``slot`` >= 0)."""
    if slot >= 0:
        traces[slot, a, k] = value


@compiled(inline=True)
def _fmax(peak, v):
    """np.fmax(peak, v): the larger, a NaN ignored."""
    return v if (peak != peak or v > peak) else peak


@compiled
def _axis(a, commands, noise, noisy, open_loop, nonlinear, stribeck, backlash, bound,
          ab_t, a_h, b_h, m, h, p, traces, slots, peaks, prefix, stopped):
    """Simulate axis ``a`` over every sample (it keeps running after its stop, with u = 0,
    as the numpy loop does until every axis has stopped). Trace i goes to row ``slots[i]``
    of ``traces`` (TRACES' order; -1: not kept); the peaks of |command| and |raw command|
    to ``peaks[:, a]``, and their running values at every 8th sample (where an axis may stop)
    to ``prefix[:, a]``."""
    (kp, kf_t, inv_t, gain_e, gain_w, pole, mass, f_c, f_s, v_s, torque_lim, lev_m, guard_t,
     guard_m, rub_t, rub_m, k_eq, half_gap, ratio, scale_res, motor_step, noise_std, pos_motor,
     vel_motor, saturate, max_cmd, delay, f_g) = p
    x, x1, state, line = np.zeros(4), np.zeros(4), np.zeros(7), np.zeros(max(delay, 1))
    x[0] = 0.0 if open_loop else commands[a, 0]
    w, q, xc_prev, alive = 0.0, (x[0] + x[1] if vel_motor else x[0]), x[0], True
    peak_cmd = peak_raw = np.nan
    for k in range(commands.shape[1]):
        x_t = x[0]
        _kept(traces, slots[0], a, k, x_t)
        _kept(traces, slots[1], a, k, x_t + x[1])
        _kept(traces, slots[4], a, k, x[3])
        _kept(traces, slots[5], a, k, x[2])
        cmd = commands[a, k]
        if open_loop:
            u = cmd
        else:
            y_pos, y_vel = _feedback(x_t, x_t + x[1], noise[k, 0, a] if noisy else 0.0,
                                     noise[k, 1, a] if noisy else 0.0, scale_res, motor_step,
                                     noise_std, pos_motor, vel_motor)
            e = kp * (cmd - y_pos) + kf_t * (cmd - xc_prev) - (y_vel - q) * inv_t
            u = gain_e * e + gain_w * w
            w, q, xc_prev = pole * w + e, y_vel, cmd
        _kept(traces, slots[3], a, k, u)
        u_plant = min(max(u, -max_cmd), max_cmd) if saturate else u
        _kept(traces, slots[2], a, k, u_plant)
        peak_cmd, peak_raw = _fmax(peak_cmd, abs(u_plant)), _fmax(peak_raw, abs(u))
        if k % 8 == 0:
            prefix[0, a, k // 8], prefix[1, a, k // 8] = peak_cmd, peak_raw
        if not open_loop:
            u_plant = _delayed(line, delay, u_plant)
            if k % 8 == 0 and alive and not abs(cmd - x_t) < bound:
                alive, stopped[a] = False, k
        if not alive:
            u_plant = 0.0
        if not nonlinear:
            state[:4], state[4], state[5] = x, u_plant, f_g
            _matvec(ab_t[:, :6], state[:6], x1)
            x[:] = x1
            continue
        lev_t = _level(x[3], f_c, f_s, v_s) if stribeck else f_c
        _held_inputs(x, u_plant, state, lev_t, lev_m, backlash, k_eq, half_gap, ratio, f_g)
        _matvec(ab_t, state, x1)
        if _has_event(x, x1, guard_t, guard_m, rub_t, rub_m, backlash, half_gap):
            x[:] = _substeps(x, u_plant, a_h, b_h, m, h, mass, f_c, f_s, v_s, torque_lim,
                             k_eq, half_gap, ratio, f_g)
        else:
            x[:] = x1
    peaks[0, a], peaks[1, a] = peak_cmd, peak_raw


@compiled(parallel=True)
def _run_all(commands, noise, noisy, open_loop, nonlinear, stribeck, backlash, bound, ab_t,
             a_h, b_h, m, h, table, ints, traces, slots, peaks, prefix, stopped):
    n_axes = commands.shape[0]
    for a in _prange(n_axes):
        f = table[a]
        p = (f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9], f[10], f[11], f[12],
             f[13], ints[a, 0] != 0, ints[a, 1] != 0, f[14], f[15], f[16], f[17], f[18], f[19],
             ints[a, 2] != 0, ints[a, 3] != 0, ints[a, 4] != 0, f[20], ints[a, 5], f[21])
        _axis(a, commands, noise, noisy, open_loop, nonlinear, stribeck, backlash, bound,
              ab_t[a], a_h[a], b_h[a], m, h, p, traces, slots, peaks, prefix, stopped)


@compiled(parallel=True)
def _circle_rows(x, y, radial, d, mask, out):
    """ISO 230-4 statistics of each trace (row i, direction d) over its masked samples, in
    one pass per row: the algebraic least-squares centre (the normal equations of x^2 + y^2
    = 2 a x + 2 b y + c), then G (max - min distance about that centre) and the max, min and
    mean of ``radial``. ``out`` (rows, 6): cx, cy, G, max, min, mean; NaN for a
    row with fewer than 3 samples."""
    for i in _prange(x.shape[0]):
        m = np.zeros((3, 3))
        b = np.zeros(3)
        count = 0
        for k in range(x.shape[2]):
            if mask[i, k]:
                xv, yv = x[i, d, k], y[i, d, k]
                r2 = xv * xv + yv * yv
                m[0, 0] += 4 * xv * xv
                m[0, 1] += 4 * xv * yv
                m[1, 1] += 4 * yv * yv
                m[0, 2] += 2 * xv
                m[1, 2] += 2 * yv
                b[0] += 2 * r2 * xv
                b[1] += 2 * r2 * yv
                b[2] += r2
                count += 1
        if count < 3:
            out[i, :] = np.nan
            continue
        m[1, 0], m[2, 0], m[2, 1], m[2, 2] = m[0, 1], m[0, 2], m[1, 2], count
        c = np.linalg.solve(m, b)
        lo, hi, r_lo, r_hi, r_sum = np.inf, -np.inf, np.inf, -np.inf, 0.0
        for k in range(x.shape[2]):
            if mask[i, k]:
                dist = np.hypot(x[i, d, k] - c[0], y[i, d, k] - c[1])
                rad = radial[i, d, k]
                lo, hi = min(lo, dist), max(hi, dist)
                r_lo, r_hi, r_sum = min(r_lo, rad), max(r_hi, rad), r_sum + rad
        out[i, 0], out[i, 1], out[i, 2] = c[0], c[1], hi - lo
        out[i, 3], out[i, 4], out[i, 5] = r_hi, r_lo, r_sum / count


def circle_statistics(x: np.ndarray, y: np.ndarray, radial: np.ndarray, mask: np.ndarray,
                      direction: int = 0) -> np.ndarray:
    """:func:`_circle_rows` of one direction of (rows, directions, samples) traces, ``mask``
    (rows, samples): a (rows, 6) array. The traces are read in place, whatever their strides
    (:func:`_iso_pass`)."""
    _build()
    out = np.empty((x.shape[0], 6))
    x, y, radial = (np.asarray(v, dtype=np.float64) for v in (x, y, radial))
    with _threads_for(x.shape[0] * x.shape[2]), announce(
            "the ISO circle pass", COMPILE_SECONDS, _circle_rows):
        _iso_pass()(x, y, radial, direction, np.asarray(mask, dtype=np.bool_), out)
    return out


def _iso_pass():
    """:func:`_circle_rows` compiled (or loaded from numba's cache) once, for arrays of any
    strides, and no other way: numba would otherwise compile it again for each layout it
    meets (a single pair's traces are contiguous, a batch's are strided views of the
    positions), and a user's first large batch would pay a second compilation."""
    import numba

    _build()
    if not _circle_rows.signatures:
        f64 = numba.types.float64
        strided = numba.types.Array(f64, 3, "A")
        _circle_rows.compile((strided, strided, strided, numba.types.int64,
                              numba.types.Array(numba.types.boolean, 2, "A"),
                              numba.types.Array(f64, 2, "C")))
        _circle_rows.disable_compile()
    return _circle_rows


def run_compiled(params, models, commands: np.ndarray, seed: int, bound: float,
                 open_loop: bool, keep: tuple[str, ...] = TRACE_NAMES):
    """:func:`feeddrive.timedomain.simulate._run` by the compiled loop: the traces named in
    ``keep`` (dict of (axes, samples) arrays, NaN past a stop; the others are not stored), the
    stop indices, and the peaks of |command| and |raw_command| over the traces (dict of (axes,)
    arrays, as np.fmax over the whole trace; NaN for a trace of NaN)."""
    n_axes, n = commands.shape
    two, g = params.two_mass, params.gains
    table = np.column_stack([
        g.kp, g.kf_t, g.inv_t, g.gain_e, g.gain_w, g.pole, two.table_mass,
        params.table_coulomb, params.table_static, params.stribeck_velocity,
        params.torque_limit, params.motor_coulomb,
        *params.friction_guards(), two.equivalent_stiffness, params.half_gap,
        two.lead_ratio / two.efficiency, params.scale_resolution, params.motor_step,
        params.noise_std, params.max_command,
        np.zeros(n_axes) if params.table_force is None else params.table_force]).astype(float)
    ints = np.column_stack([params.table_static > 0, params.motor_coulomb > 0,
                            params.position_from_motor, params.velocity_from_motor,
                            params.saturate, np.full(n_axes, params.delay)]).astype(np.int64)
    noisy = bool((params.noise_std > 0).any()) and not open_loop
    noise = (np.random.default_rng(seed).standard_normal((n, 2, n_axes)) if noisy
             else np.zeros((1, 2, 1)))
    kept = [name for name in TRACE_NAMES if name in keep]
    slots = np.array([kept.index(name) if name in kept else -1 for name in TRACE_NAMES])
    traces = np.empty((len(kept), n_axes, n))
    peaks, prefix = np.empty((2, n_axes)), np.empty((2, n_axes, (n - 1) // 8 + 1))
    stopped = np.full(n_axes, n, dtype=np.int64)
    nonlinear = bool(params.nonlinear)
    # writable as well: numba compiles a loop apart for a read-only array (a broadcast view)
    commands = np.require(commands, dtype=float, requirements=["C", "W"])
    _build()
    with _threads_for(n_axes * n), announce(
            "the simulator's time loop", COMPILE_SECONDS, _run_all):
        _run_all(commands, noise, noisy, open_loop, nonlinear,
                 params.stribeck, params.backlash, float(bound),
                 np.ascontiguousarray(models.ab_t), np.ascontiguousarray(models.a_h),
                 np.ascontiguousarray(models.b_h), int(models.substeps), float(models.h), table,
                 ints, traces, slots, peaks, prefix, stopped)
    out = dict(zip(kept, traces, strict=True))
    if (stopped < n).all():  # the numpy loop ends when the last axis stops
        last = int(stopped.max())
        for name in ("command_v", "raw_command_v"):
            if name in out:
                out[name][:, last + 1:] = 0.0
        peaks = prefix[:, :, last // 8]  # the stops fall on every 8th sample
        if last + 1 < n:
            peaks = np.fmax(peaks, 0.0)  # the zeros past the last stop
    for a in np.nonzero(stopped < n)[0]:
        for name in ("position_m", "motor_position_m", "velocity_m_s", "motor_velocity_m_s"):
            if name in out:
                out[name][a, stopped[a]:] = np.nan
    return out, stopped, {"command_v": peaks[0], "raw_command_v": peaks[1]}
