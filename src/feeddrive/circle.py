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


def _lsq_centre(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares circle centre (algebraic fit x^2 + y^2 = 2 a x + 2 b y + c)."""
    m = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    (a, b, _), *_ = np.linalg.lstsq(m, x**2 + y**2, rcond=None)
    return float(a), float(b)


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

    worst = max(float(lin(d, "pole_radius")) for d in designs)
    skip = int(math.ceil(math.log(1e-6) / math.log(worst))) if 0 < worst < 1 else 0
    k = np.arange(t.size)
    t_a_index = int(np.argmax(steady))
    steady = steady & (k >= t_a_index + skip)
    res = simulate_axes(designs, np.array(rows), substeps=substeps, seed=seed, friction=friction,
                        bound=bound if bound is not None else 0.5 * r)
    out = []
    per = 2 * len(dirs)
    for i, (dx, dy) in enumerate(pairs):
        traces, summary, commands = {}, {}, []
        ok = True
        for j, name in enumerate(dirs):
            a = i * per + 2 * j
            x, y = res.position[a], res.position[a + 1]
            xr, yr = np.array(rows[a]), np.array(rows[a + 1])
            radial = np.hypot(x, y) - r
            traces[name] = {"t_s": t, "x_ref_m": xr, "y_ref_m": yr, "x_m": x, "y_m": y,
                            "angle_rad": (1.0 if name == "ccw" else -1.0) * s / r,
                            "radial_error_m": radial}
            ok &= not (res.diverged[a] or res.diverged[a + 1])
            commands.append(np.nanmax(np.abs(res.raw_command[a:a + 2])))
            for ax, idx in (("x", a), ("y", a + 1)):
                torque = np.nanmax(np.abs(res.command[idx])) * res.torque_per_volt[idx]
                key = f"peak_torque_{ax}_nm"
                summary[key] = max(summary.get(key, 0.0), float(torque))
        stable_lin = bool(lin(dx, "stable") and lin(dy, "stable"))
        stable = bool(ok and stable_lin)
        main = traces[dirs[0]]
        sel = steady & np.isfinite(main["radial_error_m"])
        summary_out: dict[str, object] = {}
        if stable and sel.any():
            rad = main["radial_error_m"][sel]
            cx, cy = _lsq_centre(main["x_m"][sel], main["y_m"][sel])
            about = np.hypot(main["x_m"][sel] - cx, main["y_m"][sel] - cy)
            summary_out.update(
                circular_deviation_m=float(about.max() - about.min()),
                radial_deviation_max_m=float(rad.max()),
                radial_deviation_min_m=float(rad.min()),
                mean_radius_error_m=float(rad.mean()))
            if len(dirs) == 2:
                summary_out["hysteresis_m"] = _hysteresis(traces, steady)
        else:
            for key in ("circular_deviation_m", "radial_deviation_max_m",
                        "radial_deviation_min_m", "mean_radius_error_m"):
                summary_out[key] = None
        pred = [float(lin(d, "radius_error_m")) for d in (dx, dy)]
        summary_out["predicted_radius_error_m"] = (float(np.mean(pred)) if stable_lin else None)
        max_cmd = float(max(commands))
        summary_out["max_command_v"] = max_cmd
        summary_out["saturated"] = bool(max_cmd > min(dx.amplifier.max_command,
                                                      dy.amplifier.max_command))
        summary_out["stable"] = stable
        if not ok:
            summary_out["message"] = ("the following error exceeded the bound; the run was "
                                      "stopped there")
        summary_out.update(summary)
        summary_out.update(radius_m=r, feed_m_s=v, revolutions=revolutions, direction=direction,
                           friction=friction)
        out.append(CircleRun(traces=traces, summary=summary_out, radius=r,
                             steady={n: steady for n in dirs}))
    return out


def _hysteresis(traces, steady) -> float:
    """ISO 230-4 H: the largest radial difference of the ccw and cw passes at equal angle."""
    grid = np.linspace(0, 2 * np.pi, 721)[:-1]
    curves = []
    for name in ("ccw", "cw"):
        tr = traces[name]
        ang = np.mod(np.arctan2(tr["y_m"][steady], tr["x_m"][steady]), 2 * np.pi)
        order = np.argsort(ang)
        curves.append(np.interp(grid, ang[order], tr["radial_error_m"][steady][order],
                                period=2 * np.pi))
    return float(np.max(np.abs(curves[0] - curves[1])))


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
