"""The explorer: its logic without a browser (session, URL query, undo, save), the Panel page's
callbacks against fd.evaluate, and the served page in a real headless browser (Debian's
chromium driven by Playwright)."""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from pathlib import Path
from urllib.parse import parse_qsl

import numpy as np
import pytest
import xarray as xr
from _cli import run_cli

import feeddrive as fd
from feeddrive.explore.state import (
    SLIDERS,
    Session,
    Snapshot,
    design_map,
    from_query,
    load_front,
    map_axis,
    snapshot,
)
from feeddrive.timedomain import circular_tests

from conftest import EXAMPLES

LOWER = EXAMPLES / "xy_table_lower_axis.toml"


@pytest.fixture(scope="module")
def base():
    return fd.load_design(LOWER)


def test_a_link_names_a_design_and_the_session_writes_its_link(base):
    session = from_query(base, {"controller.kp": "170 1/s", "screw.lead": "16mm",
                                "controller.integrator": "pi"})
    d = session.design()
    assert (d.controller.kp, d.screw.lead, d.controller.integrator) == (170.0, 0.016, "pi")
    again = from_query(base, session.query()).design()
    assert again.model_dump() == d.model_dump()
    with pytest.raises(fd.DesignError, match="screw.diameter"):
        from_query(base, {"screw.diameter": "-3 mm"})


def test_undo_and_a_refused_value(base):
    session = Session(base)
    session.set("controller.kv", 200.0)
    session.set("table.mass", "40 kg")
    with pytest.raises(fd.DesignError, match="table.mass"):
        session.set("table.mass", -1.0)
    assert session.design().table.mass == 40.0  # the refused value moved nothing
    assert session.undo() and session.design().table.mass == base.table.mass
    assert session.undo() and session.design().model_dump() == base.model_dump()
    assert not session.undo()


def test_saved_design_is_read_back_by_check(base, tmp_path):
    session = from_query(base, {"controller.kp": "170", "table.mass": "60 kg"})
    path = tmp_path / "saved.toml"
    path.write_text(session.toml())
    # the file writes 0.7 for the 0.7000000000000001 that 700 mm converts to: equal to 1e-15
    read, written = fd.load_design(path).model_dump(), session.design().model_dump()
    assert read.keys() == written.keys()
    for section, values in written.items():
        if isinstance(values, dict):
            for key, value in values.items():
                got = read[section][key]
                if isinstance(value, float):
                    assert got == pytest.approx(value, rel=1e-15, abs=0.0), (section, key)
                else:
                    assert got == value, (section, key)
        else:
            assert read[section] == values, section


def test_snapshot_margins_are_evaluate_s(base):
    design = from_query(base, {"controller.kp": "170"}).design()
    snap = snapshot(design)
    ds = fd.evaluate(design)
    text = snap.margins_text()
    assert f"GM {ds.loop_gain_margin_db.item():.4g} dB" in text
    assert f"PM {ds.loop_phase_margin_deg.item():.4g} deg" in text
    assert f"modulus margin {ds.modulus_margin.item():.4g}" in text
    assert len(snap.check["requirements"]) == len(base.requirements) + 1  # and stability


def test_slider_stops_cover_their_ranges():
    for s in SLIDERS:
        v = s.values()
        assert v[0] == pytest.approx(s.low) and v[-1] == pytest.approx(s.high)
        assert np.all(np.diff(v) > 0)


def test_the_design_map_is_evaluate_s_and_check_s(base):
    """Spot cells of the map against a design evaluated and checked on its own."""
    m = design_map(base, "screw.diameter", "controller.kp", "loop_phase_margin_deg", n=9)
    assert m.value.dims == ("controller.kp", "screw.diameter") and m.value.shape == (9, 9)
    xs, ys = m["screw.diameter"].values, m["controller.kp"].values
    assert xs[0] < base.screw.diameter < xs[-1] and ys[0] < base.controller.kp < ys[-1]
    assert ys[-1] / ys[0] == pytest.approx(9.0)  # a factor 3 either way on a log slider
    for j, i in ((0, 0), (4, 4), (8, 2), (3, 7)):
        design = fd.design.with_values(base, {"screw.diameter": xs[i], "controller.kp": ys[j]})
        one = fd.evaluate(design)
        assert m.value.values[j, i] == pytest.approx(one.loop_phase_margin_deg.item(),
                                                     rel=1e-9, nan_ok=True)
        assert bool(m.feasible.values[j, i]) == bool(fd.check(design).all_passed.item())
    assert 0 < int(m.feasible.sum()) < 81  # the example's requirements cut the map
    with pytest.raises(fd.DesignError, match="differ"):
        design_map(base, "table.mass", "table.mass", "bandwidth_rad_s")
    with pytest.raises(fd.DesignError, match="motor.inertia"):
        map_axis("motor.inertia", 1e-4)


pn = pytest.importorskip("panel")
param = pytest.importorskip("param")


from bokeh.events import Tap  # noqa: E402  (bokeh comes with panel)

from feeddrive.explore.circle import circle_of  # noqa: E402


@pytest.fixture()
def page(base):
    from feeddrive.explore.app import Explorer

    return Explorer(base)


def test_a_released_slider_redraws_with_evaluate_s_numbers(page, base):
    slider = page.widgets["controller.kp"]
    new = min(slider.values, key=lambda v: abs(v - 170.0))
    before = page.margins.object
    slider.value = new  # a drag alone does not evaluate
    assert page.margins.object == before
    with param.edit_constant(slider):  # the release, as the browser sends it
        slider.value_throttled = new
    expected = snapshot(fd.design.with_values(base, {"controller.kp": new})).margins_text()
    assert page.margins.object == f"**{expected}**"
    assert page.snapshot.design.controller.kp == new
    assert "fail" in page.check.object or "pass" in page.check.object
    page.undo()
    assert page.snapshot.design.controller.kp == base.controller.kp
    assert page.widgets["controller.kp"].value == pytest.approx(base.controller.kp)


def test_the_bokeh_figures_show_evaluate_s_marks(page, base):
    """The Bode and Nyquist plots' data after a change are the new design's responses, and
    the marks sit at the metrics fd.evaluate computes (not at the plotted grid)."""
    page.move("controller.kp", 170.0)
    design = fd.design.with_values(base, {"controller.kp": 170.0})
    ds = fd.evaluate(design)
    h = fd.analysis.frequency_responses(design, n=600)["L"].values
    curve = page.bode.curves["L"].data
    np.testing.assert_allclose(curve["mag_db"], 20 * np.log10(np.abs(h)), rtol=1e-12)
    np.testing.assert_allclose(page.nyquist.curve.data["im"], h.imag, rtol=1e-12)
    hz = 1 / (2 * np.pi)
    assert page.bode.gain_mark.data["f_hz"][0] == pytest.approx(
        ds.loop_phase_crossover_rad_s.item() * hz, rel=1e-12)
    assert page.bode.gain_mark.data["y"][0] == pytest.approx(-ds.loop_gain_margin_db.item(),
                                                             abs=0.05)
    pm = page.bode.phase_mark.data["y"]
    assert pm[0] - pm[1] == pytest.approx(ds.loop_phase_margin_deg.item(), rel=1e-12)
    assert page.bode.spans["bandwidth"].location == pytest.approx(
        ds.bandwidth_rad_s.item() * hz, rel=1e-12)
    ring = page.nyquist.ring.data
    radius = np.hypot(np.asarray(ring["re"]) + 1.0, ring["im"])
    np.testing.assert_allclose(radius, ds.modulus_margin.item(), rtol=1e-12)
    page.move("controller.kp", 5000.0)  # past the slider; an unstable loop is a result
    assert not page.snapshot.metrics.stable.item()
    assert "UNSTABLE" in page.bode.l_panels[0].title.text
    assert page.nyquist.figure.background_fill_color != "white"


def test_a_click_on_the_map_moves_the_design_there(page, base):
    """The click's nearest cell becomes the design (sliders included) in one undo step, and
    the map re-centres on it."""
    xs, ys = page.map.grid
    page.map.figure._trigger_event(Tap(page.map.figure, x=xs[3] * 1e3 * 1.01, y=ys[15]))
    design = page.snapshot.design
    assert (design.screw.diameter, design.controller.kp) == (xs[3], ys[15])
    assert page.widgets["screw.diameter"].value == xs[3]
    assert page.widgets["controller.kp"].value == ys[15]
    assert page.map.current.data["x"] == [pytest.approx(xs[3] * 1e3)]
    assert page.map.grid[1][10] == pytest.approx(ys[15])  # re-centred on the new K_p
    page.map_choice["metric"].value = "bandwidth_rad_s"
    assert page.map.bar.title.startswith("bandwidth_rad_s")
    page.undo()
    assert page.snapshot.design.model_dump() == base.model_dump()


def test_the_circular_test_on_demand_is_simulate_circle_s(page, base):
    """The page's test is circular_tests of the explored design with the friction set in the
    page, and Coulomb friction at the table widens the hysteresis of the two senses."""
    page.circle.direction.value = "both"
    smooth = page.circle.run()
    page.widgets["friction.table_coulomb"].value = 80.0
    assert "changed" in page.circle.summary.object  # the chart shown is of the old design
    rough = page.circle.run()
    design = fd.design.with_values(base, {"friction.table_coulomb": 80.0})
    direct = circular_tests([(design, design)], direction="both")
    for name in ("circular_deviation_m", "hysteresis_m", "mean_radius_error_m"):
        assert rough[name].item() == pytest.approx(direct[name].item(), rel=1e-12)
    assert rough.hysteresis_m.item() > 2 * smooth.hysteresis_m.item()
    assert f"G {direct.circular_deviation_m.item() * 1e6:.3g} um" in page.circle.summary.object


def test_the_circle_s_y_axis_gets_the_page_s_friction(base):
    upper = fd.load_design(EXAMPLES / "xy_table_upper_axis.toml")
    design = fd.design.with_values(base, {"friction.motor_coulomb": 0.2})
    ds = circle_of(design, upper, "ccw")
    y = fd.design.with_values(upper, {"friction.table_coulomb": base.friction.table_coulomb,
                                      "friction.table_static": base.friction.table_static,
                                      "friction.motor_coulomb": 0.2})
    direct = circular_tests([(design, y)], direction="ccw")
    assert ds.circular_deviation_m.item() == pytest.approx(direct.circular_deviation_m.item(),
                                                           rel=1e-12)


@pytest.fixture(scope="module")
def front_file(base, tmp_path_factory):
    from feeddrive.io.optimization import write_optimization
    from feeddrive.optimization import run_optimization

    vary = {"screw.lead": (0.005, 0.02), "motor.model": ["SGM7J-08A", "SGMSH-10A"],
            "controller.kp": (30, 400, "log")}
    result = run_optimization(base, vary, ["bandwidth_rad_s:max", "modulus_margin:max"],
                              pop=12, evaluations=96, seed=5)
    return write_optimization(result, tmp_path_factory.mktemp("run"))["front"]


def test_a_front_design_picked_is_the_optimiser_s(base, front_file):
    """A click on a front point moves the design onto it: its metrics are those the
    optimiser stored for that point."""
    from feeddrive.explore.app import Explorer

    front = load_front(front_file)
    page = Explorer(base, front=front)
    n = front.sizes["design"]
    assert n >= 2 and len(page.front_view.source.data["x"]) == n
    i = n - 1
    page.front_view.source.selected.indices = [i]
    design = page.snapshot.design
    assert design.screw.lead == pytest.approx(front["screw.lead"].values[i], rel=1e-12)
    assert design.motor.model == str(front["motor.model"].values[i])
    for name in ("bandwidth_rad_s", "modulus_margin"):
        assert page.snapshot.metrics[name].item() == pytest.approx(front[name].values[i],
                                                                   rel=1e-9)
    assert page.widgets["motor.model"].value == design.motor.model
    page.undo()
    assert page.snapshot.design.model_dump() == base.model_dump()


def test_a_front_opened_in_the_page_is_shown_and_picked(page, base, front_file):
    """An uploaded front.nc gets its tab; a second one replaces it; a pick moves the design."""
    content = front_file.read_bytes()
    page.open_file("front.nc", content)
    assert not page.alert.visible and len(page.tabs) == 3
    page.open_file("again.nc", content)
    assert len(page.tabs) == 3
    page.front_view.source.selected.indices = [0]
    front = load_front(front_file)
    assert page.snapshot.design.screw.lead == pytest.approx(front["screw.lead"].values[0],
                                                            rel=1e-12)
    page.open_file("broken.nc", b"not netCDF")
    assert page.alert.visible and "broken.nc" in page.alert.object


def test_a_file_that_is_not_a_front_is_refused(tmp_path, front_file):
    text = tmp_path / "front.nc"
    text.write_text("not a netCDF file")
    with pytest.raises(fd.DesignError, match="front.nc"):
        load_front(text)
    bare = tmp_path / "bare.nc"
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(bare)
    with pytest.raises(fd.DesignError, match="not an optimisation front"):
        load_front(bare)
    r = run_cli("explore", LOWER, "--front", bare, "--no-browser")
    assert r.returncode == 2 and "bare.nc" in r.stderr and "Traceback" not in r.stderr


def test_a_refused_value_is_said_in_the_page(page, base):
    page.move("screw.diameter", -0.01)
    assert page.alert.visible and "screw.diameter" in page.alert.object
    assert page.snapshot.design.screw.diameter == base.screw.diameter
    page.widgets["controller.integrator"].value = "pi"
    assert not page.alert.visible and page.snapshot.design.controller.integrator == "pi"


def test_an_opened_file_with_another_motor_is_explored(page, base, tmp_path):
    """A design file with a catalogue of its own, whose motor is not among the page's
    options, opens, selector included."""
    catalog = tmp_path / "own.toml"
    catalog.write_text('[[motor]]  # a test motor\nmodel = "custom-1"\ninertia = "2e-4 kg*m^2"\n'
                       'torque_constant = "0.6 N*m/A"\n')
    text = page.session.toml().replace(f'model = "{base.motor.model}"', 'model = "custom-1"')
    text = f'catalog = "{catalog}"\n' + text
    page.open_file("other.toml", text.encode())
    assert not page.alert.visible, page.alert.object
    assert page.widgets["motor.model"].value == "custom-1"
    assert page.snapshot.design.motor.model == "custom-1"


def test_the_download_is_the_current_design(page, tmp_path):
    page.move("controller.kv", 150.0)
    path = tmp_path / "d.toml"
    path.write_text(page.download.callback().getvalue())
    assert fd.load_design(path).controller.kv == 150.0


def test_fd_explore_opens_at_a_link_s_design(base):
    page = fd.explore(base, {"controller.kp": "170"})
    margins = snapshot(fd.design.with_values(base, {"controller.kp": 170.0})).margins_text()
    assert isinstance(page, pn.Row) and f"**{margins}**" in [
        getattr(o, "object", None) for o in page.select(pn.pane.Markdown)]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


CHROMIUM = shutil.which("chromium")


FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def _margins_of(base, query: dict[str, str]) -> Snapshot:
    return snapshot(from_query(base, query).design())


def _mark_hz(tab) -> float:
    """The gain-margin mark's frequency as the browser holds it."""
    return tab.evaluate("Bokeh.documents[0].get_model_by_name('gain_margin_mark').data.f_hz[0]")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_the_served_page_in_a_real_browser(base, tmp_path):
    """Open a link at K_p = 170 and see evaluate's margins and marks; drag the K_p slider and
    see the margins and marks of the design the URL now names; change the integrator; save
    the design, open the saved file in the page and see its margins (and an empty query);
    click the design map and see the margins of the design the URL then names; take a
    screenshot (into docs/figures with FEEDDRIVE_UPDATE_FIGURES=1, the README's)."""
    sync_api = pytest.importorskip("playwright.sync_api")
    from feeddrive.explore.app import serve

    port = _free_port()
    server = serve(base, port=port, show=False, threaded=True)
    try:
        time.sleep(1.0)
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
            tab = browser.new_page(viewport={"width": 1500, "height": 1100},
                                   accept_downloads=True)
            tab.goto(f"http://127.0.0.1:{port}/?controller.kp=170", timeout=60_000)
            first = _margins_of(base, {"controller.kp": "170"})
            tab.get_by_text(first.margins_text()).wait_for(timeout=60_000)
            assert _mark_hz(tab) == pytest.approx(
                first.metrics.loop_phase_crossover_rad_s.item() / (2 * np.pi), rel=1e-9)
            # drag the K_p slider's handle (the fourth slider) to the right
            box = tab.locator(".noUi-handle").nth(3).bounding_box()
            y = box["y"] + box["height"] / 2
            tab.mouse.move(box["x"] + box["width"] / 2, y)
            tab.mouse.down()
            tab.mouse.move(box["x"] + 40, y, steps=5)
            tab.mouse.up()
            tab.wait_for_function("!window.location.search.includes('controller.kp=170')",
                                  timeout=30_000)
            query = dict(parse_qsl(tab.evaluate("window.location.search")[1:]))
            dragged = _margins_of(base, query)
            assert dragged.design.controller.kp > 200  # moved to the right
            tab.get_by_text(dragged.margins_text()).wait_for(timeout=60_000)
            assert _mark_hz(tab) == pytest.approx(
                dragged.metrics.loop_phase_crossover_rad_s.item() / (2 * np.pi), rel=1e-5)
            tab.locator("select").nth(3).select_option("pi")
            second = _margins_of(base, {**query, "controller.integrator": "pi"})
            tab.get_by_text(second.margins_text()).wait_for(timeout=60_000)
            with tab.expect_download() as download:
                tab.get_by_text("Save design.toml").click()
            saved = tmp_path / "saved.toml"
            download.value.save_as(saved)
            design = fd.load_design(saved)
            assert design.controller.integrator == "pi"
            assert design.controller.kp == pytest.approx(second.design.controller.kp, rel=1e-5)
            tab.locator("select").nth(3).select_option("lag")  # move away, then open the file
            tab.get_by_text(_margins_of(base, query).margins_text()).wait_for(timeout=60_000)
            tab.locator("input[type=file]").set_input_files(saved)
            tab.get_by_text(snapshot(design).margins_text()).wait_for(timeout=60_000)
            tab.wait_for_function("window.location.search === ''", timeout=30_000)
            # a click on the design map (the page's last canvas) moves the design there
            time.sleep(1.0)  # the design map follows on the next tick
            tab.locator("canvas").last.scroll_into_view_if_needed()
            box = tab.locator("canvas").last.bounding_box()
            tab.mouse.click(box["x"] + 150, box["y"] + 120)
            tab.wait_for_function("window.location.search.includes('screw.diameter=')",
                                  timeout=30_000)
            query = dict(parse_qsl(tab.evaluate("window.location.search")[1:]))
            assert set(query) == {"screw.diameter", "controller.kp"}
            clicked = snapshot(from_query(design, query).design())
            tab.get_by_text(clicked.margins_text()).wait_for(timeout=60_000)
            tab.mouse.move(5, 5)  # no hover tooltip in the screenshot
            time.sleep(1.0)
            shot = tmp_path / "explorer.png"
            tab.screenshot(path=shot, full_page=True)
            assert shot.stat().st_size > 50_000
            if os.environ.get("FEEDDRIVE_UPDATE_FIGURES"):
                shutil.copy(shot, FIGURES / "explorer.png")
            browser.close()
    finally:
        server.stop()
        threading.Event().wait(0.2)


def test_the_drive_s_sliders_and_the_envelope_s_point(base):
    """A design with a [drive] gets sliders for the filters it gives; one with an [envelope]
    a choice of its point. A released notch slider redraws with evaluate's numbers of the
    moved design; a chosen point shows that point's evaluation (an envelope of it alone),
    the worst case being evaluate's own."""
    from feeddrive.explore.app import Explorer
    from feeddrive.explore.state import WORST_POINT, at_point, envelope_points

    design = fd.design.with_values(base, {"drive.notch_frequency": 600.0,
                                          "drive.notch_depth": 0.2,
                                          "envelope.nut_positions": [0.15, 0.55],
                                          "envelope.payloads": [0.0, 60.0]})
    page = Explorer(design)
    assert {"drive.notch_frequency", "drive.notch_quality", "drive.notch_depth"} <= set(
        page.widgets)
    assert "drive.current_loop_bandwidth" not in page.widgets
    worst = fd.evaluate(design)
    assert page.snapshot.metrics.loop_phase_margin_deg.item() == pytest.approx(
        worst.loop_phase_margin_deg.item(), rel=1e-12)
    points = envelope_points(design)
    assert list(points)[0] == WORST_POINT and len(points) == 5
    label = "x = 550 mm, 60 kg"
    page.widgets["envelope point"].value = label
    one = fd.evaluate(at_point(design, points[label]))
    assert page.snapshot.metrics.loop_phase_margin_deg.item() == pytest.approx(
        one.loop_phase_margin_deg.item(), rel=1e-12)
    alone = fd.evaluate(fd.design.with_values(base, {"drive.notch_frequency": 600.0,
                                                     "drive.notch_depth": 0.2,
                                                     "operation.payload": 60.0,
                                                     "envelope.nut_positions": [0.55]}))
    assert one.loop_phase_margin_deg.item() == pytest.approx(
        alone.loop_phase_margin_deg.item(), rel=1e-12)
    slider = page.widgets["drive.notch_frequency"]
    new = min(slider.values, key=lambda v: abs(v - 450.0))
    with param.edit_constant(slider):
        slider.value = new
        slider.value_throttled = new
    moved = fd.design.with_values(design, {"drive.notch_frequency": new})
    expected = fd.evaluate(at_point(moved, points[label]))
    assert page.snapshot.design.drive.notch_frequency == new
    assert page.snapshot.metrics.loop_phase_margin_deg.item() == pytest.approx(
        expected.loop_phase_margin_deg.item(), rel=1e-12)
    assert page.session.query()["drive.notch_frequency"].endswith("Hz")
