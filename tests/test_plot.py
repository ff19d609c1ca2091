"""Plot functions draw on the axes they are given (or a new figure), return what they drew,
and leave matplotlib's backend as they found it."""

from __future__ import annotations

import numpy as np
import pytest

import feeddrive as fd
from feeddrive.analysis import frequency_responses
from feeddrive.identify import excitation, experiment, fit
from feeddrive.plot import (
    bode,
    circle_panels,
    identification,
    nyquist,
    polar_error,
    step,
    surface,
)
from feeddrive.timedomain import circular_tests, step_response

plt = pytest.importorskip("matplotlib.pyplot")


@pytest.fixture(scope="module")
def results(lower_axis):
    ex = excitation(lower_axis, duration=2.0)
    return {
        "responses": frequency_responses(lower_axis, n=200),
        "metrics": fd.evaluate(lower_axis),
        "grid": fd.sweep(lower_axis, {"controller.kv": [60.0, 120.0, 240.0],
                                      "controller.kp": [50.0, 100.0, 200.0]}),
        "circle": circular_tests([(lower_axis, lower_axis)] * 2, revolutions=0.5,
                                 direction="both"),
        "step": step_response(lower_axis, duration=0.05),
        "fit": fit(experiment(lower_axis, ex.command_v, ex.record, seed=0),
                   lower_axis.controller.sampling_period),
    }


def _draw_all(results, lower_axis, given: bool) -> list:
    """Every plot function, on given axes or on figures of its own; what each returned."""
    def new(*args, **kw):
        return plt.figure().subplots(*args, **kw) if given else None

    out = [bode(results["responses"], axes=new(2, 3), metrics=results["metrics"]),
           step(results["step"], axes=new(1, 2)),
           identification(results["fit"], lower_axis, axes=new(3, 1))]
    ax = plt.figure().add_subplot() if given else None
    out.append([surface(results["grid"], "controller.kp", "controller.kv", "gain_margin_db",
                        kind="heatmap", ax=ax)])
    ax3 = plt.figure().add_subplot(projection="3d") if given else None
    out.append([surface(results["grid"], "controller.kp", "controller.kv", "pole_radius",
                        ax=ax3)])
    polar = plt.figure().add_subplot(projection="polar") if given else None
    out.append(polar_error(results["circle"], 1, ax=polar))
    out.append(circle_panels(results["circle"], ["a", "b"], fig=plt.figure() if given else None))
    out.append(nyquist(results["responses"], ax=new(), metrics=results["metrics"]))
    return out


@pytest.mark.parametrize("given", [True, False], ids=["given axes", "own figure"])
def test_plots_return_their_artists_and_keep_the_backend(results, lower_axis, given):
    before = plt.get_backend()
    plt.switch_backend("svg")  # not the Agg that a library might force
    try:
        drawn = _draw_all(results, lower_axis, given)
        assert plt.get_backend() == "svg"
    finally:
        plt.close("all")
        plt.switch_backend(before)
    for artists in drawn:
        assert len(artists) > 0 and all(a is not None for a in artists)
    # the polar chart: one curve per direction plus the nominal circle, on the steady pass
    assert len(drawn[5]) == 3


def test_polar_error_draws_the_steady_radial_error(results):
    run = results["circle"]
    try:
        lines = polar_error(run, 0, scale=1e-6)
        ccw = lines[1]
        steady = run.steady.values[0]
        err = run.radial_error_m.sel(direction="ccw").values[0][steady]
        # radius 1 is the nominal circle; one ring (0.25) is one scale of radial error
        assert np.allclose(ccw.get_ydata(), 1 + err / 1e-6 * 0.25)
    finally:
        plt.close("all")


def test_surface_masks_unstable_designs(results):
    grid = results["grid"]
    try:
        mesh = surface(grid, "controller.kp", "controller.kv", "gain_margin_db", kind="heatmap")
        unstable = int((~grid.stable.values).sum())
        assert int(np.ma.getmaskarray(mesh.get_array()).sum()) >= unstable
    finally:
        plt.close("all")


def test_bode_marks_the_computed_margins(results):
    """The gain-margin mark stands at the computed phase crossover and spans |L| there up to
    0 dB (= the margin, read off the drawn curve); the phase-margin mark spans the computed
    margin from the phase at the gain crossover; both in the unit asked for."""
    m = results["metrics"]
    wp, gm = m.loop_phase_crossover_rad_s.item(), m.loop_gain_margin_db.item()
    wg, pm = m.loop_gain_crossover_rad_s.item(), m.loop_phase_margin_deg.item()
    try:
        for unit, k in (("Hz", 1 / (2 * np.pi)), ("rad/s", 1.0)):
            axes = plt.figure().subplots(2, 3)
            bode(results["responses"], axes=axes, metrics=m, frequency_unit=unit)
            red = [ln for ax in axes[:, 1] for ln in ax.get_lines()
                   if ln.get_color() == "tab:red"]
            gm_line, pm_line = red
            assert np.allclose(gm_line.get_xdata(), wp * k)
            assert -gm_line.get_ydata()[0] == pytest.approx(gm, abs=0.5)  # 200-point curve
            assert gm_line.get_ydata()[1] == 0.0
            assert np.allclose(pm_line.get_xdata(), wg * k)
            assert np.diff(pm_line.get_ydata())[0] == pytest.approx(-pm, rel=1e-12)
            assert axes[1, 1].get_xlabel() == f"frequency [{unit}]"
        with pytest.raises(fd.DesignError, match="frequency_unit"):
            bode(results["responses"], frequency_unit="rpm")
    finally:
        plt.close("all")


def test_nyquist_draws_the_modulus_margin_circle_about_minus_one(results):
    m = results["metrics"]
    try:
        lines = nyquist(results["responses"], metrics=m)
        ring = next(ln for ln in lines if ln.get_color() == "tab:red")
        distance = np.hypot(ring.get_xdata() + 1.0, ring.get_ydata())
        assert np.allclose(distance, m.modulus_margin.item())
        # and the curve drawn is L itself: its closest approach to -1 is the margin (to the
        # 200-point grid's resolution)
        curve = lines[0]
        closest = np.hypot(curve.get_xdata() + 1.0, curve.get_ydata()).min()
        assert closest == pytest.approx(m.modulus_margin.item(), rel=0.02)
    finally:
        plt.close("all")


def test_identification_phase_is_wrapped_and_low_coherence_faded(results):
    from feeddrive.plot.identification import LOW_COHERENCE

    result = results["fit"]
    try:
        axes = plt.figure().subplots(3, 1)
        identification(result, axes=axes)
        for line in axes[1].get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            assert np.all((y > -180 - 1e-9) & (y <= 180 + 1e-9))
        faded = next(ln for ln in axes[0].get_lines() if "coherence <" in ln.get_label())
        assert len(faded.get_xdata()) == int((result.coherence < LOW_COHERENCE).sum())
    finally:
        plt.close("all")


def test_polar_rings_are_labelled_in_um_and_the_title_states_the_test(results):
    run = results["circle"]
    try:
        ax = plt.figure().add_subplot(projection="polar")
        polar_error(run, 0, ax=ax, scale=2e-6)
        labels = [t.get_text() for t in ax.get_yticklabels()]
        assert labels == ["-4 um", "-2 um", "0 (nominal)", "+2 um", "+4 um"]
        title = ax.get_title()
        g = run.circular_deviation_m.values[0] * 1e6
        h = run.hysteresis_m.values[0] * 1e6
        assert f"G = {g:.3g} um" in title and f"H = {h:.3g} um" in title
        assert f"R = {run.attrs['radius_m'] * 1e3:g} mm" in title
        assert f"F = {run.attrs['feed_m_s'] * 6e4:g} mm/min" in title
    finally:
        plt.close("all")


def _synthetic(values: np.ndarray, units: str, stable=None):
    """A 4 x 5 sweep-like Dataset of one metric ``z`` over (a, b)."""
    import xarray as xr

    stable = np.ones(values.shape, bool) if stable is None else stable
    return xr.Dataset({"z": (("a", "b"), values, {"units": units, "long_name": "a metric"}),
                       "stable": (("a", "b"), stable)},
                      coords={"a": np.arange(4.0), "b": np.arange(5.0)})


def test_surface_log_scale_power_label_and_bound_contours():
    import matplotlib.colors as mcolors

    decades = 10.0 ** np.arange(20.0).reshape(4, 5) / 1e3  # 1e-3 .. 1e16
    try:
        mesh = surface(_synthetic(decades, "m/s"), "b", "a", "z", kind="heatmap")
        assert isinstance(mesh.norm, mcolors.LogNorm)
        same_in_db = surface(_synthetic(decades, "dB"), "b", "a", "z", kind="heatmap")
        assert not isinstance(same_in_db.norm, mcolors.LogNorm)  # dB is read linearly
        small = np.linspace(1e-4, 2e-3, 20).reshape(4, 5)
        ax = plt.figure().add_subplot()
        mesh = surface(_synthetic(small, "1"), "b", "a", "z", kind="heatmap", ax=ax,
                       bounds=[1e-3])
        assert np.allclose(mesh.get_array().ravel(), (small / 1e-3).ravel())  # shown x 1e-3
        assert "[x 1e-3]" in mesh.colorbar.ax.get_ylabel()
        contours = [c for c in ax.collections if hasattr(c, "levels")]
        assert len(contours) == 1 and np.allclose(contours[0].levels, [1.0])
    finally:
        plt.close("all")


def test_stability_map_shows_the_unstable_region(results):
    grid = results["grid"]
    stable = np.array([[True, True, False, True, True]] * 4)
    stable[0, 0] = False
    try:
        ax = plt.figure().add_subplot()
        mesh = surface(_synthetic(np.ones((4, 5)), "1", stable), "b", "a", "stable", ax=ax)
        assert np.array_equal(mesh.get_array().reshape(4, 5), stable.astype(float))
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels == ["stable (15)", "unstable (5)"]
        # the requirement bounds stored with a sweep are the design's own
        from feeddrive.analysis.requirements import stored_requirement_bounds as requirement_bounds

        assert requirement_bounds(grid, "loop_gain_margin_db") == [10.0]
        assert requirement_bounds(grid, "radius_error_m") == pytest.approx([-5e-6, 5e-6])
    finally:
        plt.close("all")


def test_plots_speak_the_units_of_their_axes(lower_axis):
    """A surface fixed at a screw lead says so in mm, as its axes do; the front draws its
    designs as points (nothing lies between two catalogue choices) under axis labels that name
    the metric, its unit and its sense."""
    from feeddrive.io.optimization import objective_label
    from feeddrive.optimization.goals import parse_objective
    from feeddrive.plot import front

    grid = fd.sweep(lower_axis, {"controller.kp": [80.0, 120.0, 160.0],
                                 "controller.kv": [60.0, 120.0],
                                 "screw.lead": [0.005, 0.01]})
    fig, ax = plt.subplots()
    surface(grid, "controller.kp", "controller.kv", "gain_margin_db",
            at={"screw.lead": "10 mm"}, kind="heatmap", ax=ax)
    assert "screw.lead = 10 mm" in ax.get_title()
    plt.close(fig)
    fig, ax = plt.subplots()
    values = np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]])
    drawn = front([ax], ["a", "b"], values)
    assert drawn[0].get_linestyle() == "None" and drawn[0].get_marker() == "o"
    np.testing.assert_array_equal(drawn[0].get_xdata(), values[:, 0])
    plt.close(fig)
    attrs = {"units": "rad/s", "long_name": "bandwidth omega_B (Eq. 16)"}
    assert objective_label(parse_objective("bandwidth_rad_s:max"), attrs) == \
        "bandwidth omega_B (Eq. 16) [rad/s], maximised"
    assert objective_label(parse_objective("abs(radius_error_m)"),
                           {"units": "m", "long_name": "radius error"}) == \
        "|radius error| [m], minimised"


def test_a_single_objective_front_draws_its_values_not_an_empty_pair():
    """One objective has no pair to draw: the feasible designs' values in evaluation order,
    the optimum and the starting design as lines, no legend warning."""
    import warnings

    import matplotlib.pyplot as plt

    from feeddrive.plot import front

    fig, ax = plt.subplots()
    evaluated = np.array([[1.0], [3.0], [2.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        drawn = front(ax, ["bandwidth"], np.array([[3.0]]), evaluated=evaluated,
                      start=np.array([1.5]), compromise=0)
    offsets = drawn[0].get_offsets()
    assert offsets[:, 1].tolist() == [1.0, 3.0, 2.0]
    assert drawn[1].get_ydata()[0] == 3.0 and drawn[2].get_ydata()[0] == 1.5
    plt.close(fig)
