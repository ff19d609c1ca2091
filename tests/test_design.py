"""The design file: units, defaults, dotted keys and messages for bad input."""

from __future__ import annotations

import math

import pytest

import feeddrive as fd
from feeddrive.design import key_info, parse_assignment, with_values
from feeddrive.design.schema import bounds

from conftest import EXAMPLES

LOWER = (EXAMPLES / "xy_table_lower_axis.toml").read_text()


def write(tmp_path, text, name="d.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_units_are_converted_to_si(lower_axis):
    assert lower_axis.screw.diameter == pytest.approx(0.025)
    assert lower_axis.screw.nut_stiffness == pytest.approx(400e6)
    assert lower_axis.motor.max_speed == pytest.approx(5000 * 2 * math.pi / 60)
    assert lower_axis.operation.feed == pytest.approx(3.0 / 60)
    assert lower_axis.controller.sampling_period == pytest.approx(5e-4)
    assert lower_axis.get("controller.kp") == 100.0


def test_table_mass_from_dimensions(tmp_path):
    text = LOWER.replace('mass = "80 kg"', 'density = "7850 kg/m^3"')
    d = fd.load_design(write(tmp_path, text))
    ds = fd.evaluate(d)
    mass = 7850 * 0.3 * 0.3 * 0.04
    j_eq = ds.motor_side_inertia_kg_m2.item() + mass * (0.01 / (2 * math.pi)) ** 2
    # Eq. 29 with the computed mass: tau = J_eq a / R
    assert ds.required_torque_nm.item() == pytest.approx(j_eq * 2.0 / (0.01 / (2 * math.pi)))


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        ("diameter = ", "diamter = ", "screw.diamter", "did you mean 'screw.diameter'"),
        ('lead = "10 mm"', "", "screw.lead", "missing required key"),
        ('lead = "10 mm"', 'lead = "10 kg"', "screw.lead", "dimension"),
        ('diameter = "25 mm"', 'diameter = "-25 mm"', "screw.diameter", "> 0"),
        ('diameter = "25 mm"', "diameter = 0", "screw.diameter", "> 0"),
        ('diameter = "25 mm"', "diameter = nan", "screw.diameter", "finite"),
        ("efficiency = 0.9", "efficiency = 1.2", "screw.efficiency", "<= 1"),
        ('mass = "80 kg"', "", "table.mass", "missing required key"),
        ('integrator = "lag"', 'integrator = "pid"', "controller.integrator", "lag"),
        ("[motor]", "[motr]", "motr", "did you mean 'motor'"),
    ],
)
def test_bad_values_name_the_key(tmp_path, old, new, key, words):
    assert old in LOWER
    path = write(tmp_path, LOWER.replace(old, new, 1))
    with pytest.raises(fd.DesignError) as info:
        fd.load_design(path)
    assert key in str(info.value)
    assert words in str(info.value)


@pytest.mark.parametrize(("text", "words"), [("", "empty"), ("screw = [1, 2", "TOML"),
                                             ("\n\n  \n", "empty")])
def test_bad_files(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises(fd.DesignError) as info:
        fd.load_design(path)
    assert str(path) in str(info.value) and words in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(fd.DesignError, match="no such file"):
        fd.load_design(tmp_path / "absent.toml")


def test_overrides_and_assignments(lower_axis):
    assert parse_assignment("screw.lead=16mm") == ("screw.lead", "16mm")
    assert parse_assignment("controller.kp = 150") == ("controller.kp", 150)
    with pytest.raises(fd.DesignError, match="did you mean 'controller.kp'"):
        parse_assignment("controller.kpp=1")
    d = with_values(lower_axis, {"screw.lead": "16 mm", "controller.integrator": "pi"})
    assert d.screw.lead == pytest.approx(0.016) and d.controller.integrator == "pi"
    with pytest.raises(fd.DesignError, match="controller.kv"):
        with_values(lower_axis, {"controller.kv": -1.0})


def test_every_key_is_listed():
    keys = fd.design_keys()
    assert "screw.diameter" in keys and "controller.computation_delay" in keys
    assert len(keys) == len(set(keys))


# --- schema-driven: every key the schema knows, a bad value built from the schema itself ------

def _bad_values(key: str) -> list:
    """Values that break ``key``'s own constraints: past each bound, a wrong dimension, a
    choice or flag it does not take."""
    import typing

    unit, field = key_info(key)
    out = []
    for op, bound in bounds(key):
        if op in (">", ">="):
            out.append(bound - 1.0 - abs(bound) if op == ">=" else bound - abs(bound) - 0.5)
        else:
            out.append(bound + 1.0 + abs(bound))
    if unit is not None:
        out.append("3 kg*s^5" if unit else "3 m")  # no key has this dimension
        out.append(float("inf"))
    elif field.annotation is bool:
        out.append("maybe")
    elif typing.get_origin(field.annotation) is typing.Literal:
        out.append("no-such-choice")
    elif key.endswith(".model"):  # a catalogue model
        out.append("NO-SUCH-MODEL")
    elif key == "motor.peak_torque_curve":  # falling speeds, a single point, a bad unit
        out += [[["2000 rpm", "3 N*m"], ["1000 rpm", "3 N*m"]], [["0 rpm", "3 N*m"]],
                [["0 rpm", "3 kg"], ["10 rpm", "3 N*m"]]]
    elif key == "operation.load_spectrum":  # shares short of 100 %, a length, a pair
        out += [[["2000 N", "100 rpm", "40 %"]], [["2 m", "100 rpm", "100 %"]], [[1.0, 2.0]]]
    elif key == "envelope.nut_positions":  # past the screw's end, at 0, a mass, a bad range
        out += [["2 m"], ["0 mm", "100 mm"], ["3 kg"], "50 mm:650 mm:x", "50 mm:650 mm:0"]
    elif key == "envelope.payloads":  # negative, a length
        out += [["-1 kg"], [0.0, -5.0], ["3 m"], "0 kg:45 kg:-2"]
    elif key == "operation.moves":  # a move of no length, a negative dwell, an unknown key
        out += [[{"move_length": 0.0}], [{"move_length": 0.1, "dwell": -1.0}],
                [{"move_length": 0.1, "speed": 1.0}]]
    return out


SCHEMA_CASES = [(k, v) for k in fd.design_keys() for v in _bad_values(k)]


def test_every_constrained_key_has_a_case():
    keys = {k for k, _ in SCHEMA_CASES}
    untested = [k for k in fd.design_keys() if k not in keys and k != "name"]
    # only free-form keys without bounds remain (none today)
    assert untested == [], untested
    assert len(SCHEMA_CASES) > 2 * len(fd.design_keys())


@pytest.mark.parametrize(("key", "value"), SCHEMA_CASES, ids=lambda v: str(v))
def test_schema_built_bad_values_name_their_key(lower_axis, key, value):
    with pytest.raises(fd.DesignError) as info:
        with_values(lower_axis, {key: value})
    assert key in str(info.value)
    # the same value through the CLI's --set path, and as a varied value of a batch
    with pytest.raises(fd.DesignError) as info:
        fd.load_design(EXAMPLES / "xy_table_lower_axis.toml", {key: value})
    assert key in str(info.value)
    unit, _ = key_info(key)
    if key != "controller.computation_delay":  # a count, not varied (the loop's order)
        with pytest.raises(fd.DesignError) as info:
            fd.evaluate(lower_axis, vary={key: [value]})
        assert key in str(info.value)


def test_the_design_file_page_lists_every_key():
    doc = (EXAMPLES.parents[2] / "docs" / "design-file.md").read_text()
    missing = [k for k in fd.design_keys() if f"`{k}`" not in doc]
    assert missing == [], missing
    for key in fd.design_keys():  # the unit the page states is the schema's
        unit, _ = key_info(key)
        row = next(line for line in doc.splitlines() if line.startswith(f"| `{key}` |"))
        if unit is not None:
            assert row.split("|")[2].strip() == (unit or "1"), key


def test_hertz_is_a_cycle_per_second_for_angular_speeds(lower_axis):
    # pint alone takes 1 Hz as 1 rad/s; an angular speed in Hz must gain its 2 pi
    d = with_values(lower_axis, {"motor.max_speed": "80 Hz"})
    assert d.motor.max_speed == pytest.approx(2 * math.pi * 80)
    assert with_values(lower_axis, {"motor.max_speed": "4800 rpm"}).motor.max_speed == \
        pytest.approx(d.motor.max_speed)


# --- values no feed drive has --------------------------------------------------------------

@pytest.mark.parametrize(("key", "value", "hint"), [
    ("screw.diameter", 25, "did you mean 25 mm?"),
    ("controller.sampling_period", 0.5, "did you mean 0.5 ms?"),
    ("operation.circle_radius", 25, "did you mean 25 mm?"),
    ("screw.nut_stiffness", 400, "did you mean 400 N/um?"),
    ("motor.max_speed", 5000, "did you mean 5000 rpm?"),
])
def test_a_unit_slip_is_warned_about_and_strict_refuses_it(key, value, hint):
    path = EXAMPLES / "xy_table_lower_axis.toml"
    with pytest.warns(UserWarning, match=hint) as caught:
        d = fd.load_design(path, {key: value})
    assert key in str(caught[0].message)
    assert d.get(key) == value  # a bare number is SI, and it is kept
    with pytest.raises(fd.DesignError, match=hint) as info:
        fd.load_design(path, {key: value}, strict=True)
    assert info.value.where.endswith(key)


def test_the_bundled_examples_are_plausible():
    import warnings

    for name in ("xy_table_lower_axis.toml", "xy_table_upper_axis.toml"):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            fd.load_design(EXAMPLES / name, strict=True)


def test_plausible_ranges_name_real_keys_with_units():
    from feeddrive.design.plausible import PLAUSIBLE, suggest_unit
    from feeddrive.design.schema import key_info

    for key, (low, high) in PLAUSIBLE.items():
        unit, _ = key_info(key)
        assert unit is not None and low < high, key
    assert suggest_unit(25.0, "m", 3e-3, 0.25) == "25 mm"
    assert suggest_unit(1e9, "m", 3e-3, 0.25) is None  # no slip explains it: no guess


def test_rev_per_min_is_a_speed():
    d = fd.load_design(EXAMPLES / "xy_table_lower_axis.toml", {"motor.max_speed": "5000 rev/min"})
    assert d.motor.max_speed == pytest.approx(5000 * 2 * math.pi / 60, rel=1e-12)


def test_every_missing_key_is_named_at_once(tmp_path):
    path = tmp_path / "sparse.toml"
    path.write_text('[screw]\ndiameter = "25 mm"\n[coupling]\ntorsional_stiffness = 1e4\n'
                    "[motor]\ninertia = 1e-4\n[table]\nmass = 10\n"
                    "[controller]\nsampling_period = 0.0005\n")
    with pytest.raises(fd.DesignError) as info:
        fd.load_design(path)
    for key in ("screw.lead", "screw.length", "screw.nut_stiffness", "motor.torque_constant",
                "controller.kp", "controller.kv", "controller.tau_vi"):
        assert key in info.value.problem, key
    assert info.value.where.endswith("screw.lead")
