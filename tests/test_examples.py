"""The bundled examples: stable with sensible margins; the paper's table/table loop is not."""

from __future__ import annotations

import numpy as np
import pytest

import feeddrive as fd
from feeddrive.design import with_values


@pytest.mark.parametrize("name", ["lower_axis", "upper_axis"])
def test_examples_are_stable_with_margins(request, name):
    ds = fd.evaluate(request.getfixturevalue(name))
    assert ds.stable.item()
    assert ds.loop_gain_margin_db.item() > 10
    assert ds.loop_phase_margin_deg.item() > 40
    assert ds.modulus_margin.item() > 0.5
    assert ds.max_command_v.item() < 10  # within the amplifier's command on the circle
    assert abs(ds.radius_error_m.item()) < 1e-5


@pytest.mark.parametrize("name", ["lower_axis", "upper_axis"])
def test_paper_table_table_loop_is_unstable_for_useful_kv(request, name):
    design = with_values(request.getfixturevalue(name), {
        "controller.position_feedback": "table", "controller.velocity_feedback": "table",
        "structure.damping": 0.0})
    kv = np.geomspace(2.0, 1000.0, 60)
    ds = fd.evaluate(design, vary={"controller.kv": kv})
    assert not ds.stable.values.any()
    # only a velocity loop far slower than the position gain is stable
    slow = fd.evaluate(design, vary={"controller.kv": np.array([0.1])})
    assert slow.stable.values.all()


def test_demo_example_loads_from_the_package():
    from feeddrive.cli import BUNDLED

    assert fd.load_design(BUNDLED).table.mass == 80.0
