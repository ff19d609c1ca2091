"""The paper's excitation (Section 5.1): two biased PRBS torque commands, one per direction.

Each record is preceded by a bias-only lead-in, so the axis is already moving. The bias keeps the
velocity from reversing, so stiction and backlash never act and Coulomb friction is a constant
offset (docs/identification.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from ..design.schema import Design
from ..errors import DesignError
from ..model.mechanics import two_mass_of
from .structure import physical_model

__all__ = ["Excitation", "excitation", "prbs"]


def prbs(n_samples: int, clock: int, seed: int) -> np.ndarray:
    """A maximum-length binary sequence of +-1, each bit held for ``clock`` samples."""
    bits = int(math.ceil(n_samples / clock))
    order = max(4, int(math.ceil(math.log2(bits + 1))))
    rng = np.random.default_rng(seed)
    state = rng.integers(0, 2, order)
    state[0] = 1
    seq = scipy.signal.max_len_seq(order, state=state)[0][:bits] * 2.0 - 1.0
    return np.repeat(seq, clock)[:n_samples]


def _table_velocity_response(design: Design, u: np.ndarray) -> np.ndarray:
    """Linear table-velocity response to ``u`` (zero initial state), exact ZOH."""
    num, den = physical_model(design, "table")
    t = design.controller.sampling_period
    sys = scipy.signal.cont2discrete((num, den), t, method="zoh")
    return scipy.signal.lfilter(np.ravel(sys[0]), sys[1], u)


@dataclass
class Excitation:
    """The signal and how it was sized."""

    time_s: np.ndarray
    command_v: np.ndarray
    record: np.ndarray
    info: dict[str, float]


def excitation(design: Design, duration: float | None = None, clock: int | None = None,
               seed: int = 0) -> Excitation:
    """The paper's pair of biased PRBS commands, sized from the design (Section 5.1, Fig. 16).

    * record length (each): 20 slow-pole time constants J_eq/B_eq (between 2 s and 30 s), so
      the Welch estimate resolves frequencies below the slow pole and the DC gain is measured;
    * clock: the PRBS -3 dB band (0.44/clock period) reaches 1.5 x the resonance frequency;
    * bias: the lead-in plus the record travel at the bias velocity fills 70 % of
      ``guides.stroke``; the bias also overcomes the Coulomb and static friction;
    * amplitude: the velocity swing about the bias stays within half the bias velocity, and
      bias + amplitude stays within 90 % of ``amplifier.max_command``.

    Parameters
    ----------
    design : Design
        The axis the signal is for.
    duration : float, optional
        Each record's length [s] instead of the rule above.
    clock : int, optional
        Samples per PRBS bit instead of the rule above.
    seed : int
        The PRBS's seed.

    Returns
    -------
    Excitation
        ``time_s``, ``command_v`` [V], ``record`` (1, 2; 0 in the lead-in) and ``info``, how
        each was sized.
    """
    two = two_mass_of(design)
    tau = float(two.time_constant)
    ratio, eta, k_t = float(two.lead_ratio), float(two.efficiency), float(two.torque_per_volt)
    t = design.controller.sampling_period
    rec = duration if duration is not None else min(max(20 * tau, 2.0), 30.0)
    f_res = float(two.natural_frequency) / (2 * math.pi)
    clk = clock if clock is not None else max(1, int(0.44 / (1.5 * f_res * t)))
    if clk < 1:
        raise DesignError("clock", "must be at least 1 sample")
    lead = min(3 * tau, rec)
    n_rec, n_lead = int(round(rec / t)), int(round(lead / t))
    stroke = design.guides.stroke
    if stroke is None:
        raise DesignError("guides.stroke", "the excitation needs the stroke to size its travel")
    v_b = 0.7 * stroke / (lead + rec)
    if design.motor.max_speed:
        v_b = min(v_b, 0.5 * design.motor.max_speed * ratio)
    friction_v = (ratio / eta * max(design.friction.table_coulomb, design.friction.table_static)
                  + design.friction.motor_coulomb) / k_t
    bias = v_b / float(two.dc_gain) + friction_v
    umax = 0.9 * design.amplifier.max_command
    p1, p2 = prbs(n_rec, clk, seed), prbs(n_rec, clk, seed + 1)
    swing = max(np.abs(_table_velocity_response(design, p)).max() for p in (p1, p2))
    amp = min(umax - bias, 0.5 * v_b / swing)
    if amp <= 0.02 * bias or bias >= umax:
        raise DesignError("guides.stroke", f"a {rec:.3g} s record cannot fit the stroke of "
                          f"{stroke:g} m within amplifier.max_command {design.amplifier.max_command:g} V "
                          "(shorten the record or widen the stroke)", parameter="duration")
    parts = [np.full(n_lead, bias), bias + amp * p1, np.full(n_lead, -bias), -bias - amp * p2]
    record = np.concatenate([np.zeros(n_lead), np.ones(n_rec), np.zeros(n_lead),
                             np.full(n_rec, 2.0)])
    u = np.concatenate(parts)
    info = {"record_s": rec, "lead_in_s": lead, "clock_samples": clk, "bias_v": bias,
            "amplitude_v": amp, "bias_velocity_m_s": v_b, "travel_m": v_b * (lead + rec),
            "slow_time_constant_s": tau, "resonance_hz": f_res,
            "band_hz": 0.44 / (clk * t)}
    return Excitation(time_s=np.arange(u.size) * t, command_v=u, record=record, info=info)
