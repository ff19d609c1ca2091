"""The certified search by default, and the per-design ``certified`` flag: in the Dataset, the
JSON and the sweep store; ``check`` and the optimiser's constraints fail a searched metric
that is not certified; a compiling kernel says so on stderr."""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive import _compiling
from feeddrive.analysis import certify
from feeddrive.analysis.evaluation import evaluate_designs
from feeddrive.analysis.metric_table import METRICS, SEARCHED
from feeddrive.analysis.requirements import parse_requirements
from feeddrive.model import plant as plant_mod
from feeddrive.optimization.goals import constraint_values

from conftest import EXAMPLES, random_design

LOWER = EXAMPLES / "xy_table_lower_axis.toml"


def _designs(lower_axis, n=40, seed=3):
    rng = np.random.default_rng(seed)
    return [random_design(lower_axis, rng, **{"controller.computation_delay": 1})
            for _ in range(n)]


def test_the_default_search_is_the_certified_one(lower_axis):
    designs = _designs(lower_axis)
    default = evaluate_designs(designs)
    certified = evaluate_designs(designs, search="certified")
    for name in METRICS:
        np.testing.assert_array_equal(default[name].values, certified[name].values, name)
    assert default.stable.any() and not default.stable.all()
    # every stable design of these is proved; an unstable one's verdict needs no search
    assert default.certified.values.all()
    grid = evaluate_designs(designs, search="grid")
    np.testing.assert_array_equal(grid.certified.values, ~grid.stable.values)
    assert default.certified.attrs["units"] == "1" and "proved" in default.certified.attrs[
        "long_name"]


def test_json_carries_the_flag():
    r = run_cli("evaluate", LOWER, "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["certified"] is True
    r = run_cli("evaluate", LOWER, "--json", "--search", "grid")
    assert json.loads(r.stdout)["certified"] is False


def test_help_says_what_the_grid_search_can_miss():
    r = run_cli("evaluate", "--help")
    text = " ".join(r.stdout.split())
    assert "certified (the default)" in text and "can miss" in text


def test_without_a_modal_form_a_design_is_not_certified_and_check_fails_its_margins(
        lower_axis, monkeypatch):
    """A plant without a well-conditioned modal form leaves nothing to bound the loop from:
    the values are the grid's, and ``check`` fails every requirement on a searched metric
    (however good it reads) while the others still pass."""
    design = lower_axis
    good = fd.check(design)
    assert bool(good.all_passed) and bool(good.certified.all())
    monkeypatch.setattr(plant_mod, "_ILL_CONDITIONED", 0.0)
    ds = fd.evaluate(design)
    assert bool(ds.stable) and not bool(ds.certified)
    result = fd.check(design)
    assert not bool(result.all_passed)
    for name in result.requirement.values:
        row = result.sel(requirement=name)
        searched = str(name) in SEARCHED
        assert bool(row.certified) is not searched, name
        # every requirement of the example holds in value; only the unproved ones fail
        assert bool(row.passed) is not searched, name
    from feeddrive.io.jsonout import check_json

    rows = {r["metric"]: r for r in check_json(result, ds)["requirements"]}
    assert rows["loop_phase_margin_deg"]["certified"] is False
    assert "could not prove" in rows["loop_phase_margin_deg"]["note"]
    assert "certified" not in rows["inertia_ratio"]
    from feeddrive.io.report import _check_lines

    table = "\n".join(_check_lines(check_json(result, ds)))
    assert "`loop_phase_margin_deg`" in table and "(not certified)" in table


def test_the_optimiser_counts_an_unproved_margin_as_violated(lower_axis):
    rules = parse_requirements(lower_axis)
    results = {k: np.asarray(v.values).reshape(1) for k, v in fd.evaluate(lower_axis).items()}
    proved = constraint_values(results, rules)
    assert (proved <= 0).all()  # the example meets its requirements
    unproved = constraint_values({**results, "certified": np.array([False])}, rules)
    bounds = [b for group in rules for b in group]
    for j, b in enumerate(bounds, start=1):
        if b.metric in SEARCHED:
            assert unproved[0, j] == pytest.approx(1.0), b.metric
        else:
            assert unproved[0, j] == proved[0, j], b.metric


def test_unresolved_intervals_are_named_by_design():
    """A root search whose second design has no finite bound anywhere: its intervals that the
    grid cannot rule out are unresolved, and only its; marked boundable, they are split."""
    grid = np.linspace(0.1, 1.0, 10)
    d = np.repeat([0, 1], grid.size - 1)
    a, b = np.tile(grid[:-1], 2), np.tile(grid[1:], 2)
    f = lambda i, x: np.cos(7 * x) + 0.999  # noqa: E731  (roots close together near 3 pi/7)

    def bounds(i, lo, hi):
        m1, m2 = np.full(lo.shape, 7.0), np.full(lo.shape, 49.0)
        inf = i == 1
        return np.where(inf, np.inf, m1), np.where(inf, np.inf, m2)

    br = certify.isolate_roots(f, bounds, d, a, b, f(d, a), f(d, b))
    dense = np.linspace(0.1, 1.0, 200_001)
    truth = int((np.diff(np.sign(f(0, dense))) != 0).sum())
    assert truth == 2  # a close pair within one grid interval: the grid shows none
    assert (br.design == 0).sum() == truth
    assert br.unresolved > 0 and set(br.unresolved_designs.tolist()) == {1}
    boundable = certify.isolate_roots(f, lambda i, lo, hi: bounds(np.zeros_like(i), lo, hi),
                                      d, a, b, f(d, a), f(d, b), boundable=np.array([True, True]))
    assert boundable.unresolved == 0 and (boundable.design == 1).sum() == truth


def test_a_kernel_compiling_says_so_once(monkeypatch, capsys):
    monkeypatch.setattr(_compiling, "PATIENCE", 0.05)
    monkeypatch.setattr(_compiling, "_SEEN", set())
    monkeypatch.setattr(_compiling, "_TOLD", [])
    with _compiling.announce("a test kernel", 12):
        time.sleep(0.3)  # a first call that takes long: a compilation
    err = capsys.readouterr().err
    assert err.strip() == _compiling.message("a test kernel", 12)
    assert "compiling feeddrive's kernels, once: about 12 s" in err
    with _compiling.announce("a test kernel", 12):
        time.sleep(0.3)  # its second call is not announced
    with _compiling.announce("another kernel", 5):
        time.sleep(0.3)  # nor another kernel's, once the process has told
    with _compiling.announce("a quick kernel", 5):
        pass
    assert capsys.readouterr().err == ""


def test_a_long_run_of_a_loaded_kernel_is_not_announced(monkeypatch, capsys):
    """A first call that outlasts the patience because its batch is large, the kernel having
    been loaded from the cache at once (its numba function holds a new compilation), is no
    compilation: nothing is printed."""
    monkeypatch.setattr(_compiling, "PATIENCE", 0.05)
    monkeypatch.setattr(_compiling, "_SEEN", set())
    monkeypatch.setattr(_compiling, "_TOLD", [])
    monkeypatch.setattr(_compiling, "ready", lambda group: False)  # no markers

    class _Dispatcher:
        overloads: dict = {}

    kernel = _Dispatcher()
    with _compiling.announce("a loaded kernel", 12, kernel):
        kernel.overloads = {"float64[:]": object()}  # loaded from the cache, then a long run
        time.sleep(0.3)
    assert capsys.readouterr().err == ""
    with _compiling.announce("a compiling kernel", 12, _Dispatcher()):
        time.sleep(0.3)  # no compilation appears: it is still compiling
    assert "compiling feeddrive's kernels" in capsys.readouterr().err


def test_a_fresh_process_reports_its_compilation(tmp_path):
    """In a process whose numba cache is empty (NUMBA_CACHE_DIR new), the first compiled call
    (the plant's discretisation, the quickest kernel to build) prints the notice on stderr,
    and its result is the numpy stage's."""
    import os
    import subprocess

    code = "\n".join([
        "import numpy as np, feeddrive as fd",
        "from functools import partial",
        "from feeddrive.analysis import _kernel",
        "from feeddrive.design.batch import make_batch",
        "from feeddrive.model.plant import build_plant",
        f"b = make_batch(fd.load_design({str(LOWER)!r}),",
        "               vary={'screw.lead': np.linspace(5e-3, 2e-2, 8)})",
        "stage = partial(_kernel.discretize_flat, parallel=False)",
        "print(build_plant(b.values, b.reference_diameter, stage=stage)[1].lam[3, 0].real)"])
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    assert "compiling feeddrive's kernels, once: about" in r.stderr
    from feeddrive.design.batch import make_batch
    from feeddrive.model.plant import build_plant

    b = make_batch(fd.load_design(LOWER), vary={"screw.lead": np.linspace(5e-3, 2e-2, 8)})
    expected = build_plant(b.values, b.reference_diameter)[1].lam[3, 0].real
    assert float(r.stdout) == pytest.approx(expected, rel=1e-12)


def test_the_explorer_and_check_give_one_certified_answer(lower_axis):
    """The explorer's check table for a design is ``feeddrive check``'s, flags and all, and
    the design map's cells are the compiled kernel's certified values (a batch of 81)."""
    from feeddrive.explore.state import design_map, snapshot
    from feeddrive.io.jsonout import check_json

    design = fd.design.with_values(lower_axis, {"controller.kp": 170.0})
    shown = snapshot(design, n=50).check
    metrics = fd.evaluate(design)
    assert shown == check_json(fd.check(design), metrics)
    assert shown["metrics"]["certified"] is True
    m = design_map(design, "screw.diameter", "controller.kp", "loop_gain_margin_db", n=9)
    one = fd.evaluate(fd.design.with_values(design, {"screw.diameter": float(
        m["screw.diameter"].values[4]), "controller.kp": float(m["controller.kp"].values[2])}))
    assert m.value.values[2, 4] == pytest.approx(one.loop_gain_margin_db.item(), rel=1e-9)


def test_a_kernel_marked_in_the_cache_is_loading_not_compiling(monkeypatch, capsys):
    """With its group's marker present (compiled into the cache from these sources), a first
    call that outlasts the patience is the cache's load, as in each of a sweep's workers:
    nothing is printed; without the marker it is announced."""
    monkeypatch.setattr(_compiling, "PATIENCE", 0.05)
    monkeypatch.setattr(_compiling, "_SEEN", set())
    monkeypatch.setattr(_compiling, "_TOLD", [])

    class _Dispatcher:
        overloads: dict = {}

    monkeypatch.setattr(_compiling, "ready", lambda group: group == "analysis")
    with _compiling.announce("a loading kernel", 12, _Dispatcher()):
        time.sleep(0.3)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(_compiling, "ready", lambda group: False)
    with _compiling.announce("a compiling kernel", 12, _Dispatcher()):
        time.sleep(0.3)
    assert "compiling feeddrive's kernels" in capsys.readouterr().err
