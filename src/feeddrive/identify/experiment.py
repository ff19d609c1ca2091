"""Virtual identification experiments on the simulator, written as a machine log would be:
columns ``time_s, command_v, velocity_m_s, record`` (and ``reference`` inside the loop)."""

from __future__ import annotations

import numpy as np

from ..design.schema import Design
from ..timedomain.simulate import simulate_axes
from .excitation import excitation, prbs

__all__ = ["experiment", "experiment_closed_loop"]


def experiment(design: Design, command: np.ndarray, record: np.ndarray, *,
               output: str = "table", snr_db: float = 30.0, seed: int = 0):
    """A virtual experiment: the simulator driven open loop by ``command`` [V].

    Returns columns time_s, command_v, velocity_m_s, record. Measurement noise is white, with
    the rms of the bias-free velocity over the records divided by 10^(snr_db/20).
    """
    res = simulate_axes([design], np.asarray(command)[None], open_loop=True)
    v = (res.velocity if output == "table" else res.motor_velocity).values[0]
    t = design.controller.sampling_period
    return {"time_s": np.arange(v.size) * t, "command_v": res.command.values[0],
            "velocity_m_s": _with_noise(v, np.asarray(record), snr_db, seed), "record": record}


def _with_noise(v: np.ndarray, record: np.ndarray, snr_db: float, seed: int) -> np.ndarray:
    """``v`` plus white noise whose rms is the bias-free signal's over 10^(snr_db/20)."""
    signal = np.concatenate([v[record == r] - v[record == r].mean()
                             for r in np.unique(record[record > 0])])
    noise = np.sqrt(np.mean(signal**2)) / 10 ** (snr_db / 20)
    return v + noise * np.random.default_rng(seed).standard_normal(v.size)


def experiment_closed_loop(design: Design, *, output: str = "table", snr_db: float = 30.0,
                           seed: int = 0, duration: float | None = None):
    """A virtual experiment logged inside the servo loop: the position command is a biased
    ramp whose velocity carries a PRBS, the design's controller closes the loop, and the log
    holds the command (``reference``), V_s and the velocity. Fit it with S_yr/S_ur."""
    ex = excitation(design, duration=duration, seed=seed)
    t = design.controller.sampling_period
    v_b = ex.info["bias_velocity_m_s"]
    direction = np.where(ex.record == 2, -1.0, 1.0)
    direction[(ex.record == 0) & (np.arange(ex.record.size) > ex.record.size // 2)] = -1.0
    bits = np.zeros(ex.record.size)
    for r, s in ((1, seed + 7), (2, seed + 8)):
        sel = ex.record == r
        bits[sel] = prbs(int(sel.sum()), ex.info["clock_samples"], s)
    velocity_ref = direction * v_b * (1.0 + 0.4 * bits)
    reference = np.cumsum(velocity_ref) * t
    res = simulate_axes([design], reference[None], bound=0.5 * (design.guides.stroke or 1.0))
    v = (res.velocity if output == "table" else res.motor_velocity).values[0]
    return {"time_s": np.arange(v.size) * t, "command_v": res.command.values[0],
            "velocity_m_s": _with_noise(v, ex.record, snr_db, seed), "record": ex.record,
            "reference": reference}
