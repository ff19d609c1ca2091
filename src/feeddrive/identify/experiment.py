"""Virtual identification experiments on the simulator, written as a machine log would be:
columns ``time_s, command_v, velocity_m_s, record`` (and ``reference`` inside the loop)."""

from __future__ import annotations

import numpy as np

from ..design.schema import Design
from ..timedomain.simulate import simulate_axes
from .excitation import excitation, prbs

__all__ = ["experiment", "experiment_closed_loop", "experiment_rigid", "rigid_reference"]


def experiment(design: Design, command: np.ndarray, record: np.ndarray, *,
               output: str = "table", snr_db: float = 30.0, seed: int = 0):
    """A virtual experiment: the simulator driven open loop by ``command`` [V].

    Measurement noise is white, with the rms of the bias-free velocity over the records
    divided by 10^(snr_db/20).

    Parameters
    ----------
    design : Design
        The axis simulated (its friction acting).
    command : ndarray
        V_s [V] per sample (:func:`excitation`'s ``command_v``).
    record : ndarray
        The record of each sample (0: lead-in, not logged as a record).
    output : {"table", "motor"}
        Which velocity is logged.
    snr_db : float
        The signal-to-noise ratio of the logged velocity [dB].
    seed : int
        The noise's seed.

    Returns
    -------
    dict of str to ndarray
        Columns ``time_s``, ``command_v``, ``velocity_m_s``, ``record``.
    """
    res = simulate_axes([design], np.asarray(command)[None], open_loop=True)
    v = (res.velocity_m_s if output == "table" else res.motor_velocity_m_s).values[0]
    t = design.controller.sampling_period
    return {"time_s": np.arange(v.size) * t, "command_v": res.command_v.values[0],
            "velocity_m_s": _with_noise(v, np.asarray(record), snr_db, seed), "record": record}


def _with_noise(v: np.ndarray, record: np.ndarray, snr_db: float, seed: int) -> np.ndarray:
    """``v`` plus white noise whose rms is the bias-free signal's over 10^(snr_db/20)."""
    signal = np.concatenate([v[record == r] - v[record == r].mean()
                             for r in np.unique(record[record > 0])])
    noise = np.sqrt(np.mean(signal**2)) / 10 ** (snr_db / 20)
    return v + noise * np.random.default_rng(seed).standard_normal(v.size)


def experiment_closed_loop(design: Design, *, output: str = "table", snr_db: float = 30.0,
                           seed: int = 0, duration: float | None = None):
    """A virtual experiment logged inside the servo loop.

    The position command is a biased ramp whose velocity carries a PRBS, the design's
    controller closes the loop, and the log holds the command (``reference``), V_s and the
    velocity. Fit it with S_yr/S_ur (:func:`fit` with the ``reference`` column).

    Parameters
    ----------
    design : Design
        The axis and its controller.
    output : {"table", "motor"}
        Which velocity is logged.
    snr_db : float
        The signal-to-noise ratio of the logged velocity [dB].
    seed : int
        The seed of the PRBS and the noise.
    duration : float, optional
        Each record's length [s] (default: as for :func:`excitation`).

    Returns
    -------
    dict of str to ndarray
        Columns ``time_s``, ``command_v``, ``velocity_m_s``, ``reference``, ``record``.
    """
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
    v = (res.velocity_m_s if output == "table" else res.motor_velocity_m_s).values[0]
    return {"time_s": np.arange(v.size) * t, "command_v": res.command_v.values[0],
            "velocity_m_s": _with_noise(v, ex.record, snr_db, seed), "record": ex.record,
            "reference": reference}


#: the multi-sine of experiment_rigid: frequencies [Hz] and relative amplitudes of velocity
_RIGID_TONES = ((0.37, 1.0), (0.91, 0.6), (2.3, 0.35))


def rigid_reference(sampling_period: float, duration: float, peak_speed: float,
                    seed: int = 0) -> np.ndarray:
    """A reversing position command [m] from rest: three tones of velocity (random phases)
    faded in and out over 0.5 s, scaled to ``peak_speed`` [m/s]."""
    time = np.arange(int(round(duration / sampling_period))) * sampling_period
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, len(_RIGID_TONES))
    velocity = sum(a * np.cos(2 * np.pi * f * time + p)
                   for (f, a), p in zip(_RIGID_TONES, phases, strict=True))
    fade = np.clip(np.minimum(time, time[-1] - time) / 0.5, 0, 1)
    velocity = velocity * (0.5 - 0.5 * np.cos(np.pi * fade))
    velocity *= peak_speed / np.abs(velocity).max()
    return np.cumsum(velocity) * sampling_period


def experiment_rigid(design: Design, *, duration: float = 6.0, peak_speed: float = 0.1,
                     resolution: float = 1e-6, command_noise: float = 0.0, records: int = 2,
                     seed: int = 0):
    """A closed-loop log with reversals, as a servo drive writes it (for :func:`rigid_fit`).

    The design's loop follows :func:`rigid_reference` with its friction acting, and the
    fed-back position is logged quantised to ``resolution``. Each of ``records`` experiments
    has its own reference phases and restarts its time at 0.

    Parameters
    ----------
    design : Design
        The axis and its controller (its friction acting).
    duration : float
        Each record's length [s].
    peak_speed : float
        The reference's top speed [m/s].
    resolution : float
        The logged position's quantum [m].
    command_noise : float
        The std [V] of white noise on the logged command (its measurement, not what drives
        the axis).
    records : int
        The number of records.
    seed : int
        The seed of the reference's phases and the noise.

    Returns
    -------
    dict of str to ndarray
        Columns ``time_s``, ``command_v``, ``position_m``, ``reference_m``, ``record``.
    """
    t = design.controller.sampling_period
    refs = np.array([rigid_reference(t, duration, peak_speed, seed + k) for k in range(records)])
    res = simulate_axes([design] * records, refs, seed=seed,
                        bound=0.5 * (design.guides.stroke or 1.0))
    motor = design.controller.position_feedback == "motor"
    x = (res.motor_position_m if motor else res.position_m).values
    if resolution > 0:
        x = np.round(x / resolution) * resolution
    n = refs.shape[1]
    noise = command_noise * np.random.default_rng(seed + 101).standard_normal(records * n)
    return {"time_s": np.tile(np.arange(n) * t, records),
            "command_v": res.command_v.values.ravel() + noise, "position_m": x.ravel(),
            "reference_m": refs.ravel(), "record": np.repeat(np.arange(1, records + 1), n)}
