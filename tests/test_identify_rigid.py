"""The rigid-body and friction fit (IDIM-LS) against known truth, on logs made two ways: an
independent exact rigid-body simulation (tests/rigid_reference.py) and feeddrive's two-mass
simulator with its friction."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.identify import experiment_rigid, rigid_design, rigid_fit, validate
from feeddrive.identify.rigid import implied_mechanics, predict_force
from feeddrive.io.tables import write_csv
from feeddrive.model import two_mass_of

from conftest import EXAMPLES
from rigid_reference import pid_log, rigid_log

#: mass [kg], viscous [N s/m], Coulomb [N], offset [N] of the independent logs
TRUE = np.array([150.0, 300.0, 40.0, 25.0])
G = 300.0  # N/V


def z_scores(result, true):
    return (result.parameters - true) / np.sqrt(np.diag(result.covariance))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_independent_log_recovers_truth_within_3_sigma(seed):
    result = rigid_fit(rigid_log(*TRUE, seed=seed), 1e-3, force_per_volt=G)
    assert np.abs(z_scores(result, TRUE)).max() < 3
    np.testing.assert_allclose(result.parameters[:3], TRUE[:3], rtol=0.02)
    assert result.parameters[3] == pytest.approx(TRUE[3], abs=1.0)
    assert result.relative_error_percent < 10
    assert result.condition_number < 20


#: the second rig's mass [kg], viscous [N s/m], Coulomb [N], offset [N]; its command is in N
SECOND = np.array([40.0, 120.0, 15.0, -6.0])


@pytest.mark.parametrize("seed", [0, 1])
def test_defaults_hold_on_a_second_rig_they_were_not_chosen_on(seed):
    """The defaults (filter, decimation, minimum speed) were set on the first rig; a second,
    unlike it in controller (PID: stick-slip while holding), motion (reversing sines, feed
    holds), encoder (Gaussian noise, no quantisation) and sampling (0.5 ms), gives every
    parameter within 2 % and the offset within 0.3 N."""
    result = rigid_fit(pid_log(*SECOND, seed=seed), 5e-4, force_per_volt=1.0)
    np.testing.assert_allclose(result.parameters[:3], SECOND[:3], rtol=0.02)
    assert result.parameters[3] == pytest.approx(SECOND[3], abs=0.3)
    assert np.abs(z_scores(result, SECOND)).max() < 4


def test_the_fit_hardly_depends_on_the_minimum_speed():
    """The force and sign(v) pass the position's filter too, so the model holds for the
    filtered columns wherever the direction is known: from the default (about 8 mm/s) down to
    0.2 mm/s the parameters move by under 1 % (with the force and sign unfiltered they moved by
    3-5 % at 1 mm/s)."""
    data = rigid_log(*TRUE, seed=0)
    default = rigid_fit(data, 1e-3, force_per_volt=G)
    assert default.min_speed == pytest.approx(0.05 * 0.157, rel=0.05)
    for speed in (2e-4, 1e-3, 3e-3):
        slower = rigid_fit(data, 1e-3, force_per_volt=G, min_speed=speed)
        assert slower.data.kept.sum() > default.data.kept.sum()
        np.testing.assert_allclose(slower.parameters[:3], default.parameters[:3], rtol=0.01)


def test_min_speed_zero_keeps_every_sample_and_is_wrong_where_the_axis_sticks():
    """``min_speed=0`` is the benchmarks' protocol (every sample); on a log with dwells, where
    the axis sticks, it is what the default's exclusion prevents: F_v and F_c off by over 5 %."""
    data = rigid_log(*TRUE, seed=0)
    every = rigid_fit(data, 1e-3, force_per_volt=G, min_speed=0.0)
    assert every.data.kept.all() and every.min_speed == 0.0
    error = np.abs(every.parameters[1:3] / TRUE[1:3] - 1)
    assert error.min() > 0.05


def test_reported_std_covers_the_spread_over_seeds():
    """The standard deviations are not far too small: over 16 seeds the rms z-score of each
    parameter stays below 1.5 (a too-small std, e.g. plain OLS on correlated samples, would
    give several)."""
    z = np.array([z_scores(rigid_fit(rigid_log(*TRUE, seed=s, disturbance=6.0), 1e-3,
                                     force_per_volt=G), TRUE) for s in range(16)])
    assert np.sqrt(np.mean(z**2, axis=0)).max() < 1.5


@pytest.fixture(scope="module")
def machine():
    """The lower axis with friction, T_s = 1 ms, logged by feeddrive's simulator."""
    design = with_values(fd.load_design(EXAMPLES / "xy_table_lower_axis.toml"),
                         {"friction.table_coulomb": 40.0, "friction.motor_coulomb": 0.05,
                          "controller.sampling_period": 1e-3})
    return design, experiment_rigid(design, seed=3)


def rigid_limit(design):
    """M, F_v, F_c, F_off of the two-mass design moving as one body (MODEL.md, summed)."""
    two = two_mass_of(design)
    r, eta = float(two.lead_ratio), float(two.efficiency)
    return np.array([float(two.table_mass) + eta * float(two.motor_side_inertia) / r**2,
                     float(two.table_damping) + eta * float(two.motor_damping) / r**2,
                     design.friction.table_coulomb + eta * design.friction.motor_coulomb / r,
                     0.0])


def test_two_mass_simulator_log_recovers_the_rigid_limit(machine):
    design, data = machine
    two = two_mass_of(design)
    r, eta = float(two.lead_ratio), float(two.efficiency)
    true = rigid_limit(design)
    result = rigid_fit(data, 1e-3, design=design)
    assert result.force_per_volt == pytest.approx(eta * float(two.torque_per_volt) / r)
    assert np.abs(z_scores(result, true)).max() < 3
    s = result.summary()
    assert s["table_mass_kg"] == pytest.approx(80.0, abs=3 * s["table_mass_kg_std"] + 0.05)
    assert s["table_coulomb_n"] == pytest.approx(40.0, abs=3 * s["table_coulomb_n_std"] + 0.05)
    assert s["motor_damping_nms_per_rad"] == pytest.approx(1e-3, rel=0.01)


def test_zero_order_hold_delay_is_why_the_default_is_half_a_sample(machine):
    """The logged command acts over the next period: fitted as if it acted at its instant, the
    viscous friction of the multi-tone motion reads low by several sigma (about M omega^2 T/2);
    the default half-sample shift removes it."""
    design, data = machine
    true = rigid_limit(design)
    plain = rigid_fit(data, 1e-3, design=design, command_delay=0.0)
    shifted = rigid_fit(data, 1e-3, design=design)
    assert z_scores(plain, true)[1] < -3
    assert abs(z_scores(shifted, true)[1]) < 3


def test_two_mass_logs_with_noise_over_seeds_lie_within_3_sigma(machine):
    """Three more logs of the simulator, each with its own reference and 10 mV of noise on
    the logged command (3.6 N): every parameter within 3 sigma of the rigid limit."""
    design, _ = machine
    true = rigid_limit(design)
    for seed in (11, 12, 13):
        data = experiment_rigid(design, seed=seed, command_noise=0.01, duration=4.0)
        result = rigid_fit(data, 1e-3, design=design)
        assert np.abs(z_scores(result, true)).max() < 3, seed


def test_implied_mechanics_of_the_design_itself_are_its_keys(machine):
    """Physical identity: fed the design's own rigid-body values, the implied table mass,
    motor damping and table Coulomb friction are the design's keys, and the design file
    written from them equals the design in those keys."""
    design, data = machine
    result = rigid_fit(data, 1e-3, design=design)
    own = implied_mechanics(design, result)
    exact = dataclasses.replace(result, parameters=np.array(
        [own["design_mass_kg"], own["design_viscous_n_s_per_m"], own["design_coulomb_n"], 0.0]),
        implied={})
    implied = implied_mechanics(design, exact)
    assert implied["table_mass_kg"] == pytest.approx(design.table.mass, rel=1e-12)
    assert implied["motor_damping_nms_per_rad"] == pytest.approx(design.motor.damping, rel=1e-9)
    assert implied["table_coulomb_n"] == pytest.approx(40.0, rel=1e-12)
    rebuilt = rigid_design(design, exact)
    assert rebuilt.table.mass == pytest.approx(design.table.mass, rel=1e-12)


def test_validation_tells_the_same_machine_from_another():
    result = rigid_fit(rigid_log(*TRUE, seed=0), 1e-3, force_per_volt=G)
    same = validate(result, rigid_log(*TRUE, seed=9), samples="moving")
    heavier = validate(result, rigid_log(2 * TRUE[0], *TRUE[1:], seed=9), samples="moving")
    assert same < 1.5 * result.relative_error_percent + 1
    assert heavier > 3 * same
    # over every sample (the benchmarks' definition) the stick phases, which the model does
    # not hold, count too: a larger error, and still the heavier machine's is larger
    same_all = validate(result, rigid_log(*TRUE, seed=9))
    heavier_all = validate(result, rigid_log(2 * TRUE[0], *TRUE[1:], seed=9))
    assert same < same_all < heavier_all
    with pytest.raises(fd.DesignError, match="samples"):
        validate(result, rigid_log(*TRUE, seed=9), samples="rest")


def test_records_each_restart_their_time():
    """A logger's file of two experiments, the time restarting at 0 for the second: fitted as
    it is, it gives what the same rows with one continuous time give."""
    a, b = rigid_log(*TRUE, seed=0, duration=5.0), rigid_log(*TRUE, seed=1, duration=5.0)
    joined = {k: np.concatenate([a[k], b[k]]) for k in a}
    joined["record"] = np.repeat([1.0, 2.0], a["time_s"].size)
    continuous = dict(joined, time_s=np.arange(joined["record"].size) * 1e-3)
    restarted = rigid_fit(joined, 1e-3, force_per_volt=G)
    np.testing.assert_allclose(restarted.parameters,
                               rigid_fit(continuous, 1e-3, force_per_volt=G).parameters)
    assert restarted.data.kept.sum() > 1.5 * rigid_fit(a, 1e-3, force_per_volt=G).data.kept.sum()


def test_bad_logs_are_named():
    data = rigid_log(*TRUE, seed=0, duration=4.0)
    with pytest.raises(fd.DataError, match="missing column 'position_m'"):
        rigid_fit({k: v for k, v in data.items() if k != "position_m"}, 1e-3, force_per_volt=G)
    x = data["position_m"].copy()
    x[100] = np.nan
    with pytest.raises(fd.DataError, match=r"position_m: NaN .* rows 102"):
        rigid_fit(dict(data, position_m=x), 1e-3, force_per_volt=G)
    with pytest.raises(fd.DataError, match="command_v: the command is constant"):
        rigid_fit(dict(data, command_v=np.full(x.size, 0.3)), 1e-3, force_per_volt=G)
    with pytest.raises(fd.DataError, match="record 1 does not move"):
        rigid_fit(dict(data, position_m=np.zeros(x.size)), 1e-3, force_per_volt=G)
    record = np.ones(x.size)
    record[1000:2000] = 2.0
    time = data["time_s"].copy()
    time[1000:2000] -= time[1000]
    time[2000:] -= time[2000]
    with pytest.raises(fd.DataError, match="record 1 is split"):
        rigid_fit(dict(data, record=record, time_s=time), 1e-3, force_per_volt=G)
    time = data["time_s"].copy()
    time[500] = time[498]
    with pytest.raises(fd.DataError, match="time_s: time is not increasing at row 502"):
        rigid_fit(dict(data, time_s=time), 1e-3, force_per_volt=G)
    with pytest.raises(fd.DataError, match="uniformly sampled"):
        rigid_fit(data, 2e-3, force_per_volt=G)
    with pytest.raises(fd.DataError, match="too few"):
        rigid_fit(data, 1e-3, force_per_volt=G, min_speed=10.0)
    with pytest.raises(fd.DesignError, match="cutoff_hz"):
        rigid_fit(data, 1e-3, force_per_volt=G, cutoff_hz=600.0)
    with pytest.raises(fd.DesignError, match="min_speed: must be >= 0"):
        rigid_fit(data, 1e-3, force_per_volt=G, min_speed=-1e-3)


def cli(*args, cwd):
    return run_cli(*args, cwd=cwd)


def test_cli_rigid_from_a_logger_file_to_a_design(tmp_path, machine):
    """A logger's own column names (its record column too), time in ms, a bare SI period,
    --validate, --json, --out, and a written design that evaluate reads with the identified
    mass."""
    design, data = machine
    src = tmp_path / "axis.toml"
    src.write_text((EXAMPLES / "xy_table_lower_axis.toml").read_text().replace(
        "[table]", '[friction]\ntable_coulomb = "40 N"\nmotor_coulomb = "0.05 N*m"\n\n[table]')
        .replace('sampling_period = "0.5 ms"', 'sampling_period = "1 ms"'))
    write_csv(tmp_path / "log.csv", {"t_ms": 1e3 * data["time_s"], "u_cmd": data["command_v"],
                                     "enc": data["position_m"], "exp": data["record"]})
    out = tmp_path / "identified.toml"
    r = cli("identify", "rigid", "log.csv", "--sampling-period", "0.001", "--design", src,
            "--columns", "time=t_ms,command=u_cmd,position=enc,record=exp", "--time-unit", "ms",
            "--validate", "log.csv",
            "--json", "--out", "fit", "--write-design", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    direct = rigid_fit(data, 1e-3, design=design).summary()
    assert s["mass_kg"] == pytest.approx(direct["mass_kg"], rel=1e-12)
    # the same log: away from rest it is the fit's own error; over all samples (the IDIM-LS
    # benchmarks' definition) it is the fit's error on every processed sample
    assert s["validation_relative_error_moving_percent"] == pytest.approx(
        s["force_relative_error_percent"], rel=1e-9)
    assert s["validation_relative_error_percent"] == pytest.approx(
        s["force_relative_error_all_percent"], rel=1e-9)
    processed, predicted = predict_force(rigid_fit(data, 1e-3, design=design), data)
    by_hand = 100 * np.linalg.norm(processed.force - predicted) / np.linalg.norm(processed.force)
    assert s["validation_relative_error_percent"] == pytest.approx(by_hand, rel=1e-9)
    assert (tmp_path / "fit" / "force.png").stat().st_size > 10_000
    written = fd.load_design(out)
    assert written.table.mass == pytest.approx(s["table_mass_kg"], rel=1e-9)
    assert written.friction.table_coulomb == pytest.approx(s["table_coulomb_n"], rel=1e-9)
    r = cli("identify", "rigid", "log.csv", "--sampling-period", "1ms", cwd=tmp_path)
    assert r.returncode == 2 and "--force-per-volt" in r.stderr and "Traceback" not in r.stderr


def test_the_readmes_rigid_walkthrough_reproduces(tmp_path):
    """The README's `identify experiment examples/machine.toml --rigid` then `identify rigid`
    on the shipped files prints the values the README and docs/identification.md show, and
    finds the machine's 95 kg table within 3 sigma."""
    machine = EXAMPLES / "machine.toml"
    lower = EXAMPLES / "xy_table_lower_axis.toml"
    r = cli("identify", "experiment", machine, "--rigid", "--out", "log.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = cli("identify", "rigid", "log.csv", "--sampling-period", "0.5ms", "--design", lower,
            "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert abs(s["table_mass_kg"] - 95.0) < 3 * s["mass_kg_std"]
    readme = (EXAMPLES.parents[2] / "README.md").read_text()
    for key in ("mass_kg", "viscous_n_s_per_m", "coulomb_n", "table_mass_kg"):
        shown = re.search(rf"^{key} +([-0-9.e]+) \+- ", readme, flags=re.M)
        assert shown and float(shown.group(1)) == pytest.approx(s[key], rel=1e-4), key


def test_force_trace_lays_records_end_to_end_and_sums_to_the_force():
    """What the force figure draws (identify.force_trace): predicted + residual is the measured
    force on every sample, time increases through every record boundary by one decimated
    period, and the kept flags are the fit's."""
    from feeddrive.identify import force_trace

    a, b = rigid_log(*TRUE, seed=0, duration=5.0), rigid_log(*TRUE, seed=1, duration=5.0)
    joined = {k: np.concatenate([a[k], b[k]]) for k in ("command_v", "position_m")}
    n = a["time_s"].size
    joined.update(time_s=np.r_[a["time_s"], b["time_s"]], record=np.r_[np.ones(n), 2 * np.ones(n)])
    result = rigid_fit(joined, 1e-3, force_per_volt=G)
    ds = force_trace(result)
    np.testing.assert_allclose(ds.predicted_n + ds.residual_n, ds.force_n, rtol=0, atol=1e-9)
    step = np.diff(ds.time_s.values)
    assert step.min() > 0
    np.testing.assert_allclose(step, result.sampling_period * result.decimation, rtol=1e-9)
    assert int(ds.record_start.sum()) == 2 and np.array_equal(ds.kept, result.data.kept)
    assert ds.attrs["mass_kg"] == pytest.approx(result.parameters[0])
    assert {ds[k].attrs["units"] for k in ("force_n", "predicted_n", "residual_n")} == {"N"}


@pytest.mark.parametrize(("text", "words"), [("", "is empty"), ("\n\n", "is empty"),
                                             ("time_s,command_v\n", "no data rows")])
def test_an_empty_log_is_one_line(tmp_path, text, words):
    """identify rigid (and every reader of a CSV) on an empty log, a blank one or a header
    alone: one line naming the file, exit 2, no traceback and no numpy warning."""
    (tmp_path / "log.csv").write_text(text)
    r = cli("identify", "rigid", "log.csv", "--sampling-period", "1ms", "--force-per-volt",
            "10", cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert "log.csv" in lines[0] and words in lines[0]
