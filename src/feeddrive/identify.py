"""Identification of the mechanical subsystem (Section 5.1, Eqs. 30-31, Fig. 16).

1. **Excitation**: two biased PRBS torque commands, one per direction. Each record is preceded
   by a bias-only lead-in, so the axis is already moving. The bias keeps the velocity from
   reversing, so stiction and backlash never act and Coulomb friction is a constant offset.
2. **Experiment**: the simulator run open loop (or a real machine's log): columns
   ``time_s, command_v, velocity_m_s, record``. Record 0 rows (lead-ins) are not used.
3. **Fit**:
   - remove each record's bias and join the records (Fig. 15);
   - take the spectral estimate, Welch H1 = S_yu/S_uu with coherence (S_yr/S_ur when a
     ``reference`` column is logged inside a loop);
   - fit ARMAX (Eq. 31) by the frequency-weighted least squares of Eq. 30: linearised,
     Sanathanan-Koerner iterations, then Levenberg-Marquardt on the true weighted cost.
     The weights are the inverse variance of H1 from the coherence, gamma^2/((1 - gamma^2)|H|^2),
     times an optional band weight;
   - fit the continuous structure of Eq. 7 (a slow real pole and the resonance pair), evaluated
     exactly as its ZOH equivalent, by LM from the ARMAX poles;
   - a time-domain prediction-error ARMAX for comparison;
   - with a design, recover K_eq, B and B_t, holding J_1, M_t, R, K_t and eta at the design's
     values. Standard deviations come from the LM Jacobian, propagated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.signal

from ._errors import DesignError
from .batch import make_batch
from .design import Design
from .evaluate import build_plant

__all__ = ["FitResult", "excitation", "experiment", "fit", "plant_facts"]

COLUMNS = ("time_s", "command_v", "velocity_m_s")


# --- the plant as the design states it --------------------------------------------------------

def plant_facts(design: Design) -> dict[str, float]:
    """Rigid-body and resonance facts of the velocity plant V_s -> v [SI]."""
    b = make_batch(design)
    m, _ = build_plant(b.values, b.reference_diameter)
    get = {k: float(np.asarray(v)) for k, v in m.items()}
    r, eta, j1, mass = get["lead_ratio"], get["efficiency"], get["motor_side_inertia"], \
        get["table_mass"]
    j_eq = j1 + r**2 * mass / eta
    b_eq = get["motor_damping"] + r**2 * get["table_damping"] / eta
    k_t = get["torque_per_volt"]
    k_eq = get["equivalent_stiffness"]
    return {
        "R": r, "eta": eta, "J1": j1, "M": mass, "Kt": k_t, "Keq": k_eq,
        "B": get["motor_damping"], "Bt": get["table_damping"],
        "J_eq": j_eq, "B_eq": b_eq, "tau": j_eq / b_eq if b_eq > 0 else math.inf,
        "dc_gain": r * k_t / b_eq if b_eq > 0 else math.inf,
        "rigid_gain": r * k_t / j_eq,
        "wn": math.sqrt(k_eq * (1 / mass + r**2 / (eta * j1))),
    }


def physical_model(design: Design, output: str = "table"):
    """Continuous (numerator, denominator) of V_s -> v_t (Eq. 7) or V_s -> v_m, high power first."""
    f = plant_facts(design)
    j, m, r, eta, k, b, bt, kt = (f[x] for x in ("J1", "M", "R", "eta", "Keq", "B", "Bt", "Kt"))
    a1 = (j * bt + b * m) / (j * m)
    a2 = b * bt / (j * m) + (j * eta + r**2 * m) * k / (j * m * eta)
    a3 = b * k / (j * m) + r**2 * bt * k / (j * m * eta)
    den = np.array([1.0, a1, a2, a3])
    if output == "table":
        num = np.array([r * kt * k / (j * m)])
    else:
        num = r * kt / (j * m) * np.array([m, bt, k])
    return num, den


# --- excitation ---------------------------------------------------------------------------------

def _prbs(n_samples: int, clock: int, seed: int) -> np.ndarray:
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
    """The paper's pair of biased PRBS commands, sized from the design.

    * record length (each): 20 slow-pole time constants J_eq/B_eq (between 2 s and 30 s), so
      the Welch estimate resolves frequencies below the slow pole and the DC gain is measured;
    * clock: the PRBS -3 dB band (0.44/clock period) reaches 1.5 x the resonance frequency;
    * bias: the lead-in plus the record travel at the bias velocity fills 70 % of
      ``guides.stroke``; the bias also overcomes the Coulomb and static friction;
    * amplitude: the velocity swing about the bias stays within half the bias velocity, and
      bias + amplitude stays within 90 % of ``amplifier.max_command``.
    """
    f = plant_facts(design)
    t = design.controller.sampling_period
    rec = duration if duration is not None else min(max(20 * f["tau"], 2.0), 30.0)
    f_res = f["wn"] / (2 * math.pi)
    clk = clock if clock is not None else max(1, int(0.44 / (1.5 * f_res * t)))
    if clk < 1:
        raise DesignError("--clock", "must be at least 1 sample")
    lead = min(3 * f["tau"], rec)
    n_rec, n_lead = int(round(rec / t)), int(round(lead / t))
    stroke = design.guides.stroke
    if stroke is None:
        raise DesignError("guides.stroke", "the excitation needs the stroke to size its travel")
    v_b = 0.7 * stroke / (lead + rec)
    if design.motor.max_speed:
        v_b = min(v_b, 0.5 * design.motor.max_speed * f["R"])
    friction_v = (f["R"] / f["eta"] * max(design.friction.table_coulomb,
                                          design.friction.table_static)
                  + design.friction.motor_coulomb) / f["Kt"]
    bias = v_b / f["dc_gain"] + friction_v
    umax = 0.9 * design.amplifier.max_command
    p1, p2 = _prbs(n_rec, clk, seed), _prbs(n_rec, clk, seed + 1)
    swing = max(np.abs(_table_velocity_response(design, p)).max() for p in (p1, p2))
    amp = min(umax - bias, 0.5 * v_b / swing)
    if amp <= 0.02 * bias or bias >= umax:
        raise DesignError("guides.stroke", f"a {rec:.3g} s record cannot fit the stroke of "
                          f"{stroke:g} m within amplifier.max_command {design.amplifier.max_command:g} V "
                          "(shorten it with --duration or widen the stroke)")
    parts = [np.full(n_lead, bias), bias + amp * p1, np.full(n_lead, -bias), -bias - amp * p2]
    record = np.concatenate([np.zeros(n_lead), np.ones(n_rec), np.zeros(n_lead),
                             np.full(n_rec, 2.0)])
    u = np.concatenate(parts)
    info = {"record_s": rec, "lead_in_s": lead, "clock_samples": clk, "bias_v": bias,
            "amplitude_v": amp, "bias_velocity_m_s": v_b, "travel_m": v_b * (lead + rec),
            "slow_time_constant_s": f["tau"], "resonance_hz": f_res,
            "band_hz": 0.44 / (clk * t)}
    return Excitation(time_s=np.arange(u.size) * t, command_v=u, record=record, info=info)


def experiment(design: Design, command: np.ndarray, record: np.ndarray, output: str = "table",
               snr_db: float = 30.0, seed: int = 0, closed_loop_reference=None):
    """A virtual experiment: the simulator driven open loop by ``command`` [V].

    Returns columns time_s, command_v, velocity_m_s, record. Measurement noise is white, with
    the rms of the bias-free velocity over the records divided by 10^(snr_db/20).
    """
    from .simulate import simulate_axes

    res = simulate_axes([design], np.asarray(command)[None], open_loop=True)
    v = (res.velocity if output == "table" else res.motor_velocity)[0]
    t = design.controller.sampling_period
    return {"time_s": np.arange(v.size) * t, "command_v": res.command[0],
            "velocity_m_s": _with_noise(v, np.asarray(record), snr_db, seed), "record": record}


def _with_noise(v: np.ndarray, record: np.ndarray, snr_db: float, seed: int) -> np.ndarray:
    """``v`` plus white noise whose rms is the bias-free signal's over 10^(snr_db/20)."""
    signal = np.concatenate([v[record == r] - v[record == r].mean()
                             for r in np.unique(record[record > 0])])
    noise = np.sqrt(np.mean(signal**2)) / 10 ** (snr_db / 20)
    return v + noise * np.random.default_rng(seed).standard_normal(v.size)


# --- fitting ------------------------------------------------------------------------------------

@dataclass
class FitResult:
    """Everything ``feeddrive identify fit`` reports; fitted values end in ``_``."""

    sampling_period: float
    output: str
    freq_hz_: np.ndarray
    spectral_: np.ndarray
    coherence_: np.ndarray
    armax_a_: np.ndarray
    armax_b_: np.ndarray
    continuous_num_: np.ndarray
    continuous_den_: np.ndarray
    continuous_cov_: np.ndarray
    pem_a_: np.ndarray
    pem_b_: np.ndarray
    pem_c_: np.ndarray
    simulation_fit_percent_: float
    pem_simulation_fit_percent_: float
    residuals_: np.ndarray
    physical_: dict[str, float] = field(default_factory=dict)

    def response(self, theta: np.ndarray) -> np.ndarray:
        """The fitted continuous structure's ZOH response at theta = omega T."""
        return _zoh_response(self.continuous_num_, self.continuous_den_, self.sampling_period,
                             theta)

    def summary(self) -> dict[str, object]:
        den, num = self.continuous_den_, self.continuous_num_
        poles = np.roots(den)
        pair = poles[np.argmax(np.abs(poles.imag))]
        wn = float(abs(pair))
        out: dict[str, object] = {
            "a1": float(den[1]), "a2": float(den[2]), "a3": float(den[3]),
            # the constant numerator term is R K_t K_eq/(J_1 M_t) for either output
            "b1": float(num[-1]),
            "natural_frequency_rad_s": wn,
            # the fit is in log omega_n and log zeta: relative std = std of the log
            "natural_frequency_rad_s_std": wn * float(np.sqrt(self.continuous_cov_[1, 1])),
            "damping_ratio": float(-pair.real / wn),
            "damping_ratio_std": float(-pair.real / wn * np.sqrt(self.continuous_cov_[2, 2])),
            "dc_gain": float(num[-1] / den[3]),
            "rigid_body_gain": float(num[-1] / den[2]),
            "armax": {"na": len(self.armax_a_) - 1, "nb": len(self.armax_b_) - 1,
                      "a": self.armax_a_.tolist(), "b": self.armax_b_.tolist()},
            "pem_armax": {"a": self.pem_a_.tolist(), "b": self.pem_b_.tolist(),
                          "c": self.pem_c_.tolist(),
                          "simulation_fit_percent": self.pem_simulation_fit_percent_},
            "simulation_fit_percent": self.simulation_fit_percent_,
            "output": self.output,
        }
        if self.output == "motor":
            out["numerator"] = num.tolist()
        out.update(self.physical_)
        return out


def _zoh_response(num, den, t, theta):
    """Exact ZOH equivalent of num/den (distinct poles) at z = exp(j theta)."""
    poles = np.roots(den)
    dden = np.polyval(np.polyder(den), poles)
    res = np.polyval(num, poles) / dden
    zm1 = np.expm1(1j * np.asarray(theta))[..., None]
    st = poles * t
    gain = np.where(np.abs(st) < 1e-12, t, np.expm1(st) / np.where(st == 0, 1, poles))
    return np.sum(res * gain / (zm1 + (-np.expm1(st))), axis=-1)


def _check(data: dict[str, np.ndarray], sampling_period: float, where: str):
    for col in COLUMNS:
        if col not in data:
            raise DesignError(where, f"missing column '{col}' (have: {', '.join(data)})")
    arrays = {k: np.asarray(v, dtype=float) for k, v in data.items()}
    n = arrays["time_s"].size
    bad = ~np.isfinite(np.column_stack([arrays[c] for c in COLUMNS])).all(axis=1)
    if bad.any():
        rows = np.nonzero(bad)[0][:5] + 2  # +1 for the header, +1 for 1-based rows
        raise DesignError(where, f"NaN or empty values in rows {', '.join(map(str, rows))}")
    dt = np.diff(arrays["time_s"])
    if (dt <= 0).any():
        row = int(np.nonzero(dt <= 0)[0][0]) + 3
        raise DesignError(f"{where}: time_s", f"time is not increasing at row {row}")
    if np.abs(dt - sampling_period).max() > 1e-6 * sampling_period + 1e-9:
        row = int(np.argmax(np.abs(dt - sampling_period))) + 3
        raise DesignError(f"{where}: time_s", f"not uniformly sampled at --sampling-period "
                          f"{sampling_period:g} s (row {row}: step {dt[row - 3]:g} s)")
    if "record" not in arrays:
        arrays["record"] = np.ones(n)
    return arrays


def _records(arrays, order: int, where: str, closed_loop: bool):
    records = []
    for r in np.unique(arrays["record"]):
        if r <= 0:
            continue
        sel = arrays["record"] == r
        u, y = arrays["command_v"][sel], arrays["velocity_m_s"][sel]
        if u.size < 40 * order:
            raise DesignError(f"{where}: record {r:g}", f"{u.size} samples is too short for a "
                              f"model of order {order} (need at least {40 * order})")
        if y.min() < 0 < y.max():
            k = int(np.nonzero(np.sign(y) != np.sign(np.median(y)))[0][0])
            tm = arrays["time_s"][sel][k]
            raise DesignError(f"{where}: record {r:g}", f"the velocity reverses at t = {tm:g} s: "
                              "the bias was too small, so stiction and backlash act")
        rec = {"u": u - u.mean(), "y": y - y.mean()}
        if closed_loop:
            ref = arrays["reference"][sel]
            rec["r"] = ref - np.linspace(ref[0], ref[-1], ref.size)
        records.append(rec)
    if not records:
        raise DesignError(where, "no record with record > 0")
    return records


def _spectral(records, nperseg: int | None, t: float, closed_loop: bool):
    """Welch H1 = S_xy/S_xu averaged over the records, x = u (open loop) or the reference r
    (closed loop, r as instrument), with the coherence of x and y."""
    n_min = min(r["u"].size for r in records)
    seg = nperseg or int(2 ** math.floor(math.log2(max(n_min // 2, 64))))
    fs = 1.0 / t
    acc = {"xu": 0.0, "xy": 0.0, "xx": 0.0, "yy": 0.0}
    for rec in records:
        x = rec["r"] if closed_loop else rec["u"]
        w = rec["u"].size
        f, p = scipy.signal.csd(x, rec["u"], fs=fs, nperseg=seg)
        acc["xu"] = acc["xu"] + w * p
        acc["xy"] = acc["xy"] + w * scipy.signal.csd(x, rec["y"], fs=fs, nperseg=seg)[1]
        acc["xx"] = acc["xx"] + w * scipy.signal.welch(x, fs=fs, nperseg=seg)[1]
        acc["yy"] = acc["yy"] + w * scipy.signal.welch(rec["y"], fs=fs, nperseg=seg)[1]
    h = acc["xy"] / acc["xu"]
    coh = np.clip(np.abs(acc["xy"]) ** 2 / (acc["xx"] * acc["yy"]), 0, 1)
    keep = f > 0
    return f[keep], h[keep], coh[keep]


def _sk_armax(h, theta, w, na, nb, iters=20):
    """Sanathanan-Koerner: min sum w |A h - B|^2 / |A_prev|^2, linear in (a, b)."""
    zeta = np.exp(-1j * theta)
    powers_a = zeta[:, None] ** np.arange(1, na + 1)
    powers_b = zeta[:, None] ** np.arange(1, nb + 1)
    prev = np.ones_like(h)
    sqrt_w = np.sqrt(w)
    x = None
    for _ in range(iters):
        scale = sqrt_w / np.abs(prev)
        m = np.hstack([(h[:, None] * powers_a) * scale[:, None], -powers_b * scale[:, None]])
        rhs = -h * scale
        mr = np.vstack([m.real, m.imag])
        norms = np.linalg.norm(mr, axis=0)
        sol, *_ = np.linalg.lstsq(mr / norms, np.concatenate([rhs.real, rhs.imag]), rcond=None)
        x = sol / norms
        prev = 1 + powers_a @ x[:na]
    return np.r_[1.0, x[:na]], np.r_[0.0, x[na:]]


def _lm_armax(h, theta, w, a, b):
    na = len(a) - 1
    zeta = np.exp(-1j * theta)

    def resid(p):
        aa, bb = np.r_[1.0, p[:na]], np.r_[0.0, p[na:]]
        model = np.polyval(bb[::-1], zeta) / np.polyval(aa[::-1], zeta)
        r = np.sqrt(w) * (h - model)
        return np.concatenate([r.real, r.imag])

    sol = scipy.optimize.least_squares(resid, np.r_[a[1:], b[1:]], method="lm", x_scale="jac")
    return np.r_[1.0, sol.x[:na]], np.r_[0.0, sol.x[na:]]


def _continuous_params_to_poly(p, output):
    sigma, wn, zeta = np.exp(p[0]), np.exp(p[1]), np.exp(p[2])
    den = np.polymul([1.0, sigma], [1.0, 2 * zeta * wn, wn**2])
    num = p[3:] if output == "motor" else np.array([p[3]])
    return num, den


def _fit_continuous(h, theta, w, t, poles_z, output):
    s = np.log(poles_z.astype(complex)) / t
    pair = s[np.argmax(np.abs(s.imag))]
    real = s[np.argmin(np.abs(s.imag))]
    wn0 = abs(pair)
    zeta0 = min(max(-pair.real / wn0, 1e-4), 0.9)
    sigma0 = max(-real.real, 1e-3)
    base = [np.log(sigma0), np.log(wn0), np.log(zeta0)]
    den = np.polymul([1.0, sigma0], [1.0, 2 * zeta0 * wn0, wn0**2])
    # numerator linear given the poles: least squares for the initial value
    n_num = 3 if output == "motor" else 1
    cols = []
    for k in range(n_num):
        num = np.zeros(n_num)
        num[k] = 1.0
        cols.append(_zoh_response(num, den, t, theta))
    m = np.column_stack(cols) * np.sqrt(w)[:, None]
    rhs = h * np.sqrt(w)
    sol, *_ = np.linalg.lstsq(np.vstack([m.real, m.imag]), np.concatenate([rhs.real, rhs.imag]),
                              rcond=None)

    def resid(p):
        num, den = _continuous_params_to_poly(p, output)
        r = np.sqrt(w) * (h - _zoh_response(num, den, t, theta))
        return np.concatenate([r.real, r.imag])

    x0 = np.r_[base, sol]
    fit = scipy.optimize.least_squares(resid, x0, method="lm", x_scale="jac")
    dof = max(2 * theta.size - fit.x.size, 1)
    s2 = 2 * fit.cost / dof
    jac = fit.jac
    cov = np.linalg.pinv(jac.T @ jac) * s2
    return fit.x, cov


def _pem_armax(records, a, b, nc=None):
    """Time-domain prediction-error ARMAX: e = (A y - B u) / C, least squares on e."""
    na, nb = len(a) - 1, len(b) - 1
    nc = na if nc is None else nc
    skip = 10 * (na + nb)

    def resid(p):
        aa, bb, cc = np.r_[1.0, p[:na]], np.r_[0.0, p[na:na + nb]], np.r_[1.0, p[na + nb:]]
        if np.abs(np.roots(cc)).max(initial=0) >= 1:
            return np.full(sum(r["y"].size - skip for r in records), 1e3)
        out = [scipy.signal.lfilter(aa, cc, r["y"]) - scipy.signal.lfilter(bb, cc, r["u"])
               for r in records]
        return np.concatenate([e[skip:] for e in out])

    x0 = np.r_[a[1:], b[1:], np.zeros(nc)]
    scale = np.sqrt(np.mean(np.concatenate([r["y"] for r in records]) ** 2))
    sol = scipy.optimize.least_squares(lambda p: resid(p) / scale, x0, method="lm",
                                       x_scale="jac", max_nfev=200)
    p = sol.x
    return np.r_[1.0, p[:na]], np.r_[0.0, p[na:na + nb]], np.r_[1.0, p[na + nb:]]


def _simulation_fit(records, b, a) -> tuple[float, np.ndarray]:
    """Free-run simulation fit [%] of B/A on the records (never a one-step prediction)."""
    err, ref, residuals = 0.0, 0.0, []
    for r in records:
        yh = scipy.signal.lfilter(b, a, r["u"])
        e = r["y"] - yh
        skip = min(len(e) // 10, 200)
        err += np.sum(e[skip:] ** 2)
        ref += np.sum((r["y"][skip:] - r["y"][skip:].mean()) ** 2)
        residuals.append(e)
    return float(100 * (1 - math.sqrt(err / ref))), np.concatenate(residuals)


def _physical(design: Design, p, cov, output):
    """K_eq, B, B_t from the fitted continuous structure, J_1, M_t, R, K_t, eta held."""
    f = plant_facts(design)
    j, m, r, eta, kt = (f[x] for x in ("J1", "M", "R", "eta", "Kt"))

    def model(q):
        k, b, bt = np.exp(q)
        a1 = (j * bt + b * m) / (j * m)
        a2 = b * bt / (j * m) + (j * eta + r**2 * m) * k / (j * m * eta)
        a3 = b * k / (j * m) + r**2 * bt * k / (j * m * eta)
        num = [r * kt * k / (j * m)] if output == "table" else list(
            r * kt / (j * m) * np.array([m, bt, k]))
        return np.array([a1, a2, a3, *num])

    def solve(params):
        num, den = _continuous_params_to_poly(params, output)
        target = np.r_[den[1:], num]
        sol = scipy.optimize.least_squares(lambda q: model(q) / target - 1,
                                           np.log([f["Keq"], max(f["B"], 1e-6), max(f["Bt"], 1e-3)]),
                                           method="lm")
        return np.exp(sol.x)

    est = solve(p)
    jac = np.empty((3, p.size))
    for i in range(p.size):
        dp = np.zeros(p.size)
        dp[i] = 1e-6 * max(abs(p[i]), 1e-3)
        jac[:, i] = (solve(p + dp) - solve(p - dp)) / (2 * dp[i])
    std = np.sqrt(np.maximum(np.diag(jac @ cov @ jac.T), 0))
    return {"equivalent_stiffness_n_per_m": float(est[0]),
            "equivalent_stiffness_n_per_m_std": float(std[0]),
            "motor_damping": float(est[1]), "motor_damping_std": float(std[1]),
            "table_damping": float(est[2]), "table_damping_std": float(std[2])}


def fit(data: dict[str, np.ndarray], sampling_period: float, output: str = "table",
        design: Design | None = None, na: int = 3, nb: int = 3, band_hz=None,
        nperseg: int | None = None, where: str = "data") -> FitResult:
    """Identify the velocity plant from biased-PRBS data (see the module docstring)."""
    if output not in ("table", "motor"):
        raise DesignError("--output", f"expected table or motor, got {output!r}")
    arrays = _check(data, sampling_period, where)
    closed = "reference" in arrays
    if design is not None:
        limit = design.amplifier.max_command
        if np.abs(arrays["command_v"]).max() >= limit * (1 - 1e-9):
            raise DesignError(f"{where}: command_v", f"the command reaches amplifier.max_command "
                              f"({limit:g} V): it saturates, and the data are not linear")
    records = _records(arrays, max(na, nb), where, closed)
    t = sampling_period
    f, h, coh = _spectral(records, nperseg, t, closed)
    theta = 2 * np.pi * f * t
    w = coh / np.maximum(1 - coh, 1e-6) / np.abs(h) ** 2
    if band_hz is not None:
        lo, hi = band_hz
        w = w * np.where((f >= lo) & (f <= hi), 1.0, 1e-3)
    w = w / w.max()
    a, b = _sk_armax(h, theta, w, na, nb)
    a, b = _lm_armax(h, theta, w, a, b)
    p, cov = _fit_continuous(h, theta, w, t, np.roots(a), output)
    num, den = _continuous_params_to_poly(p, output)
    sim_fit, residuals = _simulation_fit(records, b, a)
    pa, pb, pc = _pem_armax(records, a, b)
    pem_fit, _ = _simulation_fit(records, pb, pa)
    phys = _physical(design, p, cov, output) if design is not None else {}
    return FitResult(sampling_period=t, output=output, freq_hz_=f, spectral_=h, coherence_=coh,
                     armax_a_=a, armax_b_=b, continuous_num_=num, continuous_den_=den,
                     continuous_cov_=cov, pem_a_=pa, pem_b_=pb, pem_c_=pc,
                     simulation_fit_percent_=sim_fit, pem_simulation_fit_percent_=pem_fit,
                     residuals_=residuals, physical_=phys)


def experiment_closed_loop(design: Design, output: str = "table", snr_db: float = 30.0,
                           seed: int = 0, duration: float | None = None):
    """A virtual experiment logged inside the servo loop: the position command is a biased
    ramp whose velocity carries a PRBS, the design's controller closes the loop, and the log
    holds the command (``reference``), V_s and the velocity. Fit it with S_yr/S_ur."""
    from .simulate import simulate_axes

    ex = excitation(design, duration=duration, seed=seed)
    t = design.controller.sampling_period
    v_b = ex.info["bias_velocity_m_s"]
    direction = np.where(ex.record == 2, -1.0, 1.0)
    direction[(ex.record == 0) & (np.arange(ex.record.size) > ex.record.size // 2)] = -1.0
    prbs = np.zeros(ex.record.size)
    for r, s in ((1, seed + 7), (2, seed + 8)):
        sel = ex.record == r
        prbs[sel] = _prbs(int(sel.sum()), ex.info["clock_samples"], s)
    velocity_ref = direction * v_b * (1.0 + 0.4 * prbs)
    reference = np.cumsum(velocity_ref) * t
    res = simulate_axes([design], reference[None], bound=0.5 * (design.guides.stroke or 1.0))
    v = (res.velocity if output == "table" else res.motor_velocity)[0]
    return {"time_s": np.arange(v.size) * t, "command_v": res.command[0],
            "velocity_m_s": _with_noise(v, ex.record, snr_db, seed), "record": ex.record,
            "reference": reference}


def bode_figure(result: FitResult, path, design: Design | None = None) -> None:
    """Fig. 16: the physical model (with a design), the spectral estimate and the fit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.sampling_period
    f = result.freq_hz_
    theta = 2 * np.pi * f * t
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    curves = [("spectral estimate (Welch H1)", result.spectral_, dict(color="0.6", lw=0.8)),
              ("fitted Eq. 7 structure", result.response(theta), dict(color="tab:blue"))]
    if design is not None:
        num, den = physical_model(design, result.output)
        curves.insert(0, ("physical model (design)", _zoh_response(num, den, t, theta),
                          dict(color="k", ls="--")))
    for label, h, style in curves:
        axes[0].semilogx(f, 20 * np.log10(np.abs(h)), label=label, **style)
        axes[1].semilogx(f, np.degrees(np.unwrap(np.angle(h))), **style)
    axes[2].semilogx(f, result.coherence_, color="tab:green")
    axes[0].set_ylabel("|G_m| [dB re 1 m/(V s)]")
    axes[1].set_ylabel("phase [deg]")
    axes[2].set_ylabel("coherence")
    axes[2].set_xlabel("frequency [Hz]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_title(f"V_s -> {result.output} velocity: identification (Fig. 16)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
