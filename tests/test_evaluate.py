"""The batch path's public face: Datasets with units, vary and sweep, and their errors."""

from __future__ import annotations

import numpy as np
import pytest

import feeddrive as fd
from feeddrive.design import with_values


def test_every_variable_has_units_and_long_name(lower_axis):
    ds = fd.sweep(lower_axis, grid={"controller.kp": [50, 100], "screw.lead": ["8 mm", "12 mm"]})
    assert ds.sizes == {"controller.kp": 2, "screw.lead": 2}
    for name in list(ds.data_vars) + list(ds.coords):
        assert ds[name].attrs.get("units") and ds[name].attrs.get("long_name"), name
    assert ds["screw.lead"].values.tolist() == pytest.approx([0.008, 0.012])
    assert ds.attrs["feeddrive_version"] == fd.__version__


def test_sweep_points_equal_single_designs(lower_axis):
    grid = {"screw.diameter": np.linspace(0.016, 0.04, 4), "controller.kp": [40.0, 120.0, 250.0],
            "controller.kv": [30.0, 90.0]}
    ds = fd.sweep(lower_axis, grid)
    rng = np.random.default_rng(0)
    for _ in range(4):
        i, j, k = rng.integers(0, 4), rng.integers(0, 3), rng.integers(0, 2)
        one = fd.evaluate(with_values(lower_axis, {
            "screw.diameter": grid["screw.diameter"][i], "controller.kp": grid["controller.kp"][j],
            "controller.kv": grid["controller.kv"][k]}))
        point = ds.isel({"screw.diameter": i, "controller.kp": j, "controller.kv": k})
        for key in fd.METRICS:
            a, b = point[key].item(), one[key].item()
            assert (a == b) or (np.isnan(a) and np.isnan(b)) or a == pytest.approx(b, rel=1e-12), key


def test_paired_vary(lower_axis):
    kp = np.array([50.0, 100.0, 150.0])
    ds = fd.evaluate(lower_axis, vary={"controller.kp": kp, "controller.kv": kp})
    assert ds.sizes == {"design": 3}
    assert ds["controller.kp"].values.tolist() == kp.tolist()


@pytest.mark.parametrize(
    ("vary", "words"),
    [
        ({"controller.kp": [1.0, 2.0], "controller.kv": [1.0]}, "one shape"),
        ({"controller.kpp": [1.0]}, "did you mean"),
        ({"screw.lead": ["10 kg"]}, "screw.lead"),
        ({"screw.lead": [-0.01]}, "> 0"),
        ({"screw.lead": []}, "no values"),
        ({"controller.integrator": ["pid"]}, "lag"),
        ({"controller.computation_delay": [0, 1]}, "cannot be varied"),
    ],
)
def test_bad_variations_name_the_key(lower_axis, vary, words):
    with pytest.raises(fd.DesignError, match=words):
        fd.evaluate(lower_axis, vary=vary)


def test_choices_can_be_varied(lower_axis):
    ds = fd.evaluate(lower_axis, vary={"controller.integrator": np.array(["lag", "pi"])})
    lag = fd.evaluate(lower_axis)
    pi = fd.evaluate(with_values(lower_axis, {"controller.integrator": "pi"}))
    assert ds.pole_radius.values.tolist() == [lag.pole_radius.item(), pi.pole_radius.item()]


def test_evaluate_designs_equals_one_by_one(lower_axis, upper_axis):
    other = with_values(lower_axis, {"controller.kp": 150.0})
    designs = [lower_axis, other, with_values(lower_axis, {"controller.integrator": "pi"}),
               upper_axis]
    ds = fd.evaluate_designs(designs)
    assert ds.sizes == {"design": 4}
    for i, d in enumerate(designs):
        one = fd.evaluate(d)
        for key in ("pole_radius", "loop_phase_margin_deg", "contour_error_ratio"):
            assert ds[key].values[i] == pytest.approx(one[key].item(), rel=1e-12)
