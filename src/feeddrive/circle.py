"""The circular test (Section 5.2, Figs. 17-18) and the step/ramp test, on the simulator.

The circle starts at angle 0 on the +x axis about the origin, accelerates tangentially at
``operation.max_acceleration`` to the feed, runs the requested revolutions (accelerating and
decelerating within them), decelerates to rest and is held for a short settle. Deviations are
evaluated on the constant-feed part, after the linear closed loop's transient has decayed to
1e-6 (from its pole radius), as ISO 230-4 evaluates a steady pass:

* F, radial deviation about the programmed centre (max and min);
* G, circular deviation: the radial band about the least-squares centre;
* H, hysteresis: the largest radial difference between a ccw and a cw pass at the same angle.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._errors import DesignError
from .batch import designs_batch
from .design import Design
from .evaluate import evaluate, evaluate_batch
from .simulate import simulate_axes

__all__ = ["CircleRun", "circle_command", "circular_tests", "step_test"]


def circle_command(radius: float, feed: float, accel: float, revolutions: float,
                   sampling_period: float, settle: float = 0.05):
    """Arc length s(k) [m] per sample of the trapezoidal feed profile, and the constant-feed mask."""
    if radius <= 0:
        raise DesignError("operation.circle_radius", f"must be > 0, got {radius}")
    if feed <= 0:
        raise DesignError("operation.feed", f"must be > 0, got {feed}")
    if revolutions <= 0:
        raise DesignError("--revolutions", f"must be > 0, got {revolutions}")
    length = 2 * math.pi * radius * revolutions
    t_a = feed / accel
    s_a = feed**2 / (2 * accel)
    if 2 * s_a > length:
        raise DesignError("operation.max_acceleration",
                          f"{accel:g} m/s^2 is too low to reach the feed {feed:g} m/s within "
                          f"{revolutions:g} revolution(s) of radius {radius:g} m")
    t_c = (length - 2 * s_a) / feed
    total = 2 * t_a + t_c + settle
    t = np.arange(int(math.ceil(total / sampling_period)) + 1) * sampling_period
    s = np.where(t < t_a, 0.5 * accel * t**2,
                 np.where(t < t_a + t_c, s_a + feed * (t - t_a),
                          np.where(t < 2 * t_a + t_c,
                                   length - 0.5 * accel * np.maximum(2 * t_a + t_c - t, 0) ** 2,
                                   length)))
    steady = (t >= t_a) & (t < t_a + t_c)
    return t, s, steady


@dataclass
class CircleRun:
    """One circular test: traces (per direction) and the summary of DESIGN's keys."""

    traces: dict[str, dict[str, np.ndarray]]
    summary: dict[str, object]
    radius: float
    steady: dict[str, np.ndarray] = field(default_factory=dict)


def circular_tests(pairs: list[tuple[Design, Design]], radius: float | None = None,
                   feed: float | None = None, revolutions: float = 1.0, direction: str = "ccw",
                   friction: bool = True, substeps: int | None = None, seed: int = 0,
                   bound: float | None = None) -> list[CircleRun]:
    """Circular tests of several (x design, y design) pairs, all in one batched simulation.

    ``radius``, ``feed`` default to each x design's ``operation`` values; every design of the
    batch must share the sampling period and computation delay.
    """
    if direction not in ("ccw", "cw", "both"):
        raise DesignError("--direction", f"expected ccw, cw or both, got {direction!r}")
    dirs = ["ccw", "cw"] if direction == "both" else [direction]
    base = pairs[0][0]
    r = radius if radius is not None else base.operation.circle_radius
    v = feed if feed is not None else base.operation.feed
    accel = base.operation.max_acceleration or v**2 / r
    t_s = base.controller.sampling_period
    for dx, dy in pairs:
        for d in (dx, dy):
            if d.controller.sampling_period != t_s or (
                    d.controller.computation_delay != base.controller.computation_delay):
                raise DesignError("controller.sampling_period", "both axes (and every design of "
                                  "one batch) must share the sampling period and delay")
    t, s, steady = circle_command(r, v, accel, revolutions, t_s)
    designs, rows = [], []
    for dx, dy in pairs:
        for sign in (1.0 if d == "ccw" else -1.0 for d in dirs):
            phi = sign * s / r
            designs += [dx, dy]
            rows += [r * np.cos(phi), r * np.sin(phi)]
    unique = list({id(d): d for pair in pairs for d in pair}.values())
    linear = evaluate_batch(designs_batch(unique))  # Eq. 12 and Eq. 17, one batch
    row = {id(d): i for i, d in enumerate(unique)}

    def lin(d, key):
        return linear[key][row[id(d)]]

    # each pair's steady pass starts once its own slowest closed-loop pole has decayed to 1e-6,
    # so a pair's summary does not depend on the other designs of the batch
    worst = np.array([max(float(lin(dx, "pole_radius")), float(lin(dy, "pole_radius")))
                      for dx, dy in pairs])
    with np.errstate(divide="ignore", invalid="ignore"):
        skip = np.where((worst > 0) & (worst < 1), np.ceil(np.log(1e-6) / np.log(worst)), 0)
    k = np.arange(t.size)
    steady = steady[None, :] & (k[None, :] >= int(np.argmax(steady)) + skip[:, None])
    res = simulate_axes(designs, np.array(rows), substeps=substeps, seed=seed, friction=friction,
                        bound=bound if bound is not None else 0.5 * r)
    n_pairs, n_dirs = len(pairs), len(dirs)
    shape = (n_pairs, n_dirs)  # axes are ordered pair, direction, (x, y)
    pos = res.position.reshape(shape + (2, -1))
    x_m, y_m = pos[:, :, 0], pos[:, :, 1]
    radial = np.hypot(x_m, y_m) - r
    ref = np.array(rows).reshape(shape + (2, -1))
    diverged = res.diverged.reshape(shape + (2,)).any(axis=(1, 2))
    peak_cmd = np.nanmax(np.abs(res.raw_command), axis=1).reshape(shape + (2,)).max(axis=(1, 2))
    torque = (np.nanmax(np.abs(res.command), axis=1) * res.torque_per_volt).reshape(
        shape + (2,)).max(axis=1)
    stable_lin = np.array([bool(lin(dx, "stable") and lin(dy, "stable")) for dx, dy in pairs])
    stable = stable_lin & ~diverged
    # ISO 230-4 on the first direction's steady pass, for every pair at once
    mask = steady & np.isfinite(radial[:, 0]) & stable[:, None]
    rad = np.where(mask, radial[:, 0], np.nan)
    cx, cy = _lsq_centres(x_m[:, 0], y_m[:, 0], mask)
    about = np.where(mask, np.hypot(x_m[:, 0] - cx[:, None], y_m[:, 0] - cy[:, None]), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: unstable pairs
        stats = {"circular_deviation_m": np.nanmax(about, 1) - np.nanmin(about, 1),
                 "radial_deviation_max_m": np.nanmax(rad, 1),
                 "radial_deviation_min_m": np.nanmin(rad, 1),
                 "mean_radius_error_m": np.nanmean(rad, 1)}
    if n_dirs == 2:
        stats["hysteresis_m"] = _hysteresis(x_m, y_m, radial, steady, stable)
    angle = np.where(np.array(dirs)[:, None] == "ccw", 1.0, -1.0) * s / r
    out = []
    for i, (dx, dy) in enumerate(pairs):
        traces = {name: {"t_s": t, "x_ref_m": ref[i, j, 0], "y_ref_m": ref[i, j, 1],
                         "x_m": x_m[i, j], "y_m": y_m[i, j], "angle_rad": angle[j],
                         "radial_error_m": radial[i, j]} for j, name in enumerate(dirs)}
        summary: dict[str, object] = {
            k: (float(v[i]) if stable[i] and mask[i].any() else None) for k, v in stats.items()}
        pred = [float(lin(d, "radius_error_m")) for d in (dx, dy)]
        summary["predicted_radius_error_m"] = float(np.mean(pred)) if stable_lin[i] else None
        summary["max_command_v"] = float(peak_cmd[i])
        summary["saturated"] = bool(peak_cmd[i] > min(dx.amplifier.max_command,
                                                      dy.amplifier.max_command))
        summary["stable"] = bool(stable[i])
        if diverged[i]:
            summary["message"] = ("the following error exceeded the bound; the run was "
                                  "stopped there")
        summary["peak_torque_x_nm"], summary["peak_torque_y_nm"] = (float(q) for q in torque[i])
        summary.update(radius_m=r, feed_m_s=v, revolutions=revolutions, direction=direction,
                       friction=friction)
        out.append(CircleRun(traces=traces, summary=summary, radius=r,
                             steady={n: steady[i] for n in dirs}))
    return out


def _lsq_centres(x: np.ndarray, y: np.ndarray, mask: np.ndarray):
    """Least-squares circle centres of many traces (rows): the algebraic fit
    x^2 + y^2 = 2 a x + 2 b y + c over the masked samples, by batched normal equations."""
    w = mask.astype(float)
    x0, y0 = np.where(mask, x, 0.0), np.where(mask, y, 0.0)
    cols = [2 * x0, 2 * y0, w]
    rhs = (x0**2 + y0**2) * w
    m = np.empty((x.shape[0], 3, 3))
    b = np.empty((x.shape[0], 3))
    for p_, cp in enumerate(cols):
        b[:, p_] = np.sum(cp * rhs, axis=1)
        for q_, cq in enumerate(cols):
            m[:, p_, q_] = np.sum(cp * cq * w, axis=1)
    ok = w.sum(axis=1) >= 3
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


def step_test(design: Design, step: float = 1e-3, duration: float = 0.3,
              friction: bool = True, substeps: int | None = None, seed: int = 0):
    """Step of ``step`` metres and a ramp at ``operation.feed`` for one axis, in one batch."""
    t_s = design.controller.sampling_period
    n = int(math.ceil(duration / t_s)) + 1
    t = np.arange(n) * t_s
    step_cmd = np.where(t > 0, step, 0.0)
    ramp_cmd = design.operation.feed * t
    res = simulate_axes([design, design], np.array([step_cmd, ramp_cmd]), substeps=substeps,
                        seed=seed, friction=friction, bound=max(10 * step, 1.0))
    x = res.position[0]
    stable = bool(evaluate(design).stable.item() and not res.diverged.any())
    summary: dict[str, object] = {"stable": stable}
    if stable:
        final = x[-1]
        rise = t[np.argmax(x >= 0.9 * step)] - t[np.argmax(x >= 0.1 * step)]
        outside = np.nonzero(np.abs(x - step) > 0.02 * step)[0]
        summary.update(
            overshoot_percent=float(max(0.0, (np.nanmax(x) - step) / step * 100)),
            rise_time_s=float(rise),
            settling_time_s=float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < n
            else (0.0 if not outside.size else None),
            final_error_m=float(final - step),
            ramp_following_error_m=float(ramp_cmd[-1] - res.position[1][-1]))
    traces = {"step": {"t_s": t, "ref_m": step_cmd, "x_m": x, "command_v": res.command[0]},
              "ramp": {"t_s": t, "ref_m": ramp_cmd, "x_m": res.position[1],
                       "command_v": res.command[1]}}
    return traces, summary
