"""Identification against known truth: virtual experiments on the bundled examples."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.identify import (
    excitation,
    experiment,
    experiment_closed_loop,
    fit,
    physical_model,
    zoh_response,
)
from feeddrive.model import two_mass_of

from conftest import EXAMPLES

FRICTION = {"friction.table_coulomb": 30.0, "friction.motor_coulomb": 0.02}


def truth_of(design):
    num, den = physical_model(design)
    poles = np.roots(den)
    pair = poles[np.argmax(np.abs(poles.imag))]
    return num, den, abs(pair), -pair.real / abs(pair)


@pytest.fixture(scope="module", params=["lower", "upper"])
def case(request):
    design = with_values(fd.load_design(EXAMPLES / f"xy_table_{request.param}_axis.toml"),
                         FRICTION)
    ex = excitation(design)
    data = experiment(design, ex.command_v, ex.record, snr_db=30.0, seed=1)
    return design, ex, data, fit(data, design.controller.sampling_period, design=design)


def check_accuracy(design, result, band=True):
    num, den, wn, zeta = truth_of(design)
    s = result.summary()
    f = two_mass_of(design)
    assert s["natural_frequency_rad_s"] == pytest.approx(wn, rel=0.01)
    assert 0.5 * zeta < s["damping_ratio"] < 2 * zeta
    assert s["rigid_body_gain_m_s2_per_v"] == pytest.approx(f.rigid_body_gain, rel=0.02)
    assert s["dc_gain_m_s_per_v"] == pytest.approx(f.dc_gain, rel=0.05)
    assert s["equivalent_stiffness_n_per_m"] == pytest.approx(f.equivalent_stiffness, rel=0.05)
    if band:
        t = design.controller.sampling_period
        hz = np.geomspace(5.0, 0.25 / t, 600)  # 5 Hz to half the Nyquist frequency
        away = np.abs(hz / (wn / (2 * np.pi)) - 1) > 0.03
        theta = 2 * np.pi * hz[away] * t
        db = 20 * np.log10(np.abs(result.response(theta) / zoh_response(num, den, t, theta)))
        assert np.abs(db).max() < 0.5


def test_open_loop_fit_recovers_the_plant(case):
    design, _, _, result = case
    check_accuracy(design, result)
    s = result.summary()
    assert s["simulation_fit_percent"] > 80  # a free-run simulation, not a one-step prediction
    assert s["equivalent_stiffness_n_per_m_std"] < 0.05 * s["equivalent_stiffness_n_per_m"]
    assert s["armax"]["na"] == 3 and len(s["armax"]["b"]) == 4
    # the Jacobian's standard deviations are honest: the truth lies within 4 of them
    _, _, wn, _ = truth_of(design)
    assert abs(s["natural_frequency_rad_s"] - wn) < 4 * s["natural_frequency_rad_s_std"] + 1e-9
    assert s["natural_frequency_rad_s_std"] < 1e-3 * wn


def test_excitation_keeps_direction_and_limits(case):
    design, ex, data, _ = case
    info = ex.info
    assert np.abs(ex.command_v).max() <= 0.9 * design.amplifier.max_command + 1e-12
    v = data["velocity_m_s"]
    assert v[ex.record == 1].min() > 0 and v[ex.record == 2].max() < 0  # never reverses
    assert info["band_hz"] >= 1.5 * info["resonance_hz"] * 0.999
    assert info["travel_m"] <= design.guides.stroke
    assert info["record_s"] >= 4 * info["slow_time_constant_s"]


def test_closed_loop_fit_with_reference_as_instrument():
    design = with_values(fd.load_design(EXAMPLES / "xy_table_lower_axis.toml"), FRICTION)
    data = experiment_closed_loop(design, snr_db=30.0, seed=2)
    result = fit(data, design.controller.sampling_period, design=design)
    check_accuracy(design, result, band=False)


def test_same_seed_same_data_same_fit():
    design = with_values(fd.load_design(EXAMPLES / "xy_table_lower_axis.toml"), FRICTION)
    ex = excitation(design, duration=3.0)
    a = experiment(design, ex.command_v, ex.record, seed=3)
    b = experiment(design, ex.command_v, ex.record, seed=3)
    assert np.array_equal(a["velocity_m_s"], b["velocity_m_s"])
    t = design.controller.sampling_period
    assert fit(a, t).summary() == fit(b, t).summary()


@pytest.fixture(scope="module")
def small_data():
    design = fd.load_design(EXAMPLES / "xy_table_lower_axis.toml")
    ex = excitation(design, duration=2.0)
    return design, experiment(design, ex.command_v, ex.record, seed=0)


def _bad(data, **changes):
    out = {k: np.array(v, dtype=float) for k, v in data.items()}
    for k, v in changes.items():
        if v is None:
            out.pop(k)
        else:
            out[k] = v
    return out


def test_bad_data_is_named(small_data):
    design, data = small_data
    t = design.controller.sampling_period
    with pytest.raises(fd.DataError, match="missing column 'velocity_m_s'"):
        fit(_bad(data, velocity_m_s=None), t)
    v = data["velocity_m_s"].copy()
    v[10] = np.nan
    with pytest.raises(fd.DataError, match="NaN .* rows 12"):
        fit(_bad(data, velocity_m_s=v), t)
    time = data["time_s"].copy()
    time[5], time[6] = time[6], time[5]
    with pytest.raises(fd.DataError, match="not increasing"):
        fit(_bad(data, time_s=time), t)
    with pytest.raises(fd.DataError, match="uniformly sampled"):
        fit(data, 2 * t)
    rec = data["record"].copy()
    first = np.nonzero(rec == 1)[0][0]
    rec[rec > 0] = 0
    rec[first:first + 50] = 1
    with pytest.raises(fd.DataError, match="too short"):
        fit(_bad(data, record=rec), t)
    rev = data["velocity_m_s"].copy()
    rev[data["record"] == 1] -= rev[data["record"] == 1].mean()  # zero-mean: it reverses
    with pytest.raises(fd.DataError, match="reverses"):
        fit(_bad(data, velocity_m_s=rev), t)
    low = with_values(design, {"amplifier.max_command": 0.1})
    with pytest.raises(fd.DataError, match="saturates"):
        fit(data, t, design=low)


def test_stroke_too_short_is_said():
    design = with_values(fd.load_design(EXAMPLES / "xy_table_lower_axis.toml"),
                         {"guides.stroke": 0.001, "friction.table_coulomb": 60.0})
    with pytest.raises(fd.DesignError, match="guides.stroke"):
        excitation(design)


def run(*args, cwd):
    return run_cli(*args, cwd=cwd)


@pytest.fixture(scope="module")
def cli_data(tmp_path_factory):
    """A folder with the CLI's excitation and virtual experiment of the lower axis."""
    folder = tmp_path_factory.mktemp("cli")
    lower = EXAMPLES / "xy_table_lower_axis.toml"
    assert run("identify", "excite", lower, "--out", "signal.csv", "--duration", "3s",
               cwd=folder).returncode == 0
    assert run("identify", "experiment", lower, "--signal", "signal.csv", "--out", "data.csv",
               cwd=folder).returncode == 0
    return folder


def test_cli_excite_experiment_fit(cli_data):
    tmp_path = cli_data
    lower = EXAMPLES / "xy_table_lower_axis.toml"
    text = (tmp_path / "data.csv").read_text().splitlines()[0]
    assert text == "time_s,command_v,velocity_m_s,record"
    r = run("identify", "fit", "data.csv", "--sampling-period", "0.5ms", "--design", lower,
            "--json", "--out", "fig", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("a1", "a2", "a3", "b1", "natural_frequency_rad_s", "damping_ratio",
                "dc_gain_m_s_per_v", "armax", "simulation_fit_percent",
                "equivalent_stiffness_n_per_m", "equivalent_stiffness_n_per_m_std",
                "motor_damping_nms_per_rad", "motor_damping_nms_per_rad_std",
                "table_damping_n_s_per_m", "table_damping_n_s_per_m_std"):
        assert key in out, key
    assert (tmp_path / "fig" / "bode.png").stat().st_size > 10_000
    # renamed columns and a bad file
    data = (tmp_path / "data.csv").read_text().replace("velocity_m_s", "speed", 1)
    (tmp_path / "renamed.csv").write_text(data)
    r = run("identify", "fit", "renamed.csv", "--sampling-period", "0.5ms", "--columns",
            "velocity=speed", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = run("identify", "fit", "renamed.csv", "--sampling-period", "0.5ms", cwd=tmp_path)
    assert r.returncode == 2 and "velocity_m_s" in r.stderr and "Traceback" not in r.stderr


def test_identified_design_reproduces_the_identified_plant(case):
    """identify -> write the design -> evaluate: its G_m (Eq. 7) is the fitted structure, so
    its resonance is the fitted one within the fit's standard deviation; and the mechanics it
    needs are the simulation's truth within the fit's accuracy."""
    from feeddrive.identify import identified_design

    design, _, _, result = case
    s = result.summary()
    identified = identified_design(design, result)
    ds = fd.evaluate(identified)
    coefficients = [ds[k].item() for k in ("plant_a1", "plant_a2", "plant_a3", "plant_b1")]
    fitted = np.r_[result.continuous_den[1:], result.continuous_num]
    np.testing.assert_allclose(coefficients, fitted, rtol=1e-9)
    poles = np.roots(np.r_[1.0, coefficients[:3]])
    wn = abs(poles[np.argmax(np.abs(poles.imag))])
    assert abs(wn - s["natural_frequency_rad_s"]) < s["natural_frequency_rad_s_std"]
    truth = two_mass_of(design)
    assert identified.measured.equivalent_stiffness == pytest.approx(
        float(truth.equivalent_stiffness), rel=0.05)
    assert identified.measured.motor_side_inertia == pytest.approx(
        float(truth.motor_side_inertia), rel=0.02)
    assert ds.equivalent_stiffness_n_per_m.item() == identified.measured.equivalent_stiffness


def test_cli_write_design_is_read_back(cli_data):
    tmp_path = cli_data
    lower = EXAMPLES / "xy_table_lower_axis.toml"
    r = run("identify", "fit", "data.csv", "--sampling-period", "0.5ms", "--design", lower,
            "--json", "--write-design", "identified.toml", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    written = fd.load_design(tmp_path / "identified.toml")
    ds = fd.evaluate(written)
    for key in ("a1", "a2", "a3", "b1"):  # its G_m is the fitted one
        assert ds[f"plant_{key}"].item() == pytest.approx(out[key], rel=1e-9), key
    assert written.measured.equivalent_stiffness == pytest.approx(
        out["equivalent_stiffness_n_per_m"], rel=0.01)
    r = run("identify", "fit", "data.csv", "--sampling-period", "0.5ms", "--write-design",
            "x.toml", cwd=tmp_path)
    assert r.returncode == 2 and "needs --design" in r.stderr


def test_a_sound_fit_raises_no_doubt(case):
    _, _, _, result = case
    assert result.warnings == []
    assert "warnings" not in result.summary()


def test_motor_data_fitted_as_table_data_is_called_out():
    """The motor-side velocity fitted as the table's: the structure cannot match it, the
    search overflows, and the resonance and stiffness land far from the design's."""
    design = fd.load_design(EXAMPLES / "xy_table_lower_axis.toml")
    ex = excitation(design)
    data = experiment(design, ex.command_v, ex.record, snr_db=30.0, seed=1, output="motor")
    with pytest.warns(UserWarning) as caught:
        result = fit(data, design.controller.sampling_period, design=design)
    text = " | ".join(result.warnings)
    assert "misses the data" in text and "--output motor" in text
    assert "times the design's 1329 rad/s" in text
    assert len(caught) == len(result.warnings) >= 3
    assert result.summary()["warnings"] == result.warnings
    # told which velocity it is, the same data fit soundly
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        right = fit(data, design.controller.sampling_period, design=design, output="motor")
    assert right.warnings == []


def test_short_records_get_the_dc_gain_or_say_how_uncertain_it_is():
    """Two 1.5 s biased-PRBS records (about three slow-pole time constants), 30 dB, Coulomb
    friction: the Welch estimate starts at 2 Hz, far above the slow pole, but the time-domain
    stage gets the DC gain from the records themselves; every quantity's std covers its
    error (3 seeds), the free-run fit is sound, and the low-frequency limit is 1/1.5 s."""
    design = with_values(fd.load_design(EXAMPLES / "xy_table_lower_axis.toml"), FRICTION)
    num, den = physical_model(design)
    ex = excitation(design, duration=1.5)
    truth = {"dc_gain_m_s_per_v": num[-1] / den[3],
             "rigid_body_gain_m_s2_per_v": num[-1] / den[2],
             "a1": den[1], "a2": den[2], "a3": den[3], "b1": num[-1],
             "natural_frequency_rad_s": truth_of(design)[2]}
    for seed in (1, 2, 3):
        data = experiment(design, ex.command_v, ex.record, snr_db=30.0, seed=seed)
        s = fit(data, design.controller.sampling_period).summary()
        for key, value in truth.items():
            assert abs(s[key] - value) < 3 * s[f"{key}_std"], (seed, key)
            assert 0 < s[f"{key}_std"] < 0.05 * abs(value), (seed, key)
        assert s["simulation_fit_percent"] > 80
        assert s["low_frequency_limit_hz"] == pytest.approx(1 / 1.5, rel=1e-3)


def test_a_logger_file_with_its_own_time_per_record():
    """Data made without feeddrive's excite or simulator: scipy's ZOH discretisation of the
    lower axis's Eq. 7 driven by a biased random-phase multisine, two records each starting
    at t = 0 (as a logger saves two experiments). The fit reads it, recovers the DC gain and
    the resonance within 3 sigma, and gives what the same rows with one time base give."""
    import scipy.signal

    design = fd.load_design(EXAMPLES / "xy_table_lower_axis.toml")
    t = design.controller.sampling_period
    num, den = physical_model(design)
    b, a, _ = scipy.signal.cont2discrete((num, den), t, method="zoh")
    rng = np.random.default_rng(5)
    n = int(4.0 / t)
    freqs = np.geomspace(0.3, 0.15 / t, 80)  # 0.3 to 300 Hz, over the 211 Hz resonance
    records = []
    for direction in (1.0, -1.0):
        phases = rng.uniform(0, 2 * np.pi, freqs.size)
        u = direction * 1.0 + 0.5 * np.sum(np.sin(2 * np.pi * freqs[:, None] * np.arange(n) * t
                                                  + phases[:, None]), axis=0) / 9
        y = scipy.signal.lfilter(np.ravel(b), a, u)
        y = y + 0.02 * np.std(y - y.mean()) * rng.standard_normal(n)
        records.append((u[n // 4:], y[n // 4:]))  # the start-up transient is not logged
    m = records[0][0].size
    data = {"time_s": np.tile(np.arange(m) * t, 2), "record": np.repeat([1.0, 2.0], m),
            "command_v": np.concatenate([r[0] for r in records]),
            "velocity_m_s": np.concatenate([r[1] for r in records])}
    s = fit(data, t).summary()
    assert "warnings" not in s
    assert abs(s["dc_gain_m_s_per_v"] - num[-1] / den[3]) < 3 * s["dc_gain_m_s_per_v_std"]
    wn = truth_of(design)[2]
    assert abs(s["natural_frequency_rad_s"] - wn) < 3 * s["natural_frequency_rad_s_std"]
    one_base = fit(dict(data, time_s=np.arange(2 * m) * t), t).summary()
    assert one_base["dc_gain_m_s_per_v"] == pytest.approx(s["dc_gain_m_s_per_v"], rel=1e-12)
