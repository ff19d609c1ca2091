"""Mechanics (Eqs. 3-6, 19-27, 29) against closed forms and physical identities, and the
printed-equation fixes of MODEL.md shown by their units."""

from __future__ import annotations

import math

import numpy as np
import pint
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import feeddrive as fd
from feeddrive.model import mechanics as mech

u = pint.UnitRegistry()


def test_eq6_printed_form_is_dimensionally_wrong_and_the_fix_is_a_stiffness():
    r = u.Quantity(0.01 / (2 * math.pi), "m/rad")
    k_theta = u.Quantity(3000.0, "N*m/rad")
    k_l = u.Quantity(1e8, "N/m")
    with pytest.raises(pint.DimensionalityError):
        (r**2 / 0.9) * (1 / (1 / k_theta + 1 / k_l))  # as printed: rad/(N m) + m/N
    fixed = 1 / (r**2 / (0.9 * k_theta) + 1 / k_l)
    assert fixed.to("N/m").dimensionality == u.Quantity(1, "N/m").dimensionality


def test_eq6_is_the_series_spring_seen_at_the_table():
    # motor locked, force F on the table: the nut side gives F/K_l, the screw torque
    # (R/eta) F twists the torsional chain by (R/eta) F / K_theta, seen as R times that
    r, eta, k_theta, k_l, force = 0.0016, 0.9, 3000.0, 1e8, 123.0
    travel = force / k_l + r * (r / eta * force) / k_theta
    assert mech.equivalent_stiffness(r, eta, k_theta, k_l) == pytest.approx(force / travel)


def test_eq7_b1_fix_has_the_units_of_the_plant():
    j, m = u.Quantity(4e-4, "kg*m^2"), u.Quantity(80.0, "kg")
    r, kt = u.Quantity(0.0016, "m/rad"), u.Quantity(0.636, "N*m/V")
    k = u.Quantity(9e7, "N/m")
    want = u.Quantity(1, "m/(V*s^4)").dimensionality  # G_m = b1/s^3 in (m/s)/V
    assert (r * kt * k / (j * m)).dimensionality == want
    assert (r * kt * k * 0.9).dimensionality != want  # the printed b1


def test_eq22_buckling_has_pi_cubed():
    d, length, e = 0.025, 0.7, 206e9
    inertia = math.pi * d**4 / 64
    euler = 4 * math.pi**2 * e * inertia / length**2  # n = 4, fixed-fixed
    assert mech.buckling_load(d, length, e, 4.0) == pytest.approx(euler)
    assert mech.buckling_load(d, length, e, 4.0) == pytest.approx(
        math.pi**3 * e * d**4 / (16 * length**2))


def test_eq21_critical_speed_from_the_beam_frequency():
    d, lead, length, e, rho = 0.025, 0.01, 0.7, 206e9, 7850.0
    lam = 4.730
    area, inertia = math.pi * d**2 / 4, math.pi * d**4 / 64
    omega = lam**2 / length**2 * math.sqrt(e * inertia / (rho * area))
    assert mech.critical_speed(d, lead, length, e, rho, lam) == pytest.approx(
        lead / (2 * math.pi) * omega)
    assert lam**2 / (8 * math.pi) == pytest.approx(0.89, abs=0.005)  # the paper's constant


def test_eq27_rigid_table_settles_uniformly():
    # a very stiff table on the foundation k_e settles by F / (k_e B_tb)
    b, length, h, stroke, e_lg, i_lg, load = 0.3, 0.3, 0.04, 0.4, 206e9, 1e-8, 1000.0
    k_e = 48 * e_lg * i_lg / ((2 / 3 * b) * (2 * stroke) ** 3)  # Eq. 24 as printed
    delta = mech.table_deformation(b, length, h, 1e9 * 206e9, e_lg, i_lg, stroke, load)
    assert delta == pytest.approx(load / (k_e * b), rel=1e-6)


def test_eq3_coupling_from_geometry(lower_axis):
    data = lower_axis.model_dump(exclude_none=True)
    data["coupling"] = {"diameter": 0.03, "length": 0.05, "shear_modulus": 79.3e9,
                        "inertia": 2e-5}
    d2 = fd.design.parse_design(data)
    k_cp = math.pi * 79.3e9 * 0.03**4 / (32 * 0.05)
    k_bs = math.pi * 79.3e9 * 0.025**4 / (32 * 0.7)
    got = fd.evaluate(d2).torsional_stiffness_nm_per_rad.item()
    assert got == pytest.approx(1 / (1 / k_bs + 1 / k_cp))


def test_stiffness_scales_with_diameter(lower_axis):
    ds = fd.evaluate(lower_axis, vary={"screw.diameter": np.array([0.025, 0.05])})
    k_screw = math.pi * 206e9 * 0.05**2 / (4 * 0.7)
    expected = 1 / (1 / k_screw + 1 / (2 * 400e6) + 1 / (2 * 2 * 750e6))
    assert ds.axial_stiffness_n_per_m.values[1] == pytest.approx(expected)


springs = st.sampled_from(["screw.nut_stiffness", "screw.support_stiffness",
                           "coupling.torsional_stiffness", "screw.elastic_modulus",
                           "screw.shear_modulus"])


@settings(max_examples=25, deadline=None)
@given(key=springs, factor=st.floats(0.05, 0.95))
def test_equivalent_stiffness_falls_when_any_spring_softens(lower_axis, key, factor):
    base = lower_axis.get(key)
    ds = fd.evaluate(lower_axis, vary={key: np.array([base, base * factor])})
    k = ds.equivalent_stiffness_n_per_m.values
    assert k[1] < k[0]
