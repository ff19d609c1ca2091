"""Catalogues: the shipped one loads with units and cites a source for every entry; a model
fills its section, the file's keys win, an unknown model names the nearest, and another
catalogue replaces the shipped one."""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.design.catalog import SHIPPED, load_catalog
from feeddrive.design.units import to_si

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


HIWIN = {  # model: (d, lead, ball, root [mm], C_a, C_0a [N], rigidity [N/um]) as printed
    "R20-05K4-FSC": (20, 5, 3.175, 17.32, 14900, 36400, 420),
    "R25-10K4-FSC": (25, 10, 3.969, None, 22100, 56600, 560),
    "R40-10K5-FSC": (40, 10, None, None, 63400, 184000, 1060),
    "R16-5T3-FSI": (16, 5, None, None, 7310, 13310, 110),
    "R25-10T3-FDI": (25, 10, None, None, 16430, 32650, 490),
}


def test_hiwin_screws_carry_the_makers_ratings():
    """At least 30 HIWIN nuts over 16-40 mm, each with C_a, C_0a, nut rigidity, ball and
    root diameter, citing its table; spot values against the catalogue's printed rows (the
    cross-checked rows of the maker-data file)."""
    cat = load_catalog()
    hiwin = {m: e for m, e in cat.entries["screw"].items() if m.startswith("R")}
    assert len(hiwin) >= 30
    assert {16, 20, 25, 32, 40} <= {round(e["diameter"] * 1e3) for e in hiwin.values()}
    for model, e in hiwin.items():
        for key in ("dynamic_load_rating", "nut_stiffness", "ball_diameter", "lead"):
            assert e[key] > 0, (model, key)
        assert e["nut_stiffness_rule"] in ("hiwin-single", "hiwin-preloaded"), model
        if "root_diameter" in e:
            assert e["root_diameter"] < e["diameter"], model
    assert sum("static_load_rating" in e for e in hiwin.values()) >= len(hiwin) - 1
    assert "static_load_rating" not in hiwin["R20-05K4-FDC"]  # its printed C0 is a misprint
    for model, (d, lead, ball, root, c, c0, k) in HIWIN.items():
        e = hiwin[model]
        assert e["diameter"] == pytest.approx(d * 1e-3) and e["lead"] == pytest.approx(lead * 1e-3)
        for key, value, scale in (("ball_diameter", ball, 1e-3), ("root_diameter", root, 1e-3),
                                  ("dynamic_load_rating", c, 1.0),
                                  ("static_load_rating", c0, 1.0), ("nut_stiffness", k, 1e6)):
            if value is not None:
                assert e[key] == pytest.approx(value * scale, rel=1e-12), (model, key)
    text = SHIPPED.read_text()
    for head in (h for h in text.splitlines() if h.startswith("[[screw]]  # HIWIN")):
        assert re.search(r"[Tt]able.*p\. \d+", head) and "row: " in head, head
    # double nuts are stated at a 10 % preload, and carry it
    for model in ("R25-10K4-FDC", "R25-10T3-FDI"):
        e = hiwin[model]
        assert e["preload"] == pytest.approx(0.1 * e["dynamic_load_rating"])
        assert e["nut_stiffness_rule"] == "hiwin-preloaded"


def test_a_hiwin_screw_gives_life_and_static_safety(lower_axis):
    """Issue 9's NaNs are gone for a rated screw: life, static safety and DN on its data,
    K_nt by the maker's rule (Eq. 5 with the rule's K_nt)."""
    import math

    d = with_values(lower_axis, {"screw.model": "R25-10K4-FSC",
                                 "screw.dn_limit": "70000 mm*rpm"})
    ds = fd.evaluate(d)
    assert math.isfinite(ds.life_h.item()) and ds.life_h.item() > 0
    assert ds.static_safety.item() == pytest.approx(56600 / ds.max_axial_load_n.item(), rel=1e-12)
    f_m = ds.mean_axial_load_n.item()
    k_nut = 0.8 * 560e6 * (f_m / (0.28 * 22100)) ** (1 / 3)
    k_screw = math.pi * 206e9 * 0.025**2 / (4 * 0.7)
    k_l = 1 / (1 / k_screw + 1 / k_nut + 1 / (2 * d.screw.support_stiffness))
    assert ds.axial_stiffness_n_per_m.item() == pytest.approx(k_l, rel=1e-12)
    double = with_values(lower_axis, {"screw.model": "R25-10K4-FDC"})
    k_pre = 0.8 * double.screw.nut_stiffness  # at the table's own 10 % preload
    k_l = 1 / (1 / k_screw + 1 / k_pre + 1 / (2 * double.screw.support_stiffness))
    assert fd.evaluate(double).axial_stiffness_n_per_m.item() == pytest.approx(k_l, rel=1e-12)
    twice = with_values(double, {"screw.preload": 2 * double.screw.preload})
    assert fd.evaluate(twice).axial_stiffness_n_per_m.item() > k_l  # more preload, stiffer


def test_optimize_chooses_among_rated_screws(lower_axis):
    """The optimiser picks HIWIN nuts as it picks motors: every front design's life is what
    the design file with that model gives."""
    models = ["R20-05K4-FSC", "R25-10K4-FSC", "R32-10K5-FSC ball 3.969", "R40-10K5-FSC"]
    _front_is_what_its_files_give(lower_axis, "screw.model", models,
                                  ["life_h:max", "bandwidth_rad_s:max"], pop=12,
                                  evaluations=240, seed=4)


def _front_is_what_its_files_give(lower_axis, key, models, objectives, **run):
    """Optimise over ``key``'s ``models`` and K_p: every front design's objectives are what the
    design file with that model and K_p gives."""
    from feeddrive.optimization import run_optimization

    vary = {key: models, "controller.kp": (40, 300, "log")}
    front = run_optimization(lower_axis, vary, objectives, **run).front
    assert front.sizes["design"] >= 1
    for i in range(front.sizes["design"]):
        model = str(front[key].values[i])
        assert model in models
        ds = fd.evaluate(fd.load_design(LOWER, {key: model, "controller.kp": float(
            front["controller.kp"].values[i])}))
        for metric in (o.split(":")[0] for o in objectives):
            assert front[metric].values[i] == pytest.approx(ds[metric].item(), rel=1e-9), \
                (model, metric)


# --- the makers' motors, converted from the maker-data file ---------------------------------

MAKER_DATA = Path(__file__).parent / "data" / "servo_motors.toml"  # ../shared/data's, as filed
KGF_CM = 0.0980665  # N m per kgf cm, exactly (TECO's and Mitsubishi's own footnote)


def _comments(text: str) -> dict[tuple[str, str], str]:
    """(model, key) -> the comment beside the key in the maker-data file."""
    out, model = {}, None
    for line in text.splitlines():
        m = re.match(r'^(\w+)\s*=\s*"([^"]*)"\s*(?:#\s*(.*))?$', line)
        if not m:
            continue
        if m[1] == "model":
            model = m[2]
        out[(model, m[1])] = m[3] or ""
    return out


def _printed(comment: str, unit: str) -> float | None:
    m = re.search(r"printed (?:\w+ )?\{?([\d.]+)\}? " + re.escape(unit), comment)
    return float(m[1]) if m else None


def test_every_usable_maker_motor_is_converted_to_feeddrives_meaning():
    """Each usable motor of the maker-data file is in the shipped catalogue under its maker,
    each value its printed original times the stated factor: inertia, torques and speed as
    printed; K_t per A rms; the resistance per phase (a line-line value halved, a basis the
    page does not state left out); K_emf sqrt 3 times the line-line rms constant."""
    text = MAKER_DATA.read_text()
    rows = [r for r in tomllib.loads(text)["motor"] if r.get("usable")]
    notes = _comments(text)
    cat = load_catalog()
    assert len(rows) == 32
    assert {cat.makers["motor"][r["model"]] for r in rows} == {
        "Mitsubishi Electric", "TECO", "Bosch Rexroth", "Siemens"}
    for r in rows:
        model, e = r["model"], cat.entry("motor", r["model"])
        assert cat.makers["motor"][model] == r["maker"]
        for key in ("inertia", "torque_constant", "rated_torque", "peak_torque", "max_speed"):
            unit = {"inertia": "kg*m^2", "torque_constant": "N*m/A",
                    "max_speed": "rad/s"}.get(key, "N*m")
            assert e[key] == pytest.approx(to_si(r[key], unit, key), rel=1e-12), (model, key)
        inertia_cm2 = _printed(notes[(model, "inertia")], "kg.cm^2")
        if inertia_cm2 is not None:  # Mitsubishi's kg cm^2
            assert e["inertia"] == pytest.approx(inertia_cm2 * 1e-4, rel=1e-12), model
        kt_kgf = _printed(notes[(model, "torque_constant")], "kgf.cm/Arms")
        if kt_kgf is not None:  # Mitsubishi's kgf cm per A rms
            assert e["torque_constant"] == pytest.approx(kt_kgf * KGF_CM, rel=1e-7), model
        if "torque_constant_per_A_peak" in r and r["maker"] == "Bosch Rexroth":
            crest = to_si(r["torque_constant_per_A_peak"], "N*m/A", model)  # footnote 1
            assert e["torque_constant"] == pytest.approx(crest * math.sqrt(2), rel=1e-6)
        r_note = notes[(model, "resistance")]
        printed_r = to_si(r["resistance"], "ohm", model)
        if "not stated" in r_note:
            assert "resistance" not in e, model
        elif "line-line" in r_note or "between terminals" in r_note:
            assert e["resistance"] == pytest.approx(printed_r / 2, rel=1e-12), model
        else:
            assert "phase" in r_note, model
            assert e["resistance"] == pytest.approx(printed_r, rel=1e-12), model
        if "not stated" in notes[(model, "back_emf_constant")]:
            assert "back_emf_constant" not in e, model
        else:
            k_e = float(r["back_emf_constant"].split()[0]) * 60 / (2 * math.pi * 1000)
            assert e["back_emf_constant"] == pytest.approx(math.sqrt(3) * k_e, rel=1e-6), model
            # a physical identity: a lossless winding's K_emf is its K_t (power in = out);
            # the makers' values differ by their temperatures and saturation, by < 10 %
            assert e["back_emf_constant"] / e["torque_constant"] == pytest.approx(1, abs=0.1)


def test_catalog_list_filters_by_maker():
    r = run_cli("catalog", "list", "--maker", "mitsubishi", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out["motor"]) == 19 and out["screw"] == {}
    assert {e["maker"] for e in out["motor"].values()} == {"Mitsubishi Electric"}
    r = run_cli("catalog", "list", "--kind", "motor", "--maker", "Rexroth")
    assert r.returncode == 0 and "MHP093A-024" in r.stdout and "SGMSH-10A" not in r.stdout
    r = run_cli("catalog", "list", "--maker", "fanuc")
    assert r.returncode == 2 and "--maker" in r.stderr and "Siemens" in r.stderr
    assert "Traceback" not in r.stderr
    r = run_cli("catalog", "list", "--json")
    makers = {e.get("maker") for e in json.loads(r.stdout)["motor"].values()}
    assert makers == {"Yaskawa", "Mitsubishi Electric", "TECO", "Bosch Rexroth", "Siemens"}


def test_a_switched_motor_keeps_nothing_of_the_last(lower_axis):
    """A motor whose entry lacks a resistance (TECO's) does not inherit the last motor's."""
    d = with_values(lower_axis, {"motor.model": "HC52"})
    assert d.motor.resistance == pytest.approx(1.44)
    e = with_values(d, {"motor.model": "JSMA-PMB10"})
    assert e.motor.resistance is None and e.motor.back_emf_constant == 0.0
    assert e.motor.inertia == pytest.approx(6.26e-4)
    f = fd.load_design(LOWER, {"motor.model": "JSMA-PMB10", "motor.resistance": "0.6 ohm"})
    assert f.motor.resistance == pytest.approx(0.6)


def test_optimize_chooses_motors_across_makers(lower_axis):
    """--vary motor.model over five makers: every front design's values are what the design
    file with that model gives."""
    models = ["SGMSH-10A", "HC52", "JSMA-PMC10", "MHD041A-144", "1FT7044-AK7"]
    _front_is_what_its_files_give(lower_axis, "motor.model", models,
                                  ["rms_torque_ratio:min", "bandwidth_rad_s:max"], pop=10,
                                  evaluations=120, seed=3)
