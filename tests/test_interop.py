"""python-control and MATLAB in and out: ``fd.to_control`` against ``fd.evaluate`` through a
dense search of its own, ``fd.margins`` against python-control's published discrete margin
values and against dense searches where python-control's own route goes wrong, and the export
files rebuilt by scipy.io / numpy / json."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest
import scipy.io
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.errors import DesignError

from conftest import EXAMPLES, random_design
from reference import dense_margins, dense_minimum

#: python-control's tests/margin_test.py, test_stability_margins_discrete: the continuous
#: loop, dt, and (gm, pm, sm, wpc, wgc, wms) with the tolerance it is published to
PUBLISHED = [
    ([2], [1, 3, 2, 0], 1e-2,
     [2.955761, 32.398492, 0.429535, 1.403725, 0.749367, 0.923898], 1e-5),
    ([2], [1, 3, 3, 1], 0.1, [3.4927, 65.4212, 0.5763, 1.6283, 0.76625, 1.2019], 1e-4),
    ([1.1 * 4 * np.pi**2], [1, 2 * 0.2 * 2 * np.pi, 4 * np.pi**2], 0.05,
     [2.3842, 18.161, 0.26953, 11.712, 8.7478, 9.1504], 1e-4),
    ([5e4], [1.0, 101.0, 10101.0, 10100.0, 10000.0], 1e-3,
     [18.8766, 26.3564, 0.406841, 9.76358, 2.32933, 2.55986], 1e-5),
]


def _as_python_control(m: dict) -> list[float]:
    return [10 ** (m["gain_margin_db"] / 20), m["phase_margin_deg"], m["modulus_margin"],
            m["phase_crossover_rad_s"], m["gain_crossover_rad_s"], m["modulus_margin_rad_s"]]


@pytest.mark.parametrize(("num", "den", "dt", "ref", "rtol"), PUBLISHED)
def test_margins_match_python_controls_published_discrete_values(num, den, dt, ref, rtol):
    loop = ct.tf(num, den).sample(dt)
    out = fd.margins(loop)
    np.testing.assert_allclose(_as_python_control(out), ref, rtol=rtol)
    assert out["stable"] is True
    # the same loop as matrices
    ss = ct.ss(loop)
    again = fd.margins((ss.A, ss.B, ss.C, ss.D, dt))
    np.testing.assert_allclose(_as_python_control(again), ref, rtol=rtol)


def _solve_response(system):
    """L(e^{j theta}) of a python-control system by a linear solve per frequency."""
    a, b, c, d = (np.asarray(m) for m in (system.A, system.B, system.C, system.D))

    def get(theta):
        z = np.exp(1j * np.atleast_1d(theta))
        m = z[:, None, None] * np.eye(a.shape[0]) - a
        x = np.linalg.solve(m, np.broadcast_to(b, m.shape[:-1] + (1,)))[..., 0]
        return x @ c[0] + d[0, 0]

    return get


def _close(mine: dict, dense: dict, rtol=1e-7):
    for a, b in (("phase_margin_deg", "pm"), ("gain_crossover_rad_s", "wg"),
                 ("gain_margin_db", "gm"), ("phase_crossover_rad_s", "wp"),
                 ("reduction_margin_db", "red")):
        if np.isinf(dense[b]):
            assert np.isinf(mine[a]), a
        else:
            np.testing.assert_allclose(mine[a], dense[b], rtol=rtol, err_msg=a)


def test_to_control_loop_has_the_designs_margins_by_a_dense_search(lower_axis):
    systems = fd.to_control(lower_axis)
    assert set(systems) == {"Gm", "P_table", "P_motor", "L", "Gc", "Go", "Gsat"}
    t = lower_axis.controller.sampling_period
    assert all(systems[k].dt == t for k in systems if k != "Gm") and systems["Gm"].dt == 0
    ds = fd.evaluate(lower_axis)
    dense = dense_margins(_solve_response(systems["L"]), t)
    np.testing.assert_allclose(dense["pm"], ds.loop_phase_margin_deg.item(), rtol=1e-7)
    np.testing.assert_allclose(dense["gm"], ds.loop_gain_margin_db.item(), rtol=1e-7)
    np.testing.assert_allclose(dense["wg"], ds.loop_gain_crossover_rad_s.item(), rtol=1e-7)
    go = dense_margins(_solve_response(systems["Go"]), t)
    np.testing.assert_allclose(go["pm"], ds.phase_margin_deg.item(), rtol=1e-7)
    # G_c at the circle's frequency gives E_r (Eq. 17); G_sat gives the command (Eq. 28a)
    z = np.exp(1j * lower_axis.operation.feed / lower_axis.operation.circle_radius * t)
    np.testing.assert_allclose(1 - abs(systems["Gc"](z)), ds.contour_error_ratio.item(),
                               rtol=1e-5)
    np.testing.assert_allclose(abs(systems["Gsat"](z)) * lower_axis.operation.circle_radius,
                               ds.max_command_v.item(), rtol=1e-9)
    # G_m against Eq. 7's coefficients
    s = 1j * 300.0
    a1, a2, a3, b1 = (ds[k].item() for k in ("plant_a1", "plant_a2", "plant_a3", "plant_b1"))
    np.testing.assert_allclose(systems["Gm"](s), b1 / (s**3 + a1 * s**2 + a2 * s + a3),
                               rtol=1e-9)


def test_margins_of_random_designs_loops_equal_their_evaluation(lower_axis):
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(25):
        d = random_design(lower_axis, rng)
        ds = fd.evaluate(d)
        if not bool(ds.stable):
            assert fd.margins(fd.to_control(d)["L"])["stable"] is False
            continue
        m = fd.margins(fd.to_control(d)["L"])
        assert m["stable"] is True
        for mine, theirs in (("phase_margin_deg", "loop_phase_margin_deg"),
                             ("gain_margin_db", "loop_gain_margin_db"),
                             ("reduction_margin_db", "loop_reduction_margin_db"),
                             ("modulus_margin", "modulus_margin")):
            want = ds[theirs].item()
            if np.isinf(want):
                assert np.isinf(m[mine]), (mine, m[mine])
            else:
                np.testing.assert_allclose(m[mine], want, rtol=1e-6, err_msg=mine)
        compared += 1
    assert compared >= 10


def test_fast_sampled_two_mass_loop_where_python_controls_route_is_wrong(lower_axis):
    """At T_s = 50 us python-control finds two crossings near 1.3-1.4 krad/s that the loop
    does not have (and a modulus margin of 0.01); the dense search and fd.margins agree."""
    d = with_values(lower_axis, {"controller.sampling_period": 5e-5})
    loop = fd.to_control(d)["L"]
    dense = dense_margins(_solve_response(loop), 5e-5)
    mine = fd.margins(loop)
    _close(mine, dense)
    with pytest.warns(UserWarning, match="Falling back to 'frd'"):  # its polynomial route
        theirs = ct.stability_margins(loop)
    assert abs(theirs[1] - dense["pm"]) > 1.0  # python-control's phase margin is off by > 1 deg
    mm, _ = dense_minimum(lambda th: np.abs(1 + _solve_response(loop)(th)))
    np.testing.assert_allclose(mine["modulus_margin"], mm, rtol=1e-9)


def test_resonant_and_conditionally_stable_loops_against_a_dense_search():
    s = ct.tf("s")
    resonant = 40 * 1e4 / (s * (s**2 + 2 * 0.01 * 100 * s + 1e4)) * (s / 30 + 1) / (s / 3000 + 1)
    conditional = 30 * (s + 1) ** 2 / (s**3 * (s / 20 + 1))  # stable only for a band of gains
    for loop, dt in ((resonant, 1e-3), (conditional, 2e-3)):
        discrete = ct.ss(ct.c2d(ct.ss(loop), dt, "zoh"))
        mine = fd.margins(discrete)
        dense = dense_margins(_solve_response(discrete), dt)
        _close(mine, dense, rtol=1e-8)
        poles = np.linalg.eigvals(ct.feedback(discrete, 1).A)
        assert mine["stable"] == bool(np.all(np.abs(poles) < 1))
    assert np.isfinite(mine["reduction_margin_db"]) and mine["reduction_margin_db"] > 0


@pytest.mark.parametrize(("system", "match"), [
    (ct.tf([1], [1, 1]), "needs a discrete sampling period"),
    (ct.tf([[[1]], [[1]]], [[[1, 1]], [[1, 2]]], 0.1), "SISO"),
    (([[0.5]], [[1]], [[1]]), "expected \\(A, B, C, D, dt\\)"),
    ("L", "python-control system"),
    (([[0.5]], [[1]], [[1]], [[-1]], 0.1), "not well posed"),
])
def test_margins_bad_input_names_the_problem(system, match):
    with pytest.raises(DesignError, match=match):
        fd.margins(system)


@pytest.mark.parametrize("fmt", ["mat", "npz", "json"])
def test_export_round_trip_rebuilds_the_systems(lower_axis, tmp_path, fmt):
    from feeddrive.interop import export_systems

    path = export_systems(lower_axis, tmp_path / f"systems.{fmt}")
    if fmt == "mat":
        raw = scipy.io.loadmat(path, squeeze_me=False)
        get = {n: {k: raw[n][k][0, 0] for k in "ABCD"} | {"Ts": float(raw[n]["Ts"][0, 0][0, 0])}
               for n in fd.interop.SYSTEMS}
    elif fmt == "npz":
        raw = np.load(path)
        get = {n: {k: raw[f"{n}_{k}"] for k in ("A", "B", "C", "D", "Ts")}
               for n in fd.interop.SYSTEMS}
    else:
        raw = json.loads(path.read_text())["systems"]
        get = {n: {k: np.array(raw[n][k]) for k in "ABCD"} | {"Ts": raw[n]["Ts"]}
               for n in fd.interop.SYSTEMS}
    systems = fd.to_control(lower_axis)
    theta = np.array([1e-3, 0.05, 0.7, 2.5])
    for name, original in systems.items():
        m = get[name]
        ts = float(m["Ts"])
        rebuilt = ct.ss(m["A"], m["B"], m["C"], m["D"], ts) if ts else ct.ss(m["A"], m["B"],
                                                                             m["C"], m["D"])
        x = np.exp(1j * theta) if ts else 1j * theta * 1e3
        np.testing.assert_allclose(rebuilt(x), original(x), rtol=1e-12, err_msg=name)


def test_cli_export(tmp_path):
    example = EXAMPLES / "xy_table_lower_axis.toml"
    done = run_cli("export", example, "--out", tmp_path / "sys.mat")
    assert done.returncode == 0, done.stderr
    assert set(fd.interop.SYSTEMS) <= set(scipy.io.loadmat(tmp_path / "sys.mat"))
    bad = run_cli("export", example, "--out", tmp_path / "sys.txt")
    assert bad.returncode == 2 and "expected one of mat, json, npz" in bad.stderr


def test_measured_values_replace_the_computed_mechanics(lower_axis):
    base = fd.evaluate(lower_axis)
    k = 0.5 * base.equivalent_stiffness_n_per_m.item()
    j1 = 2.0 * base.motor_side_inertia_kg_m2.item()
    d = with_values(lower_axis, {"measured.equivalent_stiffness": k,
                                 "measured.motor_side_inertia": j1})
    ds = fd.evaluate(d)
    assert ds.equivalent_stiffness_n_per_m.item() == k
    assert ds.motor_side_inertia_kg_m2.item() == j1
    m, r, eta = lower_axis.table.mass, lower_axis.screw.lead / (2 * np.pi), lower_axis.screw.efficiency
    np.testing.assert_allclose(ds.natural_frequency_rad_s.item(),
                               np.sqrt(k * (1 / m + r**2 / (eta * j1))), rtol=1e-12)
    # the chain's own stiffnesses stay computed
    assert ds.axial_stiffness_n_per_m.item() == base.axial_stiffness_n_per_m.item()
    # a measured mode sets K_eq; Hz is a cycle per second
    mode = with_values(lower_axis, {"measured.natural_frequency": "180 Hz"})
    np.testing.assert_allclose(fd.evaluate(mode).natural_frequency_rad_s.item(),
                               2 * np.pi * 180, rtol=1e-12)
    with pytest.raises(DesignError, match="not both") as info:
        with_values(lower_axis, {"measured.equivalent_stiffness": k,
                                 "measured.natural_frequency": 1000.0})
    assert info.value.where == "measured.natural_frequency"
    # and in a batch: NaN where a design does not give the measured value
    batch = fd.evaluate(lower_axis, vary={"measured.equivalent_stiffness": [k, 2 * k]})
    np.testing.assert_allclose(batch.equivalent_stiffness_n_per_m.values, [k, 2 * k])
