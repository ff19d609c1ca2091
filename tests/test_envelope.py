"""The axis over its travel and payload (``[envelope]``): K_bs(x) of each mounting against the
springs' closed forms, the worst case against point-by-point evaluations by an independent
model (python-control, tests/reference.py), where check says the worst lies, and bad input.

The independent points: each envelope point becomes a design of its own whose K_eq is
written by hand from the stiffness chain (Eqs. 3-6 with K_bs(x), K_theta,bs(x)) into
``measured.equivalent_stiffness``, its payload into ``operation.payload``; tests/reference.py
then assembles, discretises and searches that loop with python-control and a dense grid.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.analysis.envelope import LOOP_METRICS, WORST, worst_over
from feeddrive.design import with_values

from conftest import EXAMPLES
from reference import Reference

LOWER = EXAMPLES / "xy_table_lower_axis.toml"
D, L, E, G = 0.025, 0.7, 206e9, 79.3e9   # the lower axis' screw
K_NT, K_SB, K_CP = 400e6, 750e6, 1e4
R, ETA = 0.01 / (2 * math.pi), 0.9


def _chain(k_bs, x):
    """K_l and K_eq of the lower axis by hand: screw (K_bs at x), nut and two bearing sets in
    series; torsion over x in series with the coupling (Eq. 3); Eq. 6."""
    k_l = 1 / (1 / k_bs + 1 / K_NT + 1 / (2 * K_SB))
    k_theta = 1 / (32 * x / (math.pi * G * D**4) + 1 / K_CP)
    return k_l, 1 / (R**2 / (ETA * k_theta) + 1 / k_l)


@pytest.mark.parametrize("mounting", ["fixed-fixed", "fixed-supported", "fixed-free",
                                      "supported-supported"])
def test_screw_stiffness_at_the_ends_and_the_middle(lower_axis, mounting):
    """fixed-fixed: the spans x and L - x in parallel, A E / x + A E / (L - x), 4 A E / L at
    the middle; thrust at the motor end only: A E / x. On the root diameter where given."""
    root = 0.021
    xs = [0.001, L / 2, L - 0.001]
    design = with_values(lower_axis, {"screw.mounting": mounting, "screw.root_diameter": root,
                                      "envelope.nut_positions": xs})
    ds = fd.evaluate(design, envelope="points")
    ae = math.pi * root**2 / 4 * E
    for i, x in enumerate(xs):
        k_bs = ae / x + ae / (L - x) if mounting == "fixed-fixed" else ae / x
        k_l, _ = _chain(k_bs, x)
        assert ds.axial_stiffness_n_per_m.values[i] == pytest.approx(k_l, rel=1e-12)
    if mounting == "fixed-fixed":
        middle = 1 / (1 / (4 * ae / L) + 1 / K_NT + 1 / (2 * K_SB))
        assert ds.axial_stiffness_n_per_m.values[1] == pytest.approx(middle, rel=1e-12)
    else:  # the far end is Part I's point, on the root diameter
        far = 1 / (1 / (ae / (L - 0.001)) + 1 / K_NT + 1 / (2 * K_SB))
        assert ds.axial_stiffness_n_per_m.values[2] == pytest.approx(far, rel=1e-12)


def test_without_an_envelope_nothing_changes(lower_axis):
    """Part I's point: no envelope, and "points" asks for nothing more."""
    one, points = fd.evaluate(lower_axis), fd.evaluate(lower_axis, envelope="points")
    assert "envelope" not in points.dims
    for key in ("loop_phase_margin_deg", "bandwidth_rad_s", "axial_stiffness_n_per_m"):
        assert points[key].item() == pytest.approx(one[key].item(), rel=1e-12)
    k_l, k_eq = _chain(math.pi * D**2 / 4 * E / L, L)
    assert one.axial_stiffness_n_per_m.item() == pytest.approx(k_l, rel=1e-12)
    assert one.equivalent_stiffness_n_per_m.item() == pytest.approx(k_eq, rel=1e-12)


ENVELOPE = {"envelope.nut_positions": "50 mm:650 mm:3", "envelope.payloads": ["0 kg", "45 kg"]}


def _reference_point(design, x, payload):
    """One envelope point as a design of its own, K_eq from the hand-written chain."""
    k_bs = math.pi * D**2 / 4 * E * L / (x * (L - x))  # fixed-fixed
    _, k_eq = _chain(k_bs, x)
    return with_values(design, {"measured.equivalent_stiffness": k_eq,
                                "operation.payload": payload})


def test_the_worst_case_agrees_with_an_independent_model_point_by_point(lower_axis):
    """Every point's margins and bandwidth by python-control and a dense grid; the worst of
    them is fd.evaluate's value, to 1e-6, certified, and at the point check names."""
    design = with_values(lower_axis, ENVELOPE)
    worst, where = fd.analysis.evaluation.evaluate_envelope(design)
    assert bool(worst.certified) and bool(worst.stable)
    refs = []
    for x in (0.05, 0.35, 0.65):
        for m in (0.0, 45.0):
            ref = Reference(_reference_point(lower_axis, x, m))
            margins = ref.margins("L")
            modulus = ref.extremum(lambda th, r=ref: np.abs(1 + r.responses(th)["L"]))
            refs.append(dict(x=x, m=m, pm=margins["pm"], gm=margins["gm"], mm=modulus,
                             bw=ref.bandwidth()))
    for key, name in (("loop_phase_margin_deg", "pm"), ("loop_gain_margin_db", "gm"),
                      ("modulus_margin", "mm"), ("bandwidth_rad_s", "bw")):
        least = min(refs, key=lambda r, n=name: r[n])
        assert worst[key].item() == pytest.approx(least[name], rel=1e-6), key
        assert where[key] == {"nut_position_m": pytest.approx(least["x"]),
                              "payload_kg": least["m"]}, key
    # the nut near the motor-side bearing, the screw stiffest, is the worst for the margins
    assert where["loop_phase_margin_deg"]["nut_position_m"] == pytest.approx(0.05)
    assert worst.loop_phase_margin_deg.item() < fd.evaluate(lower_axis).loop_phase_margin_deg - 15


def test_worst_over_is_the_reduction_of_the_points(lower_axis):
    """The worst case is each metric's extreme over the points dimension; crossovers come
    from their margin's point; the mechanics stay the nominal point's."""
    design = with_values(lower_axis, ENVELOPE)
    points, worst = fd.evaluate(design, envelope="points"), fd.evaluate(design)
    assert points.sizes["envelope"] == 6
    assert points.nut_position_m.values.tolist() == pytest.approx([0.05] * 2 + [0.35] * 2
                                                                   + [0.65] * 2)
    assert points.payload_kg.values.tolist() == [0.0, 45.0] * 3
    for key, how in WORST.items():
        values = points[key].values
        want = {"min": values.min(), "max": values.max(),
                "abs": values[np.argmax(np.abs(values))]}[how]
        assert worst[key].item() == pytest.approx(want, rel=1e-12), key
    at = int(np.argmin(points.loop_phase_margin_deg.values))
    assert worst.loop_gain_crossover_rad_s.item() == pytest.approx(
        points.loop_gain_crossover_rad_s.values[at], rel=1e-12)
    nominal = fd.evaluate(lower_axis)
    for key in ("natural_frequency_rad_s", "peak_torque_nm", "axial_stiffness_n_per_m"):
        assert worst[key].item() == pytest.approx(nominal[key].item(), rel=1e-12), key


def test_an_unstable_point_makes_the_design_unstable():
    """A point with no margin is the worst of every loop metric: NaN margins, stable False;
    the pole radius still the largest."""
    points = {"stable": np.array([[True, False, True]]),
              "certified": np.array([[True, True, False]]),
              "pole_radius": np.array([[0.99, 1.01, 0.98]])}
    for key in LOOP_METRICS:
        if key not in points:
            points[key] = np.array([[1.0, np.nan, 3.0]])
    worst, index = worst_over(points)
    assert not worst["stable"][0] and not worst["certified"][0]
    assert math.isnan(worst["loop_phase_margin_deg"][0])
    assert worst["pole_radius"][0] == 1.01 and index["stable"][0] == 1


def test_a_payload_only_envelope_is_the_payloads_as_designs(lower_axis):
    """Without nut positions, each point is the design with that operation.payload."""
    design = with_values(lower_axis, {"envelope.payloads": [0.0, 30.0, 60.0]})
    points = fd.evaluate(design, envelope="points")
    for i, m in enumerate((0.0, 30.0, 60.0)):
        alone = fd.evaluate(with_values(lower_axis, {"operation.payload": m}))
        for key in ("loop_phase_margin_deg", "modulus_margin", "bandwidth_rad_s"):
            assert points[key].values[i] == pytest.approx(alone[key].item(), rel=1e-9)
    assert np.isnan(points.nut_position_m.values).all()


def test_a_sweep_holds_the_envelope_at_every_design(lower_axis):
    """A grid over K_p with an envelope: each grid point is its own worst case."""
    design = with_values(lower_axis, ENVELOPE)
    grid = fd.sweep(design, {"controller.kp": [80.0, 120.0]})
    for i, kp in enumerate((80.0, 120.0)):
        one = fd.evaluate(with_values(design, {"controller.kp": kp}))
        assert grid.loop_phase_margin_deg.values[i] == pytest.approx(
            one.loop_phase_margin_deg.item(), rel=1e-9)


def test_check_names_the_worst_point(tmp_path):
    """check --json: envelope_worst per loop metric and worst_at on each loop row; the table
    prints the point."""
    text = LOWER.read_text().replace("[requirements]", '[envelope]\nnut_positions = '
                                     '["50 mm", "350 mm", "650 mm"]\npayloads = "0 kg:45 kg:2"'
                                     '\n\n[requirements]')
    file = tmp_path / "envelope.toml"
    file.write_text(text)
    done = run_cli("check", file, "--json")
    out = json.loads(done.stdout)
    assert out["envelope_worst"]["loop_phase_margin_deg"] == {"nut_position_m": 0.05,
                                                               "payload_kg": 0.0}
    row = next(r for r in out["requirements"] if r["metric"] == "loop_phase_margin_deg")
    assert row["worst_at"] == out["envelope_worst"]["loop_phase_margin_deg"]
    assert not row["pass"] and done.returncode == 1
    assert "worst_at" not in next(r for r in out["requirements"]
                                  if r["metric"] == "inertia_ratio")
    table = run_cli("check", file)
    assert "x = 50 mm, 0 kg" in table.stdout


@pytest.mark.parametrize(("section", "key"), [
    ('nut_positions = ["800 mm"]', "envelope.nut_positions"),
    ('nut_positions = "0 mm:700 mm:3"', "envelope.nut_positions"),
    ('payloads = ["-5 kg"]', "envelope.payloads"),
    ("payloads = []", "envelope"),
    ('payloads = "0 kg:45 kg:many"', "envelope.payloads"),
])
def test_bad_envelopes_are_one_line_naming_the_key(tmp_path, section, key):
    file = tmp_path / "bad.toml"
    file.write_text(LOWER.read_text().replace("[requirements]",
                                              f"[envelope]\n{section}\n\n[requirements]"))
    done = run_cli("check", file)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0], done.stderr


def test_a_varied_screw_shorter_than_a_nut_position_names_it(lower_axis):
    design = with_values(lower_axis, {"envelope.nut_positions": ["600 mm"]})
    with pytest.raises(fd.DesignError, match="envelope.nut_positions"):
        fd.evaluate(design, vary={"screw.length": ["800 mm", "500 mm"]})
    with pytest.raises(fd.DesignError, match="envelope.nut_positions"):
        fd.evaluate(design, vary={"envelope.nut_positions": [0.1]})


def test_optimize_holds_the_requirements_at_the_worst_point(lower_axis):
    """The optimiser on a file with an envelope: every feasible front design passes its
    requirements over the envelope, its front values are its worst case, and the nominal
    optimum, evaluated over the same envelope, does not pass."""
    from feeddrive.analysis.requirements import check
    from feeddrive.optimization import run_optimization

    envelope = {"envelope.nut_positions": "150 mm:550 mm:3", "envelope.payloads": [0, 60]}
    vary = {"controller.kp": (30, 400, "log"), "controller.kv": (20, 600, "log"),
            "controller.tau_vi": (0.005, 0.05, "log"), "screw.model": ["16x5", "25x10"]}
    robust = run_optimization(with_values(lower_axis, envelope), vary,
                              ["bandwidth_rad_s:max"], pop=24, evaluations=480, seed=3)
    assert robust.best is not None
    assert robust.best.envelope is not None
    verdict = check(robust.best)
    assert bool(verdict.all_passed)
    again = fd.evaluate(robust.best)
    assert again.bandwidth_rad_s.item() == pytest.approx(
        float(robust.front.bandwidth_rad_s.max()), rel=1e-9)
    nominal = run_optimization(lower_axis, vary, ["bandwidth_rad_s:max"], pop=24,
                               evaluations=480, seed=3)
    assert not bool(check(with_values(nominal.best, envelope)).all_passed)


def test_the_envelope_map_marks_the_least_point(lower_axis):
    """The map holds every point's value at its (x, payload) cell and marks the least."""
    import matplotlib.pyplot as plt

    from feeddrive.plot import envelope_map

    points = fd.evaluate(with_values(lower_axis, ENVELOPE), envelope="points")
    fig, ax = plt.subplots()
    mesh, marker = envelope_map(points, "modulus_margin", ax)
    cells = np.asarray(mesh.get_array()).reshape(2, 3)  # payloads x positions
    assert cells[1, 0] == pytest.approx(points.modulus_margin.values[1])  # 50 mm, 45 kg
    least = int(np.argmin(points.modulus_margin.values))
    assert marker.get_xdata()[0] == pytest.approx(points.nut_position_m.values[least] * 1e3)
    assert marker.get_ydata()[0] == points.payload_kg.values[least]
    plt.close(fig)
    with pytest.raises(fd.DesignError, match="envelope"):
        envelope_map(fd.evaluate(lower_axis), "modulus_margin", ax)


def test_an_absent_section_reads_none(lower_axis):
    """Design.get of a key in a section the design leaves out (no [envelope], no [drive])."""
    assert lower_axis.get("drive.notch_frequency") is None
    assert lower_axis.get("envelope.payloads") is None
    assert with_values(lower_axis, {"envelope.payloads": [1.0]}).get("envelope.payloads") == (1.0,)
