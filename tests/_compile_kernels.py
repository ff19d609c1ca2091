"""Compile the simulator's time loop and the closed-loop kernels into numba's on-disk cache,
then exit.

``conftest.py`` runs this in a background process at the start of the session: from a clean
checkout they take about 3 minutes of one core to compile (the time loop, and the grid and
certified kernels over the cores and on one thread, as a sweep's workers run them, the
G_o poles of a grid and the circle's predictions), and the
tests that run first leave the second core mostly idle. The kernel tests wait for it
(``kernels_compiled``) and then load the kernels from the cache. Each group is marked
compiled as it is done (feeddrive._compiling.mark_ready), as the warm-up marks them, so that a
command after ``make test`` knows it loads them and says nothing about compiling. Nothing
here is asserted: the tests check the kernels.
"""

from __future__ import annotations

from pathlib import Path

import feeddrive as fd
from feeddrive._compiling import mark_ready
from feeddrive._warmup import compile_analysis
from feeddrive.timedomain.circle import circular_tests

LOWER = Path(__file__).resolve().parents[1] / "src" / "feeddrive" / "examples" / \
    "xy_table_lower_axis.toml"


def main() -> None:
    design = fd.load_design(LOWER)
    circular_tests([(design, design)], direction="both")  # first: the explorer's tests need it
    mark_ready("timedomain")
    compile_analysis(design, searches=("grid", "certified"))
    mark_ready("analysis")


if __name__ == "__main__":
    main()
