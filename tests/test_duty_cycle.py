"""Duty cycles as makers size them: S-curves, cycles of moves, vertical axes, transmissions,
regeneration and torque-speed limits, each against a closed form, a hand calculation or a
dense time-stepped reference written apart from the module's piecewise integration."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.errors import DesignError

G = 9.80665
CYCLE = {"operation.rapid_speed": 0.5, "operation.max_acceleration": 4.0,
         "operation.move_length": 0.3, "operation.dwell": 0.25, "operation.axial_load": 0.0,
         "operation.guide_friction": 0.0, "screw.efficiency": 1.0, "motor.rated_torque": 3.18}


def one(design, key):
    return fd.evaluate(design)[key].item()


def s_curve_ramp(v, a, j):
    """(peak acceleration, jerk time, constant-acceleration time) of a ramp to v."""
    if v >= a * a / j:
        return a, a / j, v / a - a / j
    return math.sqrt(v * j), math.sqrt(v / j), 0.0


def test_an_s_curve_rms_torque_is_the_closed_form(lower_axis):
    """With no friction and eta = 1 the torque is J_eq a(t) / R: over a ramp of jerk time
    t_j and constant acceleration A for t_c, the integral of a^2 is 2 A^2 t_j / 3 + A^2 t_c."""
    d = with_values(lower_axis, {**CYCLE, "operation.jerk": 40.0})
    ds = fd.evaluate(d)
    r = 0.01 / (2 * math.pi)
    j_eq = ds.motor_side_inertia_kg_m2.item() + 80.0 * r * r
    v, a, j, s, dwell = 0.5, 4.0, 40.0, 0.3, 0.25
    peak, t_j, t_c = s_curve_ramp(v, a, j)
    ramp = 2 * t_j + t_c
    cruise = (s - v * ramp) / v
    assert cruise > 0
    cycle = 2 * (2 * ramp + cruise + dwell)
    integral = 4 * (2 * peak**2 * t_j / 3 + peak**2 * t_c)  # four ramps a cycle
    rms = j_eq / r * math.sqrt(integral / cycle)
    assert ds.cycle_time_s.item() == pytest.approx(cycle, rel=1e-12)
    assert ds.rms_torque_nm.item() == pytest.approx(rms, rel=1e-12)
    assert ds.peak_torque_nm.item() == pytest.approx(j_eq * peak / r, rel=1e-12)
    # a jerk limit can only lengthen the cycle and lower the RMS against the trapezoid's
    trapezoid = fd.evaluate(with_values(d, {"operation.jerk": None}))
    assert trapezoid.cycle_time_s.item() < cycle
    assert trapezoid.peak_torque_nm.item() == pytest.approx(ds.peak_torque_nm.item(), rel=1e-12)


def test_a_short_s_curve_move_peaks_where_its_length_says(lower_axis):
    """A move too short for its rapid speed: s = v (v/a + a/j) gives the speed it reaches,
    and one too short to reach a either: s = 2 v^1.5 / sqrt(j)."""
    r = 0.01 / (2 * math.pi)
    for s, expect_reach in ((0.1, True), (0.002, False)):
        d = with_values(lower_axis, {**CYCLE, "operation.jerk": 40.0,
                                     "operation.move_length": s})
        a, j = 4.0, 40.0
        if expect_reach:
            v = 0.5 * a * (-a / j + math.sqrt((a / j) ** 2 + 4 * s / a))
            assert v >= a * a / j
        else:
            v = (s * math.sqrt(j) / 2) ** (2 / 3)
            assert v < a * a / j
        peak, t_j, t_c = s_curve_ramp(v, a, j)
        assert v * (2 * t_j + t_c) == pytest.approx(s, rel=1e-12)  # exactly the move's length
        ds = fd.evaluate(d)
        assert ds.cycle_time_s.item() == pytest.approx(2 * (2 * (2 * t_j + t_c) + 0.25),
                                                       rel=1e-12)
        j_eq = ds.motor_side_inertia_kg_m2.item() + 80.0 * r * r
        assert ds.peak_torque_nm.item() == pytest.approx(j_eq * peak / r, rel=1e-12)


def dense_cycle(d, j1_motor, j_screw_side, n=400_000):
    """The cycle of ``d`` time-stepped on a fine grid, independently of the module: the jerk
    is constant over each step (the grid has a point at every segment's edge) and integrated
    step by step to acceleration, speed and position; every sample's branch (motor or load
    driving) follows from its own signs. Returns (t, x, v, force, motor torque, motor speed)."""
    o, ax = d.operation, d.transmission
    v_max, a, j, s = o.rapid_speed, o.max_acceleration, o.jerk, o.move_length
    peak, t_j, t_c = s_curve_ramp(v_max, a, j)
    ramp = 2 * t_j + t_c
    cruise = (s - v_max * ramp) / v_max
    pieces = [(t_j, j), (t_c, 0.0), (t_j, -j), (cruise, 0.0), (t_j, -j), (t_c, 0.0), (t_j, j)]
    plan = [(dt, sign * jj, sign) for sign in (1.0, -1.0)
            for dt, jj in [*pieces, (o.dwell, 0.0)][:8]]
    plan = [(dt, jj, 0.0 if k % 8 == 7 else sign) for k, (dt, jj, sign) in enumerate(plan)]
    total = sum(dt for dt, _, _ in plan)
    times, jerks, dirs = [], [], []
    start = 0.0
    for dt, jj, sign in plan:
        m = max(int(n * dt / total), 2)
        times.append(start + np.linspace(0.0, dt, m))
        jerks.append(np.full(m, jj))
        dirs.append(np.full(m, sign))
        start += dt
    t, jerk, direction = (np.concatenate(x) for x in (times, jerks, dirs))
    step = np.diff(t)
    acc = np.concatenate([[0.0], np.cumsum(jerk[1:] * step)])
    vel = np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * step)])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (vel[1:] + vel[:-1]) * step)])
    mass = d.table.mass + o.payload
    theta, cw = o.inclination, o.counterweight
    moving = direction != 0
    force = ((mass + cw) * acc + direction * (o.guide_friction * mass * G * math.cos(theta)
                                              + o.guide_resistance)
             + (mass - cw) * G * math.sin(theta))
    r = d.screw.lead / (2 * math.pi)
    eta, back = d.screw.efficiency, d.screw.reverse_efficiency or d.screw.efficiency
    alpha = acc / r
    drives = moving & (force * direction > 0)
    screw = np.where(drives, force * r / eta, force * r * back) + j_screw_side * alpha
    screw = np.where(moving, screw, 0.0 if o.holding_brake else force * r * back)
    through = moving & (screw * direction > 0)
    i = ax.ratio
    motor = np.where(through, screw / (i * ax.efficiency), screw * ax.efficiency / i)
    motor = motor + j1_motor * i * alpha
    return t, x, vel, force, motor, vel / r * i


def trapezoid(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


@pytest.mark.parametrize("case", ["vertical belt", "inclined counterweight"])
def test_the_cycle_matches_a_dense_time_stepped_reference(lower_axis, case):
    """An S-curve cycle with friction, drag, eta' != eta, gravity and a 2:1 belt (or a
    counterweight on a 30 degree incline): every cycle metric against a 400 000-step
    reference that decides each sample's branch by itself."""
    values = {**CYCLE, "operation.jerk": 60.0, "operation.guide_friction": 0.01,
              "operation.guide_resistance": 15.0, "screw.efficiency": 0.9,
              "screw.reverse_efficiency": 0.8, "operation.payload": 12.0,
              "motor.resistance": 1.2}
    if case == "vertical belt":
        values.update({"operation.inclination": "90 deg", "transmission.ratio": 2.0,
                       "transmission.efficiency": 0.95,
                       "transmission.motor_side_inertia": 3e-5,
                       "transmission.screw_side_inertia": 8e-5})
    else:
        values.update({"operation.inclination": "30 deg", "operation.counterweight": 50.0})
    d = with_values(lower_axis, values)
    ds = fd.evaluate(d)
    j_screw = math.pi * 7850 * 0.7 * 0.025**4 / 32
    j_motor = 1.74e-4 + 2e-5 + d.transmission.motor_side_inertia
    t, x, v, force, motor, omega = dense_cycle(d, j_motor, j_screw + d.transmission.screw_side_inertia)
    assert abs(x[-1]) < 1e-9 and x.max() == pytest.approx(0.3, rel=1e-6)  # out and back
    cycle = t[-1]
    assert ds.cycle_time_s.item() == pytest.approx(cycle, rel=1e-12)
    rms = math.sqrt(trapezoid(motor**2, t) / cycle)
    assert ds.rms_torque_nm.item() == pytest.approx(rms, rel=2e-5)
    assert ds.peak_torque_nm.item() == pytest.approx(np.abs(motor).max(), rel=1e-4)
    assert ds.max_axial_load_n.item() == pytest.approx(np.abs(force).max(), rel=1e-4)
    dist = np.abs(v)
    f_m = max(trapezoid(np.maximum(sign * force, 0) ** 3 * dist, t) for sign in (1, -1))
    f_m = (f_m / trapezoid(dist, t)) ** (1 / 3)
    assert ds.mean_axial_load_n.item() == pytest.approx(f_m, rel=1e-4)
    power = motor * omega
    loss = 3 * (motor / d.motor.torque_constant) ** 2 * 1.2  # three phases, 1.2 ohm each
    regen = trapezoid(np.maximum(-power - loss, 0.0), t)
    assert regen > 0
    assert ds.regen_energy_j.item() == pytest.approx(regen, rel=1e-4)
    assert ds.peak_regen_power_w.item() == pytest.approx(np.max(-power - loss), rel=1e-3)


def test_a_vertical_axis_holding_torque_and_its_brake(lower_axis):
    """Holding torque = (M + m_payload - m_cw) g R eta' eta_t / i, on the motor shaft; a
    holding brake takes it off the motor during dwells (the RMS falls), and brake_safety is
    the brake's torque over it."""
    values = {**CYCLE, "operation.inclination": "90 deg", "operation.payload": 20.0,
              "operation.counterweight": 30.0, "screw.efficiency": 0.9,
              "screw.reverse_efficiency": 0.75, "transmission.ratio": 1.5,
              "transmission.efficiency": 0.96, "motor.brake_torque": 1.0}
    d = with_values(lower_axis, values)
    ds = fd.evaluate(d)
    r = 0.01 / (2 * math.pi)
    hold = (80.0 + 20.0 - 30.0) * G * r * 0.75 * 0.96 / 1.5
    assert ds.holding_torque_nm.item() == pytest.approx(hold, rel=1e-12)
    assert ds.brake_safety.item() == pytest.approx(1.0 / hold, rel=1e-12)
    braked = fd.evaluate(with_values(d, {"operation.holding_brake": True}))
    dwell = 2 * 0.25
    moving = ds.cycle_time_s.item() - dwell
    # the dwells held by the motor add hold^2 * dwell to the integral of T^2
    lhs = ds.rms_torque_nm.item() ** 2 * ds.cycle_time_s.item()
    rhs = braked.rms_torque_nm.item() ** 2 * braked.cycle_time_s.item() + hold**2 * dwell
    assert lhs == pytest.approx(rhs, rel=1e-12)
    assert moving > 0 and braked.rms_torque_nm.item() < ds.rms_torque_nm.item()
    # lifting at constant speed costs (M - m_cw) g R / eta at the screw, not with eta'
    lift = (80.0 + 20.0 - 30.0) * G * r / 0.9 / (1.5 * 0.96)
    assert ds.friction_torque_nm.item() == pytest.approx(lift, rel=1e-12)


def test_a_belt_reflects_inertia_by_the_square_of_its_ratio(lower_axis):
    """2:1 belt: J_load = (J_screw + J_pulley,screw + M R^2) / 4 + J_pulley,motor + J_coupling,
    and in the two-mass model J_1 = J_m + J_cp + J_pulley,motor + (J_screw + J_pulley,screw)/4,
    R = l / (2 pi 2); K_eq keeps K_theta's share R_screw^2 / K_theta; the motor turns twice as
    fast."""
    d = with_values(lower_axis, {**CYCLE, "transmission.ratio": 2.0,
                                 "transmission.motor_side_inertia": 2e-5,
                                 "transmission.screw_side_inertia": 6e-5,
                                 "screw.efficiency": 0.9, "transmission.efficiency": 0.95,
                                 "transmission.torsional_stiffness": 3000.0,
                                 "motor.max_speed": "5000 rpm"})
    ds = fd.evaluate(d)
    r = 0.01 / (2 * math.pi)
    j_screw = math.pi * 7850 * 0.7 * 0.025**4 / 32
    load = (j_screw + 6e-5 + 80.0 * r * r) / 4 + 2e-5 + 2e-5
    assert ds.load_inertia_kgm2.item() == pytest.approx(load, rel=1e-12)
    assert ds.inertia_ratio.item() == pytest.approx(load / 1.74e-4, rel=1e-12)
    j1 = 1.74e-4 + 2e-5 + 2e-5 + (j_screw + 6e-5) / 4
    assert ds.motor_side_inertia_kg_m2.item() == pytest.approx(j1, rel=1e-12)
    k_screw = math.pi * 79.3e9 * 0.025**4 / (32 * 0.7)
    k_theta = 1 / (1 / k_screw + 1 / 1e4 + 1 / 3000.0)
    k_l = ds.axial_stiffness_n_per_m.item()
    k_eq = 1 / (r * r / (0.9 * 0.95 * k_theta) + 1 / k_l)
    assert ds.equivalent_stiffness_n_per_m.item() == pytest.approx(k_eq, rel=1e-12)
    w_n = math.sqrt(k_eq * (1 / 80.0 + (r / 2) ** 2 / (0.9 * 0.95 * j1)))
    assert ds.natural_frequency_rad_s.item() == pytest.approx(w_n, rel=1e-12)
    rpm = 0.5 / 0.01 * 60 * 2
    assert ds.motor_speed_ratio.item() == pytest.approx(rpm / 5000, rel=1e-12)
    assert bool(ds.stable) and np.isfinite(ds.gain_margin_db.item())


def test_a_cycle_of_moves(lower_axis):
    """[[operation.moves]]: the default out-and-back written as two moves is the same cycle;
    three moves with their own loads, payloads and dwells add up by hand."""
    d = with_values(lower_axis, CYCLE)
    o = d.operation
    two = [{"move_length": o.move_length}, {"move_length": -o.move_length}]
    listed = with_values(d, {"operation.moves": two})
    a, b = fd.evaluate(d), fd.evaluate(listed)
    for key in ("rms_torque_nm", "peak_torque_nm", "cycle_time_s", "regen_energy_j",
                "mean_axial_load_n"):
        assert b[key].item() == pytest.approx(a[key].item(), rel=1e-12), key
    moves = [{"move_length": 0.2, "rapid_speed": 0.4, "dwell": 1.0, "payload": 30.0},
             {"move_length": 0.1, "acceleration_time": 0.05, "dwell": 0.0},
             {"move_length": -0.3, "rapid_speed": 0.5, "dwell": 0.5}]
    three = with_values(d, {"operation.moves": moves})
    ds = fd.evaluate(three)
    t1 = 0.2 / 0.4 + 0.4 / 4.0 + 1.0   # trapezoids: s/v + v/a, then the dwell
    t2 = 0.1 / 0.5 + 0.05 + 0.0        # a = v / t_a = 10 m/s^2
    t3 = 0.3 / 0.5 + 0.5 / 4.0 + 0.5
    assert ds.cycle_time_s.item() == pytest.approx(t1 + t2 + t3, rel=1e-12)
    r = 0.01 / (2 * math.pi)
    j1 = ds.motor_side_inertia_kg_m2.item()
    assert ds.peak_torque_nm.item() == pytest.approx((j1 + 80.0 * r * r) * 10.0 / r, rel=1e-12)
    with pytest.raises(DesignError, match="computation delay|share"):
        fd.evaluate_designs([d, three])


def test_a_torque_speed_curve_limits_the_peak_torque(lower_axis):
    """Where a motor gives a peak torque curve, the ratio is the largest |T| over the torque
    available at that speed: in a trapezoid the acceleration's torque at its top speed."""
    curve = [["0 rpm", "9.54 N*m"], ["2000 rpm", "9.54 N*m"], ["5000 rpm", "4 N*m"]]
    d = with_values(lower_axis, {**CYCLE, "operation.rapid_speed": 0.6,
                                 "motor.peak_torque_curve": curve})
    ds = fd.evaluate(d)
    rpm = 0.6 / 0.01 * 60  # 3600 rpm at the end of the acceleration
    available = 9.54 + (4 - 9.54) * (rpm - 2000) / 3000
    r = 0.01 / (2 * math.pi)
    t_acc = (ds.motor_side_inertia_kg_m2.item() + 80.0 * r * r) * 4.0 / r
    assert ds.peak_torque_ratio.item() == pytest.approx(t_acc / available, rel=1e-12)
    flat = fd.evaluate(with_values(d, {"motor.peak_torque_curve": None}))
    assert flat.peak_torque_ratio.item() == pytest.approx(t_acc / 9.54, rel=1e-12)
    beyond = fd.evaluate(with_values(d, {"motor.peak_torque_curve": curve[:2]}))
    assert math.isinf(beyond.peak_torque_ratio.item())  # 3600 rpm lies past the curve


def test_root_and_pitch_circle_diameters(lower_axis):
    """Critical speed and buckling on the root diameter d_1 (Eqs. 21-22); DN on the
    pitch-circle diameter."""
    d = with_values(lower_axis, {**CYCLE, "screw.root_diameter": 0.0212,
                                 "screw.pitch_circle_diameter": 0.0255,
                                 "screw.dn_limit": "70000 mm*rpm"})
    ds = fd.evaluate(d)
    v_c = 4.730**2 / (8 * math.pi) * 0.0212 * 0.01 / 0.7**2 * math.sqrt(206e9 / 7850)
    assert ds.critical_speed_m_s.item() == pytest.approx(v_c, rel=1e-12)
    p_b = 4 * math.pi**2 * 206e9 * math.pi * 0.0212**4 / 64 / 0.7**2
    assert ds.buckling_load_n.item() == pytest.approx(p_b, rel=1e-12)
    rpm = 0.5 / 0.01 * 60
    assert ds.screw_speed_ratio.item() == pytest.approx(
        max(0.5 / (0.8 * v_c), rpm * 25.5 / 70000), rel=1e-12)


def test_regeneration_against_the_drive(lower_axis):
    """regen_energy_ratio: the largest energy one move returns over what the drive absorbs
    per stop; braking_power_ratio: the mean regenerative power over the resistor's."""
    d = with_values(lower_axis, {**CYCLE, "amplifier.regen_energy": 2.0,
                                 "amplifier.braking_power": 5.0})
    ds = fd.evaluate(d)
    per_move = ds.regen_energy_j.item() / 2  # two mirrored moves
    assert ds.regen_energy_ratio.item() == pytest.approx(per_move / 2.0, rel=1e-12)
    assert ds.braking_power_ratio.item() == pytest.approx(ds.regen_power_w.item() / 5.0,
                                                          rel=1e-12)
    # eta = 1, no friction: the kinetic energy of the decelerating axis comes back
    r = 0.01 / (2 * math.pi)
    j_eq = ds.motor_side_inertia_kg_m2.item() + 80.0 * r * r
    assert per_move == pytest.approx(0.5 * j_eq * (0.5 / r) ** 2, rel=1e-12)


@pytest.mark.parametrize("key, value, word", [
    ("operation.payload", -1.0, "operation.payload"),
    ("operation.inclination", "200 deg", "operation.inclination"),
    ("transmission.ratio", 0.0, "transmission.ratio"),
    ("transmission.efficiency", 1.5, "transmission.efficiency"),
    ("screw.root_diameter", 0.03, "screw.root_diameter"),
    ("motor.peak_torque_curve", [["1000 rpm", "2 N*m"], ["500 rpm", "1 N*m"]],
     "motor.peak_torque_curve"),
])
def test_bad_sizing_input_names_its_key(lower_axis, key, value, word):
    with pytest.raises(DesignError, match=word.replace(".", r"\.")):
        with_values(lower_axis, {key: value})


def test_the_cli_says_which_key_is_bad(tmp_path):
    from tests.conftest import EXAMPLES

    text = (EXAMPLES / "xy_table_lower_axis.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[operation]", "[operation]\ninclination = \"200 deg\"", 1))
    r = subprocess.run([sys.executable, "-m", "feeddrive", "check", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert "operation.inclination" in r.stderr + r.stdout
    assert "Traceback" not in r.stderr


def test_a_design_with_moves_and_a_curve_is_written_back_as_it_is(tmp_path):
    """best.toml and the explorer's saved file are design_toml: the list of moves and the
    torque-speed curve survive the round trip."""
    from feeddrive.io.designfile import design_toml

    from conftest import EXAMPLES

    d = with_values(fd.load_design(EXAMPLES / "vertical_axis_belt.toml"), {
        "motor.peak_torque_curve": [["0 rpm", "4.46 N*m"], ["6000 rpm", "3 N*m"]]})
    path = tmp_path / "again.toml"
    path.write_text(design_toml(d))
    again = fd.load_design(path)
    assert again == d and len(again.operation.moves) == 2
    assert fd.evaluate(again).regen_energy_j.item() == fd.evaluate(d).regen_energy_j.item()


def test_the_phases_are_a_makers_sheet_by_hand(lower_axis):
    """The lower axis' cycle phase by phase, by hand: v = 20 m/min, a = 2 m/s^2, 400 mm,
    0.5 s dwells, 80 kg on rolling guides (mu 0.005). Accelerating v/a = 1/6 s with M a +
    mu M g of axial load, cruising (s - v^2/a)/v with mu M g, decelerating with -(M a - mu M
    g); the largest phase torque is the cycle's peak torque, and check --json lists them."""
    import json

    from _cli import run_cli

    cycle = fd.duty_cycle(lower_axis)
    v, a, s, m, g = 20 / 60, 2.0, 0.4, 80.0, 9.80665
    kinds = cycle.phase_kind.values.tolist()
    assert kinds == ["accelerate", "constant", "decelerate", "dwell"] * 2
    assert cycle.phase_move.values.tolist() == [1] * 4 + [2] * 4
    dur = cycle.phase_duration_s.values
    assert dur[:4] == pytest.approx([v / a, (s - v * v / a) / v, v / a, 0.5], rel=1e-12)
    assert cycle.phase_start_s.values[4] == pytest.approx(2 * v / a + (s - v * v / a) / v
                                                           + 0.5, rel=1e-12)
    f = cycle.phase_axial_load_n.values
    assert f[:3] == pytest.approx([m * a + 0.005 * m * g, 0.005 * m * g,
                                   -(m * a - 0.005 * m * g)], rel=1e-12)
    assert cycle.phase_speed_m_s.values[[1, 5]] == pytest.approx([v, -v], rel=1e-12)
    peak = fd.evaluate(lower_axis).peak_torque_nm.item()
    assert np.abs(cycle.phase_motor_torque_nm.values).max() == pytest.approx(peak, rel=1e-12)
    # a phase of constant torque: its RMS is that torque
    assert cycle.phase_rms_torque_nm.values[1] == pytest.approx(
        abs(cycle.phase_motor_torque_nm.values[1]), rel=1e-12)
    done = run_cli("check", fd.example_path("xy_table_lower_axis"), "--json")
    rows = json.loads(done.stdout)["phases"]
    assert [r["phase"] for r in rows] == kinds
    assert rows[0]["axial_load_n"] == pytest.approx(f[0], rel=1e-12)
