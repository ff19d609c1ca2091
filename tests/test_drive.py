"""The drive as built (``[drive]``): a current loop, a torque-command low-pass and notches,
against an independent model assembled from python-control blocks (tests/reference.py's loop,
with the current loop as a continuous lag in series with the two-mass plant, discretised by
``control.sample_system`` with it, and each filter as its continuous transfer function
discretised by python-control's prewarped bilinear map), and against the filters' continuous
forms at their centre and edges."""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import parse_design, with_values
from feeddrive.model.mechanics import two_mass_of

from conftest import EXAMPLES
from reference import Reference

LOWER = EXAMPLES / "xy_table_lower_axis.toml"


def continuous_filters(drive: dict) -> list[tuple[ct.TransferFunction, float]]:
    """Each filter of a drive table (SI numbers) as (continuous H(s), its prewarp omega)."""
    out = []
    if "drive.torque_filter" in drive:
        tau = drive["drive.torque_filter"]
        out.append((ct.tf([1.0], [tau, 1.0]), 1.0 / tau))
    if "drive.torque_filter_frequency" in drive:
        w = 2 * math.pi * drive["drive.torque_filter_frequency"]
        zeta = drive.get("drive.torque_filter_damping", 0.7)
        out.append((ct.tf([w * w], [1.0, 2 * zeta * w, w * w]), w))
    for prefix in ("drive.notch", "drive.notch2"):
        if f"{prefix}_frequency" in drive:
            w = 2 * math.pi * drive[f"{prefix}_frequency"]
            zeta = 1 / (2 * drive.get(f"{prefix}_quality", 0.7))
            d = drive.get(f"{prefix}_depth", 0.0)
            out.append((ct.tf([1.0, 2 * d * zeta * w, w * w], [1.0, 2 * zeta * w, w * w]), w))
    return out


class DriveReference(Reference):
    """tests/reference.py's loop with the drive: the plant is the two-mass model (of the
    design without its drive) in series with 1/(1 + s/omega_c), sampled by python-control;
    the filters multiply the velocity controller's output (``filter_at``, which the base
    class's responses read)."""

    def __init__(self, design, drive: dict):
        data = design.model_dump(exclude_none=True)
        data.pop("drive")
        bare = parse_design(data)  # the design without its drive
        super().__init__(bare)
        a, b = two_mass_of(bare).state_space()
        # outputs: the table x_t and the motor side x_t + delta
        plant = ct.ss(a, b[:, None], np.array([[1.0, 0, 0, 0], [1.0, 1, 0, 0]]),
                      np.zeros((2, 1)))
        if "drive.current_loop_bandwidth" in drive:
            wc = 2 * math.pi * drive["drive.current_loop_bandwidth"]
            plant = ct.series(ct.ss(ct.tf([wc], [1.0, wc])), plant)
        self.sampled = ct.sample_system(plant, self.t, "zoh")
        self.filters = [ct.sample_system(h, self.t, "bilinear", prewarp_frequency=w)
                        for h, w in continuous_filters(drive)]

    def filter_at(self, z):
        out = np.ones_like(z)
        for h in self.filters:
            out = out * h(z)
        return out

    def plant(self, theta):
        z = np.exp(1j * np.atleast_1d(theta))
        a, b, c = self.sampled.A, self.sampled.B[:, 0], self.sampled.C
        m = z[:, None, None] * np.eye(a.shape[0]) - a
        x = np.linalg.solve(m, np.broadcast_to(b[:, None], m.shape[:-1] + (1,)))[..., 0]
        delay = z ** (-self.c.computation_delay)
        p_t, p_m = (x @ c[0]) * delay, (x @ c[1]) * delay
        motor = self.c.position_feedback == "motor", self.c.velocity_feedback == "motor"
        return p_t, (p_m if motor[0] else p_t), (p_m if motor[1] else p_t)

    def poles(self):
        c, t = self.c, self.t
        rows = [self.sampled.C[1] if c.position_feedback == "motor" else self.sampled.C[0],
                self.sampled.C[1] if c.velocity_feedback == "motor" else self.sampled.C[0]]
        sensors = ct.ss(self.sampled.A, self.sampled.B, np.vstack(rows), np.zeros((2, 1)), t)
        h = ct.ss([[0.0]], [[0.0, 1.0]], [[-1.0 / t]], [[c.kp, 1.0 / t]], t)
        gvc = ct.tf([c.kv * (1 + t / c.tau_vi * c.ki), -c.kv * self.p], [1.0, -self.p], t)
        chain = ct.series(sensors, h, ct.ss(gvc))
        for filt in self.filters:
            chain = ct.series(ct.ss(filt), chain)
        if c.computation_delay:
            chain = ct.series(ct.ss(ct.tf([1.0], [1.0] + [0.0] * c.computation_delay, t)), chain)
        return ct.poles(ct.feedback(chain, 1))


DRIVES = {
    "current loop, low-pass and notch": {"drive.current_loop_bandwidth": 800.0,
                                         "drive.torque_filter": 2.0e-4,
                                         "drive.notch_frequency": 600.0,
                                         "drive.notch_quality": 1.0, "drive.notch_depth": 0.1},
    "current loop and a shallow notch": {"drive.current_loop_bandwidth": 1500.0,
                                         "drive.notch_frequency": 700.0,
                                         "drive.notch_quality": 1.5, "drive.notch_depth": 0.2},
    "second-order low-pass and two notches": {"drive.torque_filter_frequency": 900.0,
                                              "drive.torque_filter_damping": 0.6,
                                              "drive.notch_frequency": 650.0,
                                              "drive.notch2_frequency": 800.0,
                                              "drive.notch2_quality": 2.0,
                                              "drive.notch2_depth": 0.3},
    # a full notch at a quarter of the sampling frequency: L = 0 at theta = pi/2 itself,
    # where the search's two halves meet
    "a full notch at fs/4": {"drive.notch_frequency": 500.0, "drive.notch_quality": 2.0,
                             "drive.notch2_frequency": 800.0, "drive.notch2_quality": 2.0,
                             "drive.notch2_depth": 0.3},
    "current loop alone": {"drive.current_loop_bandwidth": 400.0},
}


@pytest.mark.parametrize("name", list(DRIVES))
def test_the_drive_agrees_with_an_independent_model(lower_axis, name):
    """Margins, modulus margin, bandwidth, G_o's phase margin, the peak command gain, the
    circle's radius error and the pole radius to 1e-6, certified; and the drive moves them."""
    drive = DRIVES[name]
    design = with_values(lower_axis, drive)
    got = fd.evaluate(design)
    ref = DriveReference(design, drive)
    assert bool(got.stable) and bool(got.certified)
    margins = ref.margins("L")
    go = ref.margins("Go")
    assert got.loop_phase_margin_deg.item() == pytest.approx(margins["pm"], rel=1e-6)
    assert got.loop_gain_margin_db.item() == pytest.approx(margins["gm"], rel=1e-6)
    assert got.phase_margin_deg.item() == pytest.approx(go["pm"], rel=1e-6)
    modulus = ref.extremum(lambda th: np.abs(1 + ref.responses(th)["L"]))
    assert got.modulus_margin.item() == pytest.approx(modulus, rel=1e-6)
    peak = -ref.extremum(lambda th: -np.abs(ref.responses(th)["Gsat"]))
    assert got.peak_command_gain_v_per_m.item() == pytest.approx(peak, rel=1e-6)
    assert got.bandwidth_rad_s.item() == pytest.approx(ref.bandwidth(), rel=1e-6)
    theta_i = design.operation.feed / design.operation.circle_radius * ref.t
    gain = abs(ref.responses(np.array([theta_i]))["Gc"][0])
    assert got.radius_error_m.item() == pytest.approx((gain - 1) * design.operation.circle_radius,
                                                      rel=1e-6)
    assert got.pole_radius.item() == pytest.approx(np.abs(ref.poles()).max(), rel=1e-9)
    bare = fd.evaluate(lower_axis)
    assert abs(got.loop_phase_margin_deg.item() - bare.loop_phase_margin_deg.item()) > 0.5


def test_a_notch_at_its_centre_and_edges_is_the_continuous_filter(lower_axis):
    """Prewarped at f_n, the discrete notch's gain at f_n is its depth and its phase 0, as
    the continuous filter's. Its -3 dB edges are the continuous filter's, f_n (sqrt(1 +
    zeta^2) -+ zeta), moved by the bilinear map: the discrete filter at f is the continuous
    one at c tan(pi f T) / (2 pi), c = omega_n / tan(omega_n T / 2); at the continuous edges
    mapped back, a full notch's gain is 1/sqrt(2) and its phase -+45 deg."""
    from feeddrive.design import make_batch
    from feeddrive.model.drive import drive_polynomials, drive_response

    fn, q = 300.0, 0.8
    zeta, w = 1 / (2 * q), 2 * math.pi * fn
    for depth in (0.0, 0.25):
        design = with_values(lower_axis, {"drive.notch_frequency": fn, "drive.notch_quality": q,
                                          "drive.notch_depth": depth})
        num, den = drive_polynomials(make_batch(design).values)
        t = design.controller.sampling_period
        c = w / math.tan(w * t / 2)

        def at(f, num=num, den=den, t=t):
            return drive_response(num, den, np.expm1(1j * np.array([2 * math.pi * f * t])))[0]

        def continuous(s, d=depth):
            return (s * s + 2 * d * zeta * w * s + w * w) / (s * s + 2 * zeta * w * s + w * w)

        assert abs(at(fn)) == pytest.approx(depth, abs=1e-12)
        if depth:
            assert np.angle(at(fn)) == pytest.approx(0.0, abs=1e-9)
        for edge in (fn * (math.sqrt(1 + zeta**2) - zeta), fn * (math.sqrt(1 + zeta**2) + zeta)):
            f = math.atan(2 * math.pi * edge / c) / (math.pi * t)  # the edge, mapped back
            assert at(f) == pytest.approx(continuous(2j * math.pi * edge), rel=1e-12)
            assert at(edge) == pytest.approx(continuous(1j * c * math.tan(math.pi * edge * t)),
                                             rel=1e-12)
            if depth == 0.0:
                assert abs(at(f)) == pytest.approx(1 / math.sqrt(2), rel=1e-12)
                assert abs(np.degrees(np.angle(at(f)))) == pytest.approx(45.0, abs=1e-9)


def test_the_current_loop_lags_45_degrees_at_its_bandwidth(lower_axis):
    """The plant with a current loop of f_c is the plant without it times 1/(1 + s/omega_c)
    in continuous time: at f_c its extra phase is -45 deg and its gain 1/sqrt(2)."""
    from feeddrive.model.mechanics import two_mass_of

    fc = 500.0
    with_loop = two_mass_of(with_values(lower_axis, {"drive.current_loop_bandwidth": fc}))
    a, b = with_loop.state_space()
    a0, b0 = two_mass_of(lower_axis).state_space()
    s = 2j * math.pi * fc
    x = np.linalg.solve(s * np.eye(5) - a, b)[0]
    x0 = np.linalg.solve(s * np.eye(4) - a0, b0)[0]
    assert np.degrees(np.angle(x / x0)) == pytest.approx(-45.0, abs=1e-9)
    assert abs(x / x0) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


def test_a_drive_and_an_envelope_together(lower_axis):
    """The worst case over the envelope of a loop with a drive is the least of its points,
    each evaluated as a design with that payload (python-control's model at the worst)."""
    drive = DRIVES["current loop, low-pass and notch"]
    design = with_values(lower_axis, {**drive, "envelope.payloads": [0.0, 40.0]})
    worst = fd.evaluate(design)
    assert bool(worst.certified)
    refs = [DriveReference(with_values(lower_axis, {**drive, "operation.payload": m}), drive)
            for m in (0.0, 40.0)]
    pm = min(r.margins("L")["pm"] for r in refs)
    assert worst.loop_phase_margin_deg.item() == pytest.approx(pm, rel=1e-6)


def test_optimize_tunes_a_notch(tmp_path):
    """--vary drive.notch_frequency and drive.notch_depth: the front's designs are certified,
    their notches inside the ranges, and the compromise file holds the tuned notch."""
    text = LOWER.read_text().replace("[requirements]", "[drive]\nnotch_frequency = \"400 Hz\"\n"
                                     "current_loop_bandwidth = \"800 Hz\"\n\n[requirements]")
    file = tmp_path / "drive.toml"
    file.write_text(text)
    done = run_cli("optimize", file, "--vary", "drive.notch_frequency=150Hz:600Hz",
                   "--vary", "drive.notch_depth=0:0.5", "--vary", "controller.kp=50:300:log",
                   "--vary", "controller.kv=50:400:log", "--objective", "bandwidth_rad_s:max",
                   "--pop", "16", "--evaluations", "160", "--out", tmp_path / "run")
    assert done.returncode == 0, done.stderr
    best = fd.load_design(tmp_path / "run" / "best.toml")
    assert 150.0 <= best.drive.notch_frequency <= 600.0
    assert 0.0 <= best.drive.notch_depth <= 0.5
    assert bool(fd.check(best).all_passed)


@pytest.mark.parametrize(("line", "key"), [
    ('notch_frequency = "1 kHz"', "drive.notch_frequency"),
    ('torque_filter_frequency = "1.2 kHz"', "drive.torque_filter_frequency"),
    ('torque_filter = "0.05 ms"', "drive.torque_filter"),
    ('notch_frequency = "300 Hz"\nnotch_depth = 1.5', "drive.notch_depth"),
    ('notch_frequency = "300 Hz"\nnotch_quality = 0', "drive.notch_quality"),
    ('current_loop_bandwidth = "-5 Hz"', "drive.current_loop_bandwidth"),
])
def test_bad_drives_are_one_line_naming_the_key(tmp_path, line, key):
    file = tmp_path / "bad.toml"
    file.write_text(LOWER.read_text().replace("[requirements]",
                                              f"[drive]\n{line}\n\n[requirements]"))
    done = run_cli("check", file)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0], done.stderr


def test_a_varied_notch_past_nyquist_names_it(lower_axis):
    design = with_values(lower_axis, {"drive.notch_frequency": 300.0})
    with pytest.raises(fd.DesignError, match="drive.notch_frequency"):
        fd.evaluate(design, vary={"drive.notch_frequency": [300.0, 1200.0]})


def test_to_control_holds_the_drive_as_its_own_block(lower_axis, tmp_path):
    """fd.to_control: the filters as the block "drive", the current loop a state of the
    plants; python-control's margins of its L are the evaluation's, and the block is
    python-control's own prewarped bilinear map of each continuous filter."""
    drive = DRIVES["current loop, low-pass and notch"]
    design = with_values(lower_axis, drive)
    systems = fd.to_control(design)
    assert systems["P_table"].nstates == 5  # the two-mass plant, its integrator, the current loop
    theta = np.linspace(0.05, 3.0, 7)
    z = np.exp(1j * theta)
    own = DriveReference(design, drive)
    block = np.array([complex(systems["drive"](zk)) for zk in z])
    assert block == pytest.approx(own.filter_at(z), rel=1e-9)
    # its L at the evaluation's crossovers (python-control's own margin() misses them on
    # this loop of 13 states: it reads 3.2 deg at a frequency where |L| = 0.77)
    got = fd.evaluate(design)
    t = design.controller.sampling_period
    at_gain = complex(systems["L"](np.exp(1j * got.loop_gain_crossover_rad_s.item() * t)))
    assert abs(at_gain) == pytest.approx(1.0, rel=1e-9)
    assert 180 - abs(np.degrees(np.angle(at_gain))) == pytest.approx(
        got.loop_phase_margin_deg.item(), rel=1e-7)
    at_phase = complex(systems["L"](np.exp(1j * got.loop_phase_crossover_rad_s.item() * t)))
    assert -20 * np.log10(abs(at_phase)) == pytest.approx(got.loop_gain_margin_db.item(),
                                                          rel=1e-7)
    from feeddrive.interop import export_systems

    exported = json.loads(export_systems(design, tmp_path / "sys.json").read_text())
    assert "filters" in exported["systems"]["drive"]["description"]
    assert len(exported["systems"]["P_table"]["A"]) == 5


def test_identification_takes_the_drive_s_filters_out(lower_axis):
    """identify fit --design with a drive's filters: the logged command is filtered by them
    before the fit, so the fit is of the mechanics behind them. A virtual experiment through
    the filters (the simulator's difference equations) gives back the design's resonance
    and K_eq, as tests/test_identify.py holds a fit without a drive; the same data fitted
    without the design's filters miss them. A current loop is refused, naming it."""
    from feeddrive.identify import excitation, experiment, physical_model
    from feeddrive.identify.fit import fit

    drive = {"drive.torque_filter": 3e-4, "drive.notch_frequency": 300.0,
             "drive.notch_depth": 0.3, "drive.notch_quality": 1.0}
    design = with_values(lower_axis, {**drive, "friction.table_coulomb": 30.0})
    bare = with_values(lower_axis, {"friction.table_coulomb": 30.0})
    ex = excitation(design)
    data = experiment(design, ex.command_v, ex.record, snr_db=30.0, seed=1)
    t = design.controller.sampling_period
    got = fit(data, t, design=design).summary()
    _, den = physical_model(design)
    pair = np.roots(den)[np.argmax(np.abs(np.roots(den).imag))]
    assert got["natural_frequency_rad_s"] == pytest.approx(abs(pair), rel=0.01)
    k_eq = two_mass_of(design).equivalent_stiffness
    assert got["equivalent_stiffness_n_per_m"] == pytest.approx(float(k_eq), rel=0.05)
    with pytest.warns(UserWarning, match="misses the data"):  # the filters left in
        fit(data, t, design=bare)
    with pytest.raises(fd.DesignError, match="drive.current_loop_bandwidth"):
        fit(data, t, design=with_values(design, {"drive.current_loop_bandwidth": 800.0}))


def test_the_report_and_explorer_responses_hold_the_drive(lower_axis):
    """fd.frequency_responses (the report's and the explorer's Bode and Nyquist plots): L with
    the drive is the independent model's L; G_m the continuous plant with the current loop."""
    from feeddrive.analysis.responses import frequency_responses

    drive = DRIVES["current loop, low-pass and notch"]
    design = with_values(lower_axis, drive)
    got = frequency_responses(design, n=50)
    theta = got.omega.values * design.controller.sampling_period
    ref = DriveReference(design, drive)
    assert got.L.values == pytest.approx(ref.responses(theta)["L"], rel=1e-9)
    bare = frequency_responses(lower_axis, n=50)
    lag = 1 / (1 + 1j * got.omega.values / (2 * math.pi * drive["drive.current_loop_bandwidth"]))
    assert got.Gm.values == pytest.approx(bare.Gm.values * lag, rel=1e-9)


@pytest.mark.parametrize("name", ["current loop, low-pass and notch",
                                  "second-order low-pass and two notches"])
def test_the_simulator_runs_the_drive(lower_axis, name):
    """The linear time loop with the drive's difference equations and the current loop's
    state follows python-control's response of fd.to_control's G_c (its filters the block
    held against python-control's own bilinear map above) to a small step, sample by
    sample; the drive changes the response."""
    from feeddrive.timedomain import simulate_axes

    design = with_values(lower_axis, {**DRIVES[name], "amplifier.saturate": False})
    t = design.controller.sampling_period
    n = 400
    command = np.full(n, 1e-6)
    command[0] = 0.0
    sim = simulate_axes([design], command[None], friction=False, engine="numpy")
    steps = np.arange(n)
    oracle = ct.forced_response(fd.to_control(design)["Gc"], steps * t, command).outputs
    simulated = sim.position_m.values[0]
    assert np.max(np.abs(simulated - oracle)) < 1e-9 * 1e-6
    bare = simulate_axes([with_values(lower_axis, {"amplifier.saturate": False})],
                         command[None], friction=False, engine="numpy")
    assert np.max(np.abs(bare.position_m.values[0] - simulated)) > 1e-3 * 1e-6
