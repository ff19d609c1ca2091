"""The command line: JSON keys of DESIGN.md, readable output, demo, and exit code 2 on bad input."""

from __future__ import annotations

import json

import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values

from conftest import EXAMPLES

LOWER = EXAMPLES / "xy_table_lower_axis.toml"

DESIGN_JSON_KEYS = """stable pole_radius certified loop_gain_margin_db loop_phase_margin_deg
loop_gain_crossover_rad_s loop_phase_crossover_rad_s loop_reduction_margin_db modulus_margin
gain_margin_db phase_margin_deg gain_crossover_rad_s phase_crossover_rad_s bandwidth_rad_s
bandwidth_w_rad_s contour_error_ratio radius_error_m max_command_v peak_command_gain_v_per_m
required_torque_nm critical_speed_m_s buckling_load_n abbe_offset_m abbe_error_m deformation_m
torsional_stiffness_nm_per_rad axial_stiffness_n_per_m equivalent_stiffness_n_per_m
motor_side_inertia_kg_m2 plant_a1 plant_a2 plant_a3 plant_b1 natural_frequency_rad_s
peak_torque_nm rms_torque_nm
peak_torque_ratio rms_torque_ratio inertia_ratio motor_speed_ratio screw_speed_ratio
critical_speed_ratio dn_ratio
buckling_safety static_safety life_h resonance_ratio loop_main_crossover_rad_s
load_inertia_kgm2 max_axial_load_n mean_axial_load_n life_rev friction_torque_nm
holding_torque_nm brake_safety regen_energy_j regen_power_w peak_regen_power_w
regen_energy_ratio braking_power_ratio cycle_time_s""".split()


def run(*args, cwd=None):
    return run_cli(*args, cwd=cwd)


def test_json_has_every_key_in_si(lower_axis):
    r = run("evaluate", LOWER, "--json", "--set", "controller.kp=150", "--set", "screw.lead=12mm")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert sorted(out) == sorted(DESIGN_JSON_KEYS)
    ds = fd.evaluate(with_values(lower_axis, {"controller.kp": 150, "screw.lead": 0.012}))
    for k in DESIGN_JSON_KEYS:
        want = ds[k].item()
        if isinstance(want, bool):
            assert out[k] is want
        elif want == float("inf"):
            assert out[k] == "inf"
        elif want != want:
            assert out[k] is None
        else:
            assert out[k] == pytest.approx(want, rel=1e-12), k


def test_json_writes_nan_as_null_for_an_unstable_design():
    r = run("evaluate", LOWER, "--json", "--set", "controller.position_feedback=table",
            "--set", "controller.velocity_feedback=table")
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["stable"] is False
    assert out["loop_gain_margin_db"] is None and out["pole_radius"] > 1


def test_readable_table():
    r = run("evaluate", LOWER)
    assert r.returncode == 0
    assert "loop_phase_margin_deg" in r.stdout and "rad/s" in r.stdout


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--set", "screw.diamter=30mm"], "did you mean 'screw.diameter'"),
        (["--set", "screw.lead=10kg"], "screw.lead"),
        (["--set", "screw.efficiency=1.5"], "screw.efficiency"),
        (["--set", "controller.kp=-3"], "controller.kp"),
        (["--set", "nonsense"], "KEY=VALUE"),
    ],
)
def test_bad_input_exits_2_with_a_message(args, words):
    r = run("evaluate", LOWER, *args)
    assert r.returncode == 2
    assert words in r.stderr and "Traceback" not in r.stderr + r.stdout


def test_bad_files_exit_2(tmp_path):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    notoml = tmp_path / "bad.toml"
    notoml.write_text("this is = = not toml")
    for path, words in ((tmp_path / "missing.toml", "no such file"), (empty, "empty"),
                        (notoml, "TOML")):
        r = run("evaluate", path)
        assert r.returncode == 2 and words in r.stderr and str(path) in r.stderr
        assert "Traceback" not in r.stderr


def test_demo_writes_report_and_figures(tmp_path):
    r = run("demo", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "feeddrive-demo"
    assert (out / "bode.png").stat().st_size > 10_000
    assert (out / "nyquist.png").stat().st_size > 10_000
    values = json.loads((out / "results.json").read_text())
    assert values["stable"] is True
    report = (out / "report.md").read_text()
    assert "bode.png" in report and "nyquist.png" in report and "loop_gain_margin_db" in report
    page = (out / "report.html").read_text()
    assert page.count("<svg") == 3 and "id='requirements'" in page
    r = run("demo", "--out", "rad", "--frequency-unit", "rpm", cwd=tmp_path)
    assert r.returncode == 2 and "--frequency-unit" in r.stderr


BAD_OPTIONS = [
    (["plot", "surface", "x.nc", "--x", "a", "--y", "b", "--z", "c", "--kind", "bogus"], "--kind"),
    (["plot", "surface", "x.nc", "--x", "a", "--y", "b", "--z", "c", "--at", "screw.lead"],
     "--at"),
    (["simulate", "circle", LOWER, "--out", "c", "--direction", "up"], "--direction"),
    (["simulate", "circle", LOWER, "--out", "c", "--revolutions", "-1"], "--revolutions"),
    (["simulate", "step", LOWER, "--out", "s", "--step", "0"], "--step"),
    (["simulate", "step", LOWER, "--out", "s", "--duration", "3 kg"], "--duration"),
    (["identify", "experiment", LOWER, "--out", "d.csv", "--output", "side"], "--output"),
    (["identify", "fit", "d.csv", "--sampling-period", "1ms", "--band", "1:x"], "--band"),
    (["identify", "fit", "d.csv", "--sampling-period", "1ms", "--band", "5"], "--band"),
    (["identify", "fit", "d.csv", "--sampling-period", "-1ms"], "--sampling-period"),
    (["identify", "fit", "d.csv", "--sampling-period", "1ms", "--columns", "speed"],
     "--columns"),
    (["identify", "fit", "d.csv", "--sampling-period", "1ms", "--time-unit", "kg"],
     "--time-unit"),
    (["identify", "excite", LOWER, "--clock", "0"], "--clock"),
    (["sweep", LOWER, "--vary", "screw.diameter=16mm-40mm", "--out", "x.nc"], "(16mm:40mm)"),
    (["sweep", LOWER, "--vary", "controller.kp", "--out", "x.zarr"], "controller.kp"),
    (["sweep", LOWER, "--vary", "controller.kp=1,2", "--out", "x.zarr", "--chunk", "0"],
     "--chunk"),
    (["evaluate", LOWER, "--bogus"], "--bogus"),
    (["evaluate"], "file"),
]


@pytest.mark.parametrize(("args", "flag"), BAD_OPTIONS, ids=lambda v: " ".join(map(str, v))
                         if isinstance(v, list) else v)
def test_every_bad_option_is_one_line_and_exit_2(tmp_path, args, flag):
    (tmp_path / "d.csv").write_text("time_s,command_v,velocity_m_s\n0,0,0\n")
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("feeddrive: error:"), r.stderr
    assert flag in lines[0] and "Traceback" not in r.stderr + r.stdout


def test_core_parameters_are_named_as_flags(tmp_path):
    (tmp_path / "x.nc").write_text("")
    r = run("sweep", LOWER, "--vary", "controller.kp=1,2", "--out", "x.nc", cwd=tmp_path)
    assert r.returncode == 2 and "x.nc: exists" in r.stderr and "(--overwrite)" in r.stderr
    (tmp_path / "x.zarr").mkdir()
    r = run("sweep", LOWER, "--vary", "controller.kp=1,2", "--out", "x.zarr", cwd=tmp_path)
    assert r.returncode == 2 and "(--resume or --overwrite)" in r.stderr
    (tmp_path / "d.csv").write_text("time_s,command_v,velocity_m_s\n0,0,1\n0.001,0,1\n0.003,0,1\n")
    r = run("identify", "fit", "d.csv", "--sampling-period", "1ms", cwd=tmp_path)
    assert r.returncode == 2 and "uniformly sampled" in r.stderr
    assert "(--sampling-period)" in r.stderr


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"feeddrive {fd.__version__}"


def test_a_unit_slip_warns_on_stderr_and_strict_refuses_it():
    r = run("evaluate", LOWER, "--set", "screw.diameter=25", "--json")
    assert r.returncode == 0
    assert "screw.diameter: 25 m is far outside" in r.stderr and "did you mean 25 mm?" in r.stderr
    r = run("--strict", "evaluate", LOWER, "--set", "screw.diameter=25", "--json")
    assert r.returncode == 2 and "did you mean 25 mm?" in r.stderr and r.stdout == ""
    r = run("--strict", "evaluate", LOWER, "--json")
    assert r.returncode == 0 and r.stderr == ""


def test_an_absurd_circle_is_refused_before_it_runs():
    from feeddrive.timedomain.circle import MAX_SAMPLES, circle_command

    with pytest.raises(fd.DesignError, match="samples") as info:
        circle_command(25.0, 0.05, 2.0, 1.0, 5e-4)  # a 25 m circle: 6.3 million samples
    assert info.value.where == "operation.circle_radius"
    t, _, _ = circle_command(0.025, 0.05, 2.0, 1.0, 5e-4)
    assert t.size < MAX_SAMPLES
    r = run("simulate", "circle", LOWER, "--radius", "25", "--out", "never")
    assert r.returncode == 2 and "6,283" in r.stderr and "did you mean 25 mm?" in r.stderr


def test_help_and_tables_keep_brackets_and_whole_numbers():
    """Help text is printed as written ([requirements], [dB] are not read as markup); catalogue
    headers keep their units, with speeds in rpm as datasheets give them; a piped table cuts
    no key and no number."""
    assert "[requirements]" in run("--help").stdout
    assert "[requirements]" in run("check", "--help").stdout
    assert "[dB]" in run("identify", "experiment", "--help").stdout
    listed = run("catalog", "list", "--kind", "motor").stdout
    assert "inertia [kg*m^2]" in listed and "max_speed [rpm]" in listed
    row = next(line for line in listed.splitlines() if "SGM7J-A5A" in line)
    assert " 6000 " in row and "628.319" not in row  # rad/s shown as rpm
    out = run("check", LOWER, "--set", "controller.kp=150")
    values = json.loads(run("check", LOWER, "--set", "controller.kp=150", "--json").stdout)
    for req in values["requirements"]:
        line = next(ln for ln in out.stdout.splitlines() if f" {req['metric']} " in ln)
        if isinstance(req["value"], float):
            assert f"{req['value']:.6g}" in line, line


OUT_FAULTS = [
    ("simulate", "circle", LOWER, "--out", "{file}"),
    ("simulate", "step", LOWER, "--out", "{file}/sub"),
    ("demo", "--out", "{file}"),
    ("figures", "--out", "{file}/sub"),
    ("identify", "excite", LOWER, "--out", "{file}/sub/x.csv"),
    ("identify", "experiment", LOWER, "--closed-loop", "--out", "{file}/x.csv"),
    ("export", LOWER, "--out", "{file}/sub/x.mat"),
    ("sweep", LOWER, "--vary", "controller.kp=100:200:3", "--out", "{file}/sub/s.zarr"),
    ("optimize", LOWER, "--vary", "controller.kp=50:300", "--objective",
     "bandwidth_rad_s:max", "--pop", "8", "--evaluations", "16", "--out", "{file}"),
]


@pytest.mark.parametrize("args", OUT_FAULTS, ids=lambda a: " ".join(map(str, a[:2])))
def test_an_output_path_that_cannot_be_written_is_one_line(tmp_path, args):
    """--out at a file, or inside one: one line naming --out and the path, exit 2, before
    any long computation."""
    file = tmp_path / "afile"
    file.write_text("")
    argv = [str(a).replace("{file}", str(file)) for a in args]
    done = run(*argv)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "--out" in lines[0] and str(file) in lines[0]


def test_errors_echo_the_units(tmp_path):
    """A bound's message in the key's unit, an angle also in degrees; a varied value the
    same, without numpy's reprs."""
    done = run("check", LOWER, "--set", "operation.inclination=95 deg")
    assert done.returncode == 2
    assert "1.5708 rad (90 deg), got 1.65806 rad (95 deg)" in done.stderr
    done = run("sweep", LOWER, "--vary", "screw.lead=-0.016:0.02:3", "--out",
               tmp_path / "s.zarr")
    assert done.returncode == 2 and "must be > 0 m, got -0.016 m" in done.stderr
    assert "np.float64" not in done.stderr


def test_check_report_says_where_it_wrote(tmp_path):
    page = tmp_path / "r.html"
    done = run("check", LOWER, "--report", page)
    assert f"wrote {page}" in done.stdout and page.is_file()
    done = run("check", LOWER, "--report", page, "--json")
    json.loads(done.stdout)  # the JSON alone on stdout
    assert f"wrote {page}" in done.stderr


def test_design_files_write_values_without_conversion_noise(lower_axis):
    from feeddrive.io.designfile import design_toml

    text = design_toml(with_values(lower_axis, {"screw.length": "700 mm"}))
    import tomllib

    assert "length = 0.7  # m" in text.splitlines()
    assert fd.design.parse_design(tomllib.loads(text)).screw.length == pytest.approx(
        0.7, rel=1e-15)


def test_help_lists_every_command_s_first_sentence_whole():
    """click cuts a command's short help at its first period: no "Eqs." or "Figs." there."""
    import re

    for group in ((), ("identify",), ("simulate",), ("plot",), ("catalog",)):
        out = run(*group, "--help").stdout
        listed = re.findall(r"^  (\w+)\s+(.+)$", out.split("Commands:")[-1], re.M)
        assert listed, group
        for name, text in listed:
            assert not re.search(r"\b(Eqs?|Figs?)\.$", text.strip()), (group, name, text)


def test_an_implausible_value_prints_its_warning_and_no_numpy_noise():
    """--set screw.diameter=1e300: one plausibility warning naming the key, none of numpy's
    overflow notices."""
    done = run("check", LOWER, "--set", "screw.diameter=1e300")
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "screw.diameter" in lines[0], done.stderr


def test_check_shows_a_value_in_its_bound_s_unit_too():
    """A bound written in um (or Hz) shows the value in that unit beside the SI one; a bound
    in the SI unit, a bare number or dB adds nothing."""
    from feeddrive.io.jsonout import value_as_bound

    assert value_as_bound({"value": -2.5e-06, "units": "m", "bound": "> -5 um, < 5 um"}) \
        == "-2.5 µm"
    assert value_as_bound({"value": 2 * 3.141592653589793 * 30.0, "units": "rad/s",
                           "bound": ">= 20 Hz"}) == "30 Hz"
    for row in ({"value": 0.09, "units": "V", "bound": "<= 9 V"},
                {"value": 45.0, "units": "deg", "bound": ">= 40"},
                {"value": 18.9, "units": "dB", "bound": ">= 10 dB"}):
        assert value_as_bound(row) == "", row
    table = run("check", LOWER).stdout
    row = next(line for line in table.splitlines() if "radius_error_m" in line)
    assert "µm)" in row
