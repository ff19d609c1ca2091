"""docs/sizing-example.md, the worked vertical axis behind a belt: its table is what feeddrive
computes, and the hand calculations of its text agree with feeddrive."""

from __future__ import annotations

import math
import re

import pytest

import feeddrive as fd

from conftest import EXAMPLES

DOC = EXAMPLES.parents[2] / "docs" / "sizing-example.md"
G = 9.80665


@pytest.fixture(scope="module")
def example():
    d = fd.load_design(EXAMPLES / "vertical_axis_belt.toml")
    return d, fd.evaluate(d)


def test_the_documented_table_is_what_feeddrive_computes(example):
    _, ds = example
    rows = re.findall(r"^\| `(\w+)` \| ([-+0-9.e]+) \| ", DOC.read_text(), flags=re.M)
    assert len(rows) >= 25
    for key, value in rows:
        assert ds[key].item() == pytest.approx(float(value), rel=5e-6), key


def test_the_worked_example_by_hand(example):
    d, ds = example
    verdict = fd.check(d)
    assert bool(verdict.all_passed) and verdict.sizes["requirement"] >= 14  # check passes
    r, i, eta, back, eta_t = 0.01 / (2 * math.pi), 2.0, 0.9, 0.8, 0.95
    j_screw = math.pi * 7850 * 0.6 * 0.025**4 / 32
    j_rotor, j_motor_pulley, j_screw_pulley = 0.486e-4, 2.5e-5, 1e-4
    load = (j_screw + j_screw_pulley + 40 * r * r) / i**2 + j_motor_pulley
    assert ds.load_inertia_kgm2.item() == pytest.approx(load, rel=1e-12)
    assert ds.motor_side_inertia_kg_m2.item() == pytest.approx(
        j_rotor + j_motor_pulley + (j_screw + j_screw_pulley) / i**2, rel=1e-12)
    a, v = 0.4 / 0.1, 0.4
    assert ds.cycle_time_s.item() == pytest.approx(2 * (0.2 + 0.22 / v + 0.2) + 1.5, rel=1e-12)
    f = 50 * (a + G) + 20
    assert ds.max_axial_load_n.item() == pytest.approx(f, rel=1e-12)
    alpha = a / r
    screw = f * r / eta + (j_screw + j_screw_pulley) * alpha
    peak = screw / (i * eta_t) + (j_rotor + j_motor_pulley) * i * alpha
    assert ds.peak_torque_nm.item() == pytest.approx(peak, rel=1e-12)
    hold = 50 * G * r * back * eta_t / i  # with the part: the heaviest payload of the cycle
    assert ds.holding_torque_nm.item() == pytest.approx(hold, rel=1e-12)
    assert ds.brake_safety.item() == pytest.approx(1.27 / hold, rel=1e-12)
    assert ds.friction_torque_nm.item() == pytest.approx((20 + 40 * G) * r / eta / (i * eta_t),
                                                         rel=1e-12)
    f_m = ds.mean_axial_load_n.item()
    life = (22100 / (1.2 * f_m)) ** 3 * 1e6
    assert ds.life_rev.item() == pytest.approx(life, rel=1e-12)
    assert ds.life_h.item() == pytest.approx(life / (60 * 60 * 60 / 3.4), rel=1e-12)
    k_nut = 0.8 * 560e6 * (f_m / (0.28 * 22100)) ** (1 / 3)
    k_l = 1 / (4 * 0.6 / (math.pi * 206e9 * 0.025**2) + 1 / k_nut + 1 / (2 * 500e6))
    assert ds.axial_stiffness_n_per_m.item() == pytest.approx(k_l, rel=1e-12)
    assert ds.motor_speed_ratio.item() == pytest.approx(0.8, rel=1e-12)
    assert ds.screw_speed_ratio.item() == pytest.approx(2400 * 25 / 70000, rel=1e-12)
    assert 0.5 * 40 * G * 0.3 < ds.regen_energy_j.item() < 40 * G * 0.3


def test_the_closed_loop_paragraph_is_what_feeddrive_computes(example):
    """The "On the closed loop" paragraph's peak and RMS torques, on the profile and on the
    closed loop, are feeddrive's to the digits printed."""
    from feeddrive.design import with_values

    d, ds = example
    closed = fd.evaluate(with_values(d, {"operation.sizing_source": "closed_loop"}))
    text = DOC.read_text().split("## On the closed loop", 1)[1].split("## ", 1)[0]
    (p0, p1), (r0, r1) = (tuple(float(x) for x in m) for m in re.findall(
        r"from ([0-9.]+) to\s+([0-9.]+) N·m", text))
    assert ds.peak_torque_nm.item() == pytest.approx(p0, abs=5e-4)
    assert closed.peak_torque_nm.item() == pytest.approx(p1, abs=5e-4)
    assert ds.rms_torque_nm.item() == pytest.approx(r0, abs=5e-5)
    assert closed.rms_torque_nm.item() == pytest.approx(r1, abs=5e-5)

