"""Record the designs on which the grid search misses, from benchmarks/bench_configurations.py
(seed 29, 10^5 designs), with the dense reference's value of each missed metric:
``grid_misses.json``, the suite's fixed regression designs (tests/test_certify.py).

Run: python tests/data/record_grid_misses.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parents[1] / "benchmarks"), str(HERE.parent)]

import bench_configurations as bench  # noqa: E402

import feeddrive as fd  # noqa: E402
from feeddrive.design import with_values  # noqa: E402

from reference import Reference  # noqa: E402

OUT = HERE / "grid_misses.json"


def main(designs: int = 100_000, seed: int = 29) -> None:
    rng = np.random.default_rng(seed)
    design = fd.load_design(bench.EXAMPLE)
    per = max(1, designs // len(bench.CONFIGURATIONS))
    rows = []
    for config in bench.CONFIGURATIONS:  # the benchmark's draws, in its order
        base = with_values(design, config)
        vary = bench.variations(per, rng)
        cert = fd.evaluate(base, vary=vary, engine="numba")
        grid = fd.evaluate(base, vary=vary, engine="numba", search="grid")
        for name, of_reference in bench.METRICS.items():
            for i in np.nonzero(bench.relative(cert[name].values, grid[name].values) > 1e-9)[0]:
                values = {k: float(v[i]) for k, v in vary.items()}
                truth = of_reference(Reference(with_values(base, values)))
                rows.append({"configuration": config, "values": values, "metric": name,
                             "reference": truth, "grid": float(grid[name].values[i])})
    OUT.write_text(json.dumps(rows, indent=1) + "\n")
    print(f"{len(rows)} misses written to {OUT}")


if __name__ == "__main__":
    main()
