"""The duty cycle in time (fd.duty_cycle), its figures, and `feeddrive check --report`: a
self-contained HTML page, opened in a real browser."""

from __future__ import annotations

import json
import math
import re
import shutil

import numpy as np
import pytest
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.plot import motion_profile, torque_speed

from conftest import EXAMPLES

LOWER = EXAMPLES / "xy_table_lower_axis.toml"
CHROMIUM = shutil.which("chromium")
VERTICAL = {"operation.inclination": "90 deg", "operation.jerk": 50.0,
            "transmission.ratio": 2.0, "motor.peak_torque_curve":
            [["0 rpm", "9.54 N*m"], ["3000 rpm", "9.54 N*m"], ["5000 rpm", "5 N*m"]]}


def test_the_duty_cycle_in_time_is_the_sizing_cycle(lower_axis):
    """Out and back: the position returns to 0 after the move's length; the speed integrates
    to the position; the torques and speeds are those the sizing metrics were made of."""
    d = with_values(lower_axis, VERTICAL)
    cycle = fd.duty_cycle(d)
    ds = fd.evaluate(d)
    t = cycle.time.values
    assert np.all(np.diff(t) >= 0) and t[-1] == pytest.approx(ds.cycle_time_s.item(), rel=1e-12)
    x, v = cycle.position_m.values, cycle.speed_m_s.values
    assert x.max() == pytest.approx(d.operation.move_length or d.guides.stroke, rel=1e-12)
    assert abs(x[-1]) < 1e-12
    travelled = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    np.testing.assert_allclose(travelled, x, atol=2e-4)  # trapezoids over ~1000 points
    tm = cycle.motor_torque_nm.values
    assert np.abs(tm).max() == pytest.approx(ds.peak_torque_nm.item(), rel=1e-12)
    assert np.abs(cycle.axial_load_n.values).max() == pytest.approx(
        ds.max_axial_load_n.item(), rel=1e-12)
    assert np.abs(cycle.motor_speed_rad_s.values).max() == pytest.approx(
        2 * 0.5 * 2 * math.pi / d.screw.lead * d.operation.rapid_speed / 0.5, rel=1e-9)
    for name in cycle.data_vars:
        assert cycle[name].attrs["units"] and cycle[name].attrs["long_name"], name


def test_the_cycle_figures_draw_what_they_say(lower_axis):
    from matplotlib.figure import Figure

    d = with_values(lower_axis, VERTICAL)
    cycle = fd.duty_cycle(d)
    fig = Figure()
    lines = motion_profile(cycle, axes=fig.subplots(3, 1))
    np.testing.assert_allclose(lines[0].get_ydata(), cycle.position_m.values * 1e3)
    np.testing.assert_allclose(lines[2].get_ydata(), cycle.motor_torque_nm.values)
    fig = Figure()
    drawn = torque_speed(cycle, ax=fig.add_subplot())
    points = drawn[0]
    np.testing.assert_allclose(points.get_xdata(),
                               np.abs(cycle.motor_speed_rad_s.values) * 60 / (2 * math.pi))
    peak = drawn[1]  # the curve, in rpm
    np.testing.assert_allclose(peak.get_xdata(), [0, 3000, 5000], rtol=1e-12)
    np.testing.assert_allclose(peak.get_ydata(), [9.54, 9.54, 5.0], rtol=1e-12)


def _points_under_legends(fig) -> list[str]:
    """The data points (of every line of every axes, in display coordinates, those inside
    their axes' view: a clipped point is not drawn) that a legend of the figure covers, as
    'axes y label: line label' strings."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends, "no legend to check"
    covered = []
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            for line in ax.get_lines():
                xy = ax.transData.transform(np.column_stack([line.get_xdata(),
                                                             line.get_ydata()]))
                view = ax.bbox
                xy = xy[np.isfinite(xy).all(axis=1) & (xy[:, 0] >= view.x0)
                        & (xy[:, 0] <= view.x1) & (xy[:, 1] >= view.y0) & (xy[:, 1] <= view.y1)]
                inside = ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0)
                          & (xy[:, 1] < box.y1))
                if inside.any():
                    covered.append(f"{ax.get_ylabel()}: {line.get_label()}")
    return covered


@pytest.mark.parametrize("values", [VERTICAL, {}], ids=["vertical belt", "lower axis"])
def test_the_cycle_figures_keep_their_legends_off_the_data(lower_axis, values):
    """The report's motion profile and torque-speed figures, at the report's sizes: no point
    of any curve (the cycle's, the rated and peak torques') lies under a legend."""
    from matplotlib.figure import Figure

    cycle = fd.duty_cycle(with_values(lower_axis, values))
    fig = Figure(figsize=(9, 6.5))
    motion_profile(cycle, axes=fig.subplots(3, 1, sharex=True))
    assert _points_under_legends(fig) == []
    fig = Figure(figsize=(7, 5))
    torque_speed(cycle, ax=fig.add_subplot())
    assert _points_under_legends(fig) == []


@pytest.mark.parametrize("example", ["xy_table_lower_axis", "xy_table_upper_axis",
                                     "vertical_axis_belt", "machine"])
def test_the_loop_figures_keep_their_legends_off_the_data(example):
    """The reports' Bode and Nyquist figures of every bundled example, at their sizes: no
    point of a curve under a legend (the upper axis's L passes the Nyquist plot's corner)."""
    from matplotlib.figure import Figure

    from feeddrive.analysis import frequency_responses
    from feeddrive.plot import bode, nyquist

    design = fd.load_design(fd.example_path(example))
    responses, metrics = frequency_responses(design), fd.evaluate(design)
    fig = Figure(figsize=(13, 6.5))
    bode(responses, axes=fig.subplots(2, 3, sharex="col"), metrics=metrics)
    fig.tight_layout()
    assert _points_under_legends(fig) == []
    fig = Figure(figsize=(6, 6))
    nyquist(responses, ax=fig.add_subplot(), metrics=metrics)
    fig.tight_layout()
    assert _points_under_legends(fig) == []


def test_report_bad_path_is_bad_input(tmp_path):
    r = run_cli("check", str(LOWER), "--report", str(tmp_path / "report.pdf"))
    assert r.returncode == 2 and "--report" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("check", str(LOWER), "--report", str(tmp_path / "no" / "such" / "r.html"))
    assert r.returncode == 2 and "--report" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_the_report_in_a_real_browser(tmp_path):
    """`check --report`: the exit code and JSON are check's; the page, opened from disk in
    chromium with no network, shows the verdict, one row per requirement with check's values,
    and the three figures drawn (motion profile, torque-speed, Bode), each of real size."""
    sync_api = pytest.importorskip("playwright.sync_api")
    design = tmp_path / "vertical.toml"
    text = LOWER.read_text()
    design.write_text(text.replace("[operation]", "[operation]\ninclination = \"90 deg\"\n"
                                   "jerk = 50.0", 1))
    page = tmp_path / "report.html"
    r = run_cli("check", str(design), "--report", str(page), "--json")
    assert r.returncode in (0, 1), r.stderr
    out = json.loads(r.stdout)
    body = page.read_text()
    assert "<script" not in body and not re.search(r"(src|href)=['\"]https?:", body)
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        tab = browser.new_page(viewport={"width": 1200, "height": 900})
        tab.route("**/*", lambda route: route.abort() if not route.request.url.startswith(
            "file:") else route.continue_())
        tab.goto(page.as_uri())
        verdict = tab.locator("#verdict").inner_text()
        assert ("all requirements pass" in verdict) == out["pass"]
        rows = tab.locator("#requirements tr")
        assert rows.count() == len(out["requirements"]) + 1
        for i, req in enumerate(out["requirements"]):
            cells = rows.nth(i + 1).locator("td").all_inner_texts()
            # the requirement in words, its key beside them
            assert cells[0].endswith(f"({req['metric']})") and cells[1] == req["bound"]
            assert cells[5].startswith("pass" if req["pass"] else "fail")
        for fig in ("motion-profile", "torque-speed", "bode"):
            box = tab.locator(f"#{fig} svg").bounding_box()
            assert box is not None and box["width"] > 300 and box["height"] > 200, fig
        sizing = tab.locator("#sizing").inner_text()
        assert "holding_torque_nm" in sizing and "regen_energy_j" in sizing
        browser.close()
    held = out["metrics"]["holding_torque_nm"]
    assert held > 0 and f"{held:.6g}" in body  # a vertical axis is held by its motor


def test_the_html_report_fits_a_window_and_an_a4_page_in_chromium(lower_axis, tmp_path):
    """The page in a real browser at a 1280 px window and at A4's width (794 px at 96 dpi):
    nothing wider than the page (no sideways scroll), every figure scaled inside it; it
    names what was sized, its date and version, the requirements in words and the phases."""
    import datetime
    import shutil

    sync_api = pytest.importorskip("playwright.sync_api")
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("no chromium")
    from feeddrive.io.report import write_report

    paths = write_report(lower_axis, tmp_path / "demo", source="lower.toml")
    page = paths["html"].read_text()
    assert "SGMSH-10A" in page and "screw.lead" in page and "10 mm" in page
    assert datetime.date.today().isoformat() in page and fd.__version__ in page
    assert "phase margin of L at the plant input (<code>loop_phase_margin_deg</code>)" in page
    assert "id='phases'" in page and ">nan<" not in page
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        for width in (1280, 794):
            tab = browser.new_page(viewport={"width": width, "height": 1000})
            tab.goto(paths["html"].as_uri())
            scroll = tab.evaluate("document.documentElement.scrollWidth")
            widest = tab.evaluate("Math.max(...[...document.querySelectorAll('svg, table')]"
                                  ".map(e => e.getBoundingClientRect().right))")
            assert scroll <= width and widest <= width, (width, scroll, widest)
            tab.close()
        browser.close()


def test_the_markdown_report_keeps_its_tables_whole(lower_axis, tmp_path):
    """report.md: a metric whose name holds a pipe (|1 + L|) keeps its row's cells."""
    from feeddrive.io.report import write_report

    text = write_report(lower_axis, tmp_path / "demo")["report"].read_text()
    rows = [line for line in text.splitlines() if "`modulus_margin`" in line]
    assert rows and all(line.replace("\\|", "").count("|") in (4, 7) for line in rows)
    assert "## What was sized" in text and "nan |" not in text
