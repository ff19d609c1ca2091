"""Closed-loop requirements (Eqs. 12-18, 28) against the independent reference of
``reference.py``: python-control ZOH and interconnection, dense grid + brentq crossings."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import feeddrive as fd
from feeddrive.design import make_batch, with_values
from feeddrive.model import build_plant, controller_from_values, loop_responses

from conftest import random_design
from reference import Reference


def _close(got, want, rel=1e-7, abs_=1e-9):
    if np.isinf(want) or np.isnan(want):
        return np.isinf(got) == np.isinf(want) and np.isnan(got) == np.isnan(want)
    return abs(got - want) <= max(rel * abs(want), abs_)


def _stable_random(base, seed, **fixed):
    rng = np.random.default_rng(seed)
    while True:
        d = random_design(base, rng, **fixed)
        if fd.evaluate(d).stable.item():
            return d


@pytest.mark.parametrize("seed", range(12))
def test_pole_radius_matches_python_control(lower_axis, seed):
    design = random_design(lower_axis, np.random.default_rng(1000 + seed))
    ds = fd.evaluate(design)
    ref = np.abs(Reference(design).poles()).max()
    assert ds.pole_radius.item() == pytest.approx(ref, rel=1e-8)
    assert bool(ds.stable.item()) == (ref < 1)


CONFIGS = [(p, v, i) for p in ("table", "motor") for v in ("table", "motor")
           for i in ("lag", "pi")]


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize(("pos", "vel", "integrator"), CONFIGS)
def test_margins_match_dense_reference(upper_axis, lower_axis, pos, vel, integrator, seed):
    base = upper_axis if pos == "motor" else lower_axis
    design = _stable_random(base, 10 * CONFIGS.index((pos, vel, integrator)) + seed,
                            **{"controller.position_feedback": pos,
                               "controller.velocity_feedback": vel,
                               "controller.integrator": integrator})
    ds = fd.evaluate(design)
    ref = Reference(design)
    for name, keys in (("L", ("loop_phase_margin_deg", "loop_gain_crossover_rad_s",
                              "loop_gain_margin_db", "loop_phase_crossover_rad_s",
                              "loop_reduction_margin_db")),
                       ("Go", ("phase_margin_deg", "gain_crossover_rad_s", "gain_margin_db",
                               "phase_crossover_rad_s", None))):
        m = ref.margins(name)
        for want, key in zip((m["pm"], m["wg"], m["gm"], m["wp"], m["red"]), keys, strict=True):
            if key is not None:
                assert _close(ds[key].item(), want), (key, ds[key].item(), want)
    assert _close(ds.loop_main_crossover_rad_s.item(), ref.margins("L")["w0"])
    assert _close(ds.bandwidth_rad_s.item(), ref.bandwidth())
    mm = ref.extremum(lambda x: np.abs(1 + ref.responses(x)["L"]))
    assert ds.modulus_margin.item() == pytest.approx(mm, rel=1e-9)
    peak = -ref.extremum(lambda x: -np.abs(ref.responses(x)["Gsat"]))
    assert ds.peak_command_gain_v_per_m.item() == pytest.approx(peak, rel=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_contour_error_and_command_on_the_circle(upper_axis, seed):
    design = _stable_random(upper_axis, 77 + seed)
    ds = fd.evaluate(design)
    ref = Reference(design)
    op = design.operation
    theta = op.feed / op.circle_radius * design.controller.sampling_period
    r = ref.responses(np.array([theta]))
    e_r = 1 - abs(r["Gc"][0])
    assert ds.contour_error_ratio.item() == pytest.approx(e_r, rel=1e-7, abs=1e-13)
    assert ds.radius_error_m.item() == pytest.approx(-e_r * op.circle_radius, rel=1e-7,
                                                     abs=1e-15)
    assert ds.max_command_v.item() == pytest.approx(abs(r["Gsat"][0]) * op.circle_radius,
                                                    rel=1e-9)


def test_unstable_design_is_a_result(lower_axis):
    design = with_values(lower_axis, {"controller.position_feedback": "table",
                                      "controller.velocity_feedback": "table"})
    ds = fd.evaluate(design)
    assert not ds.stable.item() and ds.pole_radius.item() > 1
    assert np.isnan(ds.loop_gain_margin_db.item()) and np.isnan(ds.contour_error_ratio.item())
    assert np.isfinite(ds.equivalent_stiffness_n_per_m.item())


gains = st.fixed_dictionaries({
    "controller.kp": st.floats(20, 250),
    "controller.kv": st.floats(10, 80),
    "controller.ki": st.floats(0, 2),
    "controller.tau_vi": st.floats(5e-3, 0.1),
    "controller.sampling_period": st.floats(5e-5, 2e-3),
    "controller.integrator": st.sampled_from(["lag", "pi"]),
    "controller.computation_delay": st.integers(0, 1),
})


@settings(max_examples=20, deadline=None)
@given(values=gains, kf=st.floats(0.01, 1.0))
def test_feedforward_changes_neither_stability_nor_loop_margins(upper_axis, values, kf):
    a = fd.evaluate(with_values(upper_axis, {**values, "controller.kf": 0.0}))
    b = fd.evaluate(with_values(upper_axis, {**values, "controller.kf": kf}))
    # the same loop, which may be searched by two code paths (numpy, or the kernel where the
    # first cannot prove it): floats within the paths' agreement, never equal
    assert _close(a.pole_radius.item(), b.pole_radius.item(), rel=1e-12)
    if abs(a.pole_radius.item() - 1.0) > 1e-9:
        assert a.stable.item() == b.stable.item()
    for k in ("loop_gain_margin_db", "loop_phase_margin_deg", "modulus_margin"):
        assert _close(a[k].item(), b[k].item(), rel=1e-9) or (
            np.isnan(a[k].item()) and np.isnan(b[k].item()))


@settings(max_examples=20, deadline=None)
@given(values=gains)
def test_pi_integrator_gives_unit_dc_gain(upper_axis, values):
    design = with_values(upper_axis, {**values, "controller.integrator": "pi"})
    b = make_batch(design)
    _, plant = build_plant(b.values, b.reference_diameter)
    ctrl = controller_from_values(b.values)
    theta = np.array([[1e-12, 1e-10]])
    gc = loop_responses(plant.broadcast_to((1,)), ctrl.broadcast_to((1,)), theta,
                        which=("Gc",))["Gc"][0]
    # G_c(e^{j theta}) -> 1 as theta -> 0, the error shrinking with theta
    assert abs(gc[0] - 1) < 1e-6
    assert abs(gc[0] - 1) < 0.05 * abs(gc[1] - 1) or abs(gc[0] - 1) < 1e-12


@settings(max_examples=20, deadline=None)
@given(values=gains)
def test_bandwidth_identity(upper_axis, values):
    design = with_values(upper_axis, values)
    ds = fd.evaluate(design)
    t = design.controller.sampling_period
    wb, wwb = ds.bandwidth_rad_s.item(), ds.bandwidth_w_rad_s.item()
    if np.isnan(wb):
        assert np.isnan(wwb)
    else:
        assert wwb == pytest.approx(2 / t * np.tan(wb * t / 2), rel=1e-12)
        assert 0 < wb <= np.pi / t and wwb >= wb


def test_vectorised_batch_equals_single_designs(lower_axis):
    rng = np.random.default_rng(5)
    kp = rng.uniform(30, 200, 7)
    d = rng.uniform(0.015, 0.04, 7)
    batch = fd.evaluate(lower_axis, vary={"controller.kp": kp, "screw.diameter": d})
    for i in (0, 3, 6):
        one = fd.evaluate(with_values(lower_axis, {"controller.kp": kp[i],
                                                   "screw.diameter": d[i]}))
        for k in fd.METRICS:
            a, b = batch[k].values[i], one[k].item()
            if isinstance(b, bool):
                assert bool(a) == b, k
            else:
                assert _close(a, b, rel=1e-12, abs_=0), k


def test_cluster_picks_among_equal_keys_do_not_depend_on_the_poles_order():
    """A design with fewer lightly damped upper-half poles than clusters: the rest of the picks
    are ties (inf keys); they go to the smaller angle, then the smaller half-width, so the grid
    is the same whatever order an eigensolver lists the poles in."""
    from feeddrive.analysis.frequency_grid import _cluster, _pole_feature, sharpest_poles

    poles = np.array([[0.5 + 0.0j, 0.9 - 0.1j, 0.8 + 0.2j, 0.7 + 0.0j, 0.6 - 0.3j]])
    ang, hw = _pole_feature(poles)
    # the one upper-half pole; then the real poles (angle 0), 0.7 (half-width 0.36) first
    expected = [2, 3, 0]
    for order in ([0, 1, 2, 3, 4], [4, 3, 2, 1, 0], [3, 0, 4, 2, 1]):
        picks = sharpest_poles(poles[:, order], 3)
        for got, i in zip(picks, expected, strict=True):
            np.testing.assert_array_equal(got, _cluster(ang[:, i], hw[:, i]))
