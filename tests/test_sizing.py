"""Sizing checks of the move cycle against closed forms computed by hand, a maker's published
worked example, and the physical trends a designer relies on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.model.sizing import rated_life_hours

from conftest import EXAMPLES

G = 9.80665
SIZED = {"operation.rapid_speed": 0.5, "operation.max_acceleration": 2.0,
         "operation.move_length": 0.4, "operation.dwell": 0.2, "operation.axial_load": 300.0,
         "operation.guide_friction": 0.01, "operation.load_factor": 1.2,
         "motor.rated_torque": 3.18, "screw.dynamic_load_rating": 17100.0,
         "screw.static_load_rating": 33500.0, "screw.ball_diameter": 0.003175,
         "screw.dn_limit": "70000 mm*rpm"}


def one(design, key):
    return fd.evaluate(design)[key].item()


def hand_cycle(d, j1):
    """The cycle of MODEL.md's sizing section, one phase at a time, in plain Python: a
    horizontal axis, out and back; the motor drives in every phase but the deceleration, where
    the load drives the screw back (T = F R eta')."""
    o, m = d.operation, d.table.mass
    r, eta = d.screw.lead / (2 * math.pi), d.screw.efficiency
    v, a, s = o.rapid_speed, o.max_acceleration, o.move_length
    if s < v * v / a:
        v = math.sqrt(a * s)
    t_a, t_c = v / a, (s - v * v / a) / v
    f_f = o.guide_friction * m * G
    forces = [m * a + f_f, f_f + o.axial_load, -m * a + f_f, 0.0]
    rot = [j1 * a / r, 0.0, -j1 * a / r, 0.0]
    torques = [rot[0] + forces[0] * r / eta, forces[1] * r / eta,
               rot[2] + forces[2] * r * eta, 0.0]
    times = [t_a, t_c, t_a, o.dwell]
    speeds = [v / 2, v, v / 2, 0.0]
    return torques, forces, times, speeds


@pytest.mark.parametrize("length", [0.4, 0.05], ids=["trapezoidal", "triangular"])
def test_cycle_metrics_equal_the_hand_computation(lower_axis, length):
    d = with_values(lower_axis, {**SIZED, "operation.move_length": length})
    ds = fd.evaluate(d)
    j1 = ds.motor_side_inertia_kg_m2.item()
    torques, forces, times, speeds = hand_cycle(d, j1)
    if length < 0.1:
        assert times[1] == 0.0  # triangular: no constant-speed phase
    rms = math.sqrt(sum(t * t * dt for t, dt in zip(torques, times, strict=True)) / sum(times))
    peak = max(abs(t) for t in torques)
    assert ds.peak_torque_nm.item() == pytest.approx(peak, rel=1e-12)
    assert ds.rms_torque_nm.item() == pytest.approx(rms, rel=1e-12)
    assert ds.cycle_time_s.item() == pytest.approx(2 * sum(times), rel=1e-12)
    assert ds.peak_torque_ratio.item() == pytest.approx(peak / 9.54, rel=1e-12)
    assert ds.rms_torque_ratio.item() == pytest.approx(rms / 3.18, rel=1e-12)
    f_max = max(abs(f) for f in forces)
    assert ds.max_axial_load_n.item() == pytest.approx(f_max, rel=1e-12)
    p_b = math.pi**3 * 206e9 * 0.025**4 / (16 * 0.7**2)  # Eq. 22, fixed-fixed
    assert ds.buckling_safety.item() == pytest.approx(p_b / f_max, rel=1e-9)
    assert ds.static_safety.item() == pytest.approx(33500.0 / f_max, rel=1e-12)
    # L10 per direction (a nut without preload): on the way out the forward flanks carry the
    # acceleration and constant-speed loads, the backward ones the deceleration's; the way
    # back mirrors it (its forces are the way out's, negated), so each direction's flanks
    # carry, over the cycle's whole distance, what both carry on the way out
    lead = d.screw.lead
    turns = [n / lead * dt for n, dt in zip(speeds, times, strict=True)]
    ahead = sum(max(f, 0) ** 3 * n for f, n in zip(forces, turns, strict=True))
    behind = sum(max(-f, 0) ** 3 * n for f, n in zip(forces, turns, strict=True))
    f_m = ((ahead + behind) / (2 * sum(turns))) ** (1 / 3)
    both = ((ahead + behind) / sum(turns)) ** (1 / 3)  # one flank for every load: 2^(1/3) more
    preloaded = fd.evaluate(with_values(d, {"screw.preload": 1000.0}))
    assert preloaded.mean_axial_load_n.item() == pytest.approx(both, rel=1e-12)
    assert ds.mean_axial_load_n.item() == pytest.approx(f_m, rel=1e-12)
    n_m = 60 * sum(turns) / sum(times)
    life = (17100.0 / (1.2 * f_m)) ** 3 * 1e6 / (60 * n_m)
    assert ds.life_h.item() == pytest.approx(life, rel=1e-10)
    assert ds.life_rev.item() == pytest.approx((17100.0 / (1.2 * f_m)) ** 3 * 1e6, rel=1e-10)
    # regeneration: the deceleration's torque is negative at a positive speed
    r = lead / (2 * math.pi)
    decel_turns = turns[2] * 2 * math.pi  # rad of the screw in one deceleration
    regen = 2 * max(-torques[2], 0.0) * decel_turns
    assert ds.regen_energy_j.item() == pytest.approx(regen, rel=1e-12)
    assert ds.regen_power_w.item() == pytest.approx(regen / (2 * sum(times)), rel=1e-12)
    v_peak = speeds[1] if times[1] else 2 * speeds[0]
    assert ds.peak_regen_power_w.item() == pytest.approx(-torques[2] * v_peak / r, rel=1e-12)


def test_speed_and_inertia_ratios(lower_axis):
    d = with_values(lower_axis, SIZED)
    ds = fd.evaluate(d)
    rpm = 0.5 / 0.01 * 60  # 3000 rpm at 0.5 m/s on a 10 mm lead
    assert ds.motor_speed_ratio.item() == pytest.approx(rpm / 5000, rel=1e-12)
    # permissible speed: the smaller of 0.8 x critical (Eq. 21) and DN over the pitch-circle
    # diameter, the nominal one when none is given (not nominal + ball)
    v_c = ds.critical_speed_m_s.item()
    dn = rpm * 25 / 70000
    assert ds.screw_speed_ratio.item() == pytest.approx(max(0.5 / (0.8 * v_c), dn), rel=1e-9)
    assert ds.critical_speed_ratio.item() == pytest.approx(0.5 / (0.8 * v_c), rel=1e-12)
    assert ds.dn_ratio.item() == pytest.approx(dn, rel=1e-12)
    # without a DN limit the critical speed alone decides, never NaN (a maker's datasheet
    # need not give one)
    free = fd.evaluate(with_values(d, {"screw.dn_limit": None}))
    assert math.isnan(free.dn_ratio.item())
    assert free.screw_speed_ratio.item() == pytest.approx(0.5 / (0.8 * v_c), rel=1e-12)
    data = with_values(d, {"screw.dn_limit": None}).model_dump(exclude_none=True)
    data["requirements"] = {"screw_speed_ratio": "<= 1"}
    held = fd.check(fd.design.parse_design(data))
    row = held.sel(requirement="screw_speed_ratio")
    assert bool(row.passed) and str(row.missing.item()) == ""
    r = 0.01 / (2 * math.pi)
    j_screw = math.pi * 7850 * 0.7 * 0.025**4 / 32
    load = j_screw + 2e-5 + 80 * r * r
    assert ds.inertia_ratio.item() == pytest.approx(load / 1.74e-4, rel=1e-12)
    w_b = ds.bandwidth_rad_s.item()
    assert ds.resonance_ratio.item() == pytest.approx(
        ds.natural_frequency_rad_s.item() / w_b, rel=1e-12)


def test_a_makers_worked_example_of_rated_life():
    """MITCalc's ball-screw example: F_m = 1000 N at n_m = 2400 rpm, f_w = 1.2 and a required
    life of 20 000 h need C_a = 17 073.1 N; so that rating gives 20 000 h."""
    assert rated_life_hours(17073.1, 1.2, 1000.0, 2400.0) == pytest.approx(20000.0, rel=1e-5)


def test_a_metric_without_its_inputs_is_nan(lower_axis):
    bare = with_values(lower_axis, {"operation.rapid_speed": None, "motor.rated_torque": None})
    ds = fd.evaluate(bare)  # no rapid speed, load ratings or rated torque
    for key in ("rms_torque_nm", "rms_torque_ratio", "motor_speed_ratio", "life_h",
                "static_safety", "screw_speed_ratio", "dn_ratio"):
        assert math.isnan(ds[key].item()), key
    # without a rapid speed there is no cycle: every metric of it is NaN, not guessed; the
    # inertias need none
    for key in ("peak_torque_nm", "peak_torque_ratio", "buckling_safety", "max_axial_load_n",
                "regen_energy_j", "cycle_time_s"):
        assert math.isnan(ds[key].item()), key
    assert ds.inertia_ratio.item() > 0 and ds.load_inertia_kgm2.item() > 0
    d = with_values(bare, {"operation.rapid_speed": 0.5})
    ds = fd.evaluate(d)
    assert ds.peak_torque_nm.item() > 0 and ds.buckling_safety.item() > 0
    assert math.isnan(ds.rms_torque_ratio.item()) and math.isnan(ds.static_safety.item())
    # no DN limit given: dn_ratio is not guessed, and the critical speed alone decides
    assert math.isnan(ds.dn_ratio.item())
    assert ds.screw_speed_ratio.item() == ds.critical_speed_ratio.item() > 0
    assert math.isnan(ds.brake_safety.item()) and math.isnan(ds.regen_energy_ratio.item())
    for key in ("peak_torque_nm", "life_h", "inertia_ratio", "resonance_ratio"):
        assert fd.METRICS[key][0] in ("N*m", "h", "1")


@settings(max_examples=15, deadline=None)
@given(mass=st.floats(10, 150), extra=st.floats(1.05, 3.0), dwell=st.floats(0, 2),
       lead=st.sampled_from([0.005, 0.01, 0.016, 0.02]))
def test_physical_trends(lower_axis, mass, extra, dwell, lead):
    base = with_values(lower_axis, {**SIZED, "table.mass": mass, "operation.dwell": dwell,
                                    "screw.lead": lead})
    heavier = with_values(base, {"table.mass": mass * extra})
    longer = with_values(base, {"operation.dwell": dwell + 0.5})
    finer = with_values(base, {"screw.lead": lead / 2})
    harder = with_values(base, {"operation.load_factor": 1.2 * extra})
    b, h = fd.evaluate(base), fd.evaluate(heavier)
    for key in ("inertia_ratio", "peak_torque_nm", "rms_torque_nm"):
        assert h[key].item() > b[key].item(), key
    assert fd.evaluate(longer).rms_torque_nm.item() < b.rms_torque_nm.item()
    assert fd.evaluate(finer).motor_speed_ratio.item() == pytest.approx(
        2 * b.motor_speed_ratio.item(), rel=1e-12)
    # life falls with the cube of the load: f_w scales every load
    assert fd.evaluate(harder).life_h.item() == pytest.approx(b.life_h.item() / extra**3,
                                                              rel=1e-9)


def test_sizing_is_vectorised(lower_axis):
    d = with_values(lower_axis, SIZED)
    masses = np.array([20.0, 80.0, 140.0])
    ds = fd.evaluate(d, vary={"table.mass": masses})
    for i, m in enumerate(masses):
        single = fd.evaluate(with_values(d, {"table.mass": m}))
        for key in ("rms_torque_nm", "life_h", "static_safety", "inertia_ratio"):
            assert ds[key].values[i] == pytest.approx(single[key].item(), rel=1e-12), key


def test_the_critical_speed_and_buckling_take_their_own_lengths(lower_axis):
    """MISUMI's practice: 790 mm for the critical speed, 820 mm for buckling, on a screw
    whose length between supports is another. Eq. 21 and Eq. 22 by hand on those spans."""
    d = with_values(lower_axis, {"screw.critical_length": "790 mm",
                                 "screw.buckling_length": "820 mm",
                                 "screw.root_diameter": "21.4 mm"})
    ds = fd.evaluate(d)
    core, e, rho = 0.0214, 206e9, 7850.0
    lam, n = 4.730, 4.0  # fixed-fixed
    omega = lam**2 / 0.79**2 * math.sqrt(e * (math.pi * core**4 / 64) / (rho * math.pi
                                                                         * core**2 / 4))
    assert ds.critical_speed_m_s.item() == pytest.approx(0.01 / (2 * math.pi) * omega,
                                                         rel=1e-12)
    euler = n * math.pi**2 * e * (math.pi * core**4 / 64) / 0.82**2
    assert ds.buckling_load_n.item() == pytest.approx(euler, rel=1e-12)
    plain = fd.evaluate(with_values(d, {"screw.critical_length": None,
                                        "screw.buckling_length": None}))
    assert plain.buckling_load_n.item() == pytest.approx(euler * 0.82**2 / 0.7**2, rel=1e-12)


def test_misumis_published_allowable_axial_load(lower_axis):
    """MISUMI's catalogue example (Technical Data, "Selection of Ball Screws 2", allowable
    axial load): a 15 mm screw of lead 5, fixed-supported, 820 mm between the points of
    buckling, root diameter 12.5 mm, is allowed P = m d^4 / l^2 10^4 = 3630 N (m = 10: n = 2
    with the factor 0.5). feeddrive's buckling_load_n is Euler's with n = 2.046 and no factor:
    halved and taken at n = 2 it is MISUMI's figure to its rounding of m; as it is, 2.1 %
    above twice it, as its long name says."""
    d = with_values(lower_axis, {"screw.diameter": "15 mm", "screw.lead": "5 mm",
                                 "screw.root_diameter": "12.5 mm",
                                 "screw.mounting": "fixed-supported",
                                 "screw.buckling_length": "820 mm"})
    p_b = fd.evaluate(d).buckling_load_n.item()
    assert 0.5 * p_b * 2.0 / 2.046 == pytest.approx(3630, rel=3e-3)
    assert p_b / (2 * 3630) == pytest.approx(1.021, abs=2e-3)


def test_the_drag_torque_is_a_torque_not_an_axial_load(lower_axis):
    """screw.drag_torque adds its torque at the screw against the motion in every moving
    phase: the peak motor torque grows by it (through a 2:1 belt, by T/(i eta_t)), the
    friction torque by the same, the axial loads and so F_m, static and buckling safety not
    at all; the dwells (a horizontal axis holds nothing) do not change."""
    base = with_values(lower_axis, {**SIZED, "transmission.ratio": 2.0,
                                    "transmission.efficiency": 0.95})
    drag = 0.12
    with_drag = fd.evaluate(with_values(base, {"screw.drag_torque": drag}))
    without = fd.evaluate(base)
    step = drag / (2.0 * 0.95)  # the motor drives in every phase of this horizontal cycle
    assert with_drag.peak_torque_nm.item() == pytest.approx(
        without.peak_torque_nm.item() + step, rel=1e-9)
    assert with_drag.friction_torque_nm.item() == pytest.approx(
        without.friction_torque_nm.item() + step, rel=1e-9)
    for key in ("max_axial_load_n", "mean_axial_load_n", "static_safety", "buckling_safety"):
        assert with_drag[key].item() == pytest.approx(without[key].item(), rel=1e-12), key
    cycle = fd.duty_cycle(with_values(base, {"screw.drag_torque": drag}))
    bare = fd.duty_cycle(base)
    dwell = (np.abs(bare.speed_m_s.values) == 0) & (bare.motor_torque_nm.values == 0)
    assert dwell.sum() >= 4  # the cycle's dwells (a ramp's first point has a torque)
    assert np.all(cycle.motor_torque_nm.values[dwell] == 0.0)


def test_standstill_torque_and_normal_force_by_hand(lower_axis):
    """operation.standstill_torque replaces the dwells' motor torque (the RMS grows by
    exactly the dwells' share of its square); operation.normal_force adds mu N to the
    constant-speed phase's axial load, and nothing to the ramps."""
    base = with_values(lower_axis, SIZED)
    plain = fd.duty_cycle(base)
    t_s = 0.4
    held = with_values(base, {"operation.standstill_torque": t_s})
    cycle = fd.duty_cycle(held)
    dwell = cycle.phase_kind.values == "dwell"
    assert np.allclose(np.abs(cycle.phase_motor_torque_nm.values[dwell]), t_s)
    t_cycle = fd.evaluate(base).cycle_time_s.item()
    dwell_time = cycle.phase_duration_s.values[dwell].sum()
    rms0, rms1 = (fd.evaluate(d).rms_torque_nm.item() for d in (base, held))
    assert rms1**2 == pytest.approx(rms0**2 + t_s**2 * dwell_time / t_cycle, rel=1e-9)
    pressed = fd.duty_cycle(with_values(base, {"operation.normal_force": 2000.0}))
    extra = 0.01 * 2000.0  # SIZED's mu
    kind = plain.phase_kind.values
    f0, f1 = plain.phase_axial_load_n.values, pressed.phase_axial_load_n.values
    constant = kind == "constant"
    assert np.abs(f1[constant]) == pytest.approx(np.abs(f0[constant]) + extra, rel=1e-12)
    assert f1[kind == "accelerate"] == pytest.approx(f0[kind == "accelerate"], rel=1e-12)


def test_a_load_spectrum_gives_f_m_and_the_life_by_the_makers_rule(lower_axis):
    """[[2000 N, 100 rpm, 40 %], [1000 N, 500 rpm, 60 %]]: n_m = 40 + 300 = 340 rpm,
    F_m = ((2000^3 100 0.4 + 1000^3 500 0.6) / 340)^(1/3), L = (C_a/(f_w F_m))^3 1e6 rev and
    L_h = L/(60 n_m), whatever the cycle says; bad tables name the key."""
    spectrum = [["2000 N", "100 rpm", "40 %"], ["1000 N", "500 rpm", "60 %"]]
    d = with_values(lower_axis, {**SIZED, "operation.load_spectrum": spectrum})
    ds = fd.evaluate(d)
    f_m = ((2000.0**3 * 100 * 0.4 + 1000.0**3 * 500 * 0.6) / 340.0) ** (1 / 3)
    life = (17100.0 / (1.2 * f_m)) ** 3 * 1e6
    assert ds.mean_axial_load_n.item() == pytest.approx(f_m, rel=1e-12)
    assert ds.life_rev.item() == pytest.approx(life, rel=1e-12)
    assert ds.life_h.item() == pytest.approx(life / (60 * 340.0), rel=1e-12)
    cycle = fd.evaluate(with_values(d, {"operation.load_spectrum": None}))
    assert cycle.mean_axial_load_n.item() != pytest.approx(f_m, rel=1e-3)
    for bad in ([["2000 N", "100 rpm", "40 %"]], [["2 m", "100 rpm", "100 %"]], [[1, 2]]):
        with pytest.raises(fd.DesignError, match="operation.load_spectrum"):
            with_values(lower_axis, {"operation.load_spectrum": bad})


def test_the_cycle_is_evaluated_once_for_the_nut_rule_and_the_sizing(monkeypatch):
    """A HIWIN single nut's stiffness rule reads the cycle's F_m; the sizing reuses those
    loads (Mechanics.cycle_loads) rather than evaluating the cycle again, and its F_m is the
    rule's."""
    from feeddrive.model import loads, mechanics, sizing

    calls = []

    def counted(*args, **kwargs):
        calls.append(1)
        return loads.cycle_loads(*args, **kwargs)

    monkeypatch.setattr(mechanics, "cycle_loads", counted)
    monkeypatch.setattr(sizing, "cycle_loads", counted)
    design = fd.load_design(EXAMPLES / "xy_table_lower_axis.toml",
                            {"screw.model": "R25-10K4-FSC"})
    assert design.screw.nut_stiffness_rule == "hiwin-single"
    ds = fd.evaluate(design)
    assert len(calls) == 1
    from feeddrive.design.batch import make_batch
    from feeddrive.model.axis import axis_acceleration

    f_m = ds.mean_axial_load_n.item()
    assert f_m > 0
    p = make_batch(design).values
    k_nut, _ = mechanics.nut_stiffness(p, axis_acceleration(p))
    k_table, rating = design.screw.nut_stiffness, design.screw.dynamic_load_rating
    assert float(k_nut) == pytest.approx(0.8 * k_table * np.cbrt(f_m / (0.28 * rating)),
                                         rel=1e-12)  # HIWIN's rule at the sizing's F_m
