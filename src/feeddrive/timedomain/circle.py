"""The circular test (Section 5.2, Figs. 17-18) on the simulator.

The circle starts at angle 0 on the +x axis about the origin, accelerates tangentially at
``operation.max_acceleration`` to the feed, runs the requested revolutions (accelerating and
decelerating within them), decelerates to rest and is held for a short settle. Deviations are
evaluated on the constant-feed part, after the linear closed loop's transient has decayed to
1e-6 (from its pole radius), as ISO 230-4 evaluates a steady pass:

* F, radial deviation about the programmed centre (max and min);
* G, circular deviation: the radial band about the least-squares centre;
* H, hysteresis: the largest radial difference between a ccw and a cw pass at the same angle.

The steps: :func:`circle_command` -> the simulator (:func:`~.simulate.simulated`, the arrays
of :func:`simulate_axes`) -> ISO 230-4 statistics -> one Dataset over (pair, direction, time)
with each pair's summary. See docs/simulation.md.
"""

from __future__ import annotations

import math
import warnings
from typing import Literal

import numpy as np
import xarray as xr

from ..analysis.metrics import circle_metrics, pole_radius
from ..design.batch import designs_batch
from ..design.schema import Design
from ..errors import DesignError
from ..model.controller import controller_from_values
from ..model.plant import build_plant
from . import _kernel
from .simulate import simulated

__all__ = ["LARGE_SAMPLES", "MAX_SAMPLES", "SUMMARY", "Direction", "circle_command",
           "circular_tests"]

#: a circular test longer than this (samples per axis) says so before it runs
LARGE_SAMPLES = 500_000
#: and one longer than this is refused: no feed-drive test needs hours of motion
MAX_SAMPLES = 5_000_000

Direction = Literal["ccw", "cw", "both"]

#: per-pair summary variables: name -> (units, long_name)
SUMMARY = {
    "circular_deviation_m": ("m", "ISO 230-4 circular deviation G"),
    "radial_deviation_max_m": ("m", "ISO 230-4 radial deviation F, max"),
    "radial_deviation_min_m": ("m", "ISO 230-4 radial deviation F, min"),
    "mean_radius_error_m": ("m", "mean radius error of the steady pass"),
    "hysteresis_m": ("m", "ISO 230-4 hysteresis H (ccw against cw)"),
    "predicted_radius_error_m": ("m", "radius error of the linear loop (Eq. 18)"),
    "peak_command_v": ("V", "largest controller output of the simulated test, ramps included"),
    "predicted_max_command_v": ("V", "command of the steady circle of the linear loop "
                                "(Eq. 28a, evaluate's max_command_v)"),
    "max_command_v": ("V", "the same as peak_command_v (kept for scripts; not Eq. 28a)"),
    "saturated": ("1", "the controller output exceeded amplifier.max_command"),
    "stable": ("1", "the loop is stable and no axis diverged"),
    "diverged": ("1", "the following error exceeded the bound; the run was stopped there"),
    "peak_torque_x_nm": ("N*m", "largest motor torque of the x axis"),
    "peak_torque_y_nm": ("N*m", "largest motor torque of the y axis"),
}


def circle_command(radius: float, feed: float, accel: float, revolutions: float,
                   sampling_period: float, settle: float = 0.05):
    """Arc length per sample of the circular test's trapezoidal feed profile.

    Parameters
    ----------
    radius : float
        R_i [m].
    feed : float
        v [m/s].
    accel : float
        The ramps' tangential acceleration [m/s^2].
    revolutions : float
        Turns at the constant feed.
    sampling_period : float
        T_s [s].
    settle : float
        Time [s] at rest after the ramp down.

    Returns
    -------
    tuple of ndarray
        ``(t, s, steady)``: the sample times [s], the arc length [m] and the mask of the
        constant-feed part.
    """
    if radius <= 0:
        raise DesignError("operation.circle_radius", f"must be > 0, got {radius}")
    if feed <= 0:
        raise DesignError("operation.feed", f"must be > 0, got {feed}")
    if revolutions <= 0:
        raise DesignError("revolutions", f"must be > 0, got {revolutions}")
    length = 2 * math.pi * radius * revolutions
    t_a = feed / accel
    s_a = feed**2 / (2 * accel)
    if 2 * s_a > length:
        raise DesignError("operation.max_acceleration",
                          f"{accel:g} m/s^2 is too low to reach the feed {feed:g} m/s within "
                          f"{revolutions:g} revolution(s) of radius {radius:g} m")
    t_c = (length - 2 * s_a) / feed
    total = 2 * t_a + t_c + settle
    n = int(math.ceil(total / sampling_period)) + 1
    if n > MAX_SAMPLES:
        raise DesignError("operation.circle_radius", f"the test would be {n:,} samples "
                          f"({total:,.0f} s of motion at {sampling_period:g} s): more than "
                          f"{MAX_SAMPLES:,}; check the radius ({radius:g} m), the feed "
                          f"({feed:g} m/s) and the revolutions ({revolutions:g})")
    if n > LARGE_SAMPLES:
        warnings.warn(f"simulating {n:,} samples per axis ({total:,.1f} s of motion): this takes "
                      "a while", UserWarning, stacklevel=3)
    t = np.arange(n) * sampling_period
    s, steady = _arc(t, feed, accel, length)
    return t, s, steady


def _arc(t: np.ndarray, feed: float, accel: float, length: float):
    """Arc length [m] at the times ``t`` of the trapezoidal profile, and its constant-feed
    mask."""
    t_a, s_a = feed / accel, feed**2 / (2 * accel)
    t_c = (length - 2 * s_a) / feed
    s = np.where(t < t_a, 0.5 * accel * t**2,
                 np.where(t < t_a + t_c, s_a + feed * (t - t_a),
                          np.where(t < 2 * t_a + t_c,
                                   length - 0.5 * accel * np.maximum(2 * t_a + t_c - t, 0) ** 2,
                                   length)))
    return s, (t >= t_a) & (t < t_a + t_c)


def circular_tests(pairs: list[tuple[Design, Design]], *, radius: float | None = None,
                   feed: float | None = None, revolutions: float = 1.0,
                   direction: Direction = "ccw", friction: bool = True,
                   substeps: int | None = None, seed: int = 0,
                   bound: float | None = None) -> xr.Dataset:
    """Circular tests of several (x design, y design) pairs, all in one batched simulation.

    Parameters
    ----------
    pairs : list of (Design, Design)
        The x and y axis of each test. Axes may sample at different periods (and have
        different computation delays) when the longest period is a whole multiple of each
        other one: each runs at its own rate, and all are evaluated at the longest period's
        instants.
    radius, feed : float, optional
        Circle radius [m] and feed [m/s]; default: the first x design's ``operation`` values.
    revolutions : float
        Revolutions of the programmed circle, including the acceleration and deceleration.
    direction : {"ccw", "cw", "both"}
        "both" runs both senses and gives the hysteresis H.
    friction : bool
        Whether the designs' friction acts.
    substeps : int, optional
        Plant sub-steps per sample (see :func:`simulate_axes`).
    seed : int
        Seed of the measurement noise.
    bound : float, optional
        Following error [m] past which an axis stops; default half the radius.

    Returns
    -------
    xarray.Dataset
        Over (pair, direction, time): the commanded and measured ``x_ref_m``, ``y_ref_m``,
        ``x_m``, ``y_m`` and ``radial_error_m``; ``angle_rad`` (direction, time); each pair's
        steady window ``steady`` (pair, time); and per pair the :data:`SUMMARY` variables (NaN
        where there is no steady pass to evaluate). Attributes: ``radius_m``, ``feed_m_s``,
        ``revolutions``, ``direction``, ``friction``.
    """
    if direction not in ("ccw", "cw", "both"):
        raise DesignError("direction", f"expected ccw, cw or both, got {direction!r}")
    dirs = ["ccw", "cw"] if direction == "both" else [direction]
    base = pairs[0][0]
    r = radius if radius is not None else base.operation.circle_radius
    v = feed if feed is not None else base.operation.feed
    accel = base.operation.max_acceleration or v**2 / r
    designs = [d for dx, dy in pairs for _ in dirs for d in (dx, dy)]
    period = _time_base(designs)
    t, s, steady = circle_command(r, v, accel, revolutions, period)
    sign = np.where(np.array(dirs)[:, None] == "ccw", 1.0, -1.0)
    angle = sign * s / r
    rows = _rows(angle, r, len(pairs))
    linear = _linear_facts(pairs)
    steady = _steady_windows(steady, linear["pole_radius"])
    length = 2 * math.pi * r * revolutions

    def commands(t_group: np.ndarray) -> np.ndarray:
        if t_group.size == t.size:
            return rows
        return _rows(sign * _arc(t_group, v, accel, length)[0] / r, r, len(pairs))

    sim = _simulate_groups(designs, t, commands, dict(
        substeps=substeps, seed=seed, friction=friction,
        bound=bound if bound is not None else 0.5 * r))
    traces = _traces(sim, rows, angle, steady, r, len(pairs), len(dirs))
    summaries = _summaries(traces, sim, linear, pairs, len(dirs))
    return _dataset(traces, summaries, t, angle, dirs, attrs=dict(
        radius_m=r, feed_m_s=v, revolutions=revolutions, direction=direction,
        friction=int(friction)))


def _rows(angle: np.ndarray, r: float, n_pairs: int) -> np.ndarray:
    """The axes' position commands [m], ordered pair, direction, (x, y): (axes, samples)."""
    xy = r * np.stack([np.cos(angle), np.sin(angle)], axis=1)  # (directions, 2, samples)
    return np.broadcast_to(xy, (n_pairs,) + xy.shape).reshape(-1, angle.shape[-1])


def _time_base(designs: list[Design]) -> float:
    """The evaluation's sampling period: the longest of the designs'. Each other period must
    divide it a whole number of times, so every axis is sampled at the evaluation's times."""
    periods = sorted({d.controller.sampling_period for d in designs})
    longest = periods[-1]
    for p in periods[:-1]:
        ratio = longest / p
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise DesignError("controller.sampling_period", f"the axes sample at {p:g} s and "
                              f"{longest:g} s: one must divide the other a whole number of "
                              "times, so that both are measured at the same instants")
    return longest


def _simulate_groups(designs: list[Design], t: np.ndarray, commands, options: dict):
    """Simulate the axes in one batch per (sampling period, computation delay), each group
    at its own rate on ``commands(t_group)``; return the traces at the times ``t`` and the
    per-axis peaks taken over each group's every sample."""
    keys = [(d.controller.sampling_period, d.controller.computation_delay) for d in designs]
    n = t.size
    out = {"position_m": None, "diverged": np.empty(len(designs), bool),
           "raw_peak": np.empty(len(designs)), "command_peak": np.empty(len(designs)),
           "torque_per_volt_nm_per_v": np.empty(len(designs))}
    groups = list(dict.fromkeys(keys))
    if len(groups) > 1:
        out["position_m"] = np.empty((len(designs), n))
    for key in groups:
        idx = [i for i, k in enumerate(keys) if k == key]
        step = int(round((t[1] - t[0]) / key[0])) if n > 1 else 1
        t_group = np.arange((n - 1) * step + 1) * key[0]
        whole = len(idx) == len(designs)  # one group: no copy of the commands or traces
        rows = commands(t_group)
        run = simulated([designs[i] for i in idx], rows if whole else rows[idx],
                        traces=("position_m",), **options)
        if whole:
            out["position_m"] = run.traces["position_m"]
        else:
            out["position_m"][idx] = run.traces["position_m"][:, ::step]
        out["diverged"][idx] = run.diverged
        out["raw_peak"][idx] = run.peaks["raw_command_v"]
        out["command_peak"][idx] = run.peaks["command_v"]
        out["torque_per_volt_nm_per_v"][idx] = run.params.two_mass.torque_per_volt
    return out


def _linear_facts(pairs) -> dict[str, np.ndarray]:
    """Eq. 12 and Eqs. 18, 28a of each pair's axes, (pairs, 2) arrays, from one batch: the
    closed-loop poles and the response at the circle's frequency, nothing else of an
    evaluation (NaN for an unstable axis, as :func:`feeddrive.evaluate` gives them)."""
    unique = list({id(d): d for pair in pairs for d in pair}.values())
    batch = designs_batch(unique)
    n = len(unique)
    _, plant = build_plant(batch.values, batch.reference_diameter)
    plant = plant.broadcast_to((n,))
    ctrl = controller_from_values(batch.values).broadcast_to((n,))
    _, radius = pole_radius(plant, ctrl)
    p = {k: np.broadcast_to(batch.values[k], (n,)) for k in ("operation.circle_radius",
                                                             "operation.feed")}
    circle = circle_metrics(plant, ctrl, p["operation.circle_radius"], p["operation.feed"])
    stable = radius < 1.0
    linear = {"pole_radius": radius, "stable": stable,
              **{k: np.where(stable, circle[k], np.nan) for k in ("radius_error_m",
                                                                  "max_command_v")}}
    row = {id(d): i for i, d in enumerate(unique)}
    index = np.array([[row[id(dx)], row[id(dy)]] for dx, dy in pairs])
    return {k: linear[k][index] for k in ("pole_radius", "stable", "radius_error_m",
                                          "max_command_v")}


def _steady_windows(steady: np.ndarray, pole_radius: np.ndarray) -> np.ndarray:
    """(pairs, samples): each pair's steady pass starts once its own slowest closed-loop pole
    has decayed to 1e-6, so a pair's summary does not depend on the other designs of the
    batch."""
    worst = pole_radius.max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        skip = np.where((worst > 0) & (worst < 1), np.ceil(np.log(1e-6) / np.log(worst)), 0)
    k = np.arange(steady.size)
    return steady[None, :] & (k[None, :] >= int(np.argmax(steady)) + skip[:, None])


def _traces(sim: dict, rows: np.ndarray, angle, steady, r: float, n_pairs: int,
            n_dirs: int) -> dict[str, np.ndarray]:
    """The simulated axes as (pair, direction, time) arrays, and ``steady`` (pair, time),
    named as in :data:`_TRACES`; axes are ordered pair, direction, (x, y)."""
    shape = (n_pairs, n_dirs, 2, -1)
    pos = sim["position_m"].reshape(shape)
    ref = rows.reshape(shape)
    x_m, y_m = pos[:, :, 0], pos[:, :, 1]
    return {"x_ref_m": ref[:, :, 0], "y_ref_m": ref[:, :, 1], "x_m": x_m, "y_m": y_m,
            "radial_error_m": np.hypot(x_m, y_m) - r, "steady": steady}


#: the circular test's traces: name -> (dimensions, units, long_name)
_TRACES = {
    "x_ref_m": (("pair", "direction", "time"), "m", "commanded x"),
    "y_ref_m": (("pair", "direction", "time"), "m", "commanded y"),
    "x_m": (("pair", "direction", "time"), "m", "measured x (table position)"),
    "y_m": (("pair", "direction", "time"), "m", "measured y (table position)"),
    "radial_error_m": (("pair", "direction", "time"), "m", "radial error about the centre"),
    "angle_rad": (("direction", "time"), "rad", "programmed angle"),
    "steady": (("pair", "time"), "1", "samples of the evaluated steady pass"),
}


def _dataset(traces: dict, summaries: dict, t: np.ndarray, angle: np.ndarray,
             dirs: list[str], attrs: dict) -> xr.Dataset:
    """The circular tests' Dataset, built once: the traces, the angle, the summaries."""
    values = {**traces, "angle_rad": angle}
    data = {k: (dims, values[k], {"units": units, "long_name": name})
            for k, (dims, units, name) in _TRACES.items()}
    data.update(summaries)
    return xr.Dataset(data, attrs=attrs,
                      coords={"time": ("time", t, {"units": "s", "long_name": "time"}),
                              "direction": ("direction", dirs)})


def _summaries(traces: dict, sim: dict, linear, pairs, n_dirs: int) -> dict:
    """The per-pair summary variables of :data:`SUMMARY` (``traces``: :func:`_traces`')."""
    n_pairs = len(pairs)
    shape = (n_pairs, n_dirs, 2)
    diverged = sim["diverged"].reshape(shape).any(axis=(1, 2))
    raw = sim["raw_peak"].reshape(shape).max(axis=(1, 2))
    torque = (sim["command_peak"] * sim["torque_per_volt_nm_per_v"]).reshape(shape).max(axis=1)
    stable_lin = linear["stable"].all(axis=1)
    stable = stable_lin & ~diverged
    stats = _iso230(traces, stable, compiled=_kernel.use_compiled(int(np.size(traces["x_m"]))))
    limit = np.array([min(dx.amplifier.max_command, dy.amplifier.max_command) for dx, dy in pairs])
    values = {**stats,
              "predicted_radius_error_m": np.where(stable_lin,
                                                   linear["radius_error_m"].mean(axis=1), np.nan),
              "predicted_max_command_v": np.where(stable_lin,
                                                  linear["max_command_v"].max(axis=1), np.nan),
              "peak_command_v": raw, "max_command_v": raw, "saturated": raw > limit,
              "stable": stable,
              "diverged": diverged, "peak_torque_x_nm": torque[:, 0],
              "peak_torque_y_nm": torque[:, 1]}
    return {k: ("pair", v, {"units": SUMMARY[k][0], "long_name": SUMMARY[k][1]})
            for k, v in values.items()}


def _iso230(traces, stable: np.ndarray, compiled: bool = True) -> dict[str, np.ndarray]:
    """ISO 230-4 F and G on the first direction's steady pass (and H with both directions),
    for every pair at once; NaN for a pair with no steady pass. ``traces``: the circular
    tests' Dataset, or :func:`_traces`' arrays. ``compiled`` takes the numba pass where numba
    is installed; the numpy one is the reference."""
    x_m, y_m = np.asarray(traces["x_m"]), np.asarray(traces["y_m"])
    radial, steady = np.asarray(traces["radial_error_m"]), np.asarray(traces["steady"])
    mask = steady & np.isfinite(radial[:, 0]) & stable[:, None]
    if compiled and _kernel.AVAILABLE:  # one pass per trace
        s = _kernel.circle_statistics(x_m, y_m, radial, mask)
        stats = dict(zip(("circular_deviation_m", "radial_deviation_max_m",
                          "radial_deviation_min_m", "mean_radius_error_m"), s[:, 2:].T,
                         strict=True))
    else:
        stats = _iso230_numpy(x_m[:, 0], y_m[:, 0], radial[:, 0], mask)
    if x_m.shape[1] == 2:
        stats["hysteresis_m"] = _hysteresis(x_m, y_m, radial, steady, stable)
    evaluated = stable & mask.any(axis=1)
    return {k: np.where(evaluated, v, np.nan) for k, v in stats.items()}


def _iso230_numpy(x: np.ndarray, y: np.ndarray, radial: np.ndarray, mask: np.ndarray) -> dict:
    rad = np.where(mask, radial, np.nan)
    cx, cy = _lsq_centres(x, y, mask)
    about = np.where(mask, np.hypot(x - cx[:, None], y - cy[:, None]), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: unstable pairs
        return {"circular_deviation_m": np.nanmax(about, 1) - np.nanmin(about, 1),
                "radial_deviation_max_m": np.nanmax(rad, 1),
                "radial_deviation_min_m": np.nanmin(rad, 1),
                "mean_radius_error_m": np.nanmean(rad, 1)}


def _lsq_centres(x: np.ndarray, y: np.ndarray, mask: np.ndarray):
    """Least-squares circle centres of many traces (rows): the algebraic fit
    x^2 + y^2 = 2 a x + 2 b y + c over the masked samples, by batched normal equations whose
    moments are row dot products (no temporary per product)."""
    x0, y0 = np.where(mask, x, 0.0), np.where(mask, y, 0.0)
    r2 = x0 * x0 + y0 * y0

    def dot(a, b):
        return np.einsum("ij,ij->i", a, b)

    n_w, s_x, s_y = mask.sum(axis=1).astype(float), x0.sum(axis=1), y0.sum(axis=1)
    s_xx, s_yy, s_xy = dot(x0, x0), dot(y0, y0), dot(x0, y0)
    m = np.stack([np.stack([4 * s_xx, 4 * s_xy, 2 * s_x], -1),
                  np.stack([4 * s_xy, 4 * s_yy, 2 * s_y], -1),
                  np.stack([2 * s_x, 2 * s_y, n_w], -1)], 1)
    b = np.stack([2 * dot(r2, x0), 2 * dot(r2, y0), r2.sum(axis=1)], -1)
    ok = n_w >= 3
    m[~ok] = np.eye(3)
    sol = np.linalg.solve(m, b[..., None])[..., 0]
    return np.where(ok, sol[:, 0], np.nan), np.where(ok, sol[:, 1], np.nan)


def _hysteresis(x_m, y_m, radial, steady, stable) -> np.ndarray:
    """ISO 230-4 H for every pair: the largest radial difference of the ccw and cw passes at
    equal angle, both interpolated (periodically) onto a 0.5 degree grid. ``steady`` holds
    each pair's own window (pairs, samples)."""
    grid = np.linspace(0, 2 * np.pi, 721)[:-1]
    n = x_m.shape[0]
    rows = np.arange(n)
    curves = []
    for j in range(2):
        ang = np.mod(np.arctan2(y_m[:, j], x_m[:, j]), 2 * np.pi)
        val = radial[:, j].copy()
        ok = steady & np.isfinite(ang) & np.isfinite(val)
        good = stable & ok.any(axis=1)
        # samples outside a pair's window repeat its first sample inside (a harmless duplicate);
        # a pair with no window gets a stand-in, since all rows share one sorted abscissa
        first = np.argmax(ok, axis=1)
        ang = np.where(ok, ang, ang[rows, first][:, None])
        val = np.where(ok, val, val[rows, first][:, None])
        ang[~good] = np.linspace(0, 2 * np.pi, ang.shape[1], endpoint=False)
        val[~good] = 0.0
        order = np.argsort(ang, axis=1)
        ang, val = np.take_along_axis(ang, order, 1), np.take_along_axis(val, order, 1)
        # one increasing abscissa for all rows: row k lives on [4 pi k - 2 pi, 4 pi k + 4 pi)
        ang = np.concatenate([ang[:, -1:] - 2 * np.pi, ang, ang[:, :1] + 2 * np.pi], axis=1)
        val = np.concatenate([val[:, -1:], val, val[:, :1]], axis=1)
        shift = 8 * np.pi * rows[:, None]
        flat = np.interp((grid + shift).ravel(), (ang + shift).ravel(), val.ravel())
        curves.append((flat.reshape(n, grid.size), good))
    h = np.max(np.abs(curves[0][0] - curves[1][0]), axis=1)
    return np.where(curves[0][1] & curves[1][1], h, np.nan)
