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
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.signal

from ..design.batch import make_batch
from ..design.files import with_values
from ..design.schema import Design
from ..errors import DataError, DesignError
from ..model.controller import controller_from_values
from ..model.drive import drive_z_batch
from ..model.mechanics import two_mass_of
from .logs import check_log
from .structure import params_to_poly, zoh_polynomials, zoh_response

__all__ = ["COLUMNS", "MISFIT_LIMIT", "SIMULATION_FIT_LIMIT", "PlantFit", "fit", "identified_design"]

COLUMNS = ("time_s", "command_v", "velocity_m_s")


@dataclass(frozen=True)
class PlantFit:
    """Everything ``feeddrive identify fit`` reports: the spectral estimate, the ARMAX and
    continuous fits with their covariance, the PEM comparison and the physical parameters."""

    sampling_period: float
    output: str
    freq_hz: np.ndarray
    spectral: np.ndarray
    coherence: np.ndarray
    armax_a: np.ndarray
    armax_b: np.ndarray
    continuous_num: np.ndarray
    continuous_den: np.ndarray
    continuous_params: np.ndarray  # log sigma, log omega_n, log zeta, numerator
    continuous_cov: np.ndarray
    low_frequency_limit_hz: float  # 1 / the shortest record: the data say nothing below
    pem_a: np.ndarray
    pem_b: np.ndarray
    pem_c: np.ndarray
    simulation_fit_percent: float
    pem_simulation_fit_percent: float
    residuals: np.ndarray
    physical: dict[str, float] = field(default_factory=dict)
    #: why the fit cannot be trusted, when it cannot (empty for a sound fit)
    warnings: list[str] = field(default_factory=list)

    def response(self, theta: np.ndarray) -> np.ndarray:
        """The fitted continuous structure's ZOH response at theta = omega T."""
        return zoh_response(self.continuous_num, self.continuous_den, self.sampling_period,
                             theta)

    def summary(self) -> dict[str, object]:
        """The keys of ``feeddrive identify fit --json``: every identified quantity with its
        ``_std`` (propagated from the parameters' covariance by the delta method)."""
        values, std = _with_std(self.continuous_params, self.continuous_cov, self.output)
        out: dict[str, object] = {}
        for name, value in values.items():
            out[name] = value
            out[f"{name}_std"] = std[name]
        out.update({
            "low_frequency_limit_hz": self.low_frequency_limit_hz,
            "armax": {"na": len(self.armax_a) - 1, "nb": len(self.armax_b) - 1,
                      "a": self.armax_a.tolist(), "b": self.armax_b.tolist()},
            "pem_armax": {"a": self.pem_a.tolist(), "b": self.pem_b.tolist(),
                          "c": self.pem_c.tolist(),
                          "simulation_fit_percent": self.pem_simulation_fit_percent},
            "simulation_fit_percent": self.simulation_fit_percent,
            "output": self.output,
        })
        if self.output == "motor":
            out["numerator"] = self.continuous_num.tolist()
        out.update(self.physical)
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return out


def _quantities(p: np.ndarray, output: str) -> dict[str, float]:
    """The identified quantities of the structure's parameters (log sigma, log omega_n,
    log zeta, numerator)."""
    num, den = params_to_poly(p, output)
    return {"a1": float(den[1]), "a2": float(den[2]), "a3": float(den[3]),
            # the constant numerator term is R K_t K_eq/(J_1 M_t) for either output
            "b1": float(num[-1]),
            "natural_frequency_rad_s": float(np.exp(p[1])), "damping_ratio": float(np.exp(p[2])),
            "slow_pole_rad_s": float(np.exp(p[0])),
            "dc_gain_m_s_per_v": float(num[-1] / den[3]),
            "rigid_body_gain_m_s2_per_v": float(num[-1] / den[2])}


def _with_std(p: np.ndarray, cov: np.ndarray, output: str):
    """:func:`_quantities` and their standard deviations, J cov J^T with J by central
    differences (steps of 1e-6 of each parameter's scale)."""
    values = _quantities(p, output)
    jac = np.empty((len(values), p.size))
    for i in range(p.size):
        step = np.zeros(p.size)
        step[i] = 1e-6 * (1.0 if i < 3 else max(abs(p[i]), 1e-300))
        hi, lo = _quantities(p + step, output), _quantities(p - step, output)
        jac[:, i] = [(hi[k] - lo[k]) / (2 * step[i]) for k in values]
    std = np.sqrt(np.maximum(np.diag(jac @ cov @ jac.T), 0))
    return values, dict(zip(values, map(float, std), strict=True))


def _records(arrays, order: int, where: str, closed_loop: bool, prefilter=None):
    """The records of the log (record > 0), each with its mean taken out; ``prefilter`` (b,
    a), the drive's torque-command filters, applied to each record's command first (started
    at rest at its first value), so that the fit is of the mechanics behind them."""
    records = []
    for r in np.unique(arrays["record"]):
        if r <= 0:
            continue
        sel = arrays["record"] == r
        u, y = arrays["command_v"][sel], arrays["velocity_m_s"][sel]
        if u.size < 40 * order:
            raise DataError(f"{where}: record {r:g}", f"{u.size} samples is too short for a "
                              f"model of order {order} (need at least {40 * order})")
        if y.min() < 0 < y.max():
            k = int(np.nonzero(np.sign(y) != np.sign(np.median(y)))[0][0])
            tm = arrays["time_s"][sel][k]
            raise DataError(f"{where}: record {r:g}", f"the velocity reverses at t = {tm:g} s: "
                              "the bias was too small, so stiction and backlash act")
        if prefilter is not None:
            b, a = prefilter
            u = scipy.signal.lfilter(b, a, u, zi=scipy.signal.lfilter_zi(b, a) * u[0])[0]
        rec = {"u": u - u.mean(), "y": y - y.mean()}
        if closed_loop:
            ref = arrays["reference"][sel]
            rec["r"] = ref - np.linspace(ref[0], ref[-1], ref.size)
        records.append(rec)
    if not records:
        raise DataError(where, "no record with record > 0")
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
        cols.append(zoh_response(num, den, t, theta))
    m = np.column_stack(cols) * np.sqrt(w)[:, None]
    rhs = h * np.sqrt(w)
    sol, *_ = np.linalg.lstsq(np.vstack([m.real, m.imag]), np.concatenate([rhs.real, rhs.imag]),
                              rcond=None)

    def resid(p):
        num, den = params_to_poly(p, output)
        r = np.sqrt(w) * (h - zoh_response(num, den, t, theta))
        return np.concatenate([r.real, r.imag])

    x0 = np.r_[base, sol]
    fit = scipy.optimize.least_squares(resid, x0, method="lm", x_scale="jac")
    dof = max(2 * theta.size - fit.x.size, 1)
    return fit.x, _covariance(fit.jac, 2 * fit.cost / dof)


def _covariance(jac: np.ndarray, s2: float) -> np.ndarray:
    """s^2 (J^T J)^-1, inverted with J's columns scaled to unit norm: the parameters span
    many decades (log sigma against a numerator near 1e9), and an unscaled pseudo-inverse
    would drop the small columns' directions and report them exact."""
    norms = np.linalg.norm(jac, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    js = jac / norms
    return np.linalg.pinv(js.T @ js) * s2 / np.outer(norms, norms)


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


def _pem_structure(records, p0, c0, t, output):
    """Refine the continuous structure in the time domain: prediction errors
    e = (A y - B u)/C of its exact ZOH equivalent B/A (:func:`zoh_polynomials`) with a free
    noise model C, least squares on e over all records. The Welch estimate only starts at its
    first bin (fs/nperseg); the records themselves also hold the slow pole and the DC gain.
    The covariance s^2 (J^T J)^-1 is the prediction-error one: e is white when the model holds.
    Returns the parameters, their covariance and C, or None when the search leaves the
    starting cost or the finite numbers behind (then the frequency-domain fit stands)."""
    skip = 60
    n_p = len(p0)
    scale = np.sqrt(np.mean(np.concatenate([r["y"] for r in records]) ** 2))
    n_res = sum(r["y"].size - skip for r in records)

    def resid(q):
        c = np.r_[1.0, q[n_p:]]
        num, den = params_to_poly(q[:n_p], output)
        if not (np.isfinite(num).all() and np.isfinite(den).all() and np.isfinite(c).all()) or (
                np.abs(np.roots(c)).max(initial=0) >= 1):
            return np.full(n_res, 1e3)
        b, a = zoh_polynomials(num, den, t)
        if not (np.isfinite(b).all() and np.isfinite(a).all()):
            return np.full(n_res, 1e3)
        out = [scipy.signal.lfilter(a, c, r["y"]) - scipy.signal.lfilter(b, c, r["u"])
               for r in records]
        return np.concatenate([e[skip:] for e in out]) / scale

    start = np.r_[p0, c0[1:]]
    sol = scipy.optimize.least_squares(resid, start, method="lm", x_scale="jac", max_nfev=400)
    r0 = resid(start)
    if not (np.isfinite(sol.x).all() and sol.cost <= 0.5 * float(r0 @ r0)):
        return None  # the search went astray: keep the frequency-domain fit
    cov = _covariance(sol.jac, 2 * sol.cost / max(n_res - sol.x.size, 1))
    return sol.x[:n_p], cov[:n_p, :n_p], np.r_[1.0, sol.x[n_p:]]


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
    """K_eq, B, B_t from the fitted continuous structure, J_1, M_t, R, K_t and eta held at the
    design's values; standard deviations propagated from the fit's covariance."""
    two = two_mass_of(design)

    def model(q):
        k, b, bt = np.exp(q)
        num, den = two.with_values(equivalent_stiffness=k, motor_damping=b,
                                   table_damping=bt).velocity_polynomials(output)
        return np.r_[den[1:], num]

    def solve(params):
        num, den = params_to_poly(params, output)
        target = np.r_[den[1:], num]
        start = np.log([float(two.equivalent_stiffness), max(float(two.motor_damping), 1e-6),
                        max(float(two.table_damping), 1e-3)])
        sol = scipy.optimize.least_squares(lambda q: model(q) / target - 1, start, method="lm")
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
            "motor_damping_nms_per_rad": float(est[1]),
            "motor_damping_nms_per_rad_std": float(std[1]),
            "table_damping_n_s_per_m": float(est[2]), "table_damping_n_s_per_m_std": float(std[2])}


def fit(data: dict[str, np.ndarray], sampling_period: float, *, output: str = "table",
        design: Design | None = None, na: int = 3, nb: int = 3,
        band_hz: tuple[float, float] | None = None, nperseg: int | None = None,
        where: str = "data") -> PlantFit:
    """Identify the velocity plant from biased-PRBS data (Eqs. 30-31; see the module docstring).

    Parameters
    ----------
    data : mapping of str to ndarray
        The columns of :data:`COLUMNS` (and optionally ``record`` and ``reference``).
    sampling_period : float
        T_s [s].
    output : {"table", "motor"}
        Which velocity was logged.
    design : Design, optional
        With it, K_eq, B and B_t are recovered (:class:`PlantFit`'s physical parameters).
    na, nb : int
        The orders of the fitted denominator and numerator.
    band_hz : tuple of float, optional
        (lo, hi) [Hz]: the band the fit weights.
    nperseg : int, optional
        The Welch segment length (default from the records' length).
    where : str
        The data's name in messages.

    Returns
    -------
    PlantFit
        The fitted discrete model, its spectral estimate and coherence, and (with ``design``)
        the physical parameters.

    Raises
    ------
    DataError
        Naming the data and record: a record too short for the segment length, a velocity
        that reverses within a record (the bias is too small), no record.
    DesignError
        For an ``output`` or ``band_hz`` out of range.
    """
    if output not in ("table", "motor"):
        raise DesignError("output", f"expected table or motor, got {output!r}")
    if design is not None and design.get("drive.current_loop_bandwidth") is not None:
        raise DesignError("drive.current_loop_bandwidth", "identification does not model the "
                          "drive's current loop yet (its lag is inside the ZOH): remove it "
                          "for the fit (docs/robust.md)")
    if band_hz is not None and not 0 <= band_hz[0] < band_hz[1]:
        raise DesignError("band_hz", f"expected 0 <= LO < HI, got {band_hz}")
    arrays = check_log(data, COLUMNS, sampling_period, where)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        result = _fit(arrays, sampling_period, output, design, na, nb, band_hz, nperseg, where)
    overflowed = any("overflow" in str(w.message) for w in caught
                     if issubclass(w.category, RuntimeWarning))
    result.warnings.extend(_sanity(result, design, overflowed))
    for text in result.warnings:
        warnings.warn(f"{where}: {text}", UserWarning, stacklevel=2)
    return result


def _drive_filters(design: Design | None):
    """The design's torque-command filters as a difference equation (b, a), or None."""
    if design is None:
        return None
    ctrl = controller_from_values(make_batch(design).values)
    if ctrl.drive_num is None:
        return None
    b, a = drive_z_batch(ctrl.drive_num, ctrl.drive_den)
    return b, a


def _fit(arrays, sampling_period, output, design, na, nb, band_hz, nperseg, where) -> PlantFit:
    closed = "reference" in arrays
    if design is not None:
        limit = design.amplifier.max_command
        if np.abs(arrays["command_v"]).max() >= limit * (1 - 1e-9):
            raise DataError(f"{where}: command_v", f"the command reaches amplifier.max_command "
                              f"({limit:g} V): it saturates, and the data are not linear")
    records = _records(arrays, max(na, nb), where, closed, _drive_filters(design))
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
    pa, pb, pc = _pem_armax(records, a, b)
    pem_fit, _ = _simulation_fit(records, pb, pa)
    notes = []
    if not closed:  # (inside a loop u is correlated with the noise: keep the instrument fit)
        refined = _pem_structure(records, p, pc, t, output)
        if refined is not None:
            p, cov, _ = refined
        else:
            notes.append("the time-domain refinement went astray, so the frequency-domain fit "
                         "is reported: below the Welch estimate's first bin (the slow pole, "
                         "the DC gain) it is extrapolated")
    num, den = params_to_poly(p, output)
    sim_fit, residuals = _simulation_fit(records, *zoh_polynomials(num, den, t))
    phys = _physical(design, p, cov, output) if design is not None else {}
    return PlantFit(sampling_period=t, output=output, freq_hz=f, spectral=h, coherence=coh,
                    armax_a=a, armax_b=b, continuous_num=num, continuous_den=den,
                    continuous_params=p, continuous_cov=cov,
                    low_frequency_limit_hz=1.0 / (t * min(r["u"].size for r in records)),
                    pem_a=pa, pem_b=pb, pem_c=pc,
                    simulation_fit_percent=sim_fit, pem_simulation_fit_percent=pem_fit,
                    residuals=residuals, physical=phys, warnings=notes)


def _exact_mechanics(design: Design, result: PlantFit, start: dict[str, float]):
    """K_eq, B, B_t and J_1 whose G_m is the fitted structure itself (M_t, R, K_t and eta held):
    four parameters for the four coefficients of the table output's Eq. 7. None when the
    fitted coefficients admit no such mechanics (a residual above 1e-9)."""
    two = two_mass_of(design)
    num, den = result.continuous_num, result.continuous_den
    target = np.r_[den[1:], num]

    def resid(q):
        k, b, bt, j1 = np.exp(q)
        m_num, m_den = two.with_values(equivalent_stiffness=k, motor_damping=b, table_damping=bt,
                                       motor_side_inertia=j1).velocity_polynomials(result.output)
        return np.r_[m_den[1:], m_num] / target - 1

    q0 = np.log([start["equivalent_stiffness_n_per_m"], max(start["motor_damping_nms_per_rad"], 1e-9),
                 max(start["table_damping_n_s_per_m"], 1e-9), float(two.motor_side_inertia)])
    sol = scipy.optimize.least_squares(resid, q0, method="lm", xtol=1e-15, ftol=1e-15)
    if np.abs(sol.fun).max() > 1e-9:
        return None
    return dict(zip(("equivalent_stiffness", "motor_damping", "table_damping",
                     "motor_side_inertia"), np.exp(sol.x), strict=True))


#: the median misfit of the fitted structure to the spectral estimate, over the coherent band,
#: past which the fit is said not to describe the data (sound fits are near 5 %)
MISFIT_LIMIT = 0.25
#: the free-run simulation fit [%] below which the fit explains why it is low
SIMULATION_FIT_LIMIT = 50.0


def _sanity(result: PlantFit, design: Design | None, overflowed: bool) -> list[str]:
    """What makes a fit untrustworthy: an overflow in the search, a structure that misses the
    data, a resonance outside the data's band, or (with the design) a resonance or stiffness
    far from the design's."""
    out = []
    if overflowed:
        out.append("the search overflowed (numpy): the fitted parameters are unreliable")
    f, h, coh = result.freq_hz, result.spectral, result.coherence
    good = coh > 0.9
    if not good.any():
        good = coh >= np.quantile(coh, 0.75)
    theta = 2 * np.pi * f[good] * result.sampling_period
    with np.errstate(all="ignore"):
        misfit = float(np.median(np.abs(result.response(theta) / h[good] - 1)))
    if not misfit <= MISFIT_LIMIT:
        out.append(f"the fitted structure misses the data by {misfit:.0%} (median over the "
                   f"coherent band; a sound fit is near 5 %): is the velocity the other one "
                   f"(--output motor / table), or the data of another plant?")
    if not result.simulation_fit_percent >= SIMULATION_FIT_LIMIT:
        out.append(f"simulation_fit_percent is {result.simulation_fit_percent:.3g} %: the "
                   "fitted model driven by the command alone (free run, 100 % exact) misses "
                   "the logged velocity. Noise, drift, friction the bias did not hold constant "
                   "and the slightly wrong phase of a lightly damped resonance all count "
                   "against a free run; trust the parameters by their _std, not by this")
    poles = np.roots(result.continuous_den)
    wn = float(np.abs(poles[np.argmax(np.abs(poles.imag))]))
    top = float(f[good].max()) if good.any() else float(f.max())
    if not np.isfinite(wn) or wn / (2 * np.pi) > 1.25 * top:
        out.append(f"the fitted resonance ({wn / (2 * np.pi):.4g} Hz) lies above the data's "
                   f"coherent band (up to {top:.4g} Hz): the data do not show it")
    if design is not None:
        two = two_mass_of(design)
        ratio = wn / float(two.natural_frequency)
        if not 0.5 < ratio < 2:
            out.append(f"the fitted resonance {wn:.4g} rad/s is {ratio:.3g} times the design's "
                       f"{float(two.natural_frequency):.4g} rad/s")
        k = result.physical.get("equivalent_stiffness_n_per_m")
        if k is not None and not 0.1 < k / float(two.equivalent_stiffness) < 10:
            out.append(f"the identified K_eq {k:.4g} N/m is {k / float(two.equivalent_stiffness):.3g} "
                       f"times the design's {float(two.equivalent_stiffness):.4g} N/m")
    return out


def identified_design(design: Design, result: PlantFit) -> Design:
    """``design`` with the identified mechanics written back, so that its G_m is the fitted one.

    ``measured.equivalent_stiffness`` = K_eq, ``measured.motor_side_inertia`` = J_1, and the
    damping keys ``motor.damping`` = B (less the back-EMF damping of a voltage amplifier) and
    ``table.damping`` = B_t: the four that make the design's Eq. 7 the fitted structure, with
    M_t, R, K_t and eta the design's. Where no four do (a motor-side fit has more coefficients),
    J_1 stays the design's and K_eq, B, B_t are the fit's physical parameters.

    Parameters
    ----------
    design : Design
        The design the fit was made with.
    result : PlantFit
        :func:`fit`'s result (with its physical parameters).

    Returns
    -------
    Design
        The design with the measured values.
    """
    phys = result.physical
    if not phys:
        raise DesignError("design", "writing a design needs the fit's physical parameters: "
                          "fit with the design given")
    exact = _exact_mechanics(design, result, phys)
    values = exact if exact is not None else {
        "equivalent_stiffness": phys["equivalent_stiffness_n_per_m"],
        "motor_damping": phys["motor_damping_nms_per_rad"],
        "table_damping": phys["table_damping_n_s_per_m"]}
    two = two_mass_of(design)
    back_emf = float(two.motor_damping) - design.motor.damping
    motor_damping = values["motor_damping"] - back_emf
    if motor_damping < 0:
        raise DesignError("motor.damping", f"the identified motor-side damping "
                          f"{values['motor_damping']:.3g} N m s/rad is below the amplifier's "
                          f"back-EMF damping {back_emf:.3g}: the fit and the design disagree")
    out = {"measured.equivalent_stiffness": values["equivalent_stiffness"],
           "motor.damping": motor_damping, "table.damping": values["table_damping"]}
    if exact is not None:
        out["measured.motor_side_inertia"] = exact["motor_side_inertia"]
    return with_values(design, out)
