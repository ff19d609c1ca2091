"""The time-domain simulator and the circular test against python-control, Eq. 17 and physics."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest
import xarray as xr
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import make_batch, with_values
from feeddrive.io import circle_summary
from feeddrive.model import build_plant, closed_loop_matrix, control_step, controller_from_values
from feeddrive.model.controller import StepGains
from feeddrive.model.plant import C_MOTOR, C_TABLE
from feeddrive.timedomain import circular_tests, simulate_axes, step_response

from conftest import EXAMPLES, random_design
from reference import Reference

LOWER = EXAMPLES / "xy_table_lower_axis.toml"
FRICTION = {"friction.table_coulomb": 30.0, "friction.motor_coulomb": 0.02}


@pytest.mark.parametrize("seed", range(5))
def test_linear_simulation_equals_python_control(upper_axis, seed):
    rng = np.random.default_rng(500 + seed)
    while True:
        design = random_design(upper_axis, rng)
        if fd.evaluate(design).stable.item():
            break
    t = design.controller.sampling_period
    k = np.arange(3000)
    command = 0.01 * np.sin(2 * np.pi * 5 * k * t) + 0.002 * (k > 50)
    sim = simulate_axes([design], command)
    ref = ct.forced_response(Reference(design).closed_loop_system(), T=k * t, U=command)
    y = np.asarray(ref.outputs).ravel()
    assert np.max(np.abs(sim.position_m.values[0] - y)) <= 1e-9 * np.max(np.abs(y))


@pytest.mark.parametrize("name", ["lower_axis", "upper_axis"])
def test_steady_radius_error_equals_eq17(request, name):
    design = request.getfixturevalue(name)
    for kp in (100.0, 250.0):
        d = with_values(design, {"controller.kp": kp})
        summary = circle_summary(circular_tests([(d, d)], revolutions=1.0))
        predicted = fd.evaluate(d).radius_error_m.item()
        got = summary["mean_radius_error_m"]
        assert abs(got - predicted) <= max(0.01 * abs(predicted), 1e-9)
        assert summary["circular_deviation_m"] < 1e-9  # a round circle


def _friction_deviation(design, kv):
    d = with_values(design, {**FRICTION, "controller.kv": kv})
    run = circular_tests([(d, d)], revolutions=1.0, direction="ccw")
    lin = circular_tests([(d, d)], revolutions=1.0, friction=False)
    sel = run.steady.values[0]
    delta = (run.radial_error_m.sel(direction="ccw").values[0][sel]
             - lin.radial_error_m.sel(direction="ccw").values[0][sel])
    angle = np.degrees(np.mod(run.angle_rad.sel(direction="ccw").values[sel], 2 * np.pi))
    return angle, delta


def test_friction_glitches_sit_at_axis_reversals_and_fall_with_kv(lower_axis):
    angle, delta = _friction_deviation(lower_axis, 120.0)
    peak = angle[np.argmax(np.abs(delta))]
    reversal = min(abs(peak - a) for a in (90.0, 180.0, 270.0, 360.0))
    assert reversal < 10.0, peak  # within the glitch width of a reversal
    for centre in (90.0, 180.0, 270.0):  # every reversal has a glitch above the mid-quadrant level
        near = np.abs(angle - centre) < 10
        mid = np.abs(angle - (centre - 45.0)) < 5
        assert np.abs(delta[near]).max() > 1.5 * np.abs(delta[mid]).max()
    _, stiffer = _friction_deviation(lower_axis, 240.0)
    assert np.abs(stiffer).max() < 0.8 * np.abs(delta).max()


def test_substeps_converge(lower_axis):
    d = with_values(lower_axis, FRICTION)
    t = d.controller.sampling_period
    k = np.arange(1500)
    command = 0.005 * np.sin(2 * np.pi * 2 * k * t)
    runs = {m: simulate_axes([d], command, substeps=m).position_m.values[0]
            for m in (2, 8, 32, 128)}
    err = {m: np.max(np.abs(runs[m] - runs[128])) for m in (2, 8, 32)}
    assert err[2] > err[8] > err[32]
    scale = np.max(np.abs(runs[128] - command))  # the following error
    assert err[32] < 0.01 * scale


def test_unstable_design_stops_and_says_so(lower_axis):
    d = with_values(lower_axis, {"controller.position_feedback": "table",
                                 "controller.velocity_feedback": "table"})
    run = circular_tests([(d, d)], revolutions=1.0)
    summary = circle_summary(run)
    assert summary["stable"] is False and "bound" in summary["message"]
    x = run.x_m.sel(direction="ccw").values[0]
    finite = x[np.isfinite(x)]
    assert finite.size < x.size  # stopped early
    assert np.abs(finite).max() < 1.0  # no overflow before the stop


def test_saturation_quantisation_backlash(lower_axis):
    d = with_values(lower_axis, {"amplifier.saturate": True, "amplifier.max_command": 0.3})
    limited = step_response(d, step=0.01, duration=0.2, friction=False)
    assert np.abs(limited.command_v.sel(test="step").values).max() <= 0.3 + 1e-12
    free = step_response(lower_axis, step=0.01, duration=0.2, friction=False)
    assert np.abs(free.command_v.sel(test="step").values).max() > 0.3

    counts = 2**12
    dq = with_values(lower_axis, {"sensors.motor_counts_per_rev": counts})
    res = simulate_axes([dq], np.full(4000, 1.234567e-3))
    step = 2 * np.pi * 0.01 / (2 * np.pi) / counts  # one count at the motor side [m]
    final = res.motor_position_m.values[0, -500:]
    assert np.abs(final - 1.234567e-3).max() <= 1.5 * step  # the loop holds within a count

    b = 20e-6
    db = with_values(lower_axis, {"transmission.backlash": b})
    v = lower_axis.operation.feed
    t = lower_axis.controller.sampling_period
    res = simulate_axes([db], v * np.arange(3000) * t)
    gap = res.motor_position_m.values[0, -200:] - res.position_m.values[0, -200:]
    spring = lower_axis.table.damping * v / fd.evaluate(lower_axis).equivalent_stiffness_n_per_m.item()
    assert np.median(gap) == pytest.approx(b / 2 + spring, rel=0.05)


def test_hysteresis_needs_friction(lower_axis):
    d = with_values(lower_axis, FRICTION)
    with_f = circle_summary(circular_tests([(d, d)], direction="both"))
    without = circle_summary(circular_tests([(d, d)], direction="both", friction=False))
    assert with_f["hysteresis_m"] > 1e-6 and without["hysteresis_m"] < 1e-10


def test_noise_is_deterministic(lower_axis):
    d = with_values(lower_axis, {"sensors.noise_std": 1e-7})
    cmd = np.full(500, 1e-3)
    a = simulate_axes([d], cmd, seed=4).position_m.values
    b = simulate_axes([d], cmd, seed=4).position_m.values
    c = simulate_axes([d], cmd, seed=5).position_m.values
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_cli_circle_outputs(tmp_path):
    r = run_cli("simulate", "circle", LOWER, "--out", tmp_path, "--direction", "both",
                "--set", "friction.table_coulomb=20")
    assert r.returncode == 0, r.stderr
    header = (tmp_path / "trace.csv").read_text().splitlines()[0]
    assert header == "time_s,x_ref_m,y_ref_m,x_m,y_m,angle_rad,radial_error_m"
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("circular_deviation_m", "radial_deviation_max_m", "radial_deviation_min_m",
                "mean_radius_error_m", "predicted_radius_error_m", "max_command_v", "saturated",
                "stable", "peak_torque_x_nm", "peak_torque_y_nm", "hysteresis_m"):
        assert key in summary, key
    assert (tmp_path / "polar.png").stat().st_size > 10_000


@pytest.mark.parametrize(("args", "words"), [
    (["--radius", "-5mm"], "operation.circle_radius"),
    (["--feed", "0"], "operation.feed"),
    (["--set", "operation.max_acceleration=0.001"], "too low"),
    (["--y-design", "missing.toml"], "missing.toml"),
])
def test_cli_circle_bad_input(tmp_path, args, words):
    r = run_cli("simulate", "circle", LOWER, "--out", tmp_path, *args)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr


def test_batched_summaries_do_not_mix(lower_axis):
    d = with_values(lower_axis, FRICTION)
    unstable = with_values(d, {"controller.position_feedback": "table",
                               "controller.velocity_feedback": "table"})
    other = with_values(d, {"controller.kp": 200.0})
    alone = circle_summary(circular_tests([(d, d)], direction="both"))
    ds = circular_tests([(unstable, unstable), (d, d), (other, other)], direction="both")
    runs = [circle_summary(ds, i) for i in range(3)]
    assert runs[0]["stable"] is False and runs[0]["hysteresis_m"] is None
    for key in ("hysteresis_m", "circular_deviation_m", "mean_radius_error_m"):
        assert runs[1][key] == pytest.approx(alone[key], rel=1e-9), key
    assert runs[2]["mean_radius_error_m"] != pytest.approx(alone["mean_radius_error_m"])


@pytest.mark.parametrize("seed", range(6))
def test_controller_step_is_the_closed_loop_matrix(lower_axis, seed):
    """The simulator's control law, one sample of it, is the closed-loop state matrix of
    Eq. 12 (the matrix the stability verdict comes from)."""
    rng = np.random.default_rng(900 + seed)
    design = random_design(lower_axis, rng, **{"controller.computation_delay": 0})
    b = make_batch(design)
    _, plant = build_plant(b.values, b.reference_diameter)
    ctrl = controller_from_values(b.values)
    m = closed_loop_matrix(plant, ctrl)
    x = rng.normal(size=4) * np.array([1e-3, 1e-6, 1e-2, 1e-2])
    q, w = rng.normal() * 1e-3, rng.normal() * 1e-4
    c_pos = C_MOTOR if design.controller.position_feedback == "motor" else C_TABLE
    c_vel = C_MOTOR if design.controller.velocity_feedback == "motor" else C_TABLE
    u, w1, q1, _ = control_step(StepGains.of(ctrl), w, q, 0.0, 0.0, c_pos @ x, c_vel @ x)
    got = np.r_[plant.ad @ x + plant.bd * u, q1, w1]
    want = m @ np.r_[x, q, w]
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()


def test_the_two_commands_have_two_names(lower_axis):
    """summary.json's peak_command_v is the simulated test's largest command, ramps included;
    predicted_max_command_v is Eq. 28a's steady circle, evaluate's max_command_v."""
    run = circular_tests([(lower_axis, lower_axis)], friction=False)
    s = circle_summary(run, 0)
    np.testing.assert_allclose(s["predicted_max_command_v"],
                               fd.evaluate(lower_axis).max_command_v.item(), rtol=1e-12)
    assert s["max_command_v"] == s["peak_command_v"]  # the old key, kept for scripts
    # the ramp to the feed at a_max needs far more than the steady circle
    assert s["peak_command_v"] > 5 * s["predicted_max_command_v"]


def test_the_predictions_are_evaluate_s_for_unlike_and_unstable_axes(lower_axis, upper_axis):
    """The linear predictions of a test (Eqs. 12, 18, 28a) are what fd.evaluate gives each
    axis: the mean radius error and the larger command of an unlike pair, NaN when an axis is
    unstable."""
    unstable = fd.design.with_values(lower_axis, {"controller.kp": 5000.0})
    run = circular_tests([(lower_axis, upper_axis), (unstable, upper_axis)], friction=False,
                         revolutions=0.3)
    ex, ey = fd.evaluate(lower_axis), fd.evaluate(upper_axis)
    first = run.isel(pair=0)
    assert first.predicted_radius_error_m.item() == pytest.approx(
        (ex.radius_error_m.item() + ey.radius_error_m.item()) / 2, rel=1e-12)
    assert first.predicted_max_command_v.item() == pytest.approx(
        max(ex.max_command_v.item(), ey.max_command_v.item()), rel=1e-12)
    assert not fd.evaluate(unstable).stable.item()
    assert np.isnan(run.isel(pair=1).predicted_radius_error_m.item())
    assert not bool(run.isel(pair=1).stable)


@pytest.mark.parametrize("direction", ["ccw", "both"])
def test_the_compiled_iso_statistics_are_the_numpy_ones(lower_axis, direction):
    """G, the radial deviations and the mean radius error of a batch of circles (one of them
    unstable) by the one-pass compiled kernel and by the numpy reference, to 1e-15 m; one
    direction, or both. The pass has one compilation, for strided traces, whatever the
    batch (numba would compile it again for a single pair's contiguous ones)."""
    from feeddrive.timedomain import circle as circle_module

    rng = np.random.default_rng(4)
    d = fd.design.with_values(lower_axis, {"friction.table_coulomb": 30.0})
    pairs = [(fd.design.with_values(d, {"controller.kp": float(rng.uniform(60, 400))}),) * 2
             for _ in range(12)] + [(fd.design.with_values(d, {"controller.kp": 5000.0}), d)]
    run = circular_tests(pairs, revolutions=0.6, direction=direction)
    assert run.x_m.shape[1] == (2 if direction == "both" else 1)
    stable = run.stable.values
    fast = circle_module._iso230(run, stable, compiled=True)
    wide = _over_the_cores(lambda: circle_module._iso230(run, stable, compiled=True))
    slow = circle_module._iso230(run, stable, compiled=False)
    assert not stable[-1] and stable[:-1].all()
    for k, v in slow.items():
        np.testing.assert_allclose(fast[k], v, rtol=0, atol=1e-15, err_msg=k)
        assert np.isnan(fast[k][-1]) and np.isfinite(fast[k][:-1]).all()
        assert np.array_equal(wide[k], fast[k], equal_nan=True), k
    one = circular_tests(pairs[:1], revolutions=0.6, direction=direction)
    np.testing.assert_allclose(one.circular_deviation_m, run.circular_deviation_m[:1],
                               rtol=1e-12)
    from feeddrive.timedomain import _kernel
    assert len(_kernel._circle_rows.signatures) == 1


def test_an_unstable_run_says_so_in_its_figures(lower_axis):
    from matplotlib.figure import Figure

    from feeddrive.plot import polar_error
    from feeddrive.plot import step as draw_step

    unstable = with_values(lower_axis, {"controller.kv": 3000.0})
    assert not bool(fd.evaluate(unstable).stable)
    result = step_response(unstable, step=1e-3, duration=0.05, friction=False)
    axes = Figure().subplots(1, 2)
    draw_step(result, axes=axes)
    assert all("UNSTABLE" in ax.get_title() for ax in axes)
    run = circular_tests([(unstable, unstable)], friction=False, revolutions=0.3)
    ax = Figure().add_subplot(projection="polar")
    polar_error(run, 0, ax=ax)
    assert ax.get_title().startswith("UNSTABLE")
    stable_ax = Figure().add_subplot(projection="polar")
    polar_error(circular_tests([(lower_axis, lower_axis)], friction=False), 0, ax=stable_ax)
    assert "UNSTABLE" not in stable_ax.get_title()


def test_cli_step_of_an_unstable_loop_warns(tmp_path):
    r = run_cli("simulate", "step", EXAMPLES / "xy_table_lower_axis.toml", "--set",
                "controller.kv=3000", "--duration", "0.05s", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    assert "the loop is unstable" in r.stderr
    assert json.loads((tmp_path / "summary.json").read_text()) == {"stable": False}


def test_axes_with_different_sampling_periods_run_together(lower_axis, upper_axis):
    """The two bundled axes (0.5 ms and 0.25 ms) in one circular test: each axis runs at its
    own rate, so its trace at the shared 0.5 ms instants is the trace of that axis run alone
    (x and y do not interact); a pair of periods with no common time base is refused."""
    assert upper_axis.controller.sampling_period * 2 == lower_axis.controller.sampling_period
    mixed = circular_tests([(lower_axis, upper_axis)], revolutions=0.3)
    alone_x = circular_tests([(lower_axis, lower_axis)], revolutions=0.3)
    alone_y = circular_tests([(upper_axis, upper_axis)], revolutions=0.3)
    n = mixed.sizes["time"]
    assert np.allclose(mixed.time.values, alone_x.time.values)
    np.testing.assert_allclose(mixed.x_m.values, alone_x.x_m.values, rtol=0, atol=1e-13)
    np.testing.assert_allclose(mixed.y_m.values, alone_y.y_m.values[..., ::2][..., :n],
                               rtol=0, atol=1e-13)
    assert bool(mixed.stable.item()) and np.isfinite(mixed.circular_deviation_m.item())
    odd = with_values(upper_axis, {"controller.sampling_period": 0.3e-3})
    with pytest.raises(fd.DesignError, match="whole number of times"):
        circular_tests([(lower_axis, odd)], revolutions=0.3)


def _over_the_cores(run):
    """run() with the compiled loops over the cores whatever their size (a small batch runs
    them on the calling thread)."""
    from feeddrive.timedomain import _kernel

    small = _kernel.PARALLEL_WORK
    _kernel.PARALLEL_WORK = 0
    try:
        return run()
    finally:
        _kernel.PARALLEL_WORK = small


def _engines_agree(designs, commands, **options):
    """The compiled and the numpy time loops on one batch: every trace to 1e-9 (relative to
    each trace's scale), the same stops; the peaks of |command| and |raw_command| as the
    numpy traces' own (np.nanmax of np.abs), also where the compiled loop keeps the position
    alone (and so stores no command trace to take them from). The compiled loop over the
    cores gives what it gives on one thread, to the bit."""
    a = simulate_axes(designs, commands, engine="numba", **options)
    wide = _over_the_cores(lambda: simulate_axes(designs, commands, engine="numba", **options))
    xr.testing.assert_identical(wide, a)
    b = simulate_axes(designs, commands, engine="numpy", **options)
    alone = simulate_axes(designs, commands, engine="numba", traces=("position_m",), **options)
    assert list(alone.data_vars) == ["position_m", "peak_command_v", "peak_raw_command_v", "diverged",
                                     "stopped_at", "torque_per_volt_nm_per_v"]
    assert np.array_equal(alone.position_m.values, a.position_m.values, equal_nan=True)
    assert np.array_equal(a.stopped_at.values, b.stopped_at.values)
    for name in ("position_m", "motor_position_m", "command_v", "raw_command_v", "velocity_m_s",
                 "motor_velocity_m_s"):
        x, y = a[name].values, b[name].values
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        scale = max(float(np.nanmax(np.abs(y), initial=0.0)), 1e-12)
        assert float(np.nanmax(np.abs(x - y), initial=0.0)) <= 1e-9 * scale, name
        if "command_v" in name:
            peak = np.nanmax(np.abs(y), axis=1)
            for ds in (a, b, alone):
                np.testing.assert_allclose(ds[f"peak_{name}"].values, peak, rtol=1e-9,
                                           atol=1e-12 * scale)
    return a


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_loop_equals_the_numpy_loop(lower_axis, seed):
    """Random designs (every feedback, integrator and mechanics) with table and motor friction,
    Stribeck, backlash, saturation, quantisation and noise, one shared T_s and delay per batch;
    reversing commands, so friction and backlash events and sub-steps happen. Unstable random
    designs diverge and stop on both paths alike."""
    rng = np.random.default_rng(seed)
    t = float(rng.choice([2.5e-4, 5e-4, 1e-3]))
    delay = int(rng.choice([0, 1, 2]))
    designs = []
    for i in range(6):
        d = random_design(lower_axis, rng, **{"controller.sampling_period": t,
                                              "controller.computation_delay": delay})
        designs.append(with_values(d, {
            "friction.table_coulomb": rng.uniform(0, 60), "friction.table_static":
            float(rng.choice([0.0, 80.0])), "friction.motor_coulomb": rng.uniform(0, 0.05),
            "transmission.backlash": float(rng.choice([0.0, 4e-6])),
            "amplifier.saturate": bool(i % 2), "amplifier.max_command": 2.0,
            "sensors.scale_resolution": float(rng.choice([0.0, 1e-6])),
            "sensors.motor_counts_per_rev": float(rng.choice([0.0, 2**17])),
            "sensors.noise_std": float(rng.choice([0.0, 2e-7]))}))
    n = int(0.3 / t)
    time = np.arange(n) * t
    commands = np.array([2e-3 * np.sin(2 * np.pi * rng.uniform(2, 8) * time) for _ in designs])
    _engines_agree(designs, commands, seed=seed, bound=0.01)


def test_compiled_loop_equals_numpy_open_loop_and_with_a_stop(lower_axis, upper_axis):
    """Open loop (an identification experiment), and a batch in which every axis diverges, so
    the numpy loop ends early and the compiled one must leave the same traces."""
    rng = np.random.default_rng(7)
    u = 0.3 + 0.1 * np.sign(rng.standard_normal((2, 600)))
    _engines_agree([upper_axis, with_values(upper_axis, {"friction.table_coulomb": 20.0})], u,
                   open_loop=True)
    unstable = with_values(lower_axis, {"controller.position_feedback": "table",
                                        "controller.velocity_feedback": "table"})
    step = np.r_[0.0, np.full(3999, 1e-3)]
    ds = _engines_agree([unstable, with_values(unstable, {"controller.kv": 200.0})],
                        np.array([step, step]), bound=2e-3)
    assert ds.diverged.values.all()


def test_a_run_keeps_the_traces_asked_for(lower_axis):
    """``traces`` keeps those traces alone, in either loop, the same values as a run that
    keeps them all; a name not among the traces is refused, naming ``traces``."""
    commands = np.linspace(0, 1e-3, 300)[None]
    for engine in ("numba", "numpy"):
        every = simulate_axes([lower_axis], commands, engine=engine)
        some = simulate_axes([lower_axis], commands, engine=engine,
                             traces=["velocity_m_s", "command_v"])
        assert [k for k in some.data_vars if some[k].dims == ("axis", "time")] == [
            "command_v", "velocity_m_s"]
        for name in ("command_v", "velocity_m_s", "peak_command_v", "peak_raw_command_v"):
            assert np.array_equal(some[name].values, every[name].values), (engine, name)
    with pytest.raises(fd.DesignError, match="traces.*'speed'"):
        simulate_axes([lower_axis], commands, traces=["position_m", "speed"])


def test_the_compiled_loop_s_traces_are_the_simulator_s():
    """The compiled loop's trace order is simulate.TRACES'."""
    from feeddrive.timedomain import _kernel
    from feeddrive.timedomain.simulate import TRACES

    assert tuple(TRACES) == _kernel.TRACE_NAMES


def test_without_numba_the_numpy_loop_runs(lower_axis, monkeypatch):
    """Where numba is absent the package still simulates (the numpy loop), and asking for the
    compiled loop says why it cannot."""
    from feeddrive.timedomain import _kernel

    monkeypatch.setattr(_kernel, "AVAILABLE", False)
    commands = np.linspace(0, 1e-3, 200)[None]
    ds = simulate_axes([lower_axis], commands)
    assert np.isfinite(ds.position_m.values).all()
    with pytest.raises(fd.DesignError, match="numba is not installed"):
        simulate_axes([lower_axis], commands, engine="numba")
    with pytest.raises(fd.DesignError, match="engine"):
        simulate_axes([lower_axis], commands, engine="fortran")


def test_least_squares_centres_equal_a_per_trace_lstsq():
    """The batched algebraic circle fit of ISO 230-4's G: exact on a circle off the origin, and
    on noisy partial traces the same as numpy's lstsq of x^2 + y^2 = 2ax + 2by + c per trace."""
    from feeddrive.timedomain.circle import _lsq_centres

    rng = np.random.default_rng(3)
    angle = np.linspace(0, 2 * np.pi, 2000)
    centres = rng.normal(0, 5e-6, (4, 2))
    x = 0.025 * np.cos(angle) + centres[:, :1] + rng.normal(0, 1e-6, (4, angle.size)) * [
        [0], [1], [1], [1]]
    y = 0.025 * np.sin(angle) + centres[:, 1:] + rng.normal(0, 1e-6, (4, angle.size)) * [
        [0], [1], [1], [1]]
    mask = np.ones(x.shape, bool)
    mask[2, :700] = False
    mask[3] = False
    mask[3, 5:7] = True  # two points: no fit
    cx, cy = _lsq_centres(x, y, mask)
    assert cx[0] == pytest.approx(centres[0, 0], abs=1e-12)
    assert cy[0] == pytest.approx(centres[0, 1], abs=1e-12)
    for i in (1, 2):
        sel = mask[i]
        a = np.column_stack([2 * x[i, sel], 2 * y[i, sel], np.ones(sel.sum())])
        sol, *_ = np.linalg.lstsq(a, x[i, sel] ** 2 + y[i, sel] ** 2, rcond=None)
        assert cx[i] == pytest.approx(sol[0], abs=1e-11)
        assert cy[i] == pytest.approx(sol[1], abs=1e-11)
    assert np.isnan(cx[3]) and np.isnan(cy[3])


@pytest.mark.parametrize("friction", [False, True], ids=["linear", "with friction"])
def test_gravity_sags_a_lag_controller_and_not_a_pi(lower_axis, friction):
    """A vertical axis held at one position: gravity is a constant force on the table. At rest
    the spring carries it (K_eq delta = (M + m) g) and the motor holds it, V_s = R (M + m) g /
    (eta K_t); the lag then needs the position error V_s / (K_p K_v (1 + g K_i / (1 - p))),
    the control law's own DC gain, where a PI integrates it away. Both time loops agree."""
    values = {"operation.inclination": "90 deg", "operation.payload": 20.0,
              "controller.position_feedback": "motor", "controller.velocity_feedback": "motor",
              "friction.table_coulomb": 30.0 if friction else 0.0}
    lag = with_values(lower_axis, {**values, "controller.integrator": "lag"})
    pi = with_values(lower_axis, {**values, "controller.integrator": "pi"})
    n = 8000  # 4 s at 0.5 ms
    runs = {e: simulate_axes([lag, pi], np.zeros((2, n)), engine=e) for e in ("numpy", "numba")}
    motor = runs["numba"].motor_position_m.values
    np.testing.assert_allclose(motor, runs["numpy"].motor_position_m.values, rtol=0, atol=1e-12)
    ds = fd.evaluate(lag)
    r = 0.01 / (2 * np.pi)
    u_hold = r * 100.0 * 9.80665 / (0.9 * lag.motor.torque_constant)
    command = runs["numba"].command_v.values
    if friction:  # friction holds part of the load at rest: the hold lies within its band
        band = r * 30.0 / (0.9 * lag.motor.torque_constant)
        assert np.all(np.abs(command[:, -1] - u_hold) <= band * (1 + 1e-9))
        assert -motor[0, -1] > 0  # still the lag sags
        return
    assert command[0, -1] == pytest.approx(u_hold, rel=1e-6)
    assert command[1, -1] == pytest.approx(u_hold, rel=1e-6)
    c = lag.controller
    g, p = c.sampling_period / c.tau_vi, np.exp(-c.sampling_period / c.tau_vi)
    sag = u_hold / (c.kp * c.kv * (1 + g * c.ki / (1 - p)))
    assert -motor[0, -1] == pytest.approx(sag, rel=1e-6)
    assert abs(motor[1, -1]) < 1e-3 * sag  # the PI's integrator holds it at the command
    # the table hangs below the motor by the spring's deflection
    table = runs["numba"].position_m.values[0, -1]
    k_eq = ds.equivalent_stiffness_n_per_m.item()
    assert motor[0, -1] - table == pytest.approx(100.0 * 9.80665 / k_eq, rel=1e-6)
