"""Sizing on the closed loop (operation.sizing_source = "closed_loop"): the loop's motion
against the simulator's, its torques against the simulator's motor torque, and the servo lag
against the makers' 1 - e^(-K_p t_a)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.design.batch import make_batch
from feeddrive.model.axis import axis_of, moves_of
from feeddrive.model.controller import controller_from_values
from feeddrive.model.cycle import move_segments
from feeddrive.model.mechanics import derive
from feeddrive.model.servo_lag import command_at, follow
from feeddrive.timedomain.simulate import simulate_axes

from conftest import EXAMPLES

VERTICAL = EXAMPLES / "vertical_axis_belt.toml"
#: what the simulator's plant and the sizing's load chain share: no viscous damping (the
#: plant's B_m, B_t), no guide friction or resistance, no efficiency losses, no drag, no
#: brake (the chain's alone), one payload (the plant's mass is operation.payload's)
SHARED = {"motor.damping": 0.0, "table.damping": 0.0, "screw.efficiency": 1.0,
          "screw.reverse_efficiency": 1.0, "transmission.efficiency": 1.0,
          "operation.guide_friction": 0.0, "operation.guide_resistance": 0.0,
          "operation.holding_brake": False, "operation.sizing_source": "closed_loop"}
ONE_PAYLOAD = {"operation.payload": "10 kg", "operation.moves": [
    {"move_length": "300 mm", "dwell": "0.5 s"}, {"move_length": "-300 mm", "dwell": "1 s"}]}


def _profile_and_loop(design):
    batch = make_batch(design)
    p = batch.values
    mech = derive(p, batch.reference_diameter)
    seg = move_segments(moves_of(p, mech.acceleration))
    t_s = design.controller.sampling_period
    t = np.arange(int(np.ceil(float(np.sum(seg.duration)) / t_s)) + 1) * t_s
    position, _ = command_at(seg, t)
    return p, mech, position


def _followed_and_simulated(design):
    """The closed loop's motor-side (position, velocity) over ``design``'s cycle, gravity on
    the table, and the simulator's run of the same commands, friction off (its numpy loop)."""
    p, mech, position = _profile_and_loop(design)
    force = -axis_of(p).gravity_force(p["operation.payload"])
    sim = simulate_axes([design], position[None, :], friction=False, engine="numpy")
    x_m, v_m = follow(mech.two_mass.broadcast_to((1,)),
                      controller_from_values(p).broadcast_to((1,)), position[None, :],
                      np.full((1, position.size), float(force)))
    return x_m, v_m, sim


def test_the_loop_moves_as_the_simulator_does():
    """The closed loop's motor-side position and velocity over the vertical belt axis's
    cycle (gravity on the table, a 2:1 belt) are the simulator's, friction off (its numpy
    loop: the same law, an independent time loop)."""
    x_m, v_m, sim = _followed_and_simulated(with_values(fd.load_design(VERTICAL), ONE_PAYLOAD))
    scale = float(np.max(np.abs(v_m)))
    assert scale > 0.1
    np.testing.assert_allclose(x_m, sim.motor_position_m.values, atol=1e-9 * 0.6)
    np.testing.assert_allclose(v_m, sim.motor_velocity_m_s.values, atol=1e-9 * scale)


@pytest.mark.parametrize("example", ["xy_table_lower_axis.toml", "vertical_axis_belt.toml"])
def test_closed_loop_torques_are_the_simulators_motor_torque(example):
    """Where the sizing's chain and the simulator's plant hold the same physics (SHARED),
    the closed-loop source's peak and RMS torque are the simulator's K_t i_a V_s over the
    cycle: to the two-mass resonance the chain's rigid motion leaves out (< 0.5 %)."""
    design = with_values(fd.load_design(EXAMPLES / example), SHARED)
    if example == "vertical_axis_belt.toml":
        design = with_values(design, ONE_PAYLOAD)
    _, _, position = _profile_and_loop(design)
    sim = simulate_axes([design], position[None, :], friction=False, engine="numpy")
    torque = sim.command_v.values[0] * float(sim.torque_per_volt_nm_per_v.values[0])
    ds = fd.evaluate(design)
    assert ds.peak_torque_nm.item() == pytest.approx(np.abs(torque).max(), rel=5e-3)
    assert ds.rms_torque_nm.item() == pytest.approx(np.sqrt(np.mean(torque[:-1] ** 2)),
                                                    rel=5e-3)
    profile = fd.evaluate(with_values(design, {"operation.sizing_source": "profile"}))
    assert ds.peak_torque_nm.item() != pytest.approx(profile.peak_torque_nm.item(), rel=1e-3)


@pytest.mark.parametrize(("kp", "ramp"), [(20.0, 0.05), (30.0, 0.05), (30.0, 0.1)])
def test_the_servo_lag_is_the_makers_one_minus_exp(lower_axis, kp, ramp):
    """A P position loop (K_f = 0) over a fast velocity loop lags a trapezoid so that the
    acceleration torque reaches (1 - e^(-K_p t_a)) of the profile's (FANUC's rule): the
    closed-loop source gives it to the velocity loop's and the sampling's few per cent."""
    speed = lower_axis.operation.rapid_speed
    design = with_values(lower_axis, {**SHARED, "controller.kp": kp, "controller.kf": 0.0,
                                      "operation.max_acceleration": speed / ramp})
    lagged = fd.evaluate(design).peak_torque_nm.item()
    ideal = fd.evaluate(with_values(design, {"operation.sizing_source": "profile"}))
    ratio = lagged / ideal.peak_torque_nm.item()
    assert ratio == pytest.approx(1 - math.exp(-kp * ramp), abs=0.03)


def test_a_batch_mixes_the_sources_and_phases_add_up(lower_axis):
    """A batch varying sizing_source gives each design what it gives alone; the closed-loop
    duty cycle's phases add up to its RMS torque (sum of rms^2 t over the cycle), to the
    samples that straddle a phase's boundary (each is counted in the phase it starts in)."""
    ds = fd.evaluate(lower_axis, vary={"operation.sizing_source": ["profile", "closed_loop"],
                                       "controller.kp": [60.0, 60.0]})
    for i, source in enumerate(["profile", "closed_loop"]):
        one = fd.evaluate(with_values(lower_axis, {"operation.sizing_source": source,
                                                   "controller.kp": 60.0}))
        for key in ("peak_torque_nm", "rms_torque_nm", "regen_energy_j", "mean_axial_load_n"):
            assert ds[key].values[i] == pytest.approx(one[key].item(), rel=1e-12), key
    design = with_values(lower_axis, {"operation.sizing_source": "closed_loop"})
    cycle = fd.duty_cycle(design)
    total = float(np.sum(cycle.phase_rms_torque_nm.values ** 2
                         * cycle.phase_duration_s.values))
    rms = fd.evaluate(design).rms_torque_nm.item()
    assert math.sqrt(total / float(cycle.phase_duration_s.sum())) == pytest.approx(rms,
                                                                                   rel=1e-3)


@pytest.mark.parametrize("drive", [
    {"drive.notch_frequency": 400.0, "drive.current_loop_bandwidth": 1000.0},
    {"drive.torque_filter": "0.1 ms", "drive.notch_frequency": 600.0,
     "drive.notch2_frequency": 900.0}], ids=["notch and current loop", "low-pass, two notches"])
def test_a_drive_is_followed_as_the_simulator_runs_it(drive):
    """With a [drive] the loop's motion is the simulator's (its numpy loop, the only one that
    holds a drive) to 1e-9, the current loop a plant state and the filters after the delay;
    its torques within 0.5 % of the simulator's where the physics are shared."""
    design = with_values(with_values(fd.load_design(VERTICAL), {**SHARED, **ONE_PAYLOAD}), drive)
    _, v_m, sim = _followed_and_simulated(design)
    scale = float(np.max(np.abs(v_m)))
    np.testing.assert_allclose(v_m, sim.motor_velocity_m_s.values, atol=1e-9 * scale)
    torque = sim.command_v.values[0] * float(sim.torque_per_volt_nm_per_v.values[0])
    ds = fd.evaluate(design)
    bare = fd.evaluate(with_values(fd.load_design(VERTICAL), {**SHARED, **ONE_PAYLOAD}))
    assert ds.rms_torque_nm.item() == pytest.approx(np.sqrt(np.mean(torque[:-1] ** 2)),
                                                    rel=5e-3)
    assert ds.peak_torque_nm.item() != bare.peak_torque_nm.item()  # the drive was followed


def test_a_large_batch_is_sized_in_chunks_to_the_same_numbers(lower_axis, monkeypatch):
    """A grid (K_p x the source, 3 x 2) sized with the closed loop's loads held a design at a
    time gives what it gives in one piece, and each design what it gives alone."""
    from feeddrive.model import sizing

    grid = {"controller.kp": [40.0, 70.0, 100.0],
            "operation.sizing_source": ["closed_loop", "profile"]}
    whole = fd.sweep(lower_axis, grid)
    monkeypatch.setattr(sizing, "FOLLOWED_POINTS", 1)  # one design a chunk
    chunked = fd.sweep(lower_axis, grid)
    for key in ("peak_torque_nm", "rms_torque_nm", "regen_energy_j", "life_h",
                "max_axial_load_n"):
        np.testing.assert_allclose(chunked[key].values, whole[key].values, rtol=1e-12,
                                   equal_nan=True)
    one = fd.evaluate(with_values(lower_axis, {"controller.kp": 70.0,
                                               "operation.sizing_source": "closed_loop"}))
    assert whole.peak_torque_nm.sel({"controller.kp": 70.0,
                                     "operation.sizing_source": "closed_loop"}).item() == \
        pytest.approx(one.peak_torque_nm.item(), rel=1e-12)
