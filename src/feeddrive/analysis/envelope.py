"""The worst case over an ``[envelope]``: each loop metric reduced over the operating points.

A design with an envelope is evaluated at every point of it (the nut positions times the
payloads, :func:`feeddrive.design.batch.with_envelope`), each point certified as a design of
its own. Its value of a loop metric is then the worst over the points: the least margin and
bandwidth, the largest pole radius, contour error, command and peak command gain; a crossover
is the one at its margin's worst point. The design is stable and certified only where every
point is. The mechanics and the sizing stay at the nominal point (Part I's screw term, the
design's ``operation.payload``). See docs/robust.md.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FOLLOWS", "LOOP_METRICS", "WORST", "worst_index", "worst_over"]

#: how a loop metric gets worse: "min" its least value, "max" its largest, "abs" its largest
#: modulus (the sign kept)
WORST: dict[str, str] = {
    "loop_gain_margin_db": "min", "loop_phase_margin_deg": "min",
    "loop_reduction_margin_db": "min", "modulus_margin": "min", "gain_margin_db": "min",
    "phase_margin_deg": "min", "bandwidth_rad_s": "min", "bandwidth_w_rad_s": "min",
    "pole_radius": "max", "contour_error_ratio": "max", "radius_error_m": "abs",
    "max_command_v": "max", "peak_command_gain_v_per_m": "max", "resonance_ratio": "min",
}
#: a crossover is read at the worst point of its margin
FOLLOWS: dict[str, str] = {
    "loop_gain_crossover_rad_s": "loop_phase_margin_deg",
    "loop_main_crossover_rad_s": "loop_phase_margin_deg",
    "loop_phase_crossover_rad_s": "loop_gain_margin_db",
    "gain_crossover_rad_s": "phase_margin_deg",
    "phase_crossover_rad_s": "gain_margin_db",
}
#: every metric the envelope reduces (the others are the nominal point's)
LOOP_METRICS: tuple[str, ...] = ("stable", "certified", *WORST, *FOLLOWS)


def worst_index(results: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per loop metric, the index along the last axis (the envelope's points) of its worst
    value: a NaN point (no such crossing there) is never the worst, unless all are; an
    unstable point is the worst of every metric (its margins do not exist)."""
    unstable = ~results["stable"].astype(bool)
    first_unstable = np.argmax(unstable, axis=-1)
    out = {}
    for key, how in WORST.items():
        v = results[key]
        if how == "abs":
            v = np.abs(v)
        filled = np.where(np.isnan(v), np.inf if how == "min" else -np.inf, v)
        index = np.argmin(filled, axis=-1) if how == "min" else np.argmax(filled, axis=-1)
        if key != "pole_radius":
            index = np.where(unstable.any(axis=-1), first_unstable, index)
        out[key] = index
    out.update({key: out[margin] for key, margin in FOLLOWS.items()})
    # the least stable point is the one of the largest pole radius
    out["stable"] = np.where(unstable.any(axis=-1), first_unstable, out["pole_radius"])
    out["certified"] = np.argmin(results["certified"].astype(bool), axis=-1)
    return out


def worst_over(results: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray],
                                                        dict[str, np.ndarray]]:
    """The loop metrics of ``results`` (arrays with the envelope's points on the last axis)
    at their worst points, and those points' indices (:func:`worst_index`).

    Returns
    -------
    tuple of dict
        ``(worst, index)``: metric -> values without the last axis; metric -> index into it.
        ``stable`` and ``certified`` are true only where they are at every point.
    """
    index = worst_index(results)
    worst = {key: np.take_along_axis(results[key], index[key][..., None], axis=-1)[..., 0]
             for key in LOOP_METRICS}
    worst["stable"] = results["stable"].astype(bool).all(axis=-1)
    worst["certified"] = results["certified"].astype(bool).all(axis=-1)
    return worst, index
