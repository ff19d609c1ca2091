"""The optimiser against brute force: its front reaches the hypervolume of a fine grid's front
found through ``fd.sweep`` and ``check``'s own requirement holding, every design on it passes
``fd.check`` when rebuilt from the file, the same seed gives the same front, a killed run
resumed ends where an uninterrupted one does, and the sequential baseline picks the mechanism a
by-hand sizing over the catalogue picks."""

from __future__ import annotations

import numpy as np
import pytest
from _cli import run_cli
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

import feeddrive as fd
from feeddrive.analysis.metric_table import CATALOG
from feeddrive.analysis.requirements import hold
from feeddrive.design.files import with_values
from feeddrive.errors import DesignError, StoreError
from feeddrive.optimization import (
    compare_fronts,
    compromise_index,
    hypervolume,
    make_space,
    parse_objective,
    parse_vary,
    run_optimization,
)
from feeddrive.optimization import run as run_module
from feeddrive.optimization.goals import objective_matrix
from feeddrive.optimization.operators import MixedCrossover, MixedMutation
from feeddrive.optimization.sequential import run_sequential

GAINS = {"controller.kp": (30, 400, "log"), "controller.kv": (20, 600, "log")}
ROBUST = ["bandwidth_rad_s:max", "modulus_margin:max"]
SCREWS = ["16x5", "20x5", "25x10", "32x10"]


def _grid_front(design, grid, objectives) -> np.ndarray:
    """The feasible non-dominated set of a grid, feasibility by ``check``'s rule."""
    ds = fd.sweep(design, grid=grid)
    ok = hold(design, ds).all_passed.values.ravel()
    objs = [parse_objective(o) for o in objectives]
    cols = []
    for o in objs:
        v = ds[o.metric].values.ravel()
        v = np.abs(v) if o.absolute else v
        cols.append(-v if o.maximize else v)
    f = np.stack(cols, axis=1)[ok]
    return f[NonDominatedSorting().do(f, only_non_dominated_front=True)]


def _ratio(found: np.ndarray, reference: np.ndarray) -> float:
    """Hypervolume of ``found`` over that of ``reference``, both normalised on the reference
    front (0 at its best, 1 a tenth of its spread beyond its worst)."""
    lo, hi = reference.min(axis=0), reference.max(axis=0)
    assert np.all(hi > lo), "the reference front must trade its objectives"
    ref = hi + 0.1 * (hi - lo)
    return hypervolume((found - lo) / (ref - lo)) / hypervolume((reference - lo) / (ref - lo))


@pytest.fixture(scope="module")
def gains_run(lower_axis):
    return run_optimization(lower_axis, GAINS, ROBUST, pop=40, evaluations=2000, seed=3)


def test_front_reaches_a_fine_grid_front(lower_axis, gains_run):
    grid = {"controller.kp": np.geomspace(30, 400, 200), "controller.kv": np.geomspace(20, 600, 200)}
    reference = _grid_front(lower_axis, grid, ROBUST)
    assert len(reference) > 50
    ratio = _ratio(objective_matrix(gains_run.front), reference)
    assert ratio >= 0.98, ratio


def test_front_with_a_choice_reaches_the_grid_of_every_option(lower_axis):
    vary = {"screw.model": SCREWS, "controller.kp": (30, 400, "log")}
    objectives = ["bandwidth_rad_s:max", "max_command_v"]
    run = run_optimization(lower_axis, vary, objectives, pop=24, evaluations=1200, seed=1)
    fronts = []
    for model in SCREWS:  # each option through the file loader, not the optimiser's tables
        d = fd.load_design(fd_example("xy_table_lower_axis.toml"), {"screw.model": model})
        fronts.append(_grid_front(d, {"controller.kp": np.geomspace(30, 400, 400)}, objectives))
    f = np.vstack(fronts)
    reference = f[NonDominatedSorting().do(f, only_non_dominated_front=True)]
    ratio = _ratio(objective_matrix(run.front), reference)
    assert ratio >= 0.98, ratio
    assert set(run.front["screw.model"].values) <= set(SCREWS)


def fd_example(name):
    from conftest import EXAMPLES

    return EXAMPLES / name


def test_every_front_design_passes_check_when_rebuilt(lower_axis):
    vary = {"motor.model": ["SGM7J-08A", "SGMSH-10A", "SGMSH-15A"], **GAINS}
    run = run_optimization(lower_axis, vary, ROBUST, pop=20, evaluations=400, seed=2)
    front = run.front
    assert front.sizes["design"] > 3
    for i in range(front.sizes["design"]):
        row = front.isel(design=i)
        d = with_values(lower_axis, {"motor.model": str(row["motor.model"].item()),
                                     "controller.kp": float(row["controller.kp"]),
                                     "controller.kv": float(row["controller.kv"])})
        verdict = fd.check(d)
        assert bool(verdict.all_passed), i
        np.testing.assert_allclose(fd.evaluate(d).bandwidth_rad_s.item(),
                                   float(row.bandwidth_rad_s), rtol=1e-12)
    assert bool(fd.check(run.best).all_passed)
    assert int(front.compromise.sum()) == 1


def test_same_seed_same_front(lower_axis, gains_run):
    again = run_optimization(lower_axis, GAINS, ROBUST, pop=40, evaluations=2000, seed=3)
    np.testing.assert_array_equal(again.front["controller.kp"].values,
                                  gains_run.front["controller.kp"].values)
    np.testing.assert_array_equal(again.front.bandwidth_rad_s.values,
                                  gains_run.front.bandwidth_rad_s.values)
    other = run_optimization(lower_axis, GAINS, ROBUST, pop=40, evaluations=400, seed=4)
    assert not np.array_equal(other.front["controller.kp"].values[:5],
                              gains_run.front["controller.kp"].values[:5])


def test_killed_run_resumes_to_the_same_front(lower_axis, tmp_path, monkeypatch):
    kwargs = dict(pop=20, evaluations=300, seed=5)
    whole = run_optimization(lower_axis, GAINS, ROBUST, **kwargs)
    real = run_module.evaluate_population
    calls = {"n": 0}

    def dies_on_the_sixth(*args):
        calls["n"] += 1
        if calls["n"] == 6:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(run_module, "evaluate_population", dies_on_the_sixth)
    with pytest.raises(KeyboardInterrupt):
        run_optimization(lower_axis, GAINS, ROBUST, checkpoint=tmp_path, **kwargs)
    monkeypatch.setattr(run_module, "evaluate_population", real)
    resumed = run_optimization(lower_axis, GAINS, ROBUST, checkpoint=tmp_path, resume=True,
                               **kwargs)
    assert resumed.front.attrs["evaluations"] == whole.front.attrs["evaluations"]
    np.testing.assert_array_equal(resumed.front["controller.kv"].values,
                                  whole.front["controller.kv"].values)
    np.testing.assert_array_equal(resumed.history.hypervolume.values,
                                  whole.history.hypervolume.values)
    with pytest.raises(StoreError, match="another problem"):
        run_optimization(lower_axis, GAINS, ROBUST, checkpoint=tmp_path, resume=True,
                         pop=20, evaluations=300, seed=6)


def test_infeasible_start_still_reaches_feasible_designs(lower_axis):
    start = with_values(lower_axis, {"controller.kp": 2000.0, "controller.kv": 2000.0})
    assert not bool(fd.check(start).all_passed)
    run = run_optimization(start, {"controller.kp": (30, 3000, "log"),
                                   "controller.kv": (20, 3000, "log")}, ROBUST,
                           pop=20, evaluations=400, seed=1)
    assert run.best is not None and run.front.sizes["design"] > 0
    assert bool(fd.check(run.best).all_passed)


def test_no_feasible_design_names_the_hardest_requirement(lower_axis):
    strict = lower_axis.model_copy(update={"requirements": {
        **lower_axis.requirements, "bandwidth_rad_s": ">= 1e5"}})
    run = run_optimization(strict, GAINS, ROBUST, pop=10, evaluations=60, seed=1)
    assert run.best is None and run.front.sizes["design"] == 0
    assert run.hardest.startswith("bandwidth_rad_s >= 1e5: met by 0.0%")


def test_an_objective_without_its_inputs_is_refused(lower_axis):
    with pytest.raises(DesignError, match="needs screw.dynamic_load_rating") as info:
        run_optimization(lower_axis, GAINS, ["life_h:max"], pop=8, evaluations=8)
    assert info.value.where == "objective life_h"
    given = with_values(lower_axis, {"screw.dynamic_load_rating": 17.1e3})
    run = run_optimization(given, GAINS, ["life_h:max", "bandwidth_rad_s:max"], pop=8,
                           evaluations=16)
    assert np.all(np.isfinite(run.front.life_h.values))


def test_more_than_three_objectives_use_reference_directions(lower_axis):
    objectives = ["bandwidth_rad_s:max", "modulus_margin:max", "loop_phase_margin_deg:max",
                  "max_command_v"]
    run = run_optimization(lower_axis, GAINS, objectives, pop=30, evaluations=300, seed=1)
    algorithm = run_module._algorithm(run_module.problem_setup(lower_axis, GAINS, objectives), 30,
                                         np.zeros((30, 2)))
    assert type(algorithm).__name__ == "NSGA3"
    assert run.front.sizes["design"] > 0
    assert bool(hold(lower_axis, run.front).all_passed.all())


def test_choice_operators_keep_categories():
    rng = np.random.default_rng(0)
    choice = np.array([True, False, True])
    n_options = np.array([7, 1, 3])

    class P:  # the two fields the operators read
        n_var, xl, xu = 3, np.zeros(3), np.array([6.0, 1.0, 2.0])

    x = np.stack([rng.integers(0, 7, (2, 50)), rng.random((2, 50)), rng.integers(0, 3, (2, 50))],
                 axis=2).astype(float)
    children = MixedCrossover(choice)._do(P, x, random_state=rng)
    for k in (0, 2):  # each child's choice comes from one of its own parents
        assert np.all((children[:, :, k] == x[0, :, k]) | (children[:, :, k] == x[1, :, k]))
    assert not np.allclose(children[:, :, 1], x[:, :, 1])  # SBX moved the continuous column
    mutated = MixedMutation(choice, n_options)._do(P, x[0], random_state=rng)
    codes = mutated[:, choice]
    assert np.all(codes == np.rint(codes)) and np.all(codes >= 0)
    assert np.all(codes < n_options[choice])


def test_hypervolume_and_comparison_closed_form():
    assert hypervolume(np.array([[0.5, 0.0], [0.0, 0.5]])) == pytest.approx(0.75)
    assert hypervolume(np.array([[1.2, 0.0]])) == 0.0
    integrated = np.array([[0.0, 1.0], [1.0, 0.0]])
    sequential = np.array([[1.0, 1.0], [2.0, 0.5]])
    out = compare_fronts(integrated, sequential)
    assert out["dominated_share"] == 1.0
    # at no loss in objective 1, objective 0 improves by 1 at (1, 1); objective 1 by 1 there too
    assert out["improvement"] == [1.0, 1.0]
    assert out["hypervolume_integrated"] > out["hypervolume_sequential"]
    assert compromise_index(np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])) == 1


def test_sequential_picks_what_sizing_by_hand_picks(lower_axis):
    vary = {"screw.model": SCREWS + ["16x10", "20x20"], "motor.model":
            ["SGMAH-04A", "SGM7J-08A", "SGMSH-10A"], **GAINS}
    seq = run_sequential(lower_axis, vary, ROBUST, pop=12, evaluations=120, seed=1)
    mechanical = {m.name for m in CATALOG if not m.needs_stable}
    passing = []
    for screw in vary["screw.model"]:
        for motor in vary["motor.model"]:
            d = fd.load_design(fd_example("xy_table_lower_axis.toml"),
                               {"screw.model": screw, "motor.model": motor})
            rows = fd.check(d)
            rows = rows.sel(requirement=[r for r in rows.requirement.values if r in mechanical])
            if bool(rows.passed.all()):
                passing.append((d.screw.diameter, d.screw.lead, d.motor.rated_torque, screw, motor))
    assert passing
    smallest = min(passing)
    assert seq.mechanism == {"screw.model": smallest[3], "motor.model": smallest[4]}
    assert seq.qualified == len(passing)
    assert seq.optimization.design.screw.diameter == smallest[0]
    assert seq.optimization.design.motor.model == smallest[4]


@pytest.mark.parametrize(("text", "match"), [
    ("controller.kp", "expected KEY=LO:HI"),
    ("controller.kp=1:2:3", "expected LO:HI"),
    ("controller.kq=1:2", "did you mean"),
])
def test_bad_vary_text(text, match):
    with pytest.raises(DesignError, match=match):
        parse_vary(text)


@pytest.mark.parametrize(("vary", "where", "match"), [
    ({"controller.kp": (0, 10, "log")}, "controller.kp", "LO > 0"),
    ({"controller.kp": (10, 5)}, "controller.kp", "LO < HI"),
    ({"controller.integrator": (1, 2)}, "controller.integrator", "vary it as a choice"),
    ({"motor.model": ["SGMSH-10A", "SGMSH-1OA"]}, "vary motor.model", "nearest"),
    ({"screw.model": SCREWS, "screw.diameter": (0.016, 0.04)}, "screw.model", "vary one"),
    ({"motor.model": ["SGMSH-10A"]}, "motor.model", "two or more"),
])
def test_bad_space_names_the_key(lower_axis, vary, where, match):
    with pytest.raises(DesignError, match=match) as info:
        make_space(lower_axis, vary)
    assert info.value.where == where


@pytest.mark.parametrize(("text", "match"), [
    ("bandwith_rad_s", "did you mean 'bandwidth_rad_s'"),
    ("abs(radius_error_m):best", "unknown sense"),
    ("abs(radius_error_m", "expected METRIC"),
])
def test_bad_objective(text, match):
    with pytest.raises(DesignError, match=match):
        parse_objective(text)


def test_objective_forms():
    assert parse_objective("abs(radius_error_m)") == ("radius_error_m", True, False)
    assert parse_objective("bandwidth_rad_s:max") == ("bandwidth_rad_s", False, True)
    assert parse_objective(" max_command_v ").label == "max_command_v"


# --- the command ------------------------------------------------------------------------------

def _cli(*args):
    return run_cli(*args)


CLI_PROBLEM = ("--vary", "screw.model=16x5,20x5,25x10", "--vary", "controller.kp=30:400:log",
               "--vary", "controller.kv=20:600:log", "--objective", "bandwidth_rad_s:max",
               "--objective", "modulus_margin:max", "--pop", "16", "--evaluations", "160")


def test_cli_writes_the_run_and_best_passes_check(tmp_path):
    import json

    import xarray as xr

    example = fd_example("xy_table_lower_axis.toml")
    out = tmp_path / "run"
    done = _cli("optimize", example, *CLI_PROBLEM, "--out", out, "--json", "--sequential")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert {"evaluations", "front_size", "hypervolume", "best"} <= set(summary)
    assert summary["evaluations"] == 160
    assert summary["best"]["screw.model"] in ("16x5", "20x5", "25x10")
    assert summary["sequential"]["mechanism"]["screw.model"] == "16x5"
    assert 0.0 <= summary["sequential"]["comparison"]["dominated_share"] <= 1.0
    for name in ("front.nc", "history.nc", "best.toml", "front.png", "checkpoint.pkl",
                 "sequential/front.nc"):
        assert (out / name).exists(), name
    with xr.open_dataset(out / "front.nc") as front:
        assert front.sizes["design"] == summary["front_size"]
        assert set(fd.METRICS) <= set(front.data_vars)
        assert int(front.compromise.sum()) == 1
    with xr.open_dataset(out / "history.nc") as history:
        assert int(history.evaluations[-1]) == 160
        assert history.sizes["evaluation"] == 160
        assert np.all(np.diff(history.hypervolume.values) >= 0)
    checked = _cli("check", out / "best.toml", "--json")
    assert checked.returncode == 0, checked.stdout
    assert fd.load_design(out / "best.toml").controller.kp == pytest.approx(
        summary["best"]["controller.kp"], rel=1e-12)

    again = _cli("optimize", example, *CLI_PROBLEM, "--out", out)
    assert again.returncode == 2 and "--resume continues it" in again.stderr
    resumed = _cli("optimize", example, *CLI_PROBLEM, "--out", out, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["front_size"] == summary["front_size"]


@pytest.mark.parametrize(("args", "needle"), [
    (("--vary", "controller.kp=400:30"), "controller.kp: the range needs LO < HI"),
    (("--vary", "motor.model=SGMSH-10A,NOPE"), "no model 'NOPE'"),
    (("--vary", "controller.kp=30:400", "--objective", "bandwith_rad_s"), "did you mean"),
    (("--vary", "controller.kp=30:400", "--resume"), "no checkpoint to resume"),
    (("--vary", "controller.kp=30:400", "--pop", "2"), "at least 4"),
])
def test_cli_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    example = fd_example("xy_table_lower_axis.toml")
    if "--objective" not in args:
        args = (*args, "--objective", "bandwidth_rad_s:max")
    done = _cli("optimize", example, *args, "--out", tmp_path / "o")
    assert done.returncode == 2
    assert needle in done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_cli_no_feasible_design_exits_1(tmp_path):
    text = fd_example("xy_table_lower_axis.toml").read_text()
    assert text.rstrip().splitlines()[-1].startswith("resonance_ratio")  # [requirements] is last
    strict = tmp_path / "strict.toml"
    strict.write_text(text + 'bandwidth_rad_s = ">= 1e5"\n')
    done = _cli("optimize", strict, "--vary", "controller.kp=30:400",
                "--objective", "bandwidth_rad_s:max", "--pop", "8", "--evaluations", "16",
                "--out", tmp_path / "o")
    assert done.returncode == 1
    assert "no feasible design" in done.stdout and "bandwidth_rad_s >= 1e5" in done.stdout


def test_cli_interrupted_by_ctrl_c_resumes_to_the_uninterrupted_front(tmp_path):
    import json
    import os
    import signal
    import subprocess
    import sys
    import time

    example = fd_example("xy_table_lower_axis.toml")
    problem = (*CLI_PROBLEM[:-4], "--pop", "20", "--evaluations", "800", "--json")
    whole = _cli("optimize", example, *problem, "--out", tmp_path / "whole")
    assert whole.returncode == 0, whole.stderr
    out = tmp_path / "cut"
    proc = subprocess.Popen([sys.executable, "-m", "feeddrive.cli", "optimize", str(example),
                             *problem, "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ})
    deadline = time.monotonic() + 120
    while not (out / "checkpoint.pkl").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # a few generations in
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run finished before the interrupt arrived")
    assert proc.returncode == 130, err
    assert "--resume to continue" in err and "Traceback" not in err
    resumed = _cli("optimize", example, *problem, "--out", out, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    _same_summary(json.loads(resumed.stdout), json.loads(whole.stdout))


def _same_summary(got, want, where="summary"):
    """Two JSON summaries alike: floats within 1e-9 (a resumed run's evaluations may take
    another code path than the uninterrupted run's), everything else equal."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), where
        for k in want:
            _same_summary(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _same_summary(g, w, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(got, bool):
        assert got == pytest.approx(want, rel=1e-9, nan_ok=True), where
    else:
        assert got == want, where


def test_uncertified_designs_are_counted_and_never_feasible(lower_axis, monkeypatch):
    """Without a modal form of the plant no design's margins can be proved: every stable
    evaluation is counted as uncertified, none is feasible (the example requires margins),
    and the summary says so."""
    from feeddrive.io.optimization import optimization_json
    from feeddrive.model import plant as plant_mod

    monkeypatch.setattr(plant_mod, "_ILL_CONDITIONED", 0.0)
    run = run_optimization(lower_axis, GAINS, ROBUST, pop=10, evaluations=40, seed=1)
    assert run.best is None and run.front.sizes["design"] == 0
    uncertified = int(run.front.attrs["uncertified_evaluations"])
    assert 0 < uncertified <= int(run.front.attrs["evaluations"])
    assert optimization_json(run)["uncertified_evaluations"] == uncertified


def test_the_optimiser_takes_the_search(lower_axis):
    """run_optimization(search="grid"): every population evaluated by the grid search, whose
    metrics are never certified, so no design with margin requirements is feasible; the
    default search's run of the same problem finds some; another name is refused."""
    grid = run_optimization(lower_axis, GAINS, ROBUST, pop=10, evaluations=20, seed=1,
                            search="grid")
    assert grid.best is None
    assert int(grid.front.attrs["uncertified_evaluations"]) > 0
    certified = run_optimization(lower_axis, GAINS, ROBUST, pop=10, evaluations=20, seed=1)
    assert int(certified.front.attrs["uncertified_evaluations"]) == 0
    with pytest.raises(fd.DesignError, match="search"):
        run_optimization(lower_axis, GAINS, ROBUST, pop=10, evaluations=20, search="dense")


def test_cli_takes_the_search(tmp_path):
    """``optimize --search grid``: every evaluation by the grid search, never certified, so
    the example's margin requirements leave no design feasible (exit 1), and the summary
    counts the uncertified evaluations."""
    import json

    done = _cli("optimize", fd_example("xy_table_lower_axis.toml"), *CLI_PROBLEM, "--out",
                tmp_path / "grid", "--json", "--search", "grid")
    assert done.returncode == 1, done.stderr
    summary = json.loads(done.stdout)
    assert summary["feasible"] is False or summary["front_size"] == 0
    assert 0 < summary["uncertified_evaluations"] <= summary["evaluations"]
