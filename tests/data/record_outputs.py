"""Record the CLI's outputs for a few fixed runs into ``recorded_outputs.json``.

Run once before a refactor (``python tests/data/record_outputs.py``); the test
``tests/test_recorded_outputs.py`` runs the same commands and compares every number, so a move
of code cannot change what ``evaluate``, ``sweep``, ``simulate``, ``identify`` and ``figures``
compute.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parents[1] / "src" / "feeddrive" / "examples"
LOWER = EXAMPLES / "xy_table_lower_axis.toml"
UPPER = EXAMPLES / "xy_table_upper_axis.toml"
RECORD = HERE / "recorded_outputs.json"
sys.path.insert(0, str(HERE.parent))
from _cli import run_cli  # noqa: E402 - tests/, put on the path above

#: name -> (arguments, files to read from OUT, or None for stdout JSON)
RUNS: dict[str, tuple[list[str], list[str] | None]] = {
    "evaluate_lower": (["evaluate", str(LOWER), "--json"], None),
    "evaluate_upper_kp170": (["evaluate", str(UPPER), "--json", "--set", "controller.kp=170"],
                             None),
    "evaluate_lower_table_pi": (["evaluate", str(LOWER), "--json", "--set",
                                 "controller.position_feedback=table", "--set",
                                 "controller.integrator=pi", "--set", "controller.kf=0.5"], None),
    "sweep": (["sweep", str(LOWER), "--vary", "screw.diameter=16mm:40mm:3", "--vary",
               "controller.kp=50,170,300", "--out", "{out}/grid.nc"], ["grid.nc"]),
    "simulate_circle": (["simulate", "circle", str(LOWER), "--set", "friction.table_coulomb=30",
                         "--direction", "both", "--out", "{out}"], ["summary.json"]),
    "simulate_step": (["simulate", "step", str(UPPER), "--out", "{out}"], ["summary.json"]),
    "identify_fit": (["identify", "fit", "{out}/data.csv", "--sampling-period", "0.5ms",
                      "--design", str(LOWER), "--json"], None),
    "figures": (["figures", "--out", "{out}"],
                ["circular_tests.json", "fig07.nc:contour_error_ratio", "fig08.nc:contour_error_ratio",
                 "fig09.nc:contour_error_ratio", "fig10.nc:gain_margin_db",
                 "fig11a.nc:gain_margin_db", "fig11b.nc:gain_margin_db",
                 "fig12.nc:bandwidth_rad_s", "fig13a.nc:bandwidth_rad_s",
                 "fig13b.nc:bandwidth_rad_s"]),
}
#: commands run before a run, in the same OUT folder
SETUP = {
    "identify_fit": [["identify", "excite", str(LOWER), "--out", "{out}/signal.csv",
                      "--duration", "3s"],
                     ["identify", "experiment", str(LOWER), "--signal", "{out}/signal.csv",
                      "--out", "{out}/data.csv", "--seed", "1"]],
}


def cli(args: list[str], out: Path) -> str:
    """``feeddrive ARGS`` (in this process: tests/_cli.py)."""
    r = run_cli(*(a.format(out=out) for a in args))
    if r.returncode != 0:
        raise RuntimeError(f"feeddrive {' '.join(args)} failed: {r.stderr}")
    return r.stdout


def _netcdf_values(path: Path, names: list[str] | None = None) -> dict:
    import numpy as np
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return {k: np.asarray(ds[k].values, dtype=float).ravel().tolist()
                for k in (names or list(ds.data_vars))}


def run(name: str) -> dict:
    args, files = RUNS[name]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for setup in SETUP.get(name, []):
            cli(setup, out)
        stdout = cli(args, out)
        if files is None:
            return json.loads(stdout)
        result = {}
        for f in files:
            name, _, variable = f.partition(":")
            path = out / name
            result[f] = (_netcdf_values(path, [variable] if variable else None)
                         if name.endswith(".nc") else json.loads(path.read_text()))
        return result


if __name__ == "__main__":
    RECORD.write_text(json.dumps({name: run(name) for name in RUNS}, indent=1) + "\n")
    print(f"wrote {RECORD}")
