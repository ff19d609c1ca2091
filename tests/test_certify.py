"""The certified search (docs/model.md, "The guarantee"): its derivative bounds hold
against dense samples; its engine finds close root pairs and minima of closed-form functions;
on random designs it agrees with the grid search or, where they differ, with the independent
dense reference of tests/reference.py; a finer tolerance changes no metric."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.analysis import certify
from feeddrive.analysis.certify import certified_minimum, isolate_roots
from feeddrive.analysis.evaluation import evaluate_designs
from feeddrive.analysis.interval_bounds import loop_bounds, modal_forms
from feeddrive.design.batch import designs_batch
from feeddrive.model.controller import controller_from_values, loop_responses
from feeddrive.model.plant import build_plant
from feeddrive.optimization import run_optimization

from conftest import EXAMPLES, random_design
from reference import Reference, dense_minimum

LOWER = EXAMPLES / "xy_table_lower_axis.toml"
CHECKED = ["loop_gain_margin_db", "loop_phase_margin_deg", "loop_reduction_margin_db",
           "gain_margin_db", "phase_margin_deg", "modulus_margin", "peak_command_gain_v_per_m",
           "bandwidth_rad_s", "loop_gain_crossover_rad_s", "loop_phase_crossover_rad_s"]


def _relative(x, y):
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(x - y) / np.maximum(np.abs(y), 1e-300)
    return np.where((x == y) | (np.isnan(x) & np.isnan(y)), 0.0, rel)


def _loop(designs):
    batch = designs_batch(designs)
    _, plant = build_plant(batch.values, batch.reference_diameter)
    n = len(designs)
    return plant.broadcast_to((n,)), controller_from_values(batch.values).broadcast_to((n,))


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_the_bounds_hold_against_dense_samples(lower_axis, delay):
    """sup |H|, |H'|, |H''| sampled on 4001 points of random intervals never exceed the
    bounds, for L, G_sat, G_c and G_o, with and without the modal forms."""
    rng = np.random.default_rng(delay)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": delay})
               for _ in range(80)]
    plant, ctrl = _loop(designs)
    a = rng.uniform(1e-3, 3.0, len(designs))
    b = np.minimum(a * rng.uniform(1.001, 1.3, len(designs)), np.pi)
    theta = a[:, None] + (b - a)[:, None] * np.linspace(0.0, 1.0, 4001)
    step = (b - a)[:, None] / 4000
    r = loop_responses(plant, ctrl, theta)
    for forms in (None, modal_forms(plant, ctrl)):
        bounds = loop_bounds(plant, ctrl, a, b, forms)
        for name in ("L", "Gsat", "Gc", "Go"):
            h = r[name]
            sampled = (np.abs(h).max(1), (np.abs(np.diff(h, axis=1)) / step).max(1),
                       (np.abs(np.diff(h, 2, axis=1)) / step**2).max(1))
            for order, (seen, bound) in enumerate(zip(sampled, bounds[name], strict=True)):
                assert np.all(seen <= bound * (1 + 1e-9)), (name, order, forms is None)


@pytest.mark.parametrize("delay", [0, 2])
def test_the_reference_driven_realisations_are_the_loop_s_responses(lower_axis, delay):
    """G_sat, G_c and G_o of the realisations whose poles and residues bound them (the
    reference as input, r(k-1) a state) equal loop_responses at sampled frequencies."""
    from feeddrive.model.controller import closed_loop_matrix
    from feeddrive.model.plant import C_MOTOR, C_TABLE

    rng = np.random.default_rng(10 + delay)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": delay})
               for _ in range(40)]
    plant, ctrl = _loop(designs)
    theta = np.array([0.01, 0.3, 1.0, 2.5])
    r = loop_responses(plant, ctrl, np.broadcast_to(theta, (len(designs), theta.size)))
    z = np.exp(1j * theta)
    c_pos = np.where(ctrl.position_from_motor[:, None], C_MOTOR, C_TABLE)
    for paper in (False, True):
        a, b, c_u, d_u = closed_loop_matrix(plant, ctrl, paper_open_loop=paper, reference=True)
        eye = np.eye(a.shape[-1])
        x = np.linalg.solve(z[None, :, None, None] * eye - a[:, None],
                            np.broadcast_to(b[:, None, :, None], a.shape[:1] + (4,) + b.shape[1:]
                                            + (1,)))[..., 0]
        got = ({"Go": (x[..., :4] * c_pos[:, None]).sum(-1)} if paper else
               {"Gsat": (x * c_u[:, None]).sum(-1) + d_u[:, None], "Gc": x[..., 0]})
        for name, h in got.items():
            np.testing.assert_allclose(h, r[name], rtol=1e-7, err_msg=name)


def test_close_root_pairs_of_a_closed_form_are_all_found():
    """f = sin(w x) - s with s just below 1: pairs of roots 2 arccos(s)/w apart, none of them
    at a sign change of a coarse grid. Each comes out in its own bracket."""
    w, s = 7.0, 1.0 - 1e-10
    grid = np.linspace(0.05, 6.0, 9)
    f = lambda d, x: np.sin(w * x) - s  # noqa: E731
    bounds = lambda d, a, b: (np.full(a.shape, w), np.full(a.shape, w * w))  # noqa: E731
    d = np.zeros(grid.size - 1, dtype=int)
    br = isolate_roots(f, bounds, d, grid[:-1], grid[1:], f(d, grid[:-1]), f(d, grid[1:]))
    peaks = (np.pi / 2 + 2 * np.pi * np.arange(7)) / w
    peaks = peaks[(peaks > grid[0]) & (peaks < grid[-1])]
    half = np.arccos(s) / w
    truth = np.sort(np.r_[peaks - half, peaks + half])
    assert br.lo.size == truth.size and br.unresolved == 0
    for root, lo, hi in zip(truth, np.sort(br.lo), np.sort(br.hi), strict=True):
        assert lo <= root <= hi


def test_a_narrow_minimum_of_a_closed_form_is_found():
    """v = 1 - exp(-((x - x0)/w)^2) / 2 has its minimum 1/2 between two grid points."""
    x0, w = 1.2345, 1e-3
    grid = np.linspace(0.1, 3.0, 40)[None, :]
    v = lambda d, x: 1 - 0.5 * np.exp(-((x - x0) / w) ** 2)  # noqa: E731
    # |v'| <= 0.5 sqrt(2/e)/w and |v''| <= 1/w^2 everywhere
    bounds = lambda d, a, b: (np.full(a.shape, 0.43 / w), np.full(a.shape, 1.0 / w**2))  # noqa: E731
    best, at, unresolved = certified_minimum(v, bounds, grid, v(0, grid))
    assert unresolved.size == 0
    assert v(0, grid).min() > 0.99  # the grid alone does not see it
    assert best[0] == pytest.approx(0.5, rel=1e-11) and at[0] == pytest.approx(x0, abs=1e-5)


#: designs on which the grid search misses, found by benchmarks/bench_certify.py (seed 11):
#: (screw diameter, lead, K_p, K_v, K_f, table mass, table damping) -> the metric it misses
HARD = [
    ((0.048776142622387914, 0.015007235435880107, 180.30451986153474, 11.043503359831421,
      0.6706509821990358, 100.95461044450506, 1930.7440958929392), "loop_gain_margin_db"),
    ((0.02485379657863346, 0.026365352009892692, 179.93334233699122, 40.35353901037231,
      0.6719096143750162, 295.39636334762287, 1005.8383959857197), "loop_reduction_margin_db"),
    ((0.02577642543695112, 0.028833392440383094, 220.64211700645168, 5.205278385638568,
      0.26695591745625435, 80.45003973976559, 1583.9850091889346), "gain_margin_db"),
    ((0.02622994456032612, 0.010207760903839885, 294.23034457690693, 242.55433218548563,
      0.7335750097954787, 37.69508202252442, 22.3835991180298), "bandwidth_rad_s"),
    ((0.04327782299331426, 0.009195525693542293, 91.23141527415588, 11.489310705062861,
      0.5721375813511084, 115.60085597885075, 11.211169023106192), "peak_command_gain_v_per_m"),
]
KEYS = ("screw.diameter", "screw.lead", "controller.kp", "controller.kv", "controller.kf",
        "table.mass", "table.damping")


def _reference(design, name, ref=None):
    ref = Reference(design) if ref is None else ref
    if name == "bandwidth_rad_s":
        return ref.bandwidth()
    if name == "modulus_margin":
        return ref.extremum(lambda th: np.abs(1 + ref.responses(th)["L"]))
    if name == "peak_command_gain_v_per_m":
        return -ref.extremum(lambda th: -np.abs(ref.responses(th)["Gsat"]))
    which = "Go" if name in ("gain_margin_db", "phase_margin_deg") else "L"
    key = {"loop_gain_margin_db": "gm", "gain_margin_db": "gm", "loop_phase_margin_deg": "pm",
           "phase_margin_deg": "pm", "loop_reduction_margin_db": "red",
           "loop_gain_crossover_rad_s": "wg", "loop_phase_crossover_rad_s": "wp"}[name]
    return ref.margins(which)[key]


@pytest.mark.parametrize(("values", "name"), HARD, ids=[h[1] for h in HARD])
def test_the_hard_designs_against_the_dense_reference(lower_axis, values, name):
    """Where the grid search misses (a gain margin of 56 dB read for 2.6 dB, a reduction
    margin of inf for 8.7 dB, a -3 dB dip), the certified search gives the dense reference's
    value."""
    design = fd.design.with_values(lower_axis, dict(zip(KEYS, values, strict=True)))
    ds = fd.evaluate(design, search="certified")
    assert _relative(ds[name].item(), _reference(design, name)) < 1e-8


def test_random_designs_agree_with_the_grid_or_with_the_reference(lower_axis):
    rng = np.random.default_rng(23)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": 1})
               for _ in range(300)]
    grid = evaluate_designs(designs, search="grid")
    cert = evaluate_designs(designs)  # the default search is the certified one
    assert int(cert.stable.sum()) > 120
    for name in CHECKED:
        differ = np.nonzero(_relative(grid[name].values, cert[name].values) > 1e-9)[0]
        for i in differ[:3]:
            assert _relative(cert[name].values[i], _reference(designs[i], name)) < 1e-8


def test_designs_an_optimiser_found_agree_with_the_dense_reference(lower_axis):
    """Designs not of our own random making: NSGA-II's, where the requirements are active (a
    short run in the configuration the grid search missed most in: lag, table position, motor
    velocity, one sample of delay). Three designs along its front, by the default search,
    against the dense reference (benchmarks/bench_optimized_designs.py does this on six
    configurations' fronts)."""
    base = fd.design.with_values(lower_axis, {
        "controller.integrator": "lag", "controller.position_feedback": "table",
        "controller.velocity_feedback": "motor", "controller.computation_delay": 1})
    vary = {"screw.model": ["16x5", "20x5", "25x10", "32x10"],
            "motor.model": ["SGMSH-10A", "SGM7G-09A"], "controller.kp": (20, 600, "log"),
            "controller.kv": (10, 900, "log"), "controller.kf": (0, 1)}
    front = run_optimization(base, vary, ["bandwidth_rad_s:max", "loop_gain_margin_db:max",
                                          "modulus_margin:max"],
                             pop=40, evaluations=400, seed=5).front
    n = front.sizes["design"]
    assert n >= 3
    # the front sits on the requirements: its smallest loop phase margin is near the 40 deg
    assert front.loop_phase_margin_deg.min() < 45
    order = np.argsort(front.bandwidth_rad_s.values)
    for i in order[[0, n // 2, n - 1]]:
        one = fd.design.with_values(base, {k: front[k].values[i].item() for k in vary})
        ds, ref = fd.evaluate(one), Reference(one)
        assert bool(ds.certified)
        for name in CHECKED:
            assert _relative(ds[name].item(), _reference(one, name, ref)) < 1e-9, name


#: a loop that all but touches -1 (modulus margin 3.5e-4): PI, motor feedback, two samples of
#: delay, a table damped by 1 N s/m and no structural damping, outside the random designs'
#: ranges. The dense reference's Brent read its minimum 8e-9 high until it searched the
#: bracket's offset (tests/reference.py, dense_minimum); a fine scan gives 3.4779131073e-4.
SHARP = {"controller.integrator": "pi", "controller.position_feedback": "motor",
         "controller.velocity_feedback": "motor", "controller.computation_delay": 2,
         "table.damping": 1.0077975699611592, "motor.damping": 6.80226401698004e-08,
         "structure.damping": 0.0, "controller.kp": 11.4147057340424,
         "controller.kv": 14.564611817337232, "controller.sampling_period": 0.0002623868746839722,
         "table.mass": 77.33827092448091, "screw.lead": 0.02617584413994277}


def test_a_sharp_minimum_against_the_dense_reference_and_a_fine_scan(lower_axis):
    design = fd.design.with_values(lower_axis, SHARP)
    ds, ref = fd.evaluate(design), Reference(design)
    assert bool(ds.certified)
    for name in ("modulus_margin", "peak_command_gain_v_per_m"):
        assert _relative(ds[name].item(), _reference(design, name, ref)) < 1e-9, name
    # the minimum of |1 + L| by a scan of 200 001 points within 1e-6 rad of the reference's
    _, at = dense_minimum(lambda th: np.abs(1 + ref.responses(th)["L"]))
    scan = np.abs(1 + ref.responses(np.linspace(at - 1e-6, at + 1e-6, 200_001))["L"]).min()
    assert ds.modulus_margin.item() == pytest.approx(scan, rel=1e-9)
    assert ds.modulus_margin.item() < 4e-4


#: loops with a closed-loop pole some 1e-7 from the unit circle (tables damped by 1.6e-3 to
#: 5e-3 N s/m, no structural damping; benchmarks/bench_configurations.py --wide --seed 31).
#: Their resonances are too sharp for the dense reference's 152 000 frequencies (it read a
#: modulus margin of 0.167 where the first one's is 0.0518). The interval-bound kernel proves
#: the first, which the search on polynomial roots cannot; that search proves the other two,
#: which the kernel cannot.
LIGHT = json.loads((Path(__file__).parent / "data" / "lightly_damped.json").read_text())


def test_what_numpy_cannot_prove_the_kernel_may(lower_axis):
    """The default engine for one design is numpy; where its proof fails, the kernel's is
    tried (evaluation._prove_by_the_kernel): one certified answer in check and in a sweep."""
    design = fd.design.with_values(lower_axis, LIGHT[0])
    numpy = fd.evaluate(design, engine="numpy")
    assert not bool(numpy.certified)
    ds = fd.evaluate(design)
    assert bool(ds.certified)
    for name in CHECKED:  # numpy's numbers, unproved, are the same
        assert _relative(ds[name].item(), numpy[name].item()) < 1e-9, name
    # the modulus margin from the dense reference's own responses, scanned ever finer about
    # the resonance (a 2e6-point scan of (0, pi] put its dip at 0.50053507 rad)
    ref, at = Reference(design), 0.50053507
    for width in (2e-6, 2e-7, 1e-9):
        th = np.linspace(at - width, at + width, 200_001)
        v = np.abs(1 + ref.responses(th)["L"])
        at = th[np.argmin(v)]
    assert ds.modulus_margin.item() == pytest.approx(v.min(), rel=1e-9)


@pytest.mark.parametrize("values", LIGHT[1:], ids=["pi-delay-1", "pi-delay-2"])
def test_loops_too_sharp_for_the_interval_bounds_are_proved_on_polynomial_roots(lower_axis,
                                                                                 values):
    """The two loops the interval-bound kernel cannot prove: the default search (on
    polynomial roots) certifies them, at the modulus margin the dense reference's own
    responses give, scanned ever finer about their sharpest dip."""
    design = fd.design.with_values(lower_axis, values)
    ds = fd.evaluate(design, engine="numba")
    assert bool(ds.stable) and bool(ds.certified)
    ref = Reference(design)
    th = np.concatenate([np.geomspace(1e-6, 0.1, 400_000), np.linspace(0.1, np.pi, 1_600_000)])
    v = np.abs(1 + ref.responses(th)["L"])
    at, width = th[np.argmin(v)], 4 * np.max(np.diff(th))
    for _ in range(4):
        th = np.linspace(at - width, at + width, 200_001)
        v = np.abs(1 + ref.responses(th)["L"])
        at, width = th[np.argmin(v)], width / 200
    assert ds.modulus_margin.item() == pytest.approx(v.min(), rel=1e-9)


def test_a_finer_tolerance_changes_no_metric(lower_axis, monkeypatch):
    rng = np.random.default_rng(5)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": 0})
               for _ in range(60)]
    coarse = evaluate_designs(designs, search="certified")
    monkeypatch.setattr(certify, "RTOL", 1e-14)
    fine = evaluate_designs(designs, search="certified")
    for name in CHECKED:
        assert np.all(_relative(coarse[name].values, fine[name].values) <= 1e-9), name


def test_an_unknown_search_is_refused(lower_axis):
    with pytest.raises(fd.DesignError, match="search"):
        fd.evaluate(lower_axis, search="dense")


def test_check_with_the_certified_search_from_the_command_line():
    def run(*extra):
        r = run_cli("check", LOWER, "--json", *extra)
        assert r.returncode in (0, 1), r.stderr
        return {row["metric"]: row["value"] for row in json.loads(r.stdout)["requirements"]}

    grid, cert = run("--search", "grid"), run()  # the default search is the certified one
    assert grid.keys() == cert.keys()
    for k, v in grid.items():
        if isinstance(v, float):
            assert cert[k] == pytest.approx(v, rel=1e-9), k


#: the grid search's misses over every loop configuration (benchmarks/bench_configurations.py,
#: seed 29, 10^5 designs), with the dense reference's values (tests/data/record_grid_misses.py)
GRID_MISSES = json.loads((Path(__file__).parent / "data" / "grid_misses.json").read_text())


def _miss_design(lower_axis, miss):
    return fd.design.with_values(lower_axis, {**miss["configuration"], **miss["values"]})


@pytest.mark.parametrize("miss", GRID_MISSES, ids=[f"{m['metric']}-{i}" for i, m in
                                                   enumerate(GRID_MISSES)])
def test_the_grid_search_s_misses_are_right_by_default(lower_axis, miss):
    """Each design on which the grid search missed a crossing or an extremum (a loop gain
    margin of 45.8 dB read for 16.6, a reduction margin of inf for 10.9 dB, a bandwidth of 409
    rad/s for 163): the default search gives the dense reference's value, and certifies it."""
    design = _miss_design(lower_axis, miss)
    ds = fd.evaluate(design)
    assert bool(ds.certified)
    assert _relative(ds[miss["metric"]].item(), miss["reference"]) < 1e-9
    grid = fd.evaluate(design, search="grid")[miss["metric"]].item()
    assert grid == pytest.approx(miss["grid"], rel=1e-9)  # the miss is still there to catch
    assert _relative(grid, miss["reference"]) > 1e-6


def test_the_grid_search_s_misses_compiled(lower_axis):
    """The same designs through the compiled kernel, a batch per computation delay."""
    by_delay: dict[int, list] = {}
    for miss in GRID_MISSES:
        by_delay.setdefault(miss["configuration"]["controller.computation_delay"], []).append(miss)
    for misses in by_delay.values():
        ds = evaluate_designs([_miss_design(lower_axis, m) for m in misses], engine="numba")
        assert ds.certified.values.all()
        for i, miss in enumerate(misses):
            assert _relative(ds[miss["metric"]].values[i], miss["reference"]) < 1e-9, miss
