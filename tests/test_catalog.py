"""Catalogues: the shipped one loads with units and cites a source for every entry; a model
fills its section, the file's keys win, an unknown model names the nearest, and another
catalogue replaces the shipped one."""

from __future__ import annotations

import json
import re

import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.design.catalog import SHIPPED, load_catalog

from conftest import EXAMPLES

LOWER = EXAMPLES / "xy_table_lower_axis.toml"


def test_every_shipped_entry_cites_its_datasheet():
    lines = SHIPPED.read_text().splitlines()
    heads = [line for line in lines if line.startswith("[[")]
    assert heads and all(re.match(r"^\[\[(motor|screw)\]\]\s+#\s*\S.{20,}", h) for h in heads)
    cat = load_catalog()
    assert len(cat.entries["motor"]) >= 12 and len(cat.entries["screw"]) >= 10
    families = {m.split("-")[0] for m in cat.entries["motor"]}
    assert len(families) >= 2
    diameters = {round(e["diameter"] * 1e3) for e in cat.entries["screw"].values()}
    assert {16, 20, 25, 32, 40} <= diameters


def test_units_are_read():
    cat = load_catalog()
    m = cat.entry("motor", "SGMSH-10A")
    # the Sigma II manual's table: 1.74 x 10^-4 kg m^2, 0.636 N m/Arms, 9.54 N m
    assert m["inertia"] == pytest.approx(1.74e-4)
    assert m["torque_constant"] == pytest.approx(0.636)
    assert m["peak_torque"] == pytest.approx(9.54)
    assert m["max_speed"] == pytest.approx(5000 * 2 * 3.141592653589793 / 60)
    assert m["rated_torque"] == pytest.approx(3.18)
    assert cat.entry("screw", "32x10") == {"diameter": pytest.approx(0.032),
                                          "lead": pytest.approx(0.010)}


def test_a_model_fills_its_section_and_the_file_wins(tmp_path):
    text = LOWER.read_text().replace('model = "SGMSH-10A"', 'model = "SGM7A-20A"\n'
                                     'peak_torque = "15 N*m"\ntorque_constant = "0.636 N*m/A"', 1)
    path = tmp_path / "d.toml"
    path.write_text(text)
    d = fd.load_design(path)
    assert d.motor.inertia == pytest.approx(2.47e-4)  # from the catalogue
    assert d.motor.rated_torque == pytest.approx(6.36)
    assert d.motor.peak_torque == pytest.approx(15.0)  # the file's own
    assert d.motor.torque_constant == pytest.approx(0.636)  # the file's own
    # switching the model later takes the new model's values, but not over explicit ones
    e = with_values(d, {"motor.model": "SGM7J-08A", "motor.peak_torque": 7.0})
    assert e.motor.inertia == pytest.approx(1.59e-4) and e.motor.peak_torque == 7.0
    assert fd.evaluate(e).motor_side_inertia_kg_m2.item() < fd.evaluate(d).motor_side_inertia_kg_m2.item()


def test_an_unknown_model_names_the_nearest(lower_axis):
    with pytest.raises(fd.DesignError, match=r"motor.model.*nearest: .*SGM7J-08A"):
        with_values(lower_axis, {"motor.model": "SGM7J-80A"})
    with pytest.raises(fd.DesignError, match=r"screw.model"):
        fd.load_design(LOWER, {"screw.model": "25x7"})


def test_another_catalogue_replaces_the_shipped_one(tmp_path):
    own = tmp_path / "own.toml"
    own.write_text('[[motor]]  # our test bench motor, measured\nmodel = "BENCH-1"\n'
                   'inertia = "3e-4 kg*m^2"\ntorque_constant = "0.7 N*m/A"\n'
                   'rated_torque = "4 N*m"\n')
    text = LOWER.read_text().replace('model = "SGMSH-10A"', 'model = "BENCH-1"', 1)
    design = tmp_path / "d.toml"
    design.write_text('catalog = "own.toml"\n' + text)
    d = fd.load_design(design)  # the file's catalogue, relative to the file
    assert d.motor.inertia == pytest.approx(3e-4) and d.motor.torque_constant == 0.7
    plain = tmp_path / "plain.toml"
    plain.write_text(text)
    with pytest.raises(fd.DesignError, match="BENCH-1"):
        fd.load_design(plain)  # not in the shipped catalogue
    assert fd.load_design(plain, catalog=own).motor.rated_torque == 4.0
    # and the CLI's --catalog
    r = run_cli("evaluate", plain, "--catalog", own, "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["motor_side_inertia_kg_m2"] > 3e-4


@pytest.mark.parametrize(("text", "words"), [
    ('[[motor]]\nmodel = "A"\ninertia = "3 kg"\n', "inertia"),
    ('[[motor]]\nmodel = "A"\ninertai = "3e-4 kg*m^2"\n', "did you mean 'inertia'"),
    ('[[motor]]\ninertia = "3e-4 kg*m^2"\n', "model name"),
    ('[[gearbox]]\nmodel = "A"\n', "gearbox"),
])
def test_bad_catalogues_are_named(tmp_path, text, words):
    path = tmp_path / f"c{abs(hash(text))}.toml"
    path.write_text(text)
    with pytest.raises(fd.DesignError) as info:
        load_catalog(str(path))
    assert words in str(info.value) and str(path) in str(info.value)


def test_catalog_list_cli():
    r = run_cli("catalog", "list", "--kind", "motor", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert "screw" not in out and out["motor"]["SGM7J-04A"]["rated_torque"] == pytest.approx(1.27)
    r = run_cli("catalog", "list")
    assert r.returncode == 0 and "SGMSH-10A" in r.stdout and "32x10" in r.stdout
