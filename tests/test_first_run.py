"""A first run in an environment whose kernels are not compiled yet (feeddrive._compiling):
a batch small enough for numpy runs the numpy reference at once and one background warm-up
compiles the kernels; a marker then turns them on; the warm-up leaves both markers."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import EXAMPLES, kernels_compiled

SNIPPET = """
import json, sys, numpy as np
import feeddrive as fd
from feeddrive.analysis import evaluation
from feeddrive.timedomain import _kernel as tk
d = fd.load_design(sys.argv[1])
vary = {"controller.kp": np.linspace(40.0, 260.0, 200)}
auto = fd.evaluate(d, vary=vary)
again = fd.evaluate(d, vary=vary)
numpy = fd.evaluate(d, vary=vary, engine="numpy")
same = all(np.array_equal(auto[k].values, numpy[k].values, equal_nan=True) for k in numpy)
print(json.dumps({"same": bool(same), "auto_compiled": evaluation._compiled(True, "auto", 200),
                  "big_compiled": evaluation._compiled(True, "auto", 10**6),
                  "circle_compiled": tk.use_compiled(30000)}))
"""


def run(tmp_path, code, *args, **env):
    cache = tmp_path / "cache"
    full = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "FEEDDRIVE_COMPILE": "background",
            "FEEDDRIVE_WARMUP": "dry", **env}
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                       text=True, timeout=300, env=full)
    assert r.returncode == 0, r.stderr
    return r, cache


def test_a_small_first_run_runs_numpy_now_and_starts_one_warmup(tmp_path):
    r, cache = run(tmp_path, SNIPPET, EXAMPLES / "xy_table_lower_axis.toml")
    out = json.loads(r.stdout)
    assert out == {"same": True, "auto_compiled": False, "big_compiled": True,
                   "circle_compiled": False}
    assert r.stderr.count("compiled in the background") == 1, r.stderr
    (lock,) = cache.glob("feeddrive-warming-*")
    first = lock.read_text()
    assert not list(cache.glob("feeddrive-ready-*"))  # the dry warm-up marks nothing
    r, _ = run(tmp_path, SNIPPET, EXAMPLES / "xy_table_lower_axis.toml")
    assert lock.read_text() == first  # a warm-up under way is not started again


def test_the_markers_turn_the_kernels_on_and_foreground_ignores_them(tmp_path):
    code = """
import json
from feeddrive._compiling import mark_ready
from feeddrive.analysis import evaluation
from feeddrive.timedomain import _kernel as tk
mark_ready("analysis"); mark_ready("timedomain")
print(json.dumps([evaluation._compiled(True, "auto", 200), tk.use_compiled(30000),
                  evaluation._compiled(True, "auto", 10)]))
"""
    r, cache = run(tmp_path, code)
    assert json.loads(r.stdout) == [True, True, False]
    assert r.stderr == "" and not list(cache.glob("feeddrive-warming-*"))
    code = """
import json
from feeddrive.analysis import evaluation
print(json.dumps(evaluation._compiled(True, "auto", 200)))
"""
    r, cache = run(tmp_path / "other", code, FEEDDRIVE_COMPILE="foreground")
    assert json.loads(r.stdout) is True and not list(cache.glob("feeddrive-warming-*"))


def test_the_warmup_compiles_and_marks_both_groups(tmp_path):
    """The real warm-up, on numba's cache of the suite (compiled by conftest's background
    process: loading it takes seconds), with its markers in a folder of its own."""
    kernels_compiled()
    markers = tmp_path / "markers"
    code = """
import os, sys
from pathlib import Path
import feeddrive._compiling as c
c.marker_folder = lambda: Path(sys.argv[1])
c.warming_lock().write_text(str(os.getpid()))  # as the first run that started it leaves it
from feeddrive import _warmup
_warmup.main()
"""
    markers.mkdir()
    r = subprocess.run([sys.executable, "-c", code, str(markers)], capture_output=True,
                       text=True, timeout=900,
                       env={**os.environ, "FEEDDRIVE_COMPILE": "foreground"})
    assert r.returncode == 0, r.stderr
    names = sorted(p.name.rsplit("-", 1)[0] for p in markers.iterdir())
    # both groups marked, and the warm-up's lock gone: none stays behind
    assert names == ["feeddrive-ready-analysis", "feeddrive-ready-timedomain"]
