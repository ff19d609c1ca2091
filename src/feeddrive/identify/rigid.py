"""Rigid-body and friction identification from closed-loop position logs (IDIM-LS).

The commonest log of a real axis is closed-loop motion with reversals: the controller output,
the encoder position (and the reference), at about 1 kHz. Below the first resonance the axis
moves as one rigid body, and its inverse dynamic model is linear in the parameters:

    F = G u = M a + F_v v + F_c sign(v) + F_off

with F the drive force [N], u the logged command [V], G the force per volt [N/V] (from the user,
or K_t eta / R from the design), M the moving mass seen at the table [kg], F_v the viscous
friction [N s/m], F_c the Coulomb friction [N] and F_off a constant force [N] (gravity on an
inclined axis, an amplifier offset). The fit is the inverse dynamic identification model with
least squares (IDIM-LS) of robotics:

1. the position of each record is low-pass filtered without phase (Butterworth, forward and
   backward: ``scipy.signal.filtfilt``), and v and a are its central differences;
2. the force and the column sign(v) are filtered by the same Butterworth, so that every
   column holds the same filter and the model holds for the filtered signals wherever the
   direction of motion is known (B F = M B a + F_v B v + F_c B sign(v) + F_off). Then all
   are decimated alike ("parallel decimation", ``scipy.signal.decimate``), so that the
   samples left are far less correlated;
3. samples at rest (|v| below ``min_speed``, and ``REST_MARGIN`` cut-off periods either side,
   where the filter's response to them has not yet decayed below 4 %) are left out: there
   the friction is stiction, whatever holds the axis, not F_c sign(v). The default
   ``min_speed`` is 5 % of the 99th percentile of |v|; 0 keeps every sample;
4. ordinary least squares on the column-scaled regressor. The standard deviations are the
   heteroscedasticity-and-autocorrelation-consistent (Newey-West) ones, so that residuals
   still correlated after decimation do not make them too small.

Relation to the two-mass model (docs/model.md): summing its two equations of motion with x_m = x_t
gives M = M_t + eta J_1/R^2, F_v = B_t + eta B/R^2, G = eta K_t/R, and the motor's Coulomb
torque T_c adds eta T_c/R to F_c. See docs/identification.md, "Rigid body and friction".
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from ..design.files import with_values
from ..design.schema import Design
from ..errors import DataError, DesignError
from ..model.mechanics import two_mass_of
from .logs import check_log, record_runs

__all__ = ["COLUMNS", "CUTOFF_FRACTION", "CUTOFF_OF_RESONANCE", "MIN_SPEED_FRACTION",
           "REST_MARGIN",
           "PARAMETERS", "Processed", "RigidFit", "force_per_volt", "implied_mechanics",
           "predict_force", "rigid_design", "rigid_fit", "validate"]

COLUMNS = ("time_s", "command_v", "position_m")
#: the fitted parameters: name -> (units, long_name), in the regressor's column order
PARAMETERS = {
    "mass_kg": ("kg", "moving mass seen at the table M"),
    "viscous_n_s_per_m": ("N s/m", "viscous friction F_v"),
    "coulomb_n": ("N", "Coulomb friction F_c"),
    "offset_n": ("N", "constant force F_off"),
}
#: the default position filter's cut-off as a fraction of the sampling rate, and the part of
#: the first natural frequency it is kept below when a design is given
CUTOFF_FRACTION = 1 / 40
CUTOFF_OF_RESONANCE = 1 / 5
#: the default min_speed, as a fraction of the 99th percentile of |v| (docs/identification.md,
#: "Near rest")
MIN_SPEED_FRACTION = 0.05
#: cut-off periods left out either side of rest: the filter's impulse response (a fourth-order
#: Butterworth forward and backward) falls below 4 % of its peak within one
REST_MARGIN = 1.0


@dataclass(frozen=True)
class Processed:
    """The filtered and decimated data of the fit: force, regressor and the kept samples."""

    time_s: np.ndarray      # (n,) the decimated samples' time within their record [s]
    record: np.ndarray      # (n,)
    force: np.ndarray       # (n,) G u, filtered [N]
    regressor: np.ndarray   # (n, 4) [a, v, sign v, 1], filtered
    kept: np.ndarray        # (n,) bool: away from rest, used by the fit


@dataclass(frozen=True)
class RigidFit:
    """The identified rigid body and friction, with what the fit was made of."""

    parameters: np.ndarray   # (4,) in the order of PARAMETERS
    covariance: np.ndarray   # (4, 4)
    force_per_volt: float    # G [N/V]
    sampling_period: float   # [s]
    cutoff_hz: float
    decimation: int
    command_delay: float     # [samples]
    min_speed: float         # [m/s]
    condition_number: float  # of the column-scaled regressor
    data: Processed
    implied: dict[str, float] = field(default_factory=dict)

    @property
    def predicted(self) -> np.ndarray:
        """The model's force on every processed sample [N]."""
        return self.data.regressor @ self.parameters

    @property
    def residuals(self) -> np.ndarray:
        """Measured less predicted force on every processed sample [N]."""
        return self.data.force - self.predicted

    @property
    def relative_error_percent(self) -> float:
        """``100 |F - F_hat| / |F|`` over the samples the fit used (away from rest)."""
        return _relative_error(self.data.force[self.data.kept],
                               self.predicted[self.data.kept])

    @property
    def relative_error_all_percent(self) -> float:
        """``100 |F - F_hat| / |F|`` over every processed sample, rest included (the IDIM-LS
        benchmarks' definition)."""
        return _relative_error(self.data.force, self.predicted)

    def summary(self) -> dict[str, object]:
        std = np.sqrt(np.diag(self.covariance))
        out: dict[str, object] = {}
        for (name, _), value, s in zip(PARAMETERS.items(), self.parameters, std, strict=True):
            out[name] = float(value)
            out[f"{name}_std"] = float(s)
        out.update({
            "force_relative_error_percent": self.relative_error_percent,
            "force_relative_error_all_percent": self.relative_error_all_percent,
            "condition_number": self.condition_number,
            "force_per_volt_n_per_v": self.force_per_volt,
            "cutoff_hz": self.cutoff_hz, "decimation": self.decimation,
            "command_delay_samples": self.command_delay,
            "min_speed_m_s": self.min_speed,
            "samples_used": int(self.data.kept.sum()),
            "samples_processed": int(self.data.kept.size),
        })
        out.update(self.implied)
        return out


def _relative_error(force: np.ndarray, predicted: np.ndarray) -> float:
    return float(100 * np.linalg.norm(force - predicted) / np.linalg.norm(force))


def force_per_volt(design: Design) -> float:
    """G = eta K_t / R [N/V]: the drive force per volt of command, from the design."""
    two = two_mass_of(design)
    return float(two.efficiency * two.torque_per_volt / two.lead_ratio)


def _defaults(sampling_period: float, design: Design | None, cutoff_hz: float | None,
              decimation: int | None) -> tuple[float, int]:
    fs = 1.0 / sampling_period
    if cutoff_hz is None:
        cutoff_hz = CUTOFF_FRACTION * fs
        if design is not None:
            first = float(two_mass_of(design).natural_frequency) / (2 * np.pi)
            cutoff_hz = min(cutoff_hz, CUTOFF_OF_RESONANCE * first)
    if not 0 < cutoff_hz < 0.5 * fs:
        raise DesignError("cutoff_hz", f"must lie between 0 and the Nyquist frequency "
                          f"{0.5 * fs:g} Hz, got {cutoff_hz:g}")
    if decimation is None:
        decimation = max(1, int(fs / (4 * cutoff_hz)))
    if not 1 <= decimation <= fs / (2.5 * cutoff_hz):
        raise DesignError("decimation", f"must be 1 to {int(fs / (2.5 * cutoff_hz))} (the "
                          f"decimated Nyquist frequency above 1.25 x the cut-off "
                          f"{cutoff_hz:g} Hz), got {decimation}")
    return float(cutoff_hz), int(decimation)


def _decimate(x: np.ndarray, q: int) -> np.ndarray:
    """Low-pass at the decimated Nyquist frequency and keep every q-th sample, without phase
    (a windowed FIR run forward, ``scipy.signal.decimate``)."""
    if q == 1:
        return x
    return scipy.signal.decimate(x, q, ftype="fir", axis=0, zero_phase=True)


def _record_rows(arrays: dict[str, np.ndarray], dt: float, cutoff_hz: float, decimation: int,
                 delay: float, where: str):
    """Per record: its decimated time and its filtered and decimated regressor and command [V]
    (the command moved ``delay`` samples earlier, linear interpolation)."""
    t = arrays["time_s"]
    b, a = scipy.signal.butter(4, cutoff_hz * 2 * dt)
    out = []
    for value, rows in record_runs(arrays["record"]):
        if value <= 0:
            continue
        x, u = arrays["position_m"][rows], arrays["command_v"][rows]
        index = np.arange(u.size, dtype=float)
        u = np.interp(index - delay, index, u)  # the force acting at each sample instant
        edge = int(math.ceil(2.0 / (cutoff_hz * dt)))
        if x.size < 4 * edge + 8 * decimation:
            raise DataError(f"{where}: record {value:g}", f"{x.size} samples is too short for "
                            f"a filter at {cutoff_hz:g} Hz (need {4 * edge + 8 * decimation})")
        xf = scipy.signal.filtfilt(b, a, x)
        v = np.gradient(xf, dt)
        acc = np.gradient(v, dt)
        sign = scipy.signal.filtfilt(b, a, np.sign(v))
        columns = np.column_stack([acc, v, sign, np.ones_like(v),
                                   scipy.signal.filtfilt(b, a, u)])
        dec = _decimate(columns, decimation)
        keep = slice(int(math.ceil(edge / decimation)), dec.shape[0] - int(math.ceil(
            edge / decimation)))
        time = t[rows][::decimation][: dec.shape[0]]
        out.append((value, time[keep], dec[keep]))
    if not out:
        raise DataError(where, "no record with record > 0")
    return out


def _erode(mask: np.ndarray, width: int) -> np.ndarray:
    """``mask`` with every run of True shortened by ``width`` samples at each end."""
    if width <= 0:
        return mask
    bad = np.convolve(~mask, np.ones(2 * width + 1), mode="same") > 0
    return mask & ~bad


def _process(arrays: dict[str, np.ndarray], sampling_period: float, gain: float,
             cutoff_hz: float, decimation: int, delay: float, min_speed: float | None,
             where: str) -> tuple[Processed, float]:
    rows = _record_rows(arrays, sampling_period, cutoff_hz, decimation, delay, where)
    if min_speed is None:
        speed = np.abs(np.concatenate([r[2][:, 1] for r in rows]))
        min_speed = MIN_SPEED_FRACTION * float(np.quantile(speed, 0.99))
    width = int(math.ceil(REST_MARGIN / (cutoff_hz * sampling_period * decimation)))
    parts = []
    for value, time, dec in rows:
        kept = (np.ones(time.size, dtype=bool) if min_speed == 0
                else _erode(np.abs(dec[:, 1]) >= min_speed, width))
        parts.append((time, np.full(time.size, value), gain * dec[:, 4], dec[:, :4], kept))
    data = Processed(*(np.concatenate(p) for p in zip(*parts, strict=True)))
    return data, float(min_speed)


def _check_motion(arrays: dict[str, np.ndarray], where: str) -> None:
    u = arrays["command_v"][arrays["record"] > 0]
    if u.size and np.ptp(u) == 0:
        raise DataError(f"{where}: command_v", f"the command is constant ({u[0]:g} V): the "
                        "log holds no force to fit")
    for value, rows in record_runs(arrays["record"]):
        x = arrays["position_m"][rows]
        if value > 0 and np.ptp(x) == 0:
            raise DataError(f"{where}: position_m", f"record {value:g} does not move (rows "
                            f"{rows.start + 2}-{rows.stop + 1} all read {x[0]:g} m)")


def _newey_west(w: np.ndarray, e: np.ndarray, lags: int) -> np.ndarray:
    """sum_l k(l) sum_t e_t e_{t-l} w_t w_{t-l}^T with Bartlett weights k(l) = 1 - l/(lags+1)."""
    g = w * e[:, None]
    s = g.T @ g
    for lag in range(1, lags + 1):
        c = g[lag:].T @ g[:-lag]
        s += (1 - lag / (lags + 1)) * (c + c.T)
    return s


def _least_squares(data: Processed, where: str) -> tuple[np.ndarray, np.ndarray, float]:
    w, y = data.regressor[data.kept], data.force[data.kept]
    n, p = w.shape
    if n < 10 * p:
        raise DataError(where, f"only {n} samples move faster than the minimum speed: too few "
                        f"to fit {p} parameters (lower --min-speed, or log a longer motion)")
    norms = np.linalg.norm(w, axis=0)
    ws = w / norms
    theta_s, *_ = np.linalg.lstsq(ws, y, rcond=None)
    cond = float(np.linalg.cond(ws))
    e = y - ws @ theta_s
    inv = np.linalg.inv(ws.T @ ws)
    lags = int(math.ceil(4 * (n / 100) ** (2 / 9)))
    hac = inv @ _newey_west(ws, e, lags) @ inv * n / (n - p)
    cov_s = hac
    scale = 1.0 / norms
    return theta_s * scale, cov_s * np.outer(scale, scale), cond


def rigid_fit(data: dict[str, np.ndarray], sampling_period: float, *,
              force_per_volt: float | None = None, design: Design | None = None,
              cutoff_hz: float | None = None, decimation: int | None = None,
              min_speed: float | None = None, command_delay: float | None = None,
              where: str = "data") -> RigidFit:
    """Fit F = G u = M a + F_v v + F_c sign(v) + F_off to a closed-loop position log.

    Parameters
    ----------
    data : mapping of column -> array
        ``time_s`` [s], ``command_v`` [V], ``position_m`` [m], optionally ``record``.
    sampling_period : float
        T [s]; the time must advance by T within each record.
    force_per_volt : float, optional
        G [N/V]. Without it, G = eta K_t / R from ``design``; with neither, G = 1 and the
        parameters are per volt.
    design : Design, optional
        Also the implied table mass, motor-side damping and table Coulomb friction
        (:func:`implied_mechanics`), and the default cut-off kept below its resonance.
    cutoff_hz, decimation, min_speed : optional
        The position filter's cut-off [Hz] (default: 1/40 of the sampling rate, and at most a
        fifth of the design's first natural frequency), the decimation factor (default: the
        decimated Nyquist frequency at twice the cut-off) and the speed below which samples
        are left out [m/s] (default: 5 % of the 99th percentile of ``|v|``; 0 keeps every
        sample, the protocol of the published IDIM-LS benchmarks, which suits a log without
        stick phases).
    command_delay : float, optional
        Samples from the logged command to the force it is [-]: default 0.5 (the
        zero-order hold holds u_k over the next period, so its force is centred half a
        sample later) plus the design's computation delay. Without it the viscous friction
        reads low by about M omega^2 T/2.
    where : str
        The data's name in messages.

    Returns
    -------
    RigidFit
        ``summary()`` gives the keys of ``feeddrive identify rigid --json``.
    """
    arrays = check_log(data, COLUMNS, sampling_period, where)
    _check_motion(arrays, where)
    if force_per_volt is None:
        gain = _design_gain(design)
    elif not force_per_volt > 0:
        raise DesignError("force_per_volt", f"must be > 0, got {force_per_volt}")
    else:
        gain = float(force_per_volt)
    cutoff_hz, decimation = _defaults(sampling_period, design, cutoff_hz, decimation)
    if min_speed is not None and not min_speed >= 0:
        raise DesignError("min_speed", f"must be >= 0 (0 keeps every sample), got {min_speed}")
    if command_delay is None:
        command_delay = 0.5 + (design.controller.computation_delay if design else 0)
    elif not 0 <= command_delay <= 16:
        raise DesignError("command_delay", f"must be 0 to 16 samples, got {command_delay}")
    processed, speed = _process(arrays, sampling_period, gain, cutoff_hz, decimation,
                                command_delay, min_speed, where)
    theta, cov, cond = _least_squares(processed, where)
    result = RigidFit(parameters=theta, covariance=cov, force_per_volt=gain,
                      sampling_period=sampling_period, cutoff_hz=cutoff_hz,
                      decimation=decimation, command_delay=float(command_delay),
                      min_speed=speed, condition_number=cond,
                      data=processed)
    if design is None:
        return result
    return dataclasses.replace(result, implied=implied_mechanics(design, result))


def _design_gain(design: Design | None) -> float:
    return 1.0 if design is None else force_per_volt(design)


def predict_force(result: RigidFit, data: dict[str, np.ndarray], *,
                  where: str = "data") -> tuple[Processed, np.ndarray]:
    """Another log processed as the fit's was, and the fitted model's force on it [N]."""
    arrays = check_log(data, COLUMNS, result.sampling_period, where)
    _check_motion(arrays, where)
    processed, _ = _process(arrays, result.sampling_period, result.force_per_volt,
                            result.cutoff_hz, result.decimation, result.command_delay,
                            result.min_speed, where)
    return processed, processed.regressor @ result.parameters


def validate(result: RigidFit, data: dict[str, np.ndarray], *, where: str = "data",
             samples: str = "all") -> float:
    """The fitted model's relative force error on another log [%], ``100 |F - F_hat| / |F|``.

    Parameters
    ----------
    result : RigidFit
        The fit.
    data : mapping of column -> array
        The validation log (the fit's columns), processed as the fit's was.
    where : str
        The log's name in messages.
    samples : {"all", "moving"}
        ``"all"`` (the default): every processed sample of the record, as the IDIM-LS
        benchmarks define the validation error (``validation_relative_error_percent``);
        ``"moving"``: only the samples away from rest that a fit would use
        (``validation_relative_error_moving_percent``).

    Returns
    -------
    float
        The error in percent.
    """
    if samples not in ("all", "moving"):
        raise DesignError("samples", f"expected 'all' or 'moving', got {samples!r}")
    processed, predicted = predict_force(result, data, where=where)
    keep = processed.kept if samples == "moving" else slice(None)
    return _relative_error(processed.force[keep], predicted[keep])


def implied_mechanics(design: Design, result: RigidFit) -> dict[str, float]:
    """What the fit implies for the design's keys, holding the rest of the design:

    * ``table_mass_kg`` = M - eta J_1/R^2 (J_1 the design's);
    * ``motor_damping_nms_per_rad`` = (F_v - B_t) R^2/eta (B_t the design's);
    * ``table_coulomb_n`` = F_c - eta T_c/R (the motor's Coulomb torque T_c the design's);

    each with its ``_std``, and the design's own M, F_v and F_c for comparison.
    """
    two = two_mass_of(design)
    r, eta = float(two.lead_ratio), float(two.efficiency)
    j1, bt = float(two.motor_side_inertia), float(two.table_damping)
    motor_coulomb = eta * design.friction.motor_coulomb / r
    m, fv, fc = result.parameters[:3]
    std = np.sqrt(np.diag(result.covariance))
    back_emf = float(two.motor_damping) - design.motor.damping
    return {
        "table_mass_kg": float(m - eta * j1 / r**2), "table_mass_kg_std": float(std[0]),
        "motor_damping_nms_per_rad": float((fv - bt) * r**2 / eta - back_emf),
        "motor_damping_nms_per_rad_std": float(std[1] * r**2 / eta),
        "table_coulomb_n": float(fc - motor_coulomb), "table_coulomb_n_std": float(std[2]),
        "design_mass_kg": float(two.table_mass + eta * j1 / r**2),
        "design_viscous_n_s_per_m": float(bt + eta * float(two.motor_damping) / r**2),
        "design_coulomb_n": float(design.friction.table_coulomb + motor_coulomb),
    }


def rigid_design(design: Design, result: RigidFit) -> Design:
    """``design`` with what a rigid fit implies written back.

    ``table.mass``, ``motor.damping`` and ``friction.table_coulomb`` are set to
    :func:`implied_mechanics`' values, so that evaluate, simulate and check use the measured
    machine. The constant force F_off has no design key and is not written.

    Parameters
    ----------
    design : Design
        The design the fit was made with.
    result : RigidFit
        :func:`rigid_fit`'s result.

    Returns
    -------
    Design
        The design of the measured machine.
    """
    implied = result.implied or implied_mechanics(design, result)
    for key, name in (("table.mass", "table_mass_kg"), ("motor.damping", "motor_damping_nms_per_rad"),
                      ("friction.table_coulomb", "table_coulomb_n")):
        if not implied[name] >= 0 or (key == "table.mass" and implied[name] == 0):
            raise DesignError(key, f"the fit implies {implied[name]:.4g} (from M = "
                              f"{result.parameters[0]:.4g} kg, F_v = {result.parameters[1]:.4g} "
                              f"N s/m, F_c = {result.parameters[2]:.4g} N): the log and the "
                              "design disagree (force per volt, inertia or damping)")
    return with_values(design, {"table.mass": implied["table_mass_kg"],
                                "motor.damping": implied["motor_damping_nms_per_rad"],
                                "friction.table_coulomb": implied["table_coulomb_n"]})
