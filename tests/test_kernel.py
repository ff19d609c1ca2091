"""The compiled grid search (feeddrive.analysis._kernel) against the numpy stages it
replaces: random designs of every configuration, the hard designs of the certified search, a
sweep's grid, the bundled examples; designs without a modal form; numba absent."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from test_certify import HARD, KEYS, _reference

import feeddrive as fd
from feeddrive.analysis import _kernel, certify, evaluation
from feeddrive.analysis.evaluation import evaluate_designs
from feeddrive.analysis.metric_table import METRICS
from feeddrive.model import plant as plant_mod

from conftest import EXAMPLES, kernels_compiled, random_design
from reference import Reference

pytestmark = pytest.mark.skipif(not _kernel.AVAILABLE, reason="numba is not installed")


@pytest.fixture(scope="module", autouse=True)
def _compiled():
    """The kernels from numba's cache, once the session's background compilation is done."""
    kernels_compiled()


def assert_agree(got, ref, rtol=1e-9, skip=()):
    """Every metric (but those in ``skip``) within ``rtol`` relative, or within 1e-12 of the
    metric's largest magnitude in the batch (the contour error ratio 1 - |G_c| is a difference
    of numbers near 1); NaN and inf where the reference has them."""
    for name in (m for m in METRICS if m not in skip):
        a = np.asarray(got[name].values, dtype=float)
        e = np.asarray(ref[name].values, dtype=float)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(e), err_msg=name)
        np.testing.assert_array_equal(np.isinf(a), np.isinf(e), err_msg=name)
        finite = np.isfinite(e)
        scale = np.abs(e[finite]).max(initial=0.0)
        np.testing.assert_allclose(a[finite], e[finite], rtol=rtol, atol=1e-12 * scale,
                                   err_msg=name)


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_random_designs_of_every_configuration_agree(lower_axis, delay):
    rng = np.random.default_rng(40 + delay)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": delay})
               for _ in range(150)]
    compiled = evaluate_designs(designs, engine="numba")
    reference = evaluate_designs(designs, engine="numpy")
    assert 30 < int(reference.stable.sum()) < 150  # stable and unstable designs both
    assert_agree(compiled, reference)


def test_the_hard_designs_agree(lower_axis):
    """The designs on which the grid search misses a crossing: the kernel runs the same
    grid search, so it finds (and misses) the same."""
    designs = [fd.design.with_values(lower_axis, dict(zip(KEYS, values, strict=True)))
               for values, _ in HARD]
    assert_agree(evaluate_designs(designs, engine="numba"),
                 evaluate_designs(designs, engine="numpy"))


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_the_certified_search_agrees_with_numpy_s(lower_axis, delay):
    """The compiled certified search bounds every interval from the loop's factors alone,
    numpy's also from the closed loop's poles and residues: two different proofs, one
    answer."""
    rng = np.random.default_rng(70 + delay)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": delay})
               for _ in range(150)]
    compiled = evaluate_designs(designs, engine="numba", search="certified")
    reference = evaluate_designs(designs, engine="numpy", search="certified")
    assert 30 < int(reference.stable.sum()) < 150
    assert_agree(compiled, reference)


@pytest.mark.parametrize("delay", [0, 2])
def test_the_compiled_bounds_hold_against_dense_samples(lower_axis, delay):
    """The compiled search's bounds of one interval (L, G_sat, N_o, D_o, N_c and 1 + L, from
    the factors and the ends' records) against the numpy responses on 2001 points of random
    intervals: sup |X|, and |X'| and |X''| by first and second differences (which cannot
    exceed them), to rounding."""
    from feeddrive.model.controller import loop_pieces, responses_of

    rng = np.random.default_rng(90 + delay)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": delay})
               for _ in range(60)]
    batch = fd.design.batch.designs_batch(designs)
    _, plant = plant_mod.build_plant(batch.values, batch.reference_diameter)
    plant = plant.broadcast_to((len(designs),))
    ctrl = fd.model.controller.controller_from_values(batch.values).broadcast_to((len(designs),))
    radius = np.broadcast_to(batch.values["operation.circle_radius"], (len(designs),))
    table = _kernel._table(plant, ctrl, radius, radius)
    a = rng.uniform(1e-3, 3.0, len(designs))
    b = np.minimum(a * rng.uniform(1.001, 1.3, len(designs)), np.pi)
    theta = a[:, None] + (b - a)[:, None] * np.linspace(0.0, 1.0, 2001)
    step = (b - a)[:, None] / 2000
    pieces = loop_pieces(plant, ctrl, theta)
    r = responses_of(pieces, ("L", "Gsat", "Go_den", "forward"))
    sampled = {0: r["L"], 1: r["Gsat"], 2: r["forward"] * pieces.p_pos, 3: r["Go_den"],
               4: r["forward"] * pieces.p_t, 5: 1.0 + r["L"]}
    _kernel._drivers()
    out = np.empty((_kernel._layout.N_B, 1))
    for i in range(len(designs)):
        p = tuple(float(v) for v in table[i])
        rec, mod = np.empty((_kernel._layout.N_R, 2)), np.empty((_kernel._layout.N_M, 2))
        for j, x in enumerate((a[i], b[i])):
            _kernel.bounds.record_at(p, delay, x, rec, mod, j)
        _kernel.bounds.bounds(p, float(delay), _kernel.bounds.constants(p), a[i], b[i], rec, mod,
                               0, 1, out, 0)
        for k, h in sampled.items():
            size = np.abs(h[i]).max()
            seen = (size, np.abs(np.diff(h[i])).max() / step[i, 0],
                    np.abs(np.diff(h[i], 2)).max() / step[i, 0] ** 2)
            for order in range(3):
                slack = 1e-12 * size / step[i, 0] ** order  # rounding in the differences
                assert seen[order] <= out[3 * k + order, 0] * (1 + 1e-9) + slack, (i, k, order)


@pytest.mark.parametrize(("values", "name"), HARD, ids=[h[1] for h in HARD])
def test_the_compiled_certified_search_finds_what_the_grid_misses(lower_axis, values, name):
    design = fd.design.with_values(lower_axis, dict(zip(KEYS, values, strict=True)))
    got = evaluate_designs([design], engine="numba", search="certified")[name].item()
    grid = evaluate_designs([design], engine="numba", search="grid")[name].item()
    expected = _reference(design, name)
    assert got == pytest.approx(expected, rel=1e-8)
    if name not in ("loop_reduction_margin_db", "peak_command_gain_v_per_m"):  # found since
        assert grid != pytest.approx(expected, rel=1e-3)


def test_a_finer_certified_tolerance_changes_no_compiled_metric(lower_axis, monkeypatch):
    rng = np.random.default_rng(6)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": 1})
               for _ in range(100)]
    coarse = evaluate_designs(designs, engine="numba", search="certified")
    monkeypatch.setattr(certify, "RTOL", 1e-14)
    assert_agree(evaluate_designs(designs, engine="numba", search="certified"), coarse)


def test_a_minimum_beside_two_clusters_that_meet(lower_axis):
    """Two clusters of this design's grid meet: two points 4e-15 apart, with min |1 + L|
    between the second and the next. Refined only out to the nearest points, the search
    missed it (0.72271 read for 0.72260); out to the distinct neighbours, both engines find
    the dense reference's value."""
    design = fd.design.with_values(lower_axis, {"controller.kp": 45.33333333333333,
                                                "controller.kv": 107.72173450159421,
                                                "controller.kf": 1.0})
    ref = Reference(design)
    expected = ref.extremum(lambda th: np.abs(1 + ref.responses(th)["L"]))
    for engine in ("numba", "numpy"):
        got = evaluate_designs([design], engine=engine).modulus_margin.item()
        assert got == pytest.approx(expected, rel=1e-9), engine


def test_a_sweep_grid_agrees(lower_axis):
    """Inputs not drawn by our generator: a sweep's outer product over the gains, which
    discretises one plant for every point, through ``fd.sweep``."""
    grid = {"controller.kp": np.linspace(20, 400, 12), "controller.kv": np.geomspace(5, 500, 12),
            "controller.kf": [0.0, 1.0]}
    compiled = fd.sweep(lower_axis, grid, engine="numba")
    reference = fd.sweep(lower_axis, grid, engine="numpy")
    assert compiled.gain_margin_db.dims == ("controller.kp", "controller.kv", "controller.kf")
    assert_agree(compiled, reference)


@pytest.mark.parametrize("workers", [2, 1])
def test_a_grid_over_kp_computes_the_g_o_poles_once(lower_axis, monkeypatch, workers):
    """The G_o loop holds no K_p, so a grid over K_p computes its poles (the grid search's
    frequency grid is made of them; the certified search needs none) on the shape of the
    other keys (here 3 x 4 of 3 x 5 x 4 designs) and hands them to the kernel: the metrics
    are the ones the kernel computes design by design, bit for bit, and the poles are
    LAPACK's of controller.closed_loop_matrix's G_o loop."""
    from feeddrive.design.batch import make_batch
    from feeddrive.model.controller import closed_loop_matrix, controller_from_values

    grid = {"screw.lead": [0.005, 0.01, 0.02], "controller.kp": np.linspace(20, 400, 5),
            "controller.kv": np.geomspace(5, 500, 4)}
    batch = make_batch(lower_axis, grid=grid)
    calls = []
    monkeypatch.setattr(_kernel, "go_poles", _counted(_kernel.go_poles, calls))
    shared = evaluation.evaluate_batch(batch, search="grid", engine="numba", workers=workers)
    assert calls == [12]  # 3 leads x 4 K_v, for 60 designs
    evaluation.evaluate_batch(batch, engine="numba", workers=workers)  # certified: no G_o poles
    assert calls == [12]
    monkeypatch.setattr(evaluation, "_shared_go_poles", lambda *args: None)
    each = evaluation.evaluate_batch(batch, search="grid", engine="numba", workers=workers)
    for key in shared:
        np.testing.assert_array_equal(shared[key], each[key], err_msg=key)

    _, plant = plant_mod.build_plant(batch.values, batch.reference_diameter)
    ctrl = controller_from_values(batch.values).broadcast_to(batch.shape)
    index = np.unravel_index(np.arange(batch.size), batch.shape)
    plant, ctrl = plant.broadcast_to(batch.shape).take(index), ctrl.take(index)
    got = _kernel.go_poles(plant, ctrl, parallel=workers > 1)
    for m, poles in zip(closed_loop_matrix(plant, ctrl, paper_open_loop=True), got,
                        strict=True):
        assert _matched_error(poles, np.linalg.eigvals(m)) < 1e-12


@pytest.mark.parametrize("workers", [2, 1])
def test_a_grid_over_the_circle_runs_the_loop_once(lower_axis, monkeypatch, workers):
    """Only the circle's predictions depend on the feed and the radius: a grid over them (and
    K_p, K_v) runs the kernel once per loop (12 of 96 designs) and the circle design by
    design. Every metric is the design-by-design kernel's bit for bit, and numpy's to 1e-9;
    without a modal form of the plant the circle is numpy's."""
    from feeddrive.design.batch import make_batch

    grid = {"controller.kp": np.linspace(20, 400, 4), "controller.kv": np.geomspace(5, 500, 3),
            "operation.feed": np.linspace(0.01, 8.0, 4), "operation.circle_radius": [1e-3, 0.1]}
    batch = make_batch(lower_axis, grid=grid)
    calls = []
    monkeypatch.setattr(_kernel, "closed_loop_polynomial",
                        _counted(_kernel.closed_loop_polynomial, calls))
    shared = evaluation.evaluate_batch(batch, engine="numba", workers=workers)
    assert calls == [12]
    theta = (batch.values["operation.feed"] / batch.values["operation.circle_radius"]
             * lower_axis.controller.sampling_period)
    past = np.broadcast_to(theta > np.pi, batch.shape) & shared["stable"]
    assert past.any() and (~past & shared["stable"]).any()
    assert np.isnan(shared["contour_error_ratio"][past]).all()  # past the Nyquist frequency
    assert np.isfinite(shared["contour_error_ratio"][~past & shared["stable"]]).all()
    with monkeypatch.context() as m:
        m.setattr(evaluation, "_shared_over_the_circle", lambda *args: None)
        each = evaluation.evaluate_batch(batch, engine="numba", workers=workers)
    assert calls == [12, 96]
    for key in shared:
        np.testing.assert_array_equal(shared[key], each[key], err_msg=key)
    numpy = fd.sweep(lower_axis, grid, engine="numpy")
    assert_agree(fd.sweep(lower_axis, grid, engine="numba"), numpy)
    monkeypatch.setattr(plant_mod, "_ILL_CONDITIONED", 0.0)  # no design has a modal form
    fallback = fd.sweep(lower_axis, grid, engine="numba")
    assert_agree(fallback, numpy, rtol=1e-7, skip=("certified",))
    # without a modal form nothing bounds the plant: no stable design is certified
    assert fallback.stable.any() and not (fallback.certified & fallback.stable).any()


def test_a_streamed_sweep_runs_the_kernel_in_its_worker_processes(lower_axis, tmp_path):
    """Blocks of 2048 designs go to the kernel in forked worker processes, one core each,
    after this process has run the kernel over both (GNU OpenMP is not fork-safe: the
    workers run a serial compilation of their own)."""
    from feeddrive.sweeps import run_sweep

    fd.evaluate(lower_axis, {"controller.kp": np.linspace(30, 300, 64)}, engine="numba")
    grid = {"controller.kp": np.linspace(20, 400, 16), "controller.kv": np.geomspace(5, 500, 16),
            "controller.kf": np.linspace(0, 1, 16)}
    run_sweep(lower_axis, grid, tmp_path / "s.zarr", chunk=evaluation.AUTO_COMPILED)
    assert_agree(fd.open_sweep(tmp_path / "s.zarr"), fd.sweep(lower_axis, grid, engine="numpy"))


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_the_bundled_examples_agree(path):
    design = fd.load_design(path)
    assert_agree(fd.evaluate(design, engine="numba"), fd.evaluate(design, engine="numpy"))


def test_designs_without_a_modal_form_are_left_to_numpy(lower_axis, monkeypatch):
    rng = np.random.default_rng(8)
    designs = [random_design(lower_axis, rng, **{"controller.computation_delay": 1})
               for _ in range(20)]
    modal = evaluate_designs(designs, engine="numba", search="grid")
    monkeypatch.setattr(plant_mod, "_ILL_CONDITIONED", 0.0)  # no design has a modal form
    fallback = evaluate_designs(designs, engine="numba", search="grid")
    assert_agree(fallback, evaluate_designs(designs, engine="numpy", search="grid"), rtol=0.0)
    assert_agree(fallback, modal, rtol=1e-7)  # the plant's response from (A_d, B_d) instead
    # the certified search cannot bound a plant without a modal form: it says so
    certified = evaluate_designs(designs, engine="numba")
    assert certified.stable.any() and not (certified.certified & certified.stable).any()
    assert_agree(certified, evaluate_designs(designs, engine="numpy"), rtol=0.0)


def test_auto_picks_the_kernel_for_large_batches(lower_axis, monkeypatch):
    calls = []
    monkeypatch.setattr(_kernel, "closed_loop_compiled",
                        _counted(_kernel.closed_loop_compiled, calls))
    monkeypatch.setattr(_kernel, "closed_loop_polynomial",
                        _counted(_kernel.closed_loop_polynomial, calls))
    monkeypatch.setattr(evaluation, "AUTO_COMPILED", 50)
    monkeypatch.setattr(evaluation, "AUTO_COMPILED_CERTIFIED", 20)
    vary = {"controller.kp": np.linspace(30, 300, 49)}
    fd.evaluate(lower_axis, vary, search="grid")
    assert calls == []
    fd.evaluate(lower_axis, {"controller.kp": np.linspace(30, 300, 50)}, search="grid")
    assert calls == [50]
    fd.evaluate(lower_axis, {"controller.kp": np.linspace(30, 300, 19)})  # certified
    assert calls == [50]
    fd.evaluate(lower_axis, {"controller.kp": np.linspace(30, 300, 20)})
    assert calls == [50, 20]  # the certified search's smaller threshold


def _counted(fn, calls):
    def counted(plant, *args, **kwargs):
        calls.append(plant.shape[0])
        return fn(plant, *args, **kwargs)
    return counted


def test_without_numba_the_numpy_stages_run(lower_axis, monkeypatch):
    monkeypatch.setattr(_kernel, "AVAILABLE", False)
    monkeypatch.setattr(evaluation, "AUTO_COMPILED", 1)
    monkeypatch.setattr(evaluation, "AUTO_COMPILED_CERTIFIED", 1)
    assert_agree(fd.evaluate(lower_axis), fd.evaluate(lower_axis, engine="numpy"), rtol=0.0)
    with pytest.raises(fd.DesignError, match="engine"):
        fd.evaluate(lower_axis, engine="numba")


def _matched_error(got, expected):
    """The largest distance between two multisets of eigenvalues, paired optimally, relative
    to the largest modulus."""
    cost = np.abs(got[:, None] - expected[None, :])
    rows, cols = linear_sum_assignment(cost)
    return cost[rows, cols].max() / np.abs(expected).max()


def test_the_compiled_eigenvalues_against_lapack(lower_axis):
    """The kernel's balancing, Hessenberg reduction and QR iteration against numpy's LAPACK:
    random, graded and triangular matrices, and the closed-loop matrices of random designs;
    its LAPACK fallback is LAPACK's answer exactly."""
    from feeddrive.design.batch import designs_batch
    from feeddrive.model.controller import closed_loop_matrix, controller_from_values
    from feeddrive.model.plant import build_plant

    _kernel._drivers()
    rng = np.random.default_rng(3)
    rng_designs = np.random.default_rng(4)
    designs = [random_design(lower_axis, rng_designs, **{"controller.computation_delay": 1})
               for _ in range(200)]
    batch = designs_batch(designs)
    _, plant = build_plant(batch.values, batch.reference_diameter)
    ctrl = controller_from_values(batch.values)
    matrices = [*rng.normal(size=(300, 6, 6)), *(rng.normal(size=(200, 8, 8)) *
                                                 np.logspace(-6, 6, 8)),
                *np.triu(rng.normal(size=(50, 6, 6))), *closed_loop_matrix(plant, ctrl),
                *closed_loop_matrix(plant, ctrl, paper_open_loop=True)]
    for m in matrices:
        expected = np.linalg.eigvals(m)
        assert _matched_error(_kernel.eigen.eigvals(m), expected) < 1e-12
        np.testing.assert_array_equal(_kernel.eigen.lapack_eigvals(m), expected)


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_the_kernel_s_loop_matrices_are_numpy_s(lower_axis, delay):
    """The loop matrices the kernel builds per design (closed loop and the paper's G_o) against
    controller.closed_loop_matrix, on random designs of every feedback configuration and
    integrator form: entry by entry to rounding (the kernel forms K_v g K_i p in another
    order)."""
    from feeddrive.design.batch import designs_batch
    from feeddrive.model.controller import closed_loop_matrix, controller_from_values
    from feeddrive.model.plant import build_plant

    _kernel._drivers()
    rng = np.random.default_rng(20 + delay)
    n = 60
    batch = designs_batch([random_design(lower_axis, rng,
                                         **{"controller.computation_delay": delay})
                           for _ in range(n)])
    _, plant = build_plant(batch.values, batch.reference_diameter)
    plant = plant.broadcast_to((n,))
    ctrl = controller_from_values(batch.values).broadcast_to((n,))
    zoh, q = _kernel._zoh_rows(plant, ctrl), _kernel._table(plant, ctrl, np.ones(n), np.ones(n))
    for paper in (False, True):
        want = closed_loop_matrix(plant, ctrl, paper_open_loop=paper)
        loop = _kernel.closed_loop
        got = np.array([loop.loop_matrix(zoh[i], loop.params(q[i]), delay, paper)
                        for i in range(n)])
        assert got.shape == want.shape == (n, 6 + delay, 6 + delay)
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)


@pytest.mark.parametrize(("delay", "integrator"), [(0, "lag"), (1, "pi"), (2, "lag")])
def test_the_g_o_loop_s_eigenvalues_deflated_at_one(lower_axis, delay, integrator):
    """The G_o loop's matrix has z = 1 as an eigenvalue, with the eigenvector x_t = 1, q = 1 -
    K_f (a physical identity: the table standing still, the position loop open); the kernel
    takes it out by a rotation and solves the rest. Its eigenvalues against LAPACK's of the
    whole matrix, on random designs of every feedback configuration, to 1e-12."""
    from feeddrive.design.batch import designs_batch
    from feeddrive.model.controller import closed_loop_matrix, controller_from_values
    from feeddrive.model.plant import build_plant

    _kernel._drivers()
    rng = np.random.default_rng(40 + delay)
    n = 100
    batch = designs_batch([random_design(lower_axis, rng,
                                         **{"controller.computation_delay": delay,
                                            "controller.integrator": integrator})
                           for _ in range(n)])
    _, plant = build_plant(batch.values, batch.reference_diameter)
    ctrl = controller_from_values(batch.values).broadcast_to((n,))
    go = closed_loop_matrix(plant.broadcast_to((n,)), ctrl, paper_open_loop=True)
    iq = 4 + delay
    vector = np.zeros((n, 6 + delay))
    vector[:, 0], vector[:, iq] = 1.0, 1.0 - ctrl.kf
    np.testing.assert_allclose(np.einsum("nij,nj->ni", go, vector), vector, rtol=0,
                               atol=1e-13 * np.abs(go).max())
    for i in range(n):
        got = _kernel.closed_loop.go_eigvals(go[i].copy(), iq, 1.0 - ctrl.kf[i])
        assert got[0] == 1.0
        assert _matched_error(got, np.linalg.eigvals(go[i])) < 1e-12


def test_an_unknown_engine_is_refused(lower_axis):
    with pytest.raises(fd.DesignError, match="engine"):
        fd.evaluate(lower_axis, engine="fortran")


def _python(function):
    """The Python function behind a kernel function, compiled or not."""
    return getattr(function, "py_func", function)


def test_the_polynomial_sine_and_the_clusters_against_libm():
    """The grid's branch-free sine (a Taylor polynomial on [0, pi/2]) and z - 1 from it
    within a few ulp of libm's; the clusters from powers of one exponential within 1e-14 of
    grid._cluster's sinh."""
    import math

    from feeddrive.analysis import frequency_grid as grid

    xs = np.concatenate([np.geomspace(1e-9, np.pi / 2, 4000),
                         np.pi / 2 - np.geomspace(1e-12, 1.0, 1000)])
    for x in xs:
        s = _python(_kernel.responses.sin_quadrant)(float(x))
        assert abs(s - math.sin(x)) <= 4 * np.spacing(math.sin(x)), x
    for th in np.geomspace(grid.THETA_MIN, np.pi, 500):
        xr, xi = _python(_kernel.responses.zm1)(float(th))
        z = np.expm1(1j * th)
        assert abs(xr - z.real) <= 1e-15 * abs(z) and abs(xi - z.imag) <= 1e-15 * abs(z), th
    u = grid._CLUSTER_U
    for center, half_width in [(0.3, 1e-3), (1e-4, 1e-4), (2.0, 1e-9), (1.0, 5.0), (3.1, 1e-16)]:
        got = np.empty(u.size)
        _python(_kernel.grid_search.cluster)(got, 0, center, half_width, u, grid.THETA_MIN)
        want = np.clip(grid._cluster(np.array([center]), np.array([half_width]))[0],
                       grid.THETA_MIN, np.pi)
        np.testing.assert_allclose(got, want, rtol=1e-14)


def _kernel_inputs(base, seed: int, n: int):
    """n random designs (delay 1) as the kernel reads them: their table rows and their
    compiled closed-loop and G_o poles, with the plant and controller (for numpy's grid and
    responses)."""
    from feeddrive.design.batch import designs_batch
    from feeddrive.model.controller import closed_loop_matrix, controller_from_values
    from feeddrive.model.plant import build_plant

    rng = np.random.default_rng(seed)
    batch = designs_batch([random_design(base, rng, **{"controller.computation_delay": 1})
                           for _ in range(n)])
    _, plant = build_plant(batch.values, batch.reference_diameter)
    plant = plant.broadcast_to((n,))
    ctrl = controller_from_values(batch.values).broadcast_to((n,))
    _kernel._drivers()
    cl = np.array([_kernel.eigen.eigvals(m) for m in closed_loop_matrix(plant, ctrl)])
    go = np.array([_kernel.eigen.eigvals(m) for m in closed_loop_matrix(plant, ctrl,
                                                                   paper_open_loop=True)])
    return _kernel._table(plant, ctrl, np.ones(n), np.ones(n)), cl, go, plant, ctrl


def _compiled_grid(q, cl, go):
    """The kernel's frequency grid of one design (its table row q and poles)."""
    from feeddrive.analysis import frequency_grid as grid

    search = _kernel.grid_search
    return search.grid(_kernel.closed_loop.params(q), cl, go, _kernel._fixed_grid(), grid._CLUSTER_U,
                        grid._N_CL_CLUSTERS, grid._N_GO_CLUSTERS, grid.THETA_MIN)


def test_the_compiled_grid_is_numpy_s_frequency_grid(lower_axis):
    """The kernel's per-design grid (clusters sorted among themselves, then merged with the
    fixed part) against grid.frequency_grid, sorting every part at once, on the same poles:
    every point within rounding of the clusters' sinh (:func:`_cluster`), and sorted."""
    from feeddrive.analysis import frequency_grid as grid

    q, cl, go, plant, _ = _kernel_inputs(lower_axis, 7, 200)
    want = grid.frequency_grid(plant, cl, go)
    for i in range(q.shape[0]):
        got = _compiled_grid(q[i], cl[i], go[i])
        assert np.all(np.diff(got) >= 0), i
        np.testing.assert_allclose(got, want[i], rtol=0, atol=1e-12, err_msg=str(i))


def test_roots_do_not_depend_on_the_size_of_the_bracket_ends_values(lower_axis):
    """The certified search hands the root finder brackets whose end values are of another
    function with the same signs (|N_o|^2 - |D_o|^2 for |G_o|^2 - 1): scaled by random positive
    factors up to e^±4, the ends lead to the same roots, each inside its grid bracket: to
    1e-12 relative, as where a function is flat to rounding around its root (near the
    Nyquist frequency) any point of that flat stretch is a root to the last digit. The
    response the root finder hands back (from its last point) is numpy's L or G_o at the
    root, to 1e-12."""
    from feeddrive.model.controller import loop_responses

    q, cl, go, plant, ctrl = _kernel_inputs(lower_axis, 11, 40)
    rng = np.random.default_rng(12)
    checked = 0
    for i in range(q.shape[0]):
        if not np.abs(cl[i]).max() < 1.0:
            continue
        p = _kernel.closed_loop.params(q[i])
        th = _compiled_grid(q[i], cl[i], go[i])
        y = np.empty((_kernel._layout.N_Y, th.size))
        _kernel.responses.grid_responses(p, 1, th, y)
        kinds, br = np.empty(4 * th.size + 1, np.int64), np.empty((4 * th.size + 1, 4))
        nb = _kernel.grid_search.crossing_brackets(y, th, kinds, br)
        roots, scaled = np.empty(nb), np.empty(nb)
        stale = br[:nb].copy()
        stale[:, 2:] *= np.exp(rng.uniform(-4, 4, (nb, 2)))
        at_root, at_scaled = np.empty(nb, complex), np.empty(nb, complex)
        _kernel.grid_search.refined_roots(kinds, br[:nb].copy(), nb, p, 1, roots, at_root)
        _kernel.grid_search.refined_roots(kinds, stale, nb, p, 1, scaled, at_scaled)
        np.testing.assert_allclose(scaled, roots, rtol=1e-12, atol=0)
        assert np.all((roots >= br[:nb, 0]) & (roots <= br[:nb, 1]))
        want = loop_responses(plant.take(np.array([i])), ctrl.take(np.array([i])),
                              roots[None], which=("L", "Go"))
        of_l = kinds[:nb] <= _kernel._layout.IMAG_L
        want = np.where(of_l, want["L"][0], want["Go"][0])
        np.testing.assert_allclose(at_root, want, rtol=1e-12, atol=0)
        checked += nb
    assert checked > 100


def test_a_grid_without_local_minima_reports_nan():
    """Where no grid value is a finite local minimum, the refined minimum is NaN (nothing
    was computed), not the grid's +inf."""
    v = np.full(20, np.nan)
    assert np.isnan(_python(_kernel.grid_search.minimum)(5, v, np.linspace(0.1, 1.0, 20), None, 0, 1e-13))


def _term_sizes(plant, theta):
    """The moduli of the partial-fraction terms summed into P_t and P_m (their rounding
    scale: near the Nyquist frequency the sum is 1e-15 of its terms)."""
    zm1 = np.expm1(1j * theta)
    terms = 1.0 / np.abs(zm1[..., None] + plant.gap[..., None, :])
    t_size = (np.abs(plant.bx)[..., None] + (terms * np.abs(plant.rho)[..., None, :]).sum(-1))
    t_size = t_size / np.abs(zm1)
    return t_size, t_size + (terms * np.abs(plant.sigma)[..., None, :]).sum(-1)


def test_the_compiled_plant_against_numpy(lower_axis, monkeypatch):
    """The compiled ZOH discretisation against the numpy one on 400 random designs (every
    plant parameter varied, T_s too): the ZOH matrices to 1e-10 of their size, the poles, the
    conditioning flag, the anti-resonance, and the frequency response from the modal form to
    1e-10 of the terms it sums (near the Nyquist frequency |P| is 1e-15 of them, and the two
    modal forms round differently). Ill-conditioned designs get expm's answer, as in numpy."""
    from feeddrive.design.batch import designs_batch
    from feeddrive.model.mechanics import derive

    rng = np.random.default_rng(11)
    batch = designs_batch([random_design(lower_axis, rng, **{"controller.computation_delay": 0})
                           for _ in range(400)])
    mech = derive(batch.values, batch.reference_diameter)
    t = batch.values["controller.sampling_period"]
    ref = plant_mod.discretize(mech.two_mass, t)
    for parallel in (True, False):
        got = plant_mod.discretize(mech.two_mass, t,
                                   stage=partial(_kernel.discretize_flat, parallel=parallel))
        for k in ("ad", "bd"):
            a, e = getattr(got, k), getattr(ref, k)
            assert np.abs(a - e).max() <= 1e-10 * np.abs(e).max(), k
        np.testing.assert_array_equal(got.modal, ref.modal)
        np.testing.assert_allclose(np.sort_complex(got.poles_s), np.sort_complex(ref.poles_s),
                                   rtol=1e-12, atol=1e-12 * np.abs(ref.poles_s).max())
        np.testing.assert_allclose(got.antiresonance, ref.antiresonance, rtol=1e-14)
        theta = np.broadcast_to(np.geomspace(1e-5, np.pi, 300), got.shape + (300,))
        for a, e, size in zip(plant_mod.plant_response(got, theta),
                              plant_mod.plant_response(ref, theta), _term_sizes(ref, theta),
                              strict=True):
            assert (np.abs(a - e) <= 1e-10 * size).all()
    monkeypatch.setattr(plant_mod, "_ILL_CONDITIONED", 0.0)
    fallback = plant_mod.discretize(mech.two_mass, t, stage=_kernel.discretize_flat)
    expected = plant_mod.discretize(mech.two_mass, t)
    assert not fallback.modal.any()
    np.testing.assert_array_equal(fallback.ad, expected.ad)
    np.testing.assert_array_equal(fallback.bd, expected.bd)


def test_the_kernel_package_s_leaves_import_nothing_of_it():
    """The layouts are a leaf of the package, and the shared registering decorator
    (feeddrive._compiled) imports nothing of either kernel; every other module is a stage."""
    import ast
    from pathlib import Path

    import feeddrive

    folder = Path(_kernel.__file__).parent
    tree = ast.parse((folder / "_layout.py").read_text())
    relative = [node.module for node in ast.walk(tree)
                if isinstance(node, ast.ImportFrom) and node.level == 1]
    assert relative == []
    tree = ast.parse((Path(feeddrive.__file__).parent / "_compiled.py").read_text())
    imported = [node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    assert all("_kernel" not in (m or "") for m in imported), imported


def test_build_rebinds_every_registered_function_in_every_module():
    """After the first compiled call, a kernel function named in any of the kernel's modules
    is numba's (so compiled code calls compiled code), and none is left plain."""
    import types

    from feeddrive import _compiled

    _kernel._drivers()
    plain = {f for f in _compiled.REGISTRY if f.__module__.startswith("feeddrive.analysis")}
    assert len(plain) > 100
    for module in (*_kernel._MODULES, _kernel):
        for name, value in vars(module).items():
            assert not (isinstance(value, types.FunctionType) and value in plain), (
                module.__name__, name)
    assert _kernel.grid_search._prange is not range and _kernel.eigen._dgeev is not None
    assert _python(_kernel.grid_search.refined_roots) in plain


def test_a_changed_kernel_source_clears_its_cache(tmp_path, monkeypatch):
    """numba keys a cached function by its own file alone: a digest of every file the kernel
    is made of decides whether the cached compilations still hold."""
    from feeddrive import _compiled

    folder = tmp_path / "cache"
    folder.mkdir()
    mine = folder / "grid_search.all_designs-10.py311.nbi"
    other = folder / "somebody_else._f-3.py311.nbi"
    for f in (mine, other):
        f.write_text("x")

    class _Dispatcher:
        class _cache:
            _cache_path = str(folder)

    _compiled._fresh_cache([_Dispatcher()], "analysis")
    assert not mine.exists() and other.exists()
    assert (folder / "feeddrive-analysis.sha256").read_text() == _compiled.digest("analysis")
    mine.write_text("x")
    _compiled._fresh_cache([_Dispatcher()], "analysis")  # the same sources: kept
    assert mine.exists()
    monkeypatch.setattr(_compiled, "digest", lambda group: "another")
    _compiled._fresh_cache([_Dispatcher()], "analysis")
    assert not mine.exists()
