"""Requirements and ``feeddrive check``: bounds parsed with units, slack and verdicts equal to the
evaluation's numbers, exit codes 0 / 1 / 2, and an unstable design failing, not erroring."""

from __future__ import annotations

import json
import math

import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import parse_design, with_values

from conftest import EXAMPLES

LOWER = EXAMPLES / "xy_table_lower_axis.toml"
REQUIREMENTS = """
[requirements]
loop_phase_margin_deg = ">= 40"
loop_gain_margin_db = ">= 10 dB"
max_command_v = "<= 9 V"
radius_error_m = ["> -5 um", "< 5 um"]
bandwidth_rad_s = ">= 20 Hz"
inertia_ratio = "<= 10"
"""


def with_requirements(design, requirements):
    data = design.model_dump(exclude_none=True)
    data["requirements"] = requirements
    return parse_design(data)


def test_slack_and_verdicts_follow_the_evaluation(lower_axis):
    req = {"loop_phase_margin_deg": ">= 40", "loop_gain_margin_db": ">= 10 dB",
           "max_command_v": "<= 9 V", "radius_error_m": ["> -5 um", "< 5 um"],
           "bandwidth_rad_s": ">= 20 Hz", "inertia_ratio": "<= 0.5"}
    d = with_requirements(lower_axis, req)
    ds = fd.evaluate(d)
    result = fd.check(d)
    assert list(result.requirement.values) == ["stable", *req]
    slack = result.slack.to_series()
    assert slack["stable"] == pytest.approx(1 - ds.pole_radius.item())
    assert slack["loop_phase_margin_deg"] == pytest.approx(ds.loop_phase_margin_deg.item() - 40)
    assert slack["loop_gain_margin_db"] == pytest.approx(ds.loop_gain_margin_db.item() - 10)
    assert slack["max_command_v"] == pytest.approx(9 - ds.max_command_v.item())
    r = ds.radius_error_m.item()
    assert slack["radius_error_m"] == pytest.approx(min(r + 5e-6, 5e-6 - r))
    # 20 Hz is 2 pi 20 rad/s, not 20 rad/s
    assert slack["bandwidth_rad_s"] == pytest.approx(ds.bandwidth_rad_s.item() - 40 * math.pi)
    passed = result.passed.to_series()
    assert passed["inertia_ratio"] == (ds.inertia_ratio.item() <= 0.5)
    assert bool(result.all_passed) == bool(passed.all())


def test_a_batch_is_checked_design_by_design(lower_axis):
    d = with_requirements(lower_axis, {"loop_phase_margin_deg": ">= 40"})
    result = fd.check(d, vary={"controller.kp": [50.0, 100.0, 400.0]})
    ds = fd.evaluate(d, vary={"controller.kp": [50.0, 100.0, 400.0]})
    pm = ds.loop_phase_margin_deg.values
    want = (pm >= 40) & ds.stable.values
    assert list(result.all_passed.values) == list(want)


@pytest.mark.parametrize(("requirements", "words"), [
    ({"loop_phase_margn_deg": ">= 40"}, "did you mean 'loop_phase_margin_deg'"),
    ({"max_command_v": "about 9 V"}, "expected a bound"),
    ({"max_command_v": "<= 9 kg"}, "dimension"),
    ({"radius_error_m": ["> -5 um", "< 5 um", "< 6 um"]}, "one bound or a list of two"),
])
def test_bad_requirements_name_the_key(lower_axis, requirements, words):
    d = with_requirements(lower_axis, requirements)
    with pytest.raises(fd.DesignError) as info:
        fd.check(d)
    key = next(iter(requirements))
    assert f"requirements.{key}" in str(info.value) and words in str(info.value)


def cli(*args):
    return run_cli(*args)


@pytest.fixture
def file_with(tmp_path):
    def make(requirements: str, name="d.toml"):
        path = tmp_path / name
        # the example's own requirements give way to the test's
        path.write_text(LOWER.read_text().split("[requirements]")[0] + "\n" + requirements)
        return path
    return make


def test_check_passes_with_exit_0(file_with):
    r = cli("check", file_with(REQUIREMENTS), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["pass"] is True and [row["metric"] for row in out["requirements"]][:2] == [
        "stable", "loop_phase_margin_deg"]
    for row in out["requirements"]:
        assert set(row) >= {"metric", "bound", "value", "slack", "pass"} and row["pass"] is True
    assert out["metrics"]["loop_phase_margin_deg"] == pytest.approx(
        out["requirements"][1]["value"])


def test_check_fails_with_exit_1_and_names_missing_inputs(file_with):
    r = cli("check", file_with(REQUIREMENTS + 'static_safety = ">= 2"\n'), "--json")
    assert r.returncode == 1
    row = json.loads(r.stdout)["requirements"][-1]
    assert row["metric"] == "static_safety" and row["value"] is None and row["pass"] is False
    assert row["missing"] == ["screw.static_load_rating"]
    r = cli("check", file_with(REQUIREMENTS), "--set", "controller.kp=400")
    assert r.returncode == 1 and "FAIL" in r.stdout and "fail" in r.stdout


def test_an_unstable_design_fails_its_frequency_requirements(file_with):
    r = cli("check", file_with(REQUIREMENTS), "--json", "--set",
            "controller.position_feedback=table", "--set", "controller.velocity_feedback=table")
    assert r.returncode == 1, r.stderr
    rows = {row["metric"]: row for row in json.loads(r.stdout)["requirements"]}
    assert rows["stable"]["value"] is False and rows["stable"]["slack"] < 0
    for key in ("loop_phase_margin_deg", "loop_gain_margin_db", "max_command_v",
                "radius_error_m", "bandwidth_rad_s"):
        assert rows[key]["value"] is None and rows[key]["pass"] is False, key
    assert rows["inertia_ratio"]["pass"] is True  # a mechanical requirement still holds


def test_check_bad_input_exits_2(file_with):
    r = cli("check", file_with('[requirements]\nloop_phase_margn_deg = ">= 40"\n'))
    assert r.returncode == 2 and "requirements.loop_phase_margn_deg" in r.stderr
    assert "Traceback" not in r.stderr
    r = cli("check", file_with("[requirements]\nmax_command_v = 9\n"))
    assert r.returncode == 2 and "requirements.max_command_v" in r.stderr


def test_a_design_without_requirements_checks_stability(lower_axis):
    bare = with_requirements(lower_axis, {})
    result = fd.check(bare)
    assert list(result.requirement.values) == ["stable"] and bool(result.all_passed)
    unstable = with_values(bare, {"controller.position_feedback": "table",
                                        "controller.velocity_feedback": "table"})
    assert not bool(fd.check(unstable).all_passed)


def test_check_takes_the_search(lower_axis):
    """fd.check(search=...): the grid search's values are those of evaluate's grid search,
    its searched metrics never certified and so failed; a search of another name is refused,
    naming it."""
    d = with_requirements(lower_axis, {"loop_phase_margin_deg": ">= 10", "inertia_ratio": "<= 5"})
    grid, default = fd.check(d, search="grid"), fd.check(d)
    ds = fd.evaluate(d, search="grid")
    value = grid.value.to_series()
    assert value["loop_phase_margin_deg"] == pytest.approx(ds.loop_phase_margin_deg.item(),
                                                           rel=1e-12)
    assert not bool(grid.passed.sel(requirement="loop_phase_margin_deg"))
    assert bool(grid.passed.sel(requirement="inertia_ratio"))
    assert bool(default.passed.sel(requirement="loop_phase_margin_deg"))
    with pytest.raises(fd.DesignError, match="search"):
        fd.check(d, search="dense")


def test_an_undamped_axis_checks_without_numpy_warnings(lower_axis):
    """No table or motor damping puts the rigid-body pole at z = 1: the responses are
    infinite at theta = 0, where no search reads them, and no RuntimeWarning is printed
    (the values are those of the lightly damped design, to the damping's effect)."""
    import warnings

    undamped = with_values(lower_axis, {"table.damping": 0.0, "motor.damping": 0.0})
    for design in (undamped, with_values(undamped, {"controller.integrator": "pi"})):
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            result = fd.check(design)
            one = fd.evaluate(design, engine="numpy")
        assert bool(one.stable) and bool(one.certified)
        assert math.isfinite(float(result.sel(requirement="loop_phase_margin_deg").value))
    done = run_cli("check", LOWER, "--set", "table.damping=0", "--set", "motor.damping=0",
                   "--json")
    assert "Warning" not in done.stderr, done.stderr
