"""The duty cycle: moves with trapezoidal or S-curve ramps, and dwells, as constant-jerk segments.

A move of signed length s at the rapid speed v, with acceleration a and (optionally) a jerk
limit j, then a dwell t_d (docs/model.md, "Sizing checks", after the makers' selection guides):

* with a jerk limit the ramps are S-curves of seven segments: jerk up, constant acceleration,
  jerk down, constant speed, and the mirror image; without one the jerk segments last 0 s and
  the ramps are the trapezoid's;
* a ramp that cannot reach a (v < a^2/j) peaks at sqrt(v j); a move too short to reach v
  (s < v T_a, T_a the ramp time) peaks at the speed that makes it exactly s long, which is
  sqrt(a s) without a jerk limit (the triangular move).

Each move is 8 segments (7 of motion, 1 of dwell). A segment is a constant jerk J over a time
dt from a speed v0 and an acceleration a0, all along the move's direction, so that within a
segment a(t) = a0 + J t and v(t) = v0 + a0 t + J t^2/2. Every array broadcasts over the batch
with a trailing axis of segments: a cycle that nothing varies is computed once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Moves", "Segments", "SEGMENTS_PER_MOVE", "move_segments", "ramp"]

#: the segments of one move: 3 of ramp up, 1 of constant speed, 3 of ramp down, 1 of dwell
SEGMENTS_PER_MOVE = 8


@dataclass(frozen=True)
class Moves:
    """The moves of a cycle, arrays broadcast over the batch with a trailing axis of moves.

    length [m] (signed: its sign is the direction), speed [m/s] (the rapid speed),
    acceleration [m/s^2], jerk [m/s^3] (inf: no jerk limit), dwell [s] after the move,
    axial_load [N] (against the motion at constant speed), payload [kg].
    """

    length: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    dwell: np.ndarray
    axial_load: np.ndarray
    payload: np.ndarray


@dataclass(frozen=True)
class Segments:
    """A cycle as constant-jerk segments, trailing axis of segments (8 per move).

    duration [s], direction (+1, -1; 0 during a dwell), v0 [m/s] and a0 [m/s^2] at the
    segment's start, jerk [m/s^3] (all three along the direction, so >= 0 speeds),
    axial_load [N] (non-zero in constant-speed segments only), payload [kg].
    """

    duration: np.ndarray
    direction: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    jerk: np.ndarray
    axial_load: np.ndarray
    payload: np.ndarray

    @property
    def has_jerk(self) -> bool:
        """Whether any segment has a jerk (then forces vary within segments)."""
        return bool(np.any(np.asarray(self.jerk) != 0))

    def take(self, index) -> Segments:
        """The segments at ``index`` (along the trailing axis)."""
        return Segments(**{f: np.asarray(getattr(self, f))[..., index] for f in (
            "duration", "direction", "v0", "a0", "jerk", "axial_load", "payload")})

    def kinds(self) -> tuple[np.ndarray, np.ndarray]:
        """(indices of the jerk segments, indices of the others): forces vary within the
        first (they are split at their roots), not within the second."""
        k = np.arange(np.shape(self.duration)[-1]) % SEGMENTS_PER_MOVE
        jerk = np.isin(k, (0, 2, 4, 6))
        return np.nonzero(jerk)[0], np.nonzero(~jerk)[0]


def ramp(speed, acceleration, jerk):
    """The ramp from rest to ``speed``: (peak acceleration [m/s^2], jerk time [s], time at
    constant acceleration [s]). ``jerk`` inf: no jerk limit (a jerk time of 0)."""
    v, a, j = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                    (speed, acceleration, jerk)))
    finite = np.isfinite(j)
    j_safe = np.where(finite, j, 1.0)
    reaches = ~finite | (v >= a * a / j_safe)  # the ramp reaches a
    peak = np.where(reaches, a, np.sqrt(v * j_safe))
    t_j = np.where(finite, peak / j_safe, 0.0)
    t_c = np.where(reaches, v / a - t_j, 0.0)
    return peak, t_j, np.maximum(t_c, 0.0)


def _peak_speed(length, speed, acceleration, jerk):
    """The speed a move of ``length`` (> 0) reaches: ``speed``, or less for a short move."""
    s, v, a, j = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                       (length, speed, acceleration, jerk)))
    a_j = np.where(np.isfinite(j), a / np.where(np.isfinite(j), j, 1.0), 0.0)  # a/j [s]
    ramp_time = np.where(v >= a * a_j, v / a + a_j, 2.0 * np.sqrt(v * a_j / a))
    short = s < v * ramp_time
    # s = v (v/a + a/j) for a ramp that reaches a; s = 2 v^1.5 / sqrt(j) for one that does not
    reaching = 0.5 * a * (-a_j + np.sqrt(a_j**2 + 4.0 * s / a))
    with np.errstate(invalid="ignore", divide="ignore"):
        not_reaching = (0.5 * s * np.sqrt(a / np.where(a_j > 0, a_j, 1.0))) ** (2.0 / 3.0)
    reduced = np.where(reaching >= a * a_j, reaching, not_reaching)
    return np.where(short, reduced, v)


def move_segments(moves: Moves) -> Segments:
    """The constant-jerk segments of ``moves`` (see the module docstring)."""
    size = np.abs(moves.length)
    v = _peak_speed(size, moves.speed, moves.acceleration, moves.jerk)
    a, t_j, t_c = ramp(v, moves.acceleration, moves.jerk)
    jerk = np.where(t_j > 0, a / np.where(t_j > 0, t_j, 1.0), 0.0)
    v1 = 0.5 * a * t_j  # the speed after the first jerk segment
    t_a = 2.0 * t_j + t_c
    cruise = np.maximum(size - v * t_a, 0.0) / np.where(v > 0, v, 1.0)
    zero = np.zeros(np.broadcast_shapes(*(np.shape(x) for x in (
        v, a, moves.dwell, moves.axial_load, moves.payload))))
    direction = np.sign(moves.length) + zero

    def per_move(*columns):  # (..., moves) x 8 -> (..., moves * 8)
        stacked = np.stack(np.broadcast_arrays(*(c + zero for c in columns)), axis=-1)
        return stacked.reshape(stacked.shape[:-2] + (-1,))

    return Segments(
        duration=per_move(t_j, t_c, t_j, cruise, t_j, t_c, t_j, moves.dwell),
        direction=per_move(*([direction] * 7), zero),
        v0=per_move(zero, v1, v - v1, v, v, v - v1, v1, zero),
        a0=per_move(zero, a, a, zero, zero, -a, -a, zero),
        jerk=per_move(jerk, zero, -jerk, zero, -jerk, zero, jerk, zero),
        axial_load=per_move(zero, zero, zero, moves.axial_load, zero, zero, zero, zero),
        payload=per_move(*([moves.payload] * 8)),
    )
