"""The CLI computes what it computed before the package was re-laid in layers.

``tests/data/record_outputs.py`` ran these commands on the flat package and stored every number
in ``recorded_outputs.json``; here they run again and every number must agree.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "data"))

import record_outputs  # noqa: E402

RECORDED = json.loads(record_outputs.RECORD.read_text())
#: relative tolerance per run; the fits iterate to their own tolerances, so rounding differences
#: in their inputs may move their last digits
RTOL = {"identify_fit": 1e-5}
#: standard deviations come from numerical Jacobians of those fits: their last digits move more
STD_RTOL = 1e-4
#: absolute tolerance [SI] of values that are roundoff themselves: the step's final error is
#: near 1e-13 m, so the time loop's order of operations moves it at 1e-19 m. E_r = 1 - |G_c| and
#: the radius error (|G_c| - 1) R (Eq. 17) cancel a gain near 1: one ulp of |G_c| (2.2e-16) is
#: their absolute roundoff, which a compiler's fused multiply-adds on another CPU move (seen: 2 ulp)
ABS = {"final_error_m": 1e-15, "contour_error_ratio": 1e-14, "radius_error_m": 1e-15}


def _compare(got, want, rtol: float, where: str) -> None:
    if isinstance(want, dict):  # keys may be added (new metrics), none may go
        assert not set(want) - set(got), f"{where}: lost {sorted(set(want) - set(got))}"
        for k in want:
            _compare(got[k], want[k], rtol, f"{where}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _compare(g, w, rtol, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(got, bool):
        if math.isnan(want):
            assert isinstance(got, float) and math.isnan(got), where
        else:
            key = where.rsplit(".", 1)[-1].split("[")[0]  # a list's items share its key
            tol = max(rtol, STD_RTOL) if key.endswith("_std") else rtol
            assert got == pytest.approx(want, rel=tol, abs=ABS.get(key, 1e-300)), where
    else:
        assert got == want, where


@pytest.mark.parametrize("name", list(record_outputs.RUNS))
def test_outputs_equal_the_recorded_ones(name):
    _compare(record_outputs.run(name), RECORDED[name], RTOL.get(name, 1e-9), name)
