"""The plant against python-control: Eq. 7 coefficients, the ZOH of Eq. 9, the frequency
response, and the ill-conditioned fallback."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

import feeddrive as fd
import feeddrive.model.plant as plant_mod
from feeddrive.design import make_batch, with_values
from feeddrive.model.plant import (
    C_MOTOR,
    C_TABLE,
    C_VELOCITY,
    build_plant,
    direct_response,
    plant_response,
)

from conftest import random_design


def _mech(design):
    b = make_batch(design)
    mech, plant = build_plant(b.values, b.reference_diameter)
    return mech.two_mass, plant


@pytest.mark.parametrize("seed", range(6))
def test_eq7_equals_the_state_space_transfer_function(lower_axis, seed):
    rng = np.random.default_rng(seed)
    design = random_design(lower_axis, rng)
    two, _ = _mech(design)
    a, b = two.state_space()
    tf = ct.ss2tf(ct.ss(a, b[:, None], C_VELOCITY[None], 0.0))
    num, den = np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)
    num, den = num / den[0], den / den[0]
    a1, a2, a3, b1 = two.eq7_coefficients()
    # v_t/V_s = b1 (1 + (c/K) s) / (s^3 + a1 s^2 + a2 s + a3); the position state adds s = 0
    assert den[1:4] == pytest.approx([a1, a2, a3], rel=1e-9)
    assert abs(den[4]) < 1e-9 * a3
    c, k = two.structural_damping, two.equivalent_stiffness
    # the position state is unobservable from v_t: numerator and denominator share s = 0
    assert abs(num[-1]) < 1e-9 * b1
    assert num[-3:-1] == pytest.approx([b1 * c / k, b1], rel=1e-8, abs=1e-12 * b1)


def test_json_plant_coefficients_are_the_c0_form(lower_axis):
    design = with_values(lower_axis, {"structure.damping": 500.0})
    ds = fd.evaluate(design)
    two, _ = _mech(design)
    a1, a2, a3, b1 = two.eq7_coefficients(damper=False)
    assert ds.plant_a1.item() == pytest.approx(a1) and ds.plant_b1.item() == pytest.approx(b1)
    # undamped mode: the imaginary part of the continuous poles when B = B_t = c = 0
    undamped = two.with_values(motor_damping=0.0, table_damping=0.0, structural_damping=0.0)
    a, _ = undamped.state_space()
    assert np.abs(np.linalg.eigvals(a).imag).max() == pytest.approx(
        ds.natural_frequency_rad_s.item(), rel=1e-9)


@pytest.mark.parametrize("seed", range(8))
def test_zoh_matches_control_sample_system(lower_axis, seed):
    rng = np.random.default_rng(100 + seed)
    design = random_design(lower_axis, rng)
    two, plant = _mech(design)
    a, b = two.state_space()
    t = design.controller.sampling_period
    sd = ct.sample_system(ct.ss(a, b[:, None], np.vstack([C_TABLE, C_MOTOR]), 0), t, "zoh")
    assert np.abs(plant.ad - sd.A).max() < 1e-9 * np.abs(sd.A).max()
    assert plant.bd == pytest.approx(sd.B[:, 0], rel=1e-9, abs=1e-12 * np.abs(sd.B).max())

    theta = np.concatenate([np.geomspace(1e-6, np.pi, 300)])
    p_t, p_m = plant_response(plant.broadcast_to((1,)), theta[None])
    z = np.exp(1j * theta)
    x = np.linalg.solve(z[:, None, None] * np.eye(4) - sd.A,
                        np.broadcast_to(sd.B, (theta.size, 4, 1)))[..., 0]
    assert np.abs(p_t[0] / (x @ C_TABLE) - 1).max() < 1e-8
    assert np.abs(p_m[0] / (x @ C_MOTOR) - 1).max() < 1e-8


def test_ill_conditioned_designs_fall_back_to_expm(lower_axis, monkeypatch):
    design = random_design(lower_axis, np.random.default_rng(7))
    _, modal = _mech(design)
    monkeypatch.setattr(plant_mod, "_ILL_CONDITIONED", 0.0)
    _, fallback = _mech(design)
    assert modal.modal.all() and not fallback.modal.any()
    assert np.abs(fallback.ad - modal.ad).max() < 1e-9 * np.abs(modal.ad).max()
    theta = np.geomspace(1e-5, np.pi, 50)[None]
    p_modal = plant_response(modal.broadcast_to((1,)), theta)
    p_fallback = plant_response(fallback.broadcast_to((1,)), theta)
    for a, b in zip(p_modal, p_fallback, strict=True):
        assert np.abs(a / b - 1).max() < 1e-7
    # and the same fallback evaluates a batch where only some designs need it
    pt, _ = direct_response(modal.ad, modal.bd, theta[0])
    assert np.abs(pt / p_modal[0][0] - 1).max() < 1e-7


def test_discretisation_in_threaded_chunks_is_the_same_plant(lower_axis, monkeypatch):
    """A large batch is discretised in chunks on threads; every field equals the one-pass
    result, across chunk boundaries, for a 2-D batch shape, and with an ill-conditioned
    design (the expm fallback) inside a chunk."""
    monkeypatch.setattr(plant_mod, "CHUNK", 7)
    rng = np.random.default_rng(3)
    vary = {"screw.diameter": rng.uniform(0.016, 0.04, (5, 9)),
            "table.mass": rng.uniform(20.0, 400.0, (5, 9))}
    b = make_batch(lower_axis, vary=vary)
    _, one = build_plant(b.values, b.reference_diameter)
    _, threaded = build_plant(b.values, b.reference_diameter, threads=2)
    assert threaded.shape == one.shape == (5, 9)
    for k in one.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(threaded, k), getattr(one, k), err_msg=k)
    monkeypatch.setattr(plant_mod, "_ILL_CONDITIONED", 0.0)
    _, fallback = build_plant(b.values, b.reference_diameter, threads=2)
    assert not fallback.modal.any()
    assert np.abs(fallback.ad - one.ad).max() < 1e-9 * np.abs(one.ad).max()
